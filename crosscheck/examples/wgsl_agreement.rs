//! Writes `crosscheck/charts/wgsl_agreement.md` (step `crosscheck-wgsl` of
//! scenes/regenerate.sh): `shader.wgsl`'s `fs_main` through quadraster's WGSL
//! executor against lavapipe and against quadraster's Rust shaders, with the forward
//! cross-check (Rust shaders against lavapipe) beside them, on every scene of
//! `crosscheck::wgsl::cases` under the forward cross-check's budgets.
//!
//! `cargo run --release -p crosscheck --example wgsl_agreement -- --out FILE`
//! Exits 1 when a comparison of the executor fails, after writing the file.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use crosscheck::compare::Report;
use crosscheck::gpu::GpuContext;
use crosscheck::wgsl::{self, Case};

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
    let out = match args.as_slice() {
        [flag, path] if flag == "--out" => PathBuf::from(path),
        _ => return Err(format!("expected --out FILE, got {args:?}")),
    };
    let gpu = GpuContext::new().map_err(|e| e.to_string())?;
    let cases = wgsl::cases()?;
    let mut rows = [Vec::new(), Vec::new(), Vec::new()];
    let mut ok = true;
    for case in &cases {
        eprintln!("{}", case.name());
        let r = wgsl::check_loaded(&gpu, &case.name(), &case.scene)?;
        ok &= r.vs_lavapipe.failures().is_empty() && r.vs_rust.failures().is_empty();
        for (k, rep) in [&r.vs_lavapipe, &r.vs_rust, &r.forward].iter().enumerate() {
            rows[k].push(row(case, rep));
        }
    }
    let mut md = String::new();
    let w = &mut md;
    let _ = writeln!(w, "# shader.wgsl through the WGSL executor\n");
    let _ = writeln!(
        w,
        "Written by `cargo run --release -p crosscheck --example wgsl_agreement -- --out {}` \
         (`bash scenes/regenerate.sh crosscheck-wgsl`) on {}. `shader.wgsl`'s `fs_main`, every \
         mode, run by quadraster's rasterizer through the WGSL executor (`quadraster-wgsl`) \
         with the uniform bytes lavapipe gets, on the {} scenes of the forward cross-check \
         (`crosscheck::wgsl::cases`: `tests/agreement.rs`' scenes and filters, `tests/glints.rs`' \
         glint scenes, at their sizes), compared by `compare::compare` under the forward \
         cross-check's budgets; `tests/wgsl.rs` asserts the first two tables.\n",
        out.display(),
        gpu.adapter_info(),
        cases.len()
    );
    let heads = [
        "The executor against lavapipe",
        "quadraster's Rust shaders against the executor",
        "The forward cross-check, for comparison: the Rust shaders against lavapipe",
    ];
    for (head, rows) in heads.iter().zip(&rows) {
        let _ = writeln!(w, "## {head}\n");
        let _ = writeln!(
            w,
            "| scene | filter | size | covered in both | coverage differs | worst check err/tol | colour px | colour max err/tol | colour off by >1 LSB | glint px | glint over smooth tol | glint mean abs / mean colour | glint budgets | result |"
        );
        let _ = writeln!(
            w,
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
        );
        for r in rows {
            let _ = writeln!(w, "{r}");
        }
        let _ = writeln!(w);
    }
    if let Some(d) = out.parent() {
        std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display()))?;
    }
    let tmp = out.with_extension("md.tmp");
    std::fs::write(&tmp, md).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, &out).map_err(|e| format!("{}: {e}", out.display()))?;
    eprintln!("wrote {}", out.display());
    Ok(ok)
}

fn row(case: &Case, r: &Report) -> String {
    let c = &r.colour;
    let g = &c.glint;
    let cov = &r.coverage;
    let worst = r
        .rows
        .iter()
        .filter(|row| row.check.asserted)
        .map(|row| row.interior.max_ratio.max(row.silhouette.max_ratio))
        .fold(0.0f32, f32::max);
    let pct = |n: usize, of: usize| 100.0 * n as f64 / of.max(1) as f64;
    let (glint_over, glint_mean, budgets) = if g.pixels > 0 {
        let (_, measured) = r.glint_budget();
        (
            format!("{:.3}%", pct(g.over_tol, g.pixels)),
            format!("{:.2e}", g.mean_abs / g.mean_colour.max(f64::MIN_POSITIVE)),
            if measured { "measured" } else { "model" },
        )
    } else {
        ("-".into(), "-".into(), "-")
    };
    format!(
        "| {} | {} | {}x{} | {} | {} | {:.3} | {} | {:.3} | {} | {} | {} | {} | {} | {} |",
        case.file,
        case.method.map_or("-", |m| m.name()),
        r.width,
        r.height,
        cov.both,
        cov.only_quadraster + cov.only_wgpu + cov.front_facing_differs,
        worst,
        c.pixels,
        c.max_ratio,
        c.off_by_more,
        g.pixels,
        glint_over,
        glint_mean,
        budgets,
        if r.failures().is_empty() {
            "agree"
        } else {
            "DISAGREE"
        }
    )
}
