//! The glint views: what the glint methods computed, pixel by pixel (first light).
//!
//! - glint-count: microdetails drawn reflecting toward `h` per pixel, the sum of the
//!   counts of the cells visited (Zirr & Kaplanyan 2016 materials only), on a log
//!   heat map; the legend gives the mean, the maximum and the share of glint pixels
//!   that draw none.
//! - glint-cells: the glint cells evaluated per pixel, on a heat map, with their
//!   histogram in the legend.
//! - glint-level: the glint grid level chosen per pixel (fractional, log2 of the cell
//!   size in uv), on a heat map between the smallest and the largest.
//! - glint-footprint: the shaded image with, every [`FOOTPRINT_SPACING`] pixels, the
//!   pixel's uv footprint drawn over one cell of the finer glint grid
//!   ([`footprint_overlay`]).
//!
//! The cells, level and footprint views probe the glint method's input and output at
//! every glint pixel (`StandardShader::glint_probe`); pixels of other materials stay
//! black, and a scene with no glint material is an error naming the view.

use super::display_only;
use crate::error::{parameter, Error};
use crate::frame::{
    display_of_radiance, draw_scene, FrameOptions, ObjectShader, PreparedScene, Rendered,
};
use crate::quad::Quad;
use crate::raster::DrawOptions;
use crate::shading::glints::{GlintInput, GlintOutput};
use crate::target::{Image, Target};
use crate::views::View;
use crate::wide::{F4, V4};

/// Renders `View::GlintCount`.
pub(crate) fn render_count(
    ctx: &PreparedScene<'_>,
    opts: &FrameOptions,
    kept: &mut super::Kept<'_>,
) -> Result<Rendered, Error> {
    let (w, h) = (ctx.scene.width, ctx.scene.height);
    // (sum of the cells' reflecting counts, cells, 0, glint lane) per pixel.
    let shader = |i: usize| -> ObjectShader<'_> {
        let shader = ctx.standard_shader(ctx.scene.objects[i].material);
        let zk16 = shader
            .material
            .glints
            .is_some_and(|g| g.method.is_zirr_kaplanyan16());
        Box::new(move |q: &Quad| {
            if !zk16 {
                return V4::default();
            }
            let mut v = V4::new(F4::ZERO, F4::ZERO, F4::ZERO, F4::ONE);
            for l in 0..4 {
                let cells = shader.glint_cell_draws(q, l);
                v.x.0[l] = cells.iter().map(|(_, d)| d.count).sum();
                v.y.0[l] = cells.len() as f32;
            }
            v
        })
    };
    let (data, stats) = super::draw_data(ctx, &super::pipeline(opts), opts.progress, shader, kept)?;
    let lit: Vec<f32> = data
        .pixels
        .iter()
        .filter(|p| p[3] > 0.0)
        .map(|p| p[0])
        .collect();
    if lit.is_empty() {
        return Err(parameter(
            "--view",
            "glint-count: no material of this scene has Zirr & Kaplanyan 2016 glints".to_string(),
        ));
    }
    let max = lit.iter().fold(0.0f32, |a, &b| a.max(b));
    let zero = lit.iter().filter(|&&c| c == 0.0).count();
    let mean = lit.iter().map(|&c| c as f64).sum::<f64>() / lit.len() as f64;
    let scale = (1.0 + max).log10().max(1e-6);
    let mut display = Image::new(w, h, [0.0, 0.0, 0.0, 1.0]);
    for (o, p) in display.pixels.iter_mut().zip(&data.pixels) {
        if p[3] > 0.0 {
            let c = if p[0] > 0.0 {
                super::heat(0.15 + 0.85 * (1.0 + p[0]).log10() / scale)
            } else {
                [0.12, 0.12, 0.16]
            };
            *o = [c[0], c[1], c[2], 1.0];
        }
    }
    let legend = format!(
        "microdetails reflecting toward h per pixel (first light, sum over the cells visited): mean {mean:.2}, max {max:.0} (log heat map); {:.1}% of glint pixels draw none (dark grey)",
        100.0 * zero as f64 / lit.len() as f64
    );
    Ok(display_only(data, display, legend, stats))
}

/// What a probe draw writes per lane from the glint method's input and output.
type Pick = fn(&GlintInput, &GlintOutput, usize) -> [f32; 3];

