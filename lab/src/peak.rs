//! Peak FP32 throughput: of this machine (measured by an FMA loop, and the nominal
//! cores x FMA units x lanes x 2 x clock) and of the GTX 980 of the talk's glint
//! table, so a GPU time can be scaled to this machine by the ratio of the two.
//!
//! The loop keeps [`CHAINS`] independent accumulators per thread (`acc = acc * a + b`,
//! one fused multiply-add, 2 FLOP a lane), enough to cover the FMA latency of two
//! pipes (Zen 3: 4 cycles x 2 pipes = 8 in flight), on every thread of rayon's pool.
//! AVX-512 (`_mm512_fmadd_ps`, 16 lanes) where the CPU has it,
//! AVX2 + FMA (`_mm256_fmadd_ps`, 8 lanes), else a portable loop (`mul_add` on `f32`, whatever
//! the compiler makes of it). `a` and `b` make the fixed point 1, so no value
//! overflows or goes denormal.

use std::time::Instant;

/// Independent accumulators per thread.
pub const CHAINS: usize = 12;

/// A GPU's nominal FP32 peak: `cores x 2 FLOP (one FMA) x clock`.
#[derive(Clone, Copy, Debug)]
pub struct GpuPeak {
    pub name: &'static str,
    pub cores: u32,
    pub base_mhz: f64,
    pub boost_mhz: f64,
}

impl GpuPeak {
    /// GFLOP/s at `mhz`.
    pub fn gflops(&self, mhz: f64) -> f64 {
        self.cores as f64 * 2.0 * mhz * 1e-3
    }
}

/// NVIDIA GeForce GTX 980 (GM204): 2048 CUDA cores, 1126 MHz base, 1216 MHz boost
/// (NVIDIA's specification: 4612 GFLOP/s, the base clock's figure).
pub const GTX_980: GpuPeak = GpuPeak {
    name: "GeForce GTX 980",
    cores: 2048,
    base_mhz: 1126.0,
    boost_mhz: 1216.0,
};

/// A measured peak.
#[derive(Clone, Debug)]
pub struct MeasuredPeak {
    /// Best of the repeats, GFLOP/s.
    pub gflops: f64,
    /// Every repeat, GFLOP/s.
    pub repeats: Vec<f64>,
    /// `"avx512"`, `"avx2"` or `"portable"`.
    pub level: &'static str,
    pub threads: usize,
}

/// The nominal peak from what the OS reports.
#[derive(Clone, Debug)]
pub struct NominalPeak {
    pub cores: usize,
    /// Assumed: 2 FMA pipes a core (Zen 1-4, Intel since Haswell; some AVX-512 parts
    /// have one 512-bit pipe).
    pub fma_units: u32,
    pub lanes: u32,
    /// `cpu MHz` of the first processor in `/proc/cpuinfo`.
    pub mhz: f64,
    pub gflops: f64,
}

/// FP32 lanes of the widest FMA this CPU has, and its name.
pub fn fma_level() -> (&'static str, u32) {
    #[cfg(target_arch = "x86_64")]
    {
        if is_x86_feature_detected!("avx512f") {
            return ("avx512", 16);
        }
        if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
            return ("avx2", 8);
        }
    }
    ("portable", 1)
}

/// `cpu MHz` of the first processor in `/proc/cpuinfo`, if readable.
pub fn cpu_mhz() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    s.lines()
        .find(|l| l.starts_with("cpu MHz"))?
        .split(':')
        .nth(1)?
        .trim()
        .parse()
        .ok()
}

/// `model name` of the first processor in `/proc/cpuinfo`, if readable.
pub fn cpu_model() -> Option<String> {
    let s = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    let v = s.lines().find(|l| l.starts_with("model name"))?;
    Some(v.split(':').nth(1)?.trim().to_string())
}

/// Logical cores x 2 FMA units x lanes x 2 FLOP x `cpu MHz`; `None` without a clock.
pub fn nominal_peak() -> Option<NominalPeak> {
    let cores = super::study::core_count();
    let (_, lanes) = fma_level();
    let mhz = cpu_mhz()?;
    let fma_units = 2;
    Some(NominalPeak {
        cores,
        fma_units,
        lanes,
        mhz,
        gflops: cores as f64 * fma_units as f64 * lanes as f64 * 2.0 * mhz * 1e-3,
    })
}

const A: f32 = 0.999_9;
const B: f32 = 1e-4;

