//! One binomial draw `Binomial(N, p)` from one uniform, by inversion, so that a cell's
//! count is a deterministic, monotone function of its seed's uniform (nearby `p` give
//! nearby counts: sparkles fade rather than flicker as the half vector moves).
//!
//! * Small counts, `min(N p, N (1 - p)) < `[`EXACT_BELOW`]: exact inversion, summing
//!   the pmf `P(0) = (1 - p)^N`, `P(k + 1) = P(k) (N - k) / (k + 1) p / (1 - p)` until
//!   it passes `u` (on the side of `p` or `1 - p` whose mean is small, so the sum stays
//!   short); at most [`MAX_EXACT_TERMS`] terms, far in the tail for a mean below 16.
//! * Large counts: the normal approximation `N p + sqrt(N p (1 - p)) Phi^-1(u)`, rounded
//!   to the nearest integer and clamped to `[0, N]`, with the standard normal quantile
//!   `Phi^-1(u) = sqrt(2) erfinv(2u - 1)` ([`normal_quantile`]). The public Shadertoy
//!   of Zirr & Kaplanyan 2016 leaves out the `sqrt(2)`, halving the variance; the tests
//!   here check the variance is `N p (1 - p)`. Rounding adds about `1/12` to the
//!   variance (Sheppard's correction), under 1% of it past the switch point.
//!
//! The switch point 16 keeps the normal branch where the binomial's skewness
//! `(1 - 2p) / sqrt(N p (1 - p))` is below 0.25.
//!
//! `N` is a real number of trials (a cell may hold billions of microdetails) and is
//! treated as `floor(N)`; callers that want a fractional expected count round it
//! stochastically first.
//!
//! Speed: `Binomial` prepares the per-`p` part (`log1p(-q)`, `q / (1 - q)`) and
//! `Trials` the per-`N` part (`(1 - q)^N` or the normal's deviation), so a caller that
//! draws many cells with one `p` (a Zirr-Kaplanyan lane) pays the f64 `log1p` once a
//! lane and the f64 `exp` once a `(level, N)`; [`binomial`] is the two in a row, the
//! same operations in the same order, so every result is bit-identical to the one-shot
//! form (`tests/library/glint_kernels_exact.rs` pins 200 000 draws).

use super::footprint::floor_f32;
use super::random::normal_quantile;

/// Below this smaller-side mean the draw is exact.
pub const EXACT_BELOW: f32 = 16.0;
/// Most pmf terms summed by the exact branch.
pub const MAX_EXACT_TERMS: u32 = 96;

/// A draw of `Binomial(n, p)` by inversion of the uniform `u` in `(0, 1)`.
/// Returns an integer-valued `f32` in `[0, floor(n)]`; non-finite or non-positive `n`
/// and `p <= 0` give 0, `p >= 1` gives `floor(n)`.
pub fn binomial(n: f32, p: f32, u: f32) -> f32 {
    Binomial::new(p).trials(n).draw(u)
}

/// [`binomial`] with its per-`p` part computed once: a Zirr-Kaplanyan lane draws ~50
/// cells with one `p`, so `log1p(-q)` (f64) is taken once a lane instead of once a
/// cell. The operations are [`binomial`]'s, in its order, so the bits are the same.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Binomial {
    /// `p > 0` (and not NaN).
    some: bool,
    /// `p >= 1`.
    all: bool,
    /// The side of `p` or `1 - p` whose mean is small, and whether it is `1 - p`.
    q: f32,
    flip: bool,
    /// `log1p(-q)` and `q / (1 - q)` in `f64`, for the exact branch.
    log_1mq: f64,
    ratio: f64,
}

/// [`Binomial`] with its per-`n` part computed once too (`(1 - q)^n` or the normal's
/// standard deviation): a level's cells hold one of two counts.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Trials {
    n: f32,
    flip: bool,
    kind: Kind,
}

#[derive(Clone, Copy, Debug)]
enum Kind {
    Zero,
    All,
    /// Exact inversion from `P(0) = (1 - q)^n`.
    Exact {
        pmf0: f64,
        ratio: f64,
    },
    /// The normal approximation with mean `n q` and standard deviation `sd`.
    Normal {
        mean: f32,
        sd: f32,
    },
}

impl Binomial {
    #[inline]
    pub(crate) fn new(p: f32) -> Binomial {
        let some = !(p.is_nan() || p <= 0.0);
        let all = p >= 1.0;
        // Draw on the side whose mean is small; `N - Binomial(N, 1 - p)` with `1 - u`
        // keeps the draw monotone increasing in `u`.
        let (q, flip) = if p <= 0.5 {
            (p, false)
        } else {
            (1.0 - p, true)
        };
        let (log_1mq, ratio) = if some && !all {
            let q = q as f64;
            ((-q).ln_1p(), q / (1.0 - q))
        } else {
            (0.0, 0.0)
        };
        Binomial {
            some,
            all,
            q,
            flip,
            log_1mq,
            ratio,
        }
    }

    /// Prepares the draws among `n` trials (treated as `floor(n)`).
    #[inline]
    pub(crate) fn trials(&self, n: f32) -> Trials {
        let n = if n.is_finite() {
            floor_f32(n.max(0.0))
        } else {
            0.0
        };
        let kind = if n <= 0.0 || !self.some {
            Kind::Zero
        } else if self.all {
            Kind::All
        } else {
            let mean = n * self.q;
            if mean < EXACT_BELOW {
                // In `f64` so that `(1 - q)^n` for huge `n` and tiny `q` keeps its
                // precision.
                Kind::Exact {
                    pmf0: (n as f64 * self.log_1mq).exp(),
                    ratio: self.ratio,
                }
            } else {
                Kind::Normal {
                    mean,
                    sd: (mean * (1.0 - self.q)).sqrt(),
                }
            }
        };
        Trials {
            n,
            flip: self.flip,
            kind,
        }
    }
}

