//! The default material: Lambert diffuse plus a GGX Cook-Torrance specular lobe, lit by
//! point and directional lights, with an optional base-colour texture sampled with the
//! quad's uv derivatives.
//!
//! A material may instead ask for the Beckmann NDF, anisotropic roughness
//! `(alpha_t, alpha_b)` along the tangent frame, and a specular antialiasing filter
//! ([`SpecularAa`]), evaluated per light on the quad's fine derivatives. Those take
//! the general path (the matrix-form BRDF of [`crate::shading::brdf`]); a material
//! with none of them (GGX, isotropic, no filter: every scene file's default) takes the
//! original path, the plain isotropic shader operation for operation (the goldens and
//! the WGSL port depend on its roundings).
//!
//! A material with glints ([`GlintMaterial`]) takes the general path too, with the
//! glint method's stochastic `D(h)` per light in place of the smooth NDF (from the
//! fine derivatives of the scaled uv and the half vector in the tangent frame) and
//! Beckmann visibility. With a specular antialiasing filter as well, the filtered
//! roughness (computed as for the smooth lobe) gives both the visibility and the
//! glints' `D_g`, so the glints converge to the filtered smooth lobe
//! ([`crate::shading::glints::filtered`]); without one each glint method runs on its
//! own `D_g`.
//!
//! A material with a normal map ([`NormalMap`]) takes the general path too: the map,
//! sampled at the scaled uv with the base colour's sampler, perturbs the normal and the
//! tangent frame ([`perturb_frame`]), and its mip-filtered slope covariance `Sigma`
//! (Toksvig, vMF, LEAN or CLEAN) widens the squared alphas to `A + 2 Sigma` *before* the specular
//! antialiasing filter runs, which then widens that by the half vector's spread over
//! the pixel. The order matters because the filters are not plain sums: they clamp
//! (`saturate`, `kappa`) and the full Tokuyoshi 2021 filter is non-linear in `A`, so
//! the sum of both variances must go through them to stay bounded; and the half
//! vector's spread is measured on the *perturbed* normal, the variation left between
//! pixels after the texture filter has averaged the variation within one.
//!
//! The tangent frame is the mesh's tangents where the draw carries them as varyings
//! ([`varyings::TANGENT`]), else [`quad_tangent_frame`] built from the normal.
//!
//! The rasterizer hands the shader two quads at a time where it can
//! ([`FragmentShader::shade_pair`]); at [`crate::simd::SimdLevel::Avx2`] and above
//! both quads' arithmetic then runs in one 256-bit register (the code is generic over
//! `Lanes`, [`F4`] for one quad, `F8` for two), while what is a quad's own (varyings,
//! tangent frame, normal map, texture filter, glint cells) runs a quad at a time
//! (`PerQuad`): a quad alone fills half of an AVX2 register. Every lane's bits are
//! those of [`FragmentShader::shade`] (`tests/quad_pairs.rs`).
//!
//! Where a material fixes the general path's branches for the whole draw (no glints,
//! no normal map, no base-colour texture, no mesh tangents: the frame from the normal),
//! a pair runs a kernel specialised for its NDF filter and NDF (`SmoothPairJob`, one
//! copy per filter and NDF and SIMD level, the branches passed as constants so the
//! compiler folds them, as a GPU driver folds a pipeline's constants): each copy holds
//! one path instead of every path, and the quads' setup (varyings, normalisation,
//! tangent frame) runs in the eight lanes too (`Surface::from_pair`) rather than a
//! quad at a time with its lane masks packed to bits. Why: a callgrind profile of the
//! full-screen pass (`examples/frame_profile.rs`) showed the general pair kernel
//! spending more instructions on that setup and on moving values between the stack
//! and registers than on the lights. The arithmetic is the same, operation for
//! operation, so the bits are (`tests/quad_pairs.rs` compares every filter, NDF and
//! parameter set against [`FragmentShader::shade`]). An original material without a
//! texture gets a kernel of its own the same way (`OriginalPairJob`). In those kernels
//! each quad's vertex row is one register load and each varying's broadcast one
//! permute (`wide::interpolate_rows`), the tangent frame's branch is voted in
//! registers, and a filter whose alpha matrix is diagonal (every one but the full
//! Tokuyoshi 2021 filter, without a normal map) evaluates `D V` without the cross
//! term (`Ndf::d_times_visibility_diag`): all of it the general path's operations on
//! the values that reach the lanes, so the same bits.
//!
//! The crosscheck crate ports this shader to WGSL operation for operation, the
//! original path and the general one (with `quad_tangent_frame` and mesh tangents),
//! and Zirr & Kaplanyan 2016 glints (not Deliot & Belcour 2023, not glints with NDF
//! filtering, not normal maps); a change here must be made there too (the cross-check
//! will say so if it is not).

use glam::{Vec2, Vec3};

use super::brdf::{
    d_ggx, f_schlick, lambert, v_smith_ggx_correlated, AlphaMatrix, Ndf, MIN_ALPHA2,
};
use super::frame::normalize_or;
use super::glints::filtered::filtered_smooth;
use super::glints::footprint::{Cell, Footprint};
use super::glints::zirr_kaplanyan16::{self as zk, CellDraw};
use super::glints::{GlintInput, GlintMaterial, GlintMethod, GlintOutput, GlintParams};
use super::normal_map::{perturb_frame, NormalMap, NormalMapParams};
#[cfg(target_arch = "x86_64")]
use super::specular_aa::quad_tangent_frame_pair;
use super::specular_aa::{
    frame_from_tangent, quad_tangent_frame, scaled, FilterFootprint, NormalSlopes, SpecularAa,
};
use crate::quad::{FragmentShader, Quad};
use crate::texture::{Sampler, Texture};
use crate::wide::Lanes;
use crate::wide::{Derivatives, LaneMask, F4, V2, V3, V4};
#[cfg(target_arch = "x86_64")]
use crate::wide::{PairMask, F8};

/// Varying layout every scene draw uses: world position, world normal (not
/// normalised: interpolation shortens it), uv.
pub mod varyings {
    /// World-space position, 3 floats.
    pub const POSITION: usize = 0;
    /// World-space normal, 3 floats.
    pub const NORMAL: usize = 3;
    /// Texture coordinates, 2 floats.
    pub const UV: usize = 6;
    /// Floats per vertex.
    pub const COUNT: usize = 8;
    /// Optional: world-space tangent xyz and bitangent sign w, 4 floats, read by the
    /// standard shader when a draw has [`COUNT_WITH_TANGENT`] varyings.
    pub const TANGENT: usize = 8;
    /// Floats per vertex with the tangent.
    pub const COUNT_WITH_TANGENT: usize = 12;
}

/// The surface at the four lanes of a quad (or the eight of two, `F8`), as every
/// scene shader starts from.
#[derive(Clone, Copy, Debug)]
pub struct Surface<L = F4> {
    /// World-space position.
    pub position: V3<L>,
    /// Unit normal; `(0, 0, 1)` where the interpolated normal has zero length.
    pub normal: V3<L>,
    /// The interpolated normal before normalisation.
    pub raw_normal: V3<L>,
    /// Texture coordinates.
    pub uv: V2<L>,
}

#[cfg(target_arch = "x86_64")]
impl Surface<F8> {
    /// Two quads' surfaces side by side.
    #[inline(always)]
    pub(crate) fn join(a: &Surface, b: &Surface) -> Surface<F8> {
        Surface {
            position: V3::join(a.position, b.position),
            normal: V3::join(a.normal, b.normal),
            raw_normal: V3::join(a.raw_normal, b.raw_normal),
            uv: V2::join(a.uv, b.uv),
        }
    }
}

