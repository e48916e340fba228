//! `quadraster serve` in a real browser: Debian's headless `chromium` driven by
//! `chromedriver` over the W3C WebDriver HTTP protocol. Opens the page, clicks a
//! silhouette pixel and checks the report's table shows a helper lane, switches the
//! view and checks the image changed, and saves a screenshot (the one README shows,
//! docs/images/serve.png, is rewritten with `QUADRASTER_UPDATE_GOLDEN=1`); and clicks
//! a silhouette pixel of a WGSL material (`scenes/wgsl/checker.toml`) and checks the
//! shader trace's table: a row per traced value, the helper lane marked, and the
//! values of a row those of the report.
//!
//! Needs Debian's chromium and chromedriver, so it is `#[ignore]`d: a plain `cargo test`
//! lists it as ignored (never passed without running), and `.ci/run` installs the
//! browser and runs it with
//! `cargo test -p quadraster-cli --test cli serve_browser:: -- --include-ignored`. Run so without them, it
//! fails, saying what to install.

use crate::common;
use crate::serve;

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

const CHROMIUM: &str = "/usr/bin/chromium";
const CHROMEDRIVER: &str = "/usr/bin/chromedriver";
/// The W3C element reference key.
const ELEMENT: &str = "element-6066-11e4-a52e-4f735466cecf";

struct Driver {
    child: Child,
    addr: String,
    session: Option<String>,
    profile: PathBuf,
}

impl Drop for Driver {
    fn drop(&mut self) {
        if let Some(s) = self.session.take() {
            let _ = serve::request(&self.addr, "DELETE", &format!("/session/{s}"), None);
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

impl Driver {
    /// Fails, saying what to install, where chromium or chromedriver is missing.
    fn require() {
        for (path, package) in [(CHROMIUM, "chromium"), (CHROMEDRIVER, "chromium-driver")] {
            assert!(
                Path::new(path).exists(),
                "{path} is missing: the browser test needs Debian's chromium and chromedriver \
                 (install them with `apt-get install -y chromium chromium-driver`; package \
                 {package})"
            );
        }
    }

    fn start() -> Driver {
        Driver::require();
        let port = TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .expect("a free port")
            .port();
        let child = Command::new(CHROMEDRIVER)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("chromedriver starts");
        let profile = std::env::temp_dir().join(format!(
            "quadraster-chromium-{}-{}",
            std::process::id(),
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |t| t.as_nanos())
        ));
        let mut d = Driver {
            child,
            addr: format!("127.0.0.1:{port}"),
            session: None,
            profile,
        };
        let start = Instant::now();
        loop {
            let ready = serve::request(&d.addr, "GET", "/status", None)
                .ok()
                .and_then(|r| serde_json::from_slice::<Value>(&r.body).ok())
                .is_some_and(|v| v["value"]["ready"] == true);
            if ready {
                break;
            }
            assert!(
                start.elapsed() < Duration::from_secs(30),
                "chromedriver did not become ready in 30 s"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
        let profile_arg = format!("--user-data-dir={}", d.profile.display());
        let caps = json!({"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": CHROMIUM,
                // The network is closed: without these chromium waits on connections.
                "args": ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                         "--no-first-run", "--disable-background-networking",
                         "--disable-component-update", "--disable-sync",
                         "--disable-dev-shm-usage", "--window-size=1600,1000", profile_arg]
            }
        }}});
        let v = d.call("POST", "/session", Some(caps));
        let id = v["sessionId"]
            .as_str()
            .unwrap_or_else(|| panic!("no session id in {v}"))
            .to_string();
        d.session = Some(id);
        d
    }

    /// A WebDriver command; its `value`, panicking on a WebDriver error.
    fn call(&self, method: &str, path: &str, body: Option<Value>) -> Value {
        let body = body.map(|b| b.to_string());
        let r = serve::request(&self.addr, method, path, body.as_deref().map(str::as_bytes))
            .unwrap_or_else(|e| panic!("WebDriver {method} {path}: {e}"));
        let v: Value = serde_json::from_slice(&r.body)
            .unwrap_or_else(|e| panic!("WebDriver {method} {path}: {e}: {}", r.text()));
        assert_eq!(r.status, 200, "WebDriver {method} {path}: {v}");
        v["value"].clone()
    }

    fn session(&self, path: &str, method: &str, body: Option<Value>) -> Value {
        let s = self.session.as_ref().expect("a session");
        self.call(method, &format!("/session/{s}{path}"), body)
    }

