//! Hostile input, class by class: every malformed or extreme input is an error that
//! names the file and line or the parameter at fault, never a panic, an abort for want
//! of memory, a hang, or a silent success on garbage. Each table row is one input and
//! the fragments its error must contain; `tests/hostile_props.rs` has the property
//! tests.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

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
        let n = quadraster::scene::obj::MAX_FACE_CORNERS + 1;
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

// ---------------------------------------------------------------- the CLI

fn run_env(args: &[&str], env: &[(&str, &Path)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_quadraster"));
    c.args(args)
        .current_dir(root())
        .env_remove("RUST_BACKTRACE");
    c.env_remove(quadraster::target::MEMORY_BUDGET_VAR);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run the quadraster binary")
}

/// Runs `args`: a non-zero exit, every fragment in stderr, no panic, `tmp` unchanged.
fn fails_env(tmp: &TempDir, args: &[&str], env: &[(&str, &Path)], expected: &[&str]) {
    let before = tmp.entries();
    let out = run_env(args, env);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let shown = format!("quadraster {}\nstderr:\n{stderr}", args.join(" "));
    assert!(!out.status.success(), "expected failure: {shown}");
    assert!(out.status.code().is_some(), "killed by a signal: {shown}");
    assert!(!stderr.contains("panicked"), "panicked: {shown}");
    for e in expected {
        assert!(stderr.contains(e), "stderr should contain {e:?}: {shown}");
    }
    assert_eq!(tmp.entries(), before, "files left behind: {shown}");
}

fn fails(tmp: &TempDir, args: &[&str], expected: &[&str]) {
    fails_env(tmp, args, &[], expected)
}

fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 temp path")
}

