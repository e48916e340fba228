//! quadraster against wgpu, mode by mode: coverage, depth, attributes, fine derivatives
//! (over all pixels covered in both and, separately, over silhouette pixels, where
//! helper lanes fed the derivative) and shaded colour, in float and in 8-bit.
//!
//! Tolerances are in units of `f32::EPSILON * scale`, where `scale` is the magnitude
//! the compared number's rounding error is proportional to (see each [`Check`]). Every
//! constant below says the model it comes from: a count of roundings, a geometric
//! shift, or a rate of events; measured values are quoted only as checks of the model.
//! The unit tests at the end plant the faults the comparison exists to catch in
//! synthetic image pairs (no GPU) and check that each fails and clean pairs pass.

use std::fmt;

use quadraster::resolve::tone_map_8bit;

use crate::gpu::{GpuFrame, MODE_COUNT};

const EPS: f32 = f32::EPSILON;

/// Coverage may differ only where a vertex's window coordinate X lands within float
/// error of a rounding boundary of the 8-bit snap, so that the two sides snap it one
/// 1/256-pixel step apart (the clip-space products round differently, e.g. fused on
/// the GPU). Model: the sides differ by about one ulp of X, so a coordinate snaps
/// differently with probability `p = ulp(X) * 256` (X = 320 px: 3.1e-5 px, p = 0.008).
/// A moved vertex shifts each of its ~6 edges (length L px) by up to 1/256 px at that
/// end, sweeping `L / 512` pixel centres on average. A mesh has ~2 triangles, i.e.
/// `0.87 L^2` covered pixels, per vertex, so the rate is
/// `2 p * 6 L / 512 / (0.87 L^2) = 0.027 p / L`: 2.1e-4 / L at the tests' 320x240,
/// below 1e-4 for edges over 2 px. The floor: at an expected count of 1, more than
/// 4 pixels occur with Poisson probability 0.4%.
pub const COVERAGE_RATE: f64 = 1e-4;
pub const COVERAGE_FLOOR: usize = 4;

/// Pixels whose h.n is below this are left out of the hpp checks (and counted):
/// hpp = (h.t, h.b) / h.n, so its error grows as 1/(h.n)^2 and near the 1e-4 cut-off of
/// `slope_space_half_vector` the two sides may even take different branches.
/// h.n = 0.1 is |hpp| = tan(84.3 deg) = 9.95.
pub const HPP_MIN_HN: f32 = 0.1;
/// |hpp| at [`HPP_MIN_HN`].
pub fn hpp_max() -> f32 {
    (1.0 / (HPP_MIN_HN * HPP_MIN_HN) - 1.0).sqrt()
}

/// 8-bit colour may be off by more than 1 LSB only where the float colour is within
/// float error of a rounding boundary twice over, i.e. never from rounding alone
/// (the colour tolerance is far below one 8-bit step, 1/255 of sRGB); what is left are
/// pixels where a depth tie or a snap difference shows another surface: the events of
/// [`COVERAGE_RATE`], at its rate and floor.
pub const LSB_RATE: f64 = COVERAGE_RATE;

/// Largest distance a snapped vertex coordinate moves: half a 1/256 step. quadraster
/// interpolates with barycentrics of the *snapped* triangle, lavapipe sets up its
/// attribute planes from the *unsnapped* float positions, so their attributes are the
/// same planes shifted: to first order, moving vertex i by d_i (value kept) evaluates
/// every attribute at p - sum_i b_i(p) d_i, an error of at most
/// `fwidth(a) * SNAP * sum_i |b_i(p)|` (sum |b_i| = 1 inside the triangle).
pub const SNAP: f32 = 1.0 / 512.0;
/// `sum_i |b_i|` the [`SNAP`] shift is multiplied by.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reach {
    /// A value at a covered pixel: inside its triangle, the sum is 1.
    Inside,
    /// A derivative along x (y): this lane's sum plus the x (y) neighbour's, which may
    /// be a helper outside the triangle (1 + 2 d / h at distance d, altitude h).
    X,
    Y,
}

/// How the rounding scale of a compared channel is found at a pixel.
#[derive(Clone, Copy, Debug)]
pub enum Scale {
    /// An interpolated attribute `a0 + b1 (a1 - a0) + b2 (a2 - a0)`: its rounding error
    /// is a few ulp of the triangle's attribute magnitude, not of the (possibly near
    /// zero) value; `floor` stands for that magnitude.
    Value { floor: f32 },
    /// A fine (or coarse) derivative: the difference of two lanes' values, so its error
    /// is a few ulp of the *values* (this lane's and its neighbour's, `|v| + |d|`), not
    /// of the derivative. `value` names the mode and channels of the values.
    Derivative {
        value_mode: usize,
        value_channels: [usize; 3],
        floor: f32,
    },
    /// hpp = (h.t, h.b) / h.n: the error of h.t, h.b and h.n (a few ulp of 1) is
    /// amplified by 1/h.n = sqrt(1 + |hpp|^2) and, through h.n, by |hpp|/h.n.
    Hpp,
    /// A fine derivative of hpp: the hpp scale at the larger of the two lanes.
    HppDerivative,
}

/// Where the screen-space gradient for the [`SNAP`] and [`ANCHOR_ULPS`] terms comes
/// from. Always wgpu's side (the reference), so a broken quadraster derivative cannot
/// widen its own bound.
#[derive(Clone, Copy, Debug)]
pub enum Gradient {
    /// `|dpdxFine| + |dpdyFine|` of the value behind channel k: `(mode, channel)` of
    /// the x and y derivatives.
    Fine {
        dx_mode: usize,
        dx: [usize; 3],
        dy_mode: usize,
        dy: [usize; 3],
    },
    /// Channel of [`crate::gpu::MODE_FWIDTH`] (colour rgb, depth in 3).
    Fwidth(usize),
}

/// lavapipe evaluates each attribute plane from an anchor (`a0` at the tile origin,
/// extrapolated from the vertices), so a value carries a few ulp of `fwidth * X`, X the
/// largest window coordinate of its triangle: a triangle clipped at the near plane can
/// reach 1e6 pixels, where an ulp is 0.06 pixel. a0 takes two rounded products and the
/// gradient's own rounding, so 4 ulp (checker_plane at 320x240 reaches X = 8.31e5,
/// crosscheck/charts/agreement.md). X comes
/// from the triangle quadraster drew at that pixel ([`triangle_extent`]).
pub const ANCHOR_ULPS: f32 = 4.0;

/// One compared quantity: a mode's channels and how to bound their difference:
/// `|cpu - gpu| <= tol_ulps * EPS * scale + (reach * SNAP + ANCHOR_ULPS * EPS * X) * gradient`.
#[derive(Clone, Copy, Debug)]
pub struct Check {
    pub name: &'static str,
    pub mode: usize,
    pub channels: &'static [usize],
    pub scale: Scale,
    pub tol_ulps: f32,
    pub gradient: Gradient,
    /// `sum |b_i|` the snap shift is multiplied by: 1 for values at covered pixels
    /// (inside their triangle); for derivatives, `None`: the sum over the two lanes read,
    /// from quadraster's barycentrics ([`crate::cpu::render_geometry`]).
    pub reach: Reach,
    /// Asserted by the tests; coarse derivatives are only reported (lavapipe computes
    /// dpdxCoarse as fine, so they differ by design).
    pub asserted: bool,
}

/// An interpolated value `a0 + b1 (a1 - a0) + b2 (a2 - a0)`, counted in roundings of
/// half an ulp of the attribute magnitude: each barycentric comes from two edge
/// functions (two products and a difference each), a division by the area and the
/// perspective correction (a product by 1/w and the division by their sum), about 8
/// roundings, under 4 ulp; the combination adds two differences, two products and
/// two sums, 3 ulp. So under 8 ulp a side, 16 for the two sides' independent errors
/// (the GPU may evaluate the plane in another order or fused, which stays within the
/// same count).
pub const VALUE_ULPS: f32 = 16.0;
/// A fine derivative is the difference of two lanes' values, each within
/// [`VALUE_ULPS`] of the magnitude it is scaled by ([`Scale::Derivative`]): twice.
pub const DERIV_ULPS: f32 = 32.0;
/// hpp = (h.t, h.b) / h.n: four normalizations (n, v, h and the tangent t, each a sum of
/// squares, a square root and three divisions: about 4 ulp, 8 where lavapipe's sqrt
/// and division are not correctly rounded), two dot products and the division, under
/// 32 ulp of 1 a side, 64 for two; [`Scale::Hpp`] adds the division's conditioning.
pub const HPP_ULPS: f32 = 64.0;
/// A fine derivative of hpp: two lanes of [`HPP_ULPS`] each.
pub const HPP_DERIV_ULPS: f32 = 128.0;

