//! The published kernel's cell draws (the size `erfinv`, the trial count, the
//! binomial count and `D`), in `f32` as the example computes them, written once over
//! [`Real`] lanes: one `f32` for the scalar lane walk, eight for the batched quad
//! evaluation (`super::cells`), the same operations in the same order,
//! so the same bits.

// Giles's coefficients keep their published digits (they round to the same floats).
#![allow(clippy::excessive_precision)]

use std::f32::consts::SQRT_2;

use super::vmath::{exp, ln, ln_1p, powf, Real};

/// Above this `N p` the count is drawn from the normal approximation.
pub const NORMAL_ABOVE: f64 = 5.0;
/// Exact inversion steps before the example's geometric tail.
pub const EXACT_STEPS: u32 = 17;
/// The ratio of neighbouring quantised probabilities.
pub const P_QUANTUM: f64 = 0.9;
/// `ln 0.9`, rounded to `f32`.
const LN_QUANTUM: f32 = -0.105_360_515_657_826_3;

/// The inverse error function: Giles's single-precision polynomial as the example
/// evaluates it (the second polynomial, for `w >= 5`, only where a lane needs it).
#[inline(always)]
pub(super) fn erfinv<R: Real>(x: R) -> R {
    let one = R::splat(1.0);
    let w = R::splat(0.0) - ln((one - x) * (one + x));
    let small = w.lt(R::splat(5.0));
    let w1 = w - R::splat(2.5);
    let mut p = R::splat(2.810_226_36e-8);
    for c in [
        3.432_739_39e-7,
        -3.523_387_7e-6,
        -4.391_506_54e-6,
        0.000_218_580_87,
        -0.001_253_725_03,
        -0.004_177_681_64,
        0.246_640_727,
        1.501_409_41,
    ] {
        p = R::splat(c) + p * w1;
    }
    if !R::all(small) {
        let w2 = w.sqrt() - R::splat(3.0);
        let mut q = R::splat(-0.000_200_214_257);
        for c in [
            0.000_100_950_558,
            0.001_349_343_22,
            -0.003_673_428_44,
            0.005_739_507_73,
            -0.007_622_461_3,
            0.009_438_870_47,
            1.001_674_06,
            2.832_976_82,
        ] {
            q = R::splat(c) + q * w2;
        }
        p = R::select(small, p, q);
    }
    p * x
}

/// The count among `n` trials with probability `p` for the uniform `u`: the normal
/// approximation above `N p = 5` where a lane has it, 0 where [`known_zero`] says
/// so, else [`binomial_interp`].
#[inline(always)]
pub(super) fn approx_binomial<R: Real>(u: R, n: R, p: R) -> R {
    let normal = takes_normal(n, p);
    let mut k = R::splat(0.0);
    if R::any(normal) {
        k = R::select(normal, normal_count(u, n, p), k);
    }
    let drawn = inverted(normal, u, n, p);
    if R::any(drawn) {
        k = R::select(drawn, binomial_interp(u, n, p, R::not(drawn)), k);
    }
    k
}

/// The lanes whose count [`binomial_interp`] must invert: neither `normal` nor
/// [`known_zero`].
#[inline(always)]
pub(super) fn inverted<R: Real>(normal: R::Mask, u: R, n: R, p: R) -> R::Mask {
    R::not(R::or(normal, known_zero(u, n, p)))
}

/// The lanes (not taking the normal approximation) whose [`binomial_interp`] is
/// `+0` for a reason that needs no logarithm or exponential:
/// - no draw: `p` NaN or at most `1e-30`, or `N` NaN or at most 0 (and `p < 1`);
/// - `u` below both zero-count probabilities. The inversion's first test is
///   `u < (1 - p_k)^ceil(N)` for the bracket `p_0 < p_1 = 0.9^floor(log_0.9 p')`,
///   `p' = p N / ceil(N)`. Since `p_1 <= p' / 0.9` (up to rounding) and
///   `(1 - x)^c >= 1 - c x` (Bernoulli), both exceed `1 - N p / 0.9`; the test
///   takes `1 - 1.25 N p - 2^-16`, whose slack covers the `f32` rounding of the
///   bracket, the logarithms and the exponentials many times over (`N >= 2^-20`
///   keeps `p'` a normal float, so the bracket's mix weight is finite and the count
///   `0 + 0 f` is `+0`). The test `known_zero_lanes_invert_to_zero` holds it.
#[inline(always)]
pub(super) fn known_zero<R: Real>(u: R, n: R, p: R) -> R::Mask {
    let zero = R::splat(0.0);
    let one = R::splat(1.0);
    let drawing = R::and(R::splat(1e-30).lt(p), zero.lt(n));
    let no_draw = R::and_not(R::not(drawing), one.le(p));
    let bound = one - R::splat(1.25) * (n * p) - R::splat(1.0 / 65536.0);
    let below = R::and(
        R::and(p.lt(one), R::splat(1.0 / 1_048_576.0).le(n)),
        u.lt(bound),
    );
    R::or(no_draw, R::and(drawing, below))
}

