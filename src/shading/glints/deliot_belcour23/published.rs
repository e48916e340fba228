//! The authors' kernel ([`DeliotBelcour23`]): see the parent module's documentation,
//! "The published kernel", for each step and where it departs from the shader.

use super::super::footprint::{floor_f32, floor_f64, pow2_f32, pow2_f64};
use super::super::random::{normal_quantile, open_unit, pcg4d, pcg4d_x4, unit};
use super::super::{GlintInput, GlintNdf, GlintOutput, GlintParams};
use crate::shading::brdf::d_beckmann_aniso;
use crate::wide::{LaneMask, F4};

/// The authors' screen-space scale (their demo's default): the grid level is
/// `log2(minor half-axis * scale / 2)`.
pub const SCREEN_SPACE_SCALE: f32 = 1.5;
/// Standard deviation of the per-cell log density (the authors' default).
pub const DENSITY_RANDOMIZATION: f32 = 2.0;
/// Side of the authors' noise texture in slope bins: a cell's random slope offset is
/// a uniform times this.
pub const SLOPE_OFFSET_RANGE: f32 = 64.0;
/// The log density is clamped to `[0, 50]`, as the authors do.
pub const MAX_LOG_DENSITY: f32 = 50.0;
/// Largest footprint anisotropy followed (the shader has no cap; this keeps the angle
/// bins countable, `4 * 2^16` over a half turn).
pub const MAX_RATIO: f64 = 65536.0;
/// The level is clamped to `-LEVEL_RANGE..=LEVEL_RANGE` (so `2^level` stays finite).
pub const LEVEL_RANGE: f32 = 24.0;
/// The shader's divisor in the eigenvalue discriminant, `T^2 / 3.99999 - det`, which
/// keeps the major axis defined for an axis-aligned footprint.
pub const DISCRIMINANT_DIVISOR: f64 = 3.99999;

/// Deliot & Belcour 2023 as the authors' shader draws it (the plain method name).
#[derive(Clone, Copy, Debug, Default)]
pub struct DeliotBelcour23;

/// The footprint ellipse as the authors' shader measures it: half-axis lengths and the
/// angle of the major axis from the v axis, in `[0, pi]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AuthorsEllipse {
    /// Major half-axis, uv units.
    pub major: f64,
    /// Minor half-axis, uv units.
    pub minor: f64,
    /// Angle of the major axis from the v axis, in `[0, pi]`.
    pub theta: f64,
}

/// The ellipse from the eigenvalues of `(J J^T)^-1`, `J = [dx | dy]`, with the shader's
/// discriminant divisor; `None` for a non-finite, zero or degenerate footprint (where
/// the shader's value is NaN).
pub fn authors_ellipse(dx: [f32; 2], dy: [f32; 2]) -> Option<AuthorsEllipse> {
    let v = [dx[0], dx[1], dy[0], dy[1]].map(|x| x as f64);
    if !v.iter().all(|x| x.is_finite()) {
        return None;
    }
    let s = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    if s == 0.0 {
        return None;
    }
    let [a, b, c, d] = v.map(|x| x / s);
    // G = J J^T; (J J^T)^-1 = adj(G) / det(G), whose eigenvalues are those of adj(G)
    // divided by det(G): work with adj(G) (trace gxx + gyy, determinant det(G)).
    let (gxx, gyy, gxy) = (a * a + c * c, b * b + d * d, a * b + c * d);
    let det = (a * d - b * c) * (a * d - b * c);
    let t = gxx + gyy;
    let sq = (t * t / DISCRIMINANT_DIVISOR - det).abs().sqrt();
    let (l1, l2) = (0.5 * t - sq, 0.5 * t + sq);
    if !(det > 0.0 && l1 > 0.0 && l2 > 0.0) {
        return None;
    }
    // Eigenvector of the smaller eigenvalue: (l1 - adj_11, adj_10) = (l1 - gxx, -gxy).
    let theta = (gxx - l1).atan2(-gxy);
    let e = AuthorsEllipse {
        major: s * (det / l1).sqrt(),
        minor: s * (det / l2).sqrt(),
        theta,
    };
    (e.major.is_finite() && e.minor > 0.0 && e.theta.is_finite()).then_some(e)
}

