//! The glint table: the talk's table (Zirr & Kaplanyan 2016 glints on a GeForce GTX
//! 980 at 1080p, 16x maximum anisotropy: full-screen pass, snow, dress, car, Crytek
//! Sponza, each in an isotropic and a grazing view) beside this machine's. For each
//! scene of `scenes/glints/` (`fullscreen`, `snow_terrain`, `dress`, `car_grooves`,
//! `sponza`, and each `_grazing`) the time of a frame (one full `render()` of the
//! colour view) with each glint method of [`METHODS`] and with the same materials
//! without glints (their Beckmann lobe, `D_g`); the talk's GTX 980 time, that time
//! scaled to this machine by the ratio of peak FP32 throughputs
//! (`quadraster_lab::peak`: the GTX 980's 2048 cores x 2 x 1126 MHz over this
//! machine's measured FMA loop), each method's time over the scaled one, the share of
//! pixels a glint material covers and the glint-cells view's cells per pixel (mean,
//! max). Then a speed-against-accuracy chart of each glint method on `snow_terrain` at
//! 320x240 against a supersampled reference of the same method, written to
//! `scenes/glints/charts/`. Stdout is the whole of `scenes/glints/charts/glint_table.md`
//! (`bash scenes/regenerate.sh glints` writes it); per-frame times go to stderr.
//!
//! ```text
//! cargo run --release -p quadraster-lab --example glint_table [-- --frames K --size WxH --ref-spp N
//!     --threads T --only NAME --no-chart]
//! ```
//!
//! Timing: each variant of a scene view is rendered once untimed (warm-up), then K
//! (default 5) interleaved rounds time each variant once, each round starting one
//! variant later; the median is reported. All variants of a view are timed in the same
//! run, so their ratios are comparable. Every scene's meshes are in the repository
//! (`scenes/meshes/README.md`); a scene that does not load stops the run with the
//! file's name.

use std::path::{Path, PathBuf};
use std::time::Instant;

use quadraster::render::FrameOptions;
use quadraster::render::{render, RenderOptions};
use quadraster::scene::Scene;
use quadraster::shading::glints::GlintMethod;
use quadraster::views::View;
use quadraster_lab::chart::{Chart, ChartPoint};
use quadraster_lab::metrics;
use quadraster_lab::peak::{self, GTX_980};
use quadraster_lab::reference::{self, CacheDir, ReferenceOptions};
use quadraster_lab::study::{core_count, load_average, non_finite};

/// (table name, view name, scene file stem), in the talk's row order.
const SCENES: [(&str, &str, &str); 10] = [
    ("fullscreen", "isotropic", "fullscreen"),
    ("fullscreen", "grazing", "fullscreen_grazing"),
    ("snow_terrain", "isotropic", "snow_terrain"),
    ("snow_terrain", "grazing", "snow_terrain_grazing"),
    ("dress", "isotropic", "dress"),
    ("dress", "grazing", "dress_grazing"),
    ("car_grooves", "isotropic", "car_grooves"),
    ("car_grooves", "grazing", "car_grooves_grazing"),
    ("sponza", "isotropic", "sponza"),
    ("sponza", "grazing", "sponza_grazing"),
];

/// The talk's table ("Rendering specular effects", performance slide: GeForce GTX 980,
/// 1080p, maximum anisotropy 16x): table name, its polygons, isotropic ms, grazing ms.
const TALK: [(&str, &str, f64, f64); 5] = [
    ("fullscreen", "2", 0.9, 2.9),
    ("snow_terrain", "32k", 2.5, 4.0),
    ("dress", "100k", 1.4, 4.4),
    ("car_grooves", "570k", 2.5, 3.9),
    ("sponza", "262k", 3.0, 5.9),
];

/// The glint methods timed, in column order: (column label, method). A new method is
/// one more entry; every column and the chart follow this list.
const METHODS: &[(&str, GlintMethod)] = &[
    ("ZK16", GlintMethod::ZirrKaplanyan16),
    ("DB23", GlintMethod::DeliotBelcour23),
];

