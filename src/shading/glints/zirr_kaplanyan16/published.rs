//! The `zirr-kaplanyan16` kernel: Zirr & Kaplanyan 2016 as NVIDIA's example code for
//! the paper computes it (the `glints()` function of Shadertoy ldVGRh and of its
//! isolated shading code), point by point, with the two deviations the parent module
//! states (an integer hash, the normal branch's `sqrt(2)`). The fidelity table, the
//! licence note and what differs from the `-stable` variant are in the parent
//! module's docs ([`super`]); every step below names the row it implements.
//!
//! The footprint, the walk and the hashes' inputs are computed in `f64` (the `+100`
//! texture offset keeps its precision); the cell draws (size, trial count, count and
//! `D`, `super::draws`) in `f32`, as the example computes them. The test oracle
//! (`tests/library/glints_zk16_oracle.rs`), all `f64`, matches it sample by sample
//! within the stated `f32` bounds. The draws are written once over lanes:
//! [`lane_visit`] runs them one cell at a time, the quad evaluation (`super::cells`)
//! batched across the quad's cells, the same operations in the same order, so the
//! same bits; the `ln`, `exp` and `ln_1p` are `super::vmath`'s (IEEE basic operations
//! only, no libm).

use glam::{Vec2, Vec3};
use std::f64::consts::PI;

pub use super::draws::{EXACT_STEPS, NORMAL_ABOVE, P_QUANTUM};
use super::vmath::Real;
use super::{Biscale, MAX_EXPECTED, MIN_COS};
use crate::shading::glints::footprint::{pow2_f64, MAX_LEVEL, MIN_LEVEL};
use crate::shading::glints::random::{pcg4d, pcg4d_soa, unit};
use crate::shading::glints::{GlintInput, GlintParams};
use crate::wide::F4;

/// The method as published, a unit struct: everything it reads is in [`GlintParams`]
/// and [`GlintInput`] (which gives it `dot(l, h)` for the search-area push).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ZirrKaplanyan16;

/// Cells a lane visits at most, both grids together: the isolated shading code's
/// bound (the Shadertoy's is 60). With [`MAX_COLUMNS`] columns of at most two rows
/// a grid, a lane visits at most 72 cells, so 150 never binds; 60 would cut the
/// coarser grid of footprints more anisotropic than about 7.5, whose weight sum
/// would then be 0 (a `0 / 0` in the example).
pub const MAX_ITERATIONS: u32 = 150;
/// Columns along the long axis a grid visits at most (the example's static loop of
/// 18): at anisotropy above about 8.5 the finer grid stops before the footprint's
/// far end (`tests/library/glints_zk16.rs`, `published_columns_stop_at_18`).
pub const MAX_COLUMNS: u32 = 18;
/// Rows across a column (the example's static loop of 4; the band's two rows fit).
pub const MAX_ROWS: u32 = 4;
/// The texture offset added before the grid (the example's "noise coordinate"),
/// which keeps cell indices positive and so decides their multilevel ids.
pub const UV_OFFSET: f64 = 100.0;

/// Hash domains of the three uniforms (the example hashes three integer combinations
/// with one `fract(sin)`; here each has its own stream, with the material seed).
const TAG_CELL: u32 = 0x2c9f_1a03;
const TAG_SIZE: u32 = 0x7d41_e655;
const TAG_COUNT: u32 = 0x51b3_09cf;

/// A uniform in `[0, 1)` (the range of `fract(sin(x))`) of the integer `n`.
#[inline]
fn hash(n: i32, seed: u32, tag: u32) -> f32 {
    unit(pcg4d([n as u32, seed, tag, 0])[0])
}

/// The multilevel id of a cell index: its trailing zero bits removed, so a cell and
/// its first child (index `2i`) share the id, and so the draw.
#[inline]
pub fn multilevel_id(i: i32) -> i32 {
    if i == 0 {
        0
    } else {
        i >> i.trailing_zeros()
    }
}

