//! The performance table: quadraster's public frame calls against a lean lavapipe
//! peer, on the talk's scenes and the top-level ones, in one run, with quadraster's
//! stage breakdown, page faults and peak heap.
//!
//! For each scene [`bench_scene`] keeps one [`Renderer`] (what a host keeps) and one
//! uploaded peer frame per target, and runs `N` rounds; each round times, in a
//! rotating order so no side always runs first after another warmed the caches:
//! - **quadraster 8-bit**: `Renderer::render_srgb8_into(.., Rgba8, ..)`, the call a
//!   host makes for a displayable frame (what `render -o x.png` runs), timed around the
//!   call: clear, draws, fused tone map into the caller's buffer;
//! - **quadraster float**: `Renderer::render_into`, linear radiance into the caller's
//!   float image (EXR, references);
//! - **raster only**: the same draws with a constant fragment shader (through
//!   `render::draw_scene` with kept buffers), so `raster+shade - raster only` is
//!   what shading costs;
//! - **the peer** ([`crosscheck::peer`]): `fs_peer` specialised per material, into an
//!   `rgba8unorm-srgb` target (tone map in the shader) and into `rgba32float`, draw
//!   plus full readback into a kept buffer; on the full-screen scene also the
//!   hand-written minimal shader of its model, the leanness check (specialised /
//!   minimal at most 1.2).
//!
//! Before the rounds, one 8-bit frame is checked byte for byte against the tone map of
//! `render::render`, so the timed call is the library's frame. Every figure is the
//! median over the rounds; page faults are the most minor faults (`getrusage`) any
//! steady-state 8-bit frame took, heap the most any took above what was live before it.
//!
//! **Peak heap**: [`CountingAlloc`] wraps the system allocator with a live-byte
//! counter and a high-water mark; the `crosscheck` binary installs it as its
//! `#[global_allocator]`. [`HeapMark::now`] resets the mark to the bytes live before
//! a frame, [`HeapMark::since`] reads how far above that the frame went and how many
//! allocations it made. The scene's meshes ([`mesh_bytes`]) and the renderer's kept
//! target and buffers (measured when the first frame makes them) are reported apart.
//!
//! **Same work**: base-colour textures are dropped on both sides (the WGSL has no
//! sampler); normal maps and glint methods other than Zirr & Kaplanyan 2016 are not in
//! the WGSL, and a row where a material uses them says so ([`wgpu_frame`]).

use std::alloc::{GlobalAlloc, Layout, System};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use quadraster::quad::{Quad, F4, V4};
use quadraster::raster::{DrawBuffers, DrawOptions, DrawStats, PipelineState};
use quadraster::render::{self, PixelLayout, PreparedScene, RenderOptions, Renderer};
use quadraster::resolve::{self, Encoding};
use quadraster::scene::Scene;
use quadraster::shading::glints::GlintMethod;
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::target::{Image, Target};

use crosscheck::frame;
use crosscheck::gpu::{GpuContext, GpuFrame};
use crosscheck::peer::{PeerShader, PeerTarget};

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

/// The system allocator, counting live bytes, their high-water mark and allocations.
/// Install it with `#[global_allocator] static A: CountingAlloc = CountingAlloc;`.
pub struct CountingAlloc;

fn grew(bytes: usize) {
    let live = LIVE.fetch_add(bytes, Ordering::Relaxed) + bytes;
    PEAK.fetch_max(live, Ordering::Relaxed);
}

// SAFETY: every call forwards to `System` with the same layout; the counters are only
// bookkeeping.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = System.alloc(layout);
        if !p.is_null() {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
            grew(layout.size());
        }
        p
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = System.alloc_zeroed(layout);
        if !p.is_null() {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
            grew(layout.size());
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout);
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = System.realloc(ptr, layout, new_size);
        if !p.is_null() {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
            if new_size >= layout.size() {
                grew(new_size - layout.size());
            } else {
                LIVE.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
            }
        }
        p
    }
}

/// Whether [`CountingAlloc`] is this process's allocator (the counters move).
pub fn counting_installed() -> bool {
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    std::hint::black_box(Box::new([0u8; 64]));
    ALLOCATIONS.load(Ordering::Relaxed) != before
}

/// Bytes live on the heap now.
pub fn live_bytes() -> usize {
    LIVE.load(Ordering::Relaxed)
}

/// The heap just before a measured stretch; the high-water mark is reset to it.
#[derive(Clone, Copy, Debug)]
pub struct HeapMark {
    live: usize,
    allocations: u64,
}

