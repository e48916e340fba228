//! Pins the glint kernels' output bits, so that speed work on them cannot change a
//! single result.
//!
//! Both methods (Zirr & Kaplanyan 2016, Deliot & Belcour 2023) are evaluated over a
//! few thousand deterministic pseudo-random quads for every preset and two test
//! materials: uv near the origin and far from it, footprints from below the finest
//! grid (`2^-28`) to past the coarsest (`2^26`) with anisotropy up to 64 at any angle,
//! half vectors near the lobe's peak, anywhere on the hemisphere, grazing, below the
//! surface, unnormalised, and a few non-finite lanes. Quads are either coherent (the
//! lanes one pixel apart along the footprint's derivatives, as the rasterizer makes
//! them) or four unrelated lanes. Every output bit (`d`, `cells`, `level`) goes into an
//! FNV-1a hash per method and material, compared with the value recorded below; so do
//! the public building blocks (`binomial`, `cell_draw`, `Footprint::for_each_cell`).
//!
//! The recorded hashes were made from the kernels as they were before the speed work
//! (commit e55dfc0), ZK16's and the cells' re-recorded when its math changed (see
//! `METHOD_HASHES`). They depend on libm's `exp`/`log` (as the goldens do). To see the
//! values a build gives: `cargo test --release --test library glint_kernels_exact:: -- --nocapture`.
//! A mismatch means an output changed: that is only acceptable as a deliberate change
//! of the math, with new values recorded and the reason in the commit message.

use glam::{Vec2, Vec3};
use quadraster::quad::{V2, V3};
use quadraster::shading::glints::binomial::binomial;
use quadraster::shading::glints::deliot_belcour23::{DeliotBelcour23, DeliotBelcour23Stable};
use quadraster::shading::glints::footprint::Footprint;
use quadraster::shading::glints::random::{pcg, unit};
use quadraster::shading::glints::zirr_kaplanyan16::{
    cell_draw, Biscale, ZirrKaplanyan16, ZirrKaplanyan16Stable, BRUSHED_METAL, GLITTER, SAND, SNOW,
};
use quadraster::shading::glints::{GlintInput, GlintNdf, GlintParams};

/// Quads per method and material (4 lanes each).
const QUADS: u32 = 4000;

/// FNV-1a, 64 bits, over 32-bit words.
struct Fnv(u64);

impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn word(&mut self, w: u32) {
        for b in w.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn f(&mut self, x: f32) {
        self.word(x.to_bits());
    }
}

/// A deterministic stream of uniforms in `[0, 1)`.
struct Rng(u32);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(1);
        unit(pcg(self.0 ^ pcg(self.0.wrapping_mul(0x9e37_79b9))))
    }
    fn range(&mut self, a: f32, b: f32) -> f32 {
        a + (b - a) * self.next()
    }
}

/// The materials: the four presets, the unbiased test material of
/// `tests/library/glints_zk16.rs` (no size variation, no clamp) and an extreme one (no search
/// cone, micro roughness below the clamp, anisotropic, a huge density).
fn materials() -> Vec<(&'static str, GlintParams)> {
    let test = GlintParams {
        density: 1e7,
        micro_roughness: 0.02,
        roughness: 0.5,
        anisotropic_roughness: None,
        search_cone: 0.01,
        size_variation: 1.0,
        dynamic_range: 1e9,
        seed: 7,
    };
    let extreme = GlintParams {
        density: 3e12,
        micro_roughness: 1e-5,
        roughness: 0.9,
        anisotropic_roughness: Some([0.02, 0.9]),
        search_cone: 0.0,
        size_variation: 1000.0,
        dynamic_range: 5.0,
        seed: 0xdead_beef,
    };
    vec![
        ("snow", SNOW),
        ("sand", SAND),
        ("glitter", GLITTER),
        ("brushed-metal", BRUSHED_METAL),
        ("test", test),
        ("extreme", extreme),
    ]
}