/// The lanes whose count comes from the normal approximation: `N p` above
/// [`NORMAL_ABOVE`] (NaN: not).
#[inline(always)]
pub(super) fn takes_normal<R: Real>(n: R, p: R) -> R::Mask {
    R::splat(NORMAL_ABOVE as f32).lt(p * n)
}

/// The normal approximation's count: `N p + sqrt(2) erfinv(2 u - 1) sqrt(N p (1 - p))`
/// (`u` squeezed into `(-0.999999, 0.999999)`), clamped to `[0, N]`.
#[inline(always)]
pub(super) fn normal_count<R: Real>(u: R, n: R, p: R) -> R {
    let zero = R::splat(0.0);
    let one = R::splat(1.0);
    let e = n * p;
    let sd = (n * p * (one - p).max(zero)).sqrt();
    let z = erfinv(R::splat(-0.999_999) + R::splat(1.999_998) * u);
    let kn = e + R::splat(SQRT_2) * z * sd;
    kn.max(zero).min(n)
}

/// The example's stable binomial draw (see [`super::published::binomial_interp`]),
/// for the lanes not in `skip`: `N` rounded up with `p` scaled by `N / ceil(N)`, `p`
/// bracketed by the powers of 0.9 around it, both binomials inverted from the same
/// `u` (17 exact steps, then the geometric tail), mixed by the fractional part of
/// `log_0.9 p`.
#[inline(always)]
pub(super) fn binomial_interp<R: Real>(u: R, n: R, p: R, skip: R::Mask) -> R {
    let zero = R::splat(0.0);
    let one = R::splat(1.0);
    let ln_q = R::splat(LN_QUANTUM);
    let sure = one.le(p);
    let none = R::or(
        R::or(p.is_nan(), p.le(R::splat(1e-30))),
        R::or(n.is_nan(), n.le(zero)),
    );
    let cn = n.ceil();
    let p_n = p * (n / cn);
    let q = ln(p_n) / ln_q;
    let fq = q.floor();
    let mut done = R::or(skip, R::or(sure, none));
    // The bracket's probabilities depend on the integer `fq` alone: read from the
    // table where every drawing lane's `fq` is in it (the same bits: the table is
    // computed with the same functions), else computed.
    let in_table = R::and(zero.le(fq), fq.lt(R::splat(QUANTA as f32)));
    let (lq, odds) = if R::all(R::or(done, in_table)) {
        quanta_lookup(R::select(in_table, fq, zero))
    } else {
        quanta(fq)
    };
    let mut pm = [exp(cn * lq[0]), exp(cn * lq[1])];
    let mut cp = pm;
    let mut r = [cn, cn];
    let mut i = zero;
    for step in 0..=EXACT_STEPS {
        let hit0 = R::and_not(u.lt(cp[0]), done);
        r[0] = R::select(hit0, r[0].min(i), r[0]);
        let hit1 = R::and_not(u.lt(cp[1]), done);
        r[1] = R::select(hit1, i, r[1]);
        done = R::or(done, hit1);
        if R::all(done) {
            break;
        }
        if step == EXACT_STEPS {
            // The geometric tail past the exact steps, for the lanes still drawing.
            let c = one / (one - powf(p_n, cn - i - one));
            let lnp = ln(p_n);
            for k in 0..2 {
                let uk = (u - cp[k]) / (one - cp[k]);
                let a = i + one + ln(one - uk / c) / lnp;
                r[k] = R::select(done, r[k], r[k].min(a));
            }
            break;
        }
        // pmf(i) = pmf(i - 1) (N + 1 - i) / i p / (1 - p).
        i = i + one;
        let step = (cn + one - i) / i;
        for k in 0..2 {
            pm[k] = pm[k] * step * odds[k];
            cp[k] = cp[k] + pm[k];
        }
    }
    let f = q - fq;
    let k = r[1] + (r[0] - r[1]) * f;
    R::select(sure, n, R::select(none, zero, k))
}

