//! What each debug mode of `shader.wgsl`'s `fs_main` holds, on quadraster's two
//! shading sides: [`pack`], what quadraster's Rust shaders write for a mode, and
//! [`frame_shader`] / [`draw_shader`], the WGSL executor running `fs_main` itself with
//! the `Frame` and `Draw` uniforms set from the scene by field name (the bytes
//! `gpu.rs` uploads to lavapipe: `crosscheck::wgsl::check_uniforms` holds them to it).
//!
//! Free of wgpu and of `crate::` paths: the cross-check compiles it as
//! `crosscheck::modes`, and the executor's own tests and timing example
//! (`wgsl/tests/wgsl/main.rs`, `wgsl/examples/wgsl_timing.rs`), which build without
//! wgpu, include the same file with `#[path]`.

use glam::Mat4;
use quadraster::quad::{Derivatives, Quad, F4, V3, V4};
use quadraster::render::{ObjectVertexShader, PreparedScene};
use quadraster::scene::Light;
use quadraster::shading::brdf::Ndf;
use quadraster::shading::glints::footprint::Footprint;
use quadraster::shading::glints::zirr_kaplanyan16::{cell_draw, Biscale, MIN_COS};
use quadraster::shading::glints::{GlintInput, GlintMaterial, GlintMethod};
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::shading::standard::{StandardShader, Surface};
use quadraster::views::half_vector;
use quadraster_wgsl::{Options, WgslShader};

/// The cross-check's shader (`gpu.rs` compiles the same file).
pub const SHADER: &str = include_str!("shader.wgsl");

/// The shaded mode (`gpu::MODE_SHADED`), which lavapipe draws with the pipeline
/// specialised to it (`SHADED_ONLY`).
pub const MODE_SHADED: u32 = 8;
/// The glint probe (`gpu::MODE_GLINT`).
pub const MODE_GLINT: u32 = 10;

/// What mode `mode` writes for one quad; the channel layout is the WGSL's `fs_main`.
pub fn pack(mode: u32, q: &Quad, ctx: &PreparedScene<'_>, shader: &StandardShader<'_>) -> V4 {
    let s = Surface::from_quad(q);
    let zero = F4::ZERO;
    let hpp = || {
        // quadraster's own half-vector code (views), first light as the WGSL's `l`.
        let ((x, y), _) = half_vector(&s, ctx.scene.camera.eye, ctx.lights.first());
        (x, y)
    };
    match mode {
        0 => V4::new(
            F4::ONE,
            q.depth,
            F4::splat(if q.front_facing { 1.0 } else { 0.0 }),
            zero,
        ),
        1 => {
            let dx = s.uv.ddx_fine();
            V4::new(s.uv.x, s.uv.y, dx.x, dx.y)
        }
        2 => {
            let dy = s.uv.ddy_fine();
            V4::new(dy.x, dy.y, s.uv.x.ddx_coarse(), s.uv.y.ddy_coarse())
        }
        3 => s.raw_normal.extend(zero),
        4 => s.raw_normal.ddx_fine().extend(zero),
        5 => s.raw_normal.ddy_fine().extend(zero),
        6 => {
            let (x, y) = hpp();
            V4::new(x, y, x.ddx_fine(), y.ddx_fine())
        }
        7 => {
            let (x, y) = hpp();
            V4::new(x.ddy_fine(), y.ddy_fine(), x.ddx_coarse(), y.ddy_coarse())
        }
        8 => {
            // radiance: the general path's fallback frame is quad_tangent_frame(s.normal),
            // the branch from the quad's sum of n.z, which alpha carries there (as the
            // WGSL's); 1 on the original path.
            let (t, b) = StandardShader::tangent_frame(q, &s);
            let c: V3 = shader.radiance_in_frame(&s, t, b);
            let branch = if shader.material.is_original() {
                1.0
            } else {
                s.normal.z.0.iter().sum::<f32>()
            };
            c.extend(F4::splat(branch))
        }
        9 => {
            let (t, b) = StandardShader::tangent_frame(q, &s);
            let c = shader.radiance_in_frame(&s, t, b);
            c.fwidth().extend(q.depth.fwidth())
        }
        MODE_GLINT => glint_probe(q, shader),
        _ => V4::new(zero, zero, zero, zero),
    }
}

