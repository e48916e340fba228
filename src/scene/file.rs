//! The TOML scene format, as serde types: this file *is* the format's spec.
//!
//! Every table denies unknown fields, so a typo (`roughnes`) is an error with
//! a line and column rather than a silently ignored setting. Every field is
//! optional unless marked *required*; its default is in its doc comment. The
//! types here are only what the file says; `mod.rs` checks the values, resolves
//! paths and names, and builds the [`Scene`](super::Scene). Tables are kept
//! with their byte span so those later errors can still name a line.
//!
//! Colours are linear RGB. Paths are relative to the scene file.

use std::collections::BTreeMap;

use serde::Deserialize;
use toml::Spanned;

use super::material::TextureFilter;

/// The top level of a scene file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Image width in pixels, 1..=16384. Default 640.
    #[serde(default = "default_width")]
    pub width: u32,
    /// Image height in pixels, 1..=16384. Default 480.
    #[serde(default = "default_height")]
    pub height: u32,
    /// Colour where nothing is drawn. Default `[0.02, 0.02, 0.03]`.
    #[serde(default = "default_background", deserialize_with = "exact")]
    pub background: [f32; 3],
    /// Ambient light added to every surface (times its base colour).
    /// Default `[0.03, 0.03, 0.03]`.
    #[serde(default = "default_ambient", deserialize_with = "exact")]
    pub ambient: [f32; 3],
    /// The camera. Omitted: framed to the bounds of all objects (see
    /// `Camera::frame_bounds`: fov 45, from the +z+y diagonal, the bounding
    /// sphere filling 80% of the view).
    #[serde(default)]
    pub camera: Option<Spanned<CameraFile>>,
    /// Lights. Omitted (or empty): one white directional light travelling
    /// along `normalize(0.4, -1, -0.5)` with irradiance 3.
    #[serde(default)]
    pub lights: Vec<Spanned<LightFile>>,
    /// Materials, referred to by name from objects.
    #[serde(default)]
    pub materials: Vec<Spanned<MaterialFile>>,
    /// Objects to draw, in order.
    #[serde(default)]
    pub objects: Vec<Spanned<ObjectFile>>,
    /// `"forward"` (default) or `"deferred"`: a geometry pass into a G-buffer, then a
    /// lighting pass over the screen in 2x2 quads (`crate::deferred`).
    #[serde(default)]
    pub shading: Option<ShadingName>,
    /// Deferred only: where the lighting pass's NDF filter takes its footprint from,
    /// `"lighting"` (derivatives across the G-buffer quad), `"gbuffer"` (the normal's
    /// footprint stored by the geometry pass, the default) or `"roughness"` (the filtered
    /// roughness stored).
    #[serde(default)]
    pub deferred_footprint: Option<DeferredFootprintName>,
}

/// `shading = "..."`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShadingName {
    /// Forward shading.
    Forward,
    /// Deferred shading.
    Deferred,
}

/// `deferred_footprint = "..."`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DeferredFootprintName {
    /// Derivatives in the lighting pass.
    Lighting,
    /// The normal's footprint stored.
    Gbuffer,
    /// The filtered roughness stored.
    Roughness,
}

/// `[camera]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    /// Eye position. Default: the framing rule's eye.
    #[serde(default, deserialize_with = "exact_opt")]
    pub eye: Option<[f32; 3]>,
    /// Point looked at. Default: the framing rule's target (centre of the bounds).
    #[serde(default, deserialize_with = "exact_opt")]
    pub target: Option<[f32; 3]>,
    /// Up direction. Default `[0, 1, 0]`.
    #[serde(default = "default_up", deserialize_with = "exact")]
    pub up: [f32; 3],
    /// Vertical field of view in degrees, 0 < fov < 180. Default 45.
    #[serde(default = "default_fov")]
    pub fov_y_degrees: f32,
    /// Near plane distance. Default 0.1 (the framing rule's own when eye and
    /// target are both omitted).
    pub near: Option<f32>,
    /// Far plane distance. Default 100 (the framing rule's own when eye and
    /// target are both omitted).
    pub far: Option<f32>,
}

/// The kind of a light.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LightKind {
    /// A point light: `position`, intensity falling off as 1/d^2.
    Point,
    /// A directional light: `direction`, intensity is irradiance.
    Directional,
}

