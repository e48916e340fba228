//! quadraster's deferred path (`quadraster::deferred`) on the wgpu side: the geometry
//! pass into a G-buffer of seven `Rgba32Float` targets and a full-screen lighting pass
//! per material (`deferred.wgsl`, appended to `shader.wgsl`), with the three footprint
//! sources, and the two measurements `tests/deferred.rs` asserts and
//! `examples/agreement.rs` writes to `crosscheck/charts/agreement.md`:
//!
//! * [`port_row`]: the WGSL lighting pass run on quadraster's own G-buffer (uploaded as
//!   the textures the geometry pass would write), against quadraster's lighting pass.
//!   The inputs are bit-identical, so every quad of the screen, those straddling an
//!   edge included, differences the same lane values on both sides: where the
//!   `lighting` source takes `dpdxFine`/`dpdyFine` across two surfaces the GPU's quads
//!   and lane pairs must be quadraster's, or the footprint (and the colour) jumps.
//! * [`frame_row`]: the whole deferred frame, each side rasterising its own G-buffer.

use glam::Vec3;
use quadraster::deferred::{self, DeferredFootprint, GBuffer, QuadKind, EMPTY};
use quadraster::raster::CullMode;
use quadraster::render::PreparedScene;
use quadraster::resolve::tone_map_8bit;
use quadraster::scene::Scene;
use quadraster::shading::specular_aa::SpecularAa;

use crate::compare::{budget, colour_sensitivity, COVERAGE_RATE, LSB_RATE, SNAP, VALUE_ULPS};
use crate::gpu::{GpuContext, GpuError, GpuFrame, DEPTH_FORMAT, DRAW_STRIDE, SHADER};

/// The deferred passes' WGSL (appended to `shader.wgsl`).
pub const DEFERRED_WGSL: &str = include_str!("deferred.wgsl");
/// G-buffer targets the geometry pass writes (see `deferred.wgsl`).
pub const TARGETS: usize = 7;
const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
const TEXEL_BYTES: u32 = 16;

/// The three footprint sources, in the WGSL's `DEFERRED_SOURCE` order.
pub const SOURCES: [DeferredFootprint; 3] = [
    DeferredFootprint::Lighting,
    DeferredFootprint::Gbuffer,
    DeferredFootprint::Roughness,
];

/// The scenes the deferred cross-check renders: the deferred tests' specular scenes
/// (`tests/library/deferred.rs`) but `normal_mapped.toml` (normal maps are not ported).
pub const DEFERRED_SCENES: &[&str] = &[
    "bumpy",
    "far_spheres",
    "flat_facets",
    "glossy_teapot",
    "grazing",
    "silhouettes",
    "sponza_glossy",
    "tiny_triangles",
];

/// Scenes whose whole frame is measured but not asserted: the forward comparison
/// disagrees there too (`cargo run -p crosscheck --release --
/// scenes/specular/sponza_glossy.toml`: interpolated normals of coplanar faces that
/// win a depth tie on one side and lose it on the other, in more pixels than the
/// coverage budget), so the deferred frame inherits it; its lighting pass on
/// quadraster's G-buffer is asserted as every scene's.
pub const FRAME_UNASSERTED: &[&str] = &["sponza_glossy"];

/// The filters each scene is rendered with (the deferred study's three), plus none
/// (the original path: every source is forward there).
pub const DEFERRED_FILTERS: [SpecularAa; 4] = [
    SpecularAa::None,
    SpecularAa::Tokuyoshi21 {
        axis_aligned: false,
    },
    SpecularAa::KAPLANYAN16,
    SpecularAa::NORMAL_VARIANCE,
];

fn source_id(s: DeferredFootprint) -> usize {
    match s {
        DeferredFootprint::Lighting => 0,
        DeferredFootprint::Gbuffer => 1,
        DeferredFootprint::Roughness => 2,
    }
}

/// The deferred pipelines, one geometry and one lighting pipeline per source.
pub struct DeferredGpu {
    geometry: Vec<wgpu::RenderPipeline>,
    lighting: Vec<wgpu::RenderPipeline>,
    textures: wgpu::BindGroupLayout,
}

