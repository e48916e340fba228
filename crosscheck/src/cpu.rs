//! The debug modes of `shader.wgsl`, rendered by quadraster: per-object shaders that
//! pack exactly what the WGSL packs ([`crate::modes::pack`]), drawn with
//! `render::draw_scene` into targets cleared to zero (as the wgpu side clears its
//! colour attachment). The shaded modes take the
//! tangent frame as quadraster's `FragmentShader::shade` does (mesh tangents where the
//! draw has them) and keep the material's glints.

use quadraster::quad::{Quad, F4, V3, V4};
use quadraster::raster::{DrawOptions, PipelineState};
use quadraster::render::{self, PreparedScene};
use quadraster::shading::brdf::f_schlick;
use quadraster::shading::frame::normalize_or;
use quadraster::shading::glints::zirr_kaplanyan16::evaluate_lane;
use quadraster::shading::glints::{GlintMaterial, GlintMethod};
use quadraster::shading::specular_aa::quad_tangent_frame;
use quadraster::shading::standard::{StandardShader, Surface};
use quadraster::target::Target;

use crate::gpu::{GlintSample, MODE_COUNT};
use crate::modes::{count_sum, pack};

/// quadraster's glint method on one sample: `(D, count sum, cells, level)`, the
/// layout of [`crate::gpu::GpuContext::eval_glints`].
pub fn eval_glint(g: &GlintMaterial, s: &GlintSample) -> [f32; 4] {
    let (uv, dx, dy, h) = (
        glam::Vec2::from(s.uv),
        glam::Vec2::from(s.duv_dx),
        glam::Vec2::from(s.duv_dy),
        glam::Vec3::from(s.h),
    );
    let (d, cells, level) = evaluate_lane(&g.params, uv, dx, dy, h);
    [d, count_sum(g, uv, dx, dy, h), cells as f32, level]
}

/// Per pixel, the glint input quadraster's shader builds at the first light
/// (`StandardShader::glint_probe`) and the object's index, for the pixels of
/// Zirr & Kaplanyan 2016 glint materials; `None` elsewhere.
pub fn render_glint_inputs(
    ctx: &PreparedScene<'_>,
) -> Result<Vec<Option<(usize, GlintSample)>>, quadraster::Error> {
    let (w, h) = (ctx.scene.width, ctx.scene.height);
    let state = PipelineState::default();
    let mut passes = Vec::new();
    for pass in 0..3 {
        let mut target = Target::new(w, h, [-1.0; 4]);
        render::draw_scene(
            ctx,
            &mut target,
            &state,
            |i| {
                let shader = ctx.standard_shader(ctx.scene.objects[i].material);
                Box::new(move |q: &Quad| {
                    let none = V4::new(F4::splat(-1.0), F4::ZERO, F4::ZERO, F4::ZERO);
                    let zk = shader
                        .material
                        .glints
                        .is_some_and(|g| g.method == GlintMethod::ZirrKaplanyan16Stable);
                    let Some((g, _)) = shader.glint_probe(q).filter(|_| zk) else {
                        return none;
                    };
                    match pass {
                        0 => V4::new(g.uv.x, g.uv.y, g.duv_dx.x, g.duv_dx.y),
                        1 => V4::new(g.duv_dy.x, g.duv_dy.y, g.h.x, g.h.y),
                        _ => V4::new(F4::splat(i as f32), g.h.z, F4::ZERO, F4::ZERO),
                    }
                })
            },
            DrawOptions::default(),
        )?;
        passes.push(target.resolve_color().pixels);
    }
    Ok((0..(w * h) as usize)
        .map(|i| {
            let (a, b, c) = (passes[0][i], passes[1][i], passes[2][i]);
            (c[0] >= 0.0).then(|| {
                (
                    c[0] as usize,
                    GlintSample {
                        uv: [a[0], a[1]],
                        duv_dx: [a[2], a[3]],
                        duv_dy: [b[0], b[1]],
                        h: [b[2], b[3], c[1]],
                    },
                )
            })
        })
        .collect())
}

/// Geometry behind each pixel, for the tolerances (not compared): `(object index,
/// triangle index, sum |b_i| over this lane and its x neighbour, the same with its y
/// neighbour)`, `b` the screen-space barycentrics of the quad's lanes. Uncovered: -1.
pub fn render_geometry(ctx: &PreparedScene<'_>) -> Result<Vec<[f32; 4]>, quadraster::Error> {
    let (w, h) = (ctx.scene.width, ctx.scene.height);
    let mut target = Target::new(w, h, [-1.0; 4]);
    render::draw_scene(
        ctx,
        &mut target,
        &PipelineState::default(),
        |i| {
            Box::new(move |q: &Quad| {
                let sum = q.bary_linear[0].abs() + q.bary_linear[1].abs() + q.bary_linear[2].abs();
                let s = sum.0;
                V4::new(
                    F4::splat(i as f32),
                    F4::splat(q.primitive_id as f32),
                    F4::new(s[0] + s[1], s[1] + s[0], s[2] + s[3], s[3] + s[2]),
                    F4::new(s[0] + s[2], s[1] + s[3], s[2] + s[0], s[3] + s[1]),
                )
            })
        },
        DrawOptions::default(),
    )?;
    Ok(target.resolve_color().pixels)
}

