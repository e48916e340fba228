//! `crosscheck SCENE [--out DIR] [--width W --height H]`: quadraster against wgpu, as a table.
//! `crosscheck bench [--table] [SCENE...] [--width W --height H --iterations N --out DIR]`:
//! frame times of both, quadraster's stage breakdown and peak heap (`perf.rs`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Parser;
use image::{Rgb, RgbImage};
use quadraster::resolve::tone_map_8bit;

use crosscheck::gpu::GpuContext;
use crosscheck::Rendered;

mod perf;

/// Counts heap bytes so the bench can report quadraster's peak (`perf::HeapMark`).
#[global_allocator]
static HEAP: perf::CountingAlloc = perf::CountingAlloc;

#[derive(Parser)]
#[command(
    name = "crosscheck",
    about = "Compare quadraster with wgpu on a scene (or `crosscheck bench SCENE...`)"
)]
struct CheckArgs {
    /// Scene file (.toml or .obj), or `fill-rule` for the built-in edge-on-centre scene.
    scene: PathBuf,
    /// Write side-by-side (quadraster | wgpu) and amplified difference PNGs here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override the scene's width.
    #[arg(long)]
    width: Option<u32>,
    /// Override the scene's height.
    #[arg(long)]
    height: Option<u32>,
}

#[derive(Parser)]
#[command(
    name = "crosscheck bench",
    about = "Frame time of quadraster against wgpu, stage breakdown and peak heap (see perf.rs)"
)]
struct BenchArgs {
    /// Scene files (with --table: added after the table's).
    scenes: Vec<PathBuf>,
    /// The twelve scenes of the talk's table (scenes/perf/*.toml, in its order; the
    /// full-screen pass without and with glints), issue 25's two (k16_plane,
    /// dress_k16), then the top-level scenes (scenes/*.toml); and the inspector
    /// clicks on every committed scene (--clicks).
    #[arg(long)]
    table: bool,
    #[arg(long, default_value_t = 1920)]
    width: u32,
    #[arg(long, default_value_t = 1080)]
    height: u32,
    /// Rounds, each timing every side once, after a warm-up; medians are reported.
    #[arg(long, default_value_t = 3)]
    iterations: usize,
    /// Write perf.md and perf.csv here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// With --table: inspector clicks per committed scene (scenes/**/*.toml, each at
    /// its own size) for the slowest-click criterion; 0 skips them.
    #[arg(long, default_value_t = 10)]
    clicks: usize,
}

/// The top-level scenes, after the talk's table in `--table`.
const TOP_LEVEL: [&str; 4] = ["default", "checker_plane", "spheres", "teapot"];

/// The talk's table (GTX 980, 1080p, anisotropy 16x), each scene isotropic then grazing;
/// then issue 25's one-light Kaplanyan 2016 plane and 100k-triangle mesh.
const TABLE: [&str; 14] = [
    "fullscreen",
    "fullscreen_grazing",
    "fullscreen_glints",
    "fullscreen_glints_grazing",
    "snow",
    "snow_grazing",
    "dress",
    "dress_grazing",
    "car_grooves",
    "car_grooves_grazing",
    "sponza",
    "sponza_grazing",
    "k16_plane",
    "dress_k16",
];

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    if let Some(w) = quadraster::simd::level_request_warning() {
        eprintln!("warning: {w}");
    }
    let result = if args.get(1).map(String::as_str) == Some("bench") {
        let rest = std::iter::once(args[0].clone()).chain(args[2..].iter().cloned());
        bench(BenchArgs::parse_from(rest))
    } else {
        check(CheckArgs::parse())
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn gpu() -> Result<GpuContext, String> {
    GpuContext::new().map_err(|e| e.to_string())
}

fn check(args: CheckArgs) -> Result<ExitCode, String> {
    let gpu = gpu()?;
    let (report, rendered) = crosscheck::check_scene(&gpu, &args.scene, args.width, args.height)?;
    println!("{report}");
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        write_images(dir, &rendered)?;
        println!("images written to {}", dir.display());
    }
    Ok(if report.failures().is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}

/// A per-pixel picture of one side.
type Paint<'a> = dyn Fn(&[Vec<[f32; 4]>], usize) -> [f32; 3] + 'a;

fn to_rgb8(v: [f32; 3]) -> Rgb<u8> {
    Rgb(v.map(|c| (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8))
}

/// Quadraster on the left, wgpu on the right, a 2-pixel grey bar between.
fn side_by_side(r: &Rendered, paint: &Paint) -> RgbImage {
    let (w, h) = (r.frame.width, r.frame.height);
    let mut img = RgbImage::from_pixel(2 * w + 2, h, Rgb([128, 128, 128]));
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            img.put_pixel(x, y, to_rgb8(paint(&r.quadraster, i)));
            img.put_pixel(w + 2 + x, y, to_rgb8(paint(&r.wgpu, i)));
        }
    }
    img
}

