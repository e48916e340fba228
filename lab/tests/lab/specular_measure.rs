//! What the study found about Kaplanyan et al. 2016's clamp on curved metal, kept as a
//! check: on `scenes/spheres.toml` (GGX, a gold metal sphere among dielectrics) the
//! seed's clamp of 0.7 lets the slope-space rectangle grow where `h.n -> 0` at the
//! silhouettes and over-widens the lobe (alpha'^2 up to alpha^2 + 0.98), so its error
//! against a supersampled unfiltered reference is larger than with a clamp of 0.3 or
//! with Tokuyoshi & Kaplanyan 2021 (measured at 160x120 against 16 spp: RMSE none
//! 0.0260, clamp 0.7 0.0321, clamp 0.3 0.0260, tokuyoshi21 0.0176). Full numbers per method:
//! `quadraster chart scenes/spheres.toml`.

use crate::common;

use quadraster::render::{render, RenderOptions};
use quadraster::shading::specular_aa::SpecularAa;
use quadraster_lab::metrics::rmse;
use quadraster_lab::reference::{render_supersampled, CacheDir, ReferenceOptions};

#[test]
fn kaplanyan_clamp_of_0_7_over_filters_curved_metal() {
    let mut scene = common::load_scene("spheres.toml");
    scene.width = 160;
    scene.height = 120;
    let reference = render_supersampled(
        &scene,
        &ReferenceOptions {
            spp: 16,
            cache: CacheDir::Off,
            ..ReferenceOptions::default()
        },
    )
    .unwrap();
    let error = |aa: SpecularAa| {
        let mut s = scene.clone();
        s.set_specular_aa(aa);
        let img = render(&s, &RenderOptions::default()).unwrap().data;
        rmse(&img, &reference).unwrap()
    };
    let c07 = error(SpecularAa::Kaplanyan16 { clamp: 0.7 });
    let c03 = error(SpecularAa::Kaplanyan16 { clamp: 0.3 });
    let t21 = error(SpecularAa::Tokuyoshi21 {
        axis_aligned: false,
    });
    let none = error(SpecularAa::None);
    println!(
        "RMSE: none {none:.5}, kaplanyan16 c=0.7 {c07:.5}, c=0.3 {c03:.5}, tokuyoshi21 {t21:.5}"
    );
    assert!(
        c07 > c03,
        "clamp 0.7 ({c07}) should err more than 0.3 ({c03})"
    );
    assert!(
        c07 > t21,
        "clamp 0.7 ({c07}) should err more than tokuyoshi21 ({t21})"
    );
}
