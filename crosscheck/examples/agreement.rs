//! Writes `crosscheck/charts/agreement.md` (step `crosscheck` of scenes/regenerate.sh):
//! the top-level scenes' coverage and triangle extents, the glint port on quadraster's
//! inputs, the whole glint frames with their budgets, and the same measurements with
//! each planted mistake of `crosscheck::agreement::PLANTED` in the WGSL.
//!
//! `cargo run --release -p crosscheck --example agreement -- --out FILE`
//! (`--plant TEXT` runs only the planted mistakes whose name contains TEXT.)
//! Exits 1 when the unplanted shader disagrees, after writing the file.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crosscheck::agreement::{self, FrameRow, Planted, PortRow, GLINT_SCENES, PLANTED};
use crosscheck::compare::{glint_budget, GlintBudget, GLINT_MODEL};
use crosscheck::gpu::GpuContext;

fn main() -> ExitCode {
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn run() -> Result<bool, String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut out = None;
    let mut plant = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" => out = it.next().map(PathBuf::from),
            "--plant" => plant = it.next().cloned(),
            _ => return Err(format!("unknown argument {a:?} (--out FILE, --plant TEXT)")),
        }
    }
    let out = out.ok_or("--out FILE is required")?;
    let gpu = GpuContext::new().map_err(|e| e.to_string())?;
    let mut md = String::new();
    let w = &mut md;
    let _ = writeln!(w, "# Cross-check agreement\n");
    let _ = writeln!(
        w,
        "Written by `cargo run --release -p crosscheck --example agreement -- --out {}` \
         (`bash scenes/regenerate.sh crosscheck`) on {}. Scenes at the sizes the tests \
         render them (`crosscheck/tests/agreement.rs`, `glints.rs`).\n",
        out.display(),
        gpu.adapter_info()
    );
    let mut ok = true;

    // The top-level scenes, as `every_scene_agrees_with_wgpu` renders them.
    let _ = writeln!(w, "## Top-level scenes\n");
    let _ = writeln!(
        w,
        "| scene | size | covered in both | silhouette | largest triangle extent (px) | glint px | result |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|");
    let mut top_frames = Vec::new();
    let mut paths = agreement::top_level_scenes()?;
    paths.push(PathBuf::from(crosscheck::synthetic::FILL_RULE));
    for path in &paths {
        let (width, height) = agreement::test_size_of(path)?;
        let (report, _) = crosscheck::check_scene(&gpu, path, Some(width), Some(height))?;
        let fails = report.failures();
        ok &= fails.is_empty();
        let c = &report.coverage;
        let _ = writeln!(
            w,
            "| {} | {width}x{height} | {} | {} | {:.2e} | {} | {} |",
            report.scene,
            c.both,
            c.silhouette,
            c.max_extent,
            report.colour.glint.pixels,
            if fails.is_empty() {
                "agree"
            } else {
                "DISAGREE"
            }
        );
        if report.colour.glint.pixels > 0 {
            top_frames.push(FrameRow {
                scene: report.scene.clone(),
                width,
                height,
                report,
            });
        }
    }

    let (ports, mut frames) = measure(&gpu)?;
    frames.extend(top_frames);
    for f in &frames {
        ok &= f.report.failures().is_empty();
    }
    let _ = writeln!(w, "\n## The glint port on quadraster's inputs\n");
    let _ = writeln!(
        w,
        "`GpuContext::eval_glints` on the inputs quadraster's shader builds; a sample's \
         draws flipped where its count sums differ by more than {:.0e} relative \
         (`PORT_COUNT_REL`); D beyond {:.0e} is D's relative difference beyond the count \
         sum's (`PORT_D_REL`).\n",
        agreement::PORT_COUNT_REL,
        agreement::PORT_D_REL
    );
    port_table(w, &ports);
    let _ = writeln!(w, "\n## Whole glint frames\n");
    let _ = writeln!(
        w,
        "Each side rasterising and shading; glint pixels against the smooth-colour \
         tolerance, and each budget (`compare::GLINT_BUDGETS`, this scene's at this size, \
         else the model's `GLINT_MODEL`).\n"
    );
    frame_table(w, &frames);

    let planted: Vec<&Planted> = PLANTED
        .iter()
        .filter(|p| plant.as_deref().is_none_or(|t| p.name.contains(t)))
        .collect();
    let _ = writeln!(w, "\n## Planted mistakes\n");
    let _ = writeln!(
        w,
        "Each mistake is planted in the WGSL text at run time (`agreement::PLANTED`) and \
         both measurements rerun; \"per-scene\" is the result under the scene's budgets, \
         \"model\" under the model's (`compare::GLINT_MODEL`: {}% over, {}% off by >1 \
         LSB, mean {:.1e}). The port fails where more than `PORT_FLIP_RATE` of samples \
         flip, or their cells or D differ.\n",
        100.0 * GLINT_MODEL.over_tol,
        100.0 * GLINT_MODEL.lsb,
        GLINT_MODEL.mean_rel
    );
    let _ = writeln!(
        w,
        "| mistake | scene | port: count flips | port | frame: over smooth tol | frame: off by >1 LSB | frame: mean abs / mean colour | per-scene budgets exceeded | model budgets exceeded |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|");
    for p in planted {
        eprintln!("== planted: {}", p.name);
        let src = agreement::planted_shader(p)?;
        let g = GpuContext::with_shader(&src).map_err(|e| format!("{}: {e}", p.name))?;
        let (ports, frames) = measure(&g)?;
        for (pr, fr) in ports.iter().zip(&frames) {
            let (b, _) = fr.report.glint_budget();
            let _ = writeln!(
                w,
                "| {} | {} | {:.3}% | {} | {:.3}% | {:.3}% | {:.2e} | {} | {} |",
                p.name,
                fr.scene,
                pr.pct(pr.flips),
                if agreement::port_fails(pr) {
                    "fails"
                } else {
                    "passes"
                },
                fr.pct(fr.glint().over_tol),
                fr.pct(fr.glint().off_by_more),
                fr.mean_rel(),
                exceeded(fr, &b),
                exceeded(fr, &GLINT_MODEL),
            );
        }
    }
    write_atomic(&out, &md)?;
    eprintln!("wrote {}", out.display());
    Ok(ok)
}

