//! Scene materials with a WGSL shader, through the library's shader factory
//! ([`SceneShaders`]): the example scene `scenes/wgsl/checker.toml` against its golden
//! and the same on one and two threads; the binding layout's `Frame` as the shader
//! reads it; and the errors, each at its line (the shader's for WGSL errors, the
//! scene file's for uniform values).

use std::path::{Path, PathBuf};

use quadraster::render::{FrameOptions, PreparedScene, RenderOptions, Renderer};
use quadraster::resolve::to_rgb8;
use quadraster::scene::Scene;
use quadraster::views::{Quantity, View};
use quadraster_wgsl::{Options, SceneShaders};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .into()
}

fn render_rgb(scene: &Scene, threads: usize) -> image::RgbImage {
    let mut r =
        Renderer::with_shaders(scene, &SceneShaders::default()).unwrap_or_else(|e| panic!("{e}"));
    let opts = RenderOptions {
        view: View::Color,
        frame: FrameOptions {
            threads: Some(threads),
            ..Default::default()
        },
    };
    let rendered = r.render(&opts).unwrap_or_else(|e| panic!("{e}"));
    to_rgb8(rendered.display(), rendered.encoding)
}

#[test]
fn the_example_scene_matches_its_golden_on_one_and_two_threads() {
    let scene = quadraster::scene::load(&root().join("scenes/wgsl/checker.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    let one = render_rgb(&scene, 1);
    let two = render_rgb(&scene, 2);
    assert!(one == two, "1 and 2 threads differ");
    quadraster::golden::check(&root().join("golden"), "wgsl-checker", &one)
        .unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn the_inspector_reports_the_frames_pixel() {
    let scene = quadraster::scene::load(&root().join("scenes/wgsl/checker.toml")).unwrap();
    let mut r = Renderer::with_shaders(&scene, &SceneShaders::default()).unwrap();
    let frame = r.render(&RenderOptions::default()).unwrap().data;
    for (x, y) in [(240, 200), (300, 150), (10, 300), (101, 131)] {
        let report = r
            .inspect(x, y, Quantity::UvX, Default::default(), Some(1))
            .unwrap();
        assert_eq!(report.final_color, frame.get(x, y), "({x}, {y})");
        assert!(report.quads.iter().all(|q| q.shader.is_some()));
    }
}

/// A temp folder with `shader.wgsl` and `scene.toml` (a plane in front of the camera
/// with the material `material`, lights `lights`).
struct Files {
    dir: PathBuf,
}

impl Files {
    fn new(tag: &str, wgsl: &str, material: &str, lights: usize) -> Files {
        let dir = std::env::temp_dir().join(format!(
            "quadraster-wgsl-scene-{tag}-{}",
            std::process::id()
        ));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("shader.wgsl"), wgsl).unwrap();
        let mut text = String::from(
            "width = 16\nheight = 16\nambient = [0.25, 0.5, 0.75]\n[camera]\neye = [0, 2, 0.001]\ntarget = [0, 0, 0]\n",
        );
        for i in 0..lights {
            text +=
                &format!("[[lights]]\nkind = \"point\"\nposition = [{i}, 3, 0]\nintensity = 2\n");
        }
        text += &format!(
            "[[objects]]\nshape = \"plane\"\nmaterial = \"m\"\n[[materials]]\nname = \"m\"\nshader = \"shader.wgsl\"\n{material}\n"
        );
        std::fs::write(dir.join("scene.toml"), text).unwrap();
        Files { dir }
    }
    fn scene(&self) -> PathBuf {
        self.dir.join("scene.toml")
    }
    /// The error preparing the scene, as text.
    fn error(&self) -> String {
        let scene = quadraster::scene::load(&self.scene()).unwrap_or_else(|e| panic!("{e}"));
        match PreparedScene::with_shaders(&scene, &SceneShaders::default()) {
            Ok(_) => panic!("{}: prepared", self.scene().display()),
            Err(e) => e.to_string(),
        }
    }
}

impl Drop for Files {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

const FRAME: &str = "
struct Light { position: vec3<f32>, kind: u32, direction: vec3<f32>, intensity: vec3<f32> }
struct Frame {
    view_proj: mat4x4<f32>,
    eye: vec3<f32>,
    light_count: u32,
    ambient: vec3<f32>,
    footprint_scale: f32,
    viewport: vec2<f32>,
    lights: array<Light, 8>,
}
@group(0) @binding(0) var<uniform> frame: Frame;
";

const MATERIAL: &str = "
struct Material { tint: vec3<f32>, count: u32, m: mat2x2<f32>, arr: array<vec4<f32>, 2>, _pad: f32 }
@group(1) @binding(0) var<uniform> material: Material;
";

#[test]
fn the_frame_and_the_material_reach_the_shader() {
    // Red: the ambient's green times the light count plus the second light's x;
    // green: the eye height; blue: a material value from each member.
    let src = format!(
        "{FRAME}{MATERIAL}
@fragment
fn main() -> @location(0) vec4<f32> {{
    let l = frame.lights[1];
    let r = frame.ambient.y * f32(frame.light_count) + l.position.x + f32(l.kind) + l.intensity.x;
    let b = material.tint.z + f32(material.count) + material.m[1].x + material.arr[1].w;
    return vec4<f32>(r, frame.eye.y + frame.viewport.x + frame.footprint_scale, b, 1.0);
}}"
    );
    let f = Files::new(
        "frame",
        &src,
        "uniforms = { tint = [0, 0, 0.5], count = 2, m = [[0, 0], [0.25, 0]], arr = [[0, 0, 0, 0], [0, 0, 0, 0.125]] }",
        2,
    );
    let scene = quadraster::scene::load(&f.scene()).unwrap();
    let mut r = Renderer::with_shaders(&scene, &SceneShaders::default()).unwrap();
    let img = r.render(&RenderOptions::default()).unwrap().data;
    // 0.5 * 2 + 1 (x of light 1) + 0 (a point light) + 2 (its intensity); 2 + 16 + 1;
    // 0.5 + 2 + 0.25 + 0.125.
    assert_eq!(img.get(8, 8), [4.0, 19.0, 2.875, 1.0]);
}

#[test]
fn shader_errors_name_the_shader_file_and_line() {
    let f = Files::new(
        "parse",
        "@fragment\nfn main() -> @location(0) vec4<f32> {\n    return vec4<f32>(1.0)\n}\n",
        "",
        1,
    );
    let e = f.error();
    let want = format!(
        "{}:4:1: WGSL parse error",
        f.dir.join("shader.wgsl").display()
    );
    assert!(e.starts_with(&want), "{e}");
    assert!(e.contains("4 | }"), "the source line: {e}");

    let f = Files::new(
        "layout",
        "struct Frame { eye: vec3<f32>, time: f32 }\n@group(0) @binding(0) var<uniform> frame: Frame;\n\
         @fragment\nfn main() -> @location(0) vec4<f32> { return vec4<f32>(frame.eye, frame.time); }\n",
        "",
        1,
    );
    let e = f.error();
    assert!(
        e.contains("Frame has a member `time` that is not in the layout"),
        "{e}"
    );

    let f = Files::new(
        "eye4",
        "struct Frame { eye: vec4<f32> }\n@group(0) @binding(0) var<uniform> frame: Frame;\n\
         @fragment\nfn main() -> @location(0) vec4<f32> { return frame.eye; }\n",
        "",
        1,
    );
    assert!(f
        .error()
        .contains("Frame member `eye` is vec4<f32>, the layout's is vec3<f32>"));

    let src = format!(
        "{FRAME}@fragment\nfn main() -> @location(0) vec4<f32> {{ return vec4<f32>(frame.eye, 1.0); }}"
    );
    let few = src.replace("array<Light, 8>", "array<Light, 2>");
    let f = Files::new("lights", &few, "", 3);
    assert!(f
        .error()
        .contains("`lights` holds 2 lights, and the scene has 3"));

    let f = Files::new(
        "binding",
        "@group(2) @binding(5) var<uniform> k: vec4<f32>;\n@fragment\nfn main() -> @location(0) vec4<f32> { return k; }\n",
        "",
        1,
    );
    assert!(f.error().contains("uniform `k` at @group(2) @binding(5)"));
}

#[test]
fn uniform_values_are_checked_against_the_shaders_struct() {
    let src = format!(
        "{MATERIAL}@fragment\nfn main() -> @location(0) vec4<f32> {{ return vec4<f32>(material.tint, material.arr[0].x); }}"
    );
    let scene = |dir: &Path| dir.join("scene.toml").display().to_string();
    let full =
        "tint = [1, 0, 0]\ncount = 1\nm = [[1, 0], [0, 1]]\narr = [[0, 0, 0, 0], [0, 0, 0, 0]]";
    // In the scene file, [[materials]] is line 14, its first uniform value line 18.
    for (tag, values, want) in [
        ("unknown", format!("{full}\ncolour = 3"), "22:10: materials[0].uniforms.colour: the material struct of"),
        ("unknown-names", format!("{full}\ncolour = 3"), "has no member `colour` (its members: tint: vec3<f32>, count: u32, m: mat2x2<f32>, arr: array<vec4<f32>, 2>, _pad: f32)"),
        ("float-for-u32", full.replace("count = 1", "count = 1.5"), "19:9: materials[0].uniforms.count: 1.5 is a float, an integer member takes an integer: the member is u32"),
        ("negative-u32", full.replace("count = 1", "count = -1"), "19:9: materials[0].uniforms.count: -1 is out of u32's range"),
        ("short-vector", full.replace("[1, 0, 0]", "[1, 0]"), "18:8: materials[0].uniforms.tint: has 2 components, the member is vec3<f32>"),
        ("scalar-for-vector", full.replace("[1, 0, 0]", "1"), "18:8: materials[0].uniforms.tint: is an integer, the member is vec3<f32>"),
        ("matrix-column", full.replace("[0, 1]]", "[0, 1, 2]]"), "20:5: materials[0].uniforms.m[1]: has 3 components, the member is vec2<f32>"),
        ("array-element", full.replace("[0, 0, 0, 0]]", "1]"), "21:7: materials[0].uniforms.arr[1]: is an integer, the member is vec4<f32>: give [x, x, x, x]"),
        ("missing", full.replace("count = 1\n", ""), "14:1: materials[0].uniforms: a member of the material struct of"),
    ] {
        let f = Files::new(tag, &src, &format!("[materials.uniforms]\n{values}"), 1);
        let e = f.error();
        let want = if want.starts_with(|c: char| c.is_ascii_digit()) {
            format!("{}:{want}", scene(&f.dir))
        } else {
            want.to_string()
        };
        assert!(e.contains(&want), "{tag}:\n got  {e}\n want {want}");
    }
    let f = Files::new(
        "missing-name",
        &src,
        &format!("[materials.uniforms]\n{}", full.replace("count = 1\n", "")),
        1,
    );
    assert!(f.error().ends_with("not given (`count`)"), "{}", f.error());
    // Uniforms for a shader that reads no material struct.
    let f = Files::new(
        "unread",
        "@fragment\nfn main() -> @location(0) vec4<f32> { return vec4<f32>(1.0); }\n",
        "uniforms = { gain = 1 }",
        1,
    );
    assert!(f
        .error()
        .contains("reads no material uniform at @group(1) @binding(0), so `gain` sets nothing"));
}

#[test]
fn a_loop_past_its_budget_fails_the_render_at_its_line() {
    let f = Files::new(
        "budget",
        "@fragment\nfn main() -> @location(0) vec4<f32> {\n    var v = 1.0;\n    loop {\n        v = v + 1.0;\n    }\n    return vec4<f32>(v);\n}\n",
        "",
        1,
    );
    let scene = quadraster::scene::load(&f.scene()).unwrap();
    let shaders = SceneShaders {
        options: Options {
            iteration_budget: 100,
            ..Options::default()
        },
    };
    let mut r = Renderer::with_shaders(&scene, &shaders).unwrap();
    let e = r.render(&RenderOptions::default()).unwrap_err().to_string();
    let want = format!(
        "{}:4:5: loop stopped after the iteration budget of 100 iterations per quad",
        f.dir.join("shader.wgsl").display()
    );
    assert!(e.starts_with(&want), "{e}");
}

/// The byte offsets docs/wgsl.md lists for `Frame` (what a wgpu host writing the same
/// struct uploads), read from the example shader's declaration.
#[test]
fn the_documented_frame_offsets() {
    let src = std::fs::read_to_string(root().join("scenes/wgsl/checker.wgsl")).unwrap();
    let s = quadraster_wgsl::WgslShader::new("checker.wgsl", &src).unwrap();
    let (g, b) = quadraster_wgsl::FRAME_BINDING;
    for (path, want) in [
        ("", (0, 496)),
        ("view_proj", (0, 64)),
        ("eye", (64, 12)),
        ("light_count", (76, 4)),
        ("ambient", (80, 12)),
        ("footprint_scale", (92, 4)),
        ("viewport", (96, 8)),
        ("lights", (112, 384)),
        ("lights[0].position", (112, 12)),
        ("lights[0].kind", (124, 4)),
        ("lights[0].direction", (128, 12)),
        ("lights[0].intensity", (144, 12)),
        ("lights[1]", (160, 48)),
    ] {
        assert_eq!(s.uniform_field(g, b, path).unwrap(), want, "{path}");
    }
    assert_eq!(
        s.uniform_type(g, b, "lights").unwrap().to_string(),
        format!(
            "array<struct {{ position: vec3<f32>, kind: u32, direction: vec3<f32>, intensity: vec3<f32> }}, {}>",
            quadraster_wgsl::MAX_LIGHTS
        )
    );
}

/// docs/wgsl.md's layout block declares the `Light` and `Frame` members the factory
/// fills, with the types it checks (the example shader's, read through naga).
#[test]
fn the_documented_layout_is_the_factorys() {
    let doc = std::fs::read_to_string(root().join("docs/wgsl.md")).unwrap();
    let at = doc.find("## Scene materials").expect("the section");
    let start = doc[at..]
        .find("```wgsl\nstruct Light")
        .expect("the layout block")
        + at;
    let block = &doc[start..start + doc[start..][3..].find("```").unwrap()];
    // "name: type," lines of each struct, comments cut.
    let members = |name: &str| -> Vec<String> {
        let s = block.find(&format!("struct {name} {{")).unwrap();
        let body = &block[s..s + block[s..].find("\n}").unwrap()];
        body.lines()
            .skip(1)
            .filter_map(|l| l.split("//").next())
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .map(|l| l.trim_end_matches(',').to_string())
            .collect()
    };
    let src = std::fs::read_to_string(root().join("scenes/wgsl/checker.wgsl")).unwrap();
    let s = quadraster_wgsl::WgslShader::new("checker.wgsl", &src).unwrap();
    let (g, b) = quadraster_wgsl::FRAME_BINDING;
    let listed = |t: quadraster_wgsl::UniformType| -> Vec<String> {
        let quadraster_wgsl::UniformType::Struct(m) = t else {
            panic!("a struct")
        };
        m.iter().map(|(n, t)| format!("{n}: {t}")).collect()
    };
    assert_eq!(
        members("Light"),
        listed(s.uniform_type(g, b, "lights[0]").unwrap())
    );
    let mut frame = listed(s.uniform_type(g, b, "").unwrap());
    let lights = frame.pop().unwrap();
    assert!(lights.starts_with("lights: array<struct"), "{lights}");
    frame.push(format!(
        "lights: array<Light, {}>",
        quadraster_wgsl::MAX_LIGHTS
    ));
    assert_eq!(members("Frame"), frame);
}

const TEXTURED: &str = "
@group(1) @binding(1) var albedo: texture_2d<f32>;
@group(1) @binding(2) var samp: sampler;
@fragment
fn main(@location(2) uv: vec2<f32>) -> @location(0) vec4<f32> {
    return textureSample(albedo, samp, uv * 4.0);
}";

#[test]
fn a_materials_textures_bind_to_the_shaders_by_name() {
    let png = root().join("scenes/textures/checker.png");
    let render = |filter: &str| {
        let f = Files::new(
            &format!("tex-{filter}"),
            TEXTURED,
            &format!(
                "texture_filter = \"{filter}\"\ntextures = {{ albedo = {:?} }}",
                png.display().to_string()
            ),
            1,
        );
        let mut scene = quadraster::scene::load(&f.scene()).unwrap_or_else(|e| panic!("{e}"));
        (scene.width, scene.height) = (64, 48);
        assert!(quadraster::render::scene_files(&scene).contains(&png));
        let one = render_rgb(&scene, 1);
        assert!(one == render_rgb(&scene, 2), "1 and 2 threads differ");
        one
    };
    let nearest = render("nearest");
    let mut colours: Vec<[u8; 3]> = nearest.pixels().map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(colours.len() > 2, "the texture's cells: {colours:?}");
    // The material's filter is the shader's sampler.
    assert!(nearest != render("trilinear"));
}

#[test]
fn texture_errors_name_the_entry_or_the_variable() {
    let png = root()
        .join("scenes/textures/checker.png")
        .display()
        .to_string();
    let f = Files::new(
        "tex-missing",
        TEXTURED,
        "textures = { albedo = \"none.png\" }",
        1,
    );
    let scene = f.scene().display().to_string();
    let e = quadraster::scene::load(&f.scene()).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!(
            "{scene}:17:23: materials[0].textures.albedo: texture file"
        )),
        "{e}"
    );
    let f = Files::new(
        "tex-unknown",
        TEXTURED,
        &format!("textures = {{ albedo = {png:?}, rough = {png:?} }}"),
        1,
    );
    let e = f.error();
    assert!(e.contains(":17:"), "{e}");
    assert!(e.contains("materials[0].textures.rough: "), "{e}");
    assert!(
        e.contains("reads no texture_2d<f32> named `rough` (it reads: albedo)"),
        "{e}"
    );
    let f = Files::new("tex-none", TEXTURED, "", 1);
    assert!(f
        .error()
        .contains("reads the texture `albedo` (@group(1) @binding(1)), which the material's textures table does not give"));
    let f = Files::new(
        "tex-group",
        &TEXTURED.replace("@group(1) @binding(1)", "@group(0) @binding(1)"),
        &format!("textures = {{ albedo = {png:?} }}"),
        1,
    );
    assert!(f
        .error()
        .contains("texture `albedo` at @group(0) @binding(1)"));
}
