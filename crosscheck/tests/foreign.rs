//! WGSL shaders nobody here wrote (wgpu's `TextureBlitter` shader, wgpu-hal's halmark
//! sprites, naga's `inverse` polyfill), read from the wgpu crates' sources as cargo
//! resolved them, agree between quadraster's WGSL executor (their own vertex and
//! fragment stages) and lavapipe, within `crosscheck::foreign::tolerance` and the
//! forward cross-check's budgets. `crosscheck/charts/foreign_wgsl.md` records the
//! measurements.

use crosscheck::foreign::{self, Kind};
use crosscheck::gpu::GpuContext;

#[test]
fn foreign_shaders_agree_with_lavapipe() {
    let gpu = GpuContext::new().unwrap_or_else(|e| panic!("{e}"));
    let scenes = foreign::scenes().unwrap_or_else(|e| panic!("{e}"));
    let packages: Vec<&str> = scenes
        .iter()
        .flat_map(|s| s.origin.iter().map(|l| l.package.as_str()))
        .collect();
    for p in ["wgpu", "wgpu-hal", "naga"] {
        assert!(packages.contains(&p), "no scene from {p}");
    }
    let mut failed = Vec::new();
    for s in &scenes {
        let r = foreign::check(&gpu, s).unwrap_or_else(|e| panic!("{e}"));
        eprintln!("{}", r.row());
        assert!(r.both > 10_000, "{}: only {} pixels drawn", s.name, r.both);
        failed.extend(r.failures());
    }
    assert!(failed.is_empty(), "disagreements:\n{}", failed.join("\n"));
}

/// The comparison catches a half-texel-sized mistake: quadraster sampling the blit's
/// texture shifted by one texel column fails it.
#[test]
fn a_shifted_texture_fails_the_comparison() {
    let gpu = GpuContext::new().unwrap_or_else(|e| panic!("{e}"));
    let s = foreign::blit().unwrap();
    assert_eq!(s.kind, Kind::Sampled);
    let gpu_image = foreign::render_gpu(&gpu, &s).unwrap();
    let mut shifted = s.clone();
    let t = shifted.texture.as_mut().unwrap();
    for row in t.texels.rgba8.chunks_mut(t.texels.width as usize) {
        row.rotate_left(1);
    }
    let q = foreign::render_quadraster(&shifted).unwrap();
    let r = foreign::compare(&s, "lavapipe", &q, &gpu_image);
    assert!(
        !r.failures().is_empty(),
        "a shifted texture passed: {}",
        r.row()
    );
}

#[test]
fn a_missing_file_is_an_error_naming_it() {
    let e = foreign::locate("wgpu", "src/util/no_such_shader.wgsl").unwrap_err();
    assert!(
        e.contains("no_such_shader.wgsl") && e.contains("wgpu 30."),
        "{e}"
    );
    let e = foreign::locate("no-such-package", "x.wgsl").unwrap_err();
    assert!(e.contains("no-such-package"), "{e}");
}
