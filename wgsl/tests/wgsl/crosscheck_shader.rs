//! The cross-check's hand port of the Rust shaders, `crosscheck/src/shader.wgsl`, run
//! through the executor on the cross-check's scenes and compared, mode by mode, with
//! what quadraster's own Rust shaders write for the same mode (the packing of
//! `crosscheck/src/cpu.rs`, repeated here because the cross-check crate needs wgpu).
//! Both sides rasterize with quadraster, so the varyings are the same bits and only
//! the shaders' arithmetic can differ; the budgets are the cross-check's
//! (`crosscheck/src/compare.rs`), whose geometry terms (snap, anchor) vanish here.

use std::path::PathBuf;

use glam::Mat4;
use quadraster::quad::{Derivatives, Quad, F4, V3, V4};
use quadraster::raster::{DrawOptions, PipelineState};
use quadraster::render::{self, ObjectVertexShader, PreparedScene};
use quadraster::scene::{self, Light, Scene};
use quadraster::shading::brdf::Ndf;
use quadraster::shading::glints::zirr_kaplanyan16::Biscale;
use quadraster::shading::glints::GlintMethod;
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::shading::standard::{StandardShader, Surface};
use quadraster::target::Target;
use quadraster::views::half_vector;
use quadraster_wgsl::{Options, WgslShader};

const SHADER: &str = include_str!("../../../crosscheck/src/shader.wgsl");

