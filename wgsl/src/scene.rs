//! Scene materials with a WGSL shader: the library's shader factory for them.
//!
//! [`SceneShaders`] compiles a material's `shader = "file.wgsl"` and fills its two
//! uniforms: the frame's camera and lights at [`FRAME_BINDING`] (every frame) and the
//! material's `uniforms` table at [`MATERIAL_BINDING`] (once, type-checked against the
//! shader's struct). The layout is `docs/wgsl.md`'s "Scene materials".

use std::path::Path;

use quadraster::quad::{FragmentShader, LaneMask, Quad, V4};
use quadraster::render::{CustomShader, FrameBindings, ShaderFactory};
use quadraster::scene::{MaterialShader, Scene, SceneError, UniformValue};
use quadraster::shading::standard::ShaderLight;
use quadraster::Error;

use crate::{Options, ScalarType, UniformType, WgslError, WgslShader};

/// `@group` and `@binding` of the frame uniform (`var<uniform> frame: Frame`).
pub const FRAME_BINDING: (u32, u32) = (0, 0);

/// `@group` and `@binding` of the material's uniform struct (its `uniforms` table).
pub const MATERIAL_BINDING: (u32, u32) = (1, 0);

/// The length of `Frame::lights` in the documented layout. A shader may declare
/// another; the scene's lights must fit in it.
pub const MAX_LIGHTS: u32 = 8;

/// The members of `Frame` and their types; a shader's `Frame` has any of them.
const FRAME_MEMBERS: [(&str, &str); 6] = [
    ("view_proj", "mat4x4<f32>"),
    ("eye", "vec3<f32>"),
    ("light_count", "u32"),
    ("ambient", "vec3<f32>"),
    ("footprint_scale", "f32"),
    ("viewport", "vec2<f32>"),
];

/// The members of `Light`.
const LIGHT_MEMBERS: [(&str, &str); 4] = [
    ("position", "vec3<f32>"),
    ("kind", "u32"),
    ("direction", "vec3<f32>"),
    ("intensity", "vec3<f32>"),
];

/// The shader factory for scene materials with a WGSL `shader` file; register it
/// with `quadraster::render::Renderer::with_shaders` (or `PreparedScene::with_shaders`).
#[derive(Clone, Debug, Default)]
pub struct SceneShaders {
    /// How each shader is compiled (entry point, overrides, iteration budget).
    pub options: Options,
}

/// A scene material's compiled WGSL shader with its bindings.
#[derive(Debug)]
pub struct SceneShader {
    shader: WgslShader,
    /// The `Frame` members the shader declares.
    frame: Vec<FrameField>,
}

#[derive(Clone, Copy, Debug)]
enum FrameField {
    ViewProj,
    Eye,
    LightCount,
    Ambient,
    FootprintScale,
    Viewport,
    /// `lights`, with its length.
    Lights(u32, [bool; 4]),
}

impl SceneShader {
    /// The compiled shader.
    pub fn shader(&self) -> &WgslShader {
        &self.shader
    }
}

/// A [`WgslError`] as a scene error: its file, line and column, its message and the
/// source line.
pub fn scene_error(e: &WgslError) -> SceneError {
    let (file, at) = match e {
        WgslError::Parse { file, at, .. }
        | WgslError::Validation { file, at, .. }
        | WgslError::Unsupported { file, at, .. }
        | WgslError::IterationBudget { file, at, .. } => (file, at.as_ref()),
        WgslError::Interface { file, .. } => (file, None),
    };
    let text = e.to_string();
    let head = match at {
        Some(l) => format!("{file}:{}:{}: ", l.line, l.column),
        None => format!("{file}: "),
    };
    SceneError {
        file: file.into(),
        line: at.map(|l| l.line as usize),
        column: at.map(|l| l.column as usize),
        parameter: None,
        message: text.strip_prefix(&head).unwrap_or(&text).to_string(),
    }
}

fn interface(path: &Path, message: String) -> Error {
    Error::Scene(SceneError::new(path, message))
}

impl ShaderFactory for SceneShaders {
    fn build(&self, scene: &Scene, material: usize) -> Result<Box<dyn CustomShader>, Error> {
        self.build_from(scene, material, None)
    }
}

impl SceneShaders {
    /// [`ShaderFactory::build`] with `source` in place of the material's shader file
    /// (an editor's text; errors still name the file).
    pub fn build_source(
        &self,
        scene: &Scene,
        material: usize,
        source: &str,
    ) -> Result<Box<dyn CustomShader>, Error> {
        self.build_from(scene, material, Some(source))
    }

