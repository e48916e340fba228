//! Deliot & Belcour 2023 (HPG / CGF 42(8)), "Real-Time Rendering of Glinty Appearances
//! using Distributed Binomial Laws on Anisotropic Grids": a glint NDF whose cost is a
//! fixed 12 cell evaluations a pixel, whatever the footprint. Two kernels:
//! [`DeliotBelcour23`] (`deliot-belcour23`) draws what the authors' shader draws;
//! [`DeliotBelcour23Stable`] (`deliot-belcour23-stable`) is the variant described in
//! "The method, step by step" below, with exact binomial moments.
//!
//! # Sources and licences
//!
//! The authors' shader `Glints2023.hlsl` (Unity), read through its ports: the
//! `Glints2023.hlsli` of doodlum/skyrim-community-shaders (repository GPL-3.0, its
//! `package/Shaders/LICENSE` MIT) and public GLSL and HDRP ports with the authors'
//! parameter names (`_ScreenSpaceScale` 1.5, `_LogMicrofacetDensity`,
//! `_MicrofacetRoughness` 0.005 to 0.25, `_DensityRandomization` 2). Formulas only;
//! no code or comments are taken from them.
//!
//! # The published kernel ([`DeliotBelcour23`])
//!
//! 1. **Ellipse**: the eigenvalues of `(J J^T)^-1` with the shader's discriminant
//!    `T^2 / 3.99999 - det` ([`DISCRIMINANT_DIVISOR`]); the major axis's angle from
//!    the v axis, in `[0, pi]` ([`authors_ellipse`]).
//! 2. **Level** `lod = log2(minor * s / 2)`, `s =` [`SCREEN_SPACE_SCALE`]; the two
//!    levels are `trunc(lod)` and one above, blended by `lod - floor(lod)`: for a
//!    negative level the grid is one level coarser than `floor` would give, and the
//!    level jumps at `lod = 0` (`tests/library/glints_db23.rs`, `published_level_pops_at_zero`).
//! 3. **Ratio** octave `r0 = 2^floor(log2(major / minor))`, blended *linearly* in the
//!    ratio towards `2 r0`; no cap (here [`MAX_RATIO`], for countable bins).
//! 4. **Angle** bins of `pi / (4 max(r0, 2))` (down to `pi / 64` at ratio 16), a
//!    half-bin vertex on the finer ratio's face.
//! 5. **Tetrahedron**: the shader's three prisms (two at ratio 1, where the coarser
//!    face is the unrotated grid), each cut into three tetrahedra
//!    ([`authors_tetrahedron`]); barycentric weights of (angle, ratio, level) lerps.
//! 6. **Grid** of each vertex: uv rotated by its angle, divided by `2^level` across and
//!    `2^level * ratio` along the major axis, skewed onto the triangular lattice; its
//!    cells hold `N = area * exp(ln density + 2 Z)` microfacets, `area = ratio 4^level`
//!    (the full grid cell), `ln` density clamped to `[0, 50]`
//!    ([`DENSITY_RANDOMIZATION`], [`MAX_LOG_DENSITY`]); the grid gets `w N`.
//! 7. **Hit probability** `p = R D(h) / D(0)` with `R = GlintParams::micro_roughness`
//!    (the authors' microfacet roughness, clamped to `[1e-3, 1]`), also the slope bin
//!    width: bins of `|h.xy| / R` shifted per cell by `64 U` ([`SLOPE_OFFSET_RANGE`]),
//!    bilinear over the four corners.
//! 8. **Count** per corner ([`authors_law`], [`authors_count`]): gate on
//!    `q = 1 - (1 - p)^{wN}`, a linear ramp of half-width
//!    `0.1 clamp(10 q) clamp(10 (1 - q))`, times `1 + clamp(floor((wN - 1) p + sd Z), 0, wN)`.
//!    The mean overshoots the binomial's by up to 10% (`N 30, p 0.1`) and undershoots by
//!    up to 10% (`N 2, p 0.3`); the ramp loses a third of the variance where `q < 0.1`
//!    (`tests/library/glints_db23.rs`, `authors_count_law_bias`).
//! 9. **Result** `sum_grids sum_cells beta * bilinear / N * D(0) / R`; the shader's
//!    `min(., 20)` of one port is not applied (the others have none).
//!
//! Deviations from the shader: the integer PCG hash (keyed by each grid's level, ratio
//! octave and angle bin, and each cell) instead of the float hash and the noise
//! texture; `q` through `expm1`/`log1p`; a footprint the shader cannot measure (zero,
//! non-finite, or a ratio past ~1265 where the discriminant divisor makes an eigenvalue
//! negative) shades the smooth `D(h)`. `tests/library/glints_db23_oracle.rs` holds the kernel
//! to an independent `f64` implementation of these formulas.
//!
//! # The variant, step by step ([`DeliotBelcour23Stable`])
//!
//! 1. **Footprint ellipse** (paper: grids fitted to the footprint ellipse). With
//!    `J = [duv_dx | duv_dy]`, the pixel (the unit disk in pixel space) maps to the
//!    ellipse whose half-axes are the singular values `sigma_1 >= sigma_2` of `J`,
//!    the square roots of the eigenvalues of `M = J J^T`, and whose major axis is at
//!    `phi = atan2(2 M_xy, M_xx - M_yy) / 2` ([`footprint_ellipse`]; choice: closed
//!    form, `lambda_2 = det(J)^2 / lambda_1` to avoid cancellation).
//! 2. **Anisotropy, angle, level** (paper: the three blend axes). The anisotropy is
//!    capped at [`MAX_ANISOTROPY`] = 16 by widening the minor axis
//!    (`sigma_2' = max(sigma_2, sigma_1 / 16)`, choice, the same cap as Zirr &
//!    Kaplanyan 2016); the blend coordinates are
//!    `a = log2(sigma_1 / sigma_2')` in `[0, 4]`, `l = log2(sigma_2')` (the fractional
//!    level, clamped to `[MIN_LEVEL, MAX_LEVEL]`) and `t = (phi mod pi) / (pi / 16)`
//!    ([`ANGLE_BINS`] = 16 grid orientations over a half turn, choice).
//! 3. **Tetrahedral blend** (paper: "a tetrahedron of (angle, anisotropy, level)").
//!    The lattice cube around `(t, a, l)` is split into six tetrahedra by the
//!    Kuhn / Freudenthal triangulation (choice: the authors' HLSL uses its own
//!    prism-based split): with the fractional parts sorted `f_1 >= f_2 >= f_3`, the
//!    four vertices are the cube corner and the corners reached by adding the unit
//!    steps in that order, with barycentric weights `1 - f_1, f_1 - f_2, f_2 - f_3,
//!    f_3`. The weights are continuous and piecewise linear in `(t, a, l)`, so the
//!    result is continuous in the footprint. At `a = 0` (isotropic grids) every angle
//!    is the same, unrotated grid (paper's HLSL does the same at its "centre
//!    singularity"), so the undefined major axis of a round footprint changes nothing;
//!    two vertices naming the same grid have their weights merged (the second is still
//!    evaluated, with weight 0, so the cost never varies).
//! 4. **Grids** (paper). Vertex `(k, a, l)` is the uv plane rotated by `-k pi / 16`
//!    (so its x axis runs along the footprint's major axis) and divided into cells
//!    `2^(l + a)` long and `2^l` wide: footprint-sized, footprint-shaped cells.
//! 5. **Skewed triangular grid of three cells** (paper). In grid units the plane is
//!    tiled by the equilateral triangle lattice `i (1, 0) + j (1/2, sqrt(3)/2)`; a
//!    cell is a lattice vertex (owning `sqrt(3)/2` grid units^2, i.e.
//!    `A = sqrt(3)/2 * 2^(2l + a)` of uv), and the pixel interpolates its triangle's
//!    three cells with barycentric weights `beta`. 4 grids x 3 cells = 12 cell
//!    evaluations ([`CELLS_PER_PIXEL`]).
//! 6. **Distributed binomial law** (paper). A cell holds `N = density * A`
//!    microfacets; grid `g` of weight `w_g` is given `N_g = w_g N` of them, so the
//!    grids share the footprint's count instead of each drawing all of it.
//! 7. **Hit probability** `p = R D(h) / D(0)` (paper, as the notes state it). `D` is
//!    Beckmann with the global roughness (anisotropic when
//!    `GlintParams::anisotropic_roughness` is set; the paper's default NDF is
//!    Beckmann, which the notes and the authors' shader agree on). The trait has no
//!    `R`, so it is derived (choice): `R = pi gamma^2 D(0)` with `gamma =
//!    GlintParams::search_cone`, the probability, at the peak of the lobe, that one
//!    microfacet's normal lies in the cone of half-angle `gamma` around `h`
//!    (solid angle `pi gamma^2`, `D cos theta` being a density). `R` is capped at 1
//!    and `p` at 1; where `R D(h) / D(0) > 1` (Beckmann with `alpha^2 > 1/2` grows
//!    away from the normal, or a huge cone) the cap biases the result low.
//! 8. **Angular randomness** (paper's HLSL: a slope grid with a random offset per cell,
//!    bilinearly blended; choice of the details). The half vector's slope
//!    `s = h.xy / h.z` is binned with bin width `delta = GlintParams::micro_roughness`
//!    (the angular size of one microfacet's lobe), shifted per cell by a random
//!    offset so that sparkles do not all switch at once; each of the four bins around
//!    `s` draws its own count, and the four are blended bilinearly (continuous in `h`).
//! 9. **Count in a cell for one bin** ([`gated_count`]; paper: "a smooth gate on at
//!    least one hit, then `1 + Normal((N-1)p, (N-1)p(1-p))` given a hit"). The gate
//!    probability is `q = 1 - (1-p)^N` (computed as `-expm1(N log1p(-p))`), smoothed
//!    by a linear ramp of half-width `w = min(0.05, q/4, (1-q)/4)` around `q` in the
//!    gate uniform (choice; the ramp stays inside `[0, 1]`, so `E[gate] = q` exactly,
//!    and the conditional variance is raised to make up for `E[gate^2] = q - w/3`,
//!    see [`gated_count`]). Given
//!    a hit the count is `1 + Normal(mu, sigma^2)` with (choice) the *exact*
//!    moments of `X - 1 | X >= 1` for `X ~ Binomial(N, p)`:
//!    `m = E[X | X >= 1] = N p / q`,
//!    `Var[X | X >= 1] = m ((1 - p) - m (1 - q))`; these tend to the paper's
//!    `((N-1)p, (N-1)p(1-p))` as `q -> 1` and make the mean and variance of the drawn
//!    count those of the binomial for every `N` and `p` (the paper's form has the mean
//!    `q (1 + (N-1)p)`, above `N p` for every `N > 1`, relatively most where
//!    `N p ~ 1`). The count is clamped at 0 (not at `N`: an
//!    upper clamp biases low where `m ~ N`, e.g. `N ~ 1`), the only bias left
//!    (measured by the unit tests). A fractional `N < 1` is
//!    "one microfacet present with probability `N`": `q = N p`, count 1, continuous
//!    with the binomial at `N = 1`. Normal deviates are `normal_quantile` (with its
//!    `sqrt(2)`) of `pcg4d` hashes of the cell, the bin, the grid and `seed`, read
//!    from a stratified table of 4096 of them ([`normal_table`], rescaled to unit
//!    variance; choice, for speed, as the authors' shader reads them from a texture).
//! 10. **Result** (paper): `D_glint = (sum over grids, cells and bins of
//!     w_bilinear beta hits / N) / R * D(0)`. Since `E[hits] = N_g p = w_g N p` and
//!     the weights sum to 1, `E[D_glint] = p D(0) / R = D(h)`.
//!
//! Not used from [`GlintParams`]: `size_variation` and `dynamic_range` (the method is
//! unbiased and does not clamp a cell's contribution).
//!
//! # Speed (bit-identical)
//!
//! A grid whose count law cannot hit (`q = 0`: zero weight, as merged isotropic
//! vertices and the Kuhn split's zero-fraction vertex are, or `p = 0`) adds exactly
//! `+-0` per cell to a sum that is never `-0`, so its cells are counted but not hashed;
//! `log1p(-p)` of [`hit_moments`] is taken once a lane for its four grids; the normal
//! table is fetched once a lane; `floor` and `2^L` use the exact libm-free forms of
//! the footprint module; the four slope bins' hashes are one structure-of-arrays
//! `pcg4d`. `tests/library/glint_kernels_exact.rs` pins every output bit by hashes.
//! What is left is mostly hashing, inherent to the method: 5 `pcg4d` a cell, 60 a
//! lane (`GLINT_BENCH_ONCE=SCENE/db23` runs one pass of `benches/glints.rs` over its
//! sampled quads, for callgrind).

