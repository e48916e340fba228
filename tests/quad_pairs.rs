//! The quad-pair shading path: the tile loop holds one prepared quad back and shades
//! it with the next through [`FragmentShader::shade_pair`], whose contract is to return
//! exactly `[shade(a), shade(b)]`; the standard shader overrides it with 8-lane
//! arithmetic. These tests pin that from three sides:
//!
//! 1. the contract itself, bit for bit, for every kind of standard material on real
//!    quads recorded from a rasterized scene (consecutive pairs as the tile loop makes
//!    them, pairs across triangles, reversed pairs, a quad with itself, quads with
//!    helper lanes, silhouettes, depth-failed lanes, zero-length normals, with and
//!    without mesh tangents), at every SIMD level the CPU runs;
//! 2. the images: the standard shader against the same shader with the default
//!    `shade_pair` (two `shade` calls), and, since both run through the same tile
//!    loop, the loop's pairing rule against an analytic model of submission order:
//!    stacks of tiny triangles at the same quad positions (where a held quad must be
//!    written before the next quad there is depth-tested), with `Replace` and depth,
//!    `Add` without depth, and `Add` with depth, computed from each triangle's own
//!    coverage;
//! 3. the draw's [`QuadStats`] against a shader that counts every quad it sees;
//! 4. an independent reference: on the portable level `shade_pair` *is* two `shade`
//!    calls, so tests 1 and 2 compare it with itself there; test 4 checks what both
//!    paths return, on every level, against the original GGX shading written out here
//!    in scalar f64 from the papers' equations (no code of the shader is called).
//!
//! Tests 1, 2 and 4 run every SIMD level the CPU has, at least two wherever it has
//! AVX2 (`common::simd_levels`, which prints them). The SIMD level is process-wide:
//! every test holds [`LEVEL_LOCK`].

mod common;

use std::sync::Mutex;

use glam::{Vec2, Vec4};
use quadraster::quad::{FragmentShader, LaneMask, Quad, F4, V4};
use quadraster::raster::{
    self, Blend, ClipSpaceVertices, CullMode, DrawOptions, PipelineState, QuadStats,
};
use quadraster::render::{draw_scene, ObjectVertexShader, PreparedScene};
use quadraster::scene::Scene;
use quadraster::shading::brdf::Ndf;
use quadraster::shading::glints::GlintMethod;
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::shading::standard::{varyings, ShaderLight, StandardDraw, StandardShader};
use quadraster::simd::{self, SimdLevel};
use quadraster::target::{CompareFunction, Target};

use common::root;

static LEVEL_LOCK: Mutex<()> = Mutex::new(());

fn lock() -> std::sync::MutexGuard<'static, ()> {
    LEVEL_LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// Small objects of every material family, overlapping (the plane is drawn last, so
/// its quads at the spheres' silhouettes have depth-failed lanes), the image's right
/// and bottom edges odd (quads with lanes outside the target). The unused materials
/// are for the variants of test 1. Paths resolve against `scenes/specular/`.
const MIX: &str = r#"
width = 63
height = 47
background = [0.02, 0.02, 0.03]
ambient = [0.03, 0.03, 0.03]
[camera]
eye = [0.0, 1.4, 3.4]
target = [0.0, 0.0, 0.0]
fov_y_degrees = 50
[[lights]]
kind = "point"
position = [1.5, 2.5, 2.0]
intensity = 20
[[lights]]
kind = "directional"
direction = [-0.4, -0.6, -0.7]
intensity = 2
[[materials]]
name = "plain"
roughness = 0.3
[[materials]]
name = "metal"
roughness = 0.02
metallic = 1.0
base_color = [0.9, 0.7, 0.4]
[[materials]]
name = "textured"
base_color_texture = "../textures/checker.png"
uv_scale = [4.0, 2.0]
roughness = 0.1
[[materials]]
name = "aniso"
anisotropic_roughness = [0.05, 0.4]
[[materials]]
name = "beckmann"
ndf = "beckmann"
roughness = 0.2
[[materials]]
name = "snow"
glints = "snow"
uv_scale = [3.0, 3.0]
[[materials]]
name = "snow_db23"
glints = "snow"
glint_method = "deliot-belcour23"
uv_scale = [3.0, 3.0]
[[materials]]
name = "brushed"
glints = "brushed-metal"
metallic = 1.0
uv_scale = [0.6283, 0.31416]
[[materials]]
name = "brushed_db23"
glints = "brushed-metal"
glint_method = "deliot-belcour23"
metallic = 1.0
uv_scale = [0.6283, 0.31416]
[[materials]]
name = "bumpy_toksvig"
base_color_texture = "../textures/checker.png"
normal_map = "textures/bumps_normal.png"
normal_map_filtering = "toksvig"
roughness = 0.05
uv_scale = [6.0, 3.0]
[[materials]]
name = "bumpy_lean"
normal_map = "textures/bumps_normal.png"
normal_map_filtering = "lean"
normal_map_strength = 0.8
roughness = 0.05
uv_scale = [6.0, 3.0]
[[materials]]
name = "bumpy_unfiltered"
normal_map = "textures/bumps_normal.png"
normal_map_filtering = "none"
roughness = 0.05
uv_scale = [6.0, 3.0]
[[objects]]
shape = "sphere"
radius = 0.55
segments = 10
material = "snow"
translate = [-0.8, 0.1, 0.0]
[[objects]]
shape = "sphere"
radius = 0.55
segments = 10
material = "brushed"
translate = [0.5, 0.1, -0.2]
[[objects]]
shape = "sphere"
radius = 0.3
segments = 8
material = "bumpy_lean"
translate = [0.0, 0.6, 0.6]
[[objects]]
shape = "cube"
size = 0.5
material = "aniso"
translate = [0.9, -0.2, 0.7]
rotate_degrees = [20.0, 35.0, 0.0]
flat = true
[[objects]]
shape = "sphere"
radius = 0.25
segments = 8
material = "textured"
translate = [-0.3, -0.1, 0.9]
[[objects]]
shape = "plane"
size = 4
segments = 3
material = "bumpy_toksvig"
translate = [0.0, -0.4, 0.0]
"#;

fn mix_scene() -> Scene {
    let source = root().join("scenes/specular/quad_pairs-in-code.toml");
    Scene::from_toml_str(MIX, &source).unwrap_or_else(|e| panic!("{e}"))
}

