//! Specular antialiasing by NDF filtering: widening the roughness by the spread of the
//! half vector over the pixel footprint, which the quad's fine derivatives measure.
//!
//! Every method takes the material's squared alphas along the tangent and bitangent
//! and the quad's half vector, normal and tangent frame (per lane, per light: the half
//! vector depends on the light) and returns the filtered roughness as an
//! [`AlphaMatrix`] of squared alphas in the tangent frame. The axis-aligned methods
//! return a diagonal matrix (still anisotropic: the footprint is not square in slope
//! space even when the material is isotropic); [`SpecularAa::Tokuyoshi21`] with
//! `axis_aligned: false` returns a full 2x2 matrix, shaded with the general form of
//! the BRDF ([`crate::shading::brdf::Ndf::d`]).
//!
//! Derivatives are the quad's fine ones ([`Derivatives::ddx_fine`]), as the papers'
//! `ddx`/`ddy`. Helper lanes extrapolate past the triangle; nothing here divides by a
//! quantity that can reach zero there (the slope-space half vector guards `h.n` as
//! [`slope_space_half_vector`] does), and every kernel is clamped or bounded (unit
//! half vectors have derivatives of at most 2 per component).
//!
//! Methods and their papers:
//!
//! * Kaplanyan, Hill, Patney and Lefohn 2016, "Filtering Distributions of Normals for
//!   Shading Antialiasing" (HPG), as the 2016 talk gives it in shader code;
//! * Tokuyoshi and Kaplanyan 2019, "Improved Geometric Specular Antialiasing" (I3D);
//! * Tokuyoshi and Kaplanyan 2021, "Stable Geometric Specular Antialiasing with
//!   Projected-Space NDF Filtering" (JCGT 10(2));
//! * the isotropic filter from normal derivatives of the 2021 paper (its Eq. 14 and
//!   Listing 5).

use super::brdf::{clamp_cross_term, AlphaMatrix, MIN_ALPHA2};
use super::frame::{normalize_or, orthonormal_basis, slope_space_half_vector};
use crate::wide::Lanes;
use crate::wide::{Derivatives, F4, V2, V3};
#[cfg(target_arch = "x86_64")]
use crate::wide::{LaneSet, F8};

/// Kaplanyan 2016: the clamp of the footprint rectangle's half extent in slope units,
/// 0.7 as in NVIDIA's sample code (Falcor) and the 2016 talk's listing. The widening of
/// `alpha^2` is at most `2 * clamp^2` (0.98 at 0.7; 0.18 at 0.3, the `kappa` of the
/// later papers).
pub const KAPLANYAN16_CLAMP: f32 = 0.7;
/// Tokuyoshi 2019: variance of the Gaussian pixel filter, `sigma = 0.5` pixel.
pub const TOKUYOSHI19_SIGMA2: f32 = 0.25;
/// Tokuyoshi 2019 and 2021: the clamp `kappa` of the kernel added to `alpha^2`
/// (`2 * 0.3^2`).
pub const KAPPA: f32 = 0.18;
/// Tokuyoshi 2021: variance of the pixel filter, `1 / (2 pi)` (the Gaussian whose
/// peak is 1, i.e. of unit integral over a pixel's area).
pub const TOKUYOSHI21_SIGMA2: f32 = 0.159_154_94;
/// Normal-variance filter: default `sigma^2`, Tokuyoshi 2021's `1 / (2 pi)`.
pub const NORMAL_VARIANCE_SIGMA2: f32 = TOKUYOSHI21_SIGMA2;
/// Normal-variance filter: default factor on the kernel, 1 as in the 2021 author's
/// Listing 5 (Eq. 14); ports (e.g. Unity HDRP's `2 * variance`) use 2.
pub const NORMAL_VARIANCE_FACTOR: f32 = 1.0;
/// Tokuyoshi 2021: `alpha^2` is capped here before the projected-space conversion
/// `alpha^2 / (1 - alpha^2)`, which is infinite at `alpha = 1`.
pub const MAX_PROJECTABLE_ALPHA2: f32 = 1.0 - 1e-4;

