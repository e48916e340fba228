//! Deliot & Belcour 2023 glints: statistics (mean = smooth Beckmann `D(h)`, binomial
//! variance falling as `1 / N`), fixed cost, continuity in the footprint, robustness
//! and determinism.

use quadraster::quad::{F4, V2, V3};
use quadraster::shading::glints::deliot_belcour23::{
    authors_count, authors_law, DeliotBelcour23, DeliotBelcour23Stable, CELLS_PER_PIXEL,
    DENSITY_RANDOMIZATION, SCREEN_SPACE_SCALE,
};
use quadraster::shading::glints::random::normal_quantile;
use quadraster::shading::glints::random::{pcg, unit};
use quadraster::shading::glints::{GlintInput, GlintNdf, GlintOutput, GlintParams};

/// The published kernel (`deliot-belcour23`) and the variant (`-stable`).
const METHODS: [(&str, &dyn GlintNdf); 2] = [
    ("deliot-belcour23", &DeliotBelcour23),
    ("deliot-belcour23-stable", &DeliotBelcour23Stable),
];
const STABLE: &dyn GlintNdf = &DeliotBelcour23Stable;

/// One lane's query: uv, the two derivatives, the half vector.
#[derive(Clone, Copy, Debug)]
struct Query {
    uv: [f32; 2],
    dx: [f32; 2],
    dy: [f32; 2],
    h: [f32; 3],
}

fn input(q: [Query; 4]) -> GlintInput {
    let f = |g: &dyn Fn(&Query) -> f32| F4(std::array::from_fn(|i| g(&q[i])));
    GlintInput {
        uv: V2::new(f(&|q| q.uv[0]), f(&|q| q.uv[1])),
        duv_dx: V2::new(f(&|q| q.dx[0]), f(&|q| q.dx[1])),
        duv_dy: V2::new(f(&|q| q.dy[0]), f(&|q| q.dy[1])),
        h: V3::new(f(&|q| q.h[0]), f(&|q| q.h[1]), f(&|q| q.h[2])),
        l_dot_h: None,
    }
}

/// Evaluates queries four at a time.
fn eval_all(ndf: &dyn GlintNdf, params: &GlintParams, qs: &[Query]) -> Vec<GlintOutput> {
    qs.chunks(4)
        .map(|c| {
            let mut q = [c[0]; 4];
            q[..c.len()].copy_from_slice(c);
            ndf.evaluate(params, &input(q))
        })
        .collect()
}

fn values(ndf: &dyn GlintNdf, params: &GlintParams, qs: &[Query]) -> Vec<f64> {
    let out = eval_all(ndf, params, qs);
    (0..qs.len())
        .map(|i| out[i / 4].d.0[i % 4] as f64)
        .collect()
}

fn params(seed: u32) -> GlintParams {
    GlintParams {
        density: 1e7,
        micro_roughness: 0.02,
        roughness: 0.3,
        anisotropic_roughness: None,
        search_cone: 0.05,
        size_variation: 1.0,
        dynamic_range: 1e4,
        seed,
    }
}

/// A unit half vector at polar angle `theta` and azimuth `phi`.
fn half(theta: f32, phi: f32) -> [f32; 3] {
    let (st, ct) = theta.sin_cos();
    [st * phi.cos(), st * phi.sin(), ct]
}

fn smooth(p: &GlintParams, h: [f32; 3]) -> f64 {
    let d = DeliotBelcour23::smooth_d(p, (F4::splat(h[0]), F4::splat(h[1]), F4::splat(h[2])));
    d.0[0] as f64
}

/// A footprint: `minor` wide, `minor * aniso` long, major axis at `angle`.
fn footprint(minor: f32, aniso: f32, angle: f32) -> ([f32; 2], [f32; 2]) {
    let (s, c) = angle.sin_cos();
    let major = minor * aniso;
    ([major * c, major * s], [-minor * s, minor * c])
}

/// Uniform in `[0, 1)` from a counter and a stream.
fn rnd(i: u32, stream: u32) -> f32 {
    unit(pcg(i.wrapping_mul(0x9E37_79B9) ^ pcg(stream)))
}

fn mean_var(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0);
    (m, v)
}

