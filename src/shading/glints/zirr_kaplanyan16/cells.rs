//! The published kernel's quad evaluation, batching the cell draws of `super::draws`
//! across the quad's cells.
//!
//! A quad is evaluated in phases, each over all the quad's cells at once: the lane
//! plans (with AVX2 four lanes side by side, [`plans`]); the walk (with AVX2 the
//! quad's eight grids side by side, a column of every grid a step, [`columns`]; else
//! lane by lane, a column at a time in straight-line code: a column's band holds at
//! most two rows, both are written and the buffer's length advances by those
//! inside), which fills a fixed buffer with the rounded indices, the coverage
//! weights and the grid's expected count, each grid's cells in the example's order,
//! and sums each grid's coverage weights; the hashes (the multilevel ids, the three
//! `pcg4d`s and the cone index, [`uniforms_soa`]) run eight cells a step in `u32`
//! lanes; the sizes (`erfinv`, trial count) [`Real::LANES`] at a time (eight with
//! AVX2 and AVX-512: one register of eight `f32`, which pads a quad's last batch less
//! than two would); the counts, each cell sorted by how its count is drawn: 0 where a
//! bound shows that the inversion would give 0 (`draws::known_zero`, no logarithm or
//! exponential: most cells of a sparse glint material), else packed with the cells of
//! its branch (the normal approximation or the inversion), so that a batch computes
//! one branch, where batches of consecutive cells often needed both; then the `D`s
//! times the coverage weights, summed per lane and grid in the
//! walk's order. The binomial's inversion loop runs until every lane of a batch has
//! its count (a mask of the lanes still drawing), at most `EXACT_STEPS + 1` steps; the
//! bracket's `ln(1 - p)` and odds come from a table of the quantised probabilities
//! (`super::draws`), and the `erfinv`'s second polynomial is
//! computed where any lane needs it and selected. The draws are `f32` (the example's
//! precision) with `super::vmath`'s `ln` and `exp`, IEEE basic operations only, so
//! every level and every platform gives the same bits.
//!
//! Instructions and nanoseconds a cell: `scenes/glints/charts/zk16_cells.md`
//! (`lab/examples/zk16_cells.rs`).
//!
//! The scalar path ([`super::published::lane_visit`], which the tests, the oracle and
//! the inspector read) calls the same functions with one lane (`f32`), so both give
//! the same bits (the tests below check it over random lanes).

use std::marker::PhantomData;

use super::draws::{binomial_interp, cell_d, inverted, normal_count, sizes, takes_normal};
use super::published::{
    lane_plan, rounded_index, uniforms_soa, LanePlan, MaterialPlan, ZirrKaplanyan16, MAX_COLUMNS,
    MAX_ITERATIONS,
};
use super::vmath::{Pack, Pair, Real};
use super::MAX_EXPECTED;
use crate::shading::glints::footprint::pow2_f64;
use crate::shading::glints::{GlintInput, GlintNdf, GlintOutput, GlintParams};
use crate::simd::{self, Kernel, SimdLevel};
use crate::wide::{LaneMask, F4};

#[cfg(target_arch = "x86_64")]
mod columns;
#[cfg(target_arch = "x86_64")]
mod plans;

/// Cells a quad visits at most: [`MAX_ITERATIONS`] a lane.
const CAP: usize = 4 * MAX_ITERATIONS as usize;
/// Room past [`CAP`] for the padding of the last batch.
const LEN: usize = CAP + 16;

/// Cells padded past a quad's last: a batch of [`HASH_LANES`] or [`Real::LANES`]
/// (at most eight) less one, rounded up.
const PAD: usize = 8;
const _: () = assert!(CAP + PAD <= LEN);

/// Cells hashed together ([`uniforms_soa`]): eight `u32` lanes, one AVX2 register.
const HASH_LANES: usize = 8;

/// The buffered cells of a quad (structure of arrays): a thread's scratch, reused
/// from quad to quad, so that nothing is allocated or cleared a quad (every value
/// read is written for the quad first: its cells, then the padding of the last
/// batch).
struct Batch {
    /// Per cell: the hashes' inputs (rounded indices), their uniforms, the grid's
    /// expected count and the coverage weight, and `2 lane + grid`.
    rx: [i32; LEN],
    ry: [i32; LEN],
    var_u: [f32; LEN],
    u: [f32; LEN],
    expected0: [f32; LEN],
    coverage: [f64; LEN],
    slot: [i32; LEN],
    /// Per cell, the lane's: its half-vector grid position, probability, ratio bound
    /// and ratio-to-`D` factor.
    hg0: [f64; LEN],
    hg1: [f64; LEN],
    pmf: [f32; LEN],
    clamp: [f32; LEN],
    to_d: [f32; LEN],
    /// The draws' intermediates: the expected count and the count (the trial count
    /// between the sizes and the classes).
    expected: [f32; LEN],
    count: [f32; LEN],
    /// The cells whose count takes the normal approximation, and those whose count
    /// is inverted, packed.
    normal: Draws,
    inverted: Draws,
    len: usize,
    /// The quad's grids, set before the walk.
    grids: Grids,
    /// Per slot, the sum of its cells' coverage weights in the order they are walked
    /// (summed by the walk).
    weight: [f64; 8],
}

