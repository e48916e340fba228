//! A test oracle for `zirr-kaplanyan16`, the published Zirr & Kaplanyan 2016 kernel:
//! an independent scalar `f64` implementation of the formulas of NVIDIA's example code
//! (`glints()`, Shadertoy ldVGRh and its isolated shading code; described in
//! `src/shading/glints/zirr_kaplanyan16.rs`), written from the formulas and calling
//! none of the library's kernel parts (its own hash, inverse error function, binomial,
//! footprint and cell loop). It is matched with the kernel sample by sample: per cell
//! the level, indices, multilevel ids, cone index, size factor, `N`, `p`, count and
//! `D`; per lane `D` and the cells visited.
//!
//! Tolerance: ids, cone indices and cells visited exactly. The kernel draws in `f32`,
//! as the example does, the oracle in `f64`, so the draws are matched within bounds
//! propagated from `f32` rounding ([`EPS`], about 17 ulps, on each step): `p` to its
//! `f32` rounding; the size factor `mls = 1 + variation erfinv(x)` to
//! `MLS_EPS (1 + variation |erfinv|)` (the `f32` error of the value) plus
//! `variation erfinv'(x) 2^-23` (the `f32` rounding of the argument, through the
//! slope), twice that over `1 - mls` where the example folds a negative `mls`
//! (`fract(mls) / (1 - mls)`); `N` as the size; the count to `COUNT_ABS` (the `f32`
//! error of the `log_0.9 p` fraction that mixes the two quantised binomials), the
//! normal quantile's bound (its argument's rounding through the slope, as the size's)
//! and the size's relative bound;
//! `D` as the count over the expected count; a lane's `D` as the coverage-weighted
//! sum of its cells' bounds. Two kinds of cell may leave these bounds, each counted
//! and bounded in number: a count one step away (`u` within `f32` rounding of a step
//! of the inverted CDF, `N` of an integer, or `N p` of the normal branch's 5; at most
//! one count apart, [`MAX_STEP_SHARE`] of the cells) and a fold crossing (`mls`
//! within its bound of an integer at or below 0, where `fract` jumps;
//! [`MAX_FOLD_SHARE`]); a lane with either has its bound widened by exactly those
//! cells' `D` differences. The smallest published effect tested below, the
//! search-area push, moves `p` by more than 1e-3 relative, far outside the bounds. A
//! planted fault (the push dropped, `ceil(N)` dropped, the multilevel ids dropped)
//! makes the oracle disagree with the kernel, which the last test checks, so a drift
//! of the kernel from the published formulas fails by name.

use glam::{Vec2, Vec3};
use quadraster::quad::{V2, V3};
use quadraster::shading::glints::zirr_kaplanyan16::published::{
    lane_cells, lane_visit, CellSample,
};
use quadraster::shading::glints::zirr_kaplanyan16::{BRUSHED_METAL, GLITTER, SAND, SNOW};
use quadraster::shading::glints::{GlintInput, GlintParams};

// ---------------------------------------------------------------------------------
// The oracle.

/// Faults the oracle can plant in itself, to show that the match would fail.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Fault {
    None,
    NoSearchPush,
    NoCeil,
    NoMultilevelId,
}

fn pcg4d(v: [u32; 4]) -> [u32; 4] {
    let mut v = v.map(|x| x.wrapping_mul(1664525).wrapping_add(1013904223));
    let round = |v: &mut [u32; 4]| {
        v[0] = v[0].wrapping_add(v[1].wrapping_mul(v[3]));
        v[1] = v[1].wrapping_add(v[2].wrapping_mul(v[0]));
        v[2] = v[2].wrapping_add(v[0].wrapping_mul(v[1]));
        v[3] = v[3].wrapping_add(v[1].wrapping_mul(v[2]));
    };
    round(&mut v);
    for x in v.iter_mut() {
        *x ^= *x >> 16;
    }
    round(&mut v);
    v
}

/// `[0, 1)` from the top 24 bits.
fn u01(h: u32) -> f64 {
    (h >> 8) as f64 / 16777216.0
}

// The kernel's hash domains (the integer-hash deviation: the example's three
// `fract(sin)` calls become three streams with the material seed).
const CELL: u32 = 0x2c9f1a03;
const SIZE: u32 = 0x7d41e655;
const COUNT: u32 = 0x51b309cf;

