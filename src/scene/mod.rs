//! Scenes: files in, plain data out.
//!
//! `load` reads a `.toml` scene (format in `file.rs`) or a bare `.obj` mesh (plain
//! or gzip-compressed, `gzip.rs`) and returns a [`Scene`]: image size, camera,
//! lights, materials and objects with shared meshes, all validated, so the renderer
//! never parses or checks anything. Parsing (serde, tobj) and checking are
//! separate steps so that a bad value is reported with the parameter's name, and a
//! bad token with its line and column. Nothing here panics on bad input or prints.

mod camera;
mod error;
mod file;
mod gzip;
mod light;
mod material;
mod mesh;
mod obj;
pub mod primitives;
mod shader;
pub mod shading;
mod triangulate;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{Mat4, Vec2, Vec3};

pub use camera::Camera;
pub use error::SceneError;
pub use light::Light;
pub use material::{Material, TextureFilter};
pub use mesh::Mesh;
pub use obj::{load_obj, load_obj_from_str, ObjPart, MAX_FACE_CORNERS};
pub use shader::{MaterialShader, ShaderTexture, ShaderUniform, UniformValue};

use crate::shading::brdf::Ndf;
use crate::shading::glints::{zirr_kaplanyan16, GlintMaterial, GlintMethod};
use crate::shading::normal_map::NormalMapFiltering;
use crate::shading::specular_aa::{self, SpecularAa};
use file::{
    GlintMethodName, LightKind, NdfName, NormalMapFilteringName, ObjectFile, ScaleFile, SceneFile,
    ShapeKind, SpecularAaName,
};
pub use shading::{DeferredFootprint, Shading};

/// Largest accepted image side.
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// Narrowest accepted vertical field of view, in degrees. Below it the projection's
/// focal length (`1 / tan(fov / 2)`) runs past what f32 clip coordinates can carry.
pub const MIN_FOV_Y_DEGREES: f32 = 1e-3;

/// Checks a vertical field of view: finite, at least [`MIN_FOV_Y_DEGREES`], below 180.
pub fn check_fov(fov_y_degrees: f32) -> Result<(), String> {
    if (MIN_FOV_Y_DEGREES..180.0).contains(&fov_y_degrees) {
        Ok(())
    } else {
        Err(format!(
            "fov_y_degrees must be between {MIN_FOV_Y_DEGREES} and 180 (exclusive), got \
             {fov_y_degrees}"
        ))
    }
}

/// [`Camera::validate`] with messages that name the real cause where it does not: a
/// field of view out of range, an eye so far from its target that f32 arithmetic
/// overflows, or, for a camera whose eye was `framed` to the scene bounds `(min, max,
/// aspect)` by [`Camera::frame_bounds_with_fov`], a field of view too wide to frame at
/// or bounds too large to frame at all.
pub fn check_camera(camera: &Camera, framed: Option<(Vec3, Vec3, f32)>) -> Result<(), String> {
    check_fov(camera.fov_y_degrees)?;
    let v = |v: Vec3| format!("[{}, {}, {}]", v.x, v.y, v.z);
    let result = camera.validate();
    if let (Err(_), Some((min, max, aspect))) = (&result, framed) {
        let at_fov = Camera::frame_bounds_with_fov(min, max, aspect, camera.fov_y_degrees);
        if at_fov.validate().is_err() {
            return Err(
                if Camera::frame_bounds(min, max, aspect).validate().is_ok() {
                    format!(
                    "fov_y_degrees {} is too wide to frame the scene (the framed camera's near \
                     plane would be at {}); give a smaller fov_y_degrees, or eye and target",
                    camera.fov_y_degrees, at_fov.near
                )
                } else {
                    format!(
                        "cannot frame the scene: its bounds {} to {} are too large for f32 camera \
                     arithmetic; give eye and target",
                        v(min),
                        v(max)
                    )
                },
            );
        }
    }
    let d = camera.target - camera.eye;
    if camera.eye.is_finite() && camera.target.is_finite() && !d.length_squared().is_finite() {
        return Err(format!(
            "eye {} is too far from target {} for f32 camera arithmetic (the squared distance \
             overflows); keep them within 1e18 of each other",
            v(camera.eye),
            v(camera.target)
        ));
    }
    result
}

/// Most lights a scene may have: every fragment shades every light, so the render
/// time grows with their number; the scenes here have at most 3.
pub const MAX_LIGHTS: usize = 256;

/// Most objects a scene may have, counting each material part of an OBJ as one (every
/// object is a draw that visits the tiles it covers); Sponza is 25.
pub const MAX_OBJECTS: usize = 65_536;

/// Image size used by [`Scene::from_obj`].
pub const OBJ_DEFAULT_SIZE: (u32, u32) = (800, 600);

/// Everything the renderer needs to draw one image.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The file this scene came from.
    pub source: PathBuf,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Linear RGB where nothing is drawn.
    pub background: Vec3,
    /// Linear RGB ambient light.
    pub ambient: Vec3,
    /// The camera.
    pub camera: Camera,
    /// Light sources (at least one).
    pub lights: Vec<Light>,
    /// Forward (the default) or deferred shading, with its footprint source.
    pub shading: Shading,
    /// Objects in draw order.
    pub objects: Vec<Object>,
    /// Materials; `Object::material` indexes this.
    pub materials: Vec<Material>,
    /// Every file the loader read to build this scene: the scene file, its meshes and
    /// their MTL libraries, sorted (empty for a scene built in code). Textures and
    /// normal maps are read when the scene is prepared; their paths are in
    /// `materials`. [`crate::frame::scene_files`] is both together.
    pub files: Vec<PathBuf>,
}