/// `[[lights]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightFile {
    /// *Required*: `"point"` or `"directional"`.
    pub kind: LightKind,
    /// Point lights only. Default `[0, 5, 0]`.
    #[serde(default, deserialize_with = "exact_opt")]
    pub position: Option<[f32; 3]>,
    /// Directional lights only: the direction the light travels (need not be
    /// unit length). Default `[0.4, -1, -0.5]`.
    #[serde(default, deserialize_with = "exact_opt")]
    pub direction: Option<[f32; 3]>,
    /// Colour. Default `[1, 1, 1]`.
    #[serde(default = "default_one3", deserialize_with = "exact")]
    pub color: [f32; 3],
    /// Point: radiant intensity, default 10. Directional: irradiance, default 3.
    pub intensity: Option<f32>,
}

/// `[[materials]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialFile {
    /// *Required*, unique: the name objects use.
    pub name: String,
    /// Base colour, each 0..=1. Default `[0.8, 0.8, 0.8]`.
    #[serde(default = "default_base_color", deserialize_with = "exact")]
    pub base_color: [f32; 3],
    /// sRGB base colour texture (multiplied by `base_color`). Default none.
    pub base_color_texture: Option<String>,
    /// `"nearest"`, `"bilinear"` or `"trilinear"`. Default `"trilinear"`.
    #[serde(default)]
    pub texture_filter: TextureFilter,
    /// Maximum anisotropy, 1..=16. Default 16.
    #[serde(default = "default_anisotropy")]
    pub max_anisotropy: u32,
    /// Scale applied to uvs. Default `[1, 1]`.
    #[serde(default = "default_one2", deserialize_with = "exact")]
    pub uv_scale: [f32; 2],
    /// Microfacet alpha (GGX width), 0..=1. Default 0.5. Not with
    /// `perceptual_roughness`.
    pub roughness: Option<f32>,
    /// Perceptual roughness, 0..=1; alpha = perceptual^2. Not with `roughness`.
    pub perceptual_roughness: Option<f32>,
    /// Anisotropic microfacet alphas `[alpha_t, alpha_b]` along the tangent and the
    /// bitangent, each 0..=1. Not with `roughness` or `perceptual_roughness`. Default:
    /// none (isotropic). The tangent frame is the mesh's tangents where the draw
    /// carries them, else one built from the normal (Duff et al. 2017), whose
    /// orientation about the normal is arbitrary but continuous.
    #[serde(default, deserialize_with = "exact_opt")]
    pub anisotropic_roughness: Option<[f32; 2]>,
    /// The microfacet distribution, `"ggx"` or `"beckmann"`, each with its
    /// height-correlated Smith masking-shadowing. Default `"ggx"`.
    #[serde(default)]
    pub ndf: NdfName,
    /// Specular antialiasing (NDF filtering over the pixel footprint, from the quad's
    /// fine derivatives, per light): `"none"`, `"kaplanyan16"` (Kaplanyan et al. 2016,
    /// slope space), `"tokuyoshi19"` (Tokuyoshi and Kaplanyan 2019, projected space,
    /// axis-aligned), `"tokuyoshi21"` (Tokuyoshi and Kaplanyan 2021, full 2x2
    /// roughness), `"tokuyoshi21-axis-aligned"` or `"normal-variance"` (isotropic,
    /// from the normal's derivatives). Default `"none"`.
    #[serde(default)]
    pub specular_aa: SpecularAaName,
    /// `"kaplanyan16"` only: clamp of the footprint rectangle's half extent in slope
    /// units, > 0; the roughness widens by at most `alpha^2 + 2 clamp^2`. Default 0.7
    /// (NVIDIA's Falcor; 0.3 matches the later papers' kappa = 0.18).
    pub specular_aa_clamp: Option<f32>,
    /// `"normal-variance"` only: variance of the pixel filter, >= 0. Default
    /// `1 / (2 pi)` = 0.1591549.
    pub normal_variance_sigma2: Option<f32>,
    /// `"normal-variance"` only: factor on the kernel `sigma2 (|ddx n|^2 + |ddy n|^2)`,
    /// >= 0. Default 1 (Tokuyoshi 2021, Eq. 14); many ports use 2.
    pub normal_variance_factor: Option<f32>,
    /// Glints (procedural specular microdetails whose sparkles live in texture space):
    /// a preset, `"snow"`, `"sand"`, `"glitter"` or `"brushed-metal"`. Default none.
    /// The preset gives the roughness (the distant lobe `D_g`, Beckmann) unless
    /// `roughness`, `perceptual_roughness` or `anisotropic_roughness` is given; the
    /// NDF is Beckmann. With `specular_aa`, the filtered lobe is the glints' distant
    /// lobe, so they converge to the filtered smooth image. Glint uv = mesh uv times
    /// `uv_scale`; densities are per glint-uv unit^2.
    pub glints: Option<GlintPresetName>,
    /// Glints only: the method, `"zirr-kaplanyan16"` (default),
    /// `"zirr-kaplanyan16-stable"`, `"deliot-belcour23"` or `"deliot-belcour23-stable"`.
    pub glint_method: Option<GlintMethodName>,
    /// Glints only: microdetails per glint-uv unit^2, finite, >= 0. Default: the preset's.
    pub glint_density: Option<f32>,
    /// Glints only: alpha of one microdetail's lobe `D_l`, 0 < x <= 1. Default: the
    /// preset's.
    pub glint_micro_roughness: Option<f32>,
    /// Glints only: search cone added to the micro roughness to size the half-vector
    /// bins, finite, >= 0. Default: the preset's.
    pub glint_search_cone: Option<f32>,
    /// Glints only: largest ratio of a cell's value to its expectation, > 0. Default:
    /// the preset's.
    pub glint_dynamic_range: Option<f32>,
    /// Glints only: spread of microdetail sizes, >= 1 (1 = all alike). Default: the
    /// preset's.
    pub glint_size_variation: Option<f32>,
    /// Glints only: the random seed, so two materials sparkle differently. Default: the
    /// preset's.
    pub glint_seed: Option<u32>,
    /// Glints only: cells elongated along the grooves of an anisotropic roughness
    /// (brushed metal), by the ratio of the two alphas, so a sparkle is a streak
    /// along the groove. Default false (square cells).
    pub glint_elongated_cells: Option<bool>,
    /// Tangent-space normal map, `RGB = n * 0.5 + 0.5`, read linear (never sRGB) and
    /// decoded to `[-1, 1]` before mip filtering; sampled at the scaled uv with the
    /// base colour's filter. The mesh gets tangents (MikkTSpace-style, from its uvs).
    /// Not with glints. Default none.
    pub normal_map: Option<String>,
    /// Normal map only: slope scale, finite, >= 0 (0 = flat). Default 1.
    pub normal_map_strength: Option<f32>,
    /// Normal map only: `"toksvig"` (Toksvig 2005: isotropic, from the averaged
    /// normal's length), `"vmf"` (Han et al. 2007: isotropic, a von Mises-Fisher lobe
    /// fitted to the same length), `"lean"` (Olano and Baker 2010: full 2x2 slope
    /// covariance from mip-mapped moments), `"clean"` (Baker 2011: LEAN without the
    /// cross moment, a diagonal covariance) or `"none"`. The variance is added to the
    /// roughness before `specular_aa`. Default `"toksvig"`.
    pub normal_map_filtering: Option<NormalMapFilteringName>,
    /// A fragment shader file, relative to the scene file, that computes the material's
    /// colour in place of the standard shader: WGSL, run by the host's shader factory
    /// (`quadraster-wgsl`, which the `quadraster` command registers), reading the
    /// binding layout of `docs/wgsl.md`. Not with the standard shader's parameters
    /// (`roughness`, `glints`, `normal_map`...; `texture_filter` and `max_anisotropy`
    /// set its sampler), and forward shading only. Default none.
    pub shader: Option<Spanned<String>>,
    /// `shader` only: the members of the shader's material uniform struct, by name:
    /// numbers for scalars, arrays for vectors, matrix columns and arrays, tables for
    /// structs (`uniforms = { albedo = [0.8, 0.3, 0.2], cells = 8 }`, or a
    /// `[materials.uniforms]` table). Checked against the shader's types when the scene
    /// is prepared. Default: none given (every member must be).
    pub uniforms: Option<BTreeMap<String, Spanned<toml::Value>>>,
    /// `shader` only: images for the shader's `texture_2d<f32>` variables of group 1, by
    /// variable name: a path (relative to the scene file, decoded sRGB) or
    /// `{ file = "...", color_space = "linear" }` for data. Sampled with the material's
    /// `texture_filter` and `max_anisotropy` (the shader's group-1 `sampler`s).
    /// Default none.
    pub textures: Option<BTreeMap<String, Spanned<ShaderTextureFile>>>,
    /// Metalness, 0..=1. Default 0.
    #[serde(default)]
    pub metallic: f32,
    /// F0 of the dielectric part, 0..=1. Default 0.04.
    #[serde(default = "default_specular")]
    pub specular: f32,
}

