//! Kept-renderer 8-bit frames of one scene, for profilers: one untimed frame, then
//! `--frames N` timed ones, on `--threads T` (1 by default, so a profile reads as one
//! thread's instructions). With `--one-shot`, each timed frame is the one-shot
//! `render::render` + `resolve::to_rgb8` instead (what a golden test or a CLI render
//! pays), after a kept-renderer frame timed the same way for comparison.
//!
//! ```text
//! cargo build --release --example frame_profile
//! valgrind --tool=callgrind target/release/examples/frame_profile scenes/perf/fullscreen.toml --frames 1
//! ```

use std::time::Instant;

use quadraster::render::{PixelLayout, RenderOptions, Renderer};

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let mut path = None;
    let (mut frames, mut threads) = (3usize, 1usize);
    let mut one_shot = false;
    while let Some(a) = args.next() {
        let mut value = |name: &str| -> Result<usize, String> {
            args.next()
                .and_then(|v| v.parse().ok())
                .ok_or(format!("{name}: give a whole number"))
        };
        match a.as_str() {
            "--frames" => frames = value("--frames")?,
            "--threads" => threads = value("--threads")?,
            "--one-shot" => one_shot = true,
            _ => path = Some(a),
        }
    }
    let path = path.ok_or("give a scene file")?;
    let scene = quadraster::scene::load(std::path::Path::new(&path)).map_err(|e| e.to_string())?;
    let mut renderer = Renderer::new(&scene).map_err(|e| e.to_string())?;
    let mut o = RenderOptions::default();
    o.frame.threads = Some(threads);
    let mut rgba = vec![0u8; scene.width as usize * scene.height as usize * 4];
    let mut frame = |r: &mut Renderer| {
        r.render_srgb8_into(&o, PixelLayout::Rgba8, &mut rgba)
            .map_err(|e| e.to_string())
    };
    frame(&mut renderer)?;
    if one_shot {
        use quadraster::resolve::{to_rgb8, Encoding};
        let e = |e: quadraster::Error| e.to_string();
        std::hint::black_box(to_rgb8(
            &quadraster::render::render(&scene, &o).map_err(e)?.data,
            Encoding::Radiance { exposure: 1.0 },
        ));
        for _ in 0..frames {
            let t = Instant::now();
            frame(&mut renderer)?;
            let kept = t.elapsed();
            let t = Instant::now();
            let r = quadraster::render::render(&scene, &o).map_err(e)?;
            std::hint::black_box(to_rgb8(&r.data, Encoding::Radiance { exposure: 1.0 }));
            let shot = t.elapsed();
            println!(
                "kept {:.1} ms, one-shot {:.1} ms: {:.2}",
                kept.as_secs_f64() * 1e3,
                shot.as_secs_f64() * 1e3,
                shot.as_secs_f64() / kept.as_secs_f64()
            );
        }
        return Ok(());
    }
    for _ in 0..frames {
        let t = Instant::now();
        let s = frame(&mut renderer)?;
        println!(
            "{:.1} ms (raster+shade {:.1} ms, {} quads)",
            t.elapsed().as_secs_f64() * 1e3,
            s.time_raster_shade.as_secs_f64() * 1e3,
            s.quads.quads_shaded
        );
    }
    Ok(())
}
