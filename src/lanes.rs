//! Lane widths: one quad ([`F4`]) or two quads side by side ([`F8`]), and the [`Lanes`]
//! trait that the built-in shading code is generic over.
//!
//! A user's fragment shader sees one quad at a time in [`F4`]s, as a GPU's quad does.
//! But a 2x2 quad fills only half of an AVX2 register: shaded one quad at a time, the
//! built-in material ran 4 lanes wide where lavapipe runs 8 (it packs two quads per
//! 256-bit register). So the rasterizer may hand a shader two quads at once
//! ([`crate::quad::FragmentShader::shade_pair`]), and the standard shader runs its
//! arithmetic on [`F8`]s: lanes 0-3 are the first quad's (in quad lane order), 4-7 the
//! second's. Derivatives difference within each quad, never across the two, so every
//! lane computes exactly the operations it computes alone and the images do not change
//! by a bit (`tests/quad_pairs.rs` checks `shade_pair` against `shade`, the goldens and
//! `tests/simd_paths.rs` the whole frames).
//!
//! Everything here is lane-wise IEEE arithmetic written out per lane (no `array::from_fn`
//! closures, which LLVM does not always inline into the [`crate::simd`] copies), so it
//! compiles to one `ymm` instruction per operation where AVX2 is enabled and to two
//! `xmm` ones elsewhere.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

use crate::quad::{Derivatives, LaneMask, F4};

/// A set of lanes of a lane type: a bit per lane.
pub trait LaneSet:
    Copy + Debug + PartialEq + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self>
{
    /// Every lane.
    const ALL: Self;
    /// Whether no lane is in the set.
    fn is_empty(self) -> bool;
    /// Whether lane `i` is in the set.
    fn contains(self, i: usize) -> bool;
}

impl LaneSet for LaneMask {
    const ALL: LaneMask = LaneMask::ALL;
    #[inline(always)]
    fn is_empty(self) -> bool {
        LaneMask::is_empty(self)
    }
    #[inline(always)]
    fn contains(self, i: usize) -> bool {
        LaneMask::contains(self, i)
    }
}

/// One `f32` per lane, for a whole number of quads: the values shading code computes
/// with. Implemented by [`F4`] (one quad) and [`F8`] (two).
pub trait Lanes:
    Copy
    + Debug
    + Default
    + PartialEq
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f32, Output = Self>
    + Sub<f32, Output = Self>
    + Mul<f32, Output = Self>
    + Div<f32, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + Derivatives
{
    /// A set of these lanes.
    type Mask: LaneSet;
    /// Number of lanes (4 a quad).
    const WIDTH: usize;
    /// All lanes zero.
    const ZERO: Self;
    /// All lanes one.
    const ONE: Self;
    /// The same value in every lane.
    fn splat(v: f32) -> Self;
    /// Lane `i`.
    fn lane(self, i: usize) -> f32;
    /// Applies `f` to every lane.
    fn map(self, f: impl Fn(f32) -> f32) -> Self;
    /// Combines two values lane by lane.
    fn zip(self, o: Self, f: impl Fn(f32, f32) -> f32) -> Self;
    /// Combines three values lane by lane.
    fn zip3(self, b: Self, c: Self, f: impl Fn(f32, f32, f32) -> f32) -> Self;
    fn abs(self) -> Self;
    fn sqrt(self) -> Self;
    /// `f32::min` lane by lane (a NaN lane takes the other operand).
    fn min(self, o: Self) -> Self;
    /// `f32::max` lane by lane.
    fn max(self, o: Self) -> Self;
    /// `max(lo).min(hi)` lane by lane.
    fn clamp(self, lo: f32, hi: f32) -> Self;
    /// Clamps to `[0, 1]` (HLSL `saturate`).
    fn saturate(self) -> Self {
        self.clamp(0.0, 1.0)
    }
    /// Lanes where `mask` is set take `a`, the others `b`.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// Lanes where `self < o`.
    fn lt(self, o: Self) -> Self::Mask;
    /// Lanes where `self > o`.
    fn gt(self, o: Self) -> Self::Mask {
        o.lt(self)
    }
    /// Lanes whose value is finite.
    fn finite_mask(self) -> Self::Mask;
}