/// A mesh placed in the world.
#[derive(Debug, Clone)]
pub struct Object {
    /// The mesh, shared between objects that use the same file.
    pub mesh: Arc<Mesh>,
    /// World-from-object transform.
    pub transform: Mat4,
    /// Index into `Scene::materials`.
    pub material: usize,
}

/// Load a scene: `.toml` as a scene file, `.obj` (or gzip-compressed `.obj.gz`,
/// `gzip`) as a bare mesh ([`Scene::from_obj`]).
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    if gzip::is_obj_gz(path) {
        return Scene::from_obj(path);
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("toml") => Scene::from_toml_file(path),
        Some("obj") => Scene::from_obj(path),
        _ => Err(SceneError::new(
            path,
            "unknown scene file type (expected .toml or .obj)",
        )),
    }
}

impl Scene {
    /// Read and build a TOML scene file.
    pub fn from_toml_file(path: &Path) -> Result<Scene, SceneError> {
        let bytes = obj::read_within_budget(path, "scene")?;
        let text = String::from_utf8(bytes).map_err(|e| {
            let line = e.as_bytes()[..e.utf8_error().valid_up_to()]
                .iter()
                .filter(|&&b| b == b'\n')
                .count()
                + 1;
            SceneError::at_line(path, line, "not valid UTF-8")
        })?;
        Scene::from_toml_str(&text, path)
    }

    /// Build a scene from TOML text; `source` names it in errors and relative
    /// paths are resolved against its directory.
    pub fn from_toml_str(text: &str, source: &Path) -> Result<Scene, SceneError> {
        let file: SceneFile =
            toml::from_str(text).map_err(|e| SceneError::from_toml(source, text, &e))?;
        let mut b = Builder::new(source);
        b.text = text;
        let mut scene = b.build(file)?;
        scene.attach_tangents();
        Ok(scene)
    }

    /// Generates tangents for the meshes whose material needs a tangent frame
    /// (anisotropic roughness, a normal map, a shader file: its `@location(3)`); the others stay without, so they pay
    /// nothing.
    /// A mesh shared by several objects gets its tangents once and stays shared (the
    /// car of `scenes/perf/` is 17 instances of one wheel: one copy with tangents, not 17).
    pub fn attach_tangents(&mut self) {
        // (mesh without tangents, the same mesh with them)
        let mut done: Vec<(Arc<Mesh>, Arc<Mesh>)> = Vec::new();
        for obj in &mut self.objects {
            let m = &self.materials[obj.material];
            let needs = m.anisotropic_roughness.is_some()
                || m.normal_map.is_some()
                || m.shader.is_some()
                || m.glints
                    .is_some_and(|g| g.params.anisotropic_roughness.is_some());
            if needs && obj.mesh.tangents.len() != obj.mesh.positions.len() {
                if let Some((_, with)) = done.iter().find(|(o, _)| Arc::ptr_eq(o, &obj.mesh)) {
                    obj.mesh = with.clone();
                    continue;
                }
                let mut mesh = (*obj.mesh).clone();
                mesh.ensure_tangents();
                let with = Arc::new(mesh);
                done.push((std::mem::replace(&mut obj.mesh, with.clone()), with));
            }
        }
    }

    /// A scene for a bare OBJ: 800x600, default background and ambient, the
    /// default directional light, each part with its MTL material or the
    /// default grey, and the camera of [`Camera::frame_bounds`].
    pub fn from_obj(path: &Path) -> Result<Scene, SceneError> {
        let mut b = Builder::new(path);
        let parts = obj::load_obj_recording(path, &mut b.files)?;
        if parts.len() > MAX_OBJECTS {
            return Err(SceneError::new(
                path,
                format!(
                    "a scene may have at most {MAX_OBJECTS} objects (one for each material used), \
                     this file has {}",
                    parts.len()
                ),
            ));
        }
        for part in parts {
            let material = match part.material {
                Some(m) => b.add_obj_material(path, m),
                None => b.default_material(),
            };
            b.objects.push(Object {
                mesh: Arc::new(part.mesh),
                transform: Mat4::IDENTITY,
                material,
            });
        }
        let (width, height) = OBJ_DEFAULT_SIZE;
        let (min, max) = scene_bounds(&b.objects);
        let aspect = width as f32 / height as f32;
        let camera = Camera::frame_bounds(min, max, aspect);
        check_camera(&camera, Some((min, max, aspect)))
            .map_err(|m| SceneError::param(path, "camera", m))?;
        Ok(Scene {
            source: path.to_path_buf(),
            width,
            height,
            background: Vec3::from(file::default_background()),
            ambient: Vec3::from(file::default_ambient()),
            camera,
            lights: vec![Light::default_directional()],
            shading: Shading::Forward,
            objects: b.objects,
            files: Builder::sorted_files(b.files),
            materials: b.materials,
        })
    }

    /// Width over height.
    pub fn aspect(&self) -> f32 {
        self.width as f32 / self.height as f32
    }

    /// Sets the specular antialiasing method of every material, overriding what the
    /// scene file chose (e.g. to compare methods on one scene).
    pub fn set_specular_aa(&mut self, method: SpecularAa) {
        for m in &mut self.materials {
            m.specular_aa = method;
        }
    }
}

