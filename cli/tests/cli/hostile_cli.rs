//! Hostile input to the command line: limits, ignored options, outputs that would
//! overwrite an input or cannot be written, caches that fail. Each is an error naming
//! the parameter or file, never a panic, and no file is left behind
//! (the library's cases are in `tests/library/hostile_input.rs`).

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::{root, TempDir};

fn run_env(args: &[&str], env: &[(&str, &Path)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_quadraster"));
    c.args(args)
        .current_dir(root())
        .env_remove("RUST_BACKTRACE");
    c.env_remove(quadraster::target::MEMORY_BUDGET_VAR);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run the quadraster binary")
}

/// Runs `args`: a non-zero exit, every fragment in stderr, no panic, `tmp` unchanged.
fn fails_env(tmp: &TempDir, args: &[&str], env: &[(&str, &Path)], expected: &[&str]) {
    let before = tmp.entries();
    let out = run_env(args, env);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let shown = format!("quadraster {}\nstderr:\n{stderr}", args.join(" "));
    assert!(!out.status.success(), "expected failure: {shown}");
    assert!(out.status.code().is_some(), "killed by a signal: {shown}");
    assert!(!stderr.contains("panicked"), "panicked: {shown}");
    for e in expected {
        assert!(stderr.contains(e), "stderr should contain {e:?}: {shown}");
    }
    assert_eq!(tmp.entries(), before, "files left behind: {shown}");
}

fn fails(tmp: &TempDir, args: &[&str], expected: &[&str]) {
    fails_env(tmp, args, &[], expected)
}

fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 temp path")
}