/// The example's `int(uvi + 0.5)` of an integer-valued `uvi`: `uvi` itself from 0
/// up, one more below (truncation toward 0), folded to 32 bits.
#[inline]
pub(super) fn rounded_index(i: i64) -> i32 {
    (if i < 0 { i + 1 } else { i }) as i32
}

/// The inverse error function, Giles's single-precision polynomial as the example
/// evaluates it, in `f32` (the argument rounded to `f32`).
#[inline]
pub fn erfinv(x: f64) -> f64 {
    super::draws::erfinv(x as f32) as f64
}

/// The count among `n` (real) trials with probability `p` for the uniform `u`:
/// the normal approximation above `N p = 5` (with the `sqrt(2)` of the standard
/// normal quantile, continuous, clamped to `[0, N]`), else [`binomial_interp`];
/// in `f32`, as the kernel draws (the arguments rounded to `f32`).
pub fn approx_binomial(u: f64, n: f64, p: f64) -> f64 {
    super::draws::approx_binomial(u as f32, n as f32, p as f32) as f64
}

/// The example's stable binomial draw: `N` rounded up with `p` scaled by
/// `N / ceil(N)` (the mean kept), `p` bracketed by the powers of 0.9 around it, the
/// two binomials inverted from the same `u` (17 exact steps, then the example's
/// geometric tail), mixed by the fractional part of `log_0.9 p`; in `f32`, as
/// [`approx_binomial`].
pub fn binomial_interp(u: f64, n: f64, p: f64) -> f64 {
    super::draws::binomial_interp(u as f32, n as f32, p as f32, false) as f64
}

/// The grid compression of an anisotropic material, `(min(m_x / m_y, 1),
/// min(m_y / m_x, 1))` of the meso widths `m = sqrt(max(alpha^2 - alpha_m^2, 1e-12))`:
/// the cells, the footprint and the half-vector grid are shrunk along the axis the
/// meso normals spread less (`(1, 1)` for an isotropic material).
pub fn compression(b: &Biscale) -> [f64; 2] {
    let mr = b.alpha_m as f64;
    let meso = |g: f32| ((g as f64) * (g as f64) - mr * mr).max(1e-12).sqrt();
    let (mx, my) = (meso(b.alpha_g[0]), meso(b.alpha_g[1]));
    [(mx / my).min(1.0), (my / mx).min(1.0)]
}

/// What every lane of a material shares: its widths and grid compression.
#[derive(Clone, Copy, Debug)]
pub(super) struct MaterialPlan {
    pub biscale: Biscale,
    pub aniso: [f64; 2],
}

impl MaterialPlan {
    pub fn new(params: &GlintParams) -> MaterialPlan {
        let biscale = Biscale::new(params);
        MaterialPlan {
            biscale,
            aniso: compression(&biscale),
        }
    }
}

/// What a lane's cells share: the material's and the half vector's part.
#[derive(Clone, Copy, Debug)]
pub struct LaneSetup {
    /// The per-cell probability after the search-area push and `min(., 1)`.
    pub pmf: f64,
    /// The grid compression ([`compression`]).
    pub aniso: [f64; 2],
    /// The paraboloid map of `h`, compressed, over `alpha_m + search_cone`.
    pub hg: [f64; 2],
    /// `1 / (pi alpha_m^2)`: a ratio to `D`.
    pub to_d: f64,
}

impl LaneSetup {
    /// The lane's part for the unit half vector `h` (tangent frame, `h.z > MIN_COS`),
    /// `dot(l, h)` (`None`: 1) and the smooth `D_g(h)` given (`None`: the material's
    /// Beckmann).
    pub fn new(params: &GlintParams, h: Vec3, l_dot_h: Option<f32>, smooth: Option<f32>) -> Self {
        Self::of_material(params, &MaterialPlan::new(params), h, l_dot_h, smooth)
    }

