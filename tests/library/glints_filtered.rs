//! Glints combined with NDF filtering (`shading::glints::filtered`): the filtered lobe
//! is the glints' `D_g`, so at large footprints the glint image converges to the
//! filtered smooth image; without a filter every output is the unfiltered method's,
//! bit for bit.
//!
//! Run with `--nocapture` to see the measured numbers.

use std::path::Path;

use glam::{Vec2, Vec3};
use quadraster::quad::{V2, V3};
use quadraster::render::{render, RenderOptions};
use quadraster::scene::Scene;
use quadraster::shading::glints::deliot_belcour23::DeliotBelcour23;
use quadraster::shading::glints::zirr_kaplanyan16::{
    evaluate_lane, evaluate_lane_with_smooth, smooth_d, SNOW,
};
use quadraster::shading::glints::{GlintInput, GlintMethod, GlintNdf};
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::target::Image;

const T21: SpecularAa = SpecularAa::Tokuyoshi21 {
    axis_aligned: false,
};

/// A glossy metal sphere 40 pixels across under a directional light, black
/// background and no ambient, so the image is the specular term alone and
/// `image / smooth image = D_glint / D_smooth` per pixel. Roughness 0.05 with a
/// micro lobe and bin of 0.005: the hit probability stays far below 1 (ZK16's
/// `p = D h.z Omega` peaks at 0.02, DB23's `R D / D(0)` at 0.01), so neither method
/// clamps `p` and both are unbiased; no size variation and no dynamic-range clamp,
/// so the only noise is the binomial's.
fn sphere(method: Option<GlintMethod>, density: f32, seed: u32, aa: SpecularAa) -> Scene {
    // The published ZK16 (`zirr-kaplanyan16`) is unbiased only without its search-area
    // push (cone 0) and with its "no size variation", 0 (its sizes are
    // `1 + variation erfinv(..)`): the push raises the mean by design.
    let (cone, variation) = match method {
        Some(GlintMethod::ZirrKaplanyan16) => (0.0, 0.0),
        _ => (0.005, 1.0),
    };
    let glints = match method {
        None => "ndf = \"beckmann\"\n".to_string(),
        Some(m) => format!(
            "glints = \"snow\"\nglint_method = \"{}\"\nglint_density = {density:e}\n\
             glint_micro_roughness = 0.005\nglint_search_cone = {cone}\n\
             glint_size_variation = {variation}\nglint_dynamic_range = 1e9\nglint_seed = {seed}\n",
            m.name()
        ),
    };
    let text = format!(
        "width = 48\nheight = 48\nbackground = [0, 0, 0]\nambient = [0, 0, 0]\n\
         [camera]\neye = [0, 0, 5.7]\ntarget = [0, 0, 0]\nfov_y_degrees = 24\n\
         [[lights]]\nkind = \"directional\"\ndirection = [-0.4, -0.5, -1]\nintensity = 1\n\
         [[materials]]\nname = \"m\"\nbase_color = [1, 1, 1]\nmetallic = 1\n\
         roughness = 0.05\n{glints}\
         [[objects]]\nshape = \"sphere\"\nradius = 1\nsegments = 48\nmaterial = \"m\"\n"
    );
    let mut s = Scene::from_toml_str(&text, Path::new("tests/fixtures/glints_filtered.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    s.set_specular_aa(aa);
    s
}

fn image(scene: &Scene) -> Image {
    render(scene, &RenderOptions::default())
        .unwrap_or_else(|e| panic!("{e}"))
        .data
}

/// Sum over pixels and RGB of `(a - b)^2`.
fn sq_dist(a: &Image, b: &Image) -> f64 {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| {
            (0..3)
                .map(|c| (p[c] as f64 - q[c] as f64).powi(2))
                .sum::<f64>()
        })
        .sum()
}

fn sq_norm(a: &Image) -> f64 {
    a.pixels
        .iter()
        .map(|p| (0..3).map(|c| (p[c] as f64).powi(2)).sum::<f64>())
        .sum()
}

fn mean_se(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, (v / n).sqrt())
}

