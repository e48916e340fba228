//! Samplers and texel filtering: Vulkan "Texel Filtering" and "Wrapping Operation", and
//! the four-lane sampling entry points of [`Texture`].
//!
//! Speed, without changing a bit: the sampling entry points run as [`crate::simd`]
//! kernels (shaders call them through a function call, so they dispatch themselves),
//! with everything below them `#[inline(always)]` and no `array::from_fn` (whose
//! closures stay out of line, compiled for baseline x86-64 with libm `floorf` calls).
//! A bilinear tap wraps each texel coordinate once instead of once per texel, the mip
//! level(s) of a footprint are picked once for its `N` samples, and the `N` samples'
//! coordinates, weights and texel indices are computed eight at a time in plain arrays,
//! which LLVM vectorises (exactly: `Repeat` on a power-of-two size is a mask, and
//! below `2^24` the floor fits an `i32`): on the default scene (16x anisotropic
//! trilinear checker floor) the texture filter is a large part of the draw.
//! `tests::vectorised_footprint_is_bit_identical` compares the
//! footprint with the one-sample-at-a-time loop for every filter and address mode,
//! power-of-two and not, and coordinates up to `1e30`.

use super::lod::{clamp_lod, lod_lane, LodInfo};
use super::Texture;
use crate::wide::{Derivatives, F4, V2, V4};

/// Texel and mip filtering.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Filter {
    /// Nearest texel in the nearest level (`NEAREST`, `mipmapMode NEAREST`).
    Nearest,
    /// Bilinear in the nearest level (`LINEAR`, `mipmapMode NEAREST`).
    Bilinear,
    /// Bilinear in the two levels around the LOD, blended by its fraction (`LINEAR`,
    /// `mipmapMode LINEAR`).
    #[default]
    Trilinear,
}

/// What a texel coordinate outside `[0, size)` reads (Vulkan "Wrapping Operation").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Address {
    /// `i mod size`.
    #[default]
    Repeat,
    /// `clamp(i, 0, size - 1)`.
    ClampToEdge,
    /// `(size - 1) - mirror((i mod 2 size) - size)`, `mirror(a) = a >= 0 ? a : -(1 + a)`.
    MirrorRepeat,
}

/// How a texture is read: filter, anisotropy and addressing, as a `VkSampler`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Sampler {
    /// Magnification, minification and mip filter.
    pub filter: Filter,
    /// Maximum anisotropic samples, `1..=16`; 1 is isotropic. Values outside are clamped
    /// into that range where used (Vulkan makes them invalid). Applies to every filter:
    /// each of the `N` samples is filtered as `filter` says.
    pub max_anisotropy: u32,
    /// Addressing outside `[0, 1)` along u.
    pub address_u: Address,
    /// Addressing outside `[0, 1)` along v.
    pub address_v: Address,
}

impl Default for Sampler {
    /// Trilinear, isotropic, repeating.
    fn default() -> Sampler {
        Sampler::new(Filter::Trilinear)
    }
}

impl Sampler {
    /// An isotropic, repeating sampler with `filter`.
    pub const fn new(filter: Filter) -> Sampler {
        Sampler {
            filter,
            max_anisotropy: 1,
            address_u: Address::Repeat,
            address_v: Address::Repeat,
        }
    }
    /// The same sampler with `max_anisotropy` (clamped to `1..=16`).
    pub const fn with_anisotropy(mut self, max_anisotropy: u32) -> Sampler {
        self.max_anisotropy = if max_anisotropy < 1 {
            1
        } else if max_anisotropy > 16 {
            16
        } else {
            max_anisotropy
        };
        self
    }
    /// The same sampler with addressing modes for u and v.
    pub const fn with_address(mut self, u: Address, v: Address) -> Sampler {
        self.address_u = u;
        self.address_v = v;
        self
    }
}

/// Wraps an integer texel coordinate into `[0, size)`.
#[inline(always)]
fn wrap(i: i64, size: u32, mode: Address) -> usize {
    let n = size as i64;
    // Fast paths that give the same result without a division: coordinates already
    // inside, and repeat on power-of-two sizes (two's complement makes `&` a modulo).
    if (0..n).contains(&i) {
        return i as usize;
    }
    if mode == Address::Repeat && size.is_power_of_two() {
        return (i & (n - 1)) as usize;
    }
    let w = match mode {
        Address::Repeat => i.rem_euclid(n),
        Address::ClampToEdge => i.clamp(0, n - 1),
        Address::MirrorRepeat => {
            let a = i.rem_euclid(2 * n) - n;
            (n - 1) - if a >= 0 { a } else { -(1 + a) }
        }
    };
    w as usize
}