/// Giles's single-precision `erfinv` polynomial (the example's).
fn erfinv(x: f64) -> f64 {
    let w = -((1.0 - x) * (1.0 + x)).ln();
    let (c, w): (&[f64], f64) = if w < 5.0 {
        (
            &[
                2.81022636e-08,
                3.43273939e-07,
                -3.5233877e-06,
                -4.39150654e-06,
                0.00021858087,
                -0.00125372503,
                -0.00417768164,
                0.246640727,
                1.50140941,
            ],
            w - 2.5,
        )
    } else {
        (
            &[
                -0.000200214257,
                0.000100950558,
                0.00134934322,
                -0.00367342844,
                0.00573950773,
                -0.0076224613,
                0.00943887047,
                1.00167406,
                2.83297682,
            ],
            w.sqrt() - 3.0,
        )
    };
    c.iter().fold(0.0, |p, &k| p * w + k) * x
}

/// The count: normal above `N p = 5` (quantile `sqrt 2 erfinv(2u - 1)` over
/// `+-0.999999`, unrounded, clamped to `[0, N]`), else the two binomials at the powers of
/// 0.9 around `p` from one uniform (17 exact steps, then the geometric tail), mixed by
/// `fract(log_0.9 p)`.
///
/// Also the count's `f32` bound beyond [`COUNT_ABS`] and the size's: the normal
/// quantile's, from the rounding of its argument (twice `2^-24`) through the slope
/// of `erfinv` and [`MLS_EPS`] on its value.
fn count(u: f64, n: f64, p: f64, fault: Fault) -> (f64, f64) {
    if p * n > 5.0 {
        let sd = (n * p * (1.0 - p).max(0.0)).sqrt();
        let e = erfinv(-0.999999 + 2.0 * 0.999999 * u);
        let z = 2f64.sqrt() * e;
        let tol = 2f64.sqrt() * sd * (erfinv_slope(e) * 2f64.powi(-23) + MLS_EPS * e.abs());
        return ((n * p + z * sd).clamp(0.0, n), tol);
    }
    if p >= 1.0 {
        return (n, 0.0);
    }
    if p <= 1e-30 || n <= 0.0 {
        return (0.0, 0.0);
    }
    let (n, p) = if fault == Fault::NoCeil {
        (n, p)
    } else {
        (n.ceil(), p * n / n.ceil())
    };
    let e = p.ln() / 0.9f64.ln();
    let hi = 0.9f64.powf(e.floor());
    // Both inversions step together: the lower p's ends at its first crossing, the
    // higher p's ends the loop; at step 17 both take the tail's value if it is lower.
    let q = [hi * 0.9, hi];
    let mut pmf = q.map(|q| (n * (-q).ln_1p()).exp());
    let mut cdf = pmf;
    let mut k = [n, n];
    let mut i = 0.0;
    loop {
        if u < cdf[0] && k[0] == n {
            k[0] = k[0].min(i);
        }
        if u < cdf[1] {
            k[1] = i;
            break;
        }
        if i == 17.0 {
            let c = 1.0 / (1.0 - p.powf(n - i - 1.0));
            for j in 0..2 {
                let uu = (u - cdf[j]) / (1.0 - cdf[j]);
                k[j] = k[j].min(i + 1.0 + (1.0 - uu / c).ln() / p.ln());
            }
            break;
        }
        i += 1.0;
        for j in 0..2 {
            pmf[j] *= (n + 1.0 - i) / i * q[j] / (1.0 - q[j]);
            cdf[j] += pmf[j];
        }
    }
    let f = e - e.floor();
    (k[1] * (1.0 - f) + k[0] * f, 0.0)
}

/// `d erfinv(x) / dx = sqrt(pi) / 2 exp(erfinv(x)^2)` at `erfinv(x) = e`.
fn erfinv_slope(e: f64) -> f64 {
    std::f64::consts::PI.sqrt() / 2.0 * (e * e).exp()
}