/// A half vector: mostly near the lobe's peak (slopes up to twice the roughness),
/// else anywhere, grazing, below the surface, unnormalised or not finite.
fn half(r: &mut Rng, alpha: f32) -> Vec3 {
    let kind = r.next();
    let phi = r.range(0.0, std::f32::consts::TAU);
    let (s, c) = phi.sin_cos();
    if kind < 0.55 {
        let t = r.range(0.0, 2.0 * alpha);
        Vec3::new(t * c, t * s, 1.0).normalize()
    } else if kind < 0.75 {
        let z = r.next();
        let q = (1.0 - z * z).max(0.0).sqrt();
        Vec3::new(q * c, q * s, z)
    } else if kind < 0.88 {
        let z = 10f32.powf(r.range(-5.0, -1.0));
        let q = (1.0 - z * z).sqrt();
        Vec3::new(q * c, q * s, z)
    } else if kind < 0.93 {
        Vec3::new(c, s, -r.next())
    } else if kind < 0.99 {
        let t = r.range(0.0, 2.0 * alpha);
        Vec3::new(t * c, t * s, 1.0) * r.range(0.5, 2.0)
    } else {
        Vec3::new(f32::NAN, 0.0, 1.0)
    }
}

/// One quad's input.
fn quad(r: &mut Rng, alpha: f32) -> GlintInput {
    // Footprint: log2 of the minor width, anisotropy, angle.
    let minor = r.range(-28.0, 26.0).exp2();
    let aniso = r.range(0.0, 6.0).exp2();
    let angle = r.range(0.0, std::f32::consts::PI);
    let (s, c) = angle.sin_cos();
    let major = minor * aniso;
    let (dx, dy) = if r.next() < 0.5 {
        (
            Vec2::new(major * c, major * s),
            Vec2::new(-minor * s, minor * c),
        )
    } else {
        (
            Vec2::new(-minor * s, minor * c),
            Vec2::new(major * c, major * s),
        )
    };
    let far = r.next() < 0.2;
    let scale = if far { 1e5 } else { 10.0 };
    let uv = Vec2::new(r.range(-scale, scale), r.range(-scale, scale));
    let h0 = half(r, alpha);
    let mut lanes = [(uv, dx, dy, h0); 4];
    if r.next() < 0.7 {
        // Coherent: lanes one pixel apart, fine derivatives shared by rows and
        // columns, the half vector drifting slightly.
        for (i, l) in lanes.iter_mut().enumerate() {
            let (x, y) = ((i & 1) as f32, (i >> 1) as f32);
            l.0 = uv + x * dx + y * dy;
            let dh = Vec3::new(r.range(-1e-3, 1e-3), r.range(-1e-3, 1e-3), 0.0);
            l.3 = if h0.is_finite() && r.next() < 0.5 {
                (h0 + dh).normalize_or_zero()
            } else {
                h0
            };
        }
    } else {
        for l in lanes.iter_mut().skip(1) {
            let minor = r.range(-28.0, 26.0).exp2();
            let (s, c) = r.range(0.0, 6.3).sin_cos();
            l.0 = Vec2::new(r.range(-scale, scale), r.range(-scale, scale));
            l.1 = Vec2::new(minor * c, minor * s) * r.range(1.0, 16.0);
            l.2 = Vec2::new(-minor * s, minor * c);
            l.3 = half(r, alpha);
        }
    }
    if r.next() < 0.01 {
        lanes[3].1 = Vec2::new(f32::INFINITY, 0.0);
    }
    if r.next() < 0.01 {
        lanes[2].0 = Vec2::new(f32::NAN, 0.0);
    }
    GlintInput {
        uv: V2::from_lanes(lanes.map(|l| l.0)),
        duv_dx: V2::from_lanes(lanes.map(|l| l.1)),
        duv_dy: V2::from_lanes(lanes.map(|l| l.2)),
        h: V3::from_lanes(lanes.map(|l| l.3)),
        l_dot_h: None,
    }
}

