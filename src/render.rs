//! Rendering a [`Scene`]: the frame API a host calls.
//!
//! [`Renderer`] keeps a prepared scene ([`crate::frame::PreparedScene`]), the colour
//! target, the draw buffers and the thread pool between frames; [`render`] is one
//! frame with a renderer made for it. [`RenderOptions::view`] picks what is drawn:
//! the renderer dispatches to the view's file in [`crate::views`], which draws through
//! `crate::frame`. The colour view keeps its 1080p target (41 MB) for the next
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
use crate::scene::Scene;
use crate::views::View;

/// How to render: the view, and how its frame is drawn.
///
/// ```
/// use quadraster::render::{FrameOptions, RenderOptions};
/// use quadraster::views::View;
/// let opts = RenderOptions {
///     view: View::Depth,
///     frame: FrameOptions { threads: Some(2), ..Default::default() },
/// };
/// assert_eq!(opts.frame.exposure, 1.0);
/// ```
#[derive(Clone, Copy, Default)]
pub struct RenderOptions<'a> {
    /// What is drawn: the shaded colour or a debug view.
    pub view: View,
    /// Threads, exposure, culling, progress, jitter and footprint scale.
    pub frame: FrameOptions<'a>,
}

impl<'a> RenderOptions<'a> {
    /// The options of `view` with the default frame options.
    ///
    /// ```
    /// use quadraster::render::RenderOptions;
    /// use quadraster::views::View;
    /// assert_eq!(RenderOptions::for_view(View::Normal).view, View::Normal);
    /// ```
    pub fn for_view(view: View) -> Self {
        RenderOptions {
            view,
            frame: FrameOptions::default(),
        }
    }
}

/// Renders `scene` as `opts.view`: a [`Renderer`] made for one frame. A host that
/// renders more than one frame keeps the [`Renderer`] instead (textures decoded once,
/// target and buffers reused).
pub fn render(scene: &Scene, opts: &RenderOptions) -> Result<Rendered, Error> {
    Renderer::new(scene)?.render(opts)
}
