//! Quad derivatives and interpolation, checked against analytic values. Linear inputs
//! must give the analytic constant; nonlinear ones (x*x, x*y, a per-pixel hash) must
//! show exactly the fine and coarse lane patterns of the Vulkan specification, which
//! linear inputs alone cannot tell apart (the limitation of the conformance tests).

use std::sync::Mutex;

use glam::{Mat4, Vec3, Vec4};
use quadraster::quad::{Derivatives, LaneMask, Quad, F4, V4};
use quadraster::raster::{draw, ClipSpaceVertices, DrawOptions, PipelineState};
use quadraster::target::Target;

const W: u32 = 32;
const H: u32 = 32;

/// Window position (pixel units) with a varying per vertex, w = 1.
fn window_vertex(x: f32, y: f32) -> Vec4 {
    Vec4::new(x / W as f32 * 2.0 - 1.0, 1.0 - y / H as f32 * 2.0, 0.5, 1.0)
}

#[derive(Clone, Debug)]
struct Record {
    x: u32,
    y: u32,
    live: LaneMask,
    coverage: LaneMask,
    values: Vec<F4>,
}

/// Draws the triangles and records, for every shaded quad, what `f` computes.
fn record(vs: &ClipSpaceVertices, f: impl Fn(&Quad) -> Vec<F4> + Sync) -> Vec<Record> {
    let out = Mutex::new(Vec::new());
    let shader = |q: &Quad| {
        out.lock().unwrap().push(Record {
            x: q.x,
            y: q.y,
            live: q.live,
            coverage: q.coverage,
            values: f(q),
        });
        V4::default()
    };
    let idx: Vec<u32> = (0..vs.clip.len() as u32).collect();
    let mut t = Target::new(W, H, [0.0; 4]);
    draw(
        &mut t,
        &PipelineState::default(),
        vs,
        idx.len() as u32,
        &idx,
        &shader,
        DrawOptions::default(),
    )
    .unwrap();
    let mut v = out.into_inner().unwrap();
    v.sort_by_key(|r| (r.y, r.x));
    v
}

/// A triangle whose varying 0 is the linear function `f(x, y)` of window position.
fn linear_triangle(f: impl Fn(f32, f32) -> f32, pts: [(f32, f32); 3]) -> ClipSpaceVertices {
    ClipSpaceVertices {
        clip: pts.iter().map(|&(x, y)| window_vertex(x, y)).collect(),
        varyings: pts.iter().map(|&(x, y)| f(x, y)).collect(),
        stride: 1,
    }
}

#[test]
fn linear_functions_give_the_analytic_constant() {
    let vs = linear_triangle(
        |x, y| 0.25 * x - 0.5 * y + 3.0,
        [(1.0, 1.0), (30.0, 3.0), (5.0, 29.0)],
    );
    let recs = record(&vs, |q| {
        let v = q.varying(0);
        vec![
            v.ddx_fine(),
            v.ddy_fine(),
            v.ddx_coarse(),
            v.ddy_coarse(),
            v.fwidth(),
        ]
    });
    assert!(recs.len() > 50);
    for r in &recs {
        for l in 0..4 {
            // Values near 10 keep ~1e-6 absolute precision; a difference of two is
            // within a few ulps of that.
            assert!((r.values[0].0[l] - 0.25).abs() < 1e-5, "{r:?}");
            assert!((r.values[1].0[l] + 0.5).abs() < 1e-5, "{r:?}");
            assert!((r.values[2].0[l] - 0.25).abs() < 1e-5);
            assert!((r.values[3].0[l] + 0.5).abs() < 1e-5);
            assert!((r.values[4].0[l] - 0.75).abs() < 1e-5);
        }
    }
}

#[test]
fn quads_are_aligned_to_even_coordinates() {
    let vs = linear_triangle(|x, _| x, [(3.3, 1.7), (28.9, 5.1), (7.2, 30.4)]);
    let recs = record(&vs, |q| vec![q.frag_coord().x, q.frag_coord().y]);
    for r in &recs {
        assert!(r.x % 2 == 0 && r.y % 2 == 0, "quad at {},{}", r.x, r.y);
        assert_eq!(
            r.values[0],
            F4::new(
                r.x as f32 + 0.5,
                r.x as f32 + 1.5,
                r.x as f32 + 0.5,
                r.x as f32 + 1.5
            )
        );
        assert_eq!(
            r.values[1],
            F4::new(
                r.y as f32 + 0.5,
                r.y as f32 + 0.5,
                r.y as f32 + 1.5,
                r.y as f32 + 1.5
            )
        );
    }
}

