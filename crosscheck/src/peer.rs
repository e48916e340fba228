//! The speed peer: the leanest wgpu frame of a scene that does quadraster's work.
//!
//! The cross-check's pipelines ([`crate::gpu`]) read every per-draw choice (original
//! or general path, NDF, filter, glint method, light count) from uniforms and render
//! to `rgba32float`, because they must draw every material and debug mode with one
//! shader. A renderer's own shaders are specialised instead, and draw to the format
//! that is displayed. The peer does that:
//! - each draw gets a pipeline of `fs_peer` (shader.wgsl) with those choices as
//!   pipeline-overridable constants (`PEER_*`), so lavapipe compiles each material's
//!   shader with its path, NDF, filter and light count folded in and the rest dead;
//!   the arithmetic is the cross-check port's, operation for operation (the images
//!   equal the port's shaded mode: `tests/peer.rs`);
//! - two targets: [`PeerTarget::Rgba8Srgb`] (exposure and clamp in the shader, the
//!   sRGB encode in the store, as a PNG frame of quadraster's tone map) and
//!   [`PeerTarget::Rgba32Float`] (linear radiance), each read back in full into a
//!   buffer the caller keeps, row by row with `copy_from_slice`.
//!
//! **How we know it is lean**: [`PeerShader::Minimal`] is a hand-written WGSL of the
//! full-screen scene's model alone (`peer_minimal.wgsl`: no branches, no guards, two
//! lights unrolled), [`PeerShader::MinimalK16`] one of the one-light Kaplanyan 2016
//! scenes' model (`peer_minimal_k16.wgsl`, every material, light and camera value a
//! pipeline constant). `crosscheck bench` times them on their scenes
//! (`scenes/perf/fullscreen*.toml`, `k16_plane.toml`, `dress_k16.toml`) and reports
//! `specialised / minimal`; the peer counts as lean within 1.2x.

use std::time::{Duration, Instant};

use crate::gpu::{
    specular_aa_uniform, GpuContext, GpuError, GpuFrame, GpuNdf, Prepared, DEPTH_FORMAT, SHADER,
};

const MINIMAL: &str = include_str!("peer_minimal.wgsl");
const MINIMAL_K16: &str = include_str!("peer_minimal_k16.wgsl");

/// The colour target of a peer frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PeerTarget {
    /// `rgba8unorm-srgb`: the tone map in the shader, sRGB on store; 4 bytes a pixel.
    Rgba8Srgb,
    /// `rgba32float`: linear radiance; 16 bytes a pixel.
    Rgba32Float,
}

impl PeerTarget {
    fn format(self) -> wgpu::TextureFormat {
        match self {
            PeerTarget::Rgba8Srgb => wgpu::TextureFormat::Rgba8UnormSrgb,
            PeerTarget::Rgba32Float => wgpu::TextureFormat::Rgba32Float,
        }
    }
    /// Bytes a pixel.
    pub fn texel_bytes(self) -> u32 {
        match self {
            PeerTarget::Rgba8Srgb => 4,
            PeerTarget::Rgba32Float => 16,
        }
    }
}

/// Which fragment shader the peer draws with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PeerShader {
    /// `fs_peer`, specialised per draw (every scene).
    Specialised,
    /// `peer_minimal.wgsl`: the full-screen scene's model by hand (that scene only).
    Minimal,
    /// `peer_minimal_k16.wgsl`: one directional light, GGX with Kaplanyan 2016
    /// filtering, Smith and Schlick, by hand, its values pipeline constants (frames
    /// of that model only: [`minimal_k16_constants`] says why another is refused).
    MinimalK16,
}

