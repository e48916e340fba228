//! The specular study (`quadraster_lab::study`) and its scenes in `scenes/specular/`:
//! (a) no NaN or Inf in any scene for any method; (b) on the smooth scenes every filter
//! lowers flicker and error against `none`, by a measured margin; (c) the `chart` and
//! `stability` commands run on a tiny size, write their files and reject bad options.
//!
//! Sizes are small (64x48, 16-spp reference sequences, cache off) to keep this file a
//! few seconds in the debug profile; the release measurements are in the README.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::{root, TempDir};
use quadraster::render::FrameOptions;
use quadraster::render::RenderOptions;
use quadraster::scene::{self, Scene};
use quadraster::shading::specular_aa::SpecularAa;
use quadraster_lab::camera_path::CameraPath;
use quadraster_lab::reference::CacheDir;
use quadraster_lab::study::{self, default_methods, StudyOptions};

fn specular_dir() -> PathBuf {
    root().join("scenes").join("specular")
}

/// The study scenes, every one: a scene whose file or mesh is missing fails
/// [`load_small`] with the file's name.
fn study_scenes() -> Vec<(String, PathBuf)> {
    [
        "glossy_teapot",
        "far_spheres",
        "bumpy",
        "flat_facets",
        "grazing",
        "tiny_triangles",
        "silhouettes",
        "sponza_glossy",
    ]
    .into_iter()
    .map(|n| (n.to_string(), specular_dir().join(format!("{n}.toml"))))
    .collect()
}

fn load_small(path: &Path, w: u32, h: u32) -> Scene {
    let mut s = scene::load(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    s.width = w;
    s.height = h;
    s
}

/// Every study scene exists, loads, and every method (and the plain BRDF) renders it
/// with only finite values, at the pixel centre and at a jittered sample.
#[test]
fn no_nan_or_inf_in_any_scene_for_any_method() {
    let mut methods = vec![SpecularAa::None];
    methods.extend(default_methods().iter().map(|m| m.aa));
    for (name, path) in study_scenes() {
        let scene = load_small(&path, 64, 48);
        for &aa in &methods {
            for jitter in [[0.0, 0.0], [0.375, -0.125]] {
                let opts = RenderOptions {
                    frame: FrameOptions {
                        jitter,
                        ..Default::default()
                    },
                    ..RenderOptions::default()
                };
                let mut s = scene.clone();
                s.set_specular_aa(aa);
                let img = quadraster::render::render(&s, &opts)
                    .unwrap_or_else(|e| panic!("{name} {aa:?}: {e}"))
                    .data;
                assert_eq!(
                    study::non_finite(&img),
                    0,
                    "{name}, {}, jitter {jitter:?}",
                    aa.name()
                );
            }
        }
    }
}

fn small_options() -> StudyOptions<'static> {
    StudyOptions {
        reference_spp_sequence: 16,
        filtered_spp: 0,
        cache: CacheDir::Off,
        ..StudyOptions::default()
    }
}