/// Samples far apart in uv (independent cells), with random footprints around a size.
fn samples(count: u32, h: [f32; 3], minor: f32, random_shape: bool, stream: u32) -> Vec<Query> {
    (0..count)
        .map(|i| {
            let (aniso, angle, scale) = if random_shape {
                (
                    1.0 + 20.0 * rnd(i, stream + 1),
                    std::f32::consts::PI * rnd(i, stream + 2),
                    2f32.powf(2.0 * rnd(i, stream + 3) - 1.0),
                )
            } else {
                (1.0, 0.0, 1.0)
            };
            let (dx, dy) = footprint(minor * scale, aniso, angle);
            Query {
                uv: [100.0 * rnd(i, stream + 4), 100.0 * rnd(i, stream + 5)],
                dx,
                dy,
                h,
            }
        })
        .collect()
}

/// The mean over many independent cells and seeds is the smooth Beckmann `D(h)`,
/// within 5 standard errors (estimated from the same samples) plus the 1% the clamp at
/// zero may bias (measured by the unit tests), over sparse and dense footprints,
/// random anisotropic footprints and an anisotropic roughness.
/// `(case, mean, D, standard error)` of `ndf` over sparse to dense footprints (random
/// anisotropic shapes and angles), three half vectors and an anisotropic roughness.
fn mean_cases(ndf: &dyn GlintNdf) -> Vec<(String, f64, f64, f64)> {
    let m = 40_000;
    let mut out = Vec::new();
    for (case, (minor, aniso_rough)) in [
        (1.0 / 4096.0, None),             // ~0.5 microfacets a cell: sparse glints
        (1.0 / 512.0, None),              // ~30
        (1.0 / 64.0, None),               // ~2000
        (1.0 / 512.0, Some([0.15, 0.4])), // brushed
    ]
    .into_iter()
    .enumerate()
    {
        for (k, &(theta, phi)) in [(0.0f32, 0.0f32), (0.2, 1.0), (0.35, 4.0)]
            .iter()
            .enumerate()
        {
            let h = half(theta, phi);
            let qs = samples(m, h, minor, true, 100 * case as u32 + 10 * k as u32);
            let mut x = Vec::with_capacity(m as usize);
            // A different material seed for every 1000 samples.
            for (s, chunk) in qs.chunks(1000).enumerate() {
                let mut p = params(s as u32 * 7919 + 1);
                p.anisotropic_roughness = aniso_rough;
                x.extend(values(ndf, &p, chunk));
            }
            let mut p = params(0);
            p.anisotropic_roughness = aniso_rough;
            let d = smooth(&p, h);
            let (mean, var) = mean_var(&x);
            let se = (var / m as f64).sqrt();
            out.push((
                format!("minor {minor:.2e} aniso {aniso_rough:?} theta {theta}"),
                mean,
                d,
                se,
            ));
        }
    }
    out
}

/// `deliot-belcour23-stable`: the mean over many independent cells and seeds is the
/// smooth Beckmann `D(h)`, within 5 standard errors (estimated from the same samples)
/// plus the 1% the clamp at zero may bias (measured by the unit tests).
#[test]
fn mean_equals_smooth_d() {
    let mut report = Vec::new();
    for (case, mean, d, se) in mean_cases(STABLE) {
        let err = (mean - d).abs();
        report.push(format!(
            "{case}: mean {mean:.4} D {d:.4} rel err {:.2e} ({:.1} se)",
            err / d,
            err / se
        ));
        assert!(err < 5.0 * se + 0.01 * d, "{}", report.last().unwrap());
    }
    eprintln!("{}", report.join("\n"));
}

/// `deliot-belcour23` (the authors' count law) is biased: its count given a hit,
/// `1 + floor((N - 1) p + sd z)` clamped to `[0, N]`, is not the binomial's. The
/// relative bias of the mean, `mean / D - 1`, measured per case, stays within the
/// bounds asserted here (each measured value +- 5 standard errors + 0.5%).
#[test]
fn published_mean_bias_is_bounded() {
    let mut report = Vec::new();
    let mut worst = 0.0f64;
    let cases = mean_cases(&DeliotBelcour23);
    for (case, mean, d, se) in &cases {
        let rel = mean / d - 1.0;
        worst = worst.max(rel.abs());
        report.push(format!(
            "{case}: mean {mean:.4} D {d:.4} relative bias {rel:+.4} (se {:.4})",
            se / d
        ));
    }
    eprintln!("{}", report.join("\n"));
    eprintln!("worst |relative bias| {worst:.4}");
    for (case, mean, d, se) in cases {
        let rel = mean / d - 1.0;
        // Measured: +0.9% to +3.6%, never below 0.
        assert!((-0.01..0.045).contains(&rel), "{case}: {rel}");
        if se / d < 0.003 {
            // Where the estimate is precise, the bias is there: the law overshoots.
            assert!(rel > 0.005, "{case}: {rel} (se {})", se / d);
        }
    }
}