/// `iters` rounds of [`CHAINS`] FMAs of `lanes` lanes; returns the lanes' sum (so the
/// work is not dead) and the lane count.
fn fma_loop(iters: u64) -> (f32, u32) {
    #[cfg(target_arch = "x86_64")]
    {
        match fma_level() {
            // SAFETY: the features were detected above.
            ("avx512", _) => return (unsafe { x86::loop512(iters) }, 16),
            ("avx2", _) => return (unsafe { x86::loop256(iters) }, 8),
            _ => {}
        }
    }
    (portable_loop(iters), 1)
}

fn portable_loop(iters: u64) -> f32 {
    let mut acc = [0.0f32; CHAINS];
    for _ in 0..iters {
        for a in &mut acc {
            *a = a.mul_add(A, B);
        }
        std::hint::black_box(&mut acc);
    }
    acc.iter().sum()
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{A, B, CHAINS};
    use std::arch::x86_64::*;

    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn loop256(iters: u64) -> f32 {
        let (a, b) = (_mm256_set1_ps(A), _mm256_set1_ps(B));
        let mut acc = [_mm256_setzero_ps(); CHAINS];
        for _ in 0..iters {
            for x in &mut acc {
                *x = _mm256_fmadd_ps(*x, a, b);
            }
        }
        let mut s = _mm256_setzero_ps();
        for x in acc {
            s = _mm256_add_ps(s, x);
        }
        let mut out = [0.0f32; 8];
        _mm256_storeu_ps(out.as_mut_ptr(), s);
        out.iter().sum()
    }

    // The AVX-512 intrinsics are stable from Rust 1.89, past `rust-version` 1.85; so
    // is the `avx512f` target feature `quadraster::simd` already enables.
    #[allow(clippy::incompatible_msrv)]
    #[target_feature(enable = "avx512f")]
    pub unsafe fn loop512(iters: u64) -> f32 {
        let (a, b) = (_mm512_set1_ps(A), _mm512_set1_ps(B));
        let mut acc = [_mm512_setzero_ps(); CHAINS];
        for _ in 0..iters {
            for x in &mut acc {
                *x = _mm512_fmadd_ps(*x, a, b);
            }
        }
        let mut s = _mm512_setzero_ps();
        for x in acc {
            s = _mm512_add_ps(s, x);
        }
        _mm512_reduce_add_ps(s)
    }
}

/// Runs the FMA loop on every thread of the current rayon pool at once for about
/// `seconds` a repeat, `repeats` times; the peak is the best repeat.
pub fn measure_fma_peak(seconds: f64, repeats: usize) -> MeasuredPeak {
    // Calibrate on one thread: iterations for about `seconds`.
    let mut iters: u64 = 1 << 16;
    loop {
        let t = Instant::now();
        std::hint::black_box(fma_loop(iters));
        let dt = t.elapsed().as_secs_f64();
        if dt > 0.05 || iters > 1 << 40 {
            iters = ((iters as f64) * seconds / dt.max(1e-9)).max(1.0) as u64;
            break;
        }
        iters *= 4;
    }
    let threads = rayon::current_num_threads();
    let mut lanes = 1;
    let mut all = Vec::with_capacity(repeats);
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let out = rayon::broadcast(|_| fma_loop(iters));
        let dt = t.elapsed().as_secs_f64();
        lanes = out[0].1;
        std::hint::black_box(out);
        let flop = threads as f64 * iters as f64 * CHAINS as f64 * lanes as f64 * 2.0;
        all.push(flop / dt * 1e-9);
    }
    MeasuredPeak {
        gflops: all.iter().copied().fold(0.0, f64::max),
        repeats: all,
        level: match lanes {
            16 => "avx512",
            8 => "avx2",
            _ => "portable",
        },
        threads,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gtx_980_is_nvidias_figure() {
        // NVIDIA lists 4612 GFLOP/s (base clock).
        assert!((GTX_980.gflops(GTX_980.base_mhz) - 4612.1).abs() < 0.1);
    }

    #[test]
    fn every_path_converges_to_the_fixed_point() {
        // b / (1 - a) = 1 a lane: the loop computes what it claims.
        let (sum, lanes) = fma_loop(200_000);
        let per = sum / (lanes as f32 * CHAINS as f32);
        assert!((per - 1.0).abs() < 1e-3, "{per}");
        assert!((portable_loop(200_000) / CHAINS as f32 - 1.0).abs() < 1e-3);
    }
}