/// Error of one lane's filter input (a component of h or n in the tangent frame)
/// between the two sides, in ulp of 1: the inputs are unit vectors through a few
/// normalisations and dots (lavapipe's sqrt and normalize are not correctly rounded),
/// the value bound of [`crate::compare::VALUE_ULPS`].
pub const FILTER_INPUT_ULPS: f32 = crate::compare::VALUE_ULPS;

/// First-order bound on the colour difference a filter's inputs cause, per pixel and
/// channel: the filtered roughness depends on fine derivatives of h (or n), whose
/// rounding differs between the sides by up to [`FILTER_INPUT_ULPS`] per lane and
/// component. Each of the 8 inputs (4 lanes x 2 tangent-frame components) is moved by
/// that alone, the filter re-run, and `|D V(A') - D V(A)| F e n.l` summed over inputs
/// and lights (|sum of partials x errors| <= sum of |partial| x |error|). This is D's
/// (and Smith's) sensitivity to alpha times the alpha error, evaluated at the pixel
/// instead of bounded in closed form (a 2x2 filtered matrix has no useful closed
/// bound). D and V take the unmoved h: their own rounding is the n.h term. Zero for the
/// original path and for `SpecularAa::None`. Quadraster's values give the sensitivity
/// only, never a gradient.
pub fn render_filter_bound(ctx: &PreparedScene<'_>) -> Result<Vec<[f32; 4]>, quadraster::Error> {
    let (w, h) = (ctx.scene.width, ctx.scene.height);
    let mut target = Target::new(w, h, [0.0; 4]);
    let eps = FILTER_INPUT_ULPS * f32::EPSILON;
    render::draw_scene(
        ctx,
        &mut target,
        &PipelineState::default(),
        |i| {
            let shader = ctx.standard_shader(ctx.scene.objects[i].material);
            Box::new(move |q: &Quad| {
                let m = &shader.material;
                if m.is_original() || m.specular_aa.is_none() {
                    return V4::new(F4::ZERO, F4::ZERO, F4::ZERO, F4::ZERO);
                }
                let s = Surface::from_quad(q);
                let n = s.normal;
                let (t, b) = quad_tangent_frame(n);
                let v = normalize_or(V3::splat(shader.eye) - s.position, n);
                let base = V3::splat(m.base_color);
                let metallic = F4::splat(m.metallic);
                let f0 =
                    V3::splat(glam::Vec3::splat(m.specular)) * (1.0 - metallic) + base * metallic;
                let (at2, ab2) = m.alpha2();
                let (at2, ab2) = (F4::splat(at2), F4::splat(ab2));
                let ndv = n.dot(v).max(F4::splat(1e-4));
                let v_local = (v.dot(t), v.dot(b), ndv);
                let normal_input = matches!(
                    m.specular_aa,
                    quadraster::shading::specular_aa::SpecularAa::NormalVariance { .. }
                );
                let mut bound = V3::splat(glam::Vec3::ZERO);
                for light in shader.lights {
                    let (l, e) = light.incident(s.position);
                    let hv = normalize_or(l + v, n);
                    let ndl = n.dot(l).max(F4::ZERO);
                    let ndh = n.dot(hv).max(F4::ZERO);
                    let vdh = v.dot(hv).max(F4::ZERO);
                    let h_local = (hv.dot(t), hv.dot(b), ndh);
                    let l_local = (l.dot(t), l.dot(b), ndl);
                    let spec = |a| m.ndf.d(h_local, &a) * m.ndf.visibility(l_local, v_local, &a);
                    let spec0 = spec(m.specular_aa.filter(at2, ab2, hv, n, t, b));
                    let mut sum = F4::ZERO;
                    for lane in 0..4 {
                        for dir in [t, b] {
                            let mut k = [0.0f32; 4];
                            k[lane] = eps;
                            let d = dir * F4(k);
                            let a = if normal_input {
                                m.specular_aa.filter(at2, ab2, hv, n + d, t, b)
                            } else {
                                m.specular_aa.filter(at2, ab2, hv + d, n, t, b)
                            };
                            sum += (spec(a) - spec0).abs();
                        }
                    }
                    let f = V3::new(
                        f_schlick(f0.x, vdh),
                        f_schlick(f0.y, vdh),
                        f_schlick(f0.z, vdh),
                    );
                    bound = bound + f * sum * e * ndl;
                }
                bound.extend(F4::ZERO)
            })
        },
        DrawOptions::default(),
    )?;
    Ok(target.resolve_color().pixels)
}

/// Renders `modes` with quadraster; row-major, top row first, uncovered pixels zero.
/// Base-colour textures are off (`base_color_texture: None`), as on the wgpu side.
pub fn render_modes(
    ctx: &PreparedScene<'_>,
    modes: &[u32],
) -> Result<Vec<Vec<[f32; 4]>>, quadraster::Error> {
    let (w, h) = (ctx.scene.width, ctx.scene.height);
    let state = PipelineState::default();
    modes
        .iter()
        .map(|&mode| {
            assert!(mode < MODE_COUNT, "mode {mode} out of range");
            let mut target = Target::new(w, h, [0.0; 4]);
            render::draw_scene(
                ctx,
                &mut target,
                &state,
                |i| {
                    let shader = StandardShader {
                        base_color_texture: None,
                        ..ctx.standard_shader(ctx.scene.objects[i].material)
                    };
                    Box::new(move |q: &Quad| pack(mode, q, ctx, &shader))
                },
                DrawOptions::default(),
            )?;
            Ok(target.resolve_color().pixels)
        })
        .collect()
}
