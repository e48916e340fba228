//! The Cook-Torrance microfacet BRDF, lane by lane:
//!
//! `f = D(h) G(l, v) F(v, h) / (4 |n.l| |n.v|)` plus a Lambertian diffuse term.
//!
//! Roughness is the microfacet `alpha` throughout (the GGX width), never "perceptual
//! roughness" (`alpha = perceptual^2`); scene files convert when they say so.
//! The masking-shadowing and the `1 / (4 n.l n.v)` factor are folded into one
//! visibility term `V = G / (4 n.l n.v)` (Heitz 2014, eq. 99, height-correlated Smith
//! for GGX), which stays finite where `n.l` or `n.v` reach zero.
//!
//! Besides the isotropic GGX the default material has always used ([`d_ggx`],
//! [`v_smith_ggx_correlated`], kept bit for bit), this module has both NDFs the
//! specular antialiasing filters are defined for, GGX and Beckmann, in three forms:
//!
//! * isotropic, from `n.h` and one alpha ([`d_ggx`], [`d_beckmann`]);
//! * anisotropic, from the half vector in the tangent frame `(h.t, h.b, h.n)` and
//!   `(alpha_t, alpha_b)` ([`d_ggx_aniso`], [`d_beckmann_aniso`]);
//! * general, from a symmetric 2x2 matrix `A` of squared alphas in slope space
//!   ([`AlphaMatrix`], [`d_ggx_matrix`], [`d_beckmann_matrix`]): the slope
//!   distribution `P22(s)` is `1 / (pi sqrt(det A) (1 + s^T A^-1 s)^2)` (GGX) or
//!   `exp(-s^T A^-1 s) / (pi sqrt(det A))` (Beckmann) and `D = P22(s) / cos^4 theta_h`
//!   (Heitz 2014, slope-space NDFs; Walter et al. 2007, eqs. 33 and 25), with `s = -h.xy / h.z`.
//!   A filtered roughness that is not aligned with the tangent frame (Tokuyoshi and
//!   Kaplanyan 2021) is shaded with this form.
//!
//! Masking-shadowing is the height-correlated Smith `G2 = 1 / (1 + Lambda(l) +
//! Lambda(v))` (Heitz 2014, eq. 99) with the exact GGX `Lambda` ([`lambda_ggx`]) or
//! Walter et al. 2007's rational approximation for Beckmann ([`lambda_beckmann`]), and
//! for anisotropy the projected roughness `alpha_o^2 = w.xy^T A w.xy / |w.xy|^2`
//! ([`projected_alpha2`], Heitz 2014, anisotropic Smith). [`Ndf`] picks the pair.
//!
//! Everything that takes a half vector or a direction *in the tangent frame* expects a
//! unit vector. Alphas are clamped to [`MIN_ALPHA`]`..=`[`MAX_ALPHA`] by the general
//! forms, so that `alpha -> 0` (a mirror) never divides by zero; the isotropic GGX
//! functions of the original path keep their exact arithmetic and do no clamping.

use crate::wide::Lanes;
use crate::wide::F4;
#[cfg(target_arch = "x86_64")]
use crate::wide::F8;
use std::f32::consts::PI;

/// Smallest alpha the anisotropic and general forms evaluate: smaller ones (and NaN)
/// are raised to it. At `1e-3` the GGX peak `1 / (pi alpha^2)` is `3.2e5`, far from
/// `f32` overflow, and `det A = alpha^4 = 1e-12` is still a normal number.
pub const MIN_ALPHA: f32 = 1e-3;
/// `MIN_ALPHA^2`, the smallest diagonal entry of an [`AlphaMatrix`].
pub const MIN_ALPHA2: f32 = MIN_ALPHA * MIN_ALPHA;
/// Largest alpha the anisotropic and general forms evaluate (larger ones and `+inf`
/// are lowered to it). Filters may push alpha past 1 (Kaplanyan 2016 adds up to
/// `2 * 0.7^2` to `alpha^2`), which the NDFs handle; this only keeps the arithmetic
/// finite.
pub const MAX_ALPHA: f32 = 100.0;
/// `MAX_ALPHA^2`.
pub const MAX_ALPHA2: f32 = MAX_ALPHA * MAX_ALPHA;

/// `x` clamped to `lo..=hi`, NaN to `lo`, as a compare and a select.
#[inline(always)]
fn clamp_or_low_lanes<L: Lanes>(x: L, lo: f32, hi: f32) -> L {
    let lo = L::splat(lo);
    L::select(x.ge(lo), x.at_most(hi), lo)
}

/// `alpha` clamped to `MIN_ALPHA..=MAX_ALPHA`, NaN to `MIN_ALPHA`.
#[inline(always)]
pub fn clamp_alpha<L: Lanes>(alpha: L) -> L {
    clamp_or_low_lanes(alpha, MIN_ALPHA, MAX_ALPHA)
}

/// A squared alpha clamped to `MIN_ALPHA2..=MAX_ALPHA2`, NaN to `MIN_ALPHA2`.
#[inline(always)]
pub fn clamp_alpha2<L: Lanes>(alpha2: L) -> L {
    clamp_or_low_lanes(alpha2, MIN_ALPHA2, MAX_ALPHA2)
}

/// `d` where `h_n > 0` and `d` is finite, else 0: the GGX forms' guard.
#[inline(always)]
fn upper_and_finite<L: Lanes>(h_n: L, d: L) -> L {
    L::select(h_n.gt(L::ZERO) & d.finite_mask(), d, L::ZERO)
}

