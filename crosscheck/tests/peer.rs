//! The speed peer does the cross-check port's work: its specialised pipelines give the
//! port's shaded-mode images, and the hand-written minimal shader of the full-screen
//! scene computes the same model. Without this the bench's ratios would compare
//! against a shader that skips work (or does other work).

use std::path::PathBuf;

use crosscheck::gpu::{GpuContext, MODE_SHADED};
use crosscheck::peer::{PeerShader, PeerTarget};
use quadraster::shading::specular_aa::SpecularAa;

fn scene(name: &str, w: u32, h: u32) -> quadraster::scene::Scene {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../scenes")
        .join(name);
    let s = quadraster::scene::load(&p).unwrap_or_else(|e| panic!("{e}"));
    crosscheck::frame::untextured(&crosscheck::frame::resized(&s, Some(w), Some(h)))
}

fn floats(bytes: &[u8]) -> Vec<[f32; 4]> {
    bytes
        .chunks_exact(16)
        .map(bytemuck::pod_read_unaligned::<[f32; 4]>)
        .collect()
}

/// Every specialisation the peer makes (original path, each filter on the general
/// path, glints, several lights) gives the port's uniform-branch images: the same WGSL
/// functions with the choices folded in. Most pixels are bit-identical; where a folded
/// constant lets the compiler fuse a multiply-add the port keeps apart (seen with the
/// axis-aligned Tokuyoshi 2021 filter's `2 sigma^2`), a few differ by float rounding,
/// so the bound is 1e-5 relative, far below any skipped term.
#[test]
fn specialised_peer_equals_the_port() {
    let gpu = GpuContext::new().unwrap_or_else(|e| panic!("{e}"));
    let mut cases = Vec::new();
    for name in [
        "default.toml",
        "perf/fullscreen_grazing.toml",
        "perf/snow.toml",
        "spheres.toml",
    ] {
        cases.push((name.to_string(), scene(name, 96, 64)));
    }
    for aa in [
        SpecularAa::KAPLANYAN16,
        SpecularAa::Tokuyoshi19,
        SpecularAa::Tokuyoshi21 { axis_aligned: true },
        SpecularAa::NORMAL_VARIANCE,
    ] {
        let mut s = scene("teapot.toml", 96, 64);
        s.set_specular_aa(aa);
        cases.push((format!("teapot {aa:?}"), s));
    }
    let mut out = Vec::new();
    for (name, s) in &cases {
        let (frame, _) = crosscheck_frame(s);
        let port = gpu.render(&frame, MODE_SHADED).unwrap();
        let peer = gpu
            .peer_frame(
                &frame,
                PeerShader::Specialised,
                PeerTarget::Rgba32Float,
                1.0,
            )
            .unwrap();
        gpu.draw_peer(&peer, &mut out).unwrap();
        let got = floats(&out);
        assert_eq!(got.len(), port.len(), "{name}");
        let mut worst = 0.0f32;
        for (a, b) in got.iter().zip(&port) {
            for c in 0..4 {
                worst = worst.max((a[c] - b[c]).abs() / b[c].abs().max(1e-3));
            }
        }
        assert!(
            worst <= 1e-5,
            "{name}: worst relative difference {worst} from the port"
        );
        // The 8-bit target: the tone map of the same radiance, sRGB-encoded by the
        // store (within 1 of quadraster's exact table: the store rounds its own way).
        let peer8 = gpu
            .peer_frame(&frame, PeerShader::Specialised, PeerTarget::Rgba8Srgb, 1.0)
            .unwrap();
        gpu.draw_peer(&peer8, &mut out).unwrap();
        for (px, (a, b)) in out.chunks_exact(4).zip(&port).enumerate() {
            if b[3] == 0.0 {
                continue; // background: transparent in both
            }
            for c in 0..3 {
                let want = quadraster::resolve::tone_map_8bit(b[c], 1.0) as i32;
                assert!(
                    (a[c] as i32 - want).abs() <= 1,
                    "{name}: pixel {px} channel {c}: {} vs {want}",
                    a[c]
                );
            }
        }
    }
}

