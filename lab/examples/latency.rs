//! Latency a user waits for: a one-shot frame against a kept renderer's frame, and an
//! inspector click on every committed scene.
//!
//! ```text
//! cargo run --release -p quadraster-lab --example latency [-- --frames K --clicks N --out FILE]
//! ```
//!
//! - **One-shot vs steady**: per scene (the default scene at 1920x1080, the 1080p
//!   glint plane of the goldens and the perf table's full-screen plane), K rounds (default 7) interleaved in one run: a kept
//!   `render::Renderer`'s `render_srgb8_into` (RGB8, after one warm-up frame), and the
//!   one-shot `render::render` + `resolve::to_rgb8` that a golden test pays
//!   (`render::render_srgb8` beside it, the one-shot 8-bit call). Medians, and their
//!   ratio to the steady frame; "first" is the process's first one-shot frame of the
//!   scene (before any process-wide cache holds its pool, target or textures).
//! - **Clicks**: for every `scenes/**/*.toml`, at its own size, a kept renderer (as
//!   `quadraster serve` keeps one) draws the colour frame once, then N clicks (default
//!   20) at pixels spread over the image (a 5x4 grid, jittered) each call
//!   `Renderer::inspect` (what the browser inspector's `/api/pixel` calls), timed around the call: median and max. Every click's
//!   final colour is checked bit for bit against the frame's pixel.
//!
//! `--scene PART` keeps the click scenes whose path holds PART; `--size WxH` clicks them
//! at that size instead of their own (the inspector's 640x480 floor for a WGSL scene:
//! step `latency-wgsl`); `--only oneshot|clicks`
//! runs one half; `--breakdown` prints a one-shot frame's stages taken apart (prepare,
//! first frame on a fresh renderer, `to_rgb8`, drop) beside the steady frame, and
//! writes nothing.
//!
//! Writes the markdown table to FILE (default `scenes/perf/charts/latency.md`), with
//! the machine's load average and thread count in its header.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use quadraster::raster::CullMode;
use quadraster::render::{self, PixelLayout, RenderOptions, Renderer};
use quadraster::resolve::to_rgb8;
use quadraster::scene::Scene;
use quadraster::target::Image;
use quadraster::views::Quantity;
use quadraster_lab::study::core_count;

/// `/proc/loadavg` as it reads (1, 5 and 15 minute loads, runnable/total tasks).
fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| format!("`{}`", s.trim()))
        .unwrap_or_else(|_| "unknown (no /proc/loadavg)".into())
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn time<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let t = Instant::now();
    let r = f();
    (r, ms(t.elapsed()))
}

fn load(path: &Path, size: Option<(u32, u32)>) -> Scene {
    let mut s = quadraster::scene::load(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    if let Some((w, h)) = size {
        s.width = w;
        s.height = h;
    }
    s
}

/// Every `.toml` under `dir`, sorted.
fn scene_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("directory entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            scene_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "toml") {
            out.push(p);
        }
    }
}

struct OneShotRow {
    scene: String,
    steady: f64,
    first: f64,
    oneshot: f64,
    oneshot8: f64,
}

fn one_shot_row(path: &Path, size: Option<(u32, u32)>, frames: usize) -> OneShotRow {
    let scene = load(path, size);
    let opts = RenderOptions::default();
    let n = scene.width as usize * scene.height as usize * 3;
    // The first one-shot frame of the scene in this process.
    let (first_img, first) = time(|| {
        let r = render::render(&scene, &opts).expect("render");
        to_rgb8(r.display(), r.encoding)
    });
    let mut renderer = Renderer::new(&scene).expect("prepare");
    let mut rgb = vec![0u8; n];
    renderer
        .render_srgb8_into(&opts, PixelLayout::Rgb8, &mut rgb)
        .expect("frame");
    assert_eq!(rgb, first_img.as_raw().as_slice(), "{}", path.display());
    let (mut steady, mut oneshot, mut oneshot8) = (vec![], vec![], vec![]);
    for _ in 0..frames {
        steady.push(
            time(|| {
                renderer
                    .render_srgb8_into(&opts, PixelLayout::Rgb8, &mut rgb)
                    .expect("frame")
            })
            .1,
        );
        let (img, t) = time(|| {
            let r = render::render(&scene, &opts).expect("render");
            to_rgb8(r.display(), r.encoding)
        });
        assert_eq!(rgb, img.as_raw().as_slice(), "{}", path.display());
        oneshot.push(t);
        let (bytes, t) =
            time(|| render::render_srgb8(&scene, &opts, PixelLayout::Rgb8).expect("render"));
        assert_eq!(rgb, bytes.0, "{}", path.display());
        oneshot8.push(t);
    }
    OneShotRow {
        scene: format!("{} {}x{}", path.display(), scene.width, scene.height),
        steady: median(&mut steady),
        first,
        oneshot: median(&mut oneshot),
        oneshot8: median(&mut oneshot8),
    }
}

