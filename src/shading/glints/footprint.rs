//! The pixel footprint in texture space and the grid cells a glint method visits.
//!
//! The footprint is the uv parallelogram spanned by `duv_dx` and `duv_dy` (the quad's
//! fine derivatives) around the lane's uv. Zirr & Kaplanyan 2016 (sec. 4.2; NVIDIA's
//! example code for the paper, `glints()`) replace it by a *sheared rectangle* along
//! one uv axis, which keeps the cells axis-aligned and stable while following a
//! diagonal footprint:
//!
//! * the long axis is the uv axis of the larger `max(|duv_dx|, |duv_dy|)` component
//!   (the example's `uvAACB`); the marching edge `e` is the derivative with the larger
//!   component along it (the example's `skewCorr` picks it through `inverse(J)`);
//! * the rectangle is `L = |e_long|` long, sheared with slope `k = e_short / e_long`
//!   (`|k| <= 1`; the example's "skew correction ... back to longer anisotropic pixel
//!   axis"), and `T = |det J| / L` thick along the short axis (the example's `uvPP` on
//!   the short axis, `1 / maxNrm(inverse(J) e_short)`): its area is the
//!   parallelogram's;
//! * the *isotropic extent* is the band's perpendicular thickness `T / sqrt(1 + k^2)`,
//!   raised to at least its length `L sqrt(1 + k^2)` over [`MAX_ANISOTROPY`]. The
//!   example takes `T` itself (`isoUVPP`), up to `sqrt(2)` larger for a rotated
//!   footprint (half a level coarser at 45 degrees); the perpendicular thickness is
//!   `sqrt|det J|`, the minor half-axis Deliot & Belcour 2023 size their grids by, for
//!   an isotropic footprint at every rotation;
//! * the fractional level is `level = log2(iso)` (the example's
//!   `log2` of its extent; a cell of level `l` is `2^l` uv units wide), so
//!   the finer grid's cells are between one half and one isotropic extent wide and the
//!   coarser's between one and two: the finer grid resolves the footprint;
//! * two grids are blended, `L0 = floor(level)` with weight `1 - |level - L0|` and
//!   `L0 + 1` with weight `1 - |level - (L0 + 1)|` (they sum to 1, and each is
//!   continuous in the footprint: at an integer level the vanishing grid has weight 0
//!   on both sides);
//! * per level, columns along the long axis (outer loop) and, per column, the rows the
//!   sheared band crosses there (inner loop); a cell's weight is
//!   `(column overlap / L) (row overlap / across)` with the band centred at the middle of
//!   the column's overlap, so the weights of a level sum to exactly 1 and are
//!   continuous in the footprint's centre, size and shape.
//!
//! The example weighs cells differently along the short axis: it interpolates the band's
//! centre line linearly between the two nearest cell rows (a band one cell thick, so at
//! the finer level up to 2x thinner than the footprint and its noise up to 2x too high);
//! here the band has the footprint's thickness, so the weights are box overlaps with
//! the sheared rectangle and the weighted count is that of the rectangle's area, as in
//! the binomial model. Along the long axis both are box overlaps.
//!
//! Cell budget: with `c = sqrt(1 + k^2)` in `[1, sqrt 2]`, the finer grid (cells over
//! `iso / 2`) sees at most `ceil(32 / c) + 1 <= 33` columns of `ceil(2 c) + 1 <= 4`
//! rows, the coarser `ceil(16 / c) + 1 <= 17` of `ceil(c) + 1 <= 3`: at most 183 cells
//! a lane at anisotropy 16 (an isotropic footprint sees at most 16 + 9); the hard cap
//! [`MAX_CELLS`] is a guard for float round-off that never binds by construction (the
//! example caps its loop at 150, the Shadertoy at 60).
//!
//! Guards: a non-finite derivative counts as zero; extents are at least `2^MIN_LEVEL`;
//! levels are clamped to `MIN_LEVEL..=MAX_LEVEL`; a non-finite uv or a footprint wider
//! than the coarsest grid gives no cells ([`Footprint::is_valid`] false), and the
//! caller falls back to the smooth NDF (which is what a huge footprint converges to).
//! Cell indices are computed in `f64` and saturate, so no loop depends on an unbounded
//! index range.
//!
//! Speed: baseline x86-64 has no `roundss`, so `f32::floor`/`f64::floor` are libm calls;
//! `floor_f32` and `floor_f64` give the same bits from a truncating
//! conversion (tested against libm over a million bit patterns and every edge), and
//! `2^L` is built from its exponent bits (`pow2_f64`, tested against `exp2` for every
//! level). Dividing by a cell size `2^L` is multiplying by `2^-L` (the same real
//! number, so the same rounding).

