//! The inspector draws only the clicked pixel's quad (`inspect::inspect_prepared`,
//! `Renderer::inspect`): its final colour must be the colour frame's pixel bit for bit,
//! on plain, textured, normal-mapped and glint scenes, at pixels spread over the image,
//! on tile borders and corners, and at the image's last row and column (edge tiles).

use crate::common;

use quadraster::inspect::inspect_prepared;
use quadraster::raster::CullMode;
use quadraster::render::{RenderOptions, Renderer};
use quadraster::target::{Image, TILE_SIZE};
use quadraster::views::Quantity;

/// The pixels checked on a `w` x `h` image: a 7x5 grid of spread pixels, both sides
/// of every tile border the grid's rows cross, and the four corners.
fn pixels(w: u32, h: u32) -> Vec<(u32, u32)> {
    let mut v = Vec::new();
    for j in 0..5 {
        for i in 0..7 {
            v.push(((2 * i + 1) * w / 14 + i, (2 * j + 1) * h / 10 + j));
        }
    }
    let y = h / 2;
    for x in (TILE_SIZE..w).step_by(TILE_SIZE as usize) {
        v.extend([(x - 1, y), (x, y), (x, y.saturating_sub(1) & !1)]);
    }
    let x = w / 3;
    for y in (TILE_SIZE..h).step_by(TILE_SIZE as usize) {
        v.extend([(x, y - 1), (x, y)]);
    }
    v.extend([(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1)]);
    v.into_iter()
        .map(|(x, y)| (x.min(w - 1), y.min(h - 1)))
        .collect()
}

fn check(name: &str, size: Option<(u32, u32)>) {
    let mut scene = common::load_scene(name);
    if let Some((w, h)) = size {
        scene.width = w;
        scene.height = h;
    }
    let mut r = Renderer::new(&scene).unwrap();
    let mut frame = Image::new(1, 1, [0.0; 4]);
    r.render_into(&RenderOptions::default(), &mut frame)
        .unwrap();
    let mut shaded = 0;
    for (x, y) in pixels(scene.width, scene.height) {
        let want = frame.get(x, y).map(f32::to_bits);
        let kept = r
            .inspect(x, y, Quantity::UvX, CullMode::None, Some(2))
            .unwrap();
        assert_eq!(
            kept.final_color.map(f32::to_bits),
            want,
            "{name} ({x}, {y}): Renderer::inspect's colour is not the frame's"
        );
        let fresh = inspect_prepared(r.prepared(), x, y, Quantity::UvX, CullMode::None).unwrap();
        assert_eq!(
            fresh.final_color.map(f32::to_bits),
            want,
            "{name} ({x}, {y})"
        );
        assert_eq!(fresh.final_depth.to_bits(), kept.final_depth.to_bits());
        assert_eq!(fresh.quads.len(), kept.quads.len());
        // A pixel whose colour is not the background was written by a recorded quad.
        if kept.final_depth < 1.0 {
            assert!(
                kept.quads.iter().any(|q| q.lanes.iter().any(|l| l.live)),
                "{name} ({x}, {y}): drawn, but no live lane recorded"
            );
            shaded += 1;
        }
    }
    assert!(shaded > 5, "{name}: only {shaded} of the pixels were drawn");
}

#[test]
fn tile_report_equals_the_frame_default_and_textured() {
    check("default.toml", None);
    check("checker_plane.toml", None);
    check("teapot.toml", Some((320, 240)));
}

#[test]
fn tile_report_equals_the_frame_normal_mapped() {
    check("specular/normal_mapped.toml", None);
    check("specular/tiny_triangles.toml", None);
}

#[test]
fn tile_report_equals_the_frame_glints() {
    check("glints/sand_ripples.toml", None);
    check("glints/brushed_sphere.toml", Some((240, 180)));
    check("glints/snow_plane.toml", Some((320, 180)));
    check("glints/snow_plane_db23.toml", Some((320, 180)));
}

/// A mesh that crosses the near plane and the guard band (clipped triangles are
/// never left out of a tile's setup): the car's grazing view, small.
#[test]
fn tile_report_equals_the_frame_clipped_mesh() {
    check("glints/car_grooves_grazing.toml", Some((256, 144)));
}
