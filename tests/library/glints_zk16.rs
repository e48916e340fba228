//! Zirr & Kaplanyan 2016 glints: statistics (expectation, variance, noise falling with
//! the footprint, convergence), continuity across levels, texture-space anchoring,
//! robustness, determinism, and the scene-file integration. The tests named
//! `published_*` hold the plain name, `zirr-kaplanyan16` (NVIDIA's example code); the
//! others hold `zirr-kaplanyan16-stable`, whose functions (`evaluate_lane`,
//! `cell_draw`, `quantised_p`) they call.
//!
//! Run with `--nocapture` to see the measured numbers.

use std::f32::consts::FRAC_PI_2;
use std::path::Path;

use glam::{Vec2, Vec3};
use quadraster::quad::{V2, V3};
use quadraster::scene::Scene;
use quadraster::shading::glints::binomial::binomial;
use quadraster::shading::glints::footprint::MAX_CELLS;
use quadraster::shading::glints::footprint::{Cell, Footprint};
use quadraster::shading::glints::zirr_kaplanyan16::{
    cell_draw, evaluate_lane, quantised_p, smooth_d, Biscale, ZirrKaplanyan16Stable, BIN_VARIANCE,
    SNOW,
};
use quadraster::shading::glints::{GlintInput, GlintMethod, GlintNdf, GlintParams};

/// Test material: no size variation and no dynamic-range clamp, so the glint NDF is
/// unbiased and its variance is the binomial's alone.
fn params(density: f32, seed: u32) -> GlintParams {
    GlintParams {
        density,
        micro_roughness: 0.02,
        roughness: 0.5,
        anisotropic_roughness: None,
        search_cone: 0.01,
        size_variation: 1.0,
        dynamic_range: 1e9,
        seed,
    }
}

fn half() -> Vec3 {
    Vec3::new(0.2, -0.1, 1.0).normalize()
}

fn iso(w: f32) -> (Vec2, Vec2) {
    (Vec2::new(w, 0.0), Vec2::new(0.0, w))
}

fn d(p: &GlintParams, uv: Vec2, w: f32) -> f32 {
    let (dx, dy) = iso(w);
    evaluate_lane(p, uv, dx, dy, half()).0
}

fn mean_var(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, v)
}

/// The variance of one bin's count among `n` with probability `p` as the kernel draws
/// it (the two quantised binomials from one uniform, interpolated), by quadrature over
/// the uniform, times the bin crossfade's factor `BIN_VARIANCE`: the variance of a
/// cell's count over seeds. (The plain binomial's `n p (1 - p)` differs from the
/// interpolated draw's by up to a few percent where `n p ~ 1`.)
fn cell_count_variance(n: f32, p: f32) -> f64 {
    let (hi, lo, t) = quantised_p(p);
    let k = 200_000;
    let (mut s1, mut s2) = (0.0f64, 0.0f64);
    for i in 0..k {
        let u = ((i as f64 + 0.5) / k as f64) as f32;
        let c = (1.0 - t) as f64 * binomial(n, hi, u) as f64 + t as f64 * binomial(n, lo, u) as f64;
        s1 += c;
        s2 += c * c;
    }
    let (m1, m2) = (s1 / k as f64, s2 / k as f64);
    (m2 - m1 * m1) * BIN_VARIANCE as f64
}

/// The draw of the cell of level `level` around `uv` (for p and N).
fn draw_at(
    p: &GlintParams,
    uv: Vec2,
    level: i32,
) -> quadraster::shading::glints::zirr_kaplanyan16::CellDraw {
    let s = (level as f32).exp2();
    let cell = Cell {
        level,
        ix: (uv.x / s).floor() as i64,
        iy: (uv.y / s).floor() as i64,
        weight: 1.0,
    };
    cell_draw(p, &Biscale::new(p), &cell, half())
}

#[test]
fn expectation_is_the_smooth_ndf() {
    // Positions 0.1 apart (the footprint and its cells are under 0.04 wide) and
    // distinct seeds: the M samples are independent, so the sample mean's standard
    // error is s / sqrt(M) with s the sample standard deviation; 5 of them is the
    // tolerance (a 1 in 1.7 million false alarm for a normal mean).
    let dg = smooth_d(&params(1.0, 0), half()) as f64;
    for (density, w) in [(3.3e5f32, 0.013f32), (3.0e6, 0.021), (5e4, 0.0071)] {
        let mut xs = Vec::new();
        for seed in 0..6u32 {
            let p = params(density, seed * 7919 + 1);
            for i in 0..60 {
                for j in 0..60 {
                    let uv = Vec2::new(0.1 * i as f32 + 0.031, 0.1 * j as f32 - 2.717);
                    xs.push(d(&p, uv, w) as f64);
                }
            }
        }
        let (m, v) = mean_var(&xs);
        let se = (v / xs.len() as f64).sqrt();
        let np = draw_at(&params(density, 0), Vec2::ZERO, w.log2().floor() as i32);
        eprintln!(
            "expectation: density {density:e} width {w}: mean {m:.5} vs D_g {dg:.5}, \
             SE {se:.5}, tol {:.5}, eN p (fine cell) {:.3}, M {}",
            5.0 * se,
            np.expected * np.p,
            xs.len()
        );
        assert!((m - dg).abs() < 5.0 * se, "mean {m} vs {dg} (SE {se})");
    }
}