#[cfg(target_arch = "x86_64")]
impl Surface<F8> {
    /// Two quads' standard varyings read straight into eight lanes: lane for lane the
    /// operations of [`Surface::from_quad`] (`a0 + p1 (a1 - a0) + p2 (a2 - a0)`, the
    /// differences rounded once per quad, then the normalisation), without building
    /// two four-lane surfaces and joining them through memory, each vertex row read
    /// as one register (`wide::interpolate_rows`), and with the zero-length
    /// test as a vector mask rather than four packed bits.
    #[inline(always)]
    pub(crate) fn from_pair(a: &Quad, b: &Quad) -> Surface<F8> {
        let (p1, p2) = (
            F8::join(a.bary[1], b.bary[1]),
            F8::join(a.bary[2], b.bary[2]),
        );
        let [px, py, pz, nx, ny, nz, u, v] =
            crate::wide::interpolate_rows(standard_rows(a), standard_rows(b), p1, p2);
        const _: () =
            assert!(varyings::POSITION == 0 && varyings::NORMAL == 3 && varyings::UV == 6);
        let raw_normal = V3::new(nx, ny, nz);
        Surface {
            position: V3::new(px, py, pz),
            normal: normalize_or(raw_normal, V3::splat(Vec3::Z)),
            raw_normal,
            uv: V2::new(u, v),
        }
    }
}

/// A quad's three vertex rows cut to the standard varyings, so that reading them
/// checks each row's length once.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn standard_rows<'q>(q: &Quad<'q>) -> StandardRows<'q> {
    let row = |r: &'q [f32]| -> &'q [f32; varyings::COUNT] {
        r[..varyings::COUNT]
            .try_into()
            .expect("a standard draw has its varyings")
    };
    [row(q.varyings[0]), row(q.varyings[1]), row(q.varyings[2])]
}

#[cfg(target_arch = "x86_64")]
type StandardRows<'q> = [&'q [f32; varyings::COUNT]; 3];

impl Surface {
    /// Reads the standard varyings of a quad.
    #[inline(always)]
    pub fn from_quad(q: &Quad) -> Surface {
        let raw_normal = q.varying3(varyings::NORMAL);
        Surface {
            position: q.varying3(varyings::POSITION),
            normal: normalize_or(raw_normal, V3::splat(Vec3::Z)),
            raw_normal,
            uv: q.varying2(varyings::UV),
        }
    }
}

/// A light as the shader sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShaderLight {
    /// Radiant intensity `color * intensity`, falling off as `1 / d^2`.
    Point {
        /// World-space position.
        position: Vec3,
        /// Radiant intensity per colour channel.
        intensity: Vec3,
    },
    /// Irradiance `color * intensity` arriving along `direction` (the way light travels).
    Directional {
        /// The way light travels (from the light).
        direction: Vec3,
        /// Irradiance per colour channel on a surface facing the light.
        irradiance: Vec3,
    },
}

impl ShaderLight {
    /// Unit direction towards the light and the irradiance it delivers, per lane.
    #[inline(always)]
    pub fn incident<L: Lanes>(&self, position: V3<L>) -> (V3<L>, V3<L>) {
        match *self {
            ShaderLight::Point {
                position: lp,
                intensity,
            } => {
                let d = V3::splat(lp) - position;
                let d2 = d.length_squared();
                let l = normalize_or(d, V3::splat(Vec3::Z));
                let inv = d2.div_where_positive(1.0);
                (l, V3::splat(intensity) * inv)
            }
            ShaderLight::Directional {
                direction,
                irradiance,
            } => {
                let l = -direction.normalize_or_zero();
                (V3::splat(l), V3::splat(irradiance))
            }
        }
    }
}

/// Everything the standard shader reads that is not per pixel.
#[derive(Clone, Debug)]
pub struct StandardMaterial {
    /// Linear base colour (albedo of the diffuse part, F0 of the metallic part).
    pub base_color: Vec3,
    /// Microfacet alpha (isotropic).
    pub roughness: f32,
    /// Metalness in `[0, 1]`.
    pub metallic: f32,
    /// F0 of the dielectric part.
    pub specular: f32,
    /// Multiplies the texture coordinates before every lookup.
    pub uv_scale: Vec2,
    /// `(alpha_t, alpha_b)` along the tangent and bitangent; replaces `roughness`
    /// when set.
    pub anisotropic_roughness: Option<Vec2>,
    /// The microfacet distribution.
    pub ndf: Ndf,
    /// The specular antialiasing filter.
    pub specular_aa: SpecularAa,
    /// Glints: `D(h)` per light is the glint method's, from the quad's fine
    /// derivatives of the scaled uv and the half vector in the tangent frame.
    pub glints: Option<GlintMaterial>,
    /// Normal-map settings where the material has one (the texture is the shader's
    /// [`StandardShader::normal_map`]).
    pub normal_map: Option<NormalMapParams>,
}

impl StandardMaterial {
    /// Whether the material takes the original shading path (isotropic GGX, no
    /// filter), whose arithmetic is the plain isotropic GGX shader's, bit for bit.
    pub fn is_original(&self) -> bool {
        self.ndf == Ndf::Ggx
            && self.anisotropic_roughness.is_none()
            && self.specular_aa.is_none()
            && self.glints.is_none()
            && self.normal_map.is_none()
    }

    /// The squared alphas along the tangent and bitangent, at least
    /// [`MIN_ALPHA2`].
    pub fn alpha2(&self) -> (f32, f32) {
        let (at, ab) = match self.anisotropic_roughness {
            Some(a) => (a.x, a.y),
            None => (self.roughness, self.roughness),
        };
        ((at * at).max(MIN_ALPHA2), (ab * ab).max(MIN_ALPHA2))
    }
}

/// What the specular filter reads and returns at a quad ([`StandardShader::specular_filter_probe`]).
#[derive(Clone, Copy, Debug)]
pub struct SpecularFilterProbe {
    /// The first light's half vector in the tangent frame (t, b, n).
    pub h: V3,
    /// The squared alphas the filter starts from (with a normal map's `2 sigma`).
    pub alpha2: AlphaMatrix,
    /// The filtered squared alphas the lobe is evaluated with.
    pub filtered: AlphaMatrix,
}

/// Where the general path's NDF filter takes its footprint from.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Lobe<L = F4> {
    /// The quad's fine derivatives of the half vector (forward shading, and the
    /// deferred `lighting` source on the G-buffer quad).
    Quad,
    /// The normal's slope-space derivatives stored by the geometry pass, turned into
    /// each light's half-vector footprint ([`FilterFootprint::from_normal_slopes`]).
    NormalSlopes(NormalSlopes<L>),
    /// The filtered squared alphas stored by the geometry pass, for every light.
    Filtered(AlphaMatrix<L>),
}

/// The branches of the general path that a material fixes for a whole draw: the NDF
/// filter, the NDF and the glints. [`StandardShader::radiance_general_with`] reads them
/// from the material; the specialised pair kernels ([`SmoothPairJob`]) pass each a
/// constant variant, so that the compiler folds the branches away, as a GPU driver
/// folds pipeline constants.
#[derive(Clone, Copy)]
struct Branches<'g> {
    specular_aa: SpecularAa,
    ndf: Ndf,
    glints: Option<&'g GlintMaterial>,
}

