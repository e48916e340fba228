//! The glint kernels alone, on the quads of the glint table's scenes.
//!
//! ```text
//! cargo bench --bench glints -- --warm-up-time 1 --measurement-time 3
//! cargo bench --bench glints -- fullscreen/zk16      # one kernel on one scene
//! # instruction counts (noise-free), one pass of one kernel over one scene's quads:
//! GLINT_BENCH_ONCE=fullscreen/zk16 valgrind --tool=callgrind --collect-atstart=no \
//!     --toggle-collect='*run_once*' target/release/deps/glints-HASH
//! ```
//!
//! Each scene of `scenes/glints/` that needs only this repository (fullscreen,
//! snow_terrain, car_grooves and their grazing views) is drawn once at 1920x1080 with
//! a probe shader that records the [`GlintInput`] of every glint quad (the footprint
//! and half vector of the first light, as `StandardShader::glint_probe` builds them);
//! one quad in [`KEEP_ONE_IN`] is kept, picked by screen position so the sample is the
//! same on every run, and sorted so the order does not depend on threads. The bench
//! then times `GlintNdf::evaluate` of each method over those quads (criterion's
//! "elem/s" are quads/s), single-threaded: only the kernels, no rasterization.

use std::path::Path;
use std::sync::Mutex;
use std::time::Duration;

use criterion::{criterion_group, Criterion, SamplingMode, Throughput};
use quadraster::quad::{Quad, V4};
use quadraster::raster::{DrawOptions, PipelineState};
use quadraster::render::{self, ObjectShader};
use quadraster::scene;
use quadraster::shading::glints::{GlintInput, GlintMethod, GlintParams};
use quadraster::target::Target;

/// Keep one quad in this many (by position), so an iteration takes tens of ms.
const KEEP_ONE_IN: u32 = 32;

const SCENES: [&str; 6] = [
    "fullscreen",
    "fullscreen_grazing",
    "snow_terrain",
    "snow_terrain_grazing",
    "car_grooves",
    "car_grooves_grazing",
];

/// The sampled glint quads of a scene at 1920x1080, with their material's parameters.
fn capture(stem: &str) -> Vec<(GlintParams, GlintInput)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/glints/{stem}.toml"));
    let mut s = scene::load(&path).unwrap_or_else(|e| panic!("{stem}: {e}"));
    s.width = 1920;
    s.height = 1080;
    let ctx = render::PreparedScene::new(&s).expect("bench scene context");
    let found = Mutex::new(Vec::new());
    let shader = |i: usize| -> ObjectShader<'_> {
        let material = s.objects[i].material;
        let sh = ctx.standard_shader(material);
        let params = s.materials[material].glints.map(|g| g.params);
        let found = &found;
        Box::new(move |q: &Quad| {
            let keep = (q.x / 2 + 7 * (q.y / 2)) % KEEP_ONE_IN == 0;
            if let (true, Some(p)) = (keep, params) {
                if let Some((input, _)) = sh.glint_probe(q) {
                    let key = (i, q.primitive_id, q.y, q.x);
                    found.lock().unwrap().push((key, p, input));
                }
            }
            V4::default()
        })
    };
    let mut target = Target::new(s.width, s.height, [0.0; 4]);
    render::draw_scene(
        &ctx,
        &mut target,
        &PipelineState::default(),
        shader,
        DrawOptions::default(),
    )
    .expect("bench scene draws");
    let mut v = found.into_inner().unwrap();
    v.sort_by_key(|x| x.0);
    v.into_iter().map(|(_, p, i)| (p, i)).collect()
}

/// Every quad once through the kernel, with an FNV-1a hash of the output bits: the
/// unit of `GLINT_BENCH_ONCE` (not inlined, so callgrind can count it alone).
#[inline(never)]
fn run_once(method: GlintMethod, quads: &[(GlintParams, GlintInput)]) -> u64 {
    let ndf = method.ndf();
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for (p, input) in quads {
        let o = ndf.evaluate(p, std::hint::black_box(input));
        for l in 0..4 {
            for w in [o.d.0[l].to_bits(), o.cells[l], o.level.0[l].to_bits()] {
                h = (h ^ w as u64).wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    }
    h
}

const METHODS: [(&str, GlintMethod); 2] = [
    ("zk16", GlintMethod::ZirrKaplanyan16),
    ("db23", GlintMethod::DeliotBelcour23),
];

/// `GLINT_BENCH_ONCE=scene/method`: one pass of `run_once`, for instruction counts.
fn once(which: &str) {
    let (stem, name) = which
        .split_once('/')
        .expect("GLINT_BENCH_ONCE=scene/method");
    let method = METHODS
        .iter()
        .find(|m| m.0 == name)
        .expect("method zk16 or db23")
        .1;
    let quads = capture(stem);
    let h = run_once(method, &quads);
    println!("{stem}/{name}: {} quads, output hash {h:016x}", quads.len());
}

fn bench_glints(c: &mut Criterion) {
    for stem in SCENES {
        let quads = capture(stem);
        println!("scene {stem}: {} glint quads sampled", quads.len());
        let mut g = c.benchmark_group(stem);
        g.sample_size(10)
            .warm_up_time(Duration::from_secs(1))
            .measurement_time(Duration::from_secs(3))
            .sampling_mode(SamplingMode::Flat)
            .throughput(Throughput::Elements(quads.len() as u64));
        for (name, method) in METHODS {
            g.bench_function(name, |b| b.iter(|| run_once(method, &quads)));
        }
        g.finish();
    }
}

criterion_group!(benches, bench_glints);

fn main() {
    if let Ok(which) = std::env::var("GLINT_BENCH_ONCE") {
        once(&which);
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
