//! WGSL shaders nobody here wrote, run by quadraster's WGSL executor and by wgpu on
//! lavapipe: each shader's own `vs_main` and `fs_main`, unchanged (naga's `inverse`
//! polyfill, a function, called by a wrapper written here), on a deterministic input
//! (a generated 8-bit texture, uniforms set here), compared pixel by pixel.
//!
//! The shaders ship inside the wgpu crates cargo already downloads for this crate
//! (version 30, MIT OR Apache-2.0, by the gfx-rs developers); nothing of them is copied into
//! this repository: [`locate`] finds each file in the package's source as cargo
//! resolved it (`cargo metadata`), and a missing file is an error naming it.
//! quadraster runs the vertex stage too ([`WgslShader::vertex`]) and rasterises its
//! output; lavapipe runs the same module through the pipeline. `tests/foreign.rs`
//! asserts the agreement; `examples/foreign_wgsl.rs` writes it to
//! `crosscheck/charts/foreign_wgsl.md`.

use std::path::{Path, PathBuf};
use std::sync::{mpsc, Arc};

use quadraster::raster::{self, Blend, CullMode, DrawOptions, PipelineState};
use quadraster::target::{CompareFunction, Target};
use quadraster::texture::{Address, Filter, Sampler, Texture};
use quadraster_wgsl::{Options, WgslShader};

use crate::compare::{budget, COVERAGE_RATE, SNAP, VALUE_ULPS};
use crate::gpu::GpuContext;

/// One foreign shader file, found in its package's source.
#[derive(Clone, Debug)]
pub struct Located {
    /// The package (`wgpu`, `wgpu-hal`, `naga`).
    pub package: String,
    /// Its version, as cargo resolved it for this crate.
    pub version: String,
    /// The file's path inside the package.
    pub file: String,
    /// Where cargo unpacked it.
    pub path: PathBuf,
}

impl Located {
    /// `wgpu-hal 30.0.2 examples/halmark/shader.wgsl`.
    pub fn name(&self) -> String {
        format!("{} {} {}", self.package, self.version, self.file)
    }
}

/// The cargo running this build or test: `CARGO` (set by `cargo test` and `cargo
/// run`), else the one that compiled this crate.
fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| env!("CARGO").to_string())
}

/// The host's target triple, from `cargo -vV`.
fn host() -> Result<String, String> {
    let out = std::process::Command::new(cargo())
        .arg("-vV")
        .output()
        .map_err(|e| format!("cannot run `cargo -vV`: {e}"))?;
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .find_map(|l| l.strip_prefix("host: "))
        .map(str::to_string)
        .ok_or_else(|| "`cargo -vV` names no host".to_string())
}

