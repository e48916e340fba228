//! The specular antialiasing filters on hand-made quads: four lanes of half vectors,
//! normals and frames whose fine derivatives are worked out by hand in the comments,
//! and each method's filtered roughness checked against the numbers by hand.
//!
//! Lanes are TL, TR, BL, BR, so `ddx = TR - TL` (top row) and `BR - BL` (bottom row),
//! `ddy = BL - TL` (left column) and `BR - TR` (right column). The frame is the
//! identity in every lane: n = z, t = x, b = y, so `h.xy` in the tangent frame is just
//! `(h.x, h.y)`. The material is isotropic with alpha = 0.1 (alpha^2 = 0.01).

use quadraster::quad::{F4, V3};
use quadraster::shading::brdf::AlphaMatrix;
use quadraster::shading::specular_aa::{SpecularAa, KAPPA};

const A2: f32 = 0.01;

fn frame() -> (V3, V3, V3) {
    (
        V3::splat(glam::Vec3::Z),
        V3::splat(glam::Vec3::X),
        V3::splat(glam::Vec3::Y),
    )
}

/// Unit half vectors whose *slope-space* coordinates `h.xy / h.z` are `xy`.
fn h_slope(xy: [(f32, f32); 4]) -> V3 {
    V3::from_lanes(xy.map(|(x, y)| glam::Vec3::new(x, y, 1.0).normalize()))
}

/// Unit half vectors whose *projected* coordinates `h.xy` are `xy`.
fn h_projected(xy: [(f32, f32); 4]) -> V3 {
    V3::from_lanes(xy.map(|(x, y)| glam::Vec3::new(x, y, (1.0 - x * x - y * y).sqrt())))
}

/// The four lanes of the brief: (0, 0), (0.1, 0), (0, 0.2), (0.1, 0.2). Fine
/// derivatives: ddx = (0.1, 0) in both rows, ddy = (0, 0.2) in both columns.
const LANES: [(f32, f32); 4] = [(0.0, 0.0), (0.1, 0.0), (0.0, 0.2), (0.1, 0.2)];

fn run(method: SpecularAa, h: V3) -> AlphaMatrix {
    let (n, t, b) = frame();
    method.filter(F4::splat(A2), F4::splat(A2), h, n, t, b)
}

/// Every lane within 1e-5 (relative) of the hand value (given to 6 significant digits).
fn assert_lanes(got: F4, want: f32, what: &str) {
    for (i, g) in got.0.iter().enumerate() {
        assert!(
            (g - want).abs() <= 1e-5 * want.abs().max(1e-3),
            "{what}, lane {i}: got {g}, want {want} ({got:?})"
        );
    }
}

/// Kaplanyan 2016 on slope-space half vectors (0,0), (0.1,0), (0,0.2), (0.1,0.2):
/// |ddx hpp| + |ddy hpp| = (0.1 + 0, 0 + 0.2) = (0.1, 0.2); rect = half of it,
/// (0.05, 0.1), under the clamp 0.7; cov = 2 rect^2 = (0.005, 0.02);
/// alpha'^2 = 0.01 + cov = (0.015, 0.03), alpha' = (0.1224745, 0.1732051).
/// Anisotropic although the material is isotropic.
#[test]
fn kaplanyan16_by_hand() {
    let a = run(SpecularAa::KAPLANYAN16, h_slope(LANES));
    assert_lanes(a.xx, 0.015, "alpha_t^2");
    assert_lanes(a.yy, 0.03, "alpha_b^2");
    assert_lanes(a.xy, 0.0, "off-diagonal");
    assert_lanes(a.xx.sqrt(), 0.122_474_5, "alpha_t");
    assert_lanes(a.yy.sqrt(), 0.173_205_1, "alpha_b");
    // With clamp 0.07 the y half extent 0.1 is clamped: cov_y = 2 * 0.07^2 = 0.0098,
    // alpha_b'^2 = 0.0198, alpha_b' = 0.1407125; x is unchanged.
    let a = run(SpecularAa::Kaplanyan16 { clamp: 0.07 }, h_slope(LANES));
    assert_lanes(a.xx, 0.015, "alpha_t^2, clamp 0.07");
    assert_lanes(a.yy, 0.0198, "alpha_b^2, clamp 0.07");
    assert_lanes(a.yy.sqrt(), 0.140_712_5, "alpha_b, clamp 0.07");
    // Slopes (0,0), (2,0), (0,0), (2,0): rect_x = min(2 / 2, 0.7) = 0.7,
    // cov = 0.98, alpha'^2 = 0.99 (no saturate in the 2016 listing: 0.99 < 1 anyway).
    let a = run(
        SpecularAa::KAPLANYAN16,
        h_slope([(0.0, 0.0), (2.0, 0.0), (0.0, 0.0), (2.0, 0.0)]),
    );
    assert_lanes(a.xx, 0.99, "clamped alpha_t^2");
    assert_lanes(a.yy, A2, "untouched alpha_b^2");
}