/// A texel-space coordinate that is usable: NaN, or an overflow to infinity, reads at 0
/// (the texture's origin) rather than poisoning the weights with `inf - inf`.
#[inline(always)]
fn finite_or_zero(x: f32) -> f32 {
    if x.is_finite() {
        x
    } else {
        0.0
    }
}

/// `floor` as an integer texel index; saturates for huge values (which `as` does).
#[inline(always)]
fn floor_index(x: f32) -> i64 {
    x.floor() as i64
}

/// Most samples of one anisotropic footprint (`max_anisotropy` is at most 16).
const MAX_SAMPLES: usize = 16;
/// Samples whose coordinates are computed together (one AVX2 register of `f32`).
const GROUP: usize = 8;
/// Texel coordinates below this magnitude take the 32-bit path: every `f32` from
/// `2^24` up is an integer, and below it `floor` fits an `i32` exactly.
const LIMIT: f32 = 16_777_216.0;

/// The mip level(s) one sample at a clamped LOD reads: level `d`, and for trilinear
/// with a fraction `delta > 0` also level `d + 1`, weighted `1 - delta` and `delta`.
#[derive(Clone, Copy)]
struct LevelPick {
    d: usize,
    bilinear: bool,
    /// Whether level `d + 1` is blended in.
    blend: bool,
    delta: f32,
}

impl Texture {
    /// Nearest or bilinear filtering of one level at normalised `(u, v)`.
    ///
    /// Each texel coordinate is wrapped once (not once per tap) and the four taps read
    /// from two rows; the arithmetic is the spec's, in the same order as always.
    #[inline(always)]
    fn filter_level(&self, level: usize, bilinear: bool, s: &Sampler, u: f32, v: f32) -> [f32; 4] {
        let (w, h) = self.size(level);
        let texels = self.level_texels(level);
        let wu = w as usize;
        if !bilinear {
            // Nearest: i = floor(u w).
            let x = finite_or_zero(u * w as f32);
            let y = finite_or_zero(v * h as f32);
            let xi = wrap(floor_index(x), w, s.address_u);
            let yj = wrap(floor_index(y), h, s.address_v);
            return texels[yj * wu + xi];
        }
        // Linear: i0 = floor(u w - 0.5), alpha = frac(u w - 0.5).
        let x = finite_or_zero(u * w as f32 - 0.5);
        let y = finite_or_zero(v * h as f32 - 0.5);
        let (fx, fy) = (x.floor(), y.floor());
        let (a, b) = (x - fx, y - fy);
        // floor_index(x) is `x.floor() as i64`: reuse the floors.
        let (i0, j0) = (fx as i64, fy as i64);
        let (i1, j1) = (i0.saturating_add(1), j0.saturating_add(1));
        let (x0, x1) = (wrap(i0, w, s.address_u), wrap(i1, w, s.address_u));
        let (r0, r1) = (wrap(j0, h, s.address_v) * wu, wrap(j1, h, s.address_v) * wu);
        let (t00, t10, t01, t11) = (
            texels[r0 + x0],
            texels[r0 + x1],
            texels[r1 + x0],
            texels[r1 + x1],
        );
        // The spec's weights, (1 - a)(1 - b), a(1 - b), (1 - a)b, ab: a texel centre
        // (a = b = 0) returns its texel exactly.
        let (w00, w10, w01, w11) = ((1.0 - a) * (1.0 - b), a * (1.0 - b), (1.0 - a) * b, a * b);
        let mut out = [0.0; 4];
        for c in 0..4 {
            out[c] = w00 * t00[c] + w10 * t10[c] + w01 * t01[c] + w11 * t11[c];
        }
        out
    }