    /// [`LaneSetup::new`] with the material's widths computed once.
    #[inline(always)]
    pub(super) fn of_material(
        params: &GlintParams,
        m: &MaterialPlan,
        h: Vec3,
        l_dot_h: Option<f32>,
        smooth: Option<f32>,
    ) -> Self {
        let b = m.biscale;
        let (rx, ry) = (b.alpha_g[0] as f64, b.alpha_g[1] as f64);
        let mr = b.alpha_m as f64;
        let (hx, hy, hz) = (h.x as f64, h.y as f64, h.z as f64);
        // pmf = (mr_x mr_y) / (r_x r_y) exp(-|h.xy / h.z / r|^2) / h.z^4, which is
        // pi alpha_m^2 D_g(h); with a filtered D_g given, pi alpha_m^2 times it.
        let pmf = match smooth {
            None => {
                let (sx, sy) = (hx / hz / rx, hy / hz / ry);
                mr * mr / (rx * ry) * (-(sx * sx + sy * sy)).exp() / (hz * hz * hz * hz)
            }
            Some(d) if d.is_finite() && d > 0.0 => PI * mr * mr * d as f64,
            Some(_) => 0.0,
        };
        // The search-area push toward 1: cone^2 / (4 dot(l, h) h.z), clamped to [0, 1].
        let cone = params.search_cone.max(0.0) as f64;
        let ldh = l_dot_h.map_or(1.0, |x| x as f64);
        let s = cone * cone / (4.0 * ldh * hz);
        let s = if s.is_nan() { 0.0 } else { s.clamp(0.0, 1.0) };
        let pmf = (pmf + (1.0 - pmf) * s).min(1.0);
        let aniso = m.aniso;
        let a = mr + cone;
        let k = 0.75 / (hz + 1.0);
        LaneSetup {
            pmf,
            aniso,
            hg: [hx * k * aniso[0] / a, hy * k * aniso[1] / a],
            to_d: 1.0 / (PI * mr * mr),
        }
    }

    /// The expectation of a cell's `D` without size variation or clamp:
    /// `pmf / (pi alpha_m^2)` (`D_g` where the push is negligible).
    pub fn mean_d(&self) -> f64 {
        self.pmf * self.to_d
    }
}

/// The footprint as the example measures it, compressed: the box, its long axis,
/// the skew correction and the fractional level.
#[derive(Clone, Copy, Debug)]
pub struct PublishedFootprint {
    /// `(uv + 100)` times the compression.
    pub tex: [f64; 2],
    /// The compressed axis-aligned box of the two derivatives.
    pub aacb: [f64; 2],
    /// 0 when u is the long axis (`aacb.x > aacb.y`), else 1.
    pub long_axis: usize,
    /// Short-axis offset per unit along the long axis, compressed.
    pub skew: f64,
    /// `log2` of the isotropic extent (measured before the compression, raised to
    /// the compressed long extent over 16), clamped to `MIN_LEVEL..=MAX_LEVEL`.
    pub level: f64,
    /// Whether there are cells to visit.
    pub valid: bool,
}

fn finite_or_zero(v: Vec2) -> [f64; 2] {
    let f = |x: f32| if x.is_finite() { x as f64 } else { 0.0 };
    [f(v.x), f(v.y)]
}

