//! The prepared renderer: what a host keeps across frames.
//!
//! A [`Renderer`] holds a [`PreparedScene`] (textures and normal maps decoded once),
//! the colour target, the draws' working buffers ([`DrawBuffers`]: vertex buffer,
//! set-up triangles, bins) and the thread pool. Every frame after the first reuses
//! them: it clears the target in place and writes into the caller's image or 8-bit
//! buffer, so a steady-state frame allocates nothing large and takes no page faults
//! (`crosscheck bench` counts both, with `getrusage` and a counting allocator).
//!
//! Three frame calls, one per output a host wants:
//! - [`Renderer::render_into`]: linear radiance into a caller's float [`Image`]
//!   (EXR, references, metrics);
//! - [`Renderer::render_srgb8_into`]: the documented tone map
//!   ([`crate::resolve::tone_map_8bit`]) written into a caller's RGBA8 or RGB8 buffer
//!   by the frame's last draw, each tile by the worker that drew it, as soon as it is
//!   drawn and still in cache: no float image and no pass over the target after the
//!   draws (what a PNG gets), so an 8-bit frame costs what a float one does
//!   (`scenes/perf/charts/perf.md`, full-screen pass at 1080p: 49.5 ms to RGBA8,
//!   49.8 ms to a float image);
//! - [`Renderer::render`]: any view as a [`Rendered`] (the debug views, legends); the
//!   debug views draw into the same kept target and buffers, so a view switch
//!   allocates no frame either.
//!
//! [`super::render`] is a `Renderer` used for one frame; the CLI, `crosscheck bench`,
//! the cost curves and the criterion benches all call these, so what is timed is what
//! hosts run.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use super::RenderOptions;
use crate::error::{parameter, Error};
use crate::frame::{PreparedScene, Rendered};
use crate::raster::{DrawBuffers, DrawStats};
use crate::resolve::{Encoding, ImageSink, PixelLayout};
use crate::scene::{Camera, Scene};
use crate::target::{Image, Target};
use crate::views::{self, View};

/// A scene prepared for drawing, with everything frames reuse.
pub struct Renderer<'s> {
    prepared: PreparedScene<'s>,
    target: Option<Target>,
    buffers: DrawBuffers,
    /// The pool of the last `RenderOptions::threads`, kept for the next frame.
    pool: Option<(usize, Arc<rayon::ThreadPool>)>,
}

