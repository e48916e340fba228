//! The performance table of issue 6: quadraster against lavapipe (wgpu) on the talk's
//! scenes, in one run, with quadraster's stage breakdown and peak heap.
//!
//! For each scene [`bench_scene`] runs `N` rounds; each round times, in a rotating
//! order so neither side always runs first after the other warmed the caches:
//! - **quadraster**: one frame of the colour view, built from the public pieces
//!   `render::render` uses (`frame_context`, `Target::new`, `draw_scene_with` with
//!   every object's standard shader as a concrete type, `resolve_color`), so the
//!   resolve can be timed apart. (Until session 3 the replica boxed the shader as a
//!   `dyn Fn`, which `render::render` does not: the table timed a slower loop than
//!   users run, and, once quads were shaded in pairs, missed the pairs entirely.)
//!   The warm-up frame is a real `render::render` and the first timed frame must equal
//!   it bit for bit, so the replica is the same frame. Tone mapping to 8-bit sRGB
//!   (`resolve::to_rgb8`) is timed after it and not counted in the frame, since the
//!   wgpu side reads back linear floats too;
//! - **raster only**: the same draws with a constant fragment shader, so
//!   `raster+shade - raster only` is what shading (varying interpolation, the
//!   material, its derivatives) costs; coverage, quads and depth test are the same;
//! - **lavapipe**: `GpuContext::time_frame(frame, MODE_SHADED, 1)`: draw plus full
//!   readback, the upload and three warm-up frames outside the timing. Only one side
//!   runs at a time: `time_frame` waits for the device before it returns.
//!
//! Every figure is the median over the rounds (stages separately), peak memory the
//! largest over the rounds.
//!
//! **Peak heap**: [`CountingAlloc`] wraps the system allocator with a live-byte
//! counter and a high-water mark; the `crosscheck` binary installs it as its
//! `#[global_allocator]`. [`HeapMark::now`] resets the mark to the bytes live before
//! the quadraster frame, [`HeapMark::since`] reads how far above that the frame went
//! (vertex buffers, bins, tile scratch, the resolved image) and how many allocations
//! it made. The scene's meshes are counted apart ([`mesh_bytes`]), since they are
//! loaded once, not per frame, and so is the target, which frames reuse (as
//! `render::render`'s colour view does, and as lavapipe's frame keeps its render
//! target): its bytes are measured when the first frame creates it.
//!
//! **Same work**: the wgpu side draws the shaded mode with pipelines specialised by
//! WGSL overrides (`SHADED_ONLY`, and `GLINTS` off where no material has glints), so
//! lavapipe compiles neither the debug modes' derivatives nor unused glint code (before
//! that, lavapipe took 2.4-3.4x longer on the top-level scenes). Base-colour textures
//! are dropped on both sides (the WGSL has no sampler). The WGSL has Zirr & Kaplanyan
//! 2016 glints; a material with Deliot & Belcour 2023 glints or glints with NDF
//! filtering is drawn [`frame::without_glints`] (the smooth NDF) on the wgpu side, and
//! the row says so. Normal maps are not in the WGSL either.

use std::alloc::{GlobalAlloc, Layout, System};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use quadraster::quad::{FragmentShader, Quad, F4, V4};
use quadraster::raster::{DrawStats, PipelineState};
use quadraster::render::{self, RenderOptions};
use quadraster::resolve::{self, Encoding};
use quadraster::scene::Scene;
use quadraster::shading::glints::GlintMethod;
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::target::{Image, Target};

