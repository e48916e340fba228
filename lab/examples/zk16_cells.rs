//! The published Zirr & Kaplanyan 2016 kernel's cost per cell: the glint table's
//! fullscreen and snow_terrain scenes with every glint material on
//! `zirr-kaplanyan16`, per SIMD level, against the same scenes without glints; and
//! instructions per cell (callgrind, one thread, a small frame) against the talk's
//! "about 200 instructions a cell".
//!
//! ```text
//! cargo run --release -p quadraster-lab --example zk16_cells [-- --frames N --size WxH --no-callgrind]
//! ```
//!
//! Writes `scenes/glints/charts/zk16_cells.md` (and prints it). Frame times are the
//! median of N interleaved frames (default 3) on every core; `ns / cell` is the frame
//! minus the frame without glints, per cell, times the threads (core-ns a cell).
//! Cells are the glint-cells view's, summed over the covered pixels (helper lanes,
//! which also walk cells, are not counted). Instructions come from
//! `valgrind --tool=callgrind` on this program rendering one frame of 320x180 on one
//! thread, with and without glints; valgrind cannot run AVX-512, so that level has
//! none.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use quadraster::render::FrameOptions;
use quadraster::render::{render, RenderOptions};
use quadraster::scene::Scene;
use quadraster::shading::glints::GlintMethod;
use quadraster::simd::{self, SimdLevel};
use quadraster::views::View;
use quadraster_lab::peak::{self, GTX_980};
use quadraster_lab::study::{core_count, load_average};

/// (scene stem, the talk's GTX 980 ms of its isotropic row).
const SCENES: [(&str, f64); 2] = [("fullscreen", 0.9), ("snow_terrain", 2.5)];
/// The talk's instructions a cell.
const TALK_INSTRUCTIONS: f64 = 204.0;
/// The callgrind frame.
const SMALL: (u32, u32) = (320, 180);

fn scenes_dir() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("scenes/glints")
}

/// The scene at `size`, every glint material on the published ZK16 (`glints`) or
/// without glints.
fn load(stem: &str, size: (u32, u32), glints: bool) -> Result<Scene, quadraster::Error> {
    let mut s = quadraster::scene::load(&scenes_dir().join(format!("{stem}.toml")))?;
    s.width = size.0;
    s.height = size.1;
    for m in &mut s.materials {
        if glints {
            if let Some(g) = &mut m.glints {
                g.method = GlintMethod::ZirrKaplanyan16;
            }
        } else {
            m.glints = None;
        }
    }
    Ok(s)
}