/// What a deferred frame on the wgpu side reads back: the G-buffer targets and the
/// lit colour (row-major, top row first; background pixels the scene's background).
pub struct DeferredImages {
    pub gbuffer: Vec<Vec<[f32; 4]>>,
    pub color: Vec<[f32; 4]>,
}

impl DeferredGpu {
    /// The pipelines of `shader.wgsl` + `deferred.wgsl` on `gpu`'s device.
    pub fn new(gpu: &GpuContext) -> Result<DeferredGpu, GpuError> {
        DeferredGpu::with_shader(gpu, &format!("{SHADER}\n{DEFERRED_WGSL}"))
    }

    /// [`DeferredGpu::new`] with `wgsl` as the whole module (the planted mistakes of
    /// [`PLANTED`] run through it).
    pub fn with_shader(gpu: &GpuContext, wgsl: &str) -> Result<DeferredGpu, GpuError> {
        gpu.validated(|| {
            let device = &gpu.device;
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("crosscheck deferred"),
                source: wgpu::ShaderSource::Wgsl(wgsl.into()),
            });
            let entries: Vec<wgpu::BindGroupLayoutEntry> = (0..TARGETS as u32)
                .map(|binding| wgpu::BindGroupLayoutEntry {
                    binding,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                })
                .collect();
            let textures = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("crosscheck g-buffer"),
                entries: &entries,
            });
            let geometry_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("crosscheck geometry layout"),
                bind_group_layouts: &[Some(&gpu.bind_group_layout)],
                immediate_size: 0,
            });
            let lighting_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("crosscheck lighting layout"),
                bind_group_layouts: &[Some(&gpu.bind_group_layout), Some(&textures)],
                immediate_size: 0,
            });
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
            let target = Some(wgpu::ColorTargetState {
                format: FORMAT,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            });
            let g_targets = vec![target.clone(); TARGETS];
            let mut geometry = Vec::new();
            let mut lighting = Vec::new();
            for source in 0..SOURCES.len() {
                let constants = [("DEFERRED_SOURCE", source as f64)];
                let options = wgpu::PipelineCompilationOptions {
                    constants: &constants,
                    ..Default::default()
                };
                geometry.push(
                    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                        label: Some("crosscheck geometry pass"),
                        layout: Some(&geometry_layout),
                        vertex: wgpu::VertexState {
                            module: &module,
                            entry_point: Some("vs_main"),
                            compilation_options: Default::default(),
                            buffers: &vertex_buffers,
                        },
                        primitive: wgpu::PrimitiveState::default(),
                        depth_stencil: Some(wgpu::DepthStencilState {
                            format: DEPTH_FORMAT,
                            depth_write_enabled: Some(true),
                            depth_compare: Some(wgpu::CompareFunction::Less),
                            stencil: Default::default(),
                            bias: Default::default(),
                        }),
                        multisample: wgpu::MultisampleState::default(),
                        fragment: Some(wgpu::FragmentState {
                            module: &module,
                            entry_point: Some("fs_gbuffer"),
                            compilation_options: options.clone(),
                            targets: &g_targets,
                        }),
                        multiview_mask: None,
                        cache: None,
                    }),
                );
                lighting.push(
                    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                        label: Some("crosscheck lighting pass"),
                        layout: Some(&lighting_layout),
                        vertex: wgpu::VertexState {
                            module: &module,
                            entry_point: Some("vs_fullscreen"),
                            compilation_options: Default::default(),
                            buffers: &[],
                        },
                        primitive: wgpu::PrimitiveState::default(),
                        depth_stencil: None,
                        multisample: wgpu::MultisampleState::default(),
                        fragment: Some(wgpu::FragmentState {
                            module: &module,
                            entry_point: Some("fs_lighting"),
                            compilation_options: options,
                            targets: std::slice::from_ref(&target),
                        }),
                        multiview_mask: None,
                        cache: None,
                    }),
                );
            }
            Ok(DeferredGpu {
                geometry,
                lighting,
                textures,
            })
        })
    }

    /// A deferred frame of `frame` (draw `i` has material `materials[i]`): the
    /// geometry pass, then the lighting pass, for `source`.
    pub fn render(
        &self,
        gpu: &GpuContext,
        frame: &GpuFrame,
        materials: &[u32],
        source: DeferredFootprint,
    ) -> Result<DeferredImages, GpuError> {
        gpu.validated(|| self.run(gpu, frame, materials, source, None))
    }

    /// The lighting pass alone, on a given G-buffer (`gbuffer`, the [`TARGETS`]
    /// targets in `deferred.wgsl`'s layout, as [`pack_gbuffer`] gives quadraster's).
    pub fn light(
        &self,
        gpu: &GpuContext,
        frame: &GpuFrame,
        materials: &[u32],
        source: DeferredFootprint,
        gbuffer: &[Vec<[f32; 4]>],
    ) -> Result<Vec<[f32; 4]>, GpuError> {
        Ok(gpu
            .validated(|| self.run(gpu, frame, materials, source, Some(gbuffer)))?
            .color)
    }

    fn run(
        &self,
        gpu: &GpuContext,
        frame: &GpuFrame,
        materials: &[u32],
        source: DeferredFootprint,
        given: Option<&[Vec<[f32; 4]>]>,
    ) -> Result<DeferredImages, GpuError> {
        let prep = gpu.prepare_with_materials(frame, Some(materials))?;
        let (w, h) = (prep.width, prep.height);
        let n = (w * h) as usize;
        if given.is_some_and(|g| g.len() != TARGETS || g.iter().any(|t| t.len() != n)) {
            return Err(GpuError::InvalidFrame(format!(
                "a G-buffer is {TARGETS} targets of {w}x{h} texels"
            )));
        }
        let device = &gpu.device;
        let size = wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        };
        let texture = |label| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::COPY_SRC
                    | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            })
        };
        let gtex: Vec<wgpu::Texture> = (0..TARGETS).map(|_| texture("g-buffer")).collect();
        let gviews: Vec<wgpu::TextureView> = gtex
            .iter()
            .map(|t| t.create_view(&Default::default()))
            .collect();
        let lit = texture("lit");
        let lit_view = lit.create_view(&Default::default());
        let mut encoder = device.create_command_encoder(&Default::default());
        match given {
            Some(g) => {
                for (t, texels) in gtex.iter().zip(g) {
                    gpu.queue.write_texture(
                        t.as_image_copy(),
                        bytemuck::cast_slice(texels),
                        wgpu::TexelCopyBufferLayout {
                            offset: 0,
                            bytes_per_row: Some(w * TEXEL_BYTES),
                            rows_per_image: Some(h),
                        },
                        size,
                    );
                }
            }
            None => {
                let attachments: Vec<Option<wgpu::RenderPassColorAttachment>> = gviews
                    .iter()
                    .map(|view| {
                        Some(wgpu::RenderPassColorAttachment {
                            view,
                            depth_slice: None,
                            resolve_target: None,
                            ops: wgpu::Operations {
                                load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                                store: wgpu::StoreOp::Store,
                            },
                        })
                    })
                    .collect();
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("geometry pass"),
                    color_attachments: &attachments,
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
                pass.set_pipeline(&self.geometry[source_id(source)]);
                for mesh in &prep.meshes {
                    pass.set_bind_group(0, &prep.bind_group, &[mesh.uniform_offset]);
                    pass.set_vertex_buffer(0, mesh.positions.slice(..));
                    pass.set_vertex_buffer(1, mesh.normals.slice(..));
                    pass.set_vertex_buffer(2, mesh.uvs.slice(..));
                    pass.set_vertex_buffer(3, mesh.tangents.slice(..));
                    pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..mesh.index_count, 0, 0..1);
                }
            }
        }
        let entries: Vec<wgpu::BindGroupEntry> = gviews
            .iter()
            .enumerate()
            .map(|(i, v)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: wgpu::BindingResource::TextureView(v),
            })
            .collect();
        let textures = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("g-buffer textures"),
            layout: &self.textures,
            entries: &entries,
        });
        // One full-screen pass per material, each with the Draw uniform of the first
        // draw that has it (the material's uniforms are the same in every such draw).
        let mut firsts: Vec<(u32, usize)> = Vec::new();
        for (i, &m) in materials.iter().enumerate() {
            if !firsts.iter().any(|&(fm, _)| fm == m) {
                firsts.push((m, i));
            }
        }
        let bg = frame.background;
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("lighting pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &lit_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: bg[0] as f64,
                            g: bg[1] as f64,
                            b: bg[2] as f64,
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.lighting[source_id(source)]);
            pass.set_bind_group(1, &textures, &[]);
            for &(_, draw) in &firsts {
                pass.set_bind_group(0, &prep.bind_group, &[(draw as u64 * DRAW_STRIDE) as u32]);
                pass.draw(0..3, 0..1);
            }
        }
        let padded = (w * TEXEL_BYTES).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let all: Vec<&wgpu::Texture> = gtex.iter().chain(std::iter::once(&lit)).collect();
        let buffers: Vec<wgpu::Buffer> = all
            .iter()
            .map(|t| {
                let b = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("deferred readback"),
                    size: padded as u64 * h as u64,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                encoder.copy_texture_to_buffer(
                    t.as_image_copy(),
                    wgpu::TexelCopyBufferInfo {
                        buffer: &b,
                        layout: wgpu::TexelCopyBufferLayout {
                            offset: 0,
                            bytes_per_row: Some(padded),
                            rows_per_image: Some(h),
                        },
                    },
                    size,
                );
                b
            })
            .collect();
        gpu.queue.submit([encoder.finish()]);
        let mut images = Vec::new();
        for b in &buffers {
            let slice = b.slice(..);
            let (tx, rx) = std::sync::mpsc::channel();
            slice.map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
            device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| GpuError::Wgpu(e.to_string()))?;
            rx.recv()
                .map_err(|e| GpuError::Readback(e.to_string()))?
                .map_err(|e| GpuError::Readback(e.to_string()))?;
            let mut out = Vec::with_capacity(n);
            {
                let data = slice
                    .get_mapped_range()
                    .map_err(|e| GpuError::Readback(e.to_string()))?;
                for row in data.chunks_exact(padded as usize) {
                    out.extend(
                        row[..(w * TEXEL_BYTES) as usize]
                            .chunks_exact(TEXEL_BYTES as usize)
                            .map(bytemuck::pod_read_unaligned::<[f32; 4]>),
                    );
                }
            }
            b.unmap();
            images.push(out);
        }
        let color = images.pop().unwrap_or_default();
        Ok(DeferredImages {
            gbuffer: images,
            color,
        })
    }
}