/// The process's pools, one per thread count asked for: every renderer (and every
/// one-shot [`super::render`]) that asks for `n` threads draws on the same `n`
/// workers instead of spawning and joining its own; the images do not depend on
/// which pool draws them.
fn shared_pool(n: usize) -> Result<Arc<rayon::ThreadPool>, Error> {
    static POOLS: Mutex<Option<HashMap<usize, Arc<rayon::ThreadPool>>>> = Mutex::new(None);
    let mut pools = POOLS.lock().unwrap_or_else(|e| e.into_inner());
    let pools = pools.get_or_insert_with(HashMap::new);
    if let Some(p) = pools.get(&n) {
        return Ok(p.clone());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .thread_name(move |i| format!("quadraster-{n}-{i}"))
        .build()
        .map_err(|e| parameter("threads", e.to_string()))?;
    let pool = Arc::new(pool);
    pools.insert(n, pool.clone());
    Ok(pool)
}

impl<'s> Renderer<'s> {
    /// Prepares `scene` (see [`PreparedScene::new`]); nothing is drawn yet.
    pub fn new(scene: &'s Scene) -> Result<Renderer<'s>, Error> {
        Ok(Renderer {
            prepared: PreparedScene::new(scene)?,
            target: None,
            buffers: DrawBuffers::default(),
            pool: None,
        })
    }

    /// [`Renderer::new`], with `factory` compiling the materials' own shader files
    /// ([`PreparedScene::with_shaders`]).
    pub fn with_shaders(
        scene: &'s Scene,
        factory: &dyn crate::frame::ShaderFactory,
    ) -> Result<Renderer<'s>, Error> {
        Ok(Renderer {
            prepared: PreparedScene::with_shaders(scene, factory)?,
            target: None,
            buffers: DrawBuffers::default(),
            pool: None,
        })
    }

    /// The prepared scene.
    pub fn prepared(&self) -> &PreparedScene<'s> {
        &self.prepared
    }

    /// Draws later frames from `camera`.
    pub fn set_camera(&mut self, camera: Camera) {
        self.prepared.set_camera(camera);
    }

    /// Runs `f` in the pool `threads` asks for (rayon's global pool for `None`).
    fn in_pool<T: Send>(
        &mut self,
        threads: Option<usize>,
        f: impl FnOnce(&mut Self) -> Result<T, Error> + Send,
    ) -> Result<T, Error> {
        let Some(n) = threads else {
            return f(self);
        };
        if n == 0 {
            return Err(parameter("threads", "must be at least 1"));
        }
        if self.pool.as_ref().map(|(k, _)| *k) != Some(n) {
            self.pool = Some((n, shared_pool(n)?));
        }
        let (_, pool) = self.pool.take().expect("made above");
        let result = pool.install(|| f(self));
        self.pool = Some((n, pool));
        result
    }

    /// Draws the colour view into the kept target, every tile finished with `finish`
    /// once it is drawn for the last time.
    fn draw_color(
        &mut self,
        opts: &RenderOptions,
        finish: Option<crate::raster::TileFinish<'_>>,
    ) -> Result<DrawStats, Error> {
        if opts.view != View::Color {
            return Err(parameter(
                "view",
                format!(
                    "the image and 8-bit frame calls draw the colour view, not {} (use Renderer::render)",
                    opts.view.slug()
                ),
            ));
        }
        self.prepared.set_jitter(opts.frame.jitter)?;
        self.prepared
            .set_footprint_scale(opts.frame.footprint_scale)?;
        views::color::draw(
            &self.prepared,
            &opts.frame,
            &mut self.target,
            &mut self.buffers,
            false,
            finish,
        )
    }

    /// The colour view's linear radiance into `out` (resized to the scene, without
    /// allocating when it already has that size).
    pub fn render_into(
        &mut self,
        opts: &RenderOptions,
        out: &mut Image,
    ) -> Result<DrawStats, Error> {
        self.in_pool(opts.frame.threads, |r| {
            let stats = r.draw_color(opts, None)?;
            r.target
                .as_ref()
                .expect("drawn above")
                .resolve_color_into(out);
            Ok(stats)
        })
    }

    /// The colour view tone-mapped to 8-bit sRGB ([`crate::resolve::tone_map_8bit`]
    /// with `opts.frame.exposure`) into `out`, row-major, `layout` bytes a pixel (alpha
    /// 255): `out` must hold exactly `width * height * layout.channels()` bytes.
    pub fn render_srgb8_into(
        &mut self,
        opts: &RenderOptions,
        layout: PixelLayout,
        out: &mut [u8],
    ) -> Result<DrawStats, Error> {
        let s = self.prepared.scene;
        let want = s.width as usize * s.height as usize * layout.channels();
        if out.len() != want {
            return Err(parameter(
                "out",
                format!(
                    "an 8-bit {}x{} {layout:?} frame is {want} bytes, the buffer has {}",
                    s.width,
                    s.height,
                    out.len()
                ),
            ));
        }
        if !(opts.frame.exposure.is_finite() && opts.frame.exposure > 0.0) {
            return Err(parameter(
                "exposure",
                format!("must be a positive number, got {}", opts.frame.exposure),
            ));
        }
        self.in_pool(opts.frame.threads, |r| {
            // The tone map runs in the last draw's tile workers, each tile as soon as it
            // is drawn (still in cache).
            let sink =
                crate::resolve::Srgb8Sink::new(out, s.width, s.height, layout, opts.frame.exposure);
            let finish = |tile: &crate::target::TileTarget<'_>| sink.write_tile(tile);
            r.draw_color(opts, Some(&finish))
        })
    }

    /// `opts.view` of the scene, as [`super::render`] gives it. The colour view's
    /// radiance is copied into its image by the last draw's tile workers, each tile as
    /// soon as it is drawn (no resolve pass after the draws).
    pub fn render(&mut self, opts: &RenderOptions) -> Result<Rendered, Error> {
        self.in_pool(opts.frame.threads, |r| {
            r.prepared.set_jitter(opts.frame.jitter)?;
            r.prepared.set_footprint_scale(opts.frame.footprint_scale)?;
            if opts.view == View::Color {
                return r.render_color(opts);
            }
            render_view(&r.prepared, opts, &mut r.target, &mut r.buffers)
        })
    }

    /// The colour view as a [`Rendered`], resolved by the draw's tile workers.
    fn render_color(&mut self, opts: &RenderOptions) -> Result<Rendered, Error> {
        let s = self.prepared.scene;
        // Uninitialised: every pixel is written by the sink (checked below), so an
        // allocation the allocator reuses (a previous frame's freed image) is neither
        // zeroed nor faulted in again.
        let n = s.width as usize * s.height as usize;
        let mut pixels: Vec<std::mem::MaybeUninit<[f32; 4]>> = Vec::with_capacity(n);
        // SAFETY: `MaybeUninit` needs no initialisation.
        unsafe { pixels.set_len(n) };
        let sink = ImageSink::new(&mut pixels, s.width as usize);
        let finish = |tile: &crate::target::TileTarget<'_>| sink.write_tile(tile);
        let stats = views::color::draw(
            &self.prepared,
            &opts.frame,
            &mut self.target,
            &mut self.buffers,
            false,
            Some(&finish),
        )?;
        // Every tile is finished once (drawn or not), so every pixel is written once.
        assert_eq!(sink.written(), n, "the colour sink must see every pixel");
        let mut pixels = std::mem::ManuallyDrop::new(pixels);
        // SAFETY: all `n` pixels are initialised (above); `MaybeUninit<[f32; 4]>` and
        // `[f32; 4]` have the same layout; the vector's memory is handed over whole.
        let pixels = unsafe {
            Vec::from_raw_parts(
                pixels.as_mut_ptr() as *mut [f32; 4],
                pixels.len(),
                pixels.capacity(),
            )
        };
        let data = Image {
            width: s.width,
            height: s.height,
            pixels,
        };
        Ok(Rendered {
            data,
            display_image: None,
            encoding: Encoding::Radiance {
                exposure: opts.frame.exposure,
            },
            legend: None,
            stats,
        })
    }

    /// The quad inspector's report of pixel `(x, y)` from the renderer's camera
    /// ([`crate::inspect::inspect_prepared`]: only the pixel's quad is drawn), with the
    /// kept draw buffers, in the pool of `threads` (the vertex stage and setup of every
    /// draw run in parallel).
    pub fn inspect(
        &mut self,
        x: u32,
        y: u32,
        quantity: crate::views::Quantity,
        cull: crate::raster::CullMode,
        threads: Option<usize>,
    ) -> Result<crate::inspect::Report, Error> {
        self.in_pool(threads, |r| {
            crate::inspect::inspect_with(&r.prepared, &mut r.buffers, x, y, quantity, cull)
        })
    }

    /// Hands the kept target and draw buffers over (for [`super::render`]'s
    /// process-wide spare), leaving the renderer without them.
    pub(super) fn take_frame_memory(&mut self) -> Option<(Target, DrawBuffers)> {
        let target = self.target.take()?;
        Some((target, std::mem::take(&mut self.buffers)))
    }

    /// Gives the renderer a target and draw buffers to reuse (its next colour frame
    /// of the target's size draws into them instead of allocating).
    pub(super) fn give_frame_memory(&mut self, (target, buffers): (Target, DrawBuffers)) {
        self.target = Some(target);
        self.buffers = buffers;
    }
}

