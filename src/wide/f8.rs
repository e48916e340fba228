//! `F8`: two quads' lanes in one AVX register, for code dispatched at
//! [`crate::simd::SimdLevel::Avx2`] or above.
//!
//! Every operation is one AVX instruction or the exact sequence LLVM emits for the
//! same Rust operation on `f32` (so lanes round as [`F4`]'s do): IEEE add, sub, mul,
//! div and sqrt; `f32::min`/`max` as `minps`/`maxps` with the operands swapped and a
//! NaN blend (`a.min(b)` is `b` where `a` is NaN, else `b < a ? b : a`); abs and
//! negation as sign-bit masks; comparisons ordered and quiet, as `<` on `f32`.
//!
//! Safety: the intrinsics need AVX at run time. `F8` is private to the crate and made
//! only inside [`crate::simd::Kernel`]s that [`crate::simd::dispatch`] runs at `Avx2`
//! or above (the standard shader's pair job, which checks the level first), so no
//! `F8` exists on a CPU without AVX. Debug builds assert it where two quads are joined.

use std::arch::x86_64::*;
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

use super::{Derivatives, LaneMask, F4};
use super::{LaneSet, Lanes};

/// One `f32` per lane of two quads: lanes 0-3 the first quad's, 4-7 the second's.
#[derive(Clone, Copy)]
pub(crate) struct F8(__m256);

/// A set of lanes of two quads, as an all-ones / all-zeros lane mask.
#[derive(Clone, Copy)]
pub(crate) struct PairMask(__m256);

#[inline(always)]
fn bits(a: [u32; 8]) -> __m256 {
    // SAFETY: same size, every bit pattern is a valid __m256.
    unsafe { std::mem::transmute(a) }
}

impl F8 {
    /// The two quads' values side by side.
    #[inline(always)]
    pub fn join(a: F4, b: F4) -> F8 {
        debug_assert!(is_x86_feature_detected!("avx2"));
        // SAFETY: see the module docs (F8 exists only under AVX dispatch).
        unsafe { F8(_mm256_set_m128(load4(b), load4(a))) }
    }
    /// The first and the second quad's values.
    #[inline(always)]
    pub fn split(self) -> (F4, F4) {
        let a = self.to_array();
        (F4([a[0], a[1], a[2], a[3]]), F4([a[4], a[5], a[6], a[7]]))
    }
    #[inline(always)]
    fn to_array(self) -> [f32; 8] {
        // SAFETY: same size and every bit pattern is a valid f32.
        unsafe { std::mem::transmute(self.0) }
    }
    #[inline(always)]
    fn from_array(a: [f32; 8]) -> F8 {
        // SAFETY: as to_array.
        F8(unsafe { std::mem::transmute::<[f32; 8], __m256>(a) })
    }
}