/// Cells whose counts are drawn the same way, packed: their uniform, trial count and
/// probability, and where each came from in the walk's order (as the bits of an
/// `f32`: [`Real::indices`]).
struct Draws {
    u: [f32; LEN],
    n: [f32; LEN],
    p: [f32; LEN],
    at: [f32; LEN],
    len: usize,
}

impl Draws {
    fn new() -> Draws {
        Draws {
            u: [0.0; LEN],
            n: [0.0; LEN],
            p: [0.0; LEN],
            at: [0.0; LEN],
            len: 0,
        }
    }

    /// Appends the lanes of `keep`.
    #[inline(always)]
    fn push<R: Pack>(&mut self, keep: R::Mask, u: R, n: R, p: R, at: R) {
        let (pack, kept) = R::pack_of(keep);
        // len + LANES <= LEN: at most CAP cells are pushed.
        let j = self.len.min(CAP);
        u.packed(pack).store(&mut self.u, j);
        n.packed(pack).store(&mut self.n, j);
        p.packed(pack).store(&mut self.p, j);
        at.packed(pack).store(&mut self.at, j);
        self.len = j + kept;
    }

    /// Pads the last batch with draws that take no branch of note (`p = 0`: no
    /// draw) and returns the end of the batches.
    #[inline(always)]
    fn pad<R: Real>(&mut self) -> usize {
        let n = self.len.min(CAP);
        self.u[n..n + PAD].fill(0.5);
        self.n[n..n + PAD].fill(0.0);
        self.p[n..n + PAD].fill(0.0);
        n.div_ceil(R::LANES) * R::LANES
    }

    /// Writes each packed cell's count (in `u`, its uniform's place) to `count`.
    #[inline(always)]
    fn scatter(&self, count: &mut [f32; LEN]) {
        let n = self.len.min(CAP);
        for (&at, &k) in self.at[..n].iter().zip(&self.u[..n]) {
            count[(at.to_bits() as usize).min(CAP)] = k;
        }
    }
}

/// The quad's grids by `2 lane + grid` (the example's per-grid walk constants)
/// and its lanes (what each of a lane's cells is buffered with), structure of
/// arrays; a grid not walked has a NaN `end` (no column passes the loop test).
#[repr(C, align(32))]
struct Grids {
    /// The cell width `2^mip` and its inverse.
    size: [f64; 8],
    inv: [f64; 8],
    /// The first and last column centres' bounds along the long axis.
    bg: [f64; 8],
    eg: [f64; 8],
    /// The first column's index, and the bound of `column size` (the loop's test).
    first: [f64; 8],
    end: [f64; 8],
    /// The footprint centre along the long and the short axis, and the skew.
    tl: [f64; 8],
    ts: [f64; 8],
    skew: [f64; 8],
    /// The grid's expected count.
    expected0: [f32; 8],
    /// Per lane: 0 when u is the long axis, else 1; the half-vector grid position,
    /// probability, ratio bound and ratio-to-`D` factor.
    long_axis: [usize; 4],
    hg0: [f64; 4],
    hg1: [f64; 4],
    pmf: [f32; 4],
    clamp: [f32; 4],
    to_d: [f32; 4],
}

impl Grids {
    fn new() -> Grids {
        Grids {
            size: [1.0; 8],
            inv: [1.0; 8],
            bg: [0.0; 8],
            eg: [0.0; 8],
            first: [0.0; 8],
            end: [f64::NAN; 8],
            tl: [0.0; 8],
            ts: [0.0; 8],
            skew: [0.0; 8],
            expected0: [0.0; 8],
            long_axis: [0; 4],
            hg0: [0.0; 4],
            hg1: [0.0; 4],
            pmf: [0.0; 4],
            clamp: [0.0; 4],
            to_d: [0.0; 4],
        }
    }

    /// Sets lane `l`'s grids (0: the finer) from its plan, and their blend weights;
    /// a grid of weight 0 (the level is an integer) is not walked.
    #[inline(always)]
    fn set_lane<R: Real>(&mut self, plan: &LanePlan, l: usize, grid_weight: &mut [f64; 8]) {
        let fp = &plan.fp;
        let (la, sa) = (fp.long_axis, 1 - fp.long_axis);
        self.long_axis[l] = la;
        self.hg0[l] = plan.setup.hg[0];
        self.hg1[l] = plan.setup.hg[1];
        self.pmf[l] = plan.setup.pmf as f32;
        self.clamp[l] = plan.clamp as f32;
        self.to_d[l] = plan.setup.to_d as f32;
        let lower = R::floor1(fp.level);
        let tl = fp.tex[la];
        let (uvb, uve) = (tl - 0.5 * fp.aacb[la], tl + 0.5 * fp.aacb[la]);
        for g in 0..2 {
            let s = 2 * l + g;
            let mip = lower as i32 + g as i32;
            let gw = 1.0 - (mip as f64 - fp.level).abs();
            if gw <= 0.0 {
                continue;
            }
            grid_weight[s] = gw;
            let size = pow2_f64(mip);
            let inv = pow2_f64(-mip);
            let bg = (uvb + 0.5 * size).min(tl);
            let eg = (uve - 0.5 * size).max(tl);
            let first = R::floor1(bg * inv);
            self.size[s] = size;
            self.inv[s] = inv;
            self.bg[s] = bg;
            self.eg[s] = eg;
            self.first[s] = first;
            self.end[s] = eg + size - first * size;
            self.tl[s] = tl;
            self.ts[s] = fp.tex[sa];
            self.skew[s] = fp.skew;
            self.expected0[s] = (plan.density * size * size).min(MAX_EXPECTED as f64) as f32;
        }
    }
}

