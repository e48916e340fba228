//! Uniform buffers from bytes, with WGSL's layout rules (offsets derived by hand from
//! the WGSL specification's AlignOf/SizeOf table).

use quadraster::quad::LaneMask;

use super::{run, shader};

const SRC: &str = "
struct Inner { a: f32, b: vec2<f32> }
struct U {
    v3: vec3<f32>,           // offset 0, size 12, align 16
    s: f32,                  // 12: packs into v3's last 4 bytes
    arr: array<vec3<f32>, 2>,// 16: stride 16
    m: mat3x3<f32>,          // 48: columns of vec3, stride 16, size 48
    inner: Inner,            // 96: align 8 (vec2), b at 96 + 8
    k: u32,                  // 112
    i: i32,                  // 116
}
@group(1) @binding(2) var<uniform> u: U;
@fragment
fn main(@location(0) x: f32) -> @location(0) vec4<f32> {
    let j = u32(x);
    return vec4<f32>(u.v3.z + u.s, u.arr[j].y, u.m[j % 3u].z + u.inner.b.y,
                     f32(u.k) + f32(u.i));
}";

#[test]
fn layout_of_a_uniform_struct() {
    let mut s = shader(SRC);
    let b = s.uniform_bindings();
    assert_eq!(b.len(), 1);
    assert_eq!((b[0].group, b[0].binding, b[0].name.as_str()), (1, 2, "u"));
    // 120 bytes of members, rounded up to the struct's alignment, 16.
    assert_eq!(b[0].size, 128);
    for (path, want) in [
        ("v3", (0, 12)),
        ("s", (12, 4)),
        ("arr", (16, 32)),
        ("arr[1]", (32, 12)),
        ("m", (48, 48)),
        ("m[2]", (80, 12)),
        ("inner", (96, 16)),
        ("inner.b", (104, 8)),
        ("k", (112, 4)),
        ("i", (116, 4)),
    ] {
        assert_eq!(s.uniform_field(1, 2, path).unwrap(), want, "{path}");
    }
    // Bytes written at those offsets are what the shader reads.
    let mut bytes = vec![0u8; 128];
    let mut put = |o: usize, v: f32| bytes[o..o + 4].copy_from_slice(&v.to_le_bytes());
    put(8, 1.0); // v3.z
    put(12, 2.0); // s
    put(16 + 4, 10.0); // arr[0].y
    put(32 + 4, 20.0); // arr[1].y
    put(48 + 8, 100.0); // m[0].z
    put(64 + 8, 200.0); // m[1].z
    put(80 + 8, 300.0); // m[2].z
    put(104 + 4, 0.5); // inner.b.y
    bytes[112..116].copy_from_slice(&7u32.to_le_bytes());
    bytes[116..120].copy_from_slice(&(-3i32).to_le_bytes());
    s.set_uniform_bytes(1, 2, &bytes).unwrap();
    let (o, _) = run(&s, [0.0, 1.0, 2.0, 1.0], [0.0; 4], LaneMask::ALL);
    assert_eq!(o[0], [3.0; 4]);
    // Out-of-range array indices clamp (x = 2 reads arr[1]).
    assert_eq!(o[1], [10.0, 20.0, 20.0, 20.0]);
    assert_eq!(o[2], [100.5, 200.5, 300.5, 200.5]);
    assert_eq!(o[3], [4.0; 4]);

    // The same through the field setters.
    let mut t = shader(SRC);
    t.set_f32(1, 2, "v3", &[0.0, 0.0, 1.0]).unwrap();
    t.set_f32(1, 2, "s", &[2.0]).unwrap();
    t.set_f32(1, 2, "arr[0]", &[0.0, 10.0, 0.0]).unwrap();
    t.set_f32(1, 2, "arr[1].y", &[20.0]).unwrap_err();
    t.set_f32(1, 2, "arr[1]", &[0.0, 20.0, 0.0]).unwrap();
    t.set_f32(
        1,
        2,
        "m",
        &[0.0, 0.0, 100.0, 0.0, 0.0, 200.0, 0.0, 0.0, 300.0],
    )
    .unwrap();
    t.set_f32(1, 2, "inner.b", &[0.0, 0.5]).unwrap();
    t.set_u32(1, 2, "k", &[7]).unwrap();
    t.set_i32(1, 2, "i", &[-3]).unwrap();
    assert_eq!(t.uniform_bytes(1, 2).unwrap(), &bytes[..]);
}

#[test]
fn bad_bindings_are_errors() {
    let mut s = shader(SRC);
    let e = s
        .set_uniform_bytes(0, 0, &[0; 128])
        .unwrap_err()
        .to_string();
    assert!(e.contains("@group(0) @binding(0)"), "{e}");
    let e = s.set_uniform_bytes(1, 2, &[0; 64]).unwrap_err().to_string();
    assert!(e.contains("needs 128 bytes, got 64"), "{e}");
    let e = s.set_f32(1, 2, "nope", &[1.0]).unwrap_err().to_string();
    assert!(e.contains("no member `nope`"), "{e}");
    let e = s.set_f32(1, 2, "k", &[1.0]).unwrap_err().to_string();
    assert!(e.contains("holds U32"), "{e}");
    let e = s.set_f32(1, 2, "v3", &[1.0]).unwrap_err().to_string();
    assert!(e.contains("has 3 components, got 1"), "{e}");
    let e = s
        .set_f32(1, 2, "arr[5]", &[1.0, 2.0, 3.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("out of range"), "{e}");
}
