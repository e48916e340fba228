//! Times the Deliot & Belcour 2023 glint NDF: 1e6 quad evaluations (4 lanes each) over
//! varied footprints, half vectors and uv, single-threaded.
//!
//! `cargo run --release --example glints_db23_timing`

use quadraster::quad::{F4, V2, V3};
use quadraster::shading::glints::deliot_belcour23::DeliotBelcour23;
use quadraster::shading::glints::random::{pcg, unit};
use quadraster::shading::glints::{GlintInput, GlintNdf, GlintParams};
use std::hint::black_box;
use std::time::Instant;

fn main() {
    let params = GlintParams {
        density: 1e7,
        micro_roughness: 0.02,
        roughness: 0.3,
        anisotropic_roughness: None,
        search_cone: 0.05,
        size_variation: 1.0,
        dynamic_range: 1e4,
        seed: 7,
    };
    // 1024 prepared quads, cycled, so input generation is not timed.
    let r = |i: u32, s: u32| unit(pcg(i.wrapping_mul(0x9E37_79B9) ^ pcg(s)));
    let inputs: Vec<GlintInput> = (0..1024u32)
        .map(|q| {
            let lane = |s: u32| F4(std::array::from_fn(|k| r(4 * q + k as u32, s)));
            let size = lane(1).map(|t| (-12.0 + 8.0 * t).exp2());
            let aniso = lane(2).map(|t| 1.0 + 20.0 * t);
            let angle = lane(3) * std::f32::consts::PI;
            let (s, c) = (angle.sin(), angle.cos());
            let theta = lane(4) * 0.6;
            let phi = lane(5) * std::f32::consts::TAU;
            let (st, ct) = (theta.sin(), theta.cos());
            GlintInput {
                uv: V2::new(lane(6) * 10.0, lane(7) * 10.0),
                duv_dx: V2::new(size * aniso * c, size * aniso * s),
                duv_dy: V2::new(-size * s, size * c),
                h: V3::new(st * phi.cos(), st * phi.sin(), ct),
                l_dot_h: None,
            }
        })
        .collect();
    let n = 1_000_000usize;
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let mut sink = 0.0f32;
        let t0 = Instant::now();
        for i in 0..n {
            let out = DeliotBelcour23.evaluate(black_box(&params), black_box(&inputs[i & 1023]));
            sink += out.d.0[0] + out.d.0[3];
        }
        let dt = t0.elapsed().as_secs_f64();
        black_box(sink);
        best = best.min(dt);
        println!(
            "{n} quad evaluations in {:.3} s: {:.1} ns per quad, {:.1} ns per lane",
            dt,
            dt * 1e9 / n as f64,
            dt * 1e9 / (4 * n) as f64
        );
    }
    println!("best: {:.1} ns per lane", best * 1e9 / (4 * n) as f64);
}