/// Tokuyoshi 2019 on projected half vectors h.xy = (0,0), (0.1,0), (0,0.2), (0.1,0.2):
/// d = fwidth(h.xy) = (0.1, 0.2); k = min(2 * 0.25 * d^2, 0.18) = (0.005, 0.02);
/// alpha'^2 = (0.015, 0.03): with sigma^2 = 0.25 this is the 2016 covariance, but
/// without dividing by h.z and clamped by kappa.
#[test]
fn tokuyoshi19_by_hand() {
    let a = run(SpecularAa::Tokuyoshi19, h_projected(LANES));
    assert_lanes(a.xx, 0.015, "alpha_t^2");
    assert_lanes(a.yy, 0.03, "alpha_b^2");
    assert_lanes(a.xy, 0.0, "off-diagonal");
    // h.xy = (0,0), (0.9,0), (0,0), (0.9,0): 2 * 0.25 * 0.81 = 0.405, clamped to kappa
    // 0.18: alpha'^2 = 0.19.
    let a = run(
        SpecularAa::Tokuyoshi19,
        h_projected([(0.0, 0.0), (0.9, 0.0), (0.0, 0.0), (0.9, 0.0)]),
    );
    assert_lanes(a.xx, A2 + KAPPA, "kappa-clamped alpha_t^2");
}

/// Tokuyoshi 2021, axis-aligned, same lanes: k = 2 / (2 pi) * d^2 = d^2 / pi =
/// (0.01 / pi, 0.04 / pi) = (0.0031831, 0.0127324); alpha'^2 = (0.0131831, 0.0227324),
/// alpha' = (0.1148177, 0.1507727).
#[test]
fn tokuyoshi21_axis_aligned_by_hand() {
    let a = run(
        SpecularAa::Tokuyoshi21 { axis_aligned: true },
        h_projected(LANES),
    );
    assert_lanes(a.xx, 0.013_183_1, "alpha_t^2");
    assert_lanes(a.yy, 0.022_732_4, "alpha_b^2");
    assert_lanes(a.xx.sqrt(), 0.114_817_7, "alpha_t");
    assert_lanes(a.yy.sqrt(), 0.150_772_7, "alpha_b");
}

/// Tokuyoshi 2021, full matrix, same lanes: du = (0.1, 0), dv = (0, 0.2);
/// K = (1/pi) (du du^T + dv dv^T) = diag(0.0031831, 0.0127324);
/// P = 0.01 / 0.99 = 0.0101010; B = P + K = diag(0.0132841, 0.0228334);
/// A = (B^-1 + I)^-1 = B / (1 + B) per axis = diag(0.0131100, 0.0223237).
#[test]
fn tokuyoshi21_full_by_hand_diagonal() {
    let a = run(
        SpecularAa::Tokuyoshi21 {
            axis_aligned: false,
        },
        h_projected(LANES),
    );
    assert_lanes(a.xx, 0.013_110_0, "A_xx");
    assert_lanes(a.yy, 0.022_323_7, "A_yy");
    assert_lanes(a.xy, 0.0, "A_xy");
}

