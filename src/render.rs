//! Rendering a [`Scene`]: the frame API a host calls.
//!
//! [`Renderer`] keeps a prepared scene ([`crate::frame::PreparedScene`]), the colour
//! target, the draw buffers and the thread pool between frames; [`render`] is one
//! frame with a renderer made for it. [`RenderOptions::view`] picks what is drawn:
//! the renderer dispatches to the view's file in [`crate::views`], which draws through
//! [`crate::frame`]. The colour view keeps its 1080p target (41 MB) for the next
//! frame of the same size and clears it, instead of allocating and page-faulting a
//! new one each frame.

mod renderer;

pub use crate::frame::{
    display_of_radiance, draw_scene, jitter_matrix, load_normal_maps, load_textures,
    material_sampler, scene_files, shader_lights, FrameOptions, ObjectShader, ObjectVertexShader,
    PreparedScene, Rendered,
};
pub use crate::resolve::PixelLayout;
pub use renderer::Renderer;

use crate::error::Error;
use crate::raster::CullMode;
use crate::scene::Scene;
use crate::views::View;

/// How to render.
#[derive(Clone, Copy)]
pub struct RenderOptions<'a> {
    pub view: View,
    /// Worker threads; `None` uses rayon's default (one per core).
    pub threads: Option<usize>,
    /// Exposure of the PNG tone map.
    pub exposure: f32,
    pub cull: CullMode,
    /// Called with (tiles done, tiles total) over all draws.
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
    /// Sub-pixel sample offset in pixels, x right and y down (framebuffer axes), each
    /// in [-0.5, 0.5): every pixel is sampled at its centre plus this offset. Applied
    /// as a clip-space translation after the projection (the usual TAA jitter, see
    /// [`crate::frame::jitter_matrix`]), so quads and derivatives work as without it. `[0, 0]` (the
    /// default) leaves the camera matrix untouched, bit for bit.
    pub jitter: [f32; 2],
    /// Multiplies every screen-space derivative the shaders use (texture and
    /// normal-map LOD, the NDF filters, the glint footprint): with `1/k` each sample of
    /// a `k x k` jittered supersample filters over its own stratum, as a `k`-times
    /// resolution render would. Positive and finite; 1 (the default) changes nothing.
    pub footprint_scale: f32,
}

impl Default for RenderOptions<'_> {
    fn default() -> Self {
        RenderOptions {
            view: View::Color,
            threads: None,
            exposure: 1.0,
            cull: CullMode::None,
            progress: None,
            jitter: [0.0, 0.0],
            footprint_scale: 1.0,
        }
    }
}

impl<'a> RenderOptions<'a> {
    /// Everything but the view: what the view's draws use.
    pub fn frame(&self) -> FrameOptions<'a> {
        let RenderOptions {
            view: _,
            threads,
            exposure,
            cull,
            progress,
            jitter,
            footprint_scale,
        } = *self;
        FrameOptions {
            threads,
            exposure,
            cull,
            progress,
            jitter,
            footprint_scale,
        }
    }
}

/// Renders `scene` as `opts.view`: a [`Renderer`] made for one frame. A host that
/// renders more than one frame keeps the [`Renderer`] instead (textures decoded once,
/// target and buffers reused).
pub fn render(scene: &Scene, opts: &RenderOptions) -> Result<Rendered, Error> {
    Renderer::new(scene)?.render(opts)
}
