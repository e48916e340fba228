//! `quadraster render|inspect|serve` on a scene whose materials name a WGSL shader
//! (`scenes/wgsl/checker.toml`): the image is the golden the WGSL crate's test checks,
//! the inspector and the server shade with the shader, and a bad shader is a clean
//! error at its line.

use crate::common;
use crate::serve;

use std::process::{Command, Output};

use common::{golden_dir, root, TempDir};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quadraster"))
        .args(args)
        .current_dir(root())
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("run the quadraster binary")
}

#[test]
fn render_writes_the_wgsl_scene() {
    let tmp = TempDir::new("cli-wgsl");
    let out = tmp.join("checker.png");
    let o = run(&[
        "render",
        "scenes/wgsl/checker.toml",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got = image::open(&out).unwrap().to_rgb8();
    let golden = golden_dir().join("wgsl-checker.png");
    if !quadraster::golden::updating() {
        let want = image::open(&golden).unwrap().to_rgb8();
        assert!(got == want, "the CLI's image is not {}", golden.display());
    }
    // The inspector shades the pixel's quad with the shader.
    let o = run(&["inspect", "scenes/wgsl/checker.toml", "--pixel", "240,200"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        text.contains("shaded by scenes/wgsl/checker.wgsl"),
        "{text}"
    );
}

#[test]
fn a_bad_shader_is_an_error_at_its_line() {
    let tmp = TempDir::new("cli-wgsl");
    let scene = std::fs::read_to_string(root().join("scenes/wgsl/checker.toml")).unwrap();
    std::fs::write(tmp.join("checker.toml"), &scene).unwrap();
    let shader = std::fs::read_to_string(root().join("scenes/wgsl/checker.wgsl")).unwrap();
    // The line of `let ndl` loses its `let`.
    let (line, _) = shader
        .lines()
        .enumerate()
        .find(|(_, l)| l.contains("let ndl = "))
        .unwrap();
    let bad = shader.replace("let ndl = ", "ndl = ");
    std::fs::write(tmp.join("checker.wgsl"), bad).unwrap();
    let out = tmp.join("out.png");
    let o = run(&[
        "render",
        tmp.join("checker.toml").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let at = format!("{}:{}:", tmp.join("checker.wgsl").display(), line + 1);
    assert!(stderr.contains(&at), "{at:?} not in {stderr}");
    assert!(
        stderr.contains("ndl = max(dot(n, l), 0.0);"),
        "the source line: {stderr}"
    );
    assert!(!out.exists(), "no image written");

    // A uniform of the wrong type: the scene file's line and the member.
    std::fs::write(tmp.join("checker.wgsl"), &shader).unwrap();
    let (line, _) = scene
        .lines()
        .enumerate()
        .find(|(_, l)| l.starts_with("cells = "))
        .unwrap();
    std::fs::write(
        tmp.join("checker.toml"),
        scene.replace("cells = 40", "cells = [40, 40]"),
    )
    .unwrap();
    let o = run(&[
        "render",
        tmp.join("checker.toml").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    let at = format!(
        "{}:{}:9: materials[0].uniforms.cells: is an array, a scalar member takes a number: the member is f32",
        tmp.join("checker.toml").display(),
        line + 1
    );
    assert!(stderr.contains(&at), "{at:?} not in {stderr}");
}

#[test]
fn serve_shades_with_the_wgsl_shader() {
    let server = serve::start(&root().join("scenes/wgsl/checker.toml"), &[]);
    let reply = serve::get(&server.addr, "/api/pixel?x=240&y=200");
    assert_eq!(reply.status, 200, "{}", reply.text());
    let v: serde_json::Value = serde_json::from_slice(&reply.body).unwrap();
    let quads = v["quads"].as_array().unwrap();
    assert!(!quads.is_empty());
    assert!(quads.iter().all(|q| q["shader"]
        .as_str()
        .is_some_and(|s| s.ends_with("checker.wgsl"))));
    let reply = serve::get(&server.addr, "/api/image");
    assert_eq!(reply.status, 200, "{}", reply.text());
}