#[test]
fn variance_over_seeds_is_the_binomials() {
    // A footprint one cell of level -4 wide (1/16, centred, width 1.0001/16 so the
    // level is just past -4: the coarser grid weighs 1.4e-4, the neighbours 5e-5).
    // D = k / (eN h.z Omega) with k the cell's count, N = eN an integer, so
    // Var D = Var k / (eN h.z Omega)^2, with Var k the interpolated binomial's times the
    // bin crossfade's factor (`cell_count_variance`), close to N p (1 - p) BIN_VARIANCE.
    // Tolerance: the sample variance over M seeds has standard error about
    // var sqrt((2 + 1 / (N p (1 - p))) / M) (binomial kurtosis), 5 of them, plus
    // Sheppard's 1/12 (rounding) in the normal branch and 1e-3 for the leaks.
    let s = 1.0 / 16.0;
    let w = s * 1.0001;
    let uv = Vec2::new(5.5 * s, -3.5 * s);
    for k in [1000.0f32, 20_000.0] {
        let density = k / (s * s);
        let m = 20_000u32;
        let xs: Vec<f64> = (0..m)
            .map(|seed| d(&params(density, seed), uv, w) as f64)
            .collect();
        let draw = draw_at(&params(density, 0), uv, -4);
        assert_eq!(draw.n, k);
        let dg = smooth_d(&params(density, 0), half()) as f64;
        let (np, p) = ((draw.n * draw.p) as f64, draw.p as f64);
        let unit = dg / np; // D per reflecting microdetail
        let want = cell_count_variance(draw.n, draw.p) * unit * unit;
        let binomial_var = np * (1.0 - p) * unit * unit;
        let sheppard = if np >= 16.0 { unit * unit / 12.0 } else { 0.0 };
        let (mean, var) = mean_var(&xs);
        let tol = 5.0 * want * ((2.0 + 1.0 / (np * (1.0 - p))) / m as f64).sqrt()
            + sheppard
            + 1e-3 * want;
        eprintln!(
            "variance: N {k} p {p:.5} N p {np:.2}: mean {mean:.5} (D_g {dg:.5}), \
             variance {var:.6} vs the interpolated draw's x BIN_VARIANCE {want:.6} \
             (N p (1-p) / (eN h.z Omega)^2 = {binomial_var:.6}), tol {tol:.6} \
             (half, as the missing sqrt(2) gives: {:.6})",
            want / 2.0
        );
        assert!(
            (var - want).abs() < tol,
            "variance {var} vs {want} (tol {tol})"
        );
    }
}

#[test]
fn relative_noise_falls_like_the_binomial() {
    // One centred cell per footprint at levels -7 .. -2: eN grows 4x a level, and the
    // relative standard deviation over seeds follows sqrt((1 - p) / (N p)) (times the
    // crossfade's sqrt(BIN_VARIANCE), with the interpolated draw's variance), within 5
    // standard errors of a standard deviation (s / sqrt(2M), relative 1 / sqrt(2M)).
    let density = 2e6;
    let m = 6000u32;
    let mut last = f64::INFINITY;
    for level in -7..=-2 {
        let s = (level as f32).exp2();
        let w = s * 1.0001;
        let uv = Vec2::new(3.5 * s, 7.5 * s);
        let xs: Vec<f64> = (0..m)
            .map(|seed| d(&params(density, seed), uv, w) as f64)
            .collect();
        let (mean, var) = mean_var(&xs);
        let rel = var.sqrt() / mean;
        let draw = draw_at(&params(density, 0), uv, level);
        let np = (draw.n * draw.p) as f64;
        let want = cell_count_variance(draw.n, draw.p).sqrt() / np;
        let tol = want * (5.0 / (2.0 * m as f64).sqrt() + 0.01);
        eprintln!(
            "noise: level {level} eN {:.0} N p {np:.2}: relative sd {rel:.4} vs \
             sqrt((1-p)/(N p)) {want:.4} (tol {tol:.4})",
            draw.expected
        );
        assert!((rel - want).abs() < tol, "level {level}: {rel} vs {want}");
        assert!(rel < last);
        last = rel;
    }
}

