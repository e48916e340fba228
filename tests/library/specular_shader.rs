//! The standard shader with NDFs, anisotropy and specular antialiasing, on small scenes
//! built in code: finite everywhere (grazing light and view, silhouettes, helper
//! lanes), the default path bit-identical to the shader as it was, and the general
//! path consistent with it.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use glam::Vec3;
use quadraster::quad::{FragmentShader, LaneMask, Quad, F4, V3, V4};
use quadraster::raster::{DrawOptions, PipelineState};
use quadraster::render::{draw_scene, PreparedScene};
use quadraster::scene::Scene;
use quadraster::shading::brdf::{d_ggx, f_schlick, lambert, v_smith_ggx_correlated, Ndf};
use quadraster::shading::frame::normalize_or;
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::shading::standard::{StandardShader, Surface};
use quadraster::target::{Image, Target};

/// Small spheres (a mirror-like one, a rough one, an anisotropic one, a Beckmann one)
/// seen edge-on at their silhouettes, lit by a light grazing them and one close behind.
const SPHERES: &str = r#"
width = 64
height = 48
[camera]
eye = [0.0, 0.3, 4.0]
target = [0.0, 0.0, 0.0]
[[lights]]
kind = "directional"
direction = [1.0, -0.02, 0.0]
intensity = 3
[[lights]]
kind = "point"
position = [0.0, 0.0, -1.05]
intensity = 5
[[lights]]
kind = "point"
position = [0.3, 1.2, 2.0]
intensity = 8
[[materials]]
name = "mirror"
roughness = 0.0
metallic = 1.0
[[materials]]
name = "rough"
roughness = 0.7
[[materials]]
name = "aniso"
anisotropic_roughness = [0.02, 0.4]
[[materials]]
name = "beckmann"
ndf = "beckmann"
roughness = 0.05
[[objects]]
shape = "sphere"
radius = 0.5
segments = 12
material = "mirror"
translate = [-1.1, 0.0, 0.0]
[[objects]]
shape = "sphere"
radius = 0.5
segments = 12
material = "rough"
translate = [0.0, 0.0, 0.0]
[[objects]]
shape = "sphere"
radius = 0.5
segments = 12
material = "aniso"
translate = [1.1, 0.0, 0.0]
[[objects]]
shape = "sphere"
radius = 0.2
segments = 8
material = "beckmann"
translate = [0.0, 0.75, 0.0]
[[objects]]
shape = "plane"
size = 6
material = "rough"
translate = [0.0, -0.5, 0.0]
"#;

fn scene(text: &str) -> Scene {
    Scene::from_toml_str(text, Path::new("in-code.toml")).unwrap_or_else(|e| panic!("{e}"))
}

fn methods() -> Vec<SpecularAa> {
    vec![
        SpecularAa::None,
        SpecularAa::KAPLANYAN16,
        SpecularAa::Kaplanyan16 { clamp: 0.3 },
        SpecularAa::Tokuyoshi19,
        SpecularAa::Tokuyoshi21 { axis_aligned: true },
        SpecularAa::Tokuyoshi21 {
            axis_aligned: false,
        },
        SpecularAa::NORMAL_VARIANCE,
        SpecularAa::NormalVariance {
            sigma2: 0.25,
            factor: 2.0,
        },
    ]
}

/// Draws `scene` with `shader(material index)` run on every quad, returning the image.
fn draw(scene: &Scene, shader: &(dyn Fn(usize, &Quad) -> V4 + Sync)) -> Image {
    let ctx = PreparedScene::new(scene).unwrap();
    let mut target = Target::new(scene.width, scene.height, [0.0; 4]);
    draw_scene(
        &ctx,
        &mut target,
        &PipelineState::default(),
        |i| {
            let m = scene.objects[i].material;
            Box::new(move |q: &Quad| shader(m, q))
        },
        DrawOptions::default(),
    )
    .unwrap();
    target.resolve_color()
}

/// Every method, every material: every lane of every quad finite (helper lanes
/// included, which never reach the image), and the image finite.
#[test]
fn every_method_is_finite_on_every_lane() {
    for method in methods() {
        let mut s = scene(SPHERES);
        s.set_specular_aa(method);
        let ctx = PreparedScene::new(&s).unwrap();
        let shaders: Vec<StandardShader> = (0..s.materials.len())
            .map(|m| ctx.standard_shader(m))
            .collect();
        let bad = AtomicUsize::new(0);
        let helper_quads = AtomicUsize::new(0);
        let img = draw(&s, &|m, q| {
            let c = shaders[m].shade(q);
            let ok = c.x.finite_mask() & c.y.finite_mask() & c.z.finite_mask();
            if ok != LaneMask::ALL {
                bad.fetch_add(1, Ordering::Relaxed);
            }
            if !q.helper_mask().is_empty() {
                helper_quads.fetch_add(1, Ordering::Relaxed);
            }
            c
        });
        assert_eq!(
            bad.load(Ordering::Relaxed),
            0,
            "{method:?}: non-finite lanes"
        );
        assert!(helper_quads.load(Ordering::Relaxed) > 0);
        assert!(
            img.pixels.iter().all(|p| p.iter().all(|v| v.is_finite())),
            "{method:?}: non-finite pixel"
        );
    }
}

