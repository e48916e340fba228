//! The cross-check's hand port of the Rust shaders, `crosscheck/src/shader.wgsl`, run
//! through the executor on the cross-check's scenes and compared, mode by mode, with
//! what quadraster's own Rust shaders write for the same mode (`pack` of
//! `crosscheck/src/modes.rs`, the file the cross-check compiles too).
//! Both sides rasterize with quadraster, so the varyings are the same bits and only
//! the shaders' arithmetic can differ; the budgets are the cross-check's
//! (`crosscheck/src/compare.rs`), whose geometry terms (snap, anchor) vanish here.

use std::path::PathBuf;

use quadraster::quad::{Quad, F4, V4};
use quadraster::raster::{DrawOptions, PipelineState};
use quadraster::render::{self, PreparedScene};
use quadraster::scene;
use quadraster::shading::standard::StandardShader;
use quadraster::target::Target;
use quadraster_wgsl::WgslShader;

use super::crosscheck_bindings::{as_crosschecked, draw_shader, frame_shader, pack};

/// `compare.rs`: VALUE_ULPS, DERIV_ULPS, HPP_ULPS, HPP_DERIV_ULPS.
const VALUE_ULPS: f32 = 16.0;
const DERIV_ULPS: f32 = 32.0;
const HPP_ULPS: f32 = 64.0;
const HPP_DERIV_ULPS: f32 = 128.0;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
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
                // The glint probe's D: the colour's relative budget at the material's
                // roughness; its level (a log2 of the footprint) a value's; the count
                // sum and the cells are integers the two sides must draw alike.
                (10, 0) => {
                    let m = a[c].abs().max(b[c].abs()).max(3e-4);
                    VALUE_ULPS * eps * colour_sensitivity(roughness) * m
                }
                (10, 3) => VALUE_ULPS * eps * a[c].abs().max(1.0),
                (10, _) => 0.0,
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
        if bad && std::env::var_os("WGSL_TEST_VERBOSE").is_some() {
            eprintln!("  mode {mode} pixel {i}: rust {a:?} wgsl {b:?}");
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

/// Every mode of `fs_main`, 0 to 10, on the cross-check's four top-level scenes,
/// against the Rust shaders; 9, the colour's fwidth, is the cross-check's reference
/// gradient (not compared there) and is reported only.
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
        let rendered: Vec<(Image, Image)> = (0..11).map(|m| render(&ctx, m)).collect();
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
            if mode == 9 {
                eprintln!(
                    "{name} mode 9: {} px, {} bit-exact (not compared)",
                    r.pixels, r.exact
                );
            } else {
                eprintln!(
                    "{name} mode {mode}: {} px, {} bit-exact, {} left out, {} over budget, max err/budget {:.3}",
                    r.pixels, r.exact, r.left_out, r.over, r.max_ratio
                );
            }
            assert!(r.pixels > 500, "{name} mode {mode}: too little drawn");
            if r.over > 0 && mode != 9 {
                failed.push(format!("{name} mode {mode}: {} pixels over budget", r.over));
            }
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}

/// The executor's image is the same bytes on one thread as on several.
#[test]
fn the_same_bytes_on_any_thread_count() {
    let loaded = scene::load(&root().join("scenes/default.toml")).unwrap();
    let scene = as_crosschecked(&loaded, 96, 72);
    let ctx = PreparedScene::new(&scene).unwrap();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let four = rayon::ThreadPoolBuilder::new()
        .num_threads(4)
        .build()
        .unwrap();
    let a = one.install(|| render(&ctx, 8).1);
    let b = four.install(|| render(&ctx, 8).1);
    assert!(a.iter().any(|p| p[0] > 0.0));
    assert!(a == b, "the WGSL image depends on the thread count");
}