fn material_index(scene: &Scene, name: &str) -> usize {
    scene
        .materials
        .iter()
        .position(|m| m.name == name)
        .unwrap_or_else(|| panic!("no material {name}"))
}

/// A quad with its varyings copied out of the draw's vertex buffer.
#[derive(Clone, Debug)]
struct OwnedQuad {
    x: u32,
    y: u32,
    live: LaneMask,
    coverage: LaneMask,
    bary_linear: [F4; 3],
    bary: [F4; 3],
    depth: F4,
    inv_w: F4,
    front_facing: bool,
    primitive_id: u32,
    varyings: [Vec<f32>; 3],
}

impl OwnedQuad {
    fn of(q: &Quad) -> OwnedQuad {
        OwnedQuad {
            x: q.x,
            y: q.y,
            live: q.live,
            coverage: q.coverage,
            bary_linear: q.bary_linear,
            bary: q.bary,
            depth: q.depth,
            inv_w: q.inv_w,
            front_facing: q.front_facing,
            primitive_id: q.primitive_id,
            varyings: q.varyings.map(|v| v.to_vec()),
        }
    }

    fn quad(&self) -> Quad<'_> {
        Quad {
            x: self.x,
            y: self.y,
            live: self.live,
            coverage: self.coverage,
            bary_linear: self.bary_linear,
            bary: self.bary,
            depth: self.depth,
            inv_w: self.inv_w,
            front_facing: self.front_facing,
            primitive_id: self.primitive_id,
            varyings: [&self.varyings[0], &self.varyings[1], &self.varyings[2]],
        }
    }
}

/// How the tile loop called the shader.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Call {
    /// `shade` on recorded quad `i` (a held quad flushed on its own).
    Single(usize),
    /// `shade_pair` on recorded quads `a`, `b`.
    Pair(usize, usize),
}

/// Records every quad the tile loop hands it, and how, then delegates to `inner`
/// (`shade_pair` to `inner.shade_pair`, so the inner shader's pair path runs).
struct Recorder<S> {
    inner: S,
    log: Mutex<(Vec<OwnedQuad>, Vec<Call>)>,
}

impl<S> Recorder<S> {
    fn new(inner: S) -> Self {
        Recorder {
            inner,
            log: Mutex::new((Vec::new(), Vec::new())),
        }
    }
    fn into_log(self) -> (Vec<OwnedQuad>, Vec<Call>) {
        self.log.into_inner().unwrap()
    }
}

impl<S: FragmentShader> FragmentShader for Recorder<S> {
    fn shade(&self, q: &Quad) -> V4 {
        let mut log = self.log.lock().unwrap();
        let i = log.0.len();
        log.0.push(OwnedQuad::of(q));
        log.1.push(Call::Single(i));
        drop(log);
        self.inner.shade(q)
    }
    fn shade_pair(&self, a: &Quad, b: &Quad) -> [V4; 2] {
        let mut log = self.log.lock().unwrap();
        let i = log.0.len();
        log.0.push(OwnedQuad::of(a));
        log.0.push(OwnedQuad::of(b));
        log.1.push(Call::Pair(i, i + 1));
        drop(log);
        self.inner.shade_pair(a, b)
    }
}

/// A shader with the default `shade_pair` (two `shade` calls).
struct DefaultPair<S>(S);

impl<S: FragmentShader> FragmentShader for DefaultPair<S> {
    fn shade(&self, q: &Quad) -> V4 {
        self.0.shade(q)
    }
}

/// A shader returning zero.
fn black(_: &Quad) -> V4 {
    V4::splat(Vec4::ZERO)
}

/// One worker thread, so that recorded calls come in the tile loop's order.
fn one_thread<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(f)
}

/// Draws object `i` of the scene with `fs`.
fn draw_object<FS: FragmentShader>(
    ctx: &PreparedScene,
    target: &mut Target,
    state: &PipelineState,
    i: usize,
    fs: &FS,
) -> raster::DrawStats {
    let obj = &ctx.scene.objects[i];
    let vs = ObjectVertexShader::new(&obj.mesh, obj.transform, ctx.view_proj);
    raster::draw(
        target,
        state,
        &vs,
        obj.mesh.positions.len() as u32,
        &obj.mesh.indices,
        fs,
        DrawOptions::default(),
    )
    .unwrap()
}

/// The 16 bit patterns of a shaded quad (component-major).
fn v4_bits(c: &V4) -> [u32; 16] {
    let mut out = [0; 16];
    for (k, v) in [c.x, c.y, c.z, c.w].iter().enumerate() {
        for l in 0..4 {
            out[k * 4 + l] = v.0[l].to_bits();
        }
    }
    out
}

/// First differing (component, lane) of two bit patterns, for messages.
fn first_diff(a: &[u32; 16], b: &[u32; 16]) -> String {
    let k = (0..16).find(|&k| a[k] != b[k]).unwrap();
    format!(
        "component {} lane {}: pair {:e} ({:#x}), alone {:e} ({:#x})",
        ["x", "y", "z", "w"][k / 4],
        k % 4,
        f32::from_bits(a[k]),
        a[k],
        f32::from_bits(b[k]),
        b[k]
    )
}

/// The quads of each object of the MIX scene as its draw hands them to the shader, in
/// order (one thread), each draw into the same target (so later objects have
/// depth-failed lanes), and per object the indices of the tile loop's own pairs.
fn record_mix(scene: &Scene) -> Vec<(Vec<OwnedQuad>, Vec<Call>)> {
    let ctx = PreparedScene::new(scene).unwrap();
    let mut target = Target::new(scene.width, scene.height, [0.0; 4]);
    one_thread(|| {
        (0..scene.objects.len())
            .map(|i| {
                let rec = Recorder::new(black);
                draw_object(&ctx, &mut target, &PipelineState::default(), i, &rec);
                rec.into_log()
            })
            .collect()
    })
}

/// Copies of some quads with zero-length interpolated normals: every vertex's normal
/// zero (the shader falls back to +z), and one vertex's zero.
fn zero_normal_quads(quads: &[OwnedQuad]) -> Vec<OwnedQuad> {
    let mut out = Vec::new();
    for q in quads.iter().step_by(quads.len().div_ceil(6).max(1)) {
        let mut all = q.clone();
        for v in &mut all.varyings {
            v[varyings::NORMAL..varyings::NORMAL + 3].fill(0.0);
        }
        out.push(all);
        let mut one = q.clone();
        one.varyings[1][varyings::NORMAL..varyings::NORMAL + 3].fill(0.0);
        out.push(one);
    }
    out
}

