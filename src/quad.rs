//! The 2x2 quad: the unit a GPU shades, and the values a fragment shader computes with.
//!
//! A GPU never runs a fragment shader on one pixel. It runs four invocations on a 2x2
//! block of pixels aligned to even coordinates, in lockstep, so that any value can be
//! differenced against its neighbours: that is where `dFdx`/`dFdy` (HLSL `ddx`/`ddy`)
//! come from. quadraster does the same on the CPU: every value a shader computes is an
//! [`F4`], one lane per pixel, in the lane order of the Vulkan specification:
//!
//! ```text
//!   lane 0 = top-left     lane 1 = top-right
//!   lane 2 = bottom-left  lane 3 = bottom-right
//! ```
//!
//! Derivatives follow the Vulkan specification ("Derivative Operations") to the letter:
//!
//! * fine: `ddx(P0) = ddx(P1) = P1 - P0`, `ddx(P2) = ddx(P3) = P3 - P2`,
//!   `ddy(P0) = ddy(P2) = P2 - P0`, `ddy(P1) = ddy(P3) = P3 - P1`;
//! * coarse: one value per quad, the fine value of lane 0 (top row for x, left column
//!   for y) broadcast to all four lanes;
//! * `fwidth = |ddx| + |ddy|`, fine unless `_coarse` is asked for (lavapipe computes its
//!   plain `fwidth` as fine too, so this is what the cross-check compares against).
//!
//! Lanes whose pixel the triangle does not cover still run, as *helper lanes*: they
//! evaluate the plane equations at their own pixel centres (extrapolating past the edge)
//! so that the covered lanes get derivatives, and the rasterizer discards what they
//! return. A shader can read which lanes are helpers from [`Quad::helper_mask`].
//!
//! The lane types are plain `[f32; 4]` arrays with element-wise operators: the compiler
//! vectorises them to one SSE register, and because Rust never contracts `a * b + c`
//! into a fused multiply-add on its own, every lane rounds exactly as the scalar code
//! would, on every machine and in debug and release builds alike.

use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

use crate::lanes::Lanes;
#[cfg(target_arch = "x86_64")]
use crate::lanes::F8;

/// Number of lanes in a quad.
pub const LANES: usize = 4;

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

/// Offsets of the four lanes from the quad's top-left pixel, in lane order.
pub const LANE_OFFSETS: [(u32, u32); 4] = [(0, 0), (1, 0), (0, 1), (1, 1)];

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
    #[inline]
    pub fn abs(self) -> F4 {
        lanewise!(self, f32::abs)
    }
    #[inline]
    pub fn sqrt(self) -> F4 {
        lanewise!(self, f32::sqrt)
    }
    #[inline]
    pub fn recip(self) -> F4 {
        lanewise!(self, |x: f32| 1.0 / x)
    }
    #[inline]
    pub fn floor(self) -> F4 {
        lanewise!(self, f32::floor)
    }
    #[inline]
    pub fn fract(self) -> F4 {
        lanewise!(self, |x: f32| x - x.floor())
    }
    #[inline]
    pub fn exp(self) -> F4 {
        lanewise!(self, f32::exp)
    }
    #[inline]
    pub fn log2(self) -> F4 {
        lanewise!(self, f32::log2)
    }
    #[inline]
    pub fn powf(self, e: f32) -> F4 {
        lanewise!(self, |x: f32| x.powf(e))
    }
    #[inline]
    pub fn sin(self) -> F4 {
        lanewise!(self, f32::sin)
    }
    #[inline]
    pub fn cos(self) -> F4 {
        lanewise!(self, f32::cos)
    }
    #[inline]
    pub fn min(self, o: F4) -> F4 {
        self.zip(o, f32::min)
    }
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

/// Screen-space derivatives across the lanes of a quad, as the Vulkan specification
/// defines them. Implemented for every lane type, component by component.
pub trait Derivatives: Sized + Copy {
    /// `dFdxFine`: the horizontal difference within each row of the quad.
    fn ddx_fine(self) -> Self;
    /// `dFdyFine`: the vertical difference within each column of the quad.
    fn ddy_fine(self) -> Self;
    /// `dFdxCoarse`: lane 0's row difference (`P1 - P0`) in all four lanes.
    fn ddx_coarse(self) -> Self;
    /// `dFdyCoarse`: lane 0's column difference (`P2 - P0`) in all four lanes.
    fn ddy_coarse(self) -> Self;
    /// `|a| + |b|`, component by component (for fwidth).
    fn abs_sum(a: Self, b: Self) -> Self;

