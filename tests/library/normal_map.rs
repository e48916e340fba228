//! Normal maps: decoding before mip filtering, Toksvig and LEAN variance, the flat map
//! against no map, degenerate normals, missing files.

use crate::common;

use std::path::PathBuf;

use glam::Vec3;
use quadraster::quad::{FragmentShader, Quad, F4, V2};
use quadraster::raster::{DrawOptions, PipelineState};
use quadraster::render::{draw_scene, PreparedScene};
use quadraster::scene::Scene;
use quadraster::shading::normal_map::{
    lean_sigma, NormalMap, NormalMapFiltering, NormalMapParams, MIN_NORMAL_Z,
};
use quadraster::target::{Image, Target};
use quadraster::texture::{Filter, Sampler};

/// A glossy sphere and plane, lit from the front; `{NM}` is replaced by the material's
/// normal-map lines and `{EXTRA}` by more material lines.
const SCENE: &str = r#"
width = 64
height = 48
[camera]
eye = [0.0, 1.0, 4.0]
target = [0.0, 0.0, 0.0]
[[lights]]
kind = "point"
position = [2.0, 3.0, 4.0]
intensity = 40
[[lights]]
kind = "directional"
direction = [-0.3, -1.0, -0.2]
intensity = 1.0
[[materials]]
name = "m"
base_color = [0.6, 0.4, 0.3]
roughness = 0.1
uv_scale = [4.0, 2.0]
{EXTRA}
{NM}
[[objects]]
shape = "sphere"
segments = 24
material = "m"
[[objects]]
shape = "plane"
size = 6
material = "m"
translate = [0.0, -1.0, 0.0]
"#;

/// Writes an 8-bit PNG of one colour into `dir` and returns its path.
fn write_png(dir: &common::TempDir, name: &str, w: u32, h: u32, rgb: [u8; 3]) -> PathBuf {
    let p = dir.join(name);
    let img = image::RgbImage::from_pixel(w, h, image::Rgb(rgb));
    img.save(&p).unwrap();
    p
}

