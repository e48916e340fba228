//! Zirr & Kaplanyan 2016, "Real-time Rendering of Procedural Multiscale Materials"
//! (I3D): a stochastic, footprint-aware replacement for the smooth NDF, in two forms.
//!
//! * `zirr-kaplanyan16` ([`ZirrKaplanyan16`], [`published`]): the formulas of NVIDIA's
//!   example code for the paper, the `glints()` function of Shadertoy ldVGRh (licence
//!   CC BY-NC-SA 3.0) and of the isolated shading code it points to. Formulas carry
//!   over; none of its code or comments is in this repository. Two deviations: an
//!   integer hash (`pcg4d`, with the material seed) for the example's `fract(sin(x))`,
//!   whose bits depend on the platform's `sin`, and the `sqrt(2)` of the standard normal
//!   quantile in the binomial's normal branch, which the example leaves out (its
//!   variance is half the binomial's).
//! * `zirr-kaplanyan16-stable` ([`ZirrKaplanyan16Stable`], this module's kernel, the
//!   one `crosscheck/` ports to WGSL): changes for temporal stability and for the
//!   binomial model of the footprint, described from "The biscale NDF" on.
//!
//! # Fidelity: the published kernel against the example
//!
//! | formula | example | `zirr-kaplanyan16` | held by |
//! |---|---|---|---|
//! | per-cell probability | `(mr_x mr_y)/(r_x r_y) exp(-|h.xy/h.z/r|^2)/h.z^4` (`= pi alpha_m^2 D_g`) | same (filtered `D_g` times `pi alpha_m^2` under NDF filtering) | oracle; `published_expectation_is_the_pushed_smooth_ndf` |
//! | search-area push | `mix(pmf, 1, clamp(cone^2/(4 dot(l,h) h.z), 0, 1))`, then `min(pmf, 1)` | same; `dot(l, h)` from [`super::GlintInput::l_dot_h`] (1 when absent) | oracle (planted fault `NoSearchPush`) |
//! | fractional N | `cN = ceil(N)`, `p *= N / cN` | same | oracle (planted fault `NoCeil`) |
//! | normal branch | when `N p > 5`, `N p + erfinv(mix(-.999999, .999999, u)) sd`, clamped, unrounded | same with `sqrt(2)` (deviation) | `published_variance_over_seeds_is_the_binomials` (normal case within 0.01% of `N p (1 - p)`) |
//! | exact branch | inversion at the two powers of 0.9 around `p`, 17 steps then a geometric tail, mixed by `fract(log_0.9 p)` | same, in `f32` as the example (its `ln`, `exp` from IEEE basic operations) | oracle; variance test (`N p = 1.47`) |
//! | sizes | `mls = 1 + variation erfinv(mix(-.999, .999, u))`, negatives to `fract(mls)/(1 - mls)`, `sN = max(eN mls, min(1, eN))`, `eN *= mls`, count `~ B(sN, pmf)`, `ratio = min(lN/eN, dynamicRange pmf)` | same (`size_variation = 0`: none) | oracle |
//! | `D` | `ratio / (pi mr_x mr_y)` (the example's `pmfToBRDF` less the `1/4` and `G` the Cook-Torrance here applies) | same | expectation test |
//! | half-vector bin | one bin a cell, `floor(h2/(mr + cone) + u2) + 533 u2`, `h2 = 0.75 h.xy/(h.z + 1)` | same, no crossfade | oracle (cone indices) |
//! | compression | `texAnisotropy` from the meso widths scales `h2`, `(uv + 100)`, the box and the skew; `isoUVPP` measured before | same | oracle (brushed metal) |
//! | footprint | box of `max(|duv_dx|, |duv_dy|)`, skew from `inverse(J)`, level `log2(isoUVPP)` (at least long/16), two grids, long-axis trapezoid and across-axis tent weights, per-grid normalisation | same, positions in `f64` | oracle (cells, weights via `D`) |
//! | seeds | `int(uvi + .5)`, trailing zero bits stripped (`multilevelGridIdx`), `x + 1549 y`; size `x + 763 y + cone.x + 577 cone.y`; count `cone.x + 697 cone.y` | same integers through `pcg4d` | oracle (planted fault `NoMultilevelId`) |
//! | loop bounds | 18 columns, 4 rows a grid; 150 cells (isolated code; 60 in the Shadertoy) | same, 150 | `published_columns_stop_at_18` |
//!
//! The cap: with 18 columns of at most two rows a grid, 150 never binds; 60 cuts the
//! coarser grid of footprints more anisotropic than about 7.5, whose weight sum is then
//! 0 (`0 / 0` in the example; a grid without weight adds nothing here). The 18
//! columns are kept: at anisotropy 16 the finer grid sees the first 18 of about 33.
//!
//! # The stable variant's changes, measured against the published kernel
//!
//! `lab/tests/lab/glint_stability.rs` on the snow plane (64x48, `--nocapture`): RMS change per
//! 1 degree orbit step 0.01245 published, 0.00261 stable (4.8x less); under a
//! sub-pixel pan the footprint-filtered flicker is 0.78x the reference's own change
//! published and below 0.75x stable. The stable kernel differs in: `p = D_g h.z Omega`
//! over the bin's solid angle at `alpha_m + search_cone` (about 2.26 `(a/alpha_m)^2`
//! times the published `p` at the normal), no search-area push, stochastic rounding of
//! `N`, a normal branch from mean 16 (rounded), linear-in-`p` weights of the quantised
//! `p` (the log-p weights are up to 0.14% high), a crossfade of neighbouring bins,
//! lognormal sizes with `E = 1`, level-coherent ids of the finest grid, a sheared
//! rectangle with box-overlap weights and the perpendicular extent, no cap that
//! truncates, and grid compression only with [`super::GlintMaterial::elongated_cells`].