const UV: [usize; 3] = [0, 1, 0];
const NRM: [usize; 3] = [0, 1, 2];
const UV_GRAD: Gradient = Gradient::Fine {
    dx_mode: 1,
    dx: [2, 3, 0],
    dy_mode: 2,
    dy: [0, 1, 0],
};
const NRM_GRAD: Gradient = Gradient::Fine {
    dx_mode: 4,
    dx: NRM,
    dy_mode: 5,
    dy: NRM,
};
const HPP_GRAD: Gradient = Gradient::Fine {
    dx_mode: 6,
    dx: [2, 3, 0],
    dy_mode: 7,
    dy: [0, 1, 0],
};
const UV_D: Scale = Scale::Derivative {
    value_mode: 1,
    value_channels: UV,
    floor: 1.0,
};
const NRM_D: Scale = Scale::Derivative {
    value_mode: 3,
    value_channels: NRM,
    floor: 1.0,
};

// One table row per call: positional arguments keep the table readable.
#[allow(clippy::too_many_arguments)]
const fn check(
    name: &'static str,
    mode: usize,
    channels: &'static [usize],
    scale: Scale,
    tol_ulps: f32,
    gradient: Gradient,
    reach: Reach,
    asserted: bool,
) -> Check {
    Check {
        name,
        mode,
        channels,
        scale,
        tol_ulps,
        gradient,
        reach,
        asserted,
    }
}

use Reach::{Inside, X, Y};

/// Every compared quantity, in report order.
pub const CHECKS: &[Check] = &[
    // z/w lies in [0, 1]: ulp of 1.
    check(
        "depth",
        0,
        &[1],
        Scale::Value { floor: 1.0 },
        VALUE_ULPS,
        Gradient::Fwidth(3),
        Inside,
        true,
    ),
    check(
        "uv",
        1,
        &[0, 1],
        Scale::Value { floor: 1.0 },
        VALUE_ULPS,
        UV_GRAD,
        Inside,
        true,
    ),
    check(
        "ddx_fine(uv)",
        1,
        &[2, 3],
        UV_D,
        DERIV_ULPS,
        UV_GRAD,
        X,
        true,
    ),
    check(
        "ddy_fine(uv)",
        2,
        &[0, 1],
        UV_D,
        DERIV_ULPS,
        UV_GRAD,
        Y,
        true,
    ),
    check(
        "coarse (ddx u, ddy v)",
        2,
        &[2, 3],
        UV_D,
        DERIV_ULPS,
        UV_GRAD,
        X,
        false,
    ),
    check(
        "normal (raw)",
        3,
        &[0, 1, 2],
        Scale::Value { floor: 1.0 },
        VALUE_ULPS,
        NRM_GRAD,
        Inside,
        true,
    ),
    check(
        "ddx_fine(normal)",
        4,
        &[0, 1, 2],
        NRM_D,
        DERIV_ULPS,
        NRM_GRAD,
        X,
        true,
    ),
    check(
        "ddy_fine(normal)",
        5,
        &[0, 1, 2],
        NRM_D,
        DERIV_ULPS,
        NRM_GRAD,
        Y,
        true,
    ),
    check(
        "hpp",
        6,
        &[0, 1],
        Scale::Hpp,
        HPP_ULPS,
        HPP_GRAD,
        Inside,
        true,
    ),
    check(
        "ddx_fine(hpp)",
        6,
        &[2, 3],
        Scale::HppDerivative,
        HPP_DERIV_ULPS,
        HPP_GRAD,
        X,
        true,
    ),
    check(
        "ddy_fine(hpp)",
        7,
        &[0, 1],
        Scale::HppDerivative,
        HPP_DERIV_ULPS,
        HPP_GRAD,
        Y,
        true,
    ),
    check(
        "coarse (ddx hpp.x, ddy hpp.y)",
        7,
        &[2, 3],
        Scale::HppDerivative,
        HPP_DERIV_ULPS,
        HPP_GRAD,
        X,
        false,
    ),
];

/// Difference statistics over a set of pixels.
#[derive(Clone, Debug, Default)]
pub struct Stat {
    pub pixels: usize,
    pub max_abs: f32,
    pub mean_abs: f64,
    /// Largest |cpu - gpu| / tolerance (over the tolerance when > 1).
    pub max_ratio: f32,
    /// Pixels with a channel over the tolerance.
    pub over_tol: usize,
    /// Pixel of `max_ratio`.
    pub worst: Option<(u32, u32)>,
    sum: f64,
}

impl Stat {
    fn add(&mut self, x: u32, y: u32, abs: f32, ratio: f32) {
        self.pixels += 1;
        self.sum += abs as f64;
        self.mean_abs = self.sum / self.pixels as f64;
        self.max_abs = self.max_abs.max(abs);
        if ratio > self.max_ratio || self.worst.is_none() {
            self.max_ratio = self.max_ratio.max(ratio);
            self.worst = Some((x, y));
        }
        self.over_tol += (ratio > 1.0) as usize;
    }
}

/// One row of the report.
#[derive(Clone, Debug)]
pub struct Row {
    pub check: Check,
    /// Pixels covered in both whose quad is fully covered in both.
    pub interior: Stat,
    /// Pixels covered in both whose quad is not fully covered in one of the images.
    pub silhouette: Stat,
    /// Pixels left out for grazing h.n (hpp checks only).
    pub grazing: Stat,
}

/// Who covers a pixel.
#[derive(Clone, Debug, Default)]
pub struct Coverage {
    pub both: usize,
    pub only_quadraster: usize,
    pub only_wgpu: usize,
    /// `(x, y, covered by quadraster)` of every differing pixel.
    pub differing: Vec<(u32, u32, bool)>,
    /// Pixels covered in both with a different `front_facing`.
    pub front_facing_differs: usize,
    /// Pixels covered in both that are silhouette pixels.
    pub silhouette: usize,
    /// Largest triangle extent X ([`triangle_extent`]) over the covered pixels.
    pub max_extent: f32,
}

/// Shaded colour statistics over pixels covered in both.
#[derive(Clone, Debug, Default)]
pub struct Colour {
    pub pixels: usize,
    pub max_abs: f32,
    pub mean_abs: f64,
    pub max_rel: f32,
    pub mean_rel: f64,
    /// Relative tolerance of the smoothest material ([`colour_sensitivity`]); each
    /// pixel uses its own material's, plus the shift terms.
    pub rel_tol: f32,
    /// Largest |cpu - gpu| / tolerance.
    pub max_ratio: f32,
    pub over_tol: usize,
    pub worst: Option<(u32, u32)>,
    /// Largest 8-bit difference after `tone_map_8bit(x, 1.0)`.
    pub max_lsb: u8,
    pub off_by_one: usize,
    pub off_by_more: usize,
    pub off_by_more_at: Vec<(u32, u32)>,
    /// General-path pixels left out because the two sides' quads chose different
    /// tangent-frame branches (sign of the quad's sum of n.z, [`crate::cpu`] mode 8
    /// alpha): the frames are then 180 degrees apart and so is every filter input.
    pub branch_differs: usize,
    /// Largest per-pixel filter term ([`crate::cpu::render_filter_bound`]) relative to
    /// the colour.
    pub max_filter_rel: f32,
    /// Pixels of glint materials, compared apart (see [`Glint`]); the fields above
    /// are over the other pixels.
    pub glint: Glint,
}

/// The shaded colour of glint materials: the same tolerance as smooth materials, but a
/// discrete draw (a cell's half-vector bin, its binomial count) flips where the two
/// sides' rounding puts an input on the other side of a step, and the cell's
/// contribution then jumps; such pixels are counted against [`GLINT_OVER_TOL_RATE`],
/// [`GLINT_LSB_RATE`] and [`GLINT_MEAN_REL`].
#[derive(Clone, Debug, Default)]
pub struct Glint {
    pub pixels: usize,
    pub over_tol: usize,
    pub max_abs: f32,
    pub mean_abs: f64,
    /// Mean of the colour (max channel) over the pixels, for [`GLINT_MEAN_REL`].
    pub mean_colour: f64,
    pub max_lsb: u8,
    pub off_by_one: usize,
    pub off_by_more: usize,
    /// Pixels whose sum of cell counts at the first light differs (mode 10): a draw
    /// flipped, or a cell was visited on one side only.
    pub count_differs: usize,
    /// Pixels whose number of visited cells differs (mode 10).
    pub cells_differ: usize,
}