    /// Plain `dFdx`; quadraster computes it as fine, as lavapipe and most GPUs do.
    #[inline(always)]
    fn ddx(self) -> Self {
        self.ddx_fine()
    }
    /// Plain `dFdy`; fine, like [`Derivatives::ddx`].
    #[inline(always)]
    fn ddy(self) -> Self {
        self.ddy_fine()
    }
    /// `fwidth = |ddx| + |ddy|` with fine derivatives.
    #[inline(always)]
    fn fwidth(self) -> Self {
        Self::abs_sum(self.ddx_fine(), self.ddy_fine())
    }
    /// `fwidthFine`.
    #[inline(always)]
    fn fwidth_fine(self) -> Self {
        self.fwidth()
    }
    /// `fwidthCoarse`.
    #[inline(always)]
    fn fwidth_coarse(self) -> Self {
        Self::abs_sum(self.ddx_coarse(), self.ddy_coarse())
    }
}

impl Derivatives for F4 {
    #[inline]
    fn ddx_fine(self) -> F4 {
        let p = self.0;
        let top = p[1] - p[0];
        let bottom = p[3] - p[2];
        F4([top, top, bottom, bottom])
    }
    #[inline]
    fn ddy_fine(self) -> F4 {
        let p = self.0;
        let left = p[2] - p[0];
        let right = p[3] - p[1];
        F4([left, right, left, right])
    }
    #[inline]
    fn ddx_coarse(self) -> F4 {
        F4::splat(self.0[1] - self.0[0])
    }
    #[inline]
    fn ddy_coarse(self) -> F4 {
        F4::splat(self.0[2] - self.0[0])
    }
    #[inline]
    fn abs_sum(a: F4, b: F4) -> F4 {
        a.abs() + b.abs()
    }
}

