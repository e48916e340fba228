//! WGSL fragment shaders on quadraster's 2x2 quads.
//!
//! A [`WgslShader`] parses and validates WGSL with naga (wgpu's own front end),
//! compiles the fragment entry point's IR once into closures over quad-wide values
//! (four lanes, the quad's helper lanes included) and then draws like any
//! [`quadraster::quad::FragmentShader`]. All four lanes step together under an
//! execution mask through WGSL's structured control flow; `dpdx`/`dpdy`/`fwidth` (and
//! their `Fine`/`Coarse` forms) difference the lanes exactly as the library's
//! [`quadraster::quad::Derivatives`] does; a discarded lane runs on as a helper.
//!
//! What runs, the binding layout and the errors: `docs/wgsl.md`.
//!
//! ```
//! use quadraster_wgsl::WgslShader;
//! let src = "
//! struct Tint { color: vec3<f32>, gain: f32 }
//! @group(0) @binding(0) var<uniform> tint: Tint;
//! @fragment
//! fn main(@location(2) uv: vec2<f32>) -> @location(0) vec4<f32> {
//!     let w = fwidth(uv);
//!     return vec4<f32>(tint.color * tint.gain, w.x + w.y);
//! }";
//! let mut shader = WgslShader::new("tint.wgsl", src).unwrap();
//! shader.set_f32(0, 0, "color", &[1.0, 0.5, 0.25]).unwrap();
//! shader.set_f32(0, 0, "gain", &[2.0]).unwrap();
//! // ... then `quadraster::raster::draw(.., &shader, ..)` and `shader.take_error()`.
//! ```
#![warn(missing_docs)]
// Lane loops index several registers by lane; and WGSL's clamp is min(max(e, lo), hi),
// whose NaN behaviour f32::clamp does not share.
#![allow(clippy::needless_range_loop, clippy::manual_clamp)]

mod compile;
mod error;
mod machine;
mod ops;
mod scene;
mod shape;

use std::collections::HashMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

use quadraster::quad::{FragmentShader, LaneMask, Quad, F4, V4};
use quadraster::raster::VertexShader;
use quadraster::render::{ShaderTrace, TraceRow};

pub use error::{Location, WgslError};
pub use scene::{
    scene_error, SceneShader, SceneShaders, FRAME_BINDING, MATERIAL_BINDING, MAX_LIGHTS,
};

use compile::{Compiled, Input, Interp};
use machine::{run_block, Env, Machine};
use shape::{Kind, Shape};

/// Loop iterations a quad may run, all loops together, unless
/// [`Options::iteration_budget`] says otherwise.
pub const DEFAULT_ITERATION_BUDGET: u64 = 1 << 20;

/// Rows a [`WgslShader::trace_quad`] records at most (a loop's values repeat).
pub const TRACE_LIMIT: usize = 4096;

/// The varying of the library's standard vertex stage that each `@location` reads by
/// default: location 0 the world position, 1 the normal, 2 the uv, 3 the tangent (the
/// layout of `quadraster::shading::standard::varyings`).
pub const STANDARD_LOCATIONS: [(u32, usize); 4] = [(0, 0), (1, 3), (2, 6), (3, 8)];

/// How a shader is compiled.
#[derive(Clone, Debug)]
pub struct Options {
    /// The `@fragment` entry point to run; `None`: the module's only one.
    pub entry_point: Option<String>,
    /// Values of `override` constants, by name (or numeric id as a string); an
    /// override not named keeps its default.
    pub overrides: HashMap<String, f64>,
    /// Loop iterations one quad may run, all loops together; past it the run stops
    /// and [`WgslShader::take_error`] reports the loop.
    pub iteration_budget: u64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            entry_point: None,
            overrides: HashMap::new(),
            iteration_budget: DEFAULT_ITERATION_BUDGET,
        }
    }
}

/// A uniform buffer binding the entry point reads.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UniformBinding {
    /// `@group`.
    pub group: u32,
    /// `@binding`.
    pub binding: u32,
    /// The variable's name.
    pub name: String,
    /// Its size in bytes (WGSL `SizeOf` of its type).
    pub size: u32,
}

/// The scalar type of a uniform value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScalarType {
    /// `f32`.
    F32,
    /// `i32`.
    I32,
    /// `u32`.
    U32,
    /// `bool` (not host-shareable: never in a uniform buffer naga validates).
    Bool,
}

/// The type of a uniform value or of one of its fields, as the shader declares it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum UniformType {
    /// A scalar.
    Scalar(ScalarType),
    /// `vecN<T>`.
    Vector(u32, ScalarType),
    /// `matCxR<f32>`, column-major.
    Matrix {
        /// Columns.
        cols: u32,
        /// Rows.
        rows: u32,
    },
    /// `array<T, N>`.
    Array(Box<UniformType>, u32),
    /// A struct's members, in declaration order.
    Struct(Vec<(String, UniformType)>),
}