/// Eight per-vertex floats of two quads' triangles interpolated at their lanes: lane
/// for lane `r0[i] + p1 (r1[i] - r0[i]) + p2 (r2[i] - r0[i])`, the differences rounded
/// once per quad ([`crate::quad::Quad::varying`]'s operations), each row read as one
/// register. Element `i` of the first quad's rows fills lanes 0-3 and the second's
/// lanes 4-7 with one in-lane permute of the rows' halves joined, instead of two
/// scalar loads, two subtractions and a broadcast pair per varying (that set-up was
/// the pair kernel's largest block of scalar work in a callgrind profile of
/// `examples/frame_profile.rs` on `scenes/perf/k16_plane.toml`).
#[inline(always)]
pub(crate) fn interpolate_rows(a: [&[f32; 8]; 3], b: [&[f32; 8]; 3], p1: F8, p2: F8) -> [F8; 8] {
    // (Macros, not closures: a closure is a function of its own, not necessarily
    // inlined into the AVX kernel.)
    // SAFETY: see the module docs; each load reads one row of eight floats.
    unsafe {
        macro_rules! row {
            ($r:expr) => {
                _mm256_loadu_ps($r.as_ptr())
            };
        }
        // [x_a[0..4], x_b[0..4]] and [x_a[4..8], x_b[4..8]].
        macro_rules! halves {
            ($xa:expr, $xb:expr) => {
                (
                    _mm256_permute2f128_ps::<0x20>($xa, $xb),
                    _mm256_permute2f128_ps::<0x31>($xa, $xb),
                )
            };
        }
        let (a0, b0) = (row!(a[0]), row!(b[0]));
        let (da1, db1) = (_mm256_sub_ps(row!(a[1]), a0), _mm256_sub_ps(row!(b[1]), b0));
        let (da2, db2) = (_mm256_sub_ps(row!(a[2]), a0), _mm256_sub_ps(row!(b[2]), b0));
        let (s0, d1, d2) = (halves!(a0, b0), halves!(da1, db1), halves!(da2, db2));
        macro_rules! element {
            ($half:tt, $imm:literal) => {{
                let s = F8(_mm256_permute_ps::<$imm>(s0.$half));
                let e1 = F8(_mm256_permute_ps::<$imm>(d1.$half));
                let e2 = F8(_mm256_permute_ps::<$imm>(d2.$half));
                s + p1 * e1 + p2 * e2
            }};
        }
        [
            element!(0, 0x00),
            element!(0, 0x55),
            element!(0, 0xAA),
            element!(0, 0xFF),
            element!(1, 0x00),
            element!(1, 0x55),
            element!(1, 0xAA),
            element!(1, 0xFF),
        ]
    }
}

#[inline(always)]
unsafe fn load4(a: F4) -> __m128 {
    _mm_loadu_ps(a.0.as_ptr())
}

impl PairMask {
    /// The two quads' lane masks side by side.
    #[inline(always)]
    pub fn join(a: LaneMask, b: LaneMask) -> PairMask {
        let m = (a.0 & 0xF) as u32 | ((b.0 & 0xF) as u32) << 4;
        let lane = |i: u32| if m >> i & 1 != 0 { u32::MAX } else { 0 };
        PairMask(bits([
            lane(0),
            lane(1),
            lane(2),
            lane(3),
            lane(4),
            lane(5),
            lane(6),
            lane(7),
        ]))
    }
    /// The first and the second quad's lanes.
    #[inline(always)]
    pub fn split(self) -> (LaneMask, LaneMask) {
        let m = self.movemask();
        (LaneMask(m & 0xF), LaneMask(m >> 4))
    }
    #[inline(always)]
    fn movemask(self) -> u8 {
        // SAFETY: see the module docs.
        unsafe { _mm256_movemask_ps(self.0) as u8 }
    }
}

impl std::fmt::Debug for F8 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("F8").field(&self.to_array()).finish()
    }
}
impl PartialEq for F8 {
    fn eq(&self, o: &F8) -> bool {
        self.to_array() == o.to_array()
    }
}
impl Default for F8 {
    fn default() -> F8 {
        F8::ZERO
    }
}
impl std::fmt::Debug for PairMask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PairMask({:#010b})", self.movemask())
    }
}
impl PartialEq for PairMask {
    fn eq(&self, o: &PairMask) -> bool {
        self.movemask() == o.movemask()
    }
}

impl LaneSet for PairMask {
    const ALL: PairMask = PairMask(
        // SAFETY: same size, any bit pattern is valid.
        unsafe { std::mem::transmute::<[u32; 8], __m256>([u32::MAX; 8]) },
    );
    #[inline(always)]
    fn is_empty(self) -> bool {
        self.movemask() == 0
    }
    #[inline(always)]
    fn contains(self, i: usize) -> bool {
        self.movemask() >> i & 1 != 0
    }
}
impl Not for PairMask {
    type Output = PairMask;
    #[inline(always)]
    fn not(self) -> PairMask {
        // SAFETY: see the module docs.
        unsafe { PairMask(_mm256_xor_ps(self.0, PairMask::ALL.0)) }
    }
}
impl BitAnd for PairMask {
    type Output = PairMask;
    #[inline(always)]
    fn bitand(self, o: PairMask) -> PairMask {
        // SAFETY: see the module docs.
        unsafe { PairMask(_mm256_and_ps(self.0, o.0)) }
    }
}
impl BitOr for PairMask {
    type Output = PairMask;
    #[inline(always)]
    fn bitor(self, o: PairMask) -> PairMask {
        // SAFETY: see the module docs.
        unsafe { PairMask(_mm256_or_ps(self.0, o.0)) }
    }
}

