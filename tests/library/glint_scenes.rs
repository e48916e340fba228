//! The glint table's scenes (`scenes/glints/`, see `lab/examples/glint_table.rs`): each
//! loads and renders at 64x36 with both glint methods and no NaN or infinite value, a glint scene renders bit-identically on 1, 2 and 16 threads
//! (with and without NDF filtering), and the talk's scenes at 192x108 match their
//! goldens (`golden/glints-*.png`, compared exactly; `QUADRASTER_UPDATE_GOLDEN=1`
//! writes them).

use std::path::{Path, PathBuf};

use quadraster::render::FrameOptions;
use quadraster::render::{render, RenderOptions};
use quadraster::resolve::to_rgb8;
use quadraster::scene::Scene;
use quadraster::shading::glints::GlintMethod;
use quadraster::shading::specular_aa::SpecularAa;

/// The table's scenes, all eight (the dress is `scenes/meshes/snowden_planar_uv.obj.gz`).
const SCENES: [&str; 8] = [
    "snow_terrain",
    "snow_terrain_grazing",
    "car_grooves",
    "car_grooves_grazing",
    "fullscreen",
    "fullscreen_grazing",
    "dress",
    "dress_grazing",
];

const METHODS: [GlintMethod; 2] = [GlintMethod::ZirrKaplanyan16, GlintMethod::DeliotBelcour23];

fn path(stem: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/glints/{stem}.toml"))
}

/// The scene at 64x36 with every glint material on `method`.
fn small(stem: &str, method: GlintMethod) -> Scene {
    let mut scene = quadraster::scene::load(&path(stem)).unwrap_or_else(|e| panic!("{stem}: {e}"));
    scene.width = 64;
    scene.height = 36;
    let mut glints = 0;
    for m in &mut scene.materials {
        if let Some(g) = &mut m.glints {
            g.method = method;
            glints += 1;
        }
    }
    assert!(glints > 0, "{stem}: no glint material");
    scene
}

#[test]
fn scenes_render_finite_with_both_methods() {
    for stem in SCENES {
        for method in METHODS {
            let scene = small(stem, method);
            let r = render(&scene, &RenderOptions::default())
                .unwrap_or_else(|e| panic!("{stem} {}: {e}", method.name()));
            let bad = r
                .data
                .pixels
                .iter()
                .filter(|p| p.iter().any(|v| !v.is_finite()))
                .count();
            assert_eq!(bad, 0, "{stem} {}: {bad} non-finite pixels", method.name());
            let lit = r
                .data
                .pixels
                .iter()
                .filter(|p| p[..3].iter().any(|&v| v > 0.0))
                .count();
            assert!(lit > 0, "{stem} {}: a black image", method.name());
        }
    }
}

#[test]
fn mesh_scenes_have_their_triangle_counts() {
    for (stem, tris) in [
        ("snow_terrain", 32768),
        ("car_grooves", 32768),
        ("fullscreen", 2),
        ("dress", 109_259),
    ] {
        let scene = small(stem, GlintMethod::ZirrKaplanyan16);
        let n: usize = scene.objects.iter().map(|o| o.mesh.indices.len() / 3).sum();
        assert_eq!(n, tris, "{stem}");
        assert!(
            scene.objects.iter().all(|o| !o.mesh.uvs.is_empty()),
            "{stem}: glints need uvs"
        );
    }
}

#[test]
fn glint_scene_is_deterministic_across_thread_counts() {
    let filters = [
        SpecularAa::None,
        SpecularAa::Tokuyoshi21 {
            axis_aligned: false,
        },
    ];
    for (method, aa) in METHODS.into_iter().flat_map(|m| filters.map(|f| (m, f))) {
        let mut scene = small("snow_terrain_grazing", method);
        scene.set_specular_aa(aa);
        let bits = |threads| -> Vec<u32> {
            let r = render(
                &scene,
                &RenderOptions {
                    frame: FrameOptions {
                        threads: Some(threads),
                        ..Default::default()
                    },
                    ..RenderOptions::default()
                },
            )
            .unwrap_or_else(|e| panic!("{e}"));
            r.data
                .pixels
                .iter()
                .flat_map(|p| p.map(f32::to_bits))
                .collect()
        };
        let one = bits(1);
        assert!(
            one == bits(2) && one == bits(16),
            "{} {}: 1, 2 and 16 threads differ",
            method.name(),
            aa.name()
        );
    }
}

