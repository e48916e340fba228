//! The bindings `crosscheck/src/shader.wgsl` reads, set from a quadraster scene as
//! `crosscheck/src/gpu.rs` sets them (`FrameUniform`, `DrawUniform`), by field name;
//! shared by the test and the timing example (the cross-check crate itself needs wgpu).

use glam::Mat4;
use quadraster::render::{ObjectVertexShader, PreparedScene};
use quadraster::scene::{Light, Scene};
use quadraster::shading::brdf::Ndf;
use quadraster::shading::glints::zirr_kaplanyan16::Biscale;
use quadraster::shading::glints::GlintMethod;
use quadraster::shading::specular_aa::SpecularAa;
use quadraster_wgsl::{Options, WgslShader};

/// The cross-check's shader.
pub const SHADER: &str = include_str!("../../../crosscheck/src/shader.wgsl");

/// The cross-check's scene edits (`crosscheck::frame`): no base-colour textures (the
/// WGSL has no sampler), ZK16 glints on the ported stable kernel, other glints off.
pub fn as_crosschecked(scene: &Scene, w: u32, h: u32) -> Scene {
    let mut s = scene.clone();
    (s.width, s.height) = (w, h);
    for m in &mut s.materials {
        m.base_color_texture = None;
        if let Some(g) = m.glints.as_mut() {
            if g.method == GlintMethod::ZirrKaplanyan16 {
                g.method = GlintMethod::ZirrKaplanyan16Stable;
            }
        }
        if m.glints
            .is_some_and(|g| g.method != GlintMethod::ZirrKaplanyan16Stable)
        {
            m.glints = None;
        }
    }
    s
}

/// The compiled `fs_main`, with the `Frame` uniform of `ctx` (the layout of
/// `crosscheck/src/gpu.rs` `FrameUniform`, set by field name).
pub fn frame_shader(ctx: &PreparedScene<'_>, mode: u32, shaded_only: bool) -> WgslShader {
    let mut opts = Options {
        entry_point: Some("fs_main".into()),
        ..Options::default()
    };
    if shaded_only {
        opts.overrides.insert("SHADED_ONLY".into(), 1.0);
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
/// `crosscheck::frame::gpu_material` and `glint_uniform`).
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