/// `[shuffle(p, IMM) in each 128-bit half]`: the quad-local lane permutations.
macro_rules! within_quads {
    ($p:expr, $imm:literal) => {
        // SAFETY: see the module docs.
        unsafe { F8(_mm256_permute_ps::<$imm>($p.0)) }
    };
}

impl Lanes for F8 {
    type Mask = PairMask;
    const WIDTH: usize = 8;
    // SAFETY (both): same size, any bit pattern is valid.
    const ZERO: F8 = F8(unsafe { std::mem::transmute::<[f32; 8], __m256>([0.0; 8]) });
    const ONE: F8 = F8(unsafe { std::mem::transmute::<[f32; 8], __m256>([1.0; 8]) });
    #[inline(always)]
    fn splat(v: f32) -> F8 {
        // SAFETY: see the module docs.
        unsafe { F8(_mm256_set1_ps(v)) }
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f32 {
        self.to_array()[i]
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f32) -> f32) -> F8 {
        let a = self.to_array();
        F8::from_array([
            f(a[0]),
            f(a[1]),
            f(a[2]),
            f(a[3]),
            f(a[4]),
            f(a[5]),
            f(a[6]),
            f(a[7]),
        ])
    }
    #[inline(always)]
    fn zip(self, o: F8, f: impl Fn(f32, f32) -> f32) -> F8 {
        let (a, b) = (self.to_array(), o.to_array());
        F8::from_array([
            f(a[0], b[0]),
            f(a[1], b[1]),
            f(a[2], b[2]),
            f(a[3], b[3]),
            f(a[4], b[4]),
            f(a[5], b[5]),
            f(a[6], b[6]),
            f(a[7], b[7]),
        ])
    }
    #[inline(always)]
    fn zip3(self, b: F8, c: F8, f: impl Fn(f32, f32, f32) -> f32) -> F8 {
        let (a, b, c) = (self.to_array(), b.to_array(), c.to_array());
        F8::from_array([
            f(a[0], b[0], c[0]),
            f(a[1], b[1], c[1]),
            f(a[2], b[2], c[2]),
            f(a[3], b[3], c[3]),
            f(a[4], b[4], c[4]),
            f(a[5], b[5], c[5]),
            f(a[6], b[6], c[6]),
            f(a[7], b[7], c[7]),
        ])
    }
    #[inline(always)]
    fn abs(self) -> F8 {
        // SAFETY: see the module docs.
        unsafe { F8(_mm256_and_ps(self.0, bits([0x7FFF_FFFF; 8]))) }
    }
    #[inline(always)]
    fn sqrt(self) -> F8 {
        // SAFETY: see the module docs.
        unsafe { F8(_mm256_sqrt_ps(self.0)) }
    }
    #[inline(always)]
    fn min(self, o: F8) -> F8 {
        // f32::min: `o < self ? o : self`, and `o` where self is NaN.
        // SAFETY: see the module docs.
        unsafe {
            let m = _mm256_min_ps(o.0, self.0);
            let nan = _mm256_cmp_ps::<_CMP_UNORD_Q>(self.0, self.0);
            F8(_mm256_blendv_ps(m, o.0, nan))
        }
    }
    #[inline(always)]
    fn max(self, o: F8) -> F8 {
        // f32::max: `o > self ? o : self`, and `o` where self is NaN.
        // SAFETY: see the module docs.
        unsafe {
            let m = _mm256_max_ps(o.0, self.0);
            let nan = _mm256_cmp_ps::<_CMP_UNORD_Q>(self.0, self.0);
            F8(_mm256_blendv_ps(m, o.0, nan))
        }
    }
    #[inline(always)]
    fn at_least(self, c: f32) -> F8 {
        // maxps(a, b) = a > b ? a : b.
        // SAFETY: see the module docs.
        unsafe { F8(_mm256_max_ps(self.0, _mm256_set1_ps(c))) }
    }
    #[inline(always)]
    fn at_most(self, c: f32) -> F8 {
        // SAFETY: see the module docs.
        unsafe { F8(_mm256_min_ps(self.0, _mm256_set1_ps(c))) }
    }
    #[inline(always)]
    fn select(mask: PairMask, a: F8, b: F8) -> F8 {
        // SAFETY: see the module docs.
        unsafe { F8(_mm256_blendv_ps(b.0, a.0, mask.0)) }
    }
    #[inline(always)]
    fn lt(self, o: F8) -> PairMask {
        // SAFETY: see the module docs.
        unsafe { PairMask(_mm256_cmp_ps::<_CMP_LT_OQ>(self.0, o.0)) }
    }
    #[inline(always)]
    fn ge(self, o: F8) -> PairMask {
        // SAFETY: see the module docs.
        unsafe { PairMask(_mm256_cmp_ps::<_CMP_GE_OQ>(self.0, o.0)) }
    }
    #[inline(always)]
    fn finite_mask(self) -> PairMask {
        // |x| < inf, ordered: false for infinities and NaN.
        self.abs().lt(F8::splat(f32::INFINITY))
    }
}

