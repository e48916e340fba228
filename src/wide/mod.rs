//! The lane types at the bottom of the crate (nothing here imports anything above):
//! [`F4`] and [`LaneMask`] (one quad), the vectors [`V2`]-[`V4`], the quad
//! [`Derivatives`], and the [`Lanes`] trait that the built-in shading code is generic over,
//! for one quad ([`F4`]) or two quads side by side (`F8`, x86-64 with AVX2 only).
//!
//! A user's fragment shader sees one quad at a time in [`F4`]s, as a GPU's quad does.
//! But a 2x2 quad fills only half of an AVX2 register: shaded one quad at a time, the
//! built-in material ran 4 lanes wide where lavapipe runs 8 (it packs two quads per
//! 256-bit register). So the rasterizer hands a shader two quads at once
//! ([`crate::quad::FragmentShader::shade_pair`]), and the standard shader runs its
//! arithmetic on `F8`s: lanes 0-3 are the first quad's (in quad lane order), 4-7 the
//! second's. Derivatives difference within each quad, never across the two, and every
//! operation is the same IEEE operation lane by lane, so every lane computes exactly
//! what it computes alone and the images do not change by a bit
//! (`tests/quad_pairs.rs` checks `shade_pair` against `shade`, the goldens and
//! `tests/simd_paths.rs` whole frames on every level).
//!
//! `F8` is written with AVX intrinsics, not as a `[f32; 8]` left to LLVM's
//! vectoriser: inlined into the long BRDF and filter chains, the SLP vectoriser gives
//! up past its tree depth and leaves much of the arithmetic scalar (`vmulss`,
//! `vminss`), which the intrinsics rule out. Lane-wise conditions are written as
//! compare-and-select ([`Lanes::select`] on a [`Lanes::gt`] mask) rather than closures
//! with branches, for the same reason.
//!
//! Whatever the lane type, helper functions that need a condition per lane use
//! [`Lanes::select`]; [`Lanes::map`] and [`Lanes::zip`] (a closure per lane, run
//! scalar) are for what has no vector form (`exp`, branches on several values).

use std::fmt::Debug;
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

mod derivatives;
mod f4;
#[cfg(target_arch = "x86_64")]
mod f8;
mod vector;

pub use derivatives::Derivatives;
pub use f4::{LaneMask, F4};
#[cfg(target_arch = "x86_64")]
pub(crate) use f8::{interpolate_rows, PairMask, F8};
pub use vector::{V2, V3, V4};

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
/// with. Implemented by [`F4`] (one quad) and `F8` (two, x86-64 with AVX only).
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
    /// `o < self ? o : self`, and `o` where `self` is NaN: what `f32::min` compiles
    /// to on x86 (`minps` with the operands swapped, then a NaN blend), but with ties
    /// (`-0` against `+0`) defined, which `f32::min` leaves to the compiler.
    fn min(self, o: Self) -> Self;
    /// `o > self ? o : self`, and `o` where `self` is NaN (as [`Lanes::min`]).
    fn max(self, o: Self) -> Self;
    /// `self > c ? self : c`, so `c` where `self` is NaN: `max` against a constant,
    /// one `maxps` (what LLVM emits for `f32::max` when it knows the other operand is
    /// not NaN).
    fn at_least(self, c: f32) -> Self;
    /// `self < c ? self : c`, `c` where `self` is NaN: one `minps`.
    fn at_most(self, c: f32) -> Self;
    /// `at_least(lo).at_most(hi)` lane by lane (NaN to `lo`).
    #[inline(always)]
    fn clamp(self, lo: f32, hi: f32) -> Self {
        self.at_least(lo).at_most(hi)
    }
    /// Clamps to `[0, 1]` (HLSL `saturate`).
    #[inline(always)]
    fn saturate(self) -> Self {
        self.clamp(0.0, 1.0)
    }
    /// Lanes where `mask` is set take `a`, the others `b`.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// Lanes where `self < o`.
    fn lt(self, o: Self) -> Self::Mask;
    /// Lanes where `self > o`.
    #[inline(always)]
    fn gt(self, o: Self) -> Self::Mask {
        o.lt(self)
    }
    /// Lanes where `self >= o`.
    fn ge(self, o: Self) -> Self::Mask;
    /// Lanes whose value is finite.
    fn finite_mask(self) -> Self::Mask;
    /// `c / self` where `self > 0`, else 0 (NaN lanes give 0).
    #[inline(always)]
    fn div_where_positive(self, c: f32) -> Self {
        Self::select(self.gt(Self::ZERO), Self::splat(c) / self, Self::ZERO)
    }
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
        // `|`, not `||`: no branch, so it vectorises to compares and a blend.
        self.zip(o, |a, b| if (b < a) | a.is_nan() { b } else { a })
    }
    #[inline(always)]
    fn max(self, o: F4) -> F4 {
        self.zip(o, |a, b| if (b > a) | a.is_nan() { b } else { a })
    }
    #[inline(always)]
    fn at_least(self, c: f32) -> F4 {
        self.map(|a| if a > c { a } else { c })
    }
    #[inline(always)]
    fn at_most(self, c: f32) -> F4 {
        self.map(|a| if a < c { a } else { c })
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
    fn ge(self, o: F4) -> LaneMask {
        let (a, b) = (self.0, o.0);
        LaneMask(
            (a[0] >= b[0]) as u8
                | ((a[1] >= b[1]) as u8) << 1
                | ((a[2] >= b[2]) as u8) << 2
                | ((a[3] >= b[3]) as u8) << 3,
        )
    }
    #[inline(always)]
    fn finite_mask(self) -> LaneMask {
        F4::finite_mask(self)
    }
}