/// quadraster's G-buffer in `deferred.wgsl`'s layout (material `m` as `m + 1`, 0 where
/// nothing was drawn).
pub fn pack_gbuffer(g: &GBuffer) -> Vec<Vec<[f32; 4]>> {
    let n = (g.width() * g.height()) as usize;
    let mut out: Vec<Vec<[f32; 4]>> = (0..TARGETS).map(|_| Vec::with_capacity(n)).collect();
    for y in 0..g.height() {
        for x in 0..g.width() {
            let t = g.texel(x, y);
            let m = if t.material == EMPTY {
                0.0
            } else {
                (t.material + 1) as f32
            };
            let f = t.footprint;
            let v = |v: Vec3, w: f32| [v.x, v.y, v.z, w];
            out[0].push(v(t.position, m));
            out[1].push(v(t.normal, 0.0));
            out[2].push(v(t.tangent, f[8]));
            out[3].push(v(t.bitangent, f[9]));
            out[4].push(v(t.base_color, 0.0));
            out[5].push([f[0], f[1], f[2], f[3]]);
            out[6].push([f[4], f[5], f[6], f[7]]);
        }
    }
    out
}

/// `scene` as the deferred cross-check renders it: base-colour textures off (as on
/// the forward side), glints off (quadraster's deferred path refuses them), the filter
/// `aa` set on every material (`None` keeps each material's own). Normal maps are not
/// ported: such a scene is an error.
pub fn deferred_scene(scene: &Scene, aa: Option<SpecularAa>) -> Result<Scene, String> {
    if scene.materials.iter().any(|m| m.normal_map.is_some()) {
        return Err("normal maps are not ported to the cross-check".into());
    }
    let mut s = crate::frame::without_glints(&crate::frame::untextured(scene));
    if let Some(aa) = aa {
        s.set_specular_aa(aa);
    }
    Ok(s)
}