/// `f64::max(x, 0)` where the sign of a zero does not matter (here: each is
/// subtracted from 1 or multiplied into a coverage that is, exactly as there).
#[inline(always)]
fn pos(x: f64) -> f64 {
    if 0.0 < x {
        x
    } else {
        0.0
    }
}

/// Below this, a cell index's `rounded_index(v as i64)` is [`small_index`].
const SMALL: f64 = (1u64 << 50) as f64;

/// `rounded_index(v as i64)` of an integer-valued `|v| < SMALL`: `v + (v < 0)` is
/// the truncation of `v + 0.5` (exact in `f64`: the example's own `int(uvi + 0.5)`),
/// here without the saturating conversion's checks.
#[inline(always)]
fn small_index(v: f64) -> i32 {
    // SAFETY: `v` is finite and `|v| <= 2^50 + 1` (`is1` too): the truncation of
    // `v + 0.5` fits an `i64`.
    unsafe { (v + 0.5).to_int_unchecked::<i64>() as i32 }
}

thread_local! {
    static SCRATCH: std::cell::Cell<Option<Box<Batch>>> = const { std::cell::Cell::new(None) };
}

impl Batch {
    fn boxed() -> Box<Batch> {
        Box::new(Batch {
            rx: [0; LEN],
            ry: [0; LEN],
            var_u: [0.0; LEN],
            u: [0.0; LEN],
            expected0: [0.0; LEN],
            coverage: [0.0; LEN],
            slot: [0; LEN],
            hg0: [0.0; LEN],
            hg1: [0.0; LEN],
            pmf: [0.0; LEN],
            clamp: [0.0; LEN],
            to_d: [0.0; LEN],
            expected: [0.0; LEN],
            count: [0.0; LEN],
            normal: Draws::new(),
            inverted: Draws::new(),
            len: 0,
            grids: Grids::new(),
            weight: [0.0; 8],
        })
    }

    /// Buffers the quad's cells ([`Batch::grids`]) and returns each lane's cell
    /// count: with AVX2 all grids at once, a column a step ([`columns`]), where
    /// every index fits an `i32` (else, and without AVX2, lane by lane).
    #[inline(always)]
    fn walk_quad<R: Real>(&mut self) -> [u32; 4] {
        #[cfg(target_arch = "x86_64")]
        if R::LANES == 8 {
            // SAFETY: `R` has eight lanes only at the AVX2 and AVX-512 levels, whose
            // kernels run on CPUs with AVX2 and POPCNT (`evaluate_quad_at`).
            if let Some(cells) = unsafe { columns::walk_quad(self) } {
                return cells;
            }
            self.len = 0;
        }
        let mut cells = [0; 4];
        for (l, c) in cells.iter_mut().enumerate() {
            *c = self.walk::<R>(l);
        }
        cells
    }

    /// Buffers lane `l`'s cells in the example's order (finer grid first, columns
    /// along the long axis, rows across), the operations of `walk_cells` for each,
    /// so the same cells and bits, one column at a time ([`Batch::column`]); returns
    /// the cells.
    #[inline(always)]
    fn walk<R: Real>(&mut self, l: usize) -> u32 {
        const _: () = assert!(2 * MAX_COLUMNS * 2 <= MAX_ITERATIONS);
        let start = self.len;
        for s in [2 * l, 2 * l + 1] {
            let mut column = 0;
            while column < MAX_COLUMNS && self.column::<R>(s, column) {
                column += 1;
            }
        }
        (self.len - start) as u32
    }