/// `v` where finite, shrunk into `[-lim, lim]`; NaN and infinities to 0: the cross
/// terms' clamp.
#[inline(always)]
pub(crate) fn clamp_cross_term<L: Lanes>(v: L, lim: L) -> L {
    L::select(v.finite_mask(), v.max(-lim).min(lim), L::ZERO)
}

/// A symmetric 2x2 matrix per lane: `[[xx, xy], [xy, yy]]`. As roughness it holds
/// squared alphas in slope space along the tangent (x) and bitangent (y): an isotropic
/// alpha is `diag(alpha^2, alpha^2)`, an anisotropic one `diag(alpha_t^2, alpha_b^2)`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct AlphaMatrix<L = F4> {
    /// `m[0][0]`.
    pub xx: L,
    /// `m[0][1] = m[1][0]`.
    pub xy: L,
    /// `m[1][1]`.
    pub yy: L,
}

impl AlphaMatrix {
    /// `R diag(alpha_x^2, alpha_y^2) R^T` with `R` the rotation by `angle` radians: an
    /// anisotropic lobe whose axes are turned away from the tangent frame.
    pub fn rotated(alpha_x: f32, alpha_y: f32, angle: f32) -> AlphaMatrix {
        let (s, c) = angle.sin_cos();
        let (a, b) = (alpha_x * alpha_x, alpha_y * alpha_y);
        AlphaMatrix {
            xx: F4::splat(c * c * a + s * s * b),
            xy: F4::splat(c * s * (a - b)),
            yy: F4::splat(s * s * a + c * c * b),
        }
    }
}

#[cfg(target_arch = "x86_64")]
impl AlphaMatrix<F8> {
    /// Two quads' matrices side by side.
    #[inline(always)]
    pub(crate) fn join(a: &AlphaMatrix, b: &AlphaMatrix) -> AlphaMatrix<F8> {
        AlphaMatrix {
            xx: F8::join(a.xx, b.xx),
            xy: F8::join(a.xy, b.xy),
            yy: F8::join(a.yy, b.yy),
        }
    }
}

impl<L: Lanes> AlphaMatrix<L> {
    /// `diag(xx, yy)`.
    #[inline(always)]
    pub fn diag(xx: L, yy: L) -> AlphaMatrix<L> {
        AlphaMatrix {
            xx,
            xy: L::ZERO,
            yy,
        }
    }
    /// `diag(alpha_t^2, alpha_b^2)`.
    #[inline(always)]
    pub fn from_alphas(alpha_t: L, alpha_b: L) -> AlphaMatrix<L> {
        AlphaMatrix::diag(alpha_t * alpha_t, alpha_b * alpha_b)
    }
    /// `diag(alpha^2, alpha^2)`.
    #[inline(always)]
    pub fn isotropic(alpha: L) -> AlphaMatrix<L> {
        AlphaMatrix::from_alphas(alpha, alpha)
    }
    /// Determinant, lane by lane.
    #[inline(always)]
    pub fn det(&self) -> L {
        self.xx * self.yy - self.xy * self.xy
    }
    /// `(x, y) M (x, y)^T`, lane by lane.
    #[inline(always)]
    pub fn quadratic_form(&self, x: L, y: L) -> L {
        self.xx * x * x + L::splat(2.0) * self.xy * x * y + self.yy * y * y
    }
    /// `(x, y) adj(M) (x, y)^T` (so `= det(M) (x, y) M^-1 (x, y)^T`), lane by lane.
    #[inline(always)]
    pub fn adjugate_quadratic_form(&self, x: L, y: L) -> L {
        self.yy * x * x - L::splat(2.0) * self.xy * x * y + self.xx * y * y
    }
    /// [`Self::det`], without the cross term when `DIAG` (see
    /// [`Ndf::d_times_visibility_diag`]).
    #[inline(always)]
    fn det_k<const DIAG: bool>(&self) -> L {
        if DIAG {
            self.xx * self.yy
        } else {
            self.det()
        }
    }
    /// [`Self::adjugate_quadratic_form`], without the cross term when `DIAG`.
    #[inline(always)]
    fn adjugate_quadratic_form_k<const DIAG: bool>(&self, x: L, y: L) -> L {
        if DIAG {
            self.yy * x * x + self.xx * y * y
        } else {
            self.adjugate_quadratic_form(x, y)
        }
    }
    /// Squared alphas of the diagonal, `(xx, yy)`, as alphas.
    #[inline(always)]
    pub fn diagonal_alphas(&self) -> (L, L) {
        (self.xx.sqrt(), self.yy.sqrt())
    }
    /// The matrix made safe to evaluate: diagonal entries clamped to
    /// `MIN_ALPHA2..=MAX_ALPHA2` (NaN to the minimum), the off-diagonal (NaN to 0)
    /// shrunk so that `det >= max(MIN_ALPHA2^2, 1e-4 xx yy)` (the second bound keeps
    /// the rounding of `xx yy - xy^2` from reaching zero). Positive definite in every
    /// lane.
    #[inline(always)]
    pub fn clamped(&self) -> AlphaMatrix<L> {
        let xx = clamp_or_low_lanes(self.xx, MIN_ALPHA2, MAX_ALPHA2);
        let yy = clamp_or_low_lanes(self.yy, MIN_ALPHA2, MAX_ALPHA2);
        let p = xx * yy;
        let lim = (p - MIN_ALPHA2 * MIN_ALPHA2)
            .min(p * 0.9999)
            .at_least(0.0)
            .sqrt();
        let xy = clamp_cross_term(self.xy, lim);
        AlphaMatrix { xx, xy, yy }
    }
}