/// Whether `a` and `b` name the same existing file (by canonical path).
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// World-space bounds of all objects (transformed box corners); a unit box if none.
fn scene_bounds(objects: &[Object]) -> (Vec3, Vec3) {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for o in objects {
        if let Some((a, b)) = o.mesh.bounds() {
            for i in 0..8 {
                let c = Vec3::new(
                    if i & 1 == 0 { a.x } else { b.x },
                    if i & 2 == 0 { a.y } else { b.y },
                    if i & 4 == 0 { a.z } else { b.z },
                );
                let w = o.transform.transform_point3(c);
                lo = lo.min(w);
                hi = hi.max(w);
            }
        }
    }
    if lo.cmple(hi).all() {
        (lo, hi)
    } else {
        (Vec3::splat(-0.5), Vec3::splat(0.5))
    }
}

/// The parts of one loaded OBJ file, meshes shared between objects.
type LoadedObj = Vec<(Arc<Mesh>, Option<Material>)>;

/// Turns a parsed [`SceneFile`] into a checked [`Scene`].
struct Builder<'a> {
    source: &'a Path,
    /// The scene file's text, to turn spans into line:column.
    text: &'a str,
    /// Byte offset of the table being checked, for errors.
    at: Option<usize>,
    dir: PathBuf,
    materials: Vec<Material>,
    by_name: HashMap<String, usize>,
    /// MTL materials already added, by (OBJ file, name).
    obj_materials: HashMap<(PathBuf, String), usize>,
    default_material: Option<usize>,
    /// Loaded OBJ files by (path, flat).
    meshes: HashMap<(PathBuf, bool), LoadedObj>,
    objects: Vec<Object>,
    /// Memory of the distinct meshes built so far ([`Mesh::memory_bytes`]).
    mesh_bytes: u64,
    /// Every file read so far ([`Scene::files`]).
    files: Vec<PathBuf>,
}

fn vec3_text(v: [f32; 3]) -> String {
    format!("[{}, {}, {}]", v[0], v[1], v[2])
}

impl<'a> Builder<'a> {
    fn new(source: &'a Path) -> Self {
        Builder {
            source,
            text: "",
            at: None,
            dir: source.parent().map(Path::to_path_buf).unwrap_or_default(),
            materials: Vec::new(),
            by_name: HashMap::new(),
            obj_materials: HashMap::new(),
            default_material: None,
            meshes: HashMap::new(),
            objects: Vec::new(),
            mesh_bytes: 0,
            files: vec![source.to_path_buf()],
        }
    }

    /// The recorded files, sorted and without repeats.
    fn sorted_files(files: Vec<PathBuf>) -> Vec<PathBuf> {
        let mut files = files;
        files.sort();
        files.dedup();
        files
    }

    /// Adds a new mesh of object `i` to the scene's mesh memory and checks the total
    /// against the memory budget, so a file of many large shapes is an error, not an
    /// abort. (Each mesh alone is bounded: shapes by their segment limit, OBJ files by
    /// the check before they are read.)
    fn count_mesh(&mut self, i: usize, bytes: u64) -> Result<(), SceneError> {
        self.mesh_bytes += bytes;
        crate::target::check_memory(self.mesh_bytes).map_err(|m| {
            self.err(
                format!("objects[{i}]"),
                format!("with this object, the scene's meshes take too much memory: {m}"),
            )
        })
    }

    /// An error about `param`, at the table being checked if there is one.
    /// `shading` and `deferred_footprint`: the footprint source only with deferred.
    fn shading(&self, f: &file::SceneFile) -> Result<Shading, SceneError> {
        use shading::DeferredFootprint as D;
        let footprint = f.deferred_footprint.map(|d| match d {
            file::DeferredFootprintName::Lighting => D::Lighting,
            file::DeferredFootprintName::Gbuffer => D::Gbuffer,
            file::DeferredFootprintName::Roughness => D::Roughness,
        });
        match (f.shading, footprint) {
            (Some(file::ShadingName::Deferred), fp) => {
                Ok(Shading::Deferred(fp.unwrap_or_default()))
            }
            (_, Some(_)) => Err(self.err(
                "deferred_footprint",
                "is only used with shading = \"deferred\"",
            )),
            _ => Ok(Shading::Forward),
        }
    }

    fn err(&self, param: impl Into<String>, msg: impl Into<String>) -> SceneError {
        let e = SceneError::param(self.source, param, msg);
        match self.at {
            Some(offset) => e.with_offset(self.text, offset),
            None => e,
        }
    }

    /// The scene's "default" material if it defines one, else the default grey.
    fn default_material(&mut self) -> usize {
        if let Some(&i) = self.by_name.get("default") {
            return i;
        }
        *self.default_material.get_or_insert_with(|| {
            self.materials.push(Material::default());
            self.materials.len() - 1
        })
    }

    fn add_obj_material(&mut self, obj: &Path, m: Material) -> usize {
        let key = (obj.to_path_buf(), m.name.clone());
        if let Some(&i) = self.obj_materials.get(&key) {
            return i;
        }
        self.materials.push(m);
        let i = self.materials.len() - 1;
        self.obj_materials.insert(key, i);
        i
    }

    fn check_color(&self, param: &str, c: [f32; 3]) -> Result<Vec3, SceneError> {
        if c.iter().all(|x| x.is_finite() && *x >= 0.0) {
            Ok(Vec3::from(c))
        } else {
            Err(self.err(
                param,
                format!("must be finite and non-negative, got {}", vec3_text(c)),
            ))
        }
    }

