//! The colour views: shaded colour, the quad grid and the helper lanes.
//!
//! All three draw the materials' standard shader (the concrete
//! [`crate::shading::standard::StandardShader`], so the per-tile loop is
//! monomorphized for it), or a material's own shader where a scene has one
//! ([`crate::render::MaterialShading`]), into the renderer's kept target, cleared in place to the
//! background ([`draw`]). The colour view is the linear radiance itself (its PNG goes
//! through the tone map). The quad grid darkens alternate 2x2 quads of the tone-mapped
//! image and draws the 64x64 tile borders in red ([`quad_grid`]). The helper view
//! counts, per pixel, the lanes that ran as helpers and the lanes that wrote, and
//! shows the pixels that ran only as helper lanes in magenta beside the covered ones
//! in grey ([`helper_images`]).

use super::{display_only, View};
use crate::error::Error;
use crate::frame::{display_of_radiance, draw_scene_then, FrameOptions, PreparedScene, Rendered};
use crate::raster::{DrawBuffers, DrawOptions, DrawStats};
use crate::resolve::Encoding;
use crate::shading::standard::StandardDraw;
use crate::target::{Image, Invocations, Target, TILE_SIZE};

/// Draws the scene with its materials' standard shaders into `kept`'s target,
/// cleared to the background (and counting shader invocations per pixel where
/// `count_invocations`); the target is left in `kept`.
pub(crate) fn draw(
    ctx: &PreparedScene<'_>,
    opts: &FrameOptions,
    kept: &mut Option<Target>,
    buffers: &mut DrawBuffers,
    count_invocations: bool,
    finish: Option<crate::raster::TileFinish<'_>>,
) -> Result<DrawStats, Error> {
    let s = ctx.scene;
    let bg = s.background;
    let target = super::clear_kept(kept, s.width, s.height, [bg.x, bg.y, bg.z, 1.0]);
    if count_invocations {
        target.count_invocations();
    }
    if let crate::deferred::Shading::Deferred(source) = s.shading {
        // The geometry pass, then the lighting pass (which finishes each tile).
        let (_, d) =
            crate::deferred::draw(ctx, target, &super::pipeline(opts), source, buffers, finish)?;
        let mut stats = d.geometry;
        stats.time_raster_shade += d.time_lighting;
        return Ok(stats);
    }
    let draw = DrawOptions {
        buffers: Some(buffers),
        progress: opts.progress,
    };
    let stats = if ctx.has_custom_shaders() {
        // Materials with their own shader: one shader type that is either (the
        // standard-only loop below stays as it is).
        ctx.check_shaders()?;
        let material = |i: usize| ctx.material_shader(ctx.scene.objects[i].material);
        draw_scene_then(ctx, target, &super::pipeline(opts), material, draw, finish)
            .and_then(|s| ctx.take_shader_errors().map(|()| s))
    } else {
        draw_scene_then(
            ctx,
            target,
            &super::pipeline(opts),
            |i| StandardDraw::new(ctx.standard_shader(ctx.scene.objects[i].material)),
            draw,
            finish,
        )
    };
    // A frame drawn for a sink leaves the target with its clear pending (the draw
    // used the workers' scratch tiles, `raster::draw_then`): nothing reads it.
    if finish.is_none() {
        target.flush_clear();
    }
    stats
}

/// Renders `View::Color`, `View::QuadGrid` or `View::Helpers` (`view`) into
/// `kept`'s target.
pub(crate) fn render(
    ctx: &PreparedScene<'_>,
    opts: &FrameOptions,
    view: View,
    kept: &mut Option<Target>,
    buffers: &mut DrawBuffers,
) -> Result<Rendered, Error> {
    let stats = draw(ctx, opts, kept, buffers, view == View::Helpers, None)?;
    let target = kept.as_ref().expect("drawn above");
    let data = target.resolve_color();
    Ok(match view {
        View::Color => Rendered {
            data,
            display_image: None,
            encoding: Encoding::Radiance {
                exposure: opts.exposure,
            },
            legend: None,
            stats,
        },
        View::QuadGrid => {
            let display = quad_grid(&display_of_radiance(&data, opts.exposure));
            display_only(
                data,
                display,
                "alternate 2x2 quads darkened; red lines: 64x64 tile borders".into(),
                stats,
            )
        }
        _ => {
            let (w, h) = (ctx.scene.width, ctx.scene.height);
            let counts: Vec<_> = (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .map(|(x, y)| target.invocations_at(x, y).unwrap_or_default())
                .collect();
            let shaded = display_of_radiance(&data, opts.exposure);
            let (data, display) = helper_images(&shaded, &counts);
            let only_helpers = counts
                .iter()
                .filter(|c| c.written == 0 && c.helper > 0)
                .count();
            display_only(
                data,
                display,
                format!(
                    "magenta: {only_helpers} pixels that ran only as helper lanes; grey: covered"
                ),
                stats,
            )
        }
    })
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