#[test]
fn large_footprints_converge_to_the_smooth_ndf() {
    let p = params(1e5, 3);
    let dg = smooth_d(&p, half());
    let mut errs = Vec::new();
    for e in [-9, -7, -5, -3, -1, 1, 3, 5] {
        let w = (e as f32).exp2() * 1.3;
        let mut worst = 0.0f32;
        for i in 0..20 {
            let uv = Vec2::new(0.37 * i as f32, 1.0 - 0.11 * i as f32);
            worst = worst.max((d(&p, uv, w) - dg).abs() / dg);
        }
        eprintln!("convergence: width {w:.5}: worst relative error {worst:.4}");
        errs.push(worst);
    }
    assert!(errs[0] > 0.5, "small footprints should sparkle");
    assert!(*errs.last().unwrap() < 2e-3);
    assert!(errs.windows(2).all(|e| e[1] < e[0] * 1.2));
}

#[test]
fn no_jump_as_the_level_crosses_an_integer() {
    // Sweep the width geometrically over 0.01 .. 0.04 (levels -5.64 .. -3.64, two
    // integer crossings) in 4000 steps (0.035% each): the largest step is a small part
    // of the swept range; a hard level switch would jump by a sizeable part of it.
    let dense = [
        Vec2::new(0.123, 0.456),
        Vec2::new(-3.21, 1.7),
        Vec2::new(9.01, -0.3),
    ];
    let sparse = [Vec2::new(0.77, 0.05), Vec2::new(4.4, -2.2)];
    let cases = dense
        .iter()
        .map(|&uv| (params(2e6, 11), uv))
        .chain(sparse.iter().map(|&uv| (params(3e5, 12), uv)));
    for (p, uv) in cases {
        let n = 4000;
        let vals: Vec<f32> = (0..=n)
            .map(|i| d(&p, uv, 0.01 * 4f32.powf(i as f32 / n as f32)))
            .collect();
        let lo = vals.iter().cloned().fold(f32::INFINITY, f32::min);
        let hi = vals.iter().cloned().fold(0.0, f32::max);
        let step = vals
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f32::max);
        eprintln!(
            "continuity, density {:e} at {uv}: range {lo:.4} .. {hi:.4}, largest step {step:.5}",
            p.density
        );
        assert!(step < 0.01 * (hi - lo), "step {step} over range {lo}..{hi}");
    }
}

#[test]
fn sparkles_are_anchored_in_texture_space() {
    // Shifting the footprint by 1% of its width keeps the same cells and the same
    // draws (bit for bit): only the overlap weights move, so D changes by at most
    // sum |dw| * max D_c.
    let p = params(3e5, 5);
    let (dx, dy) = iso(0.013);
    let h = half();
    let b = Biscale::new(&p);
    let mut moved = 0;
    for i in 0..400 {
        let uv = Vec2::new(0.07 * i as f32 + 0.0123, 0.5 - 0.03 * i as f32);
        let shifted = uv + Vec2::new(1.3e-4, -0.9e-4);
        let cells = |c: Vec2| {
            let mut v = Vec::new();
            Footprint::new(c, dx, dy).for_each_cell(|cell| v.push(cell));
            v
        };
        let (a, s) = (cells(uv), cells(shifted));
        if a.len() != s.len()
            || a.iter()
                .zip(&s)
                .any(|(x, y)| (x.level, x.ix, x.iy) != (y.level, y.ix, y.iy))
        {
            continue; // the shift crossed a cell edge
        }
        moved += 1;
        let mut dw = 0.0f32;
        let mut dmax = 0.0f32;
        for (x, y) in a.iter().zip(&s) {
            let (cx, cy) = (cell_draw(&p, &b, x, h), cell_draw(&p, &b, y, h));
            assert_eq!(cx.d.to_bits(), cy.d.to_bits());
            dw += (x.weight - y.weight).abs();
            dmax = dmax.max(cx.d);
        }
        let (d0, d1) = (
            evaluate_lane(&p, uv, dx, dy, h).0,
            evaluate_lane(&p, shifted, dx, dy, h).0,
        );
        assert!((d1 - d0).abs() <= dw * dmax * 1.001 + 1e-6, "{d0} -> {d1}");
    }
    assert!(moved > 300, "{moved}");
}

#[test]
fn grazing_and_degenerate_inputs_are_finite() {
    let p = SNOW;
    let nan = f32::NAN;
    let footprints = [
        (Vec2::ZERO, Vec2::ZERO),
        (Vec2::splat(nan), Vec2::splat(nan)),
        (Vec2::splat(f32::INFINITY), Vec2::ZERO),
        (Vec2::splat(1e30), Vec2::splat(-1e30)),
        (Vec2::new(0.01, 0.0), Vec2::new(0.0, 1e-9)),
        iso(1e-3),
    ];
    for (dx, dy) in footprints {
        for t in [0.0f32, 0.5, 1.2, 1.5, FRAC_PI_2 - 1e-4, FRAC_PI_2, 1.6, 3.0] {
            let h = Vec3::new(t.sin(), 0.0, t.cos());
            for uv in [Vec2::new(0.3, 0.7), Vec2::splat(nan), Vec2::splat(1e20)] {
                let (v, cells, level) = evaluate_lane(&p, uv, dx, dy, h);
                assert!(v.is_finite() && v >= 0.0, "{v} at {uv} {dx} {dy} {h}");
                assert!(cells as usize <= MAX_CELLS && level.is_finite());
            }
        }
        let (v, _, _) = evaluate_lane(&p, Vec2::ONE, dx, dy, Vec3::splat(nan));
        assert_eq!(v, 0.0);
    }
}