    /// Buffers column `column` of grid `s` (both rows written, `len` advanced by
    /// those inside); false, buffering nothing, past the grid's last column.
    ///
    /// A column's band holds at most two rows (`floor(c / size) size` is within a
    /// cell below its centre `c`, so the third row starts past `c + size`), so a
    /// column is straight-line code: both rows written, `len` advanced by the rows
    /// inside (a prefix). Two grids of [`MAX_COLUMNS`] columns of two rows stay
    /// under [`MAX_ITERATIONS`], which the walk therefore need not test.
    // The negated comparison is the example's loop condition: a NaN ends the walk.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    #[inline(always)]
    fn column<R: Real>(&mut self, s: usize, column: u32) -> bool {
        let g = &self.grids;
        let (size, inv) = (g.size[s], g.inv[s]);
        if !((column as f64) * size < g.end[s]) {
            return false;
        }
        let (l, bg, eg) = (s / 2, g.bg[s], g.eg[s]);
        let il = g.first[s] + column as f64;
        let x = il * size;
        let c = g.ts[s] + g.skew[s] * (x - g.tl[s]);
        let wl = pos(1.0 - pos((bg - x) * inv)) * pos(1.0 - pos((x - eg) * inv));
        let is0 = R::floor1(c * inv);
        let is1 = is0 + 1.0;
        let (y0, y1) = (is0 * size, is1 * size);
        let cs = c + size;
        debug_assert!(!((is1 + 1.0) * size < cs));
        let rows = (y0 < cs) as usize + (y0 < cs && y1 < cs) as usize;
        let ws = |y: f64| pos(1.0 - pos((c - y) * inv)) * pos(1.0 - pos((y - c) * inv));
        let (rl, r0, r1) = if il.abs() < SMALL && is0.abs() < SMALL {
            (small_index(il), small_index(is0), small_index(is1))
        } else {
            let r = |v: f64| rounded_index(v as i64);
            (r(il), r(is0), r(is1))
        };
        let ((x0, y0i), (x1, y1i)) = if g.long_axis[l] == 0 {
            ((rl, r0), (rl, r1))
        } else {
            ((r0, rl), (r1, rl))
        };
        let (expected0, hg0, hg1) = (g.expected0[s], g.hg0[l], g.hg1[l]);
        let (pmf, clamp, to_d) = (g.pmf[l], g.clamp[l], g.to_d[l]);
        // j + 1 < CAP: a lane buffers at most 2 MAX_COLUMNS 2 cells.
        let j = self.len.min(CAP - 2);
        self.rx[j] = x0;
        self.rx[j + 1] = x1;
        self.ry[j] = y0i;
        self.ry[j + 1] = y1i;
        let (c0, c1) = (wl * ws(y0), wl * ws(y1));
        self.coverage[j] = c0;
        self.coverage[j + 1] = c1;
        // The cells inside, in order (`+ 0.0` leaves a sum of non-negative terms).
        self.weight[s] += if rows >= 1 { c0 } else { 0.0 };
        self.weight[s] += if rows == 2 { c1 } else { 0.0 };
        for k in j..j + 2 {
            self.expected0[k] = expected0;
            self.slot[k] = s as i32;
            self.hg0[k] = hg0;
            self.hg1[k] = hg1;
            self.pmf[k] = pmf;
            self.clamp[k] = clamp;
            self.to_d[k] = to_d;
        }
        self.len += rows;
        true
    }

    /// Hashes the buffered cells, [`HASH_LANES`] at a time, into `var_u` and `u`.
    #[inline(always)]
    fn hash(&mut self, seed: u32) {
        let n = self.len.min(CAP);
        let end = n.div_ceil(HASH_LANES) * HASH_LANES;
        // Fixed-width stores (n + PAD <= LEN): the cells past `end` are never read.
        self.rx[n..n + PAD].fill(0);
        self.ry[n..n + PAD].fill(0);
        self.hg0[n..n + PAD].fill(0.0);
        self.hg1[n..n + PAD].fill(0.0);
        // Two batches a step where there are two (their chains interleave); through a
        // closure rather than these methods, the same loop compiled to much slower code.
        let mut i = 0;
        while i < end {
            let (var_u, u) = self.uniforms(seed, i);
            if i + HASH_LANES < end {
                let (var_u, u) = self.uniforms(seed, i + HASH_LANES);
                self.store_uniforms(i + HASH_LANES, &var_u, &u);
            }
            self.store_uniforms(i, &var_u, &u);
            i += 2 * HASH_LANES;
        }
    }

    /// The uniforms of the [`HASH_LANES`] cells from `i` (`i + HASH_LANES <= LEN`).
    #[inline(always)]
    fn uniforms(&self, seed: u32, i: usize) -> ([f32; HASH_LANES], [f32; HASH_LANES]) {
        let r = i..i + HASH_LANES;
        uniforms_soa::<HASH_LANES>(
            seed,
            self.rx[r.clone()].try_into().unwrap_or(&[0; HASH_LANES]),
            self.ry[r.clone()].try_into().unwrap_or(&[0; HASH_LANES]),
            self.hg0[r.clone()].try_into().unwrap_or(&[0.0; HASH_LANES]),
            self.hg1[r].try_into().unwrap_or(&[0.0; HASH_LANES]),
        )
    }

    /// Stores the uniforms of the cells from `i`.
    #[inline(always)]
    fn store_uniforms(&mut self, i: usize, var_u: &[f32; HASH_LANES], u: &[f32; HASH_LANES]) {
        self.var_u[i..i + HASH_LANES].copy_from_slice(var_u);
        self.u[i..i + HASH_LANES].copy_from_slice(u);
    }