/// Any view of a prepared scene (the colour views reusing `kept`'s target and
/// `buffers`): each view family's file in [`crate::views`] draws it.
fn render_view(
    ctx: &PreparedScene<'_>,
    opts: &RenderOptions,
    kept: &mut Option<Target>,
    buffers: &mut DrawBuffers,
) -> Result<Rendered, Error> {
    let frame = &opts.frame;
    // The debug views draw into the kept target and buffers too (a view switch
    // allocates no frame).
    let mut debug = views::Kept {
        target: &mut *kept,
        buffers: &mut *buffers,
    };
    let k = &mut debug;
    match opts.view {
        v @ (View::Color | View::QuadGrid | View::Helpers) => {
            views::color::render(ctx, frame, v, kept, buffers)
        }
        View::Depth => views::depth::render(ctx, frame, k),
        v @ (View::Normal | View::Uv | View::Coverage) => views::surface::render(ctx, frame, v, k),
        View::Overdraw => views::overdraw::render(ctx, frame, k),
        View::GlintCount => views::glint::render_count(ctx, frame, k),
        v @ (View::GBufferNormal
        | View::GBufferDepth
        | View::GBufferFootprint
        | View::DeferredEdges) => views::deferred::render(ctx, frame, v),
        v @ (View::GlintCells | View::GlintLevel | View::GlintFootprint) => {
            views::glint::render_probe(ctx, frame, v, k)
        }
        View::Derivative(kind, quantity) => {
            views::derivative::render(ctx, frame, kind, quantity, k)
        }
    }
}