#[test]
fn cli_limits_and_ignored_options() {
    let tmp = TempDir::new("hostile-cli");
    let png = tmp.join("out.png");
    let exr = tmp.join("out.exr");
    let (png, exr) = (s(&png), s(&exr));
    let scene = "scenes/default.toml";
    let small = ["--width", "16", "--height", "16"];
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        // Unbounded counts.
        (vec!["--threads", "100000"], vec!["--threads: must be at most 1024, got 100000"]),
        (
            vec!["--threads", "18446744073709551615"],
            vec!["--threads: must be at most 1024, got 18446744073709551615"],
        ),
        // Products of sizes: the zoomed PNG wraps u32, or needs too much memory.
        (
            vec!["--width", "1024", "--height", "1024", "--zoom", "64"],
            vec!["--zoom: the 1024x1024 region zoomed 64 times is 65536x65536 pixels, more than an image can hold"],
        ),
        (
            vec!["--width", "2048", "--height", "2048", "--zoom", "64"],
            vec!["--zoom:", "more than an image can hold"],
        ),
        (
            vec!["--width", "1024", "--height", "1024", "--crop", "0,0,1024,1024", "--zoom", "64"],
            vec!["--zoom:", "65536x65536"],
        ),
        (
            vec!["--width", "16384", "--height", "16", "--zoom", "64"],
            vec!["--zoom: the 16384x16 region zoomed 64 times (1048576x1024 pixels) needs about", "GiB allowed"],
        ),
        (
            vec!["--width", "16384", "--height", "16384"],
            vec!["width x height: 16384x16384 needs about 24.0 GiB of memory, more than the 4.0 GiB allowed (set QUADRASTER_MEMORY_BUDGET_GIB"],
        ),
        (vec!["--width", "16385"], vec!["--width: must be between 1 and 16384"]),
        // Options that would be ignored.
        (
            [&small[..], &["--spp", "4", "--crop", "0,0,4,4"]].concat(),
            vec!["--crop: not available with --spp"],
        ),
        ([&small[..], &["--spp", "4", "--zoom", "2"]].concat(), vec!["--zoom: not available with --spp"]),
        // Camera overrides.
        ([&small[..], &["--fov", "0"]].concat(), vec!["fov_y_degrees must be between 0.001 and 180"]),
        ([&small[..], &["--fov", "NaN"]].concat(), vec!["fov_y_degrees must be between"]),
        ([&small[..], &["--fov", "1e-30"]].concat(), vec!["fov_y_degrees must be between"]),
        ([&small[..], &["--fov", "inf"]].concat(), vec!["fov_y_degrees must be between"]),
        ([&small[..], &["--eye", "0,0,1e20"]].concat(), vec!["camera (with --eye)", "too far from target"]),
    ];
    for (extra, expected) in &cases {
        let args = [&["render", scene, "-o", png][..], extra].concat();
        fails(&tmp, &args, expected);
    }
    // Options the command would ignore.
    let out_dir = tmp.join("study");
    let ignored: Vec<(Vec<&str>, &str)> = vec![
        (
            [
                &["render", scene, "-o", png, "--quantity", "depth"][..],
                &small[..],
            ]
            .concat(),
            "--quantity: has no effect on this view",
        ),
        (
            [
                &["render", scene, "-o", png, "--spp", "2", "--stats"][..],
                &small[..],
            ]
            .concat(),
            "--stats: has no effect with --spp",
        ),
        (
            [
                &["render", scene, "-o", exr, "--exposure", "2"][..],
                &small[..],
            ]
            .concat(),
            "--exposure: has no effect on an .exr output",
        ),
        (
            [
                &["render", scene, "-o", exr, "--spp", "2", "--exposure", "2"][..],
                &small[..],
            ]
            .concat(),
            "--exposure: has no effect on an .exr output",
        ),
        (
            [
                &["inspect", scene, "--pixel", "1,1", "--threads", "2"][..],
                &small[..],
            ]
            .concat(),
            "--threads: has no effect on inspect",
        ),
        (
            [
                &["chart", scene, "--out", s(&out_dir), "--cull-back"][..],
                &small[..],
            ]
            .concat(),
            "--cull-back: has no effect on chart",
        ),
        (
            [
                &[
                    "stability",
                    scene,
                    "--out",
                    s(&out_dir),
                    "--quantity",
                    "depth",
                ][..],
                &small[..],
            ]
            .concat(),
            "--quantity: has no effect on stability",
        ),
        // An unchecked product: frames times frame size.
        (
            vec![
                "stability",
                scene,
                "--out",
                s(&out_dir),
                "--frames",
                "10000",
                "--width",
                "4096",
                "--height",
                "4096",
            ],
            "--frames: 10000 frames of 4096x4096 kept for the comparison needs about",
        ),
    ];
    for (args, expected) in &ignored {
        fails(&tmp, args, &[expected]);
    }
    for extra in [&["--zoom", "4"][..], &["--crop", "0,0,4,4"][..]] {
        let args = [&["render", scene, "-o", exr][..], &small[..], extra].concat();
        fails(&tmp, &args, &["only for .png output"]);
    }
    // A bad budget variable names itself.
    fails_env(
        &tmp,
        &[&["render", scene, "-o", png][..], &small[..]].concat(),
        &[(quadraster::target::MEMORY_BUDGET_VAR, Path::new("lots"))],
        &["QUADRASTER_MEMORY_BUDGET_GIB: expected a positive number of GiB, got \"lots\""],
    );
    // A smaller budget refuses what the default allows.
    fails_env(
        &tmp,
        &[&["render", scene, "-o", png][..], &small[..]].concat(),
        &[(quadraster::target::MEMORY_BUDGET_VAR, Path::new("0.00001"))],
        &["width x height: 16x16 needs about", "more than the"],
    );
}

#[test]
fn many_large_shapes_are_an_error_not_an_abort() {
    // Each plane of 1024 segments is about 75 MB; with a budget of 0.1 GiB the second
    // one is refused (the default budget of 4 GiB refuses the 57th).
    let tmp = TempDir::new("hostile-shapes");
    let plane = "[[objects]]\nshape = \"plane\"\nsegments = 1024\n";
    let scene = tmp.write("planes.toml", &plane.repeat(3));
    let out = tmp.join("out.png");
    fails_env(
        &tmp,
        &["render", s(&scene), "--width", "16", "--height", "16", "-o", s(&out)],
        &[(quadraster::target::MEMORY_BUDGET_VAR, Path::new("0.1"))],
        &["planes.toml:4:1: objects[1]: with this object, the scene's meshes take too much memory: needs about"],
    );
}

