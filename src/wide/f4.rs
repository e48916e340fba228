//! [`F4`]: one `f32` per lane of a quad, and [`LaneMask`], a set of a quad's lanes.
//!
//! Plain `[f32; 4]` arrays with element-wise operators: the compiler vectorises them to
//! one SSE register, and because Rust never contracts `a * b + c` into a fused
//! multiply-add on its own, every lane rounds exactly as the scalar code would, on every
//! machine and in debug and release builds alike.

use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

/// A set of lanes of a quad: bit `i` is lane `i` (0 = TL, 1 = TR, 2 = BL, 3 = BR).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct LaneMask(pub u8);

impl LaneMask {
    /// No lane.
    pub const NONE: LaneMask = LaneMask(0);
    /// All four lanes.
    pub const ALL: LaneMask = LaneMask(0xF);

    /// Whether lane `i` is in the set.
    #[inline]
    pub fn contains(self, lane: usize) -> bool {
        self.0 >> lane & 1 != 0
    }
    /// Whether the set is empty.
    #[inline]
    pub fn is_empty(self) -> bool {
        self.0 & 0xF == 0
    }
    /// Number of lanes in the set.
    #[inline]
    pub fn count(self) -> u32 {
        (self.0 & 0xF).count_ones()
    }
    /// Lane `i` as a one-lane mask.
    #[inline]
    pub fn lane(i: usize) -> LaneMask {
        LaneMask(1 << i)
    }
    /// The lanes as booleans.
    #[inline]
    pub fn to_array(self) -> [bool; 4] {
        [
            self.contains(0),
            self.contains(1),
            self.contains(2),
            self.contains(3),
        ]
    }
}

impl Not for LaneMask {
    type Output = LaneMask;
    #[inline]
    fn not(self) -> LaneMask {
        LaneMask(!self.0 & 0xF)
    }
}
impl BitAnd for LaneMask {
    type Output = LaneMask;
    #[inline]
    fn bitand(self, o: LaneMask) -> LaneMask {
        LaneMask(self.0 & o.0)
    }
}
impl BitOr for LaneMask {
    type Output = LaneMask;
    #[inline]
    fn bitor(self, o: LaneMask) -> LaneMask {
        LaneMask(self.0 | o.0)
    }
}

/// One `f32` per lane of a quad.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C, align(16))]
pub struct F4(pub [f32; 4]);

macro_rules! lanewise {
    ($self:ident, $f:expr) => {{
        let a = $self.0;
        let f = $f;
        F4([f(a[0]), f(a[1]), f(a[2]), f(a[3])])
    }};
}

impl F4 {
    /// All lanes zero.
    pub const ZERO: F4 = F4([0.0; 4]);
    /// All lanes one.
    pub const ONE: F4 = F4([1.0; 4]);

