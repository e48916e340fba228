//! The example shader of `docs/wgsl.md` compiles and draws: a lit checkerboard on the
//! spheres scene, with the cells under the cutoff discarded.

use std::path::PathBuf;

use quadraster::raster::{DrawOptions, PipelineState};
use quadraster::render::{self, PreparedScene};
use quadraster::target::Target;
use quadraster_wgsl::WgslShader;

fn example() -> String {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let doc = std::fs::read_to_string(root.join("docs/wgsl.md")).unwrap();
    let start = doc.find("```wgsl\n").expect("a wgsl block") + "```wgsl\n".len();
    let len = doc[start..].find("```").unwrap();
    doc[start..start + len].to_string()
}

#[test]
fn the_documented_example_draws_and_discards() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut scene = quadraster::scene::load(&root.join("scenes/spheres.toml")).unwrap();
    (scene.width, scene.height) = (96, 72);
    let ctx = PreparedScene::new(&scene).unwrap();
    let mut s = WgslShader::new("docs/wgsl.md", &example()).unwrap_or_else(|e| panic!("{e}"));
    let l = glam::Vec3::new(0.4, 1.0, 0.6).normalize();
    s.set_f32(0, 0, "to_light", &l.to_array()).unwrap();
    s.set_f32(0, 0, "cells", &[8.0]).unwrap();
    s.set_f32(0, 0, "albedo", &[0.9, 0.85, 0.7]).unwrap();
    let draw = |cutoff: f32| {
        let mut s = s.clone();
        s.set_f32(0, 0, "cutoff", &[cutoff]).unwrap();
        let mut t = Target::new(96, 72, [0.0; 4]);
        let stats = render::draw_scene(
            &ctx,
            &mut t,
            &PipelineState::default(),
            |_| &s,
            DrawOptions::default(),
        )
        .unwrap();
        s.take_error().unwrap();
        (stats.quads.live_lanes, t.resolve_color().pixels)
    };
    let (all, image) = draw(-1.0);
    let (some, _) = draw(0.5);
    assert!(all > 2000, "{all} lanes written");
    // About half the checker is under the cutoff.
    assert!(some < all * 3 / 4 && some > all / 4, "{some} of {all}");
    assert!(image.iter().any(|p| p[0] > 0.5) && image.iter().any(|p| p[0] > 0.0 && p[0] < 0.2));
}
