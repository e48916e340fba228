//! `quadraster serve`: the quad inspector in a browser.
//!
//! How it works: a small HTTP server on the loopback interface (by default) serves one
//! page (`page/`: plain HTML, CSS and JS, compiled in with `include_str!`, so nothing
//! is fetched from elsewhere and it works offline) and a JSON/PNG API that the page
//! calls (`routes.rs`):
//! - `GET /api/info`: the image size, tile size, camera, and the names of the views,
//!   quantities, specular antialiasing and glint methods the controls offer;
//! - `GET /api/image?view=&quantity=&aa=&glint=&eye=&target=&fov=&exposure=`: a PNG of
//!   one view (the legend of a false-colour view in the `X-Legend` header);
//! - `GET /api/pixel?x=&y=&...`: the [`quadraster::inspect::Report`] of that pixel's quad,
//!   serialised as it is: the very records `quadraster inspect` prints;
//! - `GET /api/progress`: whether a render is running and its tiles done.
//!
//! The scene is loaded once. One [`Renderer`] is kept per combination of specular
//! antialiasing and glint method the page asks for (the materials differ, so each has
//! its own prepared scene; its textures are decoded once, when it is first asked for),
//! and the last PNGs are kept by their query, so switching back to a view is instant.
//! Renders take one lock, in turn; the requests are handled by a few threads, so the
//! page, the progress and the cached images are answered while a long render runs.
//!
//! Why these crates: `tiny_http` is a small synchronous HTTP/1.1 server with few
//! dependencies and no async runtime, which is all a loopback tool with a handful of
//! requests a second needs; `serde_json` is the standard JSON encoder for the `serde`
//! derives the library already uses. Both are the CLI crate's own, so the library
//! stays lean.
//!
//! Safety: the server reads only the scene it was started with (and the files that
//! scene references, when a renderer is prepared). No request names a file: any
//! path other than the page's and the API's is refused, `..` or backslashes in a
//! path are refused, an unknown query parameter is refused, and bad values (a pixel
//! outside the image, an unknown view or method, a camera that cannot be built) get a
//! 4xx with a message naming the parameter. A handler that panics answers 500 and the
//! server goes on.

mod routes;

use std::collections::{HashMap, VecDeque};
use std::net::{IpAddr, SocketAddr};
use std::sync::atomic::{AtomicBool, AtomicUsize};
use std::sync::{Arc, Mutex, MutexGuard};

use quadraster::raster::CullMode;
use quadraster::render::Renderer;
use quadraster::scene::Scene;
use quadraster::shading::glints::GlintMethod;
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::views::Quantity;
use quadraster::Error;

/// How to serve.
#[derive(Clone, Debug)]
pub struct ServeOptions {
    /// Address to listen on; loopback unless the user asks otherwise.
    pub host: IpAddr,
    /// Port; 0 picks a free one ([`Server::addr`] tells which).
    pub port: u16,
    /// Render threads (`None`: one per core).
    pub threads: Option<usize>,
    pub cull: CullMode,
    /// The quantity the page starts with.
    pub quantity: Quantity,
}

/// Request handler threads: enough that the page, the progress and cached images are
/// answered while renders wait for the render lock.
const HANDLER_THREADS: usize = 6;

/// PNGs kept by query.
const IMAGE_CACHE: usize = 32;

/// Which materials a renderer draws: the scene's or every material's method replaced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct Methods {
    /// `None`: as the scene file says.
    pub aa: Option<&'static str>,
    pub glint: Option<&'static str>,
}

/// A rendered PNG and its legend.
pub(crate) struct Png {
    pub bytes: Vec<u8>,
    pub legend: Option<String>,
    pub render_ms: f64,
}

/// The progress of the render running now.
#[derive(Default)]
pub(crate) struct Progress {
    pub busy: AtomicBool,
    pub done: AtomicUsize,
    pub total: AtomicUsize,
}

/// What the handlers share.
pub(crate) struct State {
    pub scene: &'static Scene,
    pub opts: ServeOptions,
    /// Renderers by method; the lock is also the render lock.
    renderers: Mutex<HashMap<Methods, Renderer<'static>>>,
    images: Mutex<VecDeque<(String, Arc<Png>)>>,
    pub progress: Progress,
    /// Shader sources the page sent (`POST /api/shader`), by shader file: they replace
    /// the files in this process only; the files are never written.
    sources: Mutex<HashMap<std::path::PathBuf, String>>,
}

/// The WGSL factory with the page's edited sources in place of their files.
struct Edited<'a> {
    sources: &'a HashMap<std::path::PathBuf, String>,
}

impl quadraster::render::ShaderFactory for Edited<'_> {
    fn build(
        &self,
        scene: &Scene,
        material: usize,
    ) -> Result<Box<dyn quadraster::render::CustomShader>, Error> {
        let path = scene.materials[material].shader.as_ref().map(|s| &s.path);
        match path.and_then(|p| self.sources.get(p)) {
            Some(src) => crate::SHADERS.build_source(scene, material, src),
            None => quadraster::render::ShaderFactory::build(&*crate::SHADERS, scene, material),
        }
    }
}