/// What a measured stretch did to the heap.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct HeapUse {
    /// Highest live bytes above those live at the mark.
    pub peak_above: usize,
    /// Allocations (and reallocations) made.
    pub allocations: u64,
}

impl HeapMark {
    /// Resets the high-water mark to the bytes live now. Other threads allocating at
    /// the same time count too: measure with nothing else running.
    pub fn now() -> HeapMark {
        let live = LIVE.load(Ordering::Relaxed);
        PEAK.store(live, Ordering::Relaxed);
        HeapMark {
            live,
            allocations: ALLOCATIONS.load(Ordering::Relaxed),
        }
    }
    /// The peak above the mark and the allocations since it.
    pub fn since(&self) -> HeapUse {
        HeapUse {
            peak_above: PEAK.load(Ordering::Relaxed).saturating_sub(self.live),
            allocations: ALLOCATIONS.load(Ordering::Relaxed) - self.allocations,
        }
    }
}

/// Bytes of the scene's mesh data (positions, normals, uvs, tangents, indices), each
/// shared mesh once.
pub fn mesh_bytes(scene: &Scene) -> usize {
    let mut seen: Vec<*const quadraster::scene::Mesh> = Vec::new();
    let mut total = 0;
    for o in &scene.objects {
        let p = Arc::as_ptr(&o.mesh);
        if seen.contains(&p) {
            continue;
        }
        seen.push(p);
        let m = &*o.mesh;
        total += m.positions.len() * 12
            + m.normals.len() * 12
            + m.uvs.len() * 8
            + m.tangents.len() * 16
            + m.indices.len() * 4;
    }
    total
}

/// Triangles submitted.
pub fn triangle_count(scene: &Scene) -> usize {
    scene.objects.iter().map(|o| o.mesh.triangle_count()).sum()
}

/// Whether the wgpu side can draw `scene` as quadraster does: `Ok(frame)` when it
/// can, else the frame of the scene without glints and the reason.
pub fn wgpu_frame(scene: &Scene) -> Result<(GpuFrame, Option<String>), String> {
    let ctx = render::PreparedScene::new(scene).map_err(|e| e.to_string())?;
    let mut unported = Vec::new();
    let used: Vec<usize> = scene.objects.iter().map(|o| o.material).collect();
    if used
        .iter()
        .any(|&i| scene.materials[i].normal_map.is_some())
    {
        unported.push("normal map not in the WGSL".to_string());
    }
    // The WGSL ports Zirr & Kaplanyan 2016 glints only, and not their combination
    // with NDF filtering: anything else is drawn with its smooth NDF on lavapipe.
    let unported_glints = used.iter().any(|&i| {
        let m = &scene.materials[i];
        m.glints.is_some_and(|g| {
            g.method != GlintMethod::ZirrKaplanyan16Stable || m.specular_aa != SpecularAa::None
        })
    });
    if unported_glints {
        unported.push("glints not in the WGSL: smooth NDF on lavapipe".into());
        let smooth = frame::without_glints(scene);
        let ctx = render::PreparedScene::new(&smooth).map_err(|e| e.to_string())?;
        return Ok((frame::gpu_frame(&ctx), Some(unported.join("; "))));
    }
    let reason = (!unported.is_empty()).then(|| unported.join("; "));
    Ok((frame::gpu_frame(&ctx), reason))
}

/// Median of durations, in milliseconds (the upper middle for an even count).
fn median_ms(v: &[Duration]) -> f64 {
    let mut s = v.to_vec();
    s.sort();
    s[s.len() / 2].as_secs_f64() * 1e3
}

/// Minor page faults of this process so far (`getrusage(RUSAGE_SELF)`).
pub fn minor_faults() -> u64 {
    // SAFETY: getrusage writes one rusage into the zeroed struct we own.
    unsafe {
        let mut u: libc::rusage = std::mem::zeroed();
        if libc::getrusage(libc::RUSAGE_SELF, &mut u) == 0 {
            u.ru_minflt as u64
        } else {
            0
        }
    }
}

/// The draws of the colour view with a constant fragment shader: rasterization,
/// quads, depth test and writes without shading, into a kept target and buffers.
pub fn constant_frame(
    ctx: &PreparedScene<'_>,
    target: &mut Option<Target>,
    buffers: &mut DrawBuffers,
) -> Result<DrawStats, String> {
    let s = ctx.scene;
    let clear = [s.background.x, s.background.y, s.background.z, 1.0];
    let target = match target {
        Some(t) => {
            t.clear(clear);
            t
        }
        None => target.insert(Target::new(s.width, s.height, clear)),
    };
    render::draw_scene(
        ctx,
        target,
        &PipelineState::default(),
        |_| |_: &Quad| V4::new(F4::ONE, F4::ONE, F4::ONE, F4::ONE),
        DrawOptions {
            buffers: Some(buffers),
            progress: None,
        },
    )
    .map_err(|e| e.to_string())
}