/// A specular antialiasing method, chosen per material.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum SpecularAa {
    /// No filtering: the material's roughness as it is.
    #[default]
    None,
    /// Kaplanyan et al. 2016, exactly as the talk's listing: slope-space half vector
    /// `hpp = (h.t, h.b) / h.n`, `rect = min((|ddx hpp| + |ddy hpp|) / 2, clamp)` per
    /// component, `alpha'^2 = alpha^2 + 2 rect^2` per axis ("Beckmann proxy
    /// convolution", used for GGX too). No saturate: with `clamp = 0.7` alpha may pass 1.
    Kaplanyan16 {
        /// Clamp of the rectangle's half extent; [`KAPLANYAN16_CLAMP`] by default.
        clamp: f32,
    },
    /// Tokuyoshi and Kaplanyan 2019, axis-aligned in projected space:
    /// `d = |ddx h.xy| + |ddy h.xy|` (no division by `h.z`),
    /// `alpha'^2 = saturate(alpha^2 + min(2 sigma^2 d^2, kappa))` per axis with
    /// `sigma^2 = 0.25`, `kappa = 0.18`.
    Tokuyoshi19,
    /// Tokuyoshi and Kaplanyan 2021, projected space with `sigma^2 = 1 / (2 pi)`.
    /// Full (`axis_aligned: false`): `P = diag(alpha^2 / (1 - alpha^2))` (Eq. 4),
    /// `B = P + 2 sigma^2 sum(dh dh^T)` over `dh = ddx h.xy, ddy h.xy` (Eqs. 3, 6),
    /// back to slope space as `A = (B^-1 + I)^-1` (Eq. 7) with `det B` clamped below by
    /// `P_x P_y` (Appendix D); the result is a full 2x2 matrix and is not clamped by
    /// `kappa`. Axis-aligned: `alpha'^2 = saturate(alpha^2 + min(2 sigma^2 fwidth(h.xy)^2,
    /// kappa))` per axis (Eq. 9 with the bounding rectangle).
    Tokuyoshi21 {
        /// The axis-aligned (bounding rectangle) variant instead of the full matrix.
        axis_aligned: bool,
    },
    /// Isotropic, from the normal's derivatives alone (Tokuyoshi 2021, Eq. 14 and
    /// Listing 5): `k = sigma2 (|ddx n|^2 + |ddy n|^2)`, `alpha'^2 = saturate(alpha^2 +
    /// min(factor k, kappa))` on both axes. Needs no light: works deferred too.
    NormalVariance {
        /// Pixel filter variance; [`NORMAL_VARIANCE_SIGMA2`] by default.
        sigma2: f32,
        /// Factor on the kernel; [`NORMAL_VARIANCE_FACTOR`] (1) by default, 2 in ports.
        factor: f32,
    },
}

impl SpecularAa {
    /// Kaplanyan 2016 with the default clamp.
    pub const KAPLANYAN16: SpecularAa = SpecularAa::Kaplanyan16 {
        clamp: KAPLANYAN16_CLAMP,
    };
    /// The normal-variance filter with its defaults.
    pub const NORMAL_VARIANCE: SpecularAa = SpecularAa::NormalVariance {
        sigma2: NORMAL_VARIANCE_SIGMA2,
        factor: NORMAL_VARIANCE_FACTOR,
    };

    /// Every method, each with its default parameters, in the order the docs list
    /// them: the one list the CLI, the studies' method tables and the cross-check's
    /// tests take their methods (and names) from.
    pub const ALL: [SpecularAa; 6] = [
        SpecularAa::None,
        SpecularAa::KAPLANYAN16,
        SpecularAa::Tokuyoshi19,
        SpecularAa::Tokuyoshi21 {
            axis_aligned: false,
        },
        SpecularAa::Tokuyoshi21 { axis_aligned: true },
        SpecularAa::NORMAL_VARIANCE,
    ];