    fn check_unit(&self, param: &str, x: f32) -> Result<f32, SceneError> {
        if (0.0..=1.0).contains(&x) {
            Ok(x)
        } else {
            Err(self.err(param, format!("must be between 0 and 1, got {x}")))
        }
    }

    fn build(mut self, f: SceneFile) -> Result<Scene, SceneError> {
        for (name, v) in [("width", f.width), ("height", f.height)] {
            if !(1..=MAX_IMAGE_SIDE).contains(&v) {
                return Err(self.err(
                    name,
                    format!("must be between 1 and {MAX_IMAGE_SIDE}, got {v}"),
                ));
            }
        }
        let background = self.check_color("background", f.background)?;
        let ambient = self.check_color("ambient", f.ambient)?;
        let shading = self.shading(&f)?;

        for (i, m) in f.materials.iter().enumerate() {
            self.at = Some(m.span().start);
            let material = self.material(i, m.get_ref())?;
            if self.by_name.contains_key(&material.name) {
                return Err(self.err(
                    format!("materials[{i}].name"),
                    format!("material \"{}\" is defined twice", material.name),
                ));
            }
            self.by_name
                .insert(material.name.clone(), self.materials.len());
            self.materials.push(material);
        }
        if let (Shading::Deferred(_), Some(i)) = (
            shading,
            self.materials.iter().position(|m| m.shader.is_some()),
        ) {
            self.at = Some(f.materials[i].span().start);
            return Err(self.err(
                format!("materials[{i}].shader"),
                "a material with a shader file needs shading = \"forward\" (the G-buffer \
                 holds the standard shader's parameters)",
            ));
        }
        if f.lights.len() > MAX_LIGHTS {
            self.at = Some(f.lights[MAX_LIGHTS].span().start);
            return Err(self.err(
                format!("lights[{MAX_LIGHTS}]"),
                format!(
                    "a scene may have at most {MAX_LIGHTS} lights (every fragment shades every \
                     light), this one has {}",
                    f.lights.len()
                ),
            ));
        }
        for (i, o) in f.objects.iter().enumerate() {
            self.at = Some(o.span().start);
            self.object(i, o.get_ref())?;
            if self.objects.len() > MAX_OBJECTS {
                return Err(self.err(
                    format!("objects[{i}]"),
                    format!(
                        "a scene may have at most {MAX_OBJECTS} objects (each material of an OBJ \
                         is one), this one reaches {}",
                        self.objects.len()
                    ),
                ));
            }
        }
        let lights = if f.lights.is_empty() {
            vec![Light::default_directional()]
        } else {
            f.lights
                .iter()
                .enumerate()
                .map(|(i, l)| {
                    self.at = Some(l.span().start);
                    self.light(i, l.get_ref())
                })
                .collect::<Result<_, _>>()?
        };
        self.at = f.camera.as_ref().map(|c| c.span().start);

        let aspect = f.width as f32 / f.height as f32;
        let (min, max) = scene_bounds(&self.objects);
        if let Some(c) = &f.camera {
            check_fov(c.get_ref().fov_y_degrees).map_err(|m| self.err("camera", m))?;
        }
        let framed_eye = f.camera.as_ref().is_none_or(|c| c.get_ref().eye.is_none());
        let camera = match &f.camera {
            None => Camera::frame_bounds(min, max, aspect),
            Some(c) => {
                let c = c.get_ref();
                let framed = Camera::frame_bounds_with_fov(min, max, aspect, c.fov_y_degrees);
                let placed = c.eye.is_some() || c.target.is_some();
                Camera {
                    eye: c.eye.map_or(framed.eye, Vec3::from),
                    target: c.target.map_or(framed.target, Vec3::from),
                    up: Vec3::from(c.up),
                    fov_y_degrees: c.fov_y_degrees,
                    near: c.near.unwrap_or(if placed { 0.1 } else { framed.near }),
                    far: c.far.unwrap_or(if placed { 100.0 } else { framed.far }),
                }
            }
        };
        check_camera(&camera, framed_eye.then_some((min, max, aspect)))
            .map_err(|m| self.err("camera", m))?;
        self.at = None;

        Ok(Scene {
            source: self.source.to_path_buf(),
            width: f.width,
            height: f.height,
            background,
            ambient,
            camera,
            lights,
            shading,
            objects: self.objects,
            files: Builder::sorted_files(self.files),
            materials: self.materials,
        })
    }

