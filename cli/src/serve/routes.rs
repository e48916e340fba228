//! The server's routes: the page's three files and the API. Every request is parsed
//! into a known route and checked parameters before anything is rendered; anything
//! else is refused with a 4xx and a message.

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use super::{Methods, Png, State};
use crate::args::{parse_vec3, positive, CameraOverrides};
use quadraster::name::{Named, UnknownName};
use quadraster::render::FrameOptions;
use quadraster::render::RenderOptions;
use quadraster::scene::Camera;
use quadraster::shading::glints::GlintMethod;
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::views::{Quantity, View};
use quadraster::Error;

const INDEX_HTML: &str = include_str!("page/index.html");
const APP_JS: &str = include_str!("page/app.js");
const STYLE_CSS: &str = include_str!("page/style.css");

/// An answer: status, content type, body, extra headers.
struct Reply {
    status: u16,
    content_type: &'static str,
    body: Vec<u8>,
    headers: Vec<(&'static str, String)>,
}

impl Reply {
    fn ok(content_type: &'static str, body: impl Into<Vec<u8>>) -> Reply {
        Reply {
            status: 200,
            content_type,
            body: body.into(),
            headers: Vec::new(),
        }
    }
    fn error(status: u16, message: impl std::fmt::Display) -> Reply {
        Reply {
            status,
            content_type: "text/plain; charset=utf-8",
            body: format!("{message}\n").into_bytes(),
            headers: Vec::new(),
        }
    }
    fn json(value: &impl Serialize) -> Reply {
        match serde_json::to_vec(value) {
            Ok(body) => Reply::ok("application/json", body),
            Err(e) => Reply::error(500, format!("cannot encode the answer as JSON: {e}")),
        }
    }
}

/// Answers one request; a panicking handler answers 500 and the server goes on.
pub(super) fn answer(state: &State, mut request: tiny_http::Request) {
    let url = request.url().to_string();
    let get = matches!(request.method(), tiny_http::Method::Get);
    // The one request with a body: a shader's new source.
    let post_shader = matches!(request.method(), tiny_http::Method::Post)
        && url.split('?').next() == Some("/api/shader");
    let reply = if get {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| route(state, &url)))
            .unwrap_or_else(|_| Reply::error(500, "internal error: the handler panicked"))
    } else if post_shader {
        let mut body = String::new();
        use std::io::Read;
        match request
            .as_reader()
            .take(MAX_SHADER_BYTES as u64 + 1)
            .read_to_string(&mut body)
        {
            Err(e) => Reply::error(400, format!("the shader source is not UTF-8 text: {e}")),
            Ok(n) if n > MAX_SHADER_BYTES => Reply::error(
                413,
                format!("a shader source of at most {MAX_SHADER_BYTES} bytes"),
            ),
            Ok(_) => std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                post_shader_source(state, &url, body)
            }))
            .unwrap_or_else(|_| Reply::error(500, "internal error: the handler panicked")),
        }
    } else {
        Reply::error(
            405,
            format!(
                "method {} not allowed: only GET (and POST /api/shader)",
                request.method()
            ),
        )
    };
    let mut response = tiny_http::Response::from_data(reply.body).with_status_code(reply.status);
    let mut headers = vec![
        ("Content-Type", reply.content_type.to_string()),
        ("Cache-Control", "no-store".to_string()),
        ("X-Content-Type-Options", "nosniff".to_string()),
    ];
    headers.extend(reply.headers);
    for (k, v) in headers {
        // A header value that is not ASCII (a legend never is) is left out.
        if let Ok(h) = tiny_http::Header::from_bytes(k.as_bytes(), v.as_bytes()) {
            response.add_header(h);
        }
    }
    let _ = request.respond(response); // the browser may have gone
}

fn route(state: &State, url: &str) -> Reply {
    let (path, query) = url.split_once('?').unwrap_or((url, ""));
    let decoded = match percent_decode(path) {
        Some(p) => p,
        None => return Reply::error(400, "the path is not valid percent-encoded UTF-8"),
    };
    if decoded.contains("..") || decoded.contains('\\') || decoded.contains("//") {
        return Reply::error(
            400,
            format!(
                "refused \"{decoded}\": the server serves no files (it reads only the scene it \
                 was started with and the files that scene references)"
            ),
        );
    }
    let params = match parse_query(query) {
        Ok(p) => p,
        Err(e) => return Reply::error(400, e),
    };
    let result = match decoded.as_str() {
        "/" | "/index.html" => return static_file(&params, "text/html; charset=utf-8", INDEX_HTML),
        "/app.js" => return static_file(&params, "text/javascript; charset=utf-8", APP_JS),
        "/style.css" => return static_file(&params, "text/css; charset=utf-8", STYLE_CSS),
        "/api/info" => info(state, &params),
        "/api/progress" => progress(state, &params),
        "/api/image" => image(state, &params),
        "/api/pixel" => pixel(state, &params),
        "/api/shader" => shader(state, &params),
        _ => {
            return Reply::error(
                404,
                format!(
                    "no such page \"{decoded}\" (the server serves /, /api/info, /api/image, \
                     /api/pixel and /api/progress, and no files)"
                ),
            )
        }
    };
    result.unwrap_or_else(|e| match e {
        Error::Parameter { .. } => Reply::error(400, e),
        e => Reply::error(500, e),
    })
}