struct ClickRow {
    scene: String,
    frame: f64,
    median: f64,
    max: f64,
}

fn click_row(path: &Path, size: Option<(u32, u32)>, clicks: usize) -> ClickRow {
    let scene = load(path, size);
    // WGSL scene materials compile through quadraster-wgsl, as `quadraster serve` does.
    let mut renderer =
        Renderer::with_shaders(&scene, &quadraster_wgsl::SceneShaders::default()).expect("prepare");
    let mut img = Image::new(1, 1, [0.0; 4]);
    let (_, frame) = time(|| {
        renderer
            .render_into(&RenderOptions::default(), &mut img)
            .expect("frame")
    });
    let (w, h) = (scene.width, scene.height);
    let (cols, rows) = (5u32, clicks.div_ceil(5) as u32);
    let mut times = Vec::with_capacity(clicks);
    for i in 0..clicks as u32 {
        let (c, r) = (i % cols, i / cols);
        // Cell centres, moved by a few pixels so the clicks fall on both quad parities.
        let x = ((2 * c + 1) * w / (2 * cols) + 3 * i) % w;
        let y = ((2 * r + 1) * h / (2 * rows) + 5 * i) % h;
        let (report, t) = time(|| {
            renderer
                .inspect(x, y, Quantity::UvX, CullMode::None, None)
                .expect("inspect")
        });
        let want = img.get(x, y);
        assert_eq!(
            report.final_color.map(f32::to_bits),
            want.map(f32::to_bits),
            "{} at ({x}, {y}): the click's colour differs from the frame's",
            path.display()
        );
        times.push(t);
    }
    let max = times.iter().copied().fold(0.0, f64::max);
    ClickRow {
        scene: format!("{} {w}x{h}", path.display()),
        frame,
        median: median(&mut times),
        max,
    }
}

/// Where a one-shot frame's time goes: each stage of `render::render` + `to_rgb8`
/// taken apart, against the steady frame.
fn breakdown(path: &Path, size: Option<(u32, u32)>, frames: usize) {
    let scene = load(path, size);
    let opts = RenderOptions::default();
    let n = scene.width as usize * scene.height as usize * 3;
    let mut rgb = vec![0u8; n];
    let mut kept = Renderer::new(&scene).expect("prepare");
    kept.render_srgb8_into(&opts, PixelLayout::Rgb8, &mut rgb)
        .expect("frame");
    let mut t = [const { Vec::new() }; 6];
    for _ in 0..frames {
        t[0].push(
            time(|| {
                kept.render_srgb8_into(&opts, PixelLayout::Rgb8, &mut rgb)
                    .expect("frame")
            })
            .1,
        );
        let (mut r, tp) = time(|| Renderer::new(&scene).expect("prepare"));
        t[1].push(tp);
        let (img, tf) = time(|| r.render(&opts).expect("frame"));
        t[2].push(tf);
        t[3].push(time(|| to_rgb8(img.display(), img.encoding)).1);
        t[4].push(time(|| r.render(&opts).expect("frame")).1);
        t[5].push(time(|| drop((r, img))).1);
    }
    let names = [
        "steady srgb8",
        "Renderer::new",
        "first render()",
        "to_rgb8",
        "second render()",
        "drop",
    ];
    for (name, v) in names.iter().zip(t.iter_mut()) {
        eprintln!("{}: {name} {:.2} ms", path.display(), median(v));
    }
}