    fn material(&self, i: usize, m: &file::MaterialFile) -> Result<Material, SceneError> {
        let p = |field: &str| format!("materials[{i}].{field}");
        if m.name.is_empty() {
            return Err(self.err(p("name"), "must not be empty"));
        }
        let base_color = self.check_color(&p("base_color"), m.base_color)?;
        if base_color.max_element() > 1.0 {
            return Err(self.err(
                p("base_color"),
                format!("must be between 0 and 1, got {}", vec3_text(m.base_color)),
            ));
        }
        if m.anisotropic_roughness.is_some()
            && (m.roughness.is_some() || m.perceptual_roughness.is_some())
        {
            return Err(self.err(
                p("anisotropic_roughness"),
                "give anisotropic_roughness or roughness / perceptual_roughness, not both",
            ));
        }
        let anisotropic_roughness = match m.anisotropic_roughness {
            None => None,
            Some([at, ab]) => {
                let q = p("anisotropic_roughness");
                Some(Vec2::new(
                    self.check_unit(&q, at)?,
                    self.check_unit(&q, ab)?,
                ))
            }
        };
        let roughness = match (m.roughness, m.perceptual_roughness) {
            (Some(_), Some(_)) => {
                return Err(self.err(
                    p("roughness"),
                    "give roughness (alpha) or perceptual_roughness, not both",
                ))
            }
            (None, None) if anisotropic_roughness.is_some() => {
                let a = anisotropic_roughness.unwrap_or_default();
                (a.x * a.y).sqrt()
            }
            (Some(a), None) => self.check_unit(&p("roughness"), a)?,
            (None, Some(r)) => {
                let r = self.check_unit(&p("perceptual_roughness"), r)?;
                r * r
            }
            (None, None) => Material::default().roughness,
        };
        if !(1..=16).contains(&m.max_anisotropy) {
            return Err(self.err(
                p("max_anisotropy"),
                format!("must be between 1 and 16, got {}", m.max_anisotropy),
            ));
        }
        let uv_scale = Vec2::from(m.uv_scale);
        if !uv_scale.is_finite() || uv_scale.cmpeq(Vec2::ZERO).any() {
            return Err(self.err(
                p("uv_scale"),
                format!("must be finite and non-zero, got {uv_scale}"),
            ));
        }
        let base_color_texture = match &m.base_color_texture {
            None => None,
            Some(t) => {
                let full = self.dir.join(t);
                if !full.is_file() {
                    return Err(self.err(
                        p("base_color_texture"),
                        format!("texture file {} not found", full.display()),
                    ));
                }
                Some(full)
            }
        };
        let specular_aa = self.specular_aa(i, m)?;
        let mut glints = self.glints(i, m)?;
        let (normal_map, normal_map_strength, normal_map_filtering) = self.normal_map(i, m)?;
        let (mut roughness, mut anisotropic_roughness, mut ndf) = (
            roughness,
            anisotropic_roughness,
            match m.ndf {
                NdfName::Ggx => Ndf::Ggx,
                NdfName::Beckmann => Ndf::Beckmann,
            },
        );
        if let Some(g) = &mut glints {
            // With specular_aa, the filtered lobe becomes the glints' D_g
            // (shading::glints::filtered).
            let explicit = m.roughness.is_some()
                || m.perceptual_roughness.is_some()
                || m.anisotropic_roughness.is_some();
            if explicit {
                g.params.roughness = roughness;
                g.params.anisotropic_roughness = anisotropic_roughness.map(|a| a.to_array());
            } else {
                roughness = g.params.roughness;
                anisotropic_roughness = g.params.anisotropic_roughness.map(Vec2::from);
            }
            ndf = Ndf::Beckmann;
        }
        let shader = self.shader(i, m)?;
        Ok(Material {
            name: m.name.clone(),
            shader,
            base_color,
            base_color_texture,
            texture_filter: m.texture_filter,
            max_anisotropy: m.max_anisotropy,
            uv_scale,
            roughness,
            anisotropic_roughness,
            ndf,
            specular_aa,
            glints,
            normal_map,
            normal_map_strength,
            normal_map_filtering,
            metallic: self.check_unit(&p("metallic"), m.metallic)?,
            specular: self.check_unit(&p("specular"), m.specular)?,
        })
    }

    /// The material's shader file and uniforms: the file must exist, and the standard
    /// shader's parameters are not given with it (nor `uniforms` without it).
    fn shader(
        &self,
        i: usize,
        m: &file::MaterialFile,
    ) -> Result<Option<MaterialShader>, SceneError> {
        let p = |field: &str| format!("materials[{i}].{field}");
        let Some(rel) = &m.shader else {
            for (field, given) in [
                ("uniforms", m.uniforms.is_some()),
                ("textures", m.textures.is_some()),
            ] {
                if given {
                    return Err(self.err(p(field), "is only used with shader = \"...\""));
                }
            }
            return Ok(None);
        };
        let at = |offset: usize| error::line_column(self.text, offset);
        let full = self.dir.join(rel.get_ref());
        if !full.is_file() {
            let e = SceneError::param(
                self.source,
                p("shader"),
                format!("shader file {} not found", full.display()),
            );
            return Err(e.with_offset(self.text, rel.span().start));
        }
        let d = Material::default();
        let standard = [
            ("base_color", Vec3::from(m.base_color) != d.base_color),
            ("base_color_texture", m.base_color_texture.is_some()),
            ("uv_scale", Vec2::from(m.uv_scale) != d.uv_scale),
            ("roughness", m.roughness.is_some()),
            ("perceptual_roughness", m.perceptual_roughness.is_some()),
            ("anisotropic_roughness", m.anisotropic_roughness.is_some()),
            ("ndf", m.ndf != NdfName::Ggx),
            ("specular_aa", m.specular_aa != SpecularAaName::None),
            ("glints", m.glints.is_some()),
            ("normal_map", m.normal_map.is_some()),
            ("metallic", m.metallic != d.metallic),
            ("specular", m.specular != d.specular),
        ];
        if let Some((field, _)) = standard.iter().find(|(_, given)| *given) {
            return Err(self.err(
                p(field),
                "is a parameter of the standard shader, unused by a material with a shader \
                 file (give the shader's own values in uniforms)",
            ));
        }
        let mut uniforms = Vec::new();
        for (name, v) in m.uniforms.iter().flatten() {
            let value = shader::uniform_value(v.get_ref()).map_err(|msg| {
                SceneError::param(self.source, format!("{}.{name}", p("uniforms")), msg)
                    .with_offset(self.text, v.span().start)
            })?;
            uniforms.push((
                v.span().start,
                ShaderUniform {
                    name: name.clone(),
                    value,
                    at: (!self.text.is_empty()).then(|| at(v.span().start)),
                },
            ));
        }
        // In file order (the table is read sorted by name).
        uniforms.sort_by_key(|(offset, _)| *offset);
        let mut textures = Vec::new();
        for (name, t) in m.textures.iter().flatten() {
            let (file, linear) = match t.get_ref() {
                file::ShaderTextureFile::Path(f) => (f, false),
                file::ShaderTextureFile::Table { file, color_space } => {
                    (file, *color_space == file::ColorSpaceName::Linear)
                }
            };
            let full = self.dir.join(file);
            if !full.is_file() {
                let e = SceneError::param(
                    self.source,
                    format!("{}.{name}", p("textures")),
                    format!("texture file {} not found", full.display()),
                );
                return Err(e.with_offset(self.text, t.span().start));
            }
            textures.push((
                t.span().start,
                ShaderTexture {
                    name: name.clone(),
                    path: full,
                    linear,
                    at: (!self.text.is_empty()).then(|| at(t.span().start)),
                },
            ));
        }
        textures.sort_by_key(|(offset, _)| *offset);
        Ok(Some(MaterialShader {
            path: full,
            uniforms: uniforms.into_iter().map(|(_, u)| u).collect(),
            textures: textures.into_iter().map(|(_, t)| t).collect(),
            parameter: format!("materials[{i}]"),
            at: match (self.at, self.text.is_empty()) {
                (Some(o), false) => Some(at(o)),
                _ => None,
            },
        }))
    }