use glam::Vec2;

/// Largest footprint anisotropy the cells resolve (the talk's "maximum anisotropy 16x").
pub const MAX_ANISOTROPY: f32 = 16.0;
/// Most cells one lane visits, both levels together (183 is the most construction
/// allows).
pub const MAX_CELLS: usize = 192;
/// Finest grid level: cells `2^-24` uv units wide.
pub const MIN_LEVEL: i32 = -24;
/// Coarsest grid level: cells `2^24` uv units wide.
pub const MAX_LEVEL: i32 = 24;

/// A lane's footprint, reduced to what the cell loops need: a sheared rectangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    /// Centre of the footprint (the lane's uv).
    pub center: Vec2,
    /// 0 when u is the long axis, 1 when v is.
    pub long_axis: usize,
    /// Full length `L` along the long axis.
    pub length: f32,
    /// Short-axis offset per unit along the long axis (`|skew| <= 1`).
    pub skew: f32,
    /// Thickness of the band along the short uv axis, `iso sqrt(1 + skew^2)`.
    pub across: f32,
    /// The isotropic extent: the band's perpendicular thickness after the anisotropy
    /// cap.
    pub iso: f32,
    /// The fractional level `log2(iso)`, clamped to `MIN_LEVEL..=MAX_LEVEL`.
    pub level: f32,
    /// Whether there are cells to visit (finite uv, not wider than the coarsest grid).
    pub valid: bool,
}

/// One visited cell: its integer coordinates at its level and its weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell {
    /// Grid level: the cell is `2^level` uv units wide.
    pub level: i32,
    /// Integer cell coordinates at that level (`floor(uv / 2^level)`).
    pub ix: i64,
    /// Integer cell row at that level.
    pub iy: i64,
    /// Product of the level's blend weight and the cell's overlap weight.
    pub weight: f32,
}

/// `2^level` for an integer level, exactly as `(level as f64).exp2()` gives it (tested
/// over the whole normal range) but built from the exponent bits.
#[inline]
pub(crate) fn pow2_f64(level: i32) -> f64 {
    if (-1022..=1023).contains(&level) {
        f64::from_bits(((level + 1023) as u64) << 52)
    } else {
        (level as f64).exp2()
    }
}

/// `2^level` for an integer level, as `(level as f32).exp2()` (tested likewise).
#[inline]
pub(crate) fn pow2_f32(level: i32) -> f32 {
    if (-126..=127).contains(&level) {
        f32::from_bits(((level + 127) as u32) << 23)
    } else {
        (level as f32).exp2()
    }
}

/// `x.floor()`, bit for bit, without the libm call that baseline x86-64 (no SSE4.1
/// `roundss`) makes for it: below `2^23` in magnitude through a truncating conversion,
/// above it (and for NaN and infinities) `x` itself, which is then an integer. `floor`
/// keeps the sign of `x` (`-0.0` stays `-0.0`), hence the `copysign`.
#[inline]
pub(crate) fn floor_f32(x: f32) -> f32 {
    if x.abs() < 8_388_608.0 {
        let t = x as i32 as f32;
        (if t > x { t - 1.0 } else { t }).copysign(x)
    } else {
        x
    }
}

/// `x.floor()` for `f64`, bit for bit, as [`floor_f32`] (exact below `2^52`).
#[inline]
pub(crate) fn floor_f64(x: f64) -> f64 {
    if x.abs() < 4_503_599_627_370_496.0 {
        let t = x as i64 as f64;
        (if t > x { t - 1.0 } else { t }).copysign(x)
    } else {
        x
    }
}

fn finite_or_zero(v: Vec2) -> Vec2 {
    Vec2::new(
        if v.x.is_finite() { v.x } else { 0.0 },
        if v.y.is_finite() { v.y } else { 0.0 },
    )
}