fn scene(dir: &common::TempDir, nm: &str, extra: &str) -> Scene {
    let text = SCENE.replace("{NM}", nm).replace("{EXTRA}", extra);
    let path = dir.write("scene.toml", &text);
    Scene::from_toml_file(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn draw(ctx: &PreparedScene<'_>) -> Image {
    let scene = ctx.scene;
    let mut target = Target::new(scene.width, scene.height, [0.0; 4]);
    let shaders: Vec<_> = (0..scene.materials.len())
        .map(|m| ctx.standard_shader(m))
        .collect();
    draw_scene(
        ctx,
        &mut target,
        &PipelineState::default(),
        |i| {
            let s = &shaders[scene.objects[i].material];
            Box::new(move |q: &Quad| s.shade(q))
        },
        DrawOptions::default(),
    )
    .unwrap();
    target.resolve_color()
}

/// Largest difference relative to `max(1, |a|)` over every pixel and channel.
fn max_rel_diff(a: &Image, b: &Image) -> f32 {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .flat_map(|(p, q)| (0..4).map(move |c| (p[c] - q[c]).abs() / p[c].abs().max(1.0)))
        .fold(0.0, f32::max)
}

/// An exactly flat map (decoded `(0, 0, 1)`: 8-bit PNGs cannot store 0.5, 128 decodes to
/// 1/255) renders as no map within 1e-6 relative. Not bit for bit: the map takes the
/// general path, which renormalises the (already unit) normal and re-orthogonalises
/// the frame, each a rounding of an ulp or so; against the no-map *original* path the
/// scalar and matrix forms of GGX round differently too (measured: 3.6e-7 against the
/// general path, Beckmann; 1.0e-5 against the original path, GGX).
#[test]
fn flat_map_renders_as_no_map() {
    let dir = common::TempDir::new("nm-flat");
    write_png(&dir, "flat.png", 4, 4, [128, 128, 255]);
    for (extra, tol) in [("ndf = \"beckmann\"", 1e-6f32), ("", 3e-5)] {
        for filtering in ["toksvig", "lean", "none"] {
            let with = scene(
                &dir,
                &format!("normal_map = \"flat.png\"\nnormal_map_filtering = \"{filtering}\""),
                extra,
            );
            // Tangents are attached for the normal map only.
            assert!(with.objects.iter().all(|o| !o.mesh.tangents.is_empty()));
            let mut ctx = PreparedScene::new(&with).unwrap();
            let flat = NormalMap::from_normals(4, 4, &[Vec3::Z; 16], filtering == "lean");
            for v in ctx.normal_maps.values_mut() {
                *v = flat.clone();
            }
            let a = draw(&ctx);
            let without = scene(&dir, "", extra);
            assert!(without.objects.iter().all(|o| o.mesh.tangents.is_empty()));
            let b = draw(&PreparedScene::new(&without).unwrap());
            let d = max_rel_diff(&a, &b);
            assert!(d <= tol, "{extra:?} {filtering}: {d}");
            assert!(a.pixels.iter().any(|p| p[0] > 0.1), "lit");
            eprintln!("flat vs none, {extra:?} {filtering}: max rel diff {d:e}");
        }
    }
}

/// Toksvig: zero variance on every level of a constant (tilted) map; for a bumpy one
/// zero at level 0 and growing level by level.
#[test]
fn toksvig_variance_zero_for_constant_grows_for_bumps() {
    let tilted = Vec3::new(0.3, -0.2, 0.9);
    let c = NormalMap::from_normals(16, 16, &[tilted; 256], false);
    for l in 0..c.normals().levels() {
        assert!(c.toksvig_level_variance(l).iter().all(|&v| v == 0.0), "{l}");
    }
    // Bumps: normals tilting +-0.5 in x and y on a 2-texel checker, plus a slow wave.
    let normals: Vec<Vec3> = (0..32 * 32)
        .map(|i| {
            let (x, y) = (i % 32, i / 32);
            let s = if (x + y) % 2 == 0 { 0.5 } else { -0.5 };
            let w = (x as f32 * 0.4).sin() * 0.3;
            Vec3::new(s + w, 0.5 * s, 1.0)
        })
        .collect();
    let m = NormalMap::from_normals(32, 32, &normals, false);
    let mean = |l: usize| {
        let v = m.toksvig_level_variance(l);
        v.iter().sum::<f32>() / v.len() as f32
    };
    assert_eq!(mean(0), 0.0);
    let means: Vec<f32> = (0..m.normals().levels()).map(mean).collect();
    eprintln!("toksvig mean variance per level: {means:?}");
    assert!(means[1] > 0.05, "{means:?}");
    for l in 1..means.len() {
        assert!(means[l] >= means[l - 1], "{means:?}");
    }
    // The same through the sampler: a footprint of 4 texels samples a coarser level.
    let sampler = Sampler::new(Filter::Trilinear);
    let p = NormalMapParams::default();
    let uv = |d: f32| {
        V2::new(
            F4::new(0.3, 0.3 + d, 0.3, 0.3 + d),
            F4::new(0.6, 0.6, 0.6 + d, 0.6 + d),
        )
    };
    let fine = m.sample(&sampler, uv(1.0 / 32.0), p).sigma.unwrap();
    let coarse = m.sample(&sampler, uv(8.0 / 32.0), p).sigma.unwrap();
    assert!(coarse.xx.0[0] > fine.xx.0[0] && fine.xx.0[0] >= 0.0);
    assert_eq!(coarse.xy.0, [0.0; 4], "Toksvig is isotropic");
}

/// LEAN: the moments of a 2x2 map of known normals, averaged to its 1x1 level, give
/// the covariance of the four slopes, computed here by hand.
#[test]
fn lean_sigma_matches_hand_computation() {
    // Slopes b = n.xy / n.z: (0.5, 0), (-0.5, 0.25), (0, 0.5), (0.25, -0.25).
    let slopes = [(0.5f32, 0.0f32), (-0.5, 0.25), (0.0, 0.5), (0.25, -0.25)];
    let normals: Vec<Vec3> = slopes
        .iter()
        .map(|&(x, y)| Vec3::new(x, y, 1.0).normalize() * 0.7)
        .collect();
    let m = NormalMap::from_normals(2, 2, &normals, true);
    let mt = m.moments().unwrap();
    assert_eq!(mt.levels(), 2);
    let t = mt.fetch(1, 0, 0);
    let cross = m.normals().fetch(1, 0, 0)[3];
    let f = |v: f32| F4::splat(v);
    let sigma = lean_sigma(
        quadraster::quad::V4::new(f(t[0]), f(t[1]), f(t[2]), f(t[3])),
        f(cross),
    );
    // By hand: E[b] = (0.0625, 0.125); E[bx^2] = (0.25 + 0.25 + 0 + 0.0625) / 4
    // = 0.140625; E[by^2] = (0 + 0.0625 + 0.25 + 0.0625) / 4 = 0.09375; E[bx by] =
    // (0 - 0.125 + 0 - 0.0625) / 4 = -0.046875.
    let (xx, yy, xy) = (
        0.140625 - 0.0625 * 0.0625,
        0.09375 - 0.125 * 0.125,
        -0.046875 - 0.0625 * 0.125,
    );
    for (got, want, what) in [
        (sigma.xx.0[0], xx, "xx"),
        (sigma.yy.0[0], yy, "yy"),
        (sigma.xy.0[0], xy, "xy"),
    ] {
        assert!((got - want).abs() < 1e-6, "{what}: {got} vs {want}");
    }
    // Toksvig on the same level sees a shorter normal: positive, comparable variance.
    let tv = m.toksvig_level_variance(1)[0];
    assert!(tv > 0.0 && tv < 2.0 * (xx + yy), "{tv}");
    // A sample at the 1x1 level returns the same matrix (strength 1) and the mean
    // slope's normal.
    let s = m.sample(
        &Sampler::new(Filter::Trilinear),
        V2::new(F4::new(0.5, 1.5, 0.5, 1.5), F4::new(0.5, 0.5, 1.5, 1.5)),
        NormalMapParams {
            strength: 1.0,
            filtering: NormalMapFiltering::Lean,
        },
    );
    let sg = s.sigma.unwrap();
    assert!((sg.xx.0[0] - xx).abs() < 1e-6 && (sg.xy.0[0] - xy).abs() < 1e-6);
    let want_n = Vec3::new(0.0625, 0.125, 1.0).normalize();
    assert!((s.normal.lane(0) - want_n).length() < 1e-6);
}

/// Degenerate normals (zero length, n.z = 0, n.z < 0, NaN, opposite pairs averaging
/// to zero) give finite normals, variances and images.
#[test]
fn degenerate_normals_make_no_nan() {
    let normals = [
        Vec3::ZERO,
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, -1.0, -1.0),
        Vec3::new(f32::NAN, 0.0, 1.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(-1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.0, -1.0, 0.0),
    ];
    for lean in [false, true] {
        let m = NormalMap::from_normals(4, 2, &normals, lean);
        for l in 0..m.normals().levels() {
            for t in m.normals().level_texels(l) {
                assert!(t.iter().all(|c| c.is_finite()) && t[2] > 0.0, "{t:?}");
            }
            assert!(m.toksvig_level_variance(l).iter().all(|v| v.is_finite()));
        }
        for filtering in [
            NormalMapFiltering::Toksvig,
            NormalMapFiltering::Lean,
            NormalMapFiltering::None,
        ] {
            for d in [0.0, 0.1, 1.0, f32::NAN, f32::INFINITY] {
                let uv = V2::new(
                    F4::new(0.1, 0.1 + d, 0.1, 0.1 + d),
                    F4::new(0.2, 0.2, 0.2 + d, 0.2 + d),
                );
                let s = m.sample(
                    &Sampler::new(Filter::Trilinear).with_anisotropy(4),
                    uv,
                    NormalMapParams {
                        strength: 3.0,
                        filtering,
                    },
                );
                for i in 0..4 {
                    let n = s.normal.lane(i);
                    assert!(n.is_finite() && n.z > 0.0, "{n:?}");
                    assert!((n.length() - 1.0).abs() < 1e-5);
                    if let Some(sg) = s.sigma {
                        assert!(sg.xx.0[i].is_finite() && sg.xx.0[i] >= 0.0);
                        assert!(sg.yy.0[i].is_finite() && sg.xy.0[i].is_finite());
                    }
                }
            }
        }
    }
    // The sanitised n.z floor bounds the slopes.
    let m = NormalMap::from_normals(1, 1, &[Vec3::new(1.0, 1.0, -5.0)], true);
    let t = m.moments().unwrap().fetch(0, 0, 0);
    assert!(t[0] <= 1.0 / MIN_NORMAL_Z + 1e-3, "{t:?}");
    // A whole render with a degenerate map and every filter is finite.
    let dir = common::TempDir::new("nm-degenerate");
    write_png(&dir, "deg.png", 2, 2, [128, 128, 0]);
    for (filtering, aa) in [
        ("toksvig", "tokuyoshi21"),
        ("lean", "tokuyoshi21"),
        ("lean", "kaplanyan16"),
        ("lean", "normal-variance"),
        ("none", "none"),
    ] {
        let s = scene(
            &dir,
            &format!(
                "normal_map = \"deg.png\"\nnormal_map_filtering = \"{filtering}\"\n\
                 normal_map_strength = 5.0"
            ),
            &format!("specular_aa = \"{aa}\""),
        );
        let mut ctx = PreparedScene::new(&s).unwrap();
        let m = NormalMap::from_normals(4, 2, &normals, filtering == "lean");
        for v in ctx.normal_maps.values_mut() {
            *v = m.clone();
        }
        let img = draw(&ctx);
        assert!(
            img.pixels.iter().all(|p| p.iter().all(|c| c.is_finite())),
            "{filtering} {aa}"
        );
    }
}

/// A missing normal map file is an error naming the file, at scene load and at
/// texture load.
#[test]
fn missing_normal_map_names_the_file() {
    let dir = common::TempDir::new("nm-missing");
    let text = SCENE
        .replace("{NM}", "normal_map = \"textures/nope.png\"")
        .replace("{EXTRA}", "");
    let path = dir.write("scene.toml", &text);
    let e = Scene::from_toml_file(&path).unwrap_err().to_string();
    assert!(e.contains("nope.png") && e.contains("normal_map"), "{e}");
    let e = NormalMap::load(dir.join("gone.png"), false).unwrap_err();
    assert!(e.to_string().contains("gone.png"), "{e}");
    // Settings without a map are errors too.
    let text = SCENE
        .replace("{NM}", "normal_map_filtering = \"lean\"")
        .replace("{EXTRA}", "");
    let path = dir.write("scene.toml", &text);
    let e = Scene::from_toml_file(&path).unwrap_err().to_string();
    assert!(e.contains("normal_map_filtering"), "{e}");
}

/// Files are decoded linear and to [-1, 1] before the mips: a 2x1 map of two opposite
/// tilts averages to a short, upright normal at level 1.
#[test]
fn decoded_before_mip_filtering() {
    let dir = common::TempDir::new("nm-decode");
    let p = dir.join("two.png");
    let mut img = image::RgbImage::new(2, 1);
    img.put_pixel(0, 0, image::Rgb([255, 128, 128]));
    img.put_pixel(1, 0, image::Rgb([0, 128, 128]));
    img.save(&p).unwrap();
    let m = NormalMap::load(&p, false).unwrap();
    let t0 = m.normals().fetch(0, 0, 0);
    // Decoded (1, 1/255, 1/255): z = 1/255 is below MIN_NORMAL_Z = 0.01, so it is
    // raised to 0.01 before normalising; x ~ 1.
    assert!(
        t0[0] > 0.99 && (t0[2] - MIN_NORMAL_Z).abs() < 1e-3,
        "{t0:?}"
    );
    let t1 = m.normals().fetch(1, 0, 0);
    assert!(t1[0].abs() < 1e-6 && t1[2] < 0.05, "{t1:?}");
}

/// The full Tokuyoshi 2021 filter on a matrix: for a diagonal input it is the diagonal
/// filter (up to rounding), and a LEAN cross term survives it with its sign.
#[test]
fn tokuyoshi21_matrix_form_extends_the_diagonal_one() {
    use quadraster::shading::brdf::AlphaMatrix;
    use quadraster::shading::specular_aa::{tokuyoshi21_full, tokuyoshi21_full_matrix};
    let at2 = F4::new(0.01, 0.2, 0.5, 1e-6);
    let ab2 = F4::new(0.04, 0.05, 0.9, 0.3);
    let du = (F4::new(0.1, 0.0, 0.3, 0.02), F4::new(0.05, 0.2, 0.0, 0.01));
    let dv = (F4::new(-0.02, 0.1, 0.1, 0.0), F4::new(0.3, 0.0, 0.2, 0.05));
    let d = tokuyoshi21_full(at2, ab2, du, dv);
    let m = tokuyoshi21_full_matrix(&AlphaMatrix::diag(at2, ab2), du, dv);
    for i in 0..4 {
        for (a, b) in [(d.xx, m.xx), (d.xy, m.xy), (d.yy, m.yy)] {
            assert!(
                (a.0[i] - b.0[i]).abs() <= 1e-5 * a.0[i].abs().max(1e-3),
                "lane {i}"
            );
        }
    }
    let z = (F4::ZERO, F4::ZERO);
    let a = AlphaMatrix {
        xx: F4::splat(0.1),
        xy: F4::splat(-0.03),
        yy: F4::splat(0.05),
    };
    let m = tokuyoshi21_full_matrix(&a, z, z);
    // No footprint: A comes back (the projected-space round trip is the identity).
    for (got, want) in [(m.xx, 0.1), (m.xy, -0.03), (m.yy, 0.05)] {
        assert!((got.0[0] - want).abs() < 1e-5, "{got:?} vs {want}");
    }
}

/// For small bumps Toksvig's per-axis variance is about LEAN's `trace(Sigma) / 2`.
#[test]
fn toksvig_agrees_with_lean_for_small_bumps() {
    let normals: Vec<Vec3> = (0..64)
        .map(|i| {
            let (x, y) = ((i % 8) as f32, (i / 8) as f32);
            Vec3::new(0.08 * (x * 1.3).sin(), 0.05 * (y * 2.1 + x).cos(), 1.0)
        })
        .collect();
    let m = NormalMap::from_normals(8, 8, &normals, true);
    let last = m.normals().levels() - 1;
    let t = m.moments().unwrap().fetch(last, 0, 0);
    let cross = m.normals().fetch(last, 0, 0)[3];
    let f = F4::splat;
    let sg = lean_sigma(
        quadraster::quad::V4::new(f(t[0]), f(t[1]), f(t[2]), f(t[3])),
        f(cross),
    );
    let half_trace = (sg.xx.0[0] + sg.yy.0[0]) / 2.0;
    let tv = m.toksvig_level_variance(last)[0];
    eprintln!("toksvig {tv}, lean trace/2 {half_trace}");
    assert!(half_trace > 1e-4);
    assert!(
        (tv - half_trace).abs() < 0.15 * half_trace,
        "{tv} vs {half_trace}"
    );
}

/// The committed scene loads (tangents on both meshes, the map decoded with LEAN
/// moments for the sphere) and renders finite; the variance changes the image.
#[test]
fn normal_mapped_scene_renders() {
    let path = common::root().join("scenes/specular/normal_mapped.toml");
    let s = Scene::from_toml_file(&path).unwrap_or_else(|e| panic!("{e}"));
    assert!(s.objects.iter().all(|o| !o.mesh.tangents.is_empty()));
    let mut s = Scene {
        width: 80,
        height: 60,
        ..s
    };
    let ctx = PreparedScene::new(&s).unwrap();
    assert!(ctx.normal_maps.values().all(|m| m.moments().is_some()));
    let filtered = draw(&ctx);
    assert!(filtered
        .pixels
        .iter()
        .all(|p| p.iter().all(|c| c.is_finite())));
    for m in &mut s.materials {
        m.normal_map_filtering = NormalMapFiltering::None;
    }
    let plain = draw(&PreparedScene::new(&s).unwrap());
    assert!(max_rel_diff(&filtered, &plain) > 1e-2);
}
