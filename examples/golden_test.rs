//! Checking renders against your own golden images with [`quadraster::golden::check`].
//!
//! ```text
//! cargo run --release --example golden_test
//! ```
//!
//! In your own crate this is a test. Put it in `tests/render_golden.rs`:
//!
//! ```text
//! use std::path::Path;
//!
//! use quadraster::{golden, render, resolve, scene};
//!
//! #[test]
//! fn spheres_match_golden() {
//!     let root = Path::new(env!("CARGO_MANIFEST_DIR"));
//!     let scene = scene::load(&root.join("scenes/spheres.toml")).unwrap();
//!     let out = render::render(&scene, &render::RenderOptions::default()).unwrap();
//!     let rgb = resolve::to_rgb8(out.display(), out.encoding);
//!     if let Err(e) = golden::check(&root.join("golden"), "spheres", &rgb) {
//!         panic!("{e}");
//!     }
//! }
//! ```
//!
//! * The first run fails with "no golden image" and leaves `golden/spheres.actual.png`.
//!   Look at it; if it is right, create the golden on purpose with
//!   `QUADRASTER_UPDATE_GOLDEN=1 cargo test`, which writes `golden/spheres.png`
//!   instead of comparing. Commit it.
//! * Later runs compare decoded 8-bit pixels exactly. Renders are deterministic
//!   (same bits on every machine and thread count), so any difference is a change.
//!   On a mismatch `spheres.actual.png` and `spheres.diff.png` (differing pixels in
//!   red) are written beside the golden, and the error says how many pixels differ.
//! * When a change is intended, rerun with `QUADRASTER_UPDATE_GOLDEN=1` and say why
//!   in the commit. Ignore `*.actual.png` and `*.diff.png` in `.gitignore`.
//!
//! This example walks through those steps in a temporary folder, so running it
//! touches nothing in the repository.

use std::path::{Path, PathBuf};

use quadraster::golden::{self, GoldenError, GOLDEN_UPDATE_VAR};
use quadraster::render::FrameOptions;
use quadraster::render::{self, RenderOptions};
use quadraster::resolve;
use quadraster::scene;

/// Renders a scene and checks it against `golden_dir/NAME.png`: the body of the test.
fn check_scene(
    golden_dir: &Path,
    name: &str,
    scene_path: &Path,
    exposure: f32,
) -> Result<(), Box<dyn std::error::Error>> {
    let scene = scene::load(scene_path)?;
    let opts = RenderOptions {
        frame: FrameOptions {
            exposure,
            ..Default::default()
        },
        ..RenderOptions::default()
    };
    let out = render::render(&scene, &opts)?;
    let rgb = resolve::to_rgb8(out.display(), out.encoding);
    golden::check(golden_dir, name, &rgb)?;
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scene_path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/spheres.toml");
    let dir = std::env::temp_dir().join("quadraster-golden-example");
    std::fs::create_dir_all(&dir)?;
    // Start from an empty golden for a reproducible walk-through.
    for file in ["spheres.png", "spheres.actual.png", "spheres.diff.png"] {
        let _ = std::fs::remove_file(dir.join(file));
    }
    println!("golden folder: {}", dir.display());

    if golden::updating() {
        // With QUADRASTER_UPDATE_GOLDEN=1 every check writes its golden and passes.
        check_scene(&dir, "spheres", &scene_path, 1.0)?;
        println!(
            "{GOLDEN_UPDATE_VAR}=1: wrote {}",
            dir.join("spheres.png").display()
        );
        return Ok(());
    }

    // 1. No golden yet: the check fails and leaves the actual image to look at.
    match check_scene(&dir, "spheres", &scene_path, 1.0) {
        Err(e) if matches!(e.downcast_ref(), Some(GoldenError::Missing { .. })) => {
            println!("1. first run fails: {e}");
        }
        other => return Err(format!("expected a missing golden, got {other:?}").into()),
    }

    // 2. Accept it (what `QUADRASTER_UPDATE_GOLDEN=1 cargo test` does in a real crate).
    std::fs::rename(dir.join("spheres.actual.png"), dir.join("spheres.png"))?;
    println!(
        "2. accepted the actual image as {}",
        dir.join("spheres.png").display()
    );

    // 3. Same scene, same pixels: the check passes.
    check_scene(&dir, "spheres", &scene_path, 1.0)?;
    println!("3. the same render matches its golden");

    // 4. A change (here, the exposure) fails with a count and a diff image.
    match check_scene(&dir, "spheres", &scene_path, 1.25) {
        Err(e) if matches!(e.downcast_ref(), Some(GoldenError::Mismatch { .. })) => {
            println!("4. a changed render fails: {e}");
        }
        other => return Err(format!("expected a mismatch, got {other:?}").into()),
    }
    Ok(())
}
