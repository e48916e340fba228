//! The surface views: the interpolated normal, the texture coordinates and the
//! coverage.
//!
//! One fragment shader writes, per view, the normalised world normal, the uv, or
//! (1, front facing, 0) for coverage; alpha marks the covered pixels. The display
//! shows `normal * 0.5 + 0.5` as rgb, the fractional part of u and v in red and
//! green, or front faces white and back faces orange, on black.

use super::{display_only, View};
use crate::error::Error;
use crate::frame::{FrameOptions, ObjectShader, PreparedScene, Rendered};
use crate::quad::Quad;
use crate::shading::standard::Surface;
use crate::wide::{F4, V4};

/// Renders `View::Normal`, `View::Uv` or `View::Coverage` (`view`).
pub(crate) fn render(
    ctx: &PreparedScene<'_>,
    opts: &FrameOptions,
    view: View,
    kept: &mut super::Kept<'_>,
) -> Result<Rendered, Error> {
    let shader = move |_: usize| -> ObjectShader<'_> {
        Box::new(move |q: &Quad| {
            let s = Surface::from_quad(q);
            match view {
                View::Normal => s.normal.extend(F4::ONE),
                View::Uv => V4::new(s.uv.x, s.uv.y, F4::ZERO, F4::ONE),
                _ => V4::new(
                    F4::ONE,
                    F4::splat(q.front_facing as u8 as f32),
                    F4::ZERO,
                    F4::ONE,
                ),
            }
        })
    };
    let (data, stats) = super::draw_data(ctx, &super::pipeline(opts), opts.progress, shader, kept)?;
    let mut display = data.clone();
    for p in &mut display.pixels {
        if p[3] == 0.0 {
            *p = [0.0, 0.0, 0.0, 1.0];
            continue;
        }
        *p = match view {
            View::Normal => [p[0] * 0.5 + 0.5, p[1] * 0.5 + 0.5, p[2] * 0.5 + 0.5, 1.0],
            View::Uv => [p[0] - p[0].floor(), p[1] - p[1].floor(), 0.0, 1.0],
            _ if p[1] > 0.0 => [1.0, 1.0, 1.0, 1.0],
            _ => [1.0, 0.55, 0.1, 1.0],
        };
    }
    let legend = match view {
        View::Normal => "rgb = normal * 0.5 + 0.5",
        View::Uv => "red = fract(u), green = fract(v)",
        _ => "white: front faces, orange: back faces",
    };
    Ok(display_only(data, display, legend.into(), stats))
}