//! # The biscale NDF (paper, sec. 3)
//!
//! A microdetail's centre normal is drawn from `D_m` (Beckmann, widths
//! `alpha_meso = sqrt(alpha^2 - alpha_m^2)` per tangent axis) and its own lobe is `D_l`
//! (Beckmann, width `alpha_m`, the micro roughness). Beckmann slopes are Gaussian, so
//! the convolution `D_g = D_m * D_l` is the Beckmann lobe of width `alpha` (widths add
//! in quadrature, exactly): the distant appearance. Anisotropic `alpha = (alpha_t,
//! alpha_b)` gives an anisotropic `D_m`: brushed metal's grooves run along the tangent,
//! so their normals spread along the bitangent (`alpha_b > alpha_t`).
//!
//! # What one lane computes (sec. 4)
//!
//! 1. The footprint's cells on two power-of-two grids with their weights `w_c`
//!    ([`Footprint`], sec. 4.2: sheared rectangle, anisotropy 16, trilinear blend).
//! 2. The search bins of the half vector (sec. 4.3, "view dependency"): the paraboloid
//!    map `h2 = 0.75 h.xy / (h.z + 1)` divided by `alpha_m + search_cone`, plus the
//!    cell's own random offset in `[0, 1)^2` (so the bins of different cells have
//!    different edges and their sparkles do not switch together); bin `b` is
//!    `[b, b + 1)^2`, and the two nearest bins per axis are crossfaded ([`bin_blend`]).
//!    `0.75 s` with `s = h.xy / (1 + h.z)` the stereographic projection, whose area
//!    element is `d omega = 4 ds / (1 + |s|^2)^2`; a bin of side
//!    `a = alpha_m + search_cone` in `h2` units therefore spans the solid angle
//!    `Omega = 4 a^2 / (0.75^2 (1 + |s|^2)^2)` around `h`.
//! 3. Per cell (sec. 4.1): expected microdetails `eN = density * cell area`; the
//!    probability that one of them reflects toward `h` (its effective normal, meso
//!    normal blurred by its own lobe, falls in the bin) is the projected-area measure
//!    of `D_m * D_l = D_g` over the bin, `p = min(D_g(h) h.z Omega, 1)`; the cell's
//!    microdetail count `N` is `eN` rounded stochastically (so `E[N] = eN`); per bin,
//!    the count `k` is the quantised-`p` interpolation of two draws of
//!    `Binomial(N, p_i)` ([`super::binomial`], [`quantised_p`]) from the uniform of the
//!    4D seed `pcg4d(cell x, cell y, material seed, bin)` with level-coherent cell
//!    coordinates (below).
//! 4. Size variation: the reflecting microdetails' mean size `m`, lognormal with
//!    `E[m] = 1` and the variance of the mean of `k` lognormal sizes whose
//!    `exp(+-2 sigma)` span `size_variation` (`sigma = ln(size_variation) / 4`; a
//!    Fenton-Wilkinson match, `sigma_k^2 = ln(1 + (exp(sigma^2) - 1) / k)`). 1 = all
//!    alike.
//! 5. The cell's NDF: per bin `D_b = min(m k / eN, dynamic_range * p) / (h.z Omega)`,
//!    `D_c` their crossfade, and the lane's `D = sum_c w_c D_c / sum_c w_c`.
//!
//! In expectation (no clamp, `p < 1`): `E[k] = eN p`, `E[m] = 1`, so
//! `E[D_c] = p / (h.z Omega) = D_g(h)`, and the blend of any weights is `D_g(h)`: the
//! glint NDF converges to the smooth Beckmann `D_g` over a large region, or as the
//! footprint (hence `eN`) grows, with relative noise about
//! `sqrt(BIN_VARIANCE (1 - p) / (eN p))` per cell. The dynamic-range clamp (which
//! bounds a cell at `dynamic_range` times its expected value) is the only bias.
//!
//! # Level coherence
//!
//! A cell `(i, j)` of level `L` is seeded by the coordinates of its lower corner in the
//! finest grid, `(i << (L - MIN_LEVEL), j << (L - MIN_LEVEL))`: a coarser cell has the
//! seed of its first child, so its draw uses the same uniform (quantile coupling) and a
//! bright child tends to make a bright parent as the level changes.
//! The bin's random offset and the stochastic rounding of `N` come from a hash of the
//! same coordinates.
//!
//! # Speed (bit-identical)
//!
//! The math above is evaluated exactly as written, but nothing is computed twice and nothing is computed whose result is provably zero:
//!
//! * per quad: the [`Biscale`] widths and the size variation's `exp(sigma^2) - 1`;
//! * per lane: `Omega`, the bin coordinates before the offset, `D_g(h)`, `p`, `h.z
//!   Omega`, the dynamic-range clamp and the binomial's `log1p(-q)` (`LaneDraw`);
//! * per level: the expected count, its whole and fractional parts, and the prepared
//!   binomials of each of the two possible `N` at the two quantised `p` (`(1 - q)^N`
//!   is one f64 `exp`, `LevelDraw`);
//! * skipped: every draw of a lane with `p = 0` (all `D_c = 0`: only the weights are
//!   summed), the bins and their hashes for a cell with `N = 0` (the binomial never
//!   reads its uniform), a bin of crossfade weight 0 and a quantised `p` of weight 0;
//!   the `sigma_k` of the last count is reused;
//! * `floor` (a libm call on baseline x86-64) is an exact truncation-based form.
//!
//! `tests/library/glint_kernels_exact.rs` pins every output bit. The WGSL port in `crosscheck/`
//! mirrors this kernel, and the cross-check renders Zirr & Kaplanyan 2016 materials
//! with it.