    /// Level selection for a clamped LOD (the same for every sample of a footprint).
    #[inline(always)]
    fn pick_levels(&self, s: &Sampler, lambda: f32) -> LevelPick {
        let q = self.levels() - 1;
        match s.filter {
            Filter::Nearest | Filter::Bilinear => {
                // mipmapMode NEAREST: d = ceil(lambda + 0.5) - 1, the spec's preferred
                // rounding (halves round down).
                let d = ((lambda + 0.5).ceil() - 1.0).max(0.0) as usize;
                LevelPick {
                    d: d.min(q),
                    bilinear: s.filter == Filter::Bilinear,
                    blend: false,
                    delta: 0.0,
                }
            }
            Filter::Trilinear => {
                let hi = lambda.floor();
                let delta = lambda - hi;
                let d_hi = (hi as usize).min(q);
                LevelPick {
                    d: d_hi,
                    bilinear: true,
                    blend: !(delta == 0.0 || d_hi == q),
                    delta,
                }
            }
        }
    }

    /// One sample from the picked level(s).
    #[inline(always)]
    fn sample_picked(&self, s: &Sampler, u: f32, v: f32, p: LevelPick) -> [f32; 4] {
        let tau_hi = self.filter_level(p.d, p.bilinear, s, u, v);
        if !p.blend {
            return tau_hi;
        }
        let tau_lo = self.filter_level(p.d + 1, true, s, u, v);
        let delta = p.delta;
        let mut out = [0.0; 4];
        for c in 0..4 {
            out[c] = (1.0 - delta) * tau_hi[c] + delta * tau_lo[c];
        }
        out
    }

    /// One sample at a clamped LOD: level selection, then texel filtering.
    #[inline(always)]
    fn sample_at_lod(&self, s: &Sampler, u: f32, v: f32, lambda: f32) -> [f32; 4] {
        self.sample_picked(s, u, v, self.pick_levels(s, lambda))
    }

    /// The full filter for one lane: `info.n` samples along `info.axis`, averaged.
    ///
    /// The samples' coordinates are computed for eight at a time in plain arrays, so
    /// that the compiler vectorises them (with `roundps` floors from AVX2 up); each
    /// sample is then filtered and the results summed in sample order, as the one-at-a-
    /// time loop did, so the bits do not change.
    #[inline(always)]
    fn sample_footprint(&self, s: &Sampler, u: f32, v: f32, info: &LodInfo) -> [f32; 4] {
        let pick = self.pick_levels(s, info.lambda);
        if info.n <= 1 {
            return self.sample_picked(s, u, v, pick);
        }
        let n = info.n as f32;
        let count = (info.n as usize).min(MAX_SAMPLES);
        let mut su = [0.0f32; MAX_SAMPLES];
        let mut sv = [0.0f32; MAX_SAMPLES];
        for i in 0..MAX_SAMPLES {
            let t = (i + 1) as f32 / (n + 1.0) - 0.5;
            su[i] = u + info.axis[0] * t;
            sv[i] = v + info.axis[1] * t;
        }
        let mut tau = [[0.0f32; 4]; MAX_SAMPLES];
        self.filter_level_many(pick.d, pick.bilinear, s, &su, &sv, count, &mut tau);
        if pick.blend {
            let mut lo = [[0.0f32; 4]; MAX_SAMPLES];
            self.filter_level_many(pick.d + 1, true, s, &su, &sv, count, &mut lo);
            let delta = pick.delta;
            for (hi, lo) in tau.iter_mut().zip(&lo).take(count) {
                for c in 0..4 {
                    hi[c] = (1.0 - delta) * hi[c] + delta * lo[c];
                }
            }
        }
        let mut acc = [0.0f32; 4];
        for t in tau.iter().take(count) {
            for c in 0..4 {
                acc[c] += t[c];
            }
        }
        for a in &mut acc {
            *a /= n;
        }
        acc
    }

