//! Writes `wgsl/charts/speed.md` (step `wgsl-speed` of scenes/regenerate.sh): the
//! WGSL executor running `shader.wgsl`'s shaded mode against quadraster's Rust
//! shader on every scene of the cross-check (`crosscheck::wgsl::cases`), the same
//! rasterizer for both: milliseconds per frame and their ratio.
//!
//! `cargo run --release -p crosscheck --example wgsl_speed -- --out FILE [--runs N]`
//!
//! The Rust side is `StandardShader` (no base-colour texture, the cross-check's
//! edits); the executor runs `fs_main` specialised to the shaded mode (`SHADED_ONLY`,
//! as lavapipe's shaded pipeline), its shaders compiled once per scene outside the
//! timing, as a host keeps them. The two are timed in turn, frame by frame, so both
//! see the same load; each figure is the median of N frames (default 9) after one
//! untimed frame each. Nothing here needs the GPU.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use crosscheck::{frame, modes, wgsl};
use quadraster::raster::{DrawOptions, PipelineState};
use quadraster::render::{self, PreparedScene};
use quadraster::shading::standard::StandardShader;
use quadraster::target::Target;
use quadraster_wgsl::WgslShader;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut out = None;
    let mut runs = 9usize;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" => out = it.next().map(PathBuf::from),
            "--runs" => runs = it.next().ok_or("--runs needs a number")?.parse()?,
            _ => return Err(format!("unknown argument {a:?} (--out FILE, --runs N)").into()),
        }
    }
    let out = out.ok_or("--out FILE is required")?;
    let runs = runs.max(1);
    let load_before = loadavg();
    let state = PipelineState::default();
    let mut rows = Vec::new();
    let mut log_ratios = Vec::new();
    for case in wgsl::cases()? {
        let scene = frame::without_unported_glints(&frame::untextured(&case.scene));
        let ctx = PreparedScene::new(&scene)?;
        let (w, h) = (scene.width, scene.height);
        let shared = modes::frame_shader(&ctx, modes::MODE_SHADED);
        let shaders: Vec<WgslShader> = (0..scene.objects.len())
            .map(|i| modes::draw_shader(&shared, &ctx, i))
            .collect();
        let rust_frame = || -> Result<f64, quadraster::Error> {
            let mut t = Target::new(w, h, [0.0; 4]);
            let start = Instant::now();
            render::draw_scene(
                &ctx,
                &mut t,
                &state,
                |i| StandardShader {
                    base_color_texture: None,
                    ..ctx.standard_shader(scene.objects[i].material)
                },
                DrawOptions::default(),
            )?;
            let s = start.elapsed().as_secs_f64();
            std::hint::black_box(t);
            Ok(s)
        };
        let wgsl_frame = || -> Result<f64, Box<dyn std::error::Error>> {
            let mut t = Target::new(w, h, [0.0; 4]);
            let start = Instant::now();
            render::draw_scene(
                &ctx,
                &mut t,
                &state,
                |i| &shaders[i],
                DrawOptions::default(),
            )?;
            let s = start.elapsed().as_secs_f64();
            for sh in &shaders {
                sh.take_error()?;
            }
            std::hint::black_box(t);
            Ok(s)
        };
        rust_frame()?;
        wgsl_frame()?;
        let (mut r, mut g) = (Vec::new(), Vec::new());
        for _ in 0..runs {
            r.push(rust_frame()?);
            g.push(wgsl_frame()?);
        }
        let (r, g) = (median(r), median(g));
        eprintln!(
            "{}: Rust {:.2} ms, executor {:.2} ms",
            case.name(),
            r * 1e3,
            g * 1e3
        );
        log_ratios.push((g / r).ln());
        rows.push(format!(
            "| {} | {} | {w}x{h} | {:.2} | {:.2} | {:.2} |",
            case.file,
            case.method.map_or("-", |m| m.name()),
            r * 1e3,
            g * 1e3,
            g / r
        ));
    }
    let n = log_ratios.len().max(1) as f64;
    let geo = (log_ratios.iter().sum::<f64>() / n).exp();
    let min = log_ratios
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
        .exp();
    let max = log_ratios
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max)
        .exp();
    let mut md = String::new();
    let w = &mut md;
    let _ = writeln!(w, "# The WGSL executor's speed against the Rust shader\n");
    let _ = writeln!(
        w,
        "Written by `cargo run --release -p crosscheck --example wgsl_speed -- --out {}` \
         (`bash scenes/regenerate.sh wgsl-speed`): {} rayon threads, median of {runs} frames \
         each, the two shaders timed in turn; load average {load_before} before, {} after. \
         Rust: `StandardShader`; executor: `shader.wgsl` `fs_main` with `SHADED_ONLY` \
         (the cross-check's shaded mode); the same rasterizer, scenes and sizes \
         (`crosscheck::wgsl::cases`).\n",
        out.display(),
        rayon::current_num_threads(),
        loadavg()
    );
    let _ = writeln!(
        w,
        "Executor / Rust over the {} scenes: geometric mean {geo:.2}x, fastest {min:.2}x, \
         slowest {max:.2}x.\n",
        log_ratios.len()
    );
    let _ = writeln!(
        w,
        "| scene | filter | size | Rust ms/frame | executor ms/frame | executor / Rust |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|");
    for r in &rows {
        let _ = writeln!(w, "{r}");
    }
    if let Some(d) = out.parent() {
        std::fs::create_dir_all(d)?;
    }
    let tmp = out.with_extension("md.tmp");
    std::fs::write(&tmp, md)?;
    std::fs::rename(&tmp, &out)?;
    eprintln!("wrote {}", out.display());
    Ok(())
}