/// GGX / Trowbridge-Reitz NDF, isotropic: `D = a^2 / (pi ((n.h)^2 (a^2 - 1) + 1)^2)`
/// (Walter et al. 2007, eq. 33).
#[inline(always)]
pub fn d_ggx<L: Lanes>(n_dot_h: L, alpha: L) -> L {
    let a2 = alpha * alpha;
    let t = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
    a2 / (t * t * PI)
}

/// Height-correlated Smith visibility for GGX, `G2 / (4 n.l n.v)` (Heitz 2014, eq. 99):
/// `0.5 / (n.l sqrt(n.v^2 (1 - a^2) + a^2) + n.v sqrt(n.l^2 (1 - a^2) + a^2))`.
/// Zero where the denominator is zero.
#[inline(always)]
pub fn v_smith_ggx_correlated<L: Lanes>(n_dot_l: L, n_dot_v: L, alpha: L) -> L {
    let a2 = alpha * alpha;
    let one_minus = L::ONE - a2;
    let gv = n_dot_l * (n_dot_v * n_dot_v * one_minus + a2).sqrt();
    let gl = n_dot_v * (n_dot_l * n_dot_l * one_minus + a2).sqrt();
    (gv + gl).div_where_positive(0.5)
}

/// Schlick's Fresnel: `F = F0 + (1 - F0) (1 - v.h)^5` (Schlick 1994).
#[inline(always)]
pub fn f_schlick<L: Lanes>(f0: L, v_dot_h: L) -> L {
    let m = (L::ONE - v_dot_h).saturate();
    let m2 = m * m;
    f0 + (L::ONE - f0) * (m2 * m2 * m)
}

/// Lambertian diffuse, `albedo / pi`.
#[inline(always)]
pub fn lambert<L: Lanes>(albedo: L) -> L {
    albedo * (1.0 / PI)
}

/// Beckmann NDF, isotropic: `D = exp(-tan^2 theta_h / a^2) / (pi a^2 cos^4 theta_h)`
/// (Walter et al. 2007, eq. 25). `alpha` is clamped to [`MIN_ALPHA`]`..=`[`MAX_ALPHA`];
/// zero where `n.h <= 1e-8` (the lobe is `exp(-1e16 / a^2)` there).
#[inline]
pub fn d_beckmann<L: Lanes>(n_dot_h: L, alpha: L) -> L {
    let a2 = clamp_alpha(alpha) * clamp_alpha(alpha);
    n_dot_h.zip(a2, |c, a2| {
        if c.is_nan() || c <= 1e-8 {
            return 0.0;
        }
        let c2 = (c * c).min(1.0);
        beckmann_from_exponent((1.0 - c2) / (c2 * a2), a2, c2)
    })
}

/// `exp(-e) / (pi sqrt_det cos^4)` with the exponent cut off where the lobe is below
/// `f32` resolution (and NaN exponents giving zero).
#[inline(always)]
fn beckmann_from_exponent(e: f32, sqrt_det: f32, cos2: f32) -> f32 {
    if e <= 80.0 {
        (-e).exp() / (PI * sqrt_det * cos2 * cos2)
    } else {
        0.0
    }
}

/// GGX NDF, anisotropic, from the unit half vector in the tangent frame
/// `(h.t, h.b, h.n)`: `D = 1 / (pi a_t a_b ((h.t / a_t)^2 + (h.b / a_b)^2 + (h.n)^2)^2)`
/// (Heitz 2014, anisotropic GGX). Zero where `h.n <= 0`; alphas clamped.
#[inline]
pub fn d_ggx_aniso<L: Lanes>(h_t: L, h_b: L, h_n: L, alpha_t: L, alpha_b: L) -> L {
    let (at, ab) = (clamp_alpha(alpha_t), clamp_alpha(alpha_b));
    let (xt, xb) = (h_t / at, h_b / ab);
    let t = xt * xt + xb * xb + h_n * h_n;
    let d = L::ONE / (L::splat(PI) * at * ab * t * t);
    upper_and_finite(h_n, d)
}

/// Beckmann NDF, anisotropic, from the unit half vector in the tangent frame:
/// `D = exp(-((h.t / a_t)^2 + (h.b / a_b)^2) / (h.n)^2) / (pi a_t a_b (h.n)^4)`
/// (Heitz 2014, anisotropic Beckmann). Zero where `h.n <= 1e-8`; alphas clamped.
#[inline]
pub fn d_beckmann_aniso<L: Lanes>(h_t: L, h_b: L, h_n: L, alpha_t: L, alpha_b: L) -> L {
    let (at, ab) = (clamp_alpha(alpha_t), clamp_alpha(alpha_b));
    let (xt, xb) = (h_t / at, h_b / ab);
    let q = xt * xt + xb * xb;
    h_n.zip3(q, at * ab, beckmann_lane)
}

/// One lane of the Beckmann forms: `exp(-q / c^2) / (pi sqrt_det c^4)`, zero where
/// `c <= 1e-8` or NaN.
#[inline(always)]
fn beckmann_lane(c: f32, q: f32, sqrt_det: f32) -> f32 {
    if c.is_nan() || c <= 1e-8 {
        return 0.0;
    }
    let c2 = (c * c).min(1.0);
    beckmann_from_exponent(q / c2, sqrt_det, c2)
}