mod published;
pub use published::{
    authors_blend, authors_count, authors_ellipse, authors_law, authors_tetrahedron, AuthorsBlend,
    AuthorsEllipse, AuthorsGrid, DeliotBelcour23, DENSITY_RANDOMIZATION, DISCRIMINANT_DIVISOR,
    LEVEL_RANGE, MAX_LOG_DENSITY, MAX_RATIO, SCREEN_SPACE_SCALE, SLOPE_OFFSET_RANGE,
};

use super::footprint::{floor_f32, floor_f64, pow2_f32, pow2_f64};
use super::random::{normal_quantile, open_unit, pcg4d, pcg4d_x4, unit};
use super::{GlintInput, GlintNdf, GlintOutput, GlintParams};
use crate::shading::brdf::d_beckmann_aniso;
use crate::wide::{LaneMask, F4};
use std::f32::consts::PI;

/// Cells evaluated per pixel: 4 blended grids x 3 cells of the triangular grid.
pub const CELLS_PER_PIXEL: u32 = 12;
/// Largest footprint anisotropy the grids follow (`log2` of it is the top of the
/// anisotropy axis).
pub const MAX_ANISOTROPY: f32 = 16.0;
/// Grid orientations over a half turn (the ellipse is symmetric under `pi`).
pub const ANGLE_BINS: i32 = 16;
/// Levels are clamped to `MIN_LEVEL..=MAX_LEVEL`: a zero footprint uses cells of side
/// `2^-24` of uv, a huge or non-finite one `2^24` (where the count is so large that
/// the result is the smooth `D(h)`).
pub const MIN_LEVEL: f32 = -24.0;
/// The largest level (see [`MIN_LEVEL`]).
pub const MAX_LEVEL: f32 = 24.0;
/// Largest half-width of the smooth gate's ramp.
pub const GATE_WIDTH: f32 = 0.05;
/// Microfacets a cell may hold: beyond `1e12` the binomial's relative noise is below
/// `1e-6`, and capping keeps `(N p)^2` finite in `f32`.
pub const MAX_CELL_COUNT: f32 = 1e12;

