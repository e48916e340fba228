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

#[cfg(target_arch = "x86_64")]
use crate::wide::F8;
use crate::wide::{LaneMask, F4, V2, V3};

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
pub struct GlintInput<L = F4> {
    /// Texture coordinates of the four lanes.
    pub uv: V2<L>,
    /// `ddx_fine(uv)` and `ddy_fine(uv)`: the pixel footprint's parallelogram.
    pub duv_dx: V2<L>,
    /// `ddy_fine(uv)`.
    pub duv_dy: V2<L>,
    /// Unit half vector in the tangent frame (z along the normal).
    pub h: V3<L>,
    /// `dot(l, h)` of the light and the half vector, for the published Zirr &
    /// Kaplanyan 2016 search-area push (`None`: taken as 1; the other methods ignore
    /// it).
    pub l_dot_h: Option<L>,
}

#[cfg(target_arch = "x86_64")]
impl GlintInput<F8> {
    /// The first and the second quad's inputs.
    #[inline(always)]
    pub(crate) fn split(&self) -> (GlintInput, GlintInput) {
        let (uv, dx, dy, h) = (
            self.uv.split(),
            self.duv_dx.split(),
            self.duv_dy.split(),
            self.h.split(),
        );
        let ldh = self.l_dot_h.map(|x| x.split());
        (
            GlintInput {
                uv: uv.0,
                duv_dx: dx.0,
                duv_dy: dy.0,
                h: h.0,
                l_dot_h: ldh.map(|x| x.0),
            },
            GlintInput {
                uv: uv.1,
                duv_dx: dx.1,
                duv_dy: dy.1,
                h: h.1,
                l_dot_h: ldh.map(|x| x.1),
            },
        )
    }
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
    /// The four lanes with the material's own smooth `D_g`: [`GlintNdf::evaluate_lanes`]
    /// on every lane, unless a method has a faster whole-quad form.
    fn evaluate(&self, params: &GlintParams, input: &GlintInput) -> GlintOutput {
        self.evaluate_lanes(params, input, None, LaneMask::ALL)
    }

    /// [`GlintNdf::evaluate`] with the smooth `D_g(h)` of each lane given, in place of
    /// the one of `params`' roughness: the draws are made so that their expectation is
    /// `smooth` (NDF filtering, [`filtered`]). Everything else (cells, seeds, bins)
    /// is as in `evaluate`.
    fn evaluate_with_smooth(
        &self,
        params: &GlintParams,
        input: &GlintInput,
        smooth: F4,
    ) -> GlintOutput {
        self.evaluate_lanes(params, input, Some(smooth), LaneMask::ALL)
    }

    /// [`GlintNdf::evaluate`] (`smooth: None`) or [`GlintNdf::evaluate_with_smooth`]
    /// on the `lanes` only; the others return `D = 0`, no cells, level 0. Each lane's
    /// result is its own (no lane reads another's), so a lane evaluated here has the
    /// bits it has in a full evaluation: the standard shader skips helper lanes,
    /// whose colour is never written and never differentiated.
    fn evaluate_lanes(
        &self,
        params: &GlintParams,
        input: &GlintInput,
        smooth: Option<F4>,
        lanes: LaneMask,
    ) -> GlintOutput;
}

/// Which glint method a material uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum GlintMethod {
    /// Zirr & Kaplanyan 2016 as NVIDIA's example code computes it
    /// ([`zirr_kaplanyan16::ZirrKaplanyan16`]).
    #[default]
    ZirrKaplanyan16,
    /// Zirr & Kaplanyan 2016 with the changes for temporal stability and the binomial
    /// footprint ([`zirr_kaplanyan16::ZirrKaplanyan16Stable`]).
    ZirrKaplanyan16Stable,
    /// Deliot & Belcour 2023 ([`deliot_belcour23::DeliotBelcour23`]): 12 cell
    /// evaluations a pixel on grids fitted to the footprint ellipse.
    DeliotBelcour23,
    /// Deliot & Belcour 2023 with exact binomial moments, floor levels, a fixed angle
    /// resolution and the count over the lattice cell's area
    /// ([`deliot_belcour23::DeliotBelcour23Stable`]).
    DeliotBelcour23Stable,
}

impl GlintMethod {
    /// Every method and variant, in the order the CLI, `serve` and the tables list
    /// them.
    pub const ALL: [GlintMethod; 4] = [
        GlintMethod::ZirrKaplanyan16,
        GlintMethod::ZirrKaplanyan16Stable,
        GlintMethod::DeliotBelcour23,
        GlintMethod::DeliotBelcour23Stable,
    ];

    /// Whether the method is Zirr & Kaplanyan 2016, as published or a variant (one
    /// count per cell, for the debug views).
    pub fn is_zirr_kaplanyan16(self) -> bool {
        matches!(
            self,
            GlintMethod::ZirrKaplanyan16 | GlintMethod::ZirrKaplanyan16Stable
        )
    }