/// The minimal shader is the full-screen scene's model: within 2e-3 (relative, or
/// absolute below 1e-2) of the specialised peer on every pixel. It skips the port's
/// guards and clamps, none of which bind on this plane; a dropped term (a light, the
/// filter, Fresnel) moves pixels by far more.
#[test]
fn minimal_shader_computes_the_same_model() {
    let gpu = GpuContext::new().unwrap_or_else(|e| panic!("{e}"));
    for name in ["perf/fullscreen.toml", "perf/fullscreen_grazing.toml"] {
        let s = scene(name, 192, 108);
        let (frame, _) = crosscheck_frame(&s);
        let mut peer = Vec::new();
        let mut minimal = Vec::new();
        let p = gpu
            .peer_frame(
                &frame,
                PeerShader::Specialised,
                PeerTarget::Rgba32Float,
                1.0,
            )
            .unwrap();
        gpu.draw_peer(&p, &mut peer).unwrap();
        let m = gpu
            .peer_frame(&frame, PeerShader::Minimal, PeerTarget::Rgba32Float, 1.0)
            .unwrap();
        gpu.draw_peer(&m, &mut minimal).unwrap();
        let (a, b) = (floats(&peer), floats(&minimal));
        let mut worst = 0.0f32;
        for (x, y) in a.iter().zip(&b) {
            for c in 0..3 {
                let d = (x[c] - y[c]).abs() / x[c].abs().max(1e-2);
                worst = worst.max(d);
            }
        }
        assert!(worst < 2e-3, "{name}: worst relative difference {worst}");
    }
}

/// The minimal K16 shader is the one-light Kaplanyan 2016 scenes' model: within 2e-3
/// (relative, or absolute below 1e-2) of the specialised peer on every pixel of the
/// plane, and on at least 98% of the 100k-triangle mesh's drawn pixels (the rest are
/// where it skips the port's guards: quads whose normals cross the tangent frame's
/// seam at n.z = 0, which the port's quad vote keeps continuous, and n.h near 0); and
/// it refuses a frame of another model.
#[test]
fn minimal_k16_shader_computes_the_same_model() {
    let gpu = GpuContext::new().unwrap_or_else(|e| panic!("{e}"));
    for (name, share) in [("perf/k16_plane.toml", 1.0), ("perf/dress_k16.toml", 0.98)] {
        let s = scene(name, 480, 270);
        let (frame, _) = crosscheck_frame(&s);
        let mut peer = Vec::new();
        let mut minimal = Vec::new();
        let p = gpu
            .peer_frame(
                &frame,
                PeerShader::Specialised,
                PeerTarget::Rgba32Float,
                1.0,
            )
            .unwrap();
        gpu.draw_peer(&p, &mut peer).unwrap();
        let m = gpu
            .peer_frame(&frame, PeerShader::MinimalK16, PeerTarget::Rgba32Float, 1.0)
            .unwrap();
        gpu.draw_peer(&m, &mut minimal).unwrap();
        let (a, b) = (floats(&peer), floats(&minimal));
        let (mut lit, mut close) = (0usize, 0usize);
        for (x, y) in a.iter().zip(&b) {
            if x[0] + x[1] + x[2] <= 0.0 {
                continue;
            }
            lit += 1;
            let d = (0..3)
                .map(|c| (x[c] - y[c]).abs() / x[c].abs().max(1e-2))
                .fold(0.0f32, f32::max);
            close += (d < 2e-3) as usize;
        }
        assert!(lit > 480 * 270 / 20, "{name}: {lit} pixels drawn");
        let got = close as f64 / lit as f64;
        eprintln!("{name}: {close} of {lit} drawn pixels within 2e-3");
        assert!(got >= share, "{name}: {close} of {lit} pixels within 2e-3");
    }
    // Two lights: not the shader's model.
    let (frame, _) = crosscheck_frame(&scene("perf/fullscreen.toml", 32, 32));
    let err = gpu
        .peer_frame(&frame, PeerShader::MinimalK16, PeerTarget::Rgba32Float, 1.0)
        .err()
        .expect("a two-light frame is refused");
    assert!(err.to_string().contains("one directional light"), "{err}");
}

fn crosscheck_frame(s: &quadraster::scene::Scene) -> (crosscheck::gpu::GpuFrame, Option<String>) {
    let ctx = quadraster::render::PreparedScene::new(s).unwrap();
    (crosscheck::frame::gpu_frame(&ctx), None)
}