/// (method, flicker ratio bound, RMSE ratio bound).
type Bound = (&'static str, f64, f64);

/// On the smooth scenes every filter beats `none` in flicker and in mean RMSE along a
/// slow pan (6 frames at 64x48 against 16-spp references, cache off).
///
/// Measured (this exact setup; the renderer is deterministic), as a fraction of
/// `none`'s: glossy_teapot none flicker 0.00328, mean RMSE 0.0691; far_spheres none
/// flicker 0.00193, mean RMSE 0.0125.
///
/// | method | teapot flicker | teapot RMSE | far spheres flicker | far spheres RMSE |
/// | --- | ---: | ---: | ---: | ---: |
/// | kaplanyan16 c=0.7 | 0.648 | 0.272 | 0.869 | 0.633 |
/// | kaplanyan16 c=0.3 | 0.645 | 0.272 | 0.884 | 0.638 |
/// | tokuyoshi19 | 0.640 | 0.270 | 0.863 | 0.600 |
/// | tokuyoshi21 | 0.662 | 0.346 | 0.887 | 0.644 |
/// | tokuyoshi21-axis-aligned | 0.648 | 0.270 | 0.863 | 0.599 |
/// | normal-variance | 0.691 | 0.310 | 0.860 | 0.598 |
/// | normal-variance x2 | 0.652 | 0.317 | 0.860 | 0.598 |
///
/// The bounds below are these plus about 0.05 (flicker) and 0.08 (RMSE), all under 1:
/// a filter that stops helping, or helps clearly less, fails here. The far field gains
/// less flicker than the teapot: many of its highlights are smaller than a pixel and
/// move with the spheres' silhouettes, which is geometric aliasing.
#[test]
fn filters_lower_flicker_and_error_on_smooth_scenes() {
    // (scene, method) -> (flicker ratio, RMSE ratio) upper bounds.
    let bounds: &[(&str, &[Bound])] = &[
        (
            "glossy_teapot",
            &[
                ("kaplanyan16 c=0.7", 0.70, 0.35),
                ("kaplanyan16 c=0.3", 0.70, 0.35),
                ("tokuyoshi19", 0.69, 0.35),
                ("tokuyoshi21", 0.71, 0.43),
                ("tokuyoshi21-axis-aligned", 0.70, 0.35),
                ("normal-variance", 0.74, 0.39),
                ("normal-variance x2", 0.70, 0.40),
            ],
        ),
        (
            "far_spheres",
            &[
                ("kaplanyan16 c=0.7", 0.92, 0.71),
                ("kaplanyan16 c=0.3", 0.93, 0.72),
                ("tokuyoshi19", 0.91, 0.68),
                ("tokuyoshi21", 0.94, 0.72),
                ("tokuyoshi21-axis-aligned", 0.91, 0.68),
                ("normal-variance", 0.91, 0.68),
                ("normal-variance x2", 0.91, 0.68),
            ],
        ),
    ];
    let opts = small_options();
    let mut failures = Vec::new();
    for (name, methods) in bounds {
        let scene = load_small(&specular_dir().join(format!("{name}.toml")), 64, 48);
        let path = CameraPath::slow_pan(scene.camera, scene.height);
        let s = study::stability(&scene, path, 6, &opts).unwrap();
        let none = s.baseline().unwrap().clone();
        println!(
            "{name}: none flicker {:.5}, mean RMSE {:.4}",
            none.flicker, none.mean_rmse
        );
        for (m, max_flicker, max_rmse) in methods.iter() {
            let r = s.row(m).unwrap_or_else(|| panic!("{name}: no row {m}"));
            let (fr, er) = (r.flicker / none.flicker, r.mean_rmse / none.mean_rmse);
            println!("  {m:26} flicker {fr:.3}x  RMSE {er:.3}x of none");
            assert_eq!(r.non_finite, 0, "{name} {m}");
            if fr >= *max_flicker || er >= *max_rmse {
                failures.push(format!(
                    "{name} {m}: flicker {fr:.3}x (bound {max_flicker}), RMSE {er:.3}x (bound {max_rmse})"
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

fn run(args: &[&str], cache: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quadraster"))
        .args(args)
        .current_dir(root())
        .env("QUADRASTER_CACHE_DIR", cache)
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("run the quadraster binary")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// `quadraster chart` and `quadraster stability` on a tiny size: they succeed, print
/// their tables and write their files; bad options fail with a clear message.
#[test]
fn chart_and_stability_commands_write_their_files() {
    let tmp = TempDir::new("specular-study-cli");
    let out = tmp.path().join("out");
    let cache = tmp.path().join("cache");
    let out_s = out.to_string_lossy().into_owned();
    let scene = "scenes/specular/glossy_teapot.toml";
    let small = ["--width", "32", "--height", "24"];

    let mut args = vec!["chart", scene];
    args.extend(small);
    args.extend([
        "--reference-spp",
        "4",
        "--frames-timed",
        "1",
        "--out",
        &out_s,
    ]);
    let o = run(&args, &cache);
    let stdout = text(&o.stdout);
    assert!(
        o.status.success(),
        "chart failed: {}\n{stdout}",
        text(&o.stderr)
    );
    assert!(stdout.contains("| method | spp | ms/frame |"), "{stdout}");
    assert!(stdout.contains("| none | 64 |"), "{stdout}");
    assert!(stdout.contains("| tokuyoshi21 | 4 |"), "{stdout}");
    for ext in ["csv", "svg", "png"] {
        let f = out.join(format!("glossy_teapot-chart.{ext}"));
        assert!(f.is_file(), "{} missing", f.display());
    }
    let csv = std::fs::read_to_string(out.join("glossy_teapot-chart.csv")).unwrap();
    let points = quadraster_lab::chart::parse_csv(&csv).unwrap();
    // 4 unfiltered counts, 7 filters at 1 spp, 7 with 4 spp.
    assert_eq!(points.len(), 18, "{csv}");

    // `stability` on the small size, 3 frames, 4 spp references, with `extra`.
    let stability = |path: &'static str, extra: &[&'static str]| {
        let mut args = vec!["stability", scene];
        args.extend(small);
        args.extend(["--path", path, "--frames", "3", "--reference-spp", "4"]);
        args.extend(extra);
        args.extend(["--out", out_s.as_str()]);
        run(&args, &cache)
    };
    for (path, filter) in [("pan", "box"), ("orbit", "gaussian")] {
        let o = stability(path, &["--pixel-filter", filter]);
        let stdout = text(&o.stdout);
        assert!(
            o.status.success(),
            "stability failed: {}\n{stdout}",
            text(&o.stderr)
        );
        assert!(stdout.contains("| method | spp | flicker |"), "{stdout}");
        assert!(stdout.contains("| flicker, tone-mapped |"), "{stdout}");
        assert!(stdout.contains(filter), "{stdout}");
        let csv = out.join(format!("glossy_teapot-stability-{path}.csv"));
        let text = std::fs::read_to_string(&csv).unwrap();
        assert!(
            text.starts_with(
                "method,spp,flicker,mean_rmse,display_flicker,display_mean_rmse,display_error_std"
            ),
            "{text}"
        );
        assert_eq!(text.lines().count(), 1 + 1 + 7 + 1, "{text}");
        // Tone-mapped values are in display units: each finite and in [0, 1].
        for line in text.lines().skip(1) {
            let f: Vec<&str> = line.split(',').collect();
            for v in &f[4..7] {
                let v: f64 = v.parse().unwrap();
                assert!((0.0..=1.0).contains(&v), "{line}");
            }
        }
        for ext in ["csv", "svg", "png"] {
            let f = out.join(format!("glossy_teapot-stability-{path}-chart.{ext}"));
            assert!(f.is_file(), "{} missing", f.display());
        }
    }

    // Deferred: its files are named apart, its rows measured against the forward
    // reference, so its unfiltered row (deferred without a filter is forward bit for
    // bit) is forward's.
    let o = stability(
        "pan",
        &["--shading", "deferred", "--deferred-footprint", "gbuffer"],
    );
    let stdout = text(&o.stdout);
    assert!(
        o.status.success(),
        "deferred stability failed: {}\n{stdout}",
        text(&o.stderr)
    );
    assert!(
        stdout.contains("deferred shading (footprint from gbuffer"),
        "{stdout}"
    );
    let csv = |name: &str| std::fs::read_to_string(out.join(name)).unwrap();
    let (forward, deferred) = (
        csv("glossy_teapot-stability-pan.csv"),
        csv("glossy_teapot-deferred-gbuffer-stability-pan.csv"),
    );
    assert_eq!(
        forward.lines().nth(1),
        deferred.lines().nth(1),
        "the unfiltered rows differ:\n{forward}\n{deferred}"
    );
    assert_ne!(
        forward, deferred,
        "the filtered rows should differ somewhere"
    );
    assert!(out
        .join("glossy_teapot-deferred-gbuffer-stability-pan-chart.png")
        .is_file());

    for (args, expected) in [
        (
            vec!["chart", scene, "--reference-spp", "0"],
            "--reference-spp",
        ),
        (
            vec!["chart", scene, "--reference-spp", "1025"],
            "between 1 and 1024",
        ),
        (
            vec!["chart", scene, "--frames-timed", "0"],
            "--frames-timed",
        ),
        (vec!["stability", scene, "--frames", "1"], "--frames"),
        (
            vec!["stability", scene, "--pixel-filter", "tent"],
            "--pixel-filter",
        ),
        (
            vec!["chart", scene, "--pixel-filter", "gaussian:2"],
            "--pixel-filter",
        ),
        (
            vec!["render", scene, "-o", "x.png", "--pixel-filter", "gaussian"],
            "--pixel-filter",
        ),
        (vec!["stability", scene, "--path", "spiral"], "pan, orbit"),
        (
            vec!["stability", scene, "--reference-spp", "-3"],
            "--reference-spp",
        ),
    ] {
        let o = run(&args, &cache);
        let stderr = text(&o.stderr);
        assert!(!o.status.success(), "{args:?} should fail");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
}
