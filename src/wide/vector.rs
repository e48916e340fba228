//! [`V2`], [`V3`], [`V4`]: vectors with one lane type per component, generic over
//! [`Lanes`] ([`F4`] by default, `F8` for two quads inside the crate).

use std::ops::{Add, Div, Mul, Neg, Sub};

#[cfg(target_arch = "x86_64")]
use super::F8;
use super::{Derivatives, Lanes, F4};

macro_rules! vector_type {
    ($name:ident, $glam:ident, $($c:ident),+) => {
        /// A vector with one lane per pixel in each component: [`F4`] (one quad) by
        /// default, `F8` for two quads at once (inside the crate, see `crate::wide`).
        #[derive(Clone, Copy, Debug, PartialEq, Default)]
        pub struct $name<L = F4> { $(#[doc = concat!("The ", stringify!($c), " component.")] pub $c: L),+ }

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalize_never_makes_nan() {
        let v = V3::new(F4::new(0.0, 1.0, 0.0, 3.0), F4::ZERO, F4::ZERO);
        let n = v.normalize_or_zero();
        assert_eq!(n.x, F4::new(0.0, 1.0, 0.0, 1.0));
    }
}