/// The talk's glint scenes at 192x108, each golden named `glints-SCENE-METHOD[-FILTER]`
/// (keep in step with the orphan list of `tests/library/golden_scenes.rs`): the snow terrain,
/// the grooved wheel (anisotropic: ZK16's box against DB23's ellipse grids), the
/// full-screen pass and the dress with both methods, and the wheel with NDF filtering
/// (the filtered lobe as the glints' D_g; on the rough snow it changes almost nothing).
const GOLDENS: [(&str, GlintMethod, SpecularAa); 10] = [
    (
        "snow_terrain",
        GlintMethod::ZirrKaplanyan16,
        SpecularAa::None,
    ),
    (
        "snow_terrain",
        GlintMethod::DeliotBelcour23,
        SpecularAa::None,
    ),
    (
        "car_grooves",
        GlintMethod::ZirrKaplanyan16,
        SpecularAa::None,
    ),
    (
        "car_grooves",
        GlintMethod::DeliotBelcour23,
        SpecularAa::None,
    ),
    ("fullscreen", GlintMethod::ZirrKaplanyan16, SpecularAa::None),
    ("fullscreen", GlintMethod::DeliotBelcour23, SpecularAa::None),
    ("dress", GlintMethod::ZirrKaplanyan16, SpecularAa::None),
    ("dress", GlintMethod::DeliotBelcour23, SpecularAa::None),
    // The stable variant: the image `zk16` had before the plain name became the
    // published kernel, unchanged.
    (
        "snow_terrain",
        GlintMethod::ZirrKaplanyan16Stable,
        SpecularAa::None,
    ),
    (
        "car_grooves",
        GlintMethod::ZirrKaplanyan16,
        SpecularAa::Tokuyoshi21 {
            axis_aligned: false,
        },
    ),
];

fn golden_name(stem: &str, method: GlintMethod, aa: SpecularAa) -> String {
    let m = match method {
        GlintMethod::ZirrKaplanyan16 => "zk16",
        GlintMethod::ZirrKaplanyan16Stable => "zk16-stable",
        GlintMethod::DeliotBelcour23 => "db23",
        GlintMethod::DeliotBelcour23Stable => "db23-stable",
    };
    if aa.is_none() {
        format!("glints-{stem}-{m}")
    } else {
        format!("glints-{stem}-{m}-{}", aa.name())
    }
}

#[test]
fn talk_scenes_match_their_goldens() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("golden");
    let mut failures = Vec::new();
    for (stem, method, aa) in GOLDENS {
        let mut scene = small(stem, method);
        scene.width = 192;
        scene.height = 108;
        scene.set_specular_aa(aa);
        let r = render(&scene, &RenderOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        let name = golden_name(stem, method, aa);
        if let Err(e) = quadraster::golden::check(&dir, &name, &to_rgb8(r.display(), r.encoding)) {
            failures.push(e.to_string());
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The brushed sphere at 160x120 with square cells and with cells elongated along the
/// grooves (`glint_elongated_cells`): `glints-brushed_sphere-zk16-{square,elongated}`
/// (keep in step with the orphan list of `tests/library/golden_scenes.rs`).
#[test]
fn elongated_cells_match_their_goldens() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("golden");
    let mut failures = Vec::new();
    for (elongated, suffix) in [(false, "square"), (true, "elongated")] {
        let mut scene = quadraster::scene::load(&path("brushed_sphere")).unwrap();
        scene.width = 160;
        scene.height = 120;
        for m in &mut scene.materials {
            if let Some(g) = &mut m.glints {
                g.elongated_cells = elongated;
            }
        }
        let r = render(&scene, &RenderOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        let name = format!("glints-brushed_sphere-zk16-{suffix}");
        if let Err(e) = quadraster::golden::check(&dir, &name, &to_rgb8(r.display(), r.encoding)) {
            failures.push(e.to_string());
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
