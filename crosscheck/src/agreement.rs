//! The glint measurements `tests/glints.rs` asserts and `examples/agreement.rs` writes
//! to `crosscheck/charts/agreement.md` (step `crosscheck` of scenes/regenerate.sh):
//! the WGSL port on quadraster's own inputs, the whole glint frames, and the same two
//! with a mistake planted in the WGSL ([`PLANTED`], applied to the source text at run
//! time, never committed to `shader.wgsl`).

use std::path::PathBuf;

use crate::compare::{Glint, Report};
use crate::gpu::{GpuContext, SHADER};

/// The glint scenes and the size each renders at (about 1/6 of 1920x1080).
pub const GLINT_SCENES: &[(&str, u32, u32)] = &[
    ("snow_plane.toml", 320, 180),
    ("brushed_sphere.toml", 320, 240),
    ("snow_terrain.toml", 320, 180),
    ("car_grooves.toml", 320, 180),
    ("fullscreen.toml", 320, 180),
];

/// Samples that disagree on identical inputs (count sum beyond [`PORT_COUNT_REL`], D
/// beyond [`PORT_D_REL`] on top of the count's difference, or a different number of
/// cells), each kind against this rate: a half-vector bin, a binomial step or the
/// quantised p's bracket that the sides' exp/log ulps put on either side. Measured
/// (the port table of `agreement.md`): count flips at most 0.016% (fullscreen), D
/// 0.0125% (snow_plane), cells 0; the bound is about 6x the largest.
pub const PORT_FLIP_RATE: f64 = 1e-3;
/// Relative difference of a sample's count sum below which the two sides drew the
/// same: with quantised p interpolated between two draws and crossfaded half-vector
/// bins the sum is continuous in its inputs, so the sides' few-ulp differences in the
/// crossfade weights move it by about 1e-6 relative, while a flipped draw moves it by
/// a flake times its weight. Below this bound a difference changes D by less than
/// [`PORT_D_REL`].
pub const PORT_COUNT_REL: f32 = 1e-4;
/// Relative D difference, beyond the count sum's own, of a sample that agrees: the
/// ulps of exp and log through the lognormal size and the Beckmann lobe (measured:
/// the port table's largest excess among agreeing samples).
pub const PORT_D_REL: f32 = 1e-4;

/// The largest size a top-level scene is rendered at by the tests (its own if smaller).
pub const MAX_SIZE: (u32, u32) = (320, 240);

/// The top-level scenes, `scenes/*.toml`, sorted.
pub fn top_level_scenes() -> Result<Vec<PathBuf>, String> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("crosscheck sits in the workspace")
        .join("scenes");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    Ok(v)
}

/// The size `scene` is rendered at by the tests: its own, scaled down to fit
/// [`MAX_SIZE`], aspect kept.
pub fn test_size(scene: &quadraster::scene::Scene) -> (u32, u32) {
    let k = (MAX_SIZE.0 as f32 / scene.width as f32)
        .min(MAX_SIZE.1 as f32 / scene.height as f32)
        .min(1.0);
    (
        (scene.width as f32 * k).round() as u32,
        (scene.height as f32 * k).round() as u32,
    )
}

/// [`test_size`] of a scene file; [`MAX_SIZE`] for the built-in `fill-rule`.
pub fn test_size_of(path: &std::path::Path) -> Result<(u32, u32), String> {
    if path == std::path::Path::new(crate::synthetic::FILL_RULE) {
        return Ok(MAX_SIZE);
    }
    let scene = quadraster::scene::load(path).map_err(|e| e.to_string())?;
    Ok(test_size(&scene))
}

/// `scenes/glints/NAME`.
pub fn glint_scene_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("crosscheck sits in the workspace")
        .join("scenes/glints")
        .join(name)
}

/// The port on quadraster's inputs, one scene.
#[derive(Clone, Debug, Default)]
pub struct PortRow {
    pub scene: String,
    pub samples: usize,
    /// Mean cells visited a sample (quadraster's count).
    pub mean_cells: f64,
    /// Samples whose count sums differ by more than 1e-6, 1e-5, 1e-4, 1e-3 relative.
    pub count_apart: [usize; 4],
    /// Samples whose count sums differ by more than [`PORT_COUNT_REL`] (draws flipped).
    pub flips: usize,
    /// Samples that agree on the count but whose D differs by more than [`PORT_D_REL`]
    /// beyond the count's difference.
    pub d_off: usize,
    /// The largest such excess over the agreeing samples (those of `d_off` included).
    pub d_max_excess: f32,
    /// The largest excess among samples within [`PORT_D_REL`].
    pub d_max_within: f32,
    /// Samples whose number of visited cells differs.
    pub cells_differ: usize,
}

impl PortRow {
    /// `n` as a percentage of the samples.
    pub fn pct(&self, n: usize) -> f64 {
        100.0 * n as f64 / self.samples.max(1) as f64
    }
}

