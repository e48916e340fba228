//! The published kernel's quad evaluation, batching the cell draws of `super::draws`
//! across the quad's cells.
//!
//! A quad is evaluated in three phases: each lane's cells are enumerated in the
//! example's order (scalar: the grid walk, the multilevel ids, the three `pcg4d`
//! hashes and the cone index) into a fixed buffer; the draws (size `erfinv`, trial
//! count, binomial count, `D`) run across the buffered cells of all four lanes,
//! [`Real::LANES`] at a time (four with AVX2); the `D`s are then summed per lane and
//! grid in the walk's order. The binomial's inversion loop runs until every lane of a
//! batch has its count (a mask of the lanes still drawing), at most
//! [`EXACT_STEPS`]` + 1` steps; the normal and the inversion branch, and the
//! `erfinv`'s two polynomials, are computed where any lane needs them and selected.
//!
//! The scalar path ([`super::published::lane_visit`], which the tests, the oracle and
//! the inspector read) calls the same functions with one lane (`f64`), so both give
//! the same bits (the tests below check it over random lanes).

use std::marker::PhantomData;
use std::mem::MaybeUninit;

use super::draws::draw;
use super::published::{lane_plan, walk, CellUniforms, LanePlan, ZirrKaplanyan16, MAX_ITERATIONS};
use super::vmath::Real;
use crate::shading::glints::{GlintInput, GlintNdf, GlintOutput, GlintParams};
use crate::simd::{self, Kernel, SimdLevel};
use crate::wide::{LaneMask, F4};

/// Cells a quad visits at most: [`MAX_ITERATIONS`] a lane.
const CAP: usize = 4 * MAX_ITERATIONS as usize;

/// One column of the batch: `CAP` values, written up to the batch's length (then
/// padded to a whole number of [`Real::LANES`]) before any is read.
struct Column([MaybeUninit<f64>; CAP]);

impl Column {
    #[inline(always)]
    fn new() -> Column {
        Column([MaybeUninit::uninit(); CAP])
    }
    #[inline(always)]
    fn set(&mut self, j: usize, x: f64) {
        // j < CAP: a lane walks at most MAX_ITERATIONS cells (debug-asserted).
        if let Some(c) = self.0.get_mut(j) {
            c.write(x);
        }
    }
    /// The first `n` values (all written).
    #[inline(always)]
    fn init(&self, n: usize) -> &[f64] {
        debug_assert!(n <= CAP);
        // SAFETY: the first n are written (Batch::flush pads up to n first), and
        // MaybeUninit<f64> has f64's layout.
        unsafe { std::slice::from_raw_parts(self.0.as_ptr().cast::<f64>(), n.min(CAP)) }
    }
}

/// The buffered cells of a quad (structure of arrays) and the per-(lane, grid) sums.
struct Batch {
    var_u: Column,
    u: Column,
    expected0: Column,
    pmf: Column,
    clamp: Column,
    to_d: Column,
    coverage: Column,
    /// `2 lane + grid`.
    slot: [MaybeUninit<u8>; CAP],
    len: usize,
}