/// The hand-written minimal shader of a scene's model, for the scenes that have one:
/// the full-screen Tokuyoshi 2021 plane's (`fullscreen*.toml`), and the one-light
/// Kaplanyan 2016 model's (`k16_plane.toml`, `dress_k16.toml`, issue 25's scenes).
pub fn minimal_shader(path: &Path) -> Option<PeerShader> {
    match path.file_stem()?.to_str()? {
        "fullscreen" | "fullscreen_grazing" => Some(PeerShader::Minimal),
        "k16_plane" | "dress_k16" => Some(PeerShader::MinimalK16),
        _ => None,
    }
}

/// The view a scene file is for: `grazing` when its stem ends in `_grazing`.
pub fn view_of(path: &Path) -> (&'static str, String) {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    match stem.strip_suffix("_grazing") {
        Some(base) => ("grazing", base.to_string()),
        None => ("isotropic", stem),
    }
}

/// One scene's row of the table.
#[derive(Clone, Debug)]
pub struct Row {
    pub path: PathBuf,
    /// The scene's name without the view, e.g. `sponza`.
    pub name: String,
    pub view: &'static str,
    pub triangles: usize,
    pub width: u32,
    pub height: u32,
    pub rounds: usize,
    /// `Renderer::render_srgb8_into` (RGBA8).
    pub q8_ms: f64,
    /// `Renderer::render_into` (float image).
    pub qf_ms: f64,
    /// The peer into `rgba8unorm-srgb`, and into `rgba32float`.
    pub peer8_ms: f64,
    pub peerf_ms: f64,
    /// The minimal hand-written shader ([`minimal_shader`]'s scenes only), 8-bit and
    /// float.
    pub minimal_ms: Option<(f64, f64)>,
    /// One-shot `render::render` + `resolve::to_rgb8` ([`minimal_shader`]'s scenes
    /// only).
    pub one_shot_ms: Option<f64>,
    /// Why the two sides did not do the same work; `None`: they did.
    pub not_same: Option<String>,
    pub vertex_ms: f64,
    pub setup_ms: f64,
    pub binning_ms: f64,
    pub raster_shade_ms: f64,
    /// `raster_shade_ms` of the constant-shader frame.
    pub raster_only_ms: f64,
    /// The 8-bit frame less its draw stages: the clear and the fused tone map.
    pub clear_resolve_ms: f64,
    /// Most minor page faults of one steady-state 8-bit frame.
    pub minor_faults: u64,
    pub mesh_bytes: usize,
    /// What the renderer keeps between frames (target, draw buffers), measured on the
    /// first frame.
    pub kept_bytes: usize,
    pub frame_heap: HeapUse,
    pub stats: DrawStats,
}

impl Row {
    /// quadraster's 8-bit frame over the peer's rgba8 frame.
    pub fn ratio8(&self) -> f64 {
        self.q8_ms / self.peer8_ms
    }
    /// quadraster's float frame over the peer's rgba32float frame.
    pub fn ratio_float(&self) -> f64 {
        self.qf_ms / self.peerf_ms
    }
    /// The peer's leanness: specialised over minimal (8-bit), where measured.
    pub fn leanness(&self) -> Option<f64> {
        self.minimal_ms.map(|(m8, _)| self.peer8_ms / m8)
    }
    /// Raster+shade less the constant shader's: the cost of shading.
    pub fn shading_ms(&self) -> f64 {
        self.raster_shade_ms - self.raster_only_ms
    }
    /// Scene meshes, the renderer's kept memory and a frame's peak heap, in MB.
    pub fn peak_mb(&self) -> f64 {
        (self.mesh_bytes + self.kept_bytes + self.frame_heap.peak_above) as f64 / 1e6
    }
}

/// Benchmark settings.
#[derive(Clone, Copy, Debug)]
pub struct BenchOptions {
    pub width: u32,
    pub height: u32,
    /// Rounds (each times every side once); the median is reported.
    pub rounds: usize,
}

