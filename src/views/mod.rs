//! Debug and teaching views: what the rasterizer did, pixel by pixel.
//!
//! Each view renders raw data (written as is to EXR) and a display image (PNG) that
//! a person reads at a glance: false colours for signed quantities (a blue-white-red
//! diverging map, Moreland 2009, scaled to the largest magnitude, which the legend
//! states), a heat map for counts, the quad checkerboard for the quad grid.
//!
//! This file holds the [`View`] enum with its names, the colour maps the views share
//! and [`magnify`]; each view family lives in its own file with its fragment shader,
//! its display mapping and its legend, and [`crate::render::Renderer::render`]
//! dispatches on [`View`] to it:
//! - `color.rs`: the colour view, the quad grid and the helper lanes (all three draw
//!   the materials' standard shader into the renderer's kept target);
//! - `depth.rs`: the depth buffer, displayed as linear view distance;
//! - `surface.rs`: the interpolated normal, the uv and the coverage (front and back
//!   faces);
//! - `overdraw.rs`: fragments per pixel with the depth test off;
//! - `glint.rs`: the glint views (count, cells, level, footprint);
//! - `deferred.rs`: the G-buffer's channels and the deferred lighting pass's edge
//!   quads;
//! - `derivative.rs`: `ddx`/`ddy`/`fwidth` of a shader quantity, in false colour
//!   ([`DerivativeKind`], [`Quantity`]).

pub(crate) mod color;
pub(crate) mod deferred;
pub(crate) mod depth;
pub(crate) mod derivative;
pub(crate) mod glint;
pub(crate) mod overdraw;
pub(crate) mod surface;

pub use color::{helper_images, quad_grid};
pub use derivative::{half_vector, DerivativeKind, Quantity};
pub use glint::{footprint_overlay, FOOTPRINT_SPACING};

use crate::error::Error;
use crate::frame::{draw_scene, FrameOptions, ObjectShader, PreparedScene, Rendered};
use crate::raster::{DrawBuffers, DrawOptions, DrawStats, PipelineState};
use crate::resolve::Encoding;
use crate::target::{Image, Target};

/// The colour target and draw buffers a [`crate::render::Renderer`] keeps between
/// frames, lent to a view: a view switch draws into them instead of allocating a
/// frame's target and buffers (the next colour frame clears the target again).
pub(crate) struct Kept<'a> {
    pub target: &'a mut Option<Target>,
    pub buffers: &'a mut DrawBuffers,
}

/// `kept`'s target cleared to `clear` (depth to 1, invocation counting off), or a
/// new one where it has another size. The clear is written by the draws' tile
/// workers ([`Target::clear_in_next_draw`]); a frame with no draws has it written by
/// the draw call (`crate::frame::draw_scene_then`).
pub(crate) fn clear_kept(
    kept: &mut Option<Target>,
    w: u32,
    h: u32,
    clear: [f32; 4],
) -> &mut Target {
    match kept {
        Some(t) if t.width() == w && t.height() == h => t.clear_in_next_draw(clear),
        _ => *kept = Some(Target::new(w, h, clear)),
    }
    kept.as_mut().expect("set above")
}

/// The pipeline state of a view's draws: the default (depth test and write on,
/// no blending) with the options' culling.
fn pipeline(opts: &FrameOptions) -> PipelineState {
    PipelineState {
        cull: opts.cull,
        ..PipelineState::default()
    }
}

/// A debug view's data: every object drawn with `shader(i)` under `state` into a
/// target cleared to zero, resolved.
fn draw_data<'s>(
    ctx: &PreparedScene<'_>,
    state: &PipelineState,
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
    shader: impl Fn(usize) -> ObjectShader<'s>,
    kept: &mut Kept<'_>,
) -> Result<(Image, DrawStats), Error> {
    let (target, stats) = draw_kept(ctx, state, progress, shader, kept)?;
    Ok((target.resolve_color(), stats))
}

/// Every object drawn with `shader(i)` under `state` into `kept`'s target cleared to
/// zero; the target is left in `kept`.
fn draw_kept<'k, 's>(
    ctx: &PreparedScene<'_>,
    state: &PipelineState,
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
    shader: impl Fn(usize) -> ObjectShader<'s>,
    kept: &'k mut Kept<'_>,
) -> Result<(&'k Target, DrawStats), Error> {
    let target = clear_kept(kept.target, ctx.scene.width, ctx.scene.height, [0.0; 4]);
    let stats = draw_scene(
        ctx,
        target,
        state,
        shader,
        DrawOptions {
            progress,
            buffers: Some(&mut *kept.buffers),
        },
    )?;
    Ok((target, stats))
}