/// Mode 10: `(D, sum of the cells' counts, cells, level)` at the first light, from
/// quadraster's `glint_probe` input and the method's own cell loop (`Footprint`,
/// `cell_draw`), as `zirr_kaplanyan16::evaluate_lane` visits it; zero without glints.
fn glint_probe(q: &Quad, shader: &StandardShader<'_>) -> V4 {
    let zero = V4::new(F4::ZERO, F4::ZERO, F4::ZERO, F4::ZERO);
    let Some((input, out)) = shader.glint_probe(q) else {
        return zero;
    };
    let Some(g) = shader
        .material
        .glints
        .filter(|g| g.method == GlintMethod::ZirrKaplanyan16Stable)
    else {
        return zero;
    };
    // The stable kernel the WGSL ports reads no `dot(l, h)`.
    let GlintInput {
        uv,
        duv_dx,
        duv_dy,
        h,
        l_dot_h: _,
    } = input;
    let counts = F4(std::array::from_fn(|lane| {
        count_sum(
            &g,
            uv.lane(lane),
            duv_dx.lane(lane),
            duv_dy.lane(lane),
            h.lane(lane),
        )
    }));
    let cells = F4(out.cells.map(|c| c as f32));
    V4::new(out.d, counts, cells, out.level)
}

/// The sum of the cells' reflecting counts `zirr_kaplanyan16::evaluate_lane` draws.
pub fn count_sum(
    g: &GlintMaterial,
    uv: glam::Vec2,
    dx: glam::Vec2,
    dy: glam::Vec2,
    h: glam::Vec3,
) -> f32 {
    if !h.is_finite() || h.z <= MIN_COS {
        return 0.0;
    }
    let h = h.normalize();
    let b = Biscale::new(&g.params);
    let mut c = 0.0;
    Footprint::new(uv, dx, dy).for_each_cell(|cell| c += cell_draw(&g.params, &b, &cell, h).count);
    c
}

/// The compiled `fs_main` for `mode`, with the `Frame` uniform of `ctx` (the layout
/// of `gpu.rs` `FrameUniform`, set by field name) and the pipeline constants lavapipe's
/// pipeline for the mode has: `SHADED_ONLY` in [`MODE_SHADED`], where `GLINTS` says
/// whether any material of the scene has glints.
pub fn frame_shader(ctx: &PreparedScene<'_>, mode: u32) -> WgslShader {
    let mut opts = Options {
        entry_point: Some("fs_main".into()),
        ..Options::default()
    };
    if mode == MODE_SHADED {
        opts.overrides.insert("SHADED_ONLY".into(), 1.0);
        let glints = ctx
            .scene
            .objects
            .iter()
            .any(|o| ctx.standard_shader(o.material).material.glints.is_some());
        opts.overrides
            .insert("GLINTS".into(), if glints { 1.0 } else { 0.0 });
    }
    let mut s =
        WgslShader::with_options("shader.wgsl", SHADER, &opts).unwrap_or_else(|e| panic!("{e}"));
    let scene = ctx.scene;
    s.set_f32(0, 0, "eye", &ctx.camera.eye.to_array()).unwrap();
    s.set_u32(0, 0, "mode", &[mode]).unwrap();
    s.set_f32(0, 0, "ambient", &scene.ambient.to_array())
        .unwrap();
    s.set_u32(0, 0, "light_count", &[scene.lights.len() as u32])
        .unwrap();
    for (i, l) in scene.lights.iter().enumerate() {
        let (v, kind, color, intensity) = match *l {
            Light::Point {
                position,
                color,
                intensity,
            } => (position, 0, color, intensity),
            Light::Directional {
                direction,
                color,
                intensity,
            } => (direction, 1, color, intensity),
        };
        let p = |f: &str| format!("lights[{i}].{f}");
        s.set_f32(0, 0, &p("vector"), &v.to_array()).unwrap();
        s.set_u32(0, 0, &p("kind"), &[kind]).unwrap();
        s.set_f32(0, 0, &p("color"), &color.to_array()).unwrap();
        s.set_f32(0, 0, &p("intensity"), &[intensity]).unwrap();
    }
    s
}