use glam::{Vec2, Vec3};
use std::f32::consts::PI;

use super::binomial::{Binomial, Trials};
use super::footprint::{floor_f32, floor_f64, pow2_f32, Cell, Footprint, MIN_LEVEL};
use super::random::{bits, normal_quantile, open_unit, pcg4d, unit};
use super::{GlintInput, GlintNdf, GlintOutput, GlintParams};
use crate::shading::brdf::MIN_ALPHA;
use crate::wide::{LaneMask, F4};

mod cells;
mod draws;
pub mod published;
mod vmath;

/// The kernel's unit tests' random numbers: a 64-bit LCG (Knuth's MMIX constants),
/// uniform `f64` in `[0, 1)` from its top 53 bits.
#[cfg(test)]
struct TestRng(u64);

#[cfg(test)]
impl TestRng {
    fn f(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.f()
    }
}
pub use published::ZirrKaplanyan16;

/// The `zirr-kaplanyan16-stable` variant, a unit struct: everything it reads is in
/// [`GlintParams`] (it ignores [`GlintInput::l_dot_h`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ZirrKaplanyan16Stable;

/// Half vectors with `h.z` at or below this (grazing, or below the surface) reflect
/// nothing.
pub const MIN_COS: f32 = 1e-4;
/// Largest expected count a cell holds (keeps `density * area` finite).
pub const MAX_EXPECTED: f32 = 1e30;
/// The ratio of neighbouring quantised probabilities ([`quantised_p`]), the example
/// code's `pQ = .9`.
pub const P_QUANTUM: f64 = 0.9;
/// Width of the crossfade between neighbouring half-vector bins, as a fraction of a
/// bin ([`bin_blend`]; 1 would be bilinear over the whole bin, as Deliot & Belcour 2023).
pub const BIN_BLEND: f32 = 0.5;
/// The factor the bin crossfade puts on a cell's variance, averaged over the cell's
/// random bin offset: per axis `1 - BIN_BLEND / 3` (weight 1 outside the crossfade,
/// `E[(1 - w)^2 + w^2] = 2/3` inside it).
pub const BIN_VARIANCE: f32 = (1.0 - BIN_BLEND / 3.0) * (1.0 - BIN_BLEND / 3.0);