/// An entry of a shader material's `textures` table.
#[derive(Debug, Clone, Deserialize)]
#[serde(
    untagged,
    expecting = "a texture is a path or { file = \"...\", color_space = \"srgb\" | \"linear\" }"
)]
pub enum ShaderTextureFile {
    /// `name = "file.png"`: sRGB.
    Path(String),
    /// `name = { file = "file.png", color_space = "linear" }`.
    Table {
        /// The image file.
        file: String,
        /// `"srgb"` (default) or `"linear"`.
        #[serde(default)]
        color_space: ColorSpaceName,
    },
}

/// `color_space = "..."`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ColorSpaceName {
    /// sRGB-encoded colour.
    #[default]
    Srgb,
    /// Linear data.
    Linear,
}

/// `ndf = "..."`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NdfName {
    /// GGX / Trowbridge-Reitz.
    #[default]
    Ggx,
    /// Beckmann.
    Beckmann,
}

/// `specular_aa = "..."`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SpecularAaName {
    /// No filtering.
    #[default]
    None,
    /// Kaplanyan, Hill, Patney and Lefohn 2016.
    Kaplanyan16,
    /// Tokuyoshi and Kaplanyan 2019.
    Tokuyoshi19,
    /// Tokuyoshi and Kaplanyan 2021, the full 2x2 filter.
    Tokuyoshi21,
    /// Tokuyoshi and Kaplanyan 2021, the axis-aligned filter.
    Tokuyoshi21AxisAligned,
    /// Isotropic, from the normal's derivatives.
    NormalVariance,
}