impl PublishedFootprint {
    /// The footprint of the lane at `uv` with the fine derivatives, compressed by `aniso`.
    #[inline(always)]
    pub fn new(uv: Vec2, duv_dx: Vec2, duv_dy: Vec2, aniso: [f64; 2]) -> Self {
        let (dx, dy) = (finite_or_zero(duv_dx), finite_or_zero(duv_dy));
        let aacb = [
            dx[0].abs().max(dy[0].abs()) * aniso[0],
            dx[1].abs().max(dy[1].abs()) * aniso[1],
        ];
        let la = if aacb[0] > aacb[1] { 0 } else { 1 };
        let sa = 1 - la;
        let det = (dx[0] * dy[1] - dy[0] * dx[1]).abs();
        // The pixel steps per uv unit are the columns of inverse(J), here times det
        // (which cancels): column u is (dy.y, -dx.y), column v (-dy.x, dx.x).
        let col = |axis: usize| {
            if axis == 0 {
                [dy[1], -dx[1]]
            } else {
                [-dy[0], dx[0]]
            }
        };
        let (cl, cs) = (col(la), col(sa));
        let pick = if cs[0].abs() > cs[1].abs() { 0 } else { 1 };
        let skew = -cl[pick] / cs[pick] * (aniso[sa] / aniso[la]);
        let skew = if skew.is_finite() { skew } else { 0.0 };
        // The extent across: |det| over the long axis's larger derivative component
        // (uncompressed), at least the compressed long extent over 16.
        let long = dx[la].abs().max(dy[la].abs());
        let across = if long > 0.0 { det / long } else { 0.0 };
        let min_w = pow2_f64(MIN_LEVEL);
        let iso = across.max(aacb[la] / 16.0).max(min_w);
        let raw = iso.log2();
        let tex = [
            (uv.x as f64 + UV_OFFSET) * aniso[0],
            (uv.y as f64 + UV_OFFSET) * aniso[1],
        ];
        let valid = uv.is_finite() && raw.is_finite() && raw < MAX_LEVEL as f64;
        PublishedFootprint {
            tex,
            aacb,
            long_axis: la,
            skew,
            level: raw.clamp(MIN_LEVEL as f64, MAX_LEVEL as f64),
            valid,
        }
    }
}

/// One visited cell and its draw, for the tests, the oracle and the debug views.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellSample {
    /// Grid level (cells `2^level` compressed uv units wide) and the cell's integer
    /// coordinates in the offset, compressed grid.
    pub level: i32,
    /// Cell column in the offset, compressed grid.
    pub ix: i64,
    /// Cell row.
    pub iy: i64,
    /// The multilevel ids the seeds are built from.
    pub id: [i32; 2],
    /// The cone (half-vector bin) index.
    pub cone: [i32; 2],
    /// The grid's blend weight and the cell's coverage weight within its grid.
    pub grid_weight: f64,
    /// The cell's coverage weight within its grid.
    pub coverage: f64,
    /// The size factor `mls`, the expected count `eN` (times `mls`), the trial count
    /// `sN`, the probability, the count and the cell's `D`.
    pub size: f64,
    /// The expected count `eN` (times the size factor).
    pub expected: f64,
    /// The trial count `sN`.
    pub trials: f64,
    /// The per-cell probability.
    pub p: f64,
    /// The drawn count.
    pub count: f64,
    /// The cell's `D`.
    pub d: f64,
}

/// What a lane's walk needs: its shared part, its footprint and the grid constants.
pub(super) struct LanePlan {
    pub setup: LaneSetup,
    pub fp: PublishedFootprint,
    pub level: f32,
    pub seed: u32,
    pub density: f64,
    pub variation: f64,
    /// `dynamicRange pmf`: the bound of `count / expected`.
    pub clamp: f64,
}

/// The lane's plan, or its result where it visits no cell (`D`, 0 cells, level).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn lane_plan(
    params: &GlintParams,
    material: &MaterialPlan,
    uv: Vec2,
    duv_dx: Vec2,
    duv_dy: Vec2,
    h: Vec3,
    l_dot_h: Option<f32>,
    smooth: Option<f32>,
) -> Result<LanePlan, (f32, u32, f32)> {
    let fp = PublishedFootprint::new(uv, duv_dx, duv_dy, material.aniso);
    let level = fp.level as f32;
    if !h.is_finite() || h.z <= MIN_COS {
        return Err((0.0, 0, level));
    }
    let h = h.normalize();
    let setup = LaneSetup::of_material(params, material, h, l_dot_h, smooth);
    if !fp.valid {
        return Err((finite(setup.mean_d()), 0, level));
    }
    Ok(LanePlan {
        setup,
        fp,
        level,
        seed: params.seed,
        density: params.density.max(0.0) as f64,
        variation: params.size_variation as f64,
        clamp: params.dynamic_range.max(0.0) as f64 * setup.pmf,
    })
}

