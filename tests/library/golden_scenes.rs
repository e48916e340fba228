//! Golden images: every scene in `scenes/` and the debug views, compared exactly (8-bit
//! RGB, as the CLI writes PNGs) with `golden/`.
//!
//! A scene added without a golden fails with the library's "no golden image" error; to
//! create or accept goldens on purpose, run with `QUADRASTER_UPDATE_GOLDEN=1` and look
//! at the images before committing them.

use crate::common;

use std::path::{Path, PathBuf};

use quadraster::golden::{self, GoldenError, GOLDEN_UPDATE_VAR};
use quadraster::render::Rendered;
use quadraster::resolve::to_rgb8;
use quadraster::scene::Scene;
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::views::{DerivativeKind, Quantity, View};

use common::{golden_dir, load_scene, render_view, scene_files, TempDir};

/// The 8-bit image the CLI would write for `rendered` as PNG.
fn png_pixels(rendered: &Rendered) -> image::RgbImage {
    to_rgb8(rendered.display(), rendered.encoding)
}

/// Renders `view` of `scene` and checks it against `golden/NAME.png`.
fn check_view(scene: &Scene, view: View, name: &str) -> Result<(), String> {
    let rendered = render_view(scene, view, None);
    golden::check(&golden_dir(), name, &png_pixels(&rendered)).map_err(|e| e.to_string())
}

/// Panics listing every failure, so one run reports all stale goldens at once.
fn report(failures: Vec<String>) {
    assert!(
        failures.is_empty(),
        "{} golden comparison(s) failed:\n  {}",
        failures.len(),
        failures.join("\n  ")
    );
}

/// The debug views checked on each scene, at 320x240: (scene file, views).
fn debug_views() -> Vec<(&'static str, Vec<View>)> {
    use DerivativeKind::*;
    vec![
        (
            "default.toml",
            vec![
                View::Depth,
                View::Normal,
                View::Uv,
                View::Coverage,
                View::Overdraw,
                View::Helpers,
                View::QuadGrid,
                View::Derivative(DdxFine, Quantity::HppX),
            ],
        ),
        (
            "checker_plane.toml",
            [DdxFine, DdyFine, DdxCoarse, DdyCoarse]
                .into_iter()
                .map(|k| View::Derivative(k, Quantity::UvX))
                .collect(),
        ),
    ]
}

/// Magnified close-ups (as `render --crop X,Y,W,H --zoom N` writes them) at the
/// scene's own size: (golden name, scene file, view, crop, zoom).
type Closeup = (&'static str, &'static str, View, [u32; 4], u32);
fn closeups() -> Vec<Closeup> {
    vec![
        (
            "closeup-default-helpers",
            "default.toml",
            View::Helpers,
            [296, 118, 48, 36],
            8,
        ),
        (
            "closeup-default-quad-grid",
            "default.toml",
            View::QuadGrid,
            [296, 118, 48, 36],
            8,
        ),
    ]
}

/// The golden name of a debug view.
fn view_golden_name(scene_file: &str, view: View) -> String {
    let stem = scene_file.trim_end_matches(".toml");
    format!("view-{stem}-{}", view.slug())
}

#[test]
fn every_scene_matches_its_golden() {
    let scenes = scene_files();
    assert!(
        scenes.len() >= 4,
        "expected at least the four shipped scenes in scenes/, found {scenes:?}"
    );
    let mut failures = Vec::new();
    for (name, path) in &scenes {
        let scene = match quadraster::scene::load(path) {
            Ok(s) => s,
            Err(e) => {
                failures.push(format!("{name}: scene does not load: {e}"));
                continue;
            }
        };
        if let Err(e) = check_view(&scene, View::Color, name) {
            failures.push(e);
        }
    }
    report(failures);
}

#[test]
fn debug_views_match_their_goldens() {
    let mut failures = Vec::new();
    for (file, views) in debug_views() {
        let mut scene = load_scene(file);
        scene.width = 320;
        scene.height = 240;
        for view in views {
            if let Err(e) = check_view(&scene, view, &view_golden_name(file, view)) {
                failures.push(e);
            }
        }
    }
    report(failures);
}

