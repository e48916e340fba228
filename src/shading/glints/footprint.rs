//! The pixel footprint in texture space and the grid cells a glint method visits.
//!
//! The footprint is the uv parallelogram spanned by `duv_dx` and `duv_dy` (the quad's
//! fine derivatives) around the lane's uv. As in Zirr & Kaplanyan 2016 (sec. 4.2) and
//! the seed talk's "stable texture-space power-of-two grids and anisotropic
//! filtering", it is replaced by its axis-aligned bounding box, which over-filters
//! diagonal footprints but keeps the cells axis-aligned and stable:
//!
//! * box full widths `W = |duv_dx| + |duv_dy|` per axis (component-wise);
//! * the long axis is the axis with the larger width; anisotropy is capped at
//!   [`MAX_ANISOTROPY`]: the short width is raised to at least `W_long / 16`; that
//!   raised short width is the *isotropic extent* `iso`;
//! * the fractional level is `level = log2(iso) + 1` (cell units: a cell of level `L`
//!   is `2^L` uv units wide), so the finer grid's cells are between one and two
//!   isotropic extents wide;
//! * two grids are blended, `L0 = floor(level)` with weight `1 - |level - L0|` and
//!   `L0 + 1` with weight `1 - |level - (L0 + 1)|` (they sum to 1, and each is
//!   continuous in the footprint: at an integer level the vanishing grid has weight 0
//!   on both sides);
//! * every cell that overlaps the box is visited, outer loop along the long axis and
//!   inner loop across it, with the weight `overlap area / box area`: the product of
//!   two 1D overlaps, each a trapezoid ("tent") in the cell's position, so weights are
//!   continuous in the footprint's centre and size and sum to exactly 1.
//!
//! Cell budget: the finer grid sees at most `16 + 1` cells along and `1 + 1` across,
//! the coarser `8 + 1` along and `2` across, so at most 52 cells a lane; the hard cap
//! [`MAX_CELLS`] = 64 (the top of the talk's "8 to 64 cells to shade") is a guard for
//! float round-off that never binds by construction.
//!
//! Guards: a non-finite derivative counts as zero; widths are at least `2^MIN_LEVEL`;
//! levels are clamped to `MIN_LEVEL..=MAX_LEVEL`; a non-finite uv or a footprint wider
//! than the coarsest grid gives no cells ([`Footprint::is_valid`] false), and the
//! caller falls back to the smooth NDF (which is what a huge footprint converges to).
//! Cell indices are computed in `f64` and saturate, so no loop depends on an unbounded
//! index range.

use glam::Vec2;

/// Largest footprint anisotropy the cells resolve (the talk's "maximum anisotropy 16x").
pub const MAX_ANISOTROPY: f32 = 16.0;
/// Most cells one lane visits, both levels together (52 is the most construction allows).
pub const MAX_CELLS: usize = 64;
/// Finest grid level: cells `2^-24` uv units wide.
pub const MIN_LEVEL: i32 = -24;
/// Coarsest grid level: cells `2^24` uv units wide.
pub const MAX_LEVEL: i32 = 24;

/// A lane's footprint, reduced to what the cell loops need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    /// Centre of the footprint (the lane's uv).
    pub center: Vec2,
    /// Full widths of the (anisotropy-capped) axis-aligned box, per uv axis.
    pub width: Vec2,
    /// 0 when u is the long axis, 1 when v is.
    pub long_axis: usize,
    /// The isotropic extent: the short width after the anisotropy cap.
    pub iso: f32,
    /// The fractional level `log2(iso) + 1`, clamped to `MIN_LEVEL..=MAX_LEVEL`.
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
    pub iy: i64,
    /// Product of the level's blend weight and the cell's overlap weight.
    pub weight: f32,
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
        let box_w = (dx.abs() + dy.abs()).max(Vec2::splat(min_w));
        let long_axis = if box_w.y > box_w.x { 1 } else { 0 };
        let long = box_w[long_axis];
        let iso = box_w[1 - long_axis].max(long / MAX_ANISOTROPY);
        let mut width = box_w;
        width[1 - long_axis] = iso;
        let raw_level = iso.log2() + 1.0;
        let level = raw_level.clamp(MIN_LEVEL as f32, MAX_LEVEL as f32);
        let valid = uv.is_finite() && raw_level.is_finite() && raw_level < MAX_LEVEL as f32;
        Footprint {
            center: uv,
            width,
            long_axis,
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
        let l0 = self.level.floor();
        let f = self.level - l0;
        let l0 = l0 as i32;
        [(l0, 1.0 - f), (l0 + 1, f)]
    }

    /// Visits every cell of both levels that overlaps the box (outer loop along the
    /// long axis, inner across), at most [`MAX_CELLS`] in all, skipping zero weights.
    /// Returns the number of cells visited.
    pub fn for_each_cell(&self, mut f: impl FnMut(Cell)) -> u32 {
        if !self.valid {
            return 0;
        }
        let mut visited = 0usize;
        let (la, sa) = (self.long_axis, 1 - self.long_axis);
        for (level, lw) in self.levels() {
            if lw <= 0.0 {
                continue;
            }
            let size = (level as f64).exp2();
            let c = [self.center.x as f64, self.center.y as f64];
            let w = [self.width.x as f64, self.width.y as f64];
            let lo = |a: usize| c[a] - 0.5 * w[a];
            let hi = |a: usize| c[a] + 0.5 * w[a];
            // Cells overlapping [lo, hi] along an axis, and the 1D overlap weight.
            let first = |a: usize| (lo(a) / size).floor() as i64;
            let count = |a: usize| {
                let n = (hi(a) / size).floor() as i64 - first(a) + 1;
                n.clamp(0, MAX_CELLS as i64) as usize
            };
            let overlap = |a: usize, i: i64| {
                let (c0, c1) = (i as f64 * size, (i as f64 + 1.0) * size);
                ((hi(a).min(c1) - lo(a).max(c0)).max(0.0) / w[a]) as f32
            };
            let (fl, fs) = (first(la), first(sa));
            let (nl, ns) = (count(la), count(sa));
            for i in 0..nl {
                let il = fl.saturating_add(i as i64);
                let wl = overlap(la, il);
                for j in 0..ns {
                    if visited >= MAX_CELLS {
                        return visited as u32;
                    }
                    let is = fs.saturating_add(j as i64);
                    let weight = lw * wl * overlap(sa, is);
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
                assert!(cs.len() <= 52, "{} cells", cs.len());
            }
        }
    }

    #[test]
    fn anisotropy_is_capped() {
        let fp = Footprint::new(Vec2::ZERO, Vec2::new(1.0, 0.0), Vec2::new(0.0, 1e-6));
        assert_eq!(fp.long_axis, 0);
        assert!((fp.iso - 1.0 / 16.0).abs() < 1e-7);
        assert!((fp.level - (-3.0)).abs() < 1e-6);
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
        let below = Footprint::new(Vec2::ZERO, Vec2::splat(0.249_99), Vec2::ZERO).levels();
        let above = Footprint::new(Vec2::ZERO, Vec2::splat(0.250_01), Vec2::ZERO).levels();
        assert_eq!(below[1].0, above[0].0);
        assert!(below[0].1 < 1e-3 && above[1].1 < 1e-3);
        assert!((below[1].1 - above[0].1).abs() < 1e-3);
    }
}