/// The unit struct of the method, see the module documentation.
#[derive(Clone, Copy, Debug, Default)]
pub struct DeliotBelcour23Stable;

/// The footprint ellipse: major-axis angle (radians, from the u axis) and half-axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipse {
    /// Angle of the major axis from the u axis, radians.
    pub angle: f32,
    /// Major half-axis, uv units.
    pub major: f32,
    /// Minor half-axis, uv units.
    pub minor: f32,
}

/// The ellipse the pixel's unit disk maps to under `J = [dx | dy]`; `None` when a
/// derivative is not finite.
pub fn footprint_ellipse(dx: [f32; 2], dy: [f32; 2]) -> Option<Ellipse> {
    if !(dx[0].is_finite() && dx[1].is_finite() && dy[0].is_finite() && dy[1].is_finite()) {
        return None;
    }
    let s = dx[0]
        .abs()
        .max(dx[1].abs())
        .max(dy[0].abs())
        .max(dy[1].abs());
    if s == 0.0 {
        return Some(Ellipse {
            angle: 0.0,
            major: 0.0,
            minor: 0.0,
        });
    }
    // Scaled so that the squares neither overflow nor underflow.
    let (a, b, c, d) = (dx[0] / s, dx[1] / s, dy[0] / s, dy[1] / s);
    let (mxx, myy, mxy) = (a * a + c * c, b * b + d * d, a * b + c * d);
    let half_diff = 0.5 * (mxx - myy);
    let l1 = 0.5 * (mxx + myy) + half_diff.hypot(mxy);
    let det = a * d - b * c;
    let l2 = if l1 > 0.0 { det * det / l1 } else { 0.0 };
    Some(Ellipse {
        angle: 0.5 * mxy.atan2(half_diff),
        major: s * l1.sqrt(),
        minor: s * l2.sqrt(),
    })
}

