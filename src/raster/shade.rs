//! Quad shading: from a covered quad to the fragment shader and back into the tile.
//!
//! Order of operations, as on a GPU whose shader does not write depth:
//! 1. barycentrics and depth of all four pixel centres, from the exact edge values;
//! 2. early depth test of the covered lanes; lanes that fail join the helper lanes
//!    (they still run, so their neighbours keep their derivatives), and a quad with no
//!    lane left is not shaded at all;
//! 3. `1/w` and perspective-correct barycentrics, then the shader runs on all four
//!    lanes: helper lanes evaluate the planes at their own pixel centres;
//! 4. only live lanes write colour (replace or add) and, if enabled, depth; a lane the
//!    shader discarded ([`FragmentShader::shade_kept`]) writes nothing.
//!
//! Between 2 and 3 a quad may wait: the tile loop holds up to [`BATCH`] prepared
//! quads and shades them together ([`FragmentShader::shade_batch_kept`]: for the
//! standard shader one entry into its pair kernel, two quads in one AVX2 register a
//! pair). A quad waits only while no later quad touches its pixels (the loop shades
//! and writes the batch before preparing a quad at a position it holds, whose depth
//! test must see it written), so the order of depth tests and writes at every pixel is
//! the submission order, as without batching.
//!
//! Per-triangle work stays out of the quad loop: the triangle's three vertex rows are
//! cut once per triangle and tile ([`super::tile`]), and they, its facing and its
//! primitive id are written into a batch slot when the triangle first uses it, and
//! kept there from batch to batch while the triangle lasts, not once a quad.
//! The quad's pixels are read and written through a view of the tile's buffers as
//! whole tiles ([`TileView`]), so their indices need no bounds checks. A quad whose
//! four lanes are live and whose colour replaces the target's (nearly every quad
//! inside a triangle) is written as two row slices of two pixels, the 4x4 transpose
//! from lanes to RGBA pixels in registers, with no branch per lane; the values are
//! those of the per-lane loop the other quads take.

use super::setup::SetupTriangle;
use super::vertex::VertexBuffer;
use crate::quad::{FragmentShader, Quad, LANE_OFFSETS};
use crate::target::{CompareFunction, Invocations, TileTarget, TILE_PIXELS, TILE_SIZE};
use crate::wide::{LaneMask, F4, V4};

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
    /// Which faces to cull.
    pub cull: super::setup::CullMode,
    /// The depth test.
    pub depth_compare: CompareFunction,
    /// Whether passing fragments write depth.
    pub depth_write: bool,
    /// How colours are written.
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

/// Where a prepared quad's pixels go: the tile-local position of its top-left pixel
/// (its buffer indices follow, [`quad_index`]).
#[derive(Clone, Copy)]
pub(crate) struct QuadPlace {
    pub lx: u32,
    pub ly: u32,
}

/// A tile's buffers as the tile loop reads and writes them: whole tiles of
/// `TILE_PIXELS` (every [`TileTarget`] is), so that the index of a quad's pixels
/// ([`quad_index`]) is in bounds by its arithmetic and the quad loop carries no
/// bounds check; the lengths are checked once a tile, where the view is made.
pub(crate) struct TileView<'t> {
    /// The tile's top-left pixel.
    pub x0: u32,
    pub y0: u32,
    /// Pixels of the tile inside the target.
    pub width: u32,
    pub height: u32,
    pub color: &'t mut [[f32; 4]; TILE_PIXELS],
    pub depth: &'t mut [f32; TILE_PIXELS],
    pub invocations: Option<&'t mut [Invocations]>,
}

impl<'t> TileView<'t> {
    /// The view of `tile`'s buffers.
    #[inline(always)]
    pub fn new(tile: &'t mut TileTarget<'_>) -> TileView<'t> {
        TileView {
            x0: tile.x0,
            y0: tile.y0,
            width: tile.width,
            height: tile.height,
            color: (&mut *tile.color)
                .try_into()
                .expect("a tile's colour holds TILE_PIXELS pixels"),
            depth: (&mut *tile.depth)
                .try_into()
                .expect("a tile's depth holds TILE_PIXELS pixels"),
            invocations: tile.invocations.as_deref_mut(),
        }
    }

    /// Lanes of the quad at tile-local `(x, y)` that lie inside the target.
    #[inline]
    pub fn inside_mask(&self, x: u32, y: u32) -> LaneMask {
        let right = x + 1 < self.width;
        let below = y + 1 < self.height;
        LaneMask(1 | (right as u8) << 1 | (below as u8) << 2 | ((right && below) as u8) << 3)
    }
}

const _: () =
    assert!(TILE_SIZE.is_power_of_two() && TILE_PIXELS == (TILE_SIZE * TILE_SIZE) as usize);

