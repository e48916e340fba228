//! The overdraw view: fragments per pixel with the depth test off.
//!
//! Every object is drawn with the depth test and depth writes off and additive
//! blending, each fragment adding 1 to channel 0, so the data counts the fragments
//! that reached each pixel. The display is the count on a heat map
//! ([`super::heat_map`]), from 1 (purple) to the largest count (white).

use super::display_only;
use crate::error::Error;
use crate::frame::{FrameOptions, ObjectShader, PreparedScene, Rendered};
use crate::quad::Quad;
use crate::raster::{Blend, PipelineState};
use crate::target::CompareFunction;
use crate::wide::{F4, V4};

/// Renders `View::Overdraw`.
pub(crate) fn render(
    ctx: &PreparedScene<'_>,
    opts: &FrameOptions,
    kept: &mut super::Kept<'_>,
) -> Result<Rendered, Error> {
    let overdraw = PipelineState {
        cull: opts.cull,
        depth_compare: CompareFunction::Always,
        depth_write: false,
        blend: Blend::Add,
    };
    let shader = |_: usize| -> ObjectShader<'_> {
        Box::new(|_: &Quad| V4::new(F4::ONE, F4::ZERO, F4::ZERO, F4::ZERO))
    };
    let (mut data, stats) = super::draw_data(ctx, &overdraw, opts.progress, shader, kept)?;
    for p in &mut data.pixels {
        p[3] = 1.0;
    }
    let (display, max) = super::heat_map(&data);
    Ok(display_only(
        data,
        display,
        format!("fragments per pixel, depth test off: 1 (purple) to {max} (white)"),
        stats,
    ))
}
