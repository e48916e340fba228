//! An independent `f64` oracle for `deliot-belcour23` (the authors' kernel), written
//! from the published formulas (Deliot & Belcour 2023; the authors' `Glints2023.hlsl`
//! as its ports show it) without calling any part of the library's kernel: the
//! footprint ellipse from the explicit inverse of the Jacobian, the level, ratio and
//! angle bins in the shader's own arithmetic (truncation, `frac`, half-grid bins), the
//! tetrahedron by the shader's elimination, the skewed grid by its step function, the
//! count law with `pow`. What it shares with the kernel is the agreed deviation from
//! the shader: the integer hash (PCG, Jarzynski & Olano 2020) keyed by each grid's
//! (level, ratio octave, angle bin), reimplemented here, and a standard normal quantile
//! (Acklam's, here). Matched sample by sample; a planted fault (the fixed `pi / 16`
//! angle resolution of `deliot-belcour23-stable`) must fail.

use quadraster::quad::{F4, V2, V3};
use quadraster::shading::glints::deliot_belcour23::DeliotBelcour23;
use quadraster::shading::glints::zirr_kaplanyan16::preset;
use quadraster::shading::glints::{GlintInput, GlintNdf, GlintParams};
use std::f64::consts::PI;

// ---- the agreed randomness, reimplemented ----

fn pcg4d(v: [u32; 4]) -> [u32; 4] {
    let mut v = v.map(|x| x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223));
    for round in 0..2 {
        if round == 1 {
            v = v.map(|x| x ^ (x >> 16));
        }
        v[0] = v[0].wrapping_add(v[1].wrapping_mul(v[3]));
        v[1] = v[1].wrapping_add(v[2].wrapping_mul(v[0]));
        v[2] = v[2].wrapping_add(v[0].wrapping_mul(v[1]));
        v[3] = v[3].wrapping_add(v[1].wrapping_mul(v[2]));
    }
    v
}

/// `[0, 1)` and `(0, 1)` from the top 24 bits.
fn u01(h: u32) -> f64 {
    (h >> 8) as f64 / 16_777_216.0
}
fn u01_open(h: u32) -> f64 {
    ((h >> 8) as f64 + 0.5) / 16_777_216.0
}

