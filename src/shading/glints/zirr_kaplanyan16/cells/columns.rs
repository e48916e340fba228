//! The quad's walk with its eight grids (four lanes, two levels) side by side: a
//! step is one column index of every grid, two AVX2 registers of four `f64` grids.
//!
//! A grid has a few columns (two or three at the talk's footprints) of at most two
//! rows, so a lane-by-lane walk is mostly per-grid set-up and loop control; across
//! the grids the operations of a column are the same, so a step does them for all
//! eight with the IEEE operations of [`Batch::column`] (no fused multiply-add;
//! `max(x, 0)` is `pos` exactly, NaN to 0): the same bits. The buffer then holds
//! the cells step by step rather than grid by grid, which changes nothing read
//! from it: the draws are per cell, and each grid's cells stay in the example's
//! order, in which `Batch::flush` sums them.
//!
//! A step's four cells of a lane (its two grids, row 0 then row 1) are packed, the
//! cells outside dropped, with a permutation read from a table indexed by the keep
//! mask; the lane's constants are stored as four-wide splats (the stores past the
//! kept cells are overwritten or padded later, as `Batch::column`'s second row is).
//!
//! Indices are converted by truncating `v + 0.5` to `i32` (`cvttpd2dq`), which is
//! `Batch::column`'s `small_index` wherever `|v| < 2^31 - 2`; a quad with a larger
//! index is walked lane by lane instead.

use std::arch::x86_64::*;

use super::super::published::MAX_COLUMNS;
use super::{Batch, CAP};

/// Per keep mask of four cells, the `vpermilps` indices that move the kept cells'
/// `i32`s to the front, in order.
const PACK_I32: [[i32; 4]; 16] = {
    let mut t = [[0i32; 4]; 16];
    let mut m = 0;
    while m < 16 {
        let (mut k, mut i) = (0usize, 0i32);
        while i < 4 {
            if (m >> i) & 1 == 1 {
                t[m][k] = i;
                k += 1;
            }
            i += 1;
        }
        m += 1;
    }
    t
};

/// [`PACK_I32`] for `f64`s: the kept cells' two `f32` halves each, as `vpermps`
/// indices.
const PACK_F64: [[i32; 8]; 16] = {
    let mut t = [[0i32; 8]; 16];
    let mut m = 0;
    while m < 16 {
        let mut k = 0;
        while k < 4 {
            t[m][2 * k] = 2 * PACK_I32[m][k];
            t[m][2 * k + 1] = 2 * PACK_I32[m][k] + 1;
            k += 1;
        }
        m += 1;
    }
    t
};

/// Bit `i` of a 4-bit mask moved to bit `2 i`.
const SPREAD: [u32; 16] = {
    let mut t = [0u32; 16];
    let mut m = 0;
    while m < 16 {
        let mut i = 0;
        while i < 4 {
            t[m] |= ((m as u32 >> i) & 1) << (2 * i);
            i += 1;
        }
        m += 1;
    }
    t
};

/// `a` and `b` interleaved, `[a0 b0 a1 b1]` and `[a2 b2 a3 b3]`: per two lanes, the
/// lane's two values (its two rows, or its two grids) side by side.
#[inline(always)]
pub(super) unsafe fn interleave(a: __m256d, b: __m256d) -> [__m256d; 2] {
    let (lo, hi) = (_mm256_unpacklo_pd(a, b), _mm256_unpackhi_pd(a, b));
    [
        _mm256_permute2f128_pd::<0x20>(lo, hi),
        _mm256_permute2f128_pd::<0x31>(lo, hi),
    ]
}

/// Indices below this in magnitude truncate (`v + 0.5`) into an `i32`, `is0 + 1` too.
const I32_SAFE: f64 = 2_147_483_645.0;