macro_rules! f8_binop {
    ($tr:ident, $f:ident, $intr:ident, $tra:ident, $fa:ident) => {
        impl $tr for F8 {
            type Output = F8;
            #[inline(always)]
            fn $f(self, o: F8) -> F8 {
                // SAFETY: see the module docs.
                unsafe { F8($intr(self.0, o.0)) }
            }
        }
        impl $tr<f32> for F8 {
            type Output = F8;
            #[inline(always)]
            fn $f(self, o: f32) -> F8 {
                self.$f(F8::splat(o))
            }
        }
        impl $tra for F8 {
            #[inline(always)]
            fn $fa(&mut self, o: F8) {
                *self = (*self).$f(o);
            }
        }
    };
}
f8_binop!(Add, add, _mm256_add_ps, AddAssign, add_assign);
f8_binop!(Sub, sub, _mm256_sub_ps, SubAssign, sub_assign);
f8_binop!(Mul, mul, _mm256_mul_ps, MulAssign, mul_assign);
impl Div for F8 {
    type Output = F8;
    #[inline(always)]
    fn div(self, o: F8) -> F8 {
        // SAFETY: see the module docs.
        unsafe { F8(_mm256_div_ps(self.0, o.0)) }
    }
}
impl Div<f32> for F8 {
    type Output = F8;
    #[inline(always)]
    fn div(self, o: f32) -> F8 {
        self / F8::splat(o)
    }
}
impl Neg for F8 {
    type Output = F8;
    #[inline(always)]
    fn neg(self) -> F8 {
        // SAFETY: see the module docs.
        unsafe { F8(_mm256_xor_ps(self.0, bits([0x8000_0000; 8]))) }
    }
}

impl F8 {
    /// Each quad's `((l0 + l1) + l2) + l3` in all four of its lanes (the order of
    /// `iter().sum()` on its lanes, whose sign it has: a zero start only changes the
    /// sign of a zero sum).
    #[inline(always)]
    pub fn quad_sum(self) -> F8 {
        within_quads!(self, 0b00_00_00_00)
            + within_quads!(self, 0b01_01_01_01)
            + within_quads!(self, 0b10_10_10_10)
            + within_quads!(self, 0b11_11_11_11)
    }
}

