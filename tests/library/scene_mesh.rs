//! Normals, flat shading, tangents and the procedural shapes.

use std::path::Path;

use glam::{Vec2, Vec3};
use quadraster::scene::{load_obj, primitives, Mesh};

fn bunny() -> Mesh {
    let mut parts = load_obj(Path::new("scenes/meshes/bunny.obj")).unwrap();
    assert_eq!(parts.len(), 1);
    parts.remove(0).mesh
}

fn face_normal(m: &Mesh, t: &[u32]) -> Vec3 {
    let [a, b, c] = [0, 1, 2].map(|k| m.positions[t[k] as usize]);
    (b - a).cross(c - a).normalize()
}

#[test]
fn bunny_smooth_normals_are_unit_and_finite() {
    let m = bunny();
    assert_eq!(m.triangle_count(), 3674);
    assert_eq!(m.normals.len(), m.positions.len());
    assert!(m.uvs.is_empty());
    for n in &m.normals {
        assert!(n.is_finite());
        assert!((n.length() - 1.0).abs() < 1e-5, "{n}");
    }
    // Smooth normals agree with the faces around them (the bunny is closed-ish).
    let mut agree = 0;
    for t in m.indices.chunks_exact(3) {
        let f = face_normal(&m, t);
        if t.iter().all(|&i| m.normals[i as usize].dot(f) > 0.0) {
            agree += 1;
        }
    }
    assert!(agree as f32 > 0.97 * m.triangle_count() as f32, "{agree}");
}

#[test]
fn flat_normals_are_per_face() {
    let mut m = bunny();
    m.make_flat();
    assert_eq!(m.positions.len(), 3 * 3674);
    assert_eq!(m.normals.len(), m.positions.len());
    for t in m.indices.chunks_exact(3) {
        let f = face_normal(&m, t);
        for &i in t {
            assert!((m.normals[i as usize] - f).length() < 1e-5);
        }
    }
}

fn check_tangents(m: &Mesh) {
    assert_eq!(m.tangents.len(), m.positions.len());
    for (t, n) in m.tangents.iter().zip(&m.normals) {
        assert!(t.is_finite());
        assert!((t.truncate().length() - 1.0).abs() < 1e-4, "{t}");
        assert!(t.truncate().dot(*n).abs() < 1e-4, "{t} vs {n}");
        assert!(t.w == 1.0 || t.w == -1.0);
    }
}

#[test]
fn tangents_are_orthogonal_to_normals() {
    for mut m in [
        primitives::sphere(1.0, 24),
        primitives::plane(3.0, 4),
        primitives::cube(2.0),
        bunny(), // no uvs: any perpendicular tangent
    ] {
        m.ensure_tangents();
        check_tangents(&m);
    }
    // On the plane the tangent follows +u = +x; +v runs along +z, opposite to
    // cross(n, t) = -z, so w = -1 (uv origin top-left, as in wgpu and glTF).
    let mut p = primitives::plane(1.0, 1);
    p.generate_tangents();
    for t in &p.tangents {
        assert!((t.truncate() - Vec3::X).length() < 1e-6);
        assert_eq!(t.w, -1.0);
    }
    // Mirrored uvs flip the handedness.
    for uv in &mut p.uvs {
        uv.x = 1.0 - uv.x;
    }
    p.generate_tangents();
    for t in &p.tangents {
        assert!((t.truncate() + Vec3::X).length() < 1e-6);
        assert_eq!(t.w, 1.0);
    }
}

#[test]
fn degenerate_input_never_gives_nan() {
    let mut m = Mesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0, Vec3::new(5.0, 5.0, 5.0)],
        uvs: vec![Vec2::ZERO; 4],
        indices: vec![0, 1, 2, 0, 1, 7],
        ..Mesh::default()
    };
    m.generate_smooth_normals();
    assert_eq!(m.normals, vec![Vec3::Y; 4]);
    m.generate_tangents();
    check_tangents(&m);
    m.make_flat();
    assert!(m.normals.iter().all(|n| n.is_finite()));
}