/// A cell's hashed part: its ids, its cone index and the uniforms of its size and
/// its count.
#[derive(Clone, Copy, Debug)]
pub(super) struct CellUniforms {
    pub level: i32,
    pub ix: i64,
    pub iy: i64,
    pub id: [i32; 2],
    pub cone: [i32; 2],
    pub var_u: f32,
    pub u: f32,
}

/// The ids, the three hashes and the cone of cell `(ix, iy)` at `level`.
#[inline(always)]
fn cell_uniforms<R: Real>(
    setup: &LaneSetup,
    seed: u32,
    level: i32,
    ix: i64,
    iy: i64,
) -> CellUniforms {
    let id = [
        multilevel_id(rounded_index(ix)),
        multilevel_id(rounded_index(iy)),
    ];
    let n = id[0].wrapping_add(id[1].wrapping_mul(1549));
    let r = pcg4d([n as u32, seed, TAG_CELL, 0]);
    let u2 = [unit(r[0]) as f64, unit(r[1]) as f64];
    let cone = [
        (R::floor1(setup.hg[0] + u2[0]) + 533.0 * u2[0]) as i32,
        (R::floor1(setup.hg[1] + u2[1]) + 533.0 * u2[1]) as i32,
    ];
    let vn = id[0]
        .wrapping_add(id[1].wrapping_mul(763))
        .wrapping_add(cone[0])
        .wrapping_add(cone[1].wrapping_mul(577));
    CellUniforms {
        level,
        ix,
        iy,
        id,
        cone,
        var_u: hash(vn, seed, TAG_SIZE),
        u: hash(
            cone[0].wrapping_add(cone[1].wrapping_mul(697)),
            seed,
            TAG_COUNT,
        ),
    }
}

/// [`multilevel_id`] without a branch or a bit scan (AVX2 has neither in vector
/// form): the lowest set bit `i & -i`, its index from the exponent of its exact `f32`
/// conversion, an arithmetic shift by it (0 stays 0: any shift of 0 is 0).
#[inline(always)]
fn multilevel_id_branchless(i: i32) -> i32 {
    let low = i & i.wrapping_neg();
    let tz = (((low as f32).to_bits() >> 23) & 0xff) as i32 - 127;
    i.wrapping_shr(tz as u32)
}

/// `x as i32` (truncation toward 0, saturating, NaN to 0) in operations that
/// vectorise: the clamp into the `i32` range by ordered compares (a NaN goes to the
/// lower bound), an unchecked truncation, then the NaN lanes set to 0. Rust's `as`
/// is compiled lane by lane with a branch for the NaN test in a loop over lanes.
#[inline(always)]
fn saturating_i32(x: f64) -> i32 {
    const LO: f64 = i32::MIN as f64;
    const HI: f64 = i32::MAX as f64;
    let c = if x > LO { x } else { LO };
    let c = if c < HI { c } else { HI };
    // SAFETY: `c` is finite and within `[i32::MIN, i32::MAX]`, whose truncation fits.
    let t = unsafe { c.to_int_unchecked::<i32>() };
    if x.is_nan() {
        0
    } else {
        t
    }
}