    /// The material's normal map: its resolved path, strength and filtering; a setting
    /// without `normal_map` is an error, as is a missing file. With glints, the map's
    /// frame and variance drive the glint lobe (`shading::glints::filtered`).
    fn normal_map(
        &self,
        i: usize,
        m: &file::MaterialFile,
    ) -> Result<(Option<PathBuf>, f32, NormalMapFiltering), SceneError> {
        let p = |field: &str| format!("materials[{i}].{field}");
        let filtering = match m.normal_map_filtering.unwrap_or_default() {
            NormalMapFilteringName::None => NormalMapFiltering::None,
            NormalMapFilteringName::Toksvig => NormalMapFiltering::Toksvig,
            NormalMapFilteringName::Lean => NormalMapFiltering::Lean,
            NormalMapFilteringName::Vmf => NormalMapFiltering::Vmf,
            NormalMapFilteringName::Clean => NormalMapFiltering::Clean,
        };
        let Some(t) = &m.normal_map else {
            for (field, given) in [
                ("normal_map_strength", m.normal_map_strength.is_some()),
                ("normal_map_filtering", m.normal_map_filtering.is_some()),
            ] {
                if given {
                    return Err(self.err(p(field), "is only used with normal_map = \"...\""));
                }
            }
            return Ok((None, 1.0, filtering));
        };
        let full = self.dir.join(t);
        if !full.is_file() {
            return Err(self.err(
                p("normal_map"),
                format!("normal map file {} not found", full.display()),
            ));
        }
        let strength = m.normal_map_strength.unwrap_or(1.0);
        if !(strength.is_finite() && strength >= 0.0) {
            return Err(self.err(
                p("normal_map_strength"),
                format!("must be finite and non-negative, got {strength}"),
            ));
        }
        Ok((Some(full), strength, filtering))
    }

    /// The material's glints: the preset with the file's overrides; an override
    /// without `glints` is an error.
    fn glints(
        &self,
        i: usize,
        m: &file::MaterialFile,
    ) -> Result<Option<GlintMaterial>, SceneError> {
        let p = |field: &str| format!("materials[{i}].{field}");
        let Some(preset) = m.glints else {
            for (field, given) in [
                ("glint_method", m.glint_method.is_some()),
                ("glint_density", m.glint_density.is_some()),
                ("glint_micro_roughness", m.glint_micro_roughness.is_some()),
                ("glint_search_cone", m.glint_search_cone.is_some()),
                ("glint_dynamic_range", m.glint_dynamic_range.is_some()),
                ("glint_size_variation", m.glint_size_variation.is_some()),
                ("glint_seed", m.glint_seed.is_some()),
                ("glint_elongated_cells", m.glint_elongated_cells.is_some()),
            ] {
                if given {
                    return Err(self.err(p(field), "is only used with glints = \"...\""));
                }
            }
            return Ok(None);
        };
        let method = match m.glint_method.unwrap_or_default() {
            GlintMethodName::ZirrKaplanyan16 => GlintMethod::ZirrKaplanyan16,
            GlintMethodName::ZirrKaplanyan16Stable => GlintMethod::ZirrKaplanyan16Stable,
            GlintMethodName::DeliotBelcour23 => GlintMethod::DeliotBelcour23,
            GlintMethodName::DeliotBelcour23Stable => GlintMethod::DeliotBelcour23Stable,
        };
        let mut params =
            zirr_kaplanyan16::preset(preset.name()).expect("every preset name has parameters");
        let check = |field: &str,
                     v: Option<f32>,
                     ok: fn(f32) -> bool,
                     what: &str,
                     into: &mut f32| {
            match v {
                Some(x) if !(x.is_finite() && ok(x)) => {
                    Err(self.err(p(field), format!("must be {what}, got {x}")))
                }
                Some(x) => {
                    *into = x;
                    Ok(())
                }
                None => Ok(()),
            }
        };
        check(
            "glint_density",
            m.glint_density,
            |x| x >= 0.0,
            "finite and non-negative",
            &mut params.density,
        )?;
        check(
            "glint_micro_roughness",
            m.glint_micro_roughness,
            |x| x > 0.0 && x <= 1.0,
            "greater than 0 and at most 1",
            &mut params.micro_roughness,
        )?;
        check(
            "glint_search_cone",
            m.glint_search_cone,
            |x| x >= 0.0,
            "finite and non-negative",
            &mut params.search_cone,
        )?;
        check(
            "glint_dynamic_range",
            m.glint_dynamic_range,
            |x| x > 0.0,
            "a positive number",
            &mut params.dynamic_range,
        )?;
        check(
            "glint_size_variation",
            m.glint_size_variation,
            |x| x >= 0.0,
            "finite and non-negative",
            &mut params.size_variation,
        )?;
        if let Some(seed) = m.glint_seed {
            params.seed = seed;
        }
        let mut g = GlintMaterial::new(method, params);
        g.elongated_cells = m.glint_elongated_cells.unwrap_or(false);
        Ok(Some(g))
    }

