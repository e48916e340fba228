//! Every way a scene can be wrong gives a message naming the file and the place.

use std::path::Path;

use quadraster::scene::{self, load_obj, Scene, SceneError};

fn toml_err(text: &str) -> String {
    match Scene::from_toml_str(text, Path::new("tests/fixtures/scene.toml")) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn assert_has(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "{msg:?} should contain {p:?}");
    }
}

#[test]
fn missing_scene_file() {
    let e = scene::load(Path::new("tests/fixtures/no_such_scene.toml")).unwrap_err();
    assert_has(
        &e.to_string(),
        &["tests/fixtures/no_such_scene.toml: cannot read scene file"],
    );
}

#[test]
fn unknown_extension() {
    let e = scene::load(Path::new("scene.gltf")).unwrap_err();
    assert_has(&e.to_string(), &["scene.gltf", ".toml or .obj"]);
}

#[test]
fn malformed_toml_names_file_and_line() {
    let msg = toml_err("width = 640\nheight = = 3\n");
    assert_has(&msg, &["tests/fixtures/scene.toml:2:"]);
}

#[test]
fn unknown_field_names_field_and_line() {
    let msg = toml_err(
        "width = 64\n\n[[materials]]\nname = \"a\"\nroughnes = 0.3\n\n[[objects]]\nshape = \"cube\"\n",
    );
    assert_has(
        &msg,
        &["tests/fixtures/scene.toml:5:1:", "roughnes", "roughness"],
    );
    let e: SceneError =
        Scene::from_toml_str("[camera]\nfov = 3\n", Path::new("s.toml")).unwrap_err();
    assert_eq!((e.line, e.column), (Some(2), Some(1)));
    assert!(e.message.contains("fov"), "{e}");
}

#[test]
fn width_out_of_range() {
    assert_has(
        &toml_err("width = 0\n"),
        &["scene.toml: width: must be between 1 and 16384, got 0"],
    );
    assert_has(
        &toml_err("width = 100000\n"),
        &["width: must be between 1 and 16384, got 100000"],
    );
    assert_has(&toml_err("height = 0\n"), &["height:"]);
}

#[test]
fn camera_eye_equals_target() {
    let msg = toml_err("[camera]\neye = [0, 0, 0]\ntarget = [0, 0, 0]\n");
    assert_has(
        &msg,
        &["scene.toml:1:1: camera: eye and target are the same point [0, 0, 0]"],
    );
    let msg = toml_err("[camera]\neye = [0, 5, 0]\ntarget = [0, 0, 0]\n");
    assert_has(&msg, &["camera: up", "parallel"]);
    let msg = toml_err("[camera]\neye = [0, 1, 5]\ntarget = [0, 0, 0]\nfov_y_degrees = 180\n");
    assert_has(&msg, &["camera: fov_y_degrees"]);
    let msg = toml_err("[camera]\neye = [0, 1, 5]\ntarget = [0, 0, 0]\nnear = 2\nfar = 1\n");
    assert_has(&msg, &["camera: need 0 < near < far"]);
}

#[test]
fn missing_mesh_file_names_path() {
    let msg = toml_err("[[objects]]\nmesh = \"meshes/nope.obj\"\n");
    assert_has(
        &msg,
        &[
            "objects[0].mesh",
            "tests/fixtures/meshes/nope.obj",
            "not found",
        ],
    );
}

#[test]
fn missing_texture_names_path() {
    let msg = toml_err("[[materials]]\nname = \"m\"\nbase_color_texture = \"nope.png\"\n");
    assert_has(&msg, &["materials[0].base_color_texture", "nope.png"]);
}

#[test]
fn malformed_obj_names_file_and_line() {
    let e = load_obj(Path::new("tests/fixtures/bad_number.obj")).unwrap_err();
    assert_eq!(e.line, Some(4));
    assert_has(
        &e.to_string(),
        &[
            "tests/fixtures/bad_number.obj:4: ",
            "\"abc\" is not a number",
        ],
    );
    // The same error surfaces through a scene file.
    let msg = toml_err("[[objects]]\nmesh = \"bad_number.obj\"\n");
    assert_has(&msg, &["bad_number.obj:4: "]);
}

#[test]
fn obj_face_index_out_of_range() {
    let e = load_obj(Path::new("tests/fixtures/bad_index.obj")).unwrap_err();
    assert_has(
        &e.to_string(),
        &["tests/fixtures/bad_index.obj:6: face index 9001 out of range (mesh has 3 positions)"],
    );
    let e = load_obj(Path::new("tests/fixtures/zero_index.obj")).unwrap_err();
    assert_has(
        &e.to_string(),
        &["zero_index.obj:4: face index 0 is invalid"],
    );
    // tobj would overflow on this one (a panic in debug builds).
    let e = load_obj(Path::new("tests/fixtures/bad_negative_vt.obj")).unwrap_err();
    assert_has(
        &e.to_string(),
        &["bad_negative_vt.obj:5: face index -2 out of range (mesh has 1 texture coordinates before this line)"],
    );
}

