//! `shader.wgsl`'s `fs_main` run by quadraster itself, through the WGSL executor
//! (`quadraster-wgsl`), with the uniform bytes lavapipe gets: compared, every mode,
//! with lavapipe's render of the same WGSL and with quadraster's Rust shaders, by the
//! forward cross-check's [`compare::compare`] and its budgets, on the forward
//! cross-check's scenes ([`cases`]). `tests/wgsl.rs` asserts the agreement;
//! `examples/wgsl_agreement.rs` writes it to `crosscheck/charts/wgsl_agreement.md`.

use std::path::{Path, PathBuf};

use quadraster::raster::{DrawOptions, PipelineState};
use quadraster::render::{self, PreparedScene};
use quadraster::scene::Scene;
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::target::Target;
use quadraster_wgsl::WgslShader;

use crate::agreement::{self, GLINT_SCENES};
use crate::compare::{self, Report};
use crate::gpu::{self, GpuContext, GpuFrame, MODE_COUNT};
use crate::{cpu, frame, modes};

/// What the Rust side's report names as its adapter.
pub const RUST_SIDE: &str = "quadraster's Rust shaders";

/// One scene's comparisons: the executor's two, and the forward cross-check's own
/// (the Rust shaders against lavapipe, from the same images) beside them.
pub struct Checked {
    /// The executor (as `compare`'s quadraster side) against lavapipe.
    pub vs_lavapipe: Report,
    /// quadraster's Rust shaders (`compare`'s quadraster side) against the executor.
    pub vs_rust: Report,
    /// The forward cross-check: quadraster's Rust shaders against lavapipe.
    pub forward: Report,
}

/// Every `(draw, buffer)` whose bytes in `shaders` differ from what `gpu.rs` uploads
/// for `frame` in `mode`; an error naming the first differing byte.
pub fn check_uniforms(shaders: &[WgslShader], frame: &GpuFrame, mode: u32) -> Result<(), String> {
    let (f, draws) = gpu::uniform_bytes(frame, mode).map_err(|e| e.to_string())?;
    for (i, (s, d)) in shaders.iter().zip(&draws).enumerate() {
        for (name, binding, want) in [("Frame", 0, &f), ("Draw", 1, d)] {
            let got = s.uniform_bytes(0, binding).map_err(|e| e.to_string())?;
            if got != &want[..] {
                let at = got
                    .iter()
                    .zip(want.iter())
                    .position(|(a, b)| a != b)
                    .unwrap_or(got.len().min(want.len()));
                return Err(format!(
                    "draw {i}, mode {mode}: the executor's `{name}` uniform differs from \
                     lavapipe's at byte {at} ({} bytes against {})",
                    got.len(),
                    want.len()
                ));
            }
        }
    }
    Ok(())
}

/// Renders `modes` of `ctx` through the executor running `fs_main` (one shader per
/// object, [`modes::frame_shader`] and [`modes::draw_shader`], checked byte for byte
/// against lavapipe's uniforms by [`check_uniforms`]); row-major, top row first,
/// uncovered pixels zero, as [`cpu::render_modes`].
pub fn render_modes(ctx: &PreparedScene<'_>, modes: &[u32]) -> Result<Vec<Vec<[f32; 4]>>, String> {
    let frame = frame::gpu_frame(ctx);
    let (w, h) = (ctx.scene.width, ctx.scene.height);
    modes
        .iter()
        .map(|&mode| {
            let shared = modes::frame_shader(ctx, mode);
            let shaders: Vec<WgslShader> = (0..ctx.scene.objects.len())
                .map(|i| modes::draw_shader(&shared, ctx, i))
                .collect();
            check_uniforms(&shaders, &frame, mode)?;
            let mut target = Target::new(w, h, [0.0; 4]);
            render::draw_scene(
                ctx,
                &mut target,
                &PipelineState::default(),
                |i| &shaders[i],
                DrawOptions::default(),
            )
            .map_err(|e| e.to_string())?;
            for s in &shaders {
                s.take_error().map_err(|e| e.to_string())?;
            }
            Ok(target.resolve_color().pixels)
        })
        .collect()
}