    /// [`Texture::filter_level`] of the first `count` of the samples `(su, sv)`, into
    /// `out`. Bilinear with `Repeat` on power-of-two sizes (the scene textures) takes
    /// the vectorised path eight samples at a time; everything else, and any group
    /// with a texel coordinate of magnitude `2^24` or more (where `floor as i64` and a
    /// 32-bit mask could differ), takes `filter_level` one sample at a time.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn filter_level_many(
        &self,
        level: usize,
        bilinear: bool,
        s: &Sampler,
        su: &[f32; MAX_SAMPLES],
        sv: &[f32; MAX_SAMPLES],
        count: usize,
        out: &mut [[f32; 4]; MAX_SAMPLES],
    ) {
        let (w, h) = self.size(level);
        let fast = bilinear
            && s.address_u == Address::Repeat
            && s.address_v == Address::Repeat
            && w.is_power_of_two()
            && h.is_power_of_two();
        let mut base = 0;
        while base < count {
            let group = (count - base).min(GROUP);
            if !(fast && self.bilinear_group(level, su, sv, base, group, out)) {
                for i in base..base + group {
                    out[i] = self.filter_level(level, bilinear, s, su[i], sv[i]);
                }
            }
            base += GROUP;
        }
    }

    /// Bilinear `Repeat` filtering of samples `base .. base + group` of a power-of-two
    /// level; `false` (nothing written) if a coordinate is too large for the 32-bit
    /// path. Operation for operation `filter_level`: for `|x| < 2^24` the floor is an
    /// exact `i32`, and `i & (size - 1)` is `wrap`'s result for `Repeat` on a
    /// power-of-two size whether `i` is inside or not.
    #[inline(always)]
    fn bilinear_group(
        &self,
        level: usize,
        su: &[f32; MAX_SAMPLES],
        sv: &[f32; MAX_SAMPLES],
        base: usize,
        group: usize,
        out: &mut [[f32; 4]; MAX_SAMPLES],
    ) -> bool {
        let (w, h) = self.size(level);
        let texels = self.level_texels(level);
        let (wf, hf) = (w as f32, h as f32);
        let mut x = [0.0f32; GROUP];
        let mut y = [0.0f32; GROUP];
        let mut small = true;
        for j in 0..GROUP {
            // Past `count` the arrays hold further points of the same line: finite,
            // computed and discarded.
            let k = (base + j).min(MAX_SAMPLES - 1);
            x[j] = finite_or_zero(su[k] * wf - 0.5);
            y[j] = finite_or_zero(sv[k] * hf - 0.5);
            small &= x[j].abs() < LIMIT && y[j].abs() < LIMIT;
        }
        if !small {
            return false;
        }
        let (mw, mh) = (w as i32 - 1, h as i32 - 1);
        let mut weights = [[0.0f32; 4]; GROUP];
        let mut idx = [[0u32; 4]; GROUP];
        for j in 0..GROUP {
            let (fx, fy) = (x[j].floor(), y[j].floor());
            let (a, b) = (x[j] - fx, y[j] - fy);
            weights[j] = [(1.0 - a) * (1.0 - b), a * (1.0 - b), (1.0 - a) * b, a * b];
            // SAFETY: |fx|, |fy| < 2^24 (checked above), so they fit an i32. (`as`
            // would saturate, which LLVM does not vectorise well.)
            let (i0, j0) = unsafe { (fx.to_int_unchecked::<i32>(), fy.to_int_unchecked::<i32>()) };
            let (x0, x1) = (i0 & mw, (i0 + 1) & mw);
            let (r0, r1) = ((j0 & mh) * w as i32, ((j0 + 1) & mh) * w as i32);
            idx[j] = [
                (r0 + x0) as u32,
                (r0 + x1) as u32,
                (r1 + x0) as u32,
                (r1 + x1) as u32,
            ];
        }
        for j in 0..group {
            let [w00, w10, w01, w11] = weights[j];
            let t = idx[j].map(|i| texels[i as usize]);
            let o = &mut out[base + j];
            for c in 0..4 {
                o[c] = w00 * t[0][c] + w10 * t[1][c] + w01 * t[2][c] + w11 * t[3][c];
            }
        }
        true
    }

    /// `(w, h)` of level 0 and the highest level index, as the LOD needs them.
    #[inline(always)]
    fn lod_params(&self) -> ((u32, u32), f32) {
        (self.size(0), (self.levels() - 1) as f32)
    }

    /// Per-lane LOD details for explicit derivatives (debug views, the quad inspector).
    #[inline(always)]
    pub fn lod_info(&self, sampler: &Sampler, ddx: V2, ddy: V2) -> [LodInfo; 4] {
        let (size, max_level) = self.lod_params();
        let mut out = [LodInfo::default(); 4];
        for (l, o) in out.iter_mut().enumerate() {
            *o = lod_lane(
                size,
                max_level,
                sampler.max_anisotropy,
                [ddx.x.0[l], ddx.y.0[l]],
                [ddy.x.0[l], ddy.y.0[l]],
            );
        }
        out
    }

    /// The LOD `lambda` the sampler would use, clamped to `[0, levels - 1]`, per lane.
    pub fn lod(&self, sampler: &Sampler, ddx: V2, ddy: V2) -> F4 {
        let info = self.lod_info(sampler, ddx, ddy);
        F4(info.map(|i| i.lambda))
    }

    /// `texture(sampler, uv)`: implicit LOD from the quad's own **fine** derivatives
    /// (`uv.ddx_fine()`, `uv.ddy_fine()`), so each pixel gets its own LOD.
    #[inline]
    pub fn sample(&self, sampler: &Sampler, uv: V2) -> V4 {
        self.sample_grad(sampler, uv, uv.ddx_fine(), uv.ddy_fine())
    }

    /// `textureGrad`: LOD (and anisotropy) from explicit uv derivatives.
    ///
    /// Compiled for the active [`crate::simd`] level (the filter's `floor`s become
    /// `roundss` from AVX2 up instead of libm calls): shaders call this through a
    /// function call, so it dispatches itself.
    pub fn sample_grad(&self, sampler: &Sampler, uv: V2, ddx: V2, ddy: V2) -> V4 {
        let job = SampleGrad {
            tex: self,
            sampler,
            uv,
            ddx,
            ddy,
        };
        crate::simd::dispatch(crate::simd::level(), job)
    }

    /// `textureLod`: an explicit LOD per lane, clamped to `[0, levels - 1]` (NaN reads
    /// level 0). No footprint, so no anisotropy, as in Vulkan.
    pub fn sample_level(&self, sampler: &Sampler, uv: V2, lod: F4) -> V4 {
        let job = SampleLevel {
            tex: self,
            sampler,
            uv,
            lod,
        };
        crate::simd::dispatch(crate::simd::level(), job)
    }
}