macro_rules! vector_type {
    ($name:ident, $glam:ident, $($c:ident),+) => {
        /// A vector with one lane per pixel in each component: [`F4`] (one quad) by
        /// default, `F8` for two quads at once (inside the crate, see [`crate::lanes`]).
        #[derive(Clone, Copy, Debug, PartialEq, Default)]
        pub struct $name<L = F4> { $(pub $c: L),+ }

        impl<L: Lanes> $name<L> {
            /// Builds the vector from its components.
            #[inline(always)]
            pub const fn new($($c: L),+) -> Self { Self { $($c),+ } }
            /// The same vector in every lane.
            #[inline(always)]
            pub fn splat(v: glam::$glam) -> Self { Self { $($c: L::splat(v.$c)),+ } }
            /// Lane `i` as a glam vector.
            #[inline]
            pub fn lane(&self, i: usize) -> glam::$glam { glam::$glam::new($(self.$c.lane(i)),+) }
            /// Dot product, lane by lane.
            #[inline(always)]
            pub fn dot(self, o: Self) -> L { L::ZERO $(+ self.$c * o.$c)+ }
            /// Squared length, lane by lane.
            #[inline(always)]
            pub fn length_squared(self) -> L { self.dot(self) }
            /// Length, lane by lane.
            #[inline(always)]
            pub fn length(self) -> L { self.dot(self).sqrt() }
            /// Unit vector, lane by lane. Lanes of zero length give zero instead of
            /// NaN: helper lanes extrapolate past an edge and can reach zero.
            #[inline(always)]
            pub fn normalize_or_zero(self) -> Self {
                let len = self.length();
                let inv = L::select(len.gt(L::ZERO) & len.finite_mask(), L::ONE / len, L::ZERO);
                self * inv
            }
            /// Applies `f` to every component.
            #[inline(always)]
            pub fn map(self, f: impl Fn(L) -> L) -> Self { Self { $($c: f(self.$c)),+ } }
            /// Component-wise absolute value.
            #[inline(always)]
            pub fn abs(self) -> Self { self.map(Lanes::abs) }
            /// Lanes where `mask` is set take `a`, the others `b`.
            #[inline(always)]
            pub fn select(mask: L::Mask, a: Self, b: Self) -> Self {
                Self { $($c: L::select(mask, a.$c, b.$c)),+ }
            }
        }
        impl $name<F4> {
            /// Builds the vector from four glam vectors, in lane order.
            #[inline]
            pub fn from_lanes(l: [glam::$glam; 4]) -> Self {
                Self { $($c: F4([l[0].$c, l[1].$c, l[2].$c, l[3].$c])),+ }
            }
        }
        #[cfg(target_arch = "x86_64")]
        #[allow(dead_code)] // not every vector type is joined and split
        impl $name<F8> {
            /// Two quads' vectors side by side.
            #[inline(always)]
            pub(crate) fn join(a: $name, b: $name) -> Self { Self { $($c: F8::join(a.$c, b.$c)),+ } }
            /// The first and the second quad's vectors.
            #[inline(always)]
            pub(crate) fn split(self) -> ($name, $name) {
                $(let $c = self.$c.split();)+
                ($name { $($c: $c.0),+ }, $name { $($c: $c.1),+ })
            }
        }
        impl<L: Lanes> Add for $name<L> { type Output = Self; #[inline(always)] fn add(self, o: Self) -> Self { Self { $($c: self.$c + o.$c),+ } } }
        impl<L: Lanes> Sub for $name<L> { type Output = Self; #[inline(always)] fn sub(self, o: Self) -> Self { Self { $($c: self.$c - o.$c),+ } } }
        impl<L: Lanes> Mul for $name<L> { type Output = Self; #[inline(always)] fn mul(self, o: Self) -> Self { Self { $($c: self.$c * o.$c),+ } } }
        impl<L: Lanes> Mul<L> for $name<L> { type Output = Self; #[inline(always)] fn mul(self, o: L) -> Self { Self { $($c: self.$c * o),+ } } }
        impl<L: Lanes> Mul<f32> for $name<L> { type Output = Self; #[inline(always)] fn mul(self, o: f32) -> Self { Self { $($c: self.$c * o),+ } } }
        impl<L: Lanes> Div<L> for $name<L> { type Output = Self; #[inline(always)] fn div(self, o: L) -> Self { Self { $($c: self.$c / o),+ } } }
        impl<L: Lanes> Neg for $name<L> { type Output = Self; #[inline(always)] fn neg(self) -> Self { Self { $($c: -self.$c),+ } } }
        impl<L: Lanes> Derivatives for $name<L> {
            #[inline(always)] fn ddx_fine(self) -> Self { Self { $($c: self.$c.ddx_fine()),+ } }
            #[inline(always)] fn ddy_fine(self) -> Self { Self { $($c: self.$c.ddy_fine()),+ } }
            #[inline(always)] fn ddx_coarse(self) -> Self { Self { $($c: self.$c.ddx_coarse()),+ } }
            #[inline(always)] fn ddy_coarse(self) -> Self { Self { $($c: self.$c.ddy_coarse()),+ } }
            #[inline(always)] fn abs_sum(a: Self, b: Self) -> Self { Self { $($c: a.$c.abs() + b.$c.abs()),+ } }
        }
    };
}
vector_type!(V2, Vec2, x, y);
vector_type!(V3, Vec3, x, y, z);
vector_type!(V4, Vec4, x, y, z, w);

impl<L: Lanes> V3<L> {
    /// Cross product, lane by lane.
    #[inline(always)]
    pub fn cross(self, o: V3<L>) -> V3<L> {
        V3 {
            x: self.y * o.z - self.z * o.y,
            y: self.z * o.x - self.x * o.z,
            z: self.x * o.y - self.y * o.x,
        }
    }
    /// Extends with a fourth component.
    #[inline(always)]
    pub fn extend(self, w: L) -> V4<L> {
        V4::new(self.x, self.y, self.z, w)
    }
}

impl<L: Lanes> V4<L> {
    /// The first three components.
    #[inline(always)]
    pub fn xyz(self) -> V3<L> {
        V3::new(self.x, self.y, self.z)
    }
}

/// What the rasterizer hands a fragment shader: one quad of one triangle, with its
/// coverage, the barycentrics of its four pixel centres and the triangle's varyings.
///
/// All four lanes are valid whatever the coverage: uncovered lanes are helper lanes and
/// carry the plane equations extrapolated to their own pixel centres.
#[derive(Clone, Copy, Debug)]
pub struct Quad<'a> {
    /// x of the quad's top-left pixel (always even).
    pub x: u32,
    /// y of the quad's top-left pixel (always even).
    pub y: u32,
    /// Lanes whose pixel centre the triangle covers and that passed the early depth
    /// test: the only lanes whose output is written.
    pub live: LaneMask,
    /// Lanes whose pixel centre the triangle covers, before the depth test.
    pub coverage: LaneMask,
    /// Screen-space (linear) barycentrics of the pixel centres, for vertices 0, 1, 2.
    pub bary_linear: [F4; 3],
    /// Perspective-correct barycentrics: `(b_i / w_i) / sum_j (b_j / w_j)`.
    pub bary: [F4; 3],
    /// Depth (`z_clip / w_clip`), interpolated linearly in screen space.
    pub depth: F4,
    /// `1 / w_clip`, interpolated linearly in screen space.
    pub inv_w: F4,
    /// Whether the triangle faces the viewer (counter-clockwise in NDC, wgpu's default).
    pub front_facing: bool,
    /// Index of the triangle in its draw call's submission order.
    pub primitive_id: u32,
    /// The triangle's per-vertex varyings: vertex 0's, then 1's, then 2's.
    pub varyings: [&'a [f32]; 3],
}

impl Quad<'_> {
    /// Lanes that run only to feed derivatives (uncovered or depth-failed); the
    /// rasterizer discards their output.
    #[inline]
    pub fn helper_mask(&self) -> LaneMask {
        !self.live
    }
    /// Pixel centres of the four lanes (`gl_FragCoord.xy`), at `+0.5`.
    #[inline]
    pub fn frag_coord(&self) -> V2 {
        let x = self.x as f32 + 0.5;
        let y = self.y as f32 + 0.5;
        V2::new(
            F4::new(x, x + 1.0, x, x + 1.0),
            F4::new(y, y, y + 1.0, y + 1.0),
        )
    }
    /// Varying `i`, interpolated with perspective correction.
    #[inline(always)]
    pub fn varying(&self, i: usize) -> F4 {
        let [a0, a1, a2] = [
            self.varyings[0][i],
            self.varyings[1][i],
            self.varyings[2][i],
        ];
        // a0 + p1 (a1 - a0) + p2 (a2 - a0): exact at the vertices, and the same form a
        // GPU's attribute plane equation (a0, da/dx, da/dy) evaluates.
        F4::splat(a0) + self.bary[1] * (a1 - a0) + self.bary[2] * (a2 - a0)
    }
    /// Varying `i`, interpolated linearly in screen space (WGSL `@interpolate(linear)`).
    #[inline]
    pub fn varying_linear(&self, i: usize) -> F4 {
        let [a0, a1, a2] = [
            self.varyings[0][i],
            self.varyings[1][i],
            self.varyings[2][i],
        ];
        F4::splat(a0) + self.bary_linear[1] * (a1 - a0) + self.bary_linear[2] * (a2 - a0)
    }
    /// Varyings `i` and `i + 1` as a 2-vector.
    #[inline(always)]
    pub fn varying2(&self, i: usize) -> V2 {
        V2::new(self.varying(i), self.varying(i + 1))
    }
    /// Varyings `i .. i + 3` as a 3-vector.
    #[inline(always)]
    pub fn varying3(&self, i: usize) -> V3 {
        V3::new(self.varying(i), self.varying(i + 1), self.varying(i + 2))
    }
    /// Varyings `i .. i + 4` as a 4-vector.
    #[inline(always)]
    pub fn varying4(&self, i: usize) -> V4 {
        V4::new(
            self.varying(i),
            self.varying(i + 1),
            self.varying(i + 2),
            self.varying(i + 3),
        )
    }
}

/// A fragment shader: runs on one quad at a time and returns a colour per lane.
///
/// It sees only the [`Quad`] (coverage, barycentrics, depth, varyings) and whatever the
/// shader owns (uniforms, textures), never the rasterizer's internals. Helper lanes run
/// too, and their results are discarded.
pub trait FragmentShader: Sync {
    /// The colour (RGBA, linear) of each lane.
    fn shade(&self, quad: &Quad) -> V4;

    /// Two quads at once, for a shader that can run both in one wide register (8 lanes
    /// of AVX2; see [`crate::lanes`]). It must return exactly
    /// `[self.shade(a), self.shade(b)]`, bit for bit: the rasterizer pairs quads as it
    /// meets them, and the image must not depend on the pairing. The two quads belong to
    /// the same draw (possibly to different triangles) and never share a pixel.
    fn shade_pair(&self, a: &Quad, b: &Quad) -> [V4; 2] {
        [self.shade(a), self.shade(b)]
    }
}

impl<F: Fn(&Quad) -> V4 + Sync + ?Sized> FragmentShader for F {
    #[inline]
    fn shade(&self, quad: &Quad) -> V4 {
        self(quad)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fine_and_coarse_lane_patterns() {
        let p = F4::new(1.0, 3.0, 7.0, 15.0);
        assert_eq!(p.ddx_fine(), F4::new(2.0, 2.0, 8.0, 8.0));
        assert_eq!(p.ddy_fine(), F4::new(6.0, 12.0, 6.0, 12.0));
        assert_eq!(p.ddx_coarse(), F4::splat(2.0));
        assert_eq!(p.ddy_coarse(), F4::splat(6.0));
        assert_eq!(p.fwidth(), F4::new(8.0, 14.0, 14.0, 20.0));
        assert_eq!(p.fwidth_coarse(), F4::splat(8.0));
    }

    #[test]
    fn lane_masks() {
        let m = LaneMask(0b0101);
        assert_eq!((!m).0, 0b1010);
        assert_eq!(m.count(), 2);
        assert!(m.contains(0) && !m.contains(1));
        let s = F4::select(m, F4::ONE, F4::ZERO);
        assert_eq!(s, F4::new(1.0, 0.0, 1.0, 0.0));
    }

    #[test]
    fn normalize_never_makes_nan() {
        let v = V3::new(F4::new(0.0, 1.0, 0.0, 3.0), F4::ZERO, F4::ZERO);
        let n = v.normalize_or_zero();
        assert_eq!(n.x, F4::new(0.0, 1.0, 0.0, 1.0));
    }
}
