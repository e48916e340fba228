//! dpdx/dpdy/fwidth, fine and coarse, on a known quad: the library's definitions
//! (`quadraster::quad`, the Vulkan specification's lane order).

use quadraster::quad::{Derivatives, LaneMask, F4};

use super::{run, shader};

fn derivative(call: &str, x: [f32; 4]) -> [f32; 4] {
    let s = shader(&format!(
        "@fragment
        fn main(@location(0) x: f32) -> @location(0) vec4<f32> {{
            return vec4<f32>({call}, 0.0, 0.0, 1.0);
        }}"
    ));
    run(&s, x, [0.0; 4], LaneMask::ALL).0[0]
}

#[test]
fn fine_and_coarse_on_a_known_quad() {
    // Lanes: 0 top-left, 1 top-right, 2 bottom-left, 3 bottom-right.
    let p = [1.0, 3.0, 7.0, 15.0];
    assert_eq!(derivative("dpdxFine(x)", p), [2.0, 2.0, 8.0, 8.0]);
    assert_eq!(derivative("dpdyFine(x)", p), [6.0, 12.0, 6.0, 12.0]);
    assert_eq!(derivative("dpdxCoarse(x)", p), [2.0; 4]);
    assert_eq!(derivative("dpdyCoarse(x)", p), [6.0; 4]);
    assert_eq!(derivative("fwidthFine(x)", p), [8.0, 14.0, 14.0, 20.0]);
    assert_eq!(derivative("fwidthCoarse(x)", p), [8.0; 4]);
    // The plain forms are fine, as the library's (and lavapipe's).
    assert_eq!(derivative("dpdx(x)", p), [2.0, 2.0, 8.0, 8.0]);
    assert_eq!(derivative("dpdy(x)", p), [6.0, 12.0, 6.0, 12.0]);
    assert_eq!(derivative("fwidth(x)", p), [8.0, 14.0, 14.0, 20.0]);
}

#[test]
fn the_same_bits_as_the_library() {
    let p = [0.1f32, -0.73, 2.5e-3, 9.75];
    let f = F4(p);
    assert_eq!(derivative("dpdxFine(x * x)", p), (f * f).ddx_fine().0);
    assert_eq!(derivative("dpdyCoarse(x * x)", p), (f * f).ddy_coarse().0);
    assert_eq!(derivative("fwidth(sin(x))", p), f.sin().fwidth().0);
}

#[test]
fn vector_derivatives_per_component() {
    let s = shader(
        "@fragment
        fn main(@location(0) x: f32) -> @location(0) vec4<f32> {
            return vec4<f32>(dpdx(vec2<f32>(x, 2.0 * x)), dpdyCoarse(vec2<f32>(-x, x * x)));
        }",
    );
    let (o, _) = run(&s, [1.0, 3.0, 7.0, 15.0], [0.0; 4], LaneMask::ALL);
    assert_eq!(o[0], [2.0, 2.0, 8.0, 8.0]);
    assert_eq!(o[1], [4.0, 4.0, 16.0, 16.0]);
    assert_eq!(o[2], [-6.0; 4]);
    assert_eq!(o[3], [48.0; 4]);
}

#[test]
fn builtin_inputs() {
    // The quad at (10, 20): pixel centres at +0.5; depth 0.5, 1/w 0.25; front facing.
    let s = shader(
        "@fragment
        fn main(@builtin(position) p: vec4<f32>, @builtin(front_facing) ff: bool)
            -> @location(0) vec4<f32> {
            return vec4<f32>(p.x, p.y, p.z + p.w, select(0.0, 1.0, ff));
        }",
    );
    let (o, _) = run(&s, [0.0; 4], [0.0; 4], LaneMask::ALL);
    assert_eq!(o[0], [10.5, 11.5, 10.5, 11.5]);
    assert_eq!(o[1], [20.5, 20.5, 21.5, 21.5]);
    assert_eq!(o[2], [0.75; 4]);
    assert_eq!(o[3], [1.0; 4]);
}

#[test]
fn interpolation_qualifiers() {
    use quadraster::quad::Quad;
    use quadraster_wgsl::WgslShader;
    // Vertex values 2, 4, 8; perspective barycentrics differ from the linear ones.
    let v = [[2.0f32], [4.0], [8.0]];
    let lin = [F4::splat(0.5), F4::splat(0.25), F4::splat(0.25)];
    let persp = [F4::splat(0.25), F4::splat(0.5), F4::splat(0.25)];
    let q = Quad {
        x: 0,
        y: 0,
        live: LaneMask::ALL,
        coverage: LaneMask::ALL,
        bary_linear: lin,
        bary: persp,
        depth: F4::ZERO,
        inv_w: F4::ONE,
        front_facing: false,
        primitive_id: 3,
        varyings: [&v[0], &v[1], &v[2]],
    };
    let s = WgslShader::new(
        "interp.wgsl",
        "enable primitive_index;
        @fragment
        fn main(@location(0) p: f32,
                @location(1) @interpolate(linear) l: f32,
                @location(2) @interpolate(flat) f: f32,
                @builtin(primitive_index) id: u32,
                @builtin(front_facing) ff: bool) -> @location(0) vec4<f32> {
            return vec4<f32>(p, l, f, f32(id) + select(0.0, 10.0, ff));
        }",
    )
    .unwrap();
    let mut s = s;
    for loc in 0..3 {
        s.map_location(loc, 0).unwrap();
    }
    use quadraster::quad::FragmentShader;
    let c = s.shade(&q);
    // 2 + 0.5 (4 - 2) + 0.25 (8 - 2) = 4.5; 2 + 0.25 2 + 0.25 6 = 4; flat: vertex 0.
    assert_eq!(c.x.0, [4.5; 4]);
    assert_eq!(c.y.0, [4.0; 4]);
    assert_eq!(c.z.0, [2.0; 4]);
    assert_eq!(c.w.0, [3.0; 4]);
}

#[test]
fn overrides_from_the_host_and_their_defaults() {
    use quadraster_wgsl::Options;
    let src = "override GAIN: f32 = 2.0;
        override ON: bool = false;
        @fragment
        fn main(@location(0) x: f32) -> @location(0) vec4<f32> {
            if ON { return vec4<f32>(x * GAIN, 1.0, 0.0, 1.0); }
            return vec4<f32>(x * GAIN, 0.0, 0.0, 1.0);
        }";
    let s = shader(src);
    let (o, _) = run(&s, [1.0, 2.0, 3.0, 4.0], [0.0; 4], LaneMask::ALL);
    assert_eq!((o[0], o[1]), ([2.0, 4.0, 6.0, 8.0], [0.0; 4]));
    let mut opts = Options::default();
    opts.overrides.insert("GAIN".into(), 0.5);
    opts.overrides.insert("ON".into(), 1.0);
    let s = super::shader_with(src, &opts);
    let (o, _) = run(&s, [1.0, 2.0, 3.0, 4.0], [0.0; 4], LaneMask::ALL);
    assert_eq!((o[0], o[1]), ([0.5, 1.0, 1.5, 2.0], [1.0; 4]));
}
