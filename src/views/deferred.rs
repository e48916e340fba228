//! The deferred views: the G-buffer's channels and the lighting pass's quads that
//! straddle an edge ([`crate::deferred`]).
//!
//! Each runs the geometry pass of the scene's footprint source (`gbuffer` where the
//! scene is forward) and shows one channel:
//! - `gbuffer-normal`: the stored shading normal, `n * 0.5 + 0.5`;
//! - `gbuffer-depth`: the view distance of the stored position, near white, far dark;
//! - `gbuffer-footprint`: what feeds the NDF filter, on a heat map: for `gbuffer` the
//!   stored normal footprint `|dn|` (slope units a pixel), for `roughness` the stored
//!   filtered alpha `sqrt((xx + yy) / 2)`, for `lighting` the `|dn|` the lighting pass
//!   takes across the G-buffer quad (large at every silhouette);
//! - `deferred-edges`: each lighting-pass quad by what its lanes hold
//!   ([`QuadKind`]): one triangle grey, a mesh edge blue, a depth discontinuity
//!   orange, a silhouette (several objects or the background) red.

use glam::Vec3;

use super::{display_only, heat_map, View};
use crate::deferred::{self, DeferredFootprint, GBuffer, QuadKind, Shading, EMPTY};
use crate::error::Error;
use crate::frame::{FrameOptions, PreparedScene, Rendered};
use crate::raster::DrawBuffers;
use crate::shading::specular_aa::NormalSlopes;
use crate::target::{Image, Target};
use crate::wide::{F4, V3};

/// The source whose G-buffer the views show.
fn source(ctx: &PreparedScene<'_>) -> DeferredFootprint {
    match ctx.scene.shading {
        Shading::Deferred(f) => f,
        Shading::Forward => DeferredFootprint::default(),
    }
}

fn geometry(
    ctx: &PreparedScene<'_>,
    opts: &FrameOptions,
) -> Result<(GBuffer, crate::raster::DrawStats), Error> {
    let s = ctx.scene;
    let mut target = Target::new(s.width, s.height, [0.0; 4]);
    deferred::geometry_pass(
        ctx,
        &mut target,
        &super::pipeline(opts),
        source(ctx),
        &mut DrawBuffers::default(),
    )
}

/// The `|dn|` the lighting pass's quad derivatives give at every lane of the quad at
/// `(x, y)`.
fn lighting_slopes(g: &GBuffer, x: u32, y: u32) -> [f32; 4] {
    let (t, _) = g.quad(x, y);
    let v = |f: &dyn Fn(&deferred::GTexel) -> Vec3| {
        V3::from_lanes([f(&t[0]), f(&t[1]), f(&t[2]), f(&t[3])])
    };
    let d = NormalSlopes::of_quad(
        v(&|t| t.position),
        v(&|t| t.normal),
        v(&|t| t.tangent),
        v(&|t| t.bitangent),
    );
    let m: F4 = (d.dx.x * d.dx.x + d.dx.y * d.dx.y + d.dy.x * d.dy.x + d.dy.y * d.dy.y).sqrt();
    m.0
}