/// Snow, the Shadertoy's values: roughness 0.6, micro roughness `0.024 * 0.6`, search
/// cone 0.01, size variation 100, dynamic range 50000, density 5e8 a uv unit^2 (with
/// one uv unit a metre: 500 per cm^2).
pub const SNOW: GlintParams = GlintParams {
    density: 5e8,
    micro_roughness: 0.024 * 0.6,
    roughness: 0.6,
    anisotropic_roughness: None,
    search_cone: 0.01,
    size_variation: 100.0,
    dynamic_range: 50_000.0,
    seed: 0,
};

/// Sand: fewer, larger glinting facets (quartz), a duller distant lobe. Density 2e7 a
/// uv unit^2 (20 per cm^2 with a metre per uv unit).
pub const SAND: GlintParams = GlintParams {
    density: 2e7,
    micro_roughness: 0.03,
    roughness: 0.45,
    anisotropic_roughness: None,
    search_cone: 0.01,
    size_variation: 10.0,
    dynamic_range: 10_000.0,
    seed: 0x5a4d,
};

/// Glitter fabric: sparse, very sharp flakes over a fairly glossy lobe. Density 2e6 a
/// uv unit^2 (2 per cm^2).
pub const GLITTER: GlintParams = GlintParams {
    density: 2e6,
    micro_roughness: 0.01,
    roughness: 0.35,
    anisotropic_roughness: None,
    search_cone: 0.005,
    size_variation: 4.0,
    dynamic_range: 50_000.0,
    seed: 0x611f,
};

/// Brushed metal: grooves along the tangent, so `D_m` is anisotropic, narrow along
/// the tangent (0.05) and wide across (0.35). Density 1e9 a uv unit^2.
pub const BRUSHED_METAL: GlintParams = GlintParams {
    density: 1e9,
    micro_roughness: 0.02,
    roughness: 0.132_287_57, // sqrt(0.05 * 0.35)
    anisotropic_roughness: Some([0.05, 0.35]),
    search_cone: 0.01,
    size_variation: 2.0,
    dynamic_range: 1_000.0,
    seed: 0xb2e7,
};

/// The preset named in scene files: `"snow"`, `"sand"`, `"glitter"`, `"brushed-metal"`.
pub fn preset(name: &str) -> Option<GlintParams> {
    match name {
        "snow" => Some(SNOW),
        "sand" => Some(SAND),
        "glitter" => Some(GLITTER),
        "brushed-metal" => Some(BRUSHED_METAL),
        _ => None,
    }
}

/// The biscale widths: `D_g` (global), `D_m` (meso) per tangent axis, `D_l` (micro).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Biscale {
    /// Global roughness `alpha` per tangent axis (the smooth `D_g`).
    pub alpha_g: [f32; 2],
    /// Meso roughness per tangent axis: the spread of the cells' normals.
    pub alpha_meso: [f32; 2],
    /// Micro roughness `alpha_m` of each microdetail.
    pub alpha_m: f32,
}

impl Biscale {
    /// The widths of the material `p`.
    pub fn new(p: &GlintParams) -> Biscale {
        let a = p
            .anisotropic_roughness
            .unwrap_or([p.roughness, p.roughness]);
        let clamp = |x: f32| {
            if x >= MIN_ALPHA {
                x.min(1e2)
            } else {
                MIN_ALPHA
            }
        };
        let alpha_g = [clamp(a[0]), clamp(a[1])];
        let alpha_m = clamp(p.micro_roughness);
        let meso = |g: f32| (g * g - alpha_m * alpha_m).max(0.0).sqrt();
        Biscale {
            alpha_g,
            alpha_meso: [meso(alpha_g[0]), meso(alpha_g[1])],
            alpha_m,
        }
    }
}

