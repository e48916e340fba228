//! Tile rasterization: inside one tile, 8x8 blocks first, then 2x2 quads with their
//! coverage masks.
//!
//! For each triangle of the tile's bin (in submission order), the blocks of the
//! triangle's bounding box are classified with the edge functions at their extreme
//! pixel centres: a block outside any edge is rejected without touching its pixels;
//! a block inside all three edges is trivially accepted and its quads get full
//! coverage without per-pixel edge tests; only blocks an edge crosses test each pixel.
//! Quads are aligned to even coordinates (the bounding box and the tiles are), and
//! every quad with at least one covered pixel is handed to [`super::shade`]. The
//! exact integer edge values of the quad's four pixel centres travel with it, since
//! they are also the barycentric numerators (in `f64`, exactly). Quads are shaded in
//! batches of up to 16, gathered across blocks and triangles of the bin (see
//! [`super::shade`] for why the order of depth tests is kept).
//!
//! The whole tile loop, down to the shader call, is `#[inline(always)]` and runs as a
//! [`crate::simd`] kernel, compiled once per instruction-set level. Partially covered
//! quads test coverage with three compares of their biased `f64` edge values, one
//! four-lane register an edge; the box mask doubles as the target's edge mask. Where
//! the frame's instructions go, and what each of these choices saved, is in
//! docs/performance.md.
//!
//! The tile is 64 pixels square (`TILE_SIZE` in `target.rs`), llvmpipe's size: 64 KiB
//! of colour and 16 KiB of depth a tile, which stay in a core's L2 cache while its
//! worker draws it; smaller tiles put a triangle into more bins (`render --stats`
//! counts the bin entries), larger ones leave fewer tiles to share among threads.

use super::bin::{edge_max, edge_min};
use super::setup::SetupTriangle;
use super::shade::{DrawState, QuadSlots, QuadStats, TileView};
use crate::quad::FragmentShader;
use crate::target::{TileTarget, TILE_SIZE};
use crate::wide::LaneMask;

const _: () = assert!(TILE_SIZE % BLOCK_SIZE == 0 && BLOCK_SIZE % 2 == 0);

/// Side of a coarse block in pixels.
pub const BLOCK_SIZE: u32 = 8;

/// One tile's work, compiled per [`crate::simd`] level.
pub(crate) struct TileJob<'a, 'b, 'c, FS: ?Sized> {
    pub draw: &'a DrawState<'b, FS>,
    pub bin: &'a [u32],
    pub tile: &'a mut TileTarget<'c>,
    pub stats: &'a mut QuadStats,
}

impl<FS: FragmentShader + ?Sized> crate::simd::Kernel for TileJob<'_, '_, '_, FS> {
    type Output = ();
    #[inline(always)]
    fn run(self) {
        rasterize_tile(self.draw, self.bin, self.tile, self.stats)
    }
}