/// `deliot-belcour23-stable`: the relative variance is the binomial's `(1 - p) / (N p)` times the blend's
/// `E[sum beta^2] E[sum bilinear^2] = (1/2) (4/9)`: on an integer level and an
/// isotropic footprint only one grid has weight, with `N = density sqrt(3)/2 4^level`
/// microfacets a cell. So it falls as `1 / N`, and a normal deviate without its
/// `sqrt(2)` (half the variance) would fail.
#[test]
fn variance_is_binomial_and_falls_with_n() {
    let m = 40_000;
    let h = half(0.2, 0.5);
    let p0 = params(0);
    let p = std::f32::consts::PI * p0.search_cone * p0.search_cone * smooth(&p0, h) as f32;
    let mut report = Vec::new();
    let mut prev: Option<f64> = None;
    for level in [-10i32, -9, -8, -7, -6] {
        let minor = (level as f32).exp2();
        let n = p0.density * 3f32.sqrt() * 0.5 * minor * minor;
        let qs = samples(m, h, minor, false, (1000 + level) as u32);
        let mut x = Vec::new();
        for (s, chunk) in qs.chunks(500).enumerate() {
            x.extend(values(STABLE, &params(s as u32 + 17), chunk));
        }
        let (mean, var) = mean_var(&x);
        let rel = var / (mean * mean);
        let expect = (2.0 / 9.0) * (1.0 - p as f64) / (n as f64 * p as f64);
        report.push(format!(
            "level {level} N {n:.1} Np {:.2}: relative variance {rel:.4e}, binomial x blend \
             {expect:.4e}, ratio {:.3}",
            n * p,
            rel / expect
        ));
        assert!(
            (rel / expect - 1.0).abs() < 0.15,
            "{}",
            report.last().unwrap()
        );
        if let Some(r) = prev {
            // N grows 4x a level.
            let fall = r / rel;
            assert!((3.0..5.3).contains(&fall), "fall {fall}");
        }
        prev = Some(rel);
    }
    eprintln!("{}", report.join("\n"));
}

/// Twelve cells a pixel, whatever the footprint (and the level is reported).
#[test]
fn twelve_cells_for_any_footprint() {
    let p = params(3);
    let mut qs = Vec::new();
    for i in 0..400u32 {
        let minor = (40.0 * rnd(i, 1) - 30.0).exp2();
        let (dx, dy) = footprint(minor, 1.0 + 100.0 * rnd(i, 2), 7.0 * rnd(i, 3));
        qs.push(Query {
            uv: [rnd(i, 4), rnd(i, 5)],
            dx,
            dy,
            h: half(0.3, 1.0),
        });
    }
    for (dx, dy) in [
        ([0.0, 0.0], [0.0, 0.0]),
        ([f32::NAN, 0.0], [0.0, 1.0]),
        ([f32::INFINITY, 0.0], [0.0, 1.0]),
        ([1e30, 1e30], [-1e30, 1e30]),
        ([1e-3, 0.0], [2e-3, 0.0]), // degenerate: a line
    ] {
        qs.push(Query {
            uv: [0.3, 0.7],
            dx,
            dy,
            h: half(0.3, 1.0),
        });
    }
    for (_, ndf) in METHODS {
        for o in eval_all(ndf, &p, &qs) {
            assert_eq!(o.cells, [CELLS_PER_PIXEL; 4]);
            assert_eq!(CELLS_PER_PIXEL, 12);
            assert!(o.level.0.iter().all(|l| l.is_finite()));
        }
    }
}