/// Anisotropic Beckmann `exp(-((x/ax)^2 + (y/ay)^2) / z^2) / (pi ax ay z^4)` of a unit
/// half vector in the tangent frame; zero at or below [`MIN_COS`].
pub fn beckmann(h: Vec3, ax: f32, ay: f32) -> f32 {
    if !h.is_finite() || h.z <= MIN_COS {
        return 0.0;
    }
    let z2 = (h.z * h.z).min(1.0);
    let (x, y) = (h.x / ax, h.y / ay);
    let e = (x * x + y * y) / z2;
    if e > 80.0 {
        return 0.0;
    }
    (-e).exp() / (PI * ax * ay * z2 * z2)
}

/// The smooth NDF the glints converge to: `D_g(h)`.
pub fn smooth_d(params: &GlintParams, h: Vec3) -> f32 {
    let b = Biscale::new(params);
    beckmann(h, b.alpha_g[0], b.alpha_g[1])
}

/// The bin's solid angle `Omega` around `h` and the bin coordinates before the cell's
/// offset (see the module docs).
fn search_bin(b: &Biscale, params: &GlintParams, h: Vec3) -> (f32, Vec2) {
    let a = b.alpha_m + params.search_cone.max(0.0);
    let s = Vec2::new(h.x, h.y) / (h.z + 1.0);
    let s2 = 1.0 + s.length_squared();
    let omega = 4.0 * a * a / (0.5625 * s2 * s2);
    (omega, 0.75 * s / a)
}

/// The level-coherent id of a cell coordinate: its lower corner in the finest grid,
/// folded to 32 bits.
fn coherent(i: i64, level: i32) -> u32 {
    let shift = (level - MIN_LEVEL).clamp(0, 63) as u32;
    let x = (i as u64).wrapping_shl(shift);
    (x ^ (x >> 32)) as u32
}

/// `p` quantised to the powers of 0.9 around it, as NVIDIA's example code for the
/// paper does, with the weights linear in `p`: `(hi, lo, t)` with
/// `hi = 0.9^j >= p > lo = 0.9^(j+1)` and `t` the weight of `lo`. A cell's count is
/// `(1 - t) k(hi) + t k(lo)`, the two binomial draws from the same uniform; both are
/// constant while `p` stays between the same powers, and at a power the weight has
/// moved wholly to the one the next interval keeps, so the count is continuous in `p`
/// (the plain inversion jumps by 1 at each quantile threshold). The weight is linear in
/// `p` (the example's is linear in `log p`), so `E[count] = N p` exactly.
pub fn quantised_p(p: f32) -> (f32, f32, f32) {
    if p.is_nan() || p <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    if p >= 1.0 {
        return (1.0, 1.0, 0.0);
    }
    let lq = P_QUANTUM.ln();
    let j = floor_f64((p as f64).ln() / lq);
    let hi = (j * lq).exp().min(1.0);
    let lo = hi * P_QUANTUM;
    let t = ((hi - p as f64) / (hi - lo)).clamp(0.0, 1.0);
    (hi as f32, lo as f32, t as f32)
}

/// The weight of the upper of two neighbouring half-vector bins at the fractional
/// position `f` between their centres: 0 up to `1/2 - BIN_BLEND / 2`, 1 from
/// `1/2 + BIN_BLEND / 2`, linear between, so a draw fades into the next bin's over a
/// fraction [`BIN_BLEND`] of a bin instead of switching at its edge (a pop).
#[inline]
pub fn bin_blend(f: f32) -> f32 {
    ((f - 0.5) * (1.0 / BIN_BLEND) + 0.5).clamp(0.0, 1.0)
}

/// What one cell's draw gave, for tests and debug views.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellDraw {
    /// Expected microdetails in the cell, `density * area`.
    pub expected: f32,
    /// The microdetails in the cell (stochastic rounding of `expected`).
    pub n: f32,
    /// Probability one reflects toward `h`.
    pub p: f32,
    /// Reflecting microdetails.
    pub count: f32,
    /// The cell's NDF value `D_c`.
    pub d: f32,
}