    /// Runs the buffered draws, [`Real::LANES`] at a time, and returns each slot's sum
    /// of `coverage D`, added in the order the cells were walked. The sizes run over
    /// all cells, which are then sorted by how their count is drawn: 0 where
    /// [`known_zero`](super::draws::known_zero) says so, and the others packed into
    /// the normal approximation's and the inversion's cells, so that a batch computes
    /// one branch, not both, and the inversion only where it is needed. Each lane's operations are those of
    /// `draw`, so the bits are.
    #[inline(always)]
    fn flush<R: Pack>(&mut self, variation: f32) -> ([f64; 8], [f64; 8]) {
        let n = self.len.min(CAP);
        let end = n.div_ceil(R::LANES) * R::LANES;
        // Pad the last batch with draws that take no branch of note (p = 0).
        self.var_u[n..n + PAD].fill(0.0);
        self.u[n..n + PAD].fill(0.0);
        self.expected0[n..n + PAD].fill(0.0);
        self.pmf[n..n + PAD].fill(0.0);
        self.clamp[n..n + PAD].fill(0.0);
        self.to_d[n..n + PAD].fill(0.0);
        let variation = R::splat(variation);
        self.normal.len = 0;
        self.inverted.len = 0;
        // The sizes two batches a step (`Pair`: their long chains of dependent
        // operations, the `ln` and the polynomial, interleaved), then the classes.
        let mut i = 0;
        while i + 2 * R::LANES <= end {
            let (_, t, e) = sizes(
                Pair::<R>::load(&self.var_u, i),
                Pair::<R>::load(&self.expected0, i),
                Pair(variation, variation),
            );
            e.store(&mut self.expected, i);
            t.store(&mut self.count, i);
            i += 2 * R::LANES;
        }
        if i < end {
            let (_, t, e) = sizes(
                R::load(&self.var_u, i),
                R::load(&self.expected0, i),
                variation,
            );
            e.store(&mut self.expected, i);
            t.store(&mut self.count, i);
        }
        for i in (0..end).step_by(R::LANES) {
            // `count` holds the trial count until here.
            let t = R::load(&self.count, i);
            let (u, p) = (R::load(&self.u, i), R::load(&self.pmf, i));
            let normal = takes_normal(t, p);
            let at = R::indices(i as u32);
            self.normal.push(normal, u, t, p, at);
            self.inverted.push(inverted(normal, u, t, p), u, t, p, at);
            // The known zeros keep this; the others are scattered below.
            R::splat(0.0).store(&mut self.count, i);
        }
        let d = &mut self.normal;
        for i in (0..d.pad::<R>()).step_by(R::LANES) {
            let (u, t, p) = (R::load(&d.u, i), R::load(&d.n, i), R::load(&d.p, i));
            normal_count(u, t, p).store(&mut d.u, i);
        }
        d.scatter(&mut self.count);
        // The inversions two batches a step (`Pair`), the last alone.
        let d = &mut self.inverted;
        let batches = d.pad::<R>();
        let mut i = 0;
        while i + 2 * R::LANES <= batches {
            let (u, t, p) = (
                Pair::<R>::load(&d.u, i),
                Pair::<R>::load(&d.n, i),
                Pair::<R>::load(&d.p, i),
            );
            let none = R::splat(1.0).lt(R::splat(0.0));
            binomial_interp(u, t, p, (none, none)).store(&mut d.u, i);
            i += 2 * R::LANES;
        }
        if i < batches {
            let (u, t, p) = (R::load(&d.u, i), R::load(&d.n, i), R::load(&d.p, i));
            let none = R::splat(1.0).lt(R::splat(0.0));
            binomial_interp(u, t, p, none).store(&mut d.u, i);
        }
        d.scatter(&mut self.count);
        let mut reflection = [0.0f64; 8];
        let mut d = [0.0f32; 16];
        // The padding adds `0 * 0` to slot 0 (its `D` is 0: nothing is expected).
        self.coverage[n..n + PAD].fill(0.0);
        self.slot[n..n + PAD].fill(0);
        for i in (0..end).step_by(R::LANES) {
            cell_d(
                R::load(&self.count, i),
                R::load(&self.expected, i),
                R::load(&self.clamp, i),
                R::load(&self.to_d, i),
            )
            .store(&mut d, 0);
            let (slot, coverage) = (&self.slot[i..i + R::LANES], &self.coverage[i..i + R::LANES]);
            for k in 0..R::LANES {
                reflection[slot[k] as usize & 7] += coverage[k] * d[k] as f64;
            }
        }
        (reflection, self.weight)
    }
}

/// One quad's lanes through the batched draws.
struct QuadJob<'a, R> {
    params: &'a GlintParams,
    input: &'a GlintInput,
    smooth: Option<F4>,
    lanes: LaneMask,
    lanes_type: PhantomData<R>,
}

impl<R: Pack> Kernel for QuadJob<'_, R> {
    type Output = GlintOutput;
    #[inline(always)]
    fn run(self) -> GlintOutput {
        evaluate_quad_batched::<R>(self.params, self.input, self.smooth, self.lanes)
    }
}