    /// The scene-file name of the method (`specular_aa = "..."`).
    pub fn name(&self) -> &'static str {
        match self {
            SpecularAa::None => "none",
            SpecularAa::Kaplanyan16 { .. } => "kaplanyan16",
            SpecularAa::Tokuyoshi19 => "tokuyoshi19",
            SpecularAa::Tokuyoshi21 {
                axis_aligned: false,
            } => "tokuyoshi21",
            SpecularAa::Tokuyoshi21 { axis_aligned: true } => "tokuyoshi21-axis-aligned",
            SpecularAa::NormalVariance { .. } => "normal-variance",
        }
    }

    /// Whether this is [`SpecularAa::None`].
    pub fn is_none(&self) -> bool {
        matches!(self, SpecularAa::None)
    }

    /// Whether [`Self::filter_footprint`] returns a diagonal matrix (cross term 0):
    /// every method but the full Tokuyoshi 2021 filter.
    #[inline(always)]
    pub(crate) fn filters_diagonally(&self) -> bool {
        !matches!(
            self,
            SpecularAa::Tokuyoshi21 {
                axis_aligned: false
            }
        )
    }

    /// The filtered roughness (squared alphas in the tangent frame) for the material's
    /// squared alphas `alpha2_t`, `alpha2_b`, at the half vector `h` (unit), shading
    /// normal `n` (unit) and tangent frame `t`, `b` of every lane of the quad. The
    /// derivatives are taken across the four lanes, so the lanes must be one quad.
    #[inline(always)]
    pub fn filter<L: Lanes>(
        &self,
        alpha2_t: L,
        alpha2_b: L,
        h: V3<L>,
        n: V3<L>,
        t: V3<L>,
        b: V3<L>,
    ) -> AlphaMatrix<L> {
        self.filter_scaled(1.0, alpha2_t, alpha2_b, h, n, t, b)
    }

    /// [`Self::filter`] with every screen-space derivative multiplied by `scale` (the
    /// footprint of a sample `scale` pixels wide, see
    /// [`crate::render::FrameOptions::footprint_scale`]); 1 is `filter` bit for bit.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn filter_scaled<L: Lanes>(
        &self,
        scale: f32,
        alpha2_t: L,
        alpha2_b: L,
        h: V3<L>,
        n: V3<L>,
        t: V3<L>,
        b: V3<L>,
    ) -> AlphaMatrix<L> {
        let fp = self.footprint(h, n, t, b);
        self.filter_footprint(scale, alpha2_t, alpha2_b, &fp)
    }

    /// The screen-space derivatives this method reads at a quad, the quad's fine ones
    /// (before any footprint scale): the slope-space half vector's for
    /// [`SpecularAa::Kaplanyan16`], `(h.t, h.b)`'s for the Tokuyoshi filters, the
    /// normal's for [`SpecularAa::NormalVariance`], nothing for [`SpecularAa::None`].
    /// [`Self::filter_footprint`] on them is [`Self::filter_scaled`], bit for bit; a
    /// deferred renderer computes them in its geometry pass instead
    /// ([`crate::deferred`]).
    #[inline(always)]
    pub fn footprint<L: Lanes>(
        &self,
        h: V3<L>,
        n: V3<L>,
        t: V3<L>,
        b: V3<L>,
    ) -> FilterFootprint<L> {
        match *self {
            SpecularAa::None => FilterFootprint::ZERO,
            SpecularAa::Kaplanyan16 { .. } => {
                let hpp = slope_space_half_vector(h, n, t, b);
                let (dx, dy) = (hpp.ddx_fine(), hpp.ddy_fine());
                FilterFootprint {
                    dx: V3::new(dx.x, dx.y, L::ZERO),
                    dy: V3::new(dy.x, dy.y, L::ZERO),
                }
            }
            SpecularAa::Tokuyoshi19 | SpecularAa::Tokuyoshi21 { .. } => {
                let (hx, hy) = (h.dot(t), h.dot(b));
                FilterFootprint {
                    dx: V3::new(hx.ddx_fine(), hy.ddx_fine(), L::ZERO),
                    dy: V3::new(hx.ddy_fine(), hy.ddy_fine(), L::ZERO),
                }
            }
            SpecularAa::NormalVariance { .. } => FilterFootprint {
                dx: n.ddx_fine(),
                dy: n.ddy_fine(),
            },
        }
    }

    /// The filter of [`Self::filter_scaled`] on given derivatives `fp` (as
    /// [`Self::footprint`] gives them), each multiplied by `scale`.
    #[inline(always)]
    pub fn filter_footprint<L: Lanes>(
        &self,
        scale: f32,
        alpha2_t: L,
        alpha2_b: L,
        fp: &FilterFootprint<L>,
    ) -> AlphaMatrix<L> {
        match *self {
            SpecularAa::None => AlphaMatrix::diag(alpha2_t, alpha2_b),
            SpecularAa::Kaplanyan16 { clamp } => {
                // Kaplanyan et al. 2016, Sec. 4 / the talk's listing: the plane-plane
                // half vector, its fine derivatives (the Jacobian of the footprint),
                // the axis-aligned bounding rectangle, covariance 2 rect^2.
                let (dx, dy) = (scaled(fp.dx, scale), scaled(fp.dy, scale));
                // (`at_most`, one `minps`, is `min` here: the rectangle is never -0 or
                // NaN-ordered differently, the clamp a number.)
                let rect_x = ((dx.x.abs() + dy.x.abs()) * 0.5).at_most(clamp);
                let rect_y = ((dx.y.abs() + dy.y.abs()) * 0.5).at_most(clamp);
                AlphaMatrix::diag(
                    alpha2_t + rect_x * rect_x * 2.0,
                    alpha2_b + rect_y * rect_y * 2.0,
                )
            }
            SpecularAa::Tokuyoshi19 => {
                // Tokuyoshi and Kaplanyan 2019, Sec. 4 (projected space) with the
                // axis-aligned bound: k = min(2 sigma^2 d^2, kappa).
                let (wx, wy) = (L::abs_sum(fp.dx.x, fp.dy.x), L::abs_sum(fp.dx.y, fp.dy.y));
                let kx = axis_kernel(scaled(wx, scale), TOKUYOSHI19_SIGMA2);
                let ky = axis_kernel(scaled(wy, scale), TOKUYOSHI19_SIGMA2);
                AlphaMatrix::diag((alpha2_t + kx).saturate(), (alpha2_b + ky).saturate())
            }
            SpecularAa::Tokuyoshi21 { axis_aligned: true } => {
                // Tokuyoshi and Kaplanyan 2021, Eq. 9 with the bounding rectangle
                // fwidth(h.xy) (their axis-aligned listing), sigma^2 = 1 / (2 pi).
                let (wx, wy) = (L::abs_sum(fp.dx.x, fp.dy.x), L::abs_sum(fp.dx.y, fp.dy.y));
                let kx = axis_kernel(scaled(wx, scale), TOKUYOSHI21_SIGMA2);
                let ky = axis_kernel(scaled(wy, scale), TOKUYOSHI21_SIGMA2);
                AlphaMatrix::diag((alpha2_t + kx).saturate(), (alpha2_b + ky).saturate())
            }
            SpecularAa::Tokuyoshi21 {
                axis_aligned: false,
            } => tokuyoshi21_full(
                alpha2_t,
                alpha2_b,
                (scaled(fp.dx.x, scale), scaled(fp.dx.y, scale)),
                (scaled(fp.dy.x, scale), scaled(fp.dy.y, scale)),
            ),
            SpecularAa::NormalVariance { sigma2, factor } => {
                // Tokuyoshi and Kaplanyan 2021, Eq. 14 (Listing 5): the isotropic
                // kernel from the squared lengths of the normal's derivatives.
                let (dx, dy) = (scaled(fp.dx, scale), scaled(fp.dy, scale));
                let k = (dx.length_squared() + dy.length_squared()) * sigma2;
                let k = (k * factor).at_most(KAPPA);
                AlphaMatrix::diag((alpha2_t + k).saturate(), (alpha2_b + k).saturate())
            }
        }
    }

    /// [`Self::filter_matrix_scaled`] on given derivatives `fp`, as
    /// [`Self::filter_footprint`].
    #[inline(always)]
    pub fn filter_matrix_footprint<L: Lanes>(
        &self,
        scale: f32,
        a: &AlphaMatrix<L>,
        fp: &FilterFootprint<L>,
    ) -> AlphaMatrix<L> {
        match *self {
            SpecularAa::Tokuyoshi21 {
                axis_aligned: false,
            } => tokuyoshi21_full_matrix(
                a,
                (scaled(fp.dx.x, scale), scaled(fp.dx.y, scale)),
                (scaled(fp.dy.x, scale), scaled(fp.dy.y, scale)),
            ),
            _ => {
                let f = self.filter_footprint(scale, a.xx, a.yy, fp);
                AlphaMatrix {
                    xy: f.xy + a.xy,
                    ..f
                }
            }
        }
    }
}

