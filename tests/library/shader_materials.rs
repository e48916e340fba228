//! Scene materials with their own shader file (`shader = "file.wgsl"`): what the
//! library checks when it loads one, the uniform values it keeps (with their lines),
//! the error without a shader factory, and a factory's shader drawn by the colour
//! view and the inspector in place of the standard shader. (WGSL itself runs in
//! quadraster-wgsl: its tests, `wgsl/tests/wgsl/scene_materials.rs`, compile these
//! files.)

use crate::common::TempDir;

use std::path::Path;

use glam::Vec3;
use quadraster::quad::{FragmentShader, Quad, F4, V4};
use quadraster::render::{
    CustomShader, FrameBindings, FrameOptions, PreparedScene, RenderOptions, Renderer,
    ShaderFactory,
};
use quadraster::scene::{Scene, UniformValue};
use quadraster::views::{Quantity, View};
use quadraster::Error;

/// A scene file in a fresh folder beside an (empty) `flat.wgsl`: a plane with
/// `material` (a TOML `[[materials]]` body) and one directional light.
fn scene_with(tmp: &TempDir, material: &str) -> std::path::PathBuf {
    std::fs::write(
        tmp.join("flat.wgsl"),
        "// read by the factory, not the library\n",
    )
    .unwrap();
    let path = tmp.join("scene.toml");
    let text = format!(
        "width = 32\nheight = 24\n\n[camera]\neye = [0, 2, 3]\ntarget = [0, 0, 0]\n\n\
         [[lights]]\nkind = \"directional\"\ndirection = [0, -1, 0]\n\n\
         [[materials]]\n{material}\n\n[[objects]]\nshape = \"plane\"\nsize = 4\nmaterial = \"m\"\n"
    );
    std::fs::write(&path, text).unwrap();
    path
}

