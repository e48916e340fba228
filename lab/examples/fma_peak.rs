//! This machine's peak FP32 throughput, two ways: an FMA loop on every core
//! (`quadraster_lab::peak::measure_fma_peak`) and the nominal cores x FMA units x
//! lanes x 2 x `cpu MHz`; and the GTX 980's, for the glint table's scaling.
//!
//! ```text
//! cargo run --release -p quadraster-lab --example fma_peak [-- --seconds S --repeats N]
//! ```

use quadraster_lab::peak::{self, GTX_980};
use quadraster_lab::study::load_average;

fn main() {
    let mut seconds = 0.5;
    let mut repeats = 5;
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        let v = it.next();
        let parsed = v.as_deref().and_then(|v| v.parse::<f64>().ok());
        match (k.as_str(), parsed) {
            ("--seconds", Some(s)) if s > 0.0 => seconds = s,
            ("--repeats", Some(n)) if n >= 1.0 => repeats = n as usize,
            _ => {
                eprintln!(
                    "usage: fma_peak [--seconds S (> 0)] [--repeats N (>= 1)]; got {k} {v:?}"
                );
                std::process::exit(2);
            }
        }
    }
    let load = load_average().map_or_else(|| "?".into(), |l| format!("{l:.1}"));
    println!(
        "CPU: {}, load average {load}",
        peak::cpu_model().unwrap_or_else(|| "?".into())
    );
    let m = peak::measure_fma_peak(seconds, repeats);
    println!(
        "measured: {:.1} GFLOP/s ({} FMA loop, {} chains, {} threads; repeats {:.1?})",
        m.gflops,
        m.level,
        peak::CHAINS,
        m.threads,
        m.repeats
    );
    match peak::nominal_peak() {
        Some(n) => println!(
            "nominal: {} cores x {} FMA units x {} lanes x 2 x {:.0} MHz = {:.1} GFLOP/s",
            n.cores, n.fma_units, n.lanes, n.mhz, n.gflops
        ),
        None => println!("nominal: no cpu MHz in /proc/cpuinfo"),
    }
    println!(
        "{}: {} cores x 2 x {:.0} MHz base = {:.1} GFLOP/s ({:.0} MHz boost: {:.1}); ratio to measured {:.1}",
        GTX_980.name,
        GTX_980.cores,
        GTX_980.base_mhz,
        GTX_980.gflops(GTX_980.base_mhz),
        GTX_980.boost_mhz,
        GTX_980.gflops(GTX_980.boost_mhz),
        GTX_980.gflops(GTX_980.base_mhz) / m.gflops
    );
}
