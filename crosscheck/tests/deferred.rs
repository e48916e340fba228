//! quadraster's deferred path (`quadraster::deferred`) against its WGSL port
//! (`crosscheck::deferred`, `deferred.wgsl`) on the deferred scenes, every filter of
//! `DEFERRED_FILTERS` and every footprint source; `crosscheck/charts/deferred.md`
//! records the same measurements:
//!
//! * `lighting_pass_matches_on_quadraster_gbuffer`: the WGSL lighting pass on
//!   quadraster's own G-buffer, so both sides difference the same lane values in
//!   every screen quad, those straddling a silhouette included: each pixel's colour
//!   within `port_tolerance`, interior and edge pixels apart, over at most
//!   `port_budget` pixels.
//! * `deferred_frames_agree_with_wgpu`: each side's own geometry and lighting pass:
//!   the G-buffer's materials within the coverage budget, the colour within the port's
//!   tolerance plus the snap shift over all but `frame_budget` pixels.

use crosscheck::deferred::{self, DeferredGpu, Row, FRAME_UNASSERTED};
use crosscheck::gpu::GpuContext;

fn rows() -> Vec<Row> {
    let gpu = GpuContext::new().unwrap_or_else(|e| panic!("{e}"));
    let dgpu = DeferredGpu::new(&gpu).unwrap_or_else(|e| panic!("{e}"));
    deferred::rows(&gpu, &dgpu).unwrap()
}

#[test]
fn lighting_pass_matches_on_quadraster_gbuffer() {
    let rows = rows();
    let mut failed = Vec::new();
    for r in &rows {
        eprintln!("{:?}", r.port);
        // Every scene has both kinds of quad, so both are checked.
        assert!(
            r.port[0].pixels > 1000 && r.port[1].pixels > 100,
            "{} {} {}: too few pixels ({:?})",
            r.scene,
            r.filter,
            r.source,
            r.port
        );
        failed.extend(r.port_failures());
    }
    assert!(failed.is_empty(), "disagreements:\n{}", failed.join("\n"));
}

#[test]
fn deferred_frames_agree_with_wgpu() {
    let rows = rows();
    let mut failed = Vec::new();
    for r in &rows {
        eprintln!(
            "{} {} {}: {} differ in material of {}, {:?}",
            r.scene, r.filter, r.source, r.coverage, r.covered, r.frame
        );
        if !FRAME_UNASSERTED.contains(&r.scene.as_str()) {
            assert!(
                r.covered > 1000,
                "{}: only {} pixels drawn",
                r.scene,
                r.covered
            );
        }
        failed.extend(r.frame_failures());
    }
    assert!(failed.is_empty(), "disagreements:\n{}", failed.join("\n"));
}
