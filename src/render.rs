//! Rendering a [`Scene`]: the bridge from scene data to draw calls.
//!
//! One draw per object: the vertex shader transforms by `view_proj * model` (the exact
//! camera matrix of [`crate::scene::Camera::view_proj`]) and emits the standard
//! varyings (world position, world normal, uv); the fragment shader is the material's
//! or a debug view's. The rasterizer never sees the scene.
//!
//! Speed: the colour views hand the rasterizer the concrete [`StandardShader`]
//! ([`draw_scene_with`]), not a boxed `dyn Fn`, so the per-tile loop is monomorphized
//! for it and an inlinable shader is compiled into each [`crate::simd`] copy of the
//! loop. The colour view keeps its 1080p target (41 MB) for the next frame of the same
//! size and clears it, instead of allocating and page-faulting a new one each frame.

use std::collections::HashMap;
use std::path::PathBuf;

use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};

use crate::error::{parameter, Error};
use crate::quad::{FragmentShader, Quad, F4, V4};
use crate::raster::{self, Blend, CullMode, DrawStats, PipelineState, VertexShader};
use crate::resolve::{linear_to_srgb, Encoding};
use crate::scene::{Light, Mesh, Scene, TextureFilter};
use crate::shading::normal_map::{NormalMap, NormalMapFiltering, NormalMapParams};
use crate::shading::standard::{varyings, ShaderLight, StandardMaterial, StandardShader, Surface};
use crate::target::{CompareFunction, Image, Target};
use crate::texture::{Address, ColorSpace, Filter, Sampler, Texture};
use crate::views::{self, View};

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
    /// [`jitter_matrix`]), so quads and derivatives work as without it. `[0, 0]` (the
    /// default) leaves the camera matrix untouched, bit for bit.
    pub jitter: [f32; 2],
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
        }
    }
}

/// A rendered view: raw data for EXR, a display image for PNG.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// Raw values (radiance for the colour view; depth, derivatives... for the others).
    pub data: Image,
    /// What a PNG shows.
    pub display: Image,
    /// How `display` becomes 8-bit.
    pub encoding: Encoding,
    /// What the false colours mean, for views that have a scale.
    pub legend: Option<String>,
    pub stats: DrawStats,
}

/// Transforms an object's vertices and emits the standard varyings.
pub struct ObjectVertexShader<'a> {
    pub mesh: &'a Mesh,
    pub mvp: Mat4,
    pub model: Mat4,
    pub normal_matrix: Mat3,
}

impl<'a> ObjectVertexShader<'a> {
    /// The vertex shader of `mesh` placed by `model` and seen through `view_proj`.
    pub fn new(mesh: &'a Mesh, model: Mat4, view_proj: Mat4) -> Self {
        ObjectVertexShader {
            mesh,
            mvp: view_proj * model,
            model,
            normal_matrix: Mat3::from_mat4(model).inverse().transpose(),
        }
    }
}

impl VertexShader for ObjectVertexShader<'_> {
    fn varying_count(&self) -> usize {
        // The tangent frame travels only with meshes that have one (anisotropic
        // materials ask for it); the others pay for 8 varyings.
        if self.mesh.tangents.len() == self.mesh.positions.len() && !self.mesh.tangents.is_empty() {
            varyings::COUNT_WITH_TANGENT
        } else {
            varyings::COUNT
        }
    }
    #[inline]
    fn shade_vertex(&self, index: u32, out: &mut [f32]) -> Vec4 {
        let i = index as usize;
        let p = self.mesh.positions[i];
        let world = self.model.transform_point3(p);
        let n = self.normal_matrix * self.mesh.normals.get(i).copied().unwrap_or(Vec3::Z);
        let uv = self.mesh.uvs.get(i).copied().unwrap_or(Vec2::ZERO);
        out[..3].copy_from_slice(&world.to_array());
        out[3..6].copy_from_slice(&n.to_array());
        out[6..8].copy_from_slice(&uv.to_array());
        if out.len() >= varyings::COUNT_WITH_TANGENT {
            // Tangents transform with the model matrix (they lie in the surface).
            let t = self.mesh.tangents[i];
            let tw = Mat3::from_mat4(self.model) * t.truncate();
            out[8..11].copy_from_slice(&tw.to_array());
            out[11] = t.w;
        }
        self.mvp * p.extend(1.0)
    }
}

/// The scene's lights as the shaders see them.
pub fn shader_lights(scene: &Scene) -> Vec<ShaderLight> {
    scene
        .lights
        .iter()
        .map(|l| match *l {
            Light::Point {
                position,
                color,
                intensity,
            } => ShaderLight::Point {
                position,
                intensity: color * intensity,
            },
            Light::Directional {
                direction,
                color,
                intensity,
            } => ShaderLight::Directional {
                direction,
                irradiance: color * intensity,
            },
        })
        .collect()
}