/// One grid of the blend: angle index, anisotropy `log2`, level.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Grid {
    /// Angle bin index.
    pub angle: i32,
    /// `log2` of the anisotropy ratio.
    pub aniso: i32,
    /// Level: cells `2^level` uv units wide.
    pub level: i32,
}

/// The blend of a footprint: its fractional level and the four grids with their
/// weights (summing to 1, each in `[0, 1]`).
#[derive(Clone, Copy, Debug)]
pub struct Blend {
    /// The fractional level.
    pub level: f32,
    /// The four grids and their weights.
    pub grids: [(Grid, f32); 4],
}

/// The (angle, anisotropy, level) coordinates of a footprint and its tetrahedral blend.
pub fn grid_blend(ellipse: Option<Ellipse>) -> Blend {
    let (t, a, l) = match ellipse {
        None => (0.0, 0.0, MAX_LEVEL),
        Some(e) if e.major.is_nan() || e.major <= 0.0 => (0.0, 0.0, MIN_LEVEL),
        Some(e) => {
            let minor = e.minor.max(e.major / MAX_ANISOTROPY);
            let a = (e.major / minor).log2().clamp(0.0, MAX_ANISOTROPY.log2());
            let l = minor.log2().clamp(MIN_LEVEL, MAX_LEVEL);
            let t = e.angle.rem_euclid(PI) * (ANGLE_BINS as f32 / PI);
            (t, a, l)
        }
    };
    let coords = [t, a, l];
    let base = coords.map(f32::floor);
    let frac = [
        coords[0] - base[0],
        coords[1] - base[1],
        coords[2] - base[2],
    ];
    // Kuhn triangulation: step along the axes in decreasing order of the fractions.
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| frac[j].total_cmp(&frac[i]));
    let mut v = base.map(|x| x as i32);
    let canon = |v: [i32; 3]| Grid {
        angle: if v[1] == 0 {
            0
        } else {
            v[0].rem_euclid(ANGLE_BINS)
        },
        aniso: v[1],
        level: v[2],
    };
    let f = [frac[order[0]], frac[order[1]], frac[order[2]]];
    let weights = [1.0 - f[0], f[0] - f[1], f[1] - f[2], f[2]];
    let mut grids = [(canon(v), weights[0]); 4];
    for s in 0..3 {
        v[order[s]] += 1;
        grids[s + 1] = (canon(v), weights[s + 1]);
    }
    // Vertices naming the same grid (isotropic ones at different angles) merge.
    for i in 1..4 {
        for j in 0..i {
            if grids[j].0 == grids[i].0 && grids[i].1 != 0.0 {
                grids[j].1 += grids[i].1;
                grids[i].1 = 0.0;
            }
        }
    }
    Blend { level: l, grids }
}

/// The moments of a binomial count given at least one hit: `(q, m, v)` with
/// `q = P(X >= 1)`, `m = E[X | X >= 1]`, `v = Var[X | X >= 1]` for
/// `X ~ Binomial(n, p)`; for `n < 1`, one microfacet present with probability `n`
/// (`q = n p`, `m = 1`, `v = 0`).
pub fn hit_moments(n: f32, p: f32) -> (f32, f32, f32) {
    hit_moments_with(n, p, |p| (-p).ln_1p())
}

/// [`hit_moments`] with `log1p(-p)` from `log_1mp` (of the clamped `p`), so that a
/// lane takes it once for its four grids.
#[inline]
fn hit_moments_with(n: f32, p: f32, log_1mp: impl FnOnce(f32) -> f32) -> (f32, f32, f32) {
    if !(n > 0.0 && p > 0.0) {
        return (0.0, 0.0, 0.0);
    }
    let p = p.min(1.0);
    if n < 1.0 {
        return (n * p, 1.0, 0.0);
    }
    let q = (-(n * log_1mp(p)).exp_m1()).clamp(0.0, 1.0);
    if q.is_nan() || q <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    let m = (n * p / q).max(1.0);
    let v = (m * ((1.0 - p) - m * (1.0 - q))).max(0.0);
    (q, m, v)
}

/// Half-width of the smooth gate's ramp at gate probability `q`:
/// `min(GATE_WIDTH, q / 4, (1 - q) / 4)`, so the ramp stays inside `[0, 1]`.
#[inline]
pub fn gate_width(q: f32) -> f32 {
    GATE_WIDTH.min(0.25 * q).min(0.25 * (1.0 - q)).max(0.0)
}

/// The smooth gate "at least one hit": 1 below `q - w`, 0 above `q + w`, linear in
/// between, `w =` [`gate_width`]`(q)`. For `U` uniform, `E[gate(U)] = q` exactly and
/// `E[gate(U)^2] = q - w / 3`.
#[inline]
pub fn smooth_gate(q: f32, u: f32) -> f32 {
    let w = gate_width(q);
    if w > 0.0 {
        ((q + w - u) / (2.0 * w)).clamp(0.0, 1.0)
    } else if u < q {
        1.0
    } else {
        0.0
    }
}

/// A count of hits among `n` microfacets of hit probability `p`, from a gate uniform
/// `u` in `(0, 1)` and a standard normal deviate `z`: `gate(u) * max(m + sqrt(v') z, 0)`
/// with `(q, m, v)` from [`hit_moments`]. The smooth gate
/// has `E[gate^2] = q - w / 3` instead of `q`, so the conditional variance is raised to
/// `v' = q (v + m^2) / (q - w / 3) - m^2`, which makes the second moment exactly the
/// binomial's. Mean and variance over `u` and `z` are therefore `n p` and
/// `n p (1 - p)`, up to the clamp.
#[inline]
pub fn gated_count(n: f32, p: f32, u: f32, z: f32) -> f32 {
    let law = CountLaw::new(n, p);
    law.gate(u) * law.count_given_hit(z)
}

