//! The quad inspector: draws the tile of a scene that holds one pixel and reports every
//! quad that was shaded at the 2x2 block holding the pixel, lane by lane. This is the tool that shows a student
//! why a derivative is what it is: which lanes were covered, which ran as helpers
//! (and so extrapolated past the edge), and the values the differences came from.
//!
//! [`Report`] is printed by `quadraster inspect` ([`fmt::Display`]) and serialised as
//! JSON by `quadraster serve` (`serde::Serialize`), so the text and the browser show
//! the same records from this one function.

use std::fmt;
use std::sync::Mutex;

use serde::Serialize;

use crate::error::Error;
use crate::frame::draw_scene_tile;
use crate::frame::{MaterialShading, PreparedScene};
use crate::quad::{FragmentShader, Quad, LANE_OFFSETS};
use crate::raster::{CullMode, DrawBuffers, PipelineState};
use crate::scene::Scene;
use crate::shading::standard::{StandardShader, Surface};
use crate::target::{TileTarget, TILE_PIXELS};
use crate::texture::LodInfo;
use crate::views::Quantity;
use crate::wide::{Derivatives, LaneMask, F4, V2, V4};

/// One lane of an inspected quad.
#[derive(Clone, Debug, Serialize)]
pub struct LaneRecord {
    /// The lane's pixel (x, y).
    pub pixel: (u32, u32),
    /// Inside the triangle (a helper lane is not).
    pub covered: bool,
    /// Covered and passed the depth test: its colour was written.
    pub live: bool,
    /// Perspective-correct barycentrics.
    pub bary: [f32; 3],
    /// Screen-space (linear) barycentrics.
    pub bary_linear: [f32; 3],
    /// `z / w`, as the depth test sees it.
    pub depth: f32,
    /// World-space position.
    pub position: [f32; 3],
    /// Interpolated world normal.
    pub normal: [f32; 3],
    /// Texture coordinates.
    pub uv: [f32; 2],
    /// The inspected quantity at this lane.
    pub quantity: f32,
    /// `ddx_fine` of the quantity.
    pub ddx_fine: f32,
    /// `ddy_fine` of the quantity.
    pub ddy_fine: f32,
    /// `ddx_coarse` of the quantity.
    pub ddx_coarse: f32,
    /// `ddy_coarse` of the quantity.
    pub ddy_coarse: f32,
    /// The shaded colour (linear).
    pub color: [f32; 3],
    /// Level of detail of the material's base-colour texture at this lane, if any.
    pub texture_lod: Option<LodInfo>,
    /// The glint cells this lane visited (first light), for Zirr & Kaplanyan 2016
    /// materials: (level, ix, iy, weight, expected count, probability, count, D_c).
    pub glint_cells: Vec<GlintCellRecord>,
    /// The glint NDF value of the lane, if the material has glints.
    pub glint_d: Option<f32>,
    /// The specular filter's inputs and output at this lane (first light).
    pub specular: Option<SpecularRecord>,
}

/// The specular antialiasing filter at one lane, for the first light: squared alphas
/// as `[xx, xy, yy]` in the tangent frame.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct SpecularRecord {
    /// The half vector in the tangent frame (t, b, n).
    pub h: [f32; 3],
    /// What the filter starts from: the material's squared alphas (with a normal
    /// map's variance).
    pub alpha2: [f32; 3],
    /// What the lobe is evaluated with.
    pub filtered: [f32; 3],
}

/// One glint cell a lane visited.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct GlintCellRecord {
    /// Grid level (cells `2^level` uv units wide).
    pub level: i32,
    /// Cell column at that level.
    pub ix: i64,
    /// Cell row at that level.
    pub iy: i64,
    /// Level blend weight times the cell's overlap with the footprint.
    pub weight: f32,
    /// Expected microdetails in the cell and the probability one reflects toward h.
    pub expected: f32,
    /// The probability that a microdetail reflects toward h.
    pub p: f32,
    /// Microdetails drawn as reflecting (the binomial draw).
    pub count: f32,
    /// The cell's NDF value.
    pub d: f32,
}