impl UniformType {
    fn of(shape: &Shape) -> UniformType {
        let scalar = |k: Kind| match k {
            Kind::F32 => ScalarType::F32,
            Kind::I32 => ScalarType::I32,
            Kind::U32 => ScalarType::U32,
            Kind::Bool => ScalarType::Bool,
        };
        match shape {
            Shape::Scalar(k) => UniformType::Scalar(scalar(*k)),
            Shape::Vector(n, k) => UniformType::Vector(*n, scalar(*k)),
            Shape::Matrix { cols, rows } => UniformType::Matrix {
                cols: *cols,
                rows: *rows,
            },
            Shape::Array { elem, len, .. } => {
                UniformType::Array(Box::new(UniformType::of(elem)), *len)
            }
            Shape::Struct { members, .. } => UniformType::Struct(
                members
                    .iter()
                    .map(|m| {
                        (
                            m.name.clone().unwrap_or_default(),
                            UniformType::of(&m.shape),
                        )
                    })
                    .collect(),
            ),
        }
    }
}

impl std::fmt::Display for ScalarType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ScalarType::F32 => "f32",
            ScalarType::I32 => "i32",
            ScalarType::U32 => "u32",
            ScalarType::Bool => "bool",
        })
    }
}

/// WGSL's spelling: `vec3<f32>`, `array<mat4x4<f32>, 2>`, `struct { a: f32 }`.
impl std::fmt::Display for UniformType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            UniformType::Scalar(k) => write!(f, "{k}"),
            UniformType::Vector(n, k) => write!(f, "vec{n}<{k}>"),
            UniformType::Matrix { cols, rows } => write!(f, "mat{cols}x{rows}<f32>"),
            UniformType::Array(e, n) => write!(f, "array<{e}, {n}>"),
            UniformType::Struct(members) => {
                write!(f, "struct {{ ")?;
                for (i, (name, t)) in members.iter().enumerate() {
                    let sep = if i == 0 { "" } else { ", " };
                    write!(f, "{sep}{name}: {t}")?;
                }
                write!(f, " }}")
            }
        }
    }
}

struct Program {
    /// Unique per compiled program: keys the per-thread machines.
    id: u64,
    file: String,
    compiled: Compiled,
    budget: u64,
    /// What the trace compile needs: the source, the entry point, the overrides.
    source: String,
    entry: usize,
    stage: naga::ShaderStage,
    overrides: HashMap<String, f64>,
    /// The trace compile, made at the first [`WgslShader::trace_quad`].
    traced: OnceLock<Result<Compiled, WgslError>>,
}

/// Parses and validates `source` with naga.
fn front(file: &str, source: &str) -> Result<(naga::Module, naga::valid::ModuleInfo), WgslError> {
    let module = naga::front::wgsl::parse_str(source).map_err(|e| WgslError::Parse {
        file: file.to_string(),
        at: e.location(source).map(|l| Location {
            line: l.line_number,
            column: l.line_position,
            text: source
                .lines()
                .nth(l.line_number as usize - 1)
                .unwrap_or("")
                .to_string(),
        }),
        message: e.message().to_string(),
    })?;
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        // Everything naga can validate: what the executor does not run it refuses
        // by name, where it is used.
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .map_err(|e| {
        let mut message = e.as_inner().to_string();
        let mut src = std::error::Error::source(e.as_inner());
        while let Some(s) = src {
            message += &format!(": {s}");
            src = s.source();
        }
        WgslError::Validation {
            file: file.to_string(),
            // The innermost span: naga lists the function's first.
            at: e
                .spans()
                .last()
                .and_then(|(span, _)| Location::of(*span, source)),
            message,
        }
    })?;
    Ok((module, info))
}

static NEXT_PROGRAM: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Machines a thread keeps, for the programs it ran last.
const MACHINES_PER_THREAD: usize = 8;

thread_local! {
    /// Each thread's machines (registers with the constants written), by program id:
    /// a quad takes its program's, so threads never share registers.
    static MACHINES: std::cell::RefCell<Vec<(u64, Machine)>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

/// A compiled WGSL fragment shader with its bindings, drawn like any
/// [`FragmentShader`]. Cloning shares the compiled program and copies the bindings
/// (one clone per draw, each with its own uniforms).
pub struct WgslShader {
    program: Arc<Program>,
    uniforms: Vec<Vec<u8>>,
    /// Textures and samplers, by the program's resource slots.
    resources: Vec<Option<machine::Resource>>,
    /// Varying index per `@location`.
    locations: Vec<Option<usize>>,
    /// A vertex stage's `@location` attributes: `f32` components per vertex, by
    /// location.
    attributes: Vec<Option<Arc<Vec<f32>>>>,
    failed: AtomicBool,
    error: Mutex<Option<WgslError>>,
}

impl Clone for WgslShader {
    fn clone(&self) -> Self {
        WgslShader {
            program: self.program.clone(),
            uniforms: self.uniforms.clone(),
            resources: self.resources.clone(),
            locations: self.locations.clone(),
            attributes: self.attributes.clone(),
            failed: AtomicBool::new(false),
            error: Mutex::new(None),
        }
    }
}

impl std::fmt::Debug for WgslShader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WgslShader")
            .field("file", &self.program.file)
            .field("uniforms", &self.uniform_bindings())
            .finish()
    }
}

