//! The depth view: `z / w` as stored in the depth buffer.
//!
//! The fragment shader writes the quad's depth; the data is the resolved depth
//! buffer (1 where nothing was drawn). The display shows the linear view distance
//! between the nearest and the farthest surface, near white and far dark, the
//! background black; the legend gives the two distances.

use super::display_only;
use crate::error::Error;
use crate::frame::{FrameOptions, ObjectShader, PreparedScene, Rendered};
use crate::quad::Quad;
use crate::target::Image;
use crate::wide::{F4, V4};

/// Renders `View::Depth`.
pub(crate) fn render(
    ctx: &PreparedScene<'_>,
    opts: &FrameOptions,
    kept: &mut super::Kept<'_>,
) -> Result<Rendered, Error> {
    let scene = ctx.scene;
    let (w, h) = (scene.width, scene.height);
    let shader = |_: usize| -> ObjectShader<'_> {
        Box::new(|q: &Quad| V4::new(q.depth, F4::ZERO, F4::ZERO, F4::ONE))
    };
    let (target, stats) =
        super::draw_kept(ctx, &super::pipeline(opts), opts.progress, shader, kept)?;
    let data = target.resolve_depth();
    // Display: linear view distance between the nearest and farthest surface,
    // near white, far dark, background black.
    let cam = &scene.camera;
    let lin = |d: f32| cam.near * cam.far / (cam.far - d * (cam.far - cam.near));
    let covered: Vec<f32> = data
        .pixels
        .iter()
        .filter(|p| p[0] < 1.0)
        .map(|p| lin(p[0]))
        .collect();
    let lo = covered.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = covered.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut display = Image::new(w, h, [0.0, 0.0, 0.0, 1.0]);
    for (o, p) in display.pixels.iter_mut().zip(&data.pixels) {
        if p[0] < 1.0 {
            *o = super::distance_grey(lin(p[0]), lo, hi);
        }
    }
    Ok(display_only(
        data,
        display,
        format!("view distance {lo:.3} (white) to {hi:.3} (dark)"),
        stats,
    ))
}
