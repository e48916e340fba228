//! Per-stage benchmarks of the pipeline at 1920x1080.
//!
//! ```text
//! cargo bench --bench pipeline              # all scenes, all stages
//! cargo bench --bench pipeline -- teapot    # one scene (criterion's name filter)
//! ```
//!
//! Scenes: `scenes/default.toml` (size overridden to 1920x1080), `scenes/teapot.toml`
//! (likewise) and the Sponza atrium of the talk's table, `scenes/perf/sponza.toml`
//! (its mesh is `scenes/meshes/sponza.obj.gz`).
//!
//! Stages, per scene (every object of the scene, in draw order):
//!
//! * `vertex`: `raster::run_vertex_stage` with `render::ObjectVertexShader`;
//! * `setup`: `raster::clip_and_setup` (frustum rejection, clipping where needed and
//!   setup), as `raster::draw` runs it, on copies of the vertex buffers made outside
//!   the timing (clipping appends to them); `benches/setup.rs` times it on larger
//!   scenes;
//! * `binning`: `raster::bin_triangles` on the set-up triangles;
//! * `raster_trivial`: a full draw with a constant-colour shader: vertex + setup +
//!   binning + rasterization + the cheapest possible shading;
//! * `shade_standard`: a full draw with the standard material shader
//!   (`PreparedScene::standard_shader`); shading cost = this minus `raster_trivial`;
//! * `frame_rgba8`, `frame_float`: a kept `render::Renderer`'s `render_srgb8_into` and
//!   `render_into`, the frame calls a host makes (what `crosscheck bench` times);
//! * `frame_one_shot`: `render::render`, which prepares the scene and allocates its
//!   target on every call.
//!
//! The SIMD level is `quadraster::simd::SimdLevel::preferred()` (AVX2 where the CPU
//! has it); `QUADRASTER_SIMD=portable|avx2|avx512`
//! picks another (see `quadraster::simd`), so levels can be compared.
//!
//! Geometry stages report triangles/s; the two draws and the frame report shaded
//! quads/s (criterion's "elem/s"), and the quad count is printed once per scene.

use std::path::{Path, PathBuf};
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, SamplingMode, Throughput};
use glam::Vec4;
use quadraster::quad::{FragmentShader, Quad, V4};
use quadraster::raster::bin_triangles;
use quadraster::raster::run_vertex_stage;
use quadraster::raster::{
    self, CullMode, DrawOptions, DrawStats, PipelineState, SetupTriangle, VertexBuffer,
};
use quadraster::render::{
    self, ObjectVertexShader, PixelLayout, PreparedScene, RenderOptions, Renderer,
};
use quadraster::scene::{self, Scene};
use quadraster::target::{Image, Target};

const WIDTH: u32 = 1920;
const HEIGHT: u32 = 1080;

fn manifest_path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// The benchmark scenes, resized to 1920x1080; a missing file stops the bench with
/// its name.
fn scenes() -> Vec<(&'static str, Scene)> {
    let mut out = Vec::new();
    for (name, rel) in [
        ("default", "scenes/default.toml"),
        ("teapot", "scenes/teapot.toml"),
        ("sponza", "scenes/perf/sponza.toml"),
    ] {
        let path = manifest_path(rel);
        match scene::load(&path) {
            Ok(mut s) => {
                // The camera is kept; only the aspect ratio follows the new size.
                s.width = WIDTH;
                s.height = HEIGHT;
                out.push((name, s));
            }
            Err(e) => panic!("benchmark scene {}: {e}", path.display()),
        }
    }
    out
}

/// Vertex stage of every object.
fn vertex_stage(ctx: &PreparedScene<'_>) -> Vec<VertexBuffer> {
    ctx.scene
        .objects
        .iter()
        .map(|o| {
            let vs = ObjectVertexShader::new(&o.mesh, o.transform, ctx.view_proj);
            run_vertex_stage(&vs, o.mesh.positions.len() as u32)
        })
        .collect()
}

/// Frustum rejection, clipping and setup of one draw, through the pipeline's own
/// entry point (on a copy of the vertex buffer, which clipping appends to).
fn clip_and_setup(vb: &VertexBuffer, indices: &[u32], cull: CullMode) -> Vec<SetupTriangle> {
    let mut vb = vb.clone();
    raster::clip_and_setup(WIDTH, HEIGHT, cull, &mut vb, indices)
}

/// Draws every object of the scene with `shader(object)` into a fresh target. The
/// shader's concrete type reaches the per-tile loop, as in `render::render`.
fn draw_all<S: FragmentShader>(
    ctx: &PreparedScene<'_>,
    target: &mut Target,
    shader: impl Fn(usize) -> S,
) -> DrawStats {
    render::draw_scene(
        ctx,
        target,
        &PipelineState::default(),
        shader,
        DrawOptions::default(),
    )
    .expect("benchmark scenes are valid")
}