/// The pairs to check on `n` quads whose tile-loop calls were `calls`: the loop's own
/// pairs, every consecutive pair (across the loop's pair boundaries too), reversed
/// ones, a quad with itself, quads half the list apart, and every pair of the
/// `special` quads.
fn pairs_to_check(n: usize, calls: &[Call], special: &[usize]) -> Vec<(usize, usize)> {
    let mut p: Vec<(usize, usize)> = calls
        .iter()
        .filter_map(|c| match *c {
            Call::Pair(a, b) => Some((a, b)),
            Call::Single(_) => None,
        })
        .collect();
    for i in 0..n.saturating_sub(1) {
        p.push((i, i + 1));
        if i % 2 == 1 {
            p.push((i + 1, i));
        }
    }
    for i in (0..n).step_by(5) {
        p.push((i, i));
    }
    for i in (0..n).step_by(2) {
        p.push((i, (i + n / 2) % n));
    }
    for &a in special {
        for &b in special {
            p.push((a, b));
        }
    }
    p
}

/// The standard shader variants of test 1, named: every NDF, anisotropy, each
/// specular filter, glints of both methods with and without filtering and with
/// elongated cells, normal maps with each filtering, a base-colour texture, the
/// original path; with a point and a directional light, each alone, and none.
fn variants<'a>(
    ctx: &'a PreparedScene,
    both: &'a [ShaderLight],
    point: &'a [ShaderLight],
    directional: &'a [ShaderLight],
) -> Vec<(String, StandardShader<'a>)> {
    let scene = ctx.scene;
    let filters = [
        SpecularAa::None,
        SpecularAa::KAPLANYAN16,
        SpecularAa::Kaplanyan16 { clamp: 0.3 },
        SpecularAa::Tokuyoshi19,
        SpecularAa::Tokuyoshi21 {
            axis_aligned: false,
        },
        SpecularAa::Tokuyoshi21 { axis_aligned: true },
        SpecularAa::NORMAL_VARIANCE,
        SpecularAa::NormalVariance {
            sigma2: 0.25,
            factor: 2.0,
        },
    ];
    let t21 = SpecularAa::Tokuyoshi21 {
        axis_aligned: false,
    };
    let mut out = Vec::new();
    let mut add = |name: &str, aa: SpecularAa, elongated: bool, lights: &'a [ShaderLight]| {
        let mut sh = ctx.standard_shader(material_index(scene, name));
        sh.material.specular_aa = aa;
        if let Some(g) = &mut sh.material.glints {
            g.elongated_cells = elongated;
        }
        sh.lights = lights;
        let label = format!(
            "{name} aa={aa:?}{} lights={}",
            if elongated { " elongated" } else { "" },
            lights.len()
        );
        out.push((label, sh));
    };
    for name in ["plain", "aniso", "beckmann"] {
        for aa in filters {
            add(name, aa, false, both);
        }
    }
    for lights in [point, directional, &[][..]] {
        add("plain", SpecularAa::None, false, lights);
        add("aniso", t21, false, lights);
    }
    add("metal", SpecularAa::None, false, both);
    add("textured", SpecularAa::None, false, both);
    add("textured", t21, false, both);
    for name in ["snow", "snow_db23"] {
        add(name, SpecularAa::None, false, both);
        add(name, t21, false, both);
        add(name, SpecularAa::KAPLANYAN16, false, directional);
    }
    for name in ["brushed", "brushed_db23"] {
        for elongated in [false, true] {
            add(name, SpecularAa::None, elongated, both);
            add(name, SpecularAa::Tokuyoshi19, elongated, point);
        }
    }
    for name in ["bumpy_toksvig", "bumpy_lean", "bumpy_unfiltered"] {
        add(name, SpecularAa::None, false, both);
        add(name, t21, false, both);
    }
    add("bumpy_lean", SpecularAa::KAPLANYAN16, false, point);
    // A reference sample's footprint (RenderOptions::footprint_scale) scales every
    // derivative: texture, normal map, NDF filters, glints.
    for (name, aa) in [
        ("textured", SpecularAa::None),
        ("textured", t21),
        ("bumpy_lean", t21),
        ("bumpy_toksvig", SpecularAa::KAPLANYAN16),
        ("snow", t21),
        ("snow_db23", SpecularAa::None),
        ("aniso", SpecularAa::Tokuyoshi19),
        ("plain", SpecularAa::NORMAL_VARIANCE),
    ] {
        let mut sh = ctx.standard_shader(material_index(scene, name));
        sh.material.specular_aa = aa;
        sh.footprint_scale = 0.125;
        out.push((format!("{name} aa={aa:?} footprint 1/8"), sh));
    }
    out
}