/// Finds `file` in the source of `package` as cargo resolved it for this crate
/// (`cargo metadata --offline --filter-platform <host>` from this crate's manifest
/// directory: the locked version, the files cargo unpacked for this host). An error
/// names the package, the version and the file when the package is not resolved or
/// the file is not there.
pub fn locate(package: &str, file: &str) -> Result<Located, String> {
    let out = std::process::Command::new(cargo())
        .args([
            "metadata",
            "--format-version",
            "1",
            "--offline",
            "--filter-platform",
        ])
        .arg(host()?)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .map_err(|e| format!("cannot run `cargo metadata` to find {package}'s {file}: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "`cargo metadata` failed finding {package}'s {file}: {}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout)
        .map_err(|e| format!("`cargo metadata` gave no JSON: {e}"))?;
    let found: Vec<(&str, &str)> = meta["packages"]
        .as_array()
        .map(|ps| {
            ps.iter()
                .filter(|p| p["name"] == package)
                .filter_map(|p| Some((p["version"].as_str()?, p["manifest_path"].as_str()?)))
                .collect()
        })
        .unwrap_or_default();
    let (version, manifest) = match found[..] {
        [one] => one,
        [] => return Err(format!("package `{package}` is not in this crate's dependency graph (`cargo metadata`): cannot find its {file}")),
        _ => {
            let vs: Vec<&str> = found.iter().map(|f| f.0).collect();
            return Err(format!(
                "several versions of `{package}` resolved ({}): which one's {file} is ambiguous",
                vs.join(", ")
            ));
        }
    };
    let dir = Path::new(manifest)
        .parent()
        .ok_or_else(|| format!("`{package}`'s manifest path {manifest} has no directory"))?;
    let path = dir.join(file);
    if !path.is_file() {
        return Err(format!(
            "{package} {version}'s {file} is not at {}: the foreign WGSL scenes read the \
             shader from the package's source as cargo unpacked it",
            path.display()
        ));
    }
    Ok(Located {
        package: package.to_string(),
        version: version.to_string(),
        file: file.to_string(),
        path,
    })
}

fn read(l: &Located) -> Result<String, String> {
    std::fs::read_to_string(&l.path).map_err(|e| format!("cannot read {}: {e}", l.path.display()))
}

/// An 8-bit RGBA texture, generated: a horizontal ramp in red, an 8-texel checker in
/// green, hashed noise in blue, opaque.
#[derive(Clone, Debug)]
pub struct Texels {
    pub width: u32,
    pub height: u32,
    pub rgba8: Vec<[u8; 4]>,
}

impl Texels {
    pub fn generate(width: u32, height: u32, seed: u32) -> Texels {
        let hash = |x: u32, y: u32| {
            // lowbias32 (Chris Wellons' integer hash).
            let mut h = x.wrapping_mul(0x9E37_79B9) ^ y.wrapping_mul(0x85EB_CA6B) ^ seed;
            h ^= h >> 16;
            h = h.wrapping_mul(0x7FEB_352D);
            h ^= h >> 15;
            h = h.wrapping_mul(0x846C_A68B);
            h ^ (h >> 16)
        };
        let rgba8 = (0..width * height)
            .map(|i| {
                let (x, y) = (i % width, i / width);
                let ramp = (x * 255 / (width - 1).max(1)) as u8;
                let checker = if (x / 8 + y / 8) % 2 == 0 { 40 } else { 215 };
                [ramp, checker, (hash(x, y) >> 24) as u8, 255]
            })
            .collect();
        Texels {
            width,
            height,
            rgba8,
        }
    }

    /// The texels as the GPU's `Rgba8Unorm` reads them, `c / 255`, one level.
    fn texture(&self) -> Texture {
        let data = self
            .rgba8
            .iter()
            .map(|t| t.map(|c| c as f32 / 255.0))
            .collect();
        Texture::from_mip_chain(self.width, self.height, vec![data])
    }

    /// The largest difference between horizontally or vertically adjacent texels, per
    /// channel (what a bilinear weight's error multiplies).
    pub fn max_step(&self) -> [f32; 4] {
        let (w, h) = (self.width, self.height);
        let at = |x: u32, y: u32| self.rgba8[(y * w + x) as usize];
        let mut m = [0u8; 4];
        for y in 0..h {
            for x in 0..w {
                let t = at(x, y);
                for n in [
                    (x + 1 < w).then(|| at(x + 1, y)),
                    (y + 1 < h).then(|| at(x, y + 1)),
                ]
                .into_iter()
                .flatten()
                {
                    for c in 0..4 {
                        m[c] = m[c].max(t[c].abs_diff(n[c]));
                    }
                }
            }
        }
        m.map(|c| c as f32 / 255.0)
    }
}

/// A bound texture and sampler: where the shader declares them, and the sampler's
/// filter (`Linear` for magnification and minification, one level) and addressing.
#[derive(Clone, Debug)]
pub struct TextureBinding {
    pub texels: Texels,
    pub texture_at: (u32, u32),
    pub sampler_at: (u32, u32),
    pub address: Address,
}

/// One draw: `vertex_count` vertices of the shader's own vertex stage (indices
/// `0..vertex_count`), with its uniform buffers `(group, binding, bytes)`.
#[derive(Clone, Debug)]
pub struct Draw {
    pub vertex_count: u32,
    pub uniforms: Vec<(u32, u32, Vec<u8>)>,
}

/// How a scene's pixels are compared (the model of [`tolerance`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// A filtered texture sample times a value: the filter's precision.
    Sampled,
    /// Arithmetic on inputs both sides compute exactly (`@builtin(position)`).
    Arithmetic {
        /// The condition bound of the computed function over the scene's inputs.
        condition: f32,
    },
}

/// A foreign shader as a cross-check scene.
#[derive(Clone, Debug)]
pub struct ForeignScene {
    pub name: &'static str,
    /// The foreign files the source is made of.
    pub origin: Vec<Located>,
    /// What quadraster and lavapipe both compile: the foreign file itself, or (for a
    /// function library) the file followed by a wrapper written here.
    pub source: String,
    /// What the source is.
    pub about: &'static str,
    pub width: u32,
    pub height: u32,
    /// A triangle strip (else a list).
    pub strip: bool,
    pub draws: Vec<Draw>,
    pub texture: Option<TextureBinding>,
    /// Pipeline-overridable constants, by name.
    pub constants: Vec<(String, f64)>,
    pub kind: Kind,
    /// Texels per pixel along either axis, at most (the sampled colour's gradient per
    /// pixel is at most this times a texel step).
    pub texels_per_pixel: f32,
}

/// `blit.wgsl`'s texture: a size that is no divisor of the target's, so the
/// magnification's sample positions fall anywhere between texels.
const BLIT_TEXELS: (u32, u32) = (97, 71);

/// wgpu's `TextureBlitter` shader (`wgpu/src/util/blit.wgsl`): a full-screen
/// triangle from `vertex_index`, `textureSample` of a 97x71 texture over a 320x240
/// target (bilinear, clamp to edge).
pub fn blit() -> Result<ForeignScene, String> {
    let l = locate("wgpu", "src/util/blit.wgsl")?;
    let source = read(&l)?;
    Ok(ForeignScene {
        name: "blit",
        source,
        origin: vec![l],
        about: "wgpu's TextureBlitter: vs_main's full-screen triangle from vertex_index, \
                fs_main's textureSample (implicit LOD) of a 97x71 texture, bilinear, \
                clamp to edge",
        width: 320,
        height: 240,
        strip: false,
        draws: vec![Draw {
            vertex_count: 3,
            uniforms: vec![],
        }],
        texture: Some(TextureBinding {
            texels: Texels::generate(BLIT_TEXELS.0, BLIT_TEXELS.1, 1),
            texture_at: (0, 0),
            sampler_at: (0, 1),
            address: Address::ClampToEdge,
        }),
        constants: vec![],
        kind: Kind::Sampled,
        texels_per_pixel: (BLIT_TEXELS.0 as f32 / 320.0).max(BLIT_TEXELS.1 as f32 / 240.0),
    })
}

/// std140-style bytes of `halmark`'s `Globals` (`mvp`, `size`, two pads).
fn halmark_globals(width: u32, height: u32, size: [f32; 2]) -> Vec<u8> {
    // Orthographic, pixels to clip space, y down (halmark's own projection).
    let (w, h) = (width as f32, height as f32);
    let mvp = glam::Mat4::orthographic_rh_gl(0.0, w, h, 0.0, -1.0, 1.0);
    let mut b = Vec::new();
    for x in mvp.to_cols_array() {
        b.extend(x.to_le_bytes());
    }
    for x in size {
        b.extend(x.to_le_bytes());
    }
    b.extend([0u8; 8]);
    b
}

/// `halmark`'s `Locals`: `position`, `velocity`, `color` (RGBA8 packed, red lowest),
/// three pads.
fn halmark_locals(position: [f32; 2], color: u32) -> Vec<u8> {
    let mut b = Vec::new();
    for x in position.into_iter().chain([0.0, 0.0]) {
        b.extend(x.to_le_bytes());
    }
    b.extend(color.to_le_bytes());
    b.extend([0u8; 12]);
    b
}

/// wgpu-hal's `halmark` sprite shader (`wgpu-hal/examples/halmark/shader.wgsl`):
/// `vs_main` places a 100x84-pixel quad (a 4-vertex strip) at each sprite's position
/// through `Globals.mvp` and unpacks its `u32` colour; `fs_main` multiplies that colour
/// by `textureSampleLevel` (level 0) of a 40x30 texture (bilinear, repeat). Nine
/// overlapping sprites, drawn in order.
pub fn halmark() -> Result<ForeignScene, String> {
    let l = locate("wgpu-hal", "examples/halmark/shader.wgsl")?;
    let source = read(&l)?;
    let (w, h) = (320, 240);
    let globals = halmark_globals(w, h, [100.0, 84.0]);
    let draws = (0..9u32)
        .map(|i| {
            // Positions off the pixel grid and colours from every byte range.
            let pos = [
                -23.25 + 41.7 * i as f32,
                -17.5 + 29.3 * ((i * 5) % 9) as f32,
            ];
            let rgb = 0x00FF_FFFFu32 & 0x9E37_79B9u32.wrapping_mul(i + 1);
            Draw {
                vertex_count: 4,
                uniforms: vec![
                    (0, 0, globals.clone()),
                    (1, 0, halmark_locals(pos, rgb | 0xFF00_0000)),
                ],
            }
        })
        .collect();
    Ok(ForeignScene {
        name: "halmark",
        source,
        origin: vec![l],
        about: "wgpu-hal's halmark sprites: vs_main's 4-vertex strip placed by the \
                Globals.mvp uniform, its u32 colour unpacked; fs_main's colour times \
                textureSampleLevel (level 0) of a 40x30 texture, bilinear, repeat; nine \
                overlapping sprites",
        width: w,
        height: h,
        strip: true,
        draws,
        texture: Some(TextureBinding {
            texels: Texels::generate(40, 30, 2),
            texture_at: (0, 1),
            sampler_at: (0, 2),
            address: Address::Repeat,
        }),
        constants: vec![],
        kind: Kind::Sampled,
        texels_per_pixel: (40.0f32 / 100.0).max(30.0 / 84.0),
    })
}

/// The wrapper around naga's inverse polyfill (written here): a full-screen triangle,
/// and per pixel a well-conditioned 4x4 matrix from the pixel's `@builtin(position)`
/// (an integer hash: exact on both sides), `4 I + P` with `|P_ij| <= 1/4` so
/// `||P||_2 <= ||P||_F <= 1` and the condition number is at most `(4 + 1) / (4 - 1) =
/// 5/3`; column `COLUMN` of its inverse out.
const INVERSE_WRAPPER: &str = "
override COLUMN: u32 = 0u;

@vertex
fn vs_main(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    let c = vec2<f32>(f32((vi << 1u) & 2u), f32(vi & 2u));
    return vec4<f32>(c * 2.0 - 1.0, 0.0, 1.0);
}

@fragment
fn fs_main(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    var m = mat4x4<f32>(
        vec4<f32>(4.0, 0.0, 0.0, 0.0),
        vec4<f32>(0.0, 4.0, 0.0, 0.0),
        vec4<f32>(0.0, 0.0, 4.0, 0.0),
        vec4<f32>(0.0, 0.0, 0.0, 4.0));
    // P from an integer hash of the pixel (exact on both sides), in [-1/4, 1/4).
    var h = u32(p.x) * 0x9E3779B9u ^ u32(p.y) * 0x85EBCA6Bu;
    for (var i = 0; i < 4; i++) {
        for (var j = 0; j < 4; j++) {
            h = (h ^ (h >> 15u)) * 0x2C1B3C6Du;
            h = (h ^ (h >> 12u)) * 0x297A2D39u;
            m[i][j] += f32(h >> 8u) * (0.5 / 16777216.0) - 0.25;
        }
    }
    return _naga_inverse_4x4_f32(m)[COLUMN];
}
";

/// naga's WGSL-backend polyfill of `inverse` for `mat4x4<f32>`
/// (`naga/src/back/wgsl/polyfill/inverse/inverse_4x4_f32.wgsl`), its function body
/// unchanged, called from a wrapper written here ([`INVERSE_WRAPPER`]) on a
/// full-screen 320x240 triangle: column `column` of the inverse.
pub fn inverse(column: u32) -> Result<ForeignScene, String> {
    let l = locate(
        "naga",
        "src/back/wgsl/polyfill/inverse/inverse_4x4_f32.wgsl",
    )?;
    let source = format!("{}\n{INVERSE_WRAPPER}", read(&l)?);
    Ok(ForeignScene {
        name: [
            "inverse column 0",
            "inverse column 1",
            "inverse column 2",
            "inverse column 3",
        ][column.min(3) as usize],
        source,
        origin: vec![l],
        about: "naga's inverse polyfill for mat4x4<f32>, called per pixel (a wrapper \
                written here) on 4 I + P, P hashed from @builtin(position), |P_ij| <= 1/4",
        width: 320,
        height: 240,
        strip: false,
        draws: vec![Draw {
            vertex_count: 3,
            uniforms: vec![],
        }],
        texture: None,
        constants: vec![("COLUMN".into(), column as f64)],
        kind: Kind::Arithmetic {
            condition: 5.0 / 3.0,
        },
        texels_per_pixel: 0.0,
    })
}

/// Every foreign scene, in the report's order.
pub fn scenes() -> Result<Vec<ForeignScene>, String> {
    let mut v = vec![blit()?, halmark()?];
    for c in 0..4 {
        v.push(inverse(c)?);
    }
    Ok(v)
}

fn indices(strip: bool, n: u32) -> Vec<u32> {
    if !strip {
        return (0..n).collect();
    }
    // Vulkan's strip order: triangle i is (i, i + 1, i + 2), odd ones (i + 1, i, i + 2).
    (0..n.saturating_sub(2))
        .flat_map(|i| {
            if i % 2 == 0 {
                [i, i + 1, i + 2]
            } else {
                [i + 1, i, i + 2]
            }
        })
        .collect()
}

fn file_name(s: &ForeignScene) -> String {
    s.origin
        .first()
        .map(|l| l.path.display().to_string())
        .unwrap_or_else(|| s.name.to_string())
}

/// quadraster's render of `s`: the source's `vs_main` through [`WgslShader::vertex`],
/// rasterised, and its `fs_main` through the executor; row-major, top row first,
/// uncovered pixels zero. Draws replace in order (no depth test, as the GPU side).
pub fn render_quadraster(s: &ForeignScene) -> Result<Vec<[f32; 4]>, String> {
    let file = file_name(s);
    let opts = |entry: &str| Options {
        entry_point: Some(entry.to_string()),
        overrides: s.constants.iter().cloned().collect(),
        ..Default::default()
    };
    let e = |e: quadraster_wgsl::WgslError| e.to_string();
    let mut vs = WgslShader::vertex(&file, &s.source, &opts("vs_main")).map_err(e)?;
    let mut fs = WgslShader::with_options(&file, &s.source, &opts("fs_main")).map_err(e)?;
    for (location, first, _) in vs.vertex_outputs() {
        fs.map_location(location, first).map_err(e)?;
    }
    if let Some(t) = &s.texture {
        let texture = Arc::new(t.texels.texture());
        let sampler = Sampler::new(Filter::Bilinear).with_address(t.address, t.address);
        for sh in [&mut vs, &mut fs] {
            for (g, b, _, is_texture) in sh.resource_bindings() {
                match ((g, b), is_texture) {
                    (at, true) if at == t.texture_at => sh.set_texture(g, b, texture.clone()),
                    (at, false) if at == t.sampler_at => sh.set_sampler(g, b, sampler),
                    _ => Err(quadraster_wgsl::WgslError::Interface {
                        file: file.clone(),
                        message: format!("@group({g}) @binding({b}) has nothing bound"),
                    }),
                }
                .map_err(e)?;
            }
        }
    }
    let state = PipelineState {
        cull: CullMode::None,
        depth_compare: CompareFunction::Always,
        depth_write: false,
        blend: Blend::Replace,
    };
    let mut target = Target::new(s.width, s.height, [0.0; 4]);
    for d in &s.draws {
        let (mut vs, mut fs) = (vs.clone(), fs.clone());
        for sh in [&mut vs, &mut fs] {
            let read = sh.uniform_bindings();
            for (g, b, bytes) in &d.uniforms {
                if read.iter().any(|u| u.group == *g && u.binding == *b) {
                    sh.set_uniform_bytes(*g, *b, bytes).map_err(e)?;
                }
            }
        }
        raster::draw(
            &mut target,
            &state,
            &vs,
            d.vertex_count,
            &indices(s.strip, d.vertex_count),
            &fs,
            DrawOptions::default(),
        )
        .map_err(|e| e.to_string())?;
        vs.take_error().map_err(e)?;
        fs.take_error().map_err(e)?;
    }
    Ok(target.resolve_color().pixels)
}

const TARGET_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

/// lavapipe's (the context's adapter's) render of `s`: the same module, `vs_main` and
/// `fs_main`, an automatic pipeline layout, an `Rgba8Unorm` texture, no depth, into
/// `Rgba32Float`; row-major, top row first, cleared to zero.
pub fn render_gpu(gpu: &GpuContext, s: &ForeignScene) -> Result<Vec<[f32; 4]>, String> {
    let device = &gpu.device;
    let queue = &gpu.queue;
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(s.name),
        source: wgpu::ShaderSource::Wgsl(s.source.as_str().into()),
    });
    let constants: Vec<(&str, f64)> = s.constants.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(s.name),
        layout: None,
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_main"),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &constants,
                ..Default::default()
            },
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState {
            topology: if s.strip {
                wgpu::PrimitiveTopology::TriangleStrip
            } else {
                wgpu::PrimitiveTopology::TriangleList
            },
            ..Default::default()
        },
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_main"),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &constants,
                ..Default::default()
            },
            targets: &[Some(wgpu::ColorTargetState {
                format: TARGET_FORMAT,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    });
    // The texture and sampler, when the scene has them.
    let bound = s.texture.as_ref().map(|t| {
        let size = wgpu::Extent3d {
            width: t.texels.width,
            height: t.texels.height,
            depth_or_array_layers: 1,
        };
        let tex = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("foreign texture"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        queue.write_texture(
            tex.as_image_copy(),
            bytemuck::cast_slice(&t.texels.rgba8),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * t.texels.width),
                rows_per_image: Some(t.texels.height),
            },
            size,
        );
        let address = match t.address {
            Address::Repeat => wgpu::AddressMode::Repeat,
            Address::ClampToEdge => wgpu::AddressMode::ClampToEdge,
            Address::MirrorRepeat => wgpu::AddressMode::MirrorRepeat,
        };
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("foreign sampler"),
            address_mode_u: address,
            address_mode_v: address,
            address_mode_w: address,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Nearest,
            ..Default::default()
        });
        (t, tex.create_view(&Default::default()), sampler)
    });
    // Per draw, one bind group per group the draw's bindings name.
    let mut groups_per_draw = Vec::new();
    let mut buffers = Vec::new();
    for d in &s.draws {
        for (_, _, bytes) in &d.uniforms {
            let buf = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("foreign uniform"),
                size: bytes.len() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            queue.write_buffer(&buf, 0, bytes);
            buffers.push(buf);
        }
    }
    let mut next = 0;
    for d in &s.draws {
        let mut group_ids: Vec<u32> = d.uniforms.iter().map(|u| u.0).collect();
        if let Some((t, _, _)) = &bound {
            group_ids.extend([t.texture_at.0, t.sampler_at.0]);
        }
        group_ids.sort_unstable();
        group_ids.dedup();
        let first = next;
        next += d.uniforms.len();
        let groups: Vec<(u32, wgpu::BindGroup)> = group_ids
            .iter()
            .map(|&g| {
                let mut entries: Vec<wgpu::BindGroupEntry> = d
                    .uniforms
                    .iter()
                    .enumerate()
                    .filter(|(_, u)| u.0 == g)
                    .map(|(k, u)| wgpu::BindGroupEntry {
                        binding: u.1,
                        resource: buffers[first + k].as_entire_binding(),
                    })
                    .collect();
                if let Some((t, view, sampler)) = &bound {
                    if t.texture_at.0 == g {
                        entries.push(wgpu::BindGroupEntry {
                            binding: t.texture_at.1,
                            resource: wgpu::BindingResource::TextureView(view),
                        });
                    }
                    if t.sampler_at.0 == g {
                        entries.push(wgpu::BindGroupEntry {
                            binding: t.sampler_at.1,
                            resource: wgpu::BindingResource::Sampler(sampler),
                        });
                    }
                }
                let layout = pipeline.get_bind_group_layout(g);
                let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("foreign group"),
                    layout: &layout,
                    entries: &entries,
                });
                (g, group)
            })
            .collect();
        groups_per_draw.push(groups);
    }
    let (w, h) = (s.width, s.height);
    let color = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("foreign target"),
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: TARGET_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let view = color.create_view(&Default::default());
    let padded_row = (w * 16).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("foreign readback"),
        size: padded_row as u64 * h as u64,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("foreign pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&pipeline);
        for (d, groups) in s.draws.iter().zip(&groups_per_draw) {
            for (g, group) in groups {
                pass.set_bind_group(*g, group, &[]);
            }
            pass.draw(0..d.vertex_count, 0..1);
        }
    }
    encoder.copy_texture_to_buffer(
        color.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &readback,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded_row),
                rows_per_image: Some(h),
            },
        },
        wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
    );
    queue.submit([encoder.finish()]);
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(format!("{}: wgpu: {e}", s.name));
    }
    let slice = readback.slice(..);
    let (tx, rx) = mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| e.to_string())?;
    rx.recv()
        .map_err(|e| e.to_string())?
        .map_err(|e| e.to_string())?;
    let mut out = Vec::with_capacity((w * h) as usize);
    {
        let data = slice.get_mapped_range().map_err(|e| e.to_string())?;
        for row in data.chunks_exact(padded_row as usize) {
            out.extend(
                row[..(w * 16) as usize]
                    .chunks_exact(16)
                    .map(bytemuck::pod_read_unaligned::<[f32; 4]>),
            );
        }
    }
    readback.unmap();
    Ok(out)
}

