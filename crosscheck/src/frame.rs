//! A quadraster [`Scene`] as a [`GpuFrame`]: the same vertices, matrices, materials and
//! lights, so both renderers start from bit-identical inputs.

use glam::{Mat4, Vec3};
use quadraster::render::{ObjectVertexShader, PreparedScene};
use quadraster::scene::{Light, Scene};
use quadraster::shading::glints::GlintMethod;

use crate::gpu::{GpuDraw, GpuFrame, GpuLight, GpuMaterial};

/// The scene as the wgpu side draws it. Base-colour textures are dropped (the WGSL has
/// no sampler), so compare against quadraster with `base_color_texture: None`.
pub fn gpu_frame(ctx: &PreparedScene<'_>) -> GpuFrame {
    let scene = ctx.scene;
    let draws = scene
        .objects
        .iter()
        .map(|obj| {
            // The exact matrices quadraster's vertex stage uses.
            let vs = ObjectVertexShader::new(&obj.mesh, obj.transform, ctx.view_proj);
            let n = obj.mesh.positions.len();
            let normals = if obj.mesh.normals.len() == n {
                obj.mesh.normals.iter().map(|v| v.to_array()).collect()
            } else {
                // quadraster falls back to +z per vertex; the WGSL's empty-normal
                // fallback is zero, so send the +z explicitly.
                vec![Vec3::Z.to_array(); n]
            };
            let uvs = if obj.mesh.uvs.len() == n {
                obj.mesh.uvs.iter().map(|v| v.to_array()).collect()
            } else {
                Vec::new()
            };
            // quadraster's vertex stage carries tangents exactly when the mesh has one
            // per vertex (`ObjectVertexShader::varying_count`).
            let tangents = if obj.mesh.tangents.len() == n {
                obj.mesh.tangents.iter().map(|t| t.to_array()).collect()
            } else {
                Vec::new()
            };
            GpuDraw {
                positions: obj.mesh.positions.iter().map(|p| p.to_array()).collect(),
                normals,
                uvs,
                tangents,
                indices: obj.mesh.indices.clone(),
                mvp: vs.mvp.to_cols_array_2d(),
                model: vs.model.to_cols_array_2d(),
                normal_matrix: Mat4::from_mat3(vs.normal_matrix).to_cols_array_2d(),
                material: gpu_material(ctx, obj.material),
            }
        })
        .collect();
    GpuFrame {
        width: scene.width,
        height: scene.height,
        eye: scene.camera.eye.to_array(),
        background: scene.background.to_array(),
        ambient: scene.ambient.to_array(),
        lights: scene.lights.iter().map(gpu_light).collect(),
        draws,
        // quadraster's `render` default: no culling.
        cull_back_faces: false,
    }
}

/// The material as quadraster's standard shader sees it ([`PreparedScene::standard_shader`]):
/// the original path's uniforms, or the general path's NDF, squared alphas, filter and
/// glints (with the uv scale their footprint reads).
pub fn gpu_material(ctx: &PreparedScene<'_>, material: usize) -> GpuMaterial {
    let m = &ctx.standard_shader(material).material;
    let (at2, ab2) = m.alpha2();
    GpuMaterial {
        general: !m.is_original(),
        ndf: m.ndf,
        alpha2: [at2, ab2],
        specular_aa: m.specular_aa,
        uv_scale: m.uv_scale.to_array(),
        glints: m.glints,
        ..GpuMaterial::original(m.base_color.to_array(), m.roughness, m.metallic, m.specular)
    }
}

fn gpu_light(l: &Light) -> GpuLight {
    match *l {
        Light::Point {
            position,
            color,
            intensity,
        } => GpuLight::Point {
            position: position.to_array(),
            color: color.to_array(),
            intensity,
        },
        Light::Directional {
            direction,
            color,
            intensity,
        } => GpuLight::Directional {
            direction: direction.to_array(),
            color: color.to_array(),
            intensity,
        },
    }
}

/// `scene` at another size (the camera keeps its field of view; the aspect follows).
pub fn resized(scene: &Scene, width: Option<u32>, height: Option<u32>) -> Scene {
    let mut s = scene.clone();
    if let Some(w) = width {
        s.width = w;
    }
    if let Some(h) = height {
        s.height = h;
    }
    s
}

/// `scene` with glints off in every material: both sides then shade the material's
/// smooth NDF (for comparing a glint scene's geometry without its sparkles).
pub fn without_glints(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    for m in &mut s.materials {
        m.glints = None;
    }
    s
}

/// `scene` with its Zirr & Kaplanyan 2016 glints drawn by the kernel the WGSL ports,
/// `zirr-kaplanyan16-stable` (the plain name, the published kernel, is not ported):
/// both sides render those materials with the stable variant.
pub fn with_ported_zk16(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    for m in &mut s.materials {
        if let Some(g) = m.glints.as_mut() {
            if g.method == GlintMethod::ZirrKaplanyan16 {
                g.method = GlintMethod::ZirrKaplanyan16Stable;
            }
        }
    }
    s
}

/// `scene` with its ZK16 glints on the ported kernel ([`with_ported_zk16`]) and the
/// glints of methods the WGSL does not port (Deliot & Belcour 2023) off: those
/// materials shade their smooth NDF on both sides.
pub fn without_unported_glints(scene: &Scene) -> Scene {
    let mut s = with_ported_zk16(scene);
    for m in &mut s.materials {
        if m.glints
            .is_some_and(|g| g.method != GlintMethod::ZirrKaplanyan16Stable)
        {
            m.glints = None;
        }
    }
    s
}

/// `scene` without base-colour textures, for the shaded comparison and the bench.
pub fn untextured(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    for m in &mut s.materials {
        m.base_color_texture = None;
    }
    s
}