/// |quadraster - wgpu| over `channels` of `mode`, scaled so the largest is white;
/// returns the image and that largest difference.
fn difference(r: &Rendered, mode: usize, channels: &[usize]) -> (RgbImage, f32) {
    let (w, h) = (r.frame.width, r.frame.height);
    let d: Vec<f32> = (0..(w * h) as usize)
        .map(|i| {
            let (a, b) = (r.quadraster[mode][i], r.wgpu[mode][i]);
            let both = r.quadraster[0][i][0] == 1.0 && r.wgpu[0][i][0] == 1.0;
            if !both {
                return 0.0;
            }
            channels
                .iter()
                .map(|&c| (a[c] - b[c]).abs())
                .fold(0.0, f32::max)
        })
        .collect();
    let max = d
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f32::max);
    let gain = if max > 0.0 { 1.0 / max } else { 0.0 };
    let img = RgbImage::from_fn(w, h, |x, y| {
        let v = d[(y * w + x) as usize];
        to_rgb8([(v * gain).min(1.0); 3])
    });
    (img, max)
}

/// Magnitude for false colours: the 99th percentile, so a few grazing pixels do not
/// wash the picture out.
fn robust_scale(r: &Rendered, mode: usize, channels: &[usize]) -> f32 {
    let mut v: Vec<f32> = (0..r.quadraster[mode].len())
        .filter(|&i| r.quadraster[0][i][0] == 1.0)
        .flat_map(|i| {
            channels
                .iter()
                .map(move |&c| r.quadraster[mode][i][c].abs())
        })
        .filter(|x| x.is_finite())
        .collect();
    if v.is_empty() {
        return 1.0;
    }
    v.sort_by(f32::total_cmp);
    let s = v[(v.len() - 1) * 99 / 100];
    if s > 0.0 {
        s
    } else {
        1.0
    }
}

fn write_images(dir: &Path, r: &Rendered) -> Result<(), String> {
    let save = |name: &str, img: &RgbImage| {
        let p = dir.join(name);
        img.save(&p).map_err(|e| format!("{}: {e}", p.display()))
    };
    // Coverage: white covered; the difference marks quadraster-only red, wgpu-only green.
    save("coverage.png", &side_by_side(r, &|m, i| [m[0][i][0]; 3]))?;
    let (w, h) = (r.frame.width, r.frame.height);
    let cov = RgbImage::from_fn(w, h, |x, y| {
        let i = (y * w + x) as usize;
        match (r.quadraster[0][i][0] == 1.0, r.wgpu[0][i][0] == 1.0) {
            (true, true) => Rgb([60, 60, 60]),
            (true, false) => Rgb([255, 0, 0]),
            (false, true) => Rgb([0, 255, 0]),
            _ => Rgb([0, 0, 0]),
        }
    });
    save("coverage_diff.png", &cov)?;

    save(
        "uv.png",
        &side_by_side(r, &|m, i| {
            let [u, v, ..] = m[1][i];
            [u - u.floor(), v - v.floor(), 0.0]
        }),
    )?;
    let mut gains = Vec::new();
    let (img, max) = difference(r, 1, &[0, 1]);
    save("uv_diff.png", &img)?;
    gains.push(("uv", max));

    // Signed false colours: red positive, blue negative, white zero.
    let derivs: [(&str, usize, &[usize]); 6] = [
        ("ddx_uv", 1, &[2, 3]),
        ("ddy_uv", 2, &[0, 1]),
        ("ddx_normal", 4, &[0, 1, 2]),
        ("ddy_normal", 5, &[0, 1, 2]),
        ("ddx_hpp", 6, &[2, 3]),
        ("ddy_hpp", 7, &[0, 1]),
    ];
    for (name, mode, ch) in derivs {
        let s = robust_scale(r, mode, ch);
        let first = ch[0];
        save(
            &format!("{name}.png"),
            &side_by_side(r, &|m, i| {
                if m[0][i][0] != 1.0 {
                    return [0.0; 3];
                }
                let t = (m[mode][i][first] / s).clamp(-1.0, 1.0);
                if t >= 0.0 {
                    [1.0, 1.0 - t, 1.0 - t]
                } else {
                    [1.0 + t, 1.0 + t, 1.0]
                }
            }),
        )?;
        let (img, max) = difference(r, mode, ch);
        save(&format!("{name}_diff.png"), &img)?;
        gains.push((name, max));
    }

    let tone = |v: f32| tone_map_8bit(v, 1.0) as f32 / 255.0;
    save(
        "colour.png",
        &side_by_side(r, &|m, i| {
            let c = m[8][i];
            [tone(c[0]), tone(c[1]), tone(c[2])]
        }),
    )?;
    let (img, max) = difference(r, 8, &[0, 1, 2]);
    save("colour_diff.png", &img)?;
    gains.push(("colour", max));

    let mut legend = String::from(
        "Side-by-side: quadraster | wgpu. *_diff.png: |quadraster - wgpu| over pixels \
         covered in both, white = the largest difference:\n",
    );
    for (name, max) in gains {
        legend.push_str(&format!("{name}: white = {max:.3e}\n"));
    }
    legend.push_str(
        "First channel of each derivative in false colour (red +, blue -, 99th percentile).\n",
    );
    std::fs::write(dir.join("README.txt"), &legend).map_err(|e| e.to_string())?;
    print!("{legend}");
    Ok(())
}