/// [`gated_count`] with its per-`(n, p)` part computed once: every cell and slope bin
/// of a grid shares `n` and `p`, so only the gate and the normal deviate vary.
#[derive(Clone, Copy, Debug)]
pub struct CountLaw {
    q: f32,
    m: f32,
    sd: f32,
}

impl CountLaw {
    /// The law of the count among `n` microfacets each hitting with probability `p`.
    pub fn new(n: f32, p: f32) -> CountLaw {
        CountLaw::with(hit_moments(n, p))
    }

    /// The law of the moments `(q, m, v)` of [`hit_moments`].
    #[inline]
    fn with((q, m, v): (f32, f32, f32)) -> CountLaw {
        if q <= 0.0 {
            return CountLaw {
                q: 0.0,
                m: 0.0,
                sd: 0.0,
            };
        }
        let w = gate_width(q);
        let v = (q * (v + m * m) / (q - w * (1.0 / 3.0)) - m * m).max(v);
        CountLaw { q, m, sd: v.sqrt() }
    }
    /// The smooth gate of the gate uniform `u`.
    #[inline]
    pub fn gate(&self, u: f32) -> f32 {
        if self.q <= 0.0 {
            0.0
        } else {
            smooth_gate(self.q, u)
        }
    }
    /// The count given a hit for the normal deviate `z`, clamped at 0.
    #[inline]
    pub fn count_given_hit(&self, z: f32) -> f32 {
        (self.m + self.sd * z).max(0.0)
    }
}

/// Entries of the normal-deviate table (a power of two).
pub const NORMAL_TABLE_SIZE: usize = 4096;

/// `NORMAL_TABLE_SIZE` stratified standard normal deviates,
/// `normal_quantile((i + 1/2) / size)` rescaled to unit variance (the strata cut the
/// tails beyond 3.67, which lose 0.4% of the variance). A normal deviate is the entry
/// the top 12 bits of a hash pick: an `erfinv` for each of the 48 deviates a pixel
/// would cost more than the rest of the kernel, and the authors' shader likewise reads
/// precomputed normal deviates from a texture. Symmetric, so the mean is 0 exactly.
pub fn normal_table() -> &'static [f32; NORMAL_TABLE_SIZE] {
    static TABLE: std::sync::OnceLock<[f32; NORMAL_TABLE_SIZE]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let n = NORMAL_TABLE_SIZE;
        let mut t = [0.0f32; NORMAL_TABLE_SIZE];
        // Built from the upper half and mirrored, so that it is exactly symmetric.
        for i in 0..n / 2 {
            let z = normal_quantile((n / 2 + i) as f32 / n as f32 + 0.5 / n as f32);
            t[n / 2 + i] = z;
            t[n / 2 - 1 - i] = -z;
        }
        let var = t.iter().map(|&z| z as f64 * z as f64).sum::<f64>() / n as f64;
        let k = (1.0 / var.sqrt()) as f32;
        t.map(|z| z * k)
    })
}

/// A standard normal deviate from a hash: the table entry of its top bits.
#[inline]
pub fn table_normal(table: &[f32; NORMAL_TABLE_SIZE], h: u32) -> f32 {
    table[(h >> (32 - NORMAL_TABLE_SIZE.trailing_zeros())) as usize]
}

/// Per-material constants of one evaluation.
struct Material {
    density: f32,
    /// `D(0) / R`, the factor from a relative count to an NDF value.
    scale: f32,
    /// `R / D(0)`, so that `p = r_over_d0 * D(h)`.
    r_over_d0: f32,
    /// `1 / delta`, slope bins per unit slope.
    inv_bin: f32,
    seed: u32,
}

impl Material {
    fn new(params: &GlintParams) -> (Material, F4, F4) {
        let [ax, ay] = params
            .anisotropic_roughness
            .unwrap_or([params.roughness, params.roughness]);
        let (ax, ay) = (F4::splat(ax), F4::splat(ay));
        let d0 = d_beckmann_aniso(F4::ZERO, F4::ZERO, F4::ONE, ax, ay).0[0];
        let gamma = if params.search_cone > 1e-4 {
            params.search_cone.min(1.0)
        } else {
            1e-4
        };
        let r = (PI * gamma * gamma * d0).min(1.0);
        let delta = if params.micro_roughness > 1e-3 {
            params.micro_roughness.min(10.0)
        } else {
            1e-3
        };
        let density = if params.density > 0.0 {
            params.density.min(1e30)
        } else {
            0.0
        };
        let m = Material {
            density,
            scale: d0 / r,
            r_over_d0: r / d0,
            inv_bin: 1.0 / delta,
            seed: params.seed,
        };
        (m, ax, ay)
    }
}

/// What one lane's cells read.
struct Lane {
    uv: [f64; 2],
    /// Slope in bin units.
    bin: [f32; 2],
    p: f32,
    /// `log1p(-p)` once a lane for the four grids' [`hit_moments`], `NaN` until needed.
    log_1mp: std::cell::Cell<f32>,
    table: &'static [f32; NORMAL_TABLE_SIZE],
}