/// For each of many lanes, the largest change between consecutive steps of a sweep
/// relative to the lane's largest value over the sweep.
fn sweep_max_jump(
    ndf: &dyn GlintNdf,
    steps: usize,
    at: impl Fn(f32) -> ([f32; 2], [f32; 2]),
) -> Vec<f64> {
    let p = params(11);
    let lanes = 64u32;
    let mut prev: Option<Vec<f64>> = None;
    let mut max_d = vec![0.0f64; lanes as usize];
    let mut max_jump = vec![0.0f64; lanes as usize];
    for s in 0..=steps {
        let (dx, dy) = at(s as f32 / steps as f32);
        let qs: Vec<Query> = (0..lanes)
            .map(|i| Query {
                uv: [rnd(i, 70), rnd(i, 71)],
                dx,
                dy,
                h: half(0.1, 2.0),
            })
            .collect();
        let v = values(ndf, &p, &qs);
        for i in 0..lanes as usize {
            max_d[i] = max_d[i].max(v[i]);
            if let Some(pv) = &prev {
                max_jump[i] = max_jump[i].max((v[i] - pv[i]).abs());
            }
        }
        prev = Some(v);
    }
    (0..lanes as usize)
        .filter(|&i| max_d[i] > 0.0)
        .map(|i| max_jump[i] / max_d[i])
        .collect()
}

/// Continuity: a sweep of the footprint's size across three levels (and its
/// anisotropy past the cap, and its angle over a half turn) changes the value by a
/// bounded amount per small step, and the change shrinks with the step (a jump, a pop
/// at a level boundary, would not shrink). The largest change over all lanes is
/// bounded but shrinks more slowly than the median: it comes from a grid whose weight
/// has just left 0, which holds `w N` microfacets, so that one hit is worth the full
/// `1 / N` whatever `w`; its gate turns on over a range of `w` proportional to the
/// gate uniform, steep for a small uniform. That is the price of the distributed law's
/// correct statistics (a plain weighted blend of full-count grids would be uniformly
/// continuous but have too little variance).
#[test]
fn continuous_in_footprint_size_and_angle() {
    let size = |t: f32| footprint((-9.0 + 3.0 * t).exp2(), 3.0, 0.4);
    let aniso = |t: f32| footprint(1.0 / 512.0, 1.0 + 24.0 * t, 0.4);
    let angle = |t: f32| footprint(1.0 / 512.0, 6.0, std::f32::consts::PI * t);
    let mut report = Vec::new();
    // Bounds per sweep, about 1.5x what it measures at 1500 steps (median, max):
    // size 0.0155, 0.0816; anisotropy 0.0636, 0.1754; angle 0.0719, 0.1298. The finer
    // sweep's medians measure 0.42-0.63x the coarser's, its maxima 0.71-0.97x.
    for (name, f, median_bound, max_bound) in [
        (
            "size",
            &size as &dyn Fn(f32) -> ([f32; 2], [f32; 2]),
            0.025,
            0.12,
        ),
        ("anisotropy", &aniso, 0.1, 0.26),
        ("angle", &angle, 0.11, 0.2),
    ] {
        let stats = |steps: usize| {
            let mut v = sweep_max_jump(STABLE, steps, f);
            v.sort_by(f64::total_cmp);
            (v[v.len() / 2], v[v.len() - 1])
        };
        let (coarse_median, coarse_max) = stats(1500);
        let (fine_median, fine_max) = stats(6000);
        report.push(format!(
            "{name}: per-lane largest step change / largest value: median {coarse_median:.4}, \
             max {coarse_max:.4} at 1500 steps; median {fine_median:.4}, max {fine_max:.4} \
             at 6000 steps"
        ));
        let r = report.last().unwrap();
        assert!(
            coarse_median < median_bound && coarse_max < max_bound,
            "{r}"
        );
        assert!(fine_median < 0.75 * coarse_median, "{r}");
        assert!(fine_max <= 1.05 * coarse_max, "{r}");
    }
    eprintln!("{}", report.join("\n"));
}