/// Locks `m`, taking over a lock whose holder panicked (the handler answered 500; the
/// data is a cache that the next render overwrites).
pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl State {
    /// Runs `f` with the renderer of `methods` (prepared on first use), holding the
    /// render lock.
    pub(crate) fn with_renderer<T>(
        &self,
        methods: Methods,
        f: impl FnOnce(&mut Renderer<'static>) -> Result<T, Error>,
    ) -> Result<T, Error> {
        use std::collections::hash_map::Entry;
        let mut map = lock(&self.renderers);
        let renderer = match map.entry(methods) {
            Entry::Occupied(e) => e.into_mut(),
            Entry::Vacant(e) => {
                let mut scene = self.scene.clone();
                if let Some(aa) = methods.aa.and_then(|n| n.parse::<SpecularAa>().ok()) {
                    scene.set_specular_aa(aa);
                }
                if let Some(g) = methods.glint.and_then(|n| n.parse::<GlintMethod>().ok()) {
                    for m in &mut scene.materials {
                        if let Some(gm) = &mut m.glints {
                            gm.method = g;
                        }
                    }
                }
                // Kept for the life of the process, like the renderer that borrows it: at
                // most one per method combination the page offers.
                let scene: &'static Scene = Box::leak(Box::new(scene));
                let sources = lock(&self.sources);
                e.insert(Renderer::with_shaders(
                    scene,
                    &Edited { sources: &sources },
                )?)
            }
        };
        f(renderer)
    }

    /// The shader source material `material` draws with: the page's edit, or its file.
    pub(crate) fn shader_source(&self, material: usize) -> Result<(String, String), Error> {
        let ms = self.scene.materials[material]
            .shader
            .as_ref()
            .ok_or_else(|| Error::parameter("material", "names no shader file"))?;
        let file = ms.path.display().to_string();
        if let Some(src) = lock(&self.sources).get(&ms.path) {
            return Ok((file, src.clone()));
        }
        let src = std::fs::read_to_string(&ms.path)
            .map_err(|e| Error::parameter("material", format!("cannot read {file}: {e}")))?;
        Ok((file, src))
    }

    /// Compiles `source` for material `material` (its errors, at their line, are the
    /// answer) and, if it compiles, draws every material that names the same file with
    /// it from the next request on.
    pub(crate) fn set_shader_source(&self, material: usize, source: String) -> Result<(), Error> {
        let path = self.scene.materials[material]
            .shader
            .as_ref()
            .ok_or_else(|| Error::parameter("material", "names no shader file"))?
            .path
            .clone();
        crate::SHADERS.build_source(self.scene, material, &source)?;
        // The render lock first, as `with_renderer` takes them.
        let mut renderers = lock(&self.renderers);
        lock(&self.sources).insert(path, source);
        renderers.clear();
        lock(&self.images).clear();
        Ok(())
    }

    pub(crate) fn cached_image(&self, key: &str) -> Option<Arc<Png>> {
        lock(&self.images)
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, p)| p.clone())
    }

    pub(crate) fn keep_image(&self, key: String, png: Arc<Png>) {
        let mut images = lock(&self.images);
        images.retain(|(k, _)| *k != key);
        if images.len() >= IMAGE_CACHE {
            images.pop_front();
        }
        images.push_back((key, png));
    }
}

/// A bound server, not yet answering.
pub struct Server {
    http: Arc<tiny_http::Server>,
    state: Arc<State>,
    addr: SocketAddr,
}

impl Server {
    /// Binds `opts.host:opts.port` for `scene` (kept for the life of the process).
    pub fn bind(scene: Scene, opts: ServeOptions) -> Result<Server, Error> {
        let http = tiny_http::Server::http((opts.host, opts.port)).map_err(|e| {
            quadraster::Error::parameter(
                "--port",
                format!("cannot listen on {}:{}: {e}", opts.host, opts.port),
            )
        })?;
        let addr = http
            .server_addr()
            .to_ip()
            .ok_or_else(|| quadraster::Error::parameter("--host", "not an IP address"))?;
        let scene: &'static Scene = Box::leak(Box::new(scene));
        Ok(Server {
            http: Arc::new(http),
            state: Arc::new(State {
                scene,
                opts,
                renderers: Mutex::new(HashMap::new()),
                images: Mutex::new(VecDeque::new()),
                progress: Progress::default(),
                sources: Mutex::new(HashMap::new()),
            }),
            addr,
        })
    }

    /// The address it listens on (the port chosen when 0 was asked for).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Answers requests until the process ends.
    pub fn run(self) {
        let threads: Vec<_> = (0..HANDLER_THREADS)
            .map(|_| {
                let (http, state) = (self.http.clone(), self.state.clone());
                std::thread::spawn(move || {
                    for request in http.incoming_requests() {
                        routes::answer(&state, request);
                    }
                })
            })
            .collect();
        for t in threads {
            let _ = t.join();
        }
    }
}

/// `quadraster serve`: binds, says where and to whom it listens, and serves until killed.
pub(crate) fn run(
    args: &crate::args::SceneArgs,
    host: std::net::IpAddr,
    port: u16,
) -> Result<(), Error> {
    let opts = ServeOptions {
        host,
        port,
        threads: args.threads,
        cull: args.cull(),
        quantity: args.quantity,
    };
    let server = Server::bind(args.load()?, opts)?;
    let reach = if server.addr().ip().is_loopback() {
        "loopback only: other machines cannot connect"
    } else {
        "NOT loopback: other machines can connect"
    };
    println!(
        "serving {} at http://{}/ ({reach}; Ctrl-C stops)",
        args.input.display(),
        server.addr()
    );
    server.run();
    Ok(())
}
