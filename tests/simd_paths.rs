//! Every SIMD level this machine supports ([`quadraster::simd`]) renders the same
//! bytes: the shipped scenes, a textured normal-mapped one, the glint goldens and a
//! debug view, compared bit for bit (linear float data) with the portable level and
//! (8-bit PNG pixels) with `golden/`.
//!
//! At least two levels run wherever the CPU has AVX2 (`common::simd_levels` checks the
//! CPU's flags itself and prints the levels). The level is process-wide state: the
//! tests hold [`LEVEL_LOCK`] while they set it.

mod common;

use std::path::PathBuf;

use quadraster::golden;
use quadraster::render::{render, RenderOptions};
use quadraster::resolve::to_rgb8;
use quadraster::scene::Scene;
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::simd::{self, SimdLevel};
use quadraster::views::View;

use common::{bits, golden_dir, root};

static LEVEL_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// (golden name, scene path, specular filter override, view).
fn cases() -> Vec<(String, PathBuf, Option<SpecularAa>, View)> {
    let mut out = Vec::new();
    for stem in ["default", "checker_plane", "teapot", "spheres"] {
        out.push((
            stem.to_string(),
            root().join(format!("scenes/{stem}.toml")),
            None,
            View::Color,
        ));
    }
    for stem in ["snow_plane", "snow_plane_db23", "brushed_sphere"] {
        out.push((
            format!("glints-{stem}"),
            root().join(format!("scenes/glints/{stem}.toml")),
            None,
            View::Color,
        ));
    }
    out.push((
        "specular-normal_mapped-tokuyoshi21".into(),
        root().join("scenes/specular/normal_mapped.toml"),
        Some(SpecularAa::Tokuyoshi21 {
            axis_aligned: false,
        }),
        View::Color,
    ));
    out.push((
        "view-default-helpers".into(),
        root().join("scenes/default.toml"),
        None,
        View::Helpers,
    ));
    out
}

fn load(path: &std::path::Path, aa: Option<SpecularAa>, view: View) -> Scene {
    let mut scene = quadraster::scene::load(path).unwrap_or_else(|e| panic!("{e}"));
    if let Some(m) = aa {
        scene.set_specular_aa(m);
    }
    if view != View::Color {
        // The debug-view goldens are 320x240.
        scene.width = 320;
        scene.height = 240;
    }
    scene
}

#[test]
fn every_level_renders_identical_bytes() {
    let _lock = LEVEL_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let levels = common::simd_levels("every_level_renders_identical_bytes");
    let mut failures = Vec::new();
    let mut rendered = 0;
    let cases = cases();
    for (name, path, aa, view) in &cases {
        let (name, aa, view) = (name.as_str(), *aa, *view);
        let scene = load(path, aa, view);
        let opts = RenderOptions {
            view,
            ..RenderOptions::default()
        };
        let mut reference: Option<(Vec<u32>, Vec<u32>)> = None;
        for &level in &levels {
            simd::set_level(level).unwrap();
            assert_eq!(simd::level(), level);
            let r = render(&scene, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
            let got = (bits(&r.data), bits(r.display()));
            match &reference {
                None => reference = Some(got),
                Some(want) if *want != got => {
                    failures.push(format!("{name}: {} differs from portable", level.name()))
                }
                Some(_) => {}
            }
            rendered += 1;
            let png = to_rgb8(r.display(), r.encoding);
            if let Err(e) = golden::check(&golden_dir(), name, &png) {
                failures.push(format!("{name} on {}: {e}", level.name()));
            }
        }
    }
    simd::set_level(SimdLevel::preferred()).unwrap();
    // Every case on every level, each compared with its golden and (past the first
    // level) with the portable bytes.
    assert_eq!(rendered, cases.len() * levels.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn unsupported_levels_are_refused_by_name() {
    let _lock = LEVEL_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    for level in simd::LEVELS {
        match simd::set_level(level) {
            Ok(()) => assert!(level.is_supported()),
            Err(e) => assert!(!level.is_supported() && e.contains(level.name()), "{e}"),
        }
    }
    simd::set_level(SimdLevel::preferred()).unwrap();
}