/// One shaded quad at the inspected position.
#[derive(Clone, Debug, Serialize)]
pub struct QuadRecord {
    /// Index of the object in the scene.
    pub object: usize,
    /// Index of the object's material in the scene.
    pub material: usize,
    /// The material's specular antialiasing method and glint method, by name.
    pub specular_aa: &'static str,
    /// The glint method's name, if the material has glints.
    pub glint_method: Option<&'static str>,
    /// The material's own shader file, if it draws with one (the lanes' colours are
    /// that shader's; the standard shader's records are absent).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shader: Option<String>,
    /// The material's own shader's named values on this quad, lane by lane
    /// ([`crate::frame::CustomShader::trace`]), where it traces.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trace: Option<crate::frame::ShaderTrace>,
    /// Index of the triangle in its draw.
    pub primitive_id: u32,
    /// Counter-clockwise in NDC.
    pub front_facing: bool,
    /// The four lanes, in quad order (TL, TR, BL, BR).
    pub lanes: [LaneRecord; 4],
}

/// Everything the inspector found.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// The pixel asked about (x, y).
    pub pixel: (u32, u32),
    /// The top-left pixel of its quad.
    pub quad: (u32, u32),
    /// The quantity whose derivatives the lanes report.
    #[serde(serialize_with = "quantity_name")]
    pub quantity: Quantity,
    /// In the order the quads were shaded (submission order).
    pub quads: Vec<QuadRecord>,
    /// The pixel's final colour and depth.
    pub final_color: [f32; 4],
    /// The pixel's final depth.
    pub final_depth: f32,
    /// For a deferred scene, the lighting pass's quad holding the pixel (the G-buffer
    /// lanes and the derivatives the lighting pass took); `quads` are then the geometry
    /// pass's, and `final_color` is the lighting pass's. Absent for forward scenes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub deferred: Option<crate::deferred::DeferredRecord>,
}

fn quantity_name<S: serde::Serializer>(q: &Quantity, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(q.name())
}

/// Draws the quad of `scene` holding pixel `(x, y)` and records the quads shaded at that
/// pixel's quad (see [`inspect_prepared`]).
pub fn inspect(
    scene: &Scene,
    x: u32,
    y: u32,
    quantity: Quantity,
    cull: CullMode,
) -> Result<Report, Error> {
    inspect_prepared(&PreparedScene::new(scene)?, x, y, quantity, cull)
}

/// [`inspect`] of a prepared scene, from its camera (a host that keeps a
/// [`crate::render::Renderer`] calls [`crate::render::Renderer::inspect`], which
/// reuses its draw buffers).
///
/// Only the pixel's quad is drawn: every object's vertex stage runs as in the frame,
/// the triangles that reach the quad are set up and binned, and the frame's tile
/// kernel rasterizes and shades them into a 2x2 target at the quad with the
/// materials' standard shaders (`crate::raster`'s `draw_tile`), so the report's final
/// colour and depth are the colour view's pixel bit for bit, for the cost of one
/// quad's fragments.
pub fn inspect_prepared(
    ctx: &PreparedScene<'_>,
    x: u32,
    y: u32,
    quantity: Quantity,
    cull: CullMode,
) -> Result<Report, Error> {
    inspect_with(ctx, &mut DrawBuffers::default(), x, y, quantity, cull)
}