#[test]
fn nonlinear_values_show_the_fine_and_coarse_lane_patterns() {
    let vs = linear_triangle(|x, _| x, [(-4.0, -4.0), (60.0, -4.0), (-4.0, 60.0)]);
    let hash = |x: f32, y: f32| {
        let mut h = (x as u32).wrapping_mul(0x9E37_79B9) ^ (y as u32).wrapping_mul(0x85EB_CA6B);
        h ^= h >> 15;
        h = h.wrapping_mul(0x2C1B_3C6D);
        (h >> 8) as f32 / (1 << 24) as f32
    };
    let recs = record(&vs, |q| {
        let p = q.frag_coord();
        let xx = p.x * p.x;
        let xy = p.x * p.y;
        let hv = F4(std::array::from_fn(|l| hash(p.x.0[l], p.y.0[l])));
        vec![
            xx.ddx_fine(),
            xx.ddy_fine(),
            xx.ddx_coarse(),
            xy.ddx_fine(),
            xy.ddy_fine(),
            xy.ddx_coarse(),
            xy.ddy_coarse(),
            hv.ddx_fine(),
            hv.ddy_fine(),
            hv.ddx_coarse(),
            hv.ddy_coarse(),
            hv,
        ]
    });
    assert!(recs.len() >= 200);
    for r in &recs {
        let (x0, y0) = (r.x as f32 + 0.5, r.y as f32 + 0.5);
        let (x1, y1) = (x0 + 1.0, y0 + 1.0);
        // x*x: fine ddx is (x+1)^2 - x^2 in both rows; it does not vary with y.
        let dxx = x1 * x1 - x0 * x0;
        assert_eq!(r.values[0], F4::splat(dxx));
        assert_eq!(r.values[1], F4::ZERO);
        assert_eq!(r.values[2], F4::splat(dxx));
        // x*y: fine ddx differs between the rows (y0 vs y1), coarse takes the top row.
        assert_eq!(
            r.values[3],
            F4::new(
                x1 * y0 - x0 * y0,
                x1 * y0 - x0 * y0,
                x1 * y1 - x0 * y1,
                x1 * y1 - x0 * y1
            )
        );
        assert_eq!(
            r.values[4],
            F4::new(
                x0 * y1 - x0 * y0,
                x1 * y1 - x1 * y0,
                x0 * y1 - x0 * y0,
                x1 * y1 - x1 * y0
            )
        );
        assert_eq!(r.values[5], F4::splat(x1 * y0 - x0 * y0));
        assert_eq!(r.values[6], F4::splat(x0 * y1 - x0 * y0));
        // Hash: every lane pattern of the spec, exactly.
        let h = r.values[11].0;
        assert_eq!(
            r.values[7],
            F4::new(h[1] - h[0], h[1] - h[0], h[3] - h[2], h[3] - h[2])
        );
        assert_eq!(
            r.values[8],
            F4::new(h[2] - h[0], h[3] - h[1], h[2] - h[0], h[3] - h[1])
        );
        assert_eq!(r.values[9], F4::splat(h[1] - h[0]));
        assert_eq!(r.values[10], F4::splat(h[2] - h[0]));
        assert_eq!(h[0], hash(x0, y0));
        assert_eq!(h[3], hash(x1, y1));
    }
}

#[test]
fn helper_lanes_carry_extrapolated_values() {
    // A thin sliver: many quads have only some lanes covered. Vertices sit on the 1/256
    // grid so snapping does not move the plane.
    let f = |x: f32, y: f32| 2.0 * x + 3.0 * y + 1.0;
    let vs = linear_triangle(f, [(0.25, 0.375), (31.0, 8.0), (0.75, 4.0)]);
    let recs = record(&vs, |q| {
        vec![
            q.varying(0),
            q.frag_coord().x,
            q.frag_coord().y,
            q.varying(0).ddx_fine(),
        ]
    });
    let partial: Vec<_> = recs
        .iter()
        .filter(|r| r.coverage != LaneMask::ALL)
        .collect();
    assert!(
        partial.len() > 10,
        "the sliver should leave partly covered quads"
    );
    for r in partial {
        assert_eq!(r.live, r.coverage);
        for l in 0..4 {
            let want = f(r.values[1].0[l], r.values[2].0[l]);
            // Helper lanes included: each lane holds the plane at its own centre.
            assert!(
                (r.values[0].0[l] - want).abs() < 1e-4 * want.abs().max(1.0),
                "lane {l} of {r:?}"
            );
            assert!((r.values[3].0[l] - 2.0).abs() < 1e-3);
        }
    }
}

#[test]
fn helper_mask_reports_uncovered_lanes() {
    let vs = linear_triangle(|x, _| x, [(0.5, 0.5), (1.0, 0.5), (0.5, 1.0)]);
    let recs = record(&vs, |q| vec![F4::splat(q.helper_mask().0 as f32)]);
    // Only pixel (0,0)'s centre is inside (on the top and left edges).
    assert_eq!(recs.len(), 1);
    assert_eq!(recs[0].coverage, LaneMask(1));
    assert_eq!(recs[0].values[0], F4::splat(0b1110 as f32));
}