impl WgslShader {
    /// Parses, validates and compiles `source` (`file` names it in errors) with the
    /// default [`Options`].
    pub fn new(file: &str, source: &str) -> Result<WgslShader, WgslError> {
        Self::with_options(file, source, &Options::default())
    }

    /// Reads and compiles a `.wgsl` file.
    pub fn load(path: &Path, options: &Options) -> Result<WgslShader, WgslError> {
        let file = path.display().to_string();
        let source = std::fs::read_to_string(path).map_err(|e| WgslError::Interface {
            file: file.clone(),
            message: format!("cannot read the shader: {e}"),
        })?;
        Self::with_options(&file, &source, options)
    }

    /// Parses, validates and compiles `source` with `options`.
    pub fn with_options(
        file: &str,
        source: &str,
        options: &Options,
    ) -> Result<WgslShader, WgslError> {
        Self::build(file, source, options, naga::ShaderStage::Fragment)
    }

    /// Parses, validates and compiles the `@vertex` entry point of `source`
    /// ([`Options::entry_point`] names it where there are several): a shader that
    /// draws as a [`VertexShader`], one vertex per call, its `@builtin(vertex_index)`
    /// the vertex's index, its `@location` outputs the varyings in location order
    /// ([`WgslShader::vertex_outputs`]). Its bindings are set as a fragment shader's.
    pub fn vertex(file: &str, source: &str, options: &Options) -> Result<WgslShader, WgslError> {
        Self::build(file, source, options, naga::ShaderStage::Vertex)
    }

    fn build(
        file: &str,
        source: &str,
        options: &Options,
        stage: naga::ShaderStage,
    ) -> Result<WgslShader, WgslError> {
        let attr = match stage {
            naga::ShaderStage::Vertex => "@vertex",
            _ => "@fragment",
        };
        let (module, info) = front(file, source)?;
        let fragments: Vec<usize> = module
            .entry_points
            .iter()
            .enumerate()
            .filter(|(_, ep)| ep.stage == stage)
            .filter(|(_, ep)| options.entry_point.as_ref().is_none_or(|n| *n == ep.name))
            .map(|(i, _)| i)
            .collect();
        let index = match (&fragments[..], &options.entry_point) {
            ([i], _) => *i,
            ([], Some(n)) => {
                return Err(WgslError::Interface {
                    file: file.to_string(),
                    message: format!("no {attr} entry point named `{n}`"),
                })
            }
            ([], None) => {
                return Err(WgslError::Interface {
                    file: file.to_string(),
                    message: format!("no {attr} entry point"),
                })
            }
            (_, _) => {
                let names: Vec<&str> = fragments
                    .iter()
                    .map(|&i| module.entry_points[i].name.as_str())
                    .collect();
                return Err(WgslError::Interface {
                    file: file.to_string(),
                    message: format!(
                        "several {attr} entry points ({}): name one in Options::entry_point",
                        names.join(", ")
                    ),
                });
            }
        };
        let compiler = compile::Compiler::new(&module, &info, source, file, &options.overrides);
        let compiled = match stage {
            naga::ShaderStage::Vertex => compiler.vertex_entry(index)?,
            _ => compiler.entry(index)?,
        };
        let uniforms = compiled
            .uniforms
            .iter()
            .map(|u| vec![0u8; u.shape.byte_size() as usize])
            .collect();
        let resources = vec![None; compiled.resources.len()];
        let mut locations = vec![None; 32];
        for (l, v) in STANDARD_LOCATIONS {
            locations[l as usize] = Some(v);
        }
        Ok(WgslShader {
            program: Arc::new(Program {
                id: NEXT_PROGRAM.fetch_add(1, Ordering::Relaxed),
                file: file.to_string(),
                compiled,
                budget: options.iteration_budget,
                source: source.to_string(),
                entry: index,
                stage,
                overrides: options.overrides.clone(),
                traced: OnceLock::new(),
            }),
            uniforms,
            resources,
            locations,
            attributes: vec![None; 32],
            failed: AtomicBool::new(false),
            error: Mutex::new(None),
        })
    }

    /// The uniform buffers the entry point reads (those it does not read are not
    /// bound), in the order it first reads them.
    pub fn uniform_bindings(&self) -> Vec<UniformBinding> {
        self.program
            .compiled
            .uniforms
            .iter()
            .map(|u| UniformBinding {
                group: u.group,
                binding: u.binding,
                name: u.name.clone(),
                size: u.shape.byte_size(),
            })
            .collect()
    }

    /// The textures (`texture_2d<f32>`) and samplers the entry point reads, in the
    /// order it first reads them: `(group, binding, name, is_texture)`. Each must be
    /// bound ([`WgslShader::set_texture`], [`WgslShader::set_sampler`]) before a draw.
    pub fn resource_bindings(&self) -> Vec<(u32, u32, String, bool)> {
        self.program
            .compiled
            .resources
            .iter()
            .map(|r| (r.group, r.binding, r.name.clone(), r.texture))
            .collect()
    }