/// One of the four blended grids: level, `log2` of its anisotropy ratio, its angle as
/// `index * pi / bins`, and its weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AuthorsGrid {
    /// Level: cells `2^level` uv units wide.
    pub level: i32,
    /// `log2` of the anisotropy ratio.
    pub ratio_log2: i32,
    /// Angle bin index.
    pub angle_index: i64,
    /// Angle bins over `[0, pi)` at this ratio.
    pub angle_bins: i64,
    /// Blend weight.
    pub weight: f32,
}

impl AuthorsGrid {
    /// The grid's rotation in radians, in `[0, pi)`.
    pub fn angle(&self) -> f64 {
        self.angle_index as f64 * (std::f64::consts::PI / self.angle_bins as f64)
    }
}

/// The blend of a footprint: the fractional level `log2(minor * scale / 2)` and the
/// four grids of the tetrahedron of (angle, ratio, level) it falls in.
#[derive(Clone, Copy, Debug)]
pub struct AuthorsBlend {
    /// The fractional level.
    pub level: f32,
    /// The four grids with their weights.
    pub grids: [AuthorsGrid; 4],
}

/// The tetrahedron's vertices in the unit cube of (angle lerp, ratio lerp, level
/// lerp): angle `0`, `1/2` or `1` (the half-bin vertex exists on the finer ratio's
/// face only), following the authors' three prisms (two in the isotropic centre case),
/// each cut into three tetrahedra.
pub fn authors_tetrahedron(centre: bool, t: f32, r: f32, l: f32) -> [[f32; 3]; 4] {
    let rm = |s: f32, a: f32, b: f32| (s - a) / (b - a);
    if centre {
        let (a, b, c) = ([0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [1.0, 1.0, 0.0]);
        let (d, e, f) = ([0.0, 1.0, 1.0], [0.0, 0.0, 1.0], [1.0, 1.0, 1.0]);
        if l > 1.0 - r {
            if rm(l, 1.0 - r, 1.0) > t {
                [a, e, d, f]
            } else {
                [f, e, c, a]
            }
        } else {
            [b, a, c, e]
        }
    } else {
        let (a, b, c, d, e) = (
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0],
            [0.5, 1.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
        );
        let (f, g, h, i, j) = (
            [0.0, 1.0, 1.0],
            [0.0, 0.0, 1.0],
            [0.5, 1.0, 1.0],
            [1.0, 0.0, 1.0],
            [1.0, 1.0, 1.0],
        );
        if t < 0.5 && 2.0 * t < r {
            if l > 1.0 - r {
                if rm(l, 1.0 - r, 1.0) > rm(2.0 * t, 0.0, r) {
                    [a, f, h, g]
                } else {
                    [c, a, h, g]
                }
            } else {
                [b, a, c, g]
            }
        } else if 1.0 - 2.0 * (t - 0.5) > r {
            if l < 1.0 - r {
                if rm(l, 0.0, 1.0 - r) > rm(t, 0.5 - 0.5 * (1.0 - r), 0.5 + 0.5 * (1.0 - r)) {
                    [b, g, i, c]
                } else {
                    [d, b, c, i]
                }
            } else {
                [c, g, h, i]
            }
        } else if l > 1.0 - r {
            if rm(l, 1.0 - r, 1.0) > rm(2.0 * (t - 0.5), 1.0 - r, 1.0) {
                [c, j, h, i]
            } else {
                [e, i, c, j]
            }
        } else {
            [d, e, c, i]
        }
    }
}

/// Barycentric coordinates of `p` in the tetrahedron `v` (Cramer's rule, `f64`).
fn barycentric(p: [f32; 3], v: [[f32; 3]; 4]) -> [f32; 4] {
    let d = |k: usize| -> [f64; 3] { std::array::from_fn(|c| (v[k][c] - v[3][c]) as f64) };
    let (a, b, c) = (d(0), d(1), d(2));
    let q: [f64; 3] = std::array::from_fn(|k| p[k] as f64 - v[3][k] as f64);
    let det3 = |x: [f64; 3], y: [f64; 3], z: [f64; 3]| {
        x[0] * (y[1] * z[2] - y[2] * z[1]) - y[0] * (x[1] * z[2] - x[2] * z[1])
            + z[0] * (x[1] * y[2] - x[2] * y[1])
    };
    let det = det3(a, b, c);
    let w0 = det3(q, b, c) / det;
    let w1 = det3(a, q, c) / det;
    let w2 = det3(a, b, q) / det;
    [w0 as f32, w1 as f32, w2 as f32, (1.0 - w0 - w1 - w2) as f32]
}

/// The authors' blend of a footprint: level `trunc` and fraction `fract` of
/// `log2(minor * scale / 2)`, ratio octave and its linear fraction, angle bins of
/// `pi / (4 max(ratio, 2))`, and the tetrahedron's barycentric weights. `None` where
/// [`authors_ellipse`] is.
pub fn authors_blend(dx: [f32; 2], dy: [f32; 2]) -> Option<AuthorsBlend> {
    let e = authors_ellipse(dx, dy)?;
    let lod = ((e.minor * (0.5 * SCREEN_SPACE_SCALE as f64)).log2() as f32)
        .clamp(-LEVEL_RANGE, LEVEL_RANGE);
    // The shader truncates towards zero for the level but takes `frac` (x - floor x)
    // for the blend fraction.
    let lod0 = lod.trunc() as i32;
    let lod_lerp = lod - floor_f32(lod);
    let ratio = (e.major / e.minor).clamp(1.0, MAX_RATIO);
    let e0 = (ratio.log2().floor() as i32).clamp(0, MAX_RATIO.log2() as i32);
    let r0 = pow2_f64(e0);
    let ratio_lerp = ((ratio - r0) / r0).clamp(0.0, 1.0) as f32;
    let bins0 = 4 * (r0 as i64).max(2);
    let half_step = std::f64::consts::PI / bins0 as f64;
    let k0 = floor_f64(e.theta / half_step);
    let theta_lerp = ((e.theta / half_step - k0) as f32).clamp(0.0, 1.0);
    let k0 = k0 as i64;
    let centre = e0 == 0;
    let tet = authors_tetrahedron(centre, theta_lerp, ratio_lerp, lod_lerp);
    let t_bary = if centre {
        theta_lerp * ratio_lerp
    } else {
        theta_lerp
    };
    let w = barycentric([t_bary, ratio_lerp, lod_lerp], tet);
    let grids = std::array::from_fn(|k| {
        let [x, y, z] = tet[k];
        let (y, z) = (y as i32, z as i32);
        let ratio_log2 = e0 + y;
        let bins = 4 * (pow2_f64(ratio_log2) as i64).max(2);
        let (angle_index, angle_bins) = if centre && y == 0 {
            (0, bins)
        } else {
            // Angle k0 * half_step + x * half_step in units of pi / bins.
            let f = bins / bins0;
            let slot = (2.0 * x) as i64;
            ((k0 * f + slot * f / 2).rem_euclid(bins), bins)
        };
        AuthorsGrid {
            level: lod0 + z,
            ratio_log2,
            angle_index,
            angle_bins,
            weight: w[k],
        }
    });
    Some(AuthorsBlend { level: lod, grids })
}

/// The authors' count in one slope-bin corner: the gate on "at least one hit" with
/// probability `q`, smoothed over `w` around it, times `1 + clamp(floor(mean + sd z),
/// 0, n)`, with `mean = (n - 1) p`, `sd^2 = (n - 1) p (1 - p)` (NaN for `n < 1`,
/// clamped to 0 as the shader's `max` then `min` do).
#[inline]
pub fn authors_count(q: f32, w: f32, mean: f32, sd: f32, n: f32, u: f32, z: f32) -> f32 {
    let gate = if w > 1e-7 {
        ((q + w - u) / (2.0 * w)).clamp(0.0, 1.0)
    } else if u < q {
        1.0
    } else {
        0.0
    };
    gate * (1.0 + floor_f32(z * sd + mean).max(0.0).min(n))
}

/// `(q, w, mean, sd)` of the authors' count law for `n` microfacets of hit
/// probability `p`: `q = 1 - (1 - p)^n`, the smoothing half-width
/// `w = 0.1 clamp(10 q, 0, 1) clamp(10 (1 - q), 0, 1)`.
#[inline]
pub fn authors_law(n: f32, p: f32) -> (f32, f32, f32, f32) {
    let q = if n > 0.0 && p > 0.0 {
        (-(n * (-p).ln_1p()).exp_m1()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let w = 0.1 * (10.0 * q).clamp(0.0, 1.0) * (10.0 * (1.0 - q)).clamp(0.0, 1.0);
    let mean = (n - 1.0) * p;
    let sd = ((n - 1.0) * p * (1.0 - p)).sqrt();
    (q, w, mean, sd)
}

/// Per-material constants.
struct Material {
    /// `ln(density)`, or `None` without microfacets.
    log_density: Option<f32>,
    /// The authors' microfacet roughness `R`: the hit probability's factor and the
    /// slope bin width.
    r: f32,
    d0: f32,
    seed: u32,
}

impl Material {
    fn new(params: &GlintParams) -> (Material, F4, F4) {
        let [ax, ay] = params
            .anisotropic_roughness
            .unwrap_or([params.roughness, params.roughness]);
        let (ax, ay) = (F4::splat(ax), F4::splat(ay));
        let d0 = d_beckmann_aniso(F4::ZERO, F4::ZERO, F4::ONE, ax, ay).0[0];
        let r = if params.micro_roughness > 1e-3 {
            params.micro_roughness.min(1.0)
        } else {
            1e-3
        };
        let log_density = (params.density > 0.0).then(|| params.density.min(1e30).ln());
        let m = Material {
            log_density,
            r,
            d0: if d0.is_finite() && d0 > 0.0 { d0 } else { 0.0 },
            seed: params.seed,
        };
        (m, ax, ay)
    }
}

/// One grid: the barycentric blend of its triangle's three cells.
fn eval_grid(
    m: &Material,
    log_density: f32,
    uv: [f64; 2],
    slope: [f32; 2],
    p: f32,
    g: &AuthorsGrid,
) -> f32 {
    let (s, c) = g.angle().sin_cos();
    let (x, y) = (c * uv[0] + s * uv[1], -s * uv[0] + c * uv[1]);
    let ratio = pow2_f64(g.ratio_log2);
    let gx = x / pow2_f64(g.level);
    let gy = y / (pow2_f64(g.level) * ratio);
    // The skewed (triangular) grid.
    let sx = gx - gy * (1.0 / 3f64.sqrt());
    let sy = gy * (2.0 / 3f64.sqrt());
    let (bx, by) = (floor_f64(sx), floor_f64(sy));
    let (fx, fy) = ((sx - bx) as f32, (sy - by) as f32);
    let fz = 1.0 - fx - fy;
    let (ci, cj) = (bx as i64 as u32, by as i64 as u32);
    let (c1, d1) = (ci.wrapping_add(1), cj.wrapping_add(1));
    let (cells, bary) = if fz > 0.0 {
        ([(ci, cj), (ci, d1), (c1, cj)], [fz, fy, fx])
    } else {
        ([(c1, d1), (c1, cj), (ci, d1)], [-fz, 1.0 - fy, 1.0 - fx])
    };
    let area = ratio as f32 * pow2_f32(2 * g.level);
    let gh = pcg4d([
        g.level as u32,
        g.ratio_log2 as u32,
        g.angle_index as u32,
        m.seed,
    ]);
    let mut sum = 0.0f32;
    for (&(ci, cj), &b) in cells.iter().zip(&bary) {
        let ch = pcg4d([ci, cj, gh[0], gh[1]]);
        let z = normal_quantile(open_unit(ch[0]));
        let ld = (log_density + DENSITY_RANDOMIZATION * z).clamp(0.0, MAX_LOG_DENSITY);
        let n = (area * ld.exp()).max(1e-8);
        let nb = n * g.weight;
        let (q, w, mean, sd) = authors_law(nb, p);
        if q <= 0.0 {
            // Every gate is 0: the cell adds b * 0.
            continue;
        }
        let s2x = slope[0] + unit(ch[1]) * SLOPE_OFFSET_RANGE;
        let s2y = slope[1] + unit(ch[2]) * SLOPE_OFFSET_RANGE;
        let (ix, iy) = (floor_f32(s2x), floor_f32(s2y));
        let (tx, ty) = (s2x - ix, s2y - iy);
        let (x0, y0) = (ix as i32 as u32, iy as i32 as u32);
        let (x1, y1) = (x0.wrapping_add(1), y0.wrapping_add(1));
        let r = pcg4d_x4([[x0, x1, x0, x1], [y0, y0, y1, y1], [ch[3]; 4], [gh[2]; 4]]);
        let weights = [
            (1.0 - tx) * (1.0 - ty),
            tx * (1.0 - ty),
            (1.0 - tx) * ty,
            tx * ty,
        ];
        let mut v = 0.0f32;
        for (k, wk) in weights.into_iter().enumerate() {
            let z = normal_quantile(open_unit(r[1][k]));
            v += wk * authors_count(q, w, mean, sd, nb, unit(r[0][k]), z);
        }
        sum += b * (v / n);
    }
    sum
}

/// One lane: `(D, level)`.
fn eval_lane(
    m: &Material,
    uv: [f32; 2],
    dx: [f32; 2],
    dy: [f32; 2],
    h: [f32; 3],
    d: f32,
) -> (f32, f32) {
    let Some(blend) = authors_blend(dx, dy) else {
        // A footprint the shader cannot measure: the smooth value.
        return (if d.is_finite() && d > 0.0 { d } else { 0.0 }, 0.0);
    };
    let Some(log_density) = m.log_density else {
        return (0.0, blend.level);
    };
    if !(d > 0.0 && m.d0 > 0.0) {
        return (0.0, blend.level);
    }
    let p = (m.r * (d / m.d0)).min(1.0);
    let slope = |c: f32| {
        let s = c.abs() / m.r;
        if s.is_finite() {
            s.min(1e6)
        } else {
            0.0
        }
    };
    let uv = uv.map(|x| if x.is_finite() { x as f64 } else { 0.0 });
    let slope = [slope(h[0]), slope(h[1])];
    let mut sum = 0.0f32;
    for g in &blend.grids {
        sum += eval_grid(m, log_density, uv, slope, p, g);
    }
    let out = sum * (m.d0 / m.r);
    (
        if out.is_finite() && out > 0.0 {
            out
        } else {
            0.0
        },
        blend.level,
    )
}

/// The four lanes, each with its smooth `D(h)`.
fn evaluate_quad(m: &Material, input: &GlintInput, d: F4, lanes: LaneMask) -> GlintOutput {
    let h = input.h;
    let mut out = GlintOutput::default();
    for i in 0..4 {
        if !lanes.contains(i) {
            continue;
        }
        let (v, level) = eval_lane(
            m,
            [input.uv.x.0[i], input.uv.y.0[i]],
            [input.duv_dx.x.0[i], input.duv_dx.y.0[i]],
            [input.duv_dy.x.0[i], input.duv_dy.y.0[i]],
            [h.x.0[i], h.y.0[i], h.z.0[i]],
            d.0[i],
        );
        out.d.0[i] = v;
        out.level.0[i] = level;
        out.cells[i] = super::CELLS_PER_PIXEL;
    }
    out
}

impl DeliotBelcour23 {
    /// The smooth NDF the method converges to: Beckmann with the global roughness.
    pub fn smooth_d(params: &GlintParams, h: (F4, F4, F4)) -> F4 {
        let (_, ax, ay) = Material::new(params);
        d_beckmann_aniso(h.0, h.1, h.2, ax, ay)
    }
}

impl GlintNdf for DeliotBelcour23 {
    /// With `smooth` given, `D(0)` stays the material's, so `p = R D / D(0)` and the
    /// draws' expectation follows `smooth`.
    fn evaluate_lanes(
        &self,
        params: &GlintParams,
        input: &GlintInput,
        smooth: Option<F4>,
        lanes: LaneMask,
    ) -> GlintOutput {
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