impl Lanes for F4 {
    type Mask = LaneMask;
    const WIDTH: usize = 4;
    const ZERO: F4 = F4::ZERO;
    const ONE: F4 = F4::ONE;
    #[inline(always)]
    fn splat(v: f32) -> F4 {
        F4::splat(v)
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f32 {
        self.0[i]
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f32) -> f32) -> F4 {
        F4::map(self, f)
    }
    #[inline(always)]
    fn zip(self, o: F4, f: impl Fn(f32, f32) -> f32) -> F4 {
        F4::zip(self, o, f)
    }
    #[inline(always)]
    fn zip3(self, b: F4, c: F4, f: impl Fn(f32, f32, f32) -> f32) -> F4 {
        let (a, b, c) = (self.0, b.0, c.0);
        F4([
            f(a[0], b[0], c[0]),
            f(a[1], b[1], c[1]),
            f(a[2], b[2], c[2]),
            f(a[3], b[3], c[3]),
        ])
    }
    #[inline(always)]
    fn abs(self) -> F4 {
        F4::abs(self)
    }
    #[inline(always)]
    fn sqrt(self) -> F4 {
        F4::sqrt(self)
    }
    #[inline(always)]
    fn min(self, o: F4) -> F4 {
        F4::min(self, o)
    }
    #[inline(always)]
    fn max(self, o: F4) -> F4 {
        F4::max(self, o)
    }
    #[inline(always)]
    fn clamp(self, lo: f32, hi: f32) -> F4 {
        F4::clamp(self, lo, hi)
    }
    #[inline(always)]
    fn select(mask: LaneMask, a: F4, b: F4) -> F4 {
        F4::select(mask, a, b)
    }
    #[inline(always)]
    fn lt(self, o: F4) -> LaneMask {
        F4::lt(self, o)
    }
    #[inline(always)]
    fn finite_mask(self) -> LaneMask {
        F4::finite_mask(self)
    }
}

/// The lanes of two quads: bits 0-3 the first quad's lanes, 4-7 the second's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct PairMask(pub u8);

impl PairMask {
    /// The two quads' masks side by side.
    #[inline(always)]
    pub fn join(a: LaneMask, b: LaneMask) -> PairMask {
        PairMask((a.0 & 0xF) | (b.0 & 0xF) << 4)
    }
    /// The first and the second quad's lanes.
    #[inline(always)]
    pub fn split(self) -> (LaneMask, LaneMask) {
        (LaneMask(self.0 & 0xF), LaneMask(self.0 >> 4))
    }
}

impl LaneSet for PairMask {
    const ALL: PairMask = PairMask(0xFF);
    #[inline(always)]
    fn is_empty(self) -> bool {
        self.0 == 0
    }
    #[inline(always)]
    fn contains(self, i: usize) -> bool {
        self.0 >> i & 1 != 0
    }
}
impl Not for PairMask {
    type Output = PairMask;
    #[inline(always)]
    fn not(self) -> PairMask {
        PairMask(!self.0)
    }
}
impl BitAnd for PairMask {
    type Output = PairMask;
    #[inline(always)]
    fn bitand(self, o: PairMask) -> PairMask {
        PairMask(self.0 & o.0)
    }
}
impl BitOr for PairMask {
    type Output = PairMask;
    #[inline(always)]
    fn bitor(self, o: PairMask) -> PairMask {
        PairMask(self.0 | o.0)
    }
}

/// One `f32` per lane of two quads: lanes 0-3 the first quad's, 4-7 the second's.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C, align(32))]
pub struct F8(pub [f32; 8]);

/// `[f(0), ..., f(7)]` written out.
macro_rules! lanes8 {
    ($i:ident => $e:expr) => {{
        F8([
            {
                let $i = 0;
                $e
            },
            {
                let $i = 1;
                $e
            },
            {
                let $i = 2;
                $e
            },
            {
                let $i = 3;
                $e
            },
            {
                let $i = 4;
                $e
            },
            {
                let $i = 5;
                $e
            },
            {
                let $i = 6;
                $e
            },
            {
                let $i = 7;
                $e
            },
        ])
    }};
}