/// Test 1: `shade_pair` is `[shade(a), shade(b)]` bit for bit, for every standard
/// material variant, on every pair [`pairs_to_check`] picks from the recorded quads of
/// each object of MIX, at every SIMD level.
#[test]
fn shade_pair_is_two_shades_bit_for_bit() {
    let _lock = lock();
    let scene = mix_scene();
    let ctx = PreparedScene::new(&scene).unwrap();
    let lights = quadraster::render::shader_lights(&scene);
    let point: Vec<ShaderLight> = lights
        .iter()
        .filter(|l| matches!(l, ShaderLight::Point { .. }))
        .copied()
        .collect();
    let directional: Vec<ShaderLight> = lights
        .iter()
        .filter(|l| matches!(l, ShaderLight::Directional { .. }))
        .copied()
        .collect();
    assert!(!point.is_empty() && !directional.is_empty());

    // Per object: its quads (plus zero-normal copies) and the pairs to check.
    let mut draws = Vec::new();
    let (mut helpers, mut partial, mut failed, mut cross, mut tangents) = (0, 0, 0, 0, 0);
    for (mut quads, calls) in record_mix(&scene) {
        let n = quads.len();
        assert!(n > 8, "an object with {n} quads");
        let find = |f: &dyn Fn(&OwnedQuad) -> bool| quads.iter().position(f);
        let mut special: Vec<usize> = [
            find(&|q| q.live == LaneMask::ALL),
            find(&|q| q.coverage != LaneMask::ALL),
            find(&|q| q.live != q.coverage),
            find(&|q| q.live.count() == 1),
        ]
        .into_iter()
        .flatten()
        .collect();
        helpers += quads.iter().filter(|q| q.live != LaneMask::ALL).count();
        partial += quads.iter().filter(|q| q.coverage != LaneMask::ALL).count();
        failed += quads.iter().filter(|q| q.live != q.coverage).count();
        tangents += quads
            .iter()
            .filter(|q| q.varyings[0].len() == varyings::COUNT_WITH_TANGENT)
            .count();
        cross += calls
            .iter()
            .filter(|c| matches!(c, Call::Pair(a, b) if quads[*a].primitive_id != quads[*b].primitive_id))
            .count();
        let zero = zero_normal_quads(&quads);
        special.extend(n..n + zero.len());
        quads.extend(zero);
        let pairs = pairs_to_check(quads.len(), &calls, &special);
        draws.push((quads, pairs));
    }
    let total: usize = draws.iter().map(|d| d.0.len()).sum();
    eprintln!(
        "{total} quads: {helpers} with helper lanes, {partial} partly covered, \
         {failed} with depth-failed lanes, {tangents} with mesh tangents, \
         {cross} tile-loop pairs across triangles"
    );
    // The cases the contract must hold for all occur.
    assert!(helpers > 0 && partial > 0 && failed > 0 && cross > 0);
    assert!(
        tangents > 0 && tangents < total,
        "quads with and without tangents"
    );

    let variants = variants(&ctx, &lights, &point, &directional);
    let levels = common::simd_levels("shade_pair_is_two_shades_bit_for_bit");
    let mut failures = Vec::new();
    let mut checked = 0usize;
    for &level in &levels {
        simd::set_level(level).unwrap();
        for (name, sh) in &variants {
            // The shader as a colour draw runs it, prepared at this level: the same bits.
            let draw = StandardDraw::new(StandardShader {
                material: sh.material.clone(),
                ..*sh
            });
            for (object, (quads, pairs)) in draws.iter().enumerate() {
                let alone: Vec<[u32; 16]> = quads
                    .iter()
                    .map(|q| v4_bits(&sh.shade(&q.quad())))
                    .collect();
                for &(i, j) in pairs {
                    let [a, b] = sh.shade_pair(&quads[i].quad(), &quads[j].quad());
                    let [da, db] = draw.shade_pair(&quads[i].quad(), &quads[j].quad());
                    checked += 1;
                    for (which, got, k) in [
                        ("a", v4_bits(&a), i),
                        ("b", v4_bits(&b), j),
                        ("a prepared", v4_bits(&da), i),
                        ("b prepared", v4_bits(&db), j),
                    ] {
                        if got != alone[k] && failures.len() < 20 {
                            failures.push(format!(
                                "{} {name}: object {object} pair ({i}, {j}) quad {which} \
                                 (live {:04b} coverage {:04b}): {}",
                                level.name(),
                                quads[k].live.0,
                                quads[k].coverage.0,
                                first_diff(&got, &alone[k])
                            ));
                        }
                    }
                }
            }
        }
    }
    simd::set_level(SimdLevel::preferred()).unwrap();
    eprintln!(
        "{checked} pairs checked over {} variants and levels {:?}",
        variants.len(),
        levels.iter().map(|l| l.name()).collect::<Vec<_>>()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Test 1's material families are what they claim (so the variants cannot silently
/// collapse onto one path).
#[test]
fn variants_cover_every_material_family() {
    let scene = mix_scene();
    let ctx = PreparedScene::new(&scene).unwrap();
    let l = quadraster::render::shader_lights(&scene);
    let v = variants(&ctx, &l, &l[..1], &l[1..]);
    let any = |f: &dyn Fn(&StandardShader) -> bool| v.iter().any(|(_, s)| f(s));
    assert!(any(
        &|s| s.material.is_original() && s.base_color_texture.is_none()
    ));
    assert!(any(
        &|s| s.material.is_original() && s.base_color_texture.is_some()
    ));
    assert!(any(&|s| s.material.anisotropic_roughness.is_some()));
    assert!(any(
        &|s| s.material.ndf == Ndf::Beckmann && s.material.glints.is_none()
    ));
    for method in [GlintMethod::ZirrKaplanyan16, GlintMethod::DeliotBelcour23] {
        for filtered in [false, true] {
            assert!(any(&|s| s
                .material
                .glints
                .is_some_and(|g| g.method == method)
                && s.material.specular_aa.is_none() != filtered));
        }
        assert!(any(&|s| s.material.glints.is_some_and(|g| g.method
            == method
            && g.cell_aspect().is_some())));
    }
    for f in ["toksvig", "lean", "none"] {
        assert!(any(&|s| s
            .material
            .normal_map
            .is_some_and(|p| p.filtering.name() == f)
            && s.normal_map.is_some()));
    }
    for aa in [
        "kaplanyan16",
        "tokuyoshi19",
        "tokuyoshi21",
        "tokuyoshi21-axis-aligned",
        "normal-variance",
    ] {
        assert!(any(&|s| s.material.specular_aa.name() == aa), "{aa}");
    }
    assert!(any(&|s| s.lights.is_empty()));
    assert!(any(
        &|s| s.footprint_scale != 1.0 && s.material.is_original()
    ));
    assert!(any(&|s| s.footprint_scale != 1.0 && s.normal_map.is_some()));
    assert!(any(
        &|s| s.footprint_scale != 1.0 && s.material.glints.is_some()
    ));
}

/// Draws MIX with `shader(material)` per object into a fresh target, returning the
/// colour and depth bits and the stats.
fn draw_mix<S: FragmentShader>(
    ctx: &PreparedScene,
    state: &PipelineState,
    shader: impl Fn(usize) -> S,
) -> (Vec<u32>, Vec<u32>, QuadStats) {
    let scene = ctx.scene;
    let mut target = Target::new(scene.width, scene.height, [0.0; 4]);
    let stats = draw_scene(
        ctx,
        &mut target,
        state,
        |i| shader(scene.objects[i].material),
        DrawOptions::default(),
    )
    .unwrap();
    let color = common::bits(&target.resolve_color());
    let depth = common::bits(&target.resolve_depth());
    (color, depth, stats.quads)
}

/// Test 2: the standard shader's pair path leaves MIX's images unchanged against the
/// default `shade_pair`, with depth (`Replace`) and as overdraw (`Add`, no depth
/// write), each material also with a filter, at every SIMD level.
#[test]
fn pairing_does_not_change_images() {
    let _lock = lock();
    let mut scene = mix_scene();
    let states = [
        PipelineState::default(),
        PipelineState {
            depth_compare: CompareFunction::Always,
            depth_write: false,
            blend: Blend::Add,
            ..PipelineState::default()
        },
    ];
    let mut failures = Vec::new();
    for aa in [
        None,
        Some(SpecularAa::Tokuyoshi21 {
            axis_aligned: false,
        }),
    ] {
        if let Some(aa) = aa {
            scene.set_specular_aa(aa);
        }
        let ctx = PreparedScene::new(&scene).unwrap();
        for &level in &common::simd_levels("pairing_does_not_change_images") {
            simd::set_level(level).unwrap();
            for state in &states {
                let paired = draw_mix(&ctx, state, |m| ctx.standard_shader(m));
                let unpaired = draw_mix(&ctx, state, |m| DefaultPair(ctx.standard_shader(m)));
                let lit = paired.0.chunks(4).filter(|p| p[0] != 0).count();
                assert!(lit > 1000, "only {lit} pixels lit");
                if paired != unpaired {
                    let px = paired.0.iter().zip(&unpaired.0).filter(|(a, b)| a != b);
                    failures.push(format!(
                        "{} {aa:?} {:?}: {} colour channels differ, depth equal: {}, stats \
                         equal: {}",
                        level.name(),
                        state.blend,
                        px.count(),
                        paired.1 == unpaired.1,
                        paired.2 == unpaired.2
                    ));
                }
            }
        }
    }
    simd::set_level(SimdLevel::preferred()).unwrap();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// A deterministic generator (PCG-style LCG, high bits).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 33) as u32
    }
    fn below(&mut self, n: u32) -> u32 {
        self.next() % n
    }
    fn unit(&mut self) -> f32 {
        self.next() as f32 / (1u64 << 31) as f32
    }
}

/// A flat triangle in pixel coordinates at one depth, with an id (from 1).
#[derive(Clone, Copy, Debug)]
struct Tri {
    v: [Vec2; 3],
    depth: f32,
    id: u32,
}

const TINY_W: u32 = 96;
const TINY_H: u32 = 72;

/// Stacks of tiny triangles: on a 4-pixel grid (disjoint cells), each cell a random
/// triangle of at most 3x3 pixels (one or two quads, sometimes none) repeated 1-4 times
/// at distinct depths. Half the stacks are submitted triangle after triangle (so the
/// quads at one position follow each other and a held quad must be flushed before the
/// next is depth-tested), the others round-robin; a few large triangles cut across
/// everything, submitted in between. Depths are a random permutation.
fn tiny_triangles() -> Vec<Tri> {
    let mut rng = Lcg(0x5eed_9a15);
    let mut consecutive = Vec::new();
    let mut interleaved: Vec<Vec<[Vec2; 3]>> = Vec::new();
    for gy in 0..TINY_H / 4 {
        for gx in 0..TINY_W / 4 {
            let o = Vec2::new(
                (gx * 4 + rng.below(2)) as f32,
                (gy * 4 + rng.below(2)) as f32,
            );
            let mut p = || o + Vec2::new(rng.unit() * 3.0, rng.unit() * 3.0);
            let t = [p(), p(), p()];
            let n = 1 + rng.below(4) as usize;
            if (gx + gy) % 2 == 0 {
                consecutive.extend(std::iter::repeat_n(t, n));
            } else {
                interleaved.push(vec![t; n]);
            }
        }
    }
    let mut order = consecutive;
    let rounds = interleaved.iter().map(Vec::len).max().unwrap_or(0);
    for r in 0..rounds {
        for s in &interleaved {
            if let Some(t) = s.get(r) {
                order.push(*t);
            }
        }
    }
    // Large triangles, inserted evenly.
    let (w, h) = (TINY_W as f32, TINY_H as f32);
    let big = [
        [
            Vec2::new(-5.0, -5.0),
            Vec2::new(w * 0.8, 3.0),
            Vec2::new(4.0, h * 0.9),
        ],
        [
            Vec2::new(w + 3.0, h + 2.0),
            Vec2::new(w * 0.2, h * 0.6),
            Vec2::new(w * 0.7, -4.0),
        ],
        [
            Vec2::new(10.0, 30.0),
            Vec2::new(70.0, 20.0),
            Vec2::new(50.0, 60.0),
        ],
        [
            Vec2::new(30.0, 5.0),
            Vec2::new(34.0, 70.0),
            Vec2::new(90.0, 40.0),
        ],
    ];
    let step = order.len() / (big.len() + 1);
    for (k, t) in big.iter().enumerate().rev() {
        order.insert(step * (k + 1), *t);
    }
    // Distinct depths in (0, 1), spaced far above interpolation error.
    let n = order.len();
    let mut perm: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        perm.swap(i, rng.below(i as u32 + 1) as usize);
    }
    order
        .into_iter()
        .enumerate()
        .map(|(i, v)| Tri {
            v,
            depth: (perm[i] + 1) as f32 / (n + 2) as f32,
            id: i as u32 + 1,
        })
        .collect()
}