/// Each quad's derivatives from its own four lanes, as [`F4`]'s (the same
/// subtractions, lane for lane).
impl Derivatives for F8 {
    #[inline(always)]
    fn ddx_fine(self) -> F8 {
        // [p1 - p0, p1 - p0, p3 - p2, p3 - p2] in each quad.
        within_quads!(self, 0b11_11_01_01) - within_quads!(self, 0b10_10_00_00)
    }
    #[inline(always)]
    fn ddy_fine(self) -> F8 {
        // [p2 - p0, p3 - p1, p2 - p0, p3 - p1].
        within_quads!(self, 0b11_10_11_10) - within_quads!(self, 0b01_00_01_00)
    }
    #[inline(always)]
    fn ddx_coarse(self) -> F8 {
        within_quads!(self, 0b01_01_01_01) - within_quads!(self, 0b00_00_00_00)
    }
    #[inline(always)]
    fn ddy_coarse(self) -> F8 {
        within_quads!(self, 0b10_10_10_10) - within_quads!(self, 0b00_00_00_00)
    }
    #[inline(always)]
    fn abs_sum(a: F8, b: F8) -> F8 {
        a.abs() + b.abs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bits of each lane, every NaN as one: Rust leaves NaN signs and payloads
    /// unspecified (constant folding and SIMD differ), so only NaN-ness is compared.
    fn bits4(x: F4) -> [u32; 4] {
        x.0.map(|v| {
            if v.is_nan() {
                f32::NAN.to_bits()
            } else {
                v.to_bits()
            }
        })
    }

    /// The values whose rounding and NaN/zero handling differ most.
    fn awkward() -> Vec<f32> {
        vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            3.0e-39,
            -3.0e-39,
            1.0e30,
            -7.25,
            f32::MAX,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            1.0e-8,
            2.5,
            0.1,
        ]
    }