/// GGX NDF for a general slope-space roughness matrix `A` (squared alphas):
/// `D = P22(s) / cos^4 theta_h` with `P22(s) = 1 / (pi sqrt(det A) (1 + s^T A^-1 s)^2)`
/// and `s = -h.xy / h.z`. For a unit half vector `cos^4 (1 + s^T A^-1 s)^2 =
/// (h.z^2 + h.xy^T A^-1 h.xy)^2`, which is what is evaluated: no division by `h.z`.
/// `A` is [`AlphaMatrix::clamped`] first; zero where `h.n <= 0`.
#[inline(always)]
pub fn d_ggx_matrix<L: Lanes>(h_t: L, h_b: L, h_n: L, a: &AlphaMatrix<L>) -> L {
    d_ggx_clamped::<L, false>(h_t, h_b, h_n, &a.clamped())
}

/// [`d_ggx_matrix`] for an `A` already [`AlphaMatrix::clamped`].
#[inline(always)]
fn d_ggx_clamped<L: Lanes, const DIAG: bool>(h_t: L, h_b: L, h_n: L, a: &AlphaMatrix<L>) -> L {
    let det = a.det_k::<DIAG>();
    let q = a.adjugate_quadratic_form_k::<DIAG>(h_t, h_b) / det;
    let t = h_n * h_n + q;
    let d = L::ONE / (L::splat(PI) * det.sqrt() * t * t);
    upper_and_finite(h_n, d)
}

/// Beckmann NDF for a general slope-space roughness matrix `A` (squared alphas):
/// `D = exp(-s^T A^-1 s) / (pi sqrt(det A) cos^4 theta_h)`, `s = -h.xy / h.z`.
/// `A` is [`AlphaMatrix::clamped`] first; zero where `h.n <= 1e-8`.
#[inline(always)]
pub fn d_beckmann_matrix<L: Lanes>(h_t: L, h_b: L, h_n: L, a: &AlphaMatrix<L>) -> L {
    d_beckmann_clamped::<L, false>(h_t, h_b, h_n, &a.clamped())
}

/// [`d_beckmann_matrix`] for an `A` already [`AlphaMatrix::clamped`].
#[inline(always)]
fn d_beckmann_clamped<L: Lanes, const DIAG: bool>(h_t: L, h_b: L, h_n: L, a: &AlphaMatrix<L>) -> L {
    let det = a.det_k::<DIAG>();
    let q = a.adjugate_quadratic_form_k::<DIAG>(h_t, h_b) / det;
    h_n.zip3(q, det.sqrt(), beckmann_lane)
}

/// The projected roughness of direction `w` (unit, in the tangent frame):
/// `alpha_o^2 = w.xy^T A w.xy / |w.xy|^2` (Heitz 2014, anisotropic Smith, written with
/// the matrix: `cos^2 phi a_x^2 + sin^2 phi a_y^2` for a diagonal `A`; pass a
/// [`AlphaMatrix::clamped`] one). Where
/// `|w.xy|` is zero (normal incidence, where `Lambda` is zero whatever the alpha) it
/// gives the mean of the diagonal.
#[inline(always)]
pub fn projected_alpha2<L: Lanes>(w_t: L, w_b: L, a: &AlphaMatrix<L>) -> L {
    let r2 = w_t * w_t + w_b * w_b;
    let q = a.quadratic_form(w_t, w_b);
    let mean = (a.xx + a.yy) * 0.5;
    L::select(r2.gt(L::splat(1e-12)), q / r2, mean)
}

/// [`projected_alpha2`], for a diagonal `A` without its cross term when `DIAG`
/// ([`Ndf::d_times_visibility_diag`]).
#[inline(always)]
fn projected_alpha2_k<L: Lanes, const DIAG: bool>(w_t: L, w_b: L, a: &AlphaMatrix<L>) -> L {
    if !DIAG {
        return projected_alpha2(w_t, w_b, a);
    }
    let r2 = w_t * w_t + w_b * w_b;
    let q = a.xx * w_t * w_t + a.yy * w_b * w_b;
    let mean = (a.xx + a.yy) * 0.5;
    L::select(r2.gt(L::splat(1e-12)), q / r2, mean)
}

/// `sin^2` from `cos`, clamped to `[0, 1]`.
#[inline(always)]
fn sin2<L: Lanes>(cos: L) -> L {
    (L::ONE - cos * cos).clamp(0.0, 1.0)
}

/// Smith `Lambda` for GGX, exact: `(-1 + sqrt(1 + alpha_o^2 tan^2 theta)) / 2`
/// (Heitz 2014, GGX), with `alpha_o^2` the projected roughness ([`clamp_alpha2`]-ed).
/// `cos` is clamped to `>= 1e-6` so that grazing directions give a large finite value.
#[inline]
pub fn lambda_ggx<L: Lanes>(cos: L, alpha_o2: L) -> L {
    let c = cos.clamp(1e-6, 1.0);
    let tan2 = sin2(c) / (c * c);
    ((L::ONE + clamp_alpha2(alpha_o2) * tan2).sqrt() - 1.0) * 0.5
}