#[test]
fn perspective_correct_interpolation_matches_the_analytic_value() {
    // A plane y = -1 seen in perspective; varying = world z. At each pixel the ray
    // through the centre hits the plane at a z we can compute in f64.
    let w = 64u32;
    let h = 64u32;
    let fov = 1.0f32;
    let proj = Mat4::perspective_rh(fov, 1.0, 0.1, 100.0);
    let m = proj;
    let corners = [
        Vec3::new(-4.0, -1.0, -1.0),
        Vec3::new(4.0, -1.0, -1.0),
        Vec3::new(4.0, -1.0, -20.0),
        Vec3::new(-4.0, -1.0, -20.0),
    ];
    let mut clip = Vec::new();
    let mut var = Vec::new();
    for &i in &[0usize, 1, 2, 0, 2, 3] {
        clip.push(m * corners[i].extend(1.0));
        var.push(corners[i].z);
    }
    let vs = ClipSpaceVertices {
        clip,
        varyings: var,
        stride: 1,
    };
    let out = Mutex::new(Vec::new());
    let shader = |q: &Quad| {
        out.lock()
            .unwrap()
            .push((q.x, q.y, q.live, q.varying(0), q.varying_linear(0)));
        V4::default()
    };
    let mut t = Target::new(w, h, [0.0; 4]);
    draw(
        &mut t,
        &PipelineState::default(),
        &vs,
        6,
        &[0, 1, 2, 3, 4, 5],
        &shader,
        DrawOptions::default(),
    )
    .unwrap();
    let tan = (fov as f64 / 2.0).tan();
    let mut checked = 0;
    let mut max_linear_err = 0f64;
    for (qx, qy, live, v, lin) in out.into_inner().unwrap() {
        for l in 0..4 {
            if !live.contains(l) {
                continue;
            }
            let px = (qx + (l as u32 & 1)) as f64 + 0.5;
            let py = (qy + (l as u32 >> 1)) as f64 + 0.5;
            let ndc_y = 1.0 - 2.0 * py / h as f64;
            let _ = px;
            // Ray direction (.., ndc_y * tan, -1) hits y = -1 at t = 1 / (-ndc_y * tan).
            let z_at = |py: f64| -1.0 / (-(1.0 - 2.0 * py / h as f64) * tan);
            let z = z_at(py);
            let _ = ndc_y;
            let got = v.0[l] as f64;
            // Snapping moves vertices by up to 1/512 px: allow what that shift does to
            // the analytic value, plus float rounding.
            let tol = (z_at(py + 1.0 / 256.0) - z).abs() + 1e-5 * z.abs();
            assert!(
                (got - z).abs() < tol,
                "pixel {px},{py}: {got} vs {z} (tol {tol})"
            );
            max_linear_err = max_linear_err.max((lin.0[l] as f64 - z).abs());
            checked += 1;
        }
    }
    assert!(checked > 500);
    // And screen-linear interpolation really is different (so the test can fail).
    assert!(
        max_linear_err > 1.0,
        "linear interpolation error only {max_linear_err}"
    );
}

#[test]
fn depth_test_turns_failed_lanes_into_helpers() {
    // Two overlapping triangles; the second is behind the first where they overlap.
    let mut clip: Vec<Vec4> = [(0.0, 0.0), (32.0, 0.0), (0.0, 32.0)]
        .iter()
        .map(|&(x, y)| window_vertex(x, y))
        .collect();
    let behind: Vec<Vec4> = [(4.0, 4.0), (31.0, 4.0), (4.0, 31.0)]
        .iter()
        .map(|&(x, y)| {
            let mut v = window_vertex(x, y);
            v.z = 0.9;
            v
        })
        .collect();
    clip.extend(behind);
    let vs = ClipSpaceVertices {
        clip,
        varyings: vec![],
        stride: 0,
    };
    let out = Mutex::new(Vec::new());
    let shader = |q: &Quad| {
        out.lock()
            .unwrap()
            .push((q.primitive_id, q.coverage, q.live));
        V4::default()
    };
    let mut t = Target::new(W, H, [0.0; 4]);
    let stats = draw(
        &mut t,
        &PipelineState::default(),
        &vs,
        6,
        &[0, 1, 2, 3, 4, 5],
        &shader,
        DrawOptions::default(),
    )
    .unwrap();
    let recs = out.into_inner().unwrap();
    assert!(stats.quads.quads_depth_culled > 0);
    // Quads of the second triangle that were shaded have live lanes only outside the first.
    assert!(recs
        .iter()
        .any(|&(p, c, l)| p == 1 && l != c && !l.is_empty()));
}