/// [`inspect_prepared`] drawing with `buffers` (kept between clicks by a renderer).
pub(crate) fn inspect_with(
    ctx: &PreparedScene<'_>,
    buffers: &mut DrawBuffers,
    x: u32,
    y: u32,
    quantity: Quantity,
    cull: CullMode,
) -> Result<Report, Error> {
    let scene = ctx.scene;
    if ctx.has_custom_shaders() {
        ctx.check_shaders()?;
    }
    if x >= scene.width || y >= scene.height {
        return Err(crate::error::parameter(
            "pixel",
            format!(
                "({x}, {y}) is outside the {}x{} image",
                scene.width, scene.height
            ),
        ));
    }
    let (qx, qy) = (x & !1, y & !1);
    let records = Mutex::new(Vec::new());
    let bg = scene.background;
    // The pixel's quad alone, as a 2x2 target: the tile kernel clips every triangle
    // to it, so the quad is rasterized and shaded as in the frame (the same coverage,
    // lanes and derivatives; a pixel's depth test and blending see only its own
    // fragments, in draw order), and no other quad is shaded.
    let (x0, y0) = (qx, qy);
    let mut color = vec![[0.0f32; 4]; TILE_PIXELS];
    let mut depth = vec![0.0f32; TILE_PIXELS];
    let mut tile = TileTarget {
        x0,
        y0,
        width: (scene.width - x0).min(2),
        height: (scene.height - y0).min(2),
        color: &mut color,
        depth: &mut depth,
        invocations: None,
        pending_clear: Some([bg.x, bg.y, bg.z, 1.0]),
    };
    let state = PipelineState {
        cull,
        ..PipelineState::default()
    };
    let recorder = Recorder {
        ctx,
        quad: (qx, qy),
        quantity,
        records: &records,
    };
    draw_scene_tile(
        ctx,
        &mut tile,
        &state,
        |object| Recording {
            recorder: &recorder,
            object,
            material: ctx.scene.objects[object].material,
            shader: ctx.material_shader(ctx.scene.objects[object].material),
        },
        buffers,
    )?;
    ctx.take_shader_errors()?;
    tile.clear_if_pending(); // a scene with no objects
    let i = TileTarget::index(x - x0, y - y0);
    let (mut final_color, final_depth) = (tile.color[i], tile.depth[i]);
    let deferred = match scene.shading {
        crate::scene::Shading::Forward => None,
        crate::scene::Shading::Deferred(source) => {
            let d = crate::deferred::inspect_quad(ctx, source, x, y, cull)?;
            final_color = [d.color[0], d.color[1], d.color[2], 1.0];
            Some(d)
        }
    };
    Ok(Report {
        pixel: (x, y),
        quad: (qx, qy),
        quantity,
        quads: records.into_inner().unwrap_or_else(|e| e.into_inner()),
        final_color,
        final_depth,
        deferred,
    })
}

/// What every object's [`Recording`] shares: the inspected quad and where its records go.
struct Recorder<'a, 's> {
    ctx: &'a PreparedScene<'s>,
    quad: (u32, u32),
    quantity: Quantity,
    records: &'a Mutex<Vec<QuadRecord>>,
}

/// One object's standard shader, recording the quads shaded at the inspected quad. It
/// shades exactly as the shader it wraps (pairs as pairs), so the tile's pixels are
/// the frame's.
struct Recording<'a, 'r, 's> {
    recorder: &'r Recorder<'r, 's>,
    object: usize,
    material: usize,
    shader: MaterialShading<'a>,
}

impl FragmentShader for Recording<'_, '_, '_> {
    #[inline(always)]
    fn shade(&self, q: &Quad) -> V4 {
        self.record_if_inspected(q);
        self.shader.shade(q)
    }
    #[inline(always)]
    fn shade_pair(&self, a: &Quad, b: &Quad) -> [V4; 2] {
        self.record_if_inspected(a);
        self.record_if_inspected(b);
        self.shader.shade_pair(a, b)
    }
    #[inline(always)]
    fn shade_kept(&self, q: &Quad) -> (V4, crate::quad::LaneMask) {
        self.record_if_inspected(q);
        self.shader.shade_kept(q)
    }
    #[inline(always)]
    fn shade_pair_kept(&self, a: &Quad, b: &Quad) -> [(V4, crate::quad::LaneMask); 2] {
        self.record_if_inspected(a);
        self.record_if_inspected(b);
        self.shader.shade_pair_kept(a, b)
    }
}