/// [`cell_uniforms`]'s `var_u` and `u` of `N` cells at once (structure of arrays:
/// the rounded indices of [`rounded_index`], each cell's lane `hg`), the same
/// integer and `f64` operations lane by lane, so the same bits; written as loops over
/// the lanes for the compiler to keep in SIMD registers. The uniforms are `f32`
/// (24 bits: exact).
#[inline(always)]
pub(super) fn uniforms_soa<const N: usize>(
    seed: u32,
    rx: &[i32; N],
    ry: &[i32; N],
    hg0: &[f64; N],
    hg1: &[f64; N],
) -> ([f32; N], [f32; N]) {
    let id0: [i32; N] = std::array::from_fn(|l| multilevel_id_branchless(rx[l]));
    let id1: [i32; N] = std::array::from_fn(|l| multilevel_id_branchless(ry[l]));
    let n: [u32; N] =
        std::array::from_fn(|l| id0[l].wrapping_add(id1[l].wrapping_mul(1549)) as u32);
    let r = pcg4d_soa([n, [seed; N], [TAG_CELL; N], [0; N]]);
    let unit64 = |h: u32| (h >> 8) as i32 as f64 * (1.0 / 16_777_216.0);
    let cone0: [i32; N] = std::array::from_fn(|l| {
        let u = unit64(r[0][l]);
        saturating_i32((hg0[l] + u).floor() + 533.0 * u)
    });
    let cone1: [i32; N] = std::array::from_fn(|l| {
        let u = unit64(r[1][l]);
        saturating_i32((hg1[l] + u).floor() + 533.0 * u)
    });
    let vn: [u32; N] = std::array::from_fn(|l| {
        id0[l]
            .wrapping_add(id1[l].wrapping_mul(763))
            .wrapping_add(cone0[l])
            .wrapping_add(cone1[l].wrapping_mul(577)) as u32
    });
    let cn: [u32; N] =
        std::array::from_fn(|l| cone0[l].wrapping_add(cone1[l].wrapping_mul(697)) as u32);
    let size = pcg4d_soa([vn, [seed; N], [TAG_SIZE; N], [0; N]]);
    let count = pcg4d_soa([cn, [seed; N], [TAG_COUNT; N], [0; N]]);
    (
        std::array::from_fn(|l| unit(size[0][l])),
        std::array::from_fn(|l| unit(count[0][l])),
    )
}

/// Walks the lane's cells in the example's order (finer grid first, columns along
/// the long axis, rows across), calling `cell(grid, grid_weight, expected0, coverage,
/// uniforms)` on each; returns the cells visited.
#[inline(always)]
pub(super) fn walk<R: Real>(
    plan: &LanePlan,
    mut cell: impl FnMut(usize, f64, f64, f64, CellUniforms),
) -> u32 {
    walk_cells::<R>(plan, |g, gw, expected0, coverage, mip, ix, iy| {
        let u = cell_uniforms::<R>(&plan.setup, plan.seed, mip, ix, iy);
        cell(g, gw, expected0, coverage, u);
    })
}

/// [`walk`] without the hashes: `cell(grid, grid_weight, expected0, coverage, level,
/// ix, iy)` on each cell, for the batched quad evaluation, which hashes the cells of
/// a quad together ([`uniforms_soa`]).
#[inline(always)]
pub(super) fn walk_cells<R: Real>(
    plan: &LanePlan,
    mut cell: impl FnMut(usize, f64, f64, f64, i32, i64, i64),
) -> u32 {
    let fp = &plan.fp;
    let (la, sa) = (fp.long_axis, 1 - fp.long_axis);
    let uvb = [fp.tex[0] - 0.5 * fp.aacb[0], fp.tex[1] - 0.5 * fp.aacb[1]];
    let uve = [fp.tex[0] + 0.5 * fp.aacb[0], fp.tex[1] + 0.5 * fp.aacb[1]];
    let lower = R::floor1(fp.level);
    let mut iter = 0u32;
    for g in 0..2 {
        let mip = lower as i32 + g as i32;
        let grid_weight = 1.0 - (mip as f64 - fp.level).abs();
        if grid_weight <= 0.0 {
            continue;
        }
        let size = pow2_f64(mip);
        let inv = pow2_f64(-mip);
        // The plateau of the coverage along the long axis, at least the centre.
        let bg = (uvb[la] + 0.5 * size).min(fp.tex[la]);
        let eg = (uve[la] - 0.5 * size).max(fp.tex[la]);
        let first = R::floor1(bg * inv);
        let expected0 = (plan.density * size * size).min(MAX_EXPECTED as f64);
        let mut column = 0u32;
        while column < MAX_COLUMNS && iter < MAX_ITERATIONS {
            // March while the column's offset is under the plateau's end plus a cell.
            let inside = (column as f64) * size < eg + size - first * size;
            if !inside {
                break;
            }
            let il = first + column as f64;
            let x = il * size;
            // The band's centre across at this column (skew correction).
            let c = fp.tex[sa] + fp.skew * (x - fp.tex[la]);
            let wl = (1.0 - ((bg - x) * inv).max(0.0)).max(0.0)
                * (1.0 - ((x - eg) * inv).max(0.0)).max(0.0);
            let mut is = R::floor1(c * inv);
            let mut row = 0u32;
            while row < MAX_ROWS && iter < MAX_ITERATIONS && is * size < c + size {
                let y = is * size;
                let ws = (1.0 - ((c - y) * inv).max(0.0)).max(0.0)
                    * (1.0 - ((y - c) * inv).max(0.0)).max(0.0);
                let coverage = wl * ws;
                let (ix, iy) = if la == 0 {
                    (il as i64, is as i64)
                } else {
                    (is as i64, il as i64)
                };
                cell(g, grid_weight, expected0, coverage, mip, ix, iy);
                iter += 1;
                row += 1;
                is += 1.0;
            }
            column += 1;
        }
    }
    iter
}

