//! `quadraster serve`'s API: the pixel JSON is `inspect`'s report of the same pixel,
//! byte for byte; images are the library's renders; bad requests get a 4xx with a
//! message and the server goes on.

use crate::common;
use crate::serve;

use quadraster::inspect::inspect;
use quadraster::raster::CullMode;
use quadraster::render::{RenderOptions, Renderer};
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::views::{Quantity, View};

#[test]
fn pixel_json_is_inspects_report() {
    let path = common::scenes_dir().join("default.toml");
    let scene = common::load_scene("default.toml");
    let server = serve::start(&path, &[]);
    assert!(
        server.banner.contains("loopback only"),
        "the start line says it is loopback only: {:?}",
        server.banner
    );
    let (x, y) = serve::silhouette_pixel(&scene);

    let reply = serve::get(&server.addr, &format!("/api/pixel?x={x}&y={y}"));
    assert_eq!(reply.status, 200, "{}", reply.text());
    assert_eq!(reply.header("Content-Type"), Some("application/json"));
    let report = inspect(&scene, x, y, Quantity::UvX, CullMode::None).unwrap();
    assert_eq!(
        reply.text(),
        serde_json::to_string(&report).unwrap(),
        "the served JSON is inspect's report serialised"
    );
    // It is a silhouette quad: some record ran a helper lane, and the JSON says so.
    let v: serde_json::Value = serde_json::from_slice(&reply.body).unwrap();
    let quads = v["quads"].as_array().unwrap();
    assert!(!quads.is_empty());
    assert!(quads.iter().any(|q| q["lanes"]
        .as_array()
        .unwrap()
        .iter()
        .any(|l| l["covered"] == false)));
    assert_eq!(v["pixel"], serde_json::json!([x, y]));

    // Another method, quantity and camera: the report of the scene changed the same way.
    let mut moved = scene.clone();
    moved.camera.eye += glam::Vec3::new(0.25, 0.1, 0.0);
    moved.camera.fov_y_degrees = 40.0;
    moved.set_specular_aa("tokuyoshi21".parse::<SpecularAa>().unwrap());
    let e = moved.camera.eye;
    let t = moved.camera.target;
    let q = format!(
        "/api/pixel?x={x}&y={y}&aa=tokuyoshi21&quantity=ndoth&fov=40&eye={},{},{}&target={},{},{}",
        e.x, e.y, e.z, t.x, t.y, t.z
    );
    let reply = serve::get(&server.addr, &q);
    assert_eq!(reply.status, 200, "{}", reply.text());
    let report = inspect(&moved, x, y, Quantity::NDotH, CullMode::None).unwrap();
    assert_eq!(reply.text(), serde_json::to_string(&report).unwrap());
}

#[test]
fn images_are_the_librarys_renders() {
    let path = common::scenes_dir().join("default.toml");
    let scene = common::load_scene("default.toml");
    let server = serve::start(&path, &[]);
    let mut r = Renderer::new(&scene).unwrap();
    for view in ["color", "depth", "helpers"] {
        let reply = serve::get(&server.addr, &format!("/api/image?view={view}"));
        assert_eq!(reply.status, 200, "{view}: {}", reply.text());
        assert_eq!(reply.header("Content-Type"), Some("image/png"));
        let png = image::load_from_memory(&reply.body).unwrap().to_rgb8();
        let rendered = r
            .render(&RenderOptions {
                view: view.parse::<View>().unwrap(),
                ..RenderOptions::default()
            })
            .unwrap();
        let want = quadraster::resolve::to_rgb8(rendered.display(), rendered.encoding);
        assert_eq!((png.width(), png.height()), (scene.width, scene.height));
        assert!(
            png.as_raw() == want.as_raw(),
            "{view}: the PNG differs from the render"
        );
        if view == "depth" {
            assert!(
                reply.header("X-Legend").is_some(),
                "a false-colour view has a legend"
            );
        }
    }
    let page = serve::get(&server.addr, "/");
    assert_eq!(page.status, 200);
    assert!(page.text().contains("/app.js"));
    let info: serde_json::Value =
        serde_json::from_slice(&serve::get(&server.addr, "/api/info").body).unwrap();
    assert_eq!(info["width"], scene.width);
    assert_eq!(info["tile_size"], 64);
}

#[test]
fn bad_requests_get_4xx_with_a_message() {
    let path = common::scenes_dir().join("default.toml");
    let scene = common::load_scene("default.toml");
    let server = serve::start(&path, &[]);
    let w = scene.width;
    let cases: Vec<(String, &str, u16, &str)> = vec![
        (format!("/api/pixel?x={w}&y=0"), "GET", 400, "x:"),
        ("/api/pixel?x=-1&y=0".into(), "GET", 400, "x:"),
        ("/api/pixel?x=3".into(), "GET", 400, "y: missing"),
        ("/api/pixel?x=1&y=1&y=2".into(), "GET", 400, "given twice"),
        ("/api/image?view=nope".into(), "GET", 400, "unknown view"),
        (
            "/api/image?aa=bogus".into(),
            "GET",
            400,
            "unknown specular antialiasing method",
        ),
        (
            "/api/image?glint=bogus".into(),
            "GET",
            400,
            "unknown glint method",
        ),
        (
            "/api/image?quantity=mass".into(),
            "GET",
            400,
            "unknown quantity",
        ),
        ("/api/image?eye=1,2".into(), "GET", 400, "eye:"),
        ("/api/image?fov=400".into(), "GET", 400, "camera"),
        (
            "/api/image?eye=0,0,0&target=0,0,0".into(),
            "GET",
            400,
            "camera",
        ),
        ("/api/image?exposure=-1".into(), "GET", 400, "exposure"),
        (
            "/api/image?scene=/etc/passwd".into(),
            "GET",
            400,
            "scene: unknown parameter",
        ),
        (
            "/api/image?file=..%2F..%2Fetc%2Fpasswd".into(),
            "GET",
            400,
            "unknown parameter",
        ),
        ("/../etc/passwd".into(), "GET", 400, "serves no files"),
        (
            "/%2e%2e/%2e%2e/etc/passwd".into(),
            "GET",
            400,
            "serves no files",
        ),
        (
            "/static/..%5c..%5cCargo.toml".into(),
            "GET",
            400,
            "serves no files",
        ),
        ("//etc/passwd".into(), "GET", 400, "serves no files"),
        ("/scenes/default.toml".into(), "GET", 404, "no such page"),
        ("/etc/passwd".into(), "GET", 404, "no such page"),
        ("/?x=1".into(), "GET", 400, "unknown parameter"),
        ("/api/pixel?x=%ff&y=0".into(), "GET", 400, "percent-encoded"),
        ("/api/info".into(), "POST", 405, "only GET"),
    ];
    for (path, method, status, message) in &cases {
        let reply = serve::request(&server.addr, method, path, None)
            .unwrap_or_else(|e| panic!("{method} {path}: {e}"));
        let text = reply.text();
        assert_eq!(reply.status, *status, "{method} {path}: {text}");
        assert!(
            text.contains(message),
            "{method} {path}: the message {text:?} says {message:?}"
        );
    }
    // Still answering: nothing above panicked the server.
    let reply = serve::get(&server.addr, "/api/progress");
    assert_eq!(reply.status, 200, "{}", reply.text());
    let reply = serve::get(&server.addr, "/api/pixel?x=0&y=0");
    assert_eq!(reply.status, 200, "{}", reply.text());
}