/// The standard shader with its uniforms.
pub struct StandardShader<'a> {
    /// Camera position in world space.
    pub eye: Vec3,
    /// Ambient radiance added to every lit pixel.
    pub ambient: Vec3,
    /// The scene's lights.
    pub lights: &'a [ShaderLight],
    /// The material's uniforms.
    pub material: StandardMaterial,
    /// The base-colour texture and its sampler, if any.
    pub base_color_texture: Option<(&'a Texture, Sampler)>,
    /// The normal map and its sampler, read where the material has
    /// [`StandardMaterial::normal_map`] settings.
    pub normal_map: Option<(&'a NormalMap, Sampler)>,
    /// Multiplies every screen-space derivative the shader uses (texture and
    /// normal-map LOD, the NDF filters, the glint footprint): a sample that stands for
    /// a `1/k` pixel stratum has the footprint `1/k`
    /// ([`crate::render::FrameOptions::footprint_scale`]). 1 gives the unscaled bits.
    pub footprint_scale: f32,
}

impl StandardShader<'_> {
    /// Base colour at the lanes: the material's, times the texture where there is one.
    #[inline]
    pub fn base_color(&self, uv: V2) -> V3 {
        self.base_color_lanes(uv)
    }

    #[inline(always)]
    fn base_color_lanes<L: PerQuad>(&self, uv: V2<L>) -> V3<L> {
        let base = V3::splat(self.material.base_color);
        match self.base_color_texture {
            Some((tex, sampler)) => {
                let s = self.material.uv_scale;
                let uv = V2::new(uv.x * s.x, uv.y * s.y);
                base * L::sample(tex, &sampler, uv, self.footprint_scale).xyz()
            }
            None => base,
        }
    }

    /// Outgoing radiance towards the eye, the tangent frame (where the general path
    /// needs one) built from the normal by [`quad_tangent_frame`].
    #[inline]
    pub fn radiance(&self, s: &Surface) -> V3 {
        if self.material.is_original() {
            self.radiance_original(s)
        } else {
            let (t, b) = quad_tangent_frame(s.normal);
            self.radiance_general(s, t, b, LaneMask::ALL)
        }
    }

    /// Outgoing radiance in the tangent frame `t`, `b` (unit, orthogonal to the normal;
    /// the original path ignores it).
    #[inline]
    pub fn radiance_in_frame(&self, s: &Surface, t: V3, b: V3) -> V3 {
        if self.material.is_original() {
            self.radiance_original(s)
        } else {
            self.radiance_general(s, t, b, LaneMask::ALL)
        }
    }

    /// The original shader: isotropic GGX, no filter. Keep its operations as they are:
    /// the goldens and the WGSL cross-check depend on every rounding.
    #[inline(always)]
    fn radiance_original<L: PerQuad>(&self, s: &Surface<L>) -> V3<L> {
        self.radiance_original_with(s, self.base_color_lanes(s.uv))
    }

    /// [`Self::radiance_original`] with the base colour given (a deferred lighting
    /// pass reads it from the G-buffer).
    #[inline]
    pub(crate) fn radiance_original_base(&self, s: &Surface, base: V3) -> V3 {
        self.radiance_original_with(s, base)
    }

    #[inline(always)]
    fn radiance_original_with<L: PerQuad>(&self, s: &Surface<L>, base: V3<L>) -> V3<L> {
        let n = s.normal;
        let v = normalize_or(V3::splat(self.eye) - s.position, n);
        let m = &self.material;
        let metallic = L::splat(m.metallic);
        let f0 = V3::splat(Vec3::splat(m.specular)) * (L::ONE - metallic) + base * metallic;
        let alpha = L::splat(m.roughness);
        let diffuse = base * lambert(L::ONE - metallic);
        let mut c = base * V3::splat(self.ambient);
        for light in self.lights {
            let (l, e) = light.incident(s.position);
            let h = normalize_or(l + v, n);
            let ndl = n.dot(l).at_least(0.0);
            let ndv = n.dot(v).at_least(1e-4);
            let ndh = n.dot(h).at_least(0.0);
            let vdh = v.dot(h).at_least(0.0);
            let spec = d_ggx(ndh, alpha) * v_smith_ggx_correlated(ndl, ndv, alpha);
            let f = V3::new(
                f_schlick(f0.x, vdh),
                f_schlick(f0.y, vdh),
                f_schlick(f0.z, vdh),
            );
            c = c + (diffuse + f * spec) * e * ndl;
        }
        c
    }

    /// The general shader: the material's NDF with its roughness matrix, widened per
    /// light by the material's specular antialiasing filter; a normal map first
    /// perturbs the normal and frame and adds its variance. Glints are evaluated on
    /// `lanes` only (0 elsewhere): the other lanes' colour must not be used.
    fn radiance_general(&self, s: &Surface, t: V3, b: V3, lanes: LaneMask) -> V3 {
        let (s, t, b, sigma) = self.normal_mapped(s, t, b);
        let base = self.base_color_lanes(s.uv);
        self.radiance_general_with(&s, base, t, b, sigma, Lobe::Quad, lanes)
    }

    /// The general path as a deferred lighting pass runs it: the surface, base
    /// colour, frame and normal-map covariance from the G-buffer, the lobe filtered as
    /// `lobe` says. Materials with glints are refused before this runs.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub(crate) fn radiance_deferred(
        &self,
        s: &Surface,
        base: V3,
        t: V3,
        b: V3,
        sigma: Option<AlphaMatrix>,
        lobe: Lobe,
    ) -> V3 {
        self.radiance_general_with(s, base, t, b, sigma, lobe, LaneMask::ALL)
    }

    /// The surface and frame the normal map perturbs, and the map's slope covariance;
    /// without a normal map, the surface as it is.
    #[inline(always)]
    pub(crate) fn normal_mapped(
        &self,
        s: &Surface,
        t: V3,
        b: V3,
    ) -> (Surface, V3, V3, Option<AlphaMatrix>) {
        match (self.normal_map, self.material.normal_map) {
            (Some((map, sampler)), Some(params)) => {
                let sc = self.material.uv_scale;
                let uv = V2::new(s.uv.x * sc.x, s.uv.y * sc.y);
                let nm = if self.footprint_scale == 1.0 {
                    map.sample(&sampler, uv, params)
                } else {
                    let k = self.footprint_scale;
                    map.sample_grad(&sampler, uv, uv.ddx_fine() * k, uv.ddy_fine() * k, params)
                };
                let (n, t, b) = perturb_frame(s.normal, t, b, nm.normal);
                (Surface { normal: n, ..*s }, t, b, nm.sigma)
            }
            _ => (*s, t, b, None),
        }
    }

    /// [`Self::radiance_general`] in a given frame, with a slope covariance `sigma` to
    /// add (as `2 sigma`) to the squared alphas before the filter; `None` is the path
    /// without a normal map, operation for operation.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn radiance_general_with<L: PerQuad>(
        &self,
        s: &Surface<L>,
        base: V3<L>,
        t: V3<L>,
        b: V3<L>,
        sigma: Option<AlphaMatrix<L>>,
        lobe: Lobe<L>,
        lanes: L::Mask,
    ) -> V3<L> {
        let m = &self.material;
        let fixed = Branches {
            specular_aa: m.specular_aa,
            ndf: m.ndf,
            glints: m.glints.as_ref(),
        };
        self.radiance_general_fixed(fixed, s, base, t, b, sigma, lobe, lanes)
    }

    /// [`Self::radiance_general_with`] with the material's branches given: a
    /// specialised kernel ([`SmoothPairJob`]) passes them as constants, so that each of
    /// its copies holds one path.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn radiance_general_fixed<L: PerQuad>(
        &self,
        fixed: Branches<'_>,
        s: &Surface<L>,
        base: V3<L>,
        t: V3<L>,
        b: V3<L>,
        sigma: Option<AlphaMatrix<L>>,
        lobe: Lobe<L>,
        lanes: L::Mask,
    ) -> V3<L> {
        let u = LaneUniforms::new(self, base);
        self.radiance_general_uniform(fixed, &u, None, s, t, b, sigma, lobe, lanes)
    }

    /// [`Self::radiance_general_fixed`] with the per-material setup `u` given, and for
    /// a draw prepared ahead ([`StandardDraw`]) its first directional lights at the
    /// lanes `pre` ([`LaneLights`]): a pair kernel sets both up once a batch and reads
    /// them instead of recomputing them on every pair.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn radiance_general_uniform<L: PerQuad>(
        &self,
        fixed: Branches<'_>,
        u: &LaneUniforms<L>,
        pre: Option<&LaneLights<L>>,
        s: &Surface<L>,
        t: V3<L>,
        b: V3<L>,
        sigma: Option<AlphaMatrix<L>>,
        lobe: Lobe<L>,
        lanes: L::Mask,
    ) -> V3<L> {
        let Branches {
            specular_aa,
            ndf,
            glints,
        } = fixed;
        let n = s.normal;
        let v = normalize_or(u.eye - s.position, n);
        let m = &self.material;
        let (f0, diffuse, at2, ab2) = (u.f0, u.diffuse, u.at2, u.ab2);
        let ndv = n.dot(v).at_least(1e-4);
        let v_local = (v.dot(t), v.dot(b), ndv);
        // Glints read the footprint of the scaled uv (the same uv the texture sees).
        // (No closures on lane values here: a closure is a function of its own, which
        // need not be inlined into the AVX2 kernel, and compiled without AVX it calls
        // every F8 intrinsic out of line.)
        let glint_uv = if glints.is_some() {
            let sc = m.uv_scale;
            let uv = V2::new(s.uv.x * sc.x, s.uv.y * sc.y);
            let k = self.footprint_scale;
            Some((uv, scaled(uv.ddx_fine(), k), scaled(uv.ddy_fine(), k)))
        } else {
            None
        };
        let mut c = u.ambient;
        for (i, light) in self.lights.iter().enumerate() {
            let (l, e) = match pre {
                Some(LaneLights(p)) if i < PREPARED_LIGHTS => match p[i] {
                    Some(le) => le,
                    None => light.incident(s.position),
                },
                _ => light.incident(s.position),
            };
            let h = normalize_or(l + v, n);
            let ndl = n.dot(l).at_least(0.0);
            let ndh = n.dot(h).at_least(0.0);
            let vdh = v.dot(h).at_least(0.0);
            // The half vector is per light, and so is the filter.
            let k = self.footprint_scale;
            let a = match (&sigma, lobe) {
                (_, Lobe::Filtered(a)) => a,
                (None, Lobe::Quad) => specular_aa.filter_scaled(k, at2, ab2, h, n, t, b),
                (Some(sg), Lobe::Quad) => {
                    let a = AlphaMatrix {
                        xx: at2 + sg.xx * 2.0,
                        xy: sg.xy * 2.0,
                        yy: ab2 + sg.yy * 2.0,
                    };
                    specular_aa.filter_matrix_scaled(k, &a, h, n, t, b)
                }
                (None, Lobe::NormalSlopes(dn)) => {
                    let hl = V3::new(h.dot(t), h.dot(b), h.dot(n));
                    let moved = self.half_vector_moved(light, s.position, l, v, h, t, b, n, &dn);
                    let fp = FilterFootprint::from_normal_slopes(specular_aa, hl, &dn, moved);
                    specular_aa.filter_footprint(k, at2, ab2, &fp)
                }
                (Some(sg), Lobe::NormalSlopes(dn)) => {
                    let a = AlphaMatrix {
                        xx: at2 + sg.xx * 2.0,
                        xy: sg.xy * 2.0,
                        yy: ab2 + sg.yy * 2.0,
                    };
                    let hl = V3::new(h.dot(t), h.dot(b), h.dot(n));
                    let moved = self.half_vector_moved(light, s.position, l, v, h, t, b, n, &dn);
                    let fp = FilterFootprint::from_normal_slopes(specular_aa, hl, &dn, moved);
                    specular_aa.filter_matrix_footprint(k, &a, &fp)
                }
            };
            let h_local = (h.dot(t), h.dot(b), ndh);
            let l_local = (l.dot(t), l.dot(b), ndl);
            let spec = match (glints, glint_uv) {
                (Some(g), Some((uv, duv_dx, duv_dy))) => {
                    let input = GlintInput {
                        uv,
                        duv_dx,
                        duv_dy,
                        h: V3::new(h_local.0, h_local.1, h.dot(n)),
                        l_dot_h: Some(l.dot(h)),
                    };
                    // The filtered lobe (normal-map variance and NDF filter) is the
                    // glints' D_g (glints::filtered).
                    let smooth = if specular_aa.is_none() && sigma.is_none() {
                        None
                    } else {
                        Some(filtered_smooth(ndf, input.h, &a))
                    };
                    L::glint_d(g, &input, smooth, lanes) * ndf.visibility(l_local, v_local, &a)
                }
                // A filter without a normal map's covariance whose matrix is diagonal:
                // the same bits without the cross term's arithmetic.
                _ if sigma.is_none()
                    && !matches!(lobe, Lobe::Filtered(_))
                    && specular_aa.filters_diagonally() =>
                {
                    ndf.d_times_visibility_diag(h_local, l_local, v_local, &a)
                }
                // D and V clamp A once between them (the same bits as d() * visibility()).
                _ => ndf.d_times_visibility(h_local, l_local, v_local, &a),
            };
            let f = V3::new(
                f_schlick(f0.x, vdh),
                f_schlick(f0.y, vdh),
                f_schlick(f0.z, vdh),
            );
            c = c + (diffuse + f * spec) * e * ndl;
        }
        c
    }
}