#[test]
fn repeated_calls_give_the_same_bits() {
    let p = SNOW;
    let uv = V2::from_lanes([
        Vec2::new(0.1, 0.2),
        Vec2::new(0.1003, 0.2),
        Vec2::new(0.1, 0.2004),
        Vec2::new(0.1003, 0.2004),
    ]);
    let input = GlintInput {
        uv,
        duv_dx: V2::splat(Vec2::new(3e-4, 0.0)),
        duv_dy: V2::splat(Vec2::new(0.0, 4e-4)),
        h: V3::splat(half()),
        l_dot_h: None,
    };
    let a = ZirrKaplanyan16Stable.evaluate(&p, &input);
    let b = GlintMethod::ZirrKaplanyan16Stable
        .ndf()
        .evaluate(&p, &input);
    for i in 0..4 {
        assert_eq!(a.d.0[i].to_bits(), b.d.0[i].to_bits());
        let (v, c, l) = evaluate_lane(
            &p,
            uv.lane(i),
            Vec2::new(3e-4, 0.0),
            Vec2::new(0.0, 4e-4),
            half(),
        );
        assert_eq!(v.to_bits(), a.d.0[i].to_bits());
        assert_eq!(c, a.cells[i]);
        assert_eq!(l.to_bits(), a.level.0[i].to_bits());
    }
}

const MATERIAL_HEAD: &str = "[[materials]]\nname = \"g\"\n";

fn load(material: &str) -> Result<Scene, String> {
    let text =
        format!("{MATERIAL_HEAD}{material}\n[[objects]]\nshape = \"plane\"\nmaterial = \"g\"\n");
    Scene::from_toml_str(&text, Path::new("tests/fixtures/scene.toml")).map_err(|e| e.to_string())
}

#[test]
fn scene_files_ask_for_glints() {
    let s = load("glints = \"snow\"\nglint_density = 1e6\nglint_seed = 9\n").unwrap();
    let g = s.materials[0].glints.expect("glints");
    assert_eq!(g.method, GlintMethod::ZirrKaplanyan16);
    assert_eq!(g.params.density, 1e6);
    assert_eq!(g.params.seed, 9);
    assert_eq!(g.params.roughness, 0.6);
    assert_eq!(s.materials[0].roughness, 0.6);
    let s = load("glints = \"sand\"\nroughness = 0.3\n").unwrap();
    assert_eq!(s.materials[0].glints.unwrap().params.roughness, 0.3);
    let s = load("glints = \"brushed-metal\"\nglint_method = \"zirr-kaplanyan16\"\n").unwrap();
    assert!(s.materials[0].anisotropic_roughness.is_some());
    assert!(s.objects[0].mesh.tangents.len() == s.objects[0].mesh.positions.len());
    assert!(load("glints = \"glitter\"\n").is_ok());
    assert!(load("").unwrap().materials[0].glints.is_none());

    let s = load("glints = \"snow\"\nglint_method = \"deliot-belcour23\"\n").unwrap();
    assert_eq!(
        s.materials[0].glints.unwrap().method,
        GlintMethod::DeliotBelcour23
    );
    let e = load("glint_density = 3\n").unwrap_err();
    assert!(
        e.contains("glint_density") && e.contains("only used with glints"),
        "{e}"
    );
    let e = load("glints = \"snow\"\nglint_sparkle = 3\n").unwrap_err();
    assert!(e.contains("glint_sparkle"), "{e}");
    let e = load("glints = \"ice\"\n").unwrap_err();
    assert!(e.contains("ice"), "{e}");
    // The published size variation `mls = 1 + variation erfinv(..)` takes 0 for none.
    assert!(load("glints = \"snow\"\nglint_size_variation = 0\n").is_ok());
    let s = load("glints = \"snow\"\nglint_method = \"zirr-kaplanyan16-stable\"\n").unwrap();
    assert_eq!(
        s.materials[0].glints.unwrap().method,
        GlintMethod::ZirrKaplanyan16Stable
    );
    let e = load("glints = \"snow\"\nglint_size_variation = -0.5\n").unwrap_err();
    assert!(e.contains("glint_size_variation"), "{e}");
    // Glints with NDF filtering: accepted, the filter kept, the NDF still Beckmann.
    let s = load("glints = \"snow\"\nspecular_aa = \"tokuyoshi21\"\n").unwrap();
    assert_eq!(s.materials[0].specular_aa.name(), "tokuyoshi21");
    assert!(s.materials[0].glints.is_some());
    assert_eq!(s.materials[0].ndf, quadraster::shading::brdf::Ndf::Beckmann);
}