/// [`Texture::sample_grad`]'s body, compiled per SIMD level.
struct SampleGrad<'a> {
    tex: &'a Texture,
    sampler: &'a Sampler,
    uv: V2,
    ddx: V2,
    ddy: V2,
}

impl crate::simd::Kernel for SampleGrad<'_> {
    type Output = V4;
    #[inline(always)]
    fn run(self) -> V4 {
        let info = self.tex.lod_info(self.sampler, self.ddx, self.ddy);
        let mut out = [[0.0; 4]; 4];
        for l in 0..4 {
            out[l] =
                self.tex
                    .sample_footprint(self.sampler, self.uv.x.0[l], self.uv.y.0[l], &info[l]);
        }
        lanes_to_v4(out)
    }
}

/// [`Texture::sample_level`]'s body, compiled per SIMD level.
struct SampleLevel<'a> {
    tex: &'a Texture,
    sampler: &'a Sampler,
    uv: V2,
    lod: F4,
}

impl crate::simd::Kernel for SampleLevel<'_> {
    type Output = V4;
    #[inline(always)]
    fn run(self) -> V4 {
        let max_level = (self.tex.levels() - 1) as f32;
        let mut out = [[0.0; 4]; 4];
        for (l, o) in out.iter_mut().enumerate() {
            let lambda = clamp_lod(self.lod.0[l], max_level);
            *o = self
                .tex
                .sample_at_lod(self.sampler, self.uv.x.0[l], self.uv.y.0[l], lambda);
        }
        lanes_to_v4(out)
    }
}

