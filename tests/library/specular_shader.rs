//! The standard shader with NDFs, anisotropy and specular antialiasing, on small scenes
//! built in code: finite everywhere (grazing light and view, silhouettes, helper
//! lanes), the default path and the general one with Kaplanyan 2016's filter against an
//! independent `f64` implementation of the formulas, and the general path consistent
//! with the default one.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use glam::Vec3;
use quadraster::quad::{FragmentShader, LaneMask, Quad, F4, V3, V4};
use quadraster::raster::{DrawOptions, PipelineState};
use quadraster::render::{draw_scene, PreparedScene};
use quadraster::scene::Scene;
use quadraster::shading::brdf::Ndf;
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

/// An independent `f64` implementation of the standard shader's formulas, from the
/// papers (not from the library's BRDF functions): the oracle the shader is compared
/// against lane by lane. It takes the shader's per-lane inputs (position, interpolated
/// normal, tangent frame) and its uniforms as data.
mod oracle {
    use quadraster::shading::standard::{ShaderLight, StandardShader};
    use std::f64::consts::PI;

    pub type D3 = [f64; 3];

    pub fn d3(v: glam::Vec3) -> D3 {
        [v.x as f64, v.y as f64, v.z as f64]
    }
    fn dot(a: D3, b: D3) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }
    fn add(a: D3, b: D3) -> D3 {
        [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
    }
    fn sub(a: D3, b: D3) -> D3 {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }
    fn mul(a: D3, k: f64) -> D3 {
        [a[0] * k, a[1] * k, a[2] * k]
    }
    fn unit(a: D3) -> D3 {
        mul(a, 1.0 / dot(a, a).sqrt())
    }
    fn cross(a: D3, b: D3) -> D3 {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    }
    /// Some orthonormal tangent frame at `n` (the isotropic lobe does not depend on it).
    fn basis(n: D3) -> (D3, D3) {
        let a = if n[0].abs() < 0.9 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        let t = unit(sub(a, mul(n, dot(a, n))));
        (t, cross(n, t))
    }

    /// GGX / Trowbridge-Reitz, isotropic, from `cos = n.h` (Trowbridge and Reitz 1975;
    /// Walter et al. 2007, eq. 33): `D = alpha^2 / (pi (cos^2 (alpha^2 - 1) + 1)^2)`.
    /// The default path clamps `n.h` at 0 rather than applying the paper's `chi+(n.h)`,
    /// so a half vector below the surface (interpolated normals at a silhouette) gets
    /// `alpha^2 / pi` there; the oracle takes the shader's convention.
    pub fn d_ggx_iso(cos: f64, a2: f64) -> f64 {
        let t = cos * cos * (a2 - 1.0) + 1.0;
        a2 / (PI * t * t)
    }

    /// GGX, anisotropic (Walter et al. 2007, eq. 33, stretched to `(alpha_x, alpha_y)`
    /// as in Heitz 2014, anisotropic GGX), `h` in the tangent frame, with `chi+(h.n)`:
    /// `D = 1 / (pi alpha_x alpha_y (h_x^2 / alpha_x^2 + h_y^2 / alpha_y^2 + h_z^2)^2)`.
    pub fn d_ggx(h: D3, ax2: f64, ay2: f64) -> f64 {
        if h[2] <= 0.0 {
            return 0.0;
        }
        let t = h[0] * h[0] / ax2 + h[1] * h[1] / ay2 + h[2] * h[2];
        1.0 / (PI * (ax2 * ay2).sqrt() * t * t)
    }

    /// Smith's `Lambda` for GGX: `G1 = 2 / (1 + sqrt(1 + alpha^2 tan^2 theta))` (Walter
    /// et al. 2007, eq. 34) is `1 / (1 + Lambda)`, so
    /// `Lambda = (sqrt(1 + alpha_o^2 tan^2 theta) - 1) / 2`, with the roughness projected
    /// on the direction's azimuth, `alpha_o^2 = alpha_x^2 cos^2 phi + alpha_y^2 sin^2 phi`
    /// (Heitz 2014, anisotropic Smith).
    fn lambda_ggx(w: D3, ax2: f64, ay2: f64) -> f64 {
        let r2 = w[0] * w[0] + w[1] * w[1];
        let ao2 = if r2 > 0.0 {
            (ax2 * w[0] * w[0] + ay2 * w[1] * w[1]) / r2
        } else {
            ax2
        };
        // From the (clamped) cosine: `n.v` below 1e-4 counts as 1e-4, as in the shader.
        let tan2 = (1.0 - w[2] * w[2]) / (w[2] * w[2]);
        ((1.0 + ao2 * tan2).sqrt() - 1.0) / 2.0
    }

    /// Height-correlated Smith, `G2 = 1 / (1 + Lambda(l) + Lambda(v))` (Heitz 2014,
    /// eq. 99), as the visibility `G2 / (4 n.l n.v)`.
    pub fn visibility(l: D3, v: D3, ax2: f64, ay2: f64) -> f64 {
        let g2 = 1.0 / (1.0 + lambda_ggx(l, ax2, ay2) + lambda_ggx(v, ax2, ay2));
        g2 / (4.0 * l[2] * v[2])
    }

    /// Schlick's Fresnel, `F = F0 + (1 - F0) (1 - cos)^5` (Schlick 1994, eq. 15).
    pub fn fresnel(f0: f64, cos: f64) -> f64 {
        f0 + (1.0 - f0) * (1.0 - cos).powi(5)
    }

    /// Kaplanyan, Hill, Patney and Lefohn 2016, Sec. 4 (the talk's listing): the
    /// plane-plane half vector `h_t / h_n, h_b / h_n`, the half extent of the bounding
    /// rectangle of its pixel footprint, `(|ddx| + |ddy|) / 2` clamped to `clamp`,
    /// added to the squared alphas as the covariance `2 rect^2`.
    pub fn kaplanyan16(a2: (f64, f64), hpp: [[f64; 2]; 4], lane: usize, clamp: f64) -> (f64, f64) {
        // Fine derivatives over the quad (lanes 0 1 / 2 3): the row's and the
        // column's difference.
        let (x0, x1) = if lane < 2 { (0, 1) } else { (2, 3) };
        let (y0, y1) = if lane % 2 == 0 { (0, 2) } else { (1, 3) };
        let rect = |c: usize| {
            let dx = hpp[x1][c] - hpp[x0][c];
            let dy = hpp[y1][c] - hpp[y0][c];
            ((dx.abs() + dy.abs()) / 2.0).min(clamp)
        };
        let (rx, ry) = (rect(0), rect(1));
        (a2.0 + 2.0 * rx * rx, a2.1 + 2.0 * ry * ry)
    }

    /// The incident direction (unit, towards the light) and irradiance at `p`: a point
    /// light's intensity over the squared distance, a directional light's irradiance.
    fn incident(light: &ShaderLight, p: D3) -> (D3, D3) {
        match *light {
            ShaderLight::Point {
                position,
                intensity,
            } => {
                let d = sub(d3(position), p);
                (unit(d), mul(d3(intensity), 1.0 / dot(d, d)))
            }
            ShaderLight::Directional {
                direction,
                irradiance,
            } => (mul(unit(d3(direction)), -1.0), d3(irradiance)),
        }
    }

    /// The filter the oracle applies, per lane, to the squared alphas.
    #[derive(Clone, Copy)]
    pub enum Filter {
        None,
        Kaplanyan16(f64),
    }

    /// The radiance at the four lanes of a quad: Lambert diffuse `base (1 - metallic) /
    /// pi` plus `F D V`, times the irradiance and `n.l`, per light, plus the ambient
    /// term; `n.v` at least `1e-4` and `n.l`, `n.h`, `v.h` at least 0, as the shader
    /// clamps them. `frame` is each lane's `(t, b)`, or `None` for the isotropic default
    /// path (any frame gives it the same value).
    pub fn radiance(
        sh: &StandardShader,
        p: [D3; 4],
        raw_n: [D3; 4],
        frame: Option<[(D3, D3); 4]>,
        filter: Filter,
    ) -> [D3; 4] {
        let m = &sh.material;
        let base = d3(m.base_color);
        let metallic = m.metallic as f64;
        let f0 = add(
            mul([m.specular as f64; 3], 1.0 - metallic),
            mul(base, metallic),
        );
        let (ax, ay) = match m.anisotropic_roughness {
            Some(a) => (a.x as f64, a.y as f64),
            None => (m.roughness as f64, m.roughness as f64),
        };
        let a2 = match filter {
            // The default path squares alpha as it is.
            Filter::None => (ax * ax, ay * ay),
            // The general path raises it to the library's floor `MIN_ALPHA = 1e-3`.
            Filter::Kaplanyan16(_) => ((ax * ax).max(1e-6), (ay * ay).max(1e-6)),
        };
        let eye = d3(sh.eye);
        let n: [D3; 4] = raw_n.map(unit);
        let v: [D3; 4] = std::array::from_fn(|i| unit(sub(eye, p[i])));
        let frame = frame.unwrap_or_else(|| n.map(basis));
        let ambient = d3(sh.ambient);
        let mut out = [[
            base[0] * ambient[0],
            base[1] * ambient[1],
            base[2] * ambient[2],
        ]; 4];
        for light in sh.lights {
            let inc: [(D3, D3); 4] = std::array::from_fn(|i| incident(light, p[i]));
            let h: [D3; 4] = std::array::from_fn(|i| unit(add(inc[i].0, v[i])));
            let local = |i: usize, w: D3| [dot(w, frame[i].0), dot(w, frame[i].1), dot(w, n[i])];
            // The plane-plane half vector, 0 where `h.n <= 1e-4` (the shader's guard
            // against helper lanes past the silhouette).
            let hpp: [[f64; 2]; 4] = std::array::from_fn(|i| {
                let hl = local(i, h[i]);
                if hl[2] > 1e-4 {
                    [hl[0] / hl[2], hl[1] / hl[2]]
                } else {
                    [0.0, 0.0]
                }
            });
            for i in 0..4 {
                let (l, e) = inc[i];
                let ndl = dot(n[i], l);
                if ndl <= 0.0 {
                    continue;
                }
                let (ax2, ay2) = match filter {
                    Filter::None => a2,
                    Filter::Kaplanyan16(clamp) => kaplanyan16(a2, hpp, i, clamp),
                };
                let hl = local(i, h[i]);
                let d = match filter {
                    Filter::None => d_ggx_iso(hl[2].max(0.0), ax2),
                    Filter::Kaplanyan16(_) => d_ggx(hl, ax2, ay2),
                };
                let mut ll = local(i, l);
                ll[2] = ndl;
                let mut vl = local(i, v[i]);
                vl[2] = vl[2].max(1e-4);
                let spec = d * visibility(ll, vl, ax2, ay2);
                let vdh = dot(v[i], h[i]).max(0.0);
                for c in 0..3 {
                    let diffuse = base[c] * (1.0 - metallic) / PI;
                    out[i][c] += (diffuse + fresnel(f0[c], vdh) * spec) * e[c] * ndl;
                }
            }
        }
        out
    }
}