/// Loads `path` at the bench size without base-colour textures, its ZK16 glints on
/// the ported kernel ([`frame::with_ported_zk16`]).
pub fn load(path: &Path, width: u32, height: u32) -> Result<Scene, String> {
    let s = frame::with_ported_zk16(&quadraster::scene::load(path).map_err(|e| e.to_string())?);
    Ok(frame::untextured(&frame::resized(
        &s,
        Some(width),
        Some(height),
    )))
}

/// Times one scene (see the module doc).
pub fn bench_scene(gpu: &GpuContext, path: &Path, opts: &BenchOptions) -> Result<Row, String> {
    let scene = load(path, opts.width, opts.height)?;
    let (gframe, not_same) = wgpu_frame(&scene)?;
    let n = opts.rounds.max(1);
    let e = |e: quadraster::Error| e.to_string();
    let g = |e: crosscheck::gpu::GpuError| e.to_string();
    let (w, h) = (scene.width as usize, scene.height as usize);
    let minimal = minimal_shader(path);

    // The renderer a host keeps, and what its first frame made.
    let before = live_bytes();
    let mut renderer = Renderer::new(&scene).map_err(e)?;
    let mut rgba = vec![0u8; w * h * 4];
    let mut image = Image::new(1, 1, [0.0; 4]);
    let o = RenderOptions::default();
    renderer
        .render_srgb8_into(&o, PixelLayout::Rgba8, &mut rgba)
        .map_err(e)?;
    let kept_bytes = live_bytes()
        .saturating_sub(before)
        .saturating_sub(rgba.len());
    renderer.render_into(&o, &mut image).map_err(e)?;
    // The timed call is the library's frame: the tone map of render::render's.
    let want = resolve::to_rgb8(
        &render::render(&scene, &o).map_err(e)?.data,
        Encoding::Radiance { exposure: 1.0 },
    );
    if rgba
        .chunks_exact(4)
        .zip(want.as_raw().chunks_exact(3))
        .any(|(a, b)| a[..3] != b[..])
    {
        return Err(format!(
            "{}: the 8-bit frame differs from render::render's",
            path.display()
        ));
    }
    let ctx = PreparedScene::new(&scene).map_err(e)?;
    let (mut const_target, mut const_buffers) = (None, DrawBuffers::default());
    constant_frame(&ctx, &mut const_target, &mut const_buffers)?;

    // The peer, uploaded and compiled once; one untimed frame each.
    let mut peer_out = Vec::new();
    let mut peers = vec![
        gpu.peer_frame(&gframe, PeerShader::Specialised, PeerTarget::Rgba8Srgb, 1.0)
            .map_err(g)?,
        gpu.peer_frame(
            &gframe,
            PeerShader::Specialised,
            PeerTarget::Rgba32Float,
            1.0,
        )
        .map_err(g)?,
    ];
    if let Some(shader) = minimal {
        for t in [PeerTarget::Rgba8Srgb, PeerTarget::Rgba32Float] {
            peers.push(gpu.peer_frame(&gframe, shader, t, 1.0).map_err(g)?);
        }
    }
    for p in &peers {
        gpu.draw_peer(p, &mut peer_out).map_err(g)?;
    }

    let mut q8 = Vec::with_capacity(n);
    let mut qf = Vec::with_capacity(n);
    let mut stages: [Vec<Duration>; 5] = Default::default();
    let mut raster_only = Vec::with_capacity(n);
    let mut peer_times: Vec<Vec<Duration>> = vec![Vec::with_capacity(n); peers.len()];
    let mut heap = HeapUse::default();
    let mut faults = 0u64;
    let mut stats = DrawStats::default();
    let mut one_shot = Vec::with_capacity(n);
    // The one-shot frame on the scenes with a minimal shader (issue 25's scenes).
    let one_shot_side = minimal.is_some() as usize;
    let sides = 3 + one_shot_side + peers.len();
    for round in 0..n {
        for k in 0..sides {
            let side = (round + k) % sides;
            // After the three quadraster sides: the one-shot frame, then the peers.
            let side = if side < 3 || one_shot_side == 0 {
                side
            } else if side == 3 {
                usize::MAX
            } else {
                side - 1
            };
            match side {
                usize::MAX => {
                    // What a golden test or a CLI render pays: prepare, draw, tone map.
                    let t = Instant::now();
                    let r = render::render(&scene, &o).map_err(e)?;
                    std::hint::black_box(resolve::to_rgb8(
                        &r.data,
                        Encoding::Radiance { exposure: 1.0 },
                    ));
                    one_shot.push(t.elapsed());
                }
                0 => {
                    let mark = HeapMark::now();
                    let f0 = minor_faults();
                    let t = Instant::now();
                    let s = renderer
                        .render_srgb8_into(&o, PixelLayout::Rgba8, &mut rgba)
                        .map_err(e)?;
                    let total = t.elapsed();
                    faults = faults.max(minor_faults() - f0);
                    let used = mark.since();
                    heap.peak_above = heap.peak_above.max(used.peak_above);
                    heap.allocations = heap.allocations.max(used.allocations);
                    q8.push(total);
                    let drawn = s.time_vertex + s.time_setup + s.time_binning + s.time_raster_shade;
                    stages[0].push(s.time_vertex);
                    stages[1].push(s.time_setup);
                    stages[2].push(s.time_binning);
                    stages[3].push(s.time_raster_shade);
                    stages[4].push(total.saturating_sub(drawn));
                    stats = s;
                }
                1 => {
                    let t = Instant::now();
                    renderer.render_into(&o, &mut image).map_err(e)?;
                    qf.push(t.elapsed());
                }
                2 => raster_only.push(
                    constant_frame(&ctx, &mut const_target, &mut const_buffers)?.time_raster_shade,
                ),
                p => {
                    let t = Instant::now();
                    gpu.draw_peer(&peers[p - 3], &mut peer_out).map_err(g)?;
                    peer_times[p - 3].push(t.elapsed());
                }
            }
        }
    }
    let (view, name) = view_of(path);
    Ok(Row {
        path: path.to_path_buf(),
        name,
        view,
        triangles: triangle_count(&scene),
        width: opts.width,
        height: opts.height,
        rounds: n,
        q8_ms: median_ms(&q8),
        qf_ms: median_ms(&qf),
        peer8_ms: median_ms(&peer_times[0]),
        peerf_ms: median_ms(&peer_times[1]),
        minimal_ms: minimal.map(|_| (median_ms(&peer_times[2]), median_ms(&peer_times[3]))),
        one_shot_ms: (!one_shot.is_empty()).then(|| median_ms(&one_shot)),
        not_same,
        vertex_ms: median_ms(&stages[0]),
        setup_ms: median_ms(&stages[1]),
        binning_ms: median_ms(&stages[2]),
        raster_shade_ms: median_ms(&stages[3]),
        raster_only_ms: median_ms(&raster_only),
        clear_resolve_ms: median_ms(&stages[4]),
        minor_faults: faults,
        mesh_bytes: mesh_bytes(&scene),
        kept_bytes,
        frame_heap: heap,
        stats,
    })
}