    fn build_from(
        &self,
        scene: &Scene,
        material: usize,
        source: Option<&str>,
    ) -> Result<Box<dyn CustomShader>, Error> {
        let m = &scene.materials[material];
        let Some(ms) = &m.shader else {
            return Err(Error::parameter(
                "material",
                format!("material \"{}\" names no shader file", m.name),
            ));
        };
        let shader = match source {
            Some(src) => {
                WgslShader::with_options(&ms.path.display().to_string(), src, &self.options)
            }
            None => WgslShader::load(&ms.path, &self.options),
        };
        let mut shader = shader.map_err(|e| Error::Scene(scene_error(&e)))?;
        let mut frame = Vec::new();
        let mut material_read = false;
        for b in shader.uniform_bindings() {
            match (b.group, b.binding) {
                FRAME_BINDING => frame = frame_fields(&shader, &ms.path, scene)?,
                MATERIAL_BINDING => material_read = true,
                (g, n) => {
                    return Err(interface(
                        &ms.path,
                        format!(
                            "uniform `{}` at @group({g}) @binding({n}): a scene material binds \
                             the frame at @group(0) @binding(0) and its uniforms at @group(1) \
                             @binding(0) (docs/wgsl.md)",
                            b.name
                        ),
                    ))
                }
            }
        }
        if material_read {
            set_material(&mut shader, ms, &scene.source)?;
        } else if let Some(u) = ms.uniforms.first() {
            return Err(ms
                .uniform_error(
                    &scene.source,
                    0,
                    "",
                    format!(
                        "{} reads no material uniform at @group(1) @binding(0), so `{}` sets \
                         nothing",
                        ms.path.display(),
                        u.name
                    ),
                )
                .into());
        }
        bind_textures(&mut shader, scene, material)?;
        Ok(Box::new(SceneShader { shader, frame }))
    }
}

/// Binds the material's `textures` to the shader's group-1 `texture_2d<f32>`s by
/// variable name, and its sampler (`texture_filter`, `max_anisotropy`, repeating) to
/// every group-1 `sampler`.
fn bind_textures(shader: &mut WgslShader, scene: &Scene, material: usize) -> Result<(), Error> {
    let m = &scene.materials[material];
    let Some(ms) = &m.shader else { return Ok(()) };
    let sampler = quadraster::render::material_sampler(m.texture_filter, m.max_anisotropy);
    let bindings = shader.resource_bindings();
    let mut used = vec![false; ms.textures.len()];
    for (g, b, name, is_texture) in &bindings {
        let what = if *is_texture { "texture" } else { "sampler" };
        if *g != MATERIAL_BINDING.0 {
            return Err(interface(
                &ms.path,
                format!(
                    "{what} `{name}` at @group({g}) @binding({b}): a scene material's textures \
                     and samplers are in @group(1) (docs/wgsl.md)"
                ),
            ));
        }
        if !is_texture {
            shader
                .set_sampler(*g, *b, sampler)
                .map_err(|e| Error::Scene(scene_error(&e)))?;
            continue;
        }
        let Some(i) = ms.textures.iter().position(|t| t.name == *name) else {
            return Err(ms
                .error(
                    &scene.source,
                    "textures",
                    format!(
                        "{} reads the texture `{name}` (@group({g}) @binding({b})), which the \
                         material's textures table does not give",
                        ms.path.display()
                    ),
                )
                .into());
        };
        let t = &ms.textures[i];
        let space = if t.linear {
            quadraster::texture::ColorSpace::Linear
        } else {
            quadraster::texture::ColorSpace::Srgb
        };
        let tex = quadraster::texture::Texture::load(&t.path, space)?;
        shader
            .set_texture(*g, *b, std::sync::Arc::new(tex))
            .map_err(|e| Error::Scene(scene_error(&e)))?;
        used[i] = true;
    }
    if let Some(i) = used.iter().position(|u| !u) {
        let read: Vec<&str> = bindings
            .iter()
            .filter(|r| r.3)
            .map(|r| r.2.as_str())
            .collect();
        return Err(ms
            .texture_error(
                &scene.source,
                i,
                format!(
                    "{} reads no texture_2d<f32> named `{}` (it reads: {})",
                    ms.path.display(),
                    ms.textures[i].name,
                    if read.is_empty() {
                        "none".to_string()
                    } else {
                        read.join(", ")
                    }
                ),
            )
            .into());
    }
    Ok(())
}

