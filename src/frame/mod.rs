//! One frame of a [`Scene`]: the bridge from scene data to draw calls.
//!
//! One draw per object: the vertex shader transforms by `view_proj * model` (the exact
//! camera matrix of [`crate::scene::Camera::view_proj`]) and emits the standard
//! varyings (world position, world normal, uv); the fragment shader is the material's
//! or a debug view's. The rasterizer never sees the scene. The [`PreparedScene`]
//! (textures and normal maps decoded once) is what every frame draws from; the views
//! ([`crate::views`]) draw through [`draw_scene`] with [`FrameOptions`], and
//! [`crate::render`] above them picks the view.
//!
//! Speed: the colour views hand the rasterizer the concrete [`StandardShader`]
//! ([`draw_scene`]), not a boxed `dyn Fn`, so the per-tile loop is monomorphized
//! for it and an inlinable shader is compiled into each [`crate::simd`] copy of the
//! loop.
//!
//! [`StandardShader`]: crate::shading::standard::StandardShader

mod custom;
mod prepared;

use std::collections::HashMap;
use std::path::PathBuf;

pub use custom::{
    CustomShader, FrameBindings, MaterialShading, ShaderFactory, ShaderTrace, TraceRow,
};
pub use prepared::{scene_files, PreparedScene};

use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};

use crate::error::Error;
use crate::quad::{FragmentShader, Quad};
use crate::raster::{
    self, CullMode, DrawBuffers, DrawOptions, DrawStats, PipelineState, VertexShader,
};
use crate::resolve::{linear_to_srgb, Encoding};
use crate::scene::{Light, Mesh, Scene, TextureFilter};
use crate::shading::normal_map::NormalMap;
use crate::shading::standard::{varyings, ShaderLight};
use crate::target::{Image, Target};
use crate::texture::{Address, ColorSpace, Filter, Sampler, Texture};
use crate::wide::V4;

/// How a frame is drawn, whatever the view: the part of
/// [`crate::render::RenderOptions`] that every view's draws share.
#[derive(Clone, Copy)]
pub struct FrameOptions<'a> {
    /// Worker threads; `None` uses rayon's default (one per core).
    pub threads: Option<usize>,
    /// Exposure of the PNG tone map.
    pub exposure: f32,
    /// Which faces to cull.
    pub cull: CullMode,
    /// Called with (tiles done, tiles total) over all draws.
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
    /// Sub-pixel sample offset in pixels, x right and y down (framebuffer axes), each
    /// in [-0.5, 0.5): every pixel is sampled at its centre plus this offset. Applied
    /// as a clip-space translation after the projection (the usual TAA jitter, see
    /// [`jitter_matrix`]), so quads and derivatives work as without it. `[0, 0]` (the
    /// default) leaves the camera matrix untouched, bit for bit.
    pub jitter: [f32; 2],
    /// Multiplies every screen-space derivative the shaders use (texture and
    /// normal-map LOD, the NDF filters, the glint footprint): with `1/k` each sample of
    /// a `k x k` jittered supersample filters over its own stratum, as a `k`-times
    /// resolution render would. Positive and finite; 1 (the default) changes nothing.
    pub footprint_scale: f32,
}

impl Default for FrameOptions<'_> {
    fn default() -> Self {
        FrameOptions {
            threads: None,
            exposure: 1.0,
            cull: CullMode::None,
            progress: None,
            jitter: [0.0, 0.0],
            footprint_scale: 1.0,
        }
    }
}

/// A rendered view: raw data for EXR, a display image for PNG.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// Raw values (radiance for the colour view; depth, derivatives... for the others).
    pub data: Image,
    /// What a PNG shows, where it is not `data` itself (the colour view's PNG is
    /// `data` through `encoding`): see [`Rendered::display`].
    pub display_image: Option<Image>,
    /// How `display` becomes 8-bit.
    pub encoding: Encoding,
    /// What the false colours mean, for views that have a scale.
    pub legend: Option<String>,
    /// What the draws did and how long each stage took.
    pub stats: DrawStats,
}

impl Rendered {
    /// What a PNG shows: the display image of a debug view, or the data (linear
    /// radiance, encoded by `encoding`).
    pub fn display(&self) -> &Image {
        self.display_image.as_ref().unwrap_or(&self.data)
    }
}