impl Footprint {
    /// The footprint of a lane at `uv` with derivatives `duv_dx`, `duv_dy`.
    pub fn new(uv: Vec2, duv_dx: Vec2, duv_dy: Vec2) -> Footprint {
        let (dx, dy) = (finite_or_zero(duv_dx), finite_or_zero(duv_dy));
        let min_w = (MIN_LEVEL as f32).exp2();
        let aacb = dx.abs().max(dy.abs());
        let long_axis = if aacb.y > aacb.x { 1 } else { 0 };
        let (la, sa) = (long_axis, 1 - long_axis);
        // The marching edge: the derivative longer along the long axis.
        let e = if dy[la].abs() > dx[la].abs() { dy } else { dx };
        let length = e[la].abs();
        let skew = if length > 0.0 { e[sa] / e[la] } else { 0.0 };
        // |det J| / L in f64: the difference of products cancels for thin footprints.
        let det = (dx.x as f64 * dy.y as f64 - dx.y as f64 * dy.x as f64).abs();
        let thick = if length > 0.0 {
            (det / length as f64) as f32
        } else {
            0.0
        };
        let length = length.max(min_w);
        let skew = if skew.is_finite() { skew } else { 0.0 };
        // Along and across the band itself (the edge's length and the perpendicular
        // thickness), so that an isotropic footprint has the same extent, `sqrt|det J|`,
        // at every rotation (the example's `isoUVPP` is `thick`, up to sqrt(2) more).
        let slant = (1.0 + skew * skew).sqrt();
        let iso = (thick / slant)
            .max(length * slant / MAX_ANISOTROPY)
            .max(min_w);
        let raw_level = iso.log2();
        let level = raw_level.clamp(MIN_LEVEL as f32, MAX_LEVEL as f32);
        let valid = uv.is_finite()
            && raw_level.is_finite()
            && raw_level < MAX_LEVEL as f32
            && length.is_finite()
            && skew.is_finite();
        Footprint {
            center: uv,
            long_axis,
            length,
            skew,
            across: iso * slant,
            iso,
            level,
            valid,
        }
    }

    /// Whether there are cells to visit.
    pub fn is_valid(&self) -> bool {
        self.valid
    }

    /// The two blended grid levels with their weights `1 - |L - level|`.
    pub fn levels(&self) -> [(i32, f32); 2] {
        let l0 = floor_f32(self.level);
        let f = self.level - l0;
        let l0 = l0 as i32;
        [(l0, 1.0 - f), (l0 + 1, f)]
    }