use crosscheck::frame;
use crosscheck::gpu::{GpuContext, GpuFrame, MODE_SHADED};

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
    let ctx = render::frame_context(scene).map_err(|e| e.to_string())?;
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
            g.method != GlintMethod::ZirrKaplanyan16 || m.specular_aa != SpecularAa::None
        })
    });
    if unported_glints {
        unported.push("glints not in the WGSL: smooth NDF on lavapipe".into());
        let smooth = frame::without_glints(scene);
        let ctx = render::frame_context(&smooth).map_err(|e| e.to_string())?;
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

/// One quadraster frame and where its time went.
pub struct Frame {
    pub image: Image,
    pub stats: DrawStats,
    /// Frame context + target + draws + resolve: the frame.
    pub total: Duration,
    pub resolve: Duration,
}

/// The colour view of `scene` as `render::render` draws it (default options), with
/// object `i` shaded by `shader(i)`: a concrete shader type, as `render::render`'s
/// colour view passes it (`draw_scene_with`), so the tile loop is monomorphized for it
/// and quads are shaded in pairs where the shader can (a boxed `dyn Fn` would do
/// neither, and timed a slower path than the one users run).
/// The frame's target is `target`'s when it has the scene's size (cleared, as
/// `render::render`'s colour view reuses its last target, and as lavapipe's frame
/// keeps its render target), else a new one left there for the next frame.
fn frame_with<S: FragmentShader>(
    ctx: &render::FrameContext<'_>,
    shader: impl Fn(usize) -> S,
    start: Instant,
    target: &mut Option<Target>,
) -> Result<Frame, String> {
    let scene = ctx.scene;
    let bg = scene.background;
    let clear = [bg.x, bg.y, bg.z, 1.0];
    let target = match target {
        Some(t) if (t.width(), t.height()) == (scene.width, scene.height) => {
            t.clear(clear);
            t
        }
        _ => target.insert(Target::new(scene.width, scene.height, clear)),
    };
    let stats = render::draw_scene_with(ctx, target, &PipelineState::default(), None, shader)
        .map_err(|e| e.to_string())?;
    let t = Instant::now();
    let image = target.resolve_color();
    let resolve = t.elapsed();
    Ok(Frame {
        image,
        stats,
        total: start.elapsed(),
        resolve,
    })
}

/// A colour-view frame with the scene's materials.
pub fn standard_frame(scene: &Scene, target: &mut Option<Target>) -> Result<Frame, String> {
    let start = Instant::now();
    let ctx = render::frame_context(scene).map_err(|e| e.to_string())?;
    let ctx = &ctx;
    frame_with(
        ctx,
        |i| ctx.standard_shader(ctx.scene.objects[i].material),
        start,
        target,
    )
}

/// The same draws with a constant fragment shader: rasterization, quads, depth test
/// and writes without shading.
pub fn constant_frame(scene: &Scene, target: &mut Option<Target>) -> Result<Frame, String> {
    let start = Instant::now();
    let ctx = render::frame_context(scene).map_err(|e| e.to_string())?;
    frame_with(
        &ctx,
        |_| |_: &Quad| V4::new(F4::ONE, F4::ONE, F4::ONE, F4::ONE),
        start,
        target,
    )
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
    pub quadraster_ms: f64,
    pub lavapipe_ms: f64,
    /// Why the two sides did not do the same work; `None`: they did.
    pub not_same: Option<String>,
    pub vertex_ms: f64,
    pub setup_ms: f64,
    pub binning_ms: f64,
    pub raster_shade_ms: f64,
    /// `raster_shade_ms` of the constant-shader frame.
    pub raster_only_ms: f64,
    pub resolve_ms: f64,
    pub tonemap_ms: f64,
    pub mesh_bytes: usize,
    /// The render target the frames reuse (colour and depth).
    pub target_bytes: usize,
    pub frame_heap: HeapUse,
    pub stats: DrawStats,
}

impl Row {
    pub fn ratio(&self) -> f64 {
        self.quadraster_ms / self.lavapipe_ms
    }
    /// Raster+shade less the constant shader's: the cost of shading.
    pub fn shading_ms(&self) -> f64 {
        self.raster_shade_ms - self.raster_only_ms
    }
    /// Scene meshes plus the frame's peak heap, in MB (10^6 bytes).
    pub fn peak_mb(&self) -> f64 {
        (self.mesh_bytes + self.target_bytes + self.frame_heap.peak_above) as f64 / 1e6
    }
}

/// A scene the table could not time, and why.
#[derive(Clone, Debug)]
pub enum Outcome {
    Row(Box<Row>),
    Skipped { path: PathBuf, reason: String },
}

/// Benchmark settings.
#[derive(Clone, Copy, Debug)]
pub struct BenchOptions {
    pub width: u32,
    pub height: u32,
    /// Rounds (each times every side once); the median is reported.
    pub rounds: usize,
}

/// Loads `path` at the bench size without textures; `Ok(None)` with the reason when a
/// mesh it names is missing (the scenes that need `../shared`).
pub fn load(path: &Path, width: u32, height: u32) -> Result<Result<Scene, String>, String> {
    match quadraster::scene::load(path) {
        Ok(s) => Ok(Ok(frame::untextured(&frame::resized(
            &s,
            Some(width),
            Some(height),
        )))),
        Err(e)
            if e.parameter.as_deref().is_some_and(|p| p.ends_with(".mesh"))
                && e.message.contains("not found") =>
        {
            Ok(Err(format!(
                "{e} (the scene needs ../shared beside this checkout; dress also needs \
                 `python3 scenes/glints/gen_glint_meshes.py` once)"
            )))
        }
        Err(e) => Err(e.to_string()),
    }
}

/// Times one scene (see the module doc).
pub fn bench_scene(gpu: &GpuContext, path: &Path, opts: &BenchOptions) -> Result<Outcome, String> {
    let scene = match load(path, opts.width, opts.height)? {
        Ok(s) => s,
        Err(reason) => {
            return Ok(Outcome::Skipped {
                path: path.to_path_buf(),
                reason,
            })
        }
    };
    let (gframe, not_same) = wgpu_frame(&scene)?;
    let n = opts.rounds.max(1);

    // Warm-up: the library's own frame, kept to check the replica against.
    let reference = render::render(&scene, &RenderOptions::default())
        .map_err(|e| e.to_string())?
        .data;
    let mut target = None;
    let before = live_bytes();
    constant_frame(&scene, &mut target)?;
    let target_bytes = live_bytes().saturating_sub(before);

    let mut total = Vec::with_capacity(n);
    let mut stages: [Vec<Duration>; 6] = Default::default();
    let mut raster_only = Vec::with_capacity(n);
    let mut lavapipe = Vec::with_capacity(n);
    let mut heap = HeapUse::default();
    let mut stats = DrawStats::default();
    for round in 0..n {
        for k in 0..3 {
            match (round + k) % 3 {
                0 => {
                    let mark = HeapMark::now();
                    let f = standard_frame(&scene, &mut target)?;
                    let used = mark.since();
                    heap.peak_above = heap.peak_above.max(used.peak_above);
                    heap.allocations = heap.allocations.max(used.allocations);
                    if round == 0 && f.image.pixels != reference.pixels {
                        return Err(format!(
                            "{}: the timed frame differs from render::render's",
                            path.display()
                        ));
                    }
                    let t = Instant::now();
                    let rgb = resolve::to_rgb8(&f.image, Encoding::Radiance { exposure: 1.0 });
                    stages[5].push(t.elapsed());
                    std::hint::black_box(rgb);
                    total.push(f.total);
                    let s = f.stats;
                    stages[0].push(s.time_vertex);
                    stages[1].push(s.time_setup);
                    stages[2].push(s.time_binning);
                    stages[3].push(s.time_raster_shade);
                    stages[4].push(f.resolve);
                    stats = s;
                }
                1 => raster_only.push(constant_frame(&scene, &mut target)?.stats.time_raster_shade),
                _ => lavapipe.push(
                    gpu.time_frame(&gframe, MODE_SHADED, 1)
                        .map_err(|e| e.to_string())?,
                ),
            }
        }
    }
    let (_, name) = view_of(path);
    Ok(Outcome::Row(Box::new(Row {
        path: path.to_path_buf(),
        name,
        view: view_of(path).0,
        triangles: triangle_count(&scene),
        width: opts.width,
        height: opts.height,
        rounds: n,
        quadraster_ms: median_ms(&total),
        lavapipe_ms: median_ms(&lavapipe),
        not_same,
        vertex_ms: median_ms(&stages[0]),
        setup_ms: median_ms(&stages[1]),
        binning_ms: median_ms(&stages[2]),
        raster_shade_ms: median_ms(&stages[3]),
        raster_only_ms: median_ms(&raster_only),
        resolve_ms: median_ms(&stages[4]),
        tonemap_ms: median_ms(&stages[5]),
        mesh_bytes: mesh_bytes(&scene),
        target_bytes,
        frame_heap: heap,
        stats,
    })))
}

/// CSV of the rows (skipped scenes are absent), one header line.
pub fn csv(rows: &[Row]) -> String {
    let mut out = String::from(
        "scene,view,file,triangles,width,height,rounds,quadraster_ms,lavapipe_ms,ratio,\
         same_work,vertex_ms,setup_ms,binning_ms,raster_shade_ms,raster_only_ms,shading_ms,\
         resolve_ms,tonemap_ms,mesh_mb,frame_peak_mb,peak_mb,frame_allocations,\
         triangles_setup,bin_entries,quads_shaded,live_lanes,helper_lanes,quads_depth_culled\n",
    );
    for r in rows {
        let q = r.stats.quads;
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{:.3},{:.3},{:.4},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},\
             {:.3},{:.3},{:.3},{:.3},{},{},{},{},{},{},{}",
            r.name,
            r.view,
            r.path.display(),
            r.triangles,
            r.width,
            r.height,
            r.rounds,
            r.quadraster_ms,
            r.lavapipe_ms,
            r.ratio(),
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
            r.resolve_ms,
            r.tonemap_ms,
            r.mesh_bytes as f64 / 1e6,
            r.frame_heap.peak_above as f64 / 1e6,
            r.peak_mb(),
            r.frame_heap.allocations,
            r.stats.triangles_setup,
            r.stats.bin_entries,
            q.quads_shaded,
            q.live_lanes,
            q.helper_lanes,
            q.quads_depth_culled,
        );
    }
    out
}