/// The pipeline constants of `peer_minimal_k16.wgsl` for `frame`'s draw `draw`: the
/// camera, the one directional light, the ambient and the material; an error where
/// the frame is not that shader's model.
pub fn minimal_k16_constants(
    frame: &GpuFrame,
    draw: usize,
) -> Result<Vec<(&'static str, f64)>, GpuError> {
    let not = |why: &str| Err(GpuError::InvalidFrame(format!("minimal K16 shader: {why}")));
    let (dir, color, intensity) = match frame.lights.as_slice() {
        [crate::gpu::GpuLight::Directional {
            direction,
            color,
            intensity,
        }] => (*direction, *color, *intensity),
        _ => return not("the frame must have exactly one directional light"),
    };
    let m = &frame.draws[draw].material;
    let clamp = match m.specular_aa {
        crate::gpu::GpuSpecularAa::Kaplanyan16 { clamp } if m.general => clamp,
        _ => return not("the material must be the general path with kaplanyan16"),
    };
    if m.ndf != GpuNdf::Ggx || m.glints.is_some() || !frame.draws[draw].tangents.is_empty() {
        return not("the material must be GGX without glints or mesh tangents");
    }
    let len = dir.iter().map(|c| (*c as f64).powi(2)).sum::<f64>().sqrt();
    let l = dir.map(|c| -(c as f64) / len);
    let e = color.map(|c| c as f64 * intensity as f64);
    Ok(vec![
        ("EYE_X", frame.eye[0] as f64),
        ("EYE_Y", frame.eye[1] as f64),
        ("EYE_Z", frame.eye[2] as f64),
        ("L_X", l[0]),
        ("L_Y", l[1]),
        ("L_Z", l[2]),
        ("E_R", e[0]),
        ("E_G", e[1]),
        ("E_B", e[2]),
        ("BASE_R", m.base_color[0] as f64),
        ("BASE_G", m.base_color[1] as f64),
        ("BASE_B", m.base_color[2] as f64),
        ("AMBIENT_R", frame.ambient[0] as f64),
        ("AMBIENT_G", frame.ambient[1] as f64),
        ("AMBIENT_B", frame.ambient[2] as f64),
        ("METALLIC", m.metallic as f64),
        ("SPECULAR", m.specular as f64),
        ("ALPHA2_T", m.alpha2[0] as f64),
        ("ALPHA2_B", m.alpha2[1] as f64),
        ("K16_CLAMP", clamp as f64),
    ])
}

/// A frame uploaded once, with its pipelines and target, drawn again and again.
pub struct PeerFrame {
    prep: Prepared,
    /// One pipeline per mesh of `prep.meshes`.
    pipelines: Vec<wgpu::RenderPipeline>,
    target: PeerTarget,
    color: wgpu::Texture,
    color_view: wgpu::TextureView,
    readback: wgpu::Buffer,
    padded_row: u32,
}