    fn resource_slot(&self, group: u32, binding: u32, texture: bool) -> Result<usize, WgslError> {
        let what = if texture { "texture" } else { "sampler" };
        self.program
            .compiled
            .resources
            .iter()
            .position(|r| r.group == group && r.binding == binding && r.texture == texture)
            .ok_or_else(|| WgslError::Interface {
                file: self.program.file.clone(),
                message: format!(
                    "the entry point reads no {what} at @group({group}) @binding({binding})"
                ),
            })
    }

    /// Binds a `texture_2d<f32>`: the library's texture, its mip chain included (a
    /// host decodes sRGB or linear as the data needs, [`quadraster::texture::ColorSpace`]).
    pub fn set_texture(
        &mut self,
        group: u32,
        binding: u32,
        texture: Arc<quadraster::texture::Texture>,
    ) -> Result<(), WgslError> {
        let i = self.resource_slot(group, binding, true)?;
        self.resources[i] = Some(machine::Resource::Texture(texture));
        Ok(())
    }

    /// Binds a `sampler`: the library's sampler state (filter, anisotropy, address
    /// modes), which `textureSample` and the rest sample through.
    pub fn set_sampler(
        &mut self,
        group: u32,
        binding: u32,
        sampler: quadraster::texture::Sampler,
    ) -> Result<(), WgslError> {
        let i = self.resource_slot(group, binding, false)?;
        self.resources[i] = Some(machine::Resource::Sampler(sampler));
        Ok(())
    }

    /// Makes `@location(location)` read the draw's varyings from index `varying` on
    /// (a location reads as many varyings as its type has components; varyings the
    /// draw does not have read as zero).
    pub fn map_location(&mut self, location: u32, varying: usize) -> Result<(), WgslError> {
        let slot =
            self.locations
                .get_mut(location as usize)
                .ok_or_else(|| WgslError::Interface {
                    file: self.program.file.clone(),
                    message: format!("@location({location}) is past the last location, 31"),
                })?;
        *slot = Some(varying);
        Ok(())
    }

    fn slot(&self, group: u32, binding: u32) -> Result<usize, WgslError> {
        self.program
            .compiled
            .uniforms
            .iter()
            .position(|u| u.group == group && u.binding == binding)
            .ok_or_else(|| WgslError::Interface {
                file: self.program.file.clone(),
                message: format!(
                    "the entry point reads no uniform at @group({group}) @binding({binding})"
                ),
            })
    }

    /// Sets a whole uniform buffer from bytes laid out by WGSL's rules (what a wgpu
    /// host would write with `queue.write_buffer`); at least the type's size.
    pub fn set_uniform_bytes(
        &mut self,
        group: u32,
        binding: u32,
        bytes: &[u8],
    ) -> Result<(), WgslError> {
        let i = self.slot(group, binding)?;
        let need = self.uniforms[i].len();
        if bytes.len() < need {
            return Err(WgslError::Interface {
                file: self.program.file.clone(),
                message: format!(
                    "uniform `{}` (@group({group}) @binding({binding})) needs {need} bytes, got {}",
                    self.program.compiled.uniforms[i].name,
                    bytes.len()
                ),
            });
        }
        self.uniforms[i].copy_from_slice(&bytes[..need]);
        Ok(())
    }

    /// The bytes of a uniform buffer as the shader reads them.
    pub fn uniform_bytes(&self, group: u32, binding: u32) -> Result<&[u8], WgslError> {
        Ok(&self.uniforms[self.slot(group, binding)?])
    }

    /// Sets the `f32` field at `path` of a uniform buffer: `""` for the whole
    /// variable, `"eye"`, `"lights[1].color"`; vectors and matrices (column-major)
    /// take all their components, at WGSL's offsets.
    pub fn set_f32(
        &mut self,
        group: u32,
        binding: u32,
        path: &str,
        v: &[f32],
    ) -> Result<(), WgslError> {
        let bits: Vec<u32> = v.iter().map(|x| x.to_bits()).collect();
        self.set_bits(group, binding, path, &bits, Kind::F32)
    }

    /// Sets the `u32` field at `path` (see [`WgslShader::set_f32`]).
    pub fn set_u32(
        &mut self,
        group: u32,
        binding: u32,
        path: &str,
        v: &[u32],
    ) -> Result<(), WgslError> {
        self.set_bits(group, binding, path, v, Kind::U32)
    }

    /// Sets the `i32` field at `path` (see [`WgslShader::set_f32`]).
    pub fn set_i32(
        &mut self,
        group: u32,
        binding: u32,
        path: &str,
        v: &[i32],
    ) -> Result<(), WgslError> {
        let bits: Vec<u32> = v.iter().map(|&x| x as u32).collect();
        self.set_bits(group, binding, path, &bits, Kind::I32)
    }

