//! Surface materials: a metallic-roughness model with GGX width `alpha`.
//!
//! Roughness is stored as the microfacet `alpha` the BRDF consumes, never as
//! "perceptual" roughness, so no shader has to guess which one it got; the
//! scene file may give either and `file.rs` squares the perceptual one. OBJ
//! MTL materials are imported here (`from_mtl`) with the usual Blinn-Phong to
//! microfacet mapping.

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};
use serde::Deserialize;

use crate::shading::brdf::Ndf;
use crate::shading::glints::GlintMaterial;
use crate::shading::normal_map::NormalMapFiltering;
use crate::shading::specular_aa::SpecularAa;

/// How the base colour texture is filtered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TextureFilter {
    /// Nearest texel of the nearest mip level.
    Nearest,
    /// Bilinear within the nearest mip level.
    Bilinear,
    /// Bilinear in the two nearest mip levels, blended.
    #[default]
    Trilinear,
}

/// A material, as the renderer consumes it.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// Name used by scene objects (`material = "..."`).
    pub name: String,
    /// Linear RGB base colour (albedo for dielectrics, F0 for metals);
    /// multiplies the texture when there is one.
    pub base_color: Vec3,
    /// sRGB texture, as a path absolute or relative to the working directory.
    pub base_color_texture: Option<PathBuf>,
    /// Texture filter.
    pub texture_filter: TextureFilter,
    /// Maximum anisotropy, 1..=16 (1 = isotropic).
    pub max_anisotropy: u32,
    /// Texture coordinates are multiplied by this.
    pub uv_scale: Vec2,
    /// Microfacet `alpha` (GGX or Beckmann width), 0..=1. With
    /// `anisotropic_roughness`, the geometric mean `sqrt(alpha_t alpha_b)`.
    pub roughness: f32,
    /// `(alpha_t, alpha_b)` along the tangent and bitangent, each 0..=1; when set the
    /// shader uses it instead of `roughness`.
    pub anisotropic_roughness: Option<Vec2>,
    /// The microfacet distribution (GGX by default).
    pub ndf: Ndf,
    /// Specular antialiasing (none by default).
    pub specular_aa: SpecularAa,
    /// Glints: the material's `D(h)` is the glint method's (none by default).
    pub glints: Option<GlintMaterial>,
    /// Tangent-space normal map (`RGB = n * 0.5 + 0.5`, linear), as a path absolute or
    /// relative to the working directory. Meshes with such a material get tangents.
    pub normal_map: Option<PathBuf>,
    /// Slope scale of the normal map, >= 0 (1 by default).
    pub normal_map_strength: f32,
    /// How the normal map's mip-filtered variance widens the roughness: Toksvig (the
    /// default), vMF, LEAN, CLEAN or none.
    pub normal_map_filtering: NormalMapFiltering,
    /// Metalness, 0..=1.
    pub metallic: f32,
    /// F0 of the dielectric part, 0..=1.
    pub specular: f32,
    /// The material's own fragment shader (`shader = "file.wgsl"`), which the host's
    /// [`crate::render::ShaderFactory`] compiles; the parameters above are then unused.
    pub shader: Option<super::MaterialShader>,
}

impl Default for Material {
    /// The default grey: base colour 0.8, alpha 0.5 (isotropic GGX), dielectric,
    /// F0 0.04, trilinear filtering, anisotropy 16, no specular antialiasing.
    fn default() -> Self {
        Material {
            name: "default".into(),
            base_color: Vec3::splat(0.8),
            base_color_texture: None,
            texture_filter: TextureFilter::Trilinear,
            max_anisotropy: 16,
            uv_scale: Vec2::ONE,
            roughness: 0.5,
            anisotropic_roughness: None,
            ndf: Ndf::Ggx,
            specular_aa: SpecularAa::None,
            glints: None,
            normal_map: None,
            normal_map_strength: 1.0,
            normal_map_filtering: NormalMapFiltering::Toksvig,
            metallic: 0.0,
            specular: 0.04,
            shader: None,
        }
    }
}

impl Material {
    /// Import an MTL material; `mtl_dir` is the directory textures are relative to.
    ///
    /// Kd -> base_color, map_Kd -> base_color_texture, mean(Ks) -> specular,
    /// Ns -> alpha = sqrt(2 / (Ns + 2)): the Blinn-Phong exponent that matches a
    /// Beckmann lobe of width alpha (Walter et al. 2007, "Microfacet Models for
    /// Refraction through Rough Surfaces", sec. 5.2: Ns = 2 / alpha^2 - 2).
    pub fn from_mtl(mtl: &tobj::Material, mtl_dir: &Path) -> Material {
        let d = Material::default();
        let finite = |v: f32, or: f32| if v.is_finite() { v } else { or };
        let base_color = mtl
            .diffuse
            .map(|c| Vec3::from(c).clamp(Vec3::ZERO, Vec3::ONE))
            .filter(|c| c.is_finite())
            .unwrap_or(d.base_color);
        let specular = mtl
            .specular
            .map(|ks| finite((ks[0] + ks[1] + ks[2]) / 3.0, d.specular).clamp(0.0, 1.0))
            .unwrap_or(d.specular);
        let roughness = mtl
            .shininess
            .map(|ns| finite((2.0 / (ns.max(0.0) + 2.0)).sqrt(), d.roughness).clamp(0.0, 1.0))
            .unwrap_or(d.roughness);
        Material {
            name: mtl.name.clone(),
            base_color,
            base_color_texture: mtl
                .diffuse_texture
                .as_ref()
                .map(|t| mtl_dir.join(t.replace('\\', "/"))),
            roughness,
            specular,
            ..d
        }
    }
}
