//! quadraster as a library: a CPU fallback renderer inside your own program, without
//! the CLI.
//!
//! ```text
//! cargo run --release --example fallback_renderer [SCENE.toml|MESH.obj] [OUTPUT_DIR]
//! ```
//!
//! Defaults: `scenes/default.toml`, written to `target/example-output/`. The whole API a
//! host application needs is three calls: [`scene::load`], [`render::render`] and
//! [`resolve::save`]. The result is deterministic: the same scene gives the same bits
//! on every machine and for every thread count.

use std::path::PathBuf;
use std::time::Instant;

use quadraster::raster::CullMode;
use quadraster::render::FrameOptions;
use quadraster::render::{self, RenderOptions};
use quadraster::resolve;
use quadraster::scene;
use quadraster::views::View;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut args = std::env::args().skip(1);
    let scene_path = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("scenes/default.toml"));
    let out_dir = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target/example-output"));

    // 1. Load: a .toml scene or a bare .obj. Errors name the file, line and parameter,
    //    and can be shown to a user as they are.
    let t = Instant::now();
    let scene = scene::load(&scene_path)?;
    let load_time = t.elapsed();
    // A host may override anything it owns, for example the size of its window.
    // scene.width = 1280; scene.height = 720;

    // 2. Render. `threads: None` uses every core (rayon's global pool); a fixed count
    //    runs in a private pool so the host's own rayon work is left alone.
    let progress = |done: usize, total: usize| {
        if done == total {
            eprintln!("  {total} tiles done");
        }
    };
    let opts = RenderOptions {
        view: View::Color,
        frame: FrameOptions {
            threads: Some(2),
            exposure: 1.0,
            cull: CullMode::None,
            progress: Some(&progress),
            ..Default::default()
        },
    };
    let t = Instant::now();
    let rendered = render::render(&scene, &opts)?;
    let render_time = t.elapsed();

    // 3. Save, the format chosen by the extension. PNG shows `display` through the
    //    documented tone map (`encoding`: exposure, clamp, sRGB); EXR keeps the raw
    //    linear floats of `data` and ignores the encoding.
    std::fs::create_dir_all(&out_dir)?;
    let stem = scene_path
        .file_stem()
        .map_or("scene".into(), |s| s.to_string_lossy().into_owned());
    let png = out_dir.join(format!("{stem}.png"));
    let exr = out_dir.join(format!("{stem}.exr"));
    resolve::save(rendered.display(), &png, rendered.encoding)?;
    resolve::save(&rendered.data, &exr, rendered.encoding)?;

    let s = &rendered.stats;
    println!(
        "{}: {}x{}, {} objects, loaded in {:.1?}, rendered in {:.1?}",
        scene_path.display(),
        scene.width,
        scene.height,
        scene.objects.len(),
        load_time,
        render_time
    );
    println!(
        "  triangles: {} in, {} after clipping and culling, {} bin entries",
        s.triangles_in, s.triangles_setup, s.bin_entries
    );
    println!(
        "  quads: {} shaded ({} live lanes, {} helper lanes), {} removed by early depth",
        s.quads.quads_shaded, s.quads.live_lanes, s.quads.helper_lanes, s.quads.quads_depth_culled
    );
    println!(
        "  time: vertex {:.1?}, setup {:.1?}, binning {:.1?}, raster+shade {:.1?}",
        s.time_vertex, s.time_setup, s.time_binning, s.time_raster_shade
    );
    if let Some(legend) = &rendered.legend {
        println!("  legend: {legend}");
    }
    println!("wrote {} and {}", png.display(), exr.display());
    Ok(())
}
