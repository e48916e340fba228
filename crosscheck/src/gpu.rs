//! Headless wgpu renderer that draws a [`GpuFrame`] the way quadraster does
//! and reads back per-pixel debug values (coverage, depth, derivatives, shading).

use std::fmt;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

/// Env var: case-insensitive substring of the adapter name to use.
pub const ADAPTER_ENV: &str = "QUADRASTER_ADAPTER";

/// Most lights the shader takes (quadraster's limit too).
pub const MAX_LIGHTS: usize = 4;

/// `(1, frag_coord.z, front_facing, 0)`.
pub const MODE_COVERAGE_DEPTH: u32 = 0;
/// `(uv.x, uv.y, dpdxFine(uv).x, dpdxFine(uv).y)`.
pub const MODE_UV_DX: u32 = 1;
/// `(dpdyFine(uv).x, dpdyFine(uv).y, dpdxCoarse(uv).x, dpdyCoarse(uv).y)`.
pub const MODE_UV_DY_COARSE: u32 = 2;
/// Interpolated, unnormalized normal `(n.x, n.y, n.z, 0)`.
pub const MODE_NORMAL: u32 = 3;
/// `dpdxFine` of the unnormalized interpolated normal.
pub const MODE_NORMAL_DX: u32 = 4;
/// `dpdyFine` of the unnormalized interpolated normal.
pub const MODE_NORMAL_DY: u32 = 5;
/// `(hpp.x, hpp.y, dpdxFine(hpp).x, dpdxFine(hpp).y)`.
pub const MODE_HPP_DX: u32 = 6;
/// `(dpdyFine(hpp).x, dpdyFine(hpp).y, dpdxCoarse(hpp).x, dpdyCoarse(hpp).y)`.
pub const MODE_HPP_DY_COARSE: u32 = 7;
/// Shaded linear colour `(r, g, b, a)`: `a` is 1 on the original path; on the general
/// path the quad's sum of n.z, whose sign picks the tangent frame's branch.
pub const MODE_SHADED: u32 = 8;
/// `(fwidthFine(shaded colour).rgb, fwidthFine(frag_coord.z))`: the reference gradients
/// the cross-check's tolerances scale with.
pub const MODE_FWIDTH: u32 = 9;
/// Glints, first light: `(D, sum of the cells' reflecting counts, cells visited, grid
/// level)` of the glint method (zero for materials without glints). The count sum is
/// integer-valued: where the two sides differ, a discrete draw flipped.
pub const MODE_GLINT: u32 = 10;
/// Number of modes; valid modes are `0..MODE_COUNT`.
pub const MODE_COUNT: u32 = 11;

pub(crate) const SHADER: &str = include_str!("shader.wgsl");
const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
pub(crate) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const TEXEL_BYTES: u32 = 16;
/// Per-draw uniforms sit at this stride so one buffer serves all draws via dynamic offsets.
pub(crate) const DRAW_STRIDE: u64 = 512;

/// GGX/Smith/Schlick material, as quadraster's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpuMaterial {
    pub base_color: [f32; 3],
    /// GGX alpha (already squared-roughness if the caller wants that).
    pub roughness: f32,
    pub metallic: f32,
    pub specular: f32,
    /// quadraster's general path (`!StandardMaterial::is_original()`): the fields
    /// below apply; otherwise the original isotropic GGX with `roughness`.
    pub general: bool,
    /// The NDF and its Smith term.
    pub ndf: GpuNdf,
    /// `StandardMaterial::alpha2()`: squared alphas along the tangent and bitangent.
    pub alpha2: [f32; 2],
    /// The specular antialiasing filter.
    pub specular_aa: GpuSpecularAa,
    /// `StandardMaterial::uv_scale`: glints read the footprint of the scaled uv.
    pub uv_scale: [f32; 2],
    /// Glints (general path only): the method's `D` replaces the smooth NDF.
    pub glints: Option<GpuGlints>,
}

/// The NDF, as the WGSL's `ndf` uniform (quadraster's own type: the two sides cannot
/// drift apart).
pub use quadraster::shading::brdf::Ndf as GpuNdf;
use quadraster::shading::glints::zirr_kaplanyan16::Biscale;
/// A material's glints (quadraster's own type).
pub use quadraster::shading::glints::GlintMaterial as GpuGlints;
use quadraster::shading::glints::GlintMethod;
/// The specular antialiasing method (quadraster's own type).
pub use quadraster::shading::specular_aa::SpecularAa as GpuSpecularAa;

