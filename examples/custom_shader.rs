//! Writing your own fragment shader against the quad API.
//!
//! ```text
//! cargo run --release --example custom_shader [OUTPUT.png]
//! ```
//!
//! quadraster runs fragment shaders the way a GPU does: on a 2x2 quad of pixels at a
//! time, every value an [`F4`] with one lane per pixel. That is what makes screen-space
//! derivatives (`ddx`, `ddy`, `fwidth`) available to any shader you write, so here we
//! use them for their classic job: a procedural checkerboard whose edges stay
//! antialiased at every distance, with no texture and no supersampling.
//!
//! The geometry comes from `scenes/spheres.toml` (its meshes, transforms and camera),
//! drawn with the library's [`ObjectVertexShader`] and our own shader via
//! [`raster::draw`], then written to PNG with [`resolve::save`].

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

use glam::Vec3;
use quadraster::quad::{Derivatives, FragmentShader, Quad, F4, V2, V3, V4};
use quadraster::raster::{self, DrawOptions, DrawStats, PipelineState};
use quadraster::render::ObjectVertexShader;
use quadraster::resolve::{self, Encoding};
use quadraster::scene;
use quadraster::shading::standard::varyings;
use quadraster::target::Target;

/// GLSL's `smoothstep(e0, e1, x)`, lane by lane.
fn smoothstep(e0: F4, e1: F4, x: F4) -> F4 {
    let t = ((x - e0) / (e1 - e0)).saturate();
    t * t * (3.0 - 2.0 * t)
}

/// Signed distance (in cell units) from `p` to the nearest cell edge: a triangle wave
/// that is zero on every integer, +0.5 in the middle of even cells, -0.5 in odd ones.
fn cell_distance(p: F4) -> F4 {
    (((p - 0.5) * 0.5).fract() - 0.5).abs() * 2.0 - 0.5
}

/// Counters a shader may keep. Shaders are shared by all worker threads (the trait
/// requires `Sync`), so anything they write must be atomic.
#[derive(Default)]
struct Counters {
    live_lanes: AtomicU64,
    helper_lanes: AtomicU64,
}

/// A lit checkerboard in uv space.
struct Checker<'a> {
    /// Checker cells per unit of uv.
    cells: f32,
    /// Unit direction towards the light.
    to_light: Vec3,
    counters: &'a Counters,
}

impl FragmentShader for Checker<'_> {
    fn shade(&self, q: &Quad) -> V4 {
        // Helper lanes: pixels of the quad that the triangle does not cover (or that
        // failed the depth test). They run anyway, extrapolating the varyings past the
        // triangle's edge, so that the covered lanes get derivatives; their colour is
        // discarded. A shader with side effects must skip them, as GPUs do for
        // storage writes from helper invocations.
        let helpers = q.helper_mask();
        self.counters
            .helper_lanes
            .fetch_add(helpers.count() as u64, Relaxed);
        self.counters
            .live_lanes
            .fetch_add((!helpers).count() as u64, Relaxed);

        // The standard varyings written by ObjectVertexShader: position, normal, uv.
        let uv = q.varying2(varyings::UV);
        let p = V2::new(uv.x * self.cells, uv.y * self.cells);

        // fwidth(p) = |ddx p| + |ddy p|: how many cells one pixel spans, per axis.
        // Floored so that smoothstep never divides by zero.
        let w = p.fwidth().map(|c| c.max(F4::splat(1e-6)));

        // One antialiased square wave per axis: smoothstep across a one-pixel band
        // centred on each edge, instead of a hard step that would alias.
        let sx = smoothstep(-0.5 * w.x, 0.5 * w.x, cell_distance(p.x));
        let sy = smoothstep(-0.5 * w.y, 0.5 * w.y, cell_distance(p.y));
        // XNOR of the two waves: 1 where both agree, 0 where they differ.
        let mut checker = sx * sy + (1.0 - sx) * (1.0 - sy);
        // Where a pixel spans more than about half a cell no filter width can save
        // the pattern: fade to its average, grey, instead of showing moire.
        let fade = (w.x.max(w.y) * 2.0 - 0.5).saturate();
        checker = checker + (0.5 - checker) * fade;

        let albedo = V3::splat(Vec3::new(0.9, 0.85, 0.7)) * (0.15 + 0.85 * checker);
        // A little diffuse lighting, so the spheres read as spheres.
        let n = q.varying3(varyings::NORMAL).normalize_or_zero();
        let light = n.dot(V3::splat(self.to_light)).max(F4::ZERO) * 0.85 + 0.15;
        (albedo * light).extend(F4::ONE)
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let output = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target/example-output/custom_shader.png"));

    let mut scene = scene::load(&root.join("scenes/spheres.toml"))?;
    (scene.width, scene.height) = (960, 720);
    let view_proj = scene.camera.view_proj(scene.aspect());

    let bg = scene.background;
    let mut target = Target::new(scene.width, scene.height, [bg.x, bg.y, bg.z, 1.0]);
    let counters = Counters::default();
    let mut stats = DrawStats::default();
    for obj in &scene.objects {
        // Spheres have uv in [0, 1] around and up; the 8x8 floor likewise over its side.
        let is_floor = obj.mesh.triangle_count() <= 2;
        let shader = Checker {
            cells: if is_floor { 16.0 } else { 8.0 },
            to_light: Vec3::new(0.4, 1.0, 0.6).normalize(),
            counters: &counters,
        };
        let vs = ObjectVertexShader::new(&obj.mesh, obj.transform, view_proj);
        stats += raster::draw(
            &mut target,
            &PipelineState::default(),
            &vs,
            obj.mesh.positions.len() as u32,
            &obj.mesh.indices,
            &shader,
            DrawOptions::default(),
        )?;
    }

    if let Some(dir) = output.parent() {
        std::fs::create_dir_all(dir)?;
    }
    resolve::save(
        &target.resolve_color(),
        &output,
        Encoding::Radiance { exposure: 1.0 },
    )?;

    // The shader's own count of helper lanes is the rasterizer's.
    let helpers = counters.helper_lanes.load(Relaxed);
    let live = counters.live_lanes.load(Relaxed);
    assert_eq!(helpers, stats.quads.helper_lanes);
    assert_eq!(live, stats.quads.live_lanes);
    println!(
        "{} quads shaded: {live} live lanes, {helpers} helper lanes ({:.1}% of invocations)",
        stats.quads.quads_shaded,
        100.0 * helpers as f64 / (live + helpers).max(1) as f64
    );
    println!("wrote {}", output.display());
    Ok(())
}
