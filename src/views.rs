//! Debug and teaching views: what the rasterizer did, pixel by pixel.
//!
//! Each view renders raw data (written as is to EXR) and a display image (PNG) that
//! a person reads at a glance: false colours for signed quantities (a blue-white-red
//! diverging map, Moreland 2009, scaled to the largest magnitude, which the legend
//! states), a heat map for counts, the quad checkerboard for the quad grid.

use glam::Vec3;

use crate::quad::{Derivatives, Quad, F4, V3};
use crate::shading::frame::{normalize_or, orthonormal_basis, slope_space_half_vector};
use crate::shading::standard::{ShaderLight, Surface};
use crate::target::{Image, Invocations, TILE_SIZE};

/// Which derivative a derivative view shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DerivativeKind {
    DdxFine,
    DdyFine,
    DdxCoarse,
    DdyCoarse,
    /// `|ddx_fine| + |ddy_fine|`.
    Fwidth,
}

impl DerivativeKind {
    /// Applies the derivative.
    #[inline]
    pub fn apply(self, v: F4) -> F4 {
        match self {
            DerivativeKind::DdxFine => v.ddx_fine(),
            DerivativeKind::DdyFine => v.ddy_fine(),
            DerivativeKind::DdxCoarse => v.ddx_coarse(),
            DerivativeKind::DdyCoarse => v.ddy_coarse(),
            DerivativeKind::Fwidth => v.fwidth(),
        }
    }
    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            DerivativeKind::DdxFine => "ddx-fine",
            DerivativeKind::DdyFine => "ddy-fine",
            DerivativeKind::DdxCoarse => "ddx-coarse",
            DerivativeKind::DdyCoarse => "ddy-coarse",
            DerivativeKind::Fwidth => "fwidth",
        }
    }
}

/// A scalar a shader computes, whose derivatives the views and the inspector show.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    UvX,
    UvY,
    /// `z / w`.
    Depth,
    NormalX,
    NormalY,
    NormalZ,
    PositionX,
    PositionY,
    PositionZ,
    /// Slope-space half vector of the first light (Kaplanyan et al. 2016), x and y.
    HppX,
    HppY,
    /// `n . h` for the first light.
    NDotH,
}

impl Quantity {
    /// Every quantity with its name.
    pub const ALL: [(&'static str, Quantity); 12] = [
        ("uv.x", Quantity::UvX),
        ("uv.y", Quantity::UvY),
        ("depth", Quantity::Depth),
        ("normal.x", Quantity::NormalX),
        ("normal.y", Quantity::NormalY),
        ("normal.z", Quantity::NormalZ),
        ("position.x", Quantity::PositionX),
        ("position.y", Quantity::PositionY),
        ("position.z", Quantity::PositionZ),
        ("hpp.x", Quantity::HppX),
        ("hpp.y", Quantity::HppY),
        ("ndoth", Quantity::NDotH),
    ];

    /// Parses a name such as `uv.x`.
    pub fn parse(s: &str) -> Option<Quantity> {
        Self::ALL.iter().find(|(n, _)| *n == s).map(|(_, q)| *q)
    }
    /// The name.
    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(_, q)| *q == self)
            .map(|(n, _)| *n)
            .unwrap_or("?")
    }
    /// Evaluates the quantity on a quad (all four lanes, helpers included).
    pub fn evaluate(self, q: &Quad, eye: Vec3, light: Option<&ShaderLight>) -> F4 {
        let s = Surface::from_quad(q);
        match self {
            Quantity::UvX => s.uv.x,
            Quantity::UvY => s.uv.y,
            Quantity::Depth => q.depth,
            Quantity::NormalX => s.raw_normal.x,
            Quantity::NormalY => s.raw_normal.y,
            Quantity::NormalZ => s.raw_normal.z,
            Quantity::PositionX => s.position.x,
            Quantity::PositionY => s.position.y,
            Quantity::PositionZ => s.position.z,
            Quantity::HppX | Quantity::HppY | Quantity::NDotH => {
                let (hpp, ndh) = half_vector(&s, eye, light);
                match self {
                    Quantity::HppX => hpp.0,
                    Quantity::HppY => hpp.1,
                    _ => ndh,
                }
            }
        }
    }
}