#[derive(Clone, Copy, Debug)]
struct OCell {
    level: i32,
    ix: i64,
    iy: i64,
    id: [i32; 2],
    cone: [i32; 2],
    size: f64,
    trials: f64,
    p: f64,
    count: f64,
    d: f64,
    /// The `f32` bound of the size factor, and whether `mls` is within it of a
    /// fold's jump.
    size_tol: f64,
    /// The normal quantile's `f32` bound on the count (0 for the inversion).
    count_tol: f64,
    fold_edge: bool,
    /// The expected count `eN mls` and the ratio-to-`D` factor.
    expected: f64,
    to_d: f64,
    /// The cell's share of the lane's `D`: grid weight times coverage over the
    /// grid's coverage sum.
    share: f64,
}

/// The oracle's lane: `(D, cells)` and every cell.
fn oracle(
    m: &GlintParams,
    uv: Vec2,
    dx: Vec2,
    dy: Vec2,
    h: Vec3,
    ldh: f64,
    fault: Fault,
) -> (f64, u32, Vec<OCell>) {
    let r = m
        .anisotropic_roughness
        .unwrap_or([m.roughness, m.roughness])
        .map(|x| x as f64);
    let mr = m.micro_roughness as f64;
    let h = h.normalize();
    let (hx, hy, hz) = (h.x as f64, h.y as f64, h.z as f64);
    // pi alpha_m^2 D_g(h), pushed toward 1 by the search area, at most 1.
    let mut p = mr * mr / (r[0] * r[1])
        * (-((hx / hz / r[0]).powi(2) + (hy / hz / r[1]).powi(2))).exp()
        / hz.powi(4);
    if fault != Fault::NoSearchPush {
        let cone = m.search_cone as f64;
        let s = (cone * cone / (4.0 * ldh * hz)).clamp(0.0, 1.0);
        p = p * (1.0 - s) + s;
    }
    let p = p.min(1.0);
    // Grid compression from the meso widths.
    let meso = r.map(|g| (g * g - mr * mr).max(1e-12).sqrt());
    let c = [(meso[0] / meso[1]).min(1.0), (meso[1] / meso[0]).min(1.0)];
    let hg = [
        0.75 * hx / (hz + 1.0) * c[0] / (mr + m.search_cone as f64),
        0.75 * hy / (hz + 1.0) * c[1] / (mr + m.search_cone as f64),
    ];
    let (dx, dy) = ([dx.x as f64, dx.y as f64], [dy.x as f64, dy.y as f64]);
    let bx = [
        dx[0].abs().max(dy[0].abs()) * c[0],
        dx[1].abs().max(dy[1].abs()) * c[1],
    ];
    let long = if bx[0] > bx[1] { 0 } else { 1 };
    let short = 1 - long;
    // inverse(J) = [[dy.y, -dy.x], [-dx.y, dx.x]] / det; its columns are the pixel
    // steps of a unit step along u and v.
    let det = dx[0] * dy[1] - dx[1] * dy[0];
    let inv = [[dy[1] / det, -dx[1] / det], [-dy[0] / det, dx[0] / det]];
    let (pl, ps) = (inv[long], inv[short]);
    let k = if ps[0].abs() > ps[1].abs() { 0 } else { 1 };
    let skew = -pl[k] / ps[k] * c[short] / c[long];
    let uvpp_short = 1.0 / inv[short][0].abs().max(inv[short][1].abs());
    let iso = uvpp_short.max(bx[long] / 16.0);
    let frac = iso.log2();
    let lower = frac.floor();
    let t = [(uv.x as f64 + 100.0) * c[0], (uv.y as f64 + 100.0) * c[1]];
    let ml = |i: i64| -> i32 {
        let i = (if i < 0 { i + 1 } else { i }) as i32;
        if fault == Fault::NoMultilevelId || i == 0 {
            i
        } else {
            let mut i = i;
            while i % 2 == 0 {
                i /= 2;
            }
            i
        }
    };
    let mut cells = Vec::new();
    let mut total = 0.0;
    let mut visited = 0u32;
    for mip in [lower, lower + 1.0] {
        let wm = 1.0 - (mip - frac).abs();
        if wm <= 0.0 {
            continue;
        }
        let s = mip.exp2();
        let b = (t[long] - 0.5 * bx[long] + 0.5 * s).min(t[long]);
        let e = (t[long] + 0.5 * bx[long] - 0.5 * s).max(t[long]);
        let i0 = (b / s).floor();
        let (mut acc, mut wsum) = (0.0, 0.0);
        let grid_start = cells.len();
        for col in 0..18 {
            if col as f64 * s >= e + s - i0 * s || visited >= 150 {
                break;
            }
            let x = (i0 + col as f64) * s;
            let centre = t[short] + skew * (x - t[long]);
            let tent = |d: f64| (1.0 - (d / s).max(0.0)).max(0.0);
            let wl = tent(b - x) * tent(x - e);
            let j0 = (centre / s).floor();
            for row in 0..4 {
                let y = (j0 + row as f64) * s;
                if y >= centre + s || visited >= 150 {
                    break;
                }
                let w = wl * tent(centre - y) * tent(y - centre);
                let (ix, iy) = if long == 0 {
                    ((i0 + col as f64) as i64, (j0 + row as f64) as i64)
                } else {
                    ((j0 + row as f64) as i64, (i0 + col as f64) as i64)
                };
                let id = [ml(ix), ml(iy)];
                let hc = pcg4d([
                    id[0].wrapping_add(id[1].wrapping_mul(1549)) as u32,
                    m.seed,
                    CELL,
                    0,
                ]);
                let u2 = [u01(hc[0]), u01(hc[1])];
                let cone = [0, 1].map(|a| ((hg[a] + u2[a]).floor() + 533.0 * u2[a]) as i32);
                let vs = id[0]
                    .wrapping_add(id[1].wrapping_mul(763))
                    .wrapping_add(cone[0])
                    .wrapping_add(cone[1].wrapping_mul(577));
                let vu = u01(pcg4d([vs as u32, m.seed, SIZE, 0])[0]);
                let v = m.size_variation as f64;
                let e = erfinv(vu * 1.998 - 0.999);
                let ev = v * e;
                let mls = 1.0 + ev;
                // The argument's `f32` rounding (twice 2^-24) through the slope, and
                // the `f32` error of the value.
                let mls_tol = MLS_EPS * (1.0 + ev.abs()) + v * erfinv_slope(e) * 2f64.powi(-23);
                let mut size = mls;
                let mut size_tol = mls_tol;
                let mut fold_edge = mls.abs() <= mls_tol;
                if mls <= 0.0 {
                    let fr = mls - mls.floor();
                    size = fr / (1.0 - mls);
                    size_tol = 2.0 * mls_tol / (1.0 - mls);
                    fold_edge |= fr <= mls_tol || 1.0 - fr <= mls_tol;
                }
                let size = size.max(1e-12);
                let size_tol = size_tol + EPS * size;
                let e0 = m.density as f64 * s * s;
                let trials = (e0 * size).max(e0.min(1.0));
                let cu = u01(pcg4d([
                    cone[0].wrapping_add(cone[1].wrapping_mul(697)) as u32,
                    m.seed,
                    COUNT,
                    0,
                ])[0]);
                let (k, count_tol) = count(cu, trials, p, fault);
                let ratio = (k / (e0 * size)).min(m.dynamic_range as f64 * p);
                let d = ratio / (std::f64::consts::PI * mr * mr);
                acc += w * d;
                wsum += w;
                visited += 1;
                cells.push(OCell {
                    level: mip as i32,
                    ix,
                    iy,
                    id,
                    cone,
                    size,
                    trials,
                    p,
                    count: k,
                    d,
                    size_tol,
                    count_tol,
                    fold_edge,
                    expected: e0 * size,
                    to_d: 1.0 / (std::f64::consts::PI * mr * mr),
                    share: w,
                });
            }
        }
        if wsum > 0.0 {
            total += wm * acc / wsum;
        }
        for c in &mut cells[grid_start..] {
            c.share = if wsum > 0.0 { wm * c.share / wsum } else { 0.0 };
        }
    }
    (total, visited, cells)
}