/// Acklam's inverse normal CDF (relative error below 1.2e-9).
fn inv_normal(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383_577_518_672_69e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

// ---- the published formulas ----

/// Faults the oracle can plant, to show that a drift from the formulas fails.
#[derive(Clone, Copy, PartialEq)]
enum Fault {
    None,
    /// A fixed `pi / 16` angle resolution whatever the anisotropy.
    FixedAngleResolution,
    /// `N` over the triangle lattice cell (`sqrt(3)/2` of the grid cell).
    LatticeCellArea,
}

const SCALE: f64 = 1.5; // the authors' screen-space scale
const DENSITY_RANDOMIZATION: f64 = 2.0;

fn lerp(a: f64, b: f64, t: f64) -> f64 {
    a + (b - a) * t
}
fn remap01(s: f64, a: f64, b: f64) -> f64 {
    (s - a) / (b - a)
}

/// The shader's tetrahedron choice in (angle lerp, ratio lerp, level lerp).
fn tetra(centre: bool, t: f64, r: f64, l: f64) -> [[f64; 3]; 4] {
    if centre {
        let (a, b, c, d, e, f) = (
            [0., 1., 0.],
            [0., 0., 0.],
            [1., 1., 0.],
            [0., 1., 1.],
            [0., 0., 1.],
            [1., 1., 1.],
        );
        if l > 1.0 - r {
            if remap01(l, 1.0 - r, 1.0) > t {
                [a, e, d, f]
            } else {
                [f, e, c, a]
            }
        } else {
            [b, a, c, e]
        }
    } else {
        let (a, b, c, d, e) = (
            [0., 1., 0.],
            [0., 0., 0.],
            [0.5, 1., 0.],
            [1., 0., 0.],
            [1., 1., 0.],
        );
        let (f, g, h, i, j) = (
            [0., 1., 1.],
            [0., 0., 1.],
            [0.5, 1., 1.],
            [1., 0., 1.],
            [1., 1., 1.],
        );
        if t < 0.5 && t * 2.0 < r {
            if l > 1.0 - r {
                if remap01(l, 1.0 - r, 1.0) > remap01(t * 2.0, 0.0, r) {
                    [a, f, h, g]
                } else {
                    [c, a, h, g]
                }
            } else {
                [b, a, c, g]
            }
        } else if 1.0 - (t - 0.5) * 2.0 > r {
            if l < 1.0 - r {
                if remap01(l, 0.0, 1.0 - r)
                    > remap01(t, 0.5 - (1.0 - r) * 0.5, 0.5 + (1.0 - r) * 0.5)
                {
                    [b, g, i, c]
                } else {
                    [d, b, c, i]
                }
            } else {
                [c, g, h, i]
            }
        } else if l > 1.0 - r {
            if remap01(l, 1.0 - r, 1.0) > remap01((t - 0.5) * 2.0, 1.0 - r, 1.0) {
                [c, j, h, i]
            } else {
                [e, i, c, j]
            }
        } else {
            [d, e, c, i]
        }
    }
}

/// Barycentric weights by the shader's successive elimination.
fn tetra_weights(p: [f64; 3], v: [[f64; 3]; 4]) -> [f64; 4] {
    let sub = |x: [f64; 3], y: [f64; 3]| [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
    let (c11, c21, c31, c41) = (
        sub(v[0], v[3]),
        sub(v[1], v[3]),
        sub(v[2], v[3]),
        sub(v[3], p),
    );
    let m1 = [c31[1] / c31[0], c31[2] / c31[0]];
    let e = |c: [f64; 3]| [c[1] - c[0] * m1[0], c[2] - c[0] * m1[1]];
    let (c12, c22, c32) = (e(c11), e(c21), e(c41));
    let m2 = c22[1] / c22[0];
    let x = (c32[0] * m2 - c32[1]) / (c12[1] - c12[0] * m2);
    let y = -(c32[0] + c12[0] * x) / c22[0];
    let z = -(c41[0] + c21[0] * y + c11[0] * x) / c31[0];
    [x, y, z, 1.0 - x - y - z]
}

fn beckmann(h: [f64; 3], ax: f64, ay: f64) -> f64 {
    if h[2] <= 0.0 {
        return 0.0;
    }
    let c2 = h[2] * h[2];
    let e = (h[0] * h[0] / (ax * ax) + h[1] * h[1] / (ay * ay)) / c2;
    (-e).exp() / (PI * ax * ay * c2 * c2)
}

/// The published NDF value for one lane.
fn oracle(
    params: &GlintParams,
    uv: [f64; 2],
    dx: [f64; 2],
    dy: [f64; 2],
    h: [f64; 3],
    fault: Fault,
) -> f64 {
    let [ax, ay] = params
        .anisotropic_roughness
        .unwrap_or([params.roughness, params.roughness])
        .map(|x| x as f64);
    let (target, max_ndf) = (beckmann(h, ax, ay), 1.0 / (PI * ax * ay));
    let r_mf = params.micro_roughness as f64; // the authors' _MicrofacetRoughness
    let log_density = (params.density as f64).ln();

    // Footprint ellipse: J has rows duv/dx, duv/dy; M = J^-1 J^-T.
    let det = dx[0] * dy[1] - dx[1] * dy[0];
    let inv = [[dy[1] / det, -dx[1] / det], [-dy[0] / det, dx[0] / det]];
    let m = |i: usize, j: usize| inv[i][0] * inv[j][0] + inv[i][1] * inv[j][1];
    let (a, b, c, d) = (m(0, 0), m(0, 1), m(1, 0), m(1, 1));
    let (tr, dt) = (a + d, a * d - b * c);
    let sq = (tr * tr / 3.99999 - dt).abs().sqrt();
    let (l1, l2) = (tr / 2.0 - sq, tr / 2.0 + sq);
    let a0 = [l1 - d, c];
    let (major, minor) = (1.0 / l1.sqrt(), 1.0 / l2.sqrt());
    let n0 = (a0[0] * a0[0] + a0[1] * a0[1]).sqrt();
    let v2 = [a0[0] / n0, a0[1] / n0];
    let ratio = major / minor;

    // Level: truncated, blended by frac.
    let lod = (minor * SCALE * 0.5).log2();
    let lod0 = lod.trunc();
    let lod_lerp = lod - lod.floor();
    // Ratio octave, linear blend.
    let ratio0 = 2f64.powf(ratio.log2().trunc()).max(1.0);
    let ratio1 = 2.0 * ratio0;
    let ratio_lerp = remap01(ratio, ratio0, ratio1).clamp(0.0, 1.0);
    // Angle of the major axis from v, binned by the ratio.
    let theta = (-v2[0]).atan2(v2[1]);
    let grid = if fault == Fault::FixedAngleResolution {
        PI / 8.0
    } else {
        (PI / 2.0) / ratio0.max(2.0)
    };
    let bin = (theta / grid).trunc() * grid + grid / 2.0;
    let bin0 = if theta < bin { bin - grid / 2.0 } else { bin };
    let (bin_h, bin1) = (bin0 + grid / 4.0, bin0 + grid / 2.0);
    let t_lerp = remap01(theta, bin0, bin1);
    let centre = ratio0 == 1.0;
    let thetas = [bin0, bin_h, bin1, 0.0];
    let tv = tetra(centre, t_lerp, ratio_lerp, lod_lerp);
    let t_bary = if centre { t_lerp * ratio_lerp } else { t_lerp };
    let wts = tetra_weights([t_bary, ratio_lerp, lod_lerp], tv);

    let hit = r_mf * target / max_ndf;
    let mut total = 0.0;
    for (k, v) in tv.iter().enumerate() {
        let mut slot = (v[0] * 2.0) as usize;
        if centre && v[1] == 0.0 {
            slot = 3;
        }
        let ratio = if v[1] == 0.0 { ratio0 } else { ratio1 };
        let level = lod0 + v[2];
        let angle = thetas[slot];
        // The agreed key: the angle as a bin of pi / (4 max(ratio, 2)), mod a half turn.
        let bins = if fault == Fault::FixedAngleResolution {
            16.0
        } else {
            4.0 * ratio.max(2.0)
        };
        let index = ((angle / (PI / bins)).round()).rem_euclid(bins);
        let angle = index * PI / bins;
        let seed = pcg4d([
            level as i32 as u32,
            ratio.log2() as i32 as u32,
            index as u32,
            params.seed,
        ]);
        let (s, co) = angle.sin_cos();
        let rot = [co * uv[0] + s * uv[1], co * uv[1] - s * uv[0]];
        let div = 2f64.powf(level);
        let g = [rot[0] / div, rot[1] / div / ratio];
        let mut area = ratio * div * div;
        if fault == Fault::LatticeCellArea {
            area *= 3f64.sqrt() / 2.0;
        }
        // Skewed grid.
        let sk = [g[0] - g[1] / 3f64.sqrt(), 2.0 * g[1] / 3f64.sqrt()];
        let base = [sk[0].floor(), sk[1].floor()];
        let fr = [sk[0] - base[0], sk[1] - base[1]];
        let fz = 1.0 - fr[0] - fr[1];
        let st = if -fz >= 0.0 { 1.0 } else { 0.0 };
        let s2 = 2.0 * st - 1.0;
        let cells = [
            [base[0] + st, base[1] + st],
            [base[0] + st, base[1] + 1.0 - st],
            [base[0] + 1.0 - st, base[1] + st],
        ];
        let bary = [-fz * s2, st - fr[1] * s2, st - fr[0] * s2];
        let mut grid_sum = 0.0;
        for (cell, b) in cells.iter().zip(bary) {
            let rnd = pcg4d([
                cell[0] as i64 as u32,
                cell[1] as i64 as u32,
                seed[0],
                seed[1],
            ]);
            let ld = (log_density + DENSITY_RANDOMIZATION * inv_normal(u01_open(rnd[0])))
                .clamp(0.0, 50.0);
            let n = (area * ld.exp()).max(1e-8);
            let nb = n * wts[k];
            let q = 1.0 - (1.0 - hit).abs().powf(nb);
            let mean = (nb - 1.0) * hit;
            let sd = ((nb - 1.0) * hit * (1.0 - hit)).sqrt();
            let width = 0.1 * (q * 10.0).clamp(0.0, 1.0) * ((1.0 - q) * 10.0).clamp(0.0, 1.0);
            let sl = [
                h[0].abs() / r_mf + u01(rnd[1]) * 64.0,
                h[1].abs() / r_mf + u01(rnd[2]) * 64.0,
            ];
            let (bx, by) = (sl[0].floor(), sl[1].floor());
            let lx = sl[0] - bx;
            let ly = sl[1] - by;
            // Corners 00, 01, 10, 11 (x then y).
            let corner = |ix: f64, iy: f64| -> f64 {
                let rr = pcg4d([ix as i32 as u32, iy as i32 as u32, rnd[3], seed[2]]);
                let ub = u01(rr[0]);
                let gate = if width > 1e-7 {
                    remap01(ub, q + width, q - width).clamp(0.0, 1.0)
                } else if ub < q {
                    1.0
                } else {
                    0.0
                };
                let gauss = inv_normal(u01_open(rr[1])) * sd + mean;
                // clamp(floor(.), 0, n): NaN (n < 1) becomes 0, as max then min do.
                let f = gauss.floor();
                let f = if f.is_nan() { 0.0 } else { f.max(0.0).min(nb) };
                gate * (1.0 + f)
            };
            let (v00, v01, v10, v11) = (
                corner(bx, by),
                corner(bx, by + 1.0),
                corner(bx + 1.0, by),
                corner(bx + 1.0, by + 1.0),
            );
            let v = lerp(lerp(v00, v10, lx), lerp(v01, v11, lx), ly);
            grid_sum += b * v / n;
        }
        total += grid_sum;
    }
    total / r_mf * max_ndf
}

// ---- inputs: the glint tests' materials, footprints and half vectors ----

struct Rng(u32);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
        let w = ((self.0 >> ((self.0 >> 28) + 4)) ^ self.0).wrapping_mul(277_803_737);
        ((w >> 22) ^ w) as f64 / 4_294_967_296.0
    }
}