    /// Lanes in order TL, TR, BL, BR.
    #[inline]
    pub const fn new(tl: f32, tr: f32, bl: f32, br: f32) -> F4 {
        F4([tl, tr, bl, br])
    }
    /// The same value in every lane (a uniform).
    #[inline]
    pub const fn splat(v: f32) -> F4 {
        F4([v; 4])
    }
    /// Lane `i`.
    #[inline]
    pub fn lane(self, i: usize) -> f32 {
        self.0[i]
    }
    /// Applies `f` to every lane.
    #[inline]
    pub fn map(self, f: impl Fn(f32) -> f32) -> F4 {
        lanewise!(self, f)
    }
    /// Combines two values lane by lane.
    #[inline]
    pub fn zip(self, o: F4, f: impl Fn(f32, f32) -> f32) -> F4 {
        let (a, b) = (self.0, o.0);
        F4([f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])])
    }
    /// Absolute value per lane.
    #[inline]
    pub fn abs(self) -> F4 {
        lanewise!(self, f32::abs)
    }
    /// Square root per lane.
    #[inline]
    pub fn sqrt(self) -> F4 {
        lanewise!(self, f32::sqrt)
    }
    /// `1 / x` per lane.
    #[inline]
    pub fn recip(self) -> F4 {
        lanewise!(self, |x: f32| 1.0 / x)
    }
    /// Floor per lane.
    #[inline]
    pub fn floor(self) -> F4 {
        lanewise!(self, f32::floor)
    }
    /// `x - floor(x)` per lane.
    #[inline]
    pub fn fract(self) -> F4 {
        lanewise!(self, |x: f32| x - x.floor())
    }
    /// `e^x` per lane.
    #[inline]
    pub fn exp(self) -> F4 {
        lanewise!(self, f32::exp)
    }
    /// `log2(x)` per lane.
    #[inline]
    pub fn log2(self) -> F4 {
        lanewise!(self, f32::log2)
    }
    /// `x^e` per lane.
    #[inline]
    pub fn powf(self, e: f32) -> F4 {
        lanewise!(self, |x: f32| x.powf(e))
    }
    /// Sine per lane.
    #[inline]
    pub fn sin(self) -> F4 {
        lanewise!(self, f32::sin)
    }
    /// Cosine per lane.
    #[inline]
    pub fn cos(self) -> F4 {
        lanewise!(self, f32::cos)
    }
    /// Lane-wise minimum.
    #[inline]
    pub fn min(self, o: F4) -> F4 {
        self.zip(o, f32::min)
    }
    /// Lane-wise maximum.
    #[inline]
    pub fn max(self, o: F4) -> F4 {
        self.zip(o, f32::max)
    }
    /// Clamps every lane to `[lo, hi]`.
    #[inline]
    pub fn clamp(self, lo: f32, hi: f32) -> F4 {
        lanewise!(self, |x: f32| x.max(lo).min(hi))
    }
    /// Clamps every lane to `[0, 1]` (HLSL `saturate`).
    #[inline]
    pub fn saturate(self) -> F4 {
        self.clamp(0.0, 1.0)
    }
    /// `self + (o - self) * t`, lane by lane.
    #[inline]
    pub fn lerp(self, o: F4, t: F4) -> F4 {
        self + (o - self) * t
    }
    /// Lanes where `mask` is set take `self`, the others `other`.
    #[inline]
    pub fn select(mask: LaneMask, a: F4, b: F4) -> F4 {
        F4(std::array::from_fn(|i| {
            if mask.contains(i) {
                a.0[i]
            } else {
                b.0[i]
            }
        }))
    }
    /// Lanes where `self < o`.
    #[inline]
    pub fn lt(self, o: F4) -> LaneMask {
        LaneMask((0..4).fold(0, |m, i| m | ((self.0[i] < o.0[i]) as u8) << i))
    }
    /// Lanes where `self > o`.
    #[inline]
    pub fn gt(self, o: F4) -> LaneMask {
        o.lt(self)
    }
    /// Lanes whose value is finite (neither NaN nor infinite).
    #[inline]
    pub fn finite_mask(self) -> LaneMask {
        LaneMask((0..4).fold(0, |m, i| m | (self.0[i].is_finite() as u8) << i))
    }
}

macro_rules! f4_binop {
    ($tr:ident, $f:ident, $op:tt, $tra:ident, $fa:ident) => {
        impl $tr for F4 {
            type Output = F4;
            #[inline]
            fn $f(self, o: F4) -> F4 {
                let (a, b) = (self.0, o.0);
                F4([a[0] $op b[0], a[1] $op b[1], a[2] $op b[2], a[3] $op b[3]])
            }
        }
        impl $tr<f32> for F4 {
            type Output = F4;
            #[inline]
            fn $f(self, o: f32) -> F4 {
                self $op F4::splat(o)
            }
        }
        impl $tr<F4> for f32 {
            type Output = F4;
            #[inline]
            fn $f(self, o: F4) -> F4 {
                F4::splat(self) $op o
            }
        }
        impl $tra for F4 {
            #[inline]
            fn $fa(&mut self, o: F4) {
                *self = *self $op o;
            }
        }
    };
}
f4_binop!(Add, add, +, AddAssign, add_assign);
f4_binop!(Sub, sub, -, SubAssign, sub_assign);
f4_binop!(Mul, mul, *, MulAssign, mul_assign);
impl Div for F4 {
    type Output = F4;
    #[inline]
    fn div(self, o: F4) -> F4 {
        let (a, b) = (self.0, o.0);
        F4([a[0] / b[0], a[1] / b[1], a[2] / b[2], a[3] / b[3]])
    }
}
impl Div<f32> for F4 {
    type Output = F4;
    #[inline]
    fn div(self, o: f32) -> F4 {
        self / F4::splat(o)
    }
}
impl Div<F4> for f32 {
    type Output = F4;
    #[inline]
    fn div(self, o: F4) -> F4 {
        F4::splat(self) / o
    }
}
impl Neg for F4 {
    type Output = F4;
    #[inline]
    fn neg(self) -> F4 {
        lanewise!(self, |x: f32| -x)
    }
}
impl From<f32> for F4 {
    fn from(v: f32) -> F4 {
        F4::splat(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_masks() {
        let m = LaneMask(0b0101);
        assert_eq!((!m).0, 0b1010);
        assert_eq!(m.count(), 2);
        assert!(m.contains(0) && !m.contains(1));
        let s = F4::select(m, F4::ONE, F4::ZERO);
        assert_eq!(s, F4::new(1.0, 0.0, 1.0, 0.0));
    }
}
