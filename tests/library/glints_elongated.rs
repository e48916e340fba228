//! Brushed metal with cells elongated along the grooves (`glint_elongated_cells`):
//! sparkles become streaks along the groove axis, by the ratio of the alphas, and the
//! expectation stays the smooth `D_g`. Run with `--nocapture` for the numbers.

use std::path::Path;

use glam::{Vec2, Vec3};
use quadraster::quad::{V2, V3};
use quadraster::scene::Scene;
use quadraster::shading::glints::zirr_kaplanyan16::{smooth_d, BRUSHED_METAL};
use quadraster::shading::glints::{GlintInput, GlintMaterial, GlintMethod, GlintParams};

/// The brushed-metal preset (alpha 0.05 along u, 0.35 across: aspect 7) without size
/// variation or dynamic-range clamp, so the estimator is unbiased.
fn params(seed: u32) -> GlintParams {
    GlintParams {
        size_variation: 1.0,
        dynamic_range: 1e9,
        seed,
        ..BRUSHED_METAL
    }
}

fn half() -> Vec3 {
    Vec3::new(0.01, 0.15, 1.0).normalize()
}

/// D at four uv positions, footprint `w` wide (round).
fn d4(g: &GlintMaterial, uv: [Vec2; 4], w: f32) -> [f32; 4] {
    let input = GlintInput {
        uv: V2::from_lanes(uv),
        duv_dx: V2::splat(Vec2::new(w, 0.0)),
        duv_dy: V2::splat(Vec2::new(0.0, w)),
        h: V3::splat(half()),
        l_dot_h: None,
    };
    g.evaluate(&input).d.0
}

/// The integral correlation length, in steps, of D sampled every `step` along `dir`
/// on `rows` parallel lines: `1 + 2 sum_{k=1..K} rho(k)`, rho the autocorrelation
/// pooled over the lines (means and variances per line).
fn correlation_length(g: &GlintMaterial, dir: Vec2, w: f32, step: f32) -> f64 {
    let (rows, n, max_lag) = (64, 256, 48);
    let across = Vec2::new(-dir.y, dir.x);
    let (mut cov, mut var) = (vec![0f64; max_lag + 1], 0f64);
    for r in 0..rows {
        let origin = across * (r as f32 * 0.01) + Vec2::new(0.37, -1.21);
        let mut xs = Vec::with_capacity(n);
        for i in (0..n).step_by(4) {
            let uv = std::array::from_fn(|j| origin + dir * ((i + j) as f32 * step));
            xs.extend(d4(g, uv, w).map(|x| x as f64));
        }
        let m = xs.iter().sum::<f64>() / n as f64;
        for x in &mut xs {
            *x -= m;
        }
        var += xs.iter().map(|x| x * x).sum::<f64>() / n as f64;
        for (k, c) in cov.iter_mut().enumerate() {
            *c += (0..n - k).map(|i| xs[i] * xs[i + k]).sum::<f64>() / (n - k) as f64;
        }
    }
    1.0 + 2.0 * (1..=max_lag).map(|k| cov[k] / var).sum::<f64>()
}

