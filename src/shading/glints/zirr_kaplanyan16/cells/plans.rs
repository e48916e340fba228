//! The quad's lane plans four lanes at a time: one AVX2 register of four `f64`
//! lanes for the footprint, the half vector's part and the grids.
//!
//! A lane's plan (`published::lane_plan`, then `Grids::set_lane`) is a few dozen
//! scalar `f64` operations, selects and stores and two libm calls, done once a lane
//! for its cells, between the vector phases. The four lanes' operations are the
//! same, so they run side by side with the same
//! IEEE operations in the same order (no fused multiply-add; each `f64::min`/`max`
//! as the compare and NaN select that Rust lowers it to; `log2` and `exp` from the
//! same libm, lane by lane), so the same bits. A
//! lane whose plan is not a walk (a half vector not finite or at the horizon, a
//! footprint not valid) is left to the lane-by-lane path, which gives its result.

use std::arch::x86_64::*;
use std::f64::consts::PI;

use super::super::published::{MaterialPlan, UV_OFFSET};
use super::super::{MAX_EXPECTED, MIN_COS};
use super::columns::interleave;
use super::Grids;
use crate::shading::glints::footprint::{pow2_f64, MAX_LEVEL, MIN_LEVEL};
use crate::shading::glints::{GlintInput, GlintParams};
use crate::wide::{LaneMask, F4};

/// `f` of each lane, scalar (libm).
#[inline(always)]
unsafe fn lanewise(x: __m256d, f: fn(f64) -> f64) -> __m256d {
    let mut a = [0.0f64; 4];
    _mm256_storeu_pd(a.as_mut_ptr(), x);
    let a = a.map(f);
    _mm256_loadu_pd(a.as_ptr())
}

/// Slots `2 lane + grid` from the grids' lane vectors: `[g0 l0, g1 l0, g0 l1, g1 l1]`
/// and the same for lanes 2 and 3.
#[inline(always)]
unsafe fn by_slot(g0: __m256d, g1: __m256d, dst: &mut [f64; 8]) {
    let [lo, hi] = interleave(g0, g1);
    _mm256_storeu_pd(dst.as_mut_ptr(), lo);
    _mm256_storeu_pd(dst[4..].as_mut_ptr(), hi);
}