/// Convergence to the filtered smooth image as the microdetail count grows.
///
/// A pixel's glint value sums cells whose draws are binomial with a variance of
/// `D_f^2 (1 - p) / (N p)` each, `N` the cell's expected count: scaling the density by
/// `k` scales every `N` by `k` and changes nothing else (cells, `p`, seeds), so the
/// expected squared error against the filtered smooth image `S_f` is exactly
/// proportional to `1 / density` (up to the stochastic rounding of `N`, of relative
/// size `1 / N`, below 1e-3 here). The test: `density * |G - S_f|^2`, averaged over
/// 6 seeds, is the same at 1x, 16x, 256x and 4096x the base density within 5
/// standard errors of the seed-paired difference (from the spread over seeds),
/// so the relative error falls as `1 / sqrt(count)`, 64x over the range; and the
/// mean over seeds of the glint image's energy equals `S_f`'s within 5 standard
/// errors (no bias). At 4096x the error is far below the distance between the
/// filtered and unfiltered smooth images, which the unfiltered glints converge to
/// instead.
#[test]
fn filtered_glints_converge_to_the_filtered_smooth_image() {
    let s_f = image(&sphere(None, 0.0, 0, T21));
    let s_u = image(&sphere(None, 0.0, 0, SpecularAa::None));
    let norm = sq_norm(&s_f);
    let filter_gap = (sq_dist(&s_f, &s_u) / norm).sqrt();
    eprintln!("filtered vs unfiltered smooth image: relative L2 {filter_gap:.4}");
    // The filter must matter on this scene for the test to mean anything.
    assert!(filter_gap > 0.05, "{filter_gap}");
    let seeds = 6u32;
    // `deliot-belcour23` (the authors' count law) is biased high
    // (`published_db23_energy_on_the_filtered_sphere`), so the unbiased convergence is
    // asserted for the `-stable` variant.
    for (method, base) in [
        (GlintMethod::ZirrKaplanyan16, 1e7f32),
        (GlintMethod::ZirrKaplanyan16Stable, 1e7),
        (GlintMethod::DeliotBelcour23Stable, 1e7),
    ] {
        let mut scaled = Vec::new();
        let mut per_seed = Vec::new();
        let mut last_err = 0.0;
        for k in 0..4 {
            let density = base * 16f32.powi(k);
            let mut e2 = Vec::new();
            let mut energy = Vec::new();
            for seed in 0..seeds {
                let g = image(&sphere(Some(method), density, seed * 7919 + 3, T21));
                e2.push(sq_dist(&g, &s_f) / norm * density as f64 / base as f64);
                let sum = |i: &Image| i.pixels.iter().map(|p| p[0] as f64).sum::<f64>();
                energy.push(sum(&g) / sum(&s_f));
            }
            let (m, se) = mean_se(&e2);
            let (em, ese) = mean_se(&energy);
            last_err = (m * base as f64 / density as f64).sqrt();
            eprintln!(
                "{} density {density:e}: relative L2 error {last_err:.5}, \
                 density-scaled squared error {m:.5} (SE {se:.5}), energy / S_f {em:.5} (SE {ese:.5})",
                method.name()
            );
            assert!(
                (em - 1.0).abs() < 5.0 * ese,
                "{}: energy {em} (SE {ese})",
                method.name()
            );
            scaled.push((m, se));
            per_seed.push(e2);
        }
        // Paired over seeds (the same seed at two densities draws from the same
        // uniforms, so the difference is far less noisy than either value).
        for k in 1..scaled.len() {
            let d: Vec<f64> = (0..seeds as usize)
                .map(|s| per_seed[k][s] - per_seed[k - 1][s])
                .collect();
            let (m, se) = mean_se(&d);
            assert!(
                m.abs() < 5.0 * se.max(1e-12),
                "{}: density-scaled error {} then {} (paired difference {m}, SE {se})",
                method.name(),
                scaled[k - 1].0,
                scaled[k].0
            );
        }
        assert!(
            last_err < filter_gap / 8.0,
            "{}: {last_err} vs the filter's {filter_gap}",
            method.name()
        );
        // The same glints unfiltered converge to the unfiltered smooth image.
        let g_u = image(&sphere(Some(method), base * 4096.0, 3, SpecularAa::None));
        let to_u = (sq_dist(&g_u, &s_u) / norm).sqrt();
        let to_f = (sq_dist(&g_u, &s_f) / norm).sqrt();
        eprintln!(
            "{} unfiltered at 4096x: {to_u:.5} from the unfiltered smooth image, \
             {to_f:.5} from the filtered one",
            method.name()
        );
        assert!(to_u < filter_gap / 8.0 && to_f > filter_gap / 2.0);
    }
}

