//! Writes `crosscheck/charts/deferred.md` (step `crosscheck-deferred` of
//! scenes/regenerate.sh): quadraster's deferred path against its WGSL port on the
//! deferred scenes, every filter and footprint source (`crosscheck::deferred`): the
//! lighting pass on quadraster's G-buffer, the whole frame, and both with each planted
//! mistake of `crosscheck::deferred::PLANTED` in the WGSL.
//!
//! `cargo run --release -p crosscheck --example deferred -- --out FILE`
//! Exits 1 when the unplanted shader disagrees, after writing the file.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use crosscheck::deferred::{
    self, frame_budget, port_budget, DeferredGpu, Row, DEFERRED_FILTERS, FRAME_UNASSERTED, PLANTED,
    SOURCES,
};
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

fn sci(x: f32) -> String {
    if x == 0.0 {
        "0".into()
    } else {
        format!("{x:.2e}")
    }
}

fn run() -> Result<bool, String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut out = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" => out = it.next().map(PathBuf::from),
            _ => return Err(format!("unknown argument {a:?} (--out FILE)")),
        }
    }
    let out = out.ok_or("--out FILE is required")?;
    let gpu = GpuContext::new().map_err(|e| e.to_string())?;
    let dgpu = DeferredGpu::new(&gpu).map_err(|e| e.to_string())?;
    let rows = deferred::rows(&gpu, &dgpu)?;
    let ok = rows.iter().all(|r| r.failures().is_empty());

    let mut md = String::new();
    let w = &mut md;
    let _ = writeln!(w, "# Deferred shading against wgpu\n");
    let _ = writeln!(
        w,
        "Written by `cargo run --release -p crosscheck --example deferred -- --out {}` \
         (`bash scenes/regenerate.sh crosscheck-deferred`) on {}. The scenes of \
         `crosscheck::deferred::DEFERRED_SCENES` at their own size, each filter of \
         `DEFERRED_FILTERS` set on every material (`none`: the materials as they are), each \
         footprint source. Interior: pixels whose lighting-pass quad holds one object; edge: \
         a silhouette or a depth discontinuity (quadraster's `QuadKind`, from its G-buffer).\n",
        out.display(),
        gpu.adapter_info()
    );

    let _ = writeln!(w, "## Summary by filter and source\n");
    let _ = writeln!(
        w,
        "Port: the lighting pass on quadraster's G-buffer, over every scene. Frame: the \
         whole frame, over the scenes it is asserted on (all but {}, \
         `crosscheck::deferred::FRAME_UNASSERTED`). Max rel: the largest relative colour \
         difference.\n",
        FRAME_UNASSERTED.join(", ")
    );
    let _ = writeln!(
        w,
        "| filter | source | pixels | edge pixels | port: over tol | port: max rel interior | port: max rel edge | frame: material differs | frame: over tol | frame: off by >1 LSB | frame: max LSB |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|---|---|");
    for aa in DEFERRED_FILTERS {
        for source in SOURCES {
            let all: Vec<&Row> = rows
                .iter()
                .filter(|r| r.source == source.name() && r.filter == aa.name())
                .collect();
            let asserted: Vec<&Row> = all
                .iter()
                .copied()
                .filter(|r| !FRAME_UNASSERTED.contains(&r.scene.as_str()))
                .collect();
            let sum =
                |rs: &[&Row], f: &dyn Fn(&Row) -> usize| rs.iter().map(|r| f(r)).sum::<usize>();
            let maxf = |f: &dyn Fn(&Row) -> f32| all.iter().map(|r| f(r)).fold(0.0f32, f32::max);
            let _ = writeln!(
                w,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                aa.name(),
                source.name(),
                sum(&all, &|r| r.port[0].pixels + r.port[1].pixels),
                sum(&all, &|r| r.port[1].pixels),
                sum(&all, &|r| r.port[0].over_tol + r.port[1].over_tol),
                sci(maxf(&|r| r.port[0].max_rel)),
                sci(maxf(&|r| r.port[1].max_rel)),
                sum(&asserted, &|r| r.coverage),
                sum(&asserted, &|r| r.frame[0].over_tol + r.frame[1].over_tol),
                sum(&asserted, &|r| r.frame[0].off_lsb + r.frame[1].off_lsb),
                asserted
                    .iter()
                    .map(|r| r.frame[0].max_lsb.max(r.frame[1].max_lsb))
                    .max()
                    .unwrap_or(0),
            );
        }
    }
    let _ = writeln!(w);

    let _ = writeln!(w, "## The lighting pass on quadraster's G-buffer\n");
    let _ = writeln!(
        w,
        "Both lighting passes read the same texels; a pixel is over tolerance when its \
         colour differs by more than `crosscheck::deferred::port_tolerance` (relative).\n"
    );
    let _ = writeln!(
        w,
        "| scene | filter | source | interior px | edge px | over tol interior | over tol edge | allowed (interior / edge) | max rel interior | max rel edge |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} | {} | {} | {} / {} | {} | {} |",
            r.scene,
            r.filter,
            r.source,
            r.port[0].pixels,
            r.port[1].pixels,
            r.port[0].over_tol,
            r.port[1].over_tol,
            port_budget(r.port[0].pixels),
            port_budget(r.port[1].pixels),
            sci(r.port[0].max_rel),
            sci(r.port[1].max_rel),
        );
    }

    let _ = writeln!(w, "\n## The whole deferred frame\n");
    let _ = writeln!(
        w,
        "Each side rasterises its own G-buffer. Material differs: pixels whose G-buffer \
         material (or emptiness) differs. Over tol: the port's tolerance plus \
         `FRAME_REACH * SNAP` times wgpu's forward `fwidthFine` of the colour. G-buffer \
         normal and footprint: the geometry passes' stored values at interior pixels \
         (largest normal component difference; largest footprint difference relative to \
         the texel's largest footprint float), reported only.\n"
    );
    let _ = writeln!(
        w,
        "| scene | filter | source | covered | material differs | over tol interior | over tol edge | allowed | off by >1 LSB interior | off by >1 LSB edge | max LSB | G-buffer normal | G-buffer footprint (rel) | asserted |"
    );
    let _ = writeln!(
        w,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in &rows {
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.scene,
            r.filter,
            r.source,
            r.covered,
            r.coverage,
            r.frame[0].over_tol,
            r.frame[1].over_tol,
            frame_budget(r.source, r.covered),
            r.frame[0].off_lsb,
            r.frame[1].off_lsb,
            r.frame[0].max_lsb.max(r.frame[1].max_lsb),
            sci(r.gbuffer_normal),
            sci(r.gbuffer_footprint),
            if FRAME_UNASSERTED.contains(&r.scene.as_str()) {
                "no"
            } else {
                "yes"
            },
        );
    }

    let _ = writeln!(w, "\n## Planted mistakes\n");
    let _ = writeln!(
        w,
        "Each mistake replaced in the WGSL text at run time (`crosscheck::deferred::PLANTED`, \
         never committed), every scene, filter and source run again. A row fails as \
         `Row::failures` says (the test's assertion).\n"
    );
    let _ = writeln!(
        w,
        "| mistake | rows failing (of {}) | port: pixels over tol | frame: pixels over tol | result |",
        rows.len()
    );
    let _ = writeln!(w, "|---|---|---|---|---|");
    for p in PLANTED {
        let d = DeferredGpu::with_shader(&gpu, &p.shader()?).map_err(|e| e.to_string())?;
        let prs = deferred::rows(&gpu, &d)?;
        let failing = prs.iter().filter(|r| !r.failures().is_empty()).count();
        let port: usize = prs
            .iter()
            .map(|r| r.port[0].over_tol + r.port[1].over_tol)
            .sum();
        let frame: usize = prs
            .iter()
            .filter(|r| !FRAME_UNASSERTED.contains(&r.scene.as_str()))
            .map(|r| r.frame[0].over_tol + r.frame[1].over_tol)
            .sum();
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} |",
            p.name,
            failing,
            port,
            frame,
            if failing > 0 { "fails" } else { "passes" }
        );
        eprintln!("{}: {failing} rows fail", p.name);
    }
    std::fs::write(&out, md).map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(ok)
}