fn load_err(tmp: &TempDir, material: &str) -> String {
    let path = scene_with(tmp, material);
    match quadraster::scene::load(&path) {
        Ok(_) => panic!("{material}: loaded"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn uniforms_are_kept_in_file_order_with_their_lines() {
    let tmp = TempDir::new("shader-material");
    let path = scene_with(
        &tmp,
        "name = \"m\"\nshader = \"flat.wgsl\"\n[materials.uniforms]\nzeta = 2\n\
         color = [0.5, 0.25, 1]\nlight = { gain = 1.5, dir = [[1, 0], [0, 1]] }",
    );
    let scene = quadraster::scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let s = scene.materials[0].shader.as_ref().expect("a shader");
    assert_eq!(s.path, tmp.join("flat.wgsl"));
    assert_eq!(s.parameter, "materials[0]");
    let names: Vec<&str> = s.uniforms.iter().map(|u| u.name.as_str()).collect();
    assert_eq!(names, ["zeta", "color", "light"]);
    // [[materials]] is line 12 of the file.
    assert_eq!(s.at, Some((12, 1)));
    assert_eq!(s.uniforms[0].at, Some((16, 8)));
    assert_eq!(s.uniforms[1].at, Some((17, 9)));
    assert_eq!(s.uniforms[0].value, UniformValue::Int(2));
    assert_eq!(
        s.uniforms[1].value,
        UniformValue::Array(vec![
            UniformValue::Float(0.5),
            UniformValue::Float(0.25),
            UniformValue::Int(1)
        ])
    );
    let UniformValue::Table(t) = &s.uniforms[2].value else {
        panic!("a table: {:?}", s.uniforms[2].value)
    };
    assert!(t
        .iter()
        .any(|(k, v)| k == "gain" && *v == UniformValue::Float(1.5)));
    // The shader file is one of the scene's files (cache keys, serve's reload).
    assert!(quadraster::render::scene_files(&scene).contains(&tmp.join("flat.wgsl")));
    // Its meshes get tangents (the shader's @location(3)).
    assert_eq!(
        scene.objects[0].mesh.tangents.len(),
        scene.objects[0].mesh.positions.len()
    );
}

#[test]
fn bad_shader_materials_are_errors_at_their_line() {
    let tmp = TempDir::new("shader-material");
    let scene = tmp.join("scene.toml").display().to_string();
    for (material, want) in [
        (
            "name = \"m\"\nshader = \"missing.wgsl\"",
            format!(
                "{scene}:14:10: materials[0].shader: shader file {} not found",
                tmp.join("missing.wgsl").display()
            ),
        ),
        (
            "name = \"m\"\nuniforms = { a = 1 }",
            format!("{scene}:12:1: materials[0].uniforms: is only used with shader = \"...\""),
        ),
        (
            "name = \"m\"\ntextures = { a = \"flat.wgsl\" }",
            format!("{scene}:12:1: materials[0].textures: is only used with shader = \"...\""),
        ),
        (
            "name = \"m\"\nshader = \"flat.wgsl\"\ntextures = { a = \"none.png\" }",
            format!(
                "{scene}:15:18: materials[0].textures.a: texture file {} not found",
                tmp.join("none.png").display()
            ),
        ),
        (
            "name = \"m\"\nshader = \"flat.wgsl\"\ntextures = { a = 3 }",
            format!("{scene}:15:18: a texture is a path or"),
        ),
        (
            "name = \"m\"\nshader = \"flat.wgsl\"\nroughness = 0.2",
            format!("{scene}:12:1: materials[0].roughness: is a parameter of the standard shader"),
        ),
        (
            "name = \"m\"\nshader = \"flat.wgsl\"\nbase_color = [1, 0, 0]",
            format!("{scene}:12:1: materials[0].base_color: is a parameter of the standard shader"),
        ),
        (
            "name = \"m\"\nshader = \"flat.wgsl\"\nuniforms = { on = true }",
            format!("{scene}:15:19: materials[0].uniforms.on: is a boolean"),
        ),
        (
            "name = \"m\"\nshader = \"flat.wgsl\"\nuniforms = { label = \"x\" }",
            format!("{scene}:15:22: materials[0].uniforms.label: is a string"),
        ),
        (
            "name = \"m\"\nshader = 3",
            format!("{scene}:14:10: shader: invalid type: integer `3`, expected a string"),
        ),
    ] {
        let e = load_err(&tmp, material);
        assert!(
            e.starts_with(&want),
            "{material}:\n got  {e}\n want {want}..."
        );
    }
}

#[test]
fn a_shader_material_needs_forward_shading() {
    let tmp = TempDir::new("shader-material");
    let path = scene_with(&tmp, "name = \"m\"\nshader = \"flat.wgsl\"");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, format!("shading = \"deferred\"\n{text}")).unwrap();
    let e = quadraster::scene::load(&path).unwrap_err().to_string();
    assert!(
        e.contains(
            ":13:1: materials[0].shader: a material with a shader file needs shading = \"forward\""
        ),
        "{e}"
    );
}

#[test]
fn without_a_factory_the_colour_view_names_the_material_and_the_crate() {
    let tmp = TempDir::new("shader-material");
    let path = scene_with(&tmp, "name = \"m\"\nshader = \"flat.wgsl\"");
    let scene = quadraster::scene::load(&path).unwrap();
    let e = quadraster::render::render(&scene, &RenderOptions::default())
        .unwrap_err()
        .to_string();
    for want in [
        ":12:1: materials[0].shader: material \"m\" names the shader file",
        "flat.wgsl",
        "without a shader factory",
        "quadraster-wgsl",
    ] {
        assert!(e.contains(want), "{want:?} not in: {e}");
    }
    let e = quadraster::inspect::inspect(&scene, 16, 12, Quantity::UvX, Default::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("quadraster-wgsl"), "{e}");
    // The views that do not shade with the material still draw.
    quadraster::render::render(&scene, &RenderOptions::for_view(View::Depth)).unwrap();
}

/// A factory whose shader writes the material's `gain` uniform times the frame's
/// eye height (red) and light count (green), so the test sees both bindings.
struct Probe;

struct ProbeShader {
    gain: f32,
    eye_y: f32,
    lights: f32,
}

impl FragmentShader for ProbeShader {
    fn shade(&self, _: &Quad) -> V4 {
        V4::new(
            F4::splat(self.gain * self.eye_y),
            F4::splat(self.lights),
            F4::ZERO,
            F4::ONE,
        )
    }
}

impl CustomShader for ProbeShader {
    fn set_frame(&mut self, frame: &FrameBindings<'_>) {
        self.eye_y = frame.eye.y;
        self.lights = frame.lights.len() as f32;
    }
}

impl ShaderFactory for Probe {
    fn build(&self, scene: &Scene, material: usize) -> Result<Box<dyn CustomShader>, Error> {
        let s = scene.materials[material].shader.as_ref().unwrap();
        let gain = match s.uniforms.iter().position(|u| u.name == "gain") {
            Some(i) => match s.uniforms[i].value {
                UniformValue::Float(x) => x as f32,
                _ => return Err(s.uniform_error(&scene.source, i, "", "not a float").into()),
            },
            None => return Err(s.error(&scene.source, "uniforms", "gain not given").into()),
        };
        Ok(Box::new(ProbeShader {
            gain,
            eye_y: 0.0,
            lights: 0.0,
        }))
    }
}

#[test]
fn a_factory_shader_draws_in_the_colour_view_and_the_inspector() {
    let tmp = TempDir::new("shader-material");
    let path = scene_with(
        &tmp,
        "name = \"m\"\nshader = \"flat.wgsl\"\nuniforms = { gain = 0.25 }",
    );
    let scene = quadraster::scene::load(&path).unwrap();
    let mut r = Renderer::with_shaders(&scene, &Probe).unwrap_or_else(|e| panic!("{e}"));
    let img = r.render(&RenderOptions::default()).unwrap().data;
    // The plane covers the centre: 0.25 * eye.y (2) and one light.
    assert_eq!(img.get(16, 12), [0.5, 1.0, 0.0, 1.0]);
    // The camera moves: set_frame sees it before the next frame.
    let mut cam = scene.camera;
    cam.eye = Vec3::new(0.0, 3.0, 3.0);
    r.set_camera(cam);
    let img = r.render(&RenderOptions::default()).unwrap().data;
    assert_eq!(img.get(16, 12), [0.75, 1.0, 0.0, 1.0]);
    // On 1 and 2 threads the same pixels.
    let two = r
        .render(&RenderOptions {
            frame: FrameOptions {
                threads: Some(2),
                ..Default::default()
            },
            ..Default::default()
        })
        .unwrap()
        .data;
    assert_eq!(img.pixels, two.pixels);
    let report = r
        .inspect(16, 12, Quantity::UvX, Default::default(), Some(1))
        .unwrap();
    assert_eq!(report.final_color, [0.75, 1.0, 0.0, 1.0]);
    let rec = report.quads.last().expect("the plane's quad");
    assert_eq!(
        rec.shader.as_deref(),
        Some(&*tmp.join("flat.wgsl").display().to_string())
    );
    assert_eq!(rec.lanes[0].color, [0.75, 1.0, 0.0]);
    // The factory's own errors keep the scene file and the uniform's line.
    let path = scene_with(
        &tmp,
        "name = \"m\"\nshader = \"flat.wgsl\"\nuniforms = { gain = 1 }",
    );
    let scene = quadraster::scene::load(&path).unwrap();
    let e = PreparedScene::with_shaders(&scene, &Probe)
        .err()
        .unwrap()
        .to_string();
    assert_eq!(
        e,
        format!(
            "{}:15:21: materials[0].uniforms.gain: not a float",
            Path::new(&path).display()
        )
    );
}
