//! Quad shading: from a covered quad to the fragment shader and back into the tile.
//!
//! Order of operations, as on a GPU whose shader does not write depth:
//! 1. barycentrics and depth of all four pixel centres, from the exact edge values;
//! 2. early depth test of the covered lanes; lanes that fail join the helper lanes
//!    (they still run, so their neighbours keep their derivatives), and a quad with no
//!    lane left is not shaded at all;
//! 3. `1/w` and perspective-correct barycentrics, then the shader runs on all four
//!    lanes: helper lanes evaluate the planes at their own pixel centres;
//! 4. only live lanes write colour (replace or add) and, if enabled, depth.

use super::setup::SetupTriangle;
use super::vertex::VertexBuffer;
use crate::quad::{FragmentShader, LaneMask, Quad, F4, LANE_OFFSETS};
use crate::target::{CompareFunction, TileTarget};

/// How a fragment's colour combines with the target's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Blend {
    /// The fragment replaces the stored colour.
    #[default]
    Replace,
    /// The fragment is added to the stored colour (overdraw counts, fill-rule tests).
    Add,
}

/// Fixed-function state of a draw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PipelineState {
    pub cull: super::setup::CullMode,
    pub depth_compare: CompareFunction,
    pub depth_write: bool,
    pub blend: Blend,
}

impl Default for PipelineState {
    fn default() -> Self {
        PipelineState {
            cull: super::setup::CullMode::None,
            depth_compare: CompareFunction::Less,
            depth_write: true,
            blend: Blend::Replace,
        }
    }
}

/// What every quad of a draw shares.
pub(crate) struct DrawState<'a, FS: ?Sized> {
    pub state: PipelineState,
    pub shader: &'a FS,
    pub triangles: &'a [SetupTriangle],
    pub vertices: &'a VertexBuffer,
}

/// Counts of the work done, summed over tiles.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QuadStats {
    /// Quads the shader ran on.
    pub quads_shaded: u64,
    /// Lanes that wrote a fragment.
    pub live_lanes: u64,
    /// Lanes that ran only as helpers.
    pub helper_lanes: u64,
    /// Quads with coverage that the early depth test removed entirely.
    pub quads_depth_culled: u64,
}

impl std::ops::Add for QuadStats {
    type Output = QuadStats;
    fn add(self, o: QuadStats) -> QuadStats {
        QuadStats {
            quads_shaded: self.quads_shaded + o.quads_shaded,
            live_lanes: self.live_lanes + o.live_lanes,
            helper_lanes: self.helper_lanes + o.helper_lanes,
            quads_depth_culled: self.quads_depth_culled + o.quads_depth_culled,
        }
    }
}

/// Shades one quad at tile-local `(lx, ly)` whose covered lanes are `coverage`, given
/// the exact edge values `e[edge][lane]` of its pixel centres.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn shade_quad<FS: FragmentShader + ?Sized>(
    draw: &DrawState<'_, FS>,
    t: &SetupTriangle,
    tile: &mut TileTarget<'_>,
    lx: u32,
    ly: u32,
    coverage: LaneMask,
    e: &[[i64; 4]; 3],
    stats: &mut QuadStats,
) {
    // Screen-space barycentrics from the exact integers, rounded once.
    // (Loops, not array::from_fn: its closures are not inlined into the per-level
    // copies of the loop, see crate::simd.)
    let mut b = [F4::ZERO; 3];
    for (bi, ei) in b.iter_mut().zip(e) {
        for (bl, &el) in bi.0.iter_mut().zip(ei) {
            *bl = (el as f64 * t.inv_area2) as f32;
        }
    }
    let depth = b[0] * t.z[0] + b[1] * t.z[1] + b[2] * t.z[2];
    let mut idx = [0usize; 4];
    for l in 0..4 {
        idx[l] = TileTarget::index(lx + LANE_OFFSETS[l].0, ly + LANE_OFFSETS[l].1);
    }

    // All four stored depths are read (the tile buffer is whole even at the target's
    // edge) and compared at once; uncovered lanes are masked off after.
    let stored = [
        tile.depth[idx[0]],
        tile.depth[idx[1]],
        tile.depth[idx[2]],
        tile.depth[idx[3]],
    ];
    let live = LaneMask(draw.state.depth_compare.passes_mask(depth.0, stored)) & coverage;
    if live.is_empty() {
        stats.quads_depth_culled += 1;
        return;
    }

    let weighted = [b[0] * t.inv_w[0], b[1] * t.inv_w[1], b[2] * t.inv_w[2]];
    let inv_w = weighted[0] + weighted[1] + weighted[2];
    let bary = [
        weighted[0] / inv_w,
        weighted[1] / inv_w,
        weighted[2] / inv_w,
    ];
    let quad = Quad {
        x: tile.x0 + lx,
        y: tile.y0 + ly,
        live,
        coverage,
        bary_linear: b,
        bary,
        depth,
        inv_w,
        front_facing: t.front_facing,
        primitive_id: t.primitive_id,
        varyings: [
            draw.vertices.row(t.vertex[0]),
            draw.vertices.row(t.vertex[1]),
            draw.vertices.row(t.vertex[2]),
        ],
    };
    let color = draw.shader.shade(&quad);

    let inside = tile.inside_mask(lx, ly);
    for l in 0..4 {
        if live.contains(l) {
            let c = [color.x.0[l], color.y.0[l], color.z.0[l], color.w.0[l]];
            let dst = &mut tile.color[idx[l]];
            *dst = match draw.state.blend {
                Blend::Replace => c,
                Blend::Add => [dst[0] + c[0], dst[1] + c[1], dst[2] + c[2], dst[3] + c[3]],
            };
            if draw.state.depth_write {
                tile.depth[idx[l]] = depth.0[l];
            }
        }
        if let Some(inv) = tile.invocations.as_deref_mut() {
            if live.contains(l) {
                inv[idx[l]].written += 1;
            } else if inside.contains(l) {
                inv[idx[l]].helper += 1;
            }
        }
    }
    stats.quads_shaded += 1;
    stats.live_lanes += live.count() as u64;
    stats.helper_lanes += 4 - live.count() as u64;
}
