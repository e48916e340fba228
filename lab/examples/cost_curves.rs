//! Cost curves: how a frame's time grows with triangles, pixels and threads, stage by
//! stage, so it shows where the cost grows faster than the work.
//!
//! ```text
//! cargo run --release -p quadraster-lab --example cost_curves [-- --frames K --out DIR]
//! ```
//!
//! The scene is a square grid of `2 s^2` triangles (the plane shape, `s` segments a
//! side) seen from above at a slight tilt, covering the same part of the screen at
//! every tessellation (about 26% of a 16:9 frame: the live lanes of `cost_curves.csv`), standard material (GGX alpha 0.25,
//! no filter: the original path), one point and one directional light.
//! - **triangles**: 1k, 4k, 16k, 64k, 256k, 1M at 1920x1080, so the pixels shaded stay
//!   fixed and the triangles shrink from ~580 to ~0.6 pixels each;
//! - **resolution**: the 64k grid at 1280x720, 1920x1080, 2560x1440 and 3840x2160;
//! - **threads**: the 64k grid at 1920x1080 on rayon pools of 1 and 2 threads
//!   (and one a core where there are more; `ThreadPool::install`; the image is the
//!   same on each, as `render` promises). The other sweeps use one thread a core.
//!
//! Each point is one warm-up frame, then K (default 3) rounds, each timing the frame
//! with the material and the same draws with a constant shader; medians. The frame is
//! what a host calls: a kept `render::Renderer`'s `render_srgb8_into` (RGB8), timed
//! around the call; its first frame is checked byte for byte against the tone map of
//! `render::render`. Stages are `DrawStats`' (vertex, setup = clip + setup, binning,
//! raster + shade) and "resolve", the frame less those (the clear and the fused tone
//! map); raster only is
//! raster + shade of the constant shader (coverage, quads, depth, writes), shading the
//! difference (varying interpolation and the material on every lane, helpers too).
//!
//! Two helpers for the roofline of the full-screen pass (README, "Performance"):
//! `--frame SCENE --size WxH --shader standard|constant` loads the scene and draws one
//! frame on one thread (run it under `valgrind --tool=callgrind` twice: the difference
//! of the two instruction counts over the lanes shaded is the shader's instructions a
//! lane), and `--bandwidth` times a 256 MiB copy on 1 and 2 threads (GB/s).
//!
//! Writes `DIR/cost_curves.csv` (every stage and count of every point) and one chart
//! per sweep with `quadraster_lab::chart` (`cost_triangles`, `cost_resolution`,
//! `cost_threads`: `.csv`, `.svg`, `.png`), default DIR `scenes/perf/charts`. The
//! charts put the work on the x axis and milliseconds on the y axis (the chart
//! module's time and error fields); its Pareto ring marks the cheapest point and means
//! nothing more here.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use quadraster::quad::{Quad, F4, V4};
use quadraster::raster::{DrawBuffers, DrawOptions, DrawStats, PipelineState};
use quadraster::render::{self, PixelLayout, PreparedScene, RenderOptions, Renderer};
use quadraster::resolve;
use quadraster::scene::Scene;
use quadraster::target::Target;
use quadraster_lab::chart::{Chart, ChartPoint};
use quadraster_lab::study::{core_count, load_average};

/// Grid segments a side for ~1k, 4k, 16k, 64k, 256k and 1M triangles (2 s^2).
const SEGMENTS: [u32; 6] = [23, 45, 91, 181, 362, 724];
/// The fixed grid of the resolution and thread sweeps: 65522 triangles.
const FIXED_SEGMENTS: u32 = 181;
const RESOLUTIONS: [(u32, u32); 4] = [(1280, 720), (1920, 1080), (2560, 1440), (3840, 2160)];

fn scene_text(segments: u32, width: u32, height: u32) -> String {
    format!(
        r#"
width = {width}
height = {height}
background = [0.1, 0.1, 0.12]
ambient = [0.04, 0.04, 0.05]

[camera]
eye = [0.3, 3.0, 0.8]
target = [0.0, 0.0, 0.0]
fov_y_degrees = 50
near = 0.1
far = 20

[[lights]]
kind = "point"
position = [0.6, 1.2, 0.5]
intensity = 3

[[lights]]
kind = "directional"
direction = [0.3, -1.0, 0.2]
intensity = 1.5

[[materials]]
name = "standard"
base_color = [0.7, 0.5, 0.35]
roughness = 0.25

[[objects]]
shape = "plane"
size = 2.0
segments = {segments}
material = "standard"
"#
    )
}