/// The markdown tables: the talk's (one line per scene, both views) and the stage
/// breakdown (one line per scene view).
pub fn markdown(outcomes: &[Outcome], header: &str) -> String {
    let rows: Vec<&Row> = outcomes
        .iter()
        .filter_map(|o| match o {
            Outcome::Row(r) => Some(&**r),
            _ => None,
        })
        .collect();
    let mut out = String::new();
    let _ = writeln!(out, "{header}\n");
    out.push_str(
        "| scene | polygons | isotropic ms | grazing ms | lavapipe ms (iso / grazing) | \
         ratio (iso / grazing) | peak MB (iso / grazing) | same work |\n\
         |---|---:|---:|---:|---:|---:|---:|---|\n",
    );
    let mut names: Vec<&str> = Vec::new();
    for r in &rows {
        if !names.contains(&r.name.as_str()) {
            names.push(&r.name);
        }
    }
    for name in names {
        let iso = rows
            .iter()
            .find(|r| r.name == name && r.view == "isotropic");
        let gr = rows.iter().find(|r| r.name == name && r.view == "grazing");
        let tris = iso.or(gr).map_or(0, |r| r.triangles);
        let cell = |f: &dyn Fn(&Row) -> String| {
            [iso, gr]
                .map(|r| r.map_or("-".to_string(), |r| f(r)))
                .join(" / ")
        };
        let one =
            |r: Option<&&Row>| r.map_or("-".to_string(), |r| format!("{:.1}", r.quadraster_ms));
        let same = [iso, gr]
            .iter()
            .flatten()
            .filter_map(|r| r.not_same.clone())
            .next()
            .map_or("yes".to_string(), |w| format!("no: {w}"));
        let _ = writeln!(
            out,
            "| {name} | {tris} | {} | {} | {} | {} | {} | {same} |",
            one(iso),
            one(gr),
            cell(&|r| format!("{:.1}", r.lavapipe_ms)),
            cell(&|r| format!("{:.2}", r.ratio())),
            cell(&|r| format!("{:.0}", r.peak_mb())),
        );
    }
    for o in outcomes {
        if let Outcome::Skipped { path, reason } = o {
            let _ = writeln!(out, "\nskipped {}: {reason}", path.display());
        }
    }
    out.push_str(
        "\nStage breakdown of quadraster's frame (ms, medians; shading = raster+shade less \
         the same draws with a constant shader):\n\n\
         | scene | view | vertex | setup | binning | raster only | shading | resolve | frame | \
         tone map | setup tris | bin entries | quads | helper lanes | frame heap MB | allocations |\n\
         |---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in &rows {
        let q = r.stats.quads;
        let lanes = q.live_lanes + q.helper_lanes;
        let _ = writeln!(
            out,
            "| {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {} | {} | \
             {} | {:.0}% | {:.0} | {} |",
            r.name,
            r.view,
            r.vertex_ms,
            r.setup_ms,
            r.binning_ms,
            r.raster_only_ms,
            r.shading_ms(),
            r.resolve_ms,
            r.quadraster_ms,
            r.tonemap_ms,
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

/// Writes `text` to `path` through a temporary name in the same folder.
pub fn write_atomically(path: &Path, text: &str) -> Result<(), String> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(name: &str) -> Scene {
        let p = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../scenes")
            .join(name);
        load(&p, 96, 64).unwrap().unwrap()
    }

    #[test]
    fn replica_frame_is_render_bit_for_bit() {
        for name in [
            "perf/fullscreen_grazing.toml",
            "perf/snow.toml",
            "default.toml",
        ] {
            let s = scene(name);
            let r = render::render(&s, &RenderOptions::default()).unwrap();
            let mut target = None;
            let f = standard_frame(&s, &mut target).unwrap();
            assert!(f.image.pixels == r.data.pixels, "{name}");
            assert_eq!(f.stats.quads, r.stats.quads, "{name}");
            // The constant shader covers the same quads.
            let c = constant_frame(&s, &mut target).unwrap();
            assert_eq!(c.stats.quads.quads_shaded, f.stats.quads.quads_shaded);
            // A reused target gives the same frame.
            let again = standard_frame(&s, &mut target).unwrap();
            assert!(again.image.pixels == r.data.pixels, "{name}: reused target");
        }
    }

    #[test]
    fn missing_mesh_is_skipped_with_the_reason() {
        let dir = std::env::temp_dir().join(format!("perf-missing-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("s.toml");
        std::fs::write(&p, "[[objects]]\nmesh = \"nowhere/x.obj\"\n").unwrap();
        let why = load(&p, 8, 8).unwrap().unwrap_err();
        assert!(why.contains("x.obj") && why.contains("../shared"), "{why}");
        // Other errors stay errors.
        std::fs::write(&p, "widht = 3\n").unwrap();
        assert!(load(&p, 8, 8).is_err());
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
    fn perf_scene_headers_state_their_triangle_counts() {
        // The scenes that need ../shared are checked where it is present; the others
        // always.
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
            match load(&p, 64, 36).unwrap() {
                Ok(s) => {
                    assert_eq!(triangle_count(&s), stated, "{}", p.display());
                    checked += 1;
                }
                Err(why) => assert!(why.contains("../shared"), "{why}"),
            }
        }
        assert!(checked >= 6, "{checked}");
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

    #[test]
    fn csv_has_one_line_per_row_and_fixed_columns() {
        let s = scene("perf/fullscreen.toml");
        let f = standard_frame(&s, &mut None).unwrap();
        let row = Row {
            path: "x.toml".into(),
            name: "x".into(),
            view: "isotropic",
            triangles: 2,
            width: 96,
            height: 64,
            rounds: 1,
            quadraster_ms: 2.0,
            lavapipe_ms: 4.0,
            not_same: Some("a, b".into()),
            vertex_ms: 0.0,
            setup_ms: 0.0,
            binning_ms: 0.0,
            raster_shade_ms: 1.5,
            raster_only_ms: 0.5,
            resolve_ms: 0.0,
            tonemap_ms: 0.0,
            mesh_bytes: mesh_bytes(&s),
            target_bytes: 0,
            frame_heap: HeapUse::default(),
            stats: f.stats,
        };
        assert_eq!(row.ratio(), 0.5);
        assert_eq!(row.shading_ms(), 1.0);
        let text = csv(&[row.clone(), row]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        let cols = |l: &str| {
            // Quoted fields hold commas.
            let mut n = 1;
            let mut quoted = false;
            for c in l.chars() {
                match c {
                    '"' => quoted = !quoted,
                    ',' if !quoted => n += 1,
                    _ => {}
                }
            }
            n
        };
        assert_eq!(cols(lines[0]), cols(lines[1]));
        // A plane of 4 vertices: 4 * (12 + 12 + 8) + 6 * 4 bytes.
        assert_eq!(mesh_bytes(&s), 4 * 32 + 24);
    }
}
