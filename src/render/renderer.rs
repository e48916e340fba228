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
//!   draws (what a PNG gets). Measured at 1080p on two threads: the 8-bit frame took
//!   5-7 ms more than the float one with a separate pass, the same time fused;
//! - [`Renderer::render`]: any view as a [`Rendered`] (the debug views, legends).
//!
//! [`super::render`] is a `Renderer` used for one frame; the CLI, `crosscheck bench`,
//! the cost curves and the criterion benches all call these, so what is timed is what
//! hosts run.

use super::{
    display_of_radiance, draw_scene, draw_scene_into, draw_scene_into_then, ObjectShader,
    PreparedScene, RenderOptions, Rendered,
};
use crate::error::{parameter, Error};
use crate::quad::{Quad, F4, V4};
use crate::raster::{Blend, DrawBuffers, DrawStats, PipelineState};
use crate::resolve::{Encoding, PixelLayout};
use crate::scene::{Camera, Scene};
use crate::shading::standard::Surface;
use crate::target::{CompareFunction, Image, Target};
use crate::views::{self, View};

/// A scene prepared for drawing, with everything frames reuse.
pub struct Renderer<'s> {
    prepared: PreparedScene<'s>,
    target: Option<Target>,
    buffers: DrawBuffers,
    /// The pool of the last `RenderOptions::threads`, kept for the next frame.
    pool: Option<(usize, rayon::ThreadPool)>,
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
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| parameter("threads", e.to_string()))?;
            self.pool = Some((n, pool));
        }
        let (_, pool) = self.pool.take().expect("made above");
        let result = pool.install(|| f(self));
        self.pool = Some((n, pool));
        result
    }

    /// Draws the colour view into the kept target, the last draw finishing each tile
    /// with `finish`; returns whether it ran (not for a scene with no objects).
    fn draw_color(
        &mut self,
        opts: &RenderOptions,
        finish: Option<crate::raster::TileFinish<'_>>,
    ) -> Result<(DrawStats, bool), Error> {
        if opts.view != View::Color {
            return Err(parameter(
                "view",
                format!(
                    "the image and 8-bit frame calls draw the colour view, not {} (use Renderer::render)",
                    opts.view.slug()
                ),
            ));
        }
        self.prepared.set_jitter(opts.jitter)?;
        let s = self.prepared.scene;
        let bg = s.background;
        let target = clear_kept(&mut self.target, s.width, s.height, [bg.x, bg.y, bg.z, 1.0]);
        let state = PipelineState {
            cull: opts.cull,
            ..PipelineState::default()
        };
        let ctx = &self.prepared;
        let stats = draw_scene_into_then(
            &mut self.buffers,
            ctx,
            target,
            &state,
            opts.progress,
            |i| ctx.standard_shader(ctx.scene.objects[i].material),
            finish,
        );
        target.flush_clear();
        Ok((stats?, !ctx.scene.objects.is_empty()))
    }

    /// The colour view's linear radiance into `out` (resized to the scene, without
    /// allocating when it already has that size).
    pub fn render_into(
        &mut self,
        opts: &RenderOptions,
        out: &mut Image,
    ) -> Result<DrawStats, Error> {
        self.in_pool(opts.threads, |r| {
            let (stats, _) = r.draw_color(opts, None)?;
            r.target
                .as_ref()
                .expect("drawn above")
                .resolve_color_into(out);
            Ok(stats)
        })
    }

    /// The colour view tone-mapped to 8-bit sRGB ([`crate::resolve::tone_map_8bit`]
    /// with `opts.exposure`) into `out`, row-major, `layout` bytes a pixel (alpha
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
        if !(opts.exposure.is_finite() && opts.exposure > 0.0) {
            return Err(parameter(
                "exposure",
                format!("must be a positive number, got {}", opts.exposure),
            ));
        }
        self.in_pool(opts.threads, |r| {
            // The tone map runs in the last draw's tile workers, each tile as soon as it
            // is drawn (still in cache); a scene with nothing to draw gets a pass.
            let (width, height) = (s.width, s.height);
            let sink = crate::resolve::Srgb8Sink::new(out, width, height, layout, opts.exposure);
            let finish = |tile: &crate::target::TileTarget<'_>| sink.write_tile(tile);
            let (stats, fused) = r.draw_color(opts, Some(&finish))?;
            if !fused {
                let target = r.target.as_ref().expect("drawn above");
                crate::resolve::target_to_srgb8(target, opts.exposure, layout, sink.into_inner());
            }
            Ok(stats)
        })
    }

    /// `opts.view` of the scene, as [`super::render`] gives it.
    pub fn render(&mut self, opts: &RenderOptions) -> Result<Rendered, Error> {
        self.in_pool(opts.threads, |r| {
            r.prepared.set_jitter(opts.jitter)?;
            render_view(&r.prepared, opts, &mut r.target, &mut r.buffers)
        })
    }
}