/// The glint method a variant uses; `None` is the material without glints.
type Variant = Option<GlintMethod>;

/// Each method of [`METHODS`], then the materials without glints.
fn variants() -> Vec<Variant> {
    METHODS
        .iter()
        .map(|&(_, m)| Some(m))
        .chain(std::iter::once(None))
        .collect()
}

/// The scene with every glint material's method set to `v` (`None`: glints removed;
/// the material keeps the preset's Beckmann roughness, so it is the smooth lobe).
fn variant(scene: &Scene, v: Variant) -> Scene {
    let mut s = scene.clone();
    for m in &mut s.materials {
        match (v, &mut m.glints) {
            (Some(method), Some(g)) => g.method = method,
            (None, g) => *g = None,
            _ => {}
        }
    }
    s
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// The 1-minute load average for a footnote, `?` where unreadable.
fn load() -> String {
    load_average().map_or_else(|| "?".into(), |l| format!("{l:.1}"))
}

fn polys(scene: &Scene) -> usize {
    scene.objects.iter().map(|o| o.mesh.indices.len() / 3).sum()
}

/// Glint cells per pixel over the pixels a glint material covers (mean, max), and
/// the share of the frame's pixels those are.
fn cells(scene: &Scene, opts: &RenderOptions) -> Result<(f64, f32, f64), quadraster::Error> {
    let r = render(
        scene,
        &RenderOptions {
            view: View::GlintCells,
            ..*opts
        },
    )?;
    let px: Vec<&[f32; 4]> = r.data.pixels.iter().filter(|p| p[3] > 0.0).collect();
    let mean = px.iter().map(|p| p[0] as f64).sum::<f64>() / px.len().max(1) as f64;
    let max = px.iter().map(|p| p[0]).fold(0.0f32, f32::max);
    let share = px.len() as f64 / r.data.pixels.len().max(1) as f64;
    Ok((mean, max, share))
}

struct Args {
    frames: usize,
    size: (u32, u32),
    ref_spp: u32,
    threads: Option<usize>,
    only: Option<String>,
    chart: bool,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        frames: 5,
        size: (1920, 1080),
        ref_spp: 256,
        threads: None,
        only: None,
        chart: true,
    };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        if k == "--no-chart" {
            a.chart = false;
            continue;
        }
        let v = it.next().ok_or_else(|| format!("{k} needs a value"))?;
        let bad = |what: &str| format!("{k}: expected {what}, got {v:?}");
        let pos = |what: &str| -> Result<u32, String> {
            v.parse::<u32>()
                .ok()
                .filter(|&n| n >= 1)
                .ok_or_else(|| bad(what))
        };
        match k.as_str() {
            "--frames" => a.frames = pos("a count >= 1")? as usize,
            "--size" => {
                let (w, h) = v.split_once('x').ok_or_else(|| bad("WxH"))?;
                let p = |x: &str| x.parse::<u32>().ok().filter(|&n| n >= 1);
                a.size = (
                    p(w).ok_or_else(|| bad("WxH"))?,
                    p(h).ok_or_else(|| bad("WxH"))?,
                );
            }
            "--ref-spp" => a.ref_spp = pos("a count >= 1")?,
            "--threads" => a.threads = Some(pos("a count >= 1")? as usize),
            "--only" => {
                if !SCENES.iter().any(|&(n, _, s)| n == v || s == v) {
                    return Err(bad("a scene of the table (fullscreen, snow_terrain, dress, car_grooves, sponza or a stem such as sponza_grazing)"));
                }
                a.only = Some(v)
            }
            _ => return Err(format!("unknown argument {k}")),
        }
    }
    Ok(a)
}