/// Draws `s` with `shade` and, on every live lane, compares each channel with the
/// oracle's value: the largest relative difference (over `max(|oracle|, 1e-2)`) and the
/// lane count.
fn worst_against_oracle(
    s: &Scene,
    shaders: &[StandardShader],
    filter: oracle::Filter,
    general: bool,
) -> (f64, usize) {
    use std::sync::Mutex;
    let worst = Mutex::new((0.0f64, 0usize));
    draw(s, &|m, q| {
        let sh = &shaders[m];
        let surface = Surface::from_quad(q);
        let (c, frame) = if general {
            let (t, b) = StandardShader::tangent_frame(q, &surface);
            let frame = std::array::from_fn(|i| (oracle::d3(t.lane(i)), oracle::d3(b.lane(i))));
            (sh.radiance_in_frame(&surface, t, b), Some(frame))
        } else {
            (sh.shade(q).xyz(), None)
        };
        let want = oracle::radiance(
            sh,
            std::array::from_fn(|i| oracle::d3(surface.position.lane(i))),
            std::array::from_fn(|i| oracle::d3(surface.raw_normal.lane(i))),
            frame,
            filter,
        );
        let mut w = worst.lock().unwrap();
        for (i, want) in want.iter().enumerate() {
            if !q.live.to_array()[i] {
                continue;
            }
            let got = c.lane(i);
            for (g, o) in [got.x, got.y, got.z].into_iter().zip(want) {
                let rel = (g as f64 - o).abs() / o.abs().max(1e-2);
                w.0 = w.0.max(rel);
            }
            w.1 += 1;
        }
        c.extend(F4::ONE)
    });
    worst.into_inner().unwrap()
}

