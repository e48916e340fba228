//! Temporal stability of glints: sparkles stay put under a sub-pixel camera pan
//! (flicker against a supersampled reference, [`metrics::flicker`]) where two wrong
//! variants a user might write flicker far more, and under an orbit the
//! frame-to-frame change shrinks with the angle step.
//!
//! Small images (64x48) so the tests stay fast in debug builds. Run with
//! `--nocapture` to see the measured numbers.

use std::path::Path;

use glam::Vec2;
use quadraster::quad::{Derivatives, Quad, F4, V2, V3, V4};
use quadraster::raster::{DrawOptions, PipelineState};
use quadraster::render::{draw_scene, jitter_matrix, render, PreparedScene, RenderOptions};
use quadraster::scene::{Camera, Scene};
use quadraster::shading::frame::normalize_or;
use quadraster::shading::glints::{GlintInput, GlintMaterial, GlintMethod};
use quadraster::shading::specular_aa::quad_tangent_frame;
use quadraster::shading::standard::Surface;
use quadraster::target::{Image, Target};
use quadraster_lab::camera_path::CameraPath;
use quadraster_lab::metrics;
use quadraster_lab::reference::sample_offsets;

const METHODS: [GlintMethod; 4] = GlintMethod::ALL;

/// The snow field of `scenes/glints/snow_plane.toml` at 64x48 with `method`.
fn snow_plane(method: GlintMethod) -> Scene {
    let path =
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("scenes/glints/snow_plane.toml");
    let mut s = quadraster::scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    s.width = 64;
    s.height = 48;
    for m in &mut s.materials {
        if let Some(g) = &mut m.glints {
            g.method = method;
        }
    }
    s
}

/// How the glint shader below finds its footprint.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Variant {
    /// The quad's `ddx_fine`/`ddy_fine` of the texture-space uv: what the library does.
    Footprint,
    /// Footprint ignored: cells sized for a footprint 8x smaller than the pixel,
    /// point-sampled at the pixel centre (a fixed fine cell size).
    PointSampled,
    /// Screen-space seeding: the glint uv is the pixel position (scaled to the
    /// texture-space footprint of the image centre), so the sparkles stick to the
    /// screen instead of the surface.
    ScreenSpace,
}

/// The specular glint term alone, `D_glint(h) n.l E`, with the glint uv and
/// footprint of `variant`. Everything but the footprint is shared, so the variants
/// differ only in how they find it.
fn glint_shader<'a>(
    scene: &'a Scene,
    variant: Variant,
    screen_scale: f32,
) -> impl Fn(&Quad) -> V4 + Sync + 'a {
    let m = &scene.materials[0];
    let g: GlintMaterial = m.glints.expect("a glint material");
    let sc = m.uv_scale;
    let eye = scene.camera.eye;
    let l = match scene.lights[0] {
        quadraster::scene::Light::Directional { direction, .. } => -direction.normalize(),
        _ => panic!("a directional light"),
    };
    move |q: &Quad| {
        let s = Surface::from_quad(q);
        let n = s.normal;
        let (t, b) = quad_tangent_frame(n);
        let v = normalize_or(V3::splat(eye) - s.position, n);
        let lv = V3::splat(l);
        let h = normalize_or(lv + v, n);
        let (uv, dx, dy) = match variant {
            Variant::Footprint | Variant::PointSampled => {
                let uv = V2::new(s.uv.x * sc.x, s.uv.y * sc.y);
                let (dx, dy) = (uv.ddx_fine(), uv.ddy_fine());
                if variant == Variant::PointSampled {
                    (uv, dx * 0.125, dy * 0.125)
                } else {
                    (uv, dx, dy)
                }
            }
            Variant::ScreenSpace => {
                let px = F4::new(0.5, 1.5, 0.5, 1.5) + q.x as f32;
                let py = F4::new(0.5, 0.5, 1.5, 1.5) + q.y as f32;
                let uv = V2::new(px * screen_scale, py * screen_scale);
                (uv, uv.ddx_fine(), uv.ddy_fine())
            }
        };
        let input = GlintInput {
            uv,
            duv_dx: dx,
            duv_dy: dy,
            h: V3::new(h.dot(t), h.dot(b), h.dot(n)),
            l_dot_h: None,
        };
        let d = g.evaluate(&input).d;
        let c = d * n.dot(lv).max(F4::ZERO) * 0.05;
        V4::new(c, c, c, F4::ONE)
    }
}