#[test]
fn cli_limits_and_ignored_options() {
    let tmp = TempDir::new("hostile-cli");
    let png = tmp.join("out.png");
    let exr = tmp.join("out.exr");
    let (png, exr) = (s(&png), s(&exr));
    let scene = "scenes/default.toml";
    let small = ["--width", "16", "--height", "16"];
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        // Unbounded counts.
        (vec!["--threads", "100000"], vec!["--threads: must be at most 1024, got 100000"]),
        (
            vec!["--threads", "18446744073709551615"],
            vec!["--threads: must be at most 1024, got 18446744073709551615"],
        ),
        // Products of sizes: the zoomed PNG wraps u32, or needs too much memory.
        (
            vec!["--width", "1024", "--height", "1024", "--zoom", "64"],
            vec!["--zoom: the 1024x1024 region zoomed 64 times is 65536x65536 pixels, more than an image can hold"],
        ),
        (
            vec!["--width", "2048", "--height", "2048", "--zoom", "64"],
            vec!["--zoom:", "more than an image can hold"],
        ),
        (
            vec!["--width", "1024", "--height", "1024", "--crop", "0,0,1024,1024", "--zoom", "64"],
            vec!["--zoom:", "65536x65536"],
        ),
        (
            vec!["--width", "16384", "--height", "16", "--zoom", "64"],
            vec!["--zoom: the 16384x16 region zoomed 64 times (1048576x1024 pixels) needs about", "GiB allowed"],
        ),
        (
            vec!["--width", "16384", "--height", "16384"],
            vec!["width x height: 16384x16384 needs about 24.0 GiB of memory, more than the 4.0 GiB allowed (set QUADRASTER_MEMORY_BUDGET_GIB"],
        ),
        (vec!["--width", "16385"], vec!["--width: must be between 1 and 16384"]),
        // Options that would be ignored.
        (
            [&small[..], &["--spp", "4", "--crop", "0,0,4,4"]].concat(),
            vec!["--crop: not available with --spp"],
        ),
        ([&small[..], &["--spp", "4", "--zoom", "2"]].concat(), vec!["--zoom: not available with --spp"]),
        // Camera overrides.
        ([&small[..], &["--fov", "0"]].concat(), vec!["fov_y_degrees must be between 0.001 and 180"]),
        ([&small[..], &["--fov", "NaN"]].concat(), vec!["fov_y_degrees must be between"]),
        ([&small[..], &["--fov", "1e-30"]].concat(), vec!["fov_y_degrees must be between"]),
        ([&small[..], &["--fov", "inf"]].concat(), vec!["fov_y_degrees must be between"]),
        ([&small[..], &["--eye", "0,0,1e20"]].concat(), vec!["camera (with --eye)", "too far from target"]),
    ];
    for (extra, expected) in &cases {
        let args = [&["render", scene, "-o", png][..], extra].concat();
        fails(&tmp, &args, expected);
    }
    // Options the command would ignore.
    let out_dir = tmp.join("study");
    let ignored: Vec<(Vec<&str>, &str)> = vec![
        (
            [
                &["render", scene, "-o", png, "--quantity", "depth"][..],
                &small[..],
            ]
            .concat(),
            "--quantity: has no effect on this view",
        ),
        (
            [
                &["render", scene, "-o", png, "--spp", "2", "--stats"][..],
                &small[..],
            ]
            .concat(),
            "--stats: has no effect with --spp",
        ),
        (
            [
                &["render", scene, "-o", exr, "--exposure", "2"][..],
                &small[..],
            ]
            .concat(),
            "--exposure: has no effect on an .exr output",
        ),
        (
            [
                &["render", scene, "-o", exr, "--spp", "2", "--exposure", "2"][..],
                &small[..],
            ]
            .concat(),
            "--exposure: has no effect on an .exr output",
        ),
        (
            [
                &["inspect", scene, "--pixel", "1,1", "--threads", "2"][..],
                &small[..],
            ]
            .concat(),
            "--threads: has no effect on inspect",
        ),
        (
            [
                &["chart", scene, "--out", s(&out_dir), "--cull-back"][..],
                &small[..],
            ]
            .concat(),
            "--cull-back: has no effect on chart",
        ),
        (
            [
                &[
                    "stability",
                    scene,
                    "--out",
                    s(&out_dir),
                    "--quantity",
                    "depth",
                ][..],
                &small[..],
            ]
            .concat(),
            "--quantity: has no effect on stability",
        ),
        // An unchecked product: frames times frame size.
        (
            vec![
                "stability",
                scene,
                "--out",
                s(&out_dir),
                "--frames",
                "10000",
                "--width",
                "4096",
                "--height",
                "4096",
            ],
            "--frames: 10000 frames of 4096x4096 kept for the comparison needs about",
        ),
    ];
    for (args, expected) in &ignored {
        fails(&tmp, args, &[expected]);
    }
    for extra in [&["--zoom", "4"][..], &["--crop", "0,0,4,4"][..]] {
        let args = [&["render", scene, "-o", exr][..], &small[..], extra].concat();
        fails(&tmp, &args, &["only for .png output"]);
    }
    // A bad budget variable names itself.
    fails_env(
        &tmp,
        &[&["render", scene, "-o", png][..], &small[..]].concat(),
        &[(quadraster::target::MEMORY_BUDGET_VAR, Path::new("lots"))],
        &["QUADRASTER_MEMORY_BUDGET_GIB: expected a positive number of GiB, got \"lots\""],
    );
    // A smaller budget refuses what the default allows.
    fails_env(
        &tmp,
        &[&["render", scene, "-o", png][..], &small[..]].concat(),
        &[(quadraster::target::MEMORY_BUDGET_VAR, Path::new("0.00001"))],
        &["width x height: 16x16 needs about", "more than the"],
    );
}

#[test]
fn many_large_shapes_are_an_error_not_an_abort() {
    // Each plane of 1024 segments is about 75 MB; with a budget of 0.1 GiB the second
    // one is refused (the default budget of 4 GiB refuses the 57th).
    let tmp = TempDir::new("hostile-shapes");
    let plane = "[[objects]]\nshape = \"plane\"\nsegments = 1024\n";
    let scene = tmp.write("planes.toml", &plane.repeat(3));
    let out = tmp.join("out.png");
    fails_env(
        &tmp,
        &["render", s(&scene), "--width", "16", "--height", "16", "-o", s(&out)],
        &[(quadraster::target::MEMORY_BUDGET_VAR, Path::new("0.1"))],
        &["planes.toml:4:1: objects[1]: with this object, the scene's meshes take too much memory: needs about"],
    );
}