/// The quad's `D`, cells and levels, at the process's SIMD level (eight lanes a
/// batch at `Avx2` and above, one on the portable level: the same bits).
pub(super) fn evaluate_quad(
    params: &GlintParams,
    input: &GlintInput,
    smooth: Option<F4>,
    lanes: LaneMask,
) -> GlintOutput {
    evaluate_quad_at(simd::level(), params, input, smooth, lanes)
}

/// [`evaluate_quad`] at the given (supported) level.
pub(super) fn evaluate_quad_at(
    level: SimdLevel,
    params: &GlintParams,
    input: &GlintInput,
    smooth: Option<F4>,
    lanes: LaneMask,
) -> GlintOutput {
    match level {
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx2 | SimdLevel::Avx512 => simd::dispatch(
            level,
            QuadJob::<super::vmath::V8> {
                params,
                input,
                smooth,
                lanes,
                lanes_type: PhantomData,
            },
        ),
        _ => QuadJob::<f32> {
            params,
            input,
            smooth,
            lanes,
            lanes_type: PhantomData,
        }
        .run(),
    }
}

#[inline(always)]
fn evaluate_quad_batched<R: Pack>(
    params: &GlintParams,
    input: &GlintInput,
    smooth: Option<F4>,
    lanes: LaneMask,
) -> GlintOutput {
    // The scratch is taken out of the thread's slot and put back, so that the
    // evaluation runs here, in the caller's SIMD context (a closure passed to the
    // thread-local would be compiled without it).
    let mut b = SCRATCH.with(|c| c.take()).unwrap_or_else(Batch::boxed);
    let out = evaluate_in::<R>(&mut b, params, input, smooth, lanes);
    SCRATCH.with(|c| c.set(Some(b)));
    out
}

#[inline(always)]
fn evaluate_in<R: Pack>(
    b: &mut Batch,
    params: &GlintParams,
    input: &GlintInput,
    smooth: Option<F4>,
    lanes: LaneMask,
) -> GlintOutput {
    let mut out = GlintOutput::default();
    b.len = 0;
    b.weight = [0.0; 8];
    let variation = params.size_variation;
    let material = MaterialPlan::new(params);
    let mut grid_weight = [0.0f64; 8];
    let mut walked = [false; 4];
    b.grids.end = [f64::NAN; 8];
    // With AVX2 the lanes whose plan is a walk are planned together; the others
    // (and every lane without AVX2) one by one below.
    #[allow(unused_mut)]
    let mut rest = lanes;
    #[cfg(target_arch = "x86_64")]
    if R::LANES == 8 {
        // SAFETY: `R` has eight lanes only at the AVX2 and AVX-512 levels, whose
        // kernels run on CPUs with AVX2 (`evaluate_quad_at`).
        let planned = unsafe {
            plans::plan_quad(
                &mut b.grids,
                params,
                &material,
                input,
                smooth,
                lanes,
                &mut out.level.0,
                &mut grid_weight,
            )
        };
        for (l, w) in walked.iter_mut().enumerate() {
            *w = (planned >> l) & 1 == 1;
        }
        rest = LaneMask(lanes.0 & !planned);
    }
    #[allow(clippy::needless_range_loop)]
    for l in 0..4 {
        if !rest.contains(l) {
            continue;
        }
        let plan: LanePlan = match lane_plan(
            params,
            &material,
            input.uv.lane(l),
            input.duv_dx.lane(l),
            input.duv_dy.lane(l),
            input.h.lane(l),
            input.l_dot_h.map(|x| x.0[l]),
            smooth.map(|s| s.0[l]),
        ) {
            Ok(p) => p,
            Err((d, cells, level)) => {
                out.d.0[l] = d;
                out.cells[l] = cells;
                out.level.0[l] = level;
                continue;
            }
        };
        b.grids.set_lane::<R>(&plan, l, &mut grid_weight);
        out.level.0[l] = plan.level;
        walked[l] = true;
    }
    let cells = b.walk_quad::<R>();
    for l in 0..4 {
        if walked[l] {
            debug_assert!(cells[l] <= MAX_ITERATIONS);
            out.cells[l] = cells[l];
        }
    }
    b.hash(params.seed);
    let (reflection, weight) = b.flush::<R>(variation);
    for (l, &w) in walked.iter().enumerate() {
        if w {
            out.d.0[l] = super::published::lane_d(
                [reflection[2 * l], reflection[2 * l + 1]],
                [weight[2 * l], weight[2 * l + 1]],
                [grid_weight[2 * l], grid_weight[2 * l + 1]],
            );
        }
    }
    out
}

impl GlintNdf for ZirrKaplanyan16 {
    fn evaluate_lanes(
        &self,
        params: &GlintParams,
        input: &GlintInput,
        smooth: Option<F4>,
        lanes: LaneMask,
    ) -> GlintOutput {
        super::cells::evaluate_quad(params, input, smooth, lanes)
    }
}

#[cfg(test)]
mod tests {
    use super::super::draws::draw;
    use super::*;
    use crate::quad::{V2, V3};
    use crate::shading::glints::zirr_kaplanyan16::published::lane_visit;
    use crate::shading::glints::zirr_kaplanyan16::{BRUSHED_METAL, GLITTER, SAND, SNOW};
    use glam::{Vec2, Vec3};