/// Rasterizes and shades every triangle of one tile's bin. Always inlined, down to the
/// shader call, so [`crate::simd::dispatch`] compiles the whole loop for its level.
#[inline(always)]
pub(crate) fn rasterize_tile<'v, FS: FragmentShader + ?Sized>(
    draw: &DrawState<'v, FS>,
    bin: &[u32],
    tile: &mut TileTarget<'_>,
    stats: &mut QuadStats,
) {
    let tile = &mut TileView::new(tile);
    let (tx0, ty0) = (tile.x0, tile.y0);
    let (tx1, ty1) = (tx0 + tile.width, ty0 + tile.height);
    // The quads held back to be shaded together (across blocks and triangles).
    let mut slots = QuadSlots::new();
    // Counted here and added once: through the caller's `&mut` every quad's counts
    // were a load and a store in the loop's critical path.
    let mut local = QuadStats::default();
    let stats_out = stats;
    let stats = &mut local;
    for &ti in bin {
        let t = &draw.triangles[ti as usize];
        let x0 = t.bbox.x0.max(tx0);
        let y0 = t.bbox.y0.max(ty0);
        let x1 = t.bbox.x1.min(tx1);
        let y1 = t.bbox.y1.min(ty1);
        if x0 >= x1 || y0 >= y1 {
            continue;
        }
        // The triangle's vertex rows, cut once here rather than for every quad.
        let rows = [
            draw.vertices.row(t.vertex[0]),
            draw.vertices.row(t.vertex[1]),
            draw.vertices.row(t.vertex[2]),
        ];
        slots.begin_triangle(t, rows);
        let mut by = y0 & !(BLOCK_SIZE - 1);
        while by < y1 {
            let mut bx = x0 & !(BLOCK_SIZE - 1);
            while bx < x1 {
                let clip = (x0, y0, x1, y1);
                rasterize_block(draw, t, tile, &mut slots, stats, bx, by, clip);
                bx += BLOCK_SIZE;
            }
            by += BLOCK_SIZE;
        }
    }
    slots.flush(draw, tile, stats);
    *stats_out = *stats_out + local;
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn rasterize_block<'v, FS: FragmentShader + ?Sized>(
    draw: &DrawState<'v, FS>,
    t: &SetupTriangle,
    tile: &mut TileView<'_>,
    slots: &mut QuadSlots<'v>,
    stats: &mut QuadStats,
    bx: u32,
    by: u32,
    (x0, y0, x1, y1): (u32, u32, u32, u32),
) {
    // The block's pixels inside the triangle's clipped box.
    let qx0 = bx.max(x0);
    let qy0 = by.max(y0);
    let qx1 = (bx + BLOCK_SIZE).min(x1);
    let qy1 = (by + BLOCK_SIZE).min(y1);
    let (fx0, fy0, fx1, fy1) = (qx0 as i64, qy0 as i64, qx1 as i64 - 1, qy1 as i64 - 1);
    let mut full = true;
    for e in &t.edges {
        if edge_max(e, fx0, fy0, fx1, fy1) + e.top_left_bias < 0 {
            return; // trivially rejected
        }
        full &= edge_min(e, fx0, fy0, fx1, fy1) + e.top_left_bias >= 0;
    }
    // The box starts even and blocks are even-aligned, so qx0/qy0 are even unless the
    // box was clipped at an odd tile edge, which cannot happen (TILE_SIZE is even).
    let (sx, sy) = (qx0 & !1, qy0 & !1);
    // The edge values of each quad's four pixel centres, in `f64`: every value is an
    // integer below 2^50 in magnitude (`super::setup`), so each sum is exact and these
    // are the `i64` values, converted. Stepping them by additions across the block keeps
    // the quad's values in registers (one add per edge a quad) where evaluating and
    // converting `i64`s lane by lane took a multiply, an add and a conversion a value.
    let mut row = [[0.0f64; 4]; 3];
    let mut step_x = [0.0f64; 3];
    let mut step_y = [0.0f64; 3];
    let mut bias = [0.0f64; 3];
    for (k, edge) in t.edges.iter().enumerate() {
        let v = edge.eval(sx as i64, sy as i64);
        row[k] = [v, v + edge.a, v + edge.b, v + edge.a + edge.b].map(|x| x as f64);
        step_x[k] = (2 * edge.a) as f64;
        step_y[k] = (2 * edge.b) as f64;
        bias[k] = edge.top_left_bias as f64;
    }
    // A block inside all three edges and inside the box (most of a large triangle's):
    // every quad's four lanes are covered, known without a test a quad.
    let edges = BlockEdges {
        row,
        step_x,
        step_y,
        bias,
    };
    let quads = (sx, sy, qx1, qy1);
    if full && (qx0, qy0, qx1, qy1) == (bx, by, bx + BLOCK_SIZE, by + BLOCK_SIZE) {
        block_quads::<true, FS>(draw, t, tile, slots, stats, &edges, true, quads, (x1, y1));
    } else {
        block_quads::<false, FS>(draw, t, tile, slots, stats, &edges, full, quads, (x1, y1));
    }
}