fn main() {
    if std::env::args().any(|a| a == "--breakdown") {
        breakdown(Path::new("scenes/default.toml"), Some((1920, 1080)), 7);
        breakdown(Path::new("scenes/glints/fullscreen.toml"), None, 7);
        return;
    }
    let mut frames = 7usize;
    let mut clicks = 20usize;
    let mut out = PathBuf::from("scenes/perf/charts/latency.md");
    let mut only = None;
    let mut scene_filter: Option<String> = None;
    let mut click_size: Option<(u32, u32)> = None;
    let command: Vec<String> = std::env::args().skip(1).collect();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = |name: &str| {
            args.next()
                .unwrap_or_else(|| panic!("{name} needs a value"))
        };
        match a.as_str() {
            "--frames" => frames = value("--frames").parse().expect("--frames: a count"),
            "--clicks" => clicks = value("--clicks").parse().expect("--clicks: a count"),
            "--out" => out = value("--out").into(),
            "--only" => only = Some(value("--only")),
            "--scene" => scene_filter = Some(value("--scene")),
            "--size" => {
                let v = value("--size");
                let (w, h) = v
                    .split_once('x')
                    .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
                    .filter(|&(w, h): &(u32, u32)| w > 0 && h > 0)
                    .unwrap_or_else(|| panic!("--size: WxH, got {v:?}"));
                click_size = Some((w, h));
            }
            _ => panic!("unknown argument {a} (--frames K, --clicks N, --out FILE, --only oneshot|clicks, --scene PART, --size WxH)"),
        }
    }
    assert!(
        frames > 0 && clicks > 0,
        "--frames and --clicks must be positive"
    );
    let mut md = String::new();
    md.push_str(&format!(
        "# Latency: one-shot frames and inspector clicks\n\n\
         `cargo run --release -p quadraster-lab --example latency -- {}` \
         (a step of `scenes/regenerate.sh`); {} threads (rayon's default pool), load average at the start: {}.\n\n",
        command.join(" "),
        core_count(),
        loadavg()
    ));
    if only.as_deref() != Some("clicks") {
        md.push_str(&format!(
            "## One-shot vs steady (RGB8 frame, median of {frames}, ms)\n\n\
             | scene | kept Renderer | one-shot render + to_rgb8 | ratio | render_srgb8 | ratio | first one-shot |\n\
             |---|---|---|---|---|---|---|\n"
        ));
        let rows = [
            ("scenes/default.toml", Some((1920, 1080))),
            ("scenes/glints/fullscreen.toml", None),
            ("scenes/perf/fullscreen.toml", None),
        ];
        for (p, size) in rows {
            let r = one_shot_row(Path::new(p), size, frames);
            let line = format!(
                "| {} | {:.1} | {:.1} | {:.2} | {:.1} | {:.2} | {:.1} |\n",
                r.scene,
                r.steady,
                r.oneshot,
                r.oneshot / r.steady,
                r.oneshot8,
                r.oneshot8 / r.steady,
                r.first
            );
            eprint!("{line}");
            md.push_str(&line);
        }
        md.push('\n');
    }
    if only.as_deref() != Some("oneshot") {
        md.push_str(&format!(
            "## Inspector clicks ({}, {clicks} clicks, ms)\n\n\
             The frame column is the kept renderer's first colour frame (textures decoded, \
             target allocated), for scale.\n\n\
             | scene | frame | click median | click max |\n|---|---|---|---|\n",
            match (&scene_filter, click_size) {
                (None, None) => "every committed scene at its own size".to_string(),
                (f, size) => format!(
                    "the committed scenes{}, at {}",
                    f.as_ref()
                        .map_or(String::new(), |f| format!(" whose path holds `{f}`")),
                    size.map_or("their own sizes".to_string(), |(w, h)| format!("{w}x{h}"))
                ),
            }
        ));
        let mut files = Vec::new();
        scene_files(Path::new("scenes"), &mut files);
        if let Some(f) = &scene_filter {
            files.retain(|p| p.to_string_lossy().contains(f.as_str()));
        }
        let mut worst: f64 = 0.0;
        for p in &files {
            let r = click_row(p, click_size, clicks);
            worst = worst.max(r.max);
            let line = format!(
                "| {} | {:.1} | {:.2} | {:.2} |\n",
                r.scene, r.frame, r.median, r.max
            );
            eprint!("{line}");
            md.push_str(&line);
        }
        md.push_str(&format!(
            "\nSlowest click over {} scenes: {worst:.2} ms.\n",
            files.len()
        ));
    }
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).expect("create the output directory");
    }
    std::fs::write(&out, &md).unwrap_or_else(|e| panic!("{}: {e}", out.display()));
    eprintln!("wrote {}", out.display());
}