#[test]
fn primitives_face_outwards() {
    for m in [
        primitives::sphere(0.5, 16),
        primitives::cube(1.0),
        primitives::plane(2.0, 3),
    ] {
        assert_eq!(m.normals.len(), m.positions.len());
        assert_eq!(m.uvs.len(), m.positions.len());
        for t in m.indices.chunks_exact(3) {
            let f = face_normal(&m, t);
            for &i in t {
                assert!(m.normals[i as usize].dot(f) > 0.5, "winding");
            }
        }
        for uv in &m.uvs {
            assert!(uv.cmpge(Vec2::ZERO).all() && uv.cmple(Vec2::ONE).all());
        }
    }
    let plane = primitives::plane(10.0, 2);
    assert_eq!(plane.triangle_count(), 8);
    assert_eq!(
        plane.bounds(),
        Some((Vec3::new(-5.0, 0.0, -5.0), Vec3::new(5.0, 0.0, 5.0)))
    );
    let sphere = primitives::sphere(2.0, 32);
    assert!(sphere
        .positions
        .iter()
        .all(|p| (p.length() - 2.0).abs() < 1e-5));
    assert_eq!(primitives::cube(1.0).triangle_count(), 12);
}

#[test]
fn multi_material_obj_splits_and_imports_mtl() {
    let parts = load_obj(Path::new("tests/fixtures/two_materials.obj")).unwrap();
    assert_eq!(parts.len(), 2);
    let red = parts[0].material.as_ref().unwrap();
    assert_eq!(red.name, "red_glossy");
    assert_eq!(red.base_color, Vec3::new(0.8, 0.1, 0.1));
    assert!((red.specular - 0.4).abs() < 1e-6);
    assert!((red.roughness - 0.02f32.sqrt()).abs() < 1e-6); // sqrt(2 / (98 + 2))
    assert_eq!(red.base_color_texture, None);
    // The hexagon (4 triangles) and the extra triangle, from both usemtl runs.
    assert_eq!(parts[0].mesh.triangle_count(), 5);
    assert!(parts[0].mesh.uvs.is_empty());
    let wood = parts[1].material.as_ref().unwrap();
    assert_eq!(wood.roughness, 1.0); // Ns 0: the roughest
    assert_eq!(
        wood.base_color_texture.as_deref(),
        Some(Path::new("tests/fixtures/textures/wood.png"))
    );
    let m = &parts[1].mesh;
    assert_eq!(m.triangle_count(), 2);
    // uvs flipped to a top-left origin.
    assert_eq!(m.uvs.len(), 4);
    assert!(m.uvs.contains(&Vec2::new(0.0, 1.0)) && m.uvs.contains(&Vec2::new(1.0, 0.0)));
    assert!(m.normals.iter().all(|n| (*n - Vec3::Z).length() < 1e-6));

    // Mixed in one material: corners without vt get (0, 0), the rest keep theirs.
    let mixed = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0.25 0.75\nvt 0.5 0.75\nvt 0.5 1\n\
                 f 1 2 4\nf 2/1 3/2 4/3\n";
    let parts = quadraster::scene::load_obj_from_str(mixed, Path::new("mixed.obj")).unwrap();
    let m = &parts[0].mesh;
    assert_eq!(m.uvs.len(), m.positions.len());
    let uv_of = |p: Vec3, uv: Vec2| {
        (0..m.positions.len()).any(|i| m.positions[i] == p && (m.uvs[i] - uv).length() < 1e-6)
    };
    assert!(uv_of(Vec3::ZERO, Vec2::ZERO));
    assert!(uv_of(Vec3::X, Vec2::new(0.25, 0.25)));
    assert!(uv_of(Vec3::new(1.0, 1.0, 0.0), Vec2::new(0.5, 0.25)));
    assert!(uv_of(Vec3::Y, Vec2::new(0.5, 0.0)));

    let e = load_obj(Path::new("tests/fixtures/missing_mtl.obj")).unwrap_err();
    assert!(
        e.to_string().starts_with(
            "tests/fixtures/missing_mtl.obj:1: material library \"missing.mtl\" not found"
        ),
        "{e}"
    );
}

#[test]
fn scene_objects_use_mtl_materials_unless_overridden() {
    use quadraster::scene::Scene;
    let s = Scene::from_toml_str(
        "[[objects]]\nmesh = \"two_materials.obj\"\n\
         [[objects]]\nmesh = \"two_materials.obj\"\nmaterial = \"m\"\n\
         [[materials]]\nname = \"m\"\n",
        Path::new("tests/fixtures/inline.toml"),
    )
    .unwrap();
    assert_eq!(s.objects.len(), 4);
    let names: Vec<&str> = s
        .objects
        .iter()
        .map(|o| s.materials[o.material].name.as_str())
        .collect();
    assert_eq!(names, ["red_glossy", "wood", "m", "m"]);
}
