//! Glints: procedural specular microdetails (snow, sand, glitter, brushed metal) whose
//! sparkles live in texture space and are counted over the pixel's real footprint, the
//! uv parallelogram spanned by the quad's `ddx`/`ddy` of uv.
//!
//! [`random`] holds the deterministic integer hashing and the distributions every
//! method draws from, so goldens stay bit-identical on every machine.

pub mod binomial;
pub mod deliot_belcour23;
pub mod filtered;
pub mod footprint;
pub mod random;
pub mod zirr_kaplanyan16;

use crate::quad::{F4, V2, V3};

/// What every glint method reads, per material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlintParams {
    /// Microdetails per unit of uv area.
    pub density: f32,
    /// Roughness (alpha) of one microdetail's own lobe, `D_l`.
    pub micro_roughness: f32,
    /// Roughness (alpha) of the distribution seen from afar, `D_g`.
    pub roughness: f32,
    /// Anisotropic global roughness along the tangent and bitangent (brushed metal);
    /// `None` is isotropic `roughness`.
    pub anisotropic_roughness: Option<[f32; 2]>,
    /// Half-angle (radians) of the search cone around the half vector.
    pub search_cone: f32,
    /// Spread of microdetail sizes (1 = all alike).
    pub size_variation: f32,
    /// Largest ratio of a cell's contribution to its expected value.
    pub dynamic_range: f32,
    /// Seed of the material, so two materials sparkle differently.
    pub seed: u32,
}

/// One quad's footprint and half vector, in the tangent frame.
#[derive(Clone, Copy, Debug)]
pub struct GlintInput {
    /// Texture coordinates of the four lanes.
    pub uv: V2,
    /// `ddx_fine(uv)` and `ddy_fine(uv)`: the pixel footprint's parallelogram.
    pub duv_dx: V2,
    pub duv_dy: V2,
    /// Unit half vector in the tangent frame (z along the normal).
    pub h: V3,
}

/// What a glint method returns: the NDF value that replaces `D(h)` in Cook-Torrance,
/// and what the debug views show.
#[derive(Clone, Copy, Debug, Default)]
pub struct GlintOutput {
    /// The stochastic NDF value per lane.
    pub d: F4,
    /// Cells evaluated per lane.
    pub cells: [u32; 4],
    /// The (fractional) grid level chosen per lane.
    pub level: F4,
}

/// A glint method: a discrete, footprint-aware replacement for the smooth NDF.
pub trait GlintNdf: Sync {
    fn evaluate(&self, params: &GlintParams, input: &GlintInput) -> GlintOutput;

    /// [`GlintNdf::evaluate`] with the smooth `D_g(h)` of each lane given, in place of
    /// the one of `params`' roughness: the draws are made so that their expectation is
    /// `smooth` (NDF filtering, [`filtered`]). Everything else (cells, seeds, bins)
    /// is as in `evaluate`.
    fn evaluate_with_smooth(
        &self,
        params: &GlintParams,
        input: &GlintInput,
        smooth: F4,
    ) -> GlintOutput;
}

/// Which glint method a material uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum GlintMethod {
    /// Zirr & Kaplanyan 2016 ([`zirr_kaplanyan16::ZirrKaplanyan16`]).
    #[default]
    ZirrKaplanyan16,
    /// Deliot & Belcour 2023 ([`deliot_belcour23::DeliotBelcour23`]): 12 cell
    /// evaluations a pixel on grids fitted to the footprint ellipse.
    DeliotBelcour23,
}

impl GlintMethod {
    /// The scene-file name.
    pub fn name(self) -> &'static str {
        match self {
            GlintMethod::ZirrKaplanyan16 => "zirr-kaplanyan16",
            GlintMethod::DeliotBelcour23 => "deliot-belcour23",
        }
    }

    /// The method's implementation.
    pub fn ndf(self) -> &'static dyn GlintNdf {
        match self {
            GlintMethod::ZirrKaplanyan16 => &zirr_kaplanyan16::ZirrKaplanyan16,
            GlintMethod::DeliotBelcour23 => &deliot_belcour23::DeliotBelcour23,
        }
    }
}

/// A material's glints: the method and its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlintMaterial {
    pub method: GlintMethod,
    pub params: GlintParams,
}

impl GlintMaterial {
    /// Evaluates the material's glint NDF.
    pub fn evaluate(&self, input: &GlintInput) -> GlintOutput {
        self.method.ndf().evaluate(&self.params, input)
    }
}