/// The derivatives an NDF filter reads at a quad ([`SpecularAa::footprint`]): `ddx`
/// and `ddy` of the method's quantity, per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterFootprint<L = F4> {
    /// `ddx` of the quantity (unused components 0).
    pub dx: V3<L>,
    /// `ddy` of the quantity (unused components 0).
    pub dy: V3<L>,
}

impl<L: Lanes> FilterFootprint<L> {
    /// No footprint: every derivative 0.
    pub const ZERO: FilterFootprint<L> = FilterFootprint {
        dx: V3 {
            x: L::ZERO,
            y: L::ZERO,
            z: L::ZERO,
        },
        dy: V3 {
            x: L::ZERO,
            y: L::ZERO,
            z: L::ZERO,
        },
    };
}

impl SpecularAa {
    /// [`SpecularAa::filter`] for a full input matrix `a` of squared alphas (a normal
    /// map's LEAN covariance has a cross term). The axis-aligned and isotropic methods
    /// add their kernel to the diagonal, so the cross term is carried through as it is
    /// (the BRDF's [`AlphaMatrix::clamped`] keeps the sum positive definite where a
    /// `saturate` lowered the diagonal). The full Tokuyoshi 2021 filter converts the
    /// whole matrix to projected space and back ([`tokuyoshi21_full_matrix`]).
    #[inline(always)]
    pub fn filter_matrix<L: Lanes>(
        &self,
        a: &AlphaMatrix<L>,
        h: V3<L>,
        n: V3<L>,
        t: V3<L>,
        b: V3<L>,
    ) -> AlphaMatrix<L> {
        self.filter_matrix_scaled(1.0, a, h, n, t, b)
    }

    /// [`Self::filter_matrix`] with the derivatives multiplied by `scale`, as
    /// [`Self::filter_scaled`].
    #[inline(always)]
    pub fn filter_matrix_scaled<L: Lanes>(
        &self,
        scale: f32,
        a: &AlphaMatrix<L>,
        h: V3<L>,
        n: V3<L>,
        t: V3<L>,
        b: V3<L>,
    ) -> AlphaMatrix<L> {
        let fp = self.footprint(h, n, t, b);
        self.filter_matrix_footprint(scale, a, &fp)
    }
}

/// A derivative `d` times `scale`; `scale == 1` returns `d` untouched.
#[inline(always)]
pub fn scaled<T: core::ops::Mul<f32, Output = T>>(d: T, scale: f32) -> T {
    if scale == 1.0 {
        d
    } else {
        d * scale
    }
}