/// Shading hand-made quads directly: zero normals, normals and half vectors at
/// grazing, the eye on the surface. Finite in every lane.
#[test]
fn every_method_is_finite_on_garbage_surfaces() {
    let s = scene(SPHERES);
    let ctx = PreparedScene::new(&s).unwrap();
    let z = Vec3::ZERO;
    let surfaces = [
        // Zero-length normal (the fallback normal is +z) and positions at the eye.
        Surface {
            position: V3::splat(s.camera.eye),
            normal: V3::splat(Vec3::Z),
            raw_normal: V3::splat(z),
            uv: Default::default(),
        },
        // Normals turning through grazing to the light and the eye within the quad.
        Surface {
            position: V3::from_lanes([z, Vec3::X * 1e-3, Vec3::Y * 1e-3, Vec3::ONE * 1e-3]),
            normal: V3::from_lanes([Vec3::X, Vec3::Y, -Vec3::Z, Vec3::new(0.0, 0.6, -0.8)]),
            raw_normal: V3::splat(Vec3::X),
            uv: Default::default(),
        },
        Surface {
            position: V3::splat(Vec3::new(0.0, 0.0, -1.05)),
            normal: V3::from_lanes([Vec3::Z, -Vec3::Z, Vec3::Z, -Vec3::Z]),
            raw_normal: V3::splat(Vec3::Z),
            uv: Default::default(),
        },
    ];
    let frames = [
        (V3::splat(Vec3::X), V3::splat(Vec3::Y)),
        (V3::splat(z), V3::splat(z)),
    ];
    for method in methods() {
        for m in 0..s.materials.len() {
            let mut shader = ctx.standard_shader(m);
            shader.material.specular_aa = method;
            for surface in &surfaces {
                for (t, b) in frames {
                    let c = shader.radiance_in_frame(surface, t, b);
                    for v in [c.x, c.y, c.z] {
                        assert_eq!(v.finite_mask(), LaneMask::ALL, "{method:?} {m}: {c:?}");
                    }
                }
                let c = shader.radiance(surface);
                assert_eq!(c.x.finite_mask(), LaneMask::ALL, "{method:?} {m}: {c:?}");
            }
        }
    }
}

/// The shader as it was before NDFs and filters: kept here verbatim as the reference.
fn previous_radiance(sh: &StandardShader, s: &Surface) -> V3 {
    let n = s.normal;
    let v = normalize_or(V3::splat(sh.eye) - s.position, n);
    let base = sh.base_color(s.uv);
    let m = &sh.material;
    let metallic = F4::splat(m.metallic);
    let f0 = V3::splat(Vec3::splat(m.specular)) * (1.0 - metallic) + base * metallic;
    let alpha = F4::splat(m.roughness);
    let diffuse = base * lambert(1.0 - metallic);
    let mut c = base * V3::splat(sh.ambient);
    for light in sh.lights {
        let (l, e) = light.incident(s.position);
        let h = normalize_or(l + v, n);
        let ndl = n.dot(l).max(F4::ZERO);
        let ndv = n.dot(v).max(F4::splat(1e-4));
        let ndh = n.dot(h).max(F4::ZERO);
        let vdh = v.dot(h).max(F4::ZERO);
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

/// An isotropic GGX scene (every material on the default path).
const ISO: &str = r#"
width = 96
height = 64
[camera]
eye = [0.0, 1.0, 3.5]
target = [0.0, 0.2, 0.0]
[[lights]]
kind = "point"
position = [1.5, 2.0, 2.0]
intensity = 12
[[lights]]
kind = "directional"
direction = [-0.3, -1.0, -0.4]
intensity = 1.5
[[materials]]
name = "smooth"
perceptual_roughness = 0.2
[[materials]]
name = "gold"
base_color = [1.0, 0.77, 0.34]
metallic = 1.0
roughness = 0.3
[[objects]]
shape = "sphere"
radius = 0.6
segments = 32
material = "smooth"
translate = [-0.7, 0.3, 0.0]
[[objects]]
shape = "sphere"
radius = 0.5
segments = 32
material = "gold"
translate = [0.7, 0.3, 0.0]
[[objects]]
shape = "plane"
size = 6
material = "smooth"
translate = [0.0, -0.3, 0.0]
"#;

/// `specular_aa = "none"` (the default) is bit-identical to the previous shader.
#[test]
fn none_is_bit_identical_to_the_previous_shader() {
    let s = scene(ISO);
    assert!(s
        .materials
        .iter()
        .all(|m| m.specular_aa == SpecularAa::None));
    let ctx = PreparedScene::new(&s).unwrap();
    let shaders: Vec<StandardShader> = (0..s.materials.len())
        .map(|m| ctx.standard_shader(m))
        .collect();
    let now = draw(&s, &|m, q| shaders[m].shade(q));
    let before = draw(&s, &|m, q| {
        previous_radiance(&shaders[m], &Surface::from_quad(q)).extend(F4::ONE)
    });
    assert_eq!(now.pixels.len(), before.pixels.len());
    for (i, (a, b)) in now.pixels.iter().zip(&before.pixels).enumerate() {
        assert_eq!(
            a.map(f32::to_bits),
            b.map(f32::to_bits),
            "pixel {i}: {a:?} vs {b:?}"
        );
    }
    // And the renderer's own colour view is the same image.
    let rendered = quadraster::render::render(&s, &Default::default()).unwrap();
    let covered = now.pixels.iter().filter(|p| p[3] > 0.0).count();
    assert!(covered > 1000);
    for (a, b) in rendered.data.pixels.iter().zip(&now.pixels) {
        if b[3] > 0.0 {
            assert_eq!(a[..3], b[..3]);
        }
    }
}

/// The general path with an isotropic GGX and no filter (forced by giving the
/// isotropic alpha as `anisotropic_roughness = [a, a]`) agrees with the original
/// path: same BRDF, evaluated in its matrix form.
#[test]
fn general_path_agrees_with_the_original_for_isotropic_ggx() {
    let s = scene(ISO);
    let ctx = PreparedScene::new(&s).unwrap();
    let original: Vec<StandardShader> = (0..s.materials.len())
        .map(|m| ctx.standard_shader(m))
        .collect();
    let general: Vec<StandardShader> = (0..s.materials.len())
        .map(|m| {
            let mut sh = ctx.standard_shader(m);
            let a = sh.material.roughness;
            sh.material.anisotropic_roughness = Some(glam::Vec2::splat(a));
            assert!(!sh.material.is_original());
            sh
        })
        .collect();
    let a = draw(&s, &|m, q| original[m].shade(q));
    let b = draw(&s, &|m, q| general[m].shade(q));
    let mut worst = 0.0f32;
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            let rel = (p[c] - q[c]).abs() / p[c].abs().max(1e-2);
            worst = worst.max(rel);
        }
    }
    assert!(worst < 1e-3, "worst relative difference {worst}");
}