impl Batch {
    /// Runs the buffered draws, [`Real::LANES`] at a time, and returns each slot's sum
    /// of `coverage D`, added in the order the cells were walked.
    #[inline(always)]
    fn flush<R: Real>(&mut self, variation: f64) -> [f64; 8] {
        let n = self.len.min(CAP);
        let end = n.div_ceil(R::LANES) * R::LANES;
        // Pad the last batch with draws that take no branch of note (p = 0).
        for j in n..end {
            for c in [
                &mut self.var_u,
                &mut self.u,
                &mut self.expected0,
                &mut self.pmf,
                &mut self.clamp,
                &mut self.to_d,
            ] {
                c.set(j, 0.0);
            }
        }
        let (var_u, u, e0) = (
            self.var_u.init(end),
            self.u.init(end),
            self.expected0.init(end),
        );
        let (pmf, clamp, to_d) = (
            self.pmf.init(end),
            self.clamp.init(end),
            self.to_d.init(end),
        );
        let variation = R::splat(variation);
        let coverage = self.coverage.init(n);
        let mut reflection = [0.0f64; 8];
        let mut d = [0.0f64; 16];
        let mut i = 0;
        while i < end {
            let s = draw(
                R::load(var_u, i),
                R::load(u, i),
                R::load(e0, i),
                R::load(pmf, i),
                R::load(clamp, i),
                R::load(to_d, i),
                variation,
            );
            s.d.store(&mut d, 0);
            for k in 0..R::LANES.min(n - i) {
                // SAFETY: slots 0..n are written.
                let s = unsafe { self.slot[i + k].assume_init() } as usize & 7;
                reflection[s] += coverage[i + k] * d[k];
            }
            i += R::LANES;
        }
        reflection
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

impl<R: Real> Kernel for QuadJob<'_, R> {
    type Output = GlintOutput;
    #[inline(always)]
    fn run(self) -> GlintOutput {
        evaluate_quad_batched::<R>(self.params, self.input, self.smooth, self.lanes)
    }
}

/// The quad's `D`, cells and levels, at the process's SIMD level (four lanes a batch
/// at `Avx2` and above, one on the portable level: the same bits).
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
            QuadJob::<super::vmath::Pair<super::vmath::V4>> {
                params,
                input,
                smooth,
                lanes,
                lanes_type: PhantomData,
            },
        ),
        _ => QuadJob::<f64> {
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
fn evaluate_quad_batched<R: Real>(
    params: &GlintParams,
    input: &GlintInput,
    smooth: Option<F4>,
    lanes: LaneMask,
) -> GlintOutput {
    let mut out = GlintOutput::default();
    let mut b = Batch {
        var_u: Column::new(),
        u: Column::new(),
        expected0: Column::new(),
        pmf: Column::new(),
        clamp: Column::new(),
        to_d: Column::new(),
        coverage: Column::new(),
        slot: [MaybeUninit::uninit(); CAP],
        len: 0,
    };
    let variation = params.size_variation as f64;
    let mut weight = [0.0f64; 8];
    let mut grid_weight = [0.0f64; 8];
    let mut walked = [false; 4];
    #[allow(clippy::needless_range_loop)]
    for l in 0..4 {
        if !lanes.contains(l) {
            continue;
        }
        let plan: LanePlan = match lane_plan(
            params,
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
        let setup = plan.setup;
        let iter = walk::<R>(
            &plan,
            #[inline(always)]
            |g, gw, expected0, coverage, c: CellUniforms| {
                let j = b.len;
                let s = 2 * l + g;
                b.var_u.set(j, c.var_u);
                b.u.set(j, c.u);
                b.expected0.set(j, expected0);
                b.pmf.set(j, setup.pmf);
                b.clamp.set(j, plan.clamp);
                b.to_d.set(j, setup.to_d);
                b.coverage.set(j, coverage);
                if let Some(x) = b.slot.get_mut(j) {
                    x.write(s as u8);
                }
                b.len += 1;
                weight[s] += coverage;
                grid_weight[s] = gw;
            },
        );
        debug_assert!(iter <= MAX_ITERATIONS);
        out.cells[l] = iter;
        out.level.0[l] = plan.level;
        walked[l] = true;
    }
    let reflection = b.flush::<R>(variation);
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
    use super::super::draws::*;
    use super::*;
    use crate::quad::{V2, V3};
    use crate::shading::glints::zirr_kaplanyan16::published::lane_visit;
    use crate::shading::glints::zirr_kaplanyan16::{BRUSHED_METAL, GLITTER, SAND, SNOW};
    use glam::{Vec2, Vec3};

    struct Rng(u64);
    impl Rng {
        fn f(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, a: f64, b: f64) -> f64 {
            a + (b - a) * self.f()
        }
    }

    /// Draw inputs that reach every branch: the normal one, the inversion with and
    /// without its geometric tail, `p` at and above 1, `p` and `N` at 0, NaN and tiny.
    fn draw_inputs(r: &mut Rng) -> [f64; 7] {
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
        let u = if r.f() < 0.1 {
            0.999_999_9 + 1e-7 * r.f()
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
    }

    #[test]
    fn avx2_draws_equal_the_scalar_draws_bit_for_bit() {
        if !SimdLevel::Avx2.is_supported() {
            return;
        }
        let mut r = Rng(3);
        let mut tails = 0;
        for _ in 0..20_000 {
            let mut cols = [[0.0f64; 4]; 7];
            for l in 0..4 {
                let x = draw_inputs(&mut r);
                for (col, &v) in cols.iter_mut().zip(&x) {
                    col[l] = v;
                }
                tails += (x[3] * x[2] < 5.0 && x[1] > 0.999_999_9) as u32;
            }
            // The variation is per material: one for all lanes.
            let v = cols[6][0];
            let s = |c: usize| super::super::vmath::V4::load(&cols[c], 0);
            let w = draw(
                s(0),
                s(1),
                s(2),
                s(3),
                s(4),
                s(5),
                super::super::vmath::V4::splat(v),
            );
            let mut got = [[0.0f64; 4]; 5];
            for (k, x) in [w.size, w.expected, w.trials, w.count, w.d]
                .into_iter()
                .enumerate()
            {
                x.store(&mut got[k], 0);
            }
            for l in 0..4 {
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

    #[test]
    fn batched_quads_equal_the_scalar_lanes_on_every_level() {
        let mut r = Rng(17);
        let mut cells = 0u64;
        for params in [SAND, SNOW, GLITTER, BRUSHED_METAL] {
            for q in 0..400 {
                let (input, smooth) = quad(&mut r);
                let lanes = LaneMask(if q % 7 == 0 { 0b1011 } else { 0b1111 });
                for level in SimdLevel::supported() {
                    let out = evaluate_quad_at(level, &params, &input, smooth, lanes);
                    for l in 0..4 {
                        if !lanes.contains(l) {
                            continue;
                        }
                        let (d, n, lv) = lane_visit(
                            &params,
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
                            "{level:?}, quad {q}, lane {l}"
                        );
                        cells += n as u64;
                    }
                }
            }
        }
        // Enough cells that every batch size and flush boundary is crossed.
        assert!(cells > 50_000, "{cells} cells");
    }
}