    use super::super::TestRng as Rng;

    /// Draw inputs that reach every branch: the normal one, the inversion with and
    /// without its geometric tail, `p` at and above 1, `p` and `N` at 0, NaN and tiny.
    fn draw_inputs(r: &mut Rng) -> [f32; 7] {
        let pmf = match (r.f() * 10.0) as u32 {
            0 => 1.0,
            1 => 1.5,
            2 => 0.0,
            3 => 1e-31,
            4 => r.range(0.3, 1.0),
            _ => r.range(-30.0, 0.0).exp2(),
        };
        let expected0 = match (r.f() * 8.0) as u32 {
            0 => 0.0,
            1 => r.f(),
            2 => 1e6 * r.f(),
            _ => r.range(0.0, 12.0).exp2(),
        };
        // The tail's uniforms: the last 16 below 1 of the hashes' 24 bits.
        let u = if r.f() < 0.1 {
            1.0 - (1.0 + (16.0 * r.f()).floor()) / 16_777_216.0
        } else {
            r.f()
        };
        [
            r.f(),
            u,
            expected0,
            pmf,
            1e4 * pmf,
            1.0 / (std::f64::consts::PI * 9e-4),
            r.range(0.0, 100.0),
        ]
        .map(|x| x as f32)
    }

    #[test]
    #[cfg_attr(
        not(quadraster_host_avx2),
        ignore = "needs AVX2, which the build host lacks"
    )]
    fn avx2_draws_equal_the_scalar_draws_bit_for_bit() {
        if !SimdLevel::Avx2.is_supported() {
            panic!("built on a host with AVX2, run on a CPU without it");
        }
        let mut r = Rng(3);
        let mut tails = 0;
        for _ in 0..10_000 {
            let mut cols = [[0.0f32; 8]; 7];
            for l in 0..8 {
                let x = draw_inputs(&mut r);
                for (col, &v) in cols.iter_mut().zip(&x) {
                    col[l] = v;
                }
                tails += (x[3] * x[2] < 5.0 && x[1] > 0.999_999) as u32;
            }
            // The variation is per material: one for all lanes.
            let v = cols[6][0];
            let s = |c: usize| super::super::vmath::V8::load(&cols[c], 0);
            let w = draw(
                s(0),
                s(1),
                s(2),
                s(3),
                s(4),
                s(5),
                super::super::vmath::V8::splat(v),
            );
            let mut got = [[0.0f32; 8]; 5];
            for (k, x) in [w.size, w.expected, w.trials, w.count, w.d]
                .into_iter()
                .enumerate()
            {
                x.store(&mut got[k], 0);
            }
            for l in 0..8 {
                let c = |k: usize| cols[k][l];
                let e = draw(c(0), c(1), c(2), c(3), c(4), c(5), v);
                let want = [e.size, e.expected, e.trials, e.count, e.d];
                for k in 0..5 {
                    assert_eq!(
                        want[k].to_bits(),
                        got[k][l].to_bits(),
                        "field {k}, lane {l}: {} vs {} at {:?}",
                        want[k],
                        got[k][l],
                        (0..7).map(c).collect::<Vec<_>>()
                    );
                }
            }
        }
        assert!(tails > 100, "{tails} lanes reached the tail");
    }

    fn quad(r: &mut Rng) -> (GlintInput, Option<F4>) {
        let minor = r.range(-16.0, -4.0).exp2() as f32;
        let aniso = r.range(0.0, 4.0).exp2() as f32;
        let (s, c) = (r.range(0.0, std::f64::consts::PI) as f32).sin_cos();
        let (dx, dy) = (
            Vec2::new(minor * aniso * c, minor * aniso * s),
            Vec2::new(-minor * s, minor * c),
        );
        let uv = Vec2::new(r.range(-10.0, 10.0) as f32, r.range(-10.0, 10.0) as f32);
        let t = r.range(0.0, 0.5) as f32;
        let mut lanes = [(uv, Vec3::Z); 4];
        for (i, l) in lanes.iter_mut().enumerate() {
            let (x, y) = ((i & 1) as f32, (i >> 1) as f32);
            l.0 = uv + x * dx + y * dy;
            let a = r.range(0.0, std::f64::consts::TAU) as f32;
            l.1 = Vec3::new(t * a.cos(), t * a.sin(), 1.0).normalize();
        }
        let ldh = (r.f() < 0.5).then_some(F4([0.9, 0.8, 0.95, 1.0]));
        let smooth = (r.f() < 0.3).then_some(F4([1.0, 0.5, 2.0, 0.1]));
        let input = GlintInput {
            uv: V2::from_lanes(lanes.map(|l| l.0)),
            duv_dx: V2::from_lanes([dx; 4]),
            duv_dy: V2::from_lanes([dy; 4]),
            h: V3::from_lanes(lanes.map(|l| l.1)),
            l_dot_h: ldh,
        };
        (input, smooth)
    }

    /// Checks the quad on every level against the scalar lanes; returns its cells.
    fn assert_quad_matches(
        params: &GlintParams,
        input: &GlintInput,
        smooth: Option<F4>,
        lanes: LaneMask,
        what: &str,
    ) -> u64 {
        let mut cells = 0;
        for level in SimdLevel::supported() {
            let out = evaluate_quad_at(level, params, input, smooth, lanes);
            for l in 0..4 {
                if !lanes.contains(l) {
                    continue;
                }
                let (d, n, lv) = lane_visit(
                    params,
                    input.uv.lane(l),
                    input.duv_dx.lane(l),
                    input.duv_dy.lane(l),
                    input.h.lane(l),
                    input.l_dot_h.map(|x| x.0[l]),
                    smooth.map(|s| s.0[l]),
                    |_| {},
                );
                assert_eq!(
                    (d.to_bits(), n, lv.to_bits()),
                    (out.d.0[l].to_bits(), out.cells[l], out.level.0[l].to_bits()),
                    "{level:?}, {what}, lane {l}"
                );
                cells += n as u64;
            }
        }
        cells
    }

    #[test]
    fn batched_quads_equal_the_scalar_lanes_on_every_level() {
        let mut r = Rng(17);
        let mut cells = 0u64;
        for params in [SAND, SNOW, GLITTER, BRUSHED_METAL] {
            for q in 0..400 {
                let (input, smooth) = quad(&mut r);
                let lanes = LaneMask(if q % 7 == 0 { 0b1011 } else { 0b1111 });
                cells += assert_quad_matches(&params, &input, smooth, lanes, &format!("quad {q}"));
            }
        }
        // Enough cells that every batch size and flush boundary is crossed.
        assert!(cells > 50_000, "{cells} cells");
    }

    /// Quads whose lanes mix walks with lanes that are not (a half vector below the
    /// horizon or not finite, a uv or a derivative not finite, a footprint past the
    /// coarsest level), half vectors not of unit length, and smooth `D`s that are 0,
    /// negative or NaN: the lanes planned together and those planned one by one
    /// give the scalar lanes' bits.
    #[test]
    fn mixed_and_hostile_lanes_equal_the_scalar_lanes() {
        let mut r = Rng(29);
        let mut cells = 0;
        for params in [SAND, SNOW, GLITTER, BRUSHED_METAL] {
            for q in 0..200 {
                let (mut input, mut smooth) = quad(&mut r);
                let l = q % 4;
                let bad = (q / 4) % 7;
                match bad {
                    0 => input.h.z.0[l] = -0.3,
                    1 => input.h.x.0[l] = f32::NAN,
                    2 => input.uv.y.0[l] = f32::INFINITY,
                    3 => input.duv_dx.x.0[l] = f32::NAN,
                    4 => {
                        input.duv_dx.x.0[l] = 1e9;
                        input.duv_dy.y.0[l] = 1e9;
                    }
                    5 => input.h.z.0[l] = 1e-5,
                    _ => {}
                }
                // Half vectors scaled off unit length (normalised in the plan).
                let k = r.range(0.5, 2.0) as f32;
                for c in [&mut input.h.x, &mut input.h.y, &mut input.h.z] {
                    c.0[(l + 1) % 4] *= k;
                }
                if let Some(s) = smooth.as_mut() {
                    s.0[(l + 2) % 4] = [0.0, -1.0, f32::NAN][q % 3];
                }
                let what = format!("quad {q}, lane {l} hostile ({bad})");
                cells += assert_quad_matches(&params, &input, smooth, LaneMask::ALL, &what);
            }
        }
        assert!(cells > 10_000, "{cells} cells");
    }

    /// The quads the random ones seldom reach: column centres on a row boundary (one
    /// row a column, which the AVX2 walk packs out), and cell indices past `i32`
    /// (which it leaves to the lane-by-lane walk).
    #[test]
    fn grid_line_and_far_quads_equal_the_scalar_lanes() {
        for (uv, d, what) in [
            (Vec2::new(0.25, 0.5), 1.0 / 64.0, "rows on grid lines"),
            (Vec2::new(3.0e6, -2.5e6), 1.0 / 1024.0, "indices past i32"),
        ] {
            for params in [SAND, SNOW, GLITTER, BRUSHED_METAL] {
                let lanes_uv: [Vec2; 4] =
                    std::array::from_fn(|i| uv + Vec2::new((i & 1) as f32, (i >> 1) as f32) * d);
                let input = GlintInput {
                    uv: V2::from_lanes(lanes_uv),
                    duv_dx: V2::from_lanes([Vec2::new(d, 0.0); 4]),
                    duv_dy: V2::from_lanes([Vec2::new(0.0, d); 4]),
                    h: V3::from_lanes([Vec3::new(0.05, -0.02, 1.0).normalize(); 4]),
                    l_dot_h: None,
                };
                let cells = assert_quad_matches(&params, &input, None, LaneMask(0b1111), what);
                assert!(cells > 0, "{what}: no cells");
            }
        }
    }
}