/// Both sides of one scene, filter and source.
pub struct DeferredBoth {
    pub frame: GpuFrame,
    pub width: u32,
    pub height: u32,
    /// quadraster's lit frame (linear, background where nothing was drawn).
    pub quadraster: Vec<[f32; 4]>,
    /// quadraster's G-buffer, packed ([`pack_gbuffer`]).
    pub gbuffer: Vec<Vec<[f32; 4]>>,
    /// Each pixel's lighting-pass quad kind on quadraster's G-buffer.
    pub kinds: Vec<QuadKind>,
    /// Each pixel's material roughness (the original path's alpha; for the general
    /// path `sqrt` of the smaller squared alpha), for the colour tolerance.
    pub alpha: Vec<f32>,
    /// The WGSL lighting pass on quadraster's G-buffer.
    pub port: Vec<[f32; 4]>,
    /// The whole deferred frame on the wgpu side.
    pub wgpu: DeferredImages,
    /// wgpu's forward [`crate::gpu::MODE_FWIDTH`] of the same frame: the colour's
    /// screen-space gradient, for the whole frame's snap term.
    pub fwidth: Vec<[f32; 4]>,
}

/// Renders `scene` (as [`deferred_scene`] gives it) deferred with `source` on both
/// sides, and the WGSL lighting pass on quadraster's G-buffer.
pub fn render_both(
    gpu: &GpuContext,
    dgpu: &DeferredGpu,
    scene: &Scene,
    source: DeferredFootprint,
) -> Result<DeferredBoth, String> {
    let ctx = PreparedScene::new(scene).map_err(|e| e.to_string())?;
    let frame = crate::frame::gpu_frame(&ctx);
    let materials: Vec<u32> = scene.objects.iter().map(|o| o.material as u32).collect();
    let (image, g, _) =
        deferred::render(&ctx, source, CullMode::None).map_err(|e| e.to_string())?;
    let gbuffer = pack_gbuffer(&g);
    let kinds = deferred::pixel_kinds(&g, ctx.camera.eye);
    let alpha = (0..g.height())
        .flat_map(|y| (0..g.width()).map(move |x| (x, y)))
        .map(|(x, y)| {
            let m = g.texel(x, y).material;
            if m == EMPTY {
                return 1.0;
            }
            let sh = ctx.standard_shader(m as usize);
            if sh.material.is_original() {
                sh.material.roughness
            } else {
                let (a, b) = sh.material.alpha2();
                a.min(b).sqrt()
            }
        })
        .collect();
    let port = dgpu
        .light(gpu, &frame, &materials, source, &gbuffer)
        .map_err(|e| e.to_string())?;
    let wgpu = dgpu
        .render(gpu, &frame, &materials, source)
        .map_err(|e| e.to_string())?;
    let fwidth = gpu
        .render(&frame, crate::gpu::MODE_FWIDTH)
        .map_err(|e| e.to_string())?;
    Ok(DeferredBoth {
        fwidth,
        width: scene.width,
        height: scene.height,
        frame,
        quadraster: image.pixels,
        gbuffer,
        kinds,
        alpha,
        port,
        wgpu,
    })
}