/// The slope-space half vector `(x, y)` and `n . h` of the first light at a surface.
pub fn half_vector(s: &Surface, eye: Vec3, light: Option<&ShaderLight>) -> ((F4, F4), F4) {
    let n = s.normal;
    let v = normalize_or(V3::splat(eye) - s.position, n);
    let l = match light {
        Some(light) => light.incident(s.position).0,
        None => v,
    };
    let h = normalize_or(l + v, n);
    let (t, b) = orthonormal_basis(n);
    let hpp = slope_space_half_vector(h, n, t, b);
    ((hpp.x, hpp.y), n.dot(h))
}

/// A view of a scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// Shaded colour (linear radiance).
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
}

impl View {
    /// Parses a CLI view name; derivative views take `quantity`.
    pub fn parse(name: &str, quantity: Quantity) -> Option<View> {
        Some(match name {
            "color" | "colour" => View::Color,
            "depth" => View::Depth,
            "normal" => View::Normal,
            "uv" => View::Uv,
            "coverage" => View::Coverage,
            "overdraw" => View::Overdraw,
            "helpers" => View::Helpers,
            "quad-grid" => View::QuadGrid,
            "ddx-fine" => View::Derivative(DerivativeKind::DdxFine, quantity),
            "ddy-fine" => View::Derivative(DerivativeKind::DdyFine, quantity),
            "ddx-coarse" => View::Derivative(DerivativeKind::DdxCoarse, quantity),
            "ddy-coarse" => View::Derivative(DerivativeKind::DdyCoarse, quantity),
            "fwidth" => View::Derivative(DerivativeKind::Fwidth, quantity),
            "glint-cells" => View::GlintCells,
            "glint-level" => View::GlintLevel,
            "glint-footprint" => View::GlintFootprint,
            "glint-count" => View::GlintCount,
            _ => return None,
        })
    }
    /// Every view name the CLI accepts.
    pub const NAMES: [&'static str; 17] = [
        "color",
        "depth",
        "normal",
        "uv",
        "coverage",
        "overdraw",
        "helpers",
        "quad-grid",
        "ddx-fine",
        "ddy-fine",
        "ddx-coarse",
        "ddy-coarse",
        "fwidth",
        "glint-cells",
        "glint-level",
        "glint-footprint",
        "glint-count",
    ];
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

/// The helper-lane display: covered pixels grey (shaded luminance), pixels that ran
/// only as helpers magenta, the rest black. Data: (helper count, written count, 0, 1).
pub fn helper_images(shaded_display: &Image, counts: &[Invocations]) -> (Image, Image) {
    let mut data = Image::new(
        shaded_display.width,
        shaded_display.height,
        [0.0, 0.0, 0.0, 1.0],
    );
    let mut display = data.clone();
    for (i, c) in counts.iter().enumerate() {
        data.pixels[i] = [c.helper as f32, c.written as f32, 0.0, 1.0];
        display.pixels[i] = if c.written > 0 {
            let p = shaded_display.pixels[i];
            let l = 0.25 + 0.5 * (0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]).clamp(0.0, 1.0);
            [l, l, l, 1.0]
        } else if c.helper > 0 {
            [1.0, 0.1, 0.85, 1.0]
        } else {
            [0.0, 0.0, 0.0, 1.0]
        };
    }
    (data, display)
}

/// Darkens alternate quads (a 2x2 checkerboard) and draws tile borders in red.
pub fn quad_grid(display: &Image) -> Image {
    let mut out = display.clone();
    for y in 0..out.height {
        for x in 0..out.width {
            let mut p = out.get(x, y);
            if ((x / 2) + (y / 2)) % 2 == 1 {
                for c in &mut p[..3] {
                    *c *= 0.6;
                }
            }
            if x % TILE_SIZE == 0 || y % TILE_SIZE == 0 {
                p = [0.9, 0.1, 0.1, 1.0];
            }
            out.set(x, y, p);
        }
    }
    out
}