/// Plans the lanes of `lanes` whose plan is a walk, as `lane_plan` and
/// `Grids::set_lane` would one by one: sets their grids, their grids' blend weights
/// and `level`, and returns them (a bit per lane); the grids of the other lanes
/// are not walked.
///
/// # Safety
/// The CPU has AVX2.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn plan_quad(
    grids: &mut Grids,
    params: &GlintParams,
    material: &MaterialPlan,
    input: &GlintInput,
    smooth: Option<F4>,
    lanes: LaneMask,
    level: &mut [f32; 4],
    grid_weight: &mut [f64; 8],
) -> u8 {
    let splat = |x: f64| _mm256_set1_pd(x);
    let ps = |a: &F4| _mm_loadu_ps(a.0.as_ptr());
    let pd = |a: &F4| _mm256_cvtps_pd(ps(a));
    let (zero, one, half) = (_mm256_setzero_pd(), splat(1.0), splat(0.5));
    let sign = splat(-0.0);
    let abs = |x: __m256d| _mm256_andnot_pd(sign, x);
    let neg = |x: __m256d| _mm256_xor_pd(x, sign);
    let finite = |x: __m256d| _mm256_cmp_pd::<_CMP_LT_OQ>(abs(x), splat(f64::INFINITY));
    let lt = |a: __m256d, b: __m256d| _mm256_cmp_pd::<_CMP_LT_OQ>(a, b);
    let gt = |a: __m256d, b: __m256d| _mm256_cmp_pd::<_CMP_GT_OQ>(a, b);
    // m ? a : b
    let sel = |m: __m256d, a: __m256d, b: __m256d| _mm256_blendv_pd(b, a, m);
    // Rust's `x.max(y)` and `x.min(y)` as it lowers them: `y` where `y > x`
    // (`y < x`) or `x` is NaN, else `x`.
    let nan = |x: __m256d| _mm256_cmp_pd::<_CMP_UNORD_Q>(x, x);
    let max = |x: __m256d, y: __m256d| sel(nan(x), y, _mm256_max_pd(y, x));
    let min = |x: __m256d, y: __m256d| sel(nan(x), y, _mm256_min_pd(y, x));
    let (add, sub, mul, div) = (
        |a, b| _mm256_add_pd(a, b),
        |a, b| _mm256_sub_pd(a, b),
        |a, b| _mm256_mul_pd(a, b),
        |a, b| _mm256_div_pd(a, b),
    );

    // The footprint (`PublishedFootprint::new`): derivatives finite or 0.
    let fz = |x: __m256d| _mm256_and_pd(finite(x), x);
    let (dx0, dx1) = (fz(pd(&input.duv_dx.x)), fz(pd(&input.duv_dx.y)));
    let (dy0, dy1) = (fz(pd(&input.duv_dy.x)), fz(pd(&input.duv_dy.y)));
    let [an0, an1] = material.aniso;
    let aacb0 = mul(max(abs(dx0), abs(dy0)), splat(an0));
    let aacb1 = mul(max(abs(dx1), abs(dy1)), splat(an1));
    // u is the long axis where `aacb.x > aacb.y`.
    let u_long = gt(aacb0, aacb1);
    let det = abs(sub(mul(dx0, dy1), mul(dy0, dx1)));
    // The columns of inverse(J) times det: u's (dy.y, -dx.y), v's (-dy.x, dx.x).
    let (cu, cv) = ([dy1, neg(dx1)], [neg(dy0), dx0]);
    let cl = [sel(u_long, cu[0], cv[0]), sel(u_long, cu[1], cv[1])];
    let cs = [sel(u_long, cv[0], cu[0]), sel(u_long, cv[1], cu[1])];
    let pick0 = gt(abs(cs[0]), abs(cs[1]));
    let (clp, csp) = (sel(pick0, cl[0], cl[1]), sel(pick0, cs[0], cs[1]));
    let ratio = sel(u_long, splat(an1 / an0), splat(an0 / an1));
    let skew = mul(div(neg(clp), csp), ratio);
    let skew = _mm256_and_pd(finite(skew), skew);
    let long = max(abs(sel(u_long, dx0, dx1)), abs(sel(u_long, dy0, dy1)));
    let across = _mm256_and_pd(gt(long, zero), div(det, long));
    let aacb_l = sel(u_long, aacb0, aacb1);
    let iso = max(
        max(across, div(aacb_l, splat(16.0))),
        splat(pow2_f64(MIN_LEVEL)),
    );
    let raw = lanewise(iso, f64::log2);
    let (u, v) = (pd(&input.uv.x), pd(&input.uv.y));
    let tex = [
        mul(add(u, splat(UV_OFFSET)), splat(an0)),
        mul(add(v, splat(UV_OFFSET)), splat(an1)),
    ];
    let max_level = splat(MAX_LEVEL as f64);
    let valid = _mm256_and_pd(
        _mm256_and_pd(finite(u), finite(v)),
        _mm256_and_pd(finite(raw), lt(raw, max_level)),
    );
    let min_level = splat(MIN_LEVEL as f64);
    let lv = sel(lt(raw, min_level), min_level, raw);
    let lv = sel(gt(lv, max_level), max_level, lv);

    // The half vector (`lane_plan`): finite, above the horizon, then normalised in
    // `f32` as glam's `normalize` (`h * (1 / sqrt((x x + y y) + z z))`).
    let (hx, hy, hz) = (ps(&input.h.x), ps(&input.h.y), ps(&input.h.z));
    let inf32 = _mm_set1_ps(f32::INFINITY);
    let abs32 = |x: __m128| _mm_andnot_ps(_mm_set1_ps(-0.0), x);
    let h_ok = _mm_and_ps(
        _mm_and_ps(
            _mm_cmplt_ps(abs32(hx), inf32),
            _mm_cmplt_ps(abs32(hy), inf32),
        ),
        _mm_and_ps(
            _mm_cmplt_ps(abs32(hz), inf32),
            _mm_cmpgt_ps(hz, _mm_set1_ps(MIN_COS)),
        ),
    );
    let len2 = _mm_add_ps(
        _mm_add_ps(_mm_mul_ps(hx, hx), _mm_mul_ps(hy, hy)),
        _mm_mul_ps(hz, hz),
    );
    let r = _mm_div_ps(_mm_set1_ps(1.0), _mm_sqrt_ps(len2));
    let (hx, hy, hz) = (
        _mm256_cvtps_pd(_mm_mul_ps(hx, r)),
        _mm256_cvtps_pd(_mm_mul_ps(hy, r)),
        _mm256_cvtps_pd(_mm_mul_ps(hz, r)),
    );
    let planned = (_mm256_movemask_pd(valid) & _mm_movemask_ps(h_ok)) as u8 & lanes.0;
    if planned == 0 {
        return 0;
    }

    // The half vector's part (`LaneSetup::of_material`).
    let b = &material.biscale;
    let (rx, ry) = (b.alpha_g[0] as f64, b.alpha_g[1] as f64);
    let mr = b.alpha_m as f64;
    let pmf = match smooth {
        None => {
            let (sx, sy) = (div(div(hx, hz), splat(rx)), div(div(hy, hz), splat(ry)));
            let e = lanewise(neg(add(mul(sx, sx), mul(sy, sy))), f64::exp);
            let hz4 = mul(mul(mul(hz, hz), hz), hz);
            div(mul(splat(mr * mr / (rx * ry)), e), hz4)
        }
        Some(d) => {
            let d = pd(&d);
            _mm256_and_pd(
                _mm256_and_pd(finite(d), gt(d, zero)),
                mul(splat(PI * mr * mr), d),
            )
        }
    };
    let cone = params.search_cone.max(0.0) as f64;
    let ldh = input.l_dot_h.map_or(one, |x| pd(&x));
    let s = div(splat(cone * cone), mul(mul(splat(4.0), ldh), hz));
    let s_clamped = sel(lt(s, zero), zero, s);
    let s_clamped = sel(gt(s_clamped, one), one, s_clamped);
    let s = _mm256_and_pd(_mm256_cmp_pd::<_CMP_ORD_Q>(s, s), s_clamped);
    let pmf = min(add(pmf, mul(sub(one, pmf), s)), one);
    let a = mr + cone;
    let k = div(splat(0.75), add(hz, one));
    let hg0 = div(mul(mul(hx, k), splat(an0)), splat(a));
    let hg1 = div(mul(mul(hy, k), splat(an1)), splat(a));
    let clamp = mul(splat(params.dynamic_range.max(0.0) as f64), pmf);
    let to_d = 1.0 / (PI * mr * mr);
    let density = params.density.max(0.0) as f64;

    // The lane's constants and its grids (`Grids::set_lane`).
    let ul = _mm256_movemask_pd(u_long);
    for (l, la) in grids.long_axis.iter_mut().enumerate() {
        *la = if (ul >> l) & 1 == 1 { 0 } else { 1 };
    }
    _mm256_storeu_pd(grids.hg0.as_mut_ptr(), hg0);
    _mm256_storeu_pd(grids.hg1.as_mut_ptr(), hg1);
    _mm_storeu_ps(grids.pmf.as_mut_ptr(), _mm256_cvtpd_ps(pmf));
    _mm_storeu_ps(grids.clamp.as_mut_ptr(), _mm256_cvtpd_ps(clamp));
    _mm_storeu_ps(grids.to_d.as_mut_ptr(), _mm_set1_ps(to_d as f32));
    _mm_storeu_ps(level.as_mut_ptr(), _mm256_cvtpd_ps(lv));
    let tl = sel(u_long, tex[0], tex[1]);
    let ts = sel(u_long, tex[1], tex[0]);
    let (uvb, uve) = (sub(tl, mul(half, aacb_l)), add(tl, mul(half, aacb_l)));
    let lower = _mm256_round_pd::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(lv);
    let lane_on = _mm256_castsi256_pd(_mm256_cmpgt_epi64(
        _mm256_and_si256(
            _mm256_set1_epi64x(planned as i64),
            _mm256_setr_epi64x(1, 2, 4, 8),
        ),
        _mm256_setzero_si256(),
    ));
    let mut out = [[zero; 2]; 11];
    #[allow(clippy::needless_range_loop)]
    for g in 0..2 {
        let mip = add(lower, splat(g as f64));
        let gw = sub(one, abs(sub(mip, lv)));
        let walked = _mm256_and_pd(lane_on, gt(gw, zero));
        // 2^mip and 2^-mip from the exponent bits (mip is within -24..=25).
        let mi = _mm256_cvtepi32_epi64(_mm256_cvtpd_epi32(mip));
        let bias = _mm256_set1_epi64x(1023);
        let size = _mm256_castsi256_pd(_mm256_slli_epi64::<52>(_mm256_add_epi64(mi, bias)));
        let inv = _mm256_castsi256_pd(_mm256_slli_epi64::<52>(_mm256_sub_epi64(bias, mi)));
        let bg = min(add(uvb, mul(half, size)), tl);
        let eg = max(sub(uve, mul(half, size)), tl);
        let first = _mm256_round_pd::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(mul(bg, inv));
        let end = sub(add(eg, size), mul(first, size));
        let expected0 = min(
            mul(mul(splat(density), size), size),
            splat(MAX_EXPECTED as f64),
        );
        out[0][g] = size;
        out[1][g] = inv;
        out[2][g] = bg;
        out[3][g] = eg;
        out[4][g] = first;
        out[5][g] = sel(walked, end, splat(f64::NAN));
        out[6][g] = tl;
        out[7][g] = ts;
        out[8][g] = skew;
        out[9][g] = expected0;
        out[10][g] = _mm256_and_pd(walked, gw);
    }
    for (dst, v) in [
        &mut grids.size,
        &mut grids.inv,
        &mut grids.bg,
        &mut grids.eg,
        &mut grids.first,
        &mut grids.end,
        &mut grids.tl,
        &mut grids.ts,
        &mut grids.skew,
    ]
    .into_iter()
    .zip(out)
    {
        by_slot(v[0], v[1], dst);
    }
    let mut e = [0.0f64; 8];
    by_slot(out[9][0], out[9][1], &mut e);
    for (d, &x) in grids.expected0.iter_mut().zip(&e) {
        *d = x as f32;
    }
    by_slot(out[10][0], out[10][1], grid_weight);
    planned
}