impl Trials {
    /// The draw for the uniform `u` in `(0, 1)`.
    #[inline]
    pub(crate) fn draw(&self, u: f32) -> f32 {
        let n = self.n;
        let (pmf0, ratio, mean, sd) = match self.kind {
            Kind::Zero => return 0.0,
            Kind::All => return n,
            Kind::Exact { pmf0, ratio } => (pmf0, ratio, 0.0, 0.0),
            Kind::Normal { mean, sd } => (0.0, 0.0, mean, sd),
        };
        let u = if u.is_finite() {
            u.clamp(0.0, 1.0)
        } else {
            0.5
        };
        let flip = self.flip;
        let k = if let Kind::Exact { .. } = self.kind {
            exact(n, pmf0, ratio, if flip { 1.0 - u } else { u })
        } else {
            let u = u.clamp(1e-7, 1.0 - 1e-7);
            let u = if flip { 1.0 - u } else { u };
            floor_f32(mean + sd * normal_quantile(u) + 0.5).clamp(0.0, n)
        };
        if flip {
            n - k
        } else {
            k
        }
    }
}

/// Exact inversion for a small mean `n q`, summing the pmf from `P(0) = pmf0`.
#[inline]
fn exact(n: f32, pmf0: f64, ratio: f64, u: f32) -> f32 {
    let (n, u) = (n as f64, u as f64);
    let mut pmf = pmf0;
    let mut cdf = pmf;
    let mut k = 0.0f64;
    let mut terms = 0;
    while u >= cdf && k < n && terms < MAX_EXACT_TERMS {
        pmf *= (n - k) / (k + 1.0) * ratio;
        k += 1.0;
        cdf += pmf;
        terms += 1;
    }
    k as f32
}

#[cfg(test)]
mod tests {
    use super::super::random::{open_unit, pcg};
    use super::*;

    /// Mean and variance of `count` draws with pcg uniforms.
    fn stats(n: f32, p: f32, count: u32) -> (f64, f64) {
        let (mut s, mut s2) = (0.0f64, 0.0f64);
        for i in 0..count {
            let k = binomial(n, p, open_unit(pcg(i ^ 0x9e37_79b9))) as f64;
            s += k;
            s2 += k * k;
        }
        let m = s / count as f64;
        (m, s2 / count as f64 - m * m)
    }

    #[test]
    fn moments_match_small_and_large_means() {
        // With M independent draws, the sample mean has standard error
        // sqrt(var / M) and the sample variance about var sqrt(2 / M) (near-normal;
        // for small means the kurtosis adds var * sqrt(1 / (M N p)), included):
        // 5 standard errors each, plus 1/12 for rounding in the normal branch.
        let m = 200_000u32;
        for (n, p) in [
            (10.0, 0.05),
            (1e6, 2e-6),
            (40.0, 0.3),
            (1000.0, 0.02),
            (1e9, 1e-4),
            (200.0, 0.9),
            (50.0, 0.6),
        ] {
            let (mean, var) = stats(n, p, m);
            let (mu, sig2) = ((n * p) as f64, (n * p * (1.0 - p)) as f64);
            let tol_m = 5.0 * (sig2 / m as f64).sqrt();
            let kurt = 1.0 / sig2.max(1e-9);
            let tol_v = 5.0 * sig2 * ((2.0 + kurt) / m as f64).sqrt() + 1.0 / 12.0;
            eprintln!(
                "binomial N {n} p {p}: mean {mean:.4} vs {mu:.4} (tol {tol_m:.4}), \
                 variance {var:.4} vs {sig2:.4} (tol {tol_v:.4})"
            );
            assert!(
                (mean - mu).abs() < tol_m,
                "N {n} p {p}: mean {mean} vs {mu} (tol {tol_m})"
            );
            assert!(
                (var - sig2).abs() < tol_v,
                "N {n} p {p}: variance {var} vs {sig2} (tol {tol_v})"
            );
        }
    }

    #[test]
    fn normal_branch_has_full_variance() {
        // The Shadertoy's missing sqrt(2) would give half of N p (1 - p).
        let (_, var) = stats(1e5, 0.01, 100_000);
        let sig2 = 1e5 * 0.01 * 0.99;
        assert!(var > 0.95 * sig2 && var < 1.05 * sig2, "{var} vs {sig2}");
    }

    #[test]
    fn edges_and_monotonicity() {
        assert_eq!(binomial(0.0, 0.5, 0.5), 0.0);
        assert_eq!(binomial(10.0, 0.0, 0.9), 0.0);
        assert_eq!(binomial(10.0, 1.0, 0.1), 10.0);
        assert_eq!(binomial(f32::NAN, 0.5, 0.5), 0.0);
        assert_eq!(binomial(10.0, f32::NAN, 0.5), 0.0);
        assert!(binomial(f32::INFINITY, 0.5, 0.5) == 0.0);
        assert!(binomial(1e30, 0.5, 0.999_999).is_finite());
        for (n, p) in [(8.0, 0.3), (1e4, 0.4), (100.0, 0.97)] {
            let mut last = -1.0;
            for i in 1..1000 {
                let k = binomial(n, p, i as f32 / 1000.0);
                assert!(k >= last && k <= n, "{n} {p}: {k} after {last}");
                last = k;
            }
        }
    }
}
