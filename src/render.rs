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
    material_sampler, scene_files, shader_lights, CustomShader, FrameBindings, FrameOptions,
    MaterialShading, ObjectShader, ObjectVertexShader, PreparedScene, Rendered, ShaderFactory,
    ShaderTrace, TraceRow,
};
pub use crate::resolve::PixelLayout;
pub use renderer::Renderer;

use std::sync::Mutex;

use crate::error::Error;
use crate::raster::{DrawBuffers, DrawStats};
use crate::scene::Scene;
use crate::target::Target;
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
/// renders more than one frame keeps the [`Renderer`] instead (textures decoded once).
///
/// The colour target and draw buffers of the last one-shot frame are kept
/// process-wide (one spare set, for frames up to [`SPARE_MAX_PIXELS`]) and reused by
/// the next, cleared as a kept renderer clears them, so a run of one-shot frames (a
/// test suite, a batch of CLI renders) does not allocate and page-fault a new 1080p
/// target (41 MB) each time; the thread pool of each thread count is shared the same
/// way. The image is the same as a fresh renderer's, bit for bit.
pub fn render(scene: &Scene, opts: &RenderOptions) -> Result<Rendered, Error> {
    one_shot(scene, |r| r.render(opts))
}

/// [`Renderer::render_srgb8_into`] for one frame: the colour view tone-mapped to 8-bit
/// sRGB, `layout` bytes a pixel, row-major, as a new buffer (the bytes of
/// `resolve::to_rgb8` of [`render`]'s image, with alpha 255 for RGBA), written by the
/// draw's tile workers with no float image in between. Reuses the process-wide
/// target as [`render`] does.
///
/// ```no_run
/// # fn main() -> Result<(), quadraster::Error> {
/// use quadraster::render::{render_srgb8, PixelLayout, RenderOptions};
/// let scene = quadraster::scene::load("scenes/default.toml".as_ref())?;
/// let (rgb, _stats) = render_srgb8(&scene, &RenderOptions::default(), PixelLayout::Rgb8)?;
/// assert_eq!(rgb.len(), scene.width as usize * scene.height as usize * 3);
/// # Ok(()) }
/// ```
pub fn render_srgb8(
    scene: &Scene,
    opts: &RenderOptions,
    layout: PixelLayout,
) -> Result<(Vec<u8>, DrawStats), Error> {
    one_shot(scene, |r| {
        // Zeroed pages from the allocator: the workers fault in the rows they write.
        let mut out = vec![0u8; scene.width as usize * scene.height as usize * layout.channels()];
        let stats = r.render_srgb8_into(opts, layout, &mut out)?;
        Ok((out, stats))
    })
}

/// Largest frame, in pixels, whose target and buffers [`render`] keeps for the next
/// one-shot frame (3840 x 2160: 166 MB of target); a larger one is freed after its
/// frame, so one huge render does not hold its memory for the life of the process.
pub const SPARE_MAX_PIXELS: u64 = 3840 * 2160;

/// The one-shot frames' spare target and draw buffers.
static SPARE: Mutex<Option<(Target, DrawBuffers)>> = Mutex::new(None);

/// Runs `f` on a renderer made for one frame, lending it the process-wide spare
/// target and buffers and taking them back after.
fn one_shot<T>(
    scene: &Scene,
    f: impl FnOnce(&mut Renderer<'_>) -> Result<T, Error>,
) -> Result<T, Error> {
    let mut r = Renderer::new(scene)?;
    // Taken, not shared: concurrent one-shot frames each get their own target.
    let spare = SPARE.lock().unwrap_or_else(|e| e.into_inner()).take();
    if let Some(spare) = spare {
        r.give_frame_memory(spare);
    }
    let result = f(&mut r);
    if let Some((target, buffers)) = r.take_frame_memory() {
        if target.width() as u64 * target.height() as u64 <= SPARE_MAX_PIXELS {
            *SPARE.lock().unwrap_or_else(|e| e.into_inner()) = Some((target, buffers));
        }
    }
    result
}