    /// The material's specular antialiasing method with its parameters; a parameter
    /// of another method than the one chosen is an error.
    fn specular_aa(&self, i: usize, m: &file::MaterialFile) -> Result<SpecularAa, SceneError> {
        let p = |field: &str| format!("materials[{i}].{field}");
        let method = m.specular_aa;
        let only = |field: &str, given: bool, owner: SpecularAaName, name: &str| {
            if given && method != owner {
                Err(self.err(
                    p(field),
                    format!("is only used with specular_aa = \"{name}\""),
                ))
            } else {
                Ok(())
            }
        };
        only(
            "specular_aa_clamp",
            m.specular_aa_clamp.is_some(),
            SpecularAaName::Kaplanyan16,
            "kaplanyan16",
        )?;
        for (field, v) in [
            ("normal_variance_sigma2", m.normal_variance_sigma2),
            ("normal_variance_factor", m.normal_variance_factor),
        ] {
            only(
                field,
                v.is_some(),
                SpecularAaName::NormalVariance,
                "normal-variance",
            )?;
        }
        let non_negative = |field: &str, v: Option<f32>, default: f32| match v {
            Some(x) if !(x.is_finite() && x >= 0.0) => Err(self.err(
                p(field),
                format!("must be finite and non-negative, got {x}"),
            )),
            _ => Ok(v.unwrap_or(default)),
        };
        Ok(match method {
            SpecularAaName::None => SpecularAa::None,
            SpecularAaName::Kaplanyan16 => {
                let clamp = m
                    .specular_aa_clamp
                    .unwrap_or(specular_aa::KAPLANYAN16_CLAMP);
                if !(clamp.is_finite() && clamp > 0.0) {
                    return Err(self.err(
                        p("specular_aa_clamp"),
                        format!("must be a positive number, got {clamp}"),
                    ));
                }
                SpecularAa::Kaplanyan16 { clamp }
            }
            SpecularAaName::Tokuyoshi19 => SpecularAa::Tokuyoshi19,
            SpecularAaName::Tokuyoshi21 => SpecularAa::Tokuyoshi21 {
                axis_aligned: false,
            },
            SpecularAaName::Tokuyoshi21AxisAligned => {
                SpecularAa::Tokuyoshi21 { axis_aligned: true }
            }
            SpecularAaName::NormalVariance => SpecularAa::NormalVariance {
                sigma2: non_negative(
                    "normal_variance_sigma2",
                    m.normal_variance_sigma2,
                    specular_aa::NORMAL_VARIANCE_SIGMA2,
                )?,
                factor: non_negative(
                    "normal_variance_factor",
                    m.normal_variance_factor,
                    specular_aa::NORMAL_VARIANCE_FACTOR,
                )?,
            },
        })
    }

    fn light(&self, i: usize, l: &file::LightFile) -> Result<Light, SceneError> {
        let p = |field: &str| format!("lights[{i}].{field}");
        let color = self.check_color(&p("color"), l.color)?;
        let default_intensity = match l.kind {
            LightKind::Point => 10.0,
            LightKind::Directional => 3.0,
        };
        let intensity = l.intensity.unwrap_or(default_intensity);
        if !(intensity.is_finite() && intensity >= 0.0) {
            return Err(self.err(
                p("intensity"),
                format!("must be finite and non-negative, got {intensity}"),
            ));
        }
        match l.kind {
            LightKind::Point => {
                if l.direction.is_some() {
                    return Err(self.err(
                        p("direction"),
                        "only directional lights have a direction (a point light has a position)",
                    ));
                }
                let position = Vec3::from(l.position.unwrap_or([0.0, 5.0, 0.0]));
                if !position.is_finite() {
                    return Err(self.err(p("position"), "must be finite"));
                }
                Ok(Light::Point {
                    position,
                    color,
                    intensity,
                })
            }
            LightKind::Directional => {
                if l.position.is_some() {
                    return Err(self.err(
                        p("position"),
                        "only point lights have a position (a directional light has a direction)",
                    ));
                }
                let d = l.direction.unwrap_or([0.4, -1.0, -0.5]);
                let direction = Vec3::from(d).try_normalize().ok_or_else(|| {
                    self.err(
                        p("direction"),
                        format!("cannot be normalised: {}", vec3_text(d)),
                    )
                })?;
                Ok(Light::Directional {
                    direction,
                    color,
                    intensity,
                })
            }
        }
    }