/// `normal_map_filtering = "..."`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NormalMapFilteringName {
    /// No variance.
    None,
    /// Toksvig 2005.
    #[default]
    Toksvig,
    /// Olano and Baker 2010.
    Lean,
    /// Han, Sun, Ramamoorthi and Grinspun 2007.
    Vmf,
    /// Baker 2011.
    Clean,
}

/// `glints = "..."`: a glint preset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GlintPresetName {
    Snow,
    Sand,
    Glitter,
    BrushedMetal,
}

impl GlintPresetName {
    /// The name as the scene file spells it.
    pub fn name(self) -> &'static str {
        match self {
            GlintPresetName::Snow => "snow",
            GlintPresetName::Sand => "sand",
            GlintPresetName::Glitter => "glitter",
            GlintPresetName::BrushedMetal => "brushed-metal",
        }
    }
}

/// `glint_method = "..."`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GlintMethodName {
    /// Zirr & Kaplanyan 2016, as NVIDIA's example code computes it.
    #[default]
    ZirrKaplanyan16,
    /// Zirr & Kaplanyan 2016 with linear-p interpolation, the bin crossfade and the
    /// binomial footprint.
    ZirrKaplanyan16Stable,
    /// Deliot & Belcour 2023.
    DeliotBelcour23,
    /// Deliot & Belcour 2023 with exact binomial moments (`deliot-belcour23-stable`).
    DeliotBelcour23Stable,
}

/// A procedural shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShapeKind {
    /// XZ plane, normal +y, uvs 0..1: `size` (default 10), `segments` (default 1).
    Plane,
    /// UV sphere: `radius` (default 1), `segments` around (default 32).
    Sphere,
    /// Cube: `size` (edge, default 1).
    Cube,
}