/// One cell's draw for the unit half vector `h` (tangent frame, `h.z > MIN_COS`).
pub fn cell_draw(params: &GlintParams, b: &Biscale, cell: &Cell, h: Vec3) -> CellDraw {
    cell_draw_with_smooth(params, b, cell, h, beckmann(h, b.alpha_g[0], b.alpha_g[1]))
}

/// [`cell_draw`] with the smooth `D_g(h)` given (e.g. NDF-filtered by the caller):
/// the draw's expectation is then `dg`.
pub fn cell_draw_with_smooth(
    params: &GlintParams,
    b: &Biscale,
    cell: &Cell,
    h: Vec3,
    dg: f32,
) -> CellDraw {
    let lane = LaneDraw::new(params, b, size_variance(params), h, dg);
    let mut level = LevelDraw::new(params, cell.level);
    lane.draw(&mut level, cell.ix, cell.iy)
}

/// What every cell draw of a lane shares: the parts of [`cell_draw`] that depend on `h`
/// and the material only, computed once a lane instead of once a cell (the same
/// operations on the same values, so the bits do not change).
struct LaneDraw {
    seed: u32,
    /// The bin coordinates before the cell's offset, and `h.z Omega`.
    h2: Vec2,
    norm: f32,
    p: f32,
    /// `p` between its two powers of [`P_QUANTUM`] and the weight of the lower
    /// ([`quantised_p`]).
    binomial: [Binomial; 2],
    t: f32,
    /// `dynamic_range * p`, the clamp of a cell's `m k / eN`.
    clamp: f32,
    /// `exp(sigma^2) - 1` of the size variation, `None` without one.
    size_var: Option<f32>,
    /// The last count's `(sigma_k^2, sigma_k)`: a lane's counts repeat.
    sigma_k: std::cell::Cell<(f32, f32, f32)>,
}

/// `exp(sigma^2) - 1` of the material's size variation (module docs, step 4), `None`
/// without one: a material constant, made once a quad.
fn size_variance(params: &GlintParams) -> Option<f32> {
    (params.size_variation > 1.0).then(|| {
        let sigma = params.size_variation.ln() / 4.0;
        (sigma * sigma).exp() - 1.0
    })
}

impl LaneDraw {
    #[inline]
    fn new(params: &GlintParams, b: &Biscale, size_var: Option<f32>, h: Vec3, dg: f32) -> LaneDraw {
        let (omega, h2) = search_bin(b, params, h);
        let p = (dg * h.z * omega).min(1.0);
        let (hi, lo, t) = quantised_p(p);
        LaneDraw {
            seed: params.seed,
            h2,
            norm: h.z * omega,
            p,
            binomial: [Binomial::new(hi), Binomial::new(lo)],
            t,
            clamp: params.dynamic_range.max(0.0) * p,
            size_var,
            sigma_k: std::cell::Cell::new((f32::NAN, 0.0, 0.0)),
        }
    }

    /// Whether any cell can reflect: with `p = 0` every count is 0, so `D_c = 0`.
    #[inline]
    fn can_reflect(&self) -> bool {
        self.p > 0.0
    }

    /// The draw of cell `(ix, iy)` at `level`.
    #[inline]
    fn draw(&self, level: &mut LevelDraw, ix: i64, iy: i64) -> CellDraw {
        let expected = level.expected;
        let (cx, cy) = (coherent(ix, level.level), coherent(iy, level.level));
        let c = pcg4d([cx, cy, self.seed, 0x68bc_21eb]);
        let up = unit(c[2]) < level.fraction;
        let n = level.whole + if up { 1.0 } else { 0.0 };
        if !(n >= 1.0 && self.p > 0.0) {
            // No microdetail, or none reflects: `binomial` gives 0 without reading
            // its uniform, so the bin and its hash are not needed.
            return CellDraw {
                expected,
                n,
                p: self.p,
                count: 0.0,
                d: 0.0,
            };
        }
        // The four bins around h2 + offset, crossfaded near their edges.
        let g = self.h2 + Vec2::new(unit(c[0]), unit(c[1])) - Vec2::splat(0.5);
        let (fx, fy) = (floor_f32(g.x), floor_f32(g.y));
        let (tx, ty) = (bin_blend(g.x - fx), bin_blend(g.y - fy));
        let (bx, by) = (fx as i32, fy as i32);
        let norm = self.norm;
        let (mut count, mut d) = (0.0f32, 0.0f32);
        for (k, w) in [
            (1.0 - tx) * (1.0 - ty),
            tx * (1.0 - ty),
            (1.0 - tx) * ty,
            tx * ty,
        ]
        .into_iter()
        .enumerate()
        {
            if w <= 0.0 {
                continue;
            }
            let (x, y) = (
                bx.wrapping_add((k & 1) as i32),
                by.wrapping_add((k >> 1) as i32),
            );
            let bin = (bits(x) & 0xffff) | (bits(y) << 16);
            let r = pcg4d([cx, cy, self.seed, bin]);
            let kb = self.count(level, up, n, open_unit(r[0]));
            let db = if expected > 0.0 && kb > 0.0 && norm > 0.0 {
                let m = match self.size_var {
                    Some(e) => self.mean_size(e, kb, open_unit(r[1])),
                    None => 1.0,
                };
                (m * kb / expected).min(self.clamp) / norm
            } else {
                0.0
            };
            count += w * kb;
            d += w * db;
        }
        CellDraw {
            expected,
            n,
            p: self.p,
            count,
            d,
        }
    }