/// A lane's `D` from its two grids' sums: each grid's coverage-weighted mean, blended
/// by the grid weights (a grid without weight, where the example divides 0 by 0,
/// adds nothing).
#[inline(always)]
pub(super) fn lane_d(reflection: [f64; 2], weight: [f64; 2], grid_weight: [f64; 2]) -> f32 {
    let mut col = 0.0f64;
    for g in 0..2 {
        if weight[g] > 0.0 {
            col += grid_weight[g] * (reflection[g] / weight[g]);
        }
    }
    finite(col)
}

#[allow(clippy::too_many_arguments)]
/// One lane's `D`, cells visited and fractional level, calling `visit` on every cell
/// in the example's order (finer grid first, columns along the long axis, rows
/// across). The draws are those of the quad evaluation's batches, one lane at a time
/// (the same bits).
pub fn lane_visit(
    params: &GlintParams,
    uv: Vec2,
    duv_dx: Vec2,
    duv_dy: Vec2,
    h: Vec3,
    l_dot_h: Option<f32>,
    smooth: Option<f32>,
    mut visit: impl FnMut(&CellSample),
) -> (f32, u32, f32) {
    let material = MaterialPlan::new(params);
    let plan = match lane_plan(params, &material, uv, duv_dx, duv_dy, h, l_dot_h, smooth) {
        Ok(p) => p,
        Err(r) => return r,
    };
    let (mut reflection, mut weight, mut gws) = ([0.0f64; 2], [0.0f64; 2], [0.0f64; 2]);
    let iter = walk::<f32>(&plan, |g, grid_weight, expected0, coverage, c| {
        let s = cell(&plan, expected0, &c);
        let s = CellSample {
            grid_weight,
            coverage,
            ..s
        };
        visit(&s);
        reflection[g] += coverage * s.d;
        weight[g] += coverage;
        gws[g] = grid_weight;
    });
    (lane_d(reflection, weight, gws), iter, plan.level)
}

fn finite(x: f64) -> f32 {
    let x = x as f32;
    if x.is_finite() {
        x
    } else {
        0.0
    }
}

/// One cell's draw: ids, cone, size, counts and `D` (weights left 0).
#[inline]
fn cell(plan: &LanePlan, expected0: f64, c: &CellUniforms) -> CellSample {
    let s = super::draws::draw(
        c.var_u,
        c.u,
        expected0 as f32,
        plan.setup.pmf as f32,
        plan.clamp as f32,
        plan.setup.to_d as f32,
        plan.variation as f32,
    );
    CellSample {
        level: c.level,
        ix: c.ix,
        iy: c.iy,
        id: c.id,
        cone: c.cone,
        grid_weight: 0.0,
        coverage: 0.0,
        size: s.size as f64,
        expected: s.expected as f64,
        trials: s.trials as f64,
        p: plan.setup.pmf as f32 as f64,
        count: s.count as f64,
        d: s.d as f64,
    }
}

/// One lane: the glint NDF, the cells visited and the fractional level.
pub fn evaluate_lane(
    params: &GlintParams,
    uv: Vec2,
    duv_dx: Vec2,
    duv_dy: Vec2,
    h: Vec3,
    l_dot_h: Option<f32>,
) -> (f32, u32, f32) {
    lane_visit(params, uv, duv_dx, duv_dy, h, l_dot_h, None, |_| {})
}

