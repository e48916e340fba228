//! A material's own fragment shader: `shader = "file.wgsl"` and its `uniforms`.
//!
//! The library does not compile shaders (it has no WGSL front end): a scene keeps the
//! file's path and the uniform values as the scene file gave them, each with its line,
//! and the host's [`crate::render::ShaderFactory`] turns them into a fragment shader
//! when the scene is prepared (`quadraster-wgsl` provides one). Checking a value
//! against the shader's types is the factory's: it knows them. Its errors name the
//! scene file, the value's line and the member through [`MaterialShader::uniform_error`].

use std::path::{Path, PathBuf};

use super::SceneError;

/// A uniform value as the scene file gives it: numbers, arrays of them (vectors,
/// matrix columns, arrays) and tables (structs), nested.
#[derive(Debug, Clone, PartialEq)]
pub enum UniformValue {
    /// A TOML integer (`3`): for `i32` and `u32` members, or `f32` ones.
    Int(i64),
    /// A TOML float (`0.5`): for `f32` members.
    Float(f64),
    /// A TOML array: a vector's components, a matrix's columns or an array's elements.
    Array(Vec<UniformValue>),
    /// A TOML table: a struct's members, in file order.
    Table(Vec<(String, UniformValue)>),
}

/// One entry of a material's `uniforms` table.
#[derive(Debug, Clone, PartialEq)]
pub struct ShaderUniform {
    /// The member of the shader's material struct it sets.
    pub name: String,
    /// The value.
    pub value: UniformValue,
    /// 1-based line and column of the value in the scene file (`None` for a scene
    /// built in code).
    pub at: Option<(usize, usize)>,
}

/// One entry of a material's `textures` table: an image the shader's
/// `texture_2d<f32>` of that name reads.
#[derive(Debug, Clone, PartialEq)]
pub struct ShaderTexture {
    /// The shader's texture variable.
    pub name: String,
    /// The image, as a path absolute or relative to the working directory.
    pub path: PathBuf,
    /// Decoded as linear data (normal maps, masks) instead of sRGB colour.
    pub linear: bool,
    /// 1-based line and column of the entry in the scene file.
    pub at: Option<(usize, usize)>,
}

/// `shader = "..."` of a material: the file and its uniform values.
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialShader {
    /// The shader file, as a path absolute or relative to the working directory (the
    /// scene file gives it relative to itself).
    pub path: PathBuf,
    /// The `uniforms` table, in file order.
    pub uniforms: Vec<ShaderUniform>,
    /// The `textures` table, in file order (sampled with the material's
    /// `texture_filter` and `max_anisotropy`).
    pub textures: Vec<ShaderTexture>,
    /// The scene parameter of the material (`materials[2]`), for errors.
    pub parameter: String,
    /// 1-based line and column of the material's table in the scene file.
    pub at: Option<(usize, usize)>,
}

impl MaterialShader {
    /// A shader for a scene built in code: `path` with `uniforms` (no lines).
    pub fn new(path: impl Into<PathBuf>, uniforms: Vec<(String, UniformValue)>) -> Self {
        MaterialShader {
            path: path.into(),
            uniforms: uniforms
                .into_iter()
                .map(|(name, value)| ShaderUniform {
                    name,
                    value,
                    at: None,
                })
                .collect(),
            textures: Vec::new(),
            parameter: "material".into(),
            at: None,
        }
    }

    /// An error about the material (`what` after its parameter, e.g. `shader`), at its
    /// table's line in `scene_file`.
    pub fn error(&self, scene_file: &Path, what: &str, message: impl Into<String>) -> SceneError {
        let param = if what.is_empty() {
            self.parameter.clone()
        } else {
            format!("{}.{what}", self.parameter)
        };
        place(SceneError::param(scene_file, param, message), self.at)
    }

    /// An error about uniform `i` (`member` is the path inside it, `""` or `.color`),
    /// at its value's line in `scene_file`.
    pub fn uniform_error(
        &self,
        scene_file: &Path,
        i: usize,
        member: &str,
        message: impl Into<String>,
    ) -> SceneError {
        let u = &self.uniforms[i];
        place(
            SceneError::param(
                scene_file,
                format!("{}.uniforms.{}{member}", self.parameter, u.name),
                message,
            ),
            u.at,
        )
    }

    /// An error about texture `i`, at its entry's line in `scene_file`.
    pub fn texture_error(
        &self,
        scene_file: &Path,
        i: usize,
        message: impl Into<String>,
    ) -> SceneError {
        let t = &self.textures[i];
        place(
            SceneError::param(
                scene_file,
                format!("{}.textures.{}", self.parameter, t.name),
                message,
            ),
            t.at,
        )
    }
}

fn place(mut e: SceneError, at: Option<(usize, usize)>) -> SceneError {
    if let Some((line, column)) = at {
        e.line = Some(line);
        e.column = Some(column);
    }
    e
}

/// A TOML value as a [`UniformValue`], or what it is instead.
pub(crate) fn uniform_value(v: &toml::Value) -> Result<UniformValue, String> {
    Ok(match v {
        toml::Value::Integer(i) => UniformValue::Int(*i),
        toml::Value::Float(x) => UniformValue::Float(*x),
        toml::Value::Array(a) => {
            UniformValue::Array(a.iter().map(uniform_value).collect::<Result<_, _>>()?)
        }
        toml::Value::Table(t) => UniformValue::Table(
            t.iter()
                .map(|(k, v)| Ok((k.clone(), uniform_value(v)?)))
                .collect::<Result<_, String>>()?,
        ),
        toml::Value::Boolean(_) => {
            return Err("is a boolean; a WGSL uniform holds numbers (use 0 or 1 for a u32)".into())
        }
        toml::Value::String(_) => {
            return Err("is a string; a uniform value is a number, an array or a table".into())
        }
        toml::Value::Datetime(_) => {
            return Err("is a date; a uniform value is a number, an array or a table".into())
        }
    })
}
