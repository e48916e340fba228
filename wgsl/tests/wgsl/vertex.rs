//! The vertex stage: `WgslShader::vertex` runs a `@vertex` entry point as the
//! library's `VertexShader`, its varyings feeding a WGSL fragment stage.

use quadraster::raster::{self, DrawOptions, PipelineState, VertexShader};
use quadraster::target::Target;
use quadraster_wgsl::{Options, WgslShader};

const SRC: &str = "
struct Offset { by: vec2<f32>, scale: f32 }
@group(0) @binding(0) var<uniform> offset: Offset;
struct Out {
    @location(3) tint: vec3<f32>,
    @builtin(position) clip: vec4<f32>,
    @location(1) corner: vec2<f32>,
}
@vertex
fn vs(@builtin(vertex_index) vi: u32, @location(0) lift: f32) -> Out {
    // A triangle covering the whole target, from the index alone.
    let c = vec2<f32>(f32((vi << 1u) & 2u), f32(vi & 2u));
    var o: Out;
    o.clip = vec4<f32>((c * 2.0 - 1.0) * offset.scale + vec2<f32>(offset.by), lift, 1.0);
    o.corner = c;
    o.tint = vec3<f32>(f32(vi), 0.5, lift);
    return o;
}
@fragment
fn fs(@location(1) corner: vec2<f32>, @location(3) tint: vec3<f32>) -> @location(0) vec4<f32> {
    return vec4<f32>(corner, tint.y, 1.0);
}
";

fn vertex_stage() -> WgslShader {
    let mut vs = WgslShader::vertex("v.wgsl", SRC, &Options::default()).unwrap();
    vs.set_f32(0, 0, "by", &[0.0, 0.0]).unwrap();
    vs.set_f32(0, 0, "scale", &[1.0]).unwrap();
    vs.set_attribute(0, vec![0.25, 0.5, 0.75]).unwrap();
    vs
}

#[test]
fn vertex_index_attributes_and_uniforms_give_position_and_varyings() {
    let vs = vertex_stage();
    // Outputs in location order, whatever the struct's member order.
    assert_eq!(vs.vertex_outputs(), vec![(1, 0, 2), (3, 2, 3)]);
    assert_eq!(vs.varying_count(), 5);
    let mut v = [9.0; 5];
    let p = vs.shade_vertex(1, &mut v);
    vs.take_error().unwrap();
    assert_eq!(p.to_array(), [3.0, -1.0, 0.5, 1.0]);
    assert_eq!(v, [2.0, 0.0, 1.0, 0.5, 0.5]);
    let p = vs.shade_vertex(2, &mut v);
    assert_eq!(p.to_array(), [-1.0, 3.0, 0.75, 1.0]);
    assert_eq!(v, [0.0, 2.0, 2.0, 0.5, 0.75]);
    // Past the attribute's end: zeros.
    let p = vs.shade_vertex(4, &mut v);
    assert_eq!(p.z, 0.0);
}

#[test]
fn a_wgsl_vertex_stage_feeds_a_wgsl_fragment_stage() {
    let vs = vertex_stage();
    let mut fs = WgslShader::new("f.wgsl", SRC).unwrap();
    for (location, first, _) in vs.vertex_outputs() {
        fs.map_location(location, first).unwrap();
    }
    let (w, h) = (8, 4);
    let mut target = Target::new(w, h, [0.0; 4]);
    raster::draw(
        &mut target,
        &PipelineState::default(),
        &vs,
        3,
        &[0, 1, 2],
        &fs,
        DrawOptions::default(),
    )
    .unwrap();
    vs.take_error().unwrap();
    fs.take_error().unwrap();
    let img = target.resolve_color();
    // corner = the pixel centre's NDC mapped to 0..1 (y up): x = (px + 0.5) / w.
    for y in 0..h {
        for x in 0..w {
            let p = img.pixels[(y * w + x) as usize];
            let want = [
                (x as f32 + 0.5) / w as f32,
                1.0 - (y as f32 + 0.5) / h as f32,
            ];
            assert!((p[0] - want[0]).abs() < 1e-6, "{x},{y}: {p:?}");
            assert!((p[1] - want[1]).abs() < 1e-6, "{x},{y}: {p:?}");
            assert_eq!(p[2], 0.5);
        }
    }
}

#[test]
fn stages_are_refused_where_the_other_is_drawn() {
    let e = WgslShader::vertex(
        "f.wgsl",
        "@fragment fn f() -> @location(0) vec4<f32> { return vec4<f32>(); }",
        &Options::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("no @vertex entry point"), "{e}");
    let vs = vertex_stage();
    let mut v = [0.0; 5];
    // A fragment stage drawn as a vertex shader: an error, not a wrong image.
    let fs = WgslShader::new("f.wgsl", SRC).unwrap();
    fs.shade_vertex(0, &mut v);
    let e = fs.take_error().unwrap_err();
    assert!(
        e.to_string()
            .contains("a fragment stage drawn as a vertex shader"),
        "{e}"
    );
    assert!(vs.trace_quad(&dummy_quad()).is_err());
}

fn dummy_quad() -> quadraster::quad::Quad<'static> {
    use quadraster::quad::{LaneMask, Quad, F4};
    static V: [f32; 0] = [];
    Quad {
        x: 0,
        y: 0,
        live: LaneMask::ALL,
        coverage: LaneMask::ALL,
        bary_linear: [F4::ONE, F4::ZERO, F4::ZERO],
        bary: [F4::ONE, F4::ZERO, F4::ZERO],
        depth: F4::ZERO,
        inv_w: F4::ONE,
        front_facing: true,
        primitive_id: 0,
        varyings: [&V, &V, &V],
    }
}