/// One committed scene's inspector clicks: a kept renderer (as `quadraster serve`
/// keeps one) draws the colour frame once at the scene's own size (textures, glints
/// and all), then `clicks` calls of `Renderer::inspect` (the browser inspector's
/// `/api/pixel`) at pixels spread over the image, each timed around the call and its
/// final colour checked bit for bit against the frame's pixel.
#[derive(Clone, Debug)]
pub struct ClickRow {
    pub path: PathBuf,
    pub width: u32,
    pub height: u32,
    pub median_ms: f64,
    pub max_ms: f64,
}

/// Times [`ClickRow`]'s clicks on the scene at `path` (the clicks of
/// `lab/examples/latency.rs`: a 5-column grid of cell centres, moved a few pixels
/// each so they fall on both quad parities).
pub fn click_latency(path: &Path, clicks: usize) -> Result<ClickRow, String> {
    let at = |e: quadraster::Error| format!("{}: {e}", path.display());
    let scene = quadraster::scene::load(path).map_err(|e| format!("{}: {e}", path.display()))?;
    // WGSL scene materials compile through quadraster-wgsl, as `quadraster serve` does.
    let mut renderer =
        Renderer::with_shaders(&scene, &quadraster_wgsl::SceneShaders::default()).map_err(at)?;
    let mut img = Image::new(1, 1, [0.0; 4]);
    renderer
        .render_into(&RenderOptions::default(), &mut img)
        .map_err(at)?;
    let (w, h) = (scene.width, scene.height);
    let clicks = clicks.max(1);
    let (cols, rows) = (5u32, clicks.div_ceil(5) as u32);
    let mut times = Vec::with_capacity(clicks);
    for i in 0..clicks as u32 {
        let (c, r) = (i % cols, i / cols);
        let x = ((2 * c + 1) * w / (2 * cols) + 3 * i) % w;
        let y = ((2 * r + 1) * h / (2 * rows) + 5 * i) % h;
        let t = Instant::now();
        let report = renderer
            .inspect(
                x,
                y,
                quadraster::views::Quantity::UvX,
                quadraster::raster::CullMode::None,
                None,
            )
            .map_err(at)?;
        times.push(t.elapsed());
        if report.final_color.map(f32::to_bits) != img.get(x, y).map(f32::to_bits) {
            return Err(format!(
                "{} at ({x}, {y}): the click's colour differs from the frame's",
                path.display()
            ));
        }
    }
    Ok(ClickRow {
        path: path.to_path_buf(),
        width: w,
        height: h,
        median_ms: median_ms(&times),
        max_ms: times.iter().max().map_or(0.0, |d| d.as_secs_f64() * 1e3),
    })
}

