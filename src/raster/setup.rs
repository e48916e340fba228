//! Triangle setup: snapping to fixed point, edge functions with the top-left rule, and
//! the planes that interpolation reads.
//!
//! This is the one place where the fixed-point and fill-rule decisions live (as in
//! llvmpipe's `lp_setup_tri.c`):
//!
//! * Window coordinates are snapped to 8 fractional bits, the precision D3D11 requires
//!   and lavapipe, NVIDIA and AMD use. We snap `256 * (x - 0.5)` to the nearest integer
//!   (ties away from zero), as llvmpipe does, so pixel centres land on integer multiples
//!   of 256 and a pixel centre's edge value is an exact integer.
//! * Edge functions `E(p) = A x + B y + C` are evaluated in `i64`: with the guard band
//!   of [`super::clip`] every coordinate is below 2^23 in fixed point, so every product
//!   and sum is exact. Coverage is therefore decided by integers alone, with no float
//!   rounding, which is what makes shared edges watertight.
//! * Top-left rule (D3D, Vulkan): a pixel centre exactly on an edge belongs to the
//!   triangle only if the edge is a top edge (horizontal, interior below) or a left edge
//!   (interior to its right). It is applied as a `-1` bias on the constant term of the
//!   other edges, so the inside test is simply `E + bias >= 0` for all three edges.
//! * Barycentrics come from the same exact edge values: `b_i = E_i / (2 * area)`,
//!   computed in `f64` and rounded once to `f32`, so they sum to one within an ulp and
//!   are exact at the vertices. Depth and `1/w` are interpolated linearly in screen
//!   space from them; varyings are interpolated with perspective correction in
//!   [`crate::quad::Quad::varying`].
//!
//! Zero-area triangles, triangles with a NaN or infinite coordinate, triangles whose
//! bounding box holds no pixel centre, and (optionally) back faces are culled here.

use glam::Vec4;

/// Fractional bits of the fixed-point window coordinates.
pub const SUBPIXEL_BITS: u32 = 8;
/// One pixel in fixed point.
pub const FIXED_ONE: i64 = 1 << SUBPIXEL_BITS;

/// A window coordinate in 24.8 fixed point, in the frame where pixel centres are at
/// integer multiples of [`FIXED_ONE`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Fixed24_8(pub i32);

impl Fixed24_8 {
    /// Snaps a window coordinate (pixel centres at `+0.5`) to fixed point: the
    /// definition [`Fixed24_8::snap4`] is tested against.
    #[cfg(test)]
    pub fn snap(window: f32) -> Fixed24_8 {
        // round() is ties-away-from-zero, like C's lround that llvmpipe uses.
        Fixed24_8(((window - 0.5) * FIXED_ONE as f32).round() as i32)
    }

    /// [`Fixed24_8::snap`] of four coordinates at once, bit for bit: `round` as
    /// `trunc(v + copysign(0.5 - 2^-25, v))`, which is how LLVM lowers it with SSE4.1
    /// (adding the largest float below one half cannot carry a value below a tie past
    /// it, and a tie's sum rounds up to the next integer).
    #[inline(always)]
    pub fn snap4(window: Vec4) -> [i32; 4] {
        let v = (window - 0.5) * FIXED_ONE as f32;
        let below_half = Vec4::splat(f32::from_bits(0x3eff_ffff));
        let r = (v + below_half.copysign(v)).trunc();
        [r.x as i32, r.y as i32, r.z as i32, r.w as i32]
    }
}

/// Which faces to cull.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum CullMode {
    /// Draw both faces.
    #[default]
    None,
    /// Cull faces that are clockwise in NDC (wgpu's default front face is CCW).
    Back,
    /// Cull faces that are counter-clockwise in NDC.
    Front,
}

/// An edge function `E(px, py) = a * px + b * py + c` over *pixel* coordinates (the
/// fixed-point scale is folded into `a` and `b`), positive inside.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Edge {
    /// Change of E per pixel step in x.
    pub a: i64,
    /// Change of E per pixel step in y.
    pub b: i64,
    /// E at pixel (0, 0)'s centre.
    pub c: i64,
    /// 0 for a top or left edge, -1 otherwise: inside is `E + top_left_bias >= 0`.
    pub top_left_bias: i64,
}

impl Edge {
    /// The edge from `p` to `q` (fixed-point vertices), oriented so that the interior of
    /// a triangle with positive area is where it is positive.
    fn new(p: (i64, i64), q: (i64, i64)) -> Edge {
        let a = p.1 - q.1; // -dy
        let b = q.0 - p.0; // dx
        let c = p.0 * q.1 - p.1 * q.0;
        Edge {
            a: a * FIXED_ONE,
            b: b * FIXED_ONE,
            c,
            top_left_bias: if is_top_left(a, b) { 0 } else { -1 },
        }
    }
    /// E at pixel `(x, y)`'s centre, without the bias.
    #[inline]
    pub fn eval(&self, x: i64, y: i64) -> i64 {
        self.a * x + self.b * y + self.c
    }
}

