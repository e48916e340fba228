//! Hostile input, class by class: every malformed or extreme input is an error that
//! names the file and line or the parameter at fault, never a panic, an abort for want
//! of memory, a hang, or a silent success on garbage. Each table row is one input and
//! the fragments its error must contain; `tests/library/hostile_props.rs` has the property
//! tests, `cli/tests/cli/hostile_cli.rs` the command line's.

use crate::common;

use std::path::Path;

use common::{root, TempDir};
use quadraster::scene::{load_obj, load_obj_from_str, Scene};
use quadraster::shading::normal_map::NormalMap;
use quadraster::texture::{ColorSpace, Texture};

fn assert_has(msg: &str, parts: &[&str], input: &str) {
    for p in parts {
        assert!(
            msg.contains(p),
            "error for {input:?}\n  was {msg:?}\n  should contain {p:?}"
        );
    }
}

// ---------------------------------------------------------------- TOML scenes

/// The scene's error for `text`, as if it were `tests/fixtures/scene.toml`.
fn toml_err(text: &str) -> String {
    match Scene::from_toml_str(text, Path::new("tests/fixtures/scene.toml")) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn over_long_and_malformed_vectors_are_rejected_for_every_field() {
    let million = format!("background = [{}]\n", vec!["0.5"; 1_000_000].join(", "));
    let cases: &[(&str, &[&str])] = &[
        // Every fixed-size vector of the format, one element too many.
        (
            "[camera]\neye = [0, 1.5, 4, 99]\n",
            &["scene.toml:2:7: eye: invalid length 4, expected an array of 3 numbers"],
        ),
        (
            "[camera]\neye = [0, 1, 4]\ntarget = [0, 0, 0, 1]\n",
            &[":3:", "target: invalid length 4"],
        ),
        (
            "[camera]\neye = [0, 1, 4]\ntarget = [0, 0, 0, \"junk\"]\n",
            &[":3:", "target: invalid length 4"],
        ),
        ("[camera]\nup = [0, 1, 0, 0]\n", &["up: invalid length 4"]),
        (
            "background = [0, 0, 0, 1]\n",
            &["background: invalid length 4"],
        ),
        (&million, &["background: invalid length 1000000"]),
        ("ambient = [0, 0, 0, 0]\n", &["ambient: invalid length 4"]),
        (
            "[[lights]]\nkind = \"point\"\nposition = [0, 5, 0, 1]\n",
            &[":3:", "position: invalid length 4"],
        ),
        (
            "[[lights]]\nkind = \"directional\"\ndirection = [0, -1, 0, 0]\n",
            &["direction: invalid length 4"],
        ),
        (
            "[[lights]]\nkind = \"point\"\ncolor = [1, 1, 1, 1]\n",
            &["color: invalid length 4"],
        ),
        (
            "[[materials]]\nname = \"a\"\nbase_color = [1, 1, 1, 1]\n",
            &["base_color: invalid length 4"],
        ),
        (
            "[[materials]]\nname = \"a\"\nuv_scale = [1, 1, 1]\n",
            &["uv_scale: invalid length 3, expected an array of 2 numbers"],
        ),
        (
            "[[materials]]\nname = \"a\"\nanisotropic_roughness = [0.1, 0.2, 0.3]\n",
            &["anisotropic_roughness: invalid length 3"],
        ),
        (
            "[[objects]]\nshape = \"cube\"\ntranslate = [0, 0, 0, 1e9]\n",
            &[":3:", "translate: invalid length 4"],
        ),
        (
            "[[objects]]\nshape = \"cube\"\nrotate_degrees = [0, 0, 0, 0]\n",
            &["rotate_degrees: invalid length 4"],
        ),
        (
            "[[objects]]\nshape = \"cube\"\nscale = [1, 1, 1, 1]\n",
            &["scale must be a number or [x, y, z]"],
        ),
        // Inline tables name the key too.
        (
            "lights = [{ kind = \"point\", position = [1, 2, 3, 4] }]\n",
            &["position: invalid length 4"],
        ),
        // Too short, and the wrong type, as before.
        ("[camera]\neye = [0, 1]\n", &["eye: invalid length 2"]),
        (
            "[camera]\neye = [0, 1, \"x\"]\n",
            &["eye: invalid type: string"],
        ),
        ("[camera]\neye = 3\n", &["eye: invalid type: integer"]),
    ];
    for (text, expected) in cases {
        assert_has(&toml_err(text), expected, &text[..text.len().min(80)]);
    }
}

#[test]
fn unbounded_counts_in_a_scene_have_limits() {
    let lights = "[[lights]]\nkind = \"directional\"\n".repeat(257);
    assert_has(
        &toml_err(&lights),
        &[
            "scene.toml:513:1: lights[256]: a scene may have at most 256 lights",
            "has 257",
        ],
        "257 lights",
    );
    let lights = "[[lights]]\nkind = \"directional\"\n".repeat(256);
    Scene::from_toml_str(&lights, Path::new("s.toml")).unwrap();
    let objects = "[[objects]]\nshape = \"cube\"\n".repeat(65_537);
    assert_has(
        &toml_err(&objects),
        &["objects[65536]: a scene may have at most 65536 objects"],
        "65537 cubes",
    );
    // A bare OBJ makes one object per material it uses.
    let tmp = TempDir::new("hostile-many-materials");
    let n = 65_537;
    let mtl: String = (0..n).map(|i| format!("newmtl m{i}\n")).collect();
    tmp.write("many.mtl", &mtl);
    let mut obj = String::from("mtllib many.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n");
    for i in 0..n {
        obj.push_str(&format!("usemtl m{i}\nf 1 2 3\n"));
    }
    let obj = tmp.write("many.obj", &obj);
    let e = quadraster::scene::load(&obj).unwrap_err().to_string();
    assert_has(
        &e,
        &[
            "many.obj: a scene may have at most 65536 objects",
            "this file has 65537",
        ],
        "65537 materials",
    );
    // Nesting deeper than the TOML parser recurses.
    let deep = format!("x = {}{}\n", "[".repeat(100_000), "]".repeat(100_000));
    assert_has(
        &toml_err(&deep),
        &["scene.toml:1:", "max recursion depth"],
        "deep arrays",
    );
}

#[test]
fn exact_length_vectors_still_load() {
    let s = Scene::from_toml_str(
        "background = [0.1, 0.2, 0.3]\n[camera]\neye = [0, 1, 4]\ntarget = [0, 0, 0]\n\
         [[materials]]\nname = \"a\"\nuv_scale = [2, 3]\nanisotropic_roughness = [0.1, 0.4]\n\
         [[objects]]\nshape = \"cube\"\nmaterial = \"a\"\ntranslate = [1, 2, 3]\n",
        Path::new("s.toml"),
    )
    .unwrap();
    assert_eq!(s.background.to_array(), [0.1, 0.2, 0.3]);
    assert_eq!(s.camera.eye.to_array(), [0.0, 1.0, 4.0]);
    assert_eq!(s.materials[0].uv_scale.to_array(), [2.0, 3.0]);
    assert_eq!(
        s.objects[0].transform.w_axis.truncate().to_array(),
        [1.0, 2.0, 3.0]
    );
}

#[test]
fn camera_errors_name_the_cause() {
    let framed =
        |fov: &str| format!("[camera]\nfov_y_degrees = {fov}\n[[objects]]\nshape = \"cube\"\n");
    let placed = |fov: &str| {
        format!("[camera]\neye = [0, 1, 5]\ntarget = [0, 0, 0]\nfov_y_degrees = {fov}\n")
    };
    for fov in ["0", "nan", "inf", "-inf", "1e-30", "-5", "180", "1e30"] {
        for text in [framed(fov), placed(fov)] {
            assert_has(
                &toml_err(&text),
                &["scene.toml:1:1: camera: fov_y_degrees must be between 0.001 and 180"],
                &text,
            );
        }
    }
    // 179.99 is legal: placed, it renders; framed, the framing cannot fit and says why.
    Scene::from_toml_str(&placed("179.99"), Path::new("s.toml")).unwrap();
    assert_has(
        &toml_err(&framed("179.99")),
        &["camera: fov_y_degrees 179.99 is too wide to frame the scene"],
        "framed 179.99",
    );
    // Eyes too far for f32: the distance is named, not "up is parallel".
    for eye in ["[0, 0, 2e19]", "[1e30, 0, 0]", "[0, -3e38, 0]"] {
        let text = format!("[camera]\neye = {eye}\ntarget = [0, 0, 0]\n");
        assert_has(
            &toml_err(&text),
            &["camera: eye", "too far from target"],
            &text,
        );
    }
    // Bounds too large to frame: a bare OBJ, and a scene without a camera.
    let tmp = TempDir::new("hostile-bounds");
    let obj = tmp.write("far.obj", "v -1e19 0 0\nv 1e19 0 0\nv 0 1e19 0\nf 1 2 3\n");
    let e = quadraster::scene::load(&obj).unwrap_err().to_string();
    assert_has(
        &e,
        &["far.obj: camera: cannot frame the scene: its bounds"],
        "1e19 obj",
    );
    let scene = tmp.write("far.toml", "[[objects]]\nmesh = \"far.obj\"\n");
    let e = quadraster::scene::load(&scene).unwrap_err().to_string();
    assert_has(
        &e,
        &["far.toml: camera: cannot frame the scene"],
        "1e19 scene",
    );
    // A far but representable distance still loads.
    Scene::from_toml_str(
        "[camera]\neye = [0, 0, 1e17]\ntarget = [0, 0, 0]\nfar = 2e17\nnear = 1e16\n",
        Path::new("s.toml"),
    )
    .unwrap();
}

#[test]
fn mesh_that_is_not_a_mesh_is_an_error() {
    let tmp = TempDir::new("hostile-mesh");
    let scene = tmp.write("s.toml", "[[objects]]\nmesh = \"s.toml\"\n");
    let e = quadraster::scene::load(&scene).unwrap_err().to_string();
    assert_has(
        &e,
        &["objects[0].mesh", "is this scene file itself"],
        "mesh = itself",
    );

    let cases: &[(&str, &str, &[&str])] = &[
        ("empty.obj", "", &["empty.obj: has no faces"]),
        (
            "points.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\n",
            &["points.obj: has no faces"],
        ),
        (
            "lines.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2 3\n",
            &["lines.obj: has no faces"],
        ),
        (
            "prose.txt",
            "This is not a mesh.\nIt has words.\n",
            &["prose.txt: has no faces"],
        ),
        (
            "other.toml",
            "[[objects]]\nshape = \"cube\"\n",
            &["other.toml: has no faces"],
        ),
        (
            "binary.obj",
            "v 0 0 0\n\u{0}\u{1}",
            &["binary.obj: has no faces"],
        ),
    ];
    for (name, text, expected) in cases {
        tmp.write(name, text);
        let scene = tmp.write("t.toml", &format!("[[objects]]\nmesh = \"{name}\"\n"));
        let e = quadraster::scene::load(&scene).unwrap_err().to_string();
        assert_has(&e, expected, name);
    }
    // Not UTF-8 at all (a PNG as a mesh).
    std::fs::copy(
        root().join("scenes/textures/checker.png"),
        tmp.join("pic.obj"),
    )
    .unwrap();
    let e = load_obj(&tmp.join("pic.obj")).unwrap_err().to_string();
    assert_has(&e, &["pic.obj:1: not valid UTF-8"], "png as obj");
}

// ---------------------------------------------------------------- OBJ and MTL

#[test]
fn malformed_obj_lines_name_file_and_line() {
    let big_face = {
        let n = quadraster::scene::MAX_FACE_CORNERS + 1;
        let mut t = String::new();
        for i in 0..n {
            let a = i as f32 / n as f32 * std::f32::consts::TAU;
            t.push_str(&format!("v {} {} 0\n", a.cos(), a.sin()));
        }
        t.push('f');
        for i in 1..=n {
            t.push_str(&format!(" {i}"));
        }
        t.push('\n');
        t
    };
    let cases: &[(&str, &[&str])] = &[
        (
            "v 0 0\n",
            &["m.obj:1: position needs 3 to 6 numbers, got 2"],
        ),
        ("v 0 0 x\n", &["m.obj:1:", "\"x\" is not a number"]),
        ("v 0 0 nan\n", &["m.obj:1:", "is not finite"]),
        ("v 0 0 1e39\n", &["m.obj:1:", "is not finite"]),
        (
            "v 0 0 0\nvt 1\n",
            &["m.obj:2: texture coordinate needs 2 to 3"],
        ),
        ("v 0 0 0\nvn 0 1\n", &["m.obj:2: normal needs 3"]),
        ("v 0 0 0\nf 1 1\n", &["m.obj:2: face has 2 vertices"]),
        (
            "v 0 0 0\nf 1 2 3\n",
            &["m.obj:2: face index 2 out of range"],
        ),
        ("v 0 0 0\nf 0 1 1\n", &["m.obj:2: face index 0 is invalid"]),
        (
            "v 0 0 0\nf -2 1 1\n",
            &["m.obj:2: face index -2 out of range"],
        ),
        (
            "v 0 0 0\nf 1 1 99999999999999999999\n",
            &["m.obj:2:", "is not an integer"],
        ),
        (
            "v 0 0 0\nf 1/1/1/1 1 1\n",
            &["m.obj:2:", "more than v/vt/vn"],
        ),
        ("usemtl\n", &["m.obj:1: usemtl without a material name"]),
        (
            "usemtl\tred\n",
            &["m.obj:1: separate usemtl from its argument with a space"],
        ),
        (
            "mtllib\tx.mtl\n",
            &["m.obj:1: separate mtllib from its argument with a space"],
        ),
        (
            "mtllib nowhere.mtl\n",
            &["m.obj:1: material library \"nowhere.mtl\" not found"],
        ),
        (
            &big_face,
            &["m.obj:10002: face has more than 10000 corners"],
        ),
    ];
    for (text, expected) in cases {
        let e = load_obj_from_str(text, Path::new("tests/fixtures/m.obj"))
            .map(|_| ())
            .unwrap_err()
            .to_string();
        assert_has(&e, expected, &text[..text.len().min(60)]);
    }
}

#[test]
fn big_faces_below_the_limit_triangulate_quickly() {
    // A concave comb of 2,000 corners: ear clipping's slow case, still well under a
    // second in a debug build.
    let n = 1000;
    let mut t = String::new();
    for i in 0..n {
        t.push_str(&format!("v {} 0 0\n", i));
    }
    for i in (0..n).rev() {
        t.push_str(&format!("v {} {} 0\n", i, 1 + (i % 2)));
    }
    t.push('f');
    for i in 1..=2 * n {
        t.push_str(&format!(" {i}"));
    }
    t.push('\n');
    let start = std::time::Instant::now();
    let parts = load_obj_from_str(&t, Path::new("comb.obj")).unwrap();
    assert_eq!(parts[0].mesh.indices.len(), 3 * (2 * n - 2));
    assert!(start.elapsed().as_secs_f64() < 5.0, "{:?}", start.elapsed());
}

/// Writes `obj.obj` using `lib.mtl` with `mtl` as its text, and loads it.
fn load_with_mtl(tmp: &TempDir, mtl: &str) -> Result<Vec<quadraster::scene::ObjPart>, String> {
    tmp.write("lib.mtl", mtl);
    let obj = tmp.write(
        "obj.obj",
        "mtllib lib.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n",
    );
    load_obj(&obj).map_err(|e| e.to_string())
}

#[test]
fn malformed_mtl_lines_name_file_and_line() {
    let tmp = TempDir::new("hostile-mtl");
    let cases: &[(&str, &[&str])] = &[
        (
            "newmtl m\nKd\n",
            &["lib.mtl:2: Kd needs 3 numbers (r g b) or 1 (grey), got 0"],
        ),
        ("newmtl m\nKs\n", &["lib.mtl:2: Ks needs 3 numbers"]),
        (
            "newmtl m\nKa 1 2\n",
            &["lib.mtl:2: Ka needs 3 numbers", "got 2"],
        ),
        (
            "newmtl m\nKe 1 2 3 4\n",
            &["lib.mtl:2: Ke needs 3 numbers", "got 4"],
        ),
        (
            "newmtl m\nKd 1 x 1\n",
            &["lib.mtl:2: Kd value \"x\" is not a number"],
        ),
        (
            "newmtl m\nKd 1 nan 1\n",
            &["lib.mtl:2: Kd value \"nan\" is not finite"],
        ),
        (
            "newmtl m\nKd spectral file.rfl\n",
            &["lib.mtl:2: Kd value \"spectral\""],
        ),
        ("newmtl m\n\nNs\n", &["lib.mtl:3: Ns needs 1 number, got 0"]),
        (
            "newmtl m\nNi 1 2\n",
            &["lib.mtl:2: Ni needs 1 number, got 2"],
        ),
        (
            "newmtl m\nd -halo 0.5\n",
            &["lib.mtl:2: d value \"-halo\" is not a number"],
        ),
        (
            "newmtl m\nillum x\n",
            &["lib.mtl:2: illum needs one illumination model"],
        ),
        ("newmtl m\nillum\n", &["lib.mtl:2: illum needs"]),
        ("newmtl\n", &["lib.mtl:1: newmtl without a material name"]),
        (
            "newmtl m\nmap_Kd\n",
            &["lib.mtl:2: map_Kd without a file name"],
        ),
    ];
    for (mtl, expected) in cases {
        let e = load_with_mtl(&tmp, mtl).map(|_| ()).unwrap_err();
        assert_has(&e, expected, mtl);
    }
    let bytes = tmp.join("lib.mtl");
    std::fs::write(&bytes, b"newmtl m\nKd 1 1 1\n\xff\xfe\n").unwrap();
    let e = load_with_mtl_bytes(&tmp);
    assert_has(&e, &["lib.mtl:3: not valid UTF-8"], "invalid utf-8 mtl");
}

fn load_with_mtl_bytes(tmp: &TempDir) -> String {
    let obj = tmp.write(
        "obj.obj",
        "mtllib lib.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n",
    );
    load_obj(&obj).map(|_| ()).unwrap_err().to_string()
}

#[test]
fn one_number_mtl_colour_is_grey() {
    let tmp = TempDir::new("hostile-mtl-grey");
    let parts = load_with_mtl(&tmp, "newmtl m\nKd 0.25\nKs 0\nNs 10\nd 1\nillum 2\n").unwrap();
    let m = parts[0].material.as_ref().expect("the MTL material");
    assert_eq!(m.base_color.to_array(), [0.25; 3]);
    assert_eq!(m.specular, 0.0);
}

// ---------------------------------------------------------------- textures

/// CRC-32 (IEEE) of `bytes`, for hand-made PNG chunks.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A 1x1 RGB PNG whose header then claims `width` x `height` (the data stays 1x1, so
/// only a decoder that trusts the header before checking it allocates the claim).
fn png_claiming(width: u32, height: u32) -> Vec<u8> {
    let mut bytes = Vec::new();
    image::RgbImage::new(1, 1)
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .unwrap();
    // Signature (8), IHDR length (4), "IHDR" (4), width, height at 16..24, CRC at 29..33.
    assert_eq!(&bytes[12..16], b"IHDR");
    bytes[16..20].copy_from_slice(&width.to_be_bytes());
    bytes[20..24].copy_from_slice(&height.to_be_bytes());
    let crc = crc32(&bytes[12..29]);
    bytes[29..33].copy_from_slice(&crc.to_be_bytes());
    bytes
}

#[test]
fn texture_headers_are_checked_before_decoding() {
    let tmp = TempDir::new("hostile-png");
    let ok = png_claiming(1, 1);
    let mut truncated = png_claiming(64, 64);
    truncated.truncate(40);
    let cases: Vec<(&str, Vec<u8>, &[&str])> = vec![
        (
            "huge.png",
            png_claiming(12000, 12000),
            &[
                "huge.png: the texture is 12000x12000 texels: loading it needs about",
                "allowed",
            ],
        ),
        (
            "wide.png",
            png_claiming(20000, 1),
            &["wide.png: the texture is 20000x1 texels: more than the 16384 texels a side"],
        ),
        (
            "max.png",
            png_claiming(16384, 16384),
            &["max.png: the texture is 16384x16384 texels: loading it needs about"],
        ),
        ("short.png", truncated, &["short.png: cannot decode"]),
        ("zero.png", png_claiming(0, 5), &["zero.png: cannot decode"]),
        (
            "text.png",
            b"not an image at all".to_vec(),
            &["text.png: cannot decode"],
        ),
        ("empty.png", Vec::new(), &["empty.png: cannot decode"]),
        ("lies.png", png_claiming(2, 2), &["lies.png: cannot decode"]),
    ];
    for (name, bytes, expected) in &cases {
        let p = tmp.join(name);
        std::fs::write(&p, bytes).unwrap();
        let e = Texture::load(&p, ColorSpace::Srgb)
            .map(|_| ())
            .unwrap_err()
            .to_string();
        assert_has(&e, expected, name);
        let e = NormalMap::load(&p, true)
            .map(|_| ())
            .unwrap_err()
            .to_string();
        assert_has(&e, &[&format!("{name}: ")], name);
    }
    let p = tmp.join("ok.png");
    std::fs::write(&p, ok).unwrap();
    Texture::load(&p, ColorSpace::Srgb).unwrap();
}
