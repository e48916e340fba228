//! The glint table: for each scene of `scenes/glints/` of the talk's table
//! (`snow_terrain`, `dress`, `car_grooves`, `fullscreen`), in its isotropic and its
//! grazing view, the time of a frame (one full `render()` of the colour view) with
//! Zirr & Kaplanyan 2016 glints, with Deliot & Belcour 2023 glints, and with the same
//! material without glints (its Beckmann lobe, `D_g`), and the glint-cells view's
//! cells per pixel (mean, max) for each method. Then a speed-against-accuracy chart
//! of each glint method on `snow_terrain` at 320x240 against a supersampled
//! reference of the same method, written to `scenes/glints/charts/`.
//!
//! ```text
//! cargo run --release -p quadraster-lab --example glint_table [-- --frames K --size WxH --ref-spp N
//!     --threads T --only NAME --no-chart]
//! ```
//!
//! Timing: each of the three variants of a scene view is rendered once untimed
//! (warm-up), then K (default 5) interleaved rounds time each variant once, each round
//! starting one variant later; the median is reported. All three variants of a view
//! are timed in the same run, so their ratios are comparable. Every scene's meshes are
//! in the repository (`scenes/meshes/README.md`); a scene that does not load stops the
//! run with the file's name.

use std::path::{Path, PathBuf};
use std::time::Instant;

use quadraster::render::{render, RenderOptions};
use quadraster::scene::Scene;
use quadraster::shading::glints::GlintMethod;
use quadraster::views::View;
use quadraster_lab::chart::{Chart, ChartPoint};
use quadraster_lab::metrics;
use quadraster_lab::reference::{self, CacheDir, ReferenceOptions};
use quadraster_lab::study::{core_count, load_average, non_finite};

/// (table name, view name, scene file stem).
const SCENES: [(&str, &str, &str); 8] = [
    ("snow_terrain", "isotropic", "snow_terrain"),
    ("snow_terrain", "grazing", "snow_terrain_grazing"),
    ("dress", "isotropic", "dress"),
    ("dress", "grazing", "dress_grazing"),
    ("car_grooves", "isotropic", "car_grooves"),
    ("car_grooves", "grazing", "car_grooves_grazing"),
    ("fullscreen", "isotropic", "fullscreen"),
    ("fullscreen", "grazing", "fullscreen_grazing"),
];

/// The glint method a variant uses; `None` is the material without glints.
type Variant = Option<GlintMethod>;

const VARIANTS: [Variant; 3] = [
    Some(GlintMethod::ZirrKaplanyan16),
    Some(GlintMethod::DeliotBelcour23),
    None,
];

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

/// Mean and max glint cells per pixel over the pixels a glint material covers.
fn cells(scene: &Scene, opts: &RenderOptions) -> Result<(f64, f32), quadraster::Error> {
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
    Ok((mean, max))
}

struct Args {
    frames: usize,
    size: (u32, u32),
    ref_spp: u32,
    threads: Option<usize>,
    only: Option<String>,
    chart: bool,
}

fn parse_args() -> Args {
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
        let mut val = || it.next().unwrap_or_else(|| panic!("{k} needs a value"));
        match k.as_str() {
            "--frames" => a.frames = val().parse().expect("--frames K"),
            "--size" => {
                let v = val();
                let (w, h) = v.split_once('x').expect("--size WxH");
                a.size = (w.parse().expect("width"), h.parse().expect("height"));
            }
            "--ref-spp" => a.ref_spp = val().parse().expect("--ref-spp N"),
            "--threads" => a.threads = Some(val().parse().expect("--threads T")),
            "--only" => a.only = Some(val()),
            "--no-chart" => a.chart = false,
            _ => panic!("unknown argument {k}"),
        }
    }
    assert!(a.frames >= 1, "--frames must be at least 1");
    a
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = parse_args();
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("scenes/glints");
    let opts = RenderOptions {
        threads: args.threads,
        ..RenderOptions::default()
    };
    let k = args.frames;
    let (w, h) = args.size;
    println!(
        "Glint table at {w}x{h}, median of {k} interleaved frames after a warm-up, {} logical \
         cores, threads {}, load average {}\n",
        core_count(),
        args.threads
            .map_or_else(|| "one per core".into(), |t| t.to_string()),
        load()
    );
    println!(
        "| scene | view | polys | ZK16 ms | DB23 ms | Beckmann ms (no glints) | ZK16 / Beckmann \
         | DB23 / Beckmann | DB23 / ZK16 | ZK16 cells mean / max | DB23 cells mean / max |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (name, view, stem) in SCENES {
        if args.only.as_deref().is_some_and(|o| o != name && o != stem) {
            continue;
        }
        let path = dir.join(format!("{stem}.toml"));
        let mut scene = quadraster::scene::load(&path)?;
        scene.width = w;
        scene.height = h;
        let scenes: Vec<Scene> = VARIANTS.iter().map(|&v| variant(&scene, v)).collect();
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
        let (zm, zx) = cells(&scenes[0], &opts)?;
        let (dm, dx) = cells(&scenes[1], &opts)?;
        println!(
            "| {name} | {view} | {} | {:.1} | {:.1} | {:.1} | {:.2} | {:.2} | {:.2} | {zm:.2} / {zx} | {dm:.2} / {dx} |{}",
            polys(&scene),
            t[0],
            t[1],
            t[2],
            t[0] / t[2],
            t[1] / t[2],
            t[1] / t[0],
            if bad > 0 {
                format!(" {bad} non-finite values")
            } else {
                String::new()
            }
        );
        eprintln!(
            "  {stem}: frames ms ZK16 {:.1?} DB23 {:.1?} Beckmann {:.1?}",
            times[0], times[1], times[2]
        );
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
        for (label, method) in [
            ("ZK16", GlintMethod::ZirrKaplanyan16),
            ("DB23", GlintMethod::DeliotBelcour23),
        ] {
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
        println!("wrote {}", p.display());
    }
    Ok(())
}