/// Tokuyoshi 2021, full matrix, sheared footprint: h.xy = (0,0), (0.1,0.1), (0,0.2),
/// (0.1,0.3), so du = ddx h.xy = (0.1, 0.1) in both rows and dv = ddy h.xy = (0, 0.2)
/// in both columns.
/// K = (1/pi) [[0.01, 0.01], [0.01, 0.01 + 0.04]] = [[0.0031831, 0.0031831],
/// [0.0031831, 0.0159155]]; B = P I + K = [[0.0132841, 0.0031831], [0.0031831,
/// 0.0260165]]; det B = 3.35474e-4 (> P^2 = 1.0203e-4: no clamp);
/// m = B / det B + I = [[40.59803, 9.48836], [9.48836, 78.55149]], det m = 3099.007;
/// A = m / det m = [[0.0131003, 0.00306174], [0.00306174, 0.0253473]].
/// (The Gram matrix of du, dv, [[0.02, 0.02], [0.02, 0.04]] / pi, would give another
/// answer: this pins the `du du^T + dv dv^T` convention.)
#[test]
fn tokuyoshi21_full_by_hand_sheared() {
    let a = run(
        SpecularAa::Tokuyoshi21 {
            axis_aligned: false,
        },
        h_projected([(0.0, 0.0), (0.1, 0.1), (0.0, 0.2), (0.1, 0.3)]),
    );
    assert_lanes(a.xx, 0.013_100_3, "A_xx");
    assert_lanes(a.xy, 0.003_061_74, "A_xy");
    assert_lanes(a.yy, 0.025_347_3, "A_yy");
}

/// The normal-variance filter on normals (0,0,1), (0.1,0,1), (0,0.2,1), (0.1,0.2,1):
/// ddx n = (0.1, 0, 0), ddy n = (0, 0.2, 0), |ddx n|^2 + |ddy n|^2 = 0.05;
/// k = 0.05 / (2 pi) = 0.0079577; alpha'^2 = 0.0179577 on both axes, alpha' =
/// 0.1340065. With factor 2: 0.0259155, alpha' = 0.1609829.
#[test]
fn normal_variance_by_hand() {
    let (_, t, b) = frame();
    let n = V3::from_lanes(LANES.map(|(x, y)| glam::Vec3::new(x, y, 1.0)));
    let h = V3::splat(glam::Vec3::Z);
    let a = SpecularAa::NORMAL_VARIANCE.filter(F4::splat(A2), F4::splat(A2), h, n, t, b);
    assert_lanes(a.xx, 0.017_957_7, "alpha_t^2");
    assert_lanes(a.yy, 0.017_957_7, "alpha_b^2");
    assert_lanes(a.xx.sqrt(), 0.134_006_5, "alpha");
    let two = SpecularAa::NormalVariance {
        sigma2: quadraster::shading::specular_aa::NORMAL_VARIANCE_SIGMA2,
        factor: 2.0,
    };
    let a = two.filter(F4::splat(A2), F4::splat(A2), h, n, t, b);
    assert_lanes(a.xx, 0.025_915_5, "alpha^2, factor 2");
    assert_lanes(a.xx.sqrt(), 0.160_982_9, "alpha, factor 2");
}

fn all_methods() -> Vec<SpecularAa> {
    vec![
        SpecularAa::KAPLANYAN16,
        SpecularAa::Tokuyoshi19,
        SpecularAa::Tokuyoshi21 { axis_aligned: true },
        SpecularAa::Tokuyoshi21 {
            axis_aligned: false,
        },
        SpecularAa::NORMAL_VARIANCE,
    ]
}