fn materials() -> Vec<(&'static str, GlintParams)> {
    let mut v: Vec<(&str, GlintParams)> = ["snow", "sand", "glitter", "brushed-metal"]
        .iter()
        .map(|n| (*n, preset(n).unwrap()))
        .collect();
    // tests/library/glints_db23.rs's material.
    v.push((
        "test",
        GlintParams {
            density: 1e7,
            micro_roughness: 0.02,
            roughness: 0.3,
            anisotropic_roughness: None,
            search_cone: 0.05,
            size_variation: 1.0,
            dynamic_range: 1e4,
            seed: 7,
        },
    ));
    v
}

/// `(uv, dx, dy, h)` lanes: footprints of minor `2^-14 .. 2^-5`, anisotropy 1 to 24 at
/// any angle, half vectors within 0.5 rad of the normal.
/// `(uv, duv/dx, duv/dy, h)`.
type Lane = ([f32; 2], [f32; 2], [f32; 2], [f32; 3]);

fn lanes(r: &mut Rng, count: usize) -> Vec<Lane> {
    (0..count)
        .map(|i| {
            let minor = (-14.0 + 9.0 * r.next()).exp2() as f32;
            let aniso = if i % 4 == 0 {
                1.0
            } else {
                (1.0 + 23.0 * r.next()) as f32
            };
            let ang = (PI * r.next()) as f32;
            let (s, c) = ang.sin_cos();
            let dx = [minor * aniso * c, minor * aniso * s];
            let dy = [-minor * s, minor * c];
            let (th, ph) = (0.5 * r.next(), 2.0 * PI * r.next());
            let h = [
                (th.sin() * ph.cos()) as f32,
                (th.sin() * ph.sin()) as f32,
                th.cos() as f32,
            ];
            let uv = [(40.0 * r.next()) as f32, (40.0 * r.next()) as f32];
            (uv, dx, dy, h)
        })
        .collect()
}