#[test]
fn size_variation_keeps_the_expectation() {
    // The mean size of the reflecting microdetails is lognormal with E = 1, so the
    // expectation stays D_g; only the noise grows. Same 5-standard-error tolerance.
    let dg = smooth_d(&params(1.0, 0), half()) as f64;
    let mut xs = Vec::new();
    for seed in 0..6u32 {
        let p = GlintParams {
            size_variation: 100.0,
            ..params(3.0e6, seed * 104_729 + 5)
        };
        for i in 0..60 {
            for j in 0..60 {
                let uv = Vec2::new(0.1 * i as f32 - 1.3, 0.1 * j as f32 + 0.77);
                xs.push(d(&p, uv, 0.021) as f64);
            }
        }
    }
    let (m, v) = mean_var(&xs);
    let se = (v / xs.len() as f64).sqrt();
    eprintln!(
        "size variation 100: mean {m:.5} vs D_g {dg:.5}, SE {se:.5}, tol {:.5}",
        5.0 * se
    );
    assert!((m - dg).abs() < 5.0 * se, "mean {m} vs {dg} (SE {se})");
}

/// The two methods size their cells alike: Zirr & Kaplanyan's fractional level (the
/// example code's `log2` of the footprint's extent, measured across the band) equals
/// Deliot & Belcour's (`log2` of the footprint ellipse's capped minor half-axis) for an
/// isotropic footprint at every rotation and for an axis-aligned anisotropic one up to
/// the cap, so the finer grids' cells of both are 1/2 to 1 footprint wide.
#[test]
fn both_methods_size_cells_by_the_footprint() {
    use quadraster::shading::glints::deliot_belcour23::{footprint_ellipse, grid_blend};
    let db23 = |dx: Vec2, dy: Vec2| grid_blend(footprint_ellipse(dx.into(), dy.into())).level;
    for k in 0..=36 {
        let a = (k as f32 * 2.5).to_radians();
        for w in [1e-4f32, 3.7e-3, 0.21] {
            let dx = Vec2::new(a.cos(), a.sin()) * w;
            let dy = Vec2::new(-a.sin(), a.cos()) * w;
            let zk = Footprint::new(Vec2::splat(0.4), dx, dy).level;
            assert!(
                (zk - db23(dx, dy)).abs() < 1e-3,
                "{a} rad, {w}: {zk} vs {}",
                db23(dx, dy)
            );
            assert!((zk - w.log2()).abs() < 1e-3);
        }
    }
    for aniso in [1.0f32, 2.0, 5.5, 16.0, 40.0] {
        let (dx, dy) = (Vec2::new(0.01 * aniso, 0.0), Vec2::new(0.0, 0.01));
        let zk = Footprint::new(Vec2::ZERO, dx, dy).level;
        assert!((zk - db23(dx, dy)).abs() < 1e-3, "anisotropy {aniso}: {zk}");
    }
}

// ---------------------------------------------------------------------------------
// The published kernel (`zirr-kaplanyan16`).

mod published {
    use super::*;
    use quadraster::shading::glints::zirr_kaplanyan16::published::{
        approx_binomial, lane_visit, LaneSetup, MAX_COLUMNS,
    };
    use quadraster::shading::glints::zirr_kaplanyan16::ZirrKaplanyan16;

    /// `dot(l, h)` of the tests' light.
    const LDH: f32 = 0.9;

    /// The statistics material with the example's "no size variation", 0 (its
    /// `mls = 1 + variation erfinv(..)`; the stable variant's 1).
    fn params(density: f32, seed: u32) -> GlintParams {
        GlintParams {
            size_variation: 0.0,
            ..super::params(density, seed)
        }
    }

    fn d(p: &GlintParams, uv: Vec2, w: f32) -> f32 {
        let (dx, dy) = iso(w);
        lane_visit(p, uv, dx, dy, half(), Some(LDH), None, |_| {}).0
    }

    /// The expectation of a draw: `mix(pi alpha_m^2 D_g, 1, push) / (pi alpha_m^2)`.
    /// The published search-area push (`cone^2 / (4 dot(l, h) h.z)`, 2.8e-5 here)
    /// raises it above `D_g` (by 2.0% here): the mean tests compare with it, not D_g.
    fn mean_d(p: &GlintParams) -> f64 {
        LaneSetup::new(p, half(), Some(LDH), None).mean_d()
    }