/// Renders `View::GlintCells`, `View::GlintLevel` or `View::GlintFootprint`
/// (`view`).
pub(crate) fn render_probe(
    ctx: &PreparedScene<'_>,
    opts: &FrameOptions,
    view: View,
    kept: &mut super::Kept<'_>,
) -> Result<Rendered, Error> {
    let (w, h) = (ctx.scene.width, ctx.scene.height);
    let state = super::pipeline(opts);
    // Pass 1: (cells, level, 0, covered) of each glint material; others stay 0.
    let probe = |pick: Pick| {
        move |i: usize| -> ObjectShader<'_> {
            let shader = ctx.standard_shader(ctx.scene.objects[i].material);
            Box::new(move |q: &Quad| match shader.glint_probe(q) {
                Some((input, out)) => {
                    let v: [[f32; 3]; 4] = std::array::from_fn(|l| pick(&input, &out, l));
                    V4::new(
                        F4(std::array::from_fn(|l| v[l][0])),
                        F4(std::array::from_fn(|l| v[l][1])),
                        F4(std::array::from_fn(|l| v[l][2])),
                        F4::ONE,
                    )
                }
                None => V4::default(),
            })
        }
    };
    let mut run = |pick: Pick| super::draw_data(ctx, &state, opts.progress, probe(pick), kept);
    let (cells_level, stats) = run(|_, o, l| [o.cells[l] as f32, o.level.0[l], 0.0])?;
    let glint_px: Vec<&[f32; 4]> = cells_level.pixels.iter().filter(|p| p[3] > 0.0).collect();
    if glint_px.is_empty() {
        return Err(parameter(
            "--view",
            format!("{}: no material of this scene has glints", view.slug()),
        ));
    }
    Ok(match view {
        View::GlintCells => {
            // Histogram of cells per pixel, for the legend.
            let mut hist = std::collections::BTreeMap::new();
            for p in &glint_px {
                *hist.entry(p[0] as u32).or_insert(0usize) += 1;
            }
            let mean = glint_px.iter().map(|p| p[0] as f64).sum::<f64>() / glint_px.len() as f64;
            let max = glint_px.iter().map(|p| p[0]).fold(0.0f32, f32::max);
            let mut display = Image::new(w, h, [0.0, 0.0, 0.0, 1.0]);
            for (o, p) in display.pixels.iter_mut().zip(&cells_level.pixels) {
                if p[3] > 0.0 {
                    let c = super::heat(0.15 + 0.85 * p[0] / max.max(1.0));
                    *o = [c[0], c[1], c[2], 1.0];
                }
            }
            let hist: Vec<String> = hist.iter().map(|(k, v)| format!("{k}:{v}")).collect();
            display_only(
                cells_level,
                display,
                format!(
                    "glint cells per pixel: mean {mean:.1}, max {max} (heat map); histogram cells:pixels {}",
                    hist.join(" ")
                ),
                stats,
            )
        }
        View::GlintLevel => {
            let lo = glint_px.iter().map(|p| p[1]).fold(f32::INFINITY, f32::min);
            let hi = glint_px
                .iter()
                .map(|p| p[1])
                .fold(f32::NEG_INFINITY, f32::max);
            let mut display = Image::new(w, h, [0.0, 0.0, 0.0, 1.0]);
            let mut data = cells_level.clone();
            for ((o, p), d) in display
                .pixels
                .iter_mut()
                .zip(&cells_level.pixels)
                .zip(&mut data.pixels)
            {
                *d = [p[1], 0.0, 0.0, p[3]];
                if p[3] > 0.0 {
                    let t = if hi > lo {
                        (p[1] - lo) / (hi - lo)
                    } else {
                        0.5
                    };
                    let c = super::heat(0.15 + 0.85 * t);
                    *o = [c[0], c[1], c[2], 1.0];
                }
            }
            display_only(
                data,
                display,
                format!(
                    "glint grid level (log2 of the cell size in uv): {lo:.2} (purple) to {hi:.2} (white)"
                ),
                stats,
            )
        }
        _ => {
            let (ddx, _) = run(|i, _, l| [i.duv_dx.x.0[l], i.duv_dx.y.0[l], 0.0])?;
            let (ddy, _) = run(|i, _, l| [i.duv_dy.x.0[l], i.duv_dy.y.0[l], 0.0])?;
            let bg = ctx.scene.background;
            let mut target = Target::new(w, h, [bg.x, bg.y, bg.z, 1.0]);
            let standard = |i: usize| -> ObjectShader<'_> {
                let shader = ctx.standard_shader(ctx.scene.objects[i].material);
                Box::new(move |q: &Quad| crate::quad::FragmentShader::shade(&shader, q))
            };
            draw_scene(ctx, &mut target, &state, standard, DrawOptions::default())?;
            let shaded = display_of_radiance(&target.resolve_color(), opts.exposure);
            let levels = Image {
                pixels: cells_level
                    .pixels
                    .iter()
                    .map(|p| [p[1], 0.0, 0.0, p[3]])
                    .collect(),
                ..cells_level.clone()
            };
            let display = footprint_overlay(&shaded, &ddx, &ddy, &levels);
            display_only(
                shaded,
                display,
                format!(
                    "yellow: each sample pixel's uv footprint (conjugate axes ddx(uv), ddy(uv)); grey square: one cell of the finer glint grid; every {} px",
                    FOOTPRINT_SPACING
                ),
                stats,
            )
        }
    })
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