/// The sampler a material asks for.
pub fn material_sampler(filter: TextureFilter, max_anisotropy: u32) -> Sampler {
    let mut s = Sampler::new(match filter {
        TextureFilter::Nearest => Filter::Nearest,
        TextureFilter::Bilinear => Filter::Bilinear,
        TextureFilter::Trilinear => Filter::Trilinear,
    });
    s.max_anisotropy = max_anisotropy.clamp(1, 16);
    s.address_u = Address::Repeat;
    s.address_v = Address::Repeat;
    s
}

/// Loads every normal map the scene's materials use, once each, with the LEAN moments
/// where some material reading the file filters it with LEAN.
pub fn load_normal_maps(scene: &Scene) -> Result<HashMap<PathBuf, NormalMap>, Error> {
    let mut map = HashMap::new();
    for m in &scene.materials {
        if let Some(path) = &m.normal_map {
            if !map.contains_key(path) {
                let lean = scene.materials.iter().any(|o| {
                    o.normal_map.as_ref() == Some(path)
                        && o.normal_map_filtering == NormalMapFiltering::Lean
                });
                map.insert(path.clone(), NormalMap::load(path, lean)?);
            }
        }
    }
    Ok(map)
}

/// Loads every texture the scene's materials use, once each.
pub fn load_textures(scene: &Scene) -> Result<HashMap<PathBuf, Texture>, Error> {
    let mut map = HashMap::new();
    for m in &scene.materials {
        if let Some(path) = &m.base_color_texture {
            if !map.contains_key(path) {
                map.insert(path.clone(), Texture::load(path, ColorSpace::Srgb)?);
            }
        }
    }
    Ok(map)
}

/// Validates a target size: [`Target::check_size`] (sides and memory budget).
pub fn check_size(width: u32, height: u32) -> Result<(), Error> {
    Target::check_size(width, height)
}

/// A shader that runs once per object draw: the view's fragment shader.
pub type ObjectShader<'a> = Box<dyn Fn(&Quad) -> V4 + Sync + 'a>;

/// Renders `scene` as `opts.view`.
pub fn render(scene: &Scene, opts: &RenderOptions) -> Result<Rendered, Error> {
    match opts.threads {
        Some(0) => Err(parameter("threads", "must be at least 1")),
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| parameter("threads", e.to_string()))?;
            pool.install(|| render_in_pool(scene, opts))
        }
        None => render_in_pool(scene, opts),
    }
}

/// Everything a view's per-object shader may read.
pub struct FrameContext<'a> {
    pub scene: &'a Scene,
    pub lights: Vec<ShaderLight>,
    pub textures: HashMap<PathBuf, Texture>,
    /// Decoded normal maps, by path.
    pub normal_maps: HashMap<PathBuf, NormalMap>,
    pub view_proj: Mat4,
}

impl FrameContext<'_> {
    /// The standard shader of object `i`'s material.
    pub fn standard_shader(&self, material: usize) -> StandardShader<'_> {
        let m = &self.scene.materials[material];
        StandardShader {
            eye: self.scene.camera.eye,
            ambient: self.scene.ambient,
            lights: &self.lights,
            material: StandardMaterial {
                base_color: m.base_color,
                roughness: m.roughness,
                metallic: m.metallic,
                specular: m.specular,
                uv_scale: m.uv_scale,
                anisotropic_roughness: m.anisotropic_roughness,
                ndf: m.ndf,
                specular_aa: m.specular_aa,
                glints: m.glints,
                normal_map: m.normal_map.as_ref().map(|_| NormalMapParams {
                    strength: m.normal_map_strength,
                    filtering: m.normal_map_filtering,
                }),
            },
            base_color_texture: m.base_color_texture.as_ref().and_then(|p| {
                self.textures
                    .get(p)
                    .map(|t| (t, material_sampler(m.texture_filter, m.max_anisotropy)))
            }),
            normal_map: m.normal_map.as_ref().and_then(|p| {
                self.normal_maps
                    .get(p)
                    .map(|t| (t, material_sampler(m.texture_filter, m.max_anisotropy)))
            }),
        }
    }
}

/// The clip-space translation that makes a `width` x `height` render sample every
/// pixel at its centre plus `jitter` pixels (x right, y down): it moves the image by
/// `-jitter`, i.e. NDC by `(-2 jx / W, +2 jy / H)` (NDC y is up). Multiply it on the
/// left of the view-projection.
pub fn jitter_matrix(jitter: [f32; 2], width: u32, height: u32) -> Mat4 {
    Mat4::from_translation(Vec3::new(
        -2.0 * jitter[0] / width as f32,
        2.0 * jitter[1] / height as f32,
        0.0,
    ))
}

