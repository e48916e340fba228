//! Kept-renderer 8-bit frames of one scene, for profilers: one untimed frame, then
//! `--frames N` timed ones, on `--threads T` (1 by default, so a profile reads as one
//! thread's instructions).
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
    while let Some(a) = args.next() {
        let mut value = |name: &str| -> Result<usize, String> {
            args.next()
                .and_then(|v| v.parse().ok())
                .ok_or(format!("{name}: give a whole number"))
        };
        match a.as_str() {
            "--frames" => frames = value("--frames")?,
            "--threads" => threads = value("--threads")?,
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