/// The CPU's model name from /proc/cpuinfo, for the header.
fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

fn bench(args: BenchArgs) -> Result<ExitCode, String> {
    let mut scenes: Vec<PathBuf> = Vec::new();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
    // Shown relative to the working directory where it is inside it.
    let root = match (root.canonicalize(), std::env::current_dir()) {
        (Ok(d), Ok(cwd)) => d.strip_prefix(&cwd).map(Path::to_path_buf).unwrap_or(d),
        _ => root,
    };
    if args.table {
        scenes.extend(
            TABLE
                .iter()
                .map(|s| root.join("perf").join(format!("{s}.toml"))),
        );
        scenes.extend(TOP_LEVEL.iter().map(|s| root.join(format!("{s}.toml"))));
    }
    scenes.extend(args.scenes.iter().cloned());
    if scenes.is_empty() {
        return Err("bench: give scene files or --table".into());
    }
    if !perf::counting_installed() {
        return Err("bench: the counting allocator is not installed".into());
    }
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let gpu = gpu()?;
    let opts = perf::BenchOptions {
        width: args.width,
        height: args.height,
        rounds: args.iterations.max(1),
    };
    // rayon's default pool: RAYON_NUM_THREADS, else one thread per logical core.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .filter(|&n| n > 0)
        .unwrap_or(cores);
    let load = std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|l| l.split_whitespace().next().map(str::to_string))
        .unwrap_or_else(|| "?".into());
    let header = format!(
        "{}x{}, median of {} interleaved rounds after a warm-up; {} ({} logical cores, load \
         average {load} at the start); quadraster on {threads} rayon threads, SIMD level {}; \
         wgpu adapter: {} (LP_NUM_THREADS={}). quadraster: a kept `Renderer`, timed around \
         `render_srgb8_into` (RGBA8) and `render_into` (float image); peer: `fs_peer` \
         specialised per material, draw + full readback of an rgba8unorm-srgb / rgba32float \
         target. Base-colour textures off on both sides; peak MB = the scene's meshes + what \
         the renderer keeps + a frame's peak heap above that. Ratio below 1: quadraster faster.",
        opts.width,
        opts.height,
        opts.rounds,
        cpu_model(),
        cores,
        quadraster::simd::level().name(),
        gpu.adapter_info(),
        std::env::var("LP_NUM_THREADS").unwrap_or_else(|_| "unset".into()),
    );
    println!("{header}\n");
    let mut rows = Vec::new();
    for path in &scenes {
        let r = perf::bench_scene(&gpu, path, &opts)?;
        println!(
            "{} ({}): {} triangles; 8-bit: quadraster {:.1} ms, peer {:.1} ms, ratio {:.2}; \
             float: quadraster {:.1} ms, peer {:.1} ms, ratio {:.2}; {} faults/frame, peak {:.0} MB{}",
            r.name,
            r.view,
            r.triangles,
            r.q8_ms,
            r.peer8_ms,
            r.ratio8(),
            r.qf_ms,
            r.peerf_ms,
            r.ratio_float(),
            r.minor_faults,
            r.peak_mb(),
            r.not_same
                .as_ref()
                .map_or(String::new(), |w| format!(" (not the same work: {w})"))
        );
        rows.push(r);
    }
    let mut clicks = Vec::new();
    if args.table && args.clicks > 0 {
        for p in perf::scene_files(&root)? {
            let c = perf::click_latency(&p, args.clicks)?;
            println!(
                "click {} {}x{}: median {:.2} ms, max {:.2} ms",
                c.path.display(),
                c.width,
                c.height,
                c.median_ms,
                c.max_ms
            );
            clicks.push(c);
        }
    }
    let md = perf::markdown(&rows, &clicks, &header);
    println!("\n{md}");
    if let Some(dir) = &args.out {
        perf::write_atomically(&dir.join("perf.md"), &md)?;
        perf::write_atomically(&dir.join("perf.csv"), &perf::csv(&rows))?;
        println!("wrote {} and perf.csv", dir.join("perf.md").display());
    }
    let not_lean: Vec<String> = rows
        .iter()
        .filter_map(|r| {
            r.leanness()
                .filter(|&l| l > 1.2)
                .map(|l| format!("{} ({}): {l:.2}x", r.name, r.view))
        })
        .collect();
    if !not_lean.is_empty() {
        eprintln!(
            "the peer is not lean: more than 1.2x the minimal shader on {}",
            not_lean.join(", ")
        );
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}
