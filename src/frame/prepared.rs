//! A scene prepared for drawing: what every frame of it reads, made once.
//!
//! [`PreparedScene::new`] decodes the materials' base-colour textures (with their mip
//! chains) and normal maps (with slope moments where a material filters with LEAN or CLEAN),
//! converts the lights to what the shaders read, computes the camera's
//! view-projection, and lists every file the scene was built from. Frames
//! ([`crate::render::Renderer`]), supersampled references and studies all draw through one,
//! so a 1024-sample reference decodes its textures once, not 1024 times, and its cache
//! key hashes exactly the files listed here ([`PreparedScene::files`]).

use std::collections::HashMap;
use std::path::PathBuf;

use glam::Mat4;

use super::custom::{CustomShader, FrameBindings, MaterialShading, ShaderFactory};
use super::{jitter_matrix, load_normal_maps, load_textures, material_sampler, shader_lights};
use crate::error::{parameter, Error};
use crate::scene::{Camera, Scene};
use crate::shading::normal_map::{NormalMap, NormalMapParams};
use crate::shading::standard::{ShaderLight, StandardDraw, StandardMaterial, StandardShader};
use crate::texture::Texture;

/// Everything a view's per-object shader may read, prepared once per scene.
pub struct PreparedScene<'a> {
    /// The scene being drawn.
    pub scene: &'a Scene,
    /// The camera frames are drawn from (the scene's unless replaced with
    /// [`PreparedScene::set_camera`]).
    pub camera: Camera,
    /// The scene's lights as the shaders see them.
    pub lights: Vec<ShaderLight>,
    /// Decoded base-colour textures, by path.
    pub textures: HashMap<PathBuf, Texture>,
    /// Decoded normal maps, by path.
    pub normal_maps: HashMap<PathBuf, NormalMap>,
    /// `camera`'s view-projection (times the jitter of the frame being drawn).
    pub view_proj: Mat4,
    /// The shaders' derivative scale (see [`crate::render::FrameOptions::footprint_scale`]).
    pub footprint_scale: f32,
    files: Vec<PathBuf>,
    /// The materials' own shaders, by material (empty when prepared without a factory).
    custom: Vec<Option<Box<dyn CustomShader>>>,
}

impl<'a> PreparedScene<'a> {
    /// Validates the target size, decodes textures and normal maps, and lists the
    /// scene's files.
    /// A material with a shader file is not drawn without a factory
    /// ([`PreparedScene::with_shaders`]): the colour views fail, naming it.
    pub fn new(scene: &'a Scene) -> Result<PreparedScene<'a>, Error> {
        crate::target::Target::check_size(scene.width, scene.height)?;
        Ok(PreparedScene {
            custom: Vec::new(),
            scene,
            camera: scene.camera,
            lights: shader_lights(scene),
            textures: load_textures(scene)?,
            normal_maps: load_normal_maps(scene)?,
            view_proj: scene.camera.view_proj(scene.aspect()),
            footprint_scale: 1.0,
            files: scene_files(scene),
        })
    }

    /// [`PreparedScene::new`], with `factory` compiling the shader of every material
    /// that names a shader file ([`crate::scene::Material::shader`]), once.
    pub fn with_shaders(
        scene: &'a Scene,
        factory: &dyn ShaderFactory,
    ) -> Result<PreparedScene<'a>, Error> {
        let mut p = PreparedScene::new(scene)?;
        p.custom = (0..scene.materials.len())
            .map(|m| {
                scene.materials[m]
                    .shader
                    .as_ref()
                    .map(|_| factory.build(scene, m))
                    .transpose()
            })
            .collect::<Result<_, _>>()?;
        p.bind_frame();
        Ok(p)
    }

    /// Hands the custom shaders the frame's camera and lights.
    fn bind_frame(&mut self) {
        let frame = FrameBindings {
            eye: self.camera.eye,
            view_proj: self.view_proj,
            ambient: self.scene.ambient,
            lights: &self.lights,
            size: (self.scene.width, self.scene.height),
            footprint_scale: self.footprint_scale,
        };
        for s in self.custom.iter_mut().flatten() {
            s.set_frame(&frame);
        }
    }

    /// Whether some material draws with its own shader.
    pub fn has_custom_shaders(&self) -> bool {
        self.scene.materials.iter().any(|m| m.shader.is_some())
    }

    /// An error naming the first material with a shader file that has no compiled
    /// shader (the scene was prepared without a [`ShaderFactory`]).
    pub fn check_shaders(&self) -> Result<(), Error> {
        for (i, m) in self.scene.materials.iter().enumerate() {
            if let (Some(s), None) = (&m.shader, self.custom.get(i).and_then(|c| c.as_ref())) {
                return Err(s
                    .error(
                        &self.scene.source,
                        "shader",
                        format!(
                            "material \"{}\" names the shader file {}, and the scene was prepared \
                             without a shader factory: the WGSL executor is the crate \
                             quadraster-wgsl (prepare with Renderer::with_shaders or \
                             PreparedScene::with_shaders and quadraster_wgsl::SceneShaders)",
                            m.name,
                            s.path.display()
                        ),
                    )
                    .into());
            }
        }
        Ok(())
    }

