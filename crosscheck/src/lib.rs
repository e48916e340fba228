//! Renders quadraster scenes through wgpu so the CPU results can be compared with a real GPU.

pub mod agreement;
pub mod compare;
pub mod cpu;
pub mod deferred;
pub mod foreign;
pub mod frame;
pub mod gpu;
pub mod modes;
pub mod peer;
pub mod synthetic;
pub mod wgsl;

use std::path::Path;

use quadraster::scene::Scene;

use crate::gpu::{GpuContext, GpuFrame, MODE_COUNT};

/// Both sides' images of one scene, every mode.
pub struct Rendered {
    pub frame: GpuFrame,
    pub quadraster: Vec<Vec<[f32; 4]>>,
    pub wgpu: Vec<Vec<[f32; 4]>>,
    /// quadraster's [`cpu::render_geometry`].
    pub geometry: Vec<[f32; 4]>,
    /// quadraster's [`cpu::render_filter_bound`].
    pub filter_bound: Vec<[f32; 4]>,
}

/// Renders every mode of `scene` (base-colour textures and unported glint methods
/// dropped, [`frame::without_unported_glints`]) on both sides.
pub fn render_both(gpu: &GpuContext, scene: &Scene) -> Result<Rendered, String> {
    let scene = frame::without_unported_glints(&frame::untextured(scene));
    let ctx = quadraster::render::PreparedScene::new(&scene).map_err(|e| e.to_string())?;
    let frame = frame::gpu_frame(&ctx);
    let modes: Vec<u32> = (0..MODE_COUNT).collect();
    let quadraster = cpu::render_modes(&ctx, &modes).map_err(|e| e.to_string())?;
    let geometry = cpu::render_geometry(&ctx).map_err(|e| e.to_string())?;
    let filter_bound = cpu::render_filter_bound(&ctx).map_err(|e| e.to_string())?;
    let wgpu = gpu
        .render_modes(&frame, &modes)
        .map_err(|e| e.to_string())?;
    Ok(Rendered {
        frame,
        quadraster,
        wgpu,
        geometry,
        filter_bound,
    })
}

/// Loads a scene file (.toml, .obj), or builds [`synthetic::fill_rule`] for the name
/// `fill-rule` (320x240 unless sized), optionally resized.
pub fn load_scene(path: &Path, width: Option<u32>, height: Option<u32>) -> Result<Scene, String> {
    if path == Path::new(synthetic::FILL_RULE) {
        return Ok(synthetic::fill_rule(
            width.unwrap_or(320),
            height.unwrap_or(240),
        ));
    }
    let scene = quadraster::scene::load(path).map_err(|e| e.to_string())?;
    // ZK16 materials on the kernel the WGSL ports (`zirr-kaplanyan16-stable`).
    Ok(frame::with_ported_zk16(&frame::resized(
        &scene, width, height,
    )))
}

/// Loads `path` ([`load_scene`]), renders both sides and compares them.
pub fn check_scene(
    gpu: &GpuContext,
    path: &Path,
    width: Option<u32>,
    height: Option<u32>,
) -> Result<(compare::Report, Rendered), String> {
    let scene = load_scene(path, width, height)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    check_loaded(gpu, &name, &scene)
}

/// Renders an already loaded (and sized) `scene` on both sides and compares them;
/// `name` heads the report.
pub fn check_loaded(
    gpu: &GpuContext,
    name: &str,
    scene: &Scene,
) -> Result<(compare::Report, Rendered), String> {
    let r = render_both(gpu, scene)?;
    let report = compare::compare(
        name,
        &gpu.adapter_info().to_string(),
        &r.frame,
        &r.quadraster,
        &r.wgpu,
        &r.geometry,
        &r.filter_bound,
    );
    Ok((report, r))
}