impl Recording<'_, '_, '_> {
    #[inline(always)]
    fn record_if_inspected(&self, q: &Quad) {
        if (q.x, q.y) == self.recorder.quad {
            self.record(q);
        }
    }

    #[inline(never)]
    fn record(&self, q: &Quad) {
        let ctx = self.recorder.ctx;
        let shader = match &self.shader {
            MaterialShading::Standard(s) => &s.shader,
            MaterialShading::Custom(c) => return self.record_custom(q, *c),
        };
        let v = self
            .recorder
            .quantity
            .evaluate(q, ctx.camera.eye, ctx.lights.first());
        let s = Surface::from_quad(q);
        // The shader skips work whose result no lane writes (glints on helper
        // lanes): the inspector shows every lane's colour as a GPU computes
        // it, the same bits on live lanes.
        let (t, b) = StandardShader::tangent_frame(q, &s);
        let color_all = shader.radiance_in_frame(&s, t, b);
        // The texture's LOD from the same scaled uv the shader samples with.
        let lod = shader.base_color_texture.map(|(tex, sampler)| {
            let k = shader.material.uv_scale;
            let uv = V2::new(s.uv.x * k.x, s.uv.y * k.y);
            tex.lod_info(&sampler, uv.ddx_fine(), uv.ddy_fine())
        });
        let glint = shader.glint_probe(q);
        let spec = shader.specular_filter_probe(q);
        let glint_cells = |l: usize| -> Vec<GlintCellRecord> {
            shader
                .glint_cell_draws(q, l)
                .into_iter()
                .map(|(c, d)| GlintCellRecord {
                    level: c.level,
                    ix: c.ix,
                    iy: c.iy,
                    weight: c.weight,
                    expected: d.expected,
                    p: d.p,
                    count: d.count,
                    d: d.d,
                })
                .collect()
        };
        let (dxf, dyf, dxc, dyc) = (v.ddx_fine(), v.ddy_fine(), v.ddx_coarse(), v.ddy_coarse());
        let lanes = std::array::from_fn(|l| LaneRecord {
            pixel: (q.x + LANE_OFFSETS[l].0, q.y + LANE_OFFSETS[l].1),
            covered: q.coverage.contains(l),
            live: q.live.contains(l),
            bary: q.bary.map(|b| b.0[l]),
            bary_linear: q.bary_linear.map(|b| b.0[l]),
            depth: q.depth.0[l],
            position: s.position.lane(l).to_array(),
            normal: s.raw_normal.lane(l).to_array(),
            uv: s.uv.lane(l).to_array(),
            quantity: v.0[l],
            ddx_fine: dxf.0[l],
            ddy_fine: dyf.0[l],
            ddx_coarse: dxc.0[l],
            ddy_coarse: dyc.0[l],
            color: [color_all.x.0[l], color_all.y.0[l], color_all.z.0[l]],
            texture_lod: lod.map(|info| info[l]),
            glint_cells: glint_cells(l),
            glint_d: glint.map(|(_, o)| o.d.0[l]),
            specular: spec.map(|p| SpecularRecord {
                h: p.h.lane(l).to_array(),
                alpha2: [p.alpha2.xx.0[l], p.alpha2.xy.0[l], p.alpha2.yy.0[l]],
                filtered: [p.filtered.xx.0[l], p.filtered.xy.0[l], p.filtered.yy.0[l]],
            }),
        });
        self.recorder
            .records
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(QuadRecord {
                object: self.object,
                material: self.material,
                specular_aa: shader.material.specular_aa.name(),
                glint_method: shader.material.glints.map(|g| g.method.name()),
                shader: None,
                trace: None,
                primitive_id: q.primitive_id,
                front_facing: q.front_facing,
                lanes,
            });
    }
}

impl Recording<'_, '_, '_> {
    /// The record of a quad a material's own shader shaded: the surface values and the
    /// inspected quantity, and that shader's colour of every lane.
    fn record_custom(&self, q: &Quad, shader: &dyn crate::frame::CustomShader) {
        let ctx = self.recorder.ctx;
        let v = self
            .recorder
            .quantity
            .evaluate(q, ctx.camera.eye, ctx.lights.first());
        let s = Surface::from_quad(q);
        let c = shader.shade(q);
        let (dxf, dyf, dxc, dyc) = (v.ddx_fine(), v.ddy_fine(), v.ddx_coarse(), v.ddy_coarse());
        let lanes = std::array::from_fn(|l| LaneRecord {
            pixel: (q.x + LANE_OFFSETS[l].0, q.y + LANE_OFFSETS[l].1),
            covered: q.coverage.contains(l),
            live: q.live.contains(l),
            bary: q.bary.map(|b| b.0[l]),
            bary_linear: q.bary_linear.map(|b| b.0[l]),
            depth: q.depth.0[l],
            position: s.position.lane(l).to_array(),
            normal: s.raw_normal.lane(l).to_array(),
            uv: s.uv.lane(l).to_array(),
            quantity: v.0[l],
            ddx_fine: dxf.0[l],
            ddy_fine: dyf.0[l],
            ddx_coarse: dxc.0[l],
            ddy_coarse: dyc.0[l],
            color: [c.x.0[l], c.y.0[l], c.z.0[l]],
            texture_lod: None,
            glint_cells: Vec::new(),
            glint_d: None,
            specular: None,
        });
        let m = &ctx.scene.materials[self.material];
        self.recorder
            .records
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(QuadRecord {
                object: self.object,
                material: self.material,
                specular_aa: m.specular_aa.name(),
                glint_method: None,
                shader: m.shader.as_ref().map(|s| s.path.display().to_string()),
                trace: shader.trace(q),
                primitive_id: q.primitive_id,
                front_facing: q.front_facing,
                lanes,
            });
    }
}

