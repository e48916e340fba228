//! Runtime-dispatched instruction sets: the hot loops compiled several times, one copy
//! per x86-64 level, and the best one the CPU supports chosen once at run time.
//!
//! Rust builds for baseline x86-64 (SSE2), where `f32::floor` and `ceil` are calls
//! into libm (`roundps` is SSE4.1) and every lane type stays in 128-bit registers.
//! `dispatch` runs a `Kernel` inside a `#[target_feature]` function; whatever is
//! *inlined* into it (the per-tile loop, the texture filter: both are marked
//! `#[inline(always)]` down to the leaves) is compiled for that level, and code behind
//! a call that is not inlined is not. So a user's shader gets the features only where
//! it is inlined into the loop (a concrete, `#[inline]` shader; a `dyn Fn` never is).
//!
//! The levels are x86-64-v3 (`Avx2`: AVX2, FMA, BMI1/2, F16C, LZCNT, MOVBE and the
//! SSE4 family) and x86-64-v4 (`Avx512`: v3 plus AVX-512 F/BW/CD/DQ/VL). Enabling FMA
//! does not change results: LLVM never contracts `a * b + c` into a fused multiply-add
//! without fast-math flags, which Rust never sets, and every other operation (IEEE
//! add/mul/div/sqrt, floor, float-int conversions, min/max) is exactly specified, so
//! every level writes the same bytes (`tests/simd_paths.rs` renders the goldens on every
//! level this machine supports and compares them).
//!
//! What is dispatched: the per-tile loop (`crate::raster::tile`), setup chunks
//! ([`crate::raster`]), the texture filter (`crate::texture::sampler`, which
//! shaders reach through a call) and the standard shader on a pair of quads
//! (`StandardShader::shade_pair`, which at `Avx2` and above runs two quads in one
//! 256-bit register, `crate::wide`). A shader's own code gets the features only
//! where it is inlined into one of these; `StandardShader::shade` on a single quad is
//! not (it is a plain method in another codegen unit), and neither are the glint
//! kernels, so their `floorf`, `expf` and `logf` stay calls, except the published Zirr
//! & Kaplanyan 2016 kernel's batched cell draws
//! (`shading::glints::zirr_kaplanyan16::cells`), which dispatch themselves.
//!
//! Measured (`scenes/glints/charts/zk16_cells.md`, `bash scenes/regenerate.sh
//! zk16-cells`: the glint full-screen scene at 1920x1080 on both cores): without its
//! glints, every pixel through the standard shader's default path, a frame takes
//! 75.0 ms on the portable level and 23.5 ms on AVX2 (under the load the file
//! states), where quads run in pairs
//! (`F8` needs AVX). Callgrind, one thread, on the default scene's draw at 1920x1080:
//! 2532 M instructions portable and 1557 M AVX2 (the texture filter's floors become
//! `roundss`, its coordinate loops `ymm` code); Sponza's draw 522 M portable, 489 M
//! AVX2. valgrind cannot run AVX-512.
//!
//! [`SimdLevel::preferred`] is AVX2 where AVX-512 is also there: the quad-pair path
//! is 8 lanes wide on both levels, so AVX-512 adds no width to the shading, and on
//! some CPUs its 512-bit code runs at a lower clock.
//!
//! The level is [`SimdLevel::preferred`] unless the environment variable
//! `QUADRASTER_SIMD` (`portable`, `avx2`, `avx512`) or [`set_level`] says otherwise; a
//! request the CPU cannot run (or an unknown name) falls back to the preferred level.
//! The library prints nothing: [`level_request_warning`] returns the warning such a
//! request deserves, and the CLI prints it.

use std::sync::atomic::{AtomicU8, Ordering};

/// An instruction-set level the hot loops are compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SimdLevel {
    /// Baseline x86-64 (SSE2), or whatever the target is elsewhere.
    Portable,
    /// x86-64-v3: AVX2, FMA, BMI1/2 and the SSE4 family.
    Avx2,
    /// x86-64-v4: AVX-512 F/BW/CD/DQ/VL on top of `Avx2`.
    Avx512,
}

/// Every level, lowest first.
pub const LEVELS: [SimdLevel; 3] = [SimdLevel::Portable, SimdLevel::Avx2, SimdLevel::Avx512];