/// Glint pixels over the smooth-colour tolerance allowed, as a fraction, by the model
/// (derived; the cap of every per-scene budget, [`GLINT_BUDGETS`]). Model: with the
/// same inputs the port's draws agree (a flip is then a float tie, far rarer), so a
/// pixel differs where the two sides' uv footprints fall on different sides of a cell
/// boundary or a binomial step. The uv differ by the snap shift, [`SNAP`] times a
/// reach of at most 2 (px) times the uv gradient. For the kernel as NVIDIA's example
/// code draws it (level `log2(iso)`, sheared footprint): ZK16 visits 10 to 34 cells a
/// pixel on average (the port test's "mean cells" on scenes/glints at 1/6 size),
/// about 4 cell boundaries per axis over the two levels; the finer grid's cells are
/// 1/2 to 1 pixel wide, so one of its boundaries is crossed with probability shift /
/// spacing of at most `2 SNAP / (1/2) = 1/128`, one of the coarser grid's at most
/// `1/256` (an assumption: finer cells are averaged away by the LOD). So `2 axes * 4 *
/// (1/128 + 1/256) / 2 = 4.7%`, rounded up to 5% for the binomial steps and the
/// near-clipped triangles whose [`ANCHOR_ULPS`] shift is larger.
pub const GLINT_OVER_TOL_RATE: f64 = 0.05;
/// Glint pixels off by more than 1 LSB in 8-bit allowed, as a fraction, by the model
/// (derived, the cap of the per-scene budgets). Model: a differing pixel
/// ([`GLINT_OVER_TOL_RATE`]) moves by about one flake of the N its footprint reflects,
/// `1/N` of its glint; that exceeds 2 LSB (about 2% of an sRGB mid-grey) only where
/// N < 50. The budget assumes at most one differing pixel in ten is that sparse,
/// `0.1 * 5%`; the fraction of sparse pixels is an assumption of the model.
pub const GLINT_LSB_RATE: f64 = 0.005;
/// Mean absolute colour difference over glint pixels allowed, relative to their mean
/// colour, by the model (derived, the cap of the per-scene budgets). Model: a flip is
/// a redraw from the same distribution and moves a pixel by about one flake, `1/N` of
/// its glint; over all glint pixels the mean is at most the differing fraction times
/// `1/N`, `5% / 33 = 1.5e-3` for N >= 33 flakes a pixel (an assumption, as in
/// [`GLINT_LSB_RATE`]).
pub const GLINT_MEAN_REL: f64 = 1.5e-3;

/// The three budgets of a scene's glint pixels ([`Report::failures`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlintBudget {
    /// Fraction of glint pixels over the smooth-colour tolerance.
    pub over_tol: f64,
    /// Fraction off by more than 1 LSB in 8-bit (at least [`COVERAGE_FLOOR`] pixels).
    pub lsb: f64,
    /// Mean absolute difference relative to the mean colour.
    pub mean_rel: f64,
}

/// The model's budgets, for a glint scene not measured at the size it is rendered at.
pub const GLINT_MODEL: GlintBudget = GlintBudget {
    over_tol: GLINT_OVER_TOL_RATE,
    lsb: GLINT_LSB_RATE,
    mean_rel: GLINT_MEAN_REL,
};

/// Per-scene glint budgets at the size the tests render each scene (`scene file`,
/// width, height): measured on lavapipe (`crosscheck/charts/agreement.md`, the
/// whole-frame table, from `bash scenes/regenerate.sh crosscheck`), each 4x its
/// measured value and at most the model's ([`GLINT_MODEL`]; snow_plane's over-tolerance
/// fraction, 4.131%, leaves the model's 5% at 1.2x, car_grooves's mean 7.89e-4 the
/// model's 1.5e-3 at 1.9x, default.toml's 5.90e-4 at 2.5x). A fraction measured 0 is
/// 0 here and the pixel floor ([`COVERAGE_FLOOR`]) decides. A scene's budgets are the
/// model's at any other size. The planted mistakes of `agreement.md` that pass the
/// model and fail these are what the tightening buys.
pub const GLINT_BUDGETS: &[(&str, u32, u32, GlintBudget)] = &[
    // over 4.131%, off by >1 LSB 0, mean 1.96e-4.
    (
        "snow_plane.toml",
        320,
        180,
        GlintBudget {
            over_tol: 0.05,
            lsb: 0.0,
            mean_rel: 8e-4,
        },
    ),
    // over 0.004% (1 px), 0, 1.75e-4.
    (
        "brushed_sphere.toml",
        320,
        240,
        GlintBudget {
            over_tol: 1.5e-4,
            lsb: 0.0,
            mean_rel: 7e-4,
        },
    ),
    // over 0.014% (8 px), 0, 1.38e-5.
    (
        "snow_terrain.toml",
        320,
        180,
        GlintBudget {
            over_tol: 5.6e-4,
            lsb: 0.0,
            mean_rel: 5.5e-5,
        },
    ),
    // over 0.071% (12 px), 0.071%, 7.89e-4.
    (
        "car_grooves.toml",
        320,
        180,
        GlintBudget {
            over_tol: 2.8e-3,
            lsb: 2.8e-3,
            mean_rel: 1.5e-3,
        },
    ),
    // over 0.222% (128 px), 0, 1.23e-5.
    (
        "fullscreen.toml",
        320,
        180,
        GlintBudget {
            over_tol: 8.9e-3,
            lsb: 0.0,
            mean_rel: 5e-5,
        },
    ),
    // The glitter sphere: over 0.084% (2 px), 0.084% (2 px), 5.90e-4.
    (
        "default.toml",
        320,
        240,
        GlintBudget {
            over_tol: 3.4e-3,
            lsb: 3.4e-3,
            mean_rel: 1.5e-3,
        },
    ),
];

/// The glint budgets of `scene` (a report's name: the file name, then anything after
/// a space) at `width` x `height`, and whether they were measured there
/// ([`GLINT_BUDGETS`]) rather than the model's ([`GLINT_MODEL`]).
pub fn glint_budget(scene: &str, width: u32, height: u32) -> (GlintBudget, bool) {
    let file = scene.split(' ').next().unwrap_or(scene);
    GLINT_BUDGETS
        .iter()
        .find(|b| b.0 == file && b.1 == width && b.2 == height)
        .map_or((GLINT_MODEL, false), |b| (b.3, true))
}

/// Relative sensitivity of the shaded colour to n.h for GGX alpha `alpha`: D = a2 /
/// (pi t^2) with t = (n.h)^2 (a2 - 1) + 1 >= a2 has d(ln D)/d(n.h) <= 4 / a2; the rest
/// (Lambert, Smith, Schlick) is O(1): 4. The colour's rounding error is 16 ulp of that
/// times the colour, and a normal turned by d(theta) changes it by up to that times
/// `|c| d(theta)`.
pub fn colour_sensitivity(alpha: f32) -> f32 {
    4.0 / (alpha * alpha).max(1e-8) + 4.0
}

fn colour_rel_tol(frame: &GpuFrame) -> f32 {
    let alpha = frame
        .draws
        .iter()
        .map(|d| d.material.roughness)
        .fold(1.0f32, f32::min);
    VALUE_ULPS * EPS * colour_sensitivity(alpha)
}

/// The comparison of one scene.
#[derive(Clone, Debug)]
pub struct Report {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub adapter: String,
    pub coverage: Coverage,
    pub rows: Vec<Row>,
    pub colour: Colour,
}

fn covered(px: &[[f32; 4]]) -> Vec<bool> {
    px.iter().map(|p| p[0] == 1.0).collect()
}

/// Whether pixel `(x, y)`'s even-aligned 2x2 quad is fully covered in `mask`.
fn quad_full(mask: &[bool], w: u32, h: u32, x: u32, y: u32) -> bool {
    let (qx, qy) = (x & !1, y & !1);
    if qx + 1 >= w || qy + 1 >= h {
        return false;
    }
    [(0, 0), (1, 0), (0, 1), (1, 1)]
        .iter()
        .all(|&(dx, dy)| mask[((qy + dy) * w + qx + dx) as usize])
}

/// Whether each pixel covered in both is a silhouette pixel (quad not full in either).
pub fn silhouette_mask(cpu: &[[f32; 4]], gpu: &[[f32; 4]], w: u32, h: u32) -> Vec<bool> {
    let (c, g) = (covered(cpu), covered(gpu));
    (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            c[i as usize]
                && g[i as usize]
                && !(quad_full(&c, w, h, x, y) && quad_full(&g, w, h, x, y))
        })
        .collect()
}

/// Angle per pixel the reference's unit normal turns: `sum_k fwidth(n_k) / |n|`.
fn normal_turn(gpu: &[Vec<[f32; 4]>], i: usize) -> f32 {
    let n = gpu[3][i];
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    let fw: f32 = (0..3)
        .map(|k| gpu[4][i][k].abs() + gpu[5][i][k].abs())
        .sum();
    if len > 0.0 {
        fw / len
    } else {
        0.0
    }
}

fn hpp_scale(m: f32) -> f32 {
    (1.0 + m * m).sqrt() * (1.0 + m)
}

fn len2(a: f32, b: f32) -> f32 {
    (a * a + b * b).sqrt()
}