impl StandardShader<'_> {
    /// The half vector's own change over the pixel, `ddx` and `ddy` in the frame `t`,
    /// `b`, `n`, as the surface point moves by the stored position derivatives: `dl =
    /// -(I - l l^T) dp / |x_l - p|` (0 for a directional light), `dv = -(I - v v^T) dp /
    /// |eye - p|`, `dh = (I - h h^T)(dl + dv) / |l + v|`, to first order.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(crate) fn half_vector_moved<L: Lanes>(
        &self,
        light: &ShaderLight,
        p: V3<L>,
        l: V3<L>,
        v: V3<L>,
        h: V3<L>,
        t: V3<L>,
        b: V3<L>,
        n: V3<L>,
        dn: &NormalSlopes<L>,
    ) -> (V3<L>, V3<L>) {
        let inv_l = match *light {
            ShaderLight::Point { position, .. } => {
                (V3::splat(position) - p).length().div_where_positive(1.0)
            }
            ShaderLight::Directional { .. } => L::ZERO,
        };
        let inv_v = (V3::splat(self.eye) - p).length().div_where_positive(1.0);
        let inv_w = (l + v).length().div_where_positive(1.0);
        let moved = |d: V2<L>| {
            let dp = t * d.x + b * d.y;
            let dl = (dp - l * l.dot(dp)) * -inv_l;
            let dv = (dp - v * v.dot(dp)) * -inv_v;
            let s = dl + dv;
            let dh = (s - h * h.dot(s)) * inv_w;
            V3::new(dh.dot(t), dh.dot(b), dh.dot(n))
        };
        (moved(dn.position_dx), moved(dn.position_dy))
    }

    /// The tangent frame at a quad: the mesh's tangents where the draw carries them,
    /// else one built from the normal, continuous over the quad.
    #[inline(always)]
    pub fn tangent_frame(q: &Quad, s: &Surface) -> (V3, V3) {
        let fallback = quad_tangent_frame(s.normal);
        if q.varyings[0].len() >= varyings::COUNT_WITH_TANGENT {
            let tangent = q.varying4(varyings::TANGENT);
            frame_from_tangent(s.normal, tangent.xyz(), tangent.w, fallback)
        } else {
            fallback
        }
    }

    /// What the glint method sees and returns at a quad for the first light (for the
    /// glint debug views and the inspector); `None` for materials without glints.
    pub fn glint_probe(&self, q: &Quad) -> Option<(GlintInput, GlintOutput)> {
        let g = self.material.glints.as_ref()?;
        let (input, filtered) = self.glint_first_light(q);
        let m = &self.material;
        Some(match filtered {
            None => (input, g.evaluate(&input)),
            Some(a) => (input, g.evaluate_filtered(&input, m.ndf, &a)),
        })
    }

    /// What the glint method draws with at a quad for the first light, in its cell
    /// space ([`GlintMaterial::cell_space`]: elongated cells made square), and the
    /// `D_g` per lane when the lobe is NDF-filtered (`None`: the method's own), so
    /// that `inspect` can redo each cell's draw as the shader made it.
    pub fn glint_cell_space(&self, q: &Quad) -> Option<(GlintParams, GlintInput, Option<F4>)> {
        let g = self.material.glints.as_ref()?;
        let (input, filtered) = self.glint_first_light(q);
        let smooth = filtered.map(|a| filtered_smooth(self.material.ndf, input.h, &a));
        let (params, input) = g.cell_space(&input).unwrap_or((g.params, input));
        Some((params, input, smooth))
    }

    /// The Zirr & Kaplanyan 2016 cells lane `l` of a quad visits for the first light,
    /// with each cell's draw as the shader made it (in cell space, with the filtered
    /// `D_g` where the lobe is filtered, `h` normalised, none below the horizon), in
    /// the kernel's order: their weighted mean is the lane's `D`. Empty for materials
    /// without glints and for Deliot & Belcour 2023 (whose cells have no single count).
    pub fn glint_cell_draws(&self, q: &Quad, l: usize) -> Vec<(Cell, CellDraw)> {
        let Some(g) = self.material.glints.as_ref() else {
            return Vec::new();
        };
        if !g.method.is_zirr_kaplanyan16() {
            return Vec::new();
        }
        let Some((params, input, smooth)) = self.glint_cell_space(q) else {
            return Vec::new();
        };
        if g.method == GlintMethod::ZirrKaplanyan16 {
            return published_cell_draws(&params, &input, smooth, l);
        }
        let biscale = zk::Biscale::new(&params);
        let h = input.h.lane(l);
        if !h.is_finite() || h.z <= zk::MIN_COS {
            return Vec::new();
        }
        let h = h.normalize();
        let fp = Footprint::new(input.uv.lane(l), input.duv_dx.lane(l), input.duv_dy.lane(l));
        let mut cells = Vec::new();
        fp.for_each_cell(|c| {
            let d = match smooth {
                None => zk::cell_draw(&params, &biscale, &c, h),
                Some(s) => {
                    // As the kernel: a non-finite or negative D_g draws 0.
                    let dg = s.0[l];
                    let dg = if dg.is_finite() && dg > 0.0 { dg } else { 0.0 };
                    zk::cell_draw_with_smooth(&params, &biscale, &c, h, dg)
                }
            };
            cells.push((c, d));
        });
        cells
    }

    /// The glint input of the first light and, when the material filters its lobe,
    /// the filtered alpha matrix on that light's half vector, as the shader computes
    /// them.
    /// The specular filter at a quad for the first light, with the operations of the
    /// shader's general path (normal map first): what it reads and what it returns, for
    /// the inspector. `None` without a light. The original path filters nothing: its
    /// squared alphas go through as they are.
    pub fn specular_filter_probe(&self, q: &Quad) -> Option<SpecularFilterProbe> {
        let light = self.lights.first()?;
        let m = &self.material;
        let s = Surface::from_quad(q);
        let (t, b) = if m.is_original() {
            quad_tangent_frame(s.normal)
        } else {
            Self::tangent_frame(q, &s)
        };
        let (s, t, b, sigma) = if m.is_original() {
            (s, t, b, None)
        } else {
            self.normal_mapped(&s, t, b)
        };
        let n = s.normal;
        let v = normalize_or(V3::splat(self.eye) - s.position, n);
        let h = normalize_or(light.incident(s.position).0 + v, n);
        let (alpha2, filtered) = if m.is_original() {
            let r2 = F4::splat(m.roughness * m.roughness);
            let a = AlphaMatrix::diag(r2, r2);
            (a, a)
        } else {
            let (at2, ab2) = m.alpha2();
            let (at2, ab2) = (F4::splat(at2), F4::splat(ab2));
            match sigma {
                None => (
                    AlphaMatrix::diag(at2, ab2),
                    m.specular_aa.filter(at2, ab2, h, n, t, b),
                ),
                Some(sg) => {
                    let a = AlphaMatrix {
                        xx: at2 + sg.xx * 2.0,
                        xy: sg.xy * 2.0,
                        yy: ab2 + sg.yy * 2.0,
                    };
                    (a, m.specular_aa.filter_matrix(&a, h, n, t, b))
                }
            }
        };
        Some(SpecularFilterProbe {
            h: V3::new(h.dot(t), h.dot(b), h.dot(n)),
            alpha2,
            filtered,
        })
    }

    fn glint_first_light(&self, q: &Quad) -> (GlintInput, Option<AlphaMatrix>) {
        let s = Surface::from_quad(q);
        let (t, b) = Self::tangent_frame(q, &s);
        // The normal map's frame and variance, as the shader's.
        let (s, t, b, sigma) = self.normal_mapped(&s, t, b);
        let n = s.normal;
        let v = normalize_or(V3::splat(self.eye) - s.position, n);
        let l = match self.lights.first() {
            Some(light) => light.incident(s.position).0,
            None => v,
        };
        let h = normalize_or(l + v, n);
        let sc = self.material.uv_scale;
        let uv = V2::new(s.uv.x * sc.x, s.uv.y * sc.y);
        let k = self.footprint_scale;
        let input = GlintInput {
            uv,
            duv_dx: scaled(uv.ddx_fine(), k),
            duv_dy: scaled(uv.ddy_fine(), k),
            h: V3::new(h.dot(t), h.dot(b), h.dot(n)),
            l_dot_h: Some(l.dot(h)),
        };
        let m = &self.material;
        if m.specular_aa.is_none() && sigma.is_none() {
            return (input, None);
        }
        // As the shader: the lobe widened by the map's variance and filtered on this
        // light's half vector is D_g.
        let (at2, ab2) = m.alpha2();
        let (at2, ab2) = (F4::splat(at2), F4::splat(ab2));
        let a = match sigma {
            None => m.specular_aa.filter_scaled(k, at2, ab2, h, n, t, b),
            Some(sg) => {
                let a = AlphaMatrix {
                    xx: at2 + sg.xx * 2.0,
                    xy: sg.xy * 2.0,
                    yy: ab2 + sg.yy * 2.0,
                };
                m.specular_aa.filter_matrix_scaled(k, &a, h, n, t, b)
            }
        };
        (input, Some(a))
    }
}