/// Smith `Lambda` for Beckmann with Walter et al. 2007's rational approximation (their
/// eq. 27, written for `Lambda = 1 / G1 - 1` as Heitz 2014 does): with
/// `a = 1 / (alpha_o tan theta)`, `Lambda = (1 - 1.259 a + 0.396 a^2) / (3.535 a +
/// 2.181 a^2)` for `a < 1.6`, else 0. `cos` is clamped to `>= 1e-6`, `alpha_o^2` by
/// [`clamp_alpha2`].
#[inline]
pub fn lambda_beckmann<L: Lanes>(cos: L, alpha_o2: L) -> L {
    let c = cos.clamp(1e-6, 1.0);
    let alpha_sin = (clamp_alpha2(alpha_o2) * sin2(c)).sqrt();
    c.zip(alpha_sin, |c, s| {
        if c >= 1.6 * s {
            0.0
        } else {
            let a = c / s;
            (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 * a + 2.181 * a * a)
        }
    })
}

/// `cos * Lambda_beckmann`, which stays finite as `cos -> 0` (it tends to
/// `alpha_o sin / 3.535`).
#[inline(always)]
fn cos_lambda_beckmann<L: Lanes>(cos: L, alpha_o2: L) -> L {
    let alpha_sin = (alpha_o2.at_least(0.0) * sin2(cos)).sqrt();
    cos.zip(alpha_sin, |c, s| {
        let c = c.max(0.0);
        if c >= 1.6 * s {
            0.0
        } else {
            let a = c / s;
            s * (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 + 2.181 * a)
        }
    })
}

/// Height-correlated Smith masking-shadowing, `G2 = 1 / (1 + Lambda_l + Lambda_v)`
/// (Heitz 2014, eq. 99).
#[inline]
pub fn g2_height_correlated<L: Lanes>(lambda_l: L, lambda_v: L) -> L {
    L::ONE / (L::ONE + lambda_l + lambda_v)
}

/// A direction in the tangent frame: `(w.t, w.b, w.n)`, unit length.
pub type LocalDir<L = F4> = (L, L, L);

/// Height-correlated Smith visibility `G2 / (4 n.l n.v)` for GGX with the roughness
/// matrix `A`. With `alpha_o^2 sin^2 = w.xy^T A w.xy` this is
/// `0.5 / (n.v sqrt(n.l^2 + alpha_l^2 sin_l^2) + n.l sqrt(n.v^2 + alpha_v^2 sin_v^2))`,
/// the same rearrangement as [`v_smith_ggx_correlated`] (which it equals for an
/// isotropic `A`). `sin^2` is taken as `1 - cos^2` of the (clamped) cosines given, so
/// callers may clamp `n.l` and `n.v` as the shader does. Zero where the denominator is.
#[inline(always)]
pub fn v_smith_ggx_matrix<L: Lanes>(l: LocalDir<L>, v: LocalDir<L>, a: &AlphaMatrix<L>) -> L {
    v_smith_ggx_clamped::<L, false>(l, v, &a.clamped())
}

/// [`v_smith_ggx_matrix`] for an `A` already [`AlphaMatrix::clamped`].
#[inline(always)]
fn v_smith_ggx_clamped<L: Lanes, const DIAG: bool>(
    l: LocalDir<L>,
    v: LocalDir<L>,
    a: &AlphaMatrix<L>,
) -> L {
    let (nl, nv) = (l.2, v.2);
    let al = projected_alpha2_k::<L, DIAG>(l.0, l.1, a) * sin2(nl);
    let av = projected_alpha2_k::<L, DIAG>(v.0, v.1, a) * sin2(nv);
    let den = nv * (nl * nl + al).sqrt() + nl * (nv * nv + av).sqrt();
    den.div_where_positive(0.5)
}

/// Height-correlated Smith visibility `G2 / (4 n.l n.v)` for Beckmann with the
/// roughness matrix `A` and [`lambda_beckmann`]: evaluated as
/// `1 / (4 (n.l n.v + n.v (n.l Lambda_l) + n.l (n.v Lambda_v)))`, which stays finite
/// at grazing. Zero where the denominator is.
#[inline(always)]
pub fn v_smith_beckmann_matrix<L: Lanes>(l: LocalDir<L>, v: LocalDir<L>, a: &AlphaMatrix<L>) -> L {
    v_smith_beckmann_clamped::<L, false>(l, v, &a.clamped())
}

/// [`v_smith_beckmann_matrix`] for an `A` already [`AlphaMatrix::clamped`].
#[inline(always)]
fn v_smith_beckmann_clamped<L: Lanes, const DIAG: bool>(
    l: LocalDir<L>,
    v: LocalDir<L>,
    a: &AlphaMatrix<L>,
) -> L {
    let (nl, nv) = (l.2.at_least(0.0), v.2.at_least(0.0));
    let cl = cos_lambda_beckmann(nl, projected_alpha2_k::<L, DIAG>(l.0, l.1, a));
    let cv = cos_lambda_beckmann(nv, projected_alpha2_k::<L, DIAG>(v.0, v.1, a));
    let den = (nl * nv + nv * cl + nl * cv) * 4.0;
    den.div_where_positive(1.0)
}

/// Which microfacet distribution a material uses; each comes with its own Smith term.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Ndf {
    /// GGX / Trowbridge-Reitz (Walter et al. 2007, eq. 33), exact Smith `Lambda`.
    #[default]
    Ggx,
    /// Beckmann (Walter et al. 2007, eq. 25), Smith `Lambda` by Walter's eq. 27.
    Beckmann,
}

