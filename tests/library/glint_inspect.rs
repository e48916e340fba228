//! `inspect` on a glint pixel redoes each cell's draw: the cells it lists must be the
//! ones the shader drew, so their weighted mean is the lane's `D` exactly (the same
//! operations in the same order), also with elongated cells and with NDF filtering,
//! where the draws happen in cell space and with the filtered `D_g`; and the lane
//! colours it lists are the ones written. The exact rebuild holds the stable variant
//! (f32 cells in the kernel's order); the published kernel sums in `f64`, so its
//! listed f32 weights and draws rebuild `D` to 1e-5 relative.

use std::path::Path;

use quadraster::inspect::inspect;
use quadraster::raster::CullMode;
use quadraster::scene::Scene;
use quadraster::shading::glints::GlintMethod;
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::views::Quantity;

fn with_method(mut s: Scene, method: GlintMethod) -> Scene {
    for m in &mut s.materials {
        if let Some(g) = &mut m.glints {
            g.method = method;
        }
    }
    s
}

fn brushed_sphere(elongated: bool, filter: SpecularAa) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/glints/brushed_sphere.toml");
    let mut s = Scene::from_toml_file(&path).unwrap();
    s.width = 48;
    s.height = 36;
    for m in &mut s.materials {
        if let Some(g) = &mut m.glints {
            g.elongated_cells = elongated;
        }
    }
    s.set_specular_aa(filter);
    with_method(s, GlintMethod::ZirrKaplanyan16Stable)
}

/// Over a grid of pixels, the lanes with glints whose listed cells rebuild `D`
/// exactly, and those that do not.
fn rebuilt(scene: &Scene) -> (usize, usize, usize) {
    rebuilt_within(scene, 0.0)
}

/// [`rebuilt`] with `D` rebuilt to `rel` relative (0: bit for bit).
fn rebuilt_within(scene: &Scene, rel: f32) -> (usize, usize, usize) {
    let (mut exact, mut wrong, mut lit) = (0, 0, 0);
    for y in (2..scene.height).step_by(5) {
        for x in (2..scene.width).step_by(5) {
            let r = inspect(scene, x, y, Quantity::UvX, CullMode::None).unwrap();
            // The lane colours listed are the shader's: the last quad that wrote the
            // pixel lists the pixel's final colour, bit for bit.
            let lane = ((x & 1) + 2 * (y & 1)) as usize;
            if let Some(last) = r.quads.iter().rev().find(|q| q.lanes[lane].live) {
                let c = last.lanes[lane].color;
                let f = r.final_color;
                assert_eq!(c.map(f32::to_bits), [f[0], f[1], f[2]].map(f32::to_bits));
            }
            for q in &r.quads {
                for lane in &q.lanes {
                    let Some(d) = lane.glint_d else { continue };
                    if lane.glint_cells.is_empty() {
                        continue;
                    }
                    let (mut sum, mut wsum) = (0.0f32, 0.0f32);
                    for c in &lane.glint_cells {
                        sum += c.weight * c.d;
                        wsum += c.weight;
                    }
                    let mean = if wsum > 0.0 { sum / wsum } else { d };
                    lit += (d > 0.0) as usize;
                    if mean.to_bits() == d.to_bits() || (mean - d).abs() <= rel * d.abs() {
                        exact += 1;
                    } else {
                        wrong += 1;
                    }
                }
            }
        }
    }
    (exact, wrong, lit)
}

#[test]
fn listed_cells_rebuild_the_lane_d_exactly() {
    for (elongated, filter) in [
        (false, SpecularAa::None),
        (true, SpecularAa::None),
        (
            false,
            SpecularAa::Tokuyoshi21 {
                axis_aligned: false,
            },
        ),
        (
            true,
            SpecularAa::Tokuyoshi21 {
                axis_aligned: false,
            },
        ),
    ] {
        let (exact, wrong, lit) = rebuilt(&brushed_sphere(elongated, filter));
        println!("elongated {elongated}, {filter:?}: {exact} exact, {wrong} not, {lit} with D > 0");
        assert!(lit >= 10, "too few lit lanes to test ({lit})");
        assert_eq!(
            wrong, 0,
            "elongated {elongated}, {filter:?}: {wrong} lanes' cells do not rebuild D"
        );
    }
}

/// With a normal map (`scenes/glints/sand_ripples.toml`) the listed cells, redrawn in
/// the map's frame with its variance in `D_g`, rebuild the `D` the inspector reports.
/// (That this `D` is the shader's rests on both calling the same `normal_mapped`; the
/// shader's `D` is not observable here.)
#[test]
fn listed_cells_rebuild_the_lane_d_with_a_normal_map() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/glints/sand_ripples.toml");
    let mut s = Scene::from_toml_file(&path).unwrap();
    s.width = 96;
    s.height = 54;
    let s = with_method(s, GlintMethod::ZirrKaplanyan16Stable);
    let (exact, wrong, lit) = rebuilt(&s);
    println!("normal map: {exact} exact, {wrong} not, {lit} with D > 0");
    assert!(lit >= 10, "too few lit lanes to test ({lit})");
    assert_eq!(wrong, 0, "{wrong} lanes' cells do not rebuild D");
}

/// `--view glint-count` shows, per pixel, the sum of the counts the inspector lists.
#[test]
fn count_view_sums_the_listed_counts() {
    use quadraster::render::{render, RenderOptions};
    use quadraster::views::View;
    let scene = brushed_sphere(false, SpecularAa::None);
    let opts = RenderOptions {
        view: View::GlintCount,
        ..RenderOptions::default()
    };
    let r = render(&scene, &opts).unwrap();
    let (mut checked, mut drawn) = (0, 0);
    for y in (2..scene.height).step_by(3) {
        for x in (2..scene.width).step_by(3) {
            let px = r.data.pixels[(y * scene.width + x) as usize];
            if px[3] == 0.0 {
                continue;
            }
            let rep = inspect(&scene, x, y, Quantity::UvX, CullMode::None).unwrap();
            let lane = ((x & 1) + 2 * (y & 1)) as usize;
            let last = rep.quads.iter().rev().find(|q| q.lanes[lane].live).unwrap();
            let sum: f32 = last.lanes[lane].glint_cells.iter().map(|c| c.count).sum();
            assert_eq!(px[0].to_bits(), sum.to_bits(), "pixel ({x}, {y})");
            checked += 1;
            drawn += (sum > 0.0) as usize;
        }
    }
    assert!(
        checked >= 10 && drawn >= 3,
        "{checked} pixels, {drawn} with counts"
    );
    // A scene without glints is a clear error naming the view.
    let plain =
        Scene::from_toml_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/teapot.toml"))
            .unwrap();
    let e = render(&plain, &opts).unwrap_err().to_string();
    assert!(e.contains("glint-count"), "{e}");
}

#[test]
fn listed_cells_rebuild_the_published_lane_d() {
    for filter in [
        SpecularAa::None,
        SpecularAa::Tokuyoshi21 {
            axis_aligned: false,
        },
    ] {
        let s = with_method(brushed_sphere(false, filter), GlintMethod::ZirrKaplanyan16);
        let (close, wrong, lit) = rebuilt_within(&s, 1e-5);
        println!("published, {filter:?}: {close} within 1e-5, {wrong} not, {lit} with D > 0");
        assert!(lit >= 10, "too few lit lanes to test ({lit})");
        assert_eq!(
            wrong, 0,
            "{filter:?}: {wrong} lanes' cells do not rebuild D"
        );
    }
}