fn static_file(params: &[(String, String)], content_type: &'static str, text: &str) -> Reply {
    // The page keeps its state in the hash, so its files take no parameters.
    match params.first() {
        Some((k, _)) => Reply::error(400, format!("{k}: unknown parameter (the page takes none)")),
        None => Reply::ok(content_type, text),
    }
}

/// `a=b&c=d`, percent-decoded, `+` as space; a parameter given twice is refused.
fn parse_query(q: &str) -> Result<Vec<(String, String)>, String> {
    let mut out: Vec<(String, String)> = Vec::new();
    for part in q.split('&').filter(|p| !p.is_empty()) {
        let (k, v) = part.split_once('=').unwrap_or((part, ""));
        let dec = |s: &str| {
            percent_decode(&s.replace('+', " "))
                .ok_or_else(|| format!("query \"{part}\" is not valid percent-encoded UTF-8"))
        };
        let (k, v) = (dec(k)?, dec(v)?);
        if out.iter().any(|(o, _)| *o == k) {
            return Err(format!("{k}: given twice"));
        }
        out.push((k, v));
    }
    Ok(out)
}

fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = s.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// The largest shader source `POST /api/shader` takes.
const MAX_SHADER_BYTES: usize = 1 << 20;

fn material_param(state: &State, p: &mut Params<'_>) -> Result<usize, Error> {
    let v = p
        .get("material")
        .ok_or_else(|| Error::parameter("material", "missing"))?;
    let n = state.scene.materials.len();
    match v.trim().parse::<usize>() {
        Ok(m) if m < n && state.scene.materials[m].shader.is_some() => Ok(m),
        _ => Err(Error::parameter(
            "material",
            format!(
                "\"{v}\" is not the index of a material with a shader file (0 to {})",
                n - 1
            ),
        )),
    }
}

/// `GET /api/shader?material=N`: the shader source the material draws with.
fn shader(state: &State, params: &[(String, String)]) -> Result<Reply, Error> {
    let mut p = Params::new(params);
    let m = material_param(state, &mut p)?;
    p.finish()?;
    let (file, source) = state.shader_source(m)?;
    Ok(Reply::json(
        &serde_json::json!({ "file": file, "source": source }),
    ))
}

/// `POST /api/shader?material=N` with the new source as the body: compiled, and if it
/// compiles drawn from then on; else a 422 with the error's line and column.
fn post_shader_source(state: &State, url: &str, source: String) -> Reply {
    let query = url.split_once('?').map_or("", |(_, q)| q);
    let params = match parse_query(query) {
        Ok(p) => p,
        Err(e) => return Reply::error(400, e),
    };
    let mut p = Params::new(&params);
    let m = match material_param(state, &mut p).and_then(|m| p.finish().map(|_| m)) {
        Ok(m) => m,
        Err(e) => return Reply::error(400, e),
    };
    match state.set_shader_source(m, source) {
        Ok(()) => Reply::json(&serde_json::json!({ "ok": true })),
        Err(Error::Scene(e)) => {
            let mut r = Reply::json(&serde_json::json!({
                "ok": false,
                "message": e.to_string(),
                "line": e.line,
                "column": e.column,
            }));
            r.status = 422;
            r
        }
        Err(e) => Reply::error(400, e),
    }
}

/// The parameters of a request, each taken once; what is left over is refused.
struct Params<'a> {
    list: &'a [(String, String)],
    taken: Vec<&'a str>,
}