/// How the shading frame turns and the surface point moves over a pixel, in the
/// frame's own axes: `(ddx n . t, ddx n . b, ddx t . b)` and the same for `ddy` (the
/// normal's slope-space footprint and the frame's twist about the normal), and the
/// position's derivatives along `t` and `b`: what a deferred geometry pass stores
/// ([`crate::deferred`]).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct NormalSlopes<L = F4> {
    /// `ddx n` along `t` and `b`, and `ddx t` along `b`.
    pub dx: V3<L>,
    /// `ddy n` along `t` and `b`, and `ddy t` along `b`.
    pub dy: V3<L>,
    /// `ddx p` along `t` and `b`.
    pub position_dx: V2<L>,
    /// `ddy p` along `t` and `b`.
    pub position_dy: V2<L>,
}

impl<L: Lanes> NormalSlopes<L> {
    /// The fine derivatives of the positions `p`, unit normals `n` and frames `t`,
    /// `b` of a quad, in each lane's frame.
    #[inline(always)]
    pub fn of_quad(p: V3<L>, n: V3<L>, t: V3<L>, b: V3<L>) -> NormalSlopes<L> {
        let (dx, dy) = (n.ddx_fine(), n.ddy_fine());
        let (tx, ty) = (t.ddx_fine(), t.ddy_fine());
        let (px, py) = (p.ddx_fine(), p.ddy_fine());
        NormalSlopes {
            dx: V3::new(dx.dot(t), dx.dot(b), tx.dot(b)),
            dy: V3::new(dy.dot(t), dy.dot(b), ty.dot(b)),
            position_dx: V2::new(px.dot(t), px.dot(b)),
            position_dy: V2::new(py.dot(t), py.dot(b)),
        }
    }
}

impl<L: Lanes> FilterFootprint<L> {
    /// The footprint `method` reads ([`SpecularAa::footprint`]), estimated from the
    /// frame's turn `dn` and the half vector `h` in the tangent frame (`h.t, h.b, h.n`),
    /// plus `moved`, the half vector's own change over the pixel in that frame (`ddx`,
    /// `ddy`; zero for a light and eye so far that `l` and `v` do not change): the frame
    /// turns as `dt = (dt.b) b - (dn.t) n` and
    /// `db = -(dt.b) t - (dn.b) n` to first order, so `d(h.t) = h.b (dt.b) - h.n (dn.t)`,
    /// `d(h.b) = -h.t (dt.b) - h.n (dn.b)`, `d(h.n) = h.t dn.t + h.b dn.b`; the
    /// slope-space half vector `h.xy / h.n`
    /// (Kaplanyan 2016) follows by the quotient rule, 0 where `h.n <= 1e-4` as in
    /// [`slope_space_half_vector`]. The normal-variance filter reads `dn` itself.
    #[inline(always)]
    pub fn from_normal_slopes(
        method: SpecularAa,
        h: V3<L>,
        dn: &NormalSlopes<L>,
        moved: (V3<L>, V3<L>),
    ) -> FilterFootprint<L> {
        let half = |d: V3<L>, m: V3<L>| {
            let dhn = h.x * d.x + h.y * d.y + m.z;
            (
                h.y * d.z - h.z * d.x + m.x,
                -(h.x * d.z) - h.z * d.y + m.y,
                dhn,
            )
        };
        match method {
            SpecularAa::None => FilterFootprint::ZERO,
            SpecularAa::Kaplanyan16 { .. } => {
                let ok = h.z.gt(L::splat(1e-4));
                let inv = L::select(ok, L::ONE / h.z, L::ZERO);
                let slope = |d: V3<L>, m: V3<L>| {
                    let (dht, dhb, dhn) = half(d, m);
                    // d(h.t / h.n) = (d h.t - (h.t / h.n) d h.n) / h.n
                    V3::new(
                        (dht - h.x * inv * dhn) * inv,
                        (dhb - h.y * inv * dhn) * inv,
                        L::ZERO,
                    )
                };
                FilterFootprint {
                    dx: slope(dn.dx, moved.0),
                    dy: slope(dn.dy, moved.1),
                }
            }
            SpecularAa::Tokuyoshi19 | SpecularAa::Tokuyoshi21 { .. } => {
                let (xt, xb, _) = half(dn.dx, moved.0);
                let (yt, yb, _) = half(dn.dy, moved.1);
                FilterFootprint {
                    dx: V3::new(xt, xb, L::ZERO),
                    dy: V3::new(yt, yb, L::ZERO),
                }
            }
            SpecularAa::NormalVariance { .. } => FilterFootprint {
                dx: V3::new(dn.dx.x, dn.dx.y, L::ZERO),
                dy: V3::new(dn.dy.x, dn.dy.y, L::ZERO),
            },
        }
    }
}