    /// Visits every cell of both levels that the sheared rectangle overlaps (outer
    /// loop along the long axis, inner across), at most [`MAX_CELLS`] in all, skipping
    /// zero weights. Returns the number of cells visited.
    pub fn for_each_cell(&self, mut f: impl FnMut(Cell)) -> u32 {
        if !self.valid {
            return 0;
        }
        let mut visited = 0usize;
        let (la, sa) = (self.long_axis, 1 - self.long_axis);
        let c = [self.center.x as f64, self.center.y as f64];
        let (cl, cs) = (c[la], c[sa]);
        let (len, thick, skew) = (self.length as f64, self.across as f64, self.skew as f64);
        let (lo_l, hi_l) = (cl - 0.5 * len, cl + 0.5 * len);
        for (level, lw) in self.levels() {
            if lw <= 0.0 {
                continue;
            }
            let size = pow2_f64(level);
            // `x / 2^L` is `x * 2^-L` exactly (both round the same real number), and
            // a multiplication is several times cheaper than an f64 division.
            let inv_size = pow2_f64(-level);
            let first_l = floor_f64(lo_l * inv_size) as i64;
            let nl = (floor_f64(hi_l * inv_size) as i64 - first_l + 1).clamp(0, 34);
            for i in 0..nl {
                let il = first_l.saturating_add(i);
                let (c0, c1) = (il as f64 * size, (il as f64 + 1.0) * size);
                let (a, b) = (lo_l.max(c0), hi_l.min(c1));
                let wl = ((b - a).max(0.0) / len) as f32;
                if wl <= 0.0 {
                    continue;
                }
                // The band's centre across, at the middle of the column's overlap.
                let y = cs + skew * (0.5 * (a + b) - cl);
                let (lo_s, hi_s) = (y - 0.5 * thick, y + 0.5 * thick);
                let first_s = floor_f64(lo_s * inv_size) as i64;
                let ns = (floor_f64(hi_s * inv_size) as i64 - first_s + 1).clamp(0, 4);
                for j in 0..ns {
                    if visited >= MAX_CELLS {
                        return visited as u32;
                    }
                    let is = first_s.saturating_add(j);
                    let (r0, r1) = (is as f64 * size, (is as f64 + 1.0) * size);
                    let ws = ((hi_s.min(r1) - lo_s.max(r0)).max(0.0) / thick) as f32;
                    let weight = lw * wl * ws;
                    if weight <= 0.0 {
                        continue;
                    }
                    let (ix, iy) = if la == 0 { (il, is) } else { (is, il) };
                    visited += 1;
                    f(Cell {
                        level,
                        ix,
                        iy,
                        weight,
                    });
                }
            }
        }
        visited as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cells(fp: &Footprint) -> Vec<Cell> {
        let mut v = Vec::new();
        fp.for_each_cell(|c| v.push(c));
        v
    }

    #[test]
    fn powers_of_two_match_exp2() {
        for l in -1100..=1100 {
            assert_eq!(pow2_f64(l).to_bits(), (l as f64).exp2().to_bits(), "2^{l}");
            assert_eq!(pow2_f32(l).to_bits(), (l as f32).exp2().to_bits(), "2^{l}");
        }
    }

    /// The libm-free floors equal `floor` bit for bit: every edge (signed zeros,
    /// halves, the exactness thresholds, the `i32` range, NaN, infinities) and a
    /// million bit patterns spread over the whole range.
    #[test]
    fn floors_match_libm_bit_for_bit() {
        let mut xs: Vec<f32> = vec![0.0, -0.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
        for e in [
            0.5f32,
            1.0,
            8_388_607.5,
            8_388_608.0,
            16_777_216.0,
            2_147_483_648.0,
        ] {
            for v in [
                e,
                f32::from_bits(e.to_bits() + 1),
                f32::from_bits(e.to_bits() - 1),
            ] {
                xs.extend([v, -v]);
            }
        }
        let mut h = 0x1234_5678u32;
        for _ in 0..1_000_000 {
            h = super::super::random::pcg(h);
            xs.push(f32::from_bits(h));
            // Dense near the integers the kernels floor most.
            xs.push((h as i32 >> 8) as f32 * 1e-3);
        }
        for &x in &xs {
            assert_eq!(
                floor_f32(x).to_bits(),
                x.floor().to_bits(),
                "floor_f32({x:e})"
            );
            let y = x as f64 * 1.000_000_1;
            assert_eq!(
                floor_f64(y).to_bits(),
                y.floor().to_bits(),
                "floor_f64({y:e})"
            );
        }
        for y in [
            4_503_599_627_370_495.5f64,
            4_503_599_627_370_496.0,
            -0.5,
            -1e300,
        ] {
            assert_eq!(
                floor_f64(y).to_bits(),
                y.floor().to_bits(),
                "floor_f64({y:e})"
            );
        }
    }

    #[test]
    fn weights_sum_to_one() {
        for (dx, dy) in [
            (Vec2::new(0.01, 0.0), Vec2::new(0.0, 0.01)),
            (Vec2::new(0.03, 0.002), Vec2::new(-0.001, 0.004)),
            (Vec2::new(0.3, 0.0), Vec2::new(0.0, 0.001)),
            (Vec2::new(0.0, 0.7), Vec2::new(0.0001, 0.0)),
        ] {
            for k in 0..50 {
                let uv = Vec2::new(k as f32 * 0.137, 3.0 - k as f32 * 0.291);
                let fp = Footprint::new(uv, dx, dy);
                let cs = cells(&fp);
                let sum: f32 = cs.iter().map(|c| c.weight).sum();
                assert!((sum - 1.0).abs() < 1e-4, "sum {sum}");
                assert!(cs.len() <= 183, "{} cells", cs.len());
            }
        }
    }

    #[test]
    fn anisotropy_is_capped() {
        let fp = Footprint::new(Vec2::ZERO, Vec2::new(1.0, 0.0), Vec2::new(0.0, 1e-6));
        assert_eq!(fp.long_axis, 0);
        assert!((fp.iso - 1.0 / 16.0).abs() < 1e-7);
        assert!((fp.level - (-4.0)).abs() < 1e-6);
    }

    /// An isotropic footprint one `2^-5` wide: the finer grid's cells are one
    /// footprint wide (the example's `fracMip = log2(isoUVPP)`), not two.
    #[test]
    fn the_finer_grid_resolves_the_footprint() {
        let w = 2f32.powi(-5) * 1.0001;
        for (dx, dy) in [
            (Vec2::new(w, 0.0), Vec2::new(0.0, w)),
            // Rotated by 30 degrees: |det| = w^2, the long edge's u extent w cos 30.
            (
                Vec2::new(w * 0.866_025_4, w * 0.5),
                Vec2::new(-w * 0.5, w * 0.866_025_4),
            ),
        ] {
            let fp = Footprint::new(Vec2::splat(0.3), dx, dy);
            let det = (dx.x * dy.y - dx.y * dy.x).abs();
            assert!(
                (fp.across * fp.length - det).abs() < 1e-4 * det,
                "area kept"
            );
            // Isotropic at any rotation: the extent is sqrt(det), the footprint's width.
            assert!((fp.iso - det.sqrt()).abs() < 1e-4 * w, "{} vs {w}", fp.iso);
            assert_eq!(fp.levels()[0].0, -5);
        }
    }

    /// Random footprints of every shape, angle and anisotropy (to 64, past the cap):
    /// the cells stay within the bound the module docs derive, and their weights sum
    /// to 1.
    #[test]
    fn cells_stay_within_the_bound() {
        let mut h = 0x5eed_u32;
        let mut next = || {
            h = super::super::random::pcg(h);
            super::super::random::unit(h)
        };
        let mut most = 0;
        for _ in 0..20_000 {
            let w = (next() * 12.0 - 10.0).exp2();
            let (a, b) = (
                next() * std::f32::consts::TAU,
                next() * std::f32::consts::TAU,
            );
            let (r0, r1) = (w, w * (next() * 6.0).exp2());
            let dx = Vec2::new(a.cos(), a.sin()) * r0;
            let dy = Vec2::new(b.cos(), b.sin()) * r1;
            let fp = Footprint::new(Vec2::new(next() * 9.0, next() * 9.0 - 4.0), dx, dy);
            let cs = cells(&fp);
            let sum: f32 = cs.iter().map(|c| c.weight).sum();
            assert!((sum - 1.0).abs() < 1e-4, "sum {sum} for {dx} {dy}");
            most = most.max(cs.len());
        }
        assert!(most <= 183, "{most} cells");
        assert!(
            most > 60,
            "the test should reach anisotropic footprints: {most}"
        );
    }

    /// A thin footprint along the diagonal: every visited cell lies on the band along
    /// the diagonal (the sheared rectangle), none in the corners of its bounding box.
    #[test]
    fn skewed_footprints_follow_their_long_axis() {
        let (dx, dy) = (Vec2::new(0.1, 0.1), Vec2::new(-0.004, 0.004));
        let c = Vec2::new(0.5, 0.5);
        let fp = Footprint::new(c, dx, dy);
        assert!((fp.skew - 1.0).abs() < 1e-6);
        let cs = cells(&fp);
        let sum: f32 = cs.iter().map(|c| c.weight).sum();
        assert!((sum - 1.0).abs() < 1e-4, "sum {sum}");
        for cell in &cs {
            let s = (cell.level as f32).exp2();
            let centre = Vec2::new((cell.ix as f32 + 0.5) * s, (cell.iy as f32 + 0.5) * s) - c;
            // Distance from the diagonal, within a cell's half-diagonal plus the band.
            let off = (centre.y - centre.x).abs() / 2f32.sqrt();
            assert!(
                off <= s * 0.75 + fp.iso,
                "cell {cell:?} is {off} off the axis"
            );
        }
        // The bounding box's corner (0.55, 0.45) is far from the band: no cell there.
        assert!(cs.iter().all(|cell| {
            let s = (cell.level as f32).exp2();
            let (x, y) = (cell.ix as f32 * s, cell.iy as f32 * s);
            !(x > 0.53 && y < 0.47)
        }));
    }

    #[test]
    fn degenerate_footprints_are_bounded() {
        let nan = Vec2::splat(f32::NAN);
        for (uv, dx, dy) in [
            (Vec2::ZERO, Vec2::ZERO, Vec2::ZERO),
            (Vec2::new(0.3, 0.2), nan, nan),
            (Vec2::new(1e30, -1e30), Vec2::ZERO, Vec2::ZERO),
            (Vec2::ZERO, Vec2::splat(f32::INFINITY), Vec2::ZERO),
            (Vec2::ZERO, Vec2::splat(1e30), Vec2::splat(1e30)),
        ] {
            let fp = Footprint::new(uv, dx, dy);
            let cs = cells(&fp);
            assert!(cs.len() <= MAX_CELLS);
            assert!(cs.iter().all(|c| c.weight.is_finite()));
            assert!(fp.level.is_finite());
        }
        let fp = Footprint::new(nan, Vec2::ZERO, Vec2::ZERO);
        assert!(!fp.is_valid());
        assert_eq!(fp.for_each_cell(|_| {}), 0);
        let fp = Footprint::new(Vec2::ZERO, Vec2::splat(1e30), Vec2::splat(1e30));
        assert!(!fp.is_valid());
    }

    #[test]
    fn level_blend_is_continuous() {
        // Just below and above an integer level the vanishing grid weighs ~0.
        let below = Footprint::new(Vec2::ZERO, Vec2::new(0.249_99, 0.0), Vec2::ZERO).levels();
        let above = Footprint::new(Vec2::ZERO, Vec2::new(0.250_01, 0.0), Vec2::ZERO).levels();
        assert_eq!(below[1].0, above[0].0);
        assert!(below[0].1 < 1e-3 && above[1].1 < 1e-3);
        assert!((below[1].1 - above[0].1).abs() < 1e-3);
    }
}
