//! The published kernel's cell draws (the size `erfinv`, the trial count, the
//! binomial count and `D`), written once over [`Real`] lanes: one `f64` for the
//! scalar lane walk, four or eight for the batched quad evaluation (`super::cells`),
//! the same operations in the same order, so the same bits.

use std::f64::consts::SQRT_2;

use super::vmath::{exp, ln, ln_1p, powf, Real};

/// Above this `N p` the count is drawn from the normal approximation.
pub const NORMAL_ABOVE: f64 = 5.0;
/// Exact inversion steps before the example's geometric tail.
pub const EXACT_STEPS: u32 = 17;
/// The ratio of neighbouring quantised probabilities.
pub const P_QUANTUM: f64 = 0.9;

/// The inverse error function: Giles's single-precision polynomial as the example
/// evaluates it, in `f64` lanes (the second polynomial, for `w >= 5`, only where a
/// lane needs it), with libm's `ln` (the size draw's).
#[inline(always)]
pub(super) fn erfinv<R: Real>(x: R) -> R {
    erfinv_with(x, true)
}

/// [`erfinv`] with its `ln` from libm (`libm`) or from [`super::vmath`].
#[inline(always)]
fn erfinv_with<R: Real>(x: R, libm: bool) -> R {
    let one = R::splat(1.0);
    // The size draw `1 + variation erfinv(..)` loses up to four decimal digits to
    // `fract` where it is negative (snow's variation is 100), so its `ln` is libm's,
    // which the oracle's matches to the bit (a one-ulp polynomial misses the oracle's
    // 1e-12 there); the normal branch's quantile loses none and uses the vector `ln`.
    let y = (one - x) * (one + x);
    let w = R::splat(0.0) - if libm { y.ln_libm() } else { ln(y) };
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
/// approximation above `N p = 5` where a lane has it, else [`binomial_interp`].
#[inline(always)]
pub(super) fn approx_binomial<R: Real>(u: R, n: R, p: R) -> R {
    let zero = R::splat(0.0);
    let one = R::splat(1.0);
    let normal = R::splat(NORMAL_ABOVE).lt(p * n);
    let mut k = zero;
    if R::any(normal) {
        let e = n * p;
        let sd = (n * p * (one - p).max(zero)).sqrt();
        let z = erfinv_with(R::splat(-0.999_999) + R::splat(1.999_998) * u, false);
        let kn = e + R::splat(SQRT_2) * z * sd;
        k = kn.max(zero).min(n);
    }
    if !R::all(normal) {
        k = R::select(normal, k, binomial_interp(u, n, p, normal));
    }
    k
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
    let ln_q = R::splat(P_QUANTUM.ln());
    let sure = one.le(p);
    let none = R::or(
        R::or(p.is_nan(), p.le(R::splat(1e-30))),
        R::or(n.is_nan(), n.le(zero)),
    );
    let cn = n.ceil();
    let p_n = p * (n / cn);
    let q = ln(p_n) / ln_q;
    let fq = q.floor();
    let p_hi = exp(fq * ln_q);
    let ps = [p_hi * R::splat(P_QUANTUM), p_hi];
    let mut pm = [exp(cn * ln_1p(zero - ps[0])), exp(cn * ln_1p(zero - ps[1]))];
    let odds = [ps[0] / (one - ps[0]), ps[1] / (one - ps[1])];
    let mut cp = pm;
    let mut r = [cn, cn];
    let mut i = zero;
    let mut done = R::or(skip, R::or(sure, none));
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

/// A cell's draw from its two uniforms and its lane's and grid's constants.
#[derive(Clone, Copy)]
pub(super) struct Draw<R> {
    pub size: R,
    pub expected: R,
    pub trials: R,
    pub count: R,
    pub d: R,
}

/// The size factor `mls`, the trial count, the binomial count and the cell's `D`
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
    let zero = R::splat(0.0);
    let one = R::splat(1.0);
    let mls = one + variation * erfinv(R::splat(-0.999) + R::splat(1.998) * var_u);
    let mls = R::select(mls.le(zero), (mls - mls.floor()) / (one - mls), mls);
    let mls = mls.max(R::splat(1e-12));
    let trials = (expected0 * mls).max(expected0.min(one));
    let expected = expected0 * mls;
    let count = approx_binomial(u, trials, pmf);
    let ratio = R::select(zero.lt(expected), (count / expected).min(clamp), zero);
    Draw {
        size: mls,
        expected,
        trials,
        count,
        d: ratio * to_d,
    }
}