/// An isotropic GGX scene (every material on the default path).
/// The default path against the oracle, relative (over `max(|oracle|, 1e-2)`): measured
/// 2.9e-5, the f32 cancellation in `(n.h)^2 (alpha^2 - 1) + 1` at the peak of the
/// alpha 0.04 lobe; the bound is 3.4x that.
const DEFAULT_PATH_TOL: f64 = 1e-4;
/// The general path with Kaplanyan 2016 against the oracle: measured 1.02e-6 (the slope
/// form has no such cancellation); the bound is 3.9x that.
const GENERAL_PATH_TOL: f64 = 4e-6;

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

/// `specular_aa = "none"` (the default path: isotropic GGX, height-correlated Smith,
/// Schlick, Lambert) against the `f64` oracle on every live lane of the isotropic scene.
#[test]
fn default_path_matches_the_f64_oracle() {
    let s = scene(ISO);
    assert!(s
        .materials
        .iter()
        .all(|m| m.specular_aa == SpecularAa::None));
    let ctx = PreparedScene::new(&s).unwrap();
    let shaders: Vec<StandardShader> = (0..s.materials.len())
        .map(|m| ctx.standard_shader(m))
        .collect();
    assert!(shaders
        .iter()
        .all(|sh| sh.material.is_original() && sh.base_color_texture.is_none()));
    let (worst, lanes) = worst_against_oracle(&s, &shaders, oracle::Filter::None, false);
    eprintln!(
        "default path vs the f64 oracle: worst relative difference {worst:.2e} on {lanes} lanes"
    );
    assert!(lanes > 1000);
    assert!(
        worst < DEFAULT_PATH_TOL,
        "worst relative difference {worst:e}"
    );
    // And the renderer's own colour view is the image these shaders draw.
    let now = draw(&s, &|m, q| shaders[m].shade(q));
    let rendered = quadraster::render::render(&s, &Default::default()).unwrap();
    let covered = now.pixels.iter().filter(|p| p[3] > 0.0).count();
    assert!(covered > 1000);
    for (a, b) in rendered.data.pixels.iter().zip(&now.pixels) {
        if b[3] > 0.0 {
            assert_eq!(a[..3], b[..3]);
        }
    }
}