/// Every cell lane `l` of `input` visits, with its draw.
pub fn lane_cells(
    params: &GlintParams,
    input: &GlintInput,
    smooth: Option<F4>,
    l: usize,
) -> Vec<CellSample> {
    let mut v = Vec::new();
    lane_visit(
        params,
        input.uv.lane(l),
        input.duv_dx.lane(l),
        input.duv_dy.lane(l),
        input.h.lane(l),
        input.l_dot_h.map(|x| x.0[l]),
        smooth.map(|s| s.0[l]),
        |c| v.push(*c),
    );
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn branchless_multilevel_ids_equal_the_bit_scan() {
        let mut edge = vec![
            0,
            1,
            -1,
            2,
            -2,
            3,
            i32::MIN,
            i32::MAX,
            i32::MIN + 1,
            1 << 30,
        ];
        edge.extend((0..31).flat_map(|k| [1i32 << k, -(1i32 << k), 3 << k.min(29)]));
        let mut x = 0x9e37_79b9u32;
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            edge.push(x as i32);
        }
        for i in edge {
            assert_eq!(multilevel_id_branchless(i), multilevel_id(i), "{i}");
        }
    }

    #[test]
    fn the_vectorisable_cast_equals_as() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut v = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            -1.0,
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
        ];
        for k in [i32::MIN as f64, i32::MAX as f64] {
            v.extend([
                k,
                k - 0.5,
                k + 0.5,
                k - 1.0,
                k + 1.0,
                k.next_up(),
                k.next_down(),
            ]);
        }
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let f = f64::from_bits(x);
            v.push(f);
            v.push((x >> 11) as f64 / (1u64 << 53) as f64 * 6e9 - 3e9);
        }
        for f in v {
            assert_eq!(saturating_i32(f), f as i32, "{f:e}");
        }
    }

    #[test]
    fn batched_uniforms_equal_the_cell_uniforms() {
        let mut x = 0x1234_5678u64;
        let mut next = || {
            x = x
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            x >> 11
        };
        let specials = [0.0, -0.0, 1e300, -1e300, 3e9, -3e9, f64::NAN, f64::INFINITY];
        for round in 0..4000 {
            let mut rx = [0i32; 8];
            let mut ry = [0i32; 8];
            let mut hg0 = [0.0f64; 8];
            let mut hg1 = [0.0f64; 8];
            let mut cells = Vec::new();
            for l in 0..8 {
                let ix = (next() as i64 % 1_000_000) - 100_000;
                let iy = if round % 5 == 0 {
                    ix << 3
                } else {
                    (next() as i64 % 4_000_000) - 10
                };
                let h = |v: u64| {
                    if v % 17 == 0 {
                        specials[(v / 17) as usize % specials.len()]
                    } else {
                        (v as f64 / (1u64 << 53) as f64 - 0.5) * 40.0
                    }
                };
                let (a, b) = (h(next()), h(next()));
                rx[l] = rounded_index(ix);
                ry[l] = rounded_index(iy);
                hg0[l] = a;
                hg1[l] = b;
                cells.push((ix, iy, a, b));
            }
            let seed = next() as u32;
            let (var_u, u) = uniforms_soa(seed, &rx, &ry, &hg0, &hg1);
            for (l, &(ix, iy, a, b)) in cells.iter().enumerate() {
                let setup = LaneSetup {
                    pmf: 0.5,
                    aniso: [1.0, 1.0],
                    hg: [a, b],
                    to_d: 1.0,
                };
                let c = cell_uniforms::<f32>(&setup, seed, 0, ix, iy);
                assert_eq!(
                    (c.var_u.to_bits(), c.u.to_bits()),
                    (var_u[l].to_bits(), u[l].to_bits()),
                    "cell ({ix}, {iy}), hg ({a}, {b})"
                );
            }
        }
    }
}
