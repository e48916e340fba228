//! Clip + setup alone (`raster::clip_and_setup`, what `DrawStats::time_setup` times),
//! on the two scenes where it costs most, at 1920x1080.
//!
//! ```text
//! cargo bench --bench setup -- --warm-up-time 1 --measurement-time 3
//! cargo bench --bench setup -- grid_1m     # one scene (criterion's name filter)
//! ```
//!
//! * `grid_1m`: the 1M-triangle point of `lab/examples/cost_curves.rs` (a 724 x 724
//!   segment plane, 1,048,352 triangles of about 0.6 pixels, nothing clipped);
//! * `car_grooves`: `scenes/perf/car_grooves.toml` (570k triangles in 18 draws, the
//!   committed wheel mesh), every object set up in draw order.
//!
//! The vertex stage runs once, outside the timing; each iteration sets up a fresh
//! copy of the vertex buffers (clipping appends to them), made outside the timing
//! too. Throughput is input triangles a second.

use std::path::Path;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use quadraster::raster::run_vertex_stage;
use quadraster::raster::{self, CullMode, VertexBuffer};
use quadraster::render::{self, ObjectVertexShader};
use quadraster::scene::{self, Scene};

const GRID: &str = r#"
width = 1920
height = 1080
[camera]
eye = [0.3, 3.0, 0.8]
target = [0.0, 0.0, 0.0]
fov_y_degrees = 50
near = 0.1
far = 20
[[materials]]
name = "standard"
[[objects]]
shape = "plane"
size = 2.0
segments = 724
material = "standard"
"#;

fn scenes() -> Vec<(&'static str, Scene)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let grid = Scene::from_toml_str(GRID, &root.join("scenes/perf/grid.toml"))
        .expect("the grid scene is valid");
    let car = scene::load(&root.join("scenes/perf/car_grooves.toml"))
        .expect("scenes/perf/car_grooves.toml loads");
    vec![("grid_1m", grid), ("car_grooves", car)]
}

fn bench_setup(c: &mut Criterion) {
    for (name, scene) in scenes() {
        let ctx = render::PreparedScene::new(&scene).expect("scene context");
        let vertices: Vec<VertexBuffer> = scene
            .objects
            .iter()
            .map(|o| {
                let vs = ObjectVertexShader::new(&o.mesh, o.transform, ctx.view_proj);
                run_vertex_stage(&vs, o.mesh.positions.len() as u32)
            })
            .collect();
        let triangles: u64 = scene
            .objects
            .iter()
            .map(|o| o.mesh.triangle_count() as u64)
            .sum();
        let mut g = c.benchmark_group("setup");
        g.sample_size(10)
            .warm_up_time(Duration::from_secs(1))
            .measurement_time(Duration::from_secs(3))
            .throughput(Throughput::Elements(triangles));
        g.bench_function(name, |b| {
            b.iter_batched(
                || vertices.clone(),
                |mut vbs| {
                    let tris: Vec<_> = vbs
                        .iter_mut()
                        .zip(&scene.objects)
                        .map(|(vb, o)| {
                            raster::clip_and_setup(
                                scene.width,
                                scene.height,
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
        g.finish();
    }
}

criterion_group!(benches, bench_setup);
criterion_main!(benches);
