//! Materials with their own fragment shader (`shader = "file.wgsl"` in a scene).
//!
//! The library runs no shading language: a host registers a [`ShaderFactory`] when it
//! prepares a scene ([`super::PreparedScene::with_shaders`],
//! [`crate::render::Renderer::with_shaders`]), and the factory compiles each such
//! material's file into a [`CustomShader`], once. Before each frame's draws the
//! prepared scene hands every custom shader the frame's camera and lights
//! ([`FrameBindings`]); the colour views and the inspector draw it in place of the
//! standard shader. `quadraster-wgsl`'s `SceneShaders` is the factory for WGSL
//! (binding layout in `docs/wgsl.md`); the `quadraster` command registers it.

use glam::{Mat4, Vec3};

use crate::error::Error;
use crate::quad::{FragmentShader, LaneMask, Quad};
use crate::scene::Scene;
use crate::shading::standard::{ShaderLight, StandardDraw};
use crate::wide::V4;

/// What a material's own shader reads of the frame being drawn.
#[derive(Clone, Copy, Debug)]
pub struct FrameBindings<'a> {
    /// The camera's position (world space).
    pub eye: Vec3,
    /// The view-projection matrix of the draws, jitter included (world to clip space).
    pub view_proj: Mat4,
    /// The scene's ambient light (linear RGB).
    pub ambient: Vec3,
    /// The scene's lights, colour times intensity.
    pub lights: &'a [ShaderLight],
    /// The image size in pixels.
    pub size: (u32, u32),
    /// The factor on every derivative the standard shader uses
    /// ([`crate::render::FrameOptions::footprint_scale`]); a custom shader that filters
    /// over its pixel footprint multiplies its `fwidth` by it.
    pub footprint_scale: f32,
}

/// A material's compiled shader: a [`FragmentShader`] the prepared scene binds to each
/// frame before drawing it.
pub trait CustomShader: FragmentShader + Send {
    /// Binds the frame's camera and lights, before the frame's draws.
    fn set_frame(&mut self, frame: &FrameBindings<'_>);

    /// After a frame's draws: an error the shader ran into while drawing (the frame's
    /// pixels are then wrong), clearing it. The default has none.
    fn take_error(&self) -> Result<(), Error> {
        Ok(())
    }

    /// The shader's named values on `quad`, lane by lane, for the inspector; the
    /// default (a shader that cannot trace) has none.
    fn trace(&self, _quad: &Quad) -> Option<ShaderTrace> {
        None
    }
}

/// A custom shader's run on one quad: every named value it computed, per lane
/// ([`CustomShader::trace`]).
#[derive(Clone, Debug, serde::Serialize)]
pub struct ShaderTrace {
    /// In source order; a value computed several times (in a loop, or a `var` stored
    /// to again) has a row per time, in execution order.
    pub rows: Vec<TraceRow>,
    /// The rows stopped at a limit: the shader computed more.
    pub truncated: bool,
}

/// One named value of a [`ShaderTrace`] at one point of the run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TraceRow {
    /// The name in the source.
    pub name: String,
    /// `"let"` (or `"const"`), `"arg"` (a function's argument, as the call starts),
    /// or `"var"`: a `var`'s row is its value after a store (or its initialiser).
    pub kind: &'static str,
    /// The source line (1-based; 0 where the shader gives none).
    pub line: u32,
    /// The type, in the shader language's spelling.
    pub ty: String,
    /// The lanes that ran it (the execution mask there), in quad order.
    pub active: [bool; 4],
    /// The lanes that were helpers there: not live in the draw, or discarded so far.
    pub helper: [bool; 4],
    /// Each lane's components (bools as 0 and 1; in JSON, a non-finite float is null).
    pub lanes: [Vec<f64>; 4],
}

/// Builds the shader of a scene material that names a shader file
/// ([`crate::scene::Material::shader`]).
pub trait ShaderFactory: Sync {
    /// Compiles `scene.materials[material]`'s shader file with its uniform values.
    /// Errors name the shader file and line, or the scene file, line and uniform
    /// ([`crate::scene::MaterialShader::uniform_error`]).
    fn build(&self, scene: &Scene, material: usize) -> Result<Box<dyn CustomShader>, Error>;
}

/// A material's fragment shader in a colour draw: the standard shader, or the
/// material's own.
// Built once a draw and read by reference: boxing would only add an allocation.
#[allow(clippy::large_enum_variant)]
pub enum MaterialShading<'a> {
    /// The standard shader of the material's parameters, prepared for the draw.
    Standard(StandardDraw<'a>),
    /// The material's own shader.
    Custom(&'a dyn CustomShader),
}

impl FragmentShader for MaterialShading<'_> {
    #[inline]
    fn shade(&self, quad: &Quad) -> V4 {
        match self {
            MaterialShading::Standard(s) => s.shade(quad),
            MaterialShading::Custom(s) => s.shade(quad),
        }
    }
    #[inline]
    fn shade_pair(&self, a: &Quad, b: &Quad) -> [V4; 2] {
        match self {
            MaterialShading::Standard(s) => s.shade_pair(a, b),
            MaterialShading::Custom(s) => s.shade_pair(a, b),
        }
    }
    #[inline]
    fn shade_kept(&self, quad: &Quad) -> (V4, LaneMask) {
        match self {
            MaterialShading::Standard(s) => s.shade_kept(quad),
            MaterialShading::Custom(s) => s.shade_kept(quad),
        }
    }
    #[inline]
    fn shade_pair_kept(&self, a: &Quad, b: &Quad) -> [(V4, LaneMask); 2] {
        match self {
            MaterialShading::Standard(s) => s.shade_pair_kept(a, b),
            MaterialShading::Custom(s) => s.shade_pair_kept(a, b),
        }
    }
}