/// Largest |window coordinate| (pixels) of triangle `tri` of draw `draw` after clipping
/// at the near plane (z = 0), where a triangle passing beside the eye projects far out.
/// In f64, so it is the geometry, not either side's rounding.
pub fn triangle_extent(frame: &GpuFrame, draw: usize, tri: usize) -> f32 {
    let d = &frame.draws[draw];
    let m = glam::DMat4::from_cols_array_2d(&d.mvp.map(|c| c.map(f64::from)));
    let clip: Vec<glam::DVec4> = (0..3)
        .map(|k| {
            let p = d.positions[d.indices[3 * tri + k] as usize];
            m * glam::DVec4::new(p[0] as f64, p[1] as f64, p[2] as f64, 1.0)
        })
        .collect();
    let (w, h) = (frame.width as f64, frame.height as f64);
    let win = |c: glam::DVec4| {
        let x = (c.x / c.w + 1.0) * 0.5 * w;
        let y = (1.0 - c.y / c.w) * 0.5 * h;
        x.abs().max(y.abs())
    };
    let mut ext = 0f64;
    for k in 0..3 {
        let (a, b) = (clip[k], clip[(k + 1) % 3]);
        if a.z >= 0.0 {
            ext = ext.max(win(a));
        }
        if (a.z >= 0.0) != (b.z >= 0.0) {
            let t = a.z / (a.z - b.z);
            ext = ext.max(win(a + (b - a) * t));
        }
    }
    ext.max(w.max(h)) as f32
}

/// Compares quadraster's modes (`cpu`) with wgpu's (`gpu`), all [`MODE_COUNT`] of them.
pub fn compare(
    scene: &str,
    adapter: &str,
    frame: &GpuFrame,
    cpu: &[Vec<[f32; 4]>],
    gpu: &[Vec<[f32; 4]>],
    geometry: &[[f32; 4]],
    filter_bound: &[[f32; 4]],
) -> Report {
    assert_eq!(cpu.len(), MODE_COUNT as usize);
    assert_eq!(gpu.len(), MODE_COUNT as usize);
    let (w, h) = (frame.width, frame.height);
    let (cc, gc) = (covered(&cpu[0]), covered(&gpu[0]));
    let sil = silhouette_mask(&cpu[0], &gpu[0], w, h);
    // Per covered pixel: the extent X of quadraster's triangle there.
    let mut extents = std::collections::HashMap::new();
    let extent: Vec<f32> = geometry
        .iter()
        .map(|g| {
            if g[0] < 0.0 {
                return 0.0;
            }
            let key = (g[0] as usize, g[1] as usize);
            *extents
                .entry(key)
                .or_insert_with(|| triangle_extent(frame, key.0, key.1))
        })
        .collect();

    let mut coverage = Coverage {
        max_extent: extent.iter().copied().fold(0.0, f32::max),
        ..Default::default()
    };
    for i in 0..(w * h) as usize {
        let (x, y) = (i as u32 % w, i as u32 / w);
        match (cc[i], gc[i]) {
            (true, true) => {
                coverage.both += 1;
                coverage.silhouette += sil[i] as usize;
                coverage.front_facing_differs += (cpu[0][i][2] != gpu[0][i][2]) as usize;
            }
            (true, false) => {
                coverage.only_quadraster += 1;
                coverage.differing.push((x, y, true));
            }
            (false, true) => {
                coverage.only_wgpu += 1;
                coverage.differing.push((x, y, false));
            }
            _ => {}
        }
    }

    let hmax = hpp_max();
    let rows = CHECKS
        .iter()
        .map(|&check| {
            let mut row = Row {
                check,
                interior: Stat::default(),
                silhouette: Stat::default(),
                grazing: Stat::default(),
            };
            for i in 0..(w * h) as usize {
                if !(cc[i] && gc[i]) {
                    continue;
                }
                let (x, y) = (i as u32 % w, i as u32 / w);
                let hpp = |m: &[Vec<[f32; 4]>]| len2(m[6][i][0], m[6][i][1]);
                let (mut abs, mut ratio) = (0f32, 0f32);
                let mut grazing = false;
                for (k, &c) in check.channels.iter().enumerate() {
                    let (a, b) = (cpu[check.mode][i][c], gpu[check.mode][i][c]);
                    let d = (a - b).abs();
                    let mag = a.abs().max(b.abs());
                    let scale = match check.scale {
                        Scale::Value { floor } => mag.max(floor),
                        Scale::Derivative {
                            value_mode,
                            value_channels,
                            floor,
                        } => {
                            let vc = value_channels[k];
                            let v = cpu[value_mode][i][vc]
                                .abs()
                                .max(gpu[value_mode][i][vc].abs());
                            (v + mag).max(floor)
                        }
                        Scale::Hpp => {
                            let m = hpp(cpu).max(hpp(gpu));
                            grazing |= m > hmax;
                            hpp_scale(m)
                        }
                        Scale::HppDerivative => {
                            // The neighbour lane's |hpp| is at most |hpp| + |d|.
                            let m = hpp(cpu).max(hpp(gpu)) + mag;
                            grazing |= m > hmax;
                            hpp_scale(m)
                        }
                    };
                    let grad = match check.gradient {
                        Gradient::Fine {
                            dx_mode,
                            dx,
                            dy_mode,
                            dy,
                        } => gpu[dx_mode][i][dx[k]].abs() + gpu[dy_mode][i][dy[k]].abs(),
                        Gradient::Fwidth(ch) => gpu[9][i][ch],
                    };
                    let reach = match check.reach {
                        Reach::Inside => 1.0,
                        Reach::X => geometry[i][2],
                        Reach::Y => geometry[i][3],
                    };
                    let grad = match check.scale {
                        // The reference's hpp derivative misses the local gradient where
                        // the neighbour lane is past the h.n cut-off (hpp = 0 there): bound
                        // it through the normal too. A normal turned by d(theta) moves hpp
                        // by at most (1 + |hpp|)^2 d(theta), and the raw normal n moves by
                        // at most fwidth(n) per pixel of shift, d(theta) <= |dn| / |n|.
                        Scale::Hpp | Scale::HppDerivative => {
                            let m = hpp(gpu)
                                + if check.reach == Reach::Inside {
                                    0.0
                                } else {
                                    mag
                                };
                            grad.max((1.0 + m) * (1.0 + m) * normal_turn(gpu, i))
                        }
                        _ => grad,
                    };
                    // The anchor error is one a0 per triangle, common to a quad's lanes:
                    // it cancels in a derivative.
                    let anchor = if check.reach == Reach::Inside {
                        ANCHOR_ULPS * EPS * extent[i]
                    } else {
                        0.0
                    };
                    let tol = check.tol_ulps * EPS * scale + (reach * SNAP + anchor) * grad;
                    // NaN on either side counts as infinitely far.
                    let (d, r) = if d.is_nan() || !tol.is_finite() {
                        (f32::INFINITY, f32::INFINITY)
                    } else {
                        (d, d / tol)
                    };
                    abs = abs.max(d);
                    ratio = ratio.max(r);
                }
                let stat = if grazing {
                    &mut row.grazing
                } else if sil[i] {
                    &mut row.silhouette
                } else {
                    &mut row.interior
                };
                stat.add(x, y, abs, ratio);
            }
            row
        })
        .collect();

    let mut colour = Colour {
        rel_tol: colour_rel_tol(frame),
        ..Default::default()
    };
    let (mut sum_abs, mut sum_rel) = (0f64, 0f64);
    let (mut glint_abs, mut glint_colour) = (0f64, 0f64);
    for i in 0..(w * h) as usize {
        if !(cc[i] && gc[i]) {
            continue;
        }
        let (x, y) = (i as u32 % w, i as u32 / w);
        let (a, b) = (cpu[8][i], gpu[8][i]);
        let material = &frame.draws[geometry[i][0] as usize].material;
        // The general path's tangent frame takes the sign of the quad's sum of n.z
        // (quad_tangent_frame); where that sum is within rounding of zero the sides
        // may take opposite branches. Compare only where they agree; count the rest.
        if material.general && (a[3] >= 0.0) != (b[3] >= 0.0) {
            colour.branch_differs += 1;
            continue;
        }
        // GGX D's n.h sensitivity for the material's alpha; a filter only widens alpha
        // (A >= the material's alpha^2), so the unfiltered alpha bounds it.
        let sens = colour_sensitivity(material.roughness);
        let (mut abs, mut rel, mut ratio, mut lsb, mut mag_max) = (0f32, 0f32, 0f32, 0u8, 0f32);
        for c in 0..3 {
            let d = (a[c] - b[c]).abs();
            let d = if d.is_nan() { f32::INFINITY } else { d };
            abs = abs.max(d);
            // Relative to the larger value, floored at the 8-bit step near black
            // (1 / (255 * 12.92)): smaller absolute differences are invisible.
            let mag = a[c].abs().max(b[c].abs()).max(3e-4);
            mag_max = mag_max.max(mag);
            rel = rel.max(d / mag);
            let shift = SNAP + ANCHOR_ULPS * EPS * extent[i];
            // The reference's fwidth is a finite difference over a pixel, which misses
            // the local gradient where the normal turns within it (small triangles):
            // bound it through the normal too, as for hpp.
            let grad = gpu[9][i][c].max(mag * sens * normal_turn(gpu, i));
            // The filtered roughness's error through D's (and V's) sensitivity to it.
            let filter = filter_bound[i][c];
            colour.max_filter_rel = colour.max_filter_rel.max(filter / mag);
            let tol = VALUE_ULPS * EPS * sens * mag + shift * grad + filter;
            ratio = ratio.max(d / tol);
            lsb = lsb.max(tone_map_8bit(a[c], 1.0).abs_diff(tone_map_8bit(b[c], 1.0)));
        }
        if material.glints.is_some() {
            let g = &mut colour.glint;
            g.pixels += 1;
            glint_abs += abs as f64;
            glint_colour += mag_max as f64;
            g.max_abs = g.max_abs.max(abs);
            g.over_tol += (ratio > 1.0) as usize;
            g.max_lsb = g.max_lsb.max(lsb);
            g.off_by_one += (lsb == 1) as usize;
            g.off_by_more += (lsb > 1) as usize;
            let (pa, pb) = (cpu[10][i], gpu[10][i]);
            g.count_differs += (pa[1] != pb[1]) as usize;
            g.cells_differ += (pa[2] != pb[2]) as usize;
            continue;
        }
        colour.pixels += 1;
        sum_abs += abs as f64;
        sum_rel += rel as f64;
        if ratio > colour.max_ratio || colour.worst.is_none() {
            colour.worst = Some((x, y));
        }
        colour.max_rel = colour.max_rel.max(rel);
        colour.max_abs = colour.max_abs.max(abs);
        colour.max_ratio = colour.max_ratio.max(ratio);
        colour.over_tol += (ratio > 1.0) as usize;
        colour.max_lsb = colour.max_lsb.max(lsb);
        match lsb {
            0 => {}
            1 => colour.off_by_one += 1,
            _ => {
                colour.off_by_more += 1;
                colour.off_by_more_at.push((x, y));
            }
        }
    }
    if colour.glint.pixels > 0 {
        colour.glint.mean_abs = glint_abs / colour.glint.pixels as f64;
        colour.glint.mean_colour = glint_colour / colour.glint.pixels as f64;
    }
    if colour.pixels > 0 {
        colour.mean_abs = sum_abs / colour.pixels as f64;
        colour.mean_rel = sum_rel / colour.pixels as f64;
    }

    Report {
        scene: scene.to_string(),
        width: w,
        height: h,
        adapter: adapter.to_string(),
        coverage,
        rows,
        colour,
    }
}