impl F8 {
    /// The two quads' values side by side.
    #[inline(always)]
    pub fn join(a: F4, b: F4) -> F8 {
        let (a, b) = (a.0, b.0);
        F8([a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3]])
    }
    /// The first and the second quad's values.
    #[inline(always)]
    pub fn split(self) -> (F4, F4) {
        let a = self.0;
        (F4([a[0], a[1], a[2], a[3]]), F4([a[4], a[5], a[6], a[7]]))
    }
}

impl Lanes for F8 {
    type Mask = PairMask;
    const WIDTH: usize = 8;
    const ZERO: F8 = F8([0.0; 8]);
    const ONE: F8 = F8([1.0; 8]);
    #[inline(always)]
    fn splat(v: f32) -> F8 {
        F8([v; 8])
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f32 {
        self.0[i]
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f32) -> f32) -> F8 {
        let a = self.0;
        lanes8!(i => f(a[i]))
    }
    #[inline(always)]
    fn zip(self, o: F8, f: impl Fn(f32, f32) -> f32) -> F8 {
        let (a, b) = (self.0, o.0);
        lanes8!(i => f(a[i], b[i]))
    }
    #[inline(always)]
    fn zip3(self, b: F8, c: F8, f: impl Fn(f32, f32, f32) -> f32) -> F8 {
        let (a, b, c) = (self.0, b.0, c.0);
        lanes8!(i => f(a[i], b[i], c[i]))
    }
    #[inline(always)]
    fn abs(self) -> F8 {
        let a = self.0;
        lanes8!(i => a[i].abs())
    }
    #[inline(always)]
    fn sqrt(self) -> F8 {
        let a = self.0;
        lanes8!(i => a[i].sqrt())
    }
    #[inline(always)]
    fn min(self, o: F8) -> F8 {
        let (a, b) = (self.0, o.0);
        lanes8!(i => a[i].min(b[i]))
    }
    #[inline(always)]
    fn max(self, o: F8) -> F8 {
        let (a, b) = (self.0, o.0);
        lanes8!(i => a[i].max(b[i]))
    }
    #[inline(always)]
    fn clamp(self, lo: f32, hi: f32) -> F8 {
        let a = self.0;
        lanes8!(i => a[i].max(lo).min(hi))
    }
    #[inline(always)]
    fn select(mask: PairMask, a: F8, b: F8) -> F8 {
        let (x, y) = (a.0, b.0);
        lanes8!(i => if mask.0 >> i & 1 != 0 { x[i] } else { y[i] })
    }
    #[inline(always)]
    fn lt(self, o: F8) -> PairMask {
        let (a, b) = (self.0, o.0);
        let mut m = 0u8;
        for i in 0..8 {
            m |= ((a[i] < b[i]) as u8) << i;
        }
        PairMask(m)
    }
    #[inline(always)]
    fn finite_mask(self) -> PairMask {
        let a = self.0;
        let mut m = 0u8;
        for (i, v) in a.iter().enumerate() {
            m |= (v.is_finite() as u8) << i;
        }
        PairMask(m)
    }
}

