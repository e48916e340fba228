//! The scene-file fields of NDFs, anisotropy and specular antialiasing: parsing,
//! defaults, errors, and the per-scene override.

use std::path::Path;

use quadraster::scene::Scene;
use quadraster::shading::brdf::Ndf;
use quadraster::shading::specular_aa::{SpecularAa, KAPLANYAN16_CLAMP};

fn load(materials: &str) -> Result<Scene, String> {
    let text = format!("{materials}\n[[objects]]\nshape = \"cube\"\n");
    Scene::from_toml_str(&text, Path::new("t.toml")).map_err(|e| e.to_string())
}

fn material(fields: &str) -> Result<quadraster::scene::Material, String> {
    load(&format!("[[materials]]\nname = \"default\"\n{fields}\n")).map(|s| s.materials[0].clone())
}

#[test]
fn defaults_are_ggx_isotropic_unfiltered() {
    let m = material("").unwrap();
    assert_eq!(m.ndf, Ndf::Ggx);
    assert_eq!(m.anisotropic_roughness, None);
    assert_eq!(m.specular_aa, SpecularAa::None);
}

#[test]
fn every_method_parses_with_its_parameters() {
    let cases = [
        ("specular_aa = \"none\"", SpecularAa::None),
        (
            "specular_aa = \"kaplanyan16\"",
            SpecularAa::Kaplanyan16 {
                clamp: KAPLANYAN16_CLAMP,
            },
        ),
        (
            "specular_aa = \"kaplanyan16\"\nspecular_aa_clamp = 0.3",
            SpecularAa::Kaplanyan16 { clamp: 0.3 },
        ),
        ("specular_aa = \"tokuyoshi19\"", SpecularAa::Tokuyoshi19),
        (
            "specular_aa = \"tokuyoshi21\"",
            SpecularAa::Tokuyoshi21 {
                axis_aligned: false,
            },
        ),
        (
            "specular_aa = \"tokuyoshi21-axis-aligned\"",
            SpecularAa::Tokuyoshi21 { axis_aligned: true },
        ),
        ("specular_aa = \"normal-variance\"", SpecularAa::NORMAL_VARIANCE),
        (
            "specular_aa = \"normal-variance\"\nnormal_variance_sigma2 = 0.25\nnormal_variance_factor = 2",
            SpecularAa::NormalVariance {
                sigma2: 0.25,
                factor: 2.0,
            },
        ),
    ];
    for (fields, want) in cases {
        let m = material(fields).unwrap_or_else(|e| panic!("{fields}: {e}"));
        assert_eq!(m.specular_aa, want, "{fields}");
        assert_eq!(m.specular_aa.name(), fields.split('"').nth(1).unwrap());
    }
}

#[test]
fn ndf_and_anisotropic_roughness() {
    let m = material("ndf = \"beckmann\"\nanisotropic_roughness = [0.1, 0.4]").unwrap();
    assert_eq!(m.ndf, Ndf::Beckmann);
    assert_eq!(m.anisotropic_roughness, Some(glam::Vec2::new(0.1, 0.4)));
    assert!((m.roughness - 0.2).abs() < 1e-6, "geometric mean");
}

#[test]
fn bad_fields_are_errors() {
    for (fields, says) in [
        (
            "roughness = 0.3\nanisotropic_roughness = [0.1, 0.2]",
            "not both",
        ),
        (
            "perceptual_roughness = 0.3\nanisotropic_roughness = [0.1, 0.2]",
            "not both",
        ),
        ("anisotropic_roughness = [0.1, 1.5]", "between 0 and 1"),
        ("anisotropic_roughness = [0.1]", ""),
        ("ndf = \"phong\"", "ggx"),
        ("specular_aa = \"kaplanyan\"", "kaplanyan16"),
        (
            "specular_aa_clamp = 0.3",
            "only used with specular_aa = \"kaplanyan16\"",
        ),
        (
            "specular_aa = \"tokuyoshi19\"\nnormal_variance_factor = 2",
            "only used with specular_aa = \"normal-variance\"",
        ),
        (
            "specular_aa = \"kaplanyan16\"\nspecular_aa_clamp = 0",
            "positive",
        ),
        (
            "specular_aa = \"normal-variance\"\nnormal_variance_sigma2 = -1",
            "non-negative",
        ),
        ("specular_filter = \"none\"", "unknown field"),
    ] {
        let e = material(fields).expect_err(fields);
        assert!(e.contains(says), "{fields}: {e}");
    }
}

#[test]
fn set_specular_aa_overrides_every_material() {
    let mut s = load(
        "[[materials]]\nname = \"a\"\n[[materials]]\nname = \"b\"\nspecular_aa = \"tokuyoshi19\"\n",
    )
    .unwrap();
    s.set_specular_aa(SpecularAa::KAPLANYAN16);
    assert!(s
        .materials
        .iter()
        .all(|m| m.specular_aa == SpecularAa::KAPLANYAN16));
}