    /// The type of the field at `path` of a uniform buffer (`""` for the whole
    /// variable).
    pub fn uniform_type(
        &self,
        group: u32,
        binding: u32,
        path: &str,
    ) -> Result<UniformType, WgslError> {
        let i = self.slot(group, binding)?;
        Ok(UniformType::of(&self.field(i, path)?.1))
    }

    /// The byte offset and size of the field at `path` of a uniform buffer.
    pub fn uniform_field(
        &self,
        group: u32,
        binding: u32,
        path: &str,
    ) -> Result<(u32, u32), WgslError> {
        let i = self.slot(group, binding)?;
        let (off, s) = self.field(i, path)?;
        Ok((off, s.byte_size()))
    }

    fn field(&self, i: usize, path: &str) -> Result<(u32, Shape), WgslError> {
        let u = &self.program.compiled.uniforms[i];
        let bad = |why: String| WgslError::Interface {
            file: self.program.file.clone(),
            message: format!("uniform `{}`: field `{path}`: {why}", u.name),
        };
        let mut shape = u.shape.clone();
        let mut off = 0u32;
        let mut rest = path;
        while !rest.is_empty() {
            rest = rest.strip_prefix('.').unwrap_or(rest);
            if let Some(r) = rest.strip_prefix('[') {
                let end = r.find(']').ok_or_else(|| bad("an unclosed `[`".into()))?;
                let idx: u32 = r[..end]
                    .trim()
                    .parse()
                    .map_err(|_| bad("a bad index".into()))?;
                let (sub, _, boff) = match shape {
                    Shape::Array { .. } | Shape::Matrix { .. } | Shape::Vector(..) => shape
                        .element(idx)
                        .ok_or_else(|| bad(format!("index {idx} out of range")))?,
                    _ => return Err(bad("an index into a non-array".into())),
                };
                shape = sub;
                off += boff;
                rest = &r[end + 1..];
            } else {
                let end = rest.find(['.', '[']).unwrap_or(rest.len());
                let name = &rest[..end];
                let Shape::Struct { members, .. } = &shape else {
                    return Err(bad(format!("`{name}` of a non-struct")));
                };
                let (k, m) = members
                    .iter()
                    .enumerate()
                    .find(|(_, m)| m.name.as_deref() == Some(name))
                    .ok_or_else(|| bad(format!("no member `{name}`")))?;
                let (sub, _, boff) = shape.element(k as u32).expect("a member");
                let _ = m;
                shape = sub;
                off += boff;
                rest = &rest[end..];
            }
        }
        Ok((off, shape))
    }

    fn set_bits(
        &mut self,
        group: u32,
        binding: u32,
        path: &str,
        v: &[u32],
        kind: Kind,
    ) -> Result<(), WgslError> {
        let i = self.slot(group, binding)?;
        let (base, shape) = self.field(i, path)?;
        let mut kinds = Vec::new();
        shape.kinds(&mut kinds);
        let name = &self.program.compiled.uniforms[i].name;
        let bad = |why: String| WgslError::Interface {
            file: self.program.file.clone(),
            message: format!("uniform `{name}`: field `{path}`: {why}"),
        };
        if kinds.len() != v.len() {
            return Err(bad(format!(
                "has {} components, got {}",
                kinds.len(),
                v.len()
            )));
        }
        if let Some(k) = kinds.iter().find(|&&k| k != kind) {
            return Err(bad(format!("holds {k:?}, set as {kind:?}")));
        }
        let mut offs = Vec::new();
        shape.byte_offsets(base, &mut offs);
        let buf = &mut self.uniforms[i];
        for (o, x) in offs.iter().zip(v) {
            buf[*o as usize..*o as usize + 4].copy_from_slice(&x.to_le_bytes());
        }
        Ok(())
    }