    #[test]
    fn published_expectation_is_the_pushed_smooth_ndf() {
        // As `expectation_is_the_smooth_ndf`, with the pushed expectation; the
        // example's log-p weights of the quantised p bias the mean of the binomial
        // branch by up to +0.14% (0.9^f against 1 - 0.1 f), allowed on top.
        let dg = smooth_d(&params(1.0, 0), half()) as f64;
        let want = mean_d(&params(1.0, 0));
        for (density, w) in [(3.3e5f32, 0.013f32), (3.0e6, 0.021), (5e4, 0.0071)] {
            let mut xs = Vec::new();
            for seed in 0..6u32 {
                let p = params(density, seed * 7919 + 1);
                for i in 0..60 {
                    for j in 0..60 {
                        let uv = Vec2::new(0.1 * i as f32 + 0.031, 0.1 * j as f32 - 2.717);
                        xs.push(d(&p, uv, w) as f64);
                    }
                }
            }
            let (m, v) = mean_var(&xs);
            let se = (v / xs.len() as f64).sqrt();
            let tol = 5.0 * se + 1.4e-3 * want;
            eprintln!(
                "published expectation: density {density:e} width {w}: mean {m:.5} vs \
                 pushed {want:.5} (D_g {dg:.5}), SE {se:.5}, tol {tol:.5}"
            );
            assert!((m - want).abs() < tol, "mean {m} vs {want} (SE {se})");
        }
        // The push is what separates the mean from D_g. The expectation is computed,
        // not sampled, so the bound is the rounding of the measured `PUSH_RAISE`
        // (docs/glints.md quotes it).
        let raise = want / dg - 1.0;
        eprintln!("published expectation: the push raises it {raise:.5} above D_g");
        assert!((raise - PUSH_RAISE).abs() < 5e-6, "{want} vs {dg}: {raise}");
    }

    /// `mean_d / D_g - 1` on the test material, as measured (docs/glints.md quotes it).
    const PUSH_RAISE: f64 = 0.01968;

    /// The variance of one cell's count over the uniform, by quadrature, as the
    /// published draw makes it (normal branch above N p = 5, else the two quantised
    /// binomials mixed by log p).
    fn count_variance(n: f64, p: f64) -> f64 {
        let k = 200_000;
        let (mut s1, mut s2) = (0.0f64, 0.0f64);
        for i in 0..k {
            let c = approx_binomial((i as f64 + 0.5) / k as f64, n, p);
            s1 += c;
            s2 += c * c;
        }
        let (m1, m2) = (s1 / k as f64, s2 / k as f64);
        m2 - m1 * m1
    }

    /// The normal branch's variance (by quadrature) against `N p (1 - p)`, relative:
    /// measured -2.85e-5 at `N p = 29.45`, the bound 3.5x that (the module doc of
    /// `zirr_kaplanyan16` quotes it); the example's variance without `sqrt(2)` is off
    /// by a half.
    const NORMAL_BRANCH_TOL: f64 = 1e-4;

    #[test]
    fn published_variance_over_seeds_is_the_binomials() {
        // A footprint exactly one cell of level -4 wide whose centre, plus the example's
        // offset of 100, is a cell's sample point: that cell alone has weight (the
        // coarser grid has weight 0). D = k / (eN pi alpha_m^2), so Var D is the count's
        // variance over (eN pi alpha_m^2)^2, within 5 standard errors of a sample
        // variance. In the normal branch this is N p (1 - p) with the sqrt(2) kept (the
        // example's would be half).
        let s = 1.0 / 16.0;
        let uv = Vec2::new(5.0 * s, -3.0 * s);
        for k in [1000.0f32, 20_000.0] {
            let density = k / (s * s);
            let m = 20_000u32;
            let mut cells = 0;
            let xs: Vec<f64> = (0..m)
                .map(|seed| {
                    let (dx, dy) = iso(s);
                    let (v, c, _) = lane_visit(
                        &params(density, seed),
                        uv,
                        dx,
                        dy,
                        half(),
                        Some(LDH),
                        None,
                        |_| {},
                    );
                    cells = cells.max(c);
                    v as f64
                })
                .collect();
            assert_eq!(cells, 1, "one cell");
            let setup = LaneSetup::new(&params(density, 0), half(), Some(LDH), None);
            let (n, p) = (k as f64, setup.pmf);
            let unit = setup.to_d / n;
            let want = count_variance(n, p) * unit * unit;
            let binomial_var = n * p * (1.0 - p) * unit * unit;
            let (mean, var) = mean_var(&xs);
            let np = n * p;
            let tol = 5.0 * want * ((2.0 + 1.0 / (np * (1.0 - p))) / m as f64).sqrt();
            eprintln!(
                "published variance: N {k} p {p:.5} N p {np:.2}: mean {mean:.5} \
                 (pushed {:.5}), variance {var:.6} vs the draw's {want:.6} \
                 (N p (1-p) / (eN pi am^2)^2 = {binomial_var:.6}), tol {tol:.6}",
                setup.mean_d()
            );
            assert!(
                (var - want).abs() < tol,
                "variance {var} vs {want} (tol {tol})"
            );
            if np > 5.0 {
                let off = want / binomial_var - 1.0;
                eprintln!("published variance, normal branch: the draw's over N p (1 - p) - 1 = {off:.2e}");
                assert!(off.abs() < NORMAL_BRANCH_TOL, "{want} vs {binomial_var}");
            }
        }
    }