#[test]
fn obj_non_finite_and_missing_mtl_texture() {
    let e = load_obj(Path::new("tests/fixtures/nan_position.obj")).unwrap_err();
    assert_has(
        &e.to_string(),
        &["nan_position.obj:2: position component \"nan\" is not finite"],
    );
    let e = load_obj(Path::new("tests/fixtures/lost_texture.obj")).unwrap_err();
    assert_has(
        &e.to_string(),
        &["lost_texture.obj: material \"lost\" map_Kd: texture file tests/fixtures/nowhere.png not found"],
    );
}

#[test]
fn missing_obj_file() {
    let e = scene::load(Path::new("tests/fixtures/none.obj")).unwrap_err();
    assert_has(
        &e.to_string(),
        &["tests/fixtures/none.obj: cannot read OBJ file"],
    );
}

#[test]
fn object_errors() {
    assert_has(
        &toml_err("[[objects]]\nshape = \"cube\"\nmaterial = \"flor\"\n"),
        &["objects[0].material: unknown material \"flor\""],
    );
    assert_has(
        &toml_err("[[objects]]\nshape = \"cube\"\nmesh = \"a.obj\"\n"),
        &["objects[0].mesh: give either mesh or shape, not both"],
    );
    assert_has(
        &toml_err("[[objects]]\nscale = 2\n"),
        &["objects[0]: needs a mesh"],
    );
    assert_has(
        &toml_err("[[objects]]\nmesh = \"bad_index.obj\"\nradius = 2\n"),
        &["objects[0].radius: is not a parameter of a mesh object"],
    );
    assert_has(
        &toml_err("[[objects]]\nshape = \"sphere\"\nsize = 2\n"),
        &["objects[0].size: is not a parameter of a sphere"],
    );
    assert_has(
        &toml_err("[[objects]]\nshape = \"cube\"\nscale = 0\n"),
        &["objects[0].scale: must be finite and non-zero"],
    );
    // Errors found after parsing still point at their table.
    assert_has(
        &toml_err("width = 64\n\n[[objects]]\nshape = \"cube\"\n\n[[objects]]\nshape = \"cube\"\nmaterial = \"flor\"\n"),
        &["scene.toml:6:1: objects[1].material: unknown material \"flor\" (defined: none)"],
    );
    assert_has(
        &toml_err("[[objects]]\nshape = \"cube\"\nscale = \"big\"\n"),
        &["scene.toml:3:9: scale must be a number or [x, y, z]"],
    );
    assert_has(
        &toml_err("[[objects]]\nshape = \"pyramid\"\n"),
        &["scene.toml:2:9:", "pyramid"],
    );
}

#[test]
fn light_and_material_errors() {
    assert_has(
        &toml_err("[[lights]]\nkind = \"point\"\ndirection = [0, -1, 0]\n"),
        &["lights[0].direction: only directional lights have a direction"],
    );
    assert_has(
        &toml_err("[[lights]]\nkind = \"directional\"\nposition = [0, 1, 0]\n"),
        &["lights[0].position: only point lights have a position"],
    );
    assert_has(
        &toml_err("[[lights]]\nkind = \"directional\"\ndirection = [0, 0, 0]\n"),
        &["lights[0].direction: cannot be normalised"],
    );
    assert_has(
        &toml_err("[[lights]]\nintensity = 3\n"),
        &["scene.toml:1:1:", "kind"],
    );
    assert_has(
        &toml_err("[[materials]]\nname = \"m\"\nroughness = 0.1\nperceptual_roughness = 0.3\n"),
        &["materials[0].roughness: give roughness (alpha) or perceptual_roughness, not both"],
    );
    assert_has(
        &toml_err("[[materials]]\nname = \"m\"\nmax_anisotropy = 0\n"),
        &["materials[0].max_anisotropy: must be between 1 and 16, got 0"],
    );
    assert_has(
        &toml_err("[[materials]]\nname = \"m\"\n[[materials]]\nname = \"m\"\n"),
        &["materials[1].name: material \"m\" is defined twice"],
    );
    assert_has(
        &toml_err("[[materials]]\nname = \"m\"\ntexture_filter = \"cubic\"\n"),
        &["scene.toml:3:", "cubic"],
    );
}