/// The distance views' grey: white at `lo`, dark (0.15) at `hi`, white where the range
/// is empty.
fn distance_grey(d: f32, lo: f32, hi: f32) -> [f32; 4] {
    let t = if hi > lo { (d - lo) / (hi - lo) } else { 0.0 };
    let v = 1.0 - 0.85 * t;
    [v, v, v, 1.0]
}

/// A debug view's result: raw `data`, the `display` image a PNG shows, and the
/// legend.
fn display_only(data: Image, display: Image, legend: String, stats: DrawStats) -> Rendered {
    Rendered {
        data,
        display_image: Some(display),
        encoding: Encoding::Display,
        legend: Some(legend),
        stats,
    }
}

/// A view of a scene.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum View {
    /// Shaded colour (linear radiance), the default.
    #[default]
    Color,
    /// `z / w` as stored in the depth buffer.
    Depth,
    /// The interpolated world normal, normalised.
    Normal,
    /// Texture coordinates (display: their fractional part in red and green).
    Uv,
    /// Covered pixels: front faces white, back faces orange.
    Coverage,
    /// Fragments per pixel with the depth test off.
    Overdraw,
    /// Pixels that ran only as helper lanes (magenta) next to covered ones (grey).
    Helpers,
    /// Shaded colour with alternate quads darkened and tile borders drawn.
    QuadGrid,
    /// A derivative of a quantity, in false colour.
    Derivative(DerivativeKind, Quantity),
    /// Glint cells evaluated per pixel (first light), as a heat map.
    GlintCells,
    /// The glint grid level chosen per pixel (fractional), as a heat map.
    GlintLevel,
    /// The shaded image with each sample pixel's uv footprint drawn in units of the
    /// glint grid's cell.
    GlintFootprint,
    /// Microdetails drawn reflecting toward `h` per pixel (first light; the sum of
    /// the counts of the cells visited, Zirr & Kaplanyan 2016), on a log heat map.
    GlintCount,
    /// The G-buffer's shading normal (deferred geometry pass).
    GBufferNormal,
    /// The G-buffer's view distance.
    GBufferDepth,
    /// What the G-buffer feeds the NDF filter (the source's footprint or roughness).
    GBufferFootprint,
    /// The deferred lighting pass's quads by what their lanes hold (edges in colour).
    DeferredEdges,
}

impl View {
    /// The view with its derivative's quantity set to `quantity` (other views have none).
    pub fn with_quantity(self, quantity: Quantity) -> View {
        match self {
            View::Derivative(kind, _) => View::Derivative(kind, quantity),
            v => v,
        }
    }
    /// A short name for file names and reports.
    pub fn slug(self) -> String {
        match self {
            View::Color => "color".into(),
            View::Depth => "depth".into(),
            View::Normal => "normal".into(),
            View::Uv => "uv".into(),
            View::Coverage => "coverage".into(),
            View::Overdraw => "overdraw".into(),
            View::Helpers => "helpers".into(),
            View::QuadGrid => "quad-grid".into(),
            View::Derivative(k, q) => format!("{}-{}", k.name(), q.name()),
            View::GlintCells => "glint-cells".into(),
            View::GlintLevel => "glint-level".into(),
            View::GlintFootprint => "glint-footprint".into(),
            View::GlintCount => "glint-count".into(),
            View::GBufferNormal => "gbuffer-normal".into(),
            View::GBufferDepth => "gbuffer-depth".into(),
            View::GBufferFootprint => "gbuffer-footprint".into(),
            View::DeferredEdges => "deferred-edges".into(),
        }
    }
}

/// Moreland's cool-warm diverging map at `t` in [-1, 1] (display values).
pub fn diverging(t: f32) -> [f32; 3] {
    let cold = [0.230, 0.299, 0.754];
    let mid = [0.865, 0.865, 0.865];
    let warm = [0.706, 0.016, 0.150];
    let t = if t.is_finite() {
        t.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let (a, b, s) = if t < 0.0 {
        (mid, cold, -t)
    } else {
        (mid, warm, t)
    };
    std::array::from_fn(|i| a[i] + (b[i] - a[i]) * s)
}

/// A heat map for `t` in [0, 1]: black, purple, orange, yellow, white.
pub fn heat(t: f32) -> [f32; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [0.0, 0.0, 0.0],
        [0.35, 0.05, 0.5],
        [0.9, 0.3, 0.1],
        [1.0, 0.85, 0.1],
        [1.0, 1.0, 1.0],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    } * 4.0;
    let i = (t as usize).min(3);
    let f = t - i as f32;
    std::array::from_fn(|c| STOPS[i][c] + (STOPS[i + 1][c] - STOPS[i][c]) * f)
}