/// The talk's GTX 980 ms of a table row.
fn talk(name: &str, view: &str) -> Option<(&'static str, f64)> {
    TALK.iter()
        .find(|t| t.0 == name)
        .map(|t| (t.1, if view == "grazing" { t.3 } else { t.2 }))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("glint_table: {e}");
            std::process::exit(2);
        }
    };
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("scenes/glints");
    let opts = RenderOptions {
        frame: FrameOptions {
            threads: args.threads,
            ..Default::default()
        },
        ..RenderOptions::default()
    };
    let k = args.frames;
    let (w, h) = args.size;
    let load_before = load();
    // The FLOP/s ratio: on the pool the frames render on.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()?;
    let measured = pool.install(|| peak::measure_fma_peak(0.5, 5));
    let nominal = peak::nominal_peak();
    let gpu = GTX_980.gflops(GTX_980.base_mhz);
    let factor = gpu / measured.gflops;
    println!("# Glint table results\n");
    println!(
        "Output of `cargo run --release -p quadraster-lab --example glint_table` (the default 5 frames), as \
         `bash scenes/regenerate.sh glints` writes it; commit and date in \
         `scenes/regenerated.md`. Chart: snow_terrain_glints.png / .csv / .svg.\n"
    );
    println!(
        "The talk's table (Zirr & Kaplanyan 2016 glints, {}, 1080p, 16x maximum anisotropy) \
         beside this machine's at {w}x{h}: median of {k} interleaved frames after a warm-up; \
         {}, {} logical cores, threads {}, load average {load_before} before.\n",
        GTX_980.name,
        peak::cpu_model().unwrap_or_else(|| "CPU ?".into()),
        core_count(),
        args.threads
            .map_or_else(|| "one per core".into(), |t| t.to_string()),
    );
    println!("Scaling the talk's times by peak FP32 throughput (`quadraster_lab::peak`):\n");
    println!(
        "- {}: {} cores x 2 FLOP (one FMA) x {:.0} MHz base clock = {gpu:.0} GFLOP/s \
         (NVIDIA's figure; {:.0} at the {:.0} MHz boost clock).",
        GTX_980.name,
        GTX_980.cores,
        GTX_980.base_mhz,
        GTX_980.gflops(GTX_980.boost_mhz),
        GTX_980.boost_mhz
    );
    println!(
        "- This machine, measured: {:.1} GFLOP/s, the best of {} runs of 0.5 s (GFLOP/s {}) \
         of an {} FMA loop, {} independent accumulators a thread on {} threads \
         (`cargo run --release -p quadraster-lab --example fma_peak` measures it alone).",
        measured.gflops,
        measured.repeats.len(),
        measured
            .repeats
            .iter()
            .map(|g| format!("{g:.1}"))
            .collect::<Vec<_>>()
            .join(", "),
        measured.level,
        peak::CHAINS,
        measured.threads
    );
    match &nominal {
        Some(n) => println!(
            "- This machine, nominal: {} logical cores x {} FMA units (assumed) x {} lanes x 2 \
             FLOP x {:.0} MHz (`cpu MHz`, /proc/cpuinfo) = {:.1} GFLOP/s (not used).",
            n.cores, n.fma_units, n.lanes, n.mhz, n.gflops
        ),
        None => println!("- This machine, nominal: no `cpu MHz` in /proc/cpuinfo."),
    }
    println!(
        "- Factor {gpu:.0} / {:.1} = {factor:.1}: `talk scaled ms` = `talk GTX 980 ms` x \
         {factor:.1}, the time the talk's frame would take at this machine's measured \
         FLOP/s; `M / scaled` = M's ms here over it (1: as fast per FLOP/s as the GTX 980; \
         the talk's times are ZK16's).\n",
        measured.gflops
    );
    let mut cols = vec![
        "scene".to_string(),
        "view".into(),
        "polys".into(),
        "talk polys".into(),
        "glint px %".into(),
        "talk GTX 980 ms".into(),
        "talk scaled ms".into(),
    ];
    for (m, _) in METHODS {
        cols.push(format!("{m} ms"));
        cols.push(format!("{m} / scaled"));
    }
    cols.push("no glints ms".into());
    for (m, _) in METHODS {
        cols.push(format!("{m} / no glints"));
    }
    for (m, _) in METHODS {
        cols.push(format!("{m} cells mean / max"));
    }
    println!("| {} |", cols.join(" | "));
    println!("|---|---|{}", "---:|".repeat(cols.len() - 2));
    let vs = variants();
    for (name, view, stem) in SCENES {
        if args.only.as_deref().is_some_and(|o| o != name && o != stem) {
            continue;
        }
        let path = dir.join(format!("{stem}.toml"));
        let mut scene = quadraster::scene::load(&path)?;
        scene.width = w;
        scene.height = h;
        let scenes: Vec<Scene> = vs.iter().map(|&v| variant(&scene, v)).collect();
        let mut times: Vec<Vec<f64>> = vec![Vec::with_capacity(k); scenes.len()];
        let mut bad = 0;
        for s in &scenes {
            bad += non_finite(&render(s, &opts)?.data);
        }
        for round in 0..k {
            for j in 0..scenes.len() {
                let i = (round + j) % scenes.len();
                let start = Instant::now();
                let r = render(&scenes[i], &opts)?;
                times[i].push(start.elapsed().as_secs_f64() * 1e3);
                std::hint::black_box(&r);
            }
        }
        let t: Vec<f64> = times.iter().map(|v| median(v)).collect();
        let base = t[METHODS.len()];
        let mut share = 0.0;
        let mut cell_cols = Vec::new();
        for s in &scenes[..METHODS.len()] {
            let (mean, max, sh) = cells(s, &opts)?;
            share = sh;
            cell_cols.push(format!("{mean:.2} / {max}"));
        }
        let (talk_polys, talk_ms) = talk(name, view).ok_or("a scene without a talk row")?;
        let scaled = talk_ms * factor;
        let mut row = vec![
            name.to_string(),
            view.to_string(),
            polys(&scene).to_string(),
            talk_polys.to_string(),
            format!("{:.1}", 100.0 * share),
            format!("{talk_ms:.1}"),
            format!("{scaled:.1}"),
        ];
        for &ti in &t[..METHODS.len()] {
            row.push(format!("{ti:.1}"));
            row.push(format!("{:.1}", ti / scaled));
        }
        row.push(format!("{base:.1}"));
        for &ti in &t[..METHODS.len()] {
            row.push(format!("{:.2}", ti / base));
        }
        row.extend(cell_cols);
        println!(
            "| {} |{}",
            row.join(" | "),
            if bad > 0 {
                format!(" {bad} non-finite values")
            } else {
                String::new()
            }
        );
        let labels: Vec<&str> = METHODS
            .iter()
            .map(|m| m.0)
            .chain(std::iter::once("no glints"))
            .collect();
        let frames: Vec<String> = labels
            .iter()
            .zip(&times)
            .map(|(l, v)| format!("{l} {v:.1?}"))
            .collect();
        eprintln!("  {stem}: frames ms {}", frames.join(" "));
    }
    println!("\nload average after: {}", load());
    if args.chart {
        chart(&dir, &args, &opts)?;
    }
    Ok(())
}

