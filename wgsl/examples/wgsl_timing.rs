//! The executor's time against the Rust shader it ports, on the same scene.
//!
//! ```text
//! cargo run --release -p quadraster-wgsl --example wgsl_timing [SCENE.toml] [WIDTH HEIGHT] [RUNS]
//! ```
//!
//! Draws the scene (default `scenes/default.toml` at 320x240, the cross-check's edits:
//! no base-colour textures, ZK16 on the ported kernel) with quadraster's standard
//! shader and with `crosscheck/src/shader.wgsl`'s `fs_main` specialised to its shaded
//! mode (`SHADED_ONLY`), the same rasterizer for both, and prints the median time of
//! each over RUNS frames (default 7) and their ratio.

use std::path::PathBuf;
use std::time::Instant;

use quadraster::raster::{DrawOptions, PipelineState};
use quadraster::render::{self, PreparedScene};
use quadraster::shading::standard::StandardShader;
use quadraster::target::Target;
use quadraster_wgsl::WgslShader;

// The timing reads the bindings and scene edits only, not the Rust side's `pack`.
#[allow(dead_code, unused_imports)]
#[path = "../tests/wgsl/crosscheck_bindings.rs"]
mod crosscheck_bindings;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args
        .first()
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("scenes/default.toml"));
    let (w, h) = match (args.get(1), args.get(2)) {
        (Some(w), Some(h)) => (w.parse()?, h.parse()?),
        _ => (320, 240),
    };
    let runs: usize = args.get(3).map(|r| r.parse()).transpose()?.unwrap_or(7);
    let loaded = quadraster::scene::load(&path)?;
    let scene = crosscheck_bindings::as_crosschecked(&loaded, w, h);
    let ctx = PreparedScene::new(&scene)?;
    let frame = crosscheck_bindings::frame_shader(&ctx, 8);
    let shaders: Vec<WgslShader> = (0..scene.objects.len())
        .map(|i| crosscheck_bindings::draw_shader(&frame, &ctx, i))
        .collect();
    let state = PipelineState::default();
    let (mut rust_t, mut wgsl_t) = (Vec::new(), Vec::new());
    let mut max_diff = 0.0f32;
    for _ in 0..runs {
        let mut a = Target::new(w, h, [0.0; 4]);
        let t = Instant::now();
        render::draw_scene(
            &ctx,
            &mut a,
            &state,
            |i| StandardShader {
                base_color_texture: None,
                ..ctx.standard_shader(scene.objects[i].material)
            },
            DrawOptions::default(),
        )?;
        rust_t.push(t.elapsed().as_secs_f64());
        let mut b = Target::new(w, h, [0.0; 4]);
        let t = Instant::now();
        render::draw_scene(
            &ctx,
            &mut b,
            &state,
            |i| &shaders[i],
            DrawOptions::default(),
        )?;
        wgsl_t.push(t.elapsed().as_secs_f64());
        for s in &shaders {
            s.take_error()?;
        }
        let (pa, pb) = (a.resolve_color().pixels, b.resolve_color().pixels);
        for (x, y) in pa.iter().zip(&pb) {
            for c in 0..3 {
                max_diff = max_diff.max((x[c] - y[c]).abs());
            }
        }
    }
    let (r, g) = (median(rust_t), median(wgsl_t));
    println!(
        "{} at {w}x{h}, {runs} runs, {} threads: Rust shader {:.2} ms, WGSL executor {:.2} ms, ratio {:.1}x (largest colour difference {max_diff:.2e})",
        path.file_name().unwrap_or_default().to_string_lossy(),
        rayon_threads(),
        r * 1e3,
        g * 1e3,
        g / r
    );
    Ok(())
}

fn rayon_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