    /// The reflecting count among `n` for the uniform `u`: the draws at the two
    /// quantised `p` from the same `u`, interpolated ([`quantised_p`]).
    #[inline]
    fn count(&self, level: &mut LevelDraw, up: bool, n: f32, u: f32) -> f32 {
        let t = self.t;
        let mut draw = |i: usize| {
            level.trials[up as usize][i]
                .get_or_insert_with(|| self.binomial[i].trials(n))
                .draw(u)
        };
        if t <= 0.0 {
            draw(0)
        } else if t >= 1.0 {
            draw(1)
        } else {
            (1.0 - t) * draw(0) + t * draw(1)
        }
    }

    /// The mean size of `k` reflecting microdetails (module docs, step 4).
    #[inline]
    fn mean_size(&self, e: f32, k: f32, u: f32) -> f32 {
        let (last, s2, sd) = self.sigma_k.get();
        let (s2, sd) = if last == k {
            (s2, sd)
        } else {
            let s2 = (1.0 + e / k).ln();
            let sd = s2.sqrt();
            self.sigma_k.set((k, s2, sd));
            (s2, sd)
        };
        (sd * normal_quantile(u) - 0.5 * s2).exp()
    }
}

/// What every cell draw of a level shares: the expected count, its stochastic
/// rounding's two outcomes and their prepared binomials.
struct LevelDraw {
    level: i32,
    expected: f32,
    whole: f32,
    fraction: f32,
    /// The binomials of `whole` and of `whole + 1` trials (outer) at the two quantised
    /// `p` (inner), made on first use.
    trials: [[Option<Trials>; 2]; 2],
}

impl LevelDraw {
    #[inline]
    fn new(params: &GlintParams, level: i32) -> LevelDraw {
        let size = pow2_f32(level);
        let expected = (params.density.max(0.0) * size * size).min(MAX_EXPECTED);
        let whole = floor_f32(expected);
        LevelDraw {
            level,
            expected,
            whole,
            fraction: expected - whole,
            trials: [[None; 2]; 2],
        }
    }
}

/// One lane: the glint NDF, the cells visited and the fractional level.
pub fn evaluate_lane(
    params: &GlintParams,
    uv: Vec2,
    duv_dx: Vec2,
    duv_dy: Vec2,
    h: Vec3,
) -> (f32, u32, f32) {
    evaluate_lane_with_smooth(params, uv, duv_dx, duv_dy, h, None)
}

/// [`evaluate_lane`] with the smooth `D_g(h)` given (`None`: the material's Beckmann
/// `D_g`); a non-finite or negative value counts as 0.
pub fn evaluate_lane_with_smooth(
    params: &GlintParams,
    uv: Vec2,
    duv_dx: Vec2,
    duv_dy: Vec2,
    h: Vec3,
    smooth: Option<f32>,
) -> (f32, u32, f32) {
    let m = Material::new(params);
    lane(params, &m, uv, duv_dx, duv_dy, h, smooth)
}

/// What a quad's lanes share: the material's [`Biscale`] and size variance.
struct Material {
    b: Biscale,
    size_var: Option<f32>,
}

impl Material {
    fn new(params: &GlintParams) -> Material {
        Material {
            b: Biscale::new(params),
            size_var: size_variance(params),
        }
    }
}