    /// After a frame's draws: the first error a custom shader ran into, clearing them all.
    pub fn take_shader_errors(&self) -> Result<(), Error> {
        let mut first = Ok(());
        for s in self.custom.iter().flatten() {
            let r = s.take_error();
            if first.is_ok() {
                first = r;
            }
        }
        first
    }

    /// The fragment shader the colour views draw material `material` with: its own
    /// shader where it has one and it was compiled, else the standard shader.
    pub fn material_shader(&self, material: usize) -> MaterialShading<'_> {
        match self.custom.get(material).and_then(|c| c.as_deref()) {
            Some(c) => MaterialShading::Custom(c),
            None => MaterialShading::Standard(StandardDraw::new(self.standard_shader(material))),
        }
    }

    /// Draws later frames from `camera` (the scene's materials, lights and
    /// textures stay prepared).
    pub fn set_camera(&mut self, camera: Camera) {
        self.camera = camera;
        self.view_proj = camera.view_proj(self.scene.aspect());
        self.bind_frame();
    }

    /// Sets the sub-pixel jitter of the next draws (see
    /// [`crate::render::FrameOptions::jitter`]); `[0, 0]` is the camera's matrix bit for bit.
    pub fn set_jitter(&mut self, jitter: [f32; 2]) -> Result<(), Error> {
        let [jx, jy] = jitter;
        if !(jx.is_finite() && jy.is_finite()) {
            return Err(parameter(
                "jitter",
                format!("must be finite, got [{jx}, {jy}]"),
            ));
        }
        let base = self.camera.view_proj(self.scene.aspect());
        self.view_proj = if jitter == [0.0, 0.0] {
            base
        } else {
            jitter_matrix(jitter, self.scene.width, self.scene.height) * base
        };
        self.bind_frame();
        Ok(())
    }

    /// Sets the derivative scale of the next draws' shaders (see
    /// [`crate::render::FrameOptions::footprint_scale`]): positive and finite.
    pub fn set_footprint_scale(&mut self, scale: f32) -> Result<(), Error> {
        if !(scale.is_finite() && scale > 0.0) {
            return Err(parameter(
                "footprint_scale",
                format!("must be a positive number, got {scale}"),
            ));
        }
        self.footprint_scale = scale;
        self.bind_frame();
        Ok(())
    }

    /// Every file the scene was built from, sorted: the scene file, its meshes, their
    /// MTL libraries, the materials' textures, normal maps and shader files.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// The standard shader of material `material`.
    pub fn standard_shader(&self, material: usize) -> StandardShader<'_> {
        let m = &self.scene.materials[material];
        StandardShader {
            eye: self.camera.eye,
            ambient: self.scene.ambient,
            lights: &self.lights,
            material: StandardMaterial {
                base_color: m.base_color,
                roughness: m.roughness,
                metallic: m.metallic,
                specular: m.specular,
                uv_scale: m.uv_scale,
                anisotropic_roughness: m.anisotropic_roughness,
                ndf: m.ndf,
                specular_aa: m.specular_aa,
                glints: m.glints,
                normal_map: m.normal_map.as_ref().map(|_| NormalMapParams {
                    strength: m.normal_map_strength,
                    filtering: m.normal_map_filtering,
                }),
            },
            base_color_texture: m.base_color_texture.as_ref().and_then(|p| {
                self.textures
                    .get(p)
                    .map(|t| (t, material_sampler(m.texture_filter, m.max_anisotropy)))
            }),
            normal_map: m.normal_map.as_ref().and_then(|p| {
                self.normal_maps
                    .get(p)
                    .map(|t| (t, material_sampler(m.texture_filter, m.max_anisotropy)))
            }),
            footprint_scale: self.footprint_scale,
        }
    }
}

/// The files `scene` was built from: those its loader read ([`Scene::files`]: the
/// scene file, its meshes, their MTL libraries) and the materials' textures, normal
/// maps and shader files, sorted. Nothing is parsed again.
pub fn scene_files(scene: &Scene) -> Vec<PathBuf> {
    let mut files = scene.files.clone();
    for m in &scene.materials {
        files.extend(m.base_color_texture.iter().cloned());
        files.extend(m.normal_map.iter().cloned());
        if let Some(s) = &m.shader {
            files.push(s.path.clone());
            files.extend(s.textures.iter().map(|t| t.path.clone()));
        }
    }
    files.sort();
    files.dedup();
    files
}