    /// The first error a draw ran into (an iteration budget spent), clearing it. A
    /// draw with an error wrote wrong pixels: the quads after it write nothing.
    pub fn take_error(&self) -> Result<(), WgslError> {
        self.failed.store(false, Ordering::Relaxed);
        match self.error.lock().unwrap().take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    fn run(&self, q: &Quad) -> (V4, LaneMask) {
        let none = (
            V4::new(F4::ZERO, F4::ZERO, F4::ZERO, F4::ZERO),
            LaneMask::NONE,
        );
        if self.failed.load(Ordering::Relaxed) {
            return none;
        }
        if self.program.stage != naga::ShaderStage::Fragment {
            self.record(WgslError::Interface {
                file: self.program.file.clone(),
                message: "a vertex stage drawn as a fragment shader".into(),
            });
            return none;
        }
        if let Some(i) = self.resources.iter().position(Option::is_none) {
            let r = &self.program.compiled.resources[i];
            self.failed.store(true, Ordering::Relaxed);
            let mut e = self.error.lock().unwrap();
            if e.is_none() {
                *e = Some(WgslError::Interface {
                    file: self.program.file.clone(),
                    message: format!(
                        "{} `{}` (@group({}) @binding({})) is not bound",
                        if r.texture { "texture" } else { "sampler" },
                        r.name,
                        r.group,
                        r.binding
                    ),
                });
            }
            return none;
        }
        let p = &*self.program;
        let c = &p.compiled;
        let mut m = MACHINES
            .with_borrow_mut(|ms| {
                let i = ms.iter().position(|(id, _)| *id == p.id)?;
                Some(ms.swap_remove(i).1)
            })
            .unwrap_or_else(|| compile::machine(c, p.budget));
        let (color, kept) = self.execute(c, &mut m, q);
        let abort = m.abort;
        MACHINES.with_borrow_mut(|ms| {
            if ms.len() >= MACHINES_PER_THREAD {
                ms.remove(0);
            }
            ms.push((p.id, m));
        });
        if let Some(site) = abort {
            self.failed.store(true, Ordering::Relaxed);
            let mut e = self.error.lock().unwrap();
            if e.is_none() {
                *e = Some(WgslError::IterationBudget {
                    file: p.file.clone(),
                    at: c.loops[site as usize].clone(),
                    budget: p.budget,
                });
            }
            return none;
        }
        (color, kept)
    }

    /// Resets machine `m` for a run of `c` and initialises its private variables;
    /// returns the bindings the run reads.
    fn start(&self, c: &Compiled, m: &mut Machine) -> Env<'_> {
        let env = Env {
            uniforms: &self.uniforms,
            resources: &self.resources,
        };
        m.iters = 0;
        m.abort = None;
        m.killed = 0;
        m.brk = 0;
        m.cont = 0;
        for op in &c.private_init {
            op(m, &env);
        }
        env
    }

    /// Runs compiled program `c` (this shader's, or its trace compile) on `q`.
    fn execute(&self, c: &Compiled, m: &mut Machine, q: &Quad) -> (V4, LaneMask) {
        let env = self.start(c, m);
        self.inputs(m, q);
        for op in &c.entry.locals_init {
            op(m, &env);
        }
        run_block(&c.entry.body, m, &env, 0xF);
        let o = c.output as usize;
        let lane = |k: usize| F4(m.r[o + k].map(f32::from_bits));
        let color = V4::new(lane(0), lane(1), lane(2), lane(3));
        (color, LaneMask(!m.killed & 0xF))
    }

    /// Runs the shader on one quad recording every named value: each named `let`
    /// (naga's named expressions, call results and constants included) where it is
    /// computed, and each named `var` after every store to it (and its initialiser),
    /// with the four lanes' values, the lanes that ran it and the helper lanes.
    /// Rows are in source order, repeats (loops) in execution order. The trace runs
    /// a second compile of the shader, with trace nodes, made at the first call:
    /// drawing never runs one.
    pub fn trace_quad(&self, q: &Quad) -> Result<ShaderTrace, WgslError> {
        let p = &*self.program;
        if p.stage != naga::ShaderStage::Fragment {
            return Err(WgslError::Interface {
                file: p.file.clone(),
                message: "a vertex stage has no quad to trace".into(),
            });
        }
        let c = p
            .traced
            .get_or_init(|| {
                let (module, info) = front(&p.file, &p.source)?;
                let mut compiler =
                    compile::Compiler::new(&module, &info, &p.source, &p.file, &p.overrides);
                compiler.trace = true;
                compiler.entry(p.entry)
            })
            .as_ref()
            .map_err(Clone::clone)?;
        if let Some(i) = self.resources.iter().position(Option::is_none) {
            let r = &c.resources[i];
            return Err(WgslError::Interface {
                file: p.file.clone(),
                message: format!(
                    "{} `{}` (@group({}) @binding({})) is not bound",
                    if r.texture { "texture" } else { "sampler" },
                    r.name,
                    r.group,
                    r.binding
                ),
            });
        }
        let mut m = compile::machine(c, p.budget);
        self.execute(c, &mut m, q);
        if let Some(site) = m.abort {
            return Err(WgslError::IterationBudget {
                file: p.file.clone(),
                at: c.loops[site as usize].clone(),
                budget: p.budget,
            });
        }
        let not_live = !q.live.0 & 0xF;
        let mask = |b: u8| std::array::from_fn(|l| b >> l & 1 != 0);
        let mut rows: Vec<(u32, usize, TraceRow)> = m
            .trace
            .iter()
            .enumerate()
            .map(|(seq, ev)| {
                let site = &c.trace_sites[ev.site as usize];
                let lanes = std::array::from_fn(|l| {
                    ev.regs
                        .iter()
                        .zip(&site.kinds)
                        .map(|(r, k)| match k {
                            Kind::F32 => f32::from_bits(r[l]) as f64,
                            Kind::I32 => r[l] as i32 as f64,
                            Kind::U32 => r[l] as f64,
                            Kind::Bool => (r[l] != 0) as u32 as f64,
                        })
                        .collect()
                });
                let row = TraceRow {
                    name: site.name.clone(),
                    kind: site.kind,
                    line: site.line,
                    ty: site.ty.clone(),
                    active: mask(ev.active),
                    helper: mask(not_live | ev.killed),
                    lanes,
                };
                (site.offset, seq, row)
            })
            .collect();
        rows.sort_by_key(|(offset, seq, _)| (*offset, *seq));
        Ok(ShaderTrace {
            rows: rows.into_iter().map(|(_, _, r)| r).collect(),
            truncated: m.trace_truncated,
        })
    }