/// Every `.toml` under `dir`, sorted (the committed scenes).
pub fn scene_files(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut out = Vec::new();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            out.extend(scene_files(&p)?);
        } else if p.extension().is_some_and(|e| e == "toml") {
            out.push(p);
        }
    }
    Ok(out)
}

/// CSV of the rows, one header line.
pub fn csv(rows: &[Row]) -> String {
    let mut out = String::from(
        "scene,view,file,triangles,width,height,rounds,quadraster_8bit_ms,peer_rgba8_ms,\
         ratio_8bit,quadraster_float_ms,peer_rgba32f_ms,ratio_float,minimal_rgba8_ms,\
         minimal_rgba32f_ms,peer_over_minimal,same_work,vertex_ms,setup_ms,binning_ms,\
         raster_shade_ms,raster_only_ms,shading_ms,clear_resolve_ms,minor_faults,mesh_mb,\
         kept_mb,frame_peak_mb,peak_mb,frame_allocations,triangles_setup,bin_entries,\
         quads_shaded,live_lanes,helper_lanes,quads_depth_culled,one_shot_ms\n",
    );
    for r in rows {
        let q = r.stats.quads;
        let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.3}"));
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{:.3},{:.3},{:.4},{:.3},{:.3},{:.4},{},{},{},{},{:.3},{:.3},\
             {:.3},{:.3},{:.3},{:.3},{:.3},{},{:.3},{:.3},{:.3},{:.3},{},{},{},{},{},{},{},{}",
            r.name,
            r.view,
            r.path.display(),
            r.triangles,
            r.width,
            r.height,
            r.rounds,
            r.q8_ms,
            r.peer8_ms,
            r.ratio8(),
            r.qf_ms,
            r.peerf_ms,
            r.ratio_float(),
            opt(r.minimal_ms.map(|m| m.0)),
            opt(r.minimal_ms.map(|m| m.1)),
            opt(r.leanness()),
            match &r.not_same {
                None => "yes".to_string(),
                Some(why) => format!("\"no: {}\"", why.replace('"', "'")),
            },
            r.vertex_ms,
            r.setup_ms,
            r.binning_ms,
            r.raster_shade_ms,
            r.raster_only_ms,
            r.shading_ms(),
            r.clear_resolve_ms,
            r.minor_faults,
            r.mesh_bytes as f64 / 1e6,
            r.kept_bytes as f64 / 1e6,
            r.frame_heap.peak_above as f64 / 1e6,
            r.peak_mb(),
            r.frame_heap.allocations,
            r.stats.triangles_setup,
            r.stats.bin_entries,
            q.quads_shaded,
            q.live_lanes,
            q.helper_lanes,
            q.quads_depth_culled,
            opt(r.one_shot_ms),
        );
    }
    out
}

