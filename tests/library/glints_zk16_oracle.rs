//! A test oracle for `zirr-kaplanyan16`, the published Zirr & Kaplanyan 2016 kernel:
//! an independent scalar `f64` implementation of the formulas of NVIDIA's example code
//! (`glints()`, Shadertoy ldVGRh and its isolated shading code; described in
//! `src/shading/glints/zirr_kaplanyan16.rs`), written from the formulas and calling
//! none of the library's kernel parts (its own hash, inverse error function, binomial,
//! footprint and cell loop). It is matched with the kernel sample by sample: per cell
//! the level, indices, multilevel ids, cone index, size factor, `N`, `p`, count and
//! `D`; per lane `D` and the cells visited.
//!
//! Tolerance: ids, cone indices and cell counts exactly; the real numbers to 1e-12
//! relative (both sides are `f64` and evaluate the same formulas; the bound leaves
//! room for a different association order, not for a different formula: the
//! smallest published effect tested below, the search-area push, moves `p` by more
//! than 1e-3 relative). A planted fault (the push dropped, `ceil(N)` dropped, the
//! multilevel ids dropped) makes the oracle disagree with the kernel, which the last
//! test checks, so a drift of the kernel from the published formulas fails by name.

use glam::{Vec2, Vec3};
use quadraster::quad::{V2, V3};
use quadraster::shading::glints::zirr_kaplanyan16::published::{lane_cells, lane_visit};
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
fn count(u: f64, n: f64, p: f64, fault: Fault) -> f64 {
    if p * n > 5.0 {
        let sd = (n * p * (1.0 - p).max(0.0)).sqrt();
        let z = 2f64.sqrt() * erfinv(-0.999999 + 2.0 * 0.999999 * u);
        return (n * p + z * sd).clamp(0.0, n);
    }
    if p >= 1.0 {
        return n;
    }
    if p <= 1e-30 || n <= 0.0 {
        return 0.0;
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
    k[1] * (1.0 - f) + k[0] * f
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
                let mut size = 1.0 + m.size_variation as f64 * erfinv(vu * 1.998 - 0.999);
                if size <= 0.0 {
                    size = (size - size.floor()) / (1.0 - size);
                }
                let size = size.max(1e-12);
                let e0 = m.density as f64 * s * s;
                let trials = (e0 * size).max(e0.min(1.0));
                let cu = u01(pcg4d([
                    cone[0].wrapping_add(cone[1].wrapping_mul(697)) as u32,
                    m.seed,
                    COUNT,
                    0,
                ])[0]);
                let k = count(cu, trials, p, fault);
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
                });
            }
        }
        if wsum > 0.0 {
            total += wm * acc / wsum;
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

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()) + 1e-300
}

/// Matches the kernel against the oracle with `fault`; the mismatching samples.
fn mismatches(fault: Fault) -> (usize, usize, String) {
    let (mut bad, mut cells_total) = (0, 0);
    let mut first = String::new();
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
        cells_total += oc.len();
        let mut why = None;
        if kn != on || kc.len() != oc.len() {
            why = Some(format!("cells {kn} vs {on}"));
        }
        for (k, o) in kc.iter().zip(&oc) {
            if why.is_some() {
                break;
            }
            if (k.level, k.ix, k.iy, k.id, k.cone) != (o.level, o.ix, o.iy, o.id, o.cone) {
                why = Some(format!("cell {k:?} vs {o:?}"));
            } else if !(close(k.size, o.size)
                && close(k.trials, o.trials)
                && close(k.p, o.p)
                && close(k.count, o.count)
                && close(k.d, o.d))
            {
                why = Some(format!(
                    "cell draw: size {} / {}, N {} / {}, p {} / {}, count {} / {}, D {} / {}",
                    k.size, o.size, k.trials, o.trials, k.p, o.p, k.count, o.count, k.d, o.d
                ));
            }
        }
        if why.is_none() && !close(kd as f64, od as f32 as f64) {
            why = Some(format!("lane D {kd} vs {od}"));
        }
        if let Some(w) = why {
            if bad == 0 {
                first = format!("{w} (material seed {}, uv {uv}, {dx} {dy}, h {h})", m.seed);
            }
            bad += 1;
        }
    }
    (bad, cells_total, first)
}

#[test]
fn kernel_matches_the_oracle_sample_by_sample() {
    let (bad, cells, first) = mismatches(Fault::None);
    eprintln!(
        "oracle: {} lanes, {cells} cells, {bad} mismatches {first}",
        samples().len()
    );
    assert!(cells > 50_000, "only {cells} cells compared");
    assert_eq!(bad, 0, "first: {first}");
}

/// The match is sensitive: each planted fault, a published formula left out of the
/// oracle, makes samples disagree (so the same fault in the kernel would fail the
/// test above).
#[test]
fn planted_faults_are_caught() {
    for fault in [Fault::NoSearchPush, Fault::NoCeil, Fault::NoMultilevelId] {
        let (bad, _, first) = mismatches(fault);
        eprintln!("planted {fault:?}: {bad} mismatching lanes; first: {first}");
        assert!(bad > 100, "{fault:?}: only {bad} mismatches");
    }
}