/// One cell (a triangle-lattice vertex) with `n` of its `n_cell` microfacets assigned
/// to this grid: the bilinear blend over the four slope bins of `hits / n_cell`.
#[inline]
fn eval_cell(lane: &Lane, key: [u32; 2], cell: [u32; 2], law: &CountLaw, n_cell: f32) -> f32 {
    let table = lane.table;
    let ch = pcg4d([cell[0], cell[1], key[0], key[1]]);
    let bx = lane.bin[0] + unit(ch[0]);
    let by = lane.bin[1] + unit(ch[1]);
    let (fx, fy) = (floor_f32(bx), floor_f32(by));
    let (tx, ty) = (bx - fx, by - fy);
    let (ix, iy) = (fx as i32, fy as i32);
    // The four bins' hashes at once (structure of arrays, lane k = bin k).
    let (x1, y1) = (ix.wrapping_add(1) as u32, iy.wrapping_add(1) as u32);
    let (x0, y0) = (ix as u32, iy as u32);
    let r = pcg4d_x4([[x0, x1, x0, x1], [y0, y0, y1, y1], [ch[2]; 4], [ch[3]; 4]]);
    let weights = [
        (1.0 - tx) * (1.0 - ty),
        tx * (1.0 - ty),
        (1.0 - tx) * ty,
        tx * ty,
    ];
    let mut sum = 0.0;
    for (k, w) in weights.into_iter().enumerate() {
        let g = law.gate(open_unit(r[0][k]));
        if g > 0.0 {
            sum += w * g * law.count_given_hit(table_normal(table, r[1][k]));
        }
    }
    sum / n_cell
}

/// `(sin, cos)` of grid orientation `k`, `k pi / ANGLE_BINS`, computed once.
fn grid_rotation(k: i32) -> (f64, f64) {
    static TABLE: std::sync::OnceLock<[(f64, f64); ANGLE_BINS as usize]> =
        std::sync::OnceLock::new();
    let t = TABLE.get_or_init(|| {
        std::array::from_fn(|k| (k as f64 * (std::f64::consts::PI / ANGLE_BINS as f64)).sin_cos())
    });
    t[k.rem_euclid(ANGLE_BINS) as usize]
}

/// One grid of weight `weight`: the barycentric blend of its triangle's three cells.
fn eval_grid(m: &Material, lane: &Lane, grid: Grid, weight: f32, evaluations: &mut u32) -> f64 {
    let (s, c) = grid_rotation(grid.angle);
    let (u, v) = (lane.uv[0], lane.uv[1]);
    // Rotated by -theta: x along the grid's major axis.
    let (x, y) = (c * u + s * v, -s * u + c * v);
    let gx = x * pow2_f64(-(grid.level + grid.aniso));
    let gy = y * pow2_f64(-grid.level);
    // Skew onto the triangle lattice i (1, 0) + j (1/2, sqrt(3)/2).
    let j = gy * (2.0 / 3f64.sqrt());
    let i = gx - 0.5 * j;
    let (bi, bj) = (floor_f64(i), floor_f64(j));
    let (fi, fj) = ((i - bi) as f32, (j - bj) as f32);
    // Cell ids as hash bits: saturating to i64, then wrapping.
    let (ci, cj) = (bi as i64 as u32, bj as i64 as u32);
    let (c1, d1) = (ci.wrapping_add(1), cj.wrapping_add(1));
    let (cells, beta) = if fi + fj < 1.0 {
        ([(ci, cj), (c1, cj), (ci, d1)], [1.0 - fi - fj, fi, fj])
    } else {
        (
            [(c1, d1), (ci, d1), (c1, cj)],
            [fi + fj - 1.0, 1.0 - fi, 1.0 - fj],
        )
    };
    let area = (3f32.sqrt() * 0.5) * pow2_f32(2 * grid.level + grid.aniso);
    let n_cell = (m.density * area).min(MAX_CELL_COUNT);
    let law = CountLaw::with(hit_moments_with(weight * n_cell, lane.p, |p| {
        let l = lane.log_1mp.get();
        if l.is_nan() {
            let l = (-p).ln_1p();
            lane.log_1mp.set(l);
            l
        } else {
            l
        }
    }));
    if law.q <= 0.0 {
        // No hit is possible (a merged or zero-weight grid, or `p = 0`): every gate
        // is 0, each cell adds `b * 0 = +-0`, and adding a zero to the sum (never
        // -0: it starts at +0) changes nothing, so the hashes are skipped.
        *evaluations += 3;
        return 0.0;
    }
    let gh = pcg4d([
        grid.angle as u32,
        grid.aniso as u32,
        grid.level as u32,
        m.seed,
    ]);
    let mut sum = 0.0f64;
    for (&(ci, cj), &b) in cells.iter().zip(&beta) {
        *evaluations += 1;
        if n_cell > 0.0 {
            let cell = [ci, cj];
            sum += (b * eval_cell(lane, [gh[0], gh[1]], cell, &law, n_cell)) as f64;
        }
    }
    sum
}

/// One lane: `(D, level, cells evaluated)`.
fn eval_lane(
    m: &Material,
    uv: [f32; 2],
    dx: [f32; 2],
    dy: [f32; 2],
    h: [f32; 3],
    d: f32,
) -> (f32, f32, u32) {
    let blend = grid_blend(footprint_ellipse(dx, dy));
    let hz = h[2].max(1e-4);
    let slope = |c: f32| {
        let s = c / hz * m.inv_bin;
        if s.is_finite() {
            s.clamp(-1e7, 1e7)
        } else {
            0.0
        }
    };
    let p = if d > 0.0 {
        (m.r_over_d0 * d).min(1.0)
    } else {
        0.0
    };
    let lane = Lane {
        uv: [
            if uv[0].is_finite() { uv[0] as f64 } else { 0.0 },
            if uv[1].is_finite() { uv[1] as f64 } else { 0.0 },
        ],
        bin: [slope(h[0]), slope(h[1])],
        p,
        log_1mp: std::cell::Cell::new(f32::NAN),
        table: normal_table(),
    };
    let mut evaluations = 0;
    let mut sum = 0.0f64;
    for (grid, w) in blend.grids {
        sum += eval_grid(m, &lane, grid, w, &mut evaluations);
    }
    let out = (sum as f32) * m.scale;
    let out = if out.is_finite() && out > 0.0 {
        out
    } else {
        0.0
    };
    (out, blend.level, evaluations)
}