/// Prepares the per-frame data shared by every draw.
pub fn frame_context(scene: &Scene) -> Result<FrameContext<'_>, Error> {
    check_size(scene.width, scene.height)?;
    Ok(FrameContext {
        scene,
        lights: shader_lights(scene),
        textures: load_textures(scene)?,
        normal_maps: load_normal_maps(scene)?,
        view_proj: scene.camera.view_proj(scene.aspect()),
    })
}

/// Draws every object of the scene into `target`, object `i` with the shader
/// `shader(i)`.
pub fn draw_scene<'s>(
    ctx: &FrameContext<'_>,
    target: &mut Target,
    state: &PipelineState,
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
    shader: impl Fn(usize) -> ObjectShader<'s>,
) -> Result<DrawStats, Error> {
    draw_scene_with(ctx, target, state, progress, shader)
}

/// [`draw_scene`] with a shader of a concrete type: the per-tile loop is monomorphized
/// for it, so its code can be inlined into the loop (and compiled for the active
/// [`crate::simd`] level there) instead of called through a `dyn Fn`.
pub fn draw_scene_with<S: FragmentShader>(
    ctx: &FrameContext<'_>,
    target: &mut Target,
    state: &PipelineState,
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
    shader: impl Fn(usize) -> S,
) -> Result<DrawStats, Error> {
    let mut stats = DrawStats::default();
    let objects = &ctx.scene.objects;
    let (tx, ty) = target.tiles();
    let per_draw = (tx * ty) as usize;
    let total = per_draw * objects.len();
    for (i, obj) in objects.iter().enumerate() {
        let vs = ObjectVertexShader::new(&obj.mesh, obj.transform, ctx.view_proj);
        let shader = shader(i);
        let base = i * per_draw;
        let report = |done: usize, _: usize| {
            if let Some(p) = progress {
                p(base + done, total);
            }
        };
        stats += raster::draw_with_progress(
            target,
            state,
            &vs,
            obj.mesh.positions.len() as u32,
            &obj.mesh.indices,
            &shader,
            &report,
        )?;
    }
    Ok(stats)
}

/// Tone-mapped colour as display values (sRGB-encoded, in [0, 1]).
pub fn display_of_radiance(img: &Image, exposure: f32) -> Image {
    let mut out = img.clone();
    for p in &mut out.pixels {
        for c in &mut p[..3] {
            let v = (*c * exposure).clamp(0.0, 1.0);
            *c = if v.is_nan() { 0.0 } else { linear_to_srgb(v) };
        }
        p[3] = 1.0;
    }
    out
}

/// The colour view's target of the last frame, kept for the next one of the same size:
/// a 1080p target is 41 MB, and allocating it anew costs a page fault per 4 KiB. At
/// most one is kept (the memory a frame peaks at anyway).
static SPARE_TARGET: std::sync::Mutex<Option<Target>> = std::sync::Mutex::new(None);

/// A cleared `w` x `h` target: the spare one if it has that size, else a new one.
fn take_target(w: u32, h: u32, clear: [f32; 4]) -> Target {
    let spare = SPARE_TARGET.lock().map(|mut s| s.take()).unwrap_or(None);
    match spare {
        Some(mut t) if t.width() == w && t.height() == h => {
            t.clear(clear);
            t
        }
        _ => Target::new(w, h, clear),
    }
}

fn give_back_target(t: Target) {
    if let Ok(mut s) = SPARE_TARGET.lock() {
        *s = Some(t);
    }
}

fn render_in_pool(scene: &Scene, opts: &RenderOptions) -> Result<Rendered, Error> {
    let mut ctx = frame_context(scene)?;
    if opts.jitter != [0.0, 0.0] {
        let [jx, jy] = opts.jitter;
        if !(jx.is_finite() && jy.is_finite()) {
            return Err(parameter(
                "jitter",
                format!("must be finite, got [{jx}, {jy}]"),
            ));
        }
        ctx.view_proj = jitter_matrix(opts.jitter, scene.width, scene.height) * ctx.view_proj;
    }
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
        display,
        encoding: Encoding::Display,
        legend,
        stats,
    };
    let eye = scene.camera.eye;
    Ok(match opts.view {
        View::Color | View::QuadGrid | View::Helpers => {
            let mut target = take_target(w, h, [bg.x, bg.y, bg.z, 1.0]);
            if opts.view == View::Helpers {
                target = target.with_invocation_counts();
            }
            let stats = draw_scene_with(ctx, &mut target, &state, opts.progress, |i| {
                ctx.standard_shader(ctx.scene.objects[i].material)
            })?;
            let data = target.resolve_color();
            match opts.view {
                View::Color => {
                    give_back_target(target);
                    Rendered {
                        display: data.clone(),
                        data,
                        encoding: Encoding::Radiance {
                            exposure: opts.exposure,
                        },
                        legend: None,
                        stats,
                    }
                }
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