/// Renders every mode of `scene` (the forward cross-check's edits: no base-colour
/// textures, unported glints off) with the executor, lavapipe and the Rust shaders,
/// and compares the executor with each; `name` heads the reports.
pub fn check_loaded(gpu: &GpuContext, name: &str, scene: &Scene) -> Result<Checked, String> {
    let scene = frame::without_unported_glints(&frame::untextured(scene));
    let ctx = PreparedScene::new(&scene).map_err(|e| e.to_string())?;
    let gframe = frame::gpu_frame(&ctx);
    let all: Vec<u32> = (0..MODE_COUNT).collect();
    let executor = render_modes(&ctx, &all)?;
    let rust = cpu::render_modes(&ctx, &all).map_err(|e| e.to_string())?;
    let lavapipe = gpu.render_modes(&gframe, &all).map_err(|e| e.to_string())?;
    let geometry = cpu::render_geometry(&ctx).map_err(|e| e.to_string())?;
    let filter_bound = cpu::render_filter_bound(&ctx).map_err(|e| e.to_string())?;
    let adapter = gpu.adapter_info().to_string();
    Ok(Checked {
        vs_lavapipe: compare::compare(
            name,
            &adapter,
            &gframe,
            &executor,
            &lavapipe,
            &geometry,
            &filter_bound,
        ),
        vs_rust: compare::compare(
            name,
            RUST_SIDE,
            &gframe,
            &rust,
            &executor,
            &geometry,
            &filter_bound,
        ),
        forward: compare::compare(
            name,
            &adapter,
            &gframe,
            &rust,
            &lavapipe,
            &geometry,
            &filter_bound,
        ),
    })
}

/// Which forward cross-check test a [`Case`] comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    /// `tests/agreement.rs` `every_scene_agrees_with_wgpu`: the top-level scenes
    /// and `fill-rule`.
    Scenes,
    /// `tests/agreement.rs` `every_specular_aa_method_agrees_with_wgpu`.
    SpecularAa,
    /// `tests/glints.rs` `glint_scenes_agree_with_wgpu`.
    Glints,
}

/// One scene of the forward cross-check, loaded and sized as its test renders it.
pub struct Case {
    pub group: Group,
    /// The scene file's name (what the glint budgets are keyed by).
    pub file: String,
    /// The specular antialiasing method set on the smooth materials, in
    /// [`Group::SpecularAa`].
    pub method: Option<SpecularAa>,
    pub scene: Scene,
}

impl Case {
    /// The report's heading: the file, with the method in brackets.
    pub fn name(&self) -> String {
        match self.method {
            Some(m) => format!("{} [{}]", self.file, m.name()),
            None => self.file.clone(),
        }
    }
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The scenes of the forward cross-check's three whole-frame tests, in their order,
/// at their sizes and with their edits: the top-level scenes and `fill-rule`; every
/// specular antialiasing filter on the smooth materials of the top-level scenes and of
/// `specular/glossy_teapot.toml` and `specular/far_spheres.toml` (those two also
/// unfiltered); the glint scenes ([`GLINT_SCENES`]).
pub fn cases() -> Result<Vec<Case>, String> {
    let mut v = Vec::new();
    let top = agreement::top_level_scenes()?;
    for path in top
        .iter()
        .cloned()
        .chain([PathBuf::from(crate::synthetic::FILL_RULE)])
    {
        let (w, h) = agreement::test_size_of(&path)?;
        v.push(Case {
            group: Group::Scenes,
            file: file_name(&path),
            method: None,
            scene: crate::load_scene(&path, Some(w), Some(h))?,
        });
    }
    let filters: Vec<SpecularAa> = SpecularAa::ALL
        .into_iter()
        .filter(|m| !m.is_none())
        .collect();
    let specular = top
        .first()
        .and_then(|p| p.parent())
        .ok_or("no top-level scenes")?
        .join("specular");
    let mut paths = top.clone();
    paths.push(specular.join("glossy_teapot.toml"));
    paths.push(specular.join("far_spheres.toml"));
    for path in &paths {
        let loaded = quadraster::scene::load(path).map_err(|e| e.to_string())?;
        let (w, h) = agreement::test_size(&loaded);
        let base = frame::resized(&loaded, Some(w), Some(h));
        let file = file_name(path);
        let own = path.parent() == Some(specular.as_path());
        let methods = own
            .then_some(SpecularAa::None)
            .into_iter()
            .chain(filters.iter().copied());
        for method in methods {
            let mut scene = base.clone();
            // Glint materials keep their own setting, as in the forward test.
            for m in &mut scene.materials {
                if m.glints.is_none() {
                    m.specular_aa = method;
                }
            }
            v.push(Case {
                group: Group::SpecularAa,
                file: file.clone(),
                method: Some(method),
                scene,
            });
        }
    }
    for &(name, w, h) in GLINT_SCENES {
        v.push(Case {
            group: Group::Glints,
            file: name.to_string(),
            method: None,
            scene: crate::load_scene(&agreement::glint_scene_path(name), Some(w), Some(h))?,
        });
    }
    Ok(v)
}