    /// The scene-file name.
    pub fn name(self) -> &'static str {
        match self {
            GlintMethod::ZirrKaplanyan16 => "zirr-kaplanyan16",
            GlintMethod::ZirrKaplanyan16Stable => "zirr-kaplanyan16-stable",
            GlintMethod::DeliotBelcour23 => "deliot-belcour23",
            GlintMethod::DeliotBelcour23Stable => "deliot-belcour23-stable",
        }
    }

    /// The method's implementation.
    pub fn ndf(self) -> &'static dyn GlintNdf {
        match self {
            GlintMethod::ZirrKaplanyan16 => &zirr_kaplanyan16::ZirrKaplanyan16,
            GlintMethod::ZirrKaplanyan16Stable => &zirr_kaplanyan16::ZirrKaplanyan16Stable,
            GlintMethod::DeliotBelcour23 => &deliot_belcour23::DeliotBelcour23,
            GlintMethod::DeliotBelcour23Stable => &deliot_belcour23::DeliotBelcour23Stable,
        }
    }
}

impl crate::name::Named for GlintMethod {
    const WHAT: &'static str = "glint method";
    const NAMES: &'static [(&'static str, GlintMethod)] = &[
        ("zirr-kaplanyan16", GlintMethod::ZirrKaplanyan16),
        (
            "zirr-kaplanyan16-stable",
            GlintMethod::ZirrKaplanyan16Stable,
        ),
        ("deliot-belcour23", GlintMethod::DeliotBelcour23),
        (
            "deliot-belcour23-stable",
            GlintMethod::DeliotBelcour23Stable,
        ),
    ];
}
crate::name::from_str_by_name!(GlintMethod);

/// A material's glints: the method and its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlintMaterial {
    /// Which method evaluates the glint NDF.
    pub method: GlintMethod,
    /// Density, roughness and the other parameters of the method.
    pub params: GlintParams,
    /// Cells elongated along the grooves of an anisotropic material (opt-in, off in
    /// every preset): see [`GlintMaterial::cell_aspect`].
    pub elongated_cells: bool,
}

impl GlintMaterial {
    /// The material's method and parameters, cells square.
    pub fn new(method: GlintMethod, params: GlintParams) -> GlintMaterial {
        GlintMaterial {
            method,
            params,
            elongated_cells: false,
        }
    }

    /// Evaluates the material's glint NDF.
    pub fn evaluate(&self, input: &GlintInput) -> GlintOutput {
        match self.cell_space(input) {
            None => self.method.ndf().evaluate(&self.params, input),
            Some((params, input)) => self.method.ndf().evaluate(&params, &input),
        }
    }

    /// [`GlintMaterial::evaluate`] (`smooth: None`) or, with the smooth `D_g` of each
    /// lane given, [`GlintMaterial::evaluate_filtered`]'s draws, on `lanes` only
    /// ([`GlintNdf::evaluate_lanes`]).
    pub fn evaluate_lanes(
        &self,
        input: &GlintInput,
        smooth: Option<F4>,
        lanes: LaneMask,
    ) -> GlintOutput {
        let method = self.method.ndf();
        match self.cell_space(input) {
            None => method.evaluate_lanes(&self.params, input, smooth, lanes),
            Some((params, input)) => method.evaluate_lanes(&params, &input, smooth, lanes),
        }
    }

    /// With [`GlintMaterial::elongated_cells`] on an anisotropic material, the uv
    /// axis the grooves run along (0: u, the tangent; 1: v) and the cells' aspect
    /// ratio, `max(alpha_t, alpha_b) / min(alpha_t, alpha_b)`: brushed metal's normals
    /// spread across the grooves (the larger alpha), so a groove, one microdetail, is
    /// long along the other axis. `None` where the cells stay square.
    pub fn cell_aspect(&self) -> Option<(usize, f32)> {
        let [at, ab] = self.params.anisotropic_roughness?;
        if !(self.elongated_cells && at > 0.0 && ab > 0.0) || at == ab {
            return None;
        }
        let (axis, ratio) = if at < ab { (0, ab / at) } else { (1, at / ab) };
        (ratio.is_finite() && ratio > 1.0).then_some((axis, ratio.min(1e4)))
    }

    /// The method's input and parameters in cell space, where elongated cells are
    /// square: uv divided by the aspect `a` along the groove axis, the density times
    /// `a` (a unit of cell-space area is `a` units of uv area, so a cell holds the
    /// microdetails of its uv area). The derivatives are *not* divided: the method
    /// sizes its cells by the footprint as without elongation, so across the grooves a cell is
    /// footprint-sized and along them `a` times longer, and a sparkle is a streak that
    /// neighbouring pixels along the groove share. (Dividing them too would make the
    /// footprint `a` times thinner in cell space and the method would pick `a` times
    /// finer cells, leaving the streak footprint-long.) The smooth `D_g` and the half
    /// vector do not change, so neither does the expectation.
    pub fn cell_space(&self, input: &GlintInput) -> Option<(GlintParams, GlintInput)> {
        let (axis, a) = self.cell_aspect()?;
        let k = F4::splat(1.0 / a);
        let scale = |v: V2| {
            if axis == 0 {
                V2::new(v.x * k, v.y)
            } else {
                V2::new(v.x, v.y * k)
            }
        };
        let params = GlintParams {
            density: self.params.density * a,
            ..self.params
        };
        let input = GlintInput {
            uv: scale(input.uv),
            ..*input
        };
        Some((params, input))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::name::Named;

    #[test]
    fn every_method_is_named_once_and_parses_by_its_name() {
        assert_eq!(GlintMethod::NAMES.len(), GlintMethod::ALL.len());
        for m in GlintMethod::ALL {
            assert_eq!(m.name().parse::<GlintMethod>(), Ok(m));
        }
        let e = "zk16".parse::<GlintMethod>().unwrap_err().to_string();
        assert!(e.contains("deliot-belcour23-stable"), "{e}");
    }
}