/// Buffers the quad's cells ([`Batch::grids`]) as [`Batch::walk`] would lane by
/// lane (each grid's cells in the same order, with the same bits) and returns each
/// lane's cell count; `None`, with the buffer to be reset, where an index does not
/// fit an `i32`.
///
/// # Safety
/// The CPU has AVX2 and POPCNT.
#[target_feature(enable = "avx2,popcnt")]
pub(super) unsafe fn walk_quad(b: &mut Batch) -> Option<[u32; 4]> {
    let splat = |x: f64| _mm256_set1_pd(x);
    let (zero, one, half) = (_mm256_setzero_pd(), splat(1.0), splat(0.5));
    let sign = splat(-0.0);
    let limit = splat(I32_SAFE);
    let pos = |x: __m256d| _mm256_max_pd(x, zero);
    let lt = |a: __m256d, b: __m256d| _mm256_cmp_pd::<_CMP_LT_OQ>(a, b);
    let mut cells = [0u32; 4];
    // Per slot, the sum of the coverage weights of its cells (row 0, then row 1).
    let mut weight = [zero; 2];
    let mut live = [true; 2];
    for k in 0..MAX_COLUMNS {
        let col = splat(k as f64);
        for h in 0..2 {
            if !live[h] {
                continue;
            }
            let t = &b.grids;
            let ld = |a: &[f64; 8]| _mm256_load_pd(a[4 * h..].as_ptr());
            let (size, inv) = (ld(&t.size), ld(&t.inv));
            // The example's loop test (`column size` grows with the column).
            let active = lt(_mm256_mul_pd(col, size), ld(&t.end));
            let am = _mm256_movemask_pd(active);
            if am == 0 {
                live[h] = false;
                continue;
            }
            let il = _mm256_add_pd(ld(&t.first), col);
            let x = _mm256_mul_pd(il, size);
            let c = _mm256_add_pd(
                ld(&t.ts),
                _mm256_mul_pd(ld(&t.skew), _mm256_sub_pd(x, ld(&t.tl))),
            );
            let wl = _mm256_mul_pd(
                pos(_mm256_sub_pd(
                    one,
                    pos(_mm256_mul_pd(_mm256_sub_pd(ld(&t.bg), x), inv)),
                )),
                pos(_mm256_sub_pd(
                    one,
                    pos(_mm256_mul_pd(_mm256_sub_pd(x, ld(&t.eg)), inv)),
                )),
            );
            let is0 = _mm256_round_pd::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(
                _mm256_mul_pd(c, inv),
            );
            let is1 = _mm256_add_pd(is0, one);
            let in_range = _mm256_and_pd(
                lt(_mm256_andnot_pd(sign, il), limit),
                lt(_mm256_andnot_pd(sign, is0), limit),
            );
            if _mm256_movemask_pd(_mm256_and_pd(in_range, active)) != am {
                return None;
            }
            let (y0, y1) = (_mm256_mul_pd(is0, size), _mm256_mul_pd(is1, size));
            let cs = _mm256_add_pd(c, size);
            let row0 = _mm256_and_pd(active, lt(y0, cs));
            let row1 = _mm256_and_pd(row0, lt(y1, cs));
            let ws = |y: __m256d| {
                _mm256_mul_pd(
                    pos(_mm256_sub_pd(
                        one,
                        pos(_mm256_mul_pd(_mm256_sub_pd(c, y), inv)),
                    )),
                    pos(_mm256_sub_pd(
                        one,
                        pos(_mm256_mul_pd(_mm256_sub_pd(y, c), inv)),
                    )),
                )
            };
            let (cov0, cov1) = (_mm256_mul_pd(wl, ws(y0)), _mm256_mul_pd(wl, ws(y1)));
            // `+ 0.0` where a cell is outside leaves a sum of non-negative terms.
            weight[h] = _mm256_add_pd(
                _mm256_add_pd(weight[h], _mm256_and_pd(row0, cov0)),
                _mm256_and_pd(row1, cov1),
            );
            let index = |v: __m256d| _mm256_cvttpd_epi32(_mm256_add_pd(v, half));
            let (rl, r0, r1) = (index(il), index(is0), index(is1));
            // A lane's four cells (grid 0 rows 0 and 1, grid 1 rows 0 and 1):
            // long-axis index [l0 l0 l1 l1], short-axis [r0 r1 r0 r1], coverage.
            let long = [_mm_unpacklo_epi32(rl, rl), _mm_unpackhi_epi32(rl, rl)];
            let short = [_mm_unpacklo_epi32(r0, r1), _mm_unpackhi_epi32(r0, r1)];
            let cover = interleave(cov0, cov1);
            let keep = SPREAD[_mm256_movemask_pd(row0) as usize]
                | SPREAD[_mm256_movemask_pd(row1) as usize] << 1;
            for q in 0..2 {
                // A lane without cells in this column stores too, all of it past
                // `len` (no branch: whether it has cells is data, not a pattern).
                let m = ((keep >> (4 * q)) & 0xF) as usize;
                let l = 2 * h + q;
                let t = &b.grids;
                let (rx, ry) = if t.long_axis[l] == 0 {
                    (long[q], short[q])
                } else {
                    (short[q], long[q])
                };
                let s = (2 * l) as i32;
                let e = _mm_castsi128_ps(_mm_loadl_epi64(
                    t.expected0[2 * l..2 * l + 2].as_ptr().cast(),
                ));
                let pi = _mm_loadu_si128(PACK_I32[m].as_ptr().cast());
                let pd = _mm256_loadu_si256(PACK_F64[m].as_ptr().cast());
                let pack = |v: __m128| _mm_permutevar_ps(v, pi);
                let packi = |v: __m128i| _mm_castps_si128(pack(_mm_castsi128_ps(v)));
                // j + 4 <= CAP: a quad buffers at most 4 2 MAX_COLUMNS 2 cells.
                let j = b.len.min(CAP - 4);
                _mm_storeu_si128(b.rx[j..j + 4].as_mut_ptr().cast(), packi(rx));
                _mm_storeu_si128(b.ry[j..j + 4].as_mut_ptr().cast(), packi(ry));
                _mm_storeu_si128(
                    b.slot[j..j + 4].as_mut_ptr().cast(),
                    packi(_mm_setr_epi32(s, s, s + 1, s + 1)),
                );
                _mm_storeu_ps(
                    b.expected0[j..j + 4].as_mut_ptr(),
                    pack(_mm_unpacklo_ps(e, e)),
                );
                _mm256_storeu_pd(
                    b.coverage[j..j + 4].as_mut_ptr(),
                    _mm256_castps_pd(_mm256_permutevar8x32_ps(_mm256_castpd_ps(cover[q]), pd)),
                );
                let (hg0, hg1) = (splat(t.hg0[l]), splat(t.hg1[l]));
                let (pmf, clamp, to_d) = (
                    _mm_set1_ps(t.pmf[l]),
                    _mm_set1_ps(t.clamp[l]),
                    _mm_set1_ps(t.to_d[l]),
                );
                _mm256_storeu_pd(b.hg0[j..j + 4].as_mut_ptr(), hg0);
                _mm256_storeu_pd(b.hg1[j..j + 4].as_mut_ptr(), hg1);
                _mm_storeu_ps(b.pmf[j..j + 4].as_mut_ptr(), pmf);
                _mm_storeu_ps(b.clamp[j..j + 4].as_mut_ptr(), clamp);
                _mm_storeu_ps(b.to_d[j..j + 4].as_mut_ptr(), to_d);
                let n = m.count_ones();
                b.len += n as usize;
                cells[l] += n;
            }
        }
        if !live[0] && !live[1] {
            break;
        }
    }
    _mm256_storeu_pd(b.weight.as_mut_ptr(), weight[0]);
    _mm256_storeu_pd(b.weight[4..].as_mut_ptr(), weight[1]);
    Some(cells)
}