/// A uniform or per-axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(untagged, expecting = "scale must be a number or [x, y, z]")]
pub enum ScaleFile {
    /// `scale = 2`.
    Uniform(f32),
    /// `scale = [1, 2, 1]`.
    Axes([f32; 3]),
}

impl Default for ScaleFile {
    fn default() -> Self {
        ScaleFile::Uniform(1.0)
    }
}

/// `[[objects]]`: exactly one of `mesh` and `shape`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectFile {
    /// An OBJ file. Each of its materials becomes one object.
    pub mesh: Option<String>,
    /// A procedural shape: `"plane"`, `"sphere"` or `"cube"`.
    pub shape: Option<ShapeKind>,
    /// Plane side or cube edge (shapes only). Default 10 (plane), 1 (cube).
    pub size: Option<f32>,
    /// Plane subdivisions per side (default 1) or sphere slices (default 32),
    /// 1..=1024 (shapes only).
    pub segments: Option<u32>,
    /// Sphere radius (spheres only). Default 1.
    pub radius: Option<f32>,
    /// Material name. Default: the OBJ's MTL material if any, else the scene's
    /// material named `"default"` if there is one, else the default grey
    /// (base colour 0.8, alpha 0.5, dielectric, F0 0.04).
    pub material: Option<String>,
    /// Translation. Default `[0, 0, 0]`.
    #[serde(default, deserialize_with = "exact")]
    pub translate: [f32; 3],
    /// XYZ Euler angles in degrees, applied as Rz * Ry * Rx. Default `[0, 0, 0]`.
    #[serde(default, deserialize_with = "exact")]
    pub rotate_degrees: [f32; 3],
    /// Scale, a number or `[x, y, z]`, no component zero. Default 1.
    /// The transform is translate * rotate * scale.
    #[serde(default)]
    pub scale: ScaleFile,
    /// Faceted normals (one per face, vertices unshared). Default false.
    #[serde(default)]
    pub flat: bool,
}

fn default_width() -> u32 {
    640
}
fn default_height() -> u32 {
    480
}
pub(crate) fn default_background() -> [f32; 3] {
    [0.02, 0.02, 0.03]
}
pub(crate) fn default_ambient() -> [f32; 3] {
    [0.03, 0.03, 0.03]
}
fn default_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}
fn default_fov() -> f32 {
    45.0
}
fn default_one3() -> [f32; 3] {
    [1.0; 3]
}
fn default_one2() -> [f32; 2] {
    [1.0; 2]
}
fn default_base_color() -> [f32; 3] {
    [0.8; 3]
}
fn default_anisotropy() -> u32 {
    16
}
fn default_specular() -> f32 {
    0.04
}

/// Deserializes `[f32; N]` from an array of exactly `N` numbers. serde's own array
/// impl stops reading after `N` elements, and the TOML deserializer does not complain
/// about the rest, so `eye = [0, 1.5, 4, 99]` would lose its 99 without a word: every
/// fixed-size vector of the format goes through here instead. The extra elements are
/// counted, not kept, so an over-long array costs no memory.
fn exact<'de, D, const N: usize>(d: D) -> Result<[f32; N], D::Error>
where
    D: serde::Deserializer<'de>,
{
    d.deserialize_seq(ExactVisitor::<N>)
}

/// [`exact`] for an optional field (used with `#[serde(default)]`).
fn exact_opt<'de, D, const N: usize>(d: D) -> Result<Option<[f32; N]>, D::Error>
where
    D: serde::Deserializer<'de>,
{
    exact(d).map(Some)
}

struct ExactVisitor<const N: usize>;

impl<'de, const N: usize> serde::de::Visitor<'de> for ExactVisitor<N> {
    type Value = [f32; N];

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "an array of {N} numbers")
    }

    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<[f32; N], A::Error> {
        let mut out = [0.0f32; N];
        for (i, slot) in out.iter_mut().enumerate() {
            *slot = seq
                .next_element()?
                .ok_or_else(|| serde::de::Error::invalid_length(i, &self))?;
        }
        let mut len = N;
        while seq.next_element::<serde::de::IgnoredAny>()?.is_some() {
            len += 1;
        }
        if len != N {
            return Err(serde::de::Error::invalid_length(len, &self));
        }
        Ok(out)
    }
}