/// Clip-space vertices of `tris` (w = 1), each vertex carrying its triangle's id.
fn tri_vertices(tris: &[Tri]) -> (ClipSpaceVertices, Vec<u32>) {
    let mut vs = ClipSpaceVertices {
        stride: 1,
        ..Default::default()
    };
    for t in tris {
        for p in t.v {
            let x = p.x / TINY_W as f32 * 2.0 - 1.0;
            let y = 1.0 - p.y / TINY_H as f32 * 2.0;
            vs.clip.push(Vec4::new(x, y, t.depth, 1.0));
            vs.varyings.push(t.id as f32);
        }
    }
    let indices = (0..vs.clip.len() as u32).collect();
    (vs, indices)
}

/// Colour `(1, id, 0, 1)`: one fragment, and which triangle (the id is the same at
/// every vertex, so interpolation returns it exactly). Default `shade_pair`.
fn id_shader(q: &Quad) -> V4 {
    V4::new(F4::ONE, q.varying(0), F4::ZERO, F4::ONE)
}

fn draw_tris<FS: FragmentShader>(
    target: &mut Target,
    state: &PipelineState,
    tris: &[Tri],
    fs: &FS,
) -> raster::DrawStats {
    let (vs, indices) = tri_vertices(tris);
    raster::draw(
        target,
        state,
        &vs,
        indices.len() as u32,
        &indices,
        fs,
        DrawOptions::default(),
    )
    .unwrap()
}

