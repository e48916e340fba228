//! `f64` lanes for the published kernel's cell draws: one trait, [`Real`], with a
//! scalar form (`f64`, one lane) and an AVX2 form (`V4`, four lanes), and the
//! transcendental functions the draws need (`ln`, `exp`, `ln_1p`, `powf`) written once
//! over it, so that every lane width performs the same IEEE operations in the same
//! order and rounds to the same bits.
//!
//! No operation is fused: LLVM never contracts `a * b + c` (Rust sets no fast-math
//! flags), and the vector forms use no FMA intrinsic, except [`Real::ln_libm`] on
//! AVX2: glibc's `log` as its FMA build computes it (ARM's optimized-routines
//! algorithm, a 128-interval table and its fusions, `super::log_table`), so that its
//! lanes have the bits of `f64::ln`, the scalar form, on glibc (checked on every
//! argument the size `erfinv` can take). Comparisons are ordered and quiet (false with
//! a NaN), as `<` on `f64`; `floor`, `ceil` and `sqrt` are exact.
//!
//! `ln` and `ln_1p` follow the reduction of fdlibm's `e_log.c` and `s_log1p.c` (Sun
//! Microsystems; `x = 2^k (1 + f)`, `s = f / (2 + f)`, a degree-14 odd minimax
//! polynomial in `s`), `exp` that of `e_exp.c` (`x = k ln 2 + r`, the Remez rational
//! form of `exp(r)`); all three are within one ulp of the correctly rounded value.
//! `powf(x, y)` is `exp(y ln x)`, whose relative error grows as `|y ln x|` ulps.

// The fdlibm coefficients keep their published 21 digits (they round to the same
// doubles).
#![allow(clippy::excessive_precision)]

use std::ops::{Add, Div, Mul, Sub};

use crate::shading::glints::footprint::floor_f64;

/// `f64` lanes: what the cell draws compute with.
pub(crate) trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// A lane set (true / false per lane).
    type Mask: Copy;
    /// The lanes' bit patterns, as 64-bit integers.
    type Bits: Copy;
    /// Lanes.
    const LANES: usize;
    fn splat(x: f64) -> Self;
    /// Lanes `i..i + LANES` of `s` (the caller keeps them in bounds).
    fn load(s: &[f64], i: usize) -> Self;
    /// Stores into lanes `i..i + LANES` of `s`.
    fn store(self, s: &mut [f64], i: usize);
    fn sqrt(self) -> Self;
    fn floor(self) -> Self;
    fn ceil(self) -> Self;
    fn lt(self, o: Self) -> Self::Mask;
    fn le(self, o: Self) -> Self::Mask;
    fn is_nan(self) -> Self::Mask;
    /// `a` where `m`, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// `a` and not `b`.
    fn and_not(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    fn any(m: Self::Mask) -> bool;
    fn all(m: Self::Mask) -> bool;
    fn to_bits(self) -> Self::Bits;
    fn from_bits(b: Self::Bits) -> Self;
    fn bits_add(b: Self::Bits, c: u64) -> Self::Bits;
    fn bits_and(b: Self::Bits, c: u64) -> Self::Bits;
    fn bits_or(b: Self::Bits, c: u64) -> Self::Bits;
    fn bits_shl52(b: Self::Bits) -> Self::Bits;
    fn bits_shr52(b: Self::Bits) -> Self::Bits;
    /// `ln` with libm's bits (`f64::ln`; on AVX2 glibc's FMA `log` transcribed, libm
    /// itself for lanes outside the positive normals): for the one place where the
    /// published formula amplifies a last-bit difference (see `super::draws::erfinv`).
    fn ln_libm(self) -> Self;
    /// The rows `t[i]` of the integer-valued lanes `i` (each in `0..t.len()`, the
    /// caller's bound), transposed: column `c` holds `t[i][c]` lane by lane.
    fn gather_rows(t: &[[f64; 4]], i: Self) -> [Self; 4];
    /// `floor` of one `f64`, the fastest exact way at this width's level (a libm call
    /// on baseline x86-64, `roundsd` with SSE4.1).
    #[inline(always)]
    fn floor1(x: f64) -> f64 {
        floor_f64(x)
    }

    /// `f64::min(self, o)` where `self` is not NaN: `o` where `o < self`, else `self`
    /// (a NaN `o` leaves `self`).
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Self::select(o.lt(self), o, self)
    }
    /// `f64::max(self, o)` where `self` is not NaN: `o` where `self < o`, else `self`.
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        Self::select(self.lt(o), o, self)
    }
}