const TINY: &str = r#"
width = 48
height = 48
[camera]
eye = [0.0, 0.0, 6.0]
target = [0.0, 0.0, 0.0]
fov_y_degrees = 20
[[lights]]
kind = "directional"
direction = [0.2, -0.1, -1.0]
intensity = 3
[[materials]]
name = "glossy"
roughness = 0.02
[[objects]]
shape = "sphere"
radius = 0.6
segments = 64
material = "glossy"
"#;

/// `scene` at `k` times the resolution, unfiltered, box-filtered down: the
/// supersampled reference of the papers (shading at every sub-pixel).
fn reference(text: &str, ndf: Ndf, k: u32) -> Image {
    let mut s = scene(text);
    s.materials[0].ndf = ndf;
    let (w, h) = (s.width, s.height);
    s.width *= k;
    s.height *= k;
    let big = quadraster::render::render(&s, &Default::default())
        .unwrap()
        .data;
    let mut out = Image::new(w, h, [0.0; 4]);
    for y in 0..h {
        for x in 0..w {
            let mut acc = [0.0f32; 4];
            for j in 0..k {
                for i in 0..k {
                    let p = big.pixels[((y * k + j) * w * k + x * k + i) as usize];
                    for c in 0..4 {
                        acc[c] += p[c] / (k * k) as f32;
                    }
                }
            }
            out.pixels[(y * w + x) as usize] = acc;
        }
    }
    out
}

fn rmse(a: &Image, b: &Image) -> f32 {
    let sum: f32 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (0..3).map(|c| (p[c] - q[c]).powi(2)).sum::<f32>())
        .sum();
    (sum / (3 * a.pixels.len()) as f32).sqrt()
}

/// Every filter brings a tiny, aliased highlight (alpha 0.02 on a sphere 27 pixels
/// across) closer to the 8x8 supersampled reference than no filter, for GGX and for
/// Beckmann.
#[test]
fn filters_approach_the_supersampled_reference() {
    for ndf in [Ndf::Ggx, Ndf::Beckmann] {
        let refimg = reference(TINY, ndf, 8);
        let err = |method: SpecularAa| {
            let mut s = scene(TINY);
            s.materials[0].ndf = ndf;
            s.set_specular_aa(method);
            let img = quadraster::render::render(&s, &Default::default())
                .unwrap()
                .data;
            rmse(&img, &refimg)
        };
        let none = err(SpecularAa::None);
        for method in methods().into_iter().skip(1) {
            let e = err(method);
            eprintln!("{ndf:?} {method:?}: RMSE {e} (none {none})");
            assert!(
                e < none,
                "{ndf:?} {method:?}: RMSE {e} vs {none} unfiltered"
            );
        }
    }
}