/// `kept`'s target cleared, or a new one where it has another size.
/// The clear is written by the draws' tile workers ([`Target::clear_in_next_draw`]);
/// callers flush it after drawing, for a frame with no draws.
fn clear_kept(kept: &mut Option<Target>, w: u32, h: u32, clear: [f32; 4]) -> &mut Target {
    match kept {
        Some(t) if t.width() == w && t.height() == h => t.clear_in_next_draw(clear),
        _ => *kept = Some(Target::new(w, h, clear)),
    }
    kept.as_mut().expect("set above")
}

/// Any view of a prepared scene (the colour view reusing `kept`'s target).
fn render_view(
    ctx: &PreparedScene<'_>,
    opts: &RenderOptions,
    kept: &mut Option<Target>,
    buffers: &mut DrawBuffers,
) -> Result<Rendered, Error> {
    let scene = ctx.scene;
    let (w, h) = (scene.width, scene.height);
    let bg = scene.background;
    let state = PipelineState {
        cull: opts.cull,
        ..PipelineState::default()
    };
    let ctx = &ctx;
    let standard = |i: usize| -> ObjectShader<'_> {
        let shader = ctx.standard_shader(ctx.scene.objects[i].material);
        Box::new(move |q: &Quad| crate::quad::FragmentShader::shade(&shader, q))
    };
    let display_only = |data: Image, display: Image, legend, stats| Rendered {
        data,
        display_image: Some(display),
        encoding: Encoding::Display,
        legend,
        stats,
    };
    let eye = ctx.camera.eye;
    Ok(match opts.view {
        View::Color | View::QuadGrid | View::Helpers => {
            let target = clear_kept(kept, w, h, [bg.x, bg.y, bg.z, 1.0]);
            if opts.view == View::Helpers {
                target.count_invocations();
            }
            let stats = draw_scene_into(buffers, ctx, target, &state, opts.progress, |i| {
                ctx.standard_shader(ctx.scene.objects[i].material)
            });
            target.flush_clear();
            let stats = stats?;
            let data = target.resolve_color();
            match opts.view {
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
                    let display = views::quad_grid(&display_of_radiance(&data, opts.exposure));
                    display_only(
                        data,
                        display,
                        Some("alternate 2x2 quads darkened; red lines: 64x64 tile borders".into()),
                        stats,
                    )
                }
                _ => {
                    let counts: Vec<_> = (0..h)
                        .flat_map(|y| (0..w).map(move |x| (x, y)))
                        .map(|(x, y)| target.invocations_at(x, y).unwrap_or_default())
                        .collect();
                    let shaded = display_of_radiance(&data, opts.exposure);
                    let (data, display) = views::helper_images(&shaded, &counts);
                    let only_helpers = counts
                        .iter()
                        .filter(|c| c.written == 0 && c.helper > 0)
                        .count();
                    display_only(data, display, Some(format!("magenta: {only_helpers} pixels that ran only as helper lanes; grey: covered")), stats)
                }
            }
        }
        View::Depth => {
            let mut target = Target::new(w, h, [0.0; 4]);
            let shader = |_: usize| -> ObjectShader<'_> {
                Box::new(|q: &Quad| V4::new(q.depth, F4::ZERO, F4::ZERO, F4::ONE))
            };
            let stats = draw_scene(ctx, &mut target, &state, opts.progress, shader)?;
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
                    let t = if hi > lo {
                        (lin(p[0]) - lo) / (hi - lo)
                    } else {
                        0.0
                    };
                    let v = 1.0 - 0.85 * t;
                    *o = [v, v, v, 1.0];
                }
            }
            display_only(
                data,
                display,
                Some(format!("view distance {lo:.3} (white) to {hi:.3} (dark)")),
                stats,
            )
        }
        View::Normal | View::Uv | View::Coverage => {
            let mut target = Target::new(w, h, [0.0; 4]);
            let view = opts.view;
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
            let stats = draw_scene(ctx, &mut target, &state, opts.progress, shader)?;
            let data = target.resolve_color();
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
            display_only(data, display, Some(legend.into()), stats)
        }
        View::Overdraw => {
            let mut target = Target::new(w, h, [0.0; 4]);
            let overdraw = PipelineState {
                cull: opts.cull,
                depth_compare: CompareFunction::Always,
                depth_write: false,
                blend: Blend::Add,
            };
            let shader = |_: usize| -> ObjectShader<'_> {
                Box::new(|_: &Quad| V4::new(F4::ONE, F4::ZERO, F4::ZERO, F4::ZERO))
            };
            let stats = draw_scene(ctx, &mut target, &overdraw, opts.progress, shader)?;
            let mut data = target.resolve_color();
            for p in &mut data.pixels {
                p[3] = 1.0;
            }
            let (display, max) = views::heat_map(&data);
            display_only(
                data,
                display,
                Some(format!(
                    "fragments per pixel, depth test off: 1 (purple) to {max} (white)"
                )),
                stats,
            )
        }
        View::GlintCount => {
            // (sum of the cells' reflecting counts, cells, 0, glint lane) per pixel.
            let shader = |i: usize| -> ObjectShader<'_> {
                let shader = ctx.standard_shader(ctx.scene.objects[i].material);
                let zk16 = shader.material.glints.is_some_and(|g| {
                    g.method == crate::shading::glints::GlintMethod::ZirrKaplanyan16
                });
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
            let mut target = Target::new(w, h, [0.0; 4]);
            let stats = draw_scene(ctx, &mut target, &state, opts.progress, shader)?;
            let data = target.resolve_color();
            let lit: Vec<f32> = data
                .pixels
                .iter()
                .filter(|p| p[3] > 0.0)
                .map(|p| p[0])
                .collect();
            if lit.is_empty() {
                return Err(parameter(
                    "--view",
                    "glint-count: no material of this scene has Zirr & Kaplanyan 2016 glints"
                        .to_string(),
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
                        views::heat(0.15 + 0.85 * (1.0 + p[0]).log10() / scale)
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
            display_only(data, display, Some(legend), stats)
        }
        View::GlintCells | View::GlintLevel | View::GlintFootprint => {
            // Pass 1: (cells, level, 0, covered) of each glint material; others stay 0.
            let probe = |pick: fn(
                &crate::shading::glints::GlintInput,
                &crate::shading::glints::GlintOutput,
                usize,
            ) -> [f32; 3]| {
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
            let run = |pick| -> Result<(Image, DrawStats), Error> {
                let mut target = Target::new(w, h, [0.0; 4]);
                let stats = draw_scene(ctx, &mut target, &state, opts.progress, probe(pick))?;
                Ok((target.resolve_color(), stats))
            };
            let (cells_level, stats) = run(|_, o, l| [o.cells[l] as f32, o.level.0[l], 0.0])?;
            let glint_px: Vec<&[f32; 4]> =
                cells_level.pixels.iter().filter(|p| p[3] > 0.0).collect();
            if glint_px.is_empty() {
                return Err(parameter(
                    "--view",
                    format!("{}: no material of this scene has glints", opts.view.slug()),
                ));
            }
            match opts.view {
                View::GlintCells => {
                    // Histogram of cells per pixel, for the legend.
                    let mut hist = std::collections::BTreeMap::new();
                    for p in &glint_px {
                        *hist.entry(p[0] as u32).or_insert(0usize) += 1;
                    }
                    let mean =
                        glint_px.iter().map(|p| p[0] as f64).sum::<f64>() / glint_px.len() as f64;
                    let max = glint_px.iter().map(|p| p[0]).fold(0.0f32, f32::max);
                    let mut display = Image::new(w, h, [0.0, 0.0, 0.0, 1.0]);
                    for (o, p) in display.pixels.iter_mut().zip(&cells_level.pixels) {
                        if p[3] > 0.0 {
                            let c = views::heat(0.15 + 0.85 * p[0] / max.max(1.0));
                            *o = [c[0], c[1], c[2], 1.0];
                        }
                    }
                    let hist: Vec<String> = hist.iter().map(|(k, v)| format!("{k}:{v}")).collect();
                    display_only(cells_level, display, Some(format!("glint cells per pixel: mean {mean:.1}, max {max} (heat map); histogram cells:pixels {}", hist.join(" "))), stats)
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
                            let c = views::heat(0.15 + 0.85 * t);
                            *o = [c[0], c[1], c[2], 1.0];
                        }
                    }
                    display_only(data, display, Some(format!("glint grid level (log2 of the cell size in uv): {lo:.2} (purple) to {hi:.2} (white)")), stats)
                }
                _ => {
                    let (ddx, _) = run(|i, _, l| [i.duv_dx.x.0[l], i.duv_dx.y.0[l], 0.0])?;
                    let (ddy, _) = run(|i, _, l| [i.duv_dy.x.0[l], i.duv_dy.y.0[l], 0.0])?;
                    let mut target = Target::new(w, h, [bg.x, bg.y, bg.z, 1.0]);
                    draw_scene(ctx, &mut target, &state, None, standard)?;
                    let shaded = display_of_radiance(&target.resolve_color(), opts.exposure);
                    let levels = Image {
                        pixels: cells_level
                            .pixels
                            .iter()
                            .map(|p| [p[1], 0.0, 0.0, p[3]])
                            .collect(),
                        ..cells_level.clone()
                    };
                    let display = views::footprint_overlay(&shaded, &ddx, &ddy, &levels);
                    display_only(shaded, display, Some(format!("yellow: each sample pixel's uv footprint (conjugate axes ddx(uv), ddy(uv)); grey square: one cell of the finer glint grid; every {} px", views::FOOTPRINT_SPACING)), stats)
                }
            }
        }
        View::Derivative(kind, quantity) => {
            let mut target = Target::new(w, h, [0.0; 4]);
            let light = ctx.lights.first();
            let shader = move |_: usize| -> ObjectShader<'_> {
                Box::new(move |q: &Quad| {
                    let v = quantity.evaluate(q, eye, light);
                    V4::new(kind.apply(v), v, F4::ZERO, F4::ONE)
                })
            };
            let stats = draw_scene(ctx, &mut target, &state, opts.progress, shader)?;
            let data = target.resolve_color();
            let (display, scale) = views::false_color_signed(&data);
            display_only(
                data,
                display,
                Some(format!(
                    "{}({}): blue -{scale:.4e}, grey 0, red +{scale:.4e} (98th percentile; beyond saturates)",
                    kind.name(),
                    quantity.name()
                )),
                stats,
            )
        }
    })
}