/// Allowed count for a rate over `n` pixels, with the floor.
pub fn budget(rate: f64, n: usize) -> usize {
    ((rate * n as f64).ceil() as usize).max(COVERAGE_FLOOR)
}

impl Glint {
    /// Where these glint pixels exceed `b` (empty when within it).
    pub fn failures(&self, b: &GlintBudget) -> Vec<String> {
        let mut out = Vec::new();
        if self.pixels == 0 {
            return out;
        }
        let allowed = (b.over_tol * self.pixels as f64).ceil() as usize;
        if self.over_tol > allowed {
            out.push(format!(
                "glint colour: {} of {} pixels over the smooth-colour tolerance, allowed {allowed} ({})",
                self.over_tol, self.pixels, b.over_tol
            ));
        }
        let allowed = budget(b.lsb, self.pixels);
        if self.off_by_more > allowed {
            out.push(format!(
                "glint 8-bit colour: {} of {} pixels off by more than 1 LSB (max {}), allowed {allowed} ({})",
                self.off_by_more, self.pixels, self.max_lsb, b.lsb
            ));
        }
        if self.mean_abs > b.mean_rel * self.mean_colour {
            out.push(format!(
                "glint colour: mean abs difference {:.3e} over {} of the mean colour {:.3e}",
                self.mean_abs, b.mean_rel, self.mean_colour
            ));
        }
        out
    }
}

impl Report {
    /// This scene's glint budgets and whether they were measured ([`glint_budget`]).
    pub fn glint_budget(&self) -> (GlintBudget, bool) {
        glint_budget(&self.scene, self.width, self.height)
    }

    /// Covered pixels, either side.
    pub fn covered(&self) -> usize {
        self.coverage.both + self.coverage.only_quadraster + self.coverage.only_wgpu
    }

    /// Every asserted check that failed, as readable lines; empty when the scene agrees.
    pub fn failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        let cov = &self.coverage;
        // A sliver whose area is within snap error of zero can face either way on the
        // two sides, exactly as it can cover a pixel on one side only: same budget.
        let diff = cov.only_quadraster + cov.only_wgpu + cov.front_facing_differs;
        let allowed = budget(COVERAGE_RATE, self.covered());
        if diff > allowed {
            out.push(format!(
                "coverage: {diff} pixels differ (quadraster only {}, wgpu only {}, front_facing {}), allowed {allowed}; first {:?}",
                cov.only_quadraster,
                cov.only_wgpu,
                cov.front_facing_differs,
                &cov.differing[..cov.differing.len().min(20)]
            ));
        }
        for r in self.rows.iter().filter(|r| r.check.asserted) {
            for (region, s) in [("interior", &r.interior), ("silhouette", &r.silhouette)] {
                // Pixels where a depth tie picked another surface differ wildly in
                // every quantity; they share the coverage budget.
                if s.over_tol > allowed {
                    out.push(format!(
                        "{} ({region}): {} of {} pixels over tolerance (allowed {allowed}); max {:.3e} abs, {:.1}x the tolerance at {:?}",
                        r.check.name, s.over_tol, s.pixels, s.max_abs, s.max_ratio, s.worst
                    ));
                }
            }
        }
        let c = &self.colour;
        if c.over_tol > allowed {
            out.push(format!(
                "colour: {} of {} pixels over tolerance (relative {:.2e} + snap) (allowed {allowed}); max {:.1}x the tolerance at {:?}",
                c.over_tol, c.pixels, c.rel_tol, c.max_ratio, c.worst
            ));
        }
        // The quad's sum of n.z is within rounding of zero only on a line through the
        // image (n.z = 0 crossing a quad symmetrically): as rare as a snap tie.
        if c.branch_differs > allowed {
            out.push(format!(
                "colour: {} pixels whose quads chose different tangent-frame branches (allowed {allowed})",
                c.branch_differs
            ));
        }
        let lsb_allowed = budget(LSB_RATE, c.pixels);
        if c.off_by_more > lsb_allowed {
            out.push(format!(
                "8-bit colour: {} pixels off by more than 1 LSB (max {}), allowed {lsb_allowed}; first {:?}",
                c.off_by_more,
                c.max_lsb,
                &c.off_by_more_at[..c.off_by_more_at.len().min(20)]
            ));
        }
        let g = &c.glint;
        if g.pixels > 0 {
            let (b, _) = self.glint_budget();
            out.extend(g.failures(&b));
        }
        out
    }
}