    #[test]
    fn published_large_footprints_converge() {
        let p = params(1e5, 3);
        let want = mean_d(&p) as f32;
        let mut errs = Vec::new();
        // The relative noise of a cell falls like 1 / sqrt(N p): 4x per level.
        for e in [-9, -7, -5, -3, -1, 1, 3, 5] {
            let w = (e as f32).exp2() * 1.3;
            let mut worst = 0.0f32;
            for i in 0..20 {
                let uv = Vec2::new(0.37 * i as f32, 1.0 - 0.11 * i as f32);
                worst = worst.max((d(&p, uv, w) - want).abs() / want);
            }
            eprintln!("published convergence: width {w:.5}: worst relative error {worst:.4}");
            errs.push(worst);
        }
        assert!(errs[0] > 0.5, "small footprints should sparkle");
        assert!(*errs.last().unwrap() < 2e-3);
        assert!(errs[4..].windows(2).all(|e| e[1] < e[0]));
    }

    #[test]
    fn published_columns_stop_at_18() {
        // The example marches at most 18 columns a grid: a footprint of anisotropy 16
        // needs about 33 on the finer grid, so only the first 18 (from the footprint's
        // start) are visited, and the finer grid sees about half of the footprint.
        let p = params(1e6, 1);
        let w = 1.3 / 1024.0;
        let (dx, dy) = (Vec2::new(16.0 * w, 0.0), Vec2::new(0.0, w));
        let mut cols = std::collections::BTreeMap::<i32, std::collections::BTreeSet<i64>>::new();
        lane_visit(
            &p,
            Vec2::new(0.3, 0.6),
            dx,
            dy,
            half(),
            Some(LDH),
            None,
            |c| {
                cols.entry(c.level).or_default().insert(c.ix);
            },
        );
        let fine = cols.values().next().unwrap().len() as u32;
        let coarse = cols.values().nth(1).unwrap().len() as u32;
        eprintln!("published columns at anisotropy 16: finer grid {fine}, coarser {coarse}");
        assert_eq!(fine, MAX_COLUMNS);
        assert!(coarse < MAX_COLUMNS);
    }

    #[test]
    fn published_grazing_and_degenerate_inputs_are_finite() {
        let p = SNOW;
        let nan = f32::NAN;
        let footprints = [
            (Vec2::ZERO, Vec2::ZERO),
            (Vec2::splat(nan), Vec2::splat(nan)),
            (Vec2::splat(f32::INFINITY), Vec2::ZERO),
            (Vec2::splat(1e30), Vec2::splat(-1e30)),
            (Vec2::new(0.01, 0.0), Vec2::new(0.0, 1e-9)),
            iso(1e-3),
        ];
        for (dx, dy) in footprints {
            for t in [0.0f32, 0.5, 1.2, 1.5, FRAC_PI_2 - 1e-4, FRAC_PI_2, 1.6, 3.0] {
                let h = Vec3::new(t.sin(), 0.0, t.cos());
                for uv in [Vec2::new(0.3, 0.7), Vec2::splat(nan), Vec2::splat(1e20)] {
                    for ldh in [None, Some(0.0), Some(1e-8), Some(0.5), Some(nan)] {
                        let (v, cells, level) = lane_visit(&p, uv, dx, dy, h, ldh, None, |_| {});
                        assert!(v.is_finite() && v >= 0.0, "{v} at {uv} {dx} {dy} {h}");
                        assert!(cells <= 150 && level.is_finite());
                    }
                }
            }
        }
    }

    #[test]
    fn published_quad_is_its_lanes() {
        let p = SNOW;
        let uv = V2::from_lanes([
            Vec2::new(0.1, 0.2),
            Vec2::new(0.1003, 0.2),
            Vec2::new(0.1, 0.2004),
            Vec2::new(0.1003, 0.2004),
        ]);
        let input = GlintInput {
            uv,
            duv_dx: V2::splat(Vec2::new(3e-4, 0.0)),
            duv_dy: V2::splat(Vec2::new(0.0, 4e-4)),
            h: V3::splat(half()),
            l_dot_h: Some(quadraster::quad::F4::splat(LDH)),
        };
        let a = ZirrKaplanyan16.evaluate(&p, &input);
        let b = GlintMethod::ZirrKaplanyan16.ndf().evaluate(&p, &input);
        for i in 0..4 {
            assert_eq!(a.d.0[i].to_bits(), b.d.0[i].to_bits());
            let (v, c, l) = lane_visit(
                &p,
                uv.lane(i),
                Vec2::new(3e-4, 0.0),
                Vec2::new(0.0, 4e-4),
                half(),
                Some(LDH),
                None,
                |_| {},
            );
            assert_eq!(v.to_bits(), a.d.0[i].to_bits());
            assert_eq!(c, a.cells[i]);
            assert_eq!(l.to_bits(), a.level.0[i].to_bits());
        }
    }