/// The top-left rule in this orientation (y down, interior where E > 0): a left edge has
/// its interior to the right (E grows with x: `a > 0`); a top edge is horizontal with
/// its interior below (`a == 0`, E grows with y: `b > 0`).
#[inline]
pub fn is_top_left(a: i64, b: i64) -> bool {
    a > 0 || (a == 0 && b > 0)
}

/// An inclusive-exclusive rectangle of pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelRect {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

/// A triangle ready to rasterize.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SetupTriangle {
    /// Edges opposite vertices 0, 1, 2 (so `E_i / area2` is barycentric `b_i`).
    pub edges: [Edge; 3],
    /// `1 / (2 * area)` in fixed-point units squared.
    pub inv_area2: f64,
    /// Pixels whose centres may be inside; `x0` and `y0` are even (quad-aligned).
    pub bbox: PixelRect,
    /// `z / w` at each vertex.
    pub z: [f32; 3],
    /// `1 / w` at each vertex.
    pub inv_w: [f32; 3],
    /// The vertices' rows in the clipped vertex buffer, in setup order.
    pub vertex: [u32; 3],
    /// Counter-clockwise in NDC.
    pub front_facing: bool,
    /// Submission index of the (unclipped) triangle in its draw.
    pub primitive_id: u32,
}

/// The viewport transform of wgpu (full target, depth 0..1): NDC y up becomes window
/// y down.
#[derive(Clone, Copy, Debug)]
pub struct Viewport {
    pub width: u32,
    pub height: u32,
}

