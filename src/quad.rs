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
//! The lane types themselves ([`F4`], [`LaneMask`], the vectors and the
//! [`Derivatives`] trait) live in `crate::wide`, below everything else; they are
//! re-exported here because a fragment shader computes with them.

pub use crate::wide::{Derivatives, LaneMask, F4, V2, V3, V4};

/// Number of lanes in a quad.
pub const LANES: usize = 4;

/// Offsets of the four lanes from the quad's top-left pixel, in lane order.
pub const LANE_OFFSETS: [(u32, u32); 4] = [(0, 0), (1, 0), (0, 1), (1, 1)];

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
    /// of AVX2; see `crate::wide`). It must return exactly
    /// `[self.shade(a), self.shade(b)]`, bit for bit: the rasterizer pairs quads as it
    /// meets them, and the image must not depend on the pairing. The two quads belong to
    /// the same draw (possibly to different triangles) and never share a pixel.
    fn shade_pair(&self, a: &Quad, b: &Quad) -> [V4; 2] {
        [self.shade(a), self.shade(b)]
    }

    /// The colour of each lane and the lanes that keep it. A lane outside the mask was
    /// discarded (WGSL/GLSL `discard`): it ran on as a helper lane, for its neighbours'
    /// derivatives, and writes neither colour nor depth. The rasterizer calls this
    /// (and [`FragmentShader::shade_pair_kept`]); the default keeps every lane of
    /// [`FragmentShader::shade`]. A shader that discards overrides both.
    #[inline(always)]
    fn shade_kept(&self, quad: &Quad) -> (V4, LaneMask) {
        (self.shade(quad), LaneMask::ALL)
    }

    /// [`FragmentShader::shade_kept`] for two quads; the default keeps every lane of
    /// [`FragmentShader::shade_pair`].
    #[inline(always)]
    fn shade_pair_kept(&self, a: &Quad, b: &Quad) -> [(V4, LaneMask); 2] {
        let [x, y] = self.shade_pair(a, b);
        [(x, LaneMask::ALL), (y, LaneMask::ALL)]
    }

    /// [`FragmentShader::shade_pair_kept`] over a batch of quads of one draw that share
    /// no pixel (`out[i]` for `quads[i]`, the two slices as long), paired in order, the
    /// last of an odd batch by [`FragmentShader::shade_kept`]. The rasterizer calls
    /// this with up to [`crate::raster::QUAD_BATCH`] quads; a shader overrides it to
    /// enter its kernel once a batch rather than once a pair. Its results must be the
    /// default's, bit for bit.
    #[inline(always)]
    fn shade_batch_kept(&self, quads: &[Quad], out: &mut [(V4, LaneMask)]) {
        shade_batch_in_pairs(self, quads, out)
    }
}

/// [`FragmentShader::shade_batch_kept`]'s default: the batch a pair at a time.
#[inline(always)]
pub(crate) fn shade_batch_in_pairs<FS: FragmentShader + ?Sized>(
    fs: &FS,
    quads: &[Quad],
    out: &mut [(V4, LaneMask)],
) {
    let mut pairs = quads.chunks_exact(2);
    let mut outs = out.chunks_exact_mut(2);
    for (p, o) in (&mut pairs).zip(&mut outs) {
        let [x, y] = fs.shade_pair_kept(&p[0], &p[1]);
        o[0] = x;
        o[1] = y;
    }
    if let ([q], [o]) = (pairs.remainder(), outs.into_remainder()) {
        *o = fs.shade_kept(q);
    }
}

impl<F: Fn(&Quad) -> V4 + Sync + ?Sized> FragmentShader for F {
    #[inline]
    fn shade(&self, quad: &Quad) -> V4 {
        self(quad)
    }
}