#[test]
fn input_files_larger_than_the_budget_are_not_read() {
    // A budget of 0.00002 GiB (21 KB): each file below is over it and is refused by
    // its size, before it is read.
    let tmp = TempDir::new("hostile-big-files");
    let padding = "# padding\n".repeat(3000);
    let big_scene = tmp.write("big.toml", &padding);
    let big_obj = tmp.write(
        "big.obj",
        &format!("{padding}v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
    );
    let scene_with_obj = tmp.write("uses_obj.toml", "[[objects]]\nmesh = \"big.obj\"\n");
    let out = tmp.join("out.png");
    let budget = [(quadraster::target::MEMORY_BUDGET_VAR, Path::new("0.00002"))];
    for (input, expected) in [
        (
            &big_scene,
            "big.toml: scene file is too large to read: needs about",
        ),
        (
            &big_obj,
            "big.obj: OBJ file is too large to read: needs about",
        ),
        (
            &scene_with_obj,
            "big.obj: OBJ file is too large to read: needs about",
        ),
    ] {
        fails_env(
            &tmp,
            &["render", s(input), "-o", s(&out)],
            &budget,
            &[expected],
        );
    }
}

/// Copies `scenes/checker_plane.toml` and its texture into `tmp`.
fn textured_scene(tmp: &TempDir) -> (PathBuf, PathBuf) {
    std::fs::create_dir(tmp.join("textures")).unwrap();
    let texture = tmp.join("textures/checker.png");
    std::fs::copy(root().join("scenes/textures/checker.png"), &texture).unwrap();
    let scene = tmp.join("scene.toml");
    std::fs::copy(root().join("scenes/checker_plane.toml"), &scene).unwrap();
    (scene, texture)
}

#[test]
fn output_never_overwrites_an_input() {
    let tmp = TempDir::new("hostile-out");
    let (scene, texture) = textured_scene(&tmp);
    let before = std::fs::read(&texture).unwrap();
    let small = ["--width", "16", "--height", "16"];
    let spelled = tmp.path().join("textures/../textures/checker.png");
    for out in [&texture, &spelled] {
        fails(
            &tmp,
            &[&["render", s(&scene), "-o", s(out)][..], &small[..]].concat(),
            &["--output", "an input of the scene; it would be overwritten"],
        );
        fails(
            &tmp,
            &[
                &["render", s(&scene), "--spp", "1", "-o", s(out)][..],
                &small[..],
            ]
            .concat(),
            &["an input of the scene"],
        );
    }
    assert_eq!(std::fs::read(&texture).unwrap(), before);
}

#[test]
#[cfg(target_os = "linux")]
fn unwritable_output_is_reported_before_rendering() {
    // /proc accepts no new files, even from root.
    let tmp = TempDir::new("hostile-unwritable");
    for out in ["/proc/quadraster-out.exr", "/proc/quadraster-out.png"] {
        fails(
            &tmp,
            &[
                "render",
                "scenes/default.toml",
                "--width",
                "16",
                "--height",
                "16",
                "-o",
                out,
            ],
            &[&format!(
                "{out}: cannot write: cannot create a file in /proc"
            )],
        );
    }
}

#[test]
fn unwritable_reference_cache_warns_and_still_writes_the_image() {
    let tmp = TempDir::new("hostile-cache");
    // A cache directory below a plain file cannot be created.
    let blocker = tmp.write("blocker", "a file, not a directory");
    let cache = blocker.join("cache");
    let out = tmp.join("ref.png");
    let o = run_env(
        &[
            "render",
            "scenes/spheres.toml",
            "--width",
            "16",
            "--height",
            "12",
            "--spp",
            "2",
            "-o",
            s(&out),
        ],
        &[("QUADRASTER_CACHE_DIR", &cache)],
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning: cannot write the reference cache in"),
        "{stderr}"
    );
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (16, 12));
}

#[test]
fn reference_cache_failing_after_the_render_still_writes_the_image() {
    let tmp = TempDir::new("hostile-cache-late");
    let cache = tmp.join("cache");
    let args = |out: &Path| -> Vec<String> {
        [
            "render",
            "scenes/spheres.toml",
            "--width",
            "16",
            "--height",
            "12",
            "--spp",
            "2",
            "-o",
            s(out),
        ]
        .iter()
        .map(|a| a.to_string())
        .collect()
    };
    let first = tmp.join("first.png");
    let a: Vec<String> = args(&first);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let o = run_env(&a, &[("QUADRASTER_CACHE_DIR", &cache)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The cache file it wrote becomes a directory: the probe still passes, the
    // lookup misses, and storing the new render fails.
    let names: Vec<_> = std::fs::read_dir(&cache)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
    std::fs::remove_file(&names[0]).unwrap();
    std::fs::create_dir(&names[0]).unwrap();
    std::fs::write(names[0].join("keep"), "x").unwrap();
    let second = tmp.join("second.png");
    let a: Vec<String> = args(&second);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let o = run_env(&a, &[("QUADRASTER_CACHE_DIR", &cache)]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("rendering again without the cache"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read(&first).unwrap(),
        std::fs::read(&second).unwrap()
    );
}