/// No pop where the level crosses an integer: just below and just above (by `1e-6`
/// in `log2` of the size) nearly every lane has the same value; only a grid of weight
/// `~1e-6` differs, whose gate is on for about a `1e-6` fraction of cells.
#[test]
fn no_pop_at_level_boundaries() {
    let p = params(21);
    for level in [-10.0f32, -9.0, -8.0] {
        let eps = 1e-6f32;
        let at = |l: f32| -> Vec<f64> {
            let (dx, dy) = footprint(l.exp2(), 1.0, 0.3);
            let qs: Vec<Query> = (0..512u32)
                .map(|i| Query {
                    uv: [rnd(i, 80), rnd(i, 81)],
                    dx,
                    dy,
                    h: half(0.1, 2.0),
                })
                .collect();
            values(STABLE, &p, &qs)
        };
        let (below, above) = (at(level - eps), at(level + eps));
        let scale = below.iter().chain(&above).fold(0.0f64, |a, &b| a.max(b));
        let popped = below
            .iter()
            .zip(&above)
            .filter(|(a, b)| (*a - *b).abs() > 0.01 * scale)
            .count();
        assert!(popped <= 1, "level {level}: {popped} of 512 lanes change");
    }
}

/// Finite, non-negative values at grazing half vectors, for zero, NaN, infinite and
/// huge footprints, huge and NaN uv, and degenerate parameters.
#[test]
fn finite_everywhere() {
    let hs = [
        half(std::f32::consts::FRAC_PI_2, 0.3),
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 1e-7],
        [0.6, 0.0, -0.8],
        [0.0, 0.0, 0.0],
        [f32::NAN, 0.0, 1.0],
        [0.0, 0.0, 1.0],
    ];
    let fps = [
        ([0.0, 0.0], [0.0, 0.0]),
        ([f32::NAN, f32::NAN], [f32::NAN, 0.0]),
        ([f32::INFINITY, 0.0], [0.0, f32::NEG_INFINITY]),
        ([3e38, -3e38], [3e38, 3e38]),
        ([1e-30, 0.0], [0.0, 1e-30]),
        ([1e-3, 0.0], [0.0, 1e-3]),
    ];
    let uvs = [[0.5, 0.5], [1e30, -1e30], [f32::NAN, 0.2], [-3.0, 1e7]];
    let mut ps = vec![params(1)];
    for f in [0.0, f32::NAN, f32::INFINITY, -1.0, 1e-30, 1e30] {
        let mut p = params(2);
        p.density = f;
        ps.push(p);
        let mut p = params(3);
        p.roughness = f;
        ps.push(p);
        let mut p = params(4);
        p.search_cone = f;
        ps.push(p);
        let mut p = params(5);
        p.micro_roughness = f;
        ps.push(p);
        let mut p = params(6);
        p.anisotropic_roughness = Some([f, 0.2]);
        ps.push(p);
    }
    let mut qs = Vec::new();
    for h in hs {
        for (dx, dy) in fps {
            for uv in uvs {
                qs.push(Query { uv, dx, dy, h });
            }
        }
    }
    for (p, (_, ndf)) in ps.iter().flat_map(|p| METHODS.map(|m| (p, m))) {
        for o in eval_all(ndf, p, &qs) {
            assert!(
                o.d.0.iter().all(|d| d.is_finite() && *d >= 0.0),
                "{p:?}: {o:?}"
            );
            assert!(o.level.0.iter().all(|l| l.is_finite()));
        }
    }
}

/// Same inputs, same bits; another seed, another pattern.
#[test]
fn deterministic() {
    let qs = samples(4000, half(0.15, 0.7), 1.0 / 1024.0, true, 900);
    for (_, ndf) in METHODS {
        let a = values(ndf, &params(5), &qs);
        let b = values(ndf, &params(5), &qs);
        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
        let c = values(ndf, &params(6), &qs);
        let differ = a.iter().zip(&c).filter(|(x, y)| x != y).count();
        assert!(differ > qs.len() / 2, "{differ}");
    }
}

/// Mean and variance of the authors' count (`authors_count`) over the gate uniform and
/// the normal deviate, by the midpoint rule in both (no sampling noise).
fn authors_count_moments(n: f32, p: f32) -> (f64, f64) {
    let (q, w, mean, sd) = authors_law(n, p);
    let (ku, kz) = (4000, 4000);
    let (mut s1, mut s2) = (0.0f64, 0.0f64);
    for a in 0..ku {
        let u = (a as f32 + 0.5) / ku as f32;
        for b in 0..kz {
            let z = normal_quantile((b as f32 + 0.5) / kz as f32);
            let c = authors_count(q, w, mean, sd, n, u, z) as f64;
            s1 += c;
            s2 += c * c;
        }
    }
    let k = (ku * kz) as f64;
    (s1 / k, s2 / k - (s1 / k) * (s1 / k))
}