/// lavapipe's `subTexelPrecisionBits` (`vulkaninfo`: 8, the Vulkan minimum is 4): a
/// bilinear weight is quantised to `2^-8`.
pub const SUBTEXEL_BITS: i32 = 8;

/// One 8-bit step of the texture's format (`Rgba8Unorm`).
pub const UNORM8_STEP: f32 = 1.0 / 255.0;

/// The tolerance of channel `c` of a pixel whose larger value is `mag`.
///
/// [`Kind::Sampled`]: the model takes lavapipe to filter an 8-bit texture in 8-bit
/// arithmetic (its weights are 8-bit: [`SUBTEXEL_BITS`]), so each
/// of bilinear's two interpolations (along u, then v) may be off by one step of the
/// format, `2 UNORM8_STEP`; each weight is quantised to `2^-SUBTEXEL_BITS`, moving the
/// result by that times the step between the texels it weighs, at most the texture's
/// largest adjacent-texel step `step[c]` ([`Texels::max_step`]), once per axis;
/// quadraster's snapped vertices shift the uv by [`SNAP`] pixels (sum |b_i| = 1 inside
/// a triangle), which moves the colour by at most its fwidth, `2 step[c]
/// texels_per_pixel`, times `SNAP`; and the products after the sample round as
/// [`VALUE_ULPS`]. quadraster's filter is the spec's in `f32` (`texture::sampler`).
///
/// [`Kind::Arithmetic`]: the inputs are exact on both sides, so only the rounding of the
/// operations differs (a contraction into fused multiply-adds, an order of operations):
/// [`VALUE_ULPS`] times the function's condition bound, relative to the largest
/// component of the result.
pub fn tolerance(s: &ForeignScene, step: [f32; 4], c: usize, mag: f32) -> f32 {
    let eps = f32::EPSILON;
    match s.kind {
        Kind::Sampled => {
            let weight = 2.0 * (-SUBTEXEL_BITS as f32).exp2() * step[c];
            let shift = SNAP * 2.0 * step[c] * s.texels_per_pixel;
            2.0 * UNORM8_STEP + weight + shift + VALUE_ULPS * eps * mag
        }
        Kind::Arithmetic { condition } => VALUE_ULPS * eps * condition * mag,
    }
}