/// `deliot-belcour23` (the authors' count law, whose mean overshoots the binomial's
/// where `N p ~ 1`, tests/library/glints_db23.rs) on the filtered sphere: the mean over
/// 6 seeds of the glint image's energy over the filtered smooth image's, at the
/// convergence test's base density and 16x it. The draws are fixed, so the ratios are
/// too: each is asserted to the rounding docs/glints.md quotes (`DB23_ENERGY_*`). The
/// spread over seeds (SE 0.099 at 1e7, 0.009 at 1.6e8) resolves the bias only at the
/// higher density, where it is asserted above 5 standard errors.
#[test]
fn published_db23_energy_on_the_filtered_sphere() {
    let s_f = image(&sphere(None, 0.0, 0, T21));
    let sum = |i: &Image| i.pixels.iter().map(|p| p[0] as f64).sum::<f64>();
    for (density, want) in [(1e7f32, DB23_ENERGY_1E7), (1.6e8, DB23_ENERGY_1_6E8)] {
        let energy: Vec<f64> = (0..6u32)
            .map(|seed| {
                let g = image(&sphere(
                    Some(GlintMethod::DeliotBelcour23),
                    density,
                    seed * 7919 + 3,
                    T21,
                ));
                sum(&g) / sum(&s_f)
            })
            .collect();
        let (m, se) = mean_se(&energy);
        eprintln!("deliot-belcour23 density {density:e}: energy / S_f {m:.5} (SE {se:.5})");
        assert!((m - want).abs() < 5e-4, "energy / S_f {m} vs {want}");
        if density > 1e8 {
            assert!(m - 1.0 > 5.0 * se, "energy / S_f {m} (SE {se})");
        }
    }
}

/// `published_db23_energy_on_the_filtered_sphere`'s measured ratios.
const DB23_ENERGY_1E7: f64 = 1.016;
const DB23_ENERGY_1_6E8: f64 = 1.057;

/// The interface the filter uses changes nothing when given the method's own `D_g`:
/// bit for bit on random footprints and half vectors (the goldens check the shaded
/// images).
#[test]
fn own_smooth_ndf_gives_the_unfiltered_draws() {
    let mut state = 0x1234_5678u32;
    let mut rnd = || {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (state >> 8) as f32 / (1u32 << 24) as f32
    };
    for params in [
        SNOW,
        quadraster::shading::glints::zirr_kaplanyan16::BRUSHED_METAL,
    ] {
        for _ in 0..2000 {
            let uv = Vec2::new(rnd() * 10.0 - 5.0, rnd() * 10.0 - 5.0);
            let w = 10f32.powf(-1.0 - 4.0 * rnd());
            let dx = Vec2::new(w * (rnd() - 0.5), w * (rnd() - 0.5));
            let dy = Vec2::new(w * (rnd() - 0.5), w * (rnd() - 0.5));
            let h = Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd()).normalize_or_zero();
            let a = evaluate_lane(&params, uv, dx, dy, h);
            let own = smooth_d(&params, h.normalize_or_zero());
            let b = evaluate_lane_with_smooth(&params, uv, dx, dy, h, Some(own));
            assert_eq!(
                (a.0.to_bits(), a.1, a.2.to_bits()),
                (b.0.to_bits(), b.1, b.2.to_bits())
            );
            let input = GlintInput {
                uv: V2::splat(uv),
                duv_dx: V2::splat(dx),
                duv_dy: V2::splat(dy),
                h: V3::splat(h),
                l_dot_h: None,
            };
            let hh = (input.h.x, input.h.y, input.h.z);
            let a = DeliotBelcour23.evaluate(&params, &input);
            let b = DeliotBelcour23.evaluate_with_smooth(
                &params,
                &input,
                DeliotBelcour23::smooth_d(&params, hh),
            );
            assert_eq!(a.d.0.map(f32::to_bits), b.d.0.map(f32::to_bits));
        }
    }
}

/// Degenerate smooth values (NaN, infinite, negative) draw nothing, never NaN.
#[test]
fn degenerate_smooth_values_are_zero() {
    let h = Vec3::new(0.1, 0.2, 1.0).normalize();
    let (dx, dy) = (Vec2::new(1e-3, 0.0), Vec2::new(0.0, 1e-3));
    for bad in [f32::NAN, f32::INFINITY, -1.0, 0.0] {
        let (d, _, _) = evaluate_lane_with_smooth(&SNOW, Vec2::ONE, dx, dy, h, Some(bad));
        assert_eq!(d, 0.0, "{bad}");
        let input = GlintInput {
            uv: V2::splat(Vec2::ONE),
            duv_dx: V2::splat(dx),
            duv_dy: V2::splat(dy),
            h: V3::splat(h),
            l_dot_h: None,
        };
        let out =
            DeliotBelcour23.evaluate_with_smooth(&SNOW, &input, quadraster::quad::F4::splat(bad));
        assert!(out.d.0.iter().all(|&x| x == 0.0), "{bad}: {:?}", out.d);
    }
}
