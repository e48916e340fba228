//! The shipped scenes load, bare OBJs are framed, and the camera matrix is the
//! exact wgpu-convention product.

use std::path::Path;

use glam::{Mat4, Vec3};
use quadraster::scene::{self, Camera, Light, Scene};

#[test]
fn every_scene_in_scenes_loads() {
    let mut count = 0;
    for entry in std::fs::read_dir("scenes").unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let s = scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(!s.objects.is_empty(), "{}", path.display());
            assert!(!s.lights.is_empty());
            assert!(matches!((s.width, s.height), (320, 240) | (640, 480)));
            for o in &s.objects {
                assert!(o.material < s.materials.len());
                assert_eq!(o.mesh.normals.len(), o.mesh.positions.len());
                assert!(o
                    .mesh
                    .indices
                    .iter()
                    .all(|&i| (i as usize) < o.mesh.positions.len()));
            }
            s.camera.validate().unwrap();
            count += 1;
        }
    }
    assert!(count >= 4, "found {count} scenes");
}

#[test]
fn default_scene_contents() {
    let s = scene::load(Path::new("scenes/default.toml")).unwrap();
    assert_eq!((s.width, s.height), (640, 480));
    assert_eq!(s.objects.len(), 4);
    assert_eq!(s.lights.len(), 2);
    assert!(s.lights.iter().all(|l| matches!(l, Light::Point { .. })));
    let floor = &s.materials[s.objects[0].material];
    assert_eq!(floor.name, "floor");
    assert_eq!(
        floor.base_color_texture.as_deref(),
        Some(Path::new("scenes/textures/checker.png"))
    );
    // perceptual 0.8 -> alpha 0.64
    assert!((floor.roughness - 0.64).abs() < 1e-6);
    assert_eq!(s.objects[1].mesh.triangle_count(), 3674);
    // What the scene is for: filtered highlights and a glint material.
    assert!(s.materials.iter().any(|m| m.glints.is_some()));
    assert!(s
        .materials
        .iter()
        .any(|m| m.specular_aa != quadraster::shading::specular_aa::SpecularAa::None));
}

#[test]
fn defaults_when_a_scene_states_nothing() {
    let s = Scene::from_toml_str("[[objects]]\nshape = \"sphere\"\n", Path::new("x.toml")).unwrap();
    assert_eq!((s.width, s.height), (640, 480));
    assert_eq!(s.background, Vec3::new(0.02, 0.02, 0.03));
    assert_eq!(s.ambient, Vec3::splat(0.03));
    assert_eq!(s.lights, vec![Light::default_directional()]);
    assert_eq!(s.materials.len(), 1);
    assert_eq!(s.materials[0], quadraster::scene::Material::default());
    assert_eq!(
        s.camera,
        Camera::frame_bounds(Vec3::splat(-1.0), Vec3::splat(1.0), 640.0 / 480.0)
    );
}

#[test]
fn transform_is_translate_rotate_scale() {
    let s = Scene::from_toml_str(
        "[[objects]]\nshape = \"cube\"\ntranslate = [1, 2, 3]\nrotate_degrees = [10, 20, 30]\nscale = [1, 2, 3]\n",
        Path::new("x.toml"),
    )
    .unwrap();
    let expected = Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0))
        * Mat4::from_rotation_z(30f32.to_radians())
        * Mat4::from_rotation_y(20f32.to_radians())
        * Mat4::from_rotation_x(10f32.to_radians())
        * Mat4::from_scale(Vec3::new(1.0, 2.0, 3.0));
    assert_eq!(s.objects[0].transform, expected);
}

#[test]
fn meshes_are_shared_between_objects() {
    let s = Scene::from_toml_str(
        "[[objects]]\nmesh = \"meshes/bunny.obj\"\n[[objects]]\nmesh = \"meshes/bunny.obj\"\ntranslate = [2, 0, 0]\n",
        Path::new("scenes/inline.toml"),
    )
    .unwrap();
    assert!(std::sync::Arc::ptr_eq(
        &s.objects[0].mesh,
        &s.objects[1].mesh
    ));
}

#[test]
fn view_proj_is_the_exact_wgpu_product() {
    let c = Camera {
        eye: Vec3::new(1.3, 2.1, 4.7),
        target: Vec3::new(-0.2, 0.4, 0.1),
        up: Vec3::Y,
        fov_y_degrees: 47.5,
        near: 0.07,
        far: 123.0,
    };
    let aspect = 640.0 / 480.0;
    let expected = Mat4::perspective_rh(47.5f32.to_radians(), aspect, 0.07, 123.0)
        * Mat4::look_at_rh(c.eye, c.target, c.up);
    assert_eq!(c.view_proj(aspect), expected);
}

