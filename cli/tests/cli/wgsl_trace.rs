//! The served inspector's per-lane shader trace of a WGSL material
//! (`scenes/wgsl/checker.toml`): `/api/pixel` returns every named value of the
//! shader's run on the clicked quad, lane by lane, and the values agree with the
//! report's own lanes.

use crate::common::root;
use crate::serve;

use serde_json::Value;

#[test]
fn the_pixel_report_carries_the_shader_trace() {
    let server = serve::start(&root().join("scenes/wgsl/checker.toml"), &[]);
    let reply = serve::get(&server.addr, "/api/pixel?x=240&y=200");
    assert_eq!(reply.status, 200, "{}", reply.text());
    let v: Value = serde_json::from_slice(&reply.body).unwrap();
    let quad = &v["quads"][0];
    let rows = quad["trace"]["rows"]
        .as_array()
        .expect("a trace in the report");
    assert_eq!(quad["trace"]["truncated"], false);
    let source = std::fs::read_to_string(root().join("scenes/wgsl/checker.wgsl")).unwrap();
    let line_of = |text: &str| {
        source
            .lines()
            .position(|l| l.contains(text))
            .map(|i| i as u64 + 1)
            .unwrap()
    };
    // Rows in source order.
    let lines: Vec<u64> = rows.iter().map(|r| r["line"].as_u64().unwrap()).collect();
    assert!(lines.windows(2).all(|w| w[0] <= w[1]), "{lines:?}");
    let row = |name: &str| {
        rows.iter()
            .find(|r| r["name"] == name)
            .unwrap_or_else(|| panic!("no row {name} in {rows:?}"))
    };
    // `p` is also filtered_checker's argument: the entry point's is at its line.
    let at = line_of("let p = uv * material.cells");
    let p = rows
        .iter()
        .find(|r| r["name"] == "p" && r["line"].as_u64() == Some(at))
        .unwrap_or_else(|| panic!("no row p at line {at} in {rows:?}"));
    assert_eq!(p["kind"], "let");
    assert_eq!(p["ty"], "vec2<f32>");
    assert_eq!(row("p")["kind"], "arg");
    assert_eq!(row("albedo")["ty"], "vec3<f32>");
    assert_eq!(row("front")["kind"], "arg");
    // p = uv * cells in every lane, helpers included, with the lanes' own uv.
    let lanes = quad["lanes"].as_array().unwrap();
    let f = |x: &Value| x.as_f64().unwrap();
    let cells = f(&p["lanes"][0][0]) / f(&lanes[0]["uv"][0]);
    assert!(
        (cells - 12.0).abs() < 1e-3 || (cells - 40.0).abs() < 1e-3,
        "cells {cells}"
    );
    for l in 0..4 {
        for k in 0..2 {
            let want = f(&lanes[l]["uv"][k]) * cells;
            let got = f(&p["lanes"][l][k]);
            assert!(
                (got - want).abs() <= 1e-4 * want.abs().max(1.0),
                "lane {l}: {got} vs {want}"
            );
        }
        // Helper lanes are those not live in the draw.
        assert_eq!(p["helper"][l], !lanes[l]["live"].as_bool().unwrap());
        assert_eq!(p["active"][l], true);
    }
    // The checker's box average lies in [0, 1], up to f32 rounding of the
    // difference of integrals.
    let c = row("c");
    for l in 0..4 {
        let x = f(&c["lanes"][l][0]);
        assert!((-1e-3..=1.0 + 1e-3).contains(&x), "c = {x}");
    }
}

#[test]
fn a_posted_shader_is_drawn_or_refused_at_its_line() {
    let server = serve::start(&root().join("scenes/wgsl/checker.toml"), &[]);
    let v: Value =
        serde_json::from_slice(&serve::get(&server.addr, "/api/pixel?x=240&y=200").body).unwrap();
    let m = v["quads"][0]["material"].as_u64().unwrap();
    let reply = serve::get(&server.addr, &format!("/api/shader?material={m}"));
    assert_eq!(reply.status, 200, "{}", reply.text());
    let s: Value = serde_json::from_slice(&reply.body).unwrap();
    let source = s["source"].as_str().unwrap().to_string();
    assert!(s["file"].as_str().unwrap().ends_with("checker.wgsl"));
    let image = serve::get(&server.addr, "/api/image").body;

    // A validation error (an undeclared name) at its line; nothing changes.
    let line = source.lines().position(|l| l.contains("let c = ")).unwrap() + 1;
    let bad = source.replacen("let c = filtered_checker(p, w);", "let c = nope;", 1);
    let post = |body: &str, path: &str| {
        serve::request(&server.addr, "POST", path, Some(body.as_bytes())).unwrap()
    };
    let reply = post(&bad, &format!("/api/shader?material={m}"));
    assert_eq!(reply.status, 422, "{}", reply.text());
    let e: Value = serde_json::from_slice(&reply.body).unwrap();
    assert_eq!(e["line"].as_u64(), Some(line as u64), "{e}");
    assert!(e["message"].as_str().unwrap().contains("nope"), "{e}");
    assert_eq!(serve::get(&server.addr, "/api/image").body, image);

    // A shader that compiles is drawn from then on: a flat colour.
    let flat = source.replacen(
        "return vec4<f32>(color, 1.0);",
        "return vec4<f32>(0.0, 1.0, 0.0, 1.0);",
        1,
    );
    assert_ne!(flat, source);
    let reply = post(&flat, &format!("/api/shader?material={m}"));
    assert_eq!(reply.status, 200, "{}", reply.text());
    let v: Value =
        serde_json::from_slice(&serve::get(&server.addr, "/api/pixel?x=240&y=200").body).unwrap();
    assert_eq!(
        v["quads"][0]["lanes"][0]["color"],
        serde_json::json!([0.0, 1.0, 0.0])
    );
    assert_ne!(serve::get(&server.addr, "/api/image").body, image);
    let s: Value = serde_json::from_slice(
        &serve::get(&server.addr, &format!("/api/shader?material={m}")).body,
    )
    .unwrap();
    assert_eq!(s["source"], flat.as_str());

    // Bad requests: a material without a shader, a body to another path.
    let reply = post(&flat, "/api/shader?material=99");
    assert_eq!(reply.status, 400, "{}", reply.text());
    assert_eq!(post(&flat, "/api/pixel?x=1&y=1").status, 405);
}