/// Pixels counted by where their lighting-pass quad sits: inside one object
/// ([`QuadKind::Interior`] and [`QuadKind::TriangleEdge`]) or on an edge
/// ([`QuadKind::is_edge`]: a silhouette or a depth discontinuity, where the `lighting`
/// source differences two surfaces).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Split {
    pub pixels: usize,
    /// Over the colour tolerance ([`port_tolerance`]).
    pub over_tol: usize,
    /// Largest `|q - w| / tolerance`.
    pub worst: f32,
    /// Largest relative colour difference `max_c |q - w| / max_c |q|`.
    pub max_rel: f32,
    /// Off by more than one 8-bit level after `tone_map_8bit(x, 1)`.
    pub off_lsb: usize,
    /// Largest 8-bit difference.
    pub max_lsb: u8,
}

/// Relative colour tolerance of a pixel of roughness `alpha` when both sides shade
/// the same inputs: the forward comparison's 16 ulp times GGX D's sensitivity to n.h
/// ([`colour_sensitivity`]), times [`PORT_FILTER_FACTOR`] for the filter's input.
pub fn port_tolerance(alpha: f32) -> f32 {
    PORT_FILTER_FACTOR * VALUE_ULPS * f32::EPSILON * colour_sensitivity(alpha)
}

/// The filtered alphas' own error on identical inputs: a filter reads derivatives of
/// h (`lighting`: differences of two lanes' values, each a few ulp off), or a
/// footprint rebuilt per lane from stored slopes (`gbuffer`), and D's sensitivity to
/// alpha is of the order of its sensitivity to n.h (both through
/// `t = (n.h)^2 (a^2 - 1) + 1`); 4 such inputs a pixel (two lanes, two components) give a factor 4 on the
/// n.h term.
pub const PORT_FILTER_FACTOR: f32 = 4.0;

