//! `f32` lanes for the published kernel's cell draws (the example computes them in
//! `f32`): one trait, [`Real`], with a scalar form (`f32`, one lane) and an AVX2 form
//! (`V8`, eight lanes), and the transcendental
//! functions the draws need (`ln`, `exp`, `ln_1p`, `powf`) written once over it, so
//! that every lane width performs the same IEEE operations in the same order and
//! rounds to the same bits. [`Pair`] is two of a form side by side (each operation on
//! both halves in turn, so that two dependency chains overlap), and [`Pack`] moves a
//! lane set to the front (the sort of the cells by how their count is drawn).
//!
//! Only IEEE basic operations are used (`+ - * /`, `sqrt`, compares, selects, exact
//! `floor`/`ceil`, integer operations on the bits): no fused multiply-add (LLVM never
//! contracts `a * b + c`, Rust sets no fast-math flags, and the vector forms call no
//! FMA intrinsic), no reciprocal estimates, no libm. Comparisons are ordered and quiet
//! (false with a NaN), as `<` on `f32`.
//!
//! `ln` follows the reduction of fdlibm's `e_logf.c` (Sun Microsystems, as in FreeBSD
//! and musl: `x = 2^k (1 + f)`, `s = f / (2 + f)`, a degree-8 odd minimax polynomial
//! in `s`), `exp` that of `e_expf.c` (`x = k ln 2 + r`, a two-term Remez rational form
//! of `exp(r)`); `ln_1p(x)` is `ln(1 + x)` plus the rounding error of `1 + x` over
//! `1 + x`. Their errors against the correctly rounded value are measured by the test
//! below; `powf(x, y)` is `exp(y ln x)`, whose relative error grows as `|y ln x|` ulps.

use std::ops::{Add, Div, Mul, Sub};

use crate::shading::glints::footprint::{floor_f32, floor_f64};

/// Lanes that pack: one register's, whose lanes move to the front by one
/// permutation.
pub(crate) trait Pack: Real {
    /// A permutation that packs lanes to the front (see [`Pack::packed`]).
    type Perm: Copy;
    /// The permutation that moves the lanes of `m` to the front, in order, and
    /// their count.
    fn pack_of(m: Self::Mask) -> (Self::Perm, usize);
    /// The lanes permuted by `p` (the packed lanes first; the rest unspecified).
    fn packed(self, p: Self::Perm) -> Self;
    /// Lanes whose bit patterns are the integers `i, i + 1, .., i + LANES - 1` (an
    /// index carried through the lanes' moves and permutations).
    fn indices(i: u32) -> Self;
}

/// Two of `R`'s lane sets side by side, each operation on both halves in turn: two
/// independent dependency chains interleaved, for loops whose chain is long next to
/// their work (the sizes' `ln` and polynomial). Lane `k` of the pair is lane `k` of
/// the first half, then of the second.
#[derive(Clone, Copy)]
pub(crate) struct Pair<R>(pub R, pub R);