fn trivial(_: usize) -> impl FragmentShader {
    |_: &Quad| V4::splat(Vec4::new(0.8, 0.5, 0.2, 1.0))
}

fn fresh_target(s: &Scene) -> Target {
    let bg = s.background;
    Target::new(s.width, s.height, [bg.x, bg.y, bg.z, 1.0])
}

fn bench_pipeline(c: &mut Criterion) {
    for (name, scene) in scenes() {
        let ctx = render::PreparedScene::new(&scene).expect("benchmark scene context");
        let standard = |i: usize| ctx.standard_shader(scene.objects[i].material);
        let triangles: u64 = scene
            .objects
            .iter()
            .map(|o| o.mesh.triangle_count() as u64)
            .sum();

        // Inputs of the later geometry stages, and the counts to report.
        let vertices = vertex_stage(&ctx);
        let setup: Vec<Vec<SetupTriangle>> = vertices
            .iter()
            .zip(&scene.objects)
            .map(|(vb, o)| clip_and_setup(vb, &o.mesh.indices, CullMode::None))
            .collect();
        let stats = draw_all(&ctx, &mut fresh_target(&scene), standard);
        let set_up: u64 = setup.iter().map(|t| t.len() as u64).sum();
        if set_up != stats.triangles_setup {
            // raster::draw and raster::clip_and_setup disagree.
            eprintln!(
                "warning: {name}: the bench set up {set_up} triangles, raster::draw {}; \
                 raster::draw's setup has drifted from raster::clip_and_setup",
                stats.triangles_setup
            );
        }
        let quads = stats.quads.quads_shaded;
        println!(
            "scene {name}: {WIDTH}x{HEIGHT}, {} objects, {triangles} triangles in, {set_up} set up, \
             {} bin entries; {quads} quads shaded ({} live lanes, {} helper lanes, {} quads depth-culled)",
            scene.objects.len(),
            stats.bin_entries,
            stats.quads.live_lanes,
            stats.quads.helper_lanes,
            stats.quads.quads_depth_culled,
        );

        let mut g = c.benchmark_group(name);
        g.sample_size(10)
            .warm_up_time(Duration::from_secs(1))
            .measurement_time(Duration::from_secs(3));

        g.throughput(Throughput::Elements(triangles));
        g.bench_function("vertex", |b| b.iter(|| vertex_stage(&ctx)));
        g.bench_function("setup", |b| {
            b.iter_batched(
                || vertices.clone(),
                |mut vbs| {
                    let tris: Vec<_> = vbs
                        .iter_mut()
                        .zip(&scene.objects)
                        .map(|(vb, o)| {
                            raster::clip_and_setup(
                                WIDTH,
                                HEIGHT,
                                CullMode::None,
                                vb,
                                &o.mesh.indices,
                            )
                        })
                        .collect();
                    (vbs, tris)
                },
                BatchSize::PerIteration,
            )
        });
        g.bench_function("binning", |b| {
            b.iter(|| {
                setup
                    .iter()
                    .map(|t| bin_triangles(t, WIDTH, HEIGHT))
                    .collect::<Vec<_>>()
            })
        });

        // Whole draws take tens to hundreds of milliseconds: flat sampling keeps them
        // to about ten iterations instead of criterion's linear ramp of 55.
        g.sampling_mode(SamplingMode::Flat);
        g.throughput(Throughput::Elements(quads));
        g.bench_function("raster_trivial", |b| {
            b.iter_batched(
                || fresh_target(&scene),
                |mut t| {
                    draw_all(&ctx, &mut t, trivial);
                    t
                },
                BatchSize::PerIteration,
            )
        });
        g.bench_function("shade_standard", |b| {
            b.iter_batched(
                || fresh_target(&scene),
                |mut t| {
                    draw_all(&ctx, &mut t, standard);
                    t
                },
                BatchSize::PerIteration,
            )
        });
        // What hosts call: a kept Renderer's 8-bit and float frames, and the one-shot
        // render::render (prepares the scene and allocates its target every call).
        let mut renderer = Renderer::new(&scene).expect("renderer");
        let mut rgba = vec![0u8; (WIDTH * HEIGHT * 4) as usize];
        let mut image = Image::new(1, 1, [0.0; 4]);
        let o = RenderOptions::default();
        g.bench_function("frame_rgba8", |b| {
            b.iter(|| {
                renderer
                    .render_srgb8_into(&o, PixelLayout::Rgba8, &mut rgba)
                    .expect("frame")
            })
        });
        g.bench_function("frame_float", |b| {
            b.iter(|| renderer.render_into(&o, &mut image).expect("frame"))
        });
        g.bench_function("frame_one_shot", |b| {
            b.iter(|| render::render(&scene, &o).expect("render"))
        });
        g.finish();
    }
}

criterion_group!(benches, bench_pipeline);
criterion_main!(benches);
