//! quadraster's glints (Zirr & Kaplanyan 2016) against the WGSL port, on the glint
//! scenes at reduced size (`crosscheck::agreement`, whose measurements
//! `crosscheck/charts/agreement.md` records):
//!
//! * `port_matches_on_quadraster_inputs`: the WGSL `zk16` in a compute pass on the
//!   inputs quadraster's shader builds (uv, fine derivatives, half vector), so the
//!   only differences are the port's f32 (transcendentals' ulps, the f32 binomial):
//!   how often a discrete draw flips, and D's relative difference elsewhere.
//! * `glint_scenes_agree_with_wgpu`: the whole frame, each side rasterising and
//!   shading; glint pixels within the scene's measured budgets
//!   (`compare::GLINT_BUDGETS`), everything else within the usual tolerances.

use crosscheck::agreement::{self, GLINT_SCENES, PORT_D_REL, PORT_FLIP_RATE};
use crosscheck::gpu::GpuContext;

#[test]
fn port_matches_on_quadraster_inputs() {
    let gpu = GpuContext::new().unwrap_or_else(|e| panic!("{e}"));
    let mut failed = Vec::new();
    for &(name, w, h) in GLINT_SCENES {
        let r = agreement::port_row(&gpu, name, w, h).unwrap();
        eprintln!("{r:?}");
        let n = r.samples;
        assert!(n > 10_000, "{name}: only {n} glint samples");
        if agreement::port_fails(&r) {
            failed.push(format!(
                "{name}: of {n} samples, {} flip, {} visit other cells, {} differ in D by \
                 more than {PORT_D_REL:.0e} relative beyond the count sum's (largest {:.2e}); \
                 allowed {PORT_FLIP_RATE} of them each",
                r.flips, r.cells_differ, r.d_off, r.d_max_excess
            ));
        }
    }
    assert!(
        failed.is_empty(),
        "glint port disagrees:\n{}",
        failed.join("\n")
    );
}

#[test]
fn glint_scenes_agree_with_wgpu() {
    let gpu = GpuContext::new().unwrap_or_else(|e| panic!("{e}"));
    let mut failed = Vec::new();
    for &(name, w, h) in GLINT_SCENES {
        let r = agreement::frame_row(&gpu, name, w, h).unwrap();
        eprintln!("{}", r.report);
        let g = r.glint();
        assert!(g.pixels > 10_000, "{name}: only {} glint pixels", g.pixels);
        // Each scene here is judged by its own measured budgets, not the model's.
        assert!(
            r.report.glint_budget().1,
            "{name} at {w}x{h} has no measured glint budget in compare::GLINT_BUDGETS"
        );
        for f in r.report.failures() {
            failed.push(format!("{name}: {f}"));
        }
    }
    assert!(failed.is_empty(), "disagreements:\n{}", failed.join("\n"));
}