/// Transforms an object's vertices and emits the standard varyings.
pub struct ObjectVertexShader<'a> {
    /// The mesh whose vertices are transformed.
    pub mesh: &'a Mesh,
    /// Model-view-projection matrix: object space to clip space.
    pub mvp: Mat4,
    /// Object space to world space (positions).
    pub model: Mat4,
    /// Object space to world space for normals (the inverse transpose of `model`'s 3x3).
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

/// Loads every normal map the scene's materials use, once each, with the slope moments
/// where some material reading the file filters it with LEAN or CLEAN
/// ([`crate::shading::normal_map::NormalMapFiltering::needs_moments`]); Toksvig, vMF
/// and none build none.
pub fn load_normal_maps(scene: &Scene) -> Result<HashMap<PathBuf, NormalMap>, Error> {
    let mut map = HashMap::new();
    for m in &scene.materials {
        if let Some(path) = &m.normal_map {
            if !map.contains_key(path) {
                let moments = scene.materials.iter().any(|o| {
                    o.normal_map.as_ref() == Some(path) && o.normal_map_filtering.needs_moments()
                });
                map.insert(path.clone(), NormalMap::load(path, moments)?);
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

/// A shader that runs once per object draw: the view's fragment shader.
pub type ObjectShader<'a> = Box<dyn Fn(&Quad) -> V4 + Sync + 'a>;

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

/// Draws every object of the scene into `target`, object `i` with the shader
/// `shader(i)`; `opts.progress` sees the tiles of all the draws. The shader's type is
/// a parameter, so the per-tile loop is monomorphized for it and its code can be
/// inlined there (and compiled for the active [`crate::simd`] level).
pub fn draw_scene<S: FragmentShader>(
    ctx: &PreparedScene<'_>,
    target: &mut Target,
    state: &PipelineState,
    shader: impl Fn(usize) -> S,
    opts: DrawOptions<'_>,
) -> Result<DrawStats, Error> {
    draw_scene_then(ctx, target, state, shader, opts, None)
}

/// [`draw_scene`], the last draw finishing each tile with `finish` (a scene with
/// nothing to draw has its clear written and every tile finished here).
pub(crate) fn draw_scene_then<S: FragmentShader>(
    ctx: &PreparedScene<'_>,
    target: &mut Target,
    state: &PipelineState,
    shader: impl Fn(usize) -> S,
    opts: DrawOptions<'_>,
    finish: Option<raster::TileFinish<'_>>,
) -> Result<DrawStats, Error> {
    let mut own = DrawBuffers::default();
    let buffers = opts.buffers.unwrap_or(&mut own);
    let progress = opts.progress;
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
        let last = i + 1 == objects.len();
        stats += raster::draw_then(
            target,
            state,
            &vs,
            obj.mesh.positions.len() as u32,
            &obj.mesh.indices,
            &shader,
            DrawOptions {
                buffers: Some(&mut *buffers),
                progress: Some(&report),
            },
            finish.filter(|_| last),
        )?;
    }
    if let (Some(f), true) = (finish, objects.is_empty()) {
        use rayon::prelude::*;
        target.flush_clear();
        target.tiles_mut().par_iter().for_each(f);
    }
    Ok(stats)
}

/// [`draw_scene`] into one tile of the scene's target: every object's draw through
/// [`raster::draw_tile`] (the frame's vertex stage, setup and binning test, the tile's
/// bin alone, the same tile kernel), in the frame's order, so the tile gets the
/// frame's pixels bit for bit.
pub(crate) fn draw_scene_tile<S: FragmentShader>(
    ctx: &PreparedScene<'_>,
    tile: &mut crate::target::TileTarget<'_>,
    state: &PipelineState,
    shader: impl Fn(usize) -> S,
    buffers: &mut DrawBuffers,
) -> Result<DrawStats, Error> {
    let (w, h) = (ctx.scene.width, ctx.scene.height);
    let mut stats = DrawStats::default();
    for (i, obj) in ctx.scene.objects.iter().enumerate() {
        let vs = ObjectVertexShader::new(&obj.mesh, obj.transform, ctx.view_proj);
        stats += raster::draw_tile(
            w,
            h,
            tile,
            state,
            &vs,
            obj.mesh.positions.len() as u32,
            &obj.mesh.indices,
            &shader(i),
            buffers,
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