impl DeliotBelcour23Stable {
    /// The smooth NDF the method converges to: Beckmann with the global roughness.
    pub fn smooth_d(params: &GlintParams, h: (F4, F4, F4)) -> F4 {
        let (_, ax, ay) = Material::new(params);
        d_beckmann_aniso(h.0, h.1, h.2, ax, ay)
    }
}

impl GlintNdf for DeliotBelcour23Stable {
    fn evaluate(&self, params: &GlintParams, input: &GlintInput) -> GlintOutput {
        let (m, ax, ay) = Material::new(params);
        let h = input.h;
        let d = d_beckmann_aniso(h.x, h.y, h.z, ax, ay);
        evaluate_quad(&m, input, d, LaneMask::ALL)
    }

    /// `R / D(0)` stays the material's, so `p = R D / D(0)` and `E[D_glint] = smooth`
    /// wherever `p < 1`.
    fn evaluate_with_smooth(
        &self,
        params: &GlintParams,
        input: &GlintInput,
        smooth: F4,
    ) -> GlintOutput {
        let (m, _, _) = Material::new(params);
        let d = smooth.map(|x| if x.is_finite() && x > 0.0 { x } else { 0.0 });
        evaluate_quad(&m, input, d, LaneMask::ALL)
    }

    fn evaluate_lanes(
        &self,
        params: &GlintParams,
        input: &GlintInput,
        smooth: Option<F4>,
        lanes: LaneMask,
    ) -> GlintOutput {
        // The same operations as `evaluate` / `evaluate_with_smooth`.
        let (m, ax, ay) = Material::new(params);
        let d = match smooth {
            None => {
                let h = input.h;
                d_beckmann_aniso(h.x, h.y, h.z, ax, ay)
            }
            Some(s) => s.map(|x| if x.is_finite() && x > 0.0 { x } else { 0.0 }),
        };
        evaluate_quad(&m, input, d, lanes)
    }
}