/// Sets up one triangle; `None` if it is culled.
#[inline(always)]
pub fn setup_triangle(
    viewport: &Viewport,
    cull: CullMode,
    clip: [Vec4; 3],
    vertex: [u32; 3],
    primitive_id: u32,
) -> Option<SetupTriangle> {
    // The vertices in lanes 0..3 (lane 3 repeats vertex 0), to window coordinates
    // with the float operations of a GPU's fixed-function stage: multiply by the
    // reciprocal of w, then scale and offset.
    let [c0, c1, c2] = clip;
    let inv_w = Vec4::ONE / Vec4::new(c0.w, c1.w, c2.w, c0.w);
    let half_w = viewport.width as f32 * 0.5;
    let half_h = viewport.height as f32 * 0.5;
    let wx = Vec4::new(c0.x, c1.x, c2.x, c0.x) * inv_w * half_w + half_w;
    let wy = Vec4::new(c0.y, c1.y, c2.y, c0.y) * inv_w * -half_h + half_h;
    let wz = Vec4::new(c0.z, c1.z, c2.z, c0.z) * inv_w;
    if !(wx.is_finite() && wy.is_finite() && wz.is_finite() && inv_w.is_finite()) {
        return None;
    }
    let (sx, sy) = (Fixed24_8::snap4(wx), Fixed24_8::snap4(wy));
    let mut p = [0, 1, 2].map(|i| (sx[i] as i64, sy[i] as i64));
    let area2 = (p[1].0 - p[0].0) * (p[2].1 - p[0].1) - (p[2].0 - p[0].0) * (p[1].1 - p[0].1);
    if area2 == 0 {
        return None;
    }
    // Window y points down, so a triangle counter-clockwise in NDC has negative area.
    let front_facing = area2 < 0;
    match cull {
        CullMode::Back if !front_facing => return None,
        CullMode::Front if front_facing => return None,
        _ => {}
    }
    let mut order = [0usize, 1, 2];
    if area2 < 0 {
        order = [0, 2, 1];
        p.swap(1, 2);
    }
    let area2 = area2.abs();

    // Bounding box of the pixel centres that can be inside, clamped to the viewport.
    let min_x = p.iter().map(|v| v.0).min().unwrap();
    let max_x = p.iter().map(|v| v.0).max().unwrap();
    let min_y = p.iter().map(|v| v.1).min().unwrap();
    let max_y = p.iter().map(|v| v.1).max().unwrap();
    let ceil_div = |v: i64| (v + FIXED_ONE - 1).div_euclid(FIXED_ONE);
    let floor_div = |v: i64| v.div_euclid(FIXED_ONE);
    let x0 = ceil_div(min_x).max(0);
    let y0 = ceil_div(min_y).max(0);
    let x1 = (floor_div(max_x) + 1).min(viewport.width as i64);
    let y1 = (floor_div(max_y) + 1).min(viewport.height as i64);
    if x0 >= x1 || y0 >= y1 {
        return None;
    }
    let bbox = PixelRect {
        x0: (x0 as u32) & !1,
        y0: (y0 as u32) & !1,
        x1: x1 as u32,
        y1: y1 as u32,
    };

    let edges = [
        Edge::new(p[1], p[2]),
        Edge::new(p[2], p[0]),
        Edge::new(p[0], p[1]),
    ];
    Some(SetupTriangle {
        edges,
        inv_area2: 1.0 / area2 as f64,
        bbox,
        z: order.map(|i| wz[i]),
        inv_w: order.map(|i| inv_w[i]),
        vertex: order.map(|i| vertex[i]),
        front_facing,
        primitive_id,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vp() -> Viewport {
        Viewport {
            width: 8,
            height: 8,
        }
    }
    /// Clip coordinates (w = 1) of a window position.
    fn at(x: f32, y: f32) -> Vec4 {
        Vec4::new(x / 4.0 - 1.0, 1.0 - y / 4.0, 0.5, 1.0)
    }

    #[test]
    fn snapping_puts_pixel_centres_on_integers() {
        assert_eq!(Fixed24_8::snap(0.5).0, 0);
        assert_eq!(Fixed24_8::snap(1.5).0, 256);
        assert_eq!(Fixed24_8::snap(1.0).0, 128);
        assert_eq!(Fixed24_8::snap(0.5 + 1.0 / 512.0).0, 1); // tie rounds away from zero
    }

    #[test]
    fn snap4_is_snap_bit_for_bit() {
        // A spread over every binade (bit patterns of both signs, including
        // infinities and NaNs, whose casts saturate or give 0), and the ties
        // `0.5 + (k + 1/2) / 256` with their neighbours, where rounding decides.
        let mut values: Vec<f32> = (0..=u32::MAX).step_by(4093).map(f32::from_bits).collect();
        for k in -70_000i32..70_000 {
            let tie = 0.5 + (k as f32 + 0.5) / FIXED_ONE as f32;
            let b = tie.to_bits();
            values.extend([tie, f32::from_bits(b + 1), f32::from_bits(b - 1)]);
        }
        for v in values.chunks(4) {
            let w = Vec4::from_slice(&[v[0], v[1 % v.len()], v[2 % v.len()], v[3 % v.len()]]);
            let expected = w.to_array().map(|x| Fixed24_8::snap(x).0);
            assert_eq!(Fixed24_8::snap4(w), expected, "{w:?}");
        }
    }

    #[test]
    fn edge_values_are_barycentric_numerators() {
        let t = setup_triangle(
            &vp(),
            CullMode::None,
            [at(0.5, 0.5), at(4.5, 0.5), at(0.5, 4.5)],
            [0, 1, 2],
            0,
        )
        .unwrap();
        // At each vertex its own barycentric is one and the others zero.
        let area2 = (1.0 / t.inv_area2).round() as i64;
        let pos = [(0i64, 0i64), (4, 0), (0, 4)];
        for k in 0..3 {
            let (x, y) = pos[t.vertex[k] as usize];
            for (e, edge) in t.edges.iter().enumerate() {
                assert_eq!(edge.eval(x, y), if e == k { area2 } else { 0 });
            }
        }
    }

    #[test]
    fn zero_area_and_non_finite_are_culled() {
        let line = [at(0.5, 0.5), at(2.5, 2.5), at(4.5, 4.5)];
        assert!(setup_triangle(&vp(), CullMode::None, line, [0, 1, 2], 0).is_none());
        let nan = [
            at(0.5, 0.5),
            Vec4::new(f32::NAN, 0.0, 0.0, 1.0),
            at(4.5, 4.5),
        ];
        assert!(setup_triangle(&vp(), CullMode::None, nan, [0, 1, 2], 0).is_none());
        let inf = [
            at(0.5, 0.5),
            Vec4::new(f32::INFINITY, 0.0, 0.0, 1.0),
            at(4.5, 0.5),
        ];
        assert!(setup_triangle(&vp(), CullMode::None, inf, [0, 1, 2], 0).is_none());
    }

    #[test]
    fn facing_follows_ndc_winding() {
        // Counter-clockwise in NDC (y up) is clockwise on screen (y down).
        let ccw_ndc = [
            Vec4::new(-0.5, -0.5, 0.5, 1.0),
            Vec4::new(0.5, -0.5, 0.5, 1.0),
            Vec4::new(0.0, 0.5, 0.5, 1.0),
        ];
        let t = setup_triangle(&vp(), CullMode::None, ccw_ndc, [0, 1, 2], 0).unwrap();
        assert!(t.front_facing);
        assert!(setup_triangle(&vp(), CullMode::Back, ccw_ndc, [0, 1, 2], 0).is_some());
        assert!(setup_triangle(&vp(), CullMode::Front, ccw_ndc, [0, 1, 2], 0).is_none());
        let cw = [ccw_ndc[0], ccw_ndc[2], ccw_ndc[1]];
        assert!(setup_triangle(&vp(), CullMode::Back, cw, [0, 1, 2], 0).is_none());
    }

    #[test]
    fn top_left_classification() {
        // Edge functions are positive inside; a > 0 means interior to the right (left edge).
        assert!(is_top_left(1, 0));
        assert!(is_top_left(0, 1));
        assert!(!is_top_left(-1, 0));
        assert!(!is_top_left(0, -1));
        assert!(is_top_left(1, -5));
    }
}