/// Kernel and oracle on the same lanes: `(lanes, lanes with D > 0, mismatches, worst
/// relative difference among the matching above `1e-3 D(0)`)`. A mismatch differs by
/// more than `1e-4` of the larger value (plus `1e-7 D(0)`).
fn compare(fault: Fault) -> (usize, usize, usize, f64) {
    let mut r = Rng(0x0dd_b23);
    let (mut total, mut lit, mut bad, mut worst) = (0, 0, 0, 0.0f64);
    for (name, p) in materials() {
        let ls = lanes(&mut r, 2000);
        for c in ls.chunks(4) {
            let f = |g: &dyn Fn(usize) -> f32| F4(std::array::from_fn(g));
            let input = GlintInput {
                uv: V2::new(f(&|k| c[k].0[0]), f(&|k| c[k].0[1])),
                duv_dx: V2::new(f(&|k| c[k].1[0]), f(&|k| c[k].1[1])),
                duv_dy: V2::new(f(&|k| c[k].2[0]), f(&|k| c[k].2[1])),
                h: V3::new(f(&|k| c[k].3[0]), f(&|k| c[k].3[1]), f(&|k| c[k].3[2])),
                l_dot_h: None,
            };
            let out = DeliotBelcour23.evaluate(&p, &input);
            for (k, l) in c.iter().enumerate() {
                let to64 = |v: [f32; 2]| v.map(|x| x as f64);
                let h = l.3.map(|x| x as f64);
                let o = oracle(&p, to64(l.0), to64(l.1), to64(l.2), h, fault);
                let kv = out.d.0[k] as f64;
                let d0 = 1.0 / (PI * p.roughness as f64 * p.roughness as f64);
                total += 1;
                lit += (kv > 0.0) as usize;
                let diff = (kv - o).abs();
                if diff > 1e-4 * kv.max(o) + 1e-7 * d0 {
                    bad += 1;
                    if fault == Fault::None && bad <= 5 {
                        eprintln!("{name}: lane {l:?}: kernel {kv} oracle {o}");
                    }
                } else if kv.max(o) > 1e-3 * d0 {
                    worst = worst.max(diff / kv.max(o));
                }
            }
        }
    }
    (total, lit, bad, worst)
}

/// The kernel is the published formulas: all but a few lanes in a thousand (where an
/// `f32` count lands on the other side of a `floor` or a gate than the `f64` one)
/// agree to `1e-4`.
#[test]
fn kernel_matches_the_oracle() {
    let (total, lit, bad, worst) = compare(Fault::None);
    eprintln!(
        "{total} lanes, {lit} with D > 0: {bad} differ by more than 1e-4, worst relative \
         difference of the others {worst:.2e}"
    );
    assert!(lit > total / 4, "too few lit lanes to test: {lit}");
    assert!(bad * 500 <= total, "{bad} of {total} lanes differ");
    assert!(worst < 1e-4, "{worst}");
}

/// A planted fault in the oracle (a fixed `pi / 16` angle resolution, or `N` over the
/// lattice cell's area) makes it disagree with the kernel on most lit lanes: the
/// comparison can fail.
#[test]
fn planted_faults_fail() {
    for fault in [Fault::FixedAngleResolution, Fault::LatticeCellArea] {
        let (total, lit, bad, _) = compare(fault);
        eprintln!("planted fault: {bad} of {total} lanes ({lit} lit) differ");
        assert!(
            bad * 3 > lit,
            "a planted fault went unnoticed: {bad} of {lit}"
        );
    }
}