/// The study scenes that illustrate README's glint and specular sections, each a
/// golden so the pictures there are what the code renders: glint scenes as they are;
/// the specular failure cases unfiltered and with Tokuyoshi & Kaplanyan 2021.
/// (sponza_glossy, 76k triangles for the charts, is covered by `cli/tests/cli/specular_study.rs`.)
fn study_goldens() -> Vec<(String, PathBuf, Option<SpecularAa>)> {
    let root = common::root();
    let mut out = Vec::new();
    for stem in [
        "snow_plane",
        "snow_plane_db23",
        "brushed_sphere",
        "sand_ripples",
    ] {
        out.push((
            format!("glints-{stem}"),
            root.join(format!("scenes/glints/{stem}.toml")),
            None,
        ));
    }
    // The default scene unfiltered, for the gallery beside its golden (filtered).
    out.push((
        "default-specular-aa-none".to_string(),
        root.join("scenes/default.toml"),
        Some(SpecularAa::None),
    ));
    for stem in [
        "glossy_teapot",
        "far_spheres",
        "bumpy",
        "flat_facets",
        "grazing",
        "tiny_triangles",
        "silhouettes",
        "normal_mapped",
    ] {
        let path = root.join(format!("scenes/specular/{stem}.toml"));
        out.push((
            format!("specular-{stem}-none"),
            path.clone(),
            Some(SpecularAa::None),
        ));
        out.push((
            format!("specular-{stem}-tokuyoshi21"),
            path,
            Some(SpecularAa::Tokuyoshi21 {
                axis_aligned: false,
            }),
        ));
    }
    out
}

#[test]
fn study_scenes_match_their_goldens() {
    let mut failures = Vec::new();
    for (name, path, method) in study_goldens() {
        let mut scene = match quadraster::scene::load(&path) {
            Ok(s) => s,
            Err(e) => {
                failures.push(format!("{name}: scene does not load: {e}"));
                continue;
            }
        };
        if let Some(m) = method {
            scene.set_specular_aa(m);
        }
        if let Err(e) = check_view(&scene, View::Color, &name) {
            failures.push(e);
        }
    }
    report(failures);
}

#[test]
fn closeups_match_their_goldens() {
    let mut failures = Vec::new();
    for (name, file, view, [x, y, w, h], zoom) in closeups() {
        let scene = load_scene(file);
        let rendered = render_view(&scene, view, None);
        let big = quadraster::views::magnify(rendered.display(), x, y, w, h, zoom);
        let rgb = to_rgb8(&big, quadraster::resolve::Encoding::Display);
        if let Err(e) = golden::check(&golden_dir(), name, &rgb) {
            failures.push(e.to_string());
        }
    }
    report(failures);
}

/// Every `golden/*.png` belongs to a scene or a debug view checked above, so a renamed
/// or removed scene does not leave a golden behind that nothing checks.
#[test]
fn no_orphan_goldens() {
    let mut expected: Vec<String> = scene_files().into_iter().map(|(n, _)| n).collect();
    for (file, views) in debug_views() {
        expected.extend(views.into_iter().map(|v| view_golden_name(file, v)));
    }
    expected.extend(closeups().into_iter().map(|c| c.0.to_string()));
    expected.extend(study_goldens().into_iter().map(|c| c.0));
    // Checked by wgsl/tests/wgsl/scene_materials.rs (a WGSL material: the library's
    // tests cannot compile it).
    expected.push("wgsl-checker".to_string());
    // Checked by tests/library/glint_scenes.rs (talk_scenes_match_their_goldens,
    // elongated_cells_match_their_goldens).
    expected.extend(
        [
            "glints-snow_terrain-zk16",
            "glints-snow_terrain-db23",
            "glints-car_grooves-zk16",
            "glints-car_grooves-db23",
            "glints-fullscreen-zk16",
            "glints-fullscreen-db23",
            "glints-dress-zk16",
            "glints-dress-db23",
            "glints-car_grooves-zk16-tokuyoshi21",
            "glints-snow_terrain-zk16-stable",
            "glints-brushed_sphere-zk16-square",
            "glints-brushed_sphere-zk16-elongated",
        ]
        .map(String::from),
    );
    let dir = golden_dir();
    let entries = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: the golden images are missing: {e}", dir.display()));
    let mut orphans = Vec::new();
    for entry in entries {
        let name = entry
            .expect("directory entry")
            .file_name()
            .to_string_lossy()
            .into_owned();
        let Some(stem) = name.strip_suffix(".png") else {
            continue;
        };
        // Left by a failed comparison; not goldens.
        if stem.ends_with(".actual") || stem.ends_with(".diff") {
            continue;
        }
        if !expected.iter().any(|e| e == stem) {
            orphans.push(name);
        }
    }
    assert!(
        orphans.is_empty(),
        "{}: goldens that no test checks: {orphans:?}",
        dir.display()
    );
}

/// Skips a test of the comparison itself while goldens are being updated (`check`
/// then writes instead of comparing).
fn skip_when_updating(test: &str) -> bool {
    if golden::updating() {
        println!(
            "note: {test} skipped: {GOLDEN_UPDATE_VAR}=1 makes check() write instead of compare"
        );
        return true;
    }
    false
}