/// The general path's per-material setup at the lanes: the same operations on the
/// same values whether a pair computes it or a draw prepares it ([`DrawUniforms`]).
#[derive(Clone, Copy)]
struct LaneUniforms<L> {
    f0: V3<L>,
    diffuse: V3<L>,
    /// The ambient term, `base * ambient`.
    ambient: V3<L>,
    at2: L,
    ab2: L,
    /// The eye position.
    eye: V3<L>,
}

impl<L: Lanes> LaneUniforms<L> {
    #[inline(always)]
    fn new(sh: &StandardShader<'_>, base: V3<L>) -> LaneUniforms<L> {
        let m = &sh.material;
        let metallic = L::splat(m.metallic);
        let f0 = V3::splat(Vec3::splat(m.specular)) * (L::ONE - metallic) + base * metallic;
        let (at2, ab2) = m.alpha2();
        let diffuse = base * lambert(L::ONE - metallic);
        LaneUniforms {
            f0,
            diffuse,
            ambient: base * V3::splat(sh.ambient),
            at2: L::splat(at2),
            ab2: L::splat(ab2),
            eye: V3::splat(sh.eye),
        }
    }
}

/// Directional lights whose direction a draw normalises once ([`DrawUniforms`]).
const PREPARED_LIGHTS: usize = 4;

/// What a draw of an untextured material fixes for every pair: the material's setup
/// at its base colour and the first directional lights' unit directions, computed
/// once in four lanes with the operations the pair kernel would run, so the same
/// bits.
#[derive(Clone, Copy, Debug)]
struct DrawUniforms {
    f0: Vec3,
    diffuse: Vec3,
    ambient: Vec3,
    at2: f32,
    ab2: f32,
    /// `-direction.normalize_or_zero()` of light `i` where it is directional.
    directions: [Vec3; PREPARED_LIGHTS],
}

impl DrawUniforms {
    fn new(sh: &StandardShader<'_>) -> DrawUniforms {
        let u = LaneUniforms::<F4>::new(sh, V3::splat(sh.material.base_color));
        let lane0 = |v: V3| Vec3::new(v.x.lane(0), v.y.lane(0), v.z.lane(0));
        let mut directions = [Vec3::ZERO; PREPARED_LIGHTS];
        for (d, light) in directions.iter_mut().zip(sh.lights) {
            if let ShaderLight::Directional { direction, .. } = *light {
                *d = -direction.normalize_or_zero();
            }
        }
        DrawUniforms {
            f0: lane0(u.f0),
            diffuse: lane0(u.diffuse),
            ambient: lane0(u.ambient),
            at2: u.at2.lane(0),
            ab2: u.ab2.lane(0),
            directions,
        }
    }

    #[inline(always)]
    fn lanes<L: Lanes>(&self, eye: Vec3) -> LaneUniforms<L> {
        LaneUniforms {
            f0: V3::splat(self.f0),
            diffuse: V3::splat(self.diffuse),
            ambient: V3::splat(self.ambient),
            at2: L::splat(self.at2),
            ab2: L::splat(self.ab2),
            eye: V3::splat(eye),
        }
    }

    /// [`ShaderLight::incident`] of the first directional lights at the lanes, their
    /// directions read where they were prepared (a directional light's is the same
    /// at every point).
    #[inline(always)]
    fn lane_lights<L: Lanes>(&self, lights: &[ShaderLight]) -> LaneLights<L> {
        let mut incident = [None; PREPARED_LIGHTS];
        for (i, (le, light)) in incident.iter_mut().zip(lights).enumerate() {
            if let ShaderLight::Directional { irradiance, .. } = *light {
                *le = Some((V3::splat(self.directions[i]), V3::splat(irradiance)));
            }
        }
        LaneLights(incident)
    }
}

