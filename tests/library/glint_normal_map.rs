//! Glints with a normal map: the map's filtered normal and its variance (Toksvig or
//! LEAN, `shading::normal_map`) drive the glint lobe as they drive the smooth one
//! (`shading::glints::filtered`), on `scenes/glints/sand_ripples.toml`.
//!
//! Run with `--nocapture` to see the measured numbers.

use std::path::{Path, PathBuf};

use quadraster::render::{render, RenderOptions};
use quadraster::scene::Scene;
use quadraster::target::Image;

fn scene_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/glints/sand_ripples.toml")
}

/// The ripples scene at 96x54 with its material edited by `edit` (TOML lines replacing
/// the `normal_map*` and `glint_density` lines), loaded as if it were in `dir`.
fn scene(material_lines: &str, dir: &Path) -> Scene {
    let text = std::fs::read_to_string(scene_path()).unwrap();
    let text: String = text
        .lines()
        .filter(|l| !l.starts_with("normal_map") && !l.starts_with("glint_density"))
        .map(|l| {
            if l.starts_with("glints = ") {
                format!("{l}\n{material_lines}\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    let mut s =
        Scene::from_toml_str(&text, &dir.join("scene.toml")).unwrap_or_else(|e| panic!("{e}"));
    s.width = 96;
    s.height = 54;
    s
}

/// [`scene`] with `lines`, then without its normal map: the mesh keeps the tangents
/// the map gave it, so the frame is the same.
fn without_map(lines: &str, dir: &Path) -> Scene {
    let mut s = scene(lines, dir);
    s.materials[0].normal_map = None;
    s
}

fn draw(s: &Scene) -> Image {
    render(s, &RenderOptions::default())
        .unwrap_or_else(|e| panic!("{e}"))
        .data
}

/// RMS of the difference of two images over their colour channels.
fn rms(a: &Image, b: &Image) -> f64 {
    let mut sq = 0f64;
    for (x, y) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            sq += (x[c] as f64 - y[c] as f64).powi(2);
        }
    }
    (sq / (3 * a.pixels.len()) as f64).sqrt()
}

fn ripples() -> String {
    let t = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/textures/ripples_normal.png");
    format!("normal_map = {:?}", t.to_str().unwrap())
}

/// A flat normal map (exactly (0, 0, 1): an EXR of (0.5, 0.5, 1.0), which decodes to it
/// without the 8-bit `128 / 255` tilt) gives the image without one in the same tangent
/// frame, up to rounding:
/// the perturbed frame is the frame renormalised, Toksvig's variance is 0, and the
/// glints draw with the map's Beckmann `D_g` (the smooth path's form) in place of
/// their own, the same function. Every glint step is continuous in the normal and in
/// `D_g` (crossfaded bins, quantised `p`), so rounding stays rounding.
#[test]
fn a_flat_normal_map_gives_the_image_without_one() {
    let dir = std::env::temp_dir().join(format!("quadraster-glint-nm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let flat = dir.join("flat.exr");
    image::Rgb32FImage::from_pixel(16, 16, image::Rgb([0.5, 0.5, 1.0]))
        .save(&flat)
        .unwrap();
    for filtering in ["toksvig", "lean", "none"] {
        let mut s = scene(
            &format!("normal_map = \"flat.exr\"\nnormal_map_filtering = \"{filtering}\"\nglint_density = 2e5"),
            &dir,
        );
        let with = draw(&s);
        // The same mesh, with the tangents the map gave it, without the map: a mesh
        // without tangents takes another tangent frame, whose bins differ.
        s.materials[0].normal_map = None;
        let without = draw(&s);
        let mut worst = 0f32;
        let mut peak = 0f32;
        for (a, b) in with.pixels.iter().zip(&without.pixels) {
            for c in 0..3 {
                worst = worst.max((a[c] - b[c]).abs() / a[c].abs().max(b[c].abs()).max(1e-3));
                peak = peak.max(b[c]);
            }
        }
        eprintln!("flat map ({filtering}): worst relative difference {worst:.2e} (peak {peak})");
        // Measured 6.6e-6 (Toksvig, LEAN: the map's unit normal is rounded) and 0
        // (none): 3x.
        assert!(worst < 2e-5, "{filtering}: {worst}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Converged glints (a density of 1e12 a uv unit, so every pixel holds ~1e9
/// microdetails) equal the smooth lobe *with the normal map and its variance*: far
/// closer to it than to the smooth lobe without the map or with the map's normal but
/// no variance. Glints that ignored the map's normal or its variance fail this.
#[test]
fn converged_glints_follow_the_normal_map_and_its_variance() {
    let dir = scene_path().parent().unwrap().to_path_buf();
    let smooth = |lines: &str| {
        let mut s = scene(lines, &dir);
        s.materials[0].glints = None;
        draw(&s)
    };
    let map = ripples();
    let glints = draw(&scene(
        &format!("{map}\nnormal_map_filtering = \"toksvig\"\nglint_density = 1e12"),
        &dir,
    ));
    let smooth_toksvig = smooth(&format!("{map}\nnormal_map_filtering = \"toksvig\""));
    let smooth_no_variance = smooth(&format!("{map}\nnormal_map_filtering = \"none\""));
    let smooth_no_map = {
        let mut s = without_map(&map, &dir);
        s.materials[0].glints = None;
        draw(&s)
    };
    let (e, e_var, e_map) = (
        rms(&glints, &smooth_toksvig),
        rms(&glints, &smooth_no_variance),
        rms(&glints, &smooth_no_map),
    );
    eprintln!(
        "converged glints: RMS against the smooth lobe with the map and Toksvig {e:.2e}, \
         with the map and no variance {e_var:.5}, without the map {e_map:.5}"
    );
    // Measured e / e_var 0.21, e / e_map 0.19 (scenes/glints/charts/glint_normal_map.txt).
    assert!(e < 0.25 * e_var, "{e} vs {e_var}");
    assert!(e < 0.25 * e_map, "{e} vs {e_map}");
}

/// At the scene's own density the map moves the sparkles: the glint image with the
/// ripples differs from the one without by far more than the flat map's rounding, and
/// Toksvig's variance changes it again.
#[test]
fn the_normal_map_changes_the_sparkles() {
    let dir = scene_path().parent().unwrap().to_path_buf();
    let map = ripples();
    let density = "glint_density = 2e5";
    let plain = draw(&without_map(&format!("{map}\n{density}"), &dir));
    let toksvig = draw(&scene(
        &format!("{map}\nnormal_map_filtering = \"toksvig\"\n{density}"),
        &dir,
    ));
    let no_variance = draw(&scene(
        &format!("{map}\nnormal_map_filtering = \"none\"\n{density}"),
        &dir,
    ));
    let mean = |im: &Image| {
        im.pixels
            .iter()
            .map(|p| (p[0] + p[1] + p[2]) as f64 / 3.0)
            .sum::<f64>()
            / im.pixels.len() as f64
    };
    let (d_map, d_var) = (rms(&toksvig, &plain), rms(&toksvig, &no_variance));
    eprintln!(
        "sparkles: RMS change with the map {d_map:.5}, from its variance {d_var:.5} \
         (mean level {:.5})",
        mean(&plain)
    );
    // Measured 0.277 and 0.096 of the mean level (glint_normal_map.txt): a third of
    // each.
    assert!(d_map > 0.09 * mean(&plain), "{d_map}");
    assert!(d_var > 0.03 * mean(&plain), "{d_var}");
}