/// [`tokuyoshi21_full`] for a full slope-space matrix `A`: Eq. 4 generalised,
/// `P = (A^-1 - I)^-1 = (A - det(A) I) / det(I - A)` (for 2x2 matrices; diagonal `A`
/// gives `alpha^2 / (1 - alpha^2)` per axis), with the diagonal capped to
/// [`MIN_ALPHA2`]`..=`[`MAX_PROJECTABLE_ALPHA2`] and the cross term to `0.9999 sqrt(min(
/// xx yy, (1 - xx)(1 - yy)))` so that `A` and `I - A` stay positive definite; then
/// `B = P + K` and `A' = (B^-1 + I)^-1` as there, `det B` clamped below by `det P`
/// (Appendix D's `P_x P_y` for a diagonal `P`).
#[inline(always)]
pub fn tokuyoshi21_full_matrix<L: Lanes>(
    a: &AlphaMatrix<L>,
    du: (L, L),
    dv: (L, L),
) -> AlphaMatrix<L> {
    let s2 = 2.0 * TOKUYOSHI21_SIGMA2;
    let cap = cap_projectable::<L>;
    let (ax, ay) = (cap(a.xx), cap(a.yy));
    let lim = ((ax * ay).min((L::ONE - ax) * (L::ONE - ay))).sqrt() * 0.9999;
    let axy = clamp_cross_term(a.xy, lim);
    let det_a = ax * ay - axy * axy;
    let det_ia = ((L::ONE - ax) * (L::ONE - ay) - axy * axy).at_least(1e-12);
    let (px, pxy, py) = ((ax - det_a) / det_ia, axy / det_ia, (ay - det_a) / det_ia);
    let bxx = px + (du.0 * du.0 + dv.0 * dv.0) * s2;
    let bxy = pxy + (du.0 * du.1 + dv.0 * dv.1) * s2;
    let byy = py + (du.1 * du.1 + dv.1 * dv.1) * s2;
    let det_min = (px * py - pxy * pxy).at_least(MIN_ALPHA2 * MIN_ALPHA2);
    let det = (bxx * byy - bxy * bxy).max(det_min);
    let (mxx, mxy, myy) = (bxx / det + 1.0, bxy / det, byy / det + 1.0);
    let det_m = (mxx * myy - mxy * mxy).at_least(1.0);
    AlphaMatrix {
        xx: mxx / det_m,
        xy: mxy / det_m,
        yy: myy / det_m,
    }
}

/// `alpha^2` clamped to [`MIN_ALPHA2`]`..=`[`MAX_PROJECTABLE_ALPHA2`] (a function, not
/// a closure, so that it is inlined into the AVX2 pair kernel, see `crate::wide`).
#[inline(always)]
fn cap_projectable<L: Lanes>(a: L) -> L {
    a.clamp(MIN_ALPHA2, MAX_PROJECTABLE_ALPHA2)
}

/// `min(2 sigma^2 d^2, kappa)` for one axis.
#[inline(always)]
fn axis_kernel<L: Lanes>(d: L, sigma2: f32) -> L {
    (d * d * (2.0 * sigma2)).at_most(KAPPA)
}

/// Tokuyoshi and Kaplanyan 2021, the full non-axis-aligned filter, from the
/// derivatives `du = ddx(h.xy)` and `dv = ddy(h.xy)` in projected space.
///
/// * Eq. 4: `P = diag(alpha^2 / (1 - alpha^2))`, `alpha^2` clamped to
///   [`MIN_ALPHA2`]`..=`[`MAX_PROJECTABLE_ALPHA2`].
/// * Eq. 3: the kernel `K = 2 sigma^2 (du du^T + dv dv^T)`, the covariance of the
///   footprint in projected space. (The HLSL listing writes `mul(transpose(D), D)` with
///   `D = float2x2(du, dv)`, whose *rows* are `du` and `dv`; with `du`, `dv` as columns,
///   as a GLSL `mat2(du, dv)` builds, `D^T D` would be the Gram matrix instead.)
/// * Eq. 6: `B = P + K`.
/// * Eq. 7, Appendix D: `A = (B^-1 + I)^-1 = m / det(m)` with `m = B / det(B) + I`
///   (for 2x2 matrices `adj(B^-1 + I) = B / det(B) + I`), `det(B)` clamped below by
///   `P_x P_y` and `det(m)` below by 1, for numerical stability.
#[inline(always)]
pub fn tokuyoshi21_full<L: Lanes>(
    alpha2_t: L,
    alpha2_b: L,
    du: (L, L),
    dv: (L, L),
) -> AlphaMatrix<L> {
    let s2 = 2.0 * TOKUYOSHI21_SIGMA2;
    let cap = cap_projectable::<L>;
    let (ax, ay) = (cap(alpha2_t), cap(alpha2_b));
    let (px, py) = (ax / (L::ONE - ax), ay / (L::ONE - ay));
    let bxx = px + (du.0 * du.0 + dv.0 * dv.0) * s2;
    let bxy = (du.0 * du.1 + dv.0 * dv.1) * s2;
    let byy = py + (du.1 * du.1 + dv.1 * dv.1) * s2;
    let det_min = px * py;
    // det_min >= MIN_ALPHA2^2 = 1e-12: alpha^2 is raised to MIN_ALPHA2 above.
    let det = (bxx * byy - bxy * bxy).max(det_min);
    let (mxx, mxy, myy) = (bxx / det + 1.0, bxy / det, byy / det + 1.0);
    let det_m = (mxx * myy - mxy * mxy).at_least(1.0);
    AlphaMatrix {
        xx: mxx / det_m,
        xy: mxy / det_m,
        yy: myy / det_m,
    }
}