    fn object(&mut self, i: usize, o: &ObjectFile) -> Result<(), SceneError> {
        let p = |field: &str| format!("objects[{i}].{field}");
        let transform = self.transform(i, o)?;
        let material = match &o.material {
            None => None,
            Some(name) => Some(*self.by_name.get(name).ok_or_else(|| {
                let mut known: Vec<&str> = self.by_name.keys().map(String::as_str).collect();
                known.sort_unstable();
                self.err(
                    p("material"),
                    format!(
                        "unknown material \"{name}\" (defined: {})",
                        if known.is_empty() {
                            "none".to_string()
                        } else {
                            known.join(", ")
                        }
                    ),
                )
            })?),
        };
        let positive = |field: &str, v: Option<f32>, default: f32| match v {
            Some(x) if !(x.is_finite() && x > 0.0) => {
                Err(self.err(p(field), format!("must be a positive number, got {x}")))
            }
            _ => Ok(v.unwrap_or(default)),
        };
        let segments = |default: u32| match o.segments {
            Some(s) if !(1..=1024).contains(&s) => Err(self.err(
                p("segments"),
                format!("must be between 1 and 1024, got {s}"),
            )),
            _ => Ok(o.segments.unwrap_or(default)),
        };
        let not_for = |field: &str, given: bool, what: &str| {
            if given {
                Err(self.err(p(field), format!("is not a parameter of {what}")))
            } else {
                Ok(())
            }
        };
        match (&o.mesh, o.shape) {
            (Some(_), Some(_)) => {
                return Err(self.err(p("mesh"), "give either mesh or shape, not both"))
            }
            (None, None) => {
                return Err(self.err(
                    format!("objects[{i}]"),
                    "needs a mesh = \"file.obj\" or a shape = \"plane\" | \"sphere\" | \"cube\"",
                ))
            }
            (None, Some(shape)) => {
                let mut mesh = match shape {
                    ShapeKind::Plane => {
                        not_for("radius", o.radius.is_some(), "a plane")?;
                        primitives::plane(positive("size", o.size, 10.0)?, segments(1)?)
                    }
                    ShapeKind::Sphere => {
                        not_for("size", o.size.is_some(), "a sphere (use radius)")?;
                        primitives::sphere(positive("radius", o.radius, 1.0)?, segments(32)?)
                    }
                    ShapeKind::Cube => {
                        not_for("radius", o.radius.is_some(), "a cube (use size)")?;
                        not_for("segments", o.segments.is_some(), "a cube")?;
                        primitives::cube(positive("size", o.size, 1.0)?)
                    }
                };
                if o.flat {
                    mesh.make_flat();
                }
                self.count_mesh(i, mesh.memory_bytes())?;
                let material = match material {
                    Some(m) => m,
                    None => self.default_material(),
                };
                self.objects.push(Object {
                    mesh: Arc::new(mesh),
                    transform,
                    material,
                });
            }
            (Some(rel), None) => {
                for (field, given) in [
                    ("size", o.size.is_some()),
                    ("segments", o.segments.is_some()),
                    ("radius", o.radius.is_some()),
                ] {
                    not_for(field, given, "a mesh object (only of shapes)")?;
                }
                let full = self.dir.join(rel);
                if !full.is_file() {
                    return Err(
                        self.err(p("mesh"), format!("mesh file {} not found", full.display()))
                    );
                }
                if same_file(&full, self.source) {
                    return Err(self.err(
                        p("mesh"),
                        format!(
                            "{} is this scene file itself; a mesh must be an OBJ file",
                            full.display()
                        ),
                    ));
                }
                let key = (full.clone(), o.flat);
                if !self.meshes.contains_key(&key) {
                    let parts: LoadedObj = obj::load_obj_recording(&full, &mut self.files)?
                        .into_iter()
                        .map(|mut part| {
                            if o.flat {
                                part.mesh.make_flat();
                            }
                            (Arc::new(part.mesh), part.material)
                        })
                        .collect();
                    let bytes = parts.iter().map(|(m, _)| m.memory_bytes()).sum();
                    self.count_mesh(i, bytes)?;
                    self.meshes.insert(key.clone(), parts);
                }
                let parts = self.meshes[&key].clone();
                for (mesh, mtl) in parts {
                    let material = match (material, mtl) {
                        (Some(m), _) => m,
                        (None, Some(m)) => self.add_obj_material(&full, m),
                        (None, None) => self.default_material(),
                    };
                    self.objects.push(Object {
                        mesh,
                        transform,
                        material,
                    });
                }
            }
        }
        Ok(())
    }

    fn transform(&self, i: usize, o: &ObjectFile) -> Result<Mat4, SceneError> {
        let p = |field: &str| format!("objects[{i}].{field}");
        let t = Vec3::from(o.translate);
        if !t.is_finite() {
            return Err(self.err(p("translate"), "must be finite"));
        }
        let r = Vec3::from(o.rotate_degrees);
        if !r.is_finite() {
            return Err(self.err(p("rotate_degrees"), "must be finite"));
        }
        let s = match o.scale {
            ScaleFile::Uniform(s) => Vec3::splat(s),
            ScaleFile::Axes(a) => Vec3::from(a),
        };
        if !s.is_finite() || s.cmpeq(Vec3::ZERO).any() {
            return Err(self.err(p("scale"), format!("must be finite and non-zero, got {s}")));
        }
        let rotation = Mat4::from_rotation_z(r.z.to_radians())
            * Mat4::from_rotation_y(r.y.to_radians())
            * Mat4::from_rotation_x(r.x.to_radians());
        Ok(Mat4::from_translation(t) * rotation * Mat4::from_scale(s))
    }
}