/// Hash of one method over one material's quads, and how many lanes had `D > 0`.
fn method_hash(ndf: &dyn GlintNdf, params: &GlintParams, stream: u32) -> (u64, u32) {
    let mut r = Rng(stream.wrapping_mul(0x0100_0193));
    let mut h = Fnv::new();
    let mut lit = 0;
    let alpha = params.roughness;
    for _ in 0..QUADS {
        let input = quad(&mut r, alpha);
        let out = ndf.evaluate(params, &input);
        for i in 0..4 {
            h.f(out.d.0[i]);
            h.word(out.cells[i]);
            h.f(out.level.0[i]);
            lit += (out.d.0[i] > 0.0) as u32;
        }
    }
    (h.0, lit)
}

/// (method, material, hash): DB23's recorded from commit e55dfc0; ZK16's re-recorded
/// when its grid level became the example code's `log2(iso)`, its footprint a sheared
/// rectangle, its `p` quantised and its half-vector bins crossfaded.
const METHOD_HASHES: [(&str, &str, u64); 12] = [
    ("zk16", "snow", 0x6098_1f14_2ab3_21f5),
    ("zk16", "sand", 0x0531_5632_ed0b_5c08),
    ("zk16", "glitter", 0xdeea_dd77_8f36_905a),
    ("zk16", "brushed-metal", 0xaf49_b8c9_7e76_4a02),
    ("zk16", "test", 0x8e87_de50_9c08_b084),
    ("zk16", "extreme", 0x8a66_f94f_4e50_0d27),
    ("db23", "snow", 0x46eb_f7bd_9f04_8cb4),
    ("db23", "sand", 0xaeab_5616_70e4_a05e),
    ("db23", "glitter", 0xc2a2_4ea9_6f8a_3a68),
    ("db23", "brushed-metal", 0xe4b5_180f_21c5_67cc),
    ("db23", "test", 0x710f_472c_10a2_51ae),
    ("db23", "extreme", 0x5f44_0783_a627_b11e),
];

#[test]
fn glint_ndf_bits_are_pinned() {
    let mut bad = Vec::new();
    let mut k = 0;
    for (mname, ndf) in [
        ("zk16", &ZirrKaplanyan16Stable as &dyn GlintNdf),
        // "db23" is the `deliot-belcour23-stable` kernel, whose bits these pin.
        ("db23", &DeliotBelcour23Stable as &dyn GlintNdf),
    ] {
        for (s, (pname, params)) in materials().iter().enumerate() {
            let (hash, lit) = method_hash(ndf, params, s as u32 + 1);
            let lanes = 4 * QUADS;
            println!("(\"{mname}\", \"{pname}\", 0x{hash:016x}), // {lit} of {lanes} lanes D > 0");
            let (em, ep, want) = METHOD_HASHES[k];
            assert_eq!((em, ep), (mname, *pname));
            if hash != want {
                bad.push(format!(
                    "{mname} {pname}: 0x{hash:016x}, recorded 0x{want:016x}"
                ));
            }
            // The inputs must exercise the draws: a hash of mostly zeros pins little.
            assert!(
                lit > lanes / 20,
                "{mname} {pname}: only {lit} of {lanes} lanes lit"
            );
            k += 1;
        }
    }
    assert!(
        bad.is_empty(),
        "glint output bits changed:\n{}",
        bad.join("\n")
    );
}

/// Recorded from commit e55dfc0: `binomial` over a grid of `(n, p, u)`.
const BINOMIAL_HASH: u64 = 0xd68e_a9e6_95b6_7c62;

#[test]
fn binomial_bits_are_pinned() {
    let mut h = Fnv::new();
    let mut r = Rng(0xb170);
    let mut nonzero = 0;
    let total = 200_000;
    for i in 0..total {
        // n from below 1 to 1e30 (and a few non-finite), p from 1e-12 to 1, u in (0, 1).
        let n = match i % 97 {
            0 => f32::INFINITY,
            1 => f32::NAN,
            2 => -3.0,
            _ => r.range(-2.0, 30.0).exp2().powf(r.range(0.5, 2.2)),
        };
        let p = match i % 89 {
            0 => 1.0,
            1 => 0.0,
            2 => f32::NAN,
            3 => 1.0 - r.range(0.0, 1e-3),
            _ => r.range(-40.0, 0.0).exp2(),
        };
        let u = if i % 83 == 0 { f32::NAN } else { r.next() };
        let k = binomial(n, p, u);
        nonzero += (k > 0.0) as u32;
        h.f(k);
    }
    println!("binomial: 0x{:016x} ({nonzero} of {total} nonzero)", h.0);
    assert!(nonzero > total / 10);
    assert_eq!(h.0, BINOMIAL_HASH, "binomial output bits changed");
}

