//! The command line renders what the library renders: a scene file with glints and a
//! filter through `quadraster render --specular-aa` gives the library's PNG.

use std::path::Path;
use std::process::Command;

use quadraster::render::{render, RenderOptions};
use quadraster::resolve::to_rgb8;
use quadraster::scene::Scene;
use quadraster::shading::specular_aa::SpecularAa;

const T21: SpecularAa = SpecularAa::Tokuyoshi21 {
    axis_aligned: false,
};

/// A scene file with glints and a filter loads, and the CLI's `--specular-aa`
/// reaches glint materials: its PNG is the library's filtered render, which differs
/// from the unfiltered one.
#[test]
fn cli_specular_aa_applies_to_glint_materials() {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    let scene_path = root.join("scenes/glints/brushed_sphere.toml");
    let mut scene = quadraster::scene::load(&scene_path).unwrap_or_else(|e| panic!("{e}"));
    assert!(scene.materials[0].glints.is_some());
    scene.width = 96;
    scene.height = 72;
    let rgb = |s: &Scene| {
        let r = render(s, &RenderOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        to_rgb8(r.display(), r.encoding)
    };
    let plain = rgb(&scene);
    scene.set_specular_aa(T21);
    let filtered = rgb(&scene);
    let changed = plain
        .pixels()
        .zip(filtered.pixels())
        .filter(|(a, b)| a != b)
        .count();
    eprintln!("brushed_sphere 96x72: {changed} pixels change with tokuyoshi21");
    assert!(changed > 0);

    let dir =
        std::env::temp_dir().join(format!("quadraster-glints-filtered-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("f.png");
    let o = Command::new(env!("CARGO_BIN_EXE_quadraster"))
        .args(["render"])
        .arg(&scene_path)
        .args([
            "--width",
            "96",
            "--height",
            "72",
            "--specular-aa",
            "tokuyoshi21",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cli = image::open(&out).unwrap().to_rgb8();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        cli == filtered,
        "the CLI's --specular-aa render differs from the library's"
    );
}