/// Quantised probabilities tabulated: `fq` in `0..QUANTA` covers `p` down to
/// `0.9^QUANTA` (about 1e-47, below the least `f32`: every drawing lane's `p` above
/// 1e-30 is in it, unless `N` is below about 1e-17).
const QUANTA: usize = 1024;

/// The bracket of the quantised probability `p_hi = 0.9^fq` of integer `fq`:
/// `ln(1 - p)` and the odds `p / (1 - p)` of `p = 0.9 p_hi` and `p_hi`.
#[inline(always)]
fn quanta<R: Real>(fq: R) -> ([R; 2], [R; 2]) {
    let zero = R::splat(0.0);
    let one = R::splat(1.0);
    let p_hi = exp(fq * R::splat(LN_QUANTUM));
    let ps = [p_hi * R::splat(P_QUANTUM as f32), p_hi];
    (
        [ln_1p(zero - ps[0]), ln_1p(zero - ps[1])],
        [ps[0] / (one - ps[0]), ps[1] / (one - ps[1])],
    )
}

/// [`quanta`] of `0..QUANTA`, one row (16 bytes) a quantum.
fn quanta_table() -> &'static [[f32; 4]] {
    static TABLE: std::sync::OnceLock<Vec<[f32; 4]>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        (0..QUANTA)
            .map(|k| {
                let (l, o) = quanta::<f32>(k as f32);
                [l[0], l[1], o[0], o[1]]
            })
            .collect()
    })
}

/// [`quanta`] read from the table at integer `fq` in `0..QUANTA`.
#[inline(always)]
fn quanta_lookup<R: Real>(fq: R) -> ([R; 2], [R; 2]) {
    let [l0, l1, o0, o1] = R::gather_rows(quanta_table(), fq);
    ([l0, l1], [o0, o1])
}

/// A cell's draw from its two uniforms and its lane's and grid's constants.
#[derive(Clone, Copy)]
pub(super) struct Draw<R> {
    pub size: R,
    pub expected: R,
    pub trials: R,
    pub count: R,
    pub d: R,
}

/// The size factor `mls`, the trial count, the binomial count and `D`
/// (the parent module's "sizes" row).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn draw<R: Real>(
    var_u: R,
    u: R,
    expected0: R,
    pmf: R,
    clamp: R,
    to_d: R,
    variation: R,
) -> Draw<R> {
    let (size, trials, expected) = sizes(var_u, expected0, variation);
    let count = approx_binomial(u, trials, pmf);
    Draw {
        size,
        expected,
        trials,
        count,
        d: cell_d(count, expected, clamp, to_d),
    }
}

/// The size factor `mls = 1 + variation erfinv(mix(-0.999, 0.999, var_u))` (a
/// negative one folded to `fract(mls) / (1 - mls)`), the trial count `max(eN mls,
/// min(eN, 1))` and the expected count `eN mls`.
#[inline(always)]
pub(super) fn sizes<R: Real>(var_u: R, expected0: R, variation: R) -> (R, R, R) {
    let zero = R::splat(0.0);
    let one = R::splat(1.0);
    let mls = one + variation * erfinv(R::splat(-0.999) + R::splat(1.998) * var_u);
    let mls = R::select(mls.le(zero), (mls - mls.floor()) / (one - mls), mls);
    let mls = mls.max(R::splat(1e-12));
    let trials = (expected0 * mls).max(expected0.min(one));
    (mls, trials, expected0 * mls)
}