fn grid(segments: u32, width: u32, height: u32) -> Result<Scene, quadraster::Error> {
    let here =
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("scenes/perf/cost_curves.toml");
    Ok(Scene::from_toml_str(
        &scene_text(segments, width, height),
        &here,
    )?)
}

/// The constant-shader draws of a frame, into a kept target and buffers.
fn constant_frame(
    ctx: &PreparedScene<'_>,
    target: &mut Target,
    buffers: &mut DrawBuffers,
) -> Result<DrawStats, quadraster::Error> {
    let bg = ctx.scene.background;
    target.clear([bg.x, bg.y, bg.z, 1.0]);
    let flat = |_: &Quad| V4::new(F4::ONE, F4::ONE, F4::ONE, F4::ONE);
    render::draw_scene(
        ctx,
        target,
        &PipelineState::default(),
        |_| flat,
        DrawOptions {
            buffers: Some(buffers),
            progress: None,
        },
    )
}

fn median(mut v: Vec<Duration>) -> f64 {
    v.sort();
    v[v.len() / 2].as_secs_f64() * 1e3
}

/// One measured configuration.
struct Point {
    sweep: &'static str,
    triangles: usize,
    width: u32,
    height: u32,
    threads: usize,
    frame_ms: f64,
    vertex_ms: f64,
    setup_ms: f64,
    binning_ms: f64,
    raster_only_ms: f64,
    raster_shade_ms: f64,
    resolve_ms: f64,
    stats: DrawStats,
}

impl Point {
    fn shading_ms(&self) -> f64 {
        self.raster_shade_ms - self.raster_only_ms
    }
    /// (group, ms) of every stage and of the frame, for the charts.
    fn stages(&self) -> [(&'static str, f64); 7] {
        [
            ("frame", self.frame_ms),
            ("vertex", self.vertex_ms),
            ("clip + setup", self.setup_ms),
            ("binning", self.binning_ms),
            ("raster only", self.raster_only_ms),
            ("shading", self.shading_ms()),
            ("resolve", self.resolve_ms),
        ]
    }
}

fn measure(
    sweep: &'static str,
    scene: &Scene,
    threads: usize,
    frames: usize,
) -> Result<Point, Box<dyn std::error::Error>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    pool.install(|| -> Result<Point, String> {
        // The renderer a host keeps; warm-up, and the check that its 8-bit frame is the
        // tone map of render::render's.
        let err = |e: quadraster::Error| e.to_string();
        let o = RenderOptions::default();
        let want = resolve::to_rgb8(
            &render::render(scene, &o).map_err(err)?.data,
            resolve::Encoding::Radiance { exposure: 1.0 },
        );
        let mut renderer = Renderer::new(scene).map_err(err)?;
        let mut rgb = vec![0u8; scene.width as usize * scene.height as usize * 3];
        let mut stats = renderer
            .render_srgb8_into(&o, PixelLayout::Rgb8, &mut rgb)
            .map_err(err)?;
        if rgb != want.as_raw()[..] {
            return Err("the timed frame differs from render::render's".into());
        }
        let ctx = PreparedScene::new(scene).map_err(err)?;
        let mut target = Target::new(scene.width, scene.height, [0.0; 4]);
        let mut buffers = DrawBuffers::default();
        constant_frame(&ctx, &mut target, &mut buffers).map_err(err)?;
        let mut t: [Vec<Duration>; 7] = Default::default();
        for round in 0..frames {
            for k in 0..2 {
                if (round + k) % 2 == 1 {
                    let s = constant_frame(&ctx, &mut target, &mut buffers).map_err(err)?;
                    t[6].push(s.time_raster_shade);
                    continue;
                }
                let start = Instant::now();
                let s = renderer
                    .render_srgb8_into(&o, PixelLayout::Rgb8, &mut rgb)
                    .map_err(err)?;
                let total = start.elapsed();
                std::hint::black_box(&rgb);
                t[0].push(total);
                t[1].push(s.time_vertex);
                t[2].push(s.time_setup);
                t[3].push(s.time_binning);
                t[4].push(s.time_raster_shade);
                t[5].push(total.saturating_sub(
                    s.time_vertex + s.time_setup + s.time_binning + s.time_raster_shade,
                ));
                stats = s;
            }
        }
        let [frame_ms, vertex_ms, setup_ms, binning_ms, raster_shade_ms, resolve_ms, raster_only_ms] =
            t.map(median);
        Ok(Point {
            sweep,
            triangles: scene.objects.iter().map(|o| o.mesh.triangle_count()).sum(),
            width: scene.width,
            height: scene.height,
            threads,
            frame_ms,
            vertex_ms,
            setup_ms,
            binning_ms,
            raster_only_ms,
            raster_shade_ms,
            resolve_ms,
            stats,
        })
    })
    .map_err(Into::into)
}