impl Ndf {
    /// `D(h)` for the unit half vector `h` in the tangent frame and the roughness `A`.
    #[inline(always)]
    pub fn d<L: Lanes>(self, h: LocalDir<L>, a: &AlphaMatrix<L>) -> L {
        match self {
            Ndf::Ggx => d_ggx_matrix(h.0, h.1, h.2, a),
            Ndf::Beckmann => d_beckmann_matrix(h.0, h.1, h.2, a),
        }
    }
    /// The visibility `G2 / (4 n.l n.v)` for `l` and `v` in the tangent frame.
    #[inline(always)]
    pub fn visibility<L: Lanes>(self, l: LocalDir<L>, v: LocalDir<L>, a: &AlphaMatrix<L>) -> L {
        match self {
            Ndf::Ggx => v_smith_ggx_matrix(l, v, a),
            Ndf::Beckmann => v_smith_beckmann_matrix(l, v, a),
        }
    }
    /// `D(h) V(l, v)` with `A` clamped once for both ([`AlphaMatrix::clamped`] is
    /// idempotent, so this is [`Ndf::d`] times [`Ndf::visibility`] bit for bit).
    #[inline(always)]
    pub fn d_times_visibility<L: Lanes>(
        self,
        h: LocalDir<L>,
        l: LocalDir<L>,
        v: LocalDir<L>,
        a: &AlphaMatrix<L>,
    ) -> L {
        let a = a.clamped();
        match self {
            Ndf::Ggx => {
                d_ggx_clamped::<L, false>(h.0, h.1, h.2, &a)
                    * v_smith_ggx_clamped::<L, false>(l, v, &a)
            }
            Ndf::Beckmann => {
                d_beckmann_clamped::<L, false>(h.0, h.1, h.2, &a)
                    * v_smith_beckmann_clamped::<L, false>(l, v, &a)
            }
        }
    }
    /// [`Self::d_times_visibility`] for a diagonal `A` (cross term zero, as the
    /// axis-aligned and isotropic NDF filters give it), bit for bit on finite input:
    /// `clamped` turns a zero cross term into `+-0`, and in `det`, the quadratic forms
    /// and the projected roughness a `+-0` cross product added to or subtracted from
    /// the non-negative diagonal terms leaves their bits, so those terms are left out
    /// (a square root, the cross term's clamp and eight multiplies a lane fewer).
    #[inline(always)]
    pub(crate) fn d_times_visibility_diag<L: Lanes>(
        self,
        h: LocalDir<L>,
        l: LocalDir<L>,
        v: LocalDir<L>,
        a: &AlphaMatrix<L>,
    ) -> L {
        let a = AlphaMatrix::diag(
            clamp_or_low_lanes(a.xx, MIN_ALPHA2, MAX_ALPHA2),
            clamp_or_low_lanes(a.yy, MIN_ALPHA2, MAX_ALPHA2),
        );
        match self {
            Ndf::Ggx => {
                d_ggx_clamped::<L, true>(h.0, h.1, h.2, &a)
                    * v_smith_ggx_clamped::<L, true>(l, v, &a)
            }
            Ndf::Beckmann => {
                d_beckmann_clamped::<L, true>(h.0, h.1, h.2, &a)
                    * v_smith_beckmann_clamped::<L, true>(l, v, &a)
            }
        }
    }
    /// The visibility for an `A` already [`AlphaMatrix::clamped`] (the glint path's,
    /// whose `D` comes from elsewhere).
    #[inline(always)]
    pub fn visibility_clamped<L: Lanes>(
        self,
        l: LocalDir<L>,
        v: LocalDir<L>,
        a: &AlphaMatrix<L>,
    ) -> L {
        match self {
            Ndf::Ggx => v_smith_ggx_clamped::<L, false>(l, v, a),
            Ndf::Beckmann => v_smith_beckmann_clamped::<L, false>(l, v, a),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The GGX NDF is normalised: the integral of D(h) (n.h) over the hemisphere is 1.
    #[test]
    fn ggx_is_normalised() {
        for alpha in [0.05f32, 0.2, 0.5, 1.0] {
            let n = 20000;
            let mut sum = 0.0f64;
            for i in 0..n {
                // Integrate over cos(theta) in [0,1]: d(omega) = 2 pi d(cos).
                let c = (i as f64 + 0.5) / n as f64;
                let d = d_ggx(F4::splat(c as f32), F4::splat(alpha)).0[0] as f64;
                sum += d * c * 2.0 * std::f64::consts::PI / n as f64;
            }
            assert!((sum - 1.0).abs() < 0.01, "alpha {alpha}: {sum}");
        }
    }

    /// `integral of f(h) cos(theta_h) d(omega)` over the hemisphere, four `phi` at a
    /// time, by the midpoint rule in `theta` and `phi`.
    fn hemisphere_integral(f: impl Fn(LocalDir) -> F4) -> f64 {
        let (nt, np) = (3000, 256);
        let dt = std::f64::consts::FRAC_PI_2 / nt as f64;
        let dp = 2.0 * std::f64::consts::PI / np as f64;
        let mut sum = 0.0f64;
        for i in 0..nt {
            let theta = (i as f64 + 0.5) * dt;
            let (st, ct) = theta.sin_cos();
            for j in (0..np).step_by(4) {
                let phi = |k: usize| (j + k) as f64 * dp + 0.5 * dp;
                let h_t = F4(std::array::from_fn(|k| (st * phi(k).cos()) as f32));
                let h_b = F4(std::array::from_fn(|k| (st * phi(k).sin()) as f32));
                let d = f((h_t, h_b, F4::splat(ct as f32)));
                for k in 0..4 {
                    sum += d.0[k] as f64 * ct * st * dt * dp;
                }
            }
        }
        sum
    }

    fn configs() -> Vec<(&'static str, AlphaMatrix)> {
        vec![
            ("iso 0.05", AlphaMatrix::isotropic(F4::splat(0.05))),
            ("iso 0.3", AlphaMatrix::isotropic(F4::splat(0.3))),
            ("iso 0.8", AlphaMatrix::isotropic(F4::splat(0.8))),
            (
                "aniso 0.1 x 0.4",
                AlphaMatrix::from_alphas(F4::splat(0.1), F4::splat(0.4)),
            ),
            (
                "aniso 0.6 x 0.2",
                AlphaMatrix::from_alphas(F4::splat(0.6), F4::splat(0.2)),
            ),
            (
                "rotated 0.15 x 0.5 by 0.6 rad",
                AlphaMatrix::rotated(0.15, 0.5, 0.6),
            ),
        ]
    }

    /// Every NDF form is normalised: the integral of `D cos(theta_h)` is 1.
    #[test]
    fn all_ndfs_are_normalised() {
        for (name, a) in configs() {
            let (at, ab) = a.diagonal_alphas();
            let diagonal = a.xy == F4::ZERO;
            for ndf in [Ndf::Ggx, Ndf::Beckmann] {
                let m = hemisphere_integral(|h| ndf.d(h, &a));
                assert!((m - 1.0).abs() < 5e-3, "{ndf:?} matrix {name}: {m}");
                if diagonal {
                    let d = hemisphere_integral(|h| match ndf {
                        Ndf::Ggx => d_ggx_aniso(h.0, h.1, h.2, at, ab),
                        Ndf::Beckmann => d_beckmann_aniso(h.0, h.1, h.2, at, ab),
                    });
                    assert!((d - 1.0).abs() < 5e-3, "{ndf:?} aniso {name}: {d}");
                }
            }
        }
        for alpha in [0.05f32, 0.3, 0.8] {
            let b = hemisphere_integral(|h| d_beckmann(h.2, F4::splat(alpha)));
            assert!((b - 1.0).abs() < 5e-3, "Beckmann iso {alpha}: {b}");
        }
    }

    /// Unit half vectors in the tangent frame, spread over the hemisphere.
    fn half_vectors() -> Vec<LocalDir> {
        let mut out = Vec::new();
        for i in 0..40 {
            let theta = (i as f32 + 0.5) / 40.0 * 1.55;
            let phi = [0.3f32, 1.9, 3.4, 5.1].map(|p| p + i as f32 * 0.37);
            let (st, ct) = theta.sin_cos();
            out.push((
                F4(phi.map(|p| st * p.cos())),
                F4(phi.map(|p| st * p.sin())),
                F4::splat(ct),
            ));
        }
        out
    }

    fn close(a: F4, b: F4, rel: f32) -> bool {
        (0..4).all(|i| (a.0[i] - b.0[i]).abs() <= rel * a.0[i].abs().max(b.0[i].abs()) + 1e-9)
    }

    /// The matrix form equals the per-axis form for a diagonal `A`, and both equal the
    /// isotropic functions (the existing `d_ggx` among them) for an isotropic one.
    #[test]
    fn matrix_form_equals_diagonal_and_isotropic_forms() {
        for h in half_vectors() {
            for (at, ab) in [(0.05f32, 0.05f32), (0.3, 0.3), (0.1, 0.4), (0.7, 0.2)] {
                let (at, ab) = (F4::splat(at), F4::splat(ab));
                let a = AlphaMatrix::from_alphas(at, ab);
                let (gm, ga) = (
                    d_ggx_matrix(h.0, h.1, h.2, &a),
                    d_ggx_aniso(h.0, h.1, h.2, at, ab),
                );
                assert!(close(gm, ga, 1e-5), "GGX {gm:?} {ga:?}");
                let (bm, ba) = (
                    d_beckmann_matrix(h.0, h.1, h.2, &a),
                    d_beckmann_aniso(h.0, h.1, h.2, at, ab),
                );
                assert!(close(bm, ba, 1e-5), "Beckmann {bm:?} {ba:?}");
                if at == ab {
                    let iso = d_ggx(h.2, at);
                    assert!(close(gm, iso, 2e-4), "GGX iso {gm:?} {iso:?}");
                    let biso = d_beckmann(h.2, at);
                    assert!(close(bm, biso, 2e-4), "Beckmann iso {bm:?} {biso:?}");
                    // The visibility too, against the isotropic one.
                    let l = h;
                    let v = (-h.0 * 0.5, h.1 * 0.8, h.2);
                    let vlen = (v.0 * v.0 + v.1 * v.1 + v.2 * v.2).sqrt();
                    let v = (v.0 / vlen, v.1 / vlen, v.2 / vlen);
                    let vm = v_smith_ggx_matrix(l, v, &a);
                    let vi = v_smith_ggx_correlated(l.2, v.2, at);
                    assert!(close(vm, vi, 1e-4), "V GGX {vm:?} {vi:?}");
                }
            }
        }
    }

    /// Smith terms against values worked out by hand.
    #[test]
    fn smith_lambdas() {
        // GGX, alpha 1, tan 1 (45 degrees): (-1 + sqrt 2) / 2 = 0.2071068.
        let c = F4::splat(std::f32::consts::FRAC_1_SQRT_2);
        assert!((lambda_ggx(c, F4::ONE).0[0] - 0.207_106_8).abs() < 1e-6);
        // Beckmann, exact Lambda(a) = (erf(a) - 1) / 2 + exp(-a^2) / (2 a sqrt(pi)):
        // a = 1: 0.0251272; a = 0.5: 0.1996413. G1 = 1 / (1 + Lambda) within 1%.
        // a = 1 / (alpha tan): alpha 1, tan 1 gives a = 1; alpha 0.5, tan 4 gives 0.5.
        for (alpha, cos, exact) in [
            (1.0f32, std::f32::consts::FRAC_1_SQRT_2, 0.025_127_2f32),
            (0.5, 1.0 / 17f32.sqrt(), 0.199_641_3),
        ] {
            let l = lambda_beckmann(F4::splat(cos), F4::splat(alpha * alpha)).0[0];
            let (g, ge) = (1.0 / (1.0 + l), 1.0 / (1.0 + exact));
            assert!((g - ge).abs() < 0.01 * ge, "alpha {alpha}: {l} vs {exact}");
        }
        // a >= 1.6: no masking.
        assert_eq!(lambda_beckmann(F4::splat(0.99), F4::splat(0.01)).0[0], 0.0);
        // Projected roughness: along t it is alpha_t^2, along b alpha_b^2, at 45
        // degrees the mean.
        let a = AlphaMatrix::from_alphas(F4::splat(0.2), F4::splat(0.6));
        let p = projected_alpha2(F4::new(0.5, 0.0, 0.5, 0.0), F4::new(0.0, 0.5, 0.5, 0.0), &a);
        assert!(close(p, F4::new(0.04, 0.36, 0.2, 0.2), 1e-6), "{p:?}");
        // Visibility is the Lambda form where nothing grazes: 1 / (4 nl nv (1 + L + L)).
        let (nl, nv) = (0.6f32, 0.8f32);
        let l = (F4::splat(0.8), F4::ZERO, F4::splat(nl));
        let v = (F4::ZERO, F4::splat(0.6), F4::splat(nv));
        for ndf in [Ndf::Ggx, Ndf::Beckmann] {
            let lam = |c: f32, w: f32| match ndf {
                Ndf::Ggx => lambda_ggx(F4::splat(c), F4::splat(w)).0[0],
                Ndf::Beckmann => lambda_beckmann(F4::splat(c), F4::splat(w)).0[0],
            };
            let g2 = g2_height_correlated(F4::splat(lam(nl, 0.04)), F4::splat(lam(nv, 0.36))).0[0];
            let expect = g2 / (4.0 * nl * nv);
            let got = ndf.visibility(l, v, &a).0[0];
            assert!(
                (got - expect).abs() < 1e-4 * expect,
                "{ndf:?}: {got} vs {expect}"
            );
        }
    }

    /// No NaN or infinity anywhere: alpha -> 0, grazing, zero and garbage vectors.
    #[test]
    fn general_forms_are_finite_everywhere() {
        let alphas = [
            0.0f32,
            1e-9,
            MIN_ALPHA,
            0.5,
            1.0,
            3.0,
            f32::NAN,
            f32::INFINITY,
        ];
        let comps = [0.0f32, 1e-9, -1e-9, 1e-4, 0.5, 1.0, -1.0, 2.0];
        let lanes = |i: usize| F4(std::array::from_fn(|k| comps[(i + k * 3) % comps.len()]));
        for &at in &alphas {
            for &ab in &alphas {
                let a = AlphaMatrix::from_alphas(F4::splat(at), F4::splat(ab));
                let mut rot = AlphaMatrix::rotated(at, ab, 0.7);
                rot.xy = rot.xy * 10.0; // not positive definite: clamped() must fix it
                for i in 0..comps.len() {
                    let h = (lanes(i), lanes(i + 1), lanes(i + 2));
                    let v = (lanes(i + 5), lanes(i + 3), lanes(i + 4));
                    let fin = |x: F4, what: &str| {
                        assert!(
                            x.finite_mask() == crate::wide::LaneMask::ALL
                                && x.0.iter().all(|v| *v >= 0.0),
                            "{what} alpha ({at}, {ab}) h {h:?}: {x:?}"
                        )
                    };
                    for m in [&a, &rot] {
                        for ndf in [Ndf::Ggx, Ndf::Beckmann] {
                            fin(ndf.d(h, m), "D");
                            fin(ndf.visibility(h, v, m), "V");
                        }
                    }
                    let (fa, fb) = (F4::splat(at), F4::splat(ab));
                    fin(d_ggx_aniso(h.0, h.1, h.2, fa, fb), "GGX aniso");
                    fin(d_beckmann_aniso(h.0, h.1, h.2, fa, fb), "Beckmann aniso");
                    fin(d_beckmann(h.2, fa), "Beckmann iso");
                    fin(lambda_ggx(h.2, fa), "Lambda GGX");
                    fin(lambda_beckmann(h.2, fa), "Lambda Beckmann");
                }
            }
        }
    }

    #[test]
    fn schlick_limits() {
        let f0 = F4::splat(0.04);
        assert_eq!(f_schlick(f0, F4::ONE).0[0], 0.04);
        assert!((f_schlick(f0, F4::ZERO).0[0] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn visibility_is_finite_at_grazing() {
        let v = v_smith_ggx_correlated(F4::ZERO, F4::ZERO, F4::splat(0.1));
        assert_eq!(v, F4::ZERO);
        let v = v_smith_ggx_correlated(F4::ONE, F4::ONE, F4::splat(0.3));
        assert!((v.0[0] - 0.25).abs() < 1e-6);
    }
}