impl<'a> Params<'a> {
    fn new(list: &'a [(String, String)]) -> Params<'a> {
        Params {
            list,
            taken: Vec::new(),
        }
    }
    fn get(&mut self, name: &'a str) -> Option<&'a str> {
        self.taken.push(name);
        self.list
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
    /// Refuses a parameter nothing read: a request that names something the server
    /// does not take (a file, say) gets an error, not a silent default.
    fn finish(self) -> Result<(), Error> {
        match self
            .list
            .iter()
            .find(|(k, _)| !self.taken.contains(&k.as_str()))
        {
            Some((k, _)) => Err(Error::parameter(
                k,
                format!(
                    "unknown parameter (this request takes: {})",
                    self.taken.join(", ")
                ),
            )),
            None => Ok(()),
        }
    }
}

/// The frame state every image and pixel request carries.
struct Frame {
    view: View,
    quantity: Quantity,
    methods: Methods,
    camera: Camera,
    exposure: f32,
}

fn parse_f32(name: &str, s: &str) -> Result<f32, Error> {
    s.trim()
        .parse::<f32>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| Error::parameter(name, format!("expected a finite number, got \"{s}\"")))
}

/// A named choice of the query, or `scene` (the scene's own): `None`.
fn scene_or<T: Named + PartialEq>(name: &str, value: Option<&str>) -> Result<Option<T>, Error> {
    match value {
        None | Some("scene") => Ok(None),
        Some(v) => quadraster::name::parse::<T>(v).map(Some).map_err(|mut e| {
            e.names.insert(0, "scene");
            Error::parameter(name, e.to_string())
        }),
    }
}

fn parse_frame<'a>(state: &State, p: &mut Params<'a>) -> Result<Frame, Error> {
    let quantity = match p.get("quantity") {
        None => state.opts.quantity,
        Some(q) => q
            .parse()
            .map_err(|e: UnknownName| Error::parameter("quantity", e.to_string()))?,
    };
    let view = p
        .get("view")
        .unwrap_or("color")
        .parse::<View>()
        .map_err(|e| Error::parameter("view", e.to_string()))?
        .with_quantity(quantity);
    let aa = scene_or::<SpecularAa>("aa", p.get("aa"))?.map(|m| m.name());
    let glint = scene_or::<GlintMethod>("glint", p.get("glint"))?.map(|m| m.name());
    let mut vec3 = |name| p.get(name).map(|s| parse_vec3(name, s)).transpose();
    let overrides = CameraOverrides {
        eye: vec3("eye")?,
        target: vec3("target")?,
        fov: p.get("fov").map(|s| parse_f32("fov", s)).transpose()?,
        ..CameraOverrides::default()
    };
    let camera = overrides.apply(
        state.scene.camera,
        ["eye", "target", "up", "fov", "near", "far"],
        "scene",
    )?;
    let exposure = match p.get("exposure") {
        None => 1.0,
        Some(s) => positive("exposure", parse_f32("exposure", s)?)?,
    };
    Ok(Frame {
        view,
        quantity,
        methods: Methods { aa, glint },
        camera,
        exposure,
    })
}

#[derive(Serialize)]
struct Info {
    scene: String,
    width: u32,
    height: u32,
    tile_size: u32,
    camera: CameraInfo,
    quantity: &'static str,
    views: Vec<&'static str>,
    quantities: Vec<&'static str>,
    specular_aa: Vec<&'static str>,
    glint_methods: Vec<&'static str>,
    /// Each material's name, method and glint method as the scene file says.
    materials: Vec<MaterialInfo>,
}

#[derive(Serialize)]
struct CameraInfo {
    eye: [f32; 3],
    target: [f32; 3],
    up: [f32; 3],
    fov: f32,
}

#[derive(Serialize)]
struct MaterialInfo {
    name: String,
    specular_aa: &'static str,
    glint_method: Option<&'static str>,
}

fn info(state: &State, params: &[(String, String)]) -> Result<Reply, Error> {
    Params::new(params).finish()?;
    let s = state.scene;
    let c = s.camera;
    Ok(Reply::json(&Info {
        scene: s
            .source
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        width: s.width,
        height: s.height,
        tile_size: quadraster::target::TILE_SIZE,
        camera: CameraInfo {
            eye: c.eye.to_array(),
            target: c.target.to_array(),
            up: c.up.to_array(),
            fov: c.fov_y_degrees,
        },
        quantity: state.opts.quantity.name(),
        views: View::NAMES.iter().map(|(n, _)| *n).collect(),
        quantities: Quantity::ALL.iter().map(|(n, _)| *n).collect(),
        specular_aa: SpecularAa::ALL.iter().map(|m| m.name()).collect(),
        glint_methods: GlintMethod::NAMES.iter().map(|(n, _)| *n).collect(),
        materials: s
            .materials
            .iter()
            .map(|m| MaterialInfo {
                name: m.name.clone(),
                specular_aa: m.specular_aa.name(),
                glint_method: m.glints.map(|g| g.method.name()),
            })
            .collect(),
    }))
}

#[derive(Serialize)]
struct ProgressInfo {
    busy: bool,
    done: usize,
    total: usize,
}

fn progress(state: &State, params: &[(String, String)]) -> Result<Reply, Error> {
    Params::new(params).finish()?;
    let p = &state.progress;
    Ok(Reply::json(&ProgressInfo {
        busy: p.busy.load(Ordering::Relaxed),
        done: p.done.load(Ordering::Relaxed),
        total: p.total.load(Ordering::Relaxed),
    }))
}

/// Marks a render running for as long as it lives.
struct Busy<'a>(&'a State);