/// The environment variable that chooses a level.
pub const ENV_VAR: &str = "QUADRASTER_SIMD";

impl SimdLevel {
    /// The name `QUADRASTER_SIMD` takes.
    pub fn name(self) -> &'static str {
        match self {
            SimdLevel::Portable => "portable",
            SimdLevel::Avx2 => "avx2",
            SimdLevel::Avx512 => "avx512",
        }
    }

    /// Whether this CPU can run the level.
    pub fn is_supported(self) -> bool {
        match self {
            SimdLevel::Portable => true,
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx2 => {
                is_x86_feature_detected!("avx2")
                    && is_x86_feature_detected!("fma")
                    && is_x86_feature_detected!("bmi1")
                    && is_x86_feature_detected!("bmi2")
                    && is_x86_feature_detected!("f16c")
                    && is_x86_feature_detected!("lzcnt")
                    && is_x86_feature_detected!("movbe")
                    && is_x86_feature_detected!("sse4.2")
                    && is_x86_feature_detected!("popcnt")
            }
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx512 => {
                SimdLevel::Avx2.is_supported()
                    && is_x86_feature_detected!("avx512f")
                    && is_x86_feature_detected!("avx512bw")
                    && is_x86_feature_detected!("avx512cd")
                    && is_x86_feature_detected!("avx512dq")
                    && is_x86_feature_detected!("avx512vl")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The best level this CPU supports.
    pub fn detect() -> SimdLevel {
        LEVELS
            .into_iter()
            .rev()
            .find(|l| l.is_supported())
            .unwrap_or(SimdLevel::Portable)
    }

    /// The level used when none is asked for: AVX2 where the CPU has it. AVX-512 is
    /// compiled and tested, but on this project's machine it measured slower than AVX2
    /// every time (module docs), so it is opt-in (`QUADRASTER_SIMD=avx512`).
    pub fn preferred() -> SimdLevel {
        if SimdLevel::Avx2.is_supported() {
            SimdLevel::Avx2
        } else {
            SimdLevel::Portable
        }
    }

    /// The levels this CPU supports, lowest first.
    pub fn supported() -> Vec<SimdLevel> {
        LEVELS.into_iter().filter(|l| l.is_supported()).collect()
    }
}

/// 0: not chosen yet; otherwise 1 + the level's index in [`LEVELS`].
static ACTIVE: AtomicU8 = AtomicU8::new(0);

/// The level the pipeline uses now: [`set_level`]'s, else `QUADRASTER_SIMD`'s, else
/// [`SimdLevel::preferred`].
#[inline]
pub fn level() -> SimdLevel {
    match ACTIVE.load(Ordering::Relaxed) {
        0 => init(),
        n => LEVELS[n as usize - 1],
    }
}

#[cold]
fn init() -> SimdLevel {
    let (level, _) = requested_level();
    // Another thread may have chosen meanwhile (set_level wins over the default).
    let _ = ACTIVE.compare_exchange(0, index(level), Ordering::Relaxed, Ordering::Relaxed);
    LEVELS[ACTIVE.load(Ordering::Relaxed) as usize - 1]
}

/// The level `QUADRASTER_SIMD` asks for ([`SimdLevel::preferred`] where it is unset),
/// and the warning where the request cannot be had: the level is then the preferred
/// one.
fn requested_level() -> (SimdLevel, Option<String>) {
    let Ok(s) = std::env::var(ENV_VAR) else {
        return (SimdLevel::preferred(), None);
    };
    match s.parse::<SimdLevel>() {
        Ok(l) if l.is_supported() => (l, None),
        Ok(l) => {
            let best = SimdLevel::preferred();
            let warning = format!(
                "{ENV_VAR}={}: this CPU cannot run it; using {}",
                l.name(),
                best.name()
            );
            (best, Some(warning))
        }
        Err(e) => {
            let best = SimdLevel::preferred();
            (best, Some(format!("{ENV_VAR}: {e}; using {}", best.name())))
        }
    }
}

/// What is wrong with this process's `QUADRASTER_SIMD` request, if anything: a level
/// the CPU cannot run or an unknown name, and the level used instead (without a
/// `warning:` prefix). `None` where the variable is unset or names a level this CPU
/// runs. The library does not print it; a program that wants users to see it does
/// (the CLI prints it as `warning: ...`).
pub fn level_request_warning() -> Option<String> {
    requested_level().1
}

fn index(level: SimdLevel) -> u8 {
    LEVELS.iter().position(|&l| l == level).unwrap() as u8 + 1
}

/// Chooses the level for every later draw in this process (tests use it to force each
/// path). A level this CPU cannot run is refused, naming it.
pub fn set_level(level: SimdLevel) -> Result<(), String> {
    if !level.is_supported() {
        return Err(format!(
            "SIMD level {} is not supported by this CPU",
            level.name()
        ));
    }
    ACTIVE.store(index(level), Ordering::Relaxed);
    Ok(())
}

/// A unit of hot work to compile once per level: [`dispatch`] calls `run` inside a
/// `#[target_feature]` function. Implementations mark `run` `#[inline(always)]` (and
/// what it calls, down to the leaves, and avoid `std::array::from_fn`, whose closures
/// are not inlined), since only inlined code gets the features. A closure would not do:
/// it is called from three copies, so LLVM does not inline a big one into any.
pub(crate) trait Kernel {
    type Output;
    fn run(self) -> Self::Output;
}

/// Runs `k` compiled for `level`. `level` must be supported; [`level`] always is.
#[inline(always)]
pub(crate) fn dispatch<K: Kernel>(level: SimdLevel, k: K) -> K::Output {
    match level {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: level() and set_level only give supported levels.
        SimdLevel::Avx512 => unsafe { run_avx512(k) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        SimdLevel::Avx2 => unsafe { run_avx2(k) },
        _ => k.run(),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,f16c,lzcnt,movbe,popcnt,sse4.1,sse4.2,ssse3")]
unsafe fn run_avx2<K: Kernel>(k: K) -> K::Output {
    k.run()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(
    enable = "avx2,fma,bmi1,bmi2,f16c,lzcnt,movbe,popcnt,sse4.1,sse4.2,ssse3,avx512f,avx512bw,avx512cd,avx512dq,avx512vl"
)]
unsafe fn run_avx512<K: Kernel>(k: K) -> K::Output {
    k.run()
}

impl crate::name::Named for SimdLevel {
    const WHAT: &'static str = "SIMD level";
    const NAMES: &'static [(&'static str, SimdLevel)] = &[
        ("portable", SimdLevel::Portable),
        ("avx2", SimdLevel::Avx2),
        ("avx512", SimdLevel::Avx512),
    ];
}
crate::name::from_str_by_name!(SimdLevel);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_bad_names_are_named() {
        for l in LEVELS {
            assert_eq!(l.name().parse::<SimdLevel>(), Ok(l));
        }
        let e = "sse9".parse::<SimdLevel>().unwrap_err().to_string();
        assert!(e.contains("sse9") && e.contains("avx512"), "{e}");
        assert!(SimdLevel::Portable.is_supported());
        assert!(SimdLevel::detect().is_supported());
    }

    #[test]
    fn an_unsupported_request_is_a_warning_not_a_print() {
        // The variable is read, never set, here: tests run in threads of one process.
        match std::env::var(ENV_VAR) {
            Err(_) => assert_eq!(level_request_warning(), None),
            Ok(s) => {
                let ok = s.parse::<SimdLevel>().is_ok_and(|l| l.is_supported());
                let w = level_request_warning();
                assert_eq!(w.is_none(), ok, "{s:?}: {w:?}");
                if let Some(w) = w {
                    assert!(w.contains(ENV_VAR) && w.contains("using"), "{w}");
                }
            }
        }
    }

    struct Floor(f32);
    impl Kernel for Floor {
        type Output = f32;
        #[inline(always)]
        fn run(self) -> f32 {
            self.0.floor()
        }
    }

    #[test]
    fn dispatch_runs_the_kernel() {
        for l in SimdLevel::supported() {
            assert_eq!(dispatch(l, Floor(2.5)), 2.0);
            assert_eq!(dispatch(l, Floor(-0.5)), -1.0);
        }
    }
}