/// Lanes scaled by `s`: half vectors with slope (and projected) offsets `s * o`, and
/// normals tilted by `s * o`, so every derivative grows with `s`.
fn scaled(s: f32) -> (V3, V3) {
    let o = [(0.02, -0.01), (0.13, 0.04), (-0.05, 0.17), (0.09, 0.21)];
    let h = V3::from_lanes(
        o.map(|(x, y)| glam::Vec3::new(0.1 + s * x, -0.05 + s * y, 1.0).normalize()),
    );
    let n = V3::from_lanes(o.map(|(x, y)| glam::Vec3::new(s * y, s * x, 1.0).normalize()));
    (h, n)
}

/// Each filter widens the roughness monotonically with the derivatives' magnitude
/// (per axis; for the full matrix, its diagonal and determinant) and leaves it as it
/// is where the derivatives are zero.
#[test]
fn filters_widen_monotonically_and_not_at_all_without_derivatives() {
    let (_, t, b) = frame();
    for method in all_methods() {
        for (at2, ab2) in [(0.01f32, 0.01f32), (0.0025, 0.09), (0.5, 0.2)] {
            let (at2, ab2) = (F4::splat(at2), F4::splat(ab2));
            // Zero derivatives: all four lanes equal.
            let (h, n) = scaled(0.0);
            let a = method.filter(at2, ab2, h, n, t, b);
            for i in 0..4 {
                let ok = |g: f32, w: f32| (g - w).abs() <= 1e-5 * w;
                assert!(
                    ok(a.xx.0[i], at2.0[i]) && ok(a.yy.0[i], ab2.0[i]) && a.xy.0[i].abs() < 1e-9,
                    "{method:?}: not unchanged with zero derivatives: {a:?}"
                );
            }
            if !matches!(
                method,
                SpecularAa::Tokuyoshi21 {
                    axis_aligned: false
                }
            ) {
                assert_eq!((a.xx, a.yy), (at2, ab2), "{method:?}: exact when additive");
            }
            let mut prev = a;
            for s in [0.01f32, 0.05, 0.1, 0.3, 0.6, 1.0, 2.0, 4.0] {
                let (h, n) = scaled(s);
                let a = method.filter(at2, ab2, h, n, t, b);
                for i in 0..4 {
                    let grew = |x: F4, p: F4| x.0[i] >= p.0[i] * (1.0 - 1e-6);
                    assert!(
                        grew(a.xx, prev.xx) && grew(a.yy, prev.yy) && grew(a.det(), prev.det()),
                        "{method:?} at scale {s}, lane {i}: {a:?} after {prev:?}"
                    );
                }
                prev = a;
            }
            // And something did widen.
            assert!(
                prev.xx.0[0] > at2.0[0] || prev.yy.0[0] > ab2.0[0],
                "{method:?}: nothing widened: {prev:?}"
            );
        }
    }
}

/// Helper-lane garbage: zero normals, half vectors at or below the horizon, zero
/// frames. Every method stays finite.
#[test]
fn filters_are_finite_on_garbage_lanes() {
    let z = glam::Vec3::ZERO;
    let h = V3::from_lanes([
        glam::Vec3::Z,
        glam::Vec3::X,
        z,
        glam::Vec3::new(0.0, 0.6, -0.8),
    ]);
    let n = V3::from_lanes([glam::Vec3::Z, z, glam::Vec3::Z, glam::Vec3::X]);
    let t = V3::from_lanes([glam::Vec3::X, z, glam::Vec3::X, glam::Vec3::Y]);
    let b = V3::from_lanes([glam::Vec3::Y, z, glam::Vec3::Y, glam::Vec3::Z]);
    for method in all_methods() {
        for a2 in [0.0f32, 1e-12, 0.01, 1.0, f32::NAN] {
            let a = method.filter(F4::splat(a2), F4::splat(a2), h, n, t, b);
            let a = if a2.is_nan() { a.clamped() } else { a };
            for v in [a.xx, a.xy, a.yy] {
                assert!(
                    v.0.iter().all(|x| x.is_finite()),
                    "{method:?} alpha^2 {a2}: {a:?}"
                );
            }
        }
    }
}