/// The incident direction and irradiance of a draw's first lights at the lanes,
/// where a draw prepared them ([`DrawUniforms::lane_lights`]): a pair kernel reads
/// them instead of computing them on every pair.
#[derive(Clone, Copy)]
struct LaneLights<L>([Option<(V3<L>, V3<L>)>; PREPARED_LIGHTS]);

/// A [`StandardShader`] prepared for one draw: the specialised pair kernel its
/// material takes and that kernel's uniform setup are chosen and computed once,
/// where the draw starts, instead of on every pair of quads. It shades what its
/// shader shades, bit for bit.
pub struct StandardDraw<'a> {
    /// The shader.
    pub shader: StandardShader<'a>,
    #[cfg(target_arch = "x86_64")]
    kernel: Option<(crate::simd::SimdLevel, u8)>,
    // Read by the x86-64 pair kernels only.
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    uniforms: DrawUniforms,
}

impl<'a> StandardDraw<'a> {
    /// Prepares `shader` for a draw at the active [`crate::simd`] level.
    pub fn new(shader: StandardShader<'a>) -> StandardDraw<'a> {
        #[cfg(target_arch = "x86_64")]
        let kernel = {
            let level = crate::simd::level();
            if level >= crate::simd::SimdLevel::Avx2 {
                shader.material_kernel().map(|k| (level, k))
            } else {
                None
            }
        };
        StandardDraw {
            uniforms: DrawUniforms::new(&shader),
            #[cfg(target_arch = "x86_64")]
            kernel,
            shader,
        }
    }
}

impl FragmentShader for StandardDraw<'_> {
    #[inline]
    fn shade(&self, q: &Quad) -> V4 {
        self.shader.shade(q)
    }

    fn shade_pair(&self, a: &Quad, b: &Quad) -> [V4; 2] {
        #[cfg(target_arch = "x86_64")]
        if let Some((level, k)) = self.kernel {
            let tangents = |q: &Quad| q.varyings[0].len() >= varyings::COUNT_WITH_TANGENT;
            if k == ORIGINAL_KERNEL || !(tangents(a) || tangents(b)) {
                return smooth_pair(level, k, &self.shader, Some(&self.uniforms), a, b);
            }
        }
        self.shader.shade_pair(a, b)
    }

    /// The batch in one entry into the draw's pair kernel, which runs its pairs in a
    /// loop (the odd last quad paired with itself): the wrapper's checks, the kernel
    /// dispatch and its entry are paid once a batch, not once a pair. Same bits.
    fn shade_batch_kept(&self, quads: &[Quad], out: &mut [(V4, LaneMask)]) {
        #[cfg(target_arch = "x86_64")]
        if let Some((level, k)) = self.kernel {
            let tangents = |q: &Quad| q.varyings[0].len() >= varyings::COUNT_WITH_TANGENT;
            if k == ORIGINAL_KERNEL || !quads.iter().any(tangents) {
                return smooth_batch(level, k, &self.shader, Some(&self.uniforms), quads, out);
            }
        }
        crate::quad::shade_batch_in_pairs(self, quads, out)
    }
}

impl FragmentShader for StandardShader<'_> {
    fn shade(&self, q: &Quad) -> V4 {
        let s = Surface::from_quad(q);
        if self.material.is_original() {
            return self.radiance_original(&s).extend(F4::ONE);
        }
        let (t, b) = Self::tangent_frame(q, &s);
        // Nothing reads a helper lane's colour (it is not written, and the colour is
        // not differentiated), so the glints skip helper lanes: 18-57% of the lanes
        // of the glint table's scenes. The live lanes' bits are unchanged.
        self.radiance_general(&s, t, b, q.live).extend(F4::ONE)
    }

    /// Both quads' arithmetic in `F8`s, compiled for the active [`crate::simd`]
    /// level (one AVX2 register holds both quads); the per-quad parts (varyings,
    /// tangent frame, normal map, texture, glints) run a quad at a time. Every lane
    /// computes what [`FragmentShader::shade`] computes, bit for bit.
    fn shade_pair(&self, a: &Quad, b: &Quad) -> [V4; 2] {
        #[cfg(target_arch = "x86_64")]
        {
            let level = crate::simd::level();
            if level >= crate::simd::SimdLevel::Avx2 {
                // F8 needs AVX: only made at these levels (crate::wide).
                if let Some(k) = self.smooth_kernel(a, b) {
                    return smooth_pair(level, k, self, None, a, b);
                }
                return crate::simd::dispatch(level, PairJob { shader: self, a, b });
            }
        }
        [self.shade(a), self.shade(b)]
    }
}

/// [`StandardShader`] on two quads, as a [`crate::simd::Kernel`]; dispatched at
/// [`crate::simd::SimdLevel::Avx2`] or above only.
#[cfg(target_arch = "x86_64")]
struct PairJob<'s, 'q, 'a> {
    shader: &'s StandardShader<'a>,
    a: &'q Quad<'q>,
    b: &'q Quad<'q>,
}

#[cfg(target_arch = "x86_64")]
impl crate::simd::Kernel for PairJob<'_, '_, '_> {
    type Output = [V4; 2];
    #[inline(always)]
    fn run(self) -> [V4; 2] {
        let (sh, qa, qb) = (self.shader, self.a, self.b);
        let m = &sh.material;
        let tangents = |q: &Quad| q.varyings[0].len() >= varyings::COUNT_WITH_TANGENT;
        let mapped = sh.normal_map.is_some() && m.normal_map.is_some();
        let c = if m.is_original() {
            sh.radiance_original(&Surface::from_pair(qa, qb))
        } else if !mapped && !tangents(qa) && !tangents(qb) {
            // The frame from the normal and no normal map: the whole quad setup in
            // eight lanes too (what tangent_frame and normal_mapped do, lane for lane).
            let s = Surface::from_pair(qa, qb);
            let (t, b) = quad_tangent_frame_pair(s.normal);
            let base = sh.base_color_lanes(s.uv);
            let lanes = PairMask::join(qa.live, qb.live);
            sh.radiance_general_with(&s, base, t, b, None, Lobe::Quad, lanes)
        } else {
            let (sa, sb) = (Surface::from_quad(qa), Surface::from_quad(qb));
            let (ta, ba) = StandardShader::tangent_frame(qa, &sa);
            let (tb, bb) = StandardShader::tangent_frame(qb, &sb);
            let (sa, ta, ba, sigma_a) = sh.normal_mapped(&sa, ta, ba);
            let (sb, tb, bb, sigma_b) = sh.normal_mapped(&sb, tb, bb);
            let sigma = match (sigma_a, sigma_b) {
                (Some(x), Some(y)) => Some(AlphaMatrix::join(&x, &y)),
                (None, None) => None,
                // A normal map gives both quads a covariance or neither (its filtering
                // is the material's); were it not so, one quad at a time is exact too.
                _ => return [sh.shade(qa), sh.shade(qb)],
            };
            let s = Surface::join(&sa, &sb);
            let base = sh.base_color_lanes(s.uv);
            sh.radiance_general_with(
                &s,
                base,
                V3::join(ta, tb),
                V3::join(ba, bb),
                sigma,
                Lobe::Quad,
                PairMask::join(qa.live, qb.live),
            )
        };
        let (ca, cb) = c.split();
        [ca.extend(F4::ONE), cb.extend(F4::ONE)]
    }
}

impl StandardShader<'_> {
    /// The specialised kernel for a pair, where one fits: the original path without a
    /// texture ([`OriginalPairJob`]), or the general path with no glints, no normal
    /// map, no base-colour texture, and neither quad with mesh tangents, whose index
    /// is the NDF filter's and the NDF's ([`smooth_pair`]).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn smooth_kernel(&self, a: &Quad, b: &Quad) -> Option<u8> {
        let k = self.material_kernel()?;
        let tangents = |q: &Quad| q.varyings[0].len() >= varyings::COUNT_WITH_TANGENT;
        if k != ORIGINAL_KERNEL && (tangents(a) || tangents(b)) {
            return None;
        }
        Some(k)
    }

    /// [`Self::smooth_kernel`] as the material alone decides it: the general kernels
    /// also need neither quad to carry mesh tangents.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn material_kernel(&self) -> Option<u8> {
        let m = &self.material;
        if m.is_original() && self.base_color_texture.is_none() {
            return Some(ORIGINAL_KERNEL);
        }
        if m.is_original()
            || m.glints.is_some()
            || m.normal_map.is_some()
            || self.base_color_texture.is_some()
        {
            return None;
        }
        let aa = match m.specular_aa {
            SpecularAa::None => 0,
            SpecularAa::Kaplanyan16 { .. } => 1,
            SpecularAa::Tokuyoshi19 => 2,
            SpecularAa::Tokuyoshi21 {
                axis_aligned: false,
            } => 3,
            SpecularAa::Tokuyoshi21 { axis_aligned: true } => 4,
            SpecularAa::NormalVariance { .. } => 5,
        };
        Some(aa * 2 + (m.ndf == Ndf::Beckmann) as u8)
    }
}