/// One row of the measurements: a scene, filter and source.
#[derive(Clone, Debug)]
pub struct Row {
    pub scene: String,
    pub filter: &'static str,
    pub source: &'static str,
    /// The lighting pass on quadraster's G-buffer: interior and edge pixels.
    pub port: [Split; 2],
    /// The whole frame: pixels whose G-buffer material differs between the sides.
    pub coverage: usize,
    /// Pixels drawn on both sides.
    pub covered: usize,
    /// The whole frame, pixels drawn on both sides with the same material: interior
    /// and edge pixels (by quadraster's quad kinds).
    pub frame: [Split; 2],
    /// The geometry passes' G-buffers at interior pixels drawn on both sides with the
    /// same material (reported, not asserted): the largest difference of a stored
    /// normal component, and of a stored footprint float relative to the texel's
    /// largest (0 for `lighting`, which stores none).
    pub gbuffer_normal: f32,
    pub gbuffer_footprint: f32,
}

fn split_index(k: QuadKind) -> Option<usize> {
    match k {
        QuadKind::Background => None,
        QuadKind::Interior | QuadKind::TriangleEdge => Some(0),
        QuadKind::Silhouette | QuadKind::DepthDiscontinuity => Some(1),
    }
}

fn add(s: &mut Split, q: [f32; 4], w: [f32; 4], alpha: f32, shift: f32) {
    s.pixels += 1;
    let mut d = 0.0f32;
    let mut m = 0.0f32;
    let mut lsb = 0u8;
    for c in 0..3 {
        d = d.max((q[c] - w[c]).abs());
        m = m.max(q[c].abs());
        lsb = lsb.max(tone_map_8bit(q[c], 1.0).abs_diff(tone_map_8bit(w[c], 1.0)));
    }
    let tol = port_tolerance(alpha) * m.max(f32::MIN_POSITIVE) + shift;
    // NaN on either side counts as over.
    let nan = (0..3).any(|c| q[c].is_nan() || w[c].is_nan());
    if nan || d > tol {
        s.over_tol += 1;
    }
    s.worst = s.worst.max(if nan { f32::INFINITY } else { d / tol });
    s.max_rel = s.max_rel.max(d / m.max(f32::MIN_POSITIVE));
    if lsb > 1 {
        s.off_lsb += 1;
    }
    s.max_lsb = s.max_lsb.max(lsb);
}

/// The measurements of one rendered scene.
pub fn measure(
    scene: &str,
    filter: &'static str,
    source: DeferredFootprint,
    r: &DeferredBoth,
) -> Row {
    let mut port = [Split::default(); 2];
    let mut frame = [Split::default(); 2];
    let (mut coverage, mut covered) = (0, 0);
    let (mut gbuffer_normal, mut gbuffer_footprint) = (0.0f32, 0.0f32);
    for i in 0..r.quadraster.len() {
        let q = r.quadraster[i];
        let mq = r.gbuffer[0][i][3];
        let mw = r.wgpu.gbuffer[0][i][3];
        if let Some(k) = split_index(r.kinds[i]).filter(|_| mq != 0.0) {
            add(&mut port[k], q, r.port[i], r.alpha[i], 0.0);
        }
        if mq != mw {
            coverage += 1;
            continue;
        }
        if mq == 0.0 {
            continue;
        }
        covered += 1;
        if r.kinds[i] == QuadKind::Interior {
            let (gq, gw) = (&r.gbuffer, &r.wgpu.gbuffer);
            for c in 0..3 {
                gbuffer_normal = gbuffer_normal.max((gq[1][i][c] - gw[1][i][c]).abs());
            }
            let foot = |g: &[Vec<[f32; 4]>]| {
                let (a, b, c, d) = (g[5][i], g[6][i], g[2][i][3], g[3][i][3]);
                [a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3], c, d]
            };
            let (fq, fw) = (foot(gq), foot(gw));
            let big = fq.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            if big > 0.0 {
                for k in 0..fq.len() {
                    gbuffer_footprint = gbuffer_footprint.max((fq[k] - fw[k]).abs() / big);
                }
            }
        }
        if let Some(k) = split_index(r.kinds[i]) {
            let g = r.fwidth[i];
            let shift = FRAME_REACH * SNAP * g[0].max(g[1]).max(g[2]);
            add(&mut frame[k], q, r.wgpu.color[i], r.alpha[i], shift);
        }
    }
    Row {
        scene: scene.to_string(),
        filter,
        source: source.name(),
        port,
        coverage,
        covered,
        frame,
        gbuffer_normal,
        gbuffer_footprint,
    }
}