/// Copies `golden/NAME.png` into a fresh temp dir.
fn temp_copy_of_golden(name: &str) -> (TempDir, PathBuf) {
    let src = golden_dir().join(format!("{name}.png"));
    assert!(
        src.is_file(),
        "{}: missing; create the goldens first ({GOLDEN_UPDATE_VAR}=1 cargo test)",
        src.display()
    );
    let tmp = TempDir::new("golden");
    let dst = tmp.join(&format!("{name}.png"));
    std::fs::copy(&src, &dst).unwrap_or_else(|e| panic!("{}: {e}", dst.display()));
    (tmp, dst)
}

fn decode(path: &Path) -> image::RgbImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8()
}

#[test]
fn one_flipped_pixel_is_a_mismatch() {
    if skip_when_updating("one_flipped_pixel_is_a_mismatch") {
        return;
    }
    let name = "spheres";
    let (tmp, golden_copy) = temp_copy_of_golden(name);
    let before = std::fs::read(&golden_copy).expect("read the golden copy");

    let rendered = render_view(&load_scene("spheres.toml"), View::Color, None);
    let mut rgb = png_pixels(&rendered);
    // The unchanged render passes against the copy...
    golden::check(tmp.path(), name, &rgb).unwrap_or_else(|e| panic!("{e}"));

    // ...and one pixel changed in every channel is reported as exactly one pixel.
    let (x, y) = (rgb.width() / 3, rgb.height() / 2);
    let original = *rgb.get_pixel(x, y);
    let flipped = image::Rgb(original.0.map(|v| 255 - v));
    rgb.put_pixel(x, y, flipped);
    let expected_max = original
        .0
        .iter()
        .map(|&v| v.abs_diff(255 - v))
        .max()
        .unwrap();

    match golden::check(tmp.path(), name, &rgb) {
        Err(GoldenError::Mismatch {
            golden,
            actual,
            diff,
            pixels,
            max_channel_difference,
        }) => {
            assert_eq!(pixels, 1);
            assert_eq!(max_channel_difference, expected_max);
            assert_eq!(golden, golden_copy);
            assert_eq!(actual, tmp.join(&format!("{name}.actual.png")));
            assert_eq!(diff, tmp.join(&format!("{name}.diff.png")));
            // The actual image is what was checked; the diff marks only that pixel red.
            assert_eq!(decode(&actual), rgb, "{}", actual.display());
            let d = decode(&diff);
            assert_eq!(d.dimensions(), rgb.dimensions());
            let red: Vec<(u32, u32)> = d
                .enumerate_pixels()
                .filter(|(_, _, p)| p.0 == [255, 0, 0])
                .map(|(x, y, _)| (x, y))
                .collect();
            assert_eq!(red, [(x, y)], "{}", diff.display());
            std::fs::remove_file(&actual).unwrap();
            std::fs::remove_file(&diff).unwrap();
        }
        other => panic!("expected a one-pixel mismatch, got {other:?}"),
    }
    assert_eq!(
        std::fs::read(&golden_copy).unwrap(),
        before,
        "check() must never rewrite a golden when not updating"
    );
    assert_eq!(tmp.entries(), [format!("{name}.png")]);

    // Passing again removes nothing but stale actual/diff files.
    rgb.put_pixel(x, y, original);
    golden::check(tmp.path(), name, &rgb).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(tmp.entries(), [format!("{name}.png")]);
}

#[test]
fn missing_and_resized_goldens_fail() {
    if skip_when_updating("missing_and_resized_goldens_fail") {
        return;
    }
    let tmp = TempDir::new("golden-missing");
    let img = image::RgbImage::from_pixel(6, 4, image::Rgb([10, 20, 30]));
    match golden::check(tmp.path(), "new", &img) {
        Err(e @ GoldenError::Missing { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("no golden image"), "{msg}");
            assert!(msg.contains(GOLDEN_UPDATE_VAR), "{msg}");
            let GoldenError::Missing { golden, actual } = e else {
                unreachable!()
            };
            assert!(!golden.exists());
            assert_eq!(decode(&actual), img);
        }
        other => panic!("expected Missing, got {other:?}"),
    }
    assert_eq!(tmp.entries(), ["new.actual.png"]);

    img.save(tmp.join("sized.png")).unwrap();
    let bigger = image::RgbImage::from_pixel(7, 4, image::Rgb([10, 20, 30]));
    match golden::check(tmp.path(), "sized", &bigger) {
        Err(GoldenError::Size {
            expected, actual, ..
        }) => {
            assert_eq!((expected, actual), ((6, 4), (7, 4)));
        }
        other => panic!("expected Size, got {other:?}"),
    }
}