macro_rules! pair_op {
    ($tr:ident, $f:ident) => {
        impl<R: Real> $tr for Pair<R> {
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
    fn splat(x: f32) -> Self {
        Pair(R::splat(x), R::splat(x))
    }
    #[inline(always)]
    fn load(s: &[f32], i: usize) -> Self {
        Pair(R::load(s, i), R::load(s, i + R::LANES))
    }
    #[inline(always)]
    fn store(self, s: &mut [f32], i: usize) {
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
    fn not(m: Self::Mask) -> Self::Mask {
        (R::not(m.0), R::not(m.1))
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
    fn bits_add(b: Self::Bits, c: u32) -> Self::Bits {
        (R::bits_add(b.0, c), R::bits_add(b.1, c))
    }
    #[inline(always)]
    fn bits_and(b: Self::Bits, c: u32) -> Self::Bits {
        (R::bits_and(b.0, c), R::bits_and(b.1, c))
    }
    #[inline(always)]
    fn bits_or(b: Self::Bits, c: u32) -> Self::Bits {
        (R::bits_or(b.0, c), R::bits_or(b.1, c))
    }
    #[inline(always)]
    fn bits_shl23(b: Self::Bits) -> Self::Bits {
        (R::bits_shl23(b.0), R::bits_shl23(b.1))
    }
    #[inline(always)]
    fn bits_shr23(b: Self::Bits) -> Self::Bits {
        (R::bits_shr23(b.0), R::bits_shr23(b.1))
    }
    #[inline(always)]
    fn gather_rows(t: &[[f32; 4]], i: Self) -> [Self; 4] {
        let (a, b) = (R::gather_rows(t, i.0), R::gather_rows(t, i.1));
        std::array::from_fn(|c| Pair(a[c], b[c]))
    }
    #[inline(always)]
    fn floor1(x: f64) -> f64 {
        R::floor1(x)
    }
}

/// `f32` lanes: what the cell draws compute with.
pub(crate) trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// A lane set (true / false per lane).
    type Mask: Copy;
    /// The lanes' bit patterns, as 32-bit integers.
    type Bits: Copy;
    /// Lanes.
    const LANES: usize;
    fn splat(x: f32) -> Self;
    /// Lanes `i..i + LANES` of `s` (the caller keeps them in bounds).
    fn load(s: &[f32], i: usize) -> Self;
    /// Stores into lanes `i..i + LANES` of `s`.
    fn store(self, s: &mut [f32], i: usize);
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
    fn not(m: Self::Mask) -> Self::Mask;
    fn any(m: Self::Mask) -> bool;
    fn all(m: Self::Mask) -> bool;
    fn to_bits(self) -> Self::Bits;
    fn from_bits(b: Self::Bits) -> Self;
    fn bits_add(b: Self::Bits, c: u32) -> Self::Bits;
    fn bits_and(b: Self::Bits, c: u32) -> Self::Bits;
    fn bits_or(b: Self::Bits, c: u32) -> Self::Bits;
    fn bits_shl23(b: Self::Bits) -> Self::Bits;
    fn bits_shr23(b: Self::Bits) -> Self::Bits;
    /// The rows `t[i]` of the integer-valued lanes `i` (each in `0..t.len()`, the
    /// caller's bound), transposed: column `c` holds `t[i][c]` lane by lane.
    fn gather_rows(t: &[[f32; 4]], i: Self) -> [Self; 4];
    /// `floor` of one `f64` (the walk's), the fastest exact way at this width's level
    /// (a conversion on baseline x86-64, `roundsd` with SSE4.1).
    #[inline(always)]
    fn floor1(x: f64) -> f64 {
        floor_f64(x)
    }

    /// `f32::min(self, o)` where `self` is not NaN: `o` where `o < self`, else `self`
    /// (a NaN `o` leaves `self`).
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Self::select(o.lt(self), o, self)
    }
    /// `f32::max(self, o)` where `self` is not NaN: `o` where `self < o`, else `self`.
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        Self::select(self.lt(o), o, self)
    }
}

impl Real for f32 {
    type Mask = bool;
    type Bits = u32;
    const LANES: usize = 1;
    #[inline(always)]
    fn splat(x: f32) -> f32 {
        x
    }
    #[inline(always)]
    fn load(s: &[f32], i: usize) -> f32 {
        s[i]
    }
    #[inline(always)]
    fn store(self, s: &mut [f32], i: usize) {
        s[i] = self;
    }
    #[inline(always)]
    fn sqrt(self) -> f32 {
        f32::sqrt(self)
    }
    // Baseline x86-64 has no rounding instruction (`f32::floor` is a libm call there):
    // the exact conversion-based floor (sign of zero kept), and ceil(x) = -floor(-x).
    #[inline(always)]
    fn floor(self) -> f32 {
        floor_f32(self)
    }
    #[inline(always)]
    fn ceil(self) -> f32 {
        -floor_f32(-self)
    }
    #[inline(always)]
    fn lt(self, o: f32) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: f32) -> bool {
        self <= o
    }
    #[inline(always)]
    fn is_nan(self) -> bool {
        f32::is_nan(self)
    }
    #[inline(always)]
    fn select(m: bool, a: f32, b: f32) -> f32 {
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
    fn not(m: bool) -> bool {
        !m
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
    fn to_bits(self) -> u32 {
        f32::to_bits(self)
    }
    #[inline(always)]
    fn from_bits(b: u32) -> f32 {
        f32::from_bits(b)
    }
    #[inline(always)]
    fn bits_add(b: u32, c: u32) -> u32 {
        b.wrapping_add(c)
    }
    #[inline(always)]
    fn bits_and(b: u32, c: u32) -> u32 {
        b & c
    }
    #[inline(always)]
    fn bits_or(b: u32, c: u32) -> u32 {
        b | c
    }
    #[inline(always)]
    fn bits_shl23(b: u32) -> u32 {
        b << 23
    }
    #[inline(always)]
    fn bits_shr23(b: u32) -> u32 {
        b >> 23
    }
    #[inline(always)]
    fn gather_rows(t: &[[f32; 4]], i: f32) -> [f32; 4] {
        t.get(i as usize).copied().unwrap_or([0.0; 4])
    }
}

impl Pack for f32 {
    type Perm = ();
    #[inline(always)]
    fn pack_of(m: bool) -> ((), usize) {
        ((), m as usize)
    }
    #[inline(always)]
    fn packed(self, _: ()) -> f32 {
        self
    }
    #[inline(always)]
    fn indices(i: u32) -> f32 {
        f32::from_bits(i)
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use avx2::V8;

#[cfg(target_arch = "x86_64")]
mod avx2 {
    //! Safety: the intrinsics need AVX2 at run time. `V8` is private to the crate and
    //! used only inside the kernel that [`crate::simd::dispatch`] runs at `Avx2` or
    //! above (`super::super::cells`) and in tests that check the CPU first, so none
    //! runs on a CPU without AVX2.
    use super::Real;
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Sub};

    /// Per 8-bit lane mask, the indices of its set lanes in order, a nibble each
    /// (nibble `k`: the `k`-th set lane).
    const PACK8: [u32; 256] = {
        let mut t = [0u32; 256];
        let mut m = 0;
        while m < 256 {
            let (mut k, mut i) = (0, 0);
            while i < 8 {
                if (m >> i) & 1 == 1 {
                    t[m] |= (i as u32) << (4 * k);
                    k += 1;
                }
                i += 1;
            }
            m += 1;
        }
        t
    };

    /// Eight `f32` lanes in one AVX register.
    #[derive(Clone, Copy)]
    pub(crate) struct V8(__m256);

    macro_rules! binop {
        ($tr:ident, $f:ident, $intr:ident) => {
            impl $tr for V8 {
                type Output = V8;
                #[inline(always)]
                fn $f(self, o: V8) -> V8 {
                    // SAFETY: module docs.
                    unsafe { V8($intr(self.0, o.0)) }
                }
            }
        };
    }
    binop!(Add, add, _mm256_add_ps);
    binop!(Sub, sub, _mm256_sub_ps);
    binop!(Mul, mul, _mm256_mul_ps);
    binop!(Div, div, _mm256_div_ps);

    // SAFETY (every `unsafe` below): module docs; loads and stores are bounds-checked.
    impl Real for V8 {
        type Mask = __m256;
        type Bits = __m256i;
        const LANES: usize = 8;
        #[inline(always)]
        fn splat(x: f32) -> V8 {
            unsafe { V8(_mm256_set1_ps(x)) }
        }
        #[inline(always)]
        fn load(s: &[f32], i: usize) -> V8 {
            let s = &s[i..i + 8];
            unsafe { V8(_mm256_loadu_ps(s.as_ptr())) }
        }
        #[inline(always)]
        fn store(self, s: &mut [f32], i: usize) {
            let s = &mut s[i..i + 8];
            unsafe { _mm256_storeu_ps(s.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn sqrt(self) -> V8 {
            unsafe { V8(_mm256_sqrt_ps(self.0)) }
        }
        #[inline(always)]
        fn floor(self) -> V8 {
            unsafe { V8(_mm256_floor_ps(self.0)) }
        }
        #[inline(always)]
        fn ceil(self) -> V8 {
            unsafe { V8(_mm256_ceil_ps(self.0)) }
        }
        #[inline(always)]
        fn lt(self, o: V8) -> __m256 {
            unsafe { _mm256_cmp_ps::<_CMP_LT_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn le(self, o: V8) -> __m256 {
            unsafe { _mm256_cmp_ps::<_CMP_LE_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn is_nan(self) -> __m256 {
            unsafe { _mm256_cmp_ps::<_CMP_UNORD_Q>(self.0, self.0) }
        }
        #[inline(always)]
        fn select(m: __m256, a: V8, b: V8) -> V8 {
            unsafe { V8(_mm256_blendv_ps(b.0, a.0, m)) }
        }
        #[inline(always)]
        fn and(a: __m256, b: __m256) -> __m256 {
            unsafe { _mm256_and_ps(a, b) }
        }
        #[inline(always)]
        fn or(a: __m256, b: __m256) -> __m256 {
            unsafe { _mm256_or_ps(a, b) }
        }
        #[inline(always)]
        fn and_not(a: __m256, b: __m256) -> __m256 {
            unsafe { _mm256_andnot_ps(b, a) }
        }
        #[inline(always)]
        fn not(m: __m256) -> __m256 {
            unsafe { _mm256_xor_ps(m, _mm256_castsi256_ps(_mm256_set1_epi32(-1))) }
        }
        #[inline(always)]
        fn any(m: __m256) -> bool {
            unsafe { _mm256_movemask_ps(m) != 0 }
        }
        #[inline(always)]
        fn all(m: __m256) -> bool {
            unsafe { _mm256_movemask_ps(m) == 0xFF }
        }
        #[inline(always)]
        fn to_bits(self) -> __m256i {
            unsafe { _mm256_castps_si256(self.0) }
        }
        #[inline(always)]
        fn from_bits(b: __m256i) -> V8 {
            unsafe { V8(_mm256_castsi256_ps(b)) }
        }
        #[inline(always)]
        fn bits_add(b: __m256i, c: u32) -> __m256i {
            unsafe { _mm256_add_epi32(b, _mm256_set1_epi32(c as i32)) }
        }
        #[inline(always)]
        fn bits_and(b: __m256i, c: u32) -> __m256i {
            unsafe { _mm256_and_si256(b, _mm256_set1_epi32(c as i32)) }
        }
        #[inline(always)]
        fn bits_or(b: __m256i, c: u32) -> __m256i {
            unsafe { _mm256_or_si256(b, _mm256_set1_epi32(c as i32)) }
        }
        #[inline(always)]
        fn bits_shl23(b: __m256i) -> __m256i {
            unsafe { _mm256_slli_epi32::<23>(b) }
        }
        #[inline(always)]
        fn bits_shr23(b: __m256i) -> __m256i {
            unsafe { _mm256_srli_epi32::<23>(b) }
        }
        #[inline(always)]
        fn floor1(x: f64) -> f64 {
            x.floor()
        }
        #[inline(always)]
        fn gather_rows(t: &[[f32; 4]], i: V8) -> [V8; 4] {
            if t.is_empty() {
                return [V8::splat(0.0); 4];
            }
            unsafe {
                // Clamped into the table (NaN: 0), so that every row read is in it.
                let last = _mm256_set1_ps((t.len() - 1) as f32);
                let k = _mm256_min_ps(_mm256_max_ps(i.0, _mm256_setzero_ps()), last);
                // Eight row loads and a transpose, not four gathers: in a perf
                // profile of a ZK16 frame on Zen 3 the gathers drew about 7% of the
                // samples for 0.2% of the instructions.
                let mut k8 = [0i32; 8];
                _mm256_storeu_si256(k8.as_mut_ptr().cast(), _mm256_cvttps_epi32(k));
                let row = |j: usize| _mm_loadu_ps(t.as_ptr().add(k8[j] as usize).cast());
                let pair = |j: usize| {
                    _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(row(j)), row(j + 4))
                };
                let (a, b, c, d) = (pair(0), pair(1), pair(2), pair(3));
                let (ab_lo, ab_hi) = (_mm256_unpacklo_ps(a, b), _mm256_unpackhi_ps(a, b));
                let (cd_lo, cd_hi) = (_mm256_unpacklo_ps(c, d), _mm256_unpackhi_ps(c, d));
                let col = |x: __m256, y: __m256, hi: bool| {
                    let (x, y) = (_mm256_castps_pd(x), _mm256_castps_pd(y));
                    V8(_mm256_castpd_ps(if hi {
                        _mm256_unpackhi_pd(x, y)
                    } else {
                        _mm256_unpacklo_pd(x, y)
                    }))
                };
                [
                    col(ab_lo, cd_lo, false),
                    col(ab_lo, cd_lo, true),
                    col(ab_hi, cd_hi, false),
                    col(ab_hi, cd_hi, true),
                ]
            }
        }
    }

    // SAFETY (every `unsafe` below): module docs.
    impl super::Pack for V8 {
        type Perm = __m256i;
        #[inline(always)]
        fn pack_of(m: __m256) -> (__m256i, usize) {
            let bits = unsafe { _mm256_movemask_ps(m) } as usize & 0xFF;
            // `vpermps` reads the low three bits of each index: nibble `k` of the
            // entry, shifted down to lane `k`.
            let nibbles = unsafe { _mm256_set1_epi32(PACK8[bits] as i32) };
            let shifts = unsafe { _mm256_setr_epi32(0, 4, 8, 12, 16, 20, 24, 28) };
            (
                unsafe { _mm256_srlv_epi32(nibbles, shifts) },
                bits.count_ones() as usize,
            )
        }
        #[inline(always)]
        fn packed(self, p: __m256i) -> V8 {
            unsafe { V8(_mm256_permutevar8x32_ps(self.0, p)) }
        }
        #[inline(always)]
        fn indices(i: u32) -> V8 {
            unsafe {
                let iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
                let i = _mm256_set1_epi32(i as i32);
                V8(_mm256_castsi256_ps(_mm256_add_epi32(iota, i)))
            }
        }
    }
}

// e_logf.c's constants: ln 2 in two parts (the high one with trailing zeros, so that
// `k ln2_hi` is exact) and the minimax coefficients.
const LN2_HI: f32 = f32::from_bits(0x3f31_7180);
const LN2_LO: f32 = f32::from_bits(0x3717_f7d1);
const LG1: f32 = 0xaa_aaaa as f32 / 16_777_216.0;
const LG2: f32 = 0xcc_ce13 as f32 / 33_554_432.0;
const LG3: f32 = 0x91_e9ee as f32 / 33_554_432.0;
const LG4: f32 = 0xf8_9e26 as f32 / 67_108_864.0;
/// `2^23`, and the bits that make an integer `e < 2^23` a float: `bits(2^23) | e`.
const TWO23: f32 = 8_388_608.0;
/// `1.5 * 2^23`: adding it rounds a float of magnitude below `2^22` to an integer.
const SHIFT: f32 = 12_582_912.0;
/// `sqrt(2) / 2`'s bits: the reduction puts `1 + f` in `[sqrt(2)/2, sqrt(2))`.
const SQRT_HALF_BITS: u32 = 0x3f35_04f3;
const ONE_BITS: u32 = 0x3f80_0000;
const MANTISSA: u32 = 0x007f_ffff;

/// `x = 2^k m`, `m` in `[sqrt(2)/2, sqrt(2))` of a positive normal `x`: `(m, k)`.
#[inline(always)]
fn reduce<R: Real>(x: R) -> (R, R) {
    let t = R::bits_add(R::to_bits(x), ONE_BITS - SQRT_HALF_BITS);
    // The biased exponent as a float: bits(2^23) | e is 2^23 + e.
    let e = R::from_bits(R::bits_or(R::bits_shr23(t), TWO23.to_bits())) - R::splat(TWO23);
    let m = R::from_bits(R::bits_add(R::bits_and(t, MANTISSA), SQRT_HALF_BITS));
    (m, e - R::splat(127.0))
}

/// The natural logarithm: `-inf` at 0, NaN below 0 and at NaN, `+inf` at `+inf`.
#[inline(always)]
pub(crate) fn ln<R: Real>(x: R) -> R {
    // Subnormals are scaled by 2^25 first.
    let tiny = x.lt(R::splat(f32::MIN_POSITIVE));
    let xs = R::select(tiny, x * R::splat(33_554_432.0), x);
    let (m, k) = reduce(xs);
    let k = R::select(tiny, k - R::splat(25.0), k);
    let f = m - R::splat(1.0);
    let s = f / (R::splat(2.0) + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (R::splat(LG2) + w * R::splat(LG4));
    let t2 = z * (R::splat(LG1) + w * R::splat(LG3));
    let r = t2 + t1;
    let hfsq = R::splat(0.5) * f * f;
    let y = s * (hfsq + r) + k * R::splat(LN2_LO) - hfsq + f + k * R::splat(LN2_HI);
    let y = R::select(x.le(R::splat(0.0)), R::splat(f32::NEG_INFINITY), y);
    let y = R::select(x.lt(R::splat(0.0)), R::splat(f32::NAN), y);
    let y = R::select(R::splat(f32::MAX).lt(x), x, y);
    R::select(x.is_nan(), x, y)
}

/// `ln(1 + x)`, accurate for small `x`: `ln(u)` of `u = 1 + x` plus the rounding
/// error of the sum over `u` (`(x - (u - 1)) / u`); `-inf` at -1, NaN below -1.
#[inline(always)]
pub(crate) fn ln_1p<R: Real>(x: R) -> R {
    let one = R::splat(1.0);
    let u = one + x;
    let y = ln(u) + (x - (u - one)) / u;
    let y = R::select(x.le(R::splat(-1.0)), R::splat(f32::NEG_INFINITY), y);
    let y = R::select(x.lt(R::splat(-1.0)), R::splat(f32::NAN), y);
    let y = R::select(R::splat(f32::MAX).lt(x), x, y);
    R::select(x.is_nan(), x, y)
}

// e_expf.c's constants.
const INV_LN2: f32 = f32::from_bits(0x3fb8_aa3b);
const EXP_LN2_HI: f32 = f32::from_bits(0x3f31_7200);
const EXP_LN2_LO: f32 = f32::from_bits(0x35bf_be8e);
const P1: f32 = 0xaa_aa8f as f32 / 67_108_864.0;
const P2: f32 = -(0xb5_5215 as f32) / 4_294_967_296.0;

/// `2^k` of an integer-valued `k` in `[-126, 127]`.
#[inline(always)]
fn pow2<R: Real>(k: R) -> R {
    R::from_bits(R::bits_shl23(R::to_bits(k + R::splat(SHIFT + 127.0))))
}

/// `e^x`: 0 below about -103.97, `+inf` above about 88.72, NaN at NaN.
#[inline(always)]
pub(crate) fn exp<R: Real>(x: R) -> R {
    let xc = x.max(R::splat(-104.0)).min(R::splat(89.0));
    let kd = (xc * R::splat(INV_LN2) + R::splat(SHIFT)) - R::splat(SHIFT);
    let hi = xc - kd * R::splat(EXP_LN2_HI);
    let lo = kd * R::splat(EXP_LN2_LO);
    let r = hi - lo;
    let t = r * r;
    let c = r - t * (R::splat(P1) + t * R::splat(P2));
    let y = R::splat(1.0) + ((r * c / (R::splat(2.0) - c) - lo) + hi);
    // 2^k in two factors, so that subnormal results round once, in the last product.
    let k1 = (kd * R::splat(0.5)).floor();
    let y = y * pow2(k1) * pow2(kd - k1);
    let y = R::select(xc.lt(R::splat(-103.98)), R::splat(0.0), y);
    let y = R::select(R::splat(88.722_84).lt(xc), R::splat(f32::INFINITY), y);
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

    /// Units in the last place of `a` from the exact `b` (an `f64`), in `a`'s binade.
    fn ulps(a: f32, b: f64) -> f64 {
        if (a as f64) == b || (a.is_nan() && b.is_nan()) {
            return 0.0;
        }
        if !b.is_finite() || !a.is_finite() {
            return f64::INFINITY;
        }
        let ulp = (f32::from_bits(a.abs().to_bits() + 1) - a.abs()) as f64;
        (a as f64 - b).abs() / ulp.max(f32::from_bits(1) as f64)
    }

    fn rng(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The errors against libm's `f64` functions (within an `f64` ulp of exact, far
    /// below an `f32` ulp): `ln` and `exp` within one `f32` ulp, `ln_1p` two.
    #[test]
    fn within_an_ulp_or_two_of_exact() {
        let mut s = 7u64;
        let mut worst = [0f64; 3];
        for i in 0..400_000 {
            let u = rng(&mut s);
            // ln over every binade (and subnormals), exp over its range, ln_1p over
            // (-1, 1) and tiny arguments.
            let x = if i % 97 == 0 {
                (u * 1e-39) as f32
            } else {
                (u * 176.0 - 88.0).exp() as f32
            };
            worst[0] = worst[0].max(ulps(ln(x), (x as f64).ln()));
            let e = (u * 190.0 - 102.0) as f32;
            worst[1] = worst[1].max(ulps(exp(e), (e as f64).exp()));
            let p = if i % 3 == 0 {
                ((u - 0.5) * 1e-6) as f32
            } else {
                (u * 1.999 - 0.9995) as f32
            };
            worst[2] = worst[2].max(ulps(ln_1p(p), (p as f64).ln_1p()));
        }
        eprintln!("worst ulps (ln, exp, ln_1p): {worst:?}");
        assert!(
            worst[0] <= 1.0 && worst[1] <= 1.0 && worst[2] <= 2.0,
            "worst ulps (ln, exp, ln_1p): {worst:?}"
        );
    }

    #[test]
    fn special_values() {
        assert_eq!(ln(0.0f32), f32::NEG_INFINITY);
        assert!(ln(-1.0f32).is_nan() && ln(f32::NAN).is_nan());
        assert_eq!(ln(f32::INFINITY), f32::INFINITY);
        assert_eq!(ln(1.0f32), 0.0);
        assert_eq!(ln_1p(-1.0f32), f32::NEG_INFINITY);
        assert!(ln_1p(-2.0f32).is_nan());
        assert_eq!(ln_1p(0.0f32), 0.0);
        assert_eq!(ln_1p(1e-30f32), 1e-30);
        assert_eq!(exp(f32::NEG_INFINITY), 0.0);
        assert_eq!(exp(f32::INFINITY), f32::INFINITY);
        assert_eq!(exp(0.0f32), 1.0);
        assert!(exp(f32::NAN).is_nan());
        assert_eq!(exp(-200.0f32), 0.0);
        assert!(exp(-103.0f32) > 0.0);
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
        let mut xs = vec![0.0f32; 1 << 16];
        for (i, x) in xs.iter_mut().enumerate() {
            let u = rng(&mut s);
            *x = match i % 4 {
                0 => (u * 176.0 - 88.0).exp() as f32,
                1 => (u * 200.0 - 105.0) as f32,
                2 => (u * 2.0 - 1.0) as f32,
                _ => [0.0, -0.0, -1.0, f32::NAN, f32::INFINITY, 1e-40][i / 4 % 6],
            };
        }
        let mut out = vec![0.0f32; xs.len()];
        for f in 0..4 {
            for i in (0..xs.len()).step_by(8) {
                let x = V8::load(&xs, i);
                let y = match f {
                    0 => ln(x),
                    1 => exp(x),
                    2 => ln_1p(x),
                    _ => powf(x, x),
                };
                y.store(&mut out, i);
            }
            for (i, &x) in xs.iter().enumerate() {
                let y: f32 = match f {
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