/// Tile-buffer index of the top-left pixel of the quad at tile-local `(lx, ly)`: its
/// lanes are at `+0`, `+1`, `+TILE_SIZE`, `+TILE_SIZE + 1` ([`TileTarget::index`]).
/// Quads sit at even positions inside the tile, where the masks change nothing; they
/// bound the index by `TILE_PIXELS - TILE_SIZE - 2`, which is what lets the compiler
/// drop the checks of the four pixels' reads and writes.
#[inline(always)]
fn quad_index(lx: u32, ly: u32) -> usize {
    debug_assert!(lx % 2 == 0 && ly % 2 == 0 && lx < TILE_SIZE && ly < TILE_SIZE);
    const EVEN: u32 = TILE_SIZE - 2;
    ((ly & EVEN) * TILE_SIZE + (lx & EVEN)) as usize
}

/// What a `Quad` takes from its triangle: the same for all the triangle's quads, so
/// written into a slot once while the triangle lasts ([`QuadSlots::current`]) rather
/// than once a quad.
#[derive(Clone, Copy)]
struct TriangleFields<'v> {
    front_facing: bool,
    primitive_id: u32,
    varyings: [&'v [f32]; 3],
}

impl<'v> TriangleFields<'v> {
    #[inline(always)]
    fn set(&self, q: &mut Quad<'v>) {
        q.front_facing = self.front_facing;
        q.primitive_id = self.primitive_id;
        q.varyings = self.varyings;
    }
}

/// The most quads the tile loop prepares before it shades them together
/// ([`FragmentShader::shade_batch_kept`]): eight pairs.
pub const BATCH: usize = 16;

/// Quads of a 64-pixel tile side.
const QUADS_SIDE: u32 = crate::target::TILE_SIZE / 2;

/// The tile loop's batch: prepared quads wait here until [`BATCH`] are held, or a
/// quad arrives at a position one of them holds, or the tile ends; then the shader
/// runs on all of them at once ([`FragmentShader::shade_batch_kept`]: one entry into a
/// specialised kernel for up to eight pairs, not one a pair) and they are written in
/// the order they came. Quads are prepared in place: moving a `Quad` (192 bytes) in
/// and out of an `Option` showed as store-forwarding stalls (its piecewise stores
/// feeding the wide loads that copy it); in place they do not.
pub(crate) struct QuadSlots<'v> {
    quads: [Quad<'v>; BATCH],
    places: [QuadPlace; BATCH],
    /// The shader's results (kept here: not initialised again for every batch).
    out: [(V4, LaneMask); BATCH],
    /// Quads held.
    held: usize,
    /// One bit per quad position of the tile (32 x 32), set where a quad of an earlier
    /// triangle is held ([`Self::begin_triangle`]): a triangle meets each of its own
    /// quad positions once, so only those can be met again.
    occupied: [u64; (QUADS_SIDE * QUADS_SIDE / 64) as usize],
    /// Whether `occupied` has bits set.
    check: bool,
    /// The triangle whose quads arrive now.
    triangle: TriangleFields<'v>,
    /// One bit per slot that holds the triangle's fields: a slot takes them when the
    /// triangle's first quad in it arrives, and keeps them from batch to batch while
    /// the triangle lasts.
    current: u64,
}

const _: () = assert!(BATCH <= 64);

/// The bit of [`QuadSlots::occupied`] of the quad at tile-local `(lx, ly)`.
#[inline(always)]
fn position_bit(lx: u32, ly: u32) -> (usize, u64) {
    let q = (ly / 2) * QUADS_SIDE + lx / 2;
    ((q / 64) as usize, 1u64 << (q % 64))
}