/// Four RGBA results, in lane order, as a `V4`.
#[inline(always)]
fn lanes_to_v4(l: [[f32; 4]; 4]) -> V4 {
    let c = |i: usize| F4([l[0][i], l[1][i], l[2][i], l[3][i]]);
    V4::new(c(0), c(1), c(2), c(3))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_modes_match_the_spec() {
        let r: Vec<usize> = (-5..9).map(|i| wrap(i, 4, Address::Repeat)).collect();
        assert_eq!(r, [3, 0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3, 0]);
        let c: Vec<usize> = (-2..6).map(|i| wrap(i, 4, Address::ClampToEdge)).collect();
        assert_eq!(c, [0, 0, 0, 1, 2, 3, 3, 3]);
        // Mirror: ... 1 0 | 0 1 2 3 | 3 2 1 0 | 0 1 ...
        let m: Vec<usize> = (-2..10)
            .map(|i| wrap(i, 4, Address::MirrorRepeat))
            .collect();
        assert_eq!(m, [1, 0, 0, 1, 2, 3, 3, 2, 1, 0, 0, 1]);
        assert_eq!(
            wrap(i64::MAX, 3, Address::MirrorRepeat),
            wrap(i64::MAX % 6, 3, Address::MirrorRepeat)
        );
        assert_eq!(wrap(i64::MIN, 1, Address::Repeat), 0);
    }

    #[test]
    fn nearest_level_rounds_halves_down() {
        let chain: Vec<Vec<[f32; 4]>> = (0..3)
            .map(|l| vec![[l as f32; 4]; (4 >> l) * (4 >> l)])
            .collect();
        let t = Texture::from_mip_chain(4, 4, chain);
        let s = Sampler::new(Filter::Nearest);
        let level = |lod: f32| t.sample_at_lod(&s, 0.5, 0.5, lod)[0];
        assert_eq!(level(0.5), 0.0);
        assert_eq!(level(0.500_001), 1.0);
        assert_eq!(level(1.49), 1.0);
        assert_eq!(level(1.5), 1.0);
        assert_eq!(level(1.6), 2.0);
        assert_eq!(level(2.0), 2.0);
    }

    #[test]
    fn non_finite_coordinates_do_not_poison() {
        let t = Texture::from_rgba32f(4, 4, vec![[0.25; 4]; 16]);
        for f in [Filter::Nearest, Filter::Bilinear, Filter::Trilinear] {
            let s = Sampler::new(f).with_anisotropy(8);
            for u in [f32::NAN, f32::INFINITY, -f32::INFINITY, 3e38, -3e38] {
                let uv = V2::new(F4::splat(u), F4::splat(0.5));
                let d = V2::new(F4::splat(0.3), F4::splat(0.01));
                let r = t.sample_grad(&s, uv, d, V2::default());
                // A constant texture, so any finite read is 0.25 up to weight rounding.
                assert!(
                    r.x.0.iter().all(|&c| (c - 0.25).abs() < 1e-6),
                    "{f:?} u = {u}"
                );
            }
        }
    }

    /// The footprint loop one sample at a time: the scalar model of the vectorised path.
    fn footprint_one_at_a_time(
        t: &Texture,
        s: &Sampler,
        u: f32,
        v: f32,
        info: &LodInfo,
    ) -> [f32; 4] {
        if info.n <= 1 {
            return t.sample_at_lod(s, u, v, info.lambda);
        }
        let n = info.n as f32;
        let mut acc = [0.0f32; 4];
        for i in 1..=info.n {
            let k = i as f32 / (n + 1.0) - 0.5;
            let tau = t.sample_at_lod(s, u + info.axis[0] * k, v + info.axis[1] * k, info.lambda);
            for c in 0..4 {
                acc[c] += tau[c];
            }
        }
        acc.map(|c| c / n)
    }

    #[test]
    fn vectorised_footprint_is_bit_identical() {
        // A xorshift stream, so the test is the same every run.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let texel = |i: usize| [i as f32 * 0.37 % 1.0, i as f32 * 0.11 % 1.0, 0.5, 1.0];
        let textures = [
            Texture::from_rgba32f(64, 32, (0..64 * 32).map(texel).collect()),
            Texture::from_rgba32f(48, 20, (0..48 * 20).map(texel).collect()),
        ];
        let scales = [1.0f32, 100.0, 3e5, 2e7, 1e30];
        let mut compared = 0;
        for tex in &textures {
            for filter in [Filter::Nearest, Filter::Bilinear, Filter::Trilinear] {
                for address in [Address::Repeat, Address::ClampToEdge, Address::MirrorRepeat] {
                    let s = Sampler::new(filter)
                        .with_anisotropy(16)
                        .with_address(address, address);
                    for k in 0..200 {
                        let scale = scales[k % scales.len()];
                        let u = (next() - 0.5) * scale;
                        let v = (next() - 0.5) * scale;
                        let ddx = V2::new(F4::splat(next() * 0.3), F4::splat(next() * 0.01));
                        let ddy = V2::new(F4::splat(next() * 0.01), F4::splat(next() * 0.05));
                        let info = tex.lod_info(&s, ddx, ddy)[0];
                        let got = tex.sample_footprint(&s, u, v, &info);
                        let want = footprint_one_at_a_time(tex, &s, u, v, &info);
                        assert_eq!(
                            got.map(f32::to_bits),
                            want.map(f32::to_bits),
                            "{filter:?} {address:?} u {u} v {v} {info:?}"
                        );
                        compared += (info.n > 1) as u32;
                    }
                }
            }
        }
        assert!(compared > 1000, "only {compared} anisotropic footprints");
    }
}