/// The markdown tables: issue 25's done criteria (where the rows and clicks hold
/// them), one line per scene view with both ratios, the leanness check, and the stage
/// breakdown.
pub fn markdown(rows: &[Row], clicks: &[ClickRow], header: &str) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "{header}\n");
    out.push_str(&criteria(rows, clicks));
    out.push_str(
        "| scene | view | triangles | quadraster 8-bit ms | peer rgba8 ms | ratio 8-bit | \
         quadraster float ms | peer rgba32f ms | ratio float | faults / frame | peak MB | same work |\n\
         |---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    for r in rows {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {:.1} | {:.1} | {:.2} | {:.1} | {:.1} | {:.2} | {} | {:.0} | {} |",
            r.name,
            r.view,
            r.triangles,
            r.q8_ms,
            r.peer8_ms,
            r.ratio8(),
            r.qf_ms,
            r.peerf_ms,
            r.ratio_float(),
            r.minor_faults,
            r.peak_mb(),
            r.not_same
                .as_ref()
                .map_or("yes".to_string(), |w| format!("no: {w}")),
        );
    }
    for r in rows {
        if let (Some((m8, mf)), Some(l)) = (r.minimal_ms, r.leanness()) {
            let _ = writeln!(
                out,
                "\nLeanness check on {} ({}): the specialised peer {:.1} ms (rgba8) / {:.1} ms \
                 (rgba32f), the minimal hand-written shader {m8:.1} / {mf:.1} ms: {l:.2}x and \
                 {:.2}x, {} (at most 1.2x).",
                r.name,
                r.view,
                r.peer8_ms,
                r.peerf_ms,
                r.peerf_ms / mf,
                if l <= 1.2 && r.peerf_ms / mf <= 1.2 {
                    "lean"
                } else {
                    "NOT lean"
                },
            );
        }
    }
    out.push_str(
        "\nStage breakdown of quadraster's 8-bit frame (ms, medians; shading = raster+shade \
         less the same draws with a constant shader; clear + tone map = the frame less its \
         draw stages):\n\n\
         | scene | view | vertex | setup | binning | raster only | shading | clear + tone map | \
         frame | setup tris | bin entries | quads | helper lanes | frame heap MB | allocations |\n\
         |---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let q = r.stats.quads;
        let lanes = q.live_lanes + q.helper_lanes;
        let _ = writeln!(
            out,
            "| {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {} | {} | {} | \
             {:.0}% | {:.2} | {} |",
            r.name,
            r.view,
            r.vertex_ms,
            r.setup_ms,
            r.binning_ms,
            r.raster_only_ms,
            r.shading_ms(),
            r.clear_resolve_ms,
            r.q8_ms,
            r.stats.triangles_setup,
            r.stats.bin_entries,
            q.quads_shaded,
            100.0 * q.helper_lanes as f64 / lanes.max(1) as f64,
            r.frame_heap.peak_above as f64 / 1e6,
            r.frame_heap.allocations,
        );
    }
    out
}

/// Issue 25's done criteria as a table: on the one-light K16 plane and the
/// 100k-triangle mesh, quadraster's 8-bit frame over the minimal shader's rgba8 frame
/// (at most 1, goal 0.5) and the one-shot frame over the kept one (at most 1.2); the
/// slowest inspector click over the committed scenes (under 20 ms). Empty when the
/// run has none of them.
pub fn criteria(rows: &[Row], clicks: &[ClickRow]) -> String {
    let mut lines = Vec::new();
    let yes = |ok: bool| if ok { "yes" } else { "no" };
    for r in rows
        .iter()
        .filter(|r| minimal_shader(&r.path) == Some(PeerShader::MinimalK16))
    {
        if let Some((m8, _)) = r.minimal_ms {
            let x = r.q8_ms / m8;
            lines.push(format!(
                "| {} ({}, {} triangles): quadraster 8-bit frame / minimal shader rgba8 frame | \
                 {:.1} / {m8:.1} ms = **{x:.2}** | at most 1 (goal 0.5) | {} |",
                r.name,
                r.view,
                r.triangles,
                r.q8_ms,
                yes(x <= 1.0)
            ));
        }
    }
    for r in rows
        .iter()
        .filter(|r| minimal_shader(&r.path) == Some(PeerShader::MinimalK16))
    {
        if let Some(one) = r.one_shot_ms {
            let x = one / r.q8_ms;
            lines.push(format!(
                "| {} ({}): one-shot `render::render` + `to_rgb8` / kept `Renderer` 8-bit frame | \
                 {one:.1} / {:.1} ms = **{x:.2}** | at most 1.2 | {} |",
                r.name,
                r.view,
                r.q8_ms,
                yes(x <= 1.2)
            ));
        }
    }
    if let Some(worst) = clicks.iter().max_by(|a, b| a.max_ms.total_cmp(&b.max_ms)) {
        let median = {
            let mut m: Vec<f64> = clicks.iter().map(|c| c.median_ms).collect();
            m.sort_by(f64::total_cmp);
            m[m.len() / 2]
        };
        lines.push(format!(
            "| slowest inspector click over {} committed scenes (each at its own size) | \
             **{:.2} ms** ({} {}x{}; median scene's median click {median:.2} ms) | under 20 ms | {} |",
            clicks.len(),
            worst.max_ms,
            worst.path.display(),
            worst.width,
            worst.height,
            yes(worst.max_ms < 20.0)
        ));
    }
    if lines.is_empty() {
        return String::new();
    }
    let mut out = String::from(
        "Issue 25's done criteria (the rows below and the click run after them):\n\n\
         | criterion | measured | bound | met |\n|---|---|---|---|\n",
    );
    for l in lines {
        out.push_str(&l);
        out.push('\n');
    }
    out.push('\n');
    out
}