    fn script(&self, script: &str) -> Value {
        self.session(
            "/execute/sync",
            "POST",
            Some(json!({"script": script, "args": []})),
        )
    }

    fn element(&self, css: &str) -> String {
        let v = self.session(
            "/element",
            "POST",
            Some(json!({"using": "css selector", "value": css})),
        );
        v[ELEMENT].as_str().expect("an element").to_string()
    }

    /// Waits until `script` returns true.
    fn wait_for(&self, what: &str, script: &str) {
        let start = Instant::now();
        while self.script(script) != true {
            let state = self.script("return [document.body.dataset.state, document.getElementById('status').textContent, document.body.dataset.inspect || '']");
            assert!(
                start.elapsed() < Duration::from_secs(240),
                "the page did not get to {what} in 240 s (state: {state})"
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

fn base64_decode(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let bytes: Vec<u8> = s
        .bytes()
        .filter(|c| !b"=\r\n".contains(c))
        .map(val)
        .collect();
    let mut out = Vec::with_capacity(bytes.len() * 3 / 4);
    for chunk in bytes.chunks(4) {
        let n = chunk
            .iter()
            .enumerate()
            .fold(0u32, |n, (i, &b)| n | (b as u32) << (18 - 6 * i));
        out.extend_from_slice(&n.to_be_bytes()[1..chunk.len()]);
    }
    out
}

#[test]
#[ignore = "needs chromium and chromium-driver (apt-get); run: cargo test -p quadraster-cli --test cli serve_browser:: -- --include-ignored"]
fn the_page_shows_a_helper_lane_and_switches_views() {
    Driver::require();
    let path = common::scenes_dir().join("default.toml");
    let scene = common::load_scene("default.toml");
    let (x, y) = serve::silhouette_pixel(&scene);
    let server = serve::start(&path, &[]);
    let d = Driver::start();

    // At 8x, centred on the pixel: a click at the canvas's centre lands on it.
    let url = format!(
        "http://{}/#view=color&quantity=normal.x&zoom=8&cx={}&cy={}",
        server.addr,
        x as f32 + 0.5,
        y as f32 + 0.5
    );
    d.session("/url", "POST", Some(json!({ "url": url })));
    d.wait_for(
        "the first image",
        "return document.body.dataset.state === 'ready'",
    );
    let color_hash = d.script("return window.quadraster.imageHash(0)");
    assert!(color_hash.is_number(), "an image is drawn: {color_hash}");

    let canvas = d.element("#canvas-a");
    let origin = json!({ ELEMENT: canvas });
    d.session(
        "/actions",
        "POST",
        Some(json!({"actions": [{
            "type": "pointer", "id": "mouse", "parameters": {"pointerType": "mouse"},
            "actions": [
                {"type": "pointerMove", "duration": 0, "origin": origin, "x": 0, "y": 0},
                {"type": "pointerDown", "button": 0},
                {"type": "pointerUp", "button": 0}
            ]
        }]})),
    );
    d.wait_for(
        "the pixel's report",
        "return document.body.dataset.inspect === 'ready'",
    );
    let heading = d.script("return document.querySelector('#report h3').textContent");
    assert!(
        heading
            .as_str()
            .is_some_and(|h| h.contains(&format!("pixel ({x}, {y})"))),
        "the click inspected pixel ({x}, {y}): {heading}"
    );
    let roles = d
        .script("return [...document.querySelectorAll('#report td.role')].map(e => e.textContent)");
    let roles: Vec<&str> = roles
        .as_array()
        .expect("role cells")
        .iter()
        .filter_map(Value::as_str)
        .collect();
    assert!(
        roles.iter().any(|r| r.contains("helper")),
        "the table shows a helper lane: {roles:?}"
    );
    assert!(roles.contains(&"live"), "and a live lane: {roles:?}");

    // Another view: a different image, and the URL keeps it.
    let option = d.element("#view option[value='normal']");
    d.session(&format!("/element/{option}/click"), "POST", Some(json!({})));
    d.wait_for(
        "the normal view",
        &format!(
            "return document.body.dataset.state === 'ready' && \
             window.quadraster.imageHash(0) !== {color_hash}"
        ),
    );
    let hash = d.script("return location.hash");
    assert!(
        hash.as_str().is_some_and(|h| h.contains("view=normal")),
        "the URL keeps the view: {hash}"
    );

    // And back: the same colour image (rendered again or from the cache, bit for bit).
    let option = d.element("#view option[value='color']");
    d.session(&format!("/element/{option}/click"), "POST", Some(json!({})));
    d.wait_for(
        "the colour view again",
        &format!(
            "return document.body.dataset.state === 'ready' && \
             window.quadraster.imageHash(0) === {color_hash} && \
             document.body.dataset.inspect === 'ready'"
        ),
    );

    let shot = d.session("/screenshot", "GET", None);
    let png = base64_decode(shot.as_str().expect("base64 PNG"));
    let img = image::load_from_memory(&png).expect("the screenshot is a PNG");
    assert!(img.width() >= 800 && img.height() >= 600);
    // Into the build's scratch folder; the README's copy only when goldens are being
    // updated (QUADRASTER_UPDATE_GOLDEN=1), so a test run never edits the checkout.
    let mut outs = vec![PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("serve.png")];
    if std::env::var(quadraster::golden::GOLDEN_UPDATE_VAR).is_ok_and(|v| v == "1") {
        outs.push(common::root().join("docs/images/serve.png"));
    }
    for out in outs {
        let tmp = out.with_extension("png.tmp");
        std::fs::create_dir_all(out.parent().unwrap()).unwrap();
        std::fs::write(&tmp, &png).unwrap();
        std::fs::rename(&tmp, &out).unwrap();
    }
}

/// A silhouette pixel of a scene whose materials may name WGSL shaders: covered, in a
/// quad with a lane not covered (a helper).
fn wgsl_silhouette_pixel(scene: &quadraster::scene::Scene) -> (u32, u32) {
    use quadraster::render::{RenderOptions, Renderer};
    let shaders = quadraster_wgsl::SceneShaders::default();
    let mut r = Renderer::with_shaders(scene, &shaders).expect("scene prepares");
    let cov = r
        .render(&RenderOptions {
            view: quadraster::views::View::Coverage,
            ..RenderOptions::default()
        })
        .expect("coverage renders")
        .data;
    let covered = |x: u32, y: u32| cov.get(x, y)[3] > 0.0;
    let lanes = [(0, 0), (1, 0), (0, 1), (1, 1)];
    for qy in (0..scene.height - 1).step_by(2) {
        for qx in (0..scene.width - 1).step_by(2) {
            let n = lanes
                .iter()
                .filter(|(dx, dy)| covered(qx + dx, qy + dy))
                .count();
            if (1..4).contains(&n) {
                let (dx, dy) = lanes
                    .into_iter()
                    .find(|(dx, dy)| covered(qx + dx, qy + dy))
                    .expect("one is covered");
                return (qx + dx, qy + dy);
            }
        }
    }
    panic!("the scene has no silhouette");
}

#[test]
#[ignore = "needs chromium and chromium-driver (apt-get); run: cargo test -p quadraster-cli --test cli serve_browser:: -- --include-ignored"]
fn a_click_traces_the_wgsl_shader_per_lane() {
    Driver::require();
    let path = common::scenes_dir().join("wgsl/checker.toml");
    let scene = common::load_scene("wgsl/checker.toml");
    let (x, y) = wgsl_silhouette_pixel(&scene);
    let server = serve::start(&path, &[]);
    let d = Driver::start();
    let url = format!(
        "http://{}/#view=color&zoom=8&cx={}&cy={}",
        server.addr,
        x as f32 + 0.5,
        y as f32 + 0.5
    );
    d.session("/url", "POST", Some(json!({ "url": url })));
    d.wait_for(
        "the first image",
        "return document.body.dataset.state === 'ready'",
    );
    let canvas = d.element("#canvas-a");
    let origin = json!({ ELEMENT: canvas });
    d.session(
        "/actions",
        "POST",
        Some(json!({"actions": [{
            "type": "pointer", "id": "mouse", "parameters": {"pointerType": "mouse"},
            "actions": [
                {"type": "pointerMove", "duration": 0, "origin": origin, "x": 0, "y": 0},
                {"type": "pointerDown", "button": 0},
                {"type": "pointerUp", "button": 0}
            ]
        }]})),
    );
    d.wait_for(
        "the pixel's report",
        "return document.body.dataset.inspect === 'ready'",
    );
    // What the page drew from: the report it fetched.
    let rep = d.script("return report");
    assert_eq!(
        rep["pixel"],
        json!([x, y]),
        "the click inspected ({x}, {y})"
    );
    let quad = &rep["quads"][0];
    let rows = quad["trace"]["rows"].as_array().expect("a trace");
    let live: Vec<bool> = (0..4)
        .map(|l| quad["lanes"][l]["live"].as_bool().unwrap())
        .collect();
    assert!(
        live.contains(&false),
        "the quad has a helper lane: {live:?}"
    );

    // The table: a row per traced value, a column per lane, helpers marked.
    let table = d.script(
        "const t = document.querySelector('table.trace');
         return t && {
           heads: [...t.rows[0].cells].map(c => c.textContent),
           rows: [...t.querySelectorAll('tr[data-name]')].map(tr => ({
             name: tr.dataset.name, line: +tr.dataset.line,
             cells: [...tr.cells].map(c => c.title || c.textContent),
             helper: [...tr.cells].slice(4).map(c => c.classList.contains('trace-helper')),
           })),
         };",
    );
    let trs = table["rows"].as_array().expect("a trace table");
    assert_eq!(trs.len(), rows.len(), "a row per traced value");
    for l in 0..4 {
        let head = table["heads"][4 + l].as_str().unwrap();
        assert_eq!(head.contains("helper"), !live[l], "lane {l}: {head}");
    }
    // The entry point's `albedo` (a vec3): its cells show the lanes' values.
    let i = rows
        .iter()
        .position(|r| r["name"] == "albedo")
        .expect("an albedo row");
    let tr = &trs[i];
    assert_eq!(tr["name"], "albedo");
    assert_eq!(tr["line"], rows[i]["line"]);
    assert_eq!(tr["cells"][3], "vec3<f32>");
    for l in 0..4 {
        let cell = tr["cells"][4 + l].as_str().unwrap();
        let shown: Vec<f64> = cell
            .trim_matches(['(', ')'])
            .split(", ")
            .map(|s| s.parse().unwrap_or_else(|_| panic!("a number: {cell}")))
            .collect();
        let want: Vec<f64> = rows[i]["lanes"][l]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(shown.len(), 3, "{cell}");
        for (s, w) in shown.iter().zip(&want) {
            assert!(
                (s - w).abs() <= 1e-3 * w.abs().max(1e-3),
                "lane {l}: {cell} vs {want:?}"
            );
        }
        assert_eq!(tr["helper"][l], !live[l], "lane {l}'s cell marked");
    }
    // The editor: the shader's source, a syntax error shown at its line, then an
    // edit that compiles, drawn and traced.
    let button = d.element("button.edit-shader");
    d.session(&format!("/element/{button}/click"), "POST", Some(json!({})));
    d.wait_for(
        "the shader's source",
        "return document.body.dataset.shader === 'open'",
    );
    let source = d.script("return document.getElementById('shader-source').value");
    let source = source.as_str().expect("the source").to_string();
    let file = std::fs::read_to_string(path.with_file_name("checker.wgsl")).unwrap();
    assert_eq!(source, file);
    let anchor = "    let c = filtered_checker(p, w);\n";
    let at = source.find(anchor).expect("the line of c");
    let line = source[..at].lines().count() + 2;
    let set_and_run = |text: &str| {
        d.session(
            "/execute/sync",
            "POST",
            Some(json!({
                "script": "document.getElementById('shader-source').value = arguments[0]; \
                           document.body.dataset.shader = 'running'; \
                           document.getElementById('shader-run').click();",
                "args": [text],
            })),
        );
    };
    let broken = format!(
        "{}{anchor}    let oops = ;\n{}",
        &source[..at],
        &source[at + anchor.len()..]
    );
    set_and_run(&broken);
    d.wait_for(
        "the error",
        "return document.body.dataset.shader === 'error'",
    );
    let shown = d.script("return document.getElementById('shader-error').textContent");
    assert!(
        shown
            .as_str()
            .is_some_and(|t| t.starts_with(&format!("line {line}, column"))),
        "the error at line {line}: {shown}"
    );
    let edited = format!(
        "{}{anchor}    let traced_edit = c * 2.0;\n{}",
        &source[..at],
        &source[at + anchor.len()..]
    );
    set_and_run(&edited);
    d.wait_for(
        "the edited shader's trace",
        "return document.body.dataset.shader === 'ok' && \
         document.querySelector('table.trace tr[data-name=\"traced_edit\"]') !== null",
    );
    let row = d.script(
        "const tr = document.querySelector('table.trace tr[data-name=\"traced_edit\"]'); \
         return [+tr.dataset.line, tr.cells[4].textContent];",
    );
    assert_eq!(row[0], json!(line), "the new let at its line");
    // For a look at the table: into the build's scratch folder.
    let shot = d.session("/screenshot", "GET", None);
    let png = base64_decode(shot.as_str().expect("base64 PNG"));
    std::fs::write(
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("serve-trace.png"),
        png,
    )
    .unwrap();
}