/// Spacing of the footprint glyphs of [`View::GlintFootprint`], in pixels.
pub const FOOTPRINT_SPACING: u32 = 40;

/// Draws, at every [`FOOTPRINT_SPACING`]-th pixel where a glint material was shaded,
/// the pixel's uv footprint (the ellipse with conjugate semi-axes `ddx(uv)` and
/// `ddy(uv)`) over a grey square of one cell of the finer glint grid, both in cell
/// units with u to the right and v down. The level rule aims for a footprint one to
/// two cells wide; a long ellipse is an anisotropic footprint, covered along its
/// length. `ddx_uv` and `ddy_uv` hold the derivatives in channels 0 and 1 and coverage
/// in channel 3; `levels` the fractional level in channel 0.
pub fn footprint_overlay(display: &Image, ddx_uv: &Image, ddy_uv: &Image, levels: &Image) -> Image {
    use tiny_skia::{Color, Paint, PathBuilder, Pixmap, Rect, Stroke, Transform};
    let (w, h) = (display.width, display.height);
    let mut pm = Pixmap::new(w, h).expect("non-zero size");
    for (px, p) in pm.pixels_mut().iter_mut().zip(&display.pixels) {
        let c = p.map(|v| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8);
        *px = tiny_skia::PremultipliedColorU8::from_rgba(c[0], c[1], c[2], 255).unwrap();
    }
    let half = FOOTPRINT_SPACING as f32 * 0.3;
    let mut grey = Paint::default();
    grey.set_color(Color::from_rgba(0.85, 0.85, 0.85, 0.35).unwrap());
    let mut yellow = Paint::default();
    yellow.set_color(Color::from_rgba(1.0, 0.85, 0.1, 1.0).unwrap());
    yellow.anti_alias = true;
    let stroke = Stroke {
        width: 1.5,
        ..Stroke::default()
    };
    let mut y = FOOTPRINT_SPACING / 2;
    while y < h {
        let mut x = FOOTPRINT_SPACING / 2;
        while x < w {
            let (dx, dy, level) = (ddx_uv.get(x, y), ddy_uv.get(x, y), levels.get(x, y)[0]);
            if dx[3] > 0.0 && level.is_finite() {
                let cell = level.floor().exp2();
                let (cx, cy) = (x as f32, y as f32);
                if let Some(r) = Rect::from_xywh(cx - half, cy - half, 2.0 * half, 2.0 * half) {
                    pm.fill_rect(r, &grey, Transform::identity(), None);
                }
                // p(t) = ddx cos t + ddy sin t, in cells; a cell is the square's side.
                let k = 2.0 * half / cell;
                let mut pb = PathBuilder::new();
                for i in 0..=48 {
                    let t = i as f32 / 48.0 * std::f32::consts::TAU;
                    let (c, s) = (t.cos(), t.sin());
                    let ex = (cx + (dx[0] * c + dy[0] * s) * k).clamp(-1e4, 1e4);
                    let ey = (cy + (dx[1] * c + dy[1] * s) * k).clamp(-1e4, 1e4);
                    if i == 0 {
                        pb.move_to(ex, ey);
                    } else {
                        pb.line_to(ex, ey);
                    }
                }
                if let Some(path) = pb.finish() {
                    pm.stroke_path(&path, &yellow, &stroke, Transform::identity(), None);
                }
            }
            x += FOOTPRINT_SPACING;
        }
        y += FOOTPRINT_SPACING;
    }
    let mut out = display.clone();
    for (o, p) in out.pixels.iter_mut().zip(pm.pixels()) {
        *o = [
            p.red() as f32 / 255.0,
            p.green() as f32 / 255.0,
            p.blue() as f32 / 255.0,
            1.0,
        ];
    }
    out
}
