//! A kept `Renderer` switching views draws every debug view into its kept target and
//! buffers: each view must equal a fresh renderer's, and the colour frame after a
//! debug view must equal the one before it, bit for bit.

use crate::common;

use quadraster::render::{RenderOptions, Renderer};
use quadraster::target::Image;
use quadraster::views::View;

/// The size and, if any, the count of pixels whose bits differ and the first of them.
fn diff(a: &Image, b: &Image) -> Option<String> {
    if (a.width, a.height) != (b.width, b.height) {
        return Some(format!(
            "{}x{} vs {}x{}",
            a.width, a.height, b.width, b.height
        ));
    }
    let bits = |p: &[f32; 4]| p.map(f32::to_bits);
    let differ: Vec<usize> = (0..a.pixels.len())
        .filter(|&i| bits(&a.pixels[i]) != bits(&b.pixels[i]))
        .collect();
    differ.first().map(|&i| {
        format!(
            "{} pixels differ, the first ({}, {}): {:?} vs {:?}",
            differ.len(),
            i as u32 % a.width,
            i as u32 / a.width,
            a.pixels[i],
            b.pixels[i]
        )
    })
}

/// Renders `views` in turn on one kept renderer of `name` (96x64), a colour frame
/// after each.
fn check(name: &str, views: &[&str]) {
    let mut scene = common::load_scene(name);
    scene.width = 96;
    scene.height = 64;
    let mut kept = Renderer::new(&scene).unwrap();
    let color = kept.render(&RenderOptions::default()).unwrap();
    for &view_name in views {
        let view: View = view_name.parse().unwrap();
        let opts = RenderOptions::for_view(view);
        let switched = kept.render(&opts).unwrap();
        let fresh = Renderer::new(&scene).unwrap().render(&opts).unwrap();
        let what = format!("{name}, {view_name}");
        assert_eq!(diff(&switched.data, &fresh.data), None, "{what}: data");
        assert_eq!(
            diff(switched.display(), fresh.display()),
            None,
            "{what}: display"
        );
        assert_eq!(switched.legend, fresh.legend, "{what}: legend");
        let again = kept.render(&RenderOptions::default()).unwrap();
        assert_eq!(
            diff(&again.data, &color.data),
            None,
            "{what}: the colour frame after it is not the one before it"
        );
    }
}

#[test]
fn switched_views_equal_fresh_renders_and_leave_the_colour_frame_alone() {
    let common_views = [
        "depth",
        "normal",
        "uv",
        "coverage",
        "overdraw",
        "helpers",
        "quad-grid",
        "ddx-fine",
        "ddy-coarse",
        "fwidth",
    ];
    // A glint scene, so the glint views have something to draw.
    let mut glints = common_views.to_vec();
    glints.extend([
        "glint-cells",
        "glint-level",
        "glint-footprint",
        "glint-count",
    ]);
    check("glints/sand_ripples.toml", &glints);
    // Deferred shading does not take glints: its views on a specular scene.
    let mut specular = common_views.to_vec();
    specular.extend(["gbuffer-normal", "gbuffer-footprint", "deferred-edges"]);
    check("specular/silhouettes.toml", &specular);
}