    fn inputs(&self, m: &mut Machine, q: &Quad) {
        for input in &self.program.compiled.inputs {
            match *input {
                Input::Location {
                    at,
                    location,
                    len,
                    interpolation,
                } => {
                    let base = self.locations.get(location as usize).copied().flatten();
                    for k in 0..len as usize {
                        let v = match base {
                            Some(b) if b + k < q.varyings[0].len() => match interpolation {
                                Interp::Perspective => q.varying(b + k),
                                Interp::Linear => q.varying_linear(b + k),
                                Interp::Flat => F4::splat(q.varyings[0][b + k]),
                            },
                            _ => F4::ZERO,
                        };
                        m.r[at as usize + k] = v.0.map(f32::to_bits);
                    }
                }
                Input::Position { at } => {
                    let fc = q.frag_coord();
                    let at = at as usize;
                    m.r[at] = fc.x.0.map(f32::to_bits);
                    m.r[at + 1] = fc.y.0.map(f32::to_bits);
                    m.r[at + 2] = q.depth.0.map(f32::to_bits);
                    m.r[at + 3] = q.inv_w.0.map(f32::to_bits);
                }
                Input::FrontFacing { at } => m.r[at as usize] = [q.front_facing as u32; 4],
                Input::PrimitiveIndex { at } => m.r[at as usize] = [q.primitive_id; 4],
                Input::Barycentric { at, perspective } => {
                    let bary = if perspective { q.bary } else { q.bary_linear };
                    for (k, v) in bary.iter().enumerate() {
                        m.r[at as usize + k] = v.0.map(f32::to_bits);
                    }
                }
                // A fragment compile has no vertex inputs.
                Input::VertexIndex { .. } | Input::InstanceIndex { .. } => {}
            }
        }
    }
}

impl WgslShader {
    /// Keeps the first error of a draw and stops the draw's later runs.
    fn record(&self, e: WgslError) {
        self.failed.store(true, Ordering::Relaxed);
        let mut slot = self.error.lock().unwrap();
        if slot.is_none() {
            *slot = Some(e);
        }
    }

    /// A vertex stage's `@location` outputs in location order, as
    /// `(location, first varying index, components)`: the varyings a
    /// [`VertexShader`] draw hands the fragment stage (map them with
    /// [`WgslShader::map_location`]). Empty for a fragment stage.
    pub fn vertex_outputs(&self) -> Vec<(u32, usize, u32)> {
        let mut first = 0;
        self.program
            .compiled
            .vertex_outputs
            .iter()
            .map(|o| {
                let v = (o.location, first, o.len);
                first += o.len as usize;
                v
            })
            .collect()
    }

    /// Sets a vertex stage's `@location(location)` attribute: `data` holds its
    /// components (as `f32`) for every vertex in turn; a vertex past the end reads
    /// zeros.
    pub fn set_attribute(&mut self, location: u32, data: Vec<f32>) -> Result<(), WgslError> {
        let slot =
            self.attributes
                .get_mut(location as usize)
                .ok_or_else(|| WgslError::Interface {
                    file: self.program.file.clone(),
                    message: format!("@location({location}) is past the last location, 31"),
                })?;
        *slot = Some(Arc::new(data));
        Ok(())
    }