fn csv(points: &[Point]) -> String {
    let mut out = String::from(
        "sweep,triangles,width,height,threads,frame_ms,vertex_ms,setup_ms,binning_ms,\
         raster_only_ms,shading_ms,resolve_ms,triangles_setup,bin_entries,quads_shaded,\
         live_lanes,helper_lanes,quads_depth_culled\n",
    );
    for p in points {
        let q = p.stats.quads;
        out.push_str(&format!(
            "{},{},{},{},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{},{},{},{},{},{}\n",
            p.sweep,
            p.triangles,
            p.width,
            p.height,
            p.threads,
            p.frame_ms,
            p.vertex_ms,
            p.setup_ms,
            p.binning_ms,
            p.raster_only_ms,
            p.shading_ms(),
            p.resolve_ms,
            p.stats.triangles_setup,
            p.stats.bin_entries,
            q.quads_shaded,
            q.live_lanes,
            q.helper_lanes,
            q.quads_depth_culled,
        ));
    }
    out
}

/// A chart of one sweep: x = the work `x(p)`, y = ms, one group per stage.
fn chart(
    points: &[&Point],
    title: &str,
    x_label: &str,
    x: impl Fn(&Point) -> f64,
    label: impl Fn(&Point) -> String,
    log: bool,
    footnote: &str,
) -> Chart {
    let mut c = Chart::new(title);
    c.x_label = x_label.into();
    c.y_label = "ms per frame (median)".into();
    c.log_x = log;
    c.log_y = true;
    c.footnote = footnote.into();
    for p in points {
        for (group, ms) in p.stages() {
            // Labels only on the frame line, so the others stay readable.
            let l = if group == "frame" {
                label(p)
            } else {
                String::new()
            };
            c.points.push(ChartPoint::new(l, group, x(p), ms));
        }
    }
    c
}

fn write_atomically(path: &Path, text: &str) -> Result<(), Box<dyn std::error::Error>> {
    quadraster::atomic_write::write_bytes(path, text.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()).into())
}

/// `--frame`: one frame of `path` at `size` on one thread, with the material's shader or
/// the constant one; prints what it drew.
fn one_frame(path: &Path, size: &str, shader: &str) -> Result<(), Box<dyn std::error::Error>> {
    let (w, h) = size
        .split_once('x')
        .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
        .ok_or(format!("--size {size}: expected WxH"))?;
    let constant = match shader {
        "standard" => false,
        "constant" => true,
        _ => return Err(format!("--shader {shader}: expected standard or constant").into()),
    };
    let mut scene = quadraster::scene::load(path)?;
    scene.width = w;
    scene.height = h;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let (stats, total) = pool.install(|| -> Result<(DrawStats, Duration), quadraster::Error> {
        let start = Instant::now();
        let stats = if constant {
            let ctx = PreparedScene::new(&scene)?;
            let mut target = Target::new(w, h, [0.0; 4]);
            constant_frame(&ctx, &mut target, &mut DrawBuffers::default())?
        } else {
            let mut rgb = vec![0u8; w as usize * h as usize * 3];
            Renderer::new(&scene)?.render_srgb8_into(
                &RenderOptions::default(),
                PixelLayout::Rgb8,
                &mut rgb,
            )?
        };
        Ok((stats, start.elapsed()))
    })?;
    let q = stats.quads;
    println!(
        "{} at {w}x{h}, {shader} shader, 1 thread: {} quads, {} live + {} helper lanes, \
         frame {:.3} ms, raster+shade {:.3} ms",
        path.display(),
        q.quads_shaded,
        q.live_lanes,
        q.helper_lanes,
        total.as_secs_f64() * 1e3,
        stats.time_raster_shade.as_secs_f64() * 1e3
    );
    Ok(())
}