    /// The published kernel's size variation (`mls = 1 + variation erfinv(..)`, its
    /// remap of negative sizes and the `min(1, eN)` trials) biases the mean upward,
    /// and more as the cells hold fewer microdetails: the expectation depends on the
    /// footprint, so a supersampled reference (whose samples each count a sixteenth
    /// of the footprint) is brighter than the pixel's own image (the snow row of
    /// `scenes/glints/charts/glint_table.md`: reference 1.23x the Beckmann energy).
    /// Measured here on snow's size variation 100 with the test material's density:
    /// 1.57x the pushed expectation at the footprint, 53.3x at a sixteenth of it
    /// (both heavy-tailed; the draws are fixed, so the figures are too, and each is
    /// asserted to the rounding docs/glints.md shows: `SIZE_BIAS_AT_FOOTPRINT`,
    /// `SIZE_BIAS_AT_SIXTEENTH`). Without the bias (the stable variant's lognormal
    /// sizes of mean 1) both would be about 1.
    #[test]
    fn published_size_variation_mean_grows_as_the_footprint_shrinks() {
        let want = mean_d(&params(1.0, 0));
        let mean_at = |w: f32| {
            let mut xs = Vec::new();
            for seed in 0..6u32 {
                let p = GlintParams {
                    size_variation: SNOW.size_variation,
                    ..params(3.0e6, seed * 7919 + 1)
                };
                for i in 0..60 {
                    for j in 0..60 {
                        let uv = Vec2::new(0.1 * i as f32 + 0.031, 0.1 * j as f32 - 2.717);
                        xs.push(d(&p, uv, w) as f64);
                    }
                }
            }
            let (m, v) = mean_var(&xs);
            (m / want, (v / xs.len() as f64).sqrt() / want)
        };
        let (big, big_se) = mean_at(0.021);
        let (small, small_se) = mean_at(0.021 / 16.0);
        eprintln!(
            "published, size variation 100: mean / pushed expectation {big:.4} (SE {big_se:.4}) \
             at the footprint, {small:.4} (SE {small_se:.4}) at 1/16 of it"
        );
        assert!((big - SIZE_BIAS_AT_FOOTPRINT).abs() < 0.005, "{big}");
        assert!((small - SIZE_BIAS_AT_SIXTEENTH).abs() < 0.05, "{small}");
    }

    /// The mean over the pushed expectation with snow's size variation, at the
    /// footprint and at a sixteenth of it, as measured (deterministic draws).
    const SIZE_BIAS_AT_FOOTPRINT: f64 = 1.57;
    const SIZE_BIAS_AT_SIXTEENTH: f64 = 53.3;
}

/// The published kernel's batched draws (`zirr_kaplanyan16::cells`: one `f32` lane on
/// the portable level, eight on AVX2 and AVX-512) render the glint full-screen pass
/// (sand, every cell through the kernel) to the same float bits on every SIMD level
/// this CPU runs.
#[test]
fn published_kernel_renders_the_same_bits_on_every_simd_level() {
    use quadraster::render::{render, RenderOptions};
    use quadraster::simd::{self, SimdLevel};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/glints/fullscreen.toml");
    let mut scene = quadraster::scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    scene.width = 240;
    scene.height = 136;
    let mut glints = 0;
    for m in &mut scene.materials {
        if let Some(g) = &mut m.glints {
            g.method = GlintMethod::ZirrKaplanyan16;
            glints += 1;
        }
    }
    assert!(glints > 0, "the scene has no glint material");
    let before = simd::level();
    let mut frames = Vec::new();
    for level in SimdLevel::supported() {
        simd::set_level(level).unwrap();
        let r = render(&scene, &RenderOptions::default()).unwrap();
        let bits: Vec<u32> = r
            .data
            .pixels
            .iter()
            .flatten()
            .map(|v| v.to_bits())
            .collect();
        frames.push((level, bits));
    }
    simd::set_level(before).unwrap();
    eprintln!(
        "levels: {:?}",
        frames.iter().map(|f| f.0).collect::<Vec<_>>()
    );
    for (level, bits) in &frames[1..] {
        let diff = bits
            .iter()
            .zip(&frames[0].1)
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(
            diff, 0,
            "{level:?} differs from {:?} in {diff} values",
            frames[0].0
        );
    }
}