/// The authors' count law against the binomial `(N p, N p (1 - p))`: its mean
/// overshoots most where `N p ~ 1` (the `+ 1` given a hit on top of `(N - 1) p`, with
/// `floor` taking back about 1/2 only once the normal is wide), and `floor` makes it
/// undershoot by about `1/2` a cell once `N p` is large. `deliot-belcour23-stable`
/// draws the exact conditional moments instead.
#[test]
fn authors_count_law_bias() {
    let mut report = Vec::new();
    let mut worst = (0.0f64, 0.0f32, 0.0f32);
    for &n in &[2.0f32, 5.0, 10.0, 30.0, 100.0, 1000.0] {
        for &p in &[1e-3f32, 0.01, 0.05, 0.1, 0.3] {
            let (m, v) = authors_count_moments(n, p);
            let (em, ev) = ((n * p) as f64, (n * p * (1.0 - p)) as f64);
            let rel = m / em - 1.0;
            if rel.abs() > worst.0.abs() {
                worst = (rel, n, p);
            }
            report.push(format!(
                "N {n} p {p} Np {:.3}: mean {m:.4} vs {em:.4} ({rel:+.3}), variance {v:.4} vs \
                 {ev:.4} (x{:.3})",
                n * p,
                v / ev
            ));
        }
    }
    eprintln!("{}", report.join("\n"));
    eprintln!(
        "worst relative mean bias {:+.3} at N {} p {}",
        worst.0, worst.1, worst.2
    );
    // The moments are a quadrature (no sampling), so the extremes are asserted to the
    // rounding the module doc of `deliot_belcour23` quotes: +10.0% at N 30, p 0.1;
    // -9.6% at N 2, p 0.3.
    assert!((worst.1, worst.2) == (30.0, 0.1), "{worst:?}");
    assert!((worst.0 - AUTHORS_MEAN_OVERSHOOT).abs() < 5e-4, "{worst:?}");
    let (m, _) = authors_count_moments(2.0, 0.3);
    let under = m / 0.6 - 1.0;
    assert!(
        (under - AUTHORS_MEAN_UNDERSHOOT).abs() < 5e-4,
        "{m}: {under}"
    );
    // Large N p: about 1/2 - p a lit cell too many (N 1000, p 0.1: +0.40).
    let (m, _) = authors_count_moments(1000.0, 0.1);
    assert!((m - 100.0 - 0.4).abs() < 0.02, "{m}");
    // Small N p: the smooth gate's E[gate^2] = q - w/3 with w = q takes a third of
    // the variance (x0.55 to x0.66 measured).
    for (n, p) in [
        (2.0f32, 0.01f32),
        (10.0, 0.001),
        (100.0, 0.001),
        (30.0, 0.001),
    ] {
        let (_, v) = authors_count_moments(n, p);
        let r = v / (n * p * (1.0 - p)) as f64;
        assert!((0.5..0.7).contains(&r), "N {n} p {p}: x{r}");
    }
}

/// The authors' count law's largest relative mean bias over and under the binomial's
/// (`authors_count_law_bias`).
const AUTHORS_MEAN_OVERSHOOT: f64 = 0.100;
const AUTHORS_MEAN_UNDERSHOOT: f64 = -0.096;