/// Which of `b`'s budgets the frame's glint pixels exceed ("over", "LSB", "mean"), or "none".
fn exceeded(r: &FrameRow, b: &GlintBudget) -> String {
    let v: Vec<&str> = r
        .glint()
        .failures(b)
        .iter()
        .map(|f| {
            if f.starts_with("glint 8-bit") {
                "LSB"
            } else if f.contains("mean abs") {
                "mean"
            } else {
                "over"
            }
        })
        .collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

/// The port and frame rows of every glint scene on `gpu`.
fn measure(gpu: &GpuContext) -> Result<(Vec<PortRow>, Vec<FrameRow>), String> {
    let mut ports = Vec::new();
    let mut frames = Vec::new();
    for &(name, w, h) in GLINT_SCENES {
        eprintln!("{name}");
        ports.push(agreement::port_row(gpu, name, w, h)?);
        frames.push(agreement::frame_row(gpu, name, w, h)?);
    }
    Ok((ports, frames))
}

fn port_table(w: &mut String, rows: &[PortRow]) {
    let _ = writeln!(
        w,
        "| scene | samples | mean cells | count sums apart > 1e-6 | > 1e-5 | > 1e-4 | > 1e-3 | flips | D beyond 1e-4 | largest D excess | largest D excess within 1e-4 | cells differ |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let _ = writeln!(
            w,
            "| {} | {} | {:.1} | {} | {} | {} | {} | {:.4}% | {} | {:.2e} | {:.2e} | {} |",
            r.scene,
            r.samples,
            r.mean_cells,
            r.count_apart[0],
            r.count_apart[1],
            r.count_apart[2],
            r.count_apart[3],
            r.pct(r.flips),
            r.d_off,
            r.d_max_excess,
            r.d_max_within,
            r.cells_differ
        );
    }
}

fn frame_table(w: &mut String, rows: &[FrameRow]) {
    let _ = writeln!(
        w,
        "| scene | size | glint px | over smooth tol | over allowed | mean abs / mean colour | mean allowed | max LSB | off by >1 LSB | LSB allowed | count sum differs | budgets |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let g = r.glint();
        let (b, measured) = glint_budget(&r.scene, r.width, r.height);
        let _ = writeln!(
            w,
            "| {} | {}x{} | {} | {:.3}% | {:.3}% | {:.2e} | {:.1e} | {} | {:.3}% | {:.3}% | {:.3}% | {} |",
            r.scene,
            r.width,
            r.height,
            g.pixels,
            r.pct(g.over_tol),
            100.0 * b.over_tol,
            r.mean_rel(),
            b.mean_rel,
            g.max_lsb,
            r.pct(g.off_by_more),
            100.0 * b.lsb,
            r.pct(g.count_differs),
            if measured { "measured" } else { "model" }
        );
    }
}

fn write_atomic(path: &Path, text: &str) -> Result<(), String> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display()))?;
    }
    let tmp = path.with_extension("md.tmp");
    std::fs::write(&tmp, text).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}