/// A tangent frame for the unit normals of one quad: Duff et al. 2017's basis
/// ([`orthonormal_basis`]) with its branch (the sign of `n.z`) chosen once for the
/// whole quad, from the sum of the lanes' `n.z`.
///
/// Per lane, the basis jumps where `n.z` changes sign (for `n = x` the tangent flips
/// from `-z` to `+z`), and a quad straddling `n.z = 0` would difference half vectors in
/// two frames turned up to 180 degrees apart: a seam of spurious filtering. One branch
/// per quad keeps the frame continuous across the quad. A lane whose `n.z` is within
/// 1e-3 of the singular `-s` (only garbage helper lanes get there when the rest of the
/// quad is on the other side) falls back to its own branch.
pub fn quad_tangent_frame(n: V3) -> (V3, V3) {
    let sv = F4::splat(quad_frame_sign(n.z));
    let (t, bt, near_singular) = frame_with_sign(n, sv);
    if near_singular.is_empty() {
        (t, bt)
    } else {
        let (t0, b0) = orthonormal_basis(n);
        (
            V3::select(near_singular, t0, t),
            V3::select(near_singular, b0, bt),
        )
    }
}

/// [`quad_tangent_frame`] of two quads in eight lanes, each quad with its own branch:
/// lane for lane the same operations. The rare pair with a lane near the singular
/// branch takes the four-lane path per quad.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn quad_tangent_frame_pair(n: V3<F8>) -> (V3<F8>, V3<F8>) {
    // quad_frame_sign of each quad in its own lanes: the same sequential sum, in
    // registers.
    let sv = F8::select(n.z.quad_sum().ge(F8::ZERO), F8::ONE, F8::splat(-1.0));
    let (t, bt, near_singular) = frame_with_sign(n, sv);
    if near_singular.is_empty() {
        (t, bt)
    } else {
        let (na, nb) = n.split();
        let ((ta, ba), (tb, bb)) = (quad_tangent_frame(na), quad_tangent_frame(nb));
        (V3::join(ta, tb), V3::join(ba, bb))
    }
}

/// The quad's branch of Duff et al.'s basis: the sign of the sum of its lanes' `n.z`.
#[inline(always)]
fn quad_frame_sign(z: F4) -> f32 {
    let sum = z.0.iter().sum::<f32>();
    if sum >= 0.0 {
        1.0
    } else {
        -1.0
    }
}

/// Duff et al. 2017's basis on the branch `sv` (per lane, +-1), and the lanes within
/// 1e-3 of its singularity.
#[inline(always)]
fn frame_with_sign<L: Lanes>(n: V3<L>, sv: L) -> (V3<L>, V3<L>, L::Mask) {
    let near_singular = (n.z + sv).abs().lt(L::splat(1e-3));
    let a = L::splat(-1.0) / (sv + n.z);
    let bb = n.x * n.y * a;
    let t = V3::new(L::ONE + sv * n.x * n.x * a, sv * bb, -sv * n.x);
    let bt = V3::new(bb, sv + n.y * n.y * a, -n.y);
    (t, bt, near_singular)
}

/// A tangent frame from a mesh tangent (xyz, not necessarily unit or orthogonal to `n`)
/// and its bitangent sign `w`: Gram-Schmidt against `n`, `b = w cross(n, t)`. Lanes
/// whose tangent is parallel to `n` or zero (helper lanes) take `fallback`'s.
pub fn frame_from_tangent(n: V3, tangent: V3, sign: F4, fallback: (V3, V3)) -> (V3, V3) {
    let t = tangent - n * n.dot(tangent);
    let len2 = t.length_squared();
    let ok = len2.gt(F4::splat(1e-12)) & len2.finite_mask();
    let t = V3::select(ok, normalize_or(t, fallback.0), fallback.0);
    let s = sign.map(|w| if w < 0.0 { -1.0 } else { 1.0 });
    let b = V3::select(ok, n.cross(t) * s, fallback.1);
    (t, b)
}

