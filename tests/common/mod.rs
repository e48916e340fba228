//! Helpers shared by the golden, determinism and CLI tests.
//!
//! Each test file uses only some of these, hence the `dead_code` allowance.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use quadraster::render::FrameOptions;
use quadraster::render::{render, RenderOptions, Rendered};
use quadraster::scene::{self, Scene};
use quadraster::views::View;

/// The repository root (where `scenes/` and `golden/` are): the library's folder, the
/// parent of the lab's and the CLI's, whose tests share this file.
pub fn root() -> PathBuf {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    match here.file_name().and_then(|n| n.to_str()) {
        Some("lab" | "cli") => here.parent().expect("a crate folder has a parent").into(),
        _ => here.into(),
    }
}

/// `scenes/` in the repository.
pub fn scenes_dir() -> PathBuf {
    root().join("scenes")
}

/// `golden/` in the repository.
pub fn golden_dir() -> PathBuf {
    root().join("golden")
}

/// Loads `scenes/NAME` (e.g. `default.toml`), panicking with the library's message.
pub fn load_scene(name: &str) -> Scene {
    let path = scenes_dir().join(name);
    scene::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// Every `*.toml` in `scenes/`, sorted by name: (file stem, path).
pub fn scene_files() -> Vec<(String, PathBuf)> {
    let dir = scenes_dir();
    let mut out: Vec<(String, PathBuf)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.expect("directory entry").path())
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "toml"))
        .map(|p| {
            (
                p.file_stem()
                    .expect("a file name")
                    .to_string_lossy()
                    .into_owned(),
                p,
            )
        })
        .collect();
    out.sort();
    out
}

/// Renders `view` of `scene` with `threads` workers, panicking with the library's message.
pub fn render_view(scene: &Scene, view: View, threads: Option<usize>) -> Rendered {
    let opts = RenderOptions {
        view,
        frame: FrameOptions {
            threads,
            ..Default::default()
        },
    };
    render(scene, &opts)
        .unwrap_or_else(|e| panic!("{}: {}: {e}", scene.source.display(), view.slug()))
}

/// The bit patterns of every channel of every pixel, for exact comparison (so `-0.0`
/// and `0.0`, or two NaNs with different payloads, count as different).
pub fn bits(img: &quadraster::target::Image) -> Vec<u32> {
    img.pixels.iter().flatten().map(|v| v.to_bits()).collect()
}

/// A fresh, empty directory under the system temp dir, removed (with its contents) on
/// drop. The name holds the process id, a counter and `tag`, so parallel tests and
/// parallel `cargo test` runs never share one.
pub struct TempDir {
    path: PathBuf,
}

impl TempDir {
    pub fn new(tag: &str) -> TempDir {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.subsec_nanos())
            .unwrap_or(0);
        let path = std::env::temp_dir().join(format!(
            "quadraster-test-{tag}-{}-{n}-{nanos}",
            std::process::id()
        ));
        std::fs::create_dir_all(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        TempDir { path }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// `self/name`.
    pub fn join(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// Writes `text` to `self/name` and returns the path.
    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.join(name);
        std::fs::write(&p, text).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        p
    }

    /// The names of the entries in the directory, sorted.
    pub fn entries(&self) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(&self.path)
            .unwrap_or_else(|e| panic!("{}: {e}", self.path.display()))
            .map(|e| {
                e.expect("directory entry")
                    .file_name()
                    .to_string_lossy()
                    .into_owned()
            })
            .collect();
        names.sort();
        names
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

/// The SIMD levels a test that compares them runs: every level this CPU supports,
/// portable first, printed with the test's name. Checked against the CPU's own feature
/// flags (read here with `is_x86_feature_detected!`, not through `quadraster::simd`),
/// so that a CPU with AVX2 or AVX-512 always compares at least two levels: a comparison
/// can never quietly become one of the portable level with itself.
pub fn simd_levels(test: &str) -> Vec<quadraster::simd::SimdLevel> {
    use quadraster::simd::SimdLevel;
    let levels = SimdLevel::supported();
    let names: Vec<&str> = levels.iter().map(|l| l.name()).collect();
    eprintln!("{test}: comparing SIMD levels {names:?}");
    assert_eq!(levels.first(), Some(&SimdLevel::Portable), "{names:?}");
    #[cfg(target_arch = "x86_64")]
    {
        let avx2 = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma");
        let avx512 = avx2
            && is_x86_feature_detected!("avx512f")
            && is_x86_feature_detected!("avx512bw")
            && is_x86_feature_detected!("avx512cd")
            && is_x86_feature_detected!("avx512dq")
            && is_x86_feature_detected!("avx512vl");
        if avx2 {
            assert!(
                levels.len() >= 2 && levels.contains(&SimdLevel::Avx2),
                "{test}: the CPU has AVX2 but only {names:?} would run"
            );
        }
        if avx512 {
            assert!(
                levels.contains(&SimdLevel::Avx512),
                "{test}: the CPU has AVX-512 but only {names:?} would run"
            );
        }
    }
    levels
}