/// The `g_*` fields of the WGSL's `Draw` for a material's glints. Per-material
/// constants are computed here with quadraster's own code (`Biscale::new`, the size
/// variation's `exp(sigma^2) - 1`), so the two sides start from the same bits; the
/// shader does the per-pixel work.
fn glint_uniform(g: Option<&GpuGlints>) -> GlintUniform {
    let Some(g) = g else {
        return GlintUniform::zeroed();
    };
    let p = &g.params;
    let b = Biscale::new(p);
    let sigma = p.size_variation.ln() / 4.0;
    GlintUniform {
        method: match g.method {
            GlintMethod::ZirrKaplanyan16Stable => 1,
            // Not ported: the smooth NDF on both sides.
            GlintMethod::DeliotBelcour23 | GlintMethod::DeliotBelcour23Stable => 2,
            // Not ported: `frame::with_ported_zk16` maps it to the stable variant.
            GlintMethod::ZirrKaplanyan16 => 0,
        },
        density: p.density.max(0.0),
        alpha_gx: b.alpha_g[0],
        alpha_gy: b.alpha_g[1],
        alpha_m: b.alpha_m,
        bin: b.alpha_m + p.search_cone.max(0.0),
        size_variation: p.size_variation,
        expm1_sigma2: (sigma * sigma).exp() - 1.0,
        dynamic_range: p.dynamic_range.max(0.0),
        seed: p.seed,
    }
}

/// `(method, param0, param1)` of the WGSL's `Draw` for a filter.
pub(crate) fn specular_aa_uniform(aa: GpuSpecularAa) -> (u32, f32, f32) {
    match aa {
        GpuSpecularAa::None => (0, 0.0, 0.0),
        GpuSpecularAa::Kaplanyan16 { clamp } => (1, clamp, 0.0),
        GpuSpecularAa::Tokuyoshi19 => (2, 0.0, 0.0),
        GpuSpecularAa::Tokuyoshi21 {
            axis_aligned: false,
        } => (3, 0.0, 0.0),
        GpuSpecularAa::Tokuyoshi21 { axis_aligned: true } => (4, 0.0, 0.0),
        GpuSpecularAa::NormalVariance { sigma2, factor } => (5, sigma2, factor),
    }
}

impl GpuMaterial {
    /// The original isotropic GGX material (no filter).
    pub const fn original(
        base_color: [f32; 3],
        roughness: f32,
        metallic: f32,
        specular: f32,
    ) -> Self {
        GpuMaterial {
            base_color,
            roughness,
            metallic,
            specular,
            general: false,
            ndf: GpuNdf::Ggx,
            alpha2: [roughness * roughness; 2],
            specular_aa: GpuSpecularAa::None,
            uv_scale: [1.0, 1.0],
            glints: None,
        }
    }
}

/// One indexed triangle list with its transforms.
#[derive(Clone, Debug, PartialEq)]
pub struct GpuDraw {
    pub positions: Vec<[f32; 3]>,
    /// Empty means all zero (the shader then uses n = (0, 0, 1)).
    pub normals: Vec<[f32; 3]>,
    /// Empty means all zero.
    pub uvs: Vec<[f32; 2]>,
    /// Mesh tangents `(xyz, bitangent sign)`, transformed by `model` as quadraster's
    /// vertex stage does; empty: the shader builds the frame from the normal
    /// (`quad_tangent_frame`), as quadraster does for meshes without tangents.
    pub tangents: Vec<[f32; 4]>,
    pub indices: Vec<u32>,
    /// Column-major, as glam's `to_cols_array_2d`.
    pub mvp: [[f32; 4]; 4],
    pub model: [[f32; 4]; 4],
    /// Inverse-transpose of `model`, as 4x4.
    pub normal_matrix: [[f32; 4]; 4],
    pub material: GpuMaterial,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GpuLight {
    Point {
        position: [f32; 3],
        color: [f32; 3],
        intensity: f32,
    },
    Directional {
        /// Direction the light travels.
        direction: [f32; 3],
        color: [f32; 3],
        intensity: f32,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct GpuFrame {
    pub width: u32,
    pub height: u32,
    pub eye: [f32; 3],
    /// Not drawn: background pixels read back as zero; the caller composites from mode 0.
    pub background: [f32; 3],
    pub ambient: [f32; 3],
    /// Up to [`MAX_LIGHTS`]. Light 0 defines `l` for the half vector; with none, `l = n`.
    pub lights: Vec<GpuLight>,
    pub draws: Vec<GpuDraw>,
    pub cull_back_faces: bool,
}

/// What the chosen adapter says about itself, for reports.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AdapterReport {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    /// Driver name, e.g. "llvmpipe".
    pub driver: String,
    /// Driver version string, e.g. "Mesa 22.3.6 (LLVM 15.0.6)".
    pub driver_info: String,
}

impl fmt::Display for AdapterReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} ({}, {}; driver {} {})",
            self.name, self.backend, self.device_type, self.driver, self.driver_info
        )
    }
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum GpuError {
    /// No adapter at all.
    NoAdapter,
    /// `QUADRASTER_ADAPTER` matched none of the listed adapters.
    AdapterNotMatched {
        wanted: String,
        available: Vec<String>,
    },
    RequestDevice(String),
    /// The frame cannot be drawn (bad sizes, indices, mode...).
    InvalidFrame(String),
    /// A wgpu validation or device error.
    Wgpu(String),
    /// Mapping the readback buffer failed.
    Readback(String),
}