/// Runs the WGSL `zk16` (a compute pass) on the inputs quadraster's shader builds for
/// every Zirr & Kaplanyan 2016 glint pixel of the scene, and compares per sample.
pub fn port_row(gpu: &GpuContext, name: &str, w: u32, h: u32) -> Result<PortRow, String> {
    let scene = crate::load_scene(&glint_scene_path(name), Some(w), Some(h))?;
    let ctx = quadraster::render::PreparedScene::new(&scene).map_err(|e| e.to_string())?;
    let frame = crate::frame::gpu_frame(&ctx);
    let inputs = crate::cpu::render_glint_inputs(&ctx).map_err(|e| e.to_string())?;
    let mut r = PortRow {
        scene: name.to_string(),
        ..PortRow::default()
    };
    let mut visited = 0f64;
    let rel = |a: f32, b: f32| {
        let r = (a - b).abs() / a.abs().max(f32::MIN_POSITIVE);
        if r.is_nan() {
            f32::INFINITY
        } else {
            r
        }
    };
    for (obj, draw) in frame.draws.iter().enumerate() {
        let Some(g) = draw.material.glints else {
            continue;
        };
        let samples: Vec<_> = inputs
            .iter()
            .flatten()
            .filter(|p| p.0 == obj)
            .map(|p| p.1)
            .collect();
        let wgpu = gpu
            .eval_glints(&draw.material, &samples)
            .map_err(|e| e.to_string())?;
        for (s, o) in samples.iter().zip(&wgpu) {
            let q = crate::cpu::eval_glint(&g, s);
            r.samples += 1;
            visited += q[2] as f64;
            r.cells_differ += (q[2] != o[2]) as usize;
            let count_rel = rel(q[1], o[1]);
            for (k, t) in [1e-6f32, 1e-5, 1e-4, 1e-3].iter().enumerate() {
                r.count_apart[k] += (count_rel > *t) as usize;
            }
            if count_rel > PORT_COUNT_REL {
                r.flips += 1;
                continue;
            }
            // D is linear in the count sum; what is left is the lobe's rounding.
            let excess = (rel(q[0], o[0]) - count_rel).max(0.0);
            if excess > PORT_D_REL {
                r.d_off += 1;
            } else {
                r.d_max_within = r.d_max_within.max(excess);
            }
            r.d_max_excess = r.d_max_excess.max(excess);
        }
    }
    r.mean_cells = visited / r.samples.max(1) as f64;
    Ok(r)
}

/// The whole glint frame of one scene, each side rasterising and shading.
pub struct FrameRow {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub report: Report,
}

impl FrameRow {
    pub fn glint(&self) -> &Glint {
        &self.report.colour.glint
    }

    /// `n` as a percentage of the glint pixels.
    pub fn pct(&self, n: usize) -> f64 {
        100.0 * n as f64 / self.glint().pixels.max(1) as f64
    }

    /// The glint pixels' mean absolute difference over their mean colour.
    pub fn mean_rel(&self) -> f64 {
        let g = self.glint();
        g.mean_abs / g.mean_colour.max(f64::MIN_POSITIVE)
    }
}

/// Renders and compares one glint scene ([`crate::check_scene`]).
pub fn frame_row(gpu: &GpuContext, name: &str, w: u32, h: u32) -> Result<FrameRow, String> {
    let (report, _) = crate::check_scene(gpu, &glint_scene_path(name), Some(w), Some(h))?;
    Ok(FrameRow {
        scene: name.to_string(),
        width: w,
        height: h,
        report,
    })
}

/// A mistake planted in the WGSL: every occurrence of `find` replaced by `replace`.
#[derive(Clone, Copy, Debug)]
pub struct Planted {
    pub name: &'static str,
    pub find: &'static str,
    pub replace: &'static str,
}

/// The planted mistakes of `agreement.md`: the first four are the faults the
/// comparison exists to catch; the last three are small enough that the model's glint
/// budgets ([`crate::compare::GLINT_MODEL`]) pass them on some scene and the
/// per-scene ones ([`crate::compare::GLINT_BUDGETS`]) do not.
pub const PLANTED: &[Planted] = &[
    Planted {
        name: "normal_quantile without sqrt(2)",
        find: "return 1.4142135f * erfinv(2.0 * u - 1.0);",
        replace: "return erfinv(2.0 * u - 1.0);",
    },
    Planted {
        name: "hash constant 0x68bc21eb + 1",
        find: "0x68bc21ebu",
        replace: "0x68bc21ecu",
    },
    Planted {
        name: "dpdyFine(guv) replaced by dpdxFine(guv)",
        find: "GlintUv(guv, dpdxFine(guv), dpdyFine(guv))",
        replace: "GlintUv(guv, dpdxFine(guv), dpdxFine(guv))",
    },
    Planted {
        name: "dpdxCoarse/dpdyCoarse for the footprint",
        find: "GlintUv(guv, dpdxFine(guv), dpdyFine(guv))",
        replace: "GlintUv(guv, dpdxCoarse(guv), dpdyCoarse(guv))",
    },
    Planted {
        name: "glint uv scaled by 1 + 1e-4",
        find: "let guv = in.uv * draw.uv_scale;",
        replace: "let guv = in.uv * draw.uv_scale * 1.0001;",
    },
    Planted {
        name: "glint D scaled by 1 + 1e-3",
        find: "out.d = select(0.0, d, finite(d));",
        replace: "out.d = select(0.0, d * 1.001, finite(d));",
    },
    Planted {
        name: "glint D scaled by 1 + 3e-3",
        find: "out.d = select(0.0, d, finite(d));",
        replace: "out.d = select(0.0, d * 1.003, finite(d));",
    },
];

/// `shader.wgsl` with `p` planted; an error if its text is not in the shader (the
/// shader changed under it).
pub fn planted_shader(p: &Planted) -> Result<String, String> {
    if !SHADER.contains(p.find) {
        return Err(format!(
            "planted mistake {:?}: {:?} is not in shader.wgsl",
            p.name, p.find
        ));
    }
    Ok(SHADER.replace(p.find, p.replace))
}

/// The port test's verdict on one scene's row: more than [`PORT_FLIP_RATE`] of the
/// samples flip, or visit different cells, or differ in D beyond [`PORT_D_REL`].
pub fn port_fails(r: &PortRow) -> bool {
    let allowed = (PORT_FLIP_RATE * r.samples as f64).ceil() as usize;
    r.flips > allowed || r.cells_differ > allowed || r.d_off > allowed
}