fn mask_of(q: &QuadRecord, f: impl Fn(&LaneRecord) -> bool) -> LaneMask {
    LaneMask((0..4).fold(0, |m, l| m | (f(&q.lanes[l]) as u8) << l))
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (px, py) = self.pixel;
        writeln!(
            f,
            "pixel ({px}, {py}) is lane {} of the quad at ({}, {})",
            (px & 1) + 2 * (py & 1),
            self.quad.0,
            self.quad.1
        )?;
        writeln!(
            f,
            "lanes: 0 = TL ({}, {}), 1 = TR, 2 = BL, 3 = BR",
            self.quad.0, self.quad.1
        )?;
        writeln!(
            f,
            "final colour {:.4} {:.4} {:.4}, depth {:.6}",
            self.final_color[0], self.final_color[1], self.final_color[2], self.final_depth
        )?;
        if self.quads.is_empty() {
            writeln!(
                f,
                "no triangle shaded this quad (background, or every lane failed the depth test)"
            )?;
        }
        let q = self.quantity.name();
        for (i, rec) in self.quads.iter().enumerate() {
            let cov = mask_of(rec, |l| l.covered);
            let live = mask_of(rec, |l| l.live);
            writeln!(
                f,
                "\nquad {} of {}: object {}, triangle {}, {} face; covered {:04b}, live {:04b}, helpers {:04b} (bits: lane 3..0)",
                i + 1,
                self.quads.len(),
                rec.object,
                rec.primitive_id,
                if rec.front_facing { "front" } else { "back" },
                cov.0,
                live.0,
                (!live).0,
            )?;
            if let Some(file) = &rec.shader {
                writeln!(f, "  shaded by {file} (the material's own shader)")?;
            }
            writeln!(f, "  lane pixel      role     bary (perspective)        depth      uv                    normal (interpolated)")?;
            for (l, lane) in rec.lanes.iter().enumerate() {
                let role = if lane.live {
                    "live"
                } else if lane.covered {
                    "helper*"
                } else {
                    "helper"
                };
                writeln!(
                    f,
                    "  {l}    ({:>4},{:>4}) {role:<8} {:>7.4} {:>7.4} {:>7.4}  {:>9.6}  {:>9.6} {:>9.6}  {:>7.4} {:>7.4} {:>7.4}",
                    lane.pixel.0, lane.pixel.1, lane.bary[0], lane.bary[1], lane.bary[2], lane.depth, lane.uv[0], lane.uv[1], lane.normal[0], lane.normal[1], lane.normal[2]
                )?;
            }
            writeln!(
                f,
                "  {q}: lanes {:?}",
                rec.lanes.iter().map(|l| l.quantity).collect::<Vec<_>>()
            )?;
            let fine_x = F4(std::array::from_fn(|l| rec.lanes[l].ddx_fine));
            let fine_y = F4(std::array::from_fn(|l| rec.lanes[l].ddy_fine));
            writeln!(
                f,
                "  ddx_fine({q})   = {:?}   (lanes 0,1: v1 - v0; lanes 2,3: v3 - v2)",
                fine_x.0
            )?;
            writeln!(
                f,
                "  ddy_fine({q})   = {:?}   (lanes 0,2: v2 - v0; lanes 1,3: v3 - v1)",
                fine_y.0
            )?;
            writeln!(
                f,
                "  ddx_coarse({q}) = {:?}   (v1 - v0 everywhere)",
                rec.lanes[0].ddx_coarse
            )?;
            writeln!(
                f,
                "  ddy_coarse({q}) = {:?}   (v2 - v0 everywhere)",
                rec.lanes[0].ddy_coarse
            )?;
            if rec.lanes[0].texture_lod.is_some() {
                writeln!(f, "  texture LOD (Vulkan: rho = texels per pixel, N = anisotropic taps, lambda = log2(rho_max / N)):")?;
                for (l, lane) in rec.lanes.iter().enumerate() {
                    if let Some(t) = &lane.texture_lod {
                        writeln!(
                            f,
                            "    lane {l}: rho_x {:.4}, rho_y {:.4}, N {}, lambda {:.4}",
                            t.rho_x, t.rho_y, t.n, t.lambda
                        )?;
                    }
                }
            }
            let (px, py) = self.pixel;
            let lane_of_pixel = ((px & 1) + 2 * (py & 1)) as usize;
            let lane = &rec.lanes[lane_of_pixel];
            if let Some(d) = lane.glint_d {
                writeln!(
                    f,
                    "  glints at lane {lane_of_pixel} (first light): D = {d:.6}, {} cells visited",
                    lane.glint_cells.len()
                )?;
                if !lane.glint_cells.is_empty() {
                    writeln!(f, "    level        cell (ix, iy)   weight   expected N        p          count   D_c")?;
                }
                for c in &lane.glint_cells {
                    writeln!(
                        f,
                        "    {:>5} {:>10} {:>10}  {:>7.4}  {:>11.4e}  {:>10.3e}  {:>6}  {:.4e}",
                        c.level, c.ix, c.iy, c.weight, c.expected, c.p, c.count, c.d
                    )?;
                }
            }
            if let Some(sp) = &lane.specular {
                writeln!(
                    f,
                    "  specular filter {} at lane {lane_of_pixel} (first light): h = {:.4?}, alpha^2 (xx, xy, yy) {:.6?} -> {:.6?}",
                    rec.specular_aa, sp.h, sp.alpha2, sp.filtered
                )?;
            }
            if let Some(t) = &rec.trace {
                writeln!(
                    f,
                    "  shader trace, {} values in source order (lanes 0..3; `-` did not run it, `h` a helper):",
                    t.rows.len()
                )?;
                for r in &t.rows {
                    write!(
                        f,
                        "    {:>4} {:<5} {:<12} {:<12}",
                        r.line, r.kind, r.name, r.ty
                    )?;
                    for l in 0..4 {
                        let mark = match (r.active[l], r.helper[l]) {
                            (false, _) => "-",
                            (true, true) => "h",
                            _ => " ",
                        };
                        let v: Vec<String> = r.lanes[l]
                            .iter()
                            .map(|x| match r.ty.contains("f32") {
                                true => format!("{x:.6}"),
                                false => format!("{x}"),
                            })
                            .collect();
                        write!(f, " |{mark}{}", v.join(","))?;
                    }
                    writeln!(f)?;
                }
                if t.truncated {
                    writeln!(f, "    (stopped at the trace's limit)")?;
                }
            }
            if cov != LaneMask::ALL {
                writeln!(f, "  helper lanes evaluate the triangle's planes at their own centres (barycentrics outside [0, 1])")?;
            }
            if cov != live {
                writeln!(f, "  helper* = covered but failed the early depth test")?;
            }
        }
        if let Some(d) = &self.deferred {
            writeln!(
                f,
                "\ndeferred lighting pass ({} footprint): the quad at ({}, {}) is {}; lanes shaded with material {:?}",
                d.source, self.quad.0, self.quad.1, d.kind, d.material
            )?;
            for (l, ln) in d.lanes.iter().enumerate() {
                writeln!(
                    f,
                    "  lane {l} ({}, {}){}: material {:?} object {} triangle {}, n {:.4?}, h(t,b,n) {:.4?}, quad ddx(h.tb) {:.4?} ddy {:.4?}, filter ddx {:.4?} ddy {:.4?}, alpha2 {:.5?}, colour {:.4?}",
                    ln.pixel.0,
                    ln.pixel.1,
                    if ln.on_screen { "" } else { " off screen" },
                    ln.material,
                    ln.object,
                    ln.primitive,
                    ln.normal,
                    ln.half_vector,
                    ln.quad_ddx,
                    ln.quad_ddy,
                    ln.filter_ddx,
                    ln.filter_ddy,
                    ln.filtered,
                    ln.color
                )?;
            }
        }
        Ok(())
    }
}