/// What runs on the specialised pair kernel that [`with_pair_kernel`] picks: one pair
/// ([`smooth_pair`]) or a batch ([`smooth_batch`]).
#[cfg(target_arch = "x86_64")]
trait WithPairKernel {
    type Output;
    fn run<P: PairKernel>(self, pair: P) -> Self::Output;
}

/// Hands `w` the specialised kernel `k` ([`StandardShader::smooth_kernel`]) as a
/// [`PairKernel`] type, so each kernel is compiled on its own.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn with_pair_kernel<W: WithPairKernel>(
    k: u8,
    shader: &StandardShader<'_>,
    pre: Option<&DrawUniforms>,
    w: W,
) -> W::Output {
    macro_rules! run {
        ($aa:literal, $beckmann:literal) => {
            w.run(SmoothPairs::<$aa, $beckmann> { shader, pre })
        };
    }
    match k {
        0 => run!(0, false),
        1 => run!(0, true),
        2 => run!(1, false),
        3 => run!(1, true),
        4 => run!(2, false),
        5 => run!(2, true),
        6 => run!(3, false),
        7 => run!(3, true),
        8 => run!(4, false),
        9 => run!(4, true),
        10 => run!(5, false),
        11 => run!(5, true),
        _ => w.run(OriginalPairs { shader }),
    }
}

/// Runs the specialised kernel `k` ([`StandardShader::smooth_kernel`]) on a pair.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn smooth_pair(
    level: crate::simd::SimdLevel,
    k: u8,
    shader: &StandardShader<'_>,
    pre: Option<&DrawUniforms>,
    a: &Quad,
    b: &Quad,
) -> [V4; 2] {
    struct OnePair<'q, 'v, P> {
        a: &'q Quad<'v>,
        b: &'q Quad<'v>,
        pair: P,
    }
    impl<P: PairKernel> crate::simd::Kernel for OnePair<'_, '_, P> {
        type Output = [V4; 2];
        #[inline(always)]
        fn run(self) -> [V4; 2] {
            self.pair.pair(&self.pair.batch(), self.a, self.b)
        }
    }
    struct Run<'q, 'v> {
        level: crate::simd::SimdLevel,
        a: &'q Quad<'v>,
        b: &'q Quad<'v>,
    }
    impl WithPairKernel for Run<'_, '_> {
        type Output = [V4; 2];
        #[inline(always)]
        fn run<P: PairKernel>(self, pair: P) -> [V4; 2] {
            let (a, b) = (self.a, self.b);
            crate::simd::dispatch(self.level, OnePair { a, b, pair })
        }
    }
    with_pair_kernel(k, shader, pre, Run { level, a, b })
}

/// [`smooth_pair`] over a batch (`out[i]` for `quads[i]`), in one dispatch
/// ([`BatchJob`]).
#[cfg(target_arch = "x86_64")]
fn smooth_batch(
    level: crate::simd::SimdLevel,
    k: u8,
    shader: &StandardShader<'_>,
    pre: Option<&DrawUniforms>,
    quads: &[Quad],
    out: &mut [(V4, LaneMask)],
) {
    struct Run<'q, 'o, 'v> {
        level: crate::simd::SimdLevel,
        quads: &'q [Quad<'v>],
        out: &'o mut [(V4, LaneMask)],
    }
    impl WithPairKernel for Run<'_, '_, '_> {
        type Output = ();
        #[inline(always)]
        fn run<P: PairKernel>(self, pair: P) {
            let (quads, out) = (self.quads, self.out);
            crate::simd::dispatch(self.level, BatchJob { quads, out, pair })
        }
    }
    with_pair_kernel(k, shader, pre, Run { level, quads, out })
}

/// One pair kernel, for [`BatchJob`] (a trait with always-inlined methods, not a
/// closure: a closure is a function of its own, which need not be inlined into the
/// AVX2 kernel).
#[cfg(target_arch = "x86_64")]
trait PairKernel {
    /// What the kernel's pairs share, set up once a batch (in the kernel's lanes)
    /// rather than once a pair.
    type Batch;
    fn batch(&self) -> Self::Batch;
    fn pair(&self, batch: &Self::Batch, a: &Quad, b: &Quad) -> [V4; 2];
}

/// [`SmoothPairJob`] as a [`PairKernel`].
#[cfg(target_arch = "x86_64")]
struct SmoothPairs<'s, 'a, const AA: u8, const BECKMANN: bool> {
    shader: &'s StandardShader<'a>,
    pre: Option<&'s DrawUniforms>,
}

#[cfg(target_arch = "x86_64")]
impl<const AA: u8, const BECKMANN: bool> PairKernel for SmoothPairs<'_, '_, AA, BECKMANN> {
    /// The material's setup and the prepared lights at the lanes, and the filter
    /// with its parameters.
    type Batch = (LaneUniforms<F8>, Option<LaneLights<F8>>, SpecularAa);
    #[inline(always)]
    fn batch(&self) -> Self::Batch {
        let sh = self.shader;
        let u = match self.pre {
            Some(p) => p.lanes(sh.eye),
            None => LaneUniforms::new(sh, V3::splat(sh.material.base_color)),
        };
        // A match, not Option::map: no closure on lane values (see
        // `radiance_general_uniform`).
        #[allow(clippy::manual_map)]
        let lights = match self.pre {
            Some(p) => Some(p.lane_lights(sh.lights)),
            None => None,
        };
        (u, lights, SmoothPairJob::<AA, BECKMANN>::specular_aa(sh))
    }
    #[inline(always)]
    fn pair(&self, (u, lights, specular_aa): &Self::Batch, a: &Quad, b: &Quad) -> [V4; 2] {
        use crate::simd::Kernel;
        SmoothPairJob::<AA, BECKMANN> {
            shader: self.shader,
            lights: lights.as_ref(),
            u,
            specular_aa: *specular_aa,
            a,
            b,
        }
        .run()
    }
}

/// [`OriginalPairJob`] as a [`PairKernel`].
#[cfg(target_arch = "x86_64")]
struct OriginalPairs<'s, 'a> {
    shader: &'s StandardShader<'a>,
}

#[cfg(target_arch = "x86_64")]
impl PairKernel for OriginalPairs<'_, '_> {
    type Batch = ();
    #[inline(always)]
    fn batch(&self) {}
    #[inline(always)]
    fn pair(&self, _: &(), a: &Quad, b: &Quad) -> [V4; 2] {
        use crate::simd::Kernel;
        OriginalPairJob {
            shader: self.shader,
            a,
            b,
        }
        .run()
    }
}

/// A pair kernel over a batch, as one [`crate::simd::Kernel`]: the pairs in order,
/// the last of an odd batch paired with itself (its first half kept: a lane's bits
/// do not depend on the other quad of its pair).
#[cfg(target_arch = "x86_64")]
struct BatchJob<'q, 'o, 'v, P> {
    quads: &'q [Quad<'v>],
    out: &'o mut [(V4, LaneMask)],
    pair: P,
}

#[cfg(target_arch = "x86_64")]
impl<P: PairKernel> crate::simd::Kernel for BatchJob<'_, '_, '_, P> {
    type Output = ();
    #[inline(always)]
    fn run(self) {
        let (quads, out) = (self.quads, self.out);
        let n = quads.len().min(out.len());
        let batch = self.pair.batch();
        let mut i = 0;
        while i + 1 < n {
            let [x, y] = self.pair.pair(&batch, &quads[i], &quads[i + 1]);
            out[i] = (x, LaneMask::ALL);
            out[i + 1] = (y, LaneMask::ALL);
            i += 2;
        }
        if i < n {
            let [x, _] = self.pair.pair(&batch, &quads[i], &quads[i]);
            out[i] = (x, LaneMask::ALL);
        }
    }
}