/// Glint cells the frame's covered pixels visit.
fn cells(scene: &Scene, threads: Option<usize>) -> Result<f64, quadraster::Error> {
    let r = render(
        scene,
        &RenderOptions {
            view: View::GlintCells,
            frame: FrameOptions {
                threads,
                ..Default::default()
            },
        },
    )?;
    Ok(r.data
        .pixels
        .iter()
        .filter(|p| p[3] > 0.0)
        .map(|p| p[0] as f64)
        .sum())
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn load_avg() -> String {
    load_average().map_or_else(|| "?".into(), |l| format!("{l:.2}"))
}

/// The child mode under callgrind: one frame, one thread.
fn one_frame(stem: &str, glints: bool, level: &str) -> Result<(), Box<dyn std::error::Error>> {
    simd::set_level(level.parse()?)?;
    let s = load(stem, SMALL, glints)?;
    let r = render(
        &s,
        &RenderOptions {
            frame: FrameOptions {
                threads: Some(1),
                ..Default::default()
            },
            ..RenderOptions::default()
        },
    )?;
    std::hint::black_box(&r);
    Ok(())
}

/// Instructions callgrind counts for one child frame, `None` where valgrind fails.
fn instructions(stem: &str, glints: bool, level: SimdLevel) -> Option<f64> {
    let exe = std::env::current_exe().ok()?;
    let out_file =
        std::env::temp_dir().join(format!("zk16_cells.{}.callgrind", std::process::id()));
    let out = Command::new("valgrind")
        .arg("--tool=callgrind")
        .arg(format!("--callgrind-out-file={}", out_file.display()))
        .arg(exe)
        .args([
            "--one",
            stem,
            if glints { "yes" } else { "no" },
            level.name(),
        ])
        .output()
        .ok()?;
    let _ = std::fs::remove_file(&out_file);
    if !out.status.success() {
        return None;
    }
    let err = String::from_utf8_lossy(&out.stderr);
    let line = err.lines().find(|l| l.contains("Collected :"))?;
    line.rsplit(':').next()?.trim().parse::<f64>().ok()
}

struct Args {
    frames: usize,
    size: (u32, u32),
    callgrind: bool,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        frames: 3,
        size: (1920, 1080),
        callgrind: true,
    };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        if k == "--no-callgrind" {
            a.callgrind = false;
            continue;
        }
        let v = it.next().ok_or_else(|| format!("{k} needs a value"))?;
        let bad = |what: &str| format!("{k}: expected {what}, got {v:?}");
        match k.as_str() {
            "--frames" => {
                a.frames = v
                    .parse()
                    .ok()
                    .filter(|&n: &usize| n >= 1)
                    .ok_or_else(|| bad("a count >= 1"))?
            }
            "--size" => {
                let p = |x: &str| x.parse::<u32>().ok().filter(|&n| n >= 1);
                let (w, h) = v.split_once('x').ok_or_else(|| bad("WxH"))?;
                a.size = (
                    p(w).ok_or_else(|| bad("WxH"))?,
                    p(h).ok_or_else(|| bad("WxH"))?,
                );
            }
            _ => return Err(format!("unknown argument {k}")),
        }
    }
    Ok(a)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let argv: Vec<String> = std::env::args().collect();
    if argv.len() == 5 && argv[1] == "--one" {
        return one_frame(&argv[2], argv[3] == "yes", &argv[4]);
    }
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("zk16_cells: {e}");
            std::process::exit(2);
        }
    };
    let levels = SimdLevel::supported();
    let threads = core_count();
    let mut md = String::new();
    let load_before = load_avg();
    let measured = peak::measure_fma_peak(0.5, 5);
    let factor = GTX_980.gflops(GTX_980.base_mhz) / measured.gflops;
    writeln!(md, "# The published ZK16 kernel per cell\n")?;
    writeln!(
        md,
        "Output of `cargo run --release -p quadraster-lab --example zk16_cells` \
         (lab/examples/zk16_cells.rs). {}, {} logical cores, frames on every core; \
         load average {load_before} before. FMA peak measured {:.1} GFLOP/s ({}), the \
         {} {:.0} GFLOP/s: the talk's times scale by {factor:.1}.\n",
        peak::cpu_model().unwrap_or_else(|| "CPU ?".into()),
        threads,
        measured.gflops,
        measured.level,
        GTX_980.name,
        GTX_980.gflops(GTX_980.base_mhz),
    )?;
    writeln!(
        md,
        "{}x{}, median of {} interleaved frames; `ns / cell` is (frame - frame without \
         glints) x {threads} cores / cells.\n",
        args.size.0, args.size.1, args.frames
    )?;
    writeln!(
        md,
        "| scene | SIMD level | cells | ms, ZK16 | ms, no glints | ns / cell | talk scaled ms | x scaled |"
    )?;
    writeln!(md, "|---|---|---:|---:|---:|---:|---:|---:|")?;
    for (stem, talk_ms) in SCENES {
        let with = load(stem, args.size, true)?;
        let without = load(stem, args.size, false)?;
        let n = cells(&with, None)?;
        for &level in &levels {
            simd::set_level(level)?;
            let _ = render(&with, &RenderOptions::default())?;
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for _ in 0..args.frames {
                for (s, v) in [(&with, &mut a), (&without, &mut b)] {
                    let t = Instant::now();
                    let r = render(s, &RenderOptions::default())?;
                    v.push(t.elapsed().as_secs_f64() * 1e3);
                    std::hint::black_box(&r);
                }
            }
            let (ta, tb) = (median(a), median(b));
            let ns = (ta - tb) * 1e6 * threads as f64 / n.max(1.0);
            let scaled = talk_ms * factor;
            writeln!(
                md,
                "| {stem} | {} | {n:.0} | {ta:.1} | {tb:.1} | {ns:.1} | {scaled:.1} | {:.1} |",
                level.name(),
                ta / scaled
            )?;
        }
    }
    writeln!(md, "\nload average after the frames: {}\n", load_avg())?;
    if args.callgrind {
        writeln!(
            md,
            "Instructions a cell (callgrind, {}x{}, one thread: the whole run with glints \
             minus without, over the frame's cells; the talk: about {TALK_INSTRUCTIONS:.0}):\n",
            SMALL.0, SMALL.1
        )?;
        writeln!(md, "| scene | SIMD level | cells | instructions, ZK16 | instructions, no glints | a cell | x talk |")?;
        writeln!(md, "|---|---|---:|---:|---:|---:|---:|")?;
        for (stem, _) in SCENES {
            let n = cells(&load(stem, SMALL, true)?, Some(1))?;
            for &level in levels.iter().filter(|&&l| l != SimdLevel::Avx512) {
                match (
                    instructions(stem, true, level),
                    instructions(stem, false, level),
                ) {
                    (Some(a), Some(b)) => {
                        let per = (a - b) / n.max(1.0);
                        writeln!(
                            md,
                            "| {stem} | {} | {n:.0} | {a:.0} | {b:.0} | {per:.0} | {:.1} |",
                            level.name(),
                            per / TALK_INSTRUCTIONS
                        )?;
                    }
                    _ => writeln!(
                        md,
                        "| {stem} | {} | {n:.0} | valgrind failed | | | |",
                        level.name()
                    )?,
                }
            }
        }
    }
    print!("{md}");
    let out = scenes_dir().join("charts/zk16_cells.md");
    std::fs::write(&out, &md)?;
    eprintln!("wrote {}", out.display());
    Ok(())
}