impl<'v> QuadSlots<'v> {
    #[inline(always)]
    pub fn new() -> QuadSlots<'v> {
        let empty = Quad {
            x: 0,
            y: 0,
            live: LaneMask::NONE,
            coverage: LaneMask::NONE,
            bary_linear: [F4::ZERO; 3],
            bary: [F4::ZERO; 3],
            depth: F4::ZERO,
            inv_w: F4::ZERO,
            front_facing: true,
            primitive_id: 0,
            varyings: [&[]; 3],
        };
        QuadSlots {
            quads: [empty; BATCH],
            places: [QuadPlace { lx: 0, ly: 0 }; BATCH],
            out: [(V4::default(), LaneMask::NONE); BATCH],
            held: 0,
            occupied: [0; (QUADS_SIDE * QUADS_SIDE / 64) as usize],
            check: false,
            triangle: TriangleFields {
                front_facing: true,
                primitive_id: 0,
                varyings: [&[]; 3],
            },
            current: 0,
        }
    }

    /// Marks the positions of the quads held (of earlier triangles) before a
    /// triangle's quads arrive, so that [`Self::holds_at`] finds them, and takes the
    /// triangle's fields (its vertex rows `rows`, cut once per triangle and tile) for
    /// the slots its quads will fill.
    #[inline(always)]
    pub fn begin_triangle(&mut self, t: &SetupTriangle, rows: [&'v [f32]; 3]) {
        for p in &self.places[..self.held] {
            let (w, bit) = position_bit(p.lx, p.ly);
            self.occupied[w] |= bit;
            self.check = true;
        }
        self.triangle = TriangleFields {
            front_facing: t.front_facing,
            primitive_id: t.primitive_id,
            varyings: rows,
        };
        self.current = 0;
    }

    /// Whether a quad is held at tile-local `(lx, ly)`: it must be written before
    /// another quad's depth test reads the depth there.
    #[inline(always)]
    pub fn holds_at(&self, lx: u32, ly: u32) -> bool {
        self.check && {
            let (w, bit) = position_bit(lx, ly);
            self.occupied[w] & bit != 0
        }
    }

    /// Shades the held quads, if any, and writes them in the order they came.
    #[inline(always)]
    pub fn flush<FS: FragmentShader + ?Sized>(
        &mut self,
        draw: &DrawState<'_, FS>,
        tile: &mut TileView<'_>,
        stats: &mut QuadStats,
    ) {
        let n = self.held;
        if n == 0 {
            return;
        }
        let out = &mut self.out[..n];
        draw.shader.shade_batch_kept(&self.quads[..n], out);
        // The draw's write state, read once a batch.
        let replace = draw.state.blend == Blend::Replace && tile.invocations.is_none();
        let depth_write = draw.state.depth_write;
        let mut whole = 0u64;
        for ((q, p), &(color, kept)) in self.quads[..n].iter().zip(&self.places[..n]).zip(&*out) {
            let live = q.live & kept;
            if replace && live == LaneMask::ALL {
                write_whole_quad(tile, p, color, q.depth, depth_write);
                whole += 1;
            } else {
                write_quad(draw, tile, live, q.depth, p, color, stats);
            }
        }
        stats.quads_shaded += n as u64;
        stats.live_lanes += 4 * whole;
        self.held = 0;
        if self.check {
            self.occupied = [0; (QUADS_SIDE * QUADS_SIDE / 64) as usize];
            self.check = false;
        }
    }

    /// Prepares the quad at tile-local `(lx, ly)` ([`prepare_quad`]) in the next slot;
    /// with the batch full, shades and writes it. The caller has flushed a quad held
    /// at the same position ([`Self::holds_at`]) and called [`Self::begin_triangle`]
    /// before the triangle's first quad.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn push<FS: FragmentShader + ?Sized>(
        &mut self,
        draw: &DrawState<'v, FS>,
        t: &SetupTriangle,
        tile: &mut TileView<'_>,
        lx: u32,
        ly: u32,
        coverage: LaneMask,
        e: &[[f64; 4]; 3],
        stats: &mut QuadStats,
    ) {
        // `held` is below BATCH (a full batch is shaded at once): the mask changes
        // nothing and spares the slot's bounds check.
        const _: () = assert!(BATCH.is_power_of_two());
        let i = self.held % BATCH;
        let (quad, place) = (&mut self.quads[i], &mut self.places[i]);
        if self.current & 1 << i == 0 {
            self.triangle.set(quad);
            self.current |= 1 << i;
        }
        if !prepare_quad(draw, t, tile, lx, ly, coverage, e, stats, quad, place) {
            return;
        }
        self.held = i + 1;
        if self.held == BATCH {
            self.flush(draw, tile, stats);
        }
    }
}

