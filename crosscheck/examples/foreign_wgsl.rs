//! Writes `crosscheck/charts/foreign_wgsl.md` (step `crosscheck-foreign` of
//! scenes/regenerate.sh): WGSL shaders written by the wgpu authors, found in the wgpu
//! crates' sources as cargo resolved them (`crosscheck::foreign::locate`), run by
//! quadraster's WGSL executor (their own vertex and fragment stages) and by lavapipe,
//! compared pixel by pixel (`crosscheck::foreign::compare`).
//!
//! `cargo run --release -p crosscheck --example foreign_wgsl -- --out FILE`
//! Exits 1 when a comparison fails, after writing the file.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use crosscheck::foreign::{self, ForeignReport, SUBTEXEL_BITS};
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
    let out = match args.as_slice() {
        [flag, path] if flag == "--out" => PathBuf::from(path),
        _ => return Err(format!("expected --out FILE, got {args:?}")),
    };
    let gpu = GpuContext::new().map_err(|e| e.to_string())?;
    let scenes = foreign::scenes()?;
    let mut md = String::new();
    let w = &mut md;
    let _ = writeln!(
        w,
        "# WGSL shaders written elsewhere, through the WGSL executor\n"
    );
    let _ = writeln!(
        w,
        "Written by `cargo run --release -p crosscheck --example foreign_wgsl -- --out {}` \
         (`bash scenes/regenerate.sh crosscheck-foreign`) on {}. Each shader is read from \
         its package's source as cargo resolved it for the crosscheck crate (`cargo \
         metadata`); quadraster runs its `vs_main` (`WgslShader::vertex`), rasterises, and \
         runs its `fs_main` through the executor; lavapipe runs the same module. Sampled \
         scenes read a generated `Rgba8Unorm` texture (quadraster: `c / 255`, one level); \
         the tolerance is `foreign::tolerance` (two 8-bit steps of the filter's \
         arithmetic, {SUBTEXEL_BITS}-bit subtexel weights times the largest texel step, the \
         snap shift, 16 ulps of the value; the inverse: 16 ulps times the condition \
         bound 5/3 of the largest component); the budgets of pixels over it and of \
         coverage differences are the forward cross-check's (`compare::COVERAGE_RATE`). \
         `tests/foreign.rs` asserts the table.\n",
        out.display(),
        gpu.adapter_info(),
    );
    let _ = writeln!(w, "{}", ForeignReport::HEADER);
    let mut ok = true;
    let mut about = String::new();
    for s in &scenes {
        eprintln!("{}", s.name);
        let r = foreign::check(&gpu, s)?;
        for f in r.failures() {
            eprintln!("{f}");
            ok = false;
        }
        let _ = writeln!(w, "{}", r.row());
        if !about.contains(s.about) {
            let _ = writeln!(about, "- {}: {}.", r.origin, s.about);
        }
    }
    let _ = writeln!(w, "\n## The scenes\n\n{about}");
    std::fs::write(&out, md).map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(ok)
}