/// One configuration of the chart.
struct Row {
    view: &'static str,
    label: &'static str,
    spp: u32,
    scene: Scene,
    c: metrics::Comparison,
    non_finite: usize,
    vs_smooth_energy: f64,
    vs_smooth_rmse: f64,
    times: Vec<f64>,
}

/// Each glint method on `snow_terrain` (both views) at 320x240, 1 and 4 spp, against a
/// `--ref-spp` supersampled reference of the same method (glints live in texture
/// space, so the supersampled frame is the footprint-integrated appearance).
fn chart(dir: &Path, args: &Args, opts: &RenderOptions) -> Result<(), Box<dyn std::error::Error>> {
    let k = args.frames.max(5);
    let mut chart = Chart::new(format!(
        "snow_terrain (320x240): glints, speed against accuracy ({} spp reference of each method)",
        args.ref_spp
    ));
    chart.log_x = true;
    chart.log_y = true;
    chart.x_label = format!("time per frame (ms, median of {k})");
    chart.y_label = format!(
        "RMSE vs {} spp of the same glint method (linear radiance)",
        args.ref_spp
    );
    println!(
        "\nsnow_terrain 320x240, against {} spp of the same method; the reference's energy \
         and RMSE against the {} spp reference of the material without glints (Beckmann):\n",
        args.ref_spp, args.ref_spp
    );
    println!(
        "| view | method | spp | ms | RMSE | FLIP | energy ratio | non-finite | ref energy / Beckmann ref | ref RMSE vs Beckmann ref |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    let load_before = load();
    let reference_of = |s: &Scene| {
        reference::reference(
            s,
            &ReferenceOptions {
                spp: args.ref_spp,
                render: *opts,
                cache: CacheDir::Default,
                progress: None,
                ..ReferenceOptions::default()
            },
        )
    };
    let frame = |s: &Scene, spp: u32| {
        reference::render_supersampled(
            s,
            &ReferenceOptions {
                spp,
                render: *opts,
                cache: CacheDir::Off,
                progress: None,
                ..ReferenceOptions::default()
            },
        )
    };
    let mut rows: Vec<Row> = Vec::new();
    for (view, stem) in [
        ("isotropic", "snow_terrain"),
        ("grazing", "snow_terrain_grazing"),
    ] {
        let mut scene = quadraster::scene::load(&dir.join(format!("{stem}.toml")))?;
        scene.width = 320;
        scene.height = 240;
        let smooth = reference_of(&variant(&scene, None))?.image;
        for &(label, method) in METHODS {
            let s = variant(&scene, Some(method));
            let reference = reference_of(&s)?;
            let vs_smooth = metrics::compare(&reference.image, &smooth, 1.0)?;
            for spp in [1u32, 4] {
                let img = frame(&s, spp)?;
                let c = metrics::compare(&img, &reference.image, 1.0)?;
                rows.push(Row {
                    view,
                    label,
                    spp,
                    scene: s.clone(),
                    c,
                    non_finite: non_finite(&img),
                    vs_smooth_energy: vs_smooth.energy_ratio,
                    vs_smooth_rmse: vs_smooth.rmse,
                    times: Vec::with_capacity(k),
                });
            }
        }
    }
    // K interleaved rounds, each timing every configuration once, each round starting
    // one configuration later, so a slow spell of the machine is shared.
    let n = rows.len();
    for round in 0..k {
        for j in 0..n {
            let r = &mut rows[(round + j) % n];
            let start = Instant::now();
            std::hint::black_box(frame(&r.scene, r.spp)?);
            r.times.push(start.elapsed().as_secs_f64() * 1e3);
        }
    }
    for r in &rows {
        let ms = median(&r.times);
        let (view, label, spp, c) = (r.view, r.label, r.spp, &r.c);
        println!(
            "| {view} | {label} | {spp} | {ms:.2} | {:.5} | {:.4} | {:.4} | {} | {:.4} | {:.5} |",
            c.rmse, c.flip, c.energy_ratio, r.non_finite, r.vs_smooth_energy, r.vs_smooth_rmse,
        );
        chart.points.push(ChartPoint::new(
            format!("{label} {view} {spp} spp (FLIP {:.3})", c.flip),
            format!("{label} {view}"),
            ms,
            c.rmse,
        ));
    }
    chart.footnote = format!(
        "{} logical cores ({} {}), load average {} to {}. Reference: {} spp of the same \
         glint method, box filter. Time: median of {k} interleaved rounds after one warm-up; a frame is \
         one render() of the colour view per sample, plus the averaging.",
        core_count(),
        std::env::consts::OS,
        std::env::consts::ARCH,
        load_before,
        load(),
        args.ref_spp
    );
    let stem: PathBuf = dir.join("charts/snow_terrain_glints");
    for p in chart.write(&stem)? {
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}