impl fmt::Display for GpuError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GpuError::NoAdapter => write!(
                f,
                "no wgpu adapter found: install a Vulkan driver, e.g. \
                 `apt-get install -y mesa-vulkan-drivers` (lavapipe)"
            ),
            GpuError::AdapterNotMatched { wanted, available } => write!(
                f,
                "{ADAPTER_ENV}={wanted:?} matches no wgpu adapter; available: {}",
                available.join(", ")
            ),
            GpuError::RequestDevice(e) => write!(f, "wgpu request_device failed: {e}"),
            GpuError::InvalidFrame(e) => write!(f, "invalid frame: {e}"),
            GpuError::Wgpu(e) => write!(f, "wgpu error: {e}"),
            GpuError::Readback(e) => write!(f, "readback failed: {e}"),
        }
    }
}

impl std::error::Error for GpuError {}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct LightUniform {
    vector: [f32; 3],
    kind: u32,
    color: [f32; 3],
    intensity: f32,
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct FrameUniform {
    eye: [f32; 3],
    mode: u32,
    ambient: [f32; 3],
    light_count: u32,
    lights: [LightUniform; MAX_LIGHTS],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct DrawUniform {
    mvp: [[f32; 4]; 4],
    model: [[f32; 4]; 4],
    normal_matrix: [[f32; 4]; 4],
    base_color: [f32; 3],
    roughness: f32,
    metallic: f32,
    specular: f32,
    general: u32,
    ndf: u32,
    method: u32,
    alpha2_t: f32,
    alpha2_b: f32,
    param0: f32,
    param1: f32,
    // 1: the draw has tangents (location 3).
    has_tangent: u32,
    uv_scale: [f32; 2],
    glint: GlintUniform,
    // The deferred G-buffer's material index of the draw.
    material_id: u32,
    // Pads to DRAW_STRIDE.
    _pad: [u32; 53],
}

/// The WGSL's `g_*` fields: 0 none, 1 Zirr & Kaplanyan 2016, 2 Deliot & Belcour 2023.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct GlintUniform {
    method: u32,
    density: f32,
    alpha_gx: f32,
    alpha_gy: f32,
    alpha_m: f32,
    bin: f32,
    size_variation: f32,
    expm1_sigma2: f32,
    dynamic_range: f32,
    seed: u32,
}

/// WGSL size of `Draw` (its struct rounds up to 16 bytes).
const DRAW_BINDING_SIZE: u64 = 304;

const _: () = assert!(std::mem::size_of::<DrawUniform>() as u64 == DRAW_STRIDE);
const _: () = assert!(std::mem::size_of::<FrameUniform>() == 160);

/// The `Frame` uniform of `frame` in mode 0 ([`GpuContext::render_modes`] sets `mode`).
fn frame_uniform(frame: &GpuFrame) -> Result<FrameUniform, GpuError> {
    if frame.lights.len() > MAX_LIGHTS {
        return Err(GpuError::InvalidFrame(format!(
            "{} lights, at most {MAX_LIGHTS}",
            frame.lights.len()
        )));
    }
    let mut lights = [LightUniform::zeroed(); MAX_LIGHTS];
    for (dst, light) in lights.iter_mut().zip(&frame.lights) {
        *dst = match *light {
            GpuLight::Point {
                position,
                color,
                intensity,
            } => LightUniform {
                vector: position,
                kind: 0,
                color,
                intensity,
            },
            GpuLight::Directional {
                direction,
                color,
                intensity,
            } => LightUniform {
                vector: direction,
                kind: 1,
                color,
                intensity,
            },
        };
    }
    Ok(FrameUniform {
        eye: frame.eye,
        mode: 0,
        ambient: frame.ambient,
        light_count: frame.lights.len() as u32,
        lights,
    })
}

/// The `Draw` uniform of draw `d`, `material_id` its deferred material index.
fn draw_uniform(d: &GpuDraw, material_id: u32) -> DrawUniform {
    let (method, param0, param1) = specular_aa_uniform(d.material.specular_aa);
    DrawUniform {
        mvp: d.mvp,
        model: d.model,
        normal_matrix: d.normal_matrix,
        base_color: d.material.base_color,
        roughness: d.material.roughness,
        metallic: d.material.metallic,
        specular: d.material.specular,
        general: d.material.general as u32,
        ndf: match d.material.ndf {
            GpuNdf::Ggx => 0,
            GpuNdf::Beckmann => 1,
        },
        method,
        alpha2_t: d.material.alpha2[0],
        alpha2_b: d.material.alpha2[1],
        param0,
        param1,
        has_tangent: !d.tangents.is_empty() as u32,
        uv_scale: d.material.uv_scale,
        glint: glint_uniform(d.material.glints.as_ref()),
        material_id,
        _pad: [0; 53],
    }
}

/// The bytes of the `Frame` uniform and of each draw's `Draw` uniform (its WGSL
/// struct's [`DRAW_BINDING_SIZE`] bytes) that [`GpuContext::render_modes`] uploads for
/// `frame` in `mode`: what any other runner of `shader.wgsl` must read to draw the
/// same frame.
pub fn uniform_bytes(frame: &GpuFrame, mode: u32) -> Result<(Vec<u8>, Vec<Vec<u8>>), GpuError> {
    let mut f = frame_uniform(frame)?;
    f.mode = mode;
    let draws = frame
        .draws
        .iter()
        .map(|d| bytemuck::bytes_of(&draw_uniform(d, 0))[..DRAW_BINDING_SIZE as usize].to_vec())
        .collect();
    Ok((bytemuck::bytes_of(&f).to_vec(), draws))
}

/// A device, queue and the two pipelines (cull on/off).
pub struct GpuContext {
    pub(crate) device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    info: AdapterReport,
    max_texture_dim: u32,
    pub(crate) bind_group_layout: wgpu::BindGroupLayout,
    pipeline_cull: wgpu::RenderPipeline,
    pipeline_no_cull: wgpu::RenderPipeline,
    /// The same, specialised to [`MODE_SHADED`] (`SHADED_ONLY`), with glints and
    /// without (`GLINTS`, for frames none of whose materials has glints): the shader
    /// the bench times compiles none of the debug modes' work, nor the glints where
    /// no material uses them, as a renderer's own shaders would.
    pipeline_shaded_cull: [wgpu::RenderPipeline; 2],
    pipeline_shaded_no_cull: [wgpu::RenderPipeline; 2],
    glint_layout: wgpu::BindGroupLayout,
    glint_pipeline: wgpu::ComputePipeline,
}

/// One glint evaluation's input for [`GpuContext::eval_glints`]: a lane of quadraster's
/// `GlintInput` (the scaled uv, its fine derivatives, the tangent-frame half vector).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlintSample {
    pub uv: [f32; 2],
    pub duv_dx: [f32; 2],
    pub duv_dy: [f32; 2],
    pub h: [f32; 3],
}