// ---------------------------------------------------------------------------------
// The inputs: the statistics tests' footprints and random ones over the presets.

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32) / 16777216.0
    }
    fn range(&mut self, a: f32, b: f32) -> f32 {
        a + (b - a) * self.next()
    }
}

/// The statistics tests' material (`tests/library/glints_zk16.rs`): no size variation, no clamp.
fn test_material(density: f32, seed: u32) -> GlintParams {
    GlintParams {
        density,
        micro_roughness: 0.02,
        roughness: 0.5,
        anisotropic_roughness: None,
        search_cone: 0.01,
        size_variation: 0.0,
        dynamic_range: 1e9,
        seed,
    }
}

/// `(material, uv, duv_dx, duv_dy, h, dot(l, h))` samples.
fn samples() -> Vec<(GlintParams, Vec2, Vec2, Vec2, Vec3, f32)> {
    let mut v = Vec::new();
    let h0 = Vec3::new(0.2, -0.1, 1.0).normalize();
    for (density, w) in [(3.3e5f32, 0.013f32), (3.0e6, 0.021), (5e4, 0.0071)] {
        for i in 0..20 {
            let uv = Vec2::new(0.1 * i as f32 + 0.031, 0.1 * i as f32 - 2.717);
            v.push((
                test_material(density, i),
                uv,
                Vec2::new(w, 0.0),
                Vec2::new(0.0, w),
                h0,
                0.9,
            ));
        }
    }
    let mut r = Rng(0x5eed);
    let presets = [SNOW, SAND, GLITTER, BRUSHED_METAL];
    for i in 0..4000 {
        let m = GlintParams {
            seed: i,
            ..presets[i as usize % 4]
        };
        let minor = r.range(-14.0, -3.0).exp2();
        let aniso = r.range(0.0, 4.5).exp2();
        let a = r.range(0.0, std::f32::consts::PI);
        let (s, c) = a.sin_cos();
        let dx = Vec2::new(c, s) * minor * aniso;
        let dy = Vec2::new(-s, c) * minor;
        let uv = Vec2::new(r.range(-3.0, 7.0), r.range(-3.0, 7.0));
        let th = r.range(0.0, 1.2);
        let ph = r.range(0.0, std::f32::consts::TAU);
        let h = Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
        v.push((m, uv, dx, dy, h, r.range(0.05, 1.0)));
    }
    v
}

