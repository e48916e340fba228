//! `texture_2d<f32>` and `sampler` through the library's sampler: every texture
//! built-in the executor runs gives the bits of the library's own call on the same
//! quad (the implicit level of detail from the coordinate's fine derivatives, as the
//! standard shader samples its base colour).

use std::sync::Arc;

use quadraster::quad::{Derivatives, LaneMask, F4, V2};
use quadraster::texture::{Filter, Sampler, Texture};

use super::{run, shader};

/// 8x8 texels, each a different colour, and its mip chain.
fn texture() -> Arc<Texture> {
    let data = (0..64)
        .map(|i| {
            let (x, y) = ((i % 8) as f32, (i / 8) as f32);
            [x / 7.0, y / 7.0, ((x * 3.0 + y * 5.0) % 8.0) / 7.0, 1.0]
        })
        .collect();
    Arc::new(Texture::from_rgba32f(8, 8, data))
}

const HEAD: &str = "
@group(0) @binding(0) var t: texture_2d<f32>;
@group(0) @binding(1) var s: sampler;
";

/// Runs `body` (a function of `uv` returning vec4) on a quad whose uv lanes are
/// `u`, `v`; returns the four channels' lanes.
fn sample(body: &str, sampler: Sampler, u: [f32; 4], v: [f32; 4]) -> [[f32; 4]; 4] {
    let src = format!(
        "{HEAD}@fragment\nfn main(@location(0) x: f32, @location(1) y: f32) -> @location(0) vec4<f32> {{\n    let uv = vec2<f32>(x, y);\n    {body}\n}}"
    );
    let mut s = shader(&src);
    s.set_texture(0, 0, texture()).unwrap();
    if s.resource_bindings().len() == 2 {
        s.set_sampler(0, 1, sampler).unwrap();
    }
    run(&s, u, v, LaneMask::ALL).0
}

fn lanes(c: quadraster::quad::V4) -> [[f32; 4]; 4] {
    [c.x.0, c.y.0, c.z.0, c.w.0]
}

const U: [f32; 4] = [0.11, 0.29, 0.13, 0.33];
const V: [f32; 4] = [0.21, 0.22, 0.47, 0.49];

#[test]
fn sample_functions_are_the_librarys_bit_for_bit() {
    let tex = texture();
    let uv = V2::new(F4(U), F4(V));
    for smp in [
        Sampler::new(Filter::Nearest),
        Sampler::new(Filter::Bilinear),
        Sampler::new(Filter::Trilinear).with_anisotropy(8),
    ] {
        let auto = tex.sample_grad(&smp, uv, uv.ddx_fine(), uv.ddy_fine());
        assert_eq!(
            sample("return textureSample(t, s, uv);", smp, U, V),
            lanes(auto),
            "{smp:?}"
        );
        let level = tex.sample_level(&smp, uv, F4::splat(1.5));
        assert_eq!(
            sample("return textureSampleLevel(t, s, uv, 1.5);", smp, U, V),
            lanes(level)
        );
        let (gx, gy) = (
            V2::new(F4::splat(0.3), F4::ZERO),
            V2::new(F4::ZERO, F4::splat(0.05)),
        );
        assert_eq!(
            sample(
                "return textureSampleGrad(t, s, uv, vec2<f32>(0.3, 0.0), vec2<f32>(0.0, 0.05));",
                smp,
                U,
                V
            ),
            lanes(tex.sample_grad(&smp, uv, gx, gy))
        );
        let lod = tex.lod(&smp, uv.ddx_fine(), uv.ddy_fine()) + F4::splat(1.0);
        assert_eq!(
            sample("return textureSampleBias(t, s, uv, 1.0);", smp, U, V),
            lanes(tex.sample_level(&smp, uv, lod))
        );
    }
}

#[test]
fn load_and_dimensions_read_the_texels_and_sizes() {
    let tex = texture();
    let smp = Sampler::default();
    // Lanes 0 and 1 load texels of level 0; lanes 2 and 3 ask level 1 (4x4) for
    // texels outside it: zero.
    let got = sample(
        "let p = vec2<i32>(i32(uv.x), i32(uv.y));
    return textureLoad(t, p, i32(uv.x > 5.5));",
        smp,
        [1.0, 4.0, 6.0, 7.0],
        [2.0, 7.0, 1.0, 0.0],
    );
    let want = [tex.fetch(0, 1, 2), tex.fetch(0, 4, 7), [0.0; 4], [0.0; 4]];
    assert_ne!(want[0], want[1]);
    for l in 0..4 {
        assert_eq!(
            [got[0][l], got[1][l], got[2][l], got[3][l]],
            want[l],
            "lane {l}"
        );
    }
    let got = sample(
        "let d = textureDimensions(t, u32(uv.x));
    return vec4<f32>(f32(d.x), f32(d.y), f32(textureNumLevels(t)), f32(textureDimensions(t).x));",
        smp,
        [0.0, 1.0, 3.0, 9.0],
        [0.0; 4],
    );
    assert_eq!(got[0], [8.0, 4.0, 1.0, 1.0]);
    assert_eq!(got[2], [tex.levels() as f32; 4]);
    assert_eq!(got[3], [8.0; 4]);
}

#[test]
fn an_unbound_texture_is_an_error_not_an_image() {
    let src = format!(
        "{HEAD}@fragment\nfn main(@location(0) x: f32) -> @location(0) vec4<f32> {{ return textureSample(t, s, vec2<f32>(x)); }}"
    );
    let mut s = shader(&src);
    assert_eq!(
        s.resource_bindings(),
        [
            (0, 0, "t".to_string(), true),
            (0, 1, "s".to_string(), false)
        ]
    );
    s.set_sampler(0, 1, Sampler::default()).unwrap();
    assert!(
        s.set_texture(0, 1, texture()).is_err(),
        "binding 1 is the sampler"
    );
    use quadraster::quad::FragmentShader;
    let v0 = [0.0f32, 0.0];
    let quad = quadraster::quad::Quad {
        x: 0,
        y: 0,
        live: LaneMask::ALL,
        coverage: LaneMask::ALL,
        bary_linear: [F4::ONE, F4::ZERO, F4::ZERO],
        bary: [F4::ONE, F4::ZERO, F4::ZERO],
        depth: F4::splat(0.5),
        inv_w: F4::ONE,
        front_facing: true,
        primitive_id: 0,
        varyings: [&v0, &v0, &v0],
    };
    let (_, kept) = s.shade_kept(&quad);
    assert_eq!(kept, LaneMask::NONE);
    let e = s.take_error().unwrap_err().to_string();
    assert!(
        e.contains("texture `t` (@group(0) @binding(0)) is not bound"),
        "{e}"
    );
}