/// `--bandwidth`: copy bandwidth (bytes read + written a second) on 1 and 2 threads,
/// the best of 5 copies of 256 MiB.
fn bandwidth() -> Result<(), Box<dyn std::error::Error>> {
    use rayon::prelude::*;
    let n = 256 << 20;
    let src = vec![1u8; n];
    let mut dst = vec![0u8; n];
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        let best = (0..5)
            .map(|_| {
                let t = Instant::now();
                pool.install(|| {
                    dst.par_chunks_mut(n / threads)
                        .zip(src.par_chunks(n / threads))
                        .for_each(|(d, s)| d.copy_from_slice(s))
                });
                std::hint::black_box(&dst);
                t.elapsed()
            })
            .min()
            .unwrap_or_default();
        println!(
            "copy bandwidth, {threads} thread{}: {:.1} GB/s (read + write, best of 5 x 256 MiB)",
            if threads > 1 { "s" } else { "" },
            2.0 * n as f64 / best.as_secs_f64() / 1e9
        );
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--bandwidth") {
        return bandwidth();
    }
    if args.first().map(String::as_str) == Some("--frame") {
        let get = |k: &str| {
            args.iter()
                .position(|a| a == k)
                .and_then(|i| args.get(i + 1))
                .ok_or(format!("--frame needs {k}"))
        };
        return one_frame(Path::new(get("--frame")?), get("--size")?, get("--shader")?);
    }
    let mut frames = 3usize;
    let mut out =
        PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("scenes/perf/charts");
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        let mut val = || it.next().ok_or(format!("{k} needs a value"));
        match k.as_str() {
            "--frames" => frames = val()?.parse().map_err(|e| format!("--frames: {e}"))?,
            "--out" => out = PathBuf::from(val()?),
            _ => return Err(format!("unknown argument {k} (--frames K, --out DIR)").into()),
        }
    }
    if frames == 0 {
        return Err("--frames must be at least 1".into());
    }
    std::fs::create_dir_all(&out)?;
    let cores = core_count();
    let load = || load_average().map_or_else(|| "?".into(), |l| format!("{l:.1}"));
    let machine = format!(
        "{cores} logical cores, load average {} at the start, median of {frames}",
        load()
    );
    println!("cost curves: {machine}");
    // rayon's default: one thread per logical core.
    let default_threads = cores;
    let mut points = Vec::new();
    for s in SEGMENTS {
        let p = measure("triangles", &grid(s, 1920, 1080)?, default_threads, frames)?;
        println!(
            "triangles {:>8}: frame {:8.1} ms (setup {:.1}, binning {:.1}, raster {:.1}, shading {:.1})",
            p.triangles, p.frame_ms, p.setup_ms, p.binning_ms, p.raster_only_ms, p.shading_ms()
        );
        points.push(p);
    }
    for (w, h) in RESOLUTIONS {
        let p = measure(
            "resolution",
            &grid(FIXED_SEGMENTS, w, h)?,
            default_threads,
            frames,
        )?;
        println!("{w}x{h}: frame {:.1} ms", p.frame_ms);
        points.push(p);
    }
    let mut thread_counts = vec![1, 2];
    if cores > 2 {
        thread_counts.push(cores);
    }
    for threads in thread_counts {
        let p = measure(
            "threads",
            &grid(FIXED_SEGMENTS, 1920, 1080)?,
            threads,
            frames,
        )?;
        println!("{threads} threads: frame {:.1} ms", p.frame_ms);
        points.push(p);
    }

    write_atomically(&out.join("cost_curves.csv"), &csv(&points))?;
    let sweep = |name: &str| {
        points
            .iter()
            .filter(|p| p.sweep == name)
            .collect::<Vec<_>>()
    };
    let note = format!("64x64 tiles; {machine}; ring: the chart's Pareto mark, no meaning here");
    let fmt_k = |n: usize| {
        if n >= 1_000_000 {
            format!("{:.2}M", n as f64 / 1e6)
        } else {
            format!("{:.1}k", n as f64 / 1e3)
        }
    };
    let written = [
        (
            "cost_triangles",
            chart(
                &sweep("triangles"),
                "Cost against triangles (grid at 1920x1080, fixed screen area)",
                "triangles",
                |p| p.triangles as f64,
                |p| fmt_k(p.triangles),
                true,
                &note,
            ),
        ),
        (
            "cost_resolution",
            chart(
                &sweep("resolution"),
                "Cost against resolution (65522-triangle grid)",
                "megapixels",
                |p| f64::from(p.width) * f64::from(p.height) / 1e6,
                |p| format!("{}x{}", p.width, p.height),
                true,
                &note,
            ),
        ),
        (
            "cost_threads",
            chart(
                &sweep("threads"),
                "Cost against threads (65522-triangle grid, 1920x1080)",
                "rayon threads",
                |p| p.threads as f64,
                |p| {
                    format!(
                        "{} thread{}",
                        p.threads,
                        if p.threads > 1 { "s" } else { "" }
                    )
                },
                false,
                &note,
            ),
        ),
    ];
    for (stem, c) in written {
        for f in c.write(out.join(stem))? {
            println!("wrote {}", f.display());
        }
    }
    println!("wrote {}", out.join("cost_curves.csv").display());
    Ok(())
}