/// Relative `f32` bound of one step of the draws: about 17 ulps (`2^-24 = 6e-8`).
const EPS: f64 = 1e-6;
/// The `f32` error of the size's `variation erfinv(..)`, relative to `1 + |it|`.
const MLS_EPS: f64 = 2e-6;
/// The count's absolute `f32` bound: the error of the `log_0.9 p` mix fraction
/// (`log_0.9 p` up to about 660, its `f32` ulp 6e-5).
const COUNT_ABS: f64 = 1e-4;
/// At most this share of the cells may have a count one step away.
const MAX_STEP_SHARE: f64 = 5e-4;
/// At most this share of the cells may cross a fold of the size factor.
const MAX_FOLD_SHARE: f64 = 1e-4;

/// How a kernel cell's draw compares with the oracle's.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Judged {
    /// Every real number within its bound.
    Within,
    /// Size within its bound, the count at most one step away.
    Step,
    /// The size factor across a fold's jump.
    Fold,
    /// Outside every bound.
    Off,
}

/// The kernel cell `k` against the oracle's `o`, and the bound of its `D`.
fn judge(k: &CellSample, o: &OCell) -> (Judged, f64) {
    let p_ok = (k.p - o.p).abs() <= (6e-8 + 1e-12) * o.p;
    let size_ok = (k.size - o.size).abs() <= o.size_tol;
    let rel_size = o.size_tol / o.size;
    let trials_ok = (k.trials - o.trials).abs() <= o.trials * (rel_size + EPS);
    let count_tol = COUNT_ABS + o.count_tol + o.count * (rel_size + EPS);
    let d_tol = o.to_d * (count_tol + o.count * (rel_size + EPS)) / o.expected + EPS * o.d;
    let dc = (k.count - o.count).abs();
    let dd = (k.d - o.d).abs();
    let j = if !p_ok {
        Judged::Off
    } else if size_ok && trials_ok && dc <= count_tol && dd <= d_tol {
        Judged::Within
    } else if size_ok && trials_ok && dc <= 1.0 + count_tol {
        Judged::Step
    } else if !size_ok && o.fold_edge {
        Judged::Fold
    } else {
        Judged::Off
    };
    (
        j,
        if j == Judged::Within {
            d_tol
        } else {
            dd.max(d_tol)
        },
    )
}

/// The match of the kernel with the oracle over [`samples`].
#[derive(Default)]
struct Match {
    cells: usize,
    /// Lanes with a structural difference, an `Off` cell or `D` outside its bound.
    bad: usize,
    /// Lanes with a `Step` or `Fold` cell.
    widened: usize,
    steps: usize,
    folds: usize,
    first: String,
}