/// One foreign scene's comparison: quadraster (the executor, both stages) against
/// the GPU.
#[derive(Clone, Debug, Default)]
pub struct ForeignReport {
    pub name: String,
    pub origin: String,
    pub adapter: String,
    pub width: u32,
    pub height: u32,
    /// Pixels covered (any channel non-zero) on both sides.
    pub both: usize,
    /// Pixels covered on one side only.
    pub coverage_differs: usize,
    /// Pixels of `both` equal bit for bit in every channel.
    pub identical: usize,
    /// Largest |quadraster - GPU| over channels and pixels.
    pub max_abs: f32,
    pub mean_abs: f64,
    /// Largest difference over its [`tolerance`].
    pub max_ratio: f32,
    /// Pixels with a channel over its tolerance.
    pub over_tol: usize,
    pub worst: Option<(u32, u32)>,
    /// Largest difference in 8-bit steps of the texture's format, `|a - b| * 255`.
    pub max_steps: f32,
    /// Pixels a channel of which differs by more than one 8-bit step.
    pub over_one_step: usize,
}

/// Compares `quadraster`'s render of `s` with `gpu`'s (both row-major, top row first).
pub fn compare(
    s: &ForeignScene,
    adapter: &str,
    quadraster: &[[f32; 4]],
    gpu: &[[f32; 4]],
) -> ForeignReport {
    let step = s.texture.as_ref().map_or([0.0; 4], |t| t.texels.max_step());
    let mut r = ForeignReport {
        name: s.name.to_string(),
        origin: s
            .origin
            .iter()
            .map(Located::name)
            .collect::<Vec<_>>()
            .join(", "),
        adapter: adapter.to_string(),
        width: s.width,
        height: s.height,
        ..Default::default()
    };
    let mut sum = 0f64;
    for (i, (a, b)) in quadraster.iter().zip(gpu).enumerate() {
        let covered = |p: &[f32; 4]| p.iter().any(|&x| x != 0.0);
        match (covered(a), covered(b)) {
            (true, true) => {}
            (false, false) => continue,
            _ => {
                r.coverage_differs += 1;
                continue;
            }
        }
        r.both += 1;
        r.identical += (a.map(f32::to_bits) == b.map(f32::to_bits)) as usize;
        let mag_all = a.iter().chain(b).fold(0f32, |m, x| m.max(x.abs()));
        let (mut abs, mut ratio) = (0f32, 0f32);
        for c in 0..4 {
            let d = (a[c] - b[c]).abs();
            let d = if d.is_nan() { f32::INFINITY } else { d };
            let mag = match s.kind {
                Kind::Sampled => a[c].abs().max(b[c].abs()),
                Kind::Arithmetic { .. } => mag_all,
            };
            abs = abs.max(d);
            ratio = ratio.max(d / tolerance(s, step, c, mag));
        }
        sum += abs as f64;
        r.max_abs = r.max_abs.max(abs);
        if ratio > r.max_ratio || r.worst.is_none() {
            r.max_ratio = r.max_ratio.max(ratio);
            r.worst = Some((i as u32 % s.width, i as u32 / s.width));
        }
        r.over_tol += (ratio > 1.0) as usize;
        r.max_steps = r.max_steps.max(abs * 255.0);
        r.over_one_step += (abs * 255.0 > 1.0) as usize;
    }
    if r.both > 0 {
        r.mean_abs = sum / r.both as f64;
    }
    r
}