/// `sum |b_i|` the whole frame's [`SNAP`] shift is multiplied by: a G-buffer value
/// is an interpolated attribute (1 inside its triangle), and the filters read it
/// through a fine derivative, this lane's and its neighbour's (2).
pub const FRAME_REACH: f32 = 2.0;

/// Allowed pixels over the port's tolerance, of `n`: rounding alone leaves none; what
/// remains are the lanes where a clamp or branch of the filter or the BRDF (h.n at
/// 1e-4, the alpha clamps, `saturate`) falls on different sides of its threshold, the
/// events of [`COVERAGE_RATE`], at its rate and floor.
pub fn port_budget(n: usize) -> usize {
    budget(COVERAGE_RATE, n)
}

/// Allowed pixels of the whole frame over the colour tolerance with the snap shift,
/// of `covered` pixels: the forward comparison's [`LSB_RATE`] (a snap difference or a
/// depth tie shows another surface), four times for the `lighting` source, whose quad
/// reads the pixel's three neighbours: a pixel that changes surface changes its quad's
/// footprint.
pub fn frame_budget(source: &str, covered: usize) -> usize {
    let k = if source == DeferredFootprint::Lighting.name() {
        4.0
    } else {
        1.0
    };
    budget(LSB_RATE * k, covered)
}

impl Row {
    /// What in this row exceeds its budget (empty when it agrees): the port's and the
    /// whole frame's.
    pub fn failures(&self) -> Vec<String> {
        let mut out = self.port_failures();
        out.extend(self.frame_failures());
        out
    }

    fn name(&self) -> String {
        format!("{} {} {}", self.scene, self.filter, self.source)
    }

    /// Where the lighting pass on quadraster's G-buffer exceeds [`port_budget`].
    pub fn port_failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        let name = self.name();
        for (k, s) in self.port.iter().enumerate() {
            let allowed = port_budget(s.pixels);
            if s.over_tol > allowed {
                out.push(format!(
                    "{name}: lighting pass on quadraster's G-buffer, {} of {} {} pixels over \
                     the colour tolerance (allowed {allowed}; worst {:.1}x, max relative {:.2e})",
                    s.over_tol,
                    s.pixels,
                    ["interior", "edge"][k],
                    s.worst,
                    s.max_rel
                ));
            }
        }
        out
    }

    /// Where the whole frame exceeds its budgets (none for [`FRAME_UNASSERTED`]).
    pub fn frame_failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        let name = self.name();
        let allowed = budget(COVERAGE_RATE, self.covered);
        if self.coverage > allowed && !FRAME_UNASSERTED.contains(&self.scene.as_str()) {
            out.push(format!(
                "{name}: {} pixels have another material in the G-buffer (allowed {allowed})",
                self.coverage
            ));
        }
        let over: usize = self.frame.iter().map(|s| s.over_tol).sum();
        let allowed = frame_budget(self.source, self.covered);
        if over > allowed && !FRAME_UNASSERTED.contains(&self.scene.as_str()) {
            out.push(format!(
                "{name}: whole frame, {over} of {} pixels over the colour tolerance with the \
                 snap shift (allowed {allowed})",
                self.covered
            ));
        }
        out
    }
}