/// Display image of signed values in channel 0 where channel 3 (coverage) is set, with
/// the scale used: the 98th percentile of the finite magnitudes, so that a few extreme
/// pixels (a horizon, a grazing silhouette) do not wash out the rest; larger values
/// saturate.
pub fn false_color_signed(data: &Image) -> (Image, f32) {
    let mut mags: Vec<f32> = data
        .pixels
        .iter()
        .filter(|p| p[3] > 0.0 && p[0].is_finite())
        .map(|p| p[0].abs())
        .collect();
    mags.sort_by(f32::total_cmp);
    let scale = if mags.is_empty() {
        0.0
    } else {
        mags[((mags.len() - 1) as f32 * 0.98) as usize]
    };
    let inv = if scale > 0.0 { 1.0 / scale } else { 0.0 };
    let mut out = Image::new(data.width, data.height, [0.0, 0.0, 0.0, 1.0]);
    for (o, p) in out.pixels.iter_mut().zip(&data.pixels) {
        if p[3] > 0.0 {
            let c = diverging(p[0] * inv);
            *o = [c[0], c[1], c[2], 1.0];
        }
    }
    (out, scale)
}

/// Crops `(x, y, w, h)` out of a display image and enlarges it `zoom` times (nearest),
/// drawing pixel borders faintly and quad borders (every 2 pixels, on even
/// coordinates) darker, so a reader can count lanes.
pub fn magnify(img: &Image, x: u32, y: u32, w: u32, h: u32, zoom: u32) -> Image {
    let w = w.min(img.width.saturating_sub(x));
    let h = h.min(img.height.saturating_sub(y));
    let zoom = zoom.max(1);
    let mut out = Image::new(w * zoom, h * zoom, [0.0, 0.0, 0.0, 1.0]);
    for oy in 0..h * zoom {
        for ox in 0..w * zoom {
            let (sx, sy) = (x + ox / zoom, y + oy / zoom);
            let mut p = img.get(sx, sy);
            if zoom >= 4 {
                let on_pixel_edge = ox % zoom == 0 || oy % zoom == 0;
                let on_quad_edge =
                    (ox % zoom == 0 && sx % 2 == 0) || (oy % zoom == 0 && sy % 2 == 0);
                let k = if on_quad_edge {
                    0.25
                } else if on_pixel_edge {
                    0.75
                } else {
                    1.0
                };
                for c in &mut p[..3] {
                    *c *= k;
                }
            }
            out.set(ox, oy, p);
        }
    }
    out
}

/// Display image of counts in channel 0, with the largest count.
pub fn heat_map(data: &Image) -> (Image, f32) {
    let max = data.pixels.iter().map(|p| p[0]).fold(0.0f32, f32::max);
    let mut out = Image::new(data.width, data.height, [0.0, 0.0, 0.0, 1.0]);
    for (o, p) in out.pixels.iter_mut().zip(&data.pixels) {
        if p[0] > 0.0 {
            let c = heat(0.15 + 0.85 * p[0] / max);
            *o = [c[0], c[1], c[2], 1.0];
        }
    }
    (out, max)
}

impl crate::name::Named for View {
    const WHAT: &'static str = "view";
    /// The derivative views by the quantity `uv.x`; [`View::with_quantity`] picks another.
    const NAMES: &'static [(&'static str, View)] = &[
        ("color", View::Color),
        ("depth", View::Depth),
        ("normal", View::Normal),
        ("uv", View::Uv),
        ("coverage", View::Coverage),
        ("overdraw", View::Overdraw),
        ("helpers", View::Helpers),
        ("quad-grid", View::QuadGrid),
        (
            "ddx-fine",
            View::Derivative(DerivativeKind::DdxFine, Quantity::UvX),
        ),
        (
            "ddy-fine",
            View::Derivative(DerivativeKind::DdyFine, Quantity::UvX),
        ),
        (
            "ddx-coarse",
            View::Derivative(DerivativeKind::DdxCoarse, Quantity::UvX),
        ),
        (
            "ddy-coarse",
            View::Derivative(DerivativeKind::DdyCoarse, Quantity::UvX),
        ),
        (
            "fwidth",
            View::Derivative(DerivativeKind::Fwidth, Quantity::UvX),
        ),
        ("glint-cells", View::GlintCells),
        ("glint-level", View::GlintLevel),
        ("glint-footprint", View::GlintFootprint),
        ("glint-count", View::GlintCount),
        ("gbuffer-normal", View::GBufferNormal),
        ("gbuffer-depth", View::GBufferDepth),
        ("gbuffer-footprint", View::GBufferFootprint),
        ("deferred-edges", View::DeferredEdges),
    ];
}
crate::name::from_str_by_name!(View);
