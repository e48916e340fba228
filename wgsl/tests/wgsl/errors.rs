//! Bad input: errors at their line and column with the source line, unsupported
//! features refused at load by name, endless loops stopped by the budget.

use quadraster::quad::{FragmentShader, LaneMask, Quad, F4};
use quadraster_wgsl::{Options, WgslError, WgslShader};

fn load_err(src: &str) -> WgslError {
    WgslShader::new("bad.wgsl", src).unwrap_err()
}

#[test]
fn parse_error_names_file_line_column_and_source_line() {
    let e = load_err(
        "@fragment\nfn main() -> @location(0) vec4<f32> {\n    return vec4<f32>(1.0 +, 0.0);\n}\n",
    );
    let WgslError::Parse { ref at, .. } = e else {
        panic!("{e:?}")
    };
    let at = at.as_ref().unwrap();
    assert_eq!(at.line, 3);
    assert_eq!(at.text, "    return vec4<f32>(1.0 +, 0.0);");
    let msg = e.to_string();
    assert!(
        msg.starts_with(&format!("bad.wgsl:3:{}:", at.column)),
        "{msg}"
    );
    assert!(
        msg.contains("3 |     return vec4<f32>(1.0 +, 0.0);"),
        "{msg}"
    );
}

#[test]
fn validation_error_points_at_its_line() {
    // Parses, but returning a u32 from an f32 function does not validate.
    let e = load_err(
        "fn f() -> f32 {\n    return 1u;\n}\n@fragment\nfn main() -> @location(0) vec4<f32> {\n    return vec4<f32>(f());\n}\n",
    );
    match &e {
        WgslError::Validation { at: Some(at), .. } | WgslError::Parse { at: Some(at), .. } => {
            assert_eq!(at.line, 2, "{e}")
        }
        _ => panic!("{e:?}"),
    }
}

fn unsupported(src: &str) -> (String, u32) {
    match load_err(src) {
        WgslError::Unsupported { feature, at, .. } => (feature, at.map_or(0, |a| a.line)),
        e => panic!("{e}"),
    }
}

#[test]
fn unsupported_features_are_refused_by_name() {
    let (f, line) = unsupported(
        "@group(0) @binding(0) var<storage, read> data: array<f32>;
@fragment
fn main() -> @location(0) vec4<f32> {
    return vec4<f32>(data[0]);
}",
    );
    assert!(f.contains("storage buffers") && f.contains("`data`"), "{f}");
    assert_eq!(line, 1);

    let (f, line) = unsupported(
        "@group(0) @binding(0) var t: texture_2d_array<f32>;
@group(0) @binding(1) var s: sampler;
@fragment
fn main(@location(0) uv: vec2<f32>) -> @location(0) vec4<f32> {
    return textureSample(t, s, uv, 0);
}",
    );
    assert!(
        f.contains("textures other than texture_2d<f32> (`t`)"),
        "{f}"
    );
    assert_eq!(line, 1);

    let (f, line) = unsupported(
        "@group(0) @binding(0) var t: texture_2d<f32>;
@group(0) @binding(1) var s: sampler;
@fragment
fn main(@location(0) uv: vec2<f32>) -> @location(0) vec4<f32> {
    return textureGather(0, t, s, uv);
}",
    );
    assert!(
        f.contains("textureSample with an offset, array index"),
        "{f}"
    );
    assert_eq!(line, 5);

    let (f, _) = unsupported(
        "@fragment
fn main(@builtin(sample_index) i: u32) -> @location(0) vec4<f32> {
    return vec4<f32>(f32(i));
}",
    );
    assert!(f.contains("sample_index"), "{f}");

    let (f, _) = unsupported(
        "struct O { @location(0) c: vec4<f32>, @builtin(frag_depth) d: f32 }
@fragment
fn main() -> O {
    return O(vec4<f32>(1.0), 0.5);
}",
    );
    assert!(f.contains("frag_depth"), "{f}");

    let (f, line) = unsupported(
        "@fragment
fn main(@location(0) x: f32) -> @location(0) vec4<f32> {
    let v = pack4x8unorm(vec4<f32>(x));
    return vec4<f32>(f32(v));
}",
    );
    assert!(f.contains("pack4x8unorm"), "{f}");
    assert_eq!(line, 3);
}

#[test]
fn a_storage_buffer_of_another_entry_point_is_not_refused() {
    // The compute entry point's buffer is never read by the fragment one.
    let s = WgslShader::new(
        "ok.wgsl",
        "@group(0) @binding(0) var<storage, read_write> out: array<f32>;
@compute @workgroup_size(1)
fn cs() { out[0] = 1.0; }
@fragment
fn fs() -> @location(0) vec4<f32> { return vec4<f32>(1.0); }",
    );
    assert!(s.is_ok(), "{}", s.unwrap_err());
}

#[test]
fn entry_point_choice() {
    let src = "@fragment fn a() -> @location(0) vec4<f32> { return vec4<f32>(1.0); }
@fragment fn b() -> @location(0) vec4<f32> { return vec4<f32>(2.0); }";
    let e = WgslShader::new("two.wgsl", src).unwrap_err().to_string();
    assert!(e.contains("several @fragment entry points (a, b)"), "{e}");
    let opts = Options {
        entry_point: Some("c".into()),
        ..Options::default()
    };
    let e = WgslShader::with_options("two.wgsl", src, &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no @fragment entry point named `c`"), "{e}");
}

#[test]
fn an_endless_loop_is_stopped_at_its_line() {
    let opts = Options {
        iteration_budget: 1000,
        ..Options::default()
    };
    let s = WgslShader::with_options(
        "spin.wgsl",
        "@fragment
fn main(@location(0) x: f32) -> @location(0) vec4<f32> {
    var v = x;
    while v == v {
        v = v + 1.0;
    }
    return vec4<f32>(v);
}",
        &opts,
    )
    .unwrap();
    let zeros = [0.0f32; 2];
    let q = Quad {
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
        varyings: [&zeros, &zeros, &zeros],
    };
    let (_, kept) = s.shade_kept(&q);
    assert_eq!(kept, LaneMask::NONE, "a stopped quad writes nothing");
    let e = s.take_error().unwrap_err();
    let WgslError::IterationBudget { ref at, budget, .. } = e else {
        panic!("{e:?}")
    };
    assert_eq!(budget, 1000);
    assert_eq!(at.as_ref().unwrap().line, 4, "{e}");
    assert!(e.to_string().contains("4 |     while v == v {"), "{e}");
    // Taken: the next run is clean again (and stops again).
    assert!(s.take_error().is_ok());
    s.shade_kept(&q);
    assert!(s.take_error().is_err());
}