/// [`StandardShader::smooth_kernel`]'s index of [`OriginalPairJob`].
#[cfg(target_arch = "x86_64")]
const ORIGINAL_KERNEL: u8 = 12;

/// [`PairJob`] for an original material without a texture: the original path alone,
/// in its own small copy (the general pair kernel holds every path, and its registers
/// spill for all of them).
#[cfg(target_arch = "x86_64")]
struct OriginalPairJob<'s, 'q, 'a> {
    shader: &'s StandardShader<'a>,
    a: &'q Quad<'q>,
    b: &'q Quad<'q>,
}

#[cfg(target_arch = "x86_64")]
impl crate::simd::Kernel for OriginalPairJob<'_, '_, '_> {
    type Output = [V4; 2];
    #[inline(always)]
    fn run(self) -> [V4; 2] {
        let s = Surface::from_pair(self.a, self.b);
        let base = V3::splat(self.shader.material.base_color);
        let (ca, cb) = self.shader.radiance_original_with(&s, base).split();
        [ca.extend(F4::ONE), cb.extend(F4::ONE)]
    }
}

/// [`PairJob`] for one material kind: the general path without glints, normal map,
/// texture or mesh tangents, with the NDF filter `AA` (the index of
/// [`StandardShader::smooth_kernel`]) and the NDF (`BECKMANN`) fixed, so that each copy
/// is compiled for one filter and one NDF and nothing else. The quads' setup runs in
/// eight lanes as well ([`Surface::from_pair`], [`quad_tangent_frame_pair`]). Its
/// bits are `PairJob`'s: it runs the same functions with the same values, only with
/// the branches decided.
#[cfg(target_arch = "x86_64")]
struct SmoothPairJob<'s, 'q, 'a, const AA: u8, const BECKMANN: bool> {
    shader: &'s StandardShader<'a>,
    /// The draw's prepared lights, if it was prepared ([`StandardDraw`]).
    lights: Option<&'s LaneLights<F8>>,
    /// The material's setup at the lanes, from the draw's [`DrawUniforms`] where it
    /// was prepared, else from the shader.
    u: &'s LaneUniforms<F8>,
    /// [`Self::specular_aa`].
    specular_aa: SpecularAa,
    a: &'q Quad<'q>,
    b: &'q Quad<'q>,
}

#[cfg(target_arch = "x86_64")]
impl<const AA: u8, const BECKMANN: bool> SmoothPairJob<'_, '_, '_, AA, BECKMANN> {
    /// The material's filter as the variant `AA` with its parameters: its
    /// discriminant a constant.
    #[inline(always)]
    fn specular_aa(sh: &StandardShader<'_>) -> SpecularAa {
        let aa = sh.material.specular_aa;
        match AA {
            0 => SpecularAa::None,
            1 => SpecularAa::Kaplanyan16 {
                clamp: match aa {
                    SpecularAa::Kaplanyan16 { clamp } => clamp,
                    _ => super::specular_aa::KAPLANYAN16_CLAMP,
                },
            },
            2 => SpecularAa::Tokuyoshi19,
            3 => SpecularAa::Tokuyoshi21 {
                axis_aligned: false,
            },
            4 => SpecularAa::Tokuyoshi21 { axis_aligned: true },
            _ => match aa {
                SpecularAa::NormalVariance { sigma2, factor } => {
                    SpecularAa::NormalVariance { sigma2, factor }
                }
                _ => SpecularAa::NORMAL_VARIANCE,
            },
        }
    }
}

#[cfg(target_arch = "x86_64")]
impl<const AA: u8, const BECKMANN: bool> crate::simd::Kernel
    for SmoothPairJob<'_, '_, '_, AA, BECKMANN>
{
    type Output = [V4; 2];
    #[inline(always)]
    fn run(self) -> [V4; 2] {
        let (sh, qa, qb) = (self.shader, self.a, self.b);
        let fixed = Branches {
            specular_aa: self.specular_aa,
            ndf: if BECKMANN { Ndf::Beckmann } else { Ndf::Ggx },
            glints: None,
        };
        let s = Surface::from_pair(qa, qb);
        let (t, b) = quad_tangent_frame_pair(s.normal);
        let lanes = PairMask::join(qa.live, qb.live);
        let c = sh.radiance_general_uniform(
            fixed,
            self.u,
            self.lights,
            &s,
            t,
            b,
            None,
            Lobe::Quad,
            lanes,
        );
        let (ca, cb) = c.split();
        [ca.extend(F4::ONE), cb.extend(F4::ONE)]
    }
}

/// The published kernel's cells of lane `l` as [`Cell`]s and [`CellDraw`]s: a cell's
/// weight is its grid's blend weight times its coverage over the grid's coverage
/// sum, so the weighted mean is the lane's `D` ([`zk::published::lane_visit`]).
fn published_cell_draws(
    params: &GlintParams,
    input: &GlintInput,
    smooth: Option<F4>,
    l: usize,
) -> Vec<(Cell, CellDraw)> {
    let cells = zk::published::lane_cells(params, input, smooth, l);
    let sum = |level: i32| -> f64 {
        cells
            .iter()
            .filter(|c| c.level == level)
            .map(|c| c.coverage)
            .sum()
    };
    cells
        .iter()
        .map(|c| {
            let s = sum(c.level);
            let weight = if s > 0.0 {
                (c.grid_weight * c.coverage / s) as f32
            } else {
                0.0
            };
            let cell = Cell {
                level: c.level,
                ix: c.ix,
                iy: c.iy,
                weight,
            };
            let draw = CellDraw {
                expected: c.expected as f32,
                n: c.trials as f32,
                p: c.p as f32,
                count: c.count as f32,
                d: c.d as f32,
            };
            (cell, draw)
        })
        .collect()
}

/// What the standard shader computes a quad at a time even when it shades two: the
/// texture filter (its LOD and anisotropy are per quad, and it is a
/// [`crate::simd::Kernel`] of its own) and the glints (their footprints, cells and
/// early exits are per quad). [`F4`] runs them as they are; [`F8`] splits, runs each
/// quad and joins.
trait PerQuad: Lanes {
    /// `tex.sample(sampler, uv)`, the uv derivatives times `scale`.
    fn sample(tex: &Texture, sampler: &Sampler, uv: V2<Self>, scale: f32) -> V4<Self>;
    /// The glint method's `D` on `lanes` (0 elsewhere).
    fn glint_d(
        g: &GlintMaterial,
        input: &GlintInput<Self>,
        smooth: Option<Self>,
        lanes: Self::Mask,
    ) -> Self;
}

impl PerQuad for F4 {
    #[inline(always)]
    fn sample(tex: &Texture, sampler: &Sampler, uv: V2, scale: f32) -> V4 {
        if scale == 1.0 {
            tex.sample(sampler, uv)
        } else {
            tex.sample_grad(sampler, uv, uv.ddx_fine() * scale, uv.ddy_fine() * scale)
        }
    }
    #[inline(always)]
    fn glint_d(g: &GlintMaterial, input: &GlintInput, smooth: Option<F4>, lanes: LaneMask) -> F4 {
        g.evaluate_lanes(input, smooth, lanes).d
    }
}

#[cfg(target_arch = "x86_64")]
impl PerQuad for F8 {
    #[inline(always)]
    fn sample(tex: &Texture, sampler: &Sampler, uv: V2<F8>, scale: f32) -> V4<F8> {
        let (a, b) = uv.split();
        V4::join(
            <F4 as PerQuad>::sample(tex, sampler, a, scale),
            <F4 as PerQuad>::sample(tex, sampler, b, scale),
        )
    }
    #[inline(always)]
    fn glint_d(
        g: &GlintMaterial,
        input: &GlintInput<F8>,
        smooth: Option<F8>,
        lanes: PairMask,
    ) -> F8 {
        let (ia, ib) = input.split();
        let (sa, sb) = match smooth {
            Some(s) => {
                let (a, b) = s.split();
                (Some(a), Some(b))
            }
            None => (None, None),
        };
        let (la, lb) = lanes.split();
        F8::join(
            g.evaluate_lanes(&ia, sa, la).d,
            g.evaluate_lanes(&ib, sb, lb).d,
        )
    }
}
