//! `shader.wgsl`'s `fs_main` through quadraster's WGSL executor, with lavapipe's
//! uniform bytes, agrees with lavapipe's render of the same WGSL and with
//! quadraster's Rust shaders on every scene of the forward cross-check
//! (`crosscheck::wgsl::cases`: the top-level scenes and `fill-rule`, every specular
//! antialiasing filter, the glint scenes), within the forward cross-check's own
//! budgets (`crosscheck::compare`, the glint scenes' measured `GLINT_BUDGETS`).
//! `crosscheck/charts/wgsl_agreement.md` records the measurements.

use crosscheck::gpu::GpuContext;
use crosscheck::wgsl::{self, Group};

#[test]
fn shader_wgsl_through_the_executor_agrees_with_lavapipe_and_the_rust_shaders() {
    let gpu = GpuContext::new().unwrap_or_else(|e| panic!("{e}"));
    let cases = wgsl::cases().unwrap();
    for g in [Group::Scenes, Group::SpecularAa, Group::Glints] {
        assert!(cases.iter().any(|c| c.group == g), "no {g:?} scenes");
    }
    let mut failed = Vec::new();
    for case in &cases {
        let name = case.name();
        let r = wgsl::check_loaded(&gpu, &name, &case.scene).unwrap();
        for (side, report) in [("lavapipe", &r.vs_lavapipe), ("Rust", &r.vs_rust)] {
            eprintln!("== against {side}\n{report}");
            assert!(report.coverage.both > 1000, "{name}: too little drawn");
            if case.group == Group::Glints {
                let g = &report.colour.glint;
                assert!(g.pixels > 10_000, "{name}: only {} glint pixels", g.pixels);
                assert!(
                    report.glint_budget().1,
                    "{name} has no measured glint budget in compare::GLINT_BUDGETS"
                );
            }
            for f in report.failures() {
                failed.push(format!("{name} against {side}: {f}"));
            }
        }
    }
    assert!(failed.is_empty(), "disagreements:\n{}", failed.join("\n"));
}