/// `compare.rs`: VALUE_ULPS, DERIV_ULPS, HPP_ULPS, HPP_DERIV_ULPS.
const VALUE_ULPS: f32 = 16.0;
const DERIV_ULPS: f32 = 32.0;
const HPP_ULPS: f32 = 64.0;
const HPP_DERIV_ULPS: f32 = 128.0;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The cross-check's scene edits (`crosscheck::frame`): no base-colour textures (the
/// WGSL has no sampler), ZK16 glints on the ported stable kernel, other glints off.
fn as_crosschecked(scene: &Scene, w: u32, h: u32) -> Scene {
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
fn frame_shader(ctx: &PreparedScene<'_>, mode: u32) -> WgslShader {
    let opts = Options {
        entry_point: Some("fs_main".into()),
        ..Options::default()
    };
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
fn draw_shader(frame: &WgslShader, ctx: &PreparedScene<'_>, i: usize) -> WgslShader {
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

/// What quadraster's Rust shaders write in `mode` (`crosscheck/src/cpu.rs` `pack`).
fn pack(mode: u32, q: &Quad, ctx: &PreparedScene<'_>, shader: &StandardShader<'_>) -> V4 {
    let s = Surface::from_quad(q);
    let zero = F4::ZERO;
    let hpp = || {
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
            let (t, b) = StandardShader::tangent_frame(q, &s);
            let c: V3 = shader.radiance_in_frame(&s, t, b);
            let branch = if shader.material.is_original() {
                1.0
            } else {
                s.normal.z.0.iter().sum::<f32>()
            };
            c.extend(F4::splat(branch))
        }
        _ => {
            let (t, b) = StandardShader::tangent_frame(q, &s);
            let c = shader.radiance_in_frame(&s, t, b);
            c.fwidth().extend(q.depth.fwidth())
        }
    }
}

/// Both sides' images of `mode`.
fn render(ctx: &PreparedScene<'_>, mode: u32) -> (Vec<[f32; 4]>, Vec<[f32; 4]>) {
    let (w, h) = (ctx.scene.width, ctx.scene.height);
    let state = PipelineState::default();
    let mut rust = Target::new(w, h, [0.0; 4]);
    render::draw_scene(
        ctx,
        &mut rust,
        &state,
        |i| {
            let shader = StandardShader {
                base_color_texture: None,
                ..ctx.standard_shader(ctx.scene.objects[i].material)
            };
            Box::new(move |q: &Quad| pack(mode, q, ctx, &shader))
        },
        DrawOptions::default(),
    )
    .unwrap();
    let frame = frame_shader(ctx, mode);
    let mut wgsl = Target::new(w, h, [0.0; 4]);
    let shaders: Vec<WgslShader> = (0..ctx.scene.objects.len())
        .map(|i| draw_shader(&frame, ctx, i))
        .collect();
    render::draw_scene(
        ctx,
        &mut wgsl,
        &state,
        |i| &shaders[i],
        DrawOptions::default(),
    )
    .unwrap();
    for s in &shaders {
        s.take_error().unwrap_or_else(|e| panic!("{e}"));
    }
    (rust.resolve_color().pixels, wgsl.resolve_color().pixels)
}

/// `compare.rs` `colour_sensitivity`: GGX D's relative sensitivity to n.h.
fn colour_sensitivity(alpha: f32) -> f32 {
    4.0 / (alpha * alpha).max(1e-8) + 4.0
}

/// `compare.rs` `hpp_scale` and `hpp_max` (h.n = 0.1: grazing pixels are left out).
fn hpp_scale(m: f32) -> f32 {
    (1.0 + m * m).sqrt() * (1.0 + m)
}
fn hpp_max() -> f32 {
    (1.0f32 / (0.1 * 0.1) - 1.0).sqrt()
}

/// Pixels, row-major.
type Image = Vec<[f32; 4]>;

#[derive(Default)]
struct ModeReport {
    pixels: usize,
    exact: usize,
    over: usize,
    /// Pixels left out: grazing hpp, or the general path's tangent-frame branch
    /// taken differently (`compare.rs` counts both apart too).
    left_out: usize,
    max_ratio: f32,
}

/// What the comparison of one mode reads besides its two images.
struct Inputs<'a> {
    /// Mode 0 (x = 1 where covered), 1 (uv), 3 (normal), 6 (hpp) of the Rust side.
    covered: &'a [[f32; 4]],
    uv: &'a [[f32; 4]],
    normal: &'a [[f32; 4]],
    hpp: (&'a [[f32; 4]], &'a [[f32; 4]]),
    /// Per pixel: the material's roughness, whether it is on the general path.
    material: &'a [(f32, bool)],
}

/// One mode's comparison with the cross-check's budgets (`compare.rs` `CHECKS` and
/// the colour check), without its geometry terms: `tol_ulps * EPS * scale`.
fn compare(mode: u32, rust: &[[f32; 4]], wgsl: &[[f32; 4]], inp: &Inputs<'_>) -> ModeReport {
    let eps = f32::EPSILON;
    let mut r = ModeReport::default();
    let mag = |p: &[f32; 4], ch: &[usize]| ch.iter().fold(0.0f32, |m, &c| m.max(p[c].abs()));
    for (i, (a, b)) in rust.iter().zip(wgsl).enumerate() {
        if inp.covered[i][0] != 1.0 {
            assert_eq!(
                b, &[0.0; 4],
                "mode {mode}: the executor drew an uncovered pixel"
            );
            continue;
        }
        r.pixels += 1;
        let channels: &[usize] = if mode == 8 { &[0, 1, 2] } else { &[0, 1, 2, 3] };
        let hpp = |img: &[[f32; 4]]| (img[i][0] * img[i][0] + img[i][1] * img[i][1]).sqrt();
        let hpp_m = hpp(inp.hpp.0).max(hpp(inp.hpp.1));
        let (roughness, general) = inp.material[i];
        if matches!(mode, 6 | 7) && hpp_m > hpp_max()
            || mode == 8 && general && (a[3] >= 0.0) != (b[3] >= 0.0)
        {
            r.left_out += 1;
            continue;
        }
        if channels.iter().all(|&c| a[c] == b[c]) {
            r.exact += 1;
            continue;
        }
        let mut bad = false;
        for &c in channels {
            let d = (a[c] - b[c]).abs();
            let tol = match (mode, c) {
                (0, _) | (1, 0 | 1) | (3, _) => VALUE_ULPS * eps * a[c].abs().max(1.0),
                (1 | 2, _) => DERIV_ULPS * eps * mag(&inp.uv[i], &[0, 1]).max(1.0),
                (4 | 5, _) => DERIV_ULPS * eps * mag(&inp.normal[i], &[0, 1, 2]).max(1.0),
                (6, 0 | 1) => HPP_ULPS * eps * hpp_scale(hpp_m),
                (6 | 7, _) => HPP_DERIV_ULPS * eps * hpp_scale(hpp_m + d.max(a[c].abs())),
                _ => {
                    let m = a[c].abs().max(b[c].abs()).max(3e-4);
                    VALUE_ULPS * eps * colour_sensitivity(roughness) * m
                }
            };
            let ratio = if d == 0.0 { 0.0 } else { d / tol };
            r.max_ratio = r
                .max_ratio
                .max(if ratio.is_nan() { f32::INFINITY } else { ratio });
            // NaN on either side is over budget.
            bad |= d.is_nan() || d > tol;
        }
        r.over += bad as usize;
    }
    r
}

/// The object index behind every pixel (-1 uncovered), from the Rust side.
fn objects(ctx: &PreparedScene<'_>) -> Vec<[f32; 4]> {
    let mut t = Target::new(ctx.scene.width, ctx.scene.height, [-1.0; 4]);
    render::draw_scene(
        ctx,
        &mut t,
        &PipelineState::default(),
        |i| Box::new(move |_: &Quad| V4::new(F4::splat(i as f32), F4::ZERO, F4::ZERO, F4::ZERO)),
        DrawOptions::default(),
    )
    .unwrap();
    t.resolve_color().pixels
}

/// Modes 0 to 8 of `fs_main` (9, the colour's fwidth, is the cross-check's reference
/// gradient and is reported only; 10, the glint probe, is not run here) on the
/// cross-check's four top-level scenes, against the Rust shaders.
#[test]
fn shader_wgsl_agrees_with_the_rust_shaders() {
    let mut failed = Vec::new();
    for name in [
        "checker_plane.toml",
        "default.toml",
        "spheres.toml",
        "teapot.toml",
    ] {
        let loaded = scene::load(&root().join("scenes").join(name)).unwrap();
        let scene = as_crosschecked(&loaded, 96, 72);
        let ctx = PreparedScene::new(&scene).unwrap();
        let rendered: Vec<(Image, Image)> = (0..10).map(|m| render(&ctx, m)).collect();
        let material: Vec<(f32, bool)> = objects(&ctx)
            .iter()
            .map(|p| {
                if p[0] < 0.0 {
                    return (1.0, false);
                }
                let obj = &ctx.scene.objects[p[0] as usize];
                let m = &ctx.standard_shader(obj.material).material;
                (m.roughness, !m.is_original())
            })
            .collect();
        let inp = Inputs {
            covered: &rendered[0].0,
            uv: &rendered[1].0,
            normal: &rendered[3].0,
            hpp: (&rendered[6].0, &rendered[6].1),
            material: &material,
        };
        for (mode, (rust, wgsl)) in rendered.iter().enumerate() {
            let mode = mode as u32;
            let r = compare(mode, rust, wgsl, &inp);
            eprintln!(
                "{name} mode {mode}: {} px, {} bit-exact, {} left out, {} over budget, max err/budget {:.3}",
                r.pixels, r.exact, r.left_out, r.over, r.max_ratio
            );
            assert!(r.pixels > 500, "{name} mode {mode}: too little drawn");
            if r.over > 0 && mode != 9 {
                failed.push(format!("{name} mode {mode}: {} pixels over budget", r.over));
            }
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}