/// Every cell of `Footprint::for_each_cell` and its `cell_draw` for the presets,
/// re-recorded with ZK16's (see `METHOD_HASHES`).
const CELLS_HASH: u64 = 0x1eeb_9e24_6ffd_03da;

#[test]
fn cells_and_cell_draws_are_pinned() {
    let mut h = Fnv::new();
    let mut r = Rng(0xce11);
    let mut drawn = 0;
    for (s, (_, params)) in materials().iter().enumerate() {
        let b = Biscale::new(params);
        for _ in 0..300 {
            let q = quad(&mut r, params.roughness);
            for i in 0..4 {
                let fp = Footprint::new(q.uv.lane(i), q.duv_dx.lane(i), q.duv_dy.lane(i));
                h.f(fp.level);
                h.f(fp.iso);
                h.f(fp.length);
                h.f(fp.skew);
                h.word(fp.long_axis as u32 + 2 * fp.valid as u32);
                let hv = q.h.lane(i);
                let hn = if hv.is_finite() && hv.z > 1e-4 {
                    hv.normalize()
                } else {
                    Vec3::Z
                };
                let n = fp.for_each_cell(|c| {
                    h.word(c.level as u32);
                    h.word(c.ix as u32);
                    h.word((c.ix >> 32) as u32);
                    h.word(c.iy as u32);
                    h.word((c.iy >> 32) as u32);
                    h.f(c.weight);
                    let d = cell_draw(params, &b, &c, hn);
                    for x in [d.expected, d.n, d.p, d.count, d.d] {
                        h.f(x);
                    }
                    drawn += (d.d > 0.0) as u32;
                });
                h.word(n + ((s as u32) << 16));
            }
        }
    }
    println!("cells: 0x{:016x} ({drawn} cells with D_c > 0)", h.0);
    assert!(drawn > 1000);
    assert_eq!(h.0, CELLS_HASH, "footprint cells or cell draws changed");
}

/// `evaluate_lanes` (what the standard shader calls, with the quad's live lanes)
/// gives every lane it evaluates the bits of the full evaluation, with and without a
/// given smooth `D_g`, and zeros elsewhere.
#[test]
fn evaluating_some_lanes_keeps_their_bits() {
    use quadraster::quad::{LaneMask, F4};
    let methods: [&dyn GlintNdf; 4] = [
        &ZirrKaplanyan16Stable,
        &ZirrKaplanyan16,
        &DeliotBelcour23Stable,
        &DeliotBelcour23,
    ];
    for (name, params) in materials() {
        for ndf in methods {
            let mut r = Rng(0x51ed_270b ^ params.seed);
            for k in 0..400u32 {
                let input = quad(&mut r, params.roughness);
                let lanes = LaneMask((k % 16) as u8);
                let smooth = F4([r.range(0.0, 40.0), 0.5, r.range(0.0, 4.0), 1e3]);
                let pairs = [
                    (ndf.evaluate(&params, &input), None),
                    (
                        ndf.evaluate_with_smooth(&params, &input, smooth),
                        Some(smooth),
                    ),
                ];
                for (full, s) in pairs {
                    let some = ndf.evaluate_lanes(&params, &input, s, lanes);
                    for i in 0..4 {
                        if lanes.contains(i) {
                            assert_eq!(some.d.0[i].to_bits(), full.d.0[i].to_bits(), "{name}");
                            assert_eq!(some.cells[i], full.cells[i], "{name}");
                            assert_eq!(some.level.0[i].to_bits(), full.level.0[i].to_bits());
                        } else {
                            assert_eq!((some.d.0[i], some.cells[i]), (0.0, 0), "{name}");
                        }
                    }
                }
            }
        }
    }
}