#[test]
fn input_files_larger_than_the_budget_are_not_read() {
    // A budget of 0.00002 GiB (21 KB): each file below is over it and is refused by
    // its size, before it is read.
    let tmp = TempDir::new("hostile-big-files");
    let padding = "# padding\n".repeat(3000);
    let big_scene = tmp.write("big.toml", &padding);
    let big_obj = tmp.write(
        "big.obj",
        &format!("{padding}v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
    );
    let scene_with_obj = tmp.write("uses_obj.toml", "[[objects]]\nmesh = \"big.obj\"\n");
    let out = tmp.join("out.png");
    let budget = [(quadraster::target::MEMORY_BUDGET_VAR, Path::new("0.00002"))];
    for (input, expected) in [
        (
            &big_scene,
            "big.toml: scene file is too large to read: needs about",
        ),
        (
            &big_obj,
            "big.obj: OBJ file is too large to read: needs about",
        ),
        (
            &scene_with_obj,
            "big.obj: OBJ file is too large to read: needs about",
        ),
    ] {
        fails_env(
            &tmp,
            &["render", s(input), "-o", s(&out)],
            &budget,
            &[expected],
        );
    }
}

/// Copies `scenes/checker_plane.toml` and its texture into `tmp`.
fn textured_scene(tmp: &TempDir) -> (PathBuf, PathBuf) {
    std::fs::create_dir(tmp.join("textures")).unwrap();
    let texture = tmp.join("textures/checker.png");
    std::fs::copy(root().join("scenes/textures/checker.png"), &texture).unwrap();
    let scene = tmp.join("scene.toml");
    std::fs::copy(root().join("scenes/checker_plane.toml"), &scene).unwrap();
    (scene, texture)
}

#[test]
fn output_never_overwrites_an_input() {
    let tmp = TempDir::new("hostile-out");
    let (scene, texture) = textured_scene(&tmp);
    let before = std::fs::read(&texture).unwrap();
    let small = ["--width", "16", "--height", "16"];
    let spelled = tmp.path().join("textures/../textures/checker.png");
    for out in [&texture, &spelled] {
        fails(
            &tmp,
            &[&["render", s(&scene), "-o", s(out)][..], &small[..]].concat(),
            &["--output", "an input of the scene; it would be overwritten"],
        );
        fails(
            &tmp,
            &[
                &["render", s(&scene), "--spp", "1", "-o", s(out)][..],
                &small[..],
            ]
            .concat(),
            &["an input of the scene"],
        );
    }
    assert_eq!(std::fs::read(&texture).unwrap(), before);
}

#[test]
#[cfg(target_os = "linux")]
fn unwritable_output_is_reported_before_rendering() {
    // /proc accepts no new files, even from root.
    let tmp = TempDir::new("hostile-unwritable");
    for out in ["/proc/quadraster-out.exr", "/proc/quadraster-out.png"] {
        fails(
            &tmp,
            &[
                "render",
                "scenes/default.toml",
                "--width",
                "16",
                "--height",
                "16",
                "-o",
                out,
            ],
            &[&format!(
                "{out}: cannot write: cannot create a file in /proc"
            )],
        );
    }
}

#[test]
fn unwritable_reference_cache_warns_and_still_writes_the_image() {
    let tmp = TempDir::new("hostile-cache");
    // A cache directory below a plain file cannot be created.
    let blocker = tmp.write("blocker", "a file, not a directory");
    let cache = blocker.join("cache");
    let out = tmp.join("ref.png");
    let o = run_env(
        &[
            "render",
            "scenes/spheres.toml",
            "--width",
            "16",
            "--height",
            "12",
            "--spp",
            "2",
            "-o",
            s(&out),
        ],
        &[("QUADRASTER_CACHE_DIR", &cache)],
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning: cannot write the reference cache in"),
        "{stderr}"
    );
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (16, 12));
}

#[test]
fn reference_cache_failing_after_the_render_still_writes_the_image() {
    let tmp = TempDir::new("hostile-cache-late");
    let cache = tmp.join("cache");
    let args = |out: &Path| -> Vec<String> {
        [
            "render",
            "scenes/spheres.toml",
            "--width",
            "16",
            "--height",
            "12",
            "--spp",
            "2",
            "-o",
            s(out),
        ]
        .iter()
        .map(|a| a.to_string())
        .collect()
    };
    let first = tmp.join("first.png");
    let a: Vec<String> = args(&first);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let o = run_env(&a, &[("QUADRASTER_CACHE_DIR", &cache)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The cache file it wrote becomes a directory: the probe still passes, the
    // lookup misses, and storing the new render fails.
    let names: Vec<_> = std::fs::read_dir(&cache)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
    std::fs::remove_file(&names[0]).unwrap();
    std::fs::create_dir(&names[0]).unwrap();
    std::fs::write(names[0].join("keep"), "x").unwrap();
    let second = tmp.join("second.png");
    let a: Vec<String> = args(&second);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let o = run_env(&a, &[("QUADRASTER_CACHE_DIR", &cache)]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("rendering again without the cache"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read(&first).unwrap(),
        std::fs::read(&second).unwrap()
    );
}