impl Real for f64 {
    type Mask = bool;
    type Bits = u64;
    const LANES: usize = 1;
    #[inline(always)]
    fn splat(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn load(s: &[f64], i: usize) -> f64 {
        s[i]
    }
    #[inline(always)]
    fn store(self, s: &mut [f64], i: usize) {
        s[i] = self;
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    // Baseline x86-64 has no rounding instruction (`f64::floor` is a libm call there):
    // the exact conversion-based floor, and ceil(x) = -floor(-x).
    #[inline(always)]
    fn floor(self) -> f64 {
        floor_f64(self)
    }
    #[inline(always)]
    fn ceil(self) -> f64 {
        -floor_f64(-self)
    }
    #[inline(always)]
    fn lt(self, o: f64) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: f64) -> bool {
        self <= o
    }
    #[inline(always)]
    fn is_nan(self) -> bool {
        f64::is_nan(self)
    }
    #[inline(always)]
    fn select(m: bool, a: f64, b: f64) -> f64 {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a & b
    }
    #[inline(always)]
    fn or(a: bool, b: bool) -> bool {
        a | b
    }
    #[inline(always)]
    fn and_not(a: bool, b: bool) -> bool {
        a & !b
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn all(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn to_bits(self) -> u64 {
        f64::to_bits(self)
    }
    #[inline(always)]
    fn from_bits(b: u64) -> f64 {
        f64::from_bits(b)
    }
    #[inline(always)]
    fn bits_add(b: u64, c: u64) -> u64 {
        b.wrapping_add(c)
    }
    #[inline(always)]
    fn bits_and(b: u64, c: u64) -> u64 {
        b & c
    }
    #[inline(always)]
    fn bits_or(b: u64, c: u64) -> u64 {
        b | c
    }
    #[inline(always)]
    fn bits_shl52(b: u64) -> u64 {
        b << 52
    }
    #[inline(always)]
    fn bits_shr52(b: u64) -> u64 {
        b >> 52
    }
    #[inline(always)]
    fn ln_libm(self) -> f64 {
        self.ln()
    }
    #[inline(always)]
    fn gather_rows(t: &[[f64; 4]], i: f64) -> [f64; 4] {
        t.get(i as usize).copied().unwrap_or([0.0; 4])
    }
}

/// Two `R`s side by side: twice the lanes, and two independent dependency chains
/// for the out-of-order core to overlap (the draws are latency-bound at one vector).
#[derive(Clone, Copy)]
pub(crate) struct Pair<R>(R, R);

macro_rules! pair_op {
    ($tr:ident, $f:ident) => {
        impl<R: Real> std::ops::$tr for Pair<R> {
            type Output = Pair<R>;
            #[inline(always)]
            fn $f(self, o: Pair<R>) -> Pair<R> {
                Pair(self.0.$f(o.0), self.1.$f(o.1))
            }
        }
    };
}
pair_op!(Add, add);
pair_op!(Sub, sub);
pair_op!(Mul, mul);
pair_op!(Div, div);

impl<R: Real> Real for Pair<R> {
    type Mask = (R::Mask, R::Mask);
    type Bits = (R::Bits, R::Bits);
    const LANES: usize = 2 * R::LANES;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Pair(R::splat(x), R::splat(x))
    }
    #[inline(always)]
    fn load(s: &[f64], i: usize) -> Self {
        Pair(R::load(s, i), R::load(s, i + R::LANES))
    }
    #[inline(always)]
    fn store(self, s: &mut [f64], i: usize) {
        self.0.store(s, i);
        self.1.store(s, i + R::LANES);
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Pair(self.0.sqrt(), self.1.sqrt())
    }
    #[inline(always)]
    fn floor(self) -> Self {
        Pair(self.0.floor(), self.1.floor())
    }
    #[inline(always)]
    fn ceil(self) -> Self {
        Pair(self.0.ceil(), self.1.ceil())
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self::Mask {
        (self.0.lt(o.0), self.1.lt(o.1))
    }
    #[inline(always)]
    fn le(self, o: Self) -> Self::Mask {
        (self.0.le(o.0), self.1.le(o.1))
    }
    #[inline(always)]
    fn is_nan(self) -> Self::Mask {
        (self.0.is_nan(), self.1.is_nan())
    }
    #[inline(always)]
    fn select(m: Self::Mask, a: Self, b: Self) -> Self {
        Pair(R::select(m.0, a.0, b.0), R::select(m.1, a.1, b.1))
    }
    #[inline(always)]
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask {
        (R::and(a.0, b.0), R::and(a.1, b.1))
    }
    #[inline(always)]
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask {
        (R::or(a.0, b.0), R::or(a.1, b.1))
    }
    #[inline(always)]
    fn and_not(a: Self::Mask, b: Self::Mask) -> Self::Mask {
        (R::and_not(a.0, b.0), R::and_not(a.1, b.1))
    }
    #[inline(always)]
    fn any(m: Self::Mask) -> bool {
        R::any(m.0) || R::any(m.1)
    }
    #[inline(always)]
    fn all(m: Self::Mask) -> bool {
        R::all(m.0) && R::all(m.1)
    }
    #[inline(always)]
    fn to_bits(self) -> Self::Bits {
        (self.0.to_bits(), self.1.to_bits())
    }
    #[inline(always)]
    fn from_bits(b: Self::Bits) -> Self {
        Pair(R::from_bits(b.0), R::from_bits(b.1))
    }
    #[inline(always)]
    fn bits_add(b: Self::Bits, c: u64) -> Self::Bits {
        (R::bits_add(b.0, c), R::bits_add(b.1, c))
    }
    #[inline(always)]
    fn bits_and(b: Self::Bits, c: u64) -> Self::Bits {
        (R::bits_and(b.0, c), R::bits_and(b.1, c))
    }
    #[inline(always)]
    fn bits_or(b: Self::Bits, c: u64) -> Self::Bits {
        (R::bits_or(b.0, c), R::bits_or(b.1, c))
    }
    #[inline(always)]
    fn bits_shl52(b: Self::Bits) -> Self::Bits {
        (R::bits_shl52(b.0), R::bits_shl52(b.1))
    }
    #[inline(always)]
    fn bits_shr52(b: Self::Bits) -> Self::Bits {
        (R::bits_shr52(b.0), R::bits_shr52(b.1))
    }
    #[inline(always)]
    fn floor1(x: f64) -> f64 {
        R::floor1(x)
    }
    #[inline(always)]
    fn ln_libm(self) -> Self {
        Pair(self.0.ln_libm(), self.1.ln_libm())
    }
    #[inline(always)]
    fn gather_rows(t: &[[f64; 4]], i: Self) -> [Self; 4] {
        let (a, b) = (R::gather_rows(t, i.0), R::gather_rows(t, i.1));
        [
            Pair(a[0], b[0]),
            Pair(a[1], b[1]),
            Pair(a[2], b[2]),
            Pair(a[3], b[3]),
        ]
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use avx2::V4;

#[cfg(target_arch = "x86_64")]
mod avx2 {
    //! Safety: the intrinsics need AVX2 at run time. `V4` is private to the crate and
    //! used only inside the kernel that [`crate::simd::dispatch`] runs at `Avx2` or
    //! above (`super::super::cells`), so none runs on a CPU without AVX2.
    use super::super::log_table::{A as LN_A, B as LN_B, LN2, T};
    use super::Real;
    use std::arch::x86_64::*;

    /// [`T`] as doubles, for the gathers.
    static LOG_TABLE: [[f64; 2]; 128] = {
        let mut t = [[0.0; 2]; 128];
        let mut i = 0;
        while i < 128 {
            t[i] = [f64::from_bits(T[i][0]), f64::from_bits(T[i][1])];
            i += 1;
        }
        t
    };
    use std::ops::{Add, Div, Mul, Sub};

    /// Four `f64` lanes in one AVX register.
    #[derive(Clone, Copy)]
    pub(crate) struct V4(__m256d);

    macro_rules! binop {
        ($tr:ident, $f:ident, $intr:ident) => {
            impl $tr for V4 {
                type Output = V4;
                #[inline(always)]
                fn $f(self, o: V4) -> V4 {
                    // SAFETY: module docs.
                    unsafe { V4($intr(self.0, o.0)) }
                }
            }
        };
    }
    binop!(Add, add, _mm256_add_pd);
    binop!(Sub, sub, _mm256_sub_pd);
    binop!(Mul, mul, _mm256_mul_pd);
    binop!(Div, div, _mm256_div_pd);

    // SAFETY (every `unsafe` below): module docs; loads and stores are bounds-checked.
    impl Real for V4 {
        type Mask = __m256d;
        type Bits = __m256i;
        const LANES: usize = 4;
        #[inline(always)]
        fn splat(x: f64) -> V4 {
            unsafe { V4(_mm256_set1_pd(x)) }
        }
        #[inline(always)]
        fn load(s: &[f64], i: usize) -> V4 {
            let s = &s[i..i + 4];
            unsafe { V4(_mm256_loadu_pd(s.as_ptr())) }
        }
        #[inline(always)]
        fn store(self, s: &mut [f64], i: usize) {
            let s = &mut s[i..i + 4];
            unsafe { _mm256_storeu_pd(s.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn sqrt(self) -> V4 {
            unsafe { V4(_mm256_sqrt_pd(self.0)) }
        }
        #[inline(always)]
        fn floor(self) -> V4 {
            unsafe { V4(_mm256_floor_pd(self.0)) }
        }
        #[inline(always)]
        fn ceil(self) -> V4 {
            unsafe { V4(_mm256_ceil_pd(self.0)) }
        }
        #[inline(always)]
        fn lt(self, o: V4) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn le(self, o: V4) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_LE_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn is_nan(self) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_UNORD_Q>(self.0, self.0) }
        }
        #[inline(always)]
        fn select(m: __m256d, a: V4, b: V4) -> V4 {
            unsafe { V4(_mm256_blendv_pd(b.0, a.0, m)) }
        }
        #[inline(always)]
        fn and(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_and_pd(a, b) }
        }
        #[inline(always)]
        fn or(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_or_pd(a, b) }
        }
        #[inline(always)]
        fn and_not(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_andnot_pd(b, a) }
        }
        #[inline(always)]
        fn any(m: __m256d) -> bool {
            unsafe { _mm256_movemask_pd(m) != 0 }
        }
        #[inline(always)]
        fn all(m: __m256d) -> bool {
            unsafe { _mm256_movemask_pd(m) == 0xF }
        }
        #[inline(always)]
        fn to_bits(self) -> __m256i {
            unsafe { _mm256_castpd_si256(self.0) }
        }
        #[inline(always)]
        fn from_bits(b: __m256i) -> V4 {
            unsafe { V4(_mm256_castsi256_pd(b)) }
        }
        #[inline(always)]
        fn bits_add(b: __m256i, c: u64) -> __m256i {
            unsafe { _mm256_add_epi64(b, _mm256_set1_epi64x(c as i64)) }
        }
        #[inline(always)]
        fn bits_and(b: __m256i, c: u64) -> __m256i {
            unsafe { _mm256_and_si256(b, _mm256_set1_epi64x(c as i64)) }
        }
        #[inline(always)]
        fn bits_or(b: __m256i, c: u64) -> __m256i {
            unsafe { _mm256_or_si256(b, _mm256_set1_epi64x(c as i64)) }
        }
        #[inline(always)]
        fn bits_shl52(b: __m256i) -> __m256i {
            unsafe { _mm256_slli_epi64::<52>(b) }
        }
        #[inline(always)]
        fn bits_shr52(b: __m256i) -> __m256i {
            unsafe { _mm256_srli_epi64::<52>(b) }
        }
        #[inline(always)]
        fn floor1(x: f64) -> f64 {
            x.floor()
        }
        #[inline(always)]
        fn ln_libm(self) -> V4 {
            // glibc's `__ieee754_log_fma` (ARM optimized-routines' `log` compiled
            // with FMA contraction), operation for operation and with its fusions, so
            // the same bits as `f64::ln` on glibc with FMA (the Avx2 level has
            // it); lanes outside the positive normals go to libm itself.
            unsafe {
                let x = self.0;
                let normal = _mm256_and_pd(
                    _mm256_cmp_pd::<_CMP_GE_OQ>(x, _mm256_set1_pd(f64::MIN_POSITIVE)),
                    _mm256_cmp_pd::<_CMP_LE_OQ>(x, _mm256_set1_pd(f64::MAX)),
                );
                if _mm256_movemask_pd(normal) != 0xF {
                    let mut a = [0.0f64; 4];
                    self.store(&mut a, 0);
                    return V4::load(&a.map(f64::ln), 0);
                }
                let c = |b: u64| _mm256_set1_pd(f64::from_bits(b));
                let fma = |a, b, c| _mm256_fmadd_pd(a, b, c);
                let one = _mm256_set1_pd(1.0);
                // Away from 1: x = 2^k z, z near the centre c of one of 128
                // intervals, ln x = k ln 2 + ln c + log1p(z / c - 1).
                let ix = _mm256_castpd_si256(x);
                let tmp = _mm256_sub_epi64(ix, _mm256_set1_epi64x(0x3fe6_0000_0000_0000));
                let idx = _mm256_and_si256(_mm256_srli_epi64::<44>(tmp), _mm256_set1_epi64x(0xfe));
                // k = tmp >> 52 (arithmetic), as a double: (k + 2048) | bits(2^52).
                let kb = _mm256_srli_epi64::<52>(_mm256_add_epi64(
                    tmp,
                    _mm256_set1_epi64x(0x8000_0000_0000_0000u64 as i64),
                ));
                let two52 = _mm256_set1_pd(super::TWO52);
                let kd = _mm256_sub_pd(
                    _mm256_sub_pd(
                        _mm256_castsi256_pd(_mm256_or_si256(kb, _mm256_castpd_si256(two52))),
                        two52,
                    ),
                    _mm256_set1_pd(2048.0),
                );
                let z = _mm256_castsi256_pd(_mm256_sub_epi64(
                    ix,
                    _mm256_and_si256(tmp, _mm256_set1_epi64x(0xfff0_0000_0000_0000u64 as i64)),
                ));
                let t = LOG_TABLE.as_ptr() as *const f64;
                let invc = _mm256_i64gather_pd::<8>(t, idx);
                let logc = _mm256_i64gather_pd::<8>(t.add(1), idx);
                let a = |k: usize| c(LN_A[k]);
                let w = fma(kd, c(LN2[0]), logc);
                let r = fma(z, invc, _mm256_set1_pd(-1.0));
                let a12 = fma(r, a(2), a(1));
                let hi = _mm256_add_pd(r, w);
                let r2 = _mm256_mul_pd(r, r);
                let lo = _mm256_add_pd(_mm256_sub_pd(w, hi), r);
                let lo = fma(kd, c(LN2[1]), lo);
                let r3 = _mm256_mul_pd(r, r2);
                let a34 = fma(r, a(4), a(3));
                let lo = fma(r2, a(0), lo);
                let p = fma(a34, r2, a12);
                let far = _mm256_add_pd(fma(r3, p, lo), hi);
                // Near 1 (x in [1 - 2^-4, 1 + 0x1.09p-4)): log1p(r) directly, its
                // leading r - r^2 / 2 in two parts.
                let near = _mm256_and_pd(
                    _mm256_cmp_pd::<_CMP_GE_OQ>(x, _mm256_set1_pd(0.9375)),
                    _mm256_cmp_pd::<_CMP_LT_OQ>(x, _mm256_set1_pd(1.064_697_265_625)),
                );
                if _mm256_movemask_pd(near) == 0 {
                    return V4(far);
                }
                let b = |k: usize| c(LN_B[k]);
                let r = _mm256_sub_pd(x, one);
                let p2 = fma(r, b(2), b(1));
                let p5 = fma(r, b(5), b(4));
                let p8 = fma(r, b(8), b(7));
                let r2 = _mm256_mul_pd(r, r);
                let p2 = fma(r2, b(3), p2);
                let p5 = fma(r2, b(6), p5);
                let r3 = _mm256_mul_pd(r, r2);
                let p8 = fma(r2, b(9), p8);
                let p8 = fma(r3, b(10), p8);
                let p8 = fma(p8, r3, p5);
                let p8 = fma(p8, r3, p2);
                let s27 = _mm256_set1_pd(134_217_728.0);
                let t = fma(r, s27, r);
                let rhi = _mm256_fnmadd_pd(s27, r, t);
                let rhi2 = _mm256_mul_pd(rhi, rhi);
                let rlo = _mm256_sub_pd(r, rhi);
                let hi = fma(rhi2, b(0), r);
                let lo = fma(rhi2, b(0), _mm256_sub_pd(r, hi));
                let lo = fma(_mm256_mul_pd(b(0), rlo), _mm256_add_pd(r, rhi), lo);
                let close = _mm256_add_pd(hi, fma(p8, r3, lo));
                V4(_mm256_blendv_pd(far, close, near))
            }
        }
        #[inline(always)]
        fn gather_rows(t: &[[f64; 4]], i: V4) -> [V4; 4] {
            if t.is_empty() {
                return [V4::splat(0.0); 4];
            }
            unsafe {
                // Clamped into the table (NaN: 0), so that every gathered address is in it.
                let last = _mm256_set1_pd((t.len() - 1) as f64);
                let k = _mm256_min_pd(_mm256_max_pd(i.0, _mm256_setzero_pd()), last);
                let k = _mm_slli_epi32::<2>(_mm256_cvttpd_epi32(k));
                let base = t.as_ptr() as *const f64;
                [
                    V4(_mm256_i32gather_pd::<8>(base, k)),
                    V4(_mm256_i32gather_pd::<8>(base.add(1), k)),
                    V4(_mm256_i32gather_pd::<8>(base.add(2), k)),
                    V4(_mm256_i32gather_pd::<8>(base.add(3), k)),
                ]
            }
        }
    }
}

const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-01; // 0x3fe62e42_fee00000
const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10; // 0x3dea39ef_35793c76
const LG1: f64 = 6.666_666_666_666_735_130e-01;
const LG2: f64 = 3.999_999_999_940_941_908e-01;
const LG3: f64 = 2.857_142_874_366_239_149e-01;
const LG4: f64 = 2.222_219_843_214_978_396e-01;
const LG5: f64 = 1.818_357_216_161_805_012e-01;
const LG6: f64 = 1.531_383_769_920_937_332e-01;
const LG7: f64 = 1.479_819_860_511_658_591e-01;
/// `2^52`, and the bits that make an integer `e < 2^52` a double: `bits(2^52) | e`.
const TWO52: f64 = 4_503_599_627_370_496.0;
/// `1.5 * 2^52`: adding it rounds a double of magnitude below `2^51` to an integer.
const SHIFT: f64 = 6_755_399_441_055_744.0;
/// `sqrt(2) / 2`'s high bits: the reduction puts `1 + f` in `[sqrt(2)/2, sqrt(2))`.
const SQRT_HALF_BITS: u64 = 0x3fe6_a09e_0000_0000;
const ONE_BITS: u64 = 0x3ff0_0000_0000_0000;
const MANTISSA: u64 = 0x000f_ffff_ffff_ffff;

/// The shared tail of `ln` and `ln_1p`: `k ln 2 + ln(1 + f) + c`.
#[inline(always)]
fn log_tail<R: Real>(f: R, dk: R, c: R) -> R {
    let s = f / (R::splat(2.0) + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (R::splat(LG2) + w * (R::splat(LG4) + w * R::splat(LG6)));
    let t2 = z * (R::splat(LG1) + w * (R::splat(LG3) + w * (R::splat(LG5) + w * R::splat(LG7))));
    let r = t2 + t1;
    let hfsq = R::splat(0.5) * f * f;
    s * (hfsq + r) + (dk * R::splat(LN2_LO) + c) - hfsq + f + dk * R::splat(LN2_HI)
}

/// `x = 2^k m`, `m` in `[sqrt(2)/2, sqrt(2))` of a positive normal `x`: `(m, k)`.
#[inline(always)]
fn reduce<R: Real>(x: R) -> (R, R) {
    let t = R::bits_add(R::to_bits(x), ONE_BITS - SQRT_HALF_BITS);
    // The biased exponent as a double: bits(2^52) | e is 2^52 + e.
    let e = R::from_bits(R::bits_or(R::bits_shr52(t), TWO52.to_bits())) - R::splat(TWO52);
    let m = R::from_bits(R::bits_add(R::bits_and(t, MANTISSA), SQRT_HALF_BITS));
    (m, e - R::splat(1023.0))
}

/// The natural logarithm: `-inf` at 0, NaN below 0 and at NaN, `+inf` at `+inf`.
#[inline(always)]
pub(crate) fn ln<R: Real>(x: R) -> R {
    // Subnormals are scaled by 2^54 first.
    let tiny = x.lt(R::splat(f64::MIN_POSITIVE));
    let xs = R::select(tiny, x * R::splat(18_014_398_509_481_984.0), x);
    let (m, k) = reduce(xs);
    let k = R::select(tiny, k - R::splat(54.0), k);
    let y = log_tail(m - R::splat(1.0), k, R::splat(0.0));
    let zero = x.le(R::splat(0.0));
    let y = R::select(zero, R::splat(f64::NEG_INFINITY), y);
    let y = R::select(x.lt(R::splat(0.0)), R::splat(f64::NAN), y);
    let y = R::select(R::splat(f64::MAX).lt(x), x, y);
    R::select(x.is_nan(), x, y)
}

/// `ln(1 + x)`, accurate for small `x`: `-inf` at -1, NaN below -1.
#[inline(always)]
pub(crate) fn ln_1p<R: Real>(x: R) -> R {
    let u = R::splat(1.0) + x;
    let (m, k) = reduce(u);
    // The rounding error of 1 + x, carried as c = (1 + x - u) / u (s_log1p.c).
    let c_hi = R::splat(1.0) - (u - x);
    let c_lo = x - (u - R::splat(1.0));
    let c = R::select(R::splat(2.0).le(k), c_hi, c_lo) / u;
    let c = R::select(R::splat(54.0).le(k), R::splat(0.0), c);
    // Where 1 + x is within [sqrt(2)/2, sqrt(2)) f is x itself (k = 0, c = 0).
    let mid = R::and(
        R::splat(-0.292_893_218_813_452_4).le(x),
        x.lt(R::splat(0.414_213_562_373_095)),
    );
    let f = R::select(mid, x, m - R::splat(1.0));
    let k = R::select(mid, R::splat(0.0), k);
    let c = R::select(mid, R::splat(0.0), c);
    let y = log_tail(f, k, c);
    let y = R::select(x.le(R::splat(-1.0)), R::splat(f64::NEG_INFINITY), y);
    let y = R::select(x.lt(R::splat(-1.0)), R::splat(f64::NAN), y);
    let y = R::select(R::splat(f64::MAX).lt(x), x, y);
    R::select(x.is_nan(), x, y)
}

const INV_LN2: f64 = std::f64::consts::LOG2_E;
const P1: f64 = 1.666_666_666_666_660_190_37e-01;
const P2: f64 = -2.777_777_777_701_559_338_42e-03;
const P3: f64 = 6.613_756_321_437_934_361_17e-05;
const P4: f64 = -1.653_390_220_546_525_153_90e-06;
const P5: f64 = 4.138_136_797_057_238_460_39e-08;

/// `2^k` of an integer-valued `k` in `[-1022, 1023]`.
#[inline(always)]
fn pow2<R: Real>(k: R) -> R {
    R::from_bits(R::bits_shl52(R::to_bits(k + R::splat(SHIFT + 1023.0))))
}

/// `e^x`: 0 below about -745.1, `+inf` above about 709.8, NaN at NaN.
#[inline(always)]
pub(crate) fn exp<R: Real>(x: R) -> R {
    let xc = x.max(R::splat(-746.0)).min(R::splat(710.0));
    let kd = (xc * R::splat(INV_LN2) + R::splat(SHIFT)) - R::splat(SHIFT);
    let hi = xc - kd * R::splat(LN2_HI);
    let lo = kd * R::splat(LN2_LO);
    let r = hi - lo;
    let t = r * r;
    let c = r - t
        * (R::splat(P1)
            + t * (R::splat(P2) + t * (R::splat(P3) + t * (R::splat(P4) + t * R::splat(P5)))));
    let y = R::splat(1.0) - ((lo - (r * c) / (R::splat(2.0) - c)) - hi);
    // 2^k in two factors, so that subnormal results round once, in the last product.
    let k1 = (kd * R::splat(0.5)).floor();
    let y = y * pow2(k1) * pow2(kd - k1);
    let y = R::select(xc.lt(R::splat(-745.2)), R::splat(0.0), y);
    let y = R::select(
        R::splat(709.782_712_893_384).lt(xc),
        R::splat(f64::INFINITY),
        y,
    );
    R::select(x.is_nan(), x, y)
}

/// `x^y` as `exp(y ln x)`, for `x > 0`.
#[inline(always)]
pub(crate) fn powf<R: Real>(x: R, y: R) -> R {
    exp(y * ln(x))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> u64 {
        if a == b || (a.is_nan() && b.is_nan()) {
            return 0;
        }
        (a.to_bits() as i64).abs_diff(b.to_bits() as i64)
    }

    fn rng(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn within_one_ulp_of_libm() {
        let mut s = 7u64;
        let mut worst = [0u64; 3];
        for i in 0..200_000 {
            let u = rng(&mut s);
            // ln over many binades (and subnormals), exp over its whole range, ln_1p
            // over (-1, 1) and tiny arguments.
            let x = if i % 97 == 0 {
                u * 1e-310
            } else {
                (u * 1400.0 - 700.0).exp()
            };
            worst[0] = worst[0].max(ulps(ln(x), x.ln()));
            let e = u * 1490.0 - 745.0;
            worst[1] = worst[1].max(ulps(exp(e), e.exp()));
            let p = if i % 3 == 0 {
                (u - 0.5) * 1e-12
            } else {
                u * 2.0 - 1.0
            };
            worst[2] = worst[2].max(ulps(ln_1p(p), p.ln_1p()));
        }
        assert!(
            worst.iter().all(|&w| w <= 1),
            "worst ulps (ln, exp, ln_1p): {worst:?}"
        );
    }

    #[test]
    fn special_values() {
        assert_eq!(ln(0.0), f64::NEG_INFINITY);
        assert!(ln(-1.0).is_nan() && ln(f64::NAN).is_nan());
        assert_eq!(ln(f64::INFINITY), f64::INFINITY);
        assert_eq!(ln(1.0), 0.0);
        assert_eq!(ln_1p(-1.0), f64::NEG_INFINITY);
        assert!(ln_1p(-2.0).is_nan());
        assert_eq!(ln_1p(0.0), 0.0);
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert_eq!(exp(0.0), 1.0);
        assert!(exp(f64::NAN).is_nan());
        assert_eq!(exp(-1000.0), 0.0);
        assert!(exp(-744.0) > 0.0);
    }

    /// The vector `ln_libm` transcribes glibc's FMA `log`: equal to `f64::ln` on every
    /// argument the size draw's `erfinv` can take (all `2^24` uniforms) and on
    /// arguments over the whole range, near 1 and at the special values.
    #[cfg(all(target_arch = "x86_64", target_os = "linux", target_env = "gnu"))]
    #[test]
    #[cfg_attr(
        not(quadraster_host_avx2),
        ignore = "needs AVX2, which the build host lacks"
    )]
    fn avx2_ln_libm_equals_glibc_bit_for_bit() {
        if !crate::simd::SimdLevel::Avx2.is_supported() {
            panic!("built on a host with AVX2, run on a CPU without it");
        }
        let mut xs = Vec::with_capacity((1 << 24) + 400_000);
        for k in 0..1u32 << 24 {
            let v = k as f64 * (1.0 / 16_777_216.0);
            let x = -0.999 + 1.998 * v;
            xs.push((1.0 - x) * (1.0 + x));
        }
        let mut s = 5u64;
        for i in 0..400_000 {
            let u = rng(&mut s);
            xs.push(match i % 5 {
                0 => (u * 1400.0 - 700.0).exp(),
                1 => 0.9 + 0.2 * u,
                2 => 1.0 + (u - 0.5) * 1e-9,
                3 => u * 1e-310,
                _ => [
                    0.0,
                    -0.0,
                    -1.0,
                    1.0,
                    f64::NAN,
                    f64::INFINITY,
                    f64::MAX,
                    0.9375,
                ][i / 5 % 8],
            });
        }
        while xs.len() % 4 != 0 {
            xs.push(1.0);
        }
        let mut out = [0.0f64; 4];
        let mut bad = 0u32;
        for i in (0..xs.len()).step_by(4) {
            V4::load(&xs, i).ln_libm().store(&mut out, 0);
            for k in 0..4 {
                let want = xs[i + k].ln();
                if want.to_bits() != out[k].to_bits() && !(want.is_nan() && out[k].is_nan()) {
                    bad += 1;
                    assert!(bad < 10, "ln({:e}): {want:e} vs {:e}", xs[i + k], out[k]);
                }
            }
        }
        assert_eq!(bad, 0);
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    #[cfg_attr(
        not(quadraster_host_avx2),
        ignore = "needs AVX2, which the build host lacks"
    )]
    fn avx2_lanes_equal_the_scalar_bits() {
        if !crate::simd::SimdLevel::Avx2.is_supported() {
            panic!("built on a host with AVX2, run on a CPU without it");
        }
        let mut s = 11u64;
        let mut xs = vec![0.0f64; 4096];
        for (i, x) in xs.iter_mut().enumerate() {
            let u = rng(&mut s);
            *x = match i % 4 {
                0 => (u * 1400.0 - 700.0).exp(),
                1 => u * 1490.0 - 745.0,
                2 => u * 2.0 - 1.0,
                _ => [0.0, -0.0, -1.0, f64::NAN, f64::INFINITY, 1e-310][i / 4 % 6],
            };
        }
        let mut out = vec![0.0f64; 4096];
        for f in 0..4 {
            for i in (0..xs.len()).step_by(4) {
                let x = V4::load(&xs, i);
                let y = match f {
                    0 => ln(x),
                    1 => exp(x),
                    2 => ln_1p(x),
                    _ => powf(x, x),
                };
                y.store(&mut out, i);
            }
            for (i, &x) in xs.iter().enumerate() {
                let y: f64 = match f {
                    0 => ln(x),
                    1 => exp(x),
                    2 => ln_1p(x),
                    _ => powf(x, x),
                };
                assert_eq!(y.to_bits(), out[i].to_bits(), "function {f} at {x:e}");
            }
        }
    }
}