impl ForeignReport {
    /// Every failed check, as readable lines; empty when the scene agrees. The
    /// budgets are the forward cross-check's ([`COVERAGE_RATE`]): a snap tie may move
    /// an edge pixel, and such a pixel may differ in anything.
    pub fn failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        let allowed = budget(COVERAGE_RATE, self.both + self.coverage_differs);
        if self.coverage_differs > allowed {
            out.push(format!(
                "{}: coverage differs at {} pixels, allowed {allowed}",
                self.name, self.coverage_differs
            ));
        }
        if self.over_tol > allowed {
            out.push(format!(
                "{}: {} of {} pixels over tolerance (allowed {allowed}); max {:.2}x at {:?}",
                self.name, self.over_tol, self.both, self.max_ratio, self.worst
            ));
        }
        out
    }

    /// The report's table header.
    pub const HEADER: &'static str = "| scene | shader | size | covered in both | coverage differs | bit-identical | max abs | mean abs | max err/tol | over tol | max 8-bit steps | over 1 step | result |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|";

    /// One row of [`ForeignReport::HEADER`]'s table.
    pub fn row(&self) -> String {
        format!(
            "| {} | {} | {}x{} | {} | {} | {} | {:.2e} | {:.2e} | {:.3} | {} | {:.2} | {} | {} |",
            self.name,
            self.origin,
            self.width,
            self.height,
            self.both,
            self.coverage_differs,
            self.identical,
            self.max_abs,
            self.mean_abs,
            self.max_ratio,
            self.over_tol,
            self.max_steps,
            self.over_one_step,
            if self.failures().is_empty() {
                "agree"
            } else {
                "DIFFER"
            }
        )
    }
}

/// Renders `s` on both sides and compares them.
pub fn check(gpu: &GpuContext, s: &ForeignScene) -> Result<ForeignReport, String> {
    let q = render_quadraster(s)?;
    let g = render_gpu(gpu, s)?;
    Ok(compare(s, &gpu.adapter_info().to_string(), &q, &g))
}