/// `frame` with the `Draw` uniform of object `i` (`gpu.rs` `DrawUniform`, from
/// `frame::gpu_material` and `glint_uniform`).
pub fn draw_shader(frame: &WgslShader, ctx: &PreparedScene<'_>, i: usize) -> WgslShader {
    let mut s = frame.clone();
    let obj = &ctx.scene.objects[i];
    let vs = ObjectVertexShader::new(&obj.mesh, obj.transform, ctx.view_proj);
    let m = &ctx.standard_shader(obj.material).material;
    let mut set = |f: &str, v: &[f32]| s.set_f32(0, 1, f, v).unwrap();
    set("mvp", &vs.mvp.to_cols_array());
    set("model", &vs.model.to_cols_array());
    set(
        "normal_matrix",
        &Mat4::from_mat3(vs.normal_matrix).to_cols_array(),
    );
    set("base_color", &m.base_color.to_array());
    set("roughness", &[m.roughness]);
    set("metallic", &[m.metallic]);
    set("specular", &[m.specular]);
    let (at2, ab2) = m.alpha2();
    set("alpha2_t", &[at2]);
    set("alpha2_b", &[ab2]);
    let (method, p0, p1) = match m.specular_aa {
        SpecularAa::None => (0, 0.0, 0.0),
        SpecularAa::Kaplanyan16 { clamp } => (1, clamp, 0.0),
        SpecularAa::Tokuyoshi19 => (2, 0.0, 0.0),
        SpecularAa::Tokuyoshi21 {
            axis_aligned: false,
        } => (3, 0.0, 0.0),
        SpecularAa::Tokuyoshi21 { axis_aligned: true } => (4, 0.0, 0.0),
        SpecularAa::NormalVariance { sigma2, factor } => (5, sigma2, factor),
    };
    set("param0", &[p0]);
    set("param1", &[p1]);
    set("uv_scale", &m.uv_scale.to_array());
    if let Some(g) = m.glints {
        let p = &g.params;
        let b = Biscale::new(p);
        let sigma = p.size_variation.ln() / 4.0;
        set("g_density", &[p.density.max(0.0)]);
        set("g_alpha_gx", &[b.alpha_g[0]]);
        set("g_alpha_gy", &[b.alpha_g[1]]);
        set("g_alpha_m", &[b.alpha_m]);
        set("g_bin", &[b.alpha_m + p.search_cone.max(0.0)]);
        set("g_size_variation", &[p.size_variation]);
        set("g_expm1_sigma2", &[(sigma * sigma).exp() - 1.0]);
        set("g_dynamic_range", &[p.dynamic_range.max(0.0)]);
        let gm = match g.method {
            GlintMethod::ZirrKaplanyan16Stable => 1,
            GlintMethod::DeliotBelcour23 | GlintMethod::DeliotBelcour23Stable => 2,
            GlintMethod::ZirrKaplanyan16 => 0,
        };
        s.set_u32(0, 1, "g_method", &[gm]).unwrap();
        s.set_u32(0, 1, "g_seed", &[p.seed]).unwrap();
    }
    let n = obj.mesh.positions.len();
    s.set_u32(0, 1, "general", &[!m.is_original() as u32])
        .unwrap();
    let ndf = match m.ndf {
        Ndf::Ggx => 0,
        Ndf::Beckmann => 1,
    };
    s.set_u32(0, 1, "ndf", &[ndf]).unwrap();
    s.set_u32(0, 1, "method", &[method]).unwrap();
    s.set_u32(
        0,
        1,
        "has_tangent",
        &[(obj.mesh.tangents.len() == n) as u32],
    )
    .unwrap();
    s
}