pub(crate) struct GpuMesh {
    pub(crate) positions: wgpu::Buffer,
    pub(crate) normals: wgpu::Buffer,
    pub(crate) uvs: wgpu::Buffer,
    pub(crate) tangents: wgpu::Buffer,
    pub(crate) indices: wgpu::Buffer,
    pub(crate) index_count: u32,
    pub(crate) uniform_offset: u32,
    /// Its index in `GpuFrame::draws`.
    pub(crate) draw: usize,
}

/// A frame uploaded once; re-rendered per mode or per timing iteration.
pub(crate) struct Prepared {
    pub(crate) width: u32,
    pub(crate) height: u32,
    pub(crate) padded_row: u32,
    pub(crate) cull: bool,
    /// Some material of the frame has glints.
    pub(crate) glints: bool,
    pub(crate) frame_uniform: FrameUniform,
    pub(crate) frame_buffer: wgpu::Buffer,
    pub(crate) bind_group: wgpu::BindGroup,
    pub(crate) meshes: Vec<GpuMesh>,
    pub(crate) color_view: wgpu::TextureView,
    pub(crate) color: wgpu::Texture,
    pub(crate) depth_view: wgpu::TextureView,
    pub(crate) readback: wgpu::Buffer,
}

fn device_type_rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

fn backend_rank(b: wgpu::Backend) -> u8 {
    // GL goes last: its derivative and rasterization paths are the least direct.
    match b {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        wgpu::Backend::Gl => 1,
        _ => 2,
    }
}

fn select_adapter(
    adapters: Vec<wgpu::Adapter>,
    wanted: Option<&str>,
) -> Result<wgpu::Adapter, GpuError> {
    if adapters.is_empty() {
        return Err(GpuError::NoAdapter);
    }
    let rank = |a: &wgpu::Adapter| {
        let i = a.get_info();
        (device_type_rank(i.device_type), backend_rank(i.backend))
    };
    if let Some(wanted) = wanted {
        let needle = wanted.to_lowercase();
        let names: Vec<String> = adapters
            .iter()
            .map(|a| {
                let i = a.get_info();
                format!("{} ({:?})", i.name, i.backend)
            })
            .collect();
        // One name can show up on several backends (llvmpipe: Vulkan and GL); rank those too.
        return adapters
            .into_iter()
            .filter(|a| a.get_info().name.to_lowercase().contains(&needle))
            .min_by_key(rank)
            .ok_or(GpuError::AdapterNotMatched {
                wanted: wanted.to_string(),
                available: names,
            });
    }
    adapters
        .into_iter()
        .min_by_key(rank)
        .ok_or(GpuError::NoAdapter)
}

fn report(ai: &wgpu::AdapterInfo) -> AdapterReport {
    AdapterReport {
        name: ai.name.clone(),
        backend: format!("{:?}", ai.backend),
        device_type: format!("{:?}", ai.device_type),
        driver: ai.driver.clone(),
        driver_info: ai.driver_info.clone(),
    }
}