/// A block's edge values at its first quad's pixel centres, their steps from quad to
/// quad, and the edges' top-left biases, all exact integers in `f64`.
struct BlockEdges {
    row: [[f64; 4]; 3],
    step_x: [f64; 3],
    step_y: [f64; 3],
    bias: [f64; 3],
}

/// The quads of a block from `(sx, sy)` up to `(qx1, qy1)`, handed to the slots where
/// a lane is covered; `full` where the block is inside all three edges, `INTERIOR`
/// where it is also inside the box (`x1`, `y1`), so every lane is covered.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn block_quads<'v, const INTERIOR: bool, FS: FragmentShader + ?Sized>(
    draw: &DrawState<'v, FS>,
    t: &SetupTriangle,
    tile: &mut TileView<'_>,
    slots: &mut QuadSlots<'v>,
    stats: &mut QuadStats,
    edges: &BlockEdges,
    full: bool,
    (sx, sy, qx1, qy1): (u32, u32, u32, u32),
    (x1, y1): (u32, u32),
) {
    let mut row = edges.row;
    let mut qy = sy;
    while qy < qy1 {
        let mut e = row;
        let mut qx = sx;
        while qx < qx1 {
            let (lx, ly) = (qx - tile.x0, qy - tile.y0);
            let coverage = if INTERIOR {
                LaneMask::ALL
            } else {
                let covered = if full {
                    0xF
                } else {
                    coverage_bits(&e, &edges.bias)
                };
                // Pixels past the box (when the box ends mid-quad) are outside the
                // triangle anyway; pixels past the target's edge are never covered: the
                // box is clipped to the tile's part of the target, so box_mask is also
                // the tile's inside mask.
                LaneMask(covered) & box_mask(qx, qy, x1, y1)
            };
            debug_assert!(INTERIOR <= (coverage == box_mask(qx, qy, x1, y1)));
            debug_assert!((coverage & !tile.inside_mask(lx, ly)).is_empty());
            if !coverage.is_empty() {
                // A held quad at this position must be written before this one's
                // depth test reads the depth there.
                if slots.holds_at(lx, ly) {
                    slots.flush(draw, tile, stats);
                }
                slots.push(draw, t, tile, lx, ly, coverage, &e, stats);
            }
            for (ek, &s) in e.iter_mut().zip(&edges.step_x) {
                for v in ek.iter_mut() {
                    *v += s;
                }
            }
            qx += 2;
        }
        for (rk, &s) in row.iter_mut().zip(&edges.step_y) {
            for v in rk.iter_mut() {
                *v += s;
            }
        }
        qy += 2;
    }
}

/// The lanes inside all three edges (`E + bias >= 0`): three adds, three compares and
/// two ANDs a quad on the edges' `f64` registers, which vectorise, where testing edge by
/// edge and lane by lane does not (on Sponza's many small triangles the coverage test
/// runs on most quads). The values are exact integers, so the test is the integer one.
#[inline(always)]
fn coverage_bits(e: &[[f64; 4]; 3], bias: &[f64; 3]) -> u8 {
    let mut inside = [true; 4];
    for (ek, &b) in e.iter().zip(bias) {
        for (i, &v) in inside.iter_mut().zip(ek) {
            *i &= v + b >= 0.0;
        }
    }
    let mut m = 0u8;
    for (lane, &i) in inside.iter().enumerate() {
        m |= (i as u8) << lane;
    }
    m
}

/// Lanes of the quad at `(qx, qy)` left of `x1` and above `y1`.
#[inline]
fn box_mask(qx: u32, qy: u32, x1: u32, y1: u32) -> LaneMask {
    let right = qx + 1 < x1;
    let below = qy + 1 < y1;
    LaneMask(1 | (right as u8) << 1 | (below as u8) << 2 | ((right && below) as u8) << 3)
}