/// Writes `text` to `path` atomically (`quadraster::atomic_write`).
pub fn write_atomically(path: &Path, text: &str) -> Result<(), String> {
    quadraster::atomic_write::write_bytes(path, text.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(name: &str) -> Scene {
        let p = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../scenes")
            .join(name);
        load(&p, 96, 64).unwrap()
    }

    #[test]
    fn constant_frame_covers_the_quads_of_the_shaded_frame() {
        for name in [
            "perf/fullscreen_grazing.toml",
            "perf/snow.toml",
            "default.toml",
        ] {
            let s = scene(name);
            let r = render::render(&s, &RenderOptions::default()).unwrap();
            let ctx = PreparedScene::new(&s).unwrap();
            let (mut t, mut b) = (None, DrawBuffers::default());
            let c = constant_frame(&ctx, &mut t, &mut b).unwrap();
            assert_eq!(c.quads.quads_shaded, r.stats.quads.quads_shaded, "{name}");
            // Again with the kept target and buffers.
            let again = constant_frame(&ctx, &mut t, &mut b).unwrap();
            assert_eq!(again.quads, c.quads, "{name}");
        }
    }

    #[test]
    fn a_missing_mesh_is_an_error_naming_it() {
        let dir = std::env::temp_dir().join(format!("perf-missing-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("s.toml");
        std::fs::write(&p, "[[objects]]\nmesh = \"nowhere/x.obj\"\n").unwrap();
        let why = load(&p, 8, 8).unwrap_err();
        assert!(why.contains("x.obj"), "{why}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn only_ported_glints_count_as_the_same_work() {
        // Zirr & Kaplanyan 2016 glints are in the WGSL: same work.
        let (_, why) = wgpu_frame(&scene("perf/snow.toml")).unwrap();
        assert_eq!(why, None);
        // Deliot & Belcour 2023 is not: flagged, and drawn with the smooth NDF.
        let (_, why) = wgpu_frame(&scene("glints/snow_plane_db23.toml")).unwrap();
        assert!(why.is_some_and(|w| w.contains("glints")));
        let (_, why) = wgpu_frame(&scene("perf/fullscreen.toml")).unwrap();
        assert_eq!(why, None);
    }

    #[test]
    fn the_counting_allocator_sees_a_frame_sized_allocation() {
        // The test binary installs CountingAlloc too (main.rs); 64 MB is more than any
        // other test frees in between.
        assert!(counting_installed());
        let mark = HeapMark::now();
        let v = std::hint::black_box(vec![1u8; 64 << 20]);
        drop(v);
        let used = mark.since();
        assert!(used.peak_above >= 64 << 20, "{used:?}");
        assert!(used.allocations >= 1);
    }

    #[test]
    fn minor_faults_count_fresh_pages() {
        // Touching 64 MB of fresh pages faults at least once per 2 MB (huge pages) and
        // typically once per 4 KB; the counter must move.
        let before = minor_faults();
        let mut v = vec![0u8; 64 << 20];
        for i in (0..v.len()).step_by(4096) {
            v[i] = 1;
        }
        std::hint::black_box(&v);
        assert!(
            minor_faults() >= before + 32,
            "{} -> {}",
            before,
            minor_faults()
        );
    }

    #[test]
    fn perf_scene_headers_state_their_triangle_counts() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/perf");
        let mut checked = 0;
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().and_then(|x| x.to_str()) != Some("toml") {
                continue;
            }
            let text = std::fs::read_to_string(&p).unwrap();
            let first = text.lines().take(2).collect::<Vec<_>>().join(" ");
            let stated: usize = first
                .split('(')
                .nth(1)
                .and_then(|r| r.split(" triangles").next())
                .and_then(|n| n.parse().ok())
                .unwrap_or_else(|| panic!("{}: no '(N triangles)' in {first:?}", p.display()));
            let s = load(&p, 64, 36).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(triangle_count(&s), stated, "{}", p.display());
            checked += 1;
        }
        assert!(checked >= 10, "{checked}");
    }

    #[test]
    fn views_and_names_come_from_the_file_name() {
        assert_eq!(
            view_of(Path::new("a/sponza_grazing.toml")),
            ("grazing", "sponza".into())
        );
        assert_eq!(
            view_of(Path::new("a/sponza.toml")),
            ("isotropic", "sponza".into())
        );
    }
}