fn stat_cells(s: &Stat) -> String {
    if s.pixels == 0 {
        return "0 | - | - | - | -".into();
    }
    format!(
        "{} | {:.2e} | {:.2e} | {:.3} | {}",
        s.pixels, s.max_abs, s.mean_abs, s.max_ratio, s.over_tol
    )
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "### {} ({}x{})", self.scene, self.width, self.height)?;
        writeln!(f)?;
        writeln!(f, "wgpu adapter: {}", self.adapter)?;
        writeln!(
            f,
            "Base-colour textures off on both sides (the WGSL has no sampler)."
        )?;
        writeln!(f)?;
        let c = &self.coverage;
        writeln!(
            f,
            "Coverage: {} in both ({} silhouette), {} only quadraster, {} only wgpu \
             (allowed {} differing); front_facing differs at {}. Largest triangle extent \
             after near clipping: {:.3e} px.",
            c.both,
            c.silhouette,
            c.only_quadraster,
            c.only_wgpu,
            budget(COVERAGE_RATE, self.covered()),
            c.front_facing_differs,
            c.max_extent
        )?;
        if !c.differing.is_empty() {
            let list: Vec<String> = c
                .differing
                .iter()
                .take(20)
                .map(|&(x, y, q)| format!("({x},{y}){}", if q { "q" } else { "w" }))
                .collect();
            writeln!(
                f,
                "Differing pixels (q: quadraster only, w: wgpu only): {}{}",
                list.join(" "),
                if c.differing.len() > 20 { " ..." } else { "" }
            )?;
        }
        writeln!(f)?;
        writeln!(
            f,
            "| quantity | ulp | reach | interior px | max abs | mean abs | max err/tol | over | silhouette px | max abs | mean abs | max err/tol | over |"
        )?;
        writeln!(f, "|---|---|---|---|---|---|---|---|---|---|---|---|---|")?;
        for r in &self.rows {
            let name = if r.check.asserted {
                r.check.name.to_string()
            } else {
                format!("{} (reported)", r.check.name)
            };
            writeln!(
                f,
                "| {} | {} | {} | {} | {} |",
                name,
                r.check.tol_ulps,
                match r.check.reach {
                    Reach::Inside => "1",
                    Reach::X => "lanes x",
                    Reach::Y => "lanes y",
                },
                stat_cells(&r.interior),
                stat_cells(&r.silhouette)
            )?;
        }
        let graz: Vec<String> = self
            .rows
            .iter()
            .filter(|r| r.grazing.pixels > 0)
            .map(|r| {
                format!(
                    "{}: {} px, max abs {:.2e}",
                    r.check.name, r.grazing.pixels, r.grazing.max_abs
                )
            })
            .collect();
        if !graz.is_empty() {
            writeln!(
                f,
                "\nLeft out of the hpp rows for h.n < {HPP_MIN_HN} (|hpp| > {:.2}): {}",
                hpp_max(),
                graz.join("; ")
            )?;
        }
        let k = &self.colour;
        writeln!(f)?;
        writeln!(
            f,
            "Colour (linear, {} px): max abs {:.2e}, mean abs {:.2e}, max rel {:.2e}, mean rel {:.2e}; \
             tolerance (smoothest material) rel {:.2e} + shift: max err/tol {:.3} at {:?}, {} over.",
            k.pixels,
            k.max_abs,
            k.mean_abs,
            k.max_rel,
            k.mean_rel,
            k.rel_tol,
            k.max_ratio,
            k.worst,
            k.over_tol
        )?;
        writeln!(
            f,
            "Colour (8-bit, tone_map_8bit(x, 1.0)): max diff {} LSB; {} px off by 1, {} off by more (allowed {}).",
            k.max_lsb,
            k.off_by_one,
            k.off_by_more,
            budget(LSB_RATE, k.pixels)
        )?;
        writeln!(
            f,
            "Colour: filter term (roughness error through D) at most {:.2e} of the colour; \
             {} px left out where the quads chose different tangent-frame branches.",
            k.max_filter_rel, k.branch_differs
        )?;
        let g = &k.glint;
        if g.pixels > 0 {
            let (b, measured) = self.glint_budget();
            writeln!(
                f,
                "Glint colour ({} px): {} ({:.3}%) over the smooth-colour tolerance (allowed {:.3}%); \
                 mean abs {:.2e} ({:.2e} of the mean colour {:.3e}, allowed {:.1e}), max abs {:.2e}; \
                 8-bit: max {} LSB, {} off by 1, {} ({:.3}%) off by more (allowed {:.3}%); \
                 first light: count sum differs at {} px ({:.3}%), cells visited at {}. Budgets: {}.",
                g.pixels,
                g.over_tol,
                100.0 * g.over_tol as f64 / g.pixels as f64,
                100.0 * b.over_tol,
                g.mean_abs,
                g.mean_abs / g.mean_colour.max(f64::MIN_POSITIVE),
                g.mean_colour,
                b.mean_rel,
                g.max_abs,
                g.max_lsb,
                g.off_by_one,
                g.off_by_more,
                100.0 * g.off_by_more as f64 / g.pixels as f64,
                100.0 * b.lsb,
                g.count_differs,
                100.0 * g.count_differs as f64 / g.pixels as f64,
                g.cells_differ,
                if measured {
                    "this scene's, measured at this size"
                } else {
                    "the model's"
                }
            )?;
        }
        let fails = self.failures();
        writeln!(f)?;
        if fails.is_empty() {
            writeln!(f, "Result: agree.")
        } else {
            writeln!(f, "Result: DISAGREE")?;
            for l in fails {
                writeln!(f, "- {l}")?;
            }
            Ok(())
        }
    }
}