/// A cell's `D`: `min(count / expected, clamp)` (0 where nothing is expected) times
/// `1 / (pi alpha_m^2)`.
#[inline(always)]
pub(super) fn cell_d<R: Real>(count: R, expected: R, clamp: R, to_d: R) -> R {
    let zero = R::splat(0.0);
    let ratio = R::select(zero.lt(expected), (count / expected).min(clamp), zero);
    ratio * to_d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quanta_table_holds_the_computed_bits() {
        let t = quanta_table();
        for (k, row) in t.iter().enumerate() {
            let (l, o) = quanta::<f32>(k as f32);
            let want = [l[0], l[1], o[0], o[1]].map(f32::to_bits);
            assert_eq!(row.map(f32::to_bits), want, "quantum {k}");
            let (l, o) = quanta_lookup::<f32>(k as f32);
            assert_eq!(
                [l[0], l[1], o[0], o[1]].map(f32::to_bits),
                want,
                "lookup {k}"
            );
        }
    }

    /// `known_zero` against the inversion it skips: wherever it holds, the
    /// inversion's count is `+0`, at the lanes closest to its bound (`u` a few ulps
    /// below it) over `p` and `N` across their ranges, on the quanta's edges and at
    /// integer `N`; and it holds for most lanes well below the bound.
    #[test]
    fn known_zero_lanes_invert_to_zero() {
        let mut rng = super::super::TestRng(0x9E37_79B9_7F4A_7C15);
        let mut f = || rng.f();
        let (mut known, mut tried) = (0u32, 0u32);
        for k in 0..400_000 {
            let mut p = 10f64.powf(-31.0 * f()) as f32;
            if k % 4 == 1 {
                // On and next to a quantum 0.9^j.
                let q = (0.9f64.powi((f() * 600.0) as i32) as f32).to_bits();
                p = f32::from_bits(q + (f() * 5.0) as u32 - 2);
            }
            let mut n = 2f64.powf(-21.0 + 45.0 * f()) as f32;
            if k % 3 == 1 {
                let m = n.round().max(1.0).to_bits();
                n = f32::from_bits(m + (f() * 5.0) as u32 - 2);
            }
            // The band around the zero-count probability `~ 1 - N p'` where a looser
            // bound would fail, the ulps below this one, and anywhere.
            let bound = 1.0 - 1.25 * (n * p) - 1.0 / 65536.0;
            let u = match k % 3 {
                0 => 1.0 - (n * p) * (0.8 + 0.6 * f() as f32),
                1 => f32::from_bits(bound.to_bits().saturating_sub((f() * 4.0) as u32)),
                _ => f() as f32,
            };
            if !(0.0..1.0).contains(&u) || !known_zero(u, n, p) {
                continue;
            }
            let count = binomial_interp(u, n, p, false);
            assert_eq!(count.to_bits(), 0, "u {u:e}, n {n:e}, p {p:e}: {count}");
            known += 1;
            tried += (k % 3 == 1) as u32;
        }
        assert!(
            known > 100_000 && tried > 50_000,
            "{known} known, {tried} at the bound"
        );
        // No draw: the inversion's own zero.
        let no_draw = [
            (1.0, f32::NAN),
            (1.0, 0.0),
            (1.0, 1e-31),
            (0.0, 0.5),
            (-1.0, 0.5),
            (f32::NAN, 0.5),
        ];
        for (n, p) in no_draw {
            assert!(known_zero(0.5, n, p), "n {n}, p {p}");
            assert_eq!(binomial_interp(0.5, n, p, false).to_bits(), 0);
        }
        // Where the inversion may count, or its answer is not 0: not known.
        for (u, n, p) in [
            (0.9, 100.0, 0.01),
            (0.5, 1.0, 1.0),
            (0.5, 1e-7, 0.5),
            (0.5, 0.0, 1.0),
        ] {
            assert!(!known_zero(u, n, p), "u {u}, n {n}, p {p}");
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    #[cfg_attr(
        not(quadraster_host_avx2),
        ignore = "needs AVX2, which the build host lacks"
    )]
    fn the_quanta_table_holds_the_avx2_bits() {
        use super::super::vmath::V8;
        if !crate::simd::SimdLevel::Avx2.is_supported() {
            panic!("built on a host with AVX2, run on a CPU without it");
        }
        // V4 needs AVX2: checked above.
        for k in (0..QUANTA).step_by(8) {
            let fq: [f32; 8] = std::array::from_fn(|j| (k + j) as f32);
            let v = V8::load(&fq, 0);
            let (a, b) = (quanta(v), quanta_lookup(v));
            let bits = |x: ([V8; 2], [V8; 2])| {
                let mut out = [[0.0f32; 8]; 4];
                for (o, c) in out.iter_mut().zip([x.0[0], x.0[1], x.1[0], x.1[1]]) {
                    c.store(o, 0);
                }
                out.map(|r| r.map(f32::to_bits))
            };
            assert_eq!(bits(a), bits(b), "quanta {k}..{}", k + 8);
        }
    }
}