/// `shader` over `scene`, every pixel sampled at its centre plus `jitter`.
fn draw(scene: &Scene, jitter: [f32; 2], shader: &(dyn Fn(&Quad) -> V4 + Sync)) -> Image {
    let mut ctx = PreparedScene::new(scene).unwrap_or_else(|e| panic!("{e}"));
    ctx.view_proj = jitter_matrix(jitter, scene.width, scene.height) * ctx.view_proj;
    let mut target = Target::new(scene.width, scene.height, [0.0, 0.0, 0.0, 1.0]);
    draw_scene(
        &ctx,
        &mut target,
        &PipelineState::default(),
        |_| Box::new(move |q: &Quad| shader(q)),
        DrawOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    target.resolve_color()
}

/// The mean of `spp` jittered draws (the box pixel filter of `reference`).
fn supersampled(scene: &Scene, spp: u32, shader: &(dyn Fn(&Quad) -> V4 + Sync)) -> Image {
    let offsets = sample_offsets(spp).unwrap();
    let mut sum = vec![[0f64; 4]; (scene.width * scene.height) as usize];
    for &j in &offsets {
        for (s, p) in sum.iter_mut().zip(&draw(scene, j, shader).pixels) {
            for c in 0..4 {
                s[c] += p[c] as f64;
            }
        }
    }
    Image {
        width: scene.width,
        height: scene.height,
        pixels: sum
            .iter()
            .map(|s| s.map(|v| (v / offsets.len() as f64) as f32))
            .collect(),
    }
}

fn with_camera(scene: &Scene, c: Camera) -> Scene {
    let mut s = scene.clone();
    s.camera = c;
    s
}

/// Under a pan of a quarter pixel a frame, against a 16-spp reference of the
/// footprint-aware shader (the box filter over the pixel, per frame):
///
/// Measured values are in `scenes/glints/charts/glint_stability.txt` (the `pan:`
/// lines, in the order `zirr-kaplanyan16`, `-stable`, `deliot-belcour23`, `-stable`):
///
/// * the point-sampled variant flickers several times more than the footprint-aware
///   glints (14.3x, 15.0x, 16.6x, 5.7x; asserted 10x, 10x, 8x, 3x);
/// * the footprint-aware flicker stays below or near the reference's own
///   frame-to-frame change, i.e. the 1-spp image moves with the surface as the
///   reference does (0.78x, 0.68x, 0.79x, 1.34x; asserted below 0.85x, 0.75x, 0.95x,
///   1.6x: the stable DB23's 1-spp image is further from its own converged one);
/// * the screen-space variant has about the reference's own change as flicker by
///   construction (its image barely changes), so flicker cannot tell it apart; its
///   sparkles are in the wrong places, which the mean RMSE against the reference
///   shows (1.65x, 3.04x, 2.04x, 1.30x the footprint-aware glints'; asserted 1.5x,
///   2x, 1.5x, 1.15x).
#[test]
fn sparkles_stay_put_under_a_sub_pixel_pan() {
    let frames = 6;
    for method in METHODS {
        let scene = snow_plane(method);
        let path = CameraPath::Pan {
            start: scene.camera,
            height: scene.height,
            pixels_per_frame: Vec2::new(0.25, 0.0),
        };
        let cams = path.frames(frames);
        let screen_scale = screen_uv_scale(&scene);
        let render_seq = |variant: Variant, spp: u32| -> Vec<Image> {
            cams.iter()
                .map(|&c| {
                    let s = with_camera(&scene, c);
                    let sh = glint_shader(&s, variant, screen_scale);
                    if spp == 1 {
                        draw(&s, [0.0, 0.0], &sh)
                    } else {
                        supersampled(&s, spp, &sh)
                    }
                })
                .collect()
        };
        let reference = render_seq(Variant::Footprint, 16);
        let reference_change = metrics::mean_temporal_difference(&reference).unwrap();
        let mut flicker = Vec::new();
        let mut rmse = Vec::new();
        for variant in [
            Variant::Footprint,
            Variant::PointSampled,
            Variant::ScreenSpace,
        ] {
            let seq = render_seq(variant, 1);
            let f = metrics::flicker(&seq, &reference).unwrap();
            let e = seq
                .iter()
                .zip(&reference)
                .map(|(i, r)| metrics::rmse(i, r).unwrap())
                .sum::<f64>()
                / seq.len() as f64;
            eprintln!(
                "{} pan: {variant:?} flicker {f:.6} ({:.2}x the reference's own change {reference_change:.6}), mean RMSE {e:.6}",
                method.name(),
                f / reference_change
            );
            flicker.push(f);
            rmse.push(e);
        }
        let (min_ratio, own, screen) = match method {
            // The published kernel's bin switches and log-p weights leave its flicker
            // near the reference's own change (0.78x when measured) and its sparser,
            // noisier cells its RMSE closer to the screen-space variant's (1.65x); the
            // stable variant keeps them below 0.75x and above 2x.
            GlintMethod::ZirrKaplanyan16 => (10.0, 0.85, 1.5),
            GlintMethod::ZirrKaplanyan16Stable => (10.0, 0.75, 2.0),
            GlintMethod::DeliotBelcour23 => (8.0, 0.95, 1.5),
            GlintMethod::DeliotBelcour23Stable => (3.0, 1.6, 1.15),
        };
        assert!(
            flicker[1] > min_ratio * flicker[0],
            "{}: point-sampled flicker {} vs {}",
            method.name(),
            flicker[1],
            flicker[0]
        );
        assert!(
            flicker[0] < own * reference_change,
            "{}: flicker {} vs the reference's own change {reference_change}",
            method.name(),
            flicker[0]
        );
        assert!(
            rmse[2] > screen * rmse[0],
            "{}: screen-space RMSE {} vs {}",
            method.name(),
            rmse[2],
            rmse[0]
        );
    }
}

/// The uv extent of one pixel at the target's distance (for the screen-space
/// variant): the plane is 200 m, uv 0..1 across it, times `uv_scale`.
fn screen_uv_scale(scene: &Scene) -> f32 {
    let fp = quadraster_lab::camera_path::pixel_footprint(&scene.camera, scene.height);
    let m = &scene.materials[0];
    let plane_size = 200.0;
    fp / plane_size * m.uv_scale.x
}

/// A snow plane filling the view, seen from 45 degrees, orbited about the vertical
/// with steps of 1, 1/4 and 1/16 degree: a continuous image changes by `O(step)` in
/// every pixel, so both the mean and the RMS of the frame-to-frame change fall by 4
/// each time; a pop (a pixel jumping by a finite amount when some threshold is
/// crossed) happens to a fraction `O(step)` of the pixels, so the mean still falls by
/// 4 but the RMS only by 2.
#[test]
fn change_shrinks_with_the_orbit_step() {
    for method in METHODS {
        let text = format!(
            "width = 64\nheight = 48\nbackground = [0, 0, 0]\nambient = [0, 0, 0]\n\
             [camera]\neye = [0, 2.5, 2.5]\ntarget = [0, 0, 0]\nfov_y_degrees = 40\n\
             [[lights]]\nkind = \"directional\"\ndirection = [0.2, -0.6, -1]\nintensity = 1\n\
             [[materials]]\nname = \"snow\"\nbase_color = [0.85, 0.88, 0.95]\n\
             glints = \"snow\"\nglint_method = \"{}\"\n\
             [[objects]]\nshape = \"plane\"\nsize = 40\nsegments = 4\nmaterial = \"snow\"\n",
            method.name()
        );
        let scene = Scene::from_toml_str(&text, Path::new("tests/fixtures/orbit.toml"))
            .unwrap_or_else(|e| panic!("{e}"));
        let mut rows = Vec::new();
        for step in [1.0f32, 0.25, 0.0625] {
            let path = CameraPath::Orbit {
                start: scene.camera,
                degrees_per_frame: step,
            };
            let seq: Vec<Image> = path
                .frames(4)
                .into_iter()
                .map(|c| {
                    render(&with_camera(&scene, c), &RenderOptions::default())
                        .unwrap_or_else(|e| panic!("{e}"))
                        .data
                })
                .collect();
            let mean = metrics::mean_temporal_difference(&seq).unwrap();
            let mut sq = 0f64;
            let mut n = 0usize;
            for w in seq.windows(2) {
                for (a, b) in w[1].pixels.iter().zip(&w[0].pixels) {
                    for c in 0..3 {
                        sq += (a[c] as f64 - b[c] as f64).powi(2);
                        n += 1;
                    }
                }
            }
            let rms = (sq / n as f64).sqrt();
            eprintln!(
                "{} orbit step {step} deg: mean change {mean:.6}, RMS {rms:.6}",
                method.name()
            );
            rows.push((mean, rms));
        }
        for w in rows.windows(2) {
            let (mean_ratio, rms_ratio) = (w[0].0 / w[1].0, w[0].1 / w[1].1);
            eprintln!(
                "{}: 4x smaller step: mean change / {mean_ratio:.2}, RMS / {rms_ratio:.2}",
                method.name()
            );
            // The change vanishes with the step (no flicker of a still camera), and
            // so does its RMS: the kernels are continuous in the view almost
            // everywhere, so the RMS falls as the step; pops (a pixel jumping where a
            // threshold is crossed, to a fraction O(step) of the pixels) would make it
            // fall about 2x. Measured 3.41 to 4.74 (glint_stability.txt).
            assert!(
                mean_ratio > 3.0 && rms_ratio > 3.0,
                "{}: mean ratio {mean_ratio}, RMS ratio {rms_ratio}",
                method.name()
            );
        }
    }
}