/// The four lanes with the smooth `D(h)` of each.
fn evaluate_quad(m: &Material, input: &GlintInput, d: F4, lanes: LaneMask) -> GlintOutput {
    let h = input.h;
    let mut out = GlintOutput::default();
    for i in 0..4 {
        if !lanes.contains(i) {
            continue;
        }
        let (v, level, cells) = eval_lane(
            m,
            [input.uv.x.0[i], input.uv.y.0[i]],
            [input.duv_dx.x.0[i], input.duv_dx.y.0[i]],
            [input.duv_dy.x.0[i], input.duv_dy.y.0[i]],
            [h.x.0[i], h.y.0[i], h.z.0[i]],
            d.0[i],
        );
        out.d.0[i] = v;
        out.level.0[i] = level;
        out.cells[i] = cells;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mean and variance of `gated_count(n, p, U, Z)` by quadrature: over `U`, the
    /// flat part of the gate (`U < q - w`) in one evaluation and its ramp by the
    /// midpoint rule; over `Z = Phi^-1(V)` by the midpoint rule in `V`. No sampling
    /// noise.
    fn count_moments(n: f32, p: f32) -> (f64, f64) {
        let (q, _, _) = hit_moments(n, p);
        let w = gate_width(q);
        let (ku, kz) = (200, 4000);
        let mut us: Vec<(f32, f64)> = vec![(0.5 * (q - w), (q - w) as f64)];
        for a in 0..ku {
            let u = q - w + 2.0 * w * (a as f32 + 0.5) / ku as f32;
            us.push((u, 2.0 * w as f64 / ku as f64));
        }
        let (mut s1, mut s2) = (0.0f64, 0.0f64);
        for &(u, wu) in &us {
            for b in 0..kz {
                let z = normal_quantile((b as f32 + 0.5) / kz as f32);
                let c = gated_count(n, p, u, z) as f64;
                s1 += wu * c / kz as f64;
                s2 += wu * c * c / kz as f64;
            }
        }
        (s1, s2 - s1 * s1)
    }

    /// The drawn count has the binomial's mean `n p` and variance `n p (1 - p)`:
    /// the gate is unbiased, the conditional moments exact, the normal deviate has unit
    /// variance (a missing `sqrt(2)` would halve the variance wherever `q ~ 1`).
    #[test]
    fn gated_count_has_binomial_moments() {
        let mut worst_mean = 0.0f64;
        let mut worst_var = 0.0f64;
        for &n in &[1.0f32, 2.0, 5.0, 10.0, 30.0, 100.0, 1000.0, 1e5] {
            for &p in &[1e-3f32, 0.01, 0.05, 0.1, 0.3, 0.5, 0.9] {
                let (m, v) = count_moments(n, p);
                let (em, ev) = ((n * p) as f64, (n * p * (1.0 - p)) as f64);
                let rm = (m - em).abs() / em;
                let rv = (v - ev).abs() / ev;
                worst_mean = worst_mean.max(rm);
                worst_var = worst_var.max(rv);
                assert!(rm < 0.01, "n {n} p {p}: mean {m} vs {em}");
                assert!(rv < 0.04, "n {n} p {p}: var {v} vs {ev}");
            }
        }
        eprintln!("gated_count: worst relative mean bias {worst_mean:.2e}, worst variance error {worst_var:.2e}");
    }

    /// Where the normal branch dominates (`q ~ 1`), the variance is the binomial's to
    /// 1%: the check that catches a normal deviate without its `sqrt(2)`.
    #[test]
    fn gated_count_variance_large_n() {
        for &(n, p) in &[(1000.0f32, 0.05f32), (200.0, 0.3), (1e5, 0.01)] {
            let (m, v) = count_moments(n, p);
            let ev = (n * p * (1.0 - p)) as f64;
            assert!((m / (n * p) as f64 - 1.0).abs() < 1e-3, "mean {m}");
            assert!((v / ev - 1.0).abs() < 0.01, "n {n} p {p}: var {v} vs {ev}");
        }
    }

    #[test]
    fn hit_moments_limits_and_continuity() {
        // N = 1 from both sides.
        let (a, b) = (hit_moments(1.0 - 1e-6, 0.2), hit_moments(1.0, 0.2));
        assert!((a.0 - b.0).abs() < 1e-5 && (a.1 - b.1).abs() < 1e-5 && b.2.abs() < 1e-5);
        // q -> 1: the paper's (1 + (N-1)p, (N-1)p(1-p)).
        let (n, p) = (1e4f32, 0.1f32);
        let (q, m, v) = hit_moments(n, p);
        assert!((q - 1.0).abs() < 1e-6);
        assert!((m - n * p).abs() < 1e-2 * n * p);
        assert!((v - (n - 1.0) * p * (1.0 - p)).abs() < 1e-2 * n * p);
        // Degenerate inputs.
        for (n, p) in [
            (0.0, 0.5),
            (f32::NAN, 0.5),
            (5.0, f32::NAN),
            (5.0, 0.0),
            (-1.0, 0.3),
        ] {
            assert_eq!(hit_moments(n, p), (0.0, 0.0, 0.0));
        }
        let (q, m, v) = hit_moments(MAX_CELL_COUNT, 1.0);
        assert!(q == 1.0 && m.is_finite() && v.is_finite());
    }

    #[test]
    fn ellipse_of_known_footprints() {
        let e = footprint_ellipse([0.01, 0.0], [0.0, 0.01]).unwrap();
        assert!((e.major - 0.01).abs() < 1e-7 && (e.minor - 0.01).abs() < 1e-7);
        let (s, c) = 0.6f32.sin_cos();
        let e = footprint_ellipse([0.04 * c, 0.04 * s], [-0.005 * s, 0.005 * c]).unwrap();
        assert!((e.major - 0.04).abs() < 1e-6 && (e.minor - 0.005).abs() < 1e-6);
        assert!((e.angle - 0.6).abs() < 1e-5, "{}", e.angle);
        assert!(footprint_ellipse([f32::NAN, 0.0], [0.0, 1.0]).is_none());
        let e = footprint_ellipse([1e38, 0.0], [0.0, 3e38]).unwrap();
        assert!(e.major.is_finite() && e.minor.is_finite());
    }

    /// Weights are a partition of unity, and change by at most the step in the
    /// coordinates (the blend is Lipschitz, so continuous).
    #[test]
    fn blend_weights_are_continuous() {
        let weight_of =
            |b: &Blend, g: Grid| -> f32 { b.grids.iter().filter(|x| x.0 == g).map(|x| x.1).sum() };
        let mut prev: Option<Blend> = None;
        let steps = 20_000;
        for i in 0..=steps {
            let t = i as f32 / steps as f32;
            // Sweep size (across 3 levels), anisotropy (1 to 20, past the cap) and angle.
            let minor = 0.001 * 8f32.powf(t);
            let major = minor * 20f32.powf(t);
            let angle = 4.0 * t;
            let b = grid_blend(Some(Ellipse {
                angle,
                major,
                minor,
            }));
            let sum: f32 = b.grids.iter().map(|g| g.1).sum();
            assert!((sum - 1.0).abs() < 1e-5);
            assert!(b.grids.iter().all(|g| (0.0..=1.0 + 1e-6).contains(&g.1)));
            if let Some(p) = prev {
                for g in p.grids.iter().chain(b.grids.iter()) {
                    let dw = (weight_of(&p, g.0) - weight_of(&b, g.0)).abs();
                    assert!(dw < 0.01, "step {i}: grid {:?} jumps by {dw}", g.0);
                }
            }
            prev = Some(b);
        }
        // An isotropic footprint's angle does not matter.
        let a = grid_blend(Some(Ellipse {
            angle: 0.1,
            major: 0.01,
            minor: 0.01,
        }));
        let b = grid_blend(Some(Ellipse {
            angle: 1.3,
            major: 0.01,
            minor: 0.01,
        }));
        for g in a.grids {
            assert!((weight_of(&a, g.0) - weight_of(&b, g.0)).abs() < 1e-6);
        }
    }

    /// The table of normal deviates has mean 0 and variance 1 exactly, and its
    /// quantiles are the normal's.
    #[test]
    fn normal_table_is_standard() {
        let t = normal_table();
        let n = t.len() as f64;
        let m = t.iter().map(|&z| z as f64).sum::<f64>() / n;
        let v = t.iter().map(|&z| z as f64 * z as f64).sum::<f64>() / n - m * m;
        assert!(m.abs() < 1e-6 && (v - 1.0).abs() < 1e-5, "{m} {v}");
        assert!((t[NORMAL_TABLE_SIZE * 975 / 1000] - 1.96).abs() < 0.02);
        assert!(t.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(table_normal(t, 0), t[0]);
        assert_eq!(table_normal(t, u32::MAX), t[NORMAL_TABLE_SIZE - 1]);
    }
}