macro_rules! f8_binop {
    ($tr:ident, $f:ident, $op:tt, $tra:ident, $fa:ident) => {
        impl $tr for F8 {
            type Output = F8;
            #[inline(always)]
            fn $f(self, o: F8) -> F8 {
                let (a, b) = (self.0, o.0);
                lanes8!(i => a[i] $op b[i])
            }
        }
        impl $tr<f32> for F8 {
            type Output = F8;
            #[inline(always)]
            fn $f(self, o: f32) -> F8 {
                self $op F8::splat(o)
            }
        }
        impl $tr<F8> for f32 {
            type Output = F8;
            #[inline(always)]
            fn $f(self, o: F8) -> F8 {
                F8::splat(self) $op o
            }
        }
        impl $tra for F8 {
            #[inline(always)]
            fn $fa(&mut self, o: F8) {
                *self = *self $op o;
            }
        }
    };
}
f8_binop!(Add, add, +, AddAssign, add_assign);
f8_binop!(Sub, sub, -, SubAssign, sub_assign);
f8_binop!(Mul, mul, *, MulAssign, mul_assign);
impl Div for F8 {
    type Output = F8;
    #[inline(always)]
    fn div(self, o: F8) -> F8 {
        let (a, b) = (self.0, o.0);
        lanes8!(i => a[i] / b[i])
    }
}
impl Div<f32> for F8 {
    type Output = F8;
    #[inline(always)]
    fn div(self, o: f32) -> F8 {
        self / F8::splat(o)
    }
}
impl Div<F8> for f32 {
    type Output = F8;
    #[inline(always)]
    fn div(self, o: F8) -> F8 {
        F8::splat(self) / o
    }
}
impl Neg for F8 {
    type Output = F8;
    #[inline(always)]
    fn neg(self) -> F8 {
        let a = self.0;
        lanes8!(i => -a[i])
    }
}

/// Each quad's derivatives, from its own four lanes (as [`F4`]'s).
impl Derivatives for F8 {
    #[inline(always)]
    fn ddx_fine(self) -> F8 {
        let p = self.0;
        let (t0, b0, t1, b1) = (p[1] - p[0], p[3] - p[2], p[5] - p[4], p[7] - p[6]);
        F8([t0, t0, b0, b0, t1, t1, b1, b1])
    }
    #[inline(always)]
    fn ddy_fine(self) -> F8 {
        let p = self.0;
        let (l0, r0, l1, r1) = (p[2] - p[0], p[3] - p[1], p[6] - p[4], p[7] - p[5]);
        F8([l0, r0, l0, r0, l1, r1, l1, r1])
    }
    #[inline(always)]
    fn ddx_coarse(self) -> F8 {
        let p = self.0;
        let (d0, d1) = (p[1] - p[0], p[5] - p[4]);
        F8([d0, d0, d0, d0, d1, d1, d1, d1])
    }
    #[inline(always)]
    fn ddy_coarse(self) -> F8 {
        let p = self.0;
        let (d0, d1) = (p[2] - p[0], p[6] - p[4]);
        F8([d0, d0, d0, d0, d1, d1, d1, d1])
    }
    #[inline(always)]
    fn abs_sum(a: F8, b: F8) -> F8 {
        Lanes::abs(a) + Lanes::abs(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pair_derivatives_are_each_quads_own() {
        let a = F4::new(1.0, 3.0, 7.0, 15.0);
        let b = F4::new(-2.0, 5.0, 0.5, 100.0);
        let p = F8::join(a, b);
        for (got, want) in [
            (p.ddx_fine(), (a.ddx_fine(), b.ddx_fine())),
            (p.ddy_fine(), (a.ddy_fine(), b.ddy_fine())),
            (p.ddx_coarse(), (a.ddx_coarse(), b.ddx_coarse())),
            (p.ddy_coarse(), (a.ddy_coarse(), b.ddy_coarse())),
            (p.fwidth(), (a.fwidth(), b.fwidth())),
        ] {
            assert_eq!(got.split(), want);
        }
    }

    #[test]
    fn masks_and_selects_split_by_quad() {
        let m = PairMask::join(LaneMask(0b0101), LaneMask(0b1100));
        assert_eq!(m.split(), (LaneMask(0b0101), LaneMask(0b1100)));
        let (a, b) = (F8::splat(1.0), F8::ZERO);
        let s = F8::select(m, a, b).split();
        assert_eq!(s.0, F4::select(LaneMask(0b0101), F4::ONE, F4::ZERO));
        assert_eq!(s.1, F4::select(LaneMask(0b1100), F4::ONE, F4::ZERO));
        let x = F8::join(F4::new(0.0, f32::NAN, 1.0, f32::INFINITY), F4::splat(-1.0));
        assert_eq!(x.finite_mask(), PairMask(0b1111_0101));
        assert_eq!(x.lt(F8::splat(0.5)), PairMask(0b1111_0001));
        assert_eq!(!PairMask(0b1111_0001), PairMask(0b0000_1110));
    }
}
