//! Golden-image comparison, as public API: a user's own test suite can render with
//! quadraster and check each image against its own `golden/` folder.
//!
//! * Comparison is exact, on decoded 8-bit RGB pixels (not on PNG bytes, which differ
//!   between encoder versions for identical pixels).
//! * On a mismatch, `NAME.actual.png` and `NAME.diff.png` are written beside the
//!   golden (differing pixels in red over a dimmed copy of the golden), and the error
//!   says how many pixels differ and by how much.
//! * With the environment variable `QUADRASTER_UPDATE_GOLDEN=1`, goldens are written
//!   instead of compared: update on purpose, and say why in the commit.
//!
//! ```no_run
//! # use quadraster::target::Image;
//! # let image = Image::new(4, 4, [0.5; 4]);
//! use quadraster::golden::{check, GOLDEN_UPDATE_VAR};
//! use quadraster::resolve::{to_rgb8, Encoding};
//! let rgb = to_rgb8(&image, Encoding::Radiance { exposure: 1.0 });
//! check("golden".as_ref(), "my_scene", &rgb).unwrap();
//! ```

use std::path::{Path, PathBuf};

/// Set to `1` to (re)write goldens instead of comparing.
pub const GOLDEN_UPDATE_VAR: &str = "QUADRASTER_UPDATE_GOLDEN";

/// A golden comparison that did not pass.
#[derive(Debug)]
pub enum GoldenError {
    /// No golden exists yet; the actual image was written beside where it should be.
    Missing {
        /// Where the golden should be.
        golden: PathBuf,
        /// Where the rendered image was written.
        actual: PathBuf,
    },
    /// The sizes differ.
    Size {
        /// The golden image's path.
        golden: PathBuf,
        /// The golden's size.
        expected: (u32, u32),
        /// The rendered image's size.
        actual: (u32, u32),
    },
    /// Pixels differ.
    Mismatch {
        /// The golden image's path.
        golden: PathBuf,
        /// Where the rendered image was written.
        actual: PathBuf,
        /// Where the difference image was written.
        diff: PathBuf,
        /// How many pixels differ.
        pixels: usize,
        /// The largest difference of one channel, in 8-bit steps.
        max_channel_difference: u8,
    },
    /// A file could not be read or written.
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl std::fmt::Display for GoldenError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GoldenError::Missing { golden, actual } => write!(
                f,
                "{}: no golden image; the actual image is at {} (set {GOLDEN_UPDATE_VAR}=1 to create goldens)",
                golden.display(),
                actual.display()
            ),
            GoldenError::Size { golden, expected, actual } => write!(
                f,
                "{}: golden is {}x{}, actual is {}x{}",
                golden.display(),
                expected.0,
                expected.1,
                actual.0,
                actual.1
            ),
            GoldenError::Mismatch { golden, actual, diff, pixels, max_channel_difference } => write!(
                f,
                "{}: {pixels} pixels differ (max channel difference {max_channel_difference}); actual: {}, diff: {} (set {GOLDEN_UPDATE_VAR}=1 to accept on purpose)",
                golden.display(),
                actual.display(),
                diff.display()
            ),
            GoldenError::Io { path, message } => write!(f, "{}: {message}", path.display()),
        }
    }
}

impl std::error::Error for GoldenError {}

fn save(img: &image::RgbImage, path: &Path) -> Result<(), GoldenError> {
    let io = |e: &dyn std::fmt::Display| GoldenError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(|e| io(&e))?;
    }
    crate::atomic_write::write_with(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
    })
    .map_err(|e| io(&e))
}

/// Whether goldens are being updated rather than compared.
pub fn updating() -> bool {
    std::env::var(GOLDEN_UPDATE_VAR).is_ok_and(|v| v == "1")
}

/// Compares `actual` with `dir/NAME.png` exactly (or writes it when updating).
pub fn check(dir: &Path, name: &str, actual: &image::RgbImage) -> Result<(), GoldenError> {
    let golden = dir.join(format!("{name}.png"));
    let actual_path = dir.join(format!("{name}.actual.png"));
    let diff_path = dir.join(format!("{name}.diff.png"));
    if updating() {
        save(actual, &golden)?;
        let _ = std::fs::remove_file(&actual_path);
        let _ = std::fs::remove_file(&diff_path);
        return Ok(());
    }
    if !golden.exists() {
        save(actual, &actual_path)?;
        return Err(GoldenError::Missing {
            golden,
            actual: actual_path,
        });
    }
    let expected = image::open(&golden)
        .map_err(|e| GoldenError::Io {
            path: golden.clone(),
            message: e.to_string(),
        })?
        .to_rgb8();
    if expected.dimensions() != actual.dimensions() {
        save(actual, &actual_path)?;
        return Err(GoldenError::Size {
            golden,
            expected: expected.dimensions(),
            actual: actual.dimensions(),
        });
    }
    let mut pixels = 0;
    let mut max = 0u8;
    let mut diff = image::RgbImage::new(actual.width(), actual.height());
    for ((e, a), d) in expected
        .pixels()
        .zip(actual.pixels())
        .zip(diff.pixels_mut())
    {
        let m = (0..3).map(|c| e.0[c].abs_diff(a.0[c])).max().unwrap_or(0);
        if m > 0 {
            pixels += 1;
            max = max.max(m);
            *d = image::Rgb([255, 0, 0]);
        } else {
            *d = image::Rgb(e.0.map(|v| v / 4));
        }
    }
    if pixels == 0 {
        let _ = std::fs::remove_file(&actual_path);
        let _ = std::fs::remove_file(&diff_path);
        return Ok(());
    }
    save(actual, &actual_path)?;
    save(&diff, &diff_path)?;
    Err(GoldenError::Mismatch {
        golden,
        actual: actual_path,
        diff: diff_path,
        pixels,
        max_channel_difference: max,
    })
}