fn new_instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::all(),
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    })
}

/// Every adapter wgpu can see, for `--list`-style diagnostics.
pub fn available_adapters() -> Vec<AdapterReport> {
    pollster::block_on(new_instance().enumerate_adapters(wgpu::Backends::all()))
        .iter()
        .map(|a| report(&a.get_info()))
        .collect()
}

fn wait_idle(device: &wgpu::Device) -> Result<(), GpuError> {
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map(|_| ())
        .map_err(|e| GpuError::Wgpu(e.to_string()))
}

impl GpuContext {
    /// Opens the adapter named by `QUADRASTER_ADAPTER`, else the best real GPU, else a CPU one.
    pub fn new() -> Result<GpuContext, GpuError> {
        GpuContext::with_shader(SHADER)
    }

    /// [`GpuContext::new`] with `wgsl` in place of `shader.wgsl` (the same entry points
    /// and bindings): the planted mistakes of [`crate::agreement`] run through it.
    pub fn with_shader(wgsl: &str) -> Result<GpuContext, GpuError> {
        let wanted = std::env::var(ADAPTER_ENV)
            .ok()
            .filter(|s| !s.trim().is_empty());
        let instance = new_instance();
        let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
        let adapter = select_adapter(adapters, wanted.as_deref())?;
        let info = report(&adapter.get_info());
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("crosscheck"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::RequestDevice(e.to_string()))?;

        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("crosscheck shader"),
            source: wgpu::ShaderSource::Wgsl(wgsl.into()),
        });
        let bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("crosscheck bgl"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: wgpu::BufferSize::new(
                            std::mem::size_of::<FrameUniform>() as u64,
                        ),
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: true,
                        min_binding_size: wgpu::BufferSize::new(DRAW_BINDING_SIZE),
                    },
                    count: None,
                },
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("crosscheck layout"),
            bind_group_layouts: &[Some(&bind_group_layout)],
            immediate_size: 0,
        });
        let make_pipeline = |cull: Option<wgpu::Face>, shaded_only: bool, glints: bool| {
            let flag = |b: bool| if b { 1.0 } else { 0.0 };
            let constants = [("SHADED_ONLY", flag(shaded_only)), ("GLINTS", flag(glints))];
            let vertex_buffers = [
                Some(wgpu::VertexBufferLayout {
                    array_stride: 12,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3],
                }),
                Some(wgpu::VertexBufferLayout {
                    array_stride: 12,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![1 => Float32x3],
                }),
                Some(wgpu::VertexBufferLayout {
                    array_stride: 8,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![2 => Float32x2],
                }),
                Some(wgpu::VertexBufferLayout {
                    array_stride: 16,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![3 => Float32x4],
                }),
            ];
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("crosscheck pipeline"),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &vertex_buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    strip_index_format: None,
                    front_face: wgpu::FrontFace::Ccw,
                    cull_mode: cull,
                    unclipped_depth: false,
                    polygon_mode: wgpu::PolygonMode::Fill,
                    conservative: false,
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some("fs_main"),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &constants,
                        ..Default::default()
                    },
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOR_FORMAT,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let back = Some(wgpu::Face::Back);
        let pipeline_cull = make_pipeline(back, false, true);
        let pipeline_no_cull = make_pipeline(None, false, true);
        let pipeline_shaded_cull = [false, true].map(|g| make_pipeline(back, true, g));
        let pipeline_shaded_no_cull = [false, true].map(|g| make_pipeline(None, true, g));
        let storage = |binding, read_only| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let glint_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("crosscheck glint bgl"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: wgpu::BufferSize::new(DRAW_BINDING_SIZE),
                    },
                    count: None,
                },
                storage(2, true),
                storage(3, false),
            ],
        });
        let glint_pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("crosscheck glints"),
            layout: Some(
                &device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some("crosscheck glint layout"),
                    bind_group_layouts: &[Some(&glint_layout)],
                    immediate_size: 0,
                }),
            ),
            module: &shader,
            entry_point: Some("cs_glint"),
            compilation_options: Default::default(),
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Wgpu(e.to_string()));
        }
        Ok(GpuContext {
            device,
            queue,
            info,
            max_texture_dim: limits.max_texture_dimension_2d,
            bind_group_layout,
            pipeline_cull,
            pipeline_no_cull,
            pipeline_shaded_cull,
            pipeline_shaded_no_cull,
            glint_layout,
            glint_pipeline,
        })
    }

    /// The WGSL glint method of `material` on given inputs (a compute pass over the
    /// same `zk16` the fragment shader calls): `(D, sum of the cells' counts, cells
    /// visited, level)` per sample. With quadraster's own inputs this isolates the
    /// port from the rasterisers' differences (uv, derivatives, half vector).
    pub fn eval_glints(
        &self,
        material: &GpuMaterial,
        samples: &[GlintSample],
    ) -> Result<Vec<[f32; 4]>, GpuError> {
        if material.glints.is_none() || samples.is_empty() {
            return Ok(vec![[0.0; 4]; samples.len()]);
        }
        self.validated(|| self.eval_glints_inner(material, samples))
    }

    /// Runs `f` inside a validation error scope: a wgpu validation error becomes
    /// [`GpuError::Wgpu`] instead of a panic in the device's error handler.
    pub(crate) fn validated<T>(
        &self,
        f: impl FnOnce() -> Result<T, GpuError>,
    ) -> Result<T, GpuError> {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let result = f();
        let err = pollster::block_on(scope.pop());
        match (result, err) {
            (_, Some(e)) => Err(GpuError::Wgpu(e.to_string())),
            (r, None) => r,
        }
    }

    fn eval_glints_inner(
        &self,
        material: &GpuMaterial,
        samples: &[GlintSample],
    ) -> Result<Vec<[f32; 4]>, GpuError> {
        const GROUP: usize = 64;
        let groups = samples.len().div_ceil(GROUP);
        if groups > 65_535 {
            return Err(GpuError::InvalidFrame(format!(
                "{} glint samples, at most {}",
                samples.len(),
                65_535 * GROUP
            )));
        }
        let uniform = DrawUniform {
            uv_scale: material.uv_scale,
            glint: glint_uniform(material.glints.as_ref()),
            ..DrawUniform::zeroed()
        };
        let input: Vec<[f32; 4]> = samples
            .iter()
            .flat_map(|s| {
                [
                    [s.uv[0], s.uv[1], s.duv_dx[0], s.duv_dx[1]],
                    [s.duv_dy[0], s.duv_dy[1], s.h[0], s.h[1]],
                    [s.h[2], 0.0, 0.0, 0.0],
                ]
            })
            .collect();
        let init = |label, contents: &[u8], usage| {
            self.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents,
                    usage,
                })
        };
        let ubuf = init(
            "glint draw",
            bytemuck::bytes_of(&uniform),
            wgpu::BufferUsages::UNIFORM,
        );
        let ibuf = init(
            "glint in",
            bytemuck::cast_slice(&input),
            wgpu::BufferUsages::STORAGE,
        );
        let size = (samples.len() * 16) as u64;
        let obuf = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("glint out"),
            size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let rbuf = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("glint readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("glint bind group"),
            layout: &self.glint_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &ubuf,
                        offset: 0,
                        size: wgpu::BufferSize::new(DRAW_BINDING_SIZE),
                    }),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: ibuf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: obuf.as_entire_binding(),
                },
            ],
        });
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("glints"),
            });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("glints"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.glint_pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.dispatch_workgroups(groups as u32, 1, 1);
        }
        encoder.copy_buffer_to_buffer(&obuf, 0, &rbuf, 0, size);
        self.queue.submit([encoder.finish()]);
        let slice = rbuf.slice(..);
        let (tx, rx) = mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        wait_idle(&self.device)?;
        rx.recv()
            .map_err(|e| GpuError::Readback(e.to_string()))?
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        let out = {
            let data = slice
                .get_mapped_range()
                .map_err(|e| GpuError::Readback(e.to_string()))?;
            data.chunks_exact(16)
                .map(bytemuck::pod_read_unaligned::<[f32; 4]>)
                .collect()
        };
        rbuf.unmap();
        Ok(out)
    }

    /// The adapter in use.
    pub fn adapter_info(&self) -> &AdapterReport {
        &self.info
    }

    /// Renders `frame` once in `mode` and reads back `width * height` texels, row-major,
    /// top row first. Uncovered pixels are zero.
    pub fn render(&self, frame: &GpuFrame, mode: u32) -> Result<Vec<[f32; 4]>, GpuError> {
        Ok(self.render_modes(frame, &[mode])?.pop().unwrap_or_default())
    }

    /// Renders `frame` once per mode (same upload, same coverage) and reads each back.
    pub fn render_modes(
        &self,
        frame: &GpuFrame,
        modes: &[u32],
    ) -> Result<Vec<Vec<[f32; 4]>>, GpuError> {
        self.validated(|| self.render_modes_inner(frame, modes))
    }

    fn render_modes_inner(
        &self,
        frame: &GpuFrame,
        modes: &[u32],
    ) -> Result<Vec<Vec<[f32; 4]>>, GpuError> {
        let mut prep = self.prepare(frame)?;
        modes
            .iter()
            .map(|&mode| {
                self.set_mode(&mut prep, mode)?;
                self.draw_and_read(&prep)
            })
            .collect()
    }

    /// Steady-state GPU time for one frame in `mode`: the median over `iterations` runs
    /// (after a few untimed warm-up runs) of encode + render pass + copy to a buffer +
    /// submit + map + poll(wait) + copy out of the mapped buffer, i.e. draw plus full
    /// readback. Uploading the meshes is done once, outside the timing.
    pub fn time_frame(
        &self,
        frame: &GpuFrame,
        mode: u32,
        iterations: usize,
    ) -> Result<Duration, GpuError> {
        self.validated(|| {
            let mut prep = self.prepare(frame)?;
            self.set_mode(&mut prep, mode)?;
            for _ in 0..3 {
                self.draw_and_read(&prep)?;
            }
            let mut times = Vec::with_capacity(iterations.max(1));
            for _ in 0..iterations.max(1) {
                let start = Instant::now();
                let pixels = self.draw_and_read(&prep)?;
                times.push(start.elapsed());
                std::hint::black_box(pixels);
            }
            times.sort();
            Ok(times[times.len() / 2])
        })
    }

    fn set_mode(&self, prep: &mut Prepared, mode: u32) -> Result<(), GpuError> {
        if mode >= MODE_COUNT {
            return Err(GpuError::InvalidFrame(format!(
                "mode {mode} out of range 0..{MODE_COUNT}"
            )));
        }
        prep.frame_uniform.mode = mode;
        self.queue.write_buffer(
            &prep.frame_buffer,
            0,
            bytemuck::bytes_of(&prep.frame_uniform),
        );
        Ok(())
    }

    pub(crate) fn prepare(&self, frame: &GpuFrame) -> Result<Prepared, GpuError> {
        self.prepare_with_materials(frame, None)
    }

    /// [`Self::prepare`] with each draw's material index in its `Draw` uniform
    /// (`material_ids[i]` for draw `i`; the deferred geometry pass stores it).
    pub(crate) fn prepare_with_materials(
        &self,
        frame: &GpuFrame,
        material_ids: Option<&[u32]>,
    ) -> Result<Prepared, GpuError> {
        let (w, h) = (frame.width, frame.height);
        if material_ids.is_some_and(|ids| ids.len() != frame.draws.len()) {
            return Err(GpuError::InvalidFrame(format!(
                "{} material indices for {} draws",
                material_ids.map_or(0, |ids| ids.len()),
                frame.draws.len()
            )));
        }
        if w == 0 || h == 0 || w > self.max_texture_dim || h > self.max_texture_dim {
            return Err(GpuError::InvalidFrame(format!(
                "size {w}x{h} outside 1..={}",
                self.max_texture_dim
            )));
        }
        let frame_uniform = frame_uniform(frame)?;
        let frame_buffer = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("frame uniform"),
                contents: bytemuck::bytes_of(&frame_uniform),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            });

        let mut draw_uniforms = Vec::with_capacity(frame.draws.len().max(1));
        let mut meshes = Vec::new();
        for (i, d) in frame.draws.iter().enumerate() {
            let n = d.positions.len();
            if !d.normals.is_empty() && d.normals.len() != n {
                return Err(GpuError::InvalidFrame(format!(
                    "draw {i}: {} normals for {n} positions",
                    d.normals.len()
                )));
            }
            if !d.uvs.is_empty() && d.uvs.len() != n {
                return Err(GpuError::InvalidFrame(format!(
                    "draw {i}: {} uvs for {n} positions",
                    d.uvs.len()
                )));
            }
            if !d.tangents.is_empty() && d.tangents.len() != n {
                return Err(GpuError::InvalidFrame(format!(
                    "draw {i}: {} tangents for {n} positions",
                    d.tangents.len()
                )));
            }
            if d.indices.len() % 3 != 0 {
                return Err(GpuError::InvalidFrame(format!(
                    "draw {i}: {} indices is not a triangle list",
                    d.indices.len()
                )));
            }
            if let Some(&bad) = d.indices.iter().find(|&&ix| ix as usize >= n) {
                return Err(GpuError::InvalidFrame(format!(
                    "draw {i}: index {bad} out of range for {n} vertices"
                )));
            }
            let uniform_offset = (draw_uniforms.len() as u64 * DRAW_STRIDE) as u32;
            draw_uniforms.push(draw_uniform(d, material_ids.map_or(0, |ids| ids[i])));
            if d.indices.is_empty() {
                continue;
            }
            let zeros3;
            let normals: &[[f32; 3]] = if d.normals.is_empty() {
                zeros3 = vec![[0.0f32; 3]; n];
                &zeros3
            } else {
                &d.normals
            };
            let zeros2;
            let uvs: &[[f32; 2]] = if d.uvs.is_empty() {
                zeros2 = vec![[0.0f32; 2]; n];
                &zeros2
            } else {
                &d.uvs
            };
            let zeros4;
            let tangents: &[[f32; 4]] = if d.tangents.is_empty() {
                zeros4 = vec![[0.0f32; 4]; n];
                &zeros4
            } else {
                &d.tangents
            };
            let vb = |label, contents: &[u8]| {
                self.device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some(label),
                        contents,
                        usage: wgpu::BufferUsages::VERTEX,
                    })
            };
            meshes.push(GpuMesh {
                positions: vb("positions", bytemuck::cast_slice(&d.positions)),
                normals: vb("normals", bytemuck::cast_slice(normals)),
                uvs: vb("uvs", bytemuck::cast_slice(uvs)),
                tangents: vb("tangents", bytemuck::cast_slice(tangents)),
                indices: self
                    .device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("indices"),
                        contents: bytemuck::cast_slice(&d.indices),
                        usage: wgpu::BufferUsages::INDEX,
                    }),
                index_count: d.indices.len() as u32,
                uniform_offset,
                draw: i,
            });
        }
        if draw_uniforms.is_empty() {
            // The bind group still needs a buffer behind binding 1.
            draw_uniforms.push(DrawUniform::zeroed());
        }
        let draw_buffer = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("draw uniforms"),
                contents: bytemuck::cast_slice(&draw_uniforms),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("crosscheck bind group"),
            layout: &self.bind_group_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: frame_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &draw_buffer,
                        offset: 0,
                        size: wgpu::BufferSize::new(DRAW_BINDING_SIZE),
                    }),
                },
            ],
        });

        let size = wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        };
        let color = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("crosscheck color"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: COLOR_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let depth = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("crosscheck depth"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let padded_row = (w * TEXEL_BYTES).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("crosscheck readback"),
            size: padded_row as u64 * h as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Prepared {
            width: w,
            height: h,
            padded_row,
            cull: frame.cull_back_faces,
            glints: frame.draws.iter().any(|d| d.material.glints.is_some()),
            frame_uniform,
            frame_buffer,
            bind_group,
            meshes,
            color_view: color.create_view(&Default::default()),
            color,
            depth_view: depth.create_view(&Default::default()),
            readback,
        })
    }

    fn draw_and_read(&self, prep: &Prepared) -> Result<Vec<[f32; 4]>, GpuError> {
        let shaded = prep.frame_uniform.mode == MODE_SHADED;
        let g = prep.glints as usize;
        let pipeline = match (shaded, prep.cull) {
            (true, true) => &self.pipeline_shaded_cull[g],
            (true, false) => &self.pipeline_shaded_no_cull[g],
            (false, true) => &self.pipeline_cull,
            (false, false) => &self.pipeline_no_cull,
        };
        let mut out = Vec::with_capacity((prep.width * prep.height) as usize);
        let row_bytes = (prep.width * TEXEL_BYTES) as usize;
        self.draw_and_map(
            prep,
            &prep.color_view,
            &prep.color,
            &prep.readback,
            prep.padded_row,
            |_| pipeline,
            |row| {
                // Mapped memory need not be 16-byte aligned for [f32; 4]; copy per texel.
                out.extend(
                    row[..row_bytes]
                        .chunks_exact(TEXEL_BYTES as usize)
                        .map(bytemuck::pod_read_unaligned::<[f32; 4]>),
                );
            },
        )?;
        Ok(out)
    }

    /// One frame of `prep`'s meshes into `color` (mesh `i` drawn with `pipeline(i)`),
    /// copied into `readback` and mapped: `row` sees each padded row in order.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn draw_and_map<'p>(
        &self,
        prep: &Prepared,
        color_view: &wgpu::TextureView,
        color: &wgpu::Texture,
        readback: &wgpu::Buffer,
        padded_row: u32,
        pipeline: impl Fn(usize) -> &'p wgpu::RenderPipeline,
        mut row: impl FnMut(&[u8]),
    ) -> Result<(), GpuError> {
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("crosscheck frame"),
            });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("crosscheck pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: color_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &prep.depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            for (i, mesh) in prep.meshes.iter().enumerate() {
                pass.set_pipeline(pipeline(i));
                pass.set_bind_group(0, &prep.bind_group, &[mesh.uniform_offset]);
                pass.set_vertex_buffer(0, mesh.positions.slice(..));
                pass.set_vertex_buffer(1, mesh.normals.slice(..));
                pass.set_vertex_buffer(2, mesh.uvs.slice(..));
                pass.set_vertex_buffer(3, mesh.tangents.slice(..));
                pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..mesh.index_count, 0, 0..1);
            }
        }
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: color,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded_row),
                    rows_per_image: Some(prep.height),
                },
            },
            wgpu::Extent3d {
                width: prep.width,
                height: prep.height,
                depth_or_array_layers: 1,
            },
        );
        self.queue.submit([encoder.finish()]);

        let slice = readback.slice(..);
        let (tx, rx) = mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            // The receiver only goes away if we already returned an error.
            let _ = tx.send(r);
        });
        wait_idle(&self.device)?;
        rx.recv()
            .map_err(|e| GpuError::Readback(e.to_string()))?
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        {
            let data = slice
                .get_mapped_range()
                .map_err(|e| GpuError::Readback(e.to_string()))?;
            for r in data.chunks_exact(padded_row as usize) {
                row(r);
            }
        }
        readback.unmap();
        Ok(())
    }
}