impl<'a> Busy<'a> {
    fn new(state: &'a State) -> Busy<'a> {
        state.progress.done.store(0, Ordering::Relaxed);
        state.progress.total.store(0, Ordering::Relaxed);
        state.progress.busy.store(true, Ordering::Relaxed);
        Busy(state)
    }
}

impl Drop for Busy<'_> {
    fn drop(&mut self) {
        self.0.progress.busy.store(false, Ordering::Relaxed);
    }
}

fn image(state: &State, params: &[(String, String)]) -> Result<Reply, Error> {
    let mut p = Params::new(params);
    let frame = parse_frame(state, &mut p)?;
    p.finish()?;
    // The canonical key: the parsed state, so two spellings of one frame share it.
    let key = format!(
        "{}|{:?}|{:?}|{:?}|{}",
        frame.view.slug(),
        frame.methods,
        frame.camera,
        frame.exposure,
        frame.quantity.name()
    );
    let png = match state.cached_image(&key) {
        Some(png) => png,
        None => render_png(state, &frame, key)?,
    };
    let mut reply = Reply::ok("image/png", png.bytes.clone());
    reply
        .headers
        .push(("X-Render-Ms", format!("{:.1}", png.render_ms)));
    if let Some(l) = &png.legend {
        reply.headers.push(("X-Legend", l.clone()));
    }
    Ok(reply)
}

/// Renders `frame` to a PNG and keeps it under `key`; under the render lock, so a
/// request that waited for the same frame takes the PNG the render before it made.
fn render_png(state: &State, frame: &Frame, key: String) -> Result<Arc<Png>, Error> {
    state.with_renderer(frame.methods, |r| {
        if let Some(png) = state.cached_image(&key) {
            return Ok(png);
        }
        let _busy = Busy::new(state);
        let start = Instant::now();
        let report = |done: usize, total: usize| {
            state.progress.done.store(done, Ordering::Relaxed);
            state.progress.total.store(total, Ordering::Relaxed);
        };
        r.set_camera(frame.camera);
        let rendered = r.render(&RenderOptions {
            view: frame.view,
            frame: FrameOptions {
                threads: state.opts.threads,
                exposure: frame.exposure,
                cull: state.opts.cull,
                progress: Some(&report),
                jitter: [0.0, 0.0],
                footprint_scale: 1.0,
            },
        })?;
        let rgb = quadraster::resolve::to_rgb8(rendered.display(), rendered.encoding);
        let render_ms = start.elapsed().as_secs_f64() * 1e3;
        let mut bytes = Vec::new();
        // Fast compression: the PNG goes over loopback, so time matters more than size.
        let encoder = image::codecs::png::PngEncoder::new_with_quality(
            &mut bytes,
            image::codecs::png::CompressionType::Fast,
            image::codecs::png::FilterType::Sub,
        );
        image::ImageEncoder::write_image(
            encoder,
            rgb.as_raw(),
            rgb.width(),
            rgb.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| Error::Write {
            path: "(PNG in memory)".into(),
            message: e.to_string(),
        })?;
        let png = Arc::new(Png {
            bytes,
            legend: rendered.legend,
            render_ms,
        });
        state.keep_image(key, png.clone());
        Ok(png)
    })
}

fn pixel(state: &State, params: &[(String, String)]) -> Result<Reply, Error> {
    let mut p = Params::new(params);
    let (w, h) = (state.scene.width, state.scene.height);
    let coord = |name: &str, v: Option<&str>, max: u32| -> Result<u32, Error> {
        let v = v.ok_or_else(|| Error::parameter(name, "missing"))?;
        match v.trim().parse::<u32>() {
            Ok(c) if c < max => Ok(c),
            _ => Err(Error::parameter(
                name,
                format!("expected a whole number from 0 to {}, got \"{v}\"", max - 1),
            )),
        }
    };
    let x = coord("x", p.get("x"), w)?;
    let y = coord("y", p.get("y"), h)?;
    let frame = parse_frame(state, &mut p)?;
    p.finish()?;
    let report = state.with_renderer(frame.methods, |r| {
        let _busy = Busy::new(state);
        r.set_camera(frame.camera);
        r.inspect(x, y, frame.quantity, state.opts.cull, state.opts.threads)
    })?;
    Ok(Reply::json(&report))
}