/// `deliot-belcour23`'s per-pixel variance against the binomial of its footprint: one
/// grid (an isotropic footprint just above a level, where the truncated level puts
/// all the weight on level `L + 1`), cells of `4^(L+1)` uv, `N` lognormal with median
/// `density * area` and `sigma =` [`DENSITY_RANDOMIZATION`], so the binomial's relative
/// variance is `(1 - p) / p * E[1 / N]`, `E[1 / N] = exp(sigma^2 / 2) / median`, times
/// the blend's `(1/2) (4/9)`. The ratio measured is asserted per level: below 1
/// where `N p < 1` (the smooth gate's lost variance), up to 3.3 near `N p ~ 2` (the
/// count law's excess `~1/2` a lit cell divided by a lognormal `N`), 0.71 for large
/// `N p`.
#[test]
fn published_variance_against_the_binomial() {
    let m = 40_000;
    let h = half(0.2, 0.5);
    let p0 = params(0);
    let d = smooth(&p0, h);
    let d0 = smooth(&p0, [0.0, 0.0, 1.0]);
    let p = p0.micro_roughness as f64 * d / d0;
    let sigma = DENSITY_RANDOMIZATION as f64;
    let mut report = Vec::new();
    let mut ratios = Vec::new();
    let mut nps = Vec::new();
    for level in [-12i32, -11, -10, -9, -8, -7] {
        // log2(minor * scale / 2) = level + 0.001.
        let minor = (level as f32 + 0.001).exp2() / (0.5 * SCREEN_SPACE_SCALE);
        let area = 4f64.powi(level + 1);
        let median = p0.density as f64 * area;
        let qs = samples(m, h, minor, false, (2000 + level) as u32);
        let mut x = Vec::new();
        for (s, chunk) in qs.chunks(500).enumerate() {
            x.extend(values(&DeliotBelcour23, &params(s as u32 + 17), chunk));
        }
        let (mean, var) = mean_var(&x);
        let rel = var / (mean * mean);
        let expect = (2.0 / 9.0) * (1.0 - p) / p * (sigma * sigma / 2.0).exp() / median;
        let ratio = rel / expect;
        report.push(format!(
            "level {} median N {median:.1} Np {:.2}: relative variance {rel:.4e}, binomial \
             {expect:.4e}, ratio {ratio:.3}",
            level + 1,
            median * p,
        ));
        ratios.push(ratio);
        nps.push(median * p);
    }
    eprintln!("{}", report.join("\n"));
    // Heavy-tailed (the lognormal density's rare small N make single cells dominate),
    // but the draws are fixed, so each ratio is asserted to the rounding of the
    // measured value (docs/glints.md quotes them); so are the ends of the median N p.
    for (r, m) in ratios.iter().zip(DB23_VARIANCE_RATIOS) {
        assert!((r - m).abs() < 5e-4, "{r} vs {m}\n{}", report.join("\n"));
    }
    let (lo, hi) = (nps[0], nps[nps.len() - 1]);
    assert!((lo - DB23_MEDIAN_NP_LOW).abs() < 5e-4, "{lo}");
    assert!((hi - DB23_MEDIAN_NP_HIGH).abs() < 0.5, "{hi}");
}

/// `published_variance_against_the_binomial`'s measured ratios, level by level, and
/// the median `N p` of its first and last level.
const DB23_VARIANCE_RATIOS: [f64; 6] = [0.261, 0.540, 1.412, 3.261, 0.708, 0.709];
const DB23_MEDIAN_NP_LOW: f64 = 0.033;
const DB23_MEDIAN_NP_HIGH: f64 = 34.0;

/// The authors' truncated level (`(int)` of `log2(minor * scale / 2)`, blended by
/// `frac`) puts the grid one level too coarse for every negative level and jumps at
/// level 0: just below, the blend is nearly all level 1; just above, level 0. Measured
/// here: the lanes that change by more than 10% across `+-0.005` there (the shader's
/// discriminant divisor puts an isotropic footprint's level 0.0011 low).
/// `deliot-belcour23-stable` uses `floor` and does not pop.
#[test]
fn published_level_pops_at_zero() {
    let mut p = params(21);
    p.density = 100.0;
    let at = |l: f32| -> Vec<f64> {
        let (dx, dy) = footprint(l.exp2() / (0.5 * SCREEN_SPACE_SCALE), 1.0, 0.3);
        let qs: Vec<Query> = (0..512u32)
            .map(|i| Query {
                uv: [100.0 * rnd(i, 80), 100.0 * rnd(i, 81)],
                dx,
                dy,
                h: half(0.1, 2.0),
            })
            .collect();
        values(&DeliotBelcour23, &p, &qs)
    };
    let popped = |level: f32| {
        let (below, above) = (at(level - 5e-3), at(level + 5e-3));
        below
            .iter()
            .zip(&above)
            .filter(|(a, b)| (*a - *b).abs() > 0.1 * a.max(**b))
            .count()
    };
    let (at_zero, at_minus_two) = (popped(0.0), popped(-2.0));
    eprintln!("lanes of 512 that pop: {at_zero} at level 0, {at_minus_two} at level -2");
    assert!(at_zero > 256, "{at_zero}");
    assert!(at_minus_two < 64, "{at_minus_two}");
}
