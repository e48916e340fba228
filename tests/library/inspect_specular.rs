//! The inspector's specular filter record: what the filter reads and returns per lane.
//! Unfiltered, the output is the input bit for bit; filtered (Tokuyoshi & Kaplanyan
//! 2021 on the default scene's floor), the lobe only widens, and does where the half
//! vector varies over the quad.

use crate::common;

use quadraster::inspect::inspect;
use quadraster::raster::CullMode;
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::views::Quantity;

#[test]
fn the_filter_record_is_the_input_unfiltered_and_wider_filtered() {
    let mut scene = common::load_scene("default.toml");
    scene.set_specular_aa("tokuyoshi21".parse::<SpecularAa>().unwrap());
    // The floor, near the bottom of the image.
    let (x, y) = (scene.width / 2, scene.height - 20);
    let filtered = inspect(&scene, x, y, Quantity::UvX, CullMode::None).unwrap();
    assert!(!filtered.quads.is_empty(), "the floor is at ({x}, {y})");
    let mut widened = 0;
    for q in &filtered.quads {
        assert_eq!(q.specular_aa, "tokuyoshi21");
        for l in q.lanes.iter().filter(|l| l.live) {
            let s = l.specular.expect("a lit scene has a filter record");
            assert!(s.filtered[0] >= s.alpha2[0] && s.filtered[2] >= s.alpha2[2]);
            widened += (s.filtered[0] > s.alpha2[0] || s.filtered[2] > s.alpha2[2]) as usize;
        }
    }
    assert!(widened > 0, "the half vector's derivatives widen some lane");

    scene.set_specular_aa(SpecularAa::None);
    let plain = inspect(&scene, x, y, Quantity::UvX, CullMode::None).unwrap();
    for q in &plain.quads {
        assert_eq!(q.specular_aa, "none");
        for l in &q.lanes {
            let s = l.specular.expect("a lit scene has a filter record");
            assert_eq!(s.filtered.map(f32::to_bits), s.alpha2.map(f32::to_bits));
        }
    }
}