/// Sets up one quad at tile-local `(lx, ly)` whose covered lanes are `coverage`, given
/// the exact edge values `e[edge][lane]` of its pixel centres (integers, in `f64`), into `out`:
/// barycentrics, depth and the early depth test. False if no lane passes (counted as
/// depth-culled). The triangle's own fields are the slot's already
/// ([`QuadSlots::begin_triangle`]).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn prepare_quad<'v, FS: FragmentShader + ?Sized>(
    draw: &DrawState<'v, FS>,
    t: &SetupTriangle,
    tile: &TileView<'_>,
    lx: u32,
    ly: u32,
    coverage: LaneMask,
    e: &[[f64; 4]; 3],
    stats: &mut QuadStats,
    q: &mut Quad<'v>,
    place: &mut QuadPlace,
) -> bool {
    // Screen-space barycentrics from the exact integers, rounded once.
    // (Loops, not array::from_fn: its closures are not inlined into the per-level
    // copies of the loop, see crate::simd.)
    let mut b = [F4::ZERO; 3];
    for (bi, ei) in b.iter_mut().zip(e) {
        for (bl, &el) in bi.0.iter_mut().zip(ei) {
            *bl = (el * t.inv_area2) as f32;
        }
    }
    let depth = b[0] * t.z[0] + b[1] * t.z[1] + b[2] * t.z[2];
    // All four stored depths are read (the tile buffer is whole even at the target's
    // edge) and compared at once; uncovered lanes are masked off after.
    let top = quad_index(lx, ly);
    let bottom = top + TILE_SIZE as usize;
    let d = &tile.depth;
    let stored = [d[top], d[top + 1], d[bottom], d[bottom + 1]];
    let live = LaneMask(draw.state.depth_compare.passes_mask(depth.0, stored)) & coverage;
    if live.is_empty() {
        stats.quads_depth_culled += 1;
        return false;
    }

    let weighted = [b[0] * t.inv_w[0], b[1] * t.inv_w[1], b[2] * t.inv_w[2]];
    let inv_w = weighted[0] + weighted[1] + weighted[2];
    q.x = tile.x0 + lx;
    q.y = tile.y0 + ly;
    q.live = live;
    q.coverage = coverage;
    q.bary_linear = b;
    q.bary = [
        weighted[0] / inv_w,
        weighted[1] / inv_w,
        weighted[2] / inv_w,
    ];
    q.depth = depth;
    q.inv_w = inv_w;
    *place = QuadPlace { lx, ly };
    true
}

/// The four lanes' RGBA pixels of a quad's colour: a 4x4 transpose, in registers
/// (unpack and move shuffles) where the target has SSE.
#[inline(always)]
fn lane_pixels(c: &V4) -> [[f32; 4]; 4] {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE is part of x86-64; loads of four f32s from arrays of four, and a
        // transmute between same-sized plain values.
        unsafe {
            let (r, g) = (_mm_loadu_ps(c.x.0.as_ptr()), _mm_loadu_ps(c.y.0.as_ptr()));
            let (b, a) = (_mm_loadu_ps(c.z.0.as_ptr()), _mm_loadu_ps(c.w.0.as_ptr()));
            let (rg01, ba01) = (_mm_unpacklo_ps(r, g), _mm_unpacklo_ps(b, a));
            let (rg23, ba23) = (_mm_unpackhi_ps(r, g), _mm_unpackhi_ps(b, a));
            std::mem::transmute::<[__m128; 4], [[f32; 4]; 4]>([
                _mm_movelh_ps(rg01, ba01),
                _mm_movehl_ps(ba01, rg01),
                _mm_movelh_ps(rg23, ba23),
                _mm_movehl_ps(ba23, rg23),
            ])
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let (r, g, b, a) = (c.x.0, c.y.0, c.z.0, c.w.0);
        [0, 1, 2, 3].map(|l| [r[l], g[l], b[l], a[l]])
    }
}

/// Writes a shaded quad whose four lanes are live and whose colour replaces the
/// target's (nearly every quad inside a triangle): its two rows as two pixels each,
/// without a branch per lane. The values written are those of [`write_quad`].
#[inline(always)]
fn write_whole_quad(
    tile: &mut TileView<'_>,
    p: &QuadPlace,
    color: V4,
    depth: F4,
    depth_write: bool,
) {
    let px = lane_pixels(&color);
    let top = quad_index(p.lx, p.ly);
    let bottom = top + TILE_SIZE as usize;
    tile.color[top..top + 2].copy_from_slice(&px[..2]);
    tile.color[bottom..bottom + 2].copy_from_slice(&px[2..]);
    if depth_write {
        tile.depth[top..top + 2].copy_from_slice(&depth.0[..2]);
        tile.depth[bottom..bottom + 2].copy_from_slice(&depth.0[2..]);
    }
}

/// Writes a shaded quad's lanes `live` (live and kept by the shader: colour, replace
/// or add, and depth if enabled) and counts its lanes; the others count as helpers.
/// The caller counts the quad.
#[inline(always)]
fn write_quad<FS: FragmentShader + ?Sized>(
    draw: &DrawState<'_, FS>,
    tile: &mut TileView<'_>,
    live: LaneMask,
    depth: F4,
    p: &QuadPlace,
    color: V4,
    stats: &mut QuadStats,
) {
    let top = quad_index(p.lx, p.ly);
    let idx = LANE_OFFSETS.map(|(x, y)| top + (y * TILE_SIZE + x) as usize);
    let inside = tile.inside_mask(p.lx, p.ly);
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
    stats.live_lanes += live.count() as u64;
    stats.helper_lanes += 4 - live.count() as u64;
}