/// The general path with Kaplanyan 2016's filter, an anisotropic and an isotropic GGX
/// material, against the `f64` oracle (its own fine derivatives of the plane-plane half
/// vector, in the shader's tangent frame) on every live lane.
#[test]
fn kaplanyan16_general_path_matches_the_f64_oracle() {
    let mut s = scene(ISO);
    s.set_specular_aa(SpecularAa::KAPLANYAN16);
    let ctx = PreparedScene::new(&s).unwrap();
    let shaders: Vec<StandardShader> = (0..s.materials.len())
        .map(|m| {
            let mut sh = ctx.standard_shader(m);
            if m == 1 {
                sh.material.anisotropic_roughness = Some(glam::Vec2::new(0.1, 0.4));
            }
            assert!(!sh.material.is_original() && sh.base_color_texture.is_none());
            sh
        })
        .collect();
    let filter =
        oracle::Filter::Kaplanyan16(quadraster::shading::specular_aa::KAPLANYAN16_CLAMP as f64);
    let (worst, lanes) = worst_against_oracle(&s, &shaders, filter, true);
    eprintln!("kaplanyan16 general path vs the f64 oracle: worst relative difference {worst:.2e} on {lanes} lanes");
    assert!(lanes > 1000);
    assert!(
        worst < GENERAL_PATH_TOL,
        "worst relative difference {worst:e}"
    );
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
    eprintln!(
        "general path vs the default one, isotropic GGX: worst relative difference {worst:.2e}"
    );
    // Measured 2.86e-5 (the default path's f32 cancellation near the peak, as against
    // the oracle); the bound is 3.5x that.
    assert!(worst < 1e-4, "worst relative difference {worst}");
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