/// [`evaluate_lane`] with the material's constants made once a quad.
#[inline]
fn lane(
    params: &GlintParams,
    m: &Material,
    uv: Vec2,
    duv_dx: Vec2,
    duv_dy: Vec2,
    h: Vec3,
    smooth: Option<f32>,
) -> (f32, u32, f32) {
    let fp = Footprint::new(uv, duv_dx, duv_dy);
    if !h.is_finite() || h.z <= MIN_COS {
        return (0.0, 0, fp.level);
    }
    let h = h.normalize();
    let b = &m.b;
    let dg = match smooth {
        None => beckmann(h, b.alpha_g[0], b.alpha_g[1]),
        Some(d) if d.is_finite() && d > 0.0 => d,
        Some(_) => 0.0,
    };
    let draw = LaneDraw::new(params, b, m.size_var, h, dg);
    let (mut sum, mut wsum) = (0.0f32, 0.0f32);
    let cells = if draw.can_reflect() {
        // Cells come level by level; the level's shared part is made once.
        let mut level = LevelDraw {
            level: i32::MIN,
            expected: 0.0,
            whole: 0.0,
            fraction: 0.0,
            trials: [[None; 2]; 2],
        };
        fp.for_each_cell(|c| {
            if c.level != level.level {
                level = LevelDraw::new(params, c.level);
            }
            sum += c.weight * draw.draw(&mut level, c.ix, c.iy).d;
            wsum += c.weight;
        })
    } else {
        // Every `D_c` is 0 and `sum` stays +0 (adding `w * 0 = +0` to +0 changes
        // nothing), so only the weights are summed.
        fp.for_each_cell(|c| wsum += c.weight)
    };
    let d = if wsum > 0.0 { sum / wsum } else { dg };
    (if d.is_finite() { d } else { 0.0 }, cells, fp.level)
}

impl GlintNdf for ZirrKaplanyan16Stable {
    fn evaluate_lanes(
        &self,
        params: &GlintParams,
        input: &GlintInput,
        smooth: Option<F4>,
        lanes: LaneMask,
    ) -> GlintOutput {
        evaluate_quad(params, input, smooth, lanes)
    }
}

/// The four lanes, each with its given smooth `D_g` or the material's; the material's
/// constants are made once a quad.
fn evaluate_quad(
    params: &GlintParams,
    input: &GlintInput,
    smooth: Option<F4>,
    lanes: LaneMask,
) -> GlintOutput {
    let m = Material::new(params);
    let mut out = GlintOutput::default();
    for i in 0..4 {
        if !lanes.contains(i) {
            continue;
        }
        let (d, cells, level) = lane(
            params,
            &m,
            input.uv.lane(i),
            input.duv_dx.lane(i),
            input.duv_dy.lane(i),
            input.h.lane(i),
            smooth.map(|s| s.0[i]),
        );
        out.d.0[i] = d;
        out.cells[i] = cells;
        out.level.0[i] = level;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn biscale_widths_add_in_quadrature() {
        let b = Biscale::new(&SNOW);
        let m = b.alpha_meso[0];
        assert!((m * m + b.alpha_m * b.alpha_m - 0.36).abs() < 1e-6);
        let b = Biscale::new(&BRUSHED_METAL);
        assert!(b.alpha_meso[1] > b.alpha_meso[0]);
    }

    #[test]
    fn beckmann_integrates_to_one() {
        // The projected area: int D(h) h.z d omega = 1, midpoint rule in (theta, phi).
        let (n, m) = (2000, 64);
        for (ax, ay) in [(0.6, 0.6), (0.05, 0.35)] {
            let mut s = 0.0f64;
            for i in 0..n {
                let t = (i as f64 + 0.5) / n as f64 * std::f64::consts::FRAC_PI_2;
                for j in 0..m {
                    let ph = (j as f64 + 0.5) / m as f64 * 2.0 * std::f64::consts::PI;
                    let h = Vec3::new(
                        (t.sin() * ph.cos()) as f32,
                        (t.sin() * ph.sin()) as f32,
                        t.cos() as f32,
                    );
                    s += beckmann(h, ax, ay) as f64 * t.cos() * t.sin();
                }
            }
            s *= std::f64::consts::FRAC_PI_2 / n as f64 * 2.0 * std::f64::consts::PI / m as f64;
            assert!((s - 1.0).abs() < 5e-3, "{ax} {ay}: {s}");
        }
    }
}