    #[test]
    #[cfg_attr(
        not(quadraster_host_avx2),
        ignore = "needs AVX2, which the build host lacks"
    )]
    fn every_operation_matches_f4_bit_for_bit() {
        if !is_x86_feature_detected!("avx2") {
            panic!("built on a host with AVX2, run on a CPU without it");
        }
        let v = awkward();
        for (i, &x0) in v.iter().enumerate() {
            for &y0 in &v {
                let a = F4::new(x0, y0, v[(i + 3) % v.len()], -x0);
                let b = F4::new(y0, x0, 0.25, v[(i + 7) % v.len()]);
                let c = F4::new(-y0, 1.5, x0, y0);
                let d = F4::new(x0, -0.0, y0, 4.0);
                let (p, q) = (F8::join(a, c), F8::join(b, d));
                let ops: Vec<(F8, (F4, F4))> = vec![
                    (p + q, (a + b, c + d)),
                    (p - q, (a - b, c - d)),
                    (p * q, (a * b, c * d)),
                    (p / q, (a / b, c / d)),
                    (p + 2.0, (a + 2.0, c + 2.0)),
                    (p * 0.5, (a * 0.5, c * 0.5)),
                    (-p, (-a, -c)),
                    (Lanes::abs(p), (a.abs(), c.abs())),
                    (Lanes::sqrt(p), (a.sqrt(), c.sqrt())),
                    (Lanes::min(p, q), (a.min(b), c.min(d))),
                    (Lanes::max(p, q), (a.max(b), c.max(d))),
                    (
                        Lanes::clamp(p, -1.0, 1.0),
                        (a.clamp(-1.0, 1.0), c.clamp(-1.0, 1.0)),
                    ),
                    (
                        p.at_least(0.0),
                        (Lanes::at_least(a, 0.0), Lanes::at_least(c, 0.0)),
                    ),
                    (
                        p.at_most(0.5),
                        (Lanes::at_most(a, 0.5), Lanes::at_most(c, 0.5)),
                    ),
                    (Lanes::saturate(p), (Lanes::saturate(a), Lanes::saturate(c))),
                    (p.ddx_fine(), (a.ddx_fine(), c.ddx_fine())),
                    (p.ddy_fine(), (a.ddy_fine(), c.ddy_fine())),
                    (p.ddx_coarse(), (a.ddx_coarse(), c.ddx_coarse())),
                    (p.ddy_coarse(), (a.ddy_coarse(), c.ddy_coarse())),
                    (p.fwidth(), (a.fwidth(), c.fwidth())),
                    (
                        F8::select(p.lt(q), p, q),
                        (F4::select(a.lt(b), a, b), F4::select(c.lt(d), c, d)),
                    ),
                    (
                        F8::select(p.ge(q), p, q),
                        (
                            F4::select(Lanes::ge(a, b), a, b),
                            F4::select(Lanes::ge(c, d), c, d),
                        ),
                    ),
                    (
                        F8::select(p.finite_mask(), p, q),
                        (
                            F4::select(a.finite_mask(), a, b),
                            F4::select(c.finite_mask(), c, d),
                        ),
                    ),
                    (
                        p.div_where_positive(0.5),
                        (a.div_where_positive(0.5), c.div_where_positive(0.5)),
                    ),
                ];
                for (k, (got, (w0, w1))) in ops.into_iter().enumerate() {
                    let (g0, g1) = got.split();
                    assert_eq!(
                        (bits4(g0), bits4(g1)),
                        (bits4(w0), bits4(w1)),
                        "op {k} on {a:?} {b:?} / {c:?} {d:?}"
                    );
                }
            }
        }
    }

    /// `at_least` / `at_most` are `f32::max` / `min` against a constant, except that
    /// a `-0` against a `+0` bound is defined (`+0` from `at_least(0.0)`), where
    /// `f32::max` leaves it to the compiler (it gave `-0` here).
    #[test]
    fn bounds_are_f32_max_and_min_but_for_the_sign_of_zero() {
        let zero_as_one = |x: F4| bits4(x).map(|b| if b == 0x8000_0000 { 0 } else { b });
        for &x in &awkward() {
            for c in [0.0f32, -1.0, 0.5, 1e-4, 1.0] {
                let a = F4::splat(x);
                assert_eq!(
                    zero_as_one(Lanes::at_least(a, c)),
                    zero_as_one(a.max(F4::splat(c))),
                    "{x} at_least {c}"
                );
                assert_eq!(
                    zero_as_one(Lanes::at_most(a, c)),
                    zero_as_one(a.min(F4::splat(c))),
                    "{x} at_most {c}"
                );
                if x.is_nan() {
                    assert_eq!(Lanes::at_least(a, c).0[0], c);
                    assert_eq!(Lanes::at_most(a, c).0[0], c);
                }
            }
        }
        assert_eq!(Lanes::at_least(F4::splat(-0.0), 0.0).0[0].to_bits(), 0);
    }

    #[test]
    #[cfg_attr(
        not(quadraster_host_avx2),
        ignore = "needs AVX2, which the build host lacks"
    )]
    fn masks_split_by_quad() {
        if !is_x86_feature_detected!("avx2") {
            panic!("built on a host with AVX2, run on a CPU without it");
        }
        let m = PairMask::join(LaneMask(0b0101), LaneMask(0b1100));
        assert_eq!(m.split(), (LaneMask(0b0101), LaneMask(0b1100)));
        assert!(m.contains(0) && !m.contains(1) && m.contains(6) && !m.contains(4));
        assert_eq!((!m).split(), (LaneMask(0b1010), LaneMask(0b0011)));
        assert!((m & !m).is_empty() && !(m | !m).is_empty());
        let x = F8::join(F4::new(0.0, f32::NAN, 1.0, f32::INFINITY), F4::splat(-1.0));
        assert_eq!(
            x.finite_mask().split(),
            (LaneMask(0b0101), LaneMask(0b1111))
        );
        assert_eq!(
            x.lt(F8::splat(0.5)).split(),
            (LaneMask(0b0001), LaneMask(0b1111))
        );
    }
}