/// Which pixels each triangle covers, drawn alone.
fn coverage(tris: &[Tri]) -> Vec<Vec<bool>> {
    let mut target = Target::new(TINY_W, TINY_H, [0.0; 4]);
    let state = PipelineState {
        depth_compare: CompareFunction::Always,
        ..PipelineState::default()
    };
    tris.iter()
        .map(|t| {
            target.clear([0.0; 4]);
            draw_tris(&mut target, &state, std::slice::from_ref(t), &id_shader);
            target
                .resolve_color()
                .pixels
                .iter()
                .map(|c| c[0] == 1.0)
                .collect()
        })
        .collect()
}

/// Test 2b: drawn in one call (so quads of different triangles pair up and a held quad
/// meets the next quad at its position), the tiny triangles give exactly what
/// submission order gives, computed from each triangle's own coverage: the front-most
/// triangle wins under `Less`; `Add` without depth sums every fragment; `Add` with
/// depth sums the fragments that were in front of everything before them.
#[test]
fn pairing_keeps_submission_order_at_every_pixel() {
    let _lock = lock();
    let tris = tiny_triangles();
    let cov = coverage(&tris);
    let npx = (TINY_W * TINY_H) as usize;
    let stacked = (0..npx)
        .filter(|&p| cov.iter().filter(|c| c[p]).count() >= 2)
        .count();
    assert!(stacked > 500, "only {stacked} pixels covered twice or more");

    let replace = PipelineState::default();
    let add = PipelineState {
        depth_compare: CompareFunction::Always,
        depth_write: false,
        blend: Blend::Add,
        ..PipelineState::default()
    };
    let add_depth = PipelineState {
        blend: Blend::Add,
        ..PipelineState::default()
    };
    // The model: per pixel, in submission order.
    let expect = |state: &PipelineState, p: usize| -> [f32; 4] {
        let (mut c, mut z) = ([0.0f32; 4], 1.0f32);
        for (t, covered) in tris.iter().zip(&cov) {
            if covered[p] && state.depth_compare.passes(t.depth, z) {
                let f = [1.0, t.id as f32, 0.0, 1.0];
                c = match state.blend {
                    Blend::Replace => f,
                    Blend::Add => std::array::from_fn(|k| c[k] + f[k]),
                };
                if state.depth_write {
                    z = t.depth;
                }
            }
        }
        c
    };
    let mut failures = Vec::new();
    for &level in &common::simd_levels("pairing_keeps_submission_order_at_every_pixel") {
        simd::set_level(level).unwrap();
        for (name, state) in [("replace", replace), ("add", add), ("add+depth", add_depth)] {
            for threads in [1, 3] {
                let mut target = Target::new(TINY_W, TINY_H, [0.0; 4]);
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap()
                    .install(|| draw_tris(&mut target, &state, &tris, &id_shader));
                let img = target.resolve_color();
                let bad: Vec<usize> = (0..npx)
                    .filter(|&p| img.pixels[p] != expect(&state, p))
                    .collect();
                if let Some(&p) = bad.first() {
                    failures.push(format!(
                        "{} {name} {threads} threads: {} pixels wrong, first ({}, {}): got \
                         {:?}, want {:?}",
                        level.name(),
                        bad.len(),
                        p as u32 % TINY_W,
                        p as u32 / TINY_W,
                        img.pixels[p],
                        expect(&state, p)
                    ));
                }
            }
        }
    }
    simd::set_level(SimdLevel::preferred()).unwrap();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The tile loop's pairs, seen from the shader: never two quads at one position (the
/// held quad is flushed first), quads of different triangles paired, and held quads
/// flushed alone mid-tile (more lone `shade` calls than tiles) in the tiny-triangle
/// scene, whose stacks make the rule matter.
#[test]
fn pairs_never_share_a_position() {
    let _lock = lock();
    let tris = tiny_triangles();
    let mut target = Target::new(TINY_W, TINY_H, [0.0; 4]);
    let rec = Recorder::new(id_shader);
    one_thread(|| draw_tris(&mut target, &PipelineState::default(), &tris, &rec));
    let (quads, calls) = rec.into_log();
    let (mut singles, mut pairs, mut cross) = (0, 0, 0);
    for c in &calls {
        match *c {
            Call::Single(_) => singles += 1,
            Call::Pair(a, b) => {
                pairs += 1;
                let (qa, qb) = (&quads[a], &quads[b]);
                assert!(
                    (qa.x, qa.y) != (qb.x, qb.y),
                    "a pair at one position ({}, {}): triangles {} and {}",
                    qa.x,
                    qa.y,
                    qa.primitive_id,
                    qb.primitive_id
                );
                cross += (qa.primitive_id != qb.primitive_id) as usize;
            }
        }
    }
    let (tx, ty) = target.tiles();
    eprintln!("{pairs} pairs ({cross} across triangles), {singles} lone quads, {tx}x{ty} tiles");
    assert!(pairs > 500 && cross > 50, "the scene barely pairs quads");
    assert!(
        singles > (tx * ty) as usize,
        "{singles} lone quads: no flush before a quad at a held position"
    );
}

/// The stats a recording shader counts: quads seen, live and helper lanes.
fn counted(quads: &[OwnedQuad]) -> (u64, u64, u64) {
    let live: u64 = quads.iter().map(|q| q.live.count() as u64).sum();
    (quads.len() as u64, live, 4 * quads.len() as u64 - live)
}

/// Test 3: the draw's QuadStats are what a shader seeing every quad counts; the
/// depth-culled quads are the quads with coverage (seen under `Always`) that it did
/// not see under `Less`. MIX with the standard shader (its pair path) and the tiny
/// triangles with a plain closure.
#[test]
fn stats_match_the_quads_the_shader_sees() {
    let _lock = lock();
    let always = PipelineState {
        depth_compare: CompareFunction::Always,
        ..PipelineState::default()
    };
    let check = |name: &str, stats: QuadStats, seen: &[OwnedQuad], covered: usize| {
        let (n, live, helper) = counted(seen);
        let want = QuadStats {
            quads_shaded: n,
            live_lanes: live,
            helper_lanes: helper,
            quads_depth_culled: (covered - seen.len()) as u64,
        };
        assert_eq!(stats, want, "{name}");
    };
    // MIX, object by object into one target.
    let scene = mix_scene();
    let ctx = PreparedScene::new(&scene).unwrap();
    let mut target = Target::new(scene.width, scene.height, [0.0; 4]);
    let mut culled = 0;
    for i in 0..scene.objects.len() {
        let m = scene.objects[i].material;
        let mut fresh = Target::new(scene.width, scene.height, [0.0; 4]);
        let all = Recorder::new(black);
        let s_all = draw_object(&ctx, &mut fresh, &always, i, &all);
        let (all, _) = all.into_log();
        check(&format!("object {i} always"), s_all.quads, &all, all.len());
        let rec = Recorder::new(ctx.standard_shader(m));
        let s = draw_object(&ctx, &mut target, &PipelineState::default(), i, &rec);
        let (seen, _) = rec.into_log();
        check(&format!("object {i}"), s.quads, &seen, all.len());
        culled += s.quads.quads_depth_culled;
    }
    assert!(culled > 0, "MIX has no depth-culled quads");

    let tris = tiny_triangles();
    let (w, h) = (TINY_W, TINY_H);
    let all = Recorder::new(id_shader);
    let s_all = draw_tris(&mut Target::new(w, h, [0.0; 4]), &always, &tris, &all);
    let (all, _) = all.into_log();
    check("tiny always", s_all.quads, &all, all.len());
    let rec = Recorder::new(id_shader);
    let state = PipelineState {
        cull: CullMode::None,
        ..PipelineState::default()
    };
    let s = draw_tris(&mut Target::new(w, h, [0.0; 4]), &state, &tris, &rec);
    let (seen, _) = rec.into_log();
    check("tiny", s.quads, &seen, all.len());
    assert!(s.quads.quads_depth_culled > 100);
    // Every covered lane is either live or depth-failed in some seen quad, or in a
    // culled quad: the covered lanes under Always bound the live lanes under Less.
    let cov_lanes: u64 = all.iter().map(|q| q.coverage.count() as u64).sum();
    assert!(s.quads.live_lanes < cov_lanes);
}

/// The original GGX shading (`StandardMaterial::is_original`, no texture) of lane
/// `lane` of `q`, in f64, written from the equations rather than the shader's code:
/// attributes `a0 + b1 (a1 - a0) + b2 (a2 - a0)` with the quad's perspective-correct
/// barycentrics; n the normalized raw normal (+z where it is zero), v towards the eye;
/// per light l, irradiance E (point: intensity / d^2), h = normalize(l + v), and
/// `(base (1 - metallic) / pi + F D V) E max(n.l, 0)` with GGX `D = a^2 / (pi
/// ((n.h)^2 (a^2 - 1) + 1)^2)` (Walter et al. 2007), the height-correlated Smith
/// `V = 0.5 / (n.l sqrt((n.v)^2 (1 - a^2) + a^2) + n.v sqrt((n.l)^2 (1 - a^2) + a^2))`
/// (Heitz 2014), Schlick's `F = F0 + (1 - F0) (1 - v.h)^5`, `F0 = mix(specular,
/// base, metallic)`; plus `base * ambient`. n.v is clamped at 1e-4, as the shader's
/// convention for back-facing views.
fn reference_original(sh: &StandardShader, q: &OwnedQuad, lane: usize) -> [f64; 3] {
    use glam::DVec3;
    let (b1, b2) = (q.bary[1].0[lane] as f64, q.bary[2].0[lane] as f64);
    let at = |i: usize| {
        let a0 = q.varyings[0][i] as f64;
        a0 + b1 * (q.varyings[1][i] as f64 - a0) + b2 * (q.varyings[2][i] as f64 - a0)
    };
    let v3 = |i: usize| DVec3::new(at(i), at(i + 1), at(i + 2));
    let p = v3(varyings::POSITION);
    let raw = v3(varyings::NORMAL);
    let n = raw.try_normalize().unwrap_or(DVec3::Z);
    let v = (sh.eye.as_dvec3() - p).try_normalize().unwrap_or(n);
    let m = &sh.material;
    let base = m.base_color.as_dvec3();
    let metallic = m.metallic as f64;
    let f0 = DVec3::splat(m.specular as f64) * (1.0 - metallic) + base * metallic;
    let a = m.roughness as f64;
    let a2 = a * a;
    let pi = std::f64::consts::PI;
    let mut c = base * sh.ambient.as_dvec3();
    for light in sh.lights {
        let (l, e) = match *light {
            ShaderLight::Point {
                position,
                intensity,
            } => {
                let d = position.as_dvec3() - p;
                let d2 = d.length_squared();
                let inv = if d2 > 0.0 { 1.0 / d2 } else { 0.0 };
                (
                    d.try_normalize().unwrap_or(DVec3::Z),
                    intensity.as_dvec3() * inv,
                )
            }
            ShaderLight::Directional {
                direction,
                irradiance,
            } => (
                -direction.as_dvec3().normalize_or_zero(),
                irradiance.as_dvec3(),
            ),
        };
        let h = (l + v).try_normalize().unwrap_or(n);
        let ndl = n.dot(l).max(0.0);
        let ndv = n.dot(v).max(1e-4);
        let ndh = n.dot(h).max(0.0);
        let vdh = v.dot(h).max(0.0);
        let t = ndh * ndh * (a2 - 1.0) + 1.0;
        let d = a2 / (pi * t * t);
        let den =
            ndl * (ndv * ndv * (1.0 - a2) + a2).sqrt() + ndv * (ndl * ndl * (1.0 - a2) + a2).sqrt();
        let vis = if den > 0.0 { 0.5 / den } else { 0.0 };
        let f = f0 + (DVec3::ONE - f0) * (1.0 - vdh).clamp(0.0, 1.0).powi(5);
        c += (base * ((1.0 - metallic) / pi) + f * (d * vis)) * e * ndl;
    }
    c.to_array()
}

/// The tolerance of an f32 shading against [`reference_original`]: every input is the
/// same f32 value on both sides, so the difference is the shader's own rounding. The
/// chain from the varyings to n.h and v.h is about a dozen roundings (interpolation,
/// three normalizations, dot products): at most 16 ulp of 1. GGX D has `|d ln D /
/// d(n.h)| <= 4 / a^2` (t >= a^2 in its denominator) and the other factors' log
/// derivatives are O(1), so the relative error is at most `16 EPS (4 / a^2 + 4)`; twice
/// that for the sum over lights and channels, and 1e-7 absolute near black.
fn reference_tolerance(alpha: f32, value: f64) -> f64 {
    let rel = 2.0 * 16.0 * f32::EPSILON as f64 * (4.0 / (alpha as f64).powi(2) + 4.0);
    rel * value.abs() + 1e-7
}

/// Test 4: what `shade_pair` returns, on every SIMD level (on the portable level it is
/// the default, two `shade` calls), against [`reference_original`] on every live lane
/// of the pairs [`pairs_to_check`] picks from MIX's recorded quads (with zero-normal
/// copies), for a rough dielectric and a smooth metal under each light set. The same
/// comparison with the two quads' references swapped must fail on the dielectric (alpha
/// 0.3): its tolerance is tight enough to tell quads apart. (The metal's, alpha 0.02,
/// is 4 / a^2 = 1e4 times looser and catches only some swaps.)
#[test]
fn shade_pair_matches_an_independent_reference() {
    let _lock = lock();
    let scene = mix_scene();
    let ctx = PreparedScene::new(&scene).unwrap();
    let lights = quadraster::render::shader_lights(&scene);
    let (point, directional): (Vec<ShaderLight>, Vec<ShaderLight>) = lights
        .iter()
        .copied()
        .partition(|l| matches!(l, ShaderLight::Point { .. }));
    let mut draws = Vec::new();
    for (mut quads, calls) in record_mix(&scene) {
        quads.extend(zero_normal_quads(&quads));
        let pairs = pairs_to_check(quads.len(), &calls, &[]);
        draws.push((quads, pairs));
    }
    let light_sets: [&[ShaderLight]; 4] = [&lights, &point, &directional, &[]];
    let levels = common::simd_levels("shade_pair_matches_an_independent_reference");
    let (mut lanes, mut skipped) = (0u64, 0u64);
    // Per material: (pairs, pairs whose swapped comparison failed).
    let mut swapped = [(0usize, 0usize); 2];
    let mut worst = 0f64;
    let mut failures = Vec::new();
    for &level in &levels {
        simd::set_level(level).unwrap();
        for (which, name) in ["plain", "metal"].into_iter().enumerate() {
            for set in light_sets {
                let mut sh = ctx.standard_shader(material_index(&scene, name));
                sh.material.specular_aa = SpecularAa::None;
                sh.lights = set;
                assert!(sh.material.is_original() && sh.base_color_texture.is_none());
                let alpha = sh.material.roughness;
                // Worst |got - want| / tolerance over the live, well-conditioned lanes
                // of a quad (lanes whose raw normal is near zero are left out: its
                // normalization amplifies rounding without bound).
                let ratio = |got: &V4, q: &OwnedQuad, want_of: &OwnedQuad, n: &mut u64| {
                    let mut r = 0f64;
                    for lane in 0..4 {
                        if q.live.0 & (1 << lane) == 0 {
                            continue;
                        }
                        let raw = [0, 1, 2].map(|k| {
                            let i = varyings::NORMAL + k;
                            let (b1, b2) = (q.bary[1].0[lane], q.bary[2].0[lane]);
                            let a0 = q.varyings[0][i];
                            a0 + b1 * (q.varyings[1][i] - a0) + b2 * (q.varyings[2][i] - a0)
                        });
                        let len = raw.iter().map(|x| x * x).sum::<f32>().sqrt();
                        if len != 0.0 && len < 0.1 {
                            continue;
                        }
                        *n += 1;
                        let want = reference_original(&sh, want_of, lane);
                        for (k, g) in [got.x.0[lane], got.y.0[lane], got.z.0[lane]]
                            .into_iter()
                            .enumerate()
                        {
                            let d = (g as f64 - want[k]).abs();
                            r = r.max(if d.is_nan() {
                                f64::INFINITY
                            } else {
                                d / reference_tolerance(alpha, want[k])
                            });
                        }
                    }
                    r
                };
                for (object, (quads, pairs)) in draws.iter().enumerate() {
                    for &(i, j) in pairs {
                        let (qa, qb) = (&quads[i], &quads[j]);
                        let [a, b] = sh.shade_pair(&qa.quad(), &qb.quad());
                        let mut n = 0;
                        let r = ratio(&a, qa, qa, &mut n).max(ratio(&b, qb, qb, &mut n));
                        let live = (qa.live.count() + qb.live.count()) as u64;
                        lanes += n;
                        skipped += live - n;
                        worst = worst.max(r);
                        if r > 1.0 && failures.len() < 20 {
                            failures.push(format!(
                                "{} {name} {} lights: object {object} pair ({i}, {j}): \
                                 {r:.2}x the tolerance",
                                level.name(),
                                set.len()
                            ));
                        }
                        // Swapped: quad a's colours against b's reference, where the two
                        // are at different positions and both fully live.
                        if set.len() == lights.len()
                            && (qa.x, qa.y) != (qb.x, qb.y)
                            && qa.live == LaneMask::ALL
                            && qb.live == LaneMask::ALL
                        {
                            let mut m = 0;
                            swapped[which].0 += 1;
                            swapped[which].1 += (ratio(&a, qa, qb, &mut m) > 1.0) as usize;
                        }
                    }
                }
            }
        }
    }
    simd::set_level(SimdLevel::preferred()).unwrap();
    eprintln!(
        "{lanes} live lanes against the f64 reference, worst {worst:.3}x the tolerance \
         ({skipped} left out for a near-zero raw normal); swapped references caught in \
         (pairs, caught) {swapped:?} (plain, metal)"
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(lanes > 10_000, "only {lanes} lanes compared");
    assert!(skipped * 20 < lanes, "{skipped} of {lanes} lanes left out");
    let (pairs, caught) = swapped[0];
    assert!(
        pairs > 100 && caught * 10 >= pairs * 9,
        "plain: swapped references caught in only {caught} of {pairs} pairs: the \
         tolerance cannot tell quads apart"
    );
}