/// The `Frame` members the shader declares, checked against the layout.
fn frame_fields(shader: &WgslShader, path: &Path, scene: &Scene) -> Result<Vec<FrameField>, Error> {
    let (g, b) = FRAME_BINDING;
    let bad = |m: String| {
        interface(
            path,
            format!("the frame uniform (@group(0) @binding(0)): {m}"),
        )
    };
    let UniformType::Struct(members) = shader
        .uniform_type(g, b, "")
        .map_err(|e| Error::Scene(scene_error(&e)))?
    else {
        return Err(bad("is not a struct (docs/wgsl.md: struct Frame)".into()));
    };
    let names = |list: &[(&str, &str)]| {
        list.iter()
            .map(|(n, _)| *n)
            .chain(if list.len() == FRAME_MEMBERS.len() {
                Some("lights")
            } else {
                None
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut out = Vec::new();
    for (name, ty) in &members {
        if name == "lights" {
            let UniformType::Array(elem, len) = ty else {
                return Err(bad(format!(
                    "`lights` is {ty}, the layout's is array<Light, {MAX_LIGHTS}>"
                )));
            };
            let UniformType::Struct(lm) = &**elem else {
                return Err(bad(format!(
                    "`lights` holds {elem}, the layout's Light is a struct"
                )));
            };
            let mut has = [false; 4];
            for (ln, lt) in lm {
                let k = LIGHT_MEMBERS
                    .iter()
                    .position(|(n, _)| n == ln)
                    .ok_or_else(|| {
                        bad(format!(
                            "Light has a member `{ln}` that is not in the layout ({})",
                            names(&LIGHT_MEMBERS)
                        ))
                    })?;
                if lt.to_string() != LIGHT_MEMBERS[k].1 {
                    return Err(bad(format!(
                        "Light member `{ln}` is {lt}, the layout's is {}",
                        LIGHT_MEMBERS[k].1
                    )));
                }
                has[k] = true;
            }
            if scene.lights.len() > *len as usize {
                return Err(bad(format!(
                    "`lights` holds {len} lights, and the scene has {}",
                    scene.lights.len()
                )));
            }
            out.push(FrameField::Lights(*len, has));
            continue;
        }
        let k = FRAME_MEMBERS
            .iter()
            .position(|(n, _)| n == name)
            .ok_or_else(|| {
                bad(format!(
                    "Frame has a member `{name}` that is not in the layout ({})",
                    names(&FRAME_MEMBERS)
                ))
            })?;
        if ty.to_string() != FRAME_MEMBERS[k].1 {
            return Err(bad(format!(
                "Frame member `{name}` is {ty}, the layout's is {}",
                FRAME_MEMBERS[k].1
            )));
        }
        out.push(
            [
                FrameField::ViewProj,
                FrameField::Eye,
                FrameField::LightCount,
                FrameField::Ambient,
                FrameField::FootprintScale,
                FrameField::Viewport,
            ][k],
        );
    }
    Ok(out)
}

/// Writes the material's `uniforms` into its struct: every member given (but those
/// named `_...`, padding), each of its type.
fn set_material(
    shader: &mut WgslShader,
    ms: &MaterialShader,
    scene_file: &Path,
) -> Result<(), Error> {
    let (g, b) = MATERIAL_BINDING;
    let ty = shader
        .uniform_type(g, b, "")
        .map_err(|e| Error::Scene(scene_error(&e)))?;
    let UniformType::Struct(members) = ty else {
        return Err(interface(
            &ms.path,
            format!("the material uniform (@group(1) @binding(0)) is {ty}, not a struct"),
        ));
    };
    let listed = || {
        members
            .iter()
            .map(|(n, t)| format!("{n}: {t}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for (i, u) in ms.uniforms.iter().enumerate() {
        let Some((_, t)) = members.iter().find(|(n, _)| *n == u.name) else {
            return Err(ms
                .uniform_error(
                    scene_file,
                    i,
                    "",
                    format!(
                        "the material struct of {} has no member `{}` (its members: {})",
                        ms.path.display(),
                        u.name,
                        listed()
                    ),
                )
                .into());
        };
        write_value(shader, &u.name, t, &u.value)
            .map_err(|(member, msg)| ms.uniform_error(scene_file, i, &member, msg))?;
    }
    let missing: Vec<&str> = members
        .iter()
        .map(|(n, _)| n.as_str())
        .filter(|n| !n.starts_with('_') && !ms.uniforms.iter().any(|u| u.name == *n))
        .collect();
    if !missing.is_empty() {
        return Err(ms
            .error(
                scene_file,
                "uniforms",
                format!(
                    "{} of the material struct of {} not given ({})",
                    if missing.len() == 1 {
                        "a member"
                    } else {
                        "members"
                    },
                    ms.path.display(),
                    missing
                        .iter()
                        .map(|n| format!("`{n}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
            .into());
    }
    Ok(())
}

/// A value's scalars, checked against `ty`, written at `path` of the material
/// uniform; an error names the member inside the value (`[1]`, `.color`).
fn write_value(
    shader: &mut WgslShader,
    path: &str,
    ty: &UniformType,
    v: &UniformValue,
) -> Result<(), (String, String)> {
    let here = |msg: String| (String::new(), msg);
    let inner = |sub: String, (m, msg): (String, String)| (format!("{sub}{m}"), msg);
    match ty {
        UniformType::Scalar(k) => {
            let bits = scalar(*k, v).map_err(|m| here(format!("{m}: the member is {ty}")))?;
            set(shader, path, *k, &[bits])
        }
        UniformType::Vector(n, k) => {
            let UniformValue::Array(a) = v else {
                return Err(here(format!(
                    "is {}, the member is {ty}: give [{}]",
                    what(v),
                    n_numbers(*n)
                )));
            };
            if a.len() != *n as usize {
                return Err(here(format!(
                    "has {} components, the member is {ty}",
                    a.len()
                )));
            }
            let bits = a
                .iter()
                .enumerate()
                .map(|(c, x)| {
                    scalar(*k, x)
                        .map_err(|m| (format!("[{c}]"), format!("{m}: the member is {ty}")))
                })
                .collect::<Result<Vec<_>, _>>()?;
            set(shader, path, *k, &bits)
        }
        UniformType::Matrix { cols, rows } => {
            let col = UniformType::Vector(*rows, ScalarType::F32);
            let UniformValue::Array(a) = v else {
                return Err(here(format!(
                    "is {}, the member is {ty}: give its {cols} columns",
                    what(v)
                )));
            };
            if a.len() != *cols as usize {
                return Err(here(format!("has {} columns, the member is {ty}", a.len())));
            }
            for (c, x) in a.iter().enumerate() {
                write_value(shader, &format!("{path}[{c}]"), &col, x)
                    .map_err(|e| inner(format!("[{c}]"), e))?;
            }
            Ok(())
        }
        UniformType::Array(elem, n) => {
            let UniformValue::Array(a) = v else {
                return Err(here(format!("is {}, the member is {ty}", what(v))));
            };
            if a.len() != *n as usize {
                return Err(here(format!(
                    "has {} elements, the member is {ty}",
                    a.len()
                )));
            }
            for (i, x) in a.iter().enumerate() {
                write_value(shader, &format!("{path}[{i}]"), elem, x)
                    .map_err(|e| inner(format!("[{i}]"), e))?;
            }
            Ok(())
        }
        UniformType::Struct(members) => {
            let UniformValue::Table(t) = v else {
                return Err(here(format!(
                    "is {}, the member is a struct: give a table",
                    what(v)
                )));
            };
            for (name, x) in t {
                let Some((_, mt)) = members.iter().find(|(n, _)| n == name) else {
                    return Err(here(format!(
                        "the struct has no member `{name}` (its members: {})",
                        members
                            .iter()
                            .map(|(n, _)| n.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    )));
                };
                write_value(shader, &format!("{path}.{name}"), mt, x)
                    .map_err(|e| inner(format!(".{name}"), e))?;
            }
            if let Some((n, _)) = members
                .iter()
                .find(|(n, _)| !n.starts_with('_') && !t.iter().any(|(k, _)| k == n))
            {
                return Err(here(format!("member `{n}` not given")));
            }
            Ok(())
        }
    }
}

fn n_numbers(n: u32) -> String {
    vec!["x"; n as usize].join(", ")
}

fn what(v: &UniformValue) -> &'static str {
    match v {
        UniformValue::Int(_) => "an integer",
        UniformValue::Float(_) => "a float",
        UniformValue::Array(_) => "an array",
        UniformValue::Table(_) => "a table",
    }
}

/// One scalar's bits: a TOML integer or float for `f32`, an integer in range for
/// `i32` and `u32`.
fn scalar(k: ScalarType, v: &UniformValue) -> Result<u32, String> {
    match (k, v) {
        (ScalarType::F32, UniformValue::Float(x)) => {
            let f = *x as f32;
            if x.is_finite() && !f.is_finite() {
                return Err(format!("{x} is out of f32's range"));
            }
            Ok(f.to_bits())
        }
        (ScalarType::F32, UniformValue::Int(i)) => Ok((*i as f32).to_bits()),
        (ScalarType::I32, UniformValue::Int(i)) => i32::try_from(*i)
            .map(|x| x as u32)
            .map_err(|_| format!("{i} is out of i32's range")),
        (ScalarType::U32, UniformValue::Int(i)) => {
            u32::try_from(*i).map_err(|_| format!("{i} is out of u32's range"))
        }
        (ScalarType::I32 | ScalarType::U32, UniformValue::Float(x)) => Err(format!(
            "{x} is a float, an integer member takes an integer"
        )),
        (ScalarType::Bool, _) => Err("a bool member cannot be set".into()),
        (_, v) => Err(format!("is {}, a scalar member takes a number", what(v))),
    }
}

fn set(
    shader: &mut WgslShader,
    path: &str,
    k: ScalarType,
    bits: &[u32],
) -> Result<(), (String, String)> {
    let (g, b) = MATERIAL_BINDING;
    let r = match k {
        ScalarType::F32 => {
            let v: Vec<f32> = bits.iter().map(|&x| f32::from_bits(x)).collect();
            shader.set_f32(g, b, path, &v)
        }
        ScalarType::I32 => {
            let v: Vec<i32> = bits.iter().map(|&x| x as i32).collect();
            shader.set_i32(g, b, path, &v)
        }
        ScalarType::U32 | ScalarType::Bool => shader.set_u32(g, b, path, bits),
    };
    r.map_err(|e| (String::new(), e.to_string()))
}

impl CustomShader for SceneShader {
    fn trace(&self, quad: &Quad) -> Option<quadraster::render::ShaderTrace> {
        self.shader.trace_quad(quad).ok()
    }

    fn set_frame(&mut self, frame: &FrameBindings<'_>) {
        let (g, b) = FRAME_BINDING;
        let s = &mut self.shader;
        // The members were checked against the layout when the shader was built.
        let ok = |r: Result<(), WgslError>| r.expect("a Frame member of the checked layout");
        for f in &self.frame {
            match *f {
                FrameField::ViewProj => {
                    ok(s.set_f32(g, b, "view_proj", &frame.view_proj.to_cols_array()))
                }
                FrameField::Eye => ok(s.set_f32(g, b, "eye", &frame.eye.to_array())),
                FrameField::LightCount => {
                    ok(s.set_u32(g, b, "light_count", &[light_count(frame, &self.frame)]))
                }
                FrameField::Ambient => ok(s.set_f32(g, b, "ambient", &frame.ambient.to_array())),
                FrameField::FootprintScale => {
                    ok(s.set_f32(g, b, "footprint_scale", &[frame.footprint_scale]))
                }
                FrameField::Viewport => ok(s.set_f32(
                    g,
                    b,
                    "viewport",
                    &[frame.size.0 as f32, frame.size.1 as f32],
                )),
                FrameField::Lights(len, has) => {
                    for (i, l) in frame.lights.iter().take(len as usize).enumerate() {
                        let (kind, position, direction, intensity) = match *l {
                            ShaderLight::Point {
                                position,
                                intensity,
                            } => (0u32, position, Default::default(), intensity),
                            ShaderLight::Directional {
                                direction,
                                irradiance,
                            } => (1, Default::default(), direction, irradiance),
                        };
                        let p = |m: &str| format!("lights[{i}].{m}");
                        if has[0] {
                            ok(s.set_f32(g, b, &p("position"), &position.to_array()));
                        }
                        if has[1] {
                            ok(s.set_u32(g, b, &p("kind"), &[kind]));
                        }
                        if has[2] {
                            ok(s.set_f32(g, b, &p("direction"), &direction.to_array()));
                        }
                        if has[3] {
                            ok(s.set_f32(g, b, &p("intensity"), &intensity.to_array()));
                        }
                    }
                }
            }
        }
    }

    fn take_error(&self) -> Result<(), Error> {
        self.shader
            .take_error()
            .map_err(|e| Error::Scene(scene_error(&e)))
    }
}

/// The lights the shader's `lights` array holds.
fn light_count(frame: &FrameBindings<'_>, fields: &[FrameField]) -> u32 {
    let len = fields.iter().find_map(|f| match f {
        FrameField::Lights(len, _) => Some(*len),
        _ => None,
    });
    let n = frame.lights.len() as u32;
    len.map_or(n, |len| n.min(len))
}

impl FragmentShader for SceneShader {
    fn shade(&self, quad: &Quad) -> V4 {
        self.shader.shade(quad)
    }
    fn shade_kept(&self, quad: &Quad) -> (V4, LaneMask) {
        self.shader.shade_kept(quad)
    }
    fn shade_pair_kept(&self, a: &Quad, b: &Quad) -> [(V4, LaneMask); 2] {
        self.shader.shade_pair_kept(a, b)
    }
}