#[test]
fn elongated_cells_streak_along_the_grooves() {
    let w = 2e-4;
    let step = w / 2.0;
    let mut ratios = Vec::new();
    // Elongated cells are the stable variant's opt-in; the published kernel compresses
    // the grid of an anisotropic material itself (below).
    for elongated in [false, true] {
        let mut g = GlintMaterial::new(GlintMethod::ZirrKaplanyan16Stable, params(7));
        g.elongated_cells = elongated;
        let along = correlation_length(&g, Vec2::X, w, step);
        let across = correlation_length(&g, Vec2::Y, w, step);
        eprintln!(
            "elongated {elongated}: correlation length along the grooves (u) {along:.2} steps, \
             across (v) {across:.2}, ratio {:.2}",
            along / across
        );
        ratios.push(along / across);
    }
    let aspect = 0.35f32 / 0.05;
    assert_eq!(
        GlintMaterial {
            elongated_cells: true,
            ..GlintMaterial::new(GlintMethod::ZirrKaplanyan16Stable, params(7))
        }
        .cell_aspect(),
        Some((0, aspect))
    );
    // Square cells: about as long along as across (measured 2.09 and 2.11 steps,
    // scenes/glints/charts/glint_normal_map.txt). Elongated: a streak is one cell, `a`
    // times longer along the grooves, so the ratio grows by about the aspect 7
    // (measured 14.89 along, 1.91 across: 7.9x), bounded here within 1.5x of it.
    assert!((0.8..1.25).contains(&ratios[0]), "{ratios:?}");
    let gain = ratios[1] / ratios[0];
    let a = aspect as f64;
    assert!(gain > a / 1.5 && gain < a * 1.5, "gain {gain}");
    // The published kernel's grid compression (the meso widths' ratio, about the
    // aspect 7 here) streaks its square-celled sparkles along the grooves by itself.
    let g = GlintMaterial::new(
        GlintMethod::ZirrKaplanyan16,
        GlintParams {
            size_variation: 0.0,
            ..params(7)
        },
    );
    let published =
        correlation_length(&g, Vec2::X, w, step) / correlation_length(&g, Vec2::Y, w, step);
    eprintln!("published (compressed grid): along / across {published:.2}");
    // Measured 6.99.
    assert!(published > a / 1.5 && published < a * 1.5, "{published}");
}

#[test]
fn elongated_cells_keep_the_expectation() {
    // As tests/library/glints_zk16.rs: positions 0.1 apart (independent cells), distinct
    // seeds; the sample mean within 5 standard errors of D_g.
    let dg = smooth_d(&params(0), half()) as f64;
    let mut xs = Vec::new();
    for seed in 0..6u32 {
        let g = GlintMaterial {
            elongated_cells: true,
            ..GlintMaterial::new(GlintMethod::ZirrKaplanyan16Stable, params(seed * 131 + 1))
        };
        for i in 0..60 {
            for j in (0..60).step_by(4) {
                let uv = std::array::from_fn(|k| {
                    Vec2::new(0.1 * i as f32 + 0.013, 0.1 * (j + k) as f32 - 3.1)
                });
                xs.extend(d4(&g, uv, 3e-4).map(|x| x as f64));
            }
        }
    }
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    let se = (v / n).sqrt();
    eprintln!("elongated cells: mean {m:.4} vs D_g {dg:.4}, SE {se:.4}");
    assert!((m - dg).abs() < 5.0 * se, "mean {m} vs {dg} (SE {se})");
}

#[test]
fn scene_files_ask_for_elongated_cells() {
    let load = |m: &str| {
        let text = format!(
            "[[materials]]\nname = \"g\"\n{m}\n[[objects]]\nshape = \"plane\"\nmaterial = \"g\"\n"
        );
        Scene::from_toml_str(&text, Path::new("tests/fixtures/scene.toml"))
            .map_err(|e| e.to_string())
    };
    let s = load("glints = \"brushed-metal\"\nglint_elongated_cells = true").unwrap();
    let g = s.materials[0].glints.unwrap();
    assert!(g.elongated_cells && g.cell_aspect().is_some());
    let s = load("glints = \"brushed-metal\"").unwrap();
    assert!(!s.materials[0].glints.unwrap().elongated_cells);
    // Isotropic roughness: accepted, nothing to elongate.
    let s = load("glints = \"snow\"\nglint_elongated_cells = true").unwrap();
    assert_eq!(s.materials[0].glints.unwrap().cell_aspect(), None);
    let e = load("glint_elongated_cells = true").unwrap_err();
    assert!(
        e.contains("glint_elongated_cells") && e.contains("only used with glints"),
        "{e}"
    );
}