#[test]
fn bare_obj_is_framed_inside_the_viewport() {
    let s = scene::load(Path::new("scenes/meshes/bunny.obj")).unwrap();
    assert_eq!((s.width, s.height), (800, 600));
    assert_eq!(s.lights.len(), 1);
    assert_eq!(s.camera.fov_y_degrees, 45.0);
    let vp = s.camera.view_proj(s.aspect());
    let mut extent = 0.0f32;
    for o in &s.objects {
        for &p in &o.mesh.positions {
            let clip = vp * o.transform * p.extend(1.0);
            assert!(clip.w > 0.0);
            let ndc = clip.truncate() / clip.w;
            assert!(ndc.x.abs() <= 1.0 && ndc.y.abs() <= 1.0, "{p} -> {ndc}");
            assert!((0.0..=1.0).contains(&ndc.z), "depth {}", ndc.z);
            extent = extent.max(ndc.y.abs());
        }
    }
    // And it is not a speck: the bunny fills a good part of the view.
    assert!(extent > 0.4, "extent {extent}");
}

#[test]
fn sponza_loads_with_the_documented_triangle_count() {
    // The committed, gzip-compressed copy (scenes/meshes/README.md): a missing or
    // unreadable file fails here with its name.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/meshes/sponza.obj.gz");
    let parts = scene::load_obj(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let tris: usize = parts.iter().map(|p| p.mesh.triangle_count()).sum();
    assert_eq!(tris, 76_154);
    // Sponza mixes faces with and without uvs; the textured ones keep theirs.
    for p in &parts {
        assert_eq!(p.mesh.uvs.len(), p.mesh.positions.len());
        assert!(p.mesh.uvs.iter().all(|uv| uv.is_finite()));
        assert!(p.mesh.uvs.iter().any(|uv| *uv != glam::Vec2::ZERO));
        assert!(p.mesh.normals.iter().all(|n| n.is_finite()));
    }
}

#[test]
fn meshes_stay_shared_when_tangents_are_attached() {
    // An anisotropic material needs tangents: they are made once for the shared mesh.
    let s = Scene::from_toml_str(
        "[[materials]]\nname = \"brushed\"\nanisotropic_roughness = [0.05, 0.3]\n\
         [[objects]]\nmesh = \"meshes/bunny.obj\"\nmaterial = \"brushed\"\n\
         [[objects]]\nmesh = \"meshes/bunny.obj\"\nmaterial = \"brushed\"\ntranslate = [2, 0, 0]\n",
        Path::new("scenes/inline.toml"),
    )
    .unwrap();
    let m = &s.objects[0].mesh;
    assert_eq!(m.tangents.len(), m.positions.len());
    assert!(std::sync::Arc::ptr_eq(m, &s.objects[1].mesh));
}

#[test]
fn gzipped_obj_loads_as_the_plain_file() {
    // bunny.obj compressed into a temp dir: the same meshes through load_obj, and the
    // same scene through scene::load of the bare `.obj.gz` (as `.obj` is loaded).
    use std::io::Write;
    let plain = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/meshes/bunny.obj");
    let text = std::fs::read(&plain).unwrap();
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    gz.write_all(&text).unwrap();
    let dir = std::env::temp_dir().join(format!("scene-load-gz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let packed = dir.join("bunny.obj.gz");
    std::fs::write(&packed, gz.finish().unwrap()).unwrap();

    let a = scene::load_obj(&plain).unwrap();
    let b = scene::load_obj(&packed).unwrap();
    assert_eq!(a.len(), b.len());
    for (a, b) in a.iter().zip(&b) {
        assert!(a.mesh == b.mesh, "the compressed copy loads another mesh");
    }
    let sa = scene::load(&plain).unwrap();
    let sb = scene::load(&packed).unwrap();
    assert_eq!(sa.camera, sb.camera);
    assert_eq!(sa.objects.len(), sb.objects.len());
    // A file named .obj.gz that is not gzip data is read as plain text (it is one).
    std::fs::write(&packed, &text).unwrap();
    assert!(scene::load(&packed).is_ok());
    // Truncated gzip data is an error naming the file.
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    gz.write_all(&text).unwrap();
    let data = gz.finish().unwrap();
    std::fs::write(&packed, &data[..data.len() / 2]).unwrap();
    let e = scene::load(&packed).unwrap_err().to_string();
    assert!(e.contains("bunny.obj.gz") && e.contains("gzip"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn every_scene_file_loads_from_inside_the_repository() {
    // Every scene under scenes/ (any depth) loads, so no scene, test or bench can meet
    // a missing mesh or texture; and every file a scene reads lies inside this
    // checkout (no sibling folder, no absolute path of one machine).
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .canonicalize()
        .unwrap();
    let mut dirs = vec![root.join("scenes")];
    let mut scenes = Vec::new();
    while let Some(dir) = dirs.pop() {
        for e in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "toml") {
                scenes.push(p);
            }
        }
    }
    scenes.sort();
    assert!(scenes.len() >= 30, "only {} scene files", scenes.len());
    let mut meshes = 0;
    for path in &scenes {
        let s = scene::load(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        for f in quadraster::render::scene_files(&s) {
            let full = f
                .canonicalize()
                .unwrap_or_else(|e| panic!("{}: {}: {e}", path.display(), f.display()));
            assert!(
                full.starts_with(&root),
                "{} reads {}, outside the repository",
                path.display(),
                full.display()
            );
            meshes += f.to_string_lossy().contains(".obj") as usize;
        }
    }
    assert!(meshes >= 10, "{meshes} mesh references");
}