/// The comparator on synthetic image pairs, no GPU: both sides' modes are written here
/// from analytic fields over a rectangle of two triangles, the "wgpu" side in f64
/// rounded once to f32, the "quadraster" side in f32 with a few ulp of rounding noise
/// on every value (derivatives then taken as f32 lane differences, as both renderers
/// take them). A clean pair must agree; each planted fault (the mistakes the
/// cross-check exists to catch) must make [`Report::failures`] name its check.
#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::{GpuDraw, GpuGlints, GpuLight, GpuMaterial, GpuNdf, GpuSpecularAa};
    use quadraster::shading::glints::{zirr_kaplanyan16, GlintMethod};

    const W: u32 = 64;
    const H: u32 = 48;
    /// The covered rectangle's corners lie on pixel centres, so its four edges run
    /// exactly through a row or column of centres: the fill rule alone decides them.
    const X0: f64 = 8.5;
    const X1: f64 = 55.5;
    const Y0: f64 = 6.5;
    const Y1: f64 = 41.5;
    /// Triangle 0 (draw 0, smooth) below the diagonal, triangle 1 (draw 1) above it.
    const TRIS: [[(f64, f64); 3]; 2] = [
        [(X0, Y0), (X0, Y1), (X1, Y1)],
        [(X0, Y0), (X1, Y1), (X1, Y0)],
    ];

    #[derive(Clone, Copy, PartialEq)]
    enum Fill {
        /// D3D/Vulkan: a centre on an edge belongs to the triangle if the edge is a top
        /// edge (horizontal, triangle below) or a left edge (triangle to its right).
        TopLeft,
        /// The mistake: bottom and right edges instead.
        BottomRight,
    }

    /// Which triangle covers pixel (x, y)'s centre, by edge functions in f64 (exact on
    /// the half-pixel grid).
    fn owner(fill: Fill, x: u32, y: u32) -> Option<usize> {
        let p = (x as f64 + 0.5, y as f64 + 0.5);
        TRIS.iter().position(|t| {
            let area =
                (t[1].0 - t[0].0) * (t[2].1 - t[0].1) - (t[1].1 - t[0].1) * (t[2].0 - t[0].0);
            (0..3).all(|k| {
                let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                let e = |q: (f64, f64)| {
                    ((b.0 - a.0) * (q.1 - a.1) - (b.1 - a.1) * (q.0 - a.0)) * area.signum()
                };
                let v = e(p);
                if v != 0.0 {
                    return v > 0.0;
                }
                // On the edge: top/left (or bottom/right) by where the triangle lies.
                let (top, left) = if a.1 == b.1 {
                    (c.1 > a.1, false)
                } else {
                    (false, e(((a.0 + b.0) * 0.5 + 1.0, (a.1 + b.1) * 0.5)) > 0.0)
                };
                let horizontal = a.1 == b.1;
                match fill {
                    Fill::TopLeft => top || left,
                    Fill::BottomRight => {
                        if horizontal {
                            !top
                        } else {
                            !left
                        }
                    }
                }
            })
        })
    }

    /// The analytic fields at a window position: uv of a plane in perspective (so its
    /// fine derivatives change from row to row of a quad), a linear raw normal, a
    /// curved hpp, a depth ramp and a smooth colour; f64.
    struct Fields;
    impl Fields {
        fn uv(x: f64, y: f64) -> [f64; 2] {
            // A receding plane: 1 / w grows along y, so d(uv)/dx changes from row to
            // row of a quad by 2 to 10 times the tolerance of a fine derivative.
            let w = 1.0 + 0.1 * y;
            [0.05 * x / w, (0.01 * x + 0.04 * y) / w]
        }
        fn normal(x: f64, y: f64) -> [f64; 3] {
            [0.2 + 0.005 * x, -0.1 + 0.004 * y, 0.95]
        }
        fn hpp(x: f64, y: f64) -> [f64; 2] {
            [
                0.3 + 0.4 * (0.11 * x + 0.05 * y).sin(),
                0.2 * (0.09 * y).cos(),
            ]
        }
        fn depth(x: f64, y: f64) -> f64 {
            0.4 + 0.002 * x + 0.003 * y
        }
        fn colour(x: f64, y: f64) -> [f64; 3] {
            [
                0.45 + 0.3 * (0.07 * x).sin(),
                0.3 + 0.2 * (0.05 * y).cos(),
                0.2 + 0.1 * (0.03 * (x + y)).sin(),
            ]
        }
    }

    /// Deterministic hash to [0, 1).
    fn hash(a: u64, b: u64) -> f64 {
        let mut h = a.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ b.wrapping_mul(0xc2b2_ae3d_27d4_eb4f);
        h ^= h >> 31;
        h = h.wrapping_mul(0xbf58_476d_1ce4_e5b9);
        h ^= h >> 29;
        (h >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The standard normal quantile (Acklam's rational approximation, relative error
    /// 1.2e-9), i.e. `sqrt(2) erfinv(2u - 1)`.
    #[allow(clippy::excessive_precision)]
    fn normal_quantile(u: f64) -> f64 {
        const A: [f64; 6] = [
            -3.969683028665376e1,
            2.209460984245205e2,
            -2.759285104469687e2,
            1.383577518672690e2,
            -3.066479806614716e1,
            2.506628277459239,
        ];
        const B: [f64; 5] = [
            -5.447609879822406e1,
            1.615858368580409e2,
            -1.556989798598866e2,
            6.680131188771972e1,
            -1.328068155288572e1,
        ];
        const C: [f64; 6] = [
            -7.784894002430293e-3,
            -3.223964580411365e-1,
            -2.400758277161838,
            -2.549732539343734,
            4.374664141464968,
            2.938163982698783,
        ];
        const D: [f64; 4] = [
            7.784695709041462e-3,
            3.224671290700398e-1,
            2.445134137142996,
            3.754408661907416,
        ];
        let tail = |q: f64| {
            (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
                / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
        };
        if u < 0.02425 {
            tail((-2.0 * u.ln()).sqrt())
        } else if u > 1.0 - 0.02425 {
            -tail((-2.0 * (1.0 - u).ln()).sqrt())
        } else {
            let q = u - 0.5;
            let r = q * q;
            (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
                / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
        }
    }

    /// Cells a glint pixel draws, flakes expected in a cell, and its binomial spread.
    const CELLS: u64 = 4;
    const FLAKES: f64 = 50.0;

    /// The glint model of draw 1: each of [`CELLS`] cells of a pixel reflects
    /// `max(0, round(mu + sigma z))` flakes, z the normal quantile of the cell's hash
    /// (as the binomial draws of Zirr & Kaplanyan 2016); `D` is the count over its
    /// expectation. `sqrt2 = false` is the mistake: `erfinv(2u - 1)` without the
    /// `sqrt(2)`, a spread 0.71 times too narrow. `flip` adds one flake to cell 0.
    fn glint(x: u32, y: u32, sqrt2: bool, flip: bool) -> (f64, f64) {
        let sigma = (FLAKES * 0.9).sqrt();
        let mut sum = 0.0;
        for k in 0..CELLS {
            let u = hash((y * W + x) as u64, k + 1).clamp(1e-12, 1.0 - 1e-12);
            let z = normal_quantile(u) / if sqrt2 { 1.0 } else { std::f64::consts::SQRT_2 };
            sum += (FLAKES + sigma * z).round().max(0.0) + (flip && k == 0) as u32 as f64;
        }
        (sum / (CELLS as f64 * FLAKES), sum)
    }

    /// What one side does differently from the reference.
    #[derive(Clone, Copy)]
    struct Side {
        fill: Fill,
        /// Rounding noise: every value times `1 + k EPS`, k in -2..=2 from a hash.
        noise: bool,
        /// Pixels left uncovered: `(x0, y0, size)` of a square hole.
        hole: Option<(u32, u32, u32)>,
        /// `dpdxCoarse`/`dpdyCoarse` returned for the fine derivatives.
        coarse_for_fine: bool,
        /// One 8-bit step added to the colour of a 16x16 block.
        lsb_block: bool,
        /// Draw 1 has glints.
        glints: bool,
        glint_sqrt2: bool,
        /// Fraction of glint pixels with one flipped draw.
        glint_flips: f64,
    }

    const REFERENCE: Side = Side {
        fill: Fill::TopLeft,
        noise: false,
        hole: None,
        coarse_for_fine: false,
        lsb_block: false,
        glints: false,
        glint_sqrt2: true,
        glint_flips: 0.0,
    };
    /// A correct quadraster: the reference up to rounding.
    const CLEAN: Side = Side {
        noise: true,
        ..REFERENCE
    };

    /// The smallest colour above `c` whose 8-bit value is one more.
    fn one_lsb_up(c: f32) -> f32 {
        let want = tone_map_8bit(c, 1.0) + 1;
        let mut v = c;
        while tone_map_8bit(v, 1.0) < want {
            v = f32::from_bits(v.to_bits() + 64);
        }
        v
    }

    /// Every mode of one side, and (for the quadraster side) the geometry image.
    fn render(side: Side) -> (Vec<Vec<[f32; 4]>>, Vec<[f32; 4]>) {
        let n = (W * H) as usize;
        let mut modes = vec![vec![[0f32; 4]; n]; MODE_COUNT as usize];
        let mut geometry = vec![[-1f32, -1.0, 0.0, 0.0]; n];
        // A value at a lane: rounded to f32 once, then the side's noise.
        let val = |v: f64, x: u32, y: u32, salt: u64| -> f32 {
            let f = v as f32;
            if side.noise {
                let k = (hash((((y * W + x) as u64) << 8) | salt, 7) * 5.0).floor() - 2.0;
                f * (1.0 + k as f32 * EPS)
            } else {
                f
            }
        };
        let at = |x: u32, y: u32| (x as f64 + 0.5, y as f64 + 0.5);
        for y in 0..H {
            for x in 0..W {
                let i = (y * W + x) as usize;
                let Some(tri) = owner(side.fill, x, y) else {
                    continue;
                };
                if side.hole.is_some_and(|(hx, hy, s)| {
                    (hx..hx + s).contains(&x) && (hy..hy + s).contains(&y)
                }) {
                    continue;
                }
                let (qx, qy) = (x & !1, y & !1);
                // Fine: the other lane of this row (x) or column (y) of the quad;
                // coarse: the quad's top-left lane and its neighbours, for every lane.
                let fine = |f: &dyn Fn(f64, f64) -> f64, salt: u64| -> (f32, f32, f32, f32) {
                    let v = |px: u32, py: u32| {
                        let (fx, fy) = at(px, py);
                        val(f(fx, fy), px, py, salt)
                    };
                    let dx = v(qx + 1, y) - v(qx, y);
                    let dy = v(x, qy + 1) - v(x, qy);
                    let cdx = v(qx + 1, qy) - v(qx, qy);
                    let cdy = v(qx, qy + 1) - v(qx, qy);
                    if side.coarse_for_fine {
                        (cdx, cdy, cdx, cdy)
                    } else {
                        (dx, dy, cdx, cdy)
                    }
                };
                let (fx, fy) = at(x, y);
                modes[0][i] = [1.0, val(Fields::depth(fx, fy), x, y, 0), 1.0, 0.0];
                let u = fine(&|a, b| Fields::uv(a, b)[0], 1);
                let v = fine(&|a, b| Fields::uv(a, b)[1], 2);
                let uv = Fields::uv(fx, fy);
                modes[1][i] = [val(uv[0], x, y, 1), val(uv[1], x, y, 2), u.0, v.0];
                modes[2][i] = [u.1, v.1, u.2, v.3];
                let nrm = Fields::normal(fx, fy);
                let nd: Vec<_> = (0..3)
                    .map(|k| fine(&move |a, b| Fields::normal(a, b)[k], 3 + k as u64))
                    .collect();
                modes[3][i] = [
                    val(nrm[0], x, y, 3),
                    val(nrm[1], x, y, 4),
                    val(nrm[2], x, y, 5),
                    0.0,
                ];
                modes[4][i] = [nd[0].0, nd[1].0, nd[2].0, 0.0];
                modes[5][i] = [nd[0].1, nd[1].1, nd[2].1, 0.0];
                let hx = fine(&|a, b| Fields::hpp(a, b)[0], 6);
                let hy = fine(&|a, b| Fields::hpp(a, b)[1], 7);
                let hpp = Fields::hpp(fx, fy);
                modes[6][i] = [val(hpp[0], x, y, 6), val(hpp[1], x, y, 7), hx.0, hy.0];
                modes[7][i] = [hx.1, hy.1, hx.2, hy.3];
                // Colour: smooth, or on draw 1 with glints the glint model's D.
                let glints = side.glints && tri == 1;
                let colour_at = |px: u32, py: u32| -> [f64; 3] {
                    let (a, b) = at(px, py);
                    let c = Fields::colour(a, b);
                    if !glints {
                        return c;
                    }
                    let flip = hash((py * W + px) as u64, 99) < side.glint_flips;
                    let (d, _) = glint(px, py, side.glint_sqrt2, flip);
                    c.map(|c| 0.05 + 0.5 * c * d)
                };
                let c = colour_at(x, y);
                let lsb =
                    side.lsb_block && tri == 0 && (12..28).contains(&x) && (24..40).contains(&y);
                let rgb: [f32; 3] = std::array::from_fn(|k| {
                    let v = val(c[k], x, y, 8 + k as u64);
                    if lsb {
                        one_lsb_up(v)
                    } else {
                        v
                    }
                });
                modes[8][i] = [rgb[0], rgb[1], rgb[2], 1.0];
                let fw = |k: usize| {
                    let v = |px: u32, py: u32| colour_at(px, py)[k] as f32;
                    (v(qx + 1, y) - v(qx, y)).abs() + (v(x, qy + 1) - v(x, qy)).abs()
                };
                let z = |px: u32, py: u32| {
                    let (a, b) = at(px, py);
                    Fields::depth(a, b) as f32
                };
                let fz = (z(qx + 1, y) - z(qx, y)).abs() + (z(x, qy + 1) - z(x, qy)).abs();
                modes[9][i] = [fw(0), fw(1), fw(2), fz];
                if glints {
                    let flip = hash((y * W + x) as u64, 99) < side.glint_flips;
                    let (d, sum) = glint(x, y, side.glint_sqrt2, flip);
                    modes[10][i] = [d as f32, sum as f32, CELLS as f32, 0.0];
                }
                geometry[i] = [tri as f32, 0.0, 2.0, 2.0];
            }
        }
        (modes, geometry)
    }

    fn draw(tri: usize, glints: bool) -> GpuDraw {
        let ident = glam::Mat4::IDENTITY.to_cols_array_2d();
        let ndc = |(x, y): (f64, f64)| {
            [
                (2.0 * x / W as f64 - 1.0) as f32,
                (1.0 - 2.0 * y / H as f64) as f32,
                0.5,
            ]
        };
        GpuDraw {
            positions: TRIS[tri].iter().map(|&p| ndc(p)).collect(),
            normals: Vec::new(),
            uvs: Vec::new(),
            tangents: Vec::new(),
            indices: vec![0, 1, 2],
            mvp: ident,
            model: ident,
            normal_matrix: ident,
            material: GpuMaterial {
                base_color: [0.6, 0.5, 0.4],
                roughness: 0.5,
                metallic: 0.0,
                specular: 0.04,
                general: glints,
                ndf: GpuNdf::Ggx,
                alpha2: [0.25, 0.25],
                specular_aa: GpuSpecularAa::None,
                uv_scale: [1.0, 1.0],
                glints: glints.then(|| {
                    GpuGlints::new(
                        GlintMethod::ZirrKaplanyan16Stable,
                        zirr_kaplanyan16::GLITTER,
                    )
                }),
            },
        }
    }

    /// The report of `cpu` against the reference, draw 1 with glints when `glints`.
    fn report(cpu: Side, glints: bool) -> Report {
        let frame = GpuFrame {
            width: W,
            height: H,
            eye: [0.0, 0.0, 1.0],
            background: [0.0; 3],
            ambient: [0.0; 3],
            lights: vec![GpuLight::Directional {
                direction: [0.0, 0.0, -1.0],
                color: [1.0; 3],
                intensity: 1.0,
            }],
            draws: vec![draw(0, false), draw(1, glints)],
            cull_back_faces: false,
        };
        let (gpu, _) = render(Side {
            glints,
            ..REFERENCE
        });
        let (cpu, geometry) = render(Side { glints, ..cpu });
        let filter = vec![[0f32; 4]; (W * H) as usize];
        compare("synthetic", "none", &frame, &cpu, &gpu, &geometry, &filter)
    }

    /// `report`'s failures, which must be non-empty and each name one of `expect`.
    fn fails(r: &Report, expect: &[&str]) -> Vec<String> {
        let f = r.failures();
        assert!(!f.is_empty(), "the planted fault passed:\n{r}");
        for line in &f {
            assert!(
                expect.iter().any(|e| line.starts_with(e)),
                "unexpected failure {line:?}; expected one of {expect:?}\n{r}"
            );
        }
        f
    }

    #[test]
    fn clean_pairs_agree() {
        for glints in [false, true] {
            let r = report(CLEAN, glints);
            assert!(r.failures().is_empty(), "a clean pair disagrees:\n{r}");
            assert_eq!(r.coverage.only_quadraster + r.coverage.only_wgpu, 0);
            // Every asserted row saw pixels and stayed well inside its tolerance.
            for row in r.rows.iter().filter(|r| r.check.asserted) {
                assert!(row.interior.pixels > 1000, "{}", row.check.name);
                assert!(
                    row.interior.max_ratio < 0.5,
                    "{}: {}",
                    row.check.name,
                    row.interior.max_ratio
                );
            }
            assert!(r.colour.pixels > 500 && r.colour.max_ratio < 0.5, "{r}");
        }
        // Glints with flipped draws at 2% of their pixels (an unbiased redraw, as
        // rounding causes) agree too; the flips show in the count sum (mode 10).
        let r = report(
            Side {
                glint_flips: 0.02,
                ..CLEAN
            },
            true,
        );
        assert!(r.failures().is_empty(), "{r}");
        assert!(r.colour.glint.count_differs > 0, "{r}");
    }

    #[test]
    fn a_coverage_hole_fails() {
        let r = report(
            Side {
                hole: Some((30, 30, 3)),
                ..CLEAN
            },
            false,
        );
        let f = fails(&r, &["coverage"]);
        assert!(f[0].contains("quadraster only 0, wgpu only 9"), "{}", f[0]);
        // The budget is COVERAGE_FLOOR pixels at this size: a hole that small passes.
        assert_eq!(budget(COVERAGE_RATE, r.covered()), COVERAGE_FLOOR);
        let r = report(
            Side {
                hole: Some((30, 30, 2)),
                ..CLEAN
            },
            false,
        );
        assert!(r.failures().is_empty(), "{r}");
    }

    #[test]
    fn a_bottom_right_fill_rule_fails() {
        // Left and top edges lost, right and bottom gained: a row and a column each.
        let r = report(
            Side {
                fill: Fill::BottomRight,
                ..CLEAN
            },
            false,
        );
        fails(&r, &["coverage"]);
        let c = &r.coverage;
        assert!(c.only_quadraster >= 40 && c.only_wgpu >= 40, "{c:?}");
    }

    #[test]
    fn coarse_derivatives_for_fine_fail() {
        let r = report(
            Side {
                coarse_for_fine: true,
                ..CLEAN
            },
            false,
        );
        let f = fails(&r, &["ddx_fine", "ddy_fine"]);
        // uv and hpp curve across a quad, so both of their fine derivatives fail; the
        // normal is linear (coarse equals fine) and passes.
        for name in [
            "ddx_fine(uv)",
            "ddy_fine(uv)",
            "ddx_fine(hpp)",
            "ddy_fine(hpp)",
        ] {
            assert!(
                f.iter().any(|l| l.starts_with(name)),
                "{name} not caught: {f:?}"
            );
        }
        assert!(!f.iter().any(|l| l.contains("normal")), "{f:?}");
    }

    #[test]
    fn a_one_lsb_colour_change_fails() {
        let r = report(
            Side {
                lsb_block: true,
                ..CLEAN
            },
            false,
        );
        fails(&r, &["colour:"]);
        // The 8-bit check allows one LSB anywhere: the float colour check catches it.
        assert_eq!(r.colour.off_by_more, 0);
        assert!(
            r.colour.off_by_one >= 256 && r.colour.over_tol >= 256,
            "{r}"
        );
    }

    #[test]
    fn a_missing_sqrt2_in_the_glint_draw_fails() {
        let r = report(
            Side {
                glint_sqrt2: false,
                ..CLEAN
            },
            true,
        );
        fails(&r, &["glint"]);
        let g = &r.colour.glint;
        assert!(g.count_differs * 2 > g.pixels, "{g:?}");
        // The smooth pixels of draw 0 still agree.
        assert_eq!(r.colour.over_tol, 0);
    }

    /// A scene's measured budgets apply at its measured size only; a tenfold
    /// regression of brushed_sphere's over-tolerance pixels, within the model's 5%,
    /// fails them.
    #[test]
    fn measured_glint_budgets_are_per_scene_and_size() {
        let (b, measured) = glint_budget("brushed_sphere.toml", 320, 240);
        assert!(measured);
        assert_eq!(
            glint_budget("brushed_sphere.toml", 640, 480),
            (GLINT_MODEL, false)
        );
        assert!(glint_budget("default.toml [kaplanyan16]", 320, 240).1);
        for &(_, _, _, b) in GLINT_BUDGETS {
            assert!(b.over_tol <= GLINT_MODEL.over_tol);
            assert!(b.lsb <= GLINT_MODEL.lsb);
            assert!(b.mean_rel <= GLINT_MODEL.mean_rel);
        }
        let g = Glint {
            pixels: 26684,
            over_tol: 10,
            mean_abs: 1.75e-4,
            mean_colour: 1.0,
            ..Glint::default()
        };
        assert!(g.failures(&GLINT_MODEL).is_empty());
        let f = g.failures(&b);
        assert!(
            f.len() == 1 && f[0].starts_with("glint colour: 10 of"),
            "{f:?}"
        );
    }
}