/// Renders `View::GBufferNormal`, `View::GBufferDepth`, `View::GBufferFootprint` or
/// `View::DeferredEdges`.
pub(crate) fn render(
    ctx: &PreparedScene<'_>,
    opts: &FrameOptions,
    view: View,
) -> Result<Rendered, Error> {
    let (g, stats) = geometry(ctx, opts)?;
    let (w, h) = (g.width(), g.height());
    let eye = ctx.camera.eye;
    let mut data = Image::new(w, h, [0.0; 4]);
    let mut display = Image::new(w, h, [0.0, 0.0, 0.0, 1.0]);
    match view {
        View::GBufferNormal => {
            for y in 0..h {
                for x in 0..w {
                    let t = g.texel(x, y);
                    if t.material != EMPTY {
                        let n = t.normal;
                        data.set(x, y, [n.x, n.y, n.z, 1.0]);
                        let c = n * 0.5 + Vec3::splat(0.5);
                        display.set(x, y, [c.x, c.y, c.z, 1.0]);
                    }
                }
            }
            Ok(display_only(
                data,
                display,
                format!(
                    "G-buffer shading normal ({} source), n * 0.5 + 0.5",
                    source(ctx).name()
                ),
                stats,
            ))
        }
        View::GBufferDepth => {
            let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
            for y in 0..h {
                for x in 0..w {
                    let t = g.texel(x, y);
                    if t.material != EMPTY {
                        let d = (t.position - eye).length();
                        data.set(x, y, [d, t.depth, 0.0, 1.0]);
                        lo = lo.min(d);
                        hi = hi.max(d);
                    }
                }
            }
            for (o, p) in display.pixels.iter_mut().zip(&data.pixels) {
                if p[3] > 0.0 {
                    *o = super::distance_grey(p[0], lo, hi);
                }
            }
            Ok(display_only(
                data,
                display,
                format!("G-buffer view distance {lo:.3} (white) to {hi:.3} (dark)"),
                stats,
            ))
        }
        View::GBufferFootprint => {
            let src = source(ctx);
            for qy in (0..h).step_by(2) {
                for qx in (0..w).step_by(2) {
                    let lanes = lighting_slopes(&g, qx, qy);
                    for (l, (ox, oy)) in crate::quad::LANE_OFFSETS.iter().enumerate() {
                        let (x, y) = (qx + ox, qy + oy);
                        if x >= w || y >= h {
                            continue;
                        }
                        let t = g.texel(x, y);
                        if t.material == EMPTY {
                            continue;
                        }
                        let f = t.footprint;
                        let v = match src {
                            DeferredFootprint::Lighting => lanes[l],
                            DeferredFootprint::Gbuffer => {
                                (f[0] * f[0] + f[1] * f[1] + f[3] * f[3] + f[4] * f[4]).sqrt()
                            }
                            DeferredFootprint::Roughness => ((f[0] + f[2]) * 0.5).max(0.0).sqrt(),
                        };
                        data.set(x, y, [v, 0.0, 0.0, 1.0]);
                    }
                }
            }
            let (display, max) = heat_map(&data);
            let what = match src {
                DeferredFootprint::Lighting => "|dn| across the lighting pass's G-buffer quads",
                DeferredFootprint::Gbuffer => "stored normal footprint |dn|",
                DeferredFootprint::Roughness => "stored filtered alpha",
            };
            Ok(display_only(
                data,
                display,
                format!("{what} ({} source), 0 to {max:.3}", src.name()),
                stats,
            ))
        }
        _ => {
            let mut counts = [0usize; 5];
            for qy in (0..h).step_by(2) {
                for qx in (0..w).step_by(2) {
                    let k = g.quad_kind(qx, qy, eye);
                    let (i, c) = match k {
                        QuadKind::Interior => (0, [0.35, 0.35, 0.35]),
                        QuadKind::TriangleEdge => (1, [0.2, 0.4, 0.9]),
                        QuadKind::DepthDiscontinuity => (2, [1.0, 0.55, 0.1]),
                        QuadKind::Silhouette => (3, [0.95, 0.1, 0.1]),
                        QuadKind::Background => (4, [0.0, 0.0, 0.0]),
                    };
                    counts[i] += 1;
                    for (ox, oy) in crate::quad::LANE_OFFSETS {
                        let (x, y) = (qx + ox, qy + oy);
                        if x < w && y < h {
                            data.set(x, y, [i as f32, 0.0, 0.0, 1.0]);
                            display.set(x, y, [c[0], c[1], c[2], 1.0]);
                        }
                    }
                }
            }
            Ok(display_only(
                data,
                display,
                format!(
                    "lighting-pass quads: grey {} one triangle, blue {} mesh edge, orange {} depth discontinuity, red {} silhouette",
                    counts[0], counts[1], counts[2], counts[3]
                ),
                stats,
            ))
        }
    }
}