/// A mistake planted in the deferred WGSL: `find` replaced by `replace` in the module
/// text at run time (never committed).
#[derive(Clone, Copy, Debug)]
pub struct Planted {
    pub name: &'static str,
    pub find: &'static str,
    pub replace: &'static str,
}

/// The planted mistakes `examples/deferred.rs` runs through both measurements.
pub const PLANTED: &[Planted] = &[
    Planted {
        name: "lighting: dpdyFine(h.b) replaced by dpdxFine(h.b) (tokuyoshi21)",
        find: "let dv = vec2<f32>(dpdyFine(hx), dpdyFine(hy));",
        replace: "let dv = vec2<f32>(dpdyFine(hx), dpdxFine(hy));",
    },
    Planted {
        name: "lighting: coarse derivatives for fine (tokuyoshi21)",
        find: "let du = vec2<f32>(dpdxFine(hx), dpdxFine(hy));\n            let dv = vec2<f32>(dpdyFine(hx), dpdyFine(hy));",
        replace: "let du = vec2<f32>(dpdxCoarse(hx), dpdxCoarse(hy));\n            let dv = vec2<f32>(dpdyCoarse(hx), dpdyCoarse(hy));",
    },
    Planted {
        name: "gbuffer: the lighting pass filters the G-buffer quad's derivatives (source swapped)",
        find: "if DEFERRED_SOURCE == 0u {\n            // The half vector's fine derivatives",
        replace: "if DEFERRED_SOURCE <= 1u {\n            // The half vector's fine derivatives",
    },
    Planted {
        name: "gbuffer: geometry pass stores ddy n where ddx n belongs",
        find: "vec3<f32>(dot(ndx, t), dot(ndx, b), dot(tdx, b)),",
        replace: "vec3<f32>(dot(ndy, t), dot(ndy, b), dot(tdx, b)),",
    },
    Planted {
        name: "gbuffer: frame-turn term doubled",
        find: "return vec3<f32>(h.y * d.z - h.z * d.x + m.x,",
        replace: "return vec3<f32>(2.0 * h.y * d.z - h.z * d.x + m.x,",
    },
    Planted {
        name: "gbuffer: the half vector's motion dropped",
        find: "from_normal_slopes(hl, dn, mdx, mdy)",
        replace: "from_normal_slopes(hl, dn, vec3<f32>(0.0), vec3<f32>(0.0))",
    },
    Planted {
        name: "roughness: geometry pass stores the unfiltered alphas",
        find: "let a = filter_footprint(draw.alpha2_t, draw.alpha2_b, fp);",
        replace: "let a = diag(draw.alpha2_t, draw.alpha2_b);",
    },
];

impl Planted {
    /// The deferred module (`shader.wgsl` + `deferred.wgsl`) with the mistake in it.
    pub fn shader(&self) -> Result<String, String> {
        let full = format!("{SHADER}\n{DEFERRED_WGSL}");
        if full.matches(self.find).count() != 1 {
            return Err(format!(
                "{}: {:?} is not once in the WGSL",
                self.name, self.find
            ));
        }
        Ok(full.replacen(self.find, self.replace, 1))
    }
}

/// Every scene of [`DEFERRED_SCENES`] with every filter of [`DEFERRED_FILTERS`] and
/// every source, through `dgpu`.
pub fn rows(gpu: &GpuContext, dgpu: &DeferredGpu) -> Result<Vec<Row>, String> {
    let mut out = Vec::new();
    for name in DEFERRED_SCENES {
        let path = specular_scene_path(name);
        let loaded = quadraster::scene::load(&path).map_err(|e| format!("{name}: {e}"))?;
        for aa in DEFERRED_FILTERS {
            let scene = deferred_scene(&loaded, (!aa.is_none()).then_some(aa))?;
            for source in SOURCES {
                let r = render_both(gpu, dgpu, &scene, source)?;
                out.push(measure(name, aa.name(), source, &r));
            }
        }
    }
    Ok(out)
}

/// `scenes/specular/NAME.toml`.
pub fn specular_scene_path(name: &str) -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("crosscheck sits in the workspace")
        .join("scenes/specular")
        .join(format!("{name}.toml"))
}