    /// Runs the vertex stage for vertex `index` in lane 0: its position, and its
    /// varyings into `out` (zeros after an error, which [`WgslShader::take_error`]
    /// reports).
    fn run_vertex(&self, index: u32, out: &mut [f32]) -> [f32; 4] {
        out.fill(0.0);
        if self.failed.load(Ordering::Relaxed) {
            return [0.0; 4];
        }
        let p = &*self.program;
        let c = &p.compiled;
        if p.stage != naga::ShaderStage::Vertex {
            self.record(WgslError::Interface {
                file: p.file.clone(),
                message: "a fragment stage drawn as a vertex shader".into(),
            });
            return [0.0; 4];
        }
        if let Some(i) = self.resources.iter().position(Option::is_none) {
            let r = &c.resources[i];
            self.record(WgslError::Interface {
                file: p.file.clone(),
                message: format!(
                    "{} `{}` (@group({}) @binding({})) is not bound",
                    if r.texture { "texture" } else { "sampler" },
                    r.name,
                    r.group,
                    r.binding
                ),
            });
            return [0.0; 4];
        }
        let mut m = MACHINES
            .with_borrow_mut(|ms| {
                let i = ms.iter().position(|(id, _)| *id == p.id)?;
                Some(ms.swap_remove(i).1)
            })
            .unwrap_or_else(|| compile::machine(c, p.budget));
        let env = self.start(c, &mut m);
        for input in &c.inputs {
            match *input {
                Input::VertexIndex { at } => m.r[at as usize] = [index; 4],
                Input::InstanceIndex { at } => m.r[at as usize] = [0; 4],
                Input::Location {
                    at, location, len, ..
                } => {
                    let data = self.attributes[location as usize].as_deref();
                    for k in 0..len as usize {
                        let i = index as usize * len as usize + k;
                        let v = data.and_then(|d| d.get(i)).copied().unwrap_or(0.0);
                        m.r[at as usize + k] = [v.to_bits(); 4];
                    }
                }
                // A vertex compile has no fragment inputs.
                _ => {}
            }
        }
        for op in &c.entry.locals_init {
            op(&mut m, &env);
        }
        run_block(&c.entry.body, &mut m, &env, 0x1);
        let o = c.output as usize;
        let position = std::array::from_fn(|k| f32::from_bits(m.r[o + k][0]));
        let mut n = 0;
        for vo in &c.vertex_outputs {
            for k in 0..vo.len as usize {
                if let Some(slot) = out.get_mut(n) {
                    *slot = f32::from_bits(m.r[vo.at as usize + k][0]);
                }
                n += 1;
            }
        }
        let abort = m.abort;
        MACHINES.with_borrow_mut(|ms| {
            if ms.len() >= MACHINES_PER_THREAD {
                ms.remove(0);
            }
            ms.push((p.id, m));
        });
        if let Some(site) = abort {
            self.record(WgslError::IterationBudget {
                file: p.file.clone(),
                at: c.loops[site as usize].clone(),
                budget: p.budget,
            });
            out.fill(0.0);
            return [0.0; 4];
        }
        position
    }
}

/// A vertex stage ([`WgslShader::vertex`]) draws as the library's vertex shader.
impl VertexShader for WgslShader {
    fn varying_count(&self) -> usize {
        self.program
            .compiled
            .vertex_outputs
            .iter()
            .map(|o| o.len as usize)
            .sum()
    }
    fn shade_vertex(&self, index: u32, varyings: &mut [f32]) -> glam::Vec4 {
        glam::Vec4::from_array(self.run_vertex(index, varyings))
    }
}

impl FragmentShader for WgslShader {
    fn shade(&self, quad: &Quad) -> V4 {
        self.run(quad).0
    }
    fn shade_kept(&self, quad: &Quad) -> (V4, LaneMask) {
        self.run(quad)
    }
    fn shade_pair_kept(&self, a: &Quad, b: &Quad) -> [(V4, LaneMask); 2] {
        [self.run(a), self.run(b)]
    }
}

/// A borrowed shader draws too, so a host keeps it (and its errors) after the draw.
impl FragmentShader for &WgslShader {
    fn shade(&self, quad: &Quad) -> V4 {
        (**self).shade(quad)
    }
    fn shade_kept(&self, quad: &Quad) -> (V4, LaneMask) {
        (**self).shade_kept(quad)
    }
    fn shade_pair_kept(&self, a: &Quad, b: &Quad) -> [(V4, LaneMask); 2] {
        (**self).shade_pair_kept(a, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tracing costs a draw nothing: the drawing compile has no trace node, and a
    /// drawn quad's machine records nothing, before and after a trace.
    #[test]
    fn the_drawing_compile_has_no_trace_nodes() {
        let src = "@fragment
fn main(@location(0) x: f32) -> @location(0) vec4<f32> {
    let a = x * 2.0;
    var b = a;
    b += 1.0;
    return vec4<f32>(a, b, 0.0, 1.0);
}";
        let s = WgslShader::new("t.wgsl", src).unwrap();
        assert!(s.program.compiled.trace_sites.is_empty());
        let v = [0.5f32];
        let q = Quad {
            x: 0,
            y: 0,
            live: LaneMask::ALL,
            coverage: LaneMask::ALL,
            bary_linear: [F4::ONE, F4::ZERO, F4::ZERO],
            bary: [F4::ONE, F4::ZERO, F4::ZERO],
            depth: F4::ZERO,
            inv_w: F4::ONE,
            front_facing: true,
            primitive_id: 0,
            varyings: [&v, &v, &v],
        };
        let id = s.program.id;
        let recorded = || {
            MACHINES.with_borrow(|ms| {
                let (_, m) = ms.iter().find(|(i, _)| *i == id).expect("a machine");
                m.trace.len()
            })
        };
        let before = s.shade(&q);
        assert_eq!(recorded(), 0);
        let t = s.trace_quad(&q).unwrap();
        let names: Vec<&str> = t.rows.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(names, ["x", "a", "b", "b"]);
        assert_eq!(t.rows[3].lanes[0], [2.0]);
        assert_eq!(s.shade(&q).x.0, before.x.0);
        assert_eq!(recorded(), 0);
        assert!(s.program.traced.get().is_some_and(|c| c.is_ok()));
    }
}