impl crate::name::Named for SpecularAa {
    const WHAT: &'static str = "specular antialiasing method";
    /// Every method by [`SpecularAa::name`], with its default parameters.
    const NAMES: &'static [(&'static str, SpecularAa)] = &[
        ("none", SpecularAa::ALL[0]),
        ("kaplanyan16", SpecularAa::ALL[1]),
        ("tokuyoshi19", SpecularAa::ALL[2]),
        ("tokuyoshi21", SpecularAa::ALL[3]),
        ("tokuyoshi21-axis-aligned", SpecularAa::ALL[4]),
        ("normal-variance", SpecularAa::ALL[5]),
    ];
}
crate::name::from_str_by_name!(SpecularAa);

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn every_method_is_listed_once_and_found_by_its_name() {
        let names: Vec<&str> = SpecularAa::ALL.iter().map(|m| m.name()).collect();
        let mut unique = names.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), names.len(), "{names:?}");
        for m in SpecularAa::ALL {
            assert_eq!(m.name().parse::<SpecularAa>(), Ok(m));
        }
        assert!("tokuyoshi".parse::<SpecularAa>().is_err());
        // The scene file's names are the same ones.
        for m in SpecularAa::ALL {
            let text = format!(
                "[[materials]]\nname = \"m\"\nroughness = 0.3\nspecular_aa = \"{}\"\n[[objects]]\nshape = \"plane\"\nmaterial = \"m\"\n",
                m.name()
            );
            let s = crate::scene::Scene::from_toml_str(&text, std::path::Path::new("t.toml"))
                .unwrap_or_else(|e| panic!("{}: {e}", m.name()));
            assert_eq!(s.materials[0].specular_aa, m, "{}", m.name());
        }
    }

    fn orthonormal(n: V3, t: V3, b: V3, i: usize) -> bool {
        let (n, t, b) = (n.lane(i), t.lane(i), b.lane(i));
        let e = 1e-5;
        (t.length() - 1.0).abs() < e
            && (b.length() - 1.0).abs() < e
            && t.dot(n).abs() < e
            && b.dot(n).abs() < e
            && t.dot(b).abs() < e
            && (t.cross(b) - n).length() < 1e-4
    }

    /// One branch per quad: where every lane has the same sign of `n.z` it is Duff's
    /// basis bit for bit; across `n.z = 0` it stays continuous where the per-lane basis
    /// turns by up to 180 degrees.
    #[test]
    fn quad_frame_is_duffs_basis_and_continuous_across_the_equator() {
        let same = V3::from_lanes([
            Vec3::new(0.3, -0.5, 0.8).normalize(),
            Vec3::new(0.1, 0.2, 0.97).normalize(),
            Vec3::Z,
            Vec3::new(0.9, 0.0, 0.1).normalize(),
        ]);
        assert_eq!(quad_tangent_frame(same), orthonormal_basis(same));
        // Normals near +x, straddling z = 0.
        let n = V3::from_lanes([
            Vec3::new(1.0, 0.01, 0.02).normalize(),
            Vec3::new(1.0, 0.02, -0.02).normalize(),
            Vec3::new(1.0, 0.0, 0.01).normalize(),
            Vec3::new(1.0, 0.01, -0.01).normalize(),
        ]);
        let (t, b) = quad_tangent_frame(n);
        let (t0, _) = orthonormal_basis(n);
        for i in 0..4 {
            assert!(orthonormal(n, t, b, i), "lane {i}");
            // Every lane's tangent is within a few degrees of lane 0's...
            assert!(t.lane(i).dot(t.lane(0)) > 0.99, "lane {i}: {:?}", t.lane(i));
        }
        // ...where the per-lane basis flips between lanes 0 and 1.
        assert!(t0.lane(0).dot(t0.lane(1)) < -0.9);
        // A lane on the singular side falls back to its own basis, still orthonormal.
        let n = V3::from_lanes([Vec3::Z, Vec3::Z, Vec3::Z, -Vec3::Z]);
        let (t, b) = quad_tangent_frame(n);
        for i in 0..4 {
            assert!(orthonormal(n, t, b, i), "lane {i}");
        }
    }

    /// Mesh tangents: Gram-Schmidt against the normal, the bitangent from the sign,
    /// the fallback where the tangent is useless.
    #[test]
    fn frame_from_mesh_tangents() {
        let n = V3::splat(Vec3::Z);
        let tangent = V3::from_lanes([
            Vec3::new(2.0, 0.0, 0.5),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::ZERO,
            Vec3::Z,
        ]);
        let sign = F4::new(1.0, -1.0, 1.0, 1.0);
        let fallback = (V3::splat(Vec3::Y), V3::splat(-Vec3::X));
        let (t, b) = frame_from_tangent(n, tangent, sign, fallback);
        assert_eq!((t.lane(0), b.lane(0)), (Vec3::X, Vec3::Y));
        assert_eq!((t.lane(1), b.lane(1)), (Vec3::Y, Vec3::X));
        for i in 2..4 {
            assert_eq!((t.lane(i), b.lane(i)), (Vec3::Y, -Vec3::X), "lane {i}");
        }
    }
}