/// Matches the kernel against the oracle with `fault`.
fn mismatches(fault: Fault) -> Match {
    let mut r = Match::default();
    for (m, uv, dx, dy, h, ldh) in samples() {
        let input = GlintInput {
            uv: V2::splat(uv),
            duv_dx: V2::splat(dx),
            duv_dy: V2::splat(dy),
            h: V3::splat(h),
            l_dot_h: Some(quadraster::quad::F4::splat(ldh)),
        };
        let kc = lane_cells(&m, &input, None, 0);
        let (kd, kn, _) = lane_visit(&m, uv, dx, dy, h, Some(ldh), None, |_| {});
        let (od, on, oc) = oracle(&m, uv, dx, dy, h, ldh as f64, fault);
        r.cells += oc.len();
        let mut why = None;
        if kn != on || kc.len() != oc.len() {
            why = Some(format!("cells {kn} vs {on}"));
        }
        // The lane's bound: its cells' `D` bounds by their shares, and the `f32`
        // rounding of the lane's `D`.
        let mut lane_tol = 2f64.powi(-23) * od.abs() + 1e-30;
        let mut widened = false;
        for (k, o) in kc.iter().zip(&oc) {
            if why.is_some() {
                break;
            }
            if (k.level, k.ix, k.iy, k.id, k.cone) != (o.level, o.ix, o.iy, o.id, o.cone) {
                why = Some(format!("cell {k:?} vs {o:?}"));
                break;
            }
            let (j, d_tol) = judge(k, o);
            lane_tol += o.share * d_tol;
            match j {
                Judged::Within => {}
                Judged::Step => {
                    r.steps += 1;
                    widened = true;
                }
                Judged::Fold => {
                    r.folds += 1;
                    widened = true;
                }
                Judged::Off => {
                    why = Some(format!(
                        "cell draw: size {} / {} (bound {:e}), N {} / {}, p {} / {}, count {} / {}, D {} / {}",
                        k.size, o.size, o.size_tol, k.trials, o.trials, k.p, o.p, k.count, o.count, k.d, o.d
                    ));
                }
            }
        }
        if why.is_none() && (kd as f64 - od as f32 as f64).abs() > lane_tol {
            why = Some(format!("lane D {kd} vs {od} (bound {lane_tol:e})"));
        }
        r.widened += widened as usize;
        if let Some(w) = why {
            if r.bad == 0 {
                r.first = format!("{w} (material seed {}, uv {uv}, {dx} {dy}, h {h})", m.seed);
            }
            r.bad += 1;
        }
    }
    r
}

#[test]
fn kernel_matches_the_oracle_sample_by_sample() {
    let r = mismatches(Fault::None);
    let cells = r.cells as f64;
    eprintln!(
        "oracle: {} lanes, {} cells, {} mismatches, {} lanes widened by {} count steps \
         ({:.5}% of cells) and {} fold crossings ({:.5}%) {}",
        samples().len(),
        r.cells,
        r.bad,
        r.widened,
        r.steps,
        100.0 * r.steps as f64 / cells,
        r.folds,
        100.0 * r.folds as f64 / cells,
        r.first
    );
    assert!(r.cells > 50_000, "only {} cells compared", r.cells);
    assert_eq!(r.bad, 0, "first: {}", r.first);
    assert!(
        r.steps as f64 <= MAX_STEP_SHARE * cells,
        "{} count steps",
        r.steps
    );
    assert!(
        r.folds as f64 <= MAX_FOLD_SHARE * cells,
        "{} fold crossings",
        r.folds
    );
}

/// The match is sensitive: each planted fault, a published formula left out of the
/// oracle, makes samples disagree (so the same fault in the kernel would fail the
/// test above): lanes outside the bounds, or more count steps than the bound allows.
#[test]
fn planted_faults_are_caught() {
    for fault in [Fault::NoSearchPush, Fault::NoCeil, Fault::NoMultilevelId] {
        let r = mismatches(fault);
        eprintln!(
            "planted {fault:?}: {} mismatching lanes, {} count steps; first: {}",
            r.bad, r.steps, r.first
        );
        assert!(
            r.bad > 100 || r.steps as f64 > 10.0 * MAX_STEP_SHARE * r.cells as f64,
            "{fault:?}: only {} mismatches, {} steps",
            r.bad,
            r.steps
        );
    }
}