impl GpuContext {
    /// Uploads `frame` and compiles its peer pipelines (outside any timing).
    pub fn peer_frame(
        &self,
        frame: &GpuFrame,
        shader: PeerShader,
        target: PeerTarget,
        exposure: f32,
    ) -> Result<PeerFrame, GpuError> {
        self.validated(|| {
            let prep = self.prepare(frame)?;
            let module = self
                .device
                .create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some("peer shader"),
                    source: wgpu::ShaderSource::Wgsl(
                        match shader {
                            PeerShader::Specialised => SHADER,
                            PeerShader::Minimal => MINIMAL,
                            PeerShader::MinimalK16 => MINIMAL_K16,
                        }
                        .into(),
                    ),
                });
            let layout = self
                .device
                .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some("peer layout"),
                    bind_group_layouts: &[Some(&self.bind_group_layout)],
                    immediate_size: 0,
                });
            let tonemap = (target == PeerTarget::Rgba8Srgb) as u8 as f64;
            let mut pipelines = Vec::with_capacity(prep.meshes.len());
            for mesh in &prep.meshes {
                let m = &frame.draws[mesh.draw].material;
                let mut k16 = Vec::new();
                if shader == PeerShader::MinimalK16 {
                    k16 = minimal_k16_constants(frame, mesh.draw)?;
                    k16.extend([("TONEMAP", tonemap), ("EXPOSURE", exposure as f64)]);
                }
                let (method, _, _) = specular_aa_uniform(m.specular_aa);
                let glint = m.glints.map_or(0.0, |g| match g.method {
                    quadraster::shading::glints::GlintMethod::ZirrKaplanyan16Stable => 1.0,
                    quadraster::shading::glints::GlintMethod::DeliotBelcour23
                    | quadraster::shading::glints::GlintMethod::DeliotBelcour23Stable => 2.0,
                    quadraster::shading::glints::GlintMethod::ZirrKaplanyan16 => 0.0,
                });
                let flag = |b: bool| b as u8 as f64;
                let specialised = [
                    ("PEER", 1.0),
                    ("PEER_GENERAL", flag(m.general)),
                    ("PEER_NDF", flag(m.ndf == GpuNdf::Beckmann)),
                    ("PEER_METHOD", method as f64),
                    ("PEER_GLINT", glint),
                    ("PEER_LIGHTS", frame.lights.len() as f64),
                    (
                        "PEER_HAS_TANGENT",
                        flag(!frame.draws[mesh.draw].tangents.is_empty()),
                    ),
                    ("PEER_TONEMAP", tonemap),
                    ("PEER_EXPOSURE", exposure as f64),
                    ("SHADED_ONLY", 1.0),
                    ("GLINTS", flag(glint != 0.0)),
                ];
                let minimal = [("TONEMAP", tonemap), ("EXPOSURE", exposure as f64)];
                let (constants, entry): (&[(&str, f64)], _) = match shader {
                    PeerShader::Specialised => (&specialised, "fs_peer"),
                    PeerShader::Minimal => (&minimal, "fs_main"),
                    PeerShader::MinimalK16 => (&k16, "fs_main"),
                };
                pipelines.push(self.peer_pipeline(
                    &module,
                    &layout,
                    constants,
                    entry,
                    frame.cull_back_faces,
                    target,
                    shader,
                ));
            }
            let (w, h) = (prep.width, prep.height);
            let color = self.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("peer color"),
                size: wgpu::Extent3d {
                    width: w,
                    height: h,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: target.format(),
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            });
            let padded_row =
                (w * target.texel_bytes()).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
            let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("peer readback"),
                size: padded_row as u64 * h as u64,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            Ok(PeerFrame {
                pipelines,
                target,
                color_view: color.create_view(&Default::default()),
                color,
                readback,
                padded_row,
                prep,
            })
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn peer_pipeline(
        &self,
        module: &wgpu::ShaderModule,
        layout: &wgpu::PipelineLayout,
        constants: &[(&str, f64)],
        entry: &str,
        cull: bool,
        target: PeerTarget,
        shader: PeerShader,
    ) -> wgpu::RenderPipeline {
        const POSITION: [wgpu::VertexAttribute; 1] = wgpu::vertex_attr_array![0 => Float32x3];
        const NORMAL: [wgpu::VertexAttribute; 1] = wgpu::vertex_attr_array![1 => Float32x3];
        const UV: [wgpu::VertexAttribute; 1] = wgpu::vertex_attr_array![2 => Float32x2];
        const TANGENT: [wgpu::VertexAttribute; 1] = wgpu::vertex_attr_array![3 => Float32x4];
        let layout_of = |stride, attributes: &'static [wgpu::VertexAttribute]| {
            Some(wgpu::VertexBufferLayout {
                array_stride: stride,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes,
            })
        };
        let all = [
            layout_of(12, &POSITION),
            layout_of(12, &NORMAL),
            layout_of(8, &UV),
            layout_of(16, &TANGENT),
        ];
        // The minimal shaders read positions and normals only.
        let buffers = match shader {
            PeerShader::Specialised => &all[..],
            PeerShader::Minimal | PeerShader::MinimalK16 => &all[..2],
        };
        self.device
            .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("peer pipeline"),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    strip_index_format: None,
                    front_face: wgpu::FrontFace::Ccw,
                    cull_mode: cull.then_some(wgpu::Face::Back),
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
                    module,
                    entry_point: Some(entry),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants,
                        ..Default::default()
                    },
                    targets: &[Some(wgpu::ColorTargetState {
                        format: target.format(),
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
    }

    /// Draws `frame` and reads the whole target back into `out` (row-major,
    /// `texel_bytes` a pixel, resized to fit): one frame as a host would run it.
    pub fn draw_peer(&self, frame: &PeerFrame, out: &mut Vec<u8>) -> Result<(), GpuError> {
        let prep = &frame.prep;
        let row_bytes = (prep.width * frame.target.texel_bytes()) as usize;
        out.resize(row_bytes * prep.height as usize, 0);
        let mut rows = out.chunks_exact_mut(row_bytes);
        self.draw_and_map(
            prep,
            &frame.color_view,
            &frame.color,
            &frame.readback,
            frame.padded_row,
            |i| &frame.pipelines[i],
            |src| {
                if let Some(dst) = rows.next() {
                    dst.copy_from_slice(&src[..row_bytes]);
                }
            },
        )
    }

    /// The median time of `iterations` peer frames (after three untimed ones), with
    /// the last frame's bytes left in `out`.
    pub fn time_peer(
        &self,
        frame: &PeerFrame,
        iterations: usize,
        out: &mut Vec<u8>,
    ) -> Result<Duration, GpuError> {
        self.validated(|| {
            for _ in 0..3 {
                self.draw_peer(frame, out)?;
            }
            let mut times = Vec::with_capacity(iterations.max(1));
            for _ in 0..iterations.max(1) {
                let start = Instant::now();
                self.draw_peer(frame, out)?;
                times.push(start.elapsed());
            }
            times.sort();
            Ok(times[times.len() / 2])
        })
    }
}
