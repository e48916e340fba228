//! Texture sampling through the public API: LOD from real quad derivatives, mip
//! generation, filtering, addressing, sRGB decoding and the NaN guards.

use quadraster::quad::{Derivatives, F4, LANE_OFFSETS, V2};
use quadraster::texture::{
    mip_level_count, Address, ColorSpace, Filter, Sampler, Texture, TextureError,
};

/// A `size` x `size` chain whose level `l` is the constant `[l, 0, 0, 1]`, so a sample's
/// red channel says which level (or blend of levels) was read.
fn level_coloured(size: u32) -> Texture {
    let levels = (0..mip_level_count(size, size))
        .map(|l| {
            let s = (size >> l).max(1) as usize;
            vec![[l as f32, 0.0, 0.0, 1.0]; s * s]
        })
        .collect();
    Texture::from_mip_chain(size, size, levels)
}

/// The uv of the quad at pixel `(x0, y0)`, `uv = pixel centre * (su, sv)`: lanes in
/// TL, TR, BL, BR order, so `ddx_fine` is `su` and `ddy_fine` is `sv`.
fn uv_quad(x0: u32, y0: u32, su: f32, sv: f32) -> V2 {
    let lane = |i: usize, scale: f32, axis: usize| {
        let (dx, dy) = LANE_OFFSETS[i];
        let p = if axis == 0 { x0 + dx } else { y0 + dy };
        (p as f32 + 0.5) * scale
    };
    V2::new(
        F4(std::array::from_fn(|i| lane(i, su, 0))),
        F4(std::array::from_fn(|i| lane(i, sv, 1))),
    )
}

/// A deterministic pattern in `[0, 1]` with detail at every scale.
fn pattern(w: u32, h: u32) -> Texture {
    let data = (0..w * h)
        .map(|i| {
            let h = i.wrapping_mul(2_654_435_761) >> 8;
            let c = |s: u32| ((h >> s) & 0xff) as f32 / 255.0;
            [c(0), c(8), c(16), 1.0]
        })
        .collect();
    Texture::from_rgba32f(w, h, data)
}

fn assert_lanes(v: F4, want: f32, what: &str) {
    for (i, &x) in v.0.iter().enumerate() {
        assert_eq!(x, want, "{what}: lane {i} = {x}, want {want}");
    }
}

#[test]
fn known_uv_scale_gives_known_level() {
    let tex = level_coloured(256);
    assert_eq!(tex.levels(), 9);
    let nearest = Sampler::new(Filter::Nearest);
    let trilinear = Sampler::new(Filter::Trilinear);
    for (k, lambda) in [(1.0, 0.0), (2.0, 1.0), (4.0, 2.0), (8.0, 3.0), (0.5, 0.0)] {
        let uv = uv_quad(10, 6, k / 256.0, k / 256.0);
        let (ddx, ddy) = (uv.ddx_fine(), uv.ddy_fine());
        assert_lanes(
            tex.lod(&trilinear, ddx, ddy),
            lambda,
            &format!("lod, k = {k}"),
        );
        for info in tex.lod_info(&trilinear, ddx, ddy) {
            assert_eq!((info.rho_x, info.rho_y, info.n), (k, k, 1));
            assert_eq!(info.lambda_base, k.log2());
        }
        // Through sample(): the implicit fine derivatives pick the level.
        assert_lanes(
            tex.sample(&nearest, uv).x,
            lambda,
            &format!("nearest, k = {k}"),
        );
        assert_lanes(
            tex.sample(&trilinear, uv).x,
            lambda,
            &format!("trilinear, k = {k}"),
        );
    }
    // Between levels: k = 3 is lambda = log2 3 = 1.585; nearest rounds to 2, trilinear
    // blends levels 1 and 2 to 1 + frac.
    let uv = uv_quad(10, 6, 3.0 / 256.0, 3.0 / 256.0);
    assert_lanes(tex.sample(&nearest, uv).x, 2.0, "nearest, k = 3");
    for r in tex.sample(&trilinear, uv).x.0 {
        assert!((r - 3f32.log2()).abs() < 1e-6, "trilinear, k = 3: {r}");
    }
}

#[test]
fn implicit_lod_is_per_pixel_fine() {
    // u scales by 2 texels/pixel on the top row and 8 on the bottom, offset so the left
    // column has du/dy = 0 and the right 6; v moves 1 texel/pixel down. Coarse derivatives
    // would give every lane lane 0's footprint (lambda 1); fine ones give each its own.
    let tex = level_coloured(256);
    let uv = V2::new(
        F4::new(1.0, 3.0, 1.0, 9.0) / 256.0,
        F4::new(0.5, 0.5, 1.5, 1.5) / 256.0,
    );
    let tri = Sampler::new(Filter::Trilinear);
    let info = tex.lod_info(&tri, uv.ddx_fine(), uv.ddy_fine());
    let rho: Vec<_> = info.iter().map(|i| (i.rho_x, i.rho_y)).collect();
    let r37 = 37f32.sqrt();
    assert_eq!(rho, [(2.0, 1.0), (2.0, r37), (8.0, 1.0), (8.0, r37)]);
    let tr = info[1].lambda;
    assert!((tr - r37.log2()).abs() < 1e-6, "{tr}");
    let r = tex.sample(&tri, uv).x;
    assert_eq!([r.0[0], r.0[2], r.0[3]], [1.0, 3.0, 3.0]);
    assert!((r.0[1] - tr).abs() < 1e-6);
    // Nearest level: 2.60 rounds to 3.
    assert_lanes(
        tex.sample(&Sampler::new(Filter::Nearest), uv).x - F4::new(1.0, 3.0, 3.0, 3.0),
        0.0,
        "nearest levels",
    );
}

#[test]
fn anisotropic_footprint_picks_minor_axis_level() {
    let tex = level_coloured(256);
    let aniso = Sampler::new(Filter::Trilinear).with_anisotropy(4);
    // 4:1 footprint, rho_x = 8, rho_y = 2.
    let uv = uv_quad(20, 30, 8.0 / 256.0, 2.0 / 256.0);
    let (ddx, ddy) = (uv.ddx_fine(), uv.ddy_fine());
    for info in tex.lod_info(&aniso, ddx, ddy) {
        assert_eq!((info.rho_x, info.rho_y), (8.0, 2.0));
        assert_eq!(info.n, 4);
        assert_eq!(info.lambda, 1.0, "log2(rho_min)");
        assert_eq!(info.axis, [8.0 / 256.0, 0.0], "spread along x");
    }
    assert_lanes(tex.sample(&aniso, uv).x, 1.0, "aniso 4:1");
    // Isotropic would use rho_max.
    let iso = Sampler::new(Filter::Trilinear);
    assert_lanes(tex.sample(&iso, uv).x, 3.0, "iso 4:1");

    // 64:1 footprint (rho_y = 64 major this time), clamped to 16 samples: lambda = log2(64/16).
    let uv = uv_quad(20, 30, 1.0 / 256.0, 64.0 / 256.0);
    let a16 = Sampler::new(Filter::Trilinear).with_anisotropy(16);
    for info in tex.lod_info(&a16, uv.ddx_fine(), uv.ddy_fine()) {
        assert_eq!((info.n, info.lambda), (16, 2.0));
        assert_eq!(info.axis, [0.0, 64.0 / 256.0], "spread along y");
    }
    assert_lanes(tex.sample(&a16, uv).x, 2.0, "aniso 64:1 at 16x");
    let a99 = Sampler::new(Filter::Trilinear).with_anisotropy(99);
    assert_eq!(a99.max_anisotropy, 16);
    // A raw field above 16 is clamped where used.
    let raw = Sampler {
        max_anisotropy: 1000,
        ..a16
    };
    assert_eq!(tex.lod_info(&raw, uv.ddx_fine(), uv.ddy_fine())[0].n, 16);
}

#[test]
fn anisotropic_samples_follow_the_extension_reference() {
    // The N samples sit at uv + d_major (i / (N + 1) - 1/2), i = 1..=N, averaged.
    let tex = pattern(64, 64);
    let s = Sampler::new(Filter::Trilinear).with_anisotropy(16);
    let uv = V2::new(
        F4::new(0.3, 0.31, 0.3, 0.31),
        F4::new(0.6, 0.6, 0.605, 0.605),
    );
    // rho_x = 13.8, rho_y = 1.86: N = 8, lambda = log2(13.8 / 8) = 0.78.
    let ddx = V2::new(F4::splat(0.2), F4::splat(0.08));
    let ddy = V2::new(F4::splat(-0.008), F4::splat(0.028));
    let got = tex.sample_grad(&s, uv, ddx, ddy);
    let info = tex.lod_info(&s, ddx, ddy);
    for (lane, &i0) in info.iter().enumerate() {
        assert!(i0.n == 8 && i0.lambda.fract() != 0.0, "{i0:?}");
        let mut acc = [0.0f32; 4];
        for i in 1..=i0.n {
            let t = i as f32 / (i0.n as f32 + 1.0) - 0.5;
            let p = V2::splat(glam::Vec2::new(
                uv.x.0[lane] + i0.axis[0] * t,
                uv.y.0[lane] + i0.axis[1] * t,
            ));
            let r = tex.sample_level(&s, p, F4::splat(i0.lambda)).lane(0);
            for c in 0..4 {
                acc[c] += r[c];
            }
        }
        let want = acc.map(|c| c / i0.n as f32);
        assert_eq!(got.lane(lane).to_array(), want, "lane {lane}");
    }
}

#[test]
fn box_filter_mips() {
    #[rustfmt::skip]
    let v = [
        1.0, 2.0, 3.0, 4.0,
        5.0, 6.0, 7.0, 8.0,
        9.0, 10.0, 11.0, 12.0,
        13.0, 14.0, 15.0, 16.0f32,
    ];
    let tex = Texture::from_rgba32f(4, 4, v.iter().map(|&x| [x, -x, x * 0.5, 1.0]).collect());
    assert_eq!(tex.levels(), 3);
    assert_eq!(tex.size(1), (2, 2));
    let l1 = [(1.0 + 2.0 + 5.0 + 6.0) / 4.0, 5.5, 11.5, 13.5];
    assert_eq!(l1[1], (3.0 + 4.0 + 7.0 + 8.0) / 4.0);
    for (i, want) in l1.into_iter().enumerate() {
        let t = tex.fetch(1, i as u32 % 2, i as u32 / 2);
        assert_eq!(t, [want, -want, want * 0.5, 1.0], "level 1 texel {i}");
    }
    assert_eq!(tex.fetch(2, 0, 0), [8.5, -8.5, 4.25, 1.0]);

    // 5x3: sizes 5x3, 2x1, 1x1; odd axes use three taps (n - j, n, j + 1) / (2n + 1).
    let data: Vec<[f32; 4]> = (0..15).map(|i| [i as f32, 1.0, 0.0, 1.0]).collect();
    let tex = Texture::from_rgba32f(5, 3, data);
    let sizes: Vec<_> = (0..tex.levels()).map(|l| tex.size(l)).collect();
    assert_eq!(sizes, [(5, 3), (2, 1), (1, 1)]);
    // Texel value i = x + 5 y: columns average to x + 5, rows use weights (2,2,1)/5 and
    // (1,2,2)/5: x = 0.8 and 3.2.
    assert!((tex.fetch(1, 0, 0)[0] - 5.8).abs() < 1e-5);
    assert!((tex.fetch(1, 1, 0)[0] - 8.2).abs() < 1e-5);
    // The mean is preserved down the chain (mean of 0..15 is 7).
    assert!((tex.fetch(2, 0, 0)[0] - 7.0).abs() < 1e-5);
    assert_eq!(tex.fetch(2, 0, 0)[1], 1.0, "a constant channel stays exact");
}

#[test]
fn bilinear_texel_centres_and_midpoints() {
    let tex = pattern(8, 4);
    let s = Sampler::new(Filter::Bilinear).with_address(Address::ClampToEdge, Address::Repeat);
    let lod0 = F4::ZERO;
    for y in 0..4u32 {
        for x in 0..8u32 {
            // Centre of texel (x, y): u = (x + 0.5) / 8.
            let uv = V2::splat(glam::Vec2::new(
                (x as f32 + 0.5) / 8.0,
                (y as f32 + 0.5) / 4.0,
            ));
            let got = tex.sample_level(&s, uv, lod0).lane(0).to_array();
            assert_eq!(got, tex.fetch(0, x, y), "centre of ({x}, {y})");
            if x < 7 {
                // Halfway between (x, y) and (x + 1, y): u = (x + 1) / 8.
                let uv = V2::splat(glam::Vec2::new(
                    (x + 1) as f32 / 8.0,
                    (y as f32 + 0.5) / 4.0,
                ));
                let got = tex.sample_level(&s, uv, lod0).lane(0).to_array();
                let (a, b) = (tex.fetch(0, x, y), tex.fetch(0, x + 1, y));
                for c in 0..4 {
                    assert!(
                        (got[c] - (a[c] + b[c]) / 2.0).abs() < 1e-7,
                        "mid ({x}, {y})"
                    );
                }
            }
        }
    }
}

#[test]
fn addressing_outside_the_unit_square() {
    let texels = [
        [10.0, 0.0, 0.0, 1.0],
        [20.0, 0.0, 0.0, 1.0],
        [30.0, 0.0, 0.0, 1.0],
        [40.0, 0.0, 0.0, 1.0],
    ];
    // One level only, so the sample cannot pick a smaller one.
    let tex = Texture::from_mip_chain(4, 1, vec![texels.to_vec()]);
    let read = |filter, mode, u: f32| {
        let s = Sampler::new(filter).with_address(mode, Address::ClampToEdge);
        let uv = V2::splat(glam::Vec2::new(u, 0.5));
        tex.sample_level(&s, uv, F4::ZERO).x.0[0]
    };
    // Nearest at u = -0.25 reads texel -1, at u = 1.25 texel 5.
    assert_eq!(read(Filter::Nearest, Address::Repeat, -0.25), 40.0);
    assert_eq!(read(Filter::Nearest, Address::Repeat, 1.25), 20.0);
    assert_eq!(read(Filter::Nearest, Address::ClampToEdge, -0.25), 10.0);
    assert_eq!(read(Filter::Nearest, Address::ClampToEdge, 1.25), 40.0);
    assert_eq!(read(Filter::Nearest, Address::MirrorRepeat, -0.25), 10.0);
    assert_eq!(read(Filter::Nearest, Address::MirrorRepeat, 1.25), 30.0);
    // Bilinear at u = -0.25: texels -2 and -1, half each; at 1.25: texels 4 and 5.
    assert_eq!(read(Filter::Bilinear, Address::Repeat, -0.25), 35.0);
    assert_eq!(read(Filter::Bilinear, Address::Repeat, 1.25), 15.0);
    assert_eq!(read(Filter::Bilinear, Address::ClampToEdge, -0.25), 10.0);
    assert_eq!(read(Filter::Bilinear, Address::ClampToEdge, 1.25), 40.0);
    assert_eq!(read(Filter::Bilinear, Address::MirrorRepeat, -0.25), 15.0);
    assert_eq!(read(Filter::Bilinear, Address::MirrorRepeat, 1.25), 35.0);
}

#[test]
fn trilinear_is_continuous_in_lod() {
    // Within [d, d + 1] trilinear is (1 - f) tau_d + f tau_{d+1}, linear in lambda with
    // slope tau_{d+1} - tau_d, and both sides of each integer give tau_d. So a step h
    // changes the result by at most h * D, D = max_d |tau_{d+1} - tau_d| at that uv, plus
    // rounding: a few ulp of values <= 1, covered by 1e-6.
    let tex = pattern(32, 32);
    let tri = Sampler::new(Filter::Trilinear);
    let bil = Sampler::new(Filter::Bilinear);
    let q = (tex.levels() - 1) as f32;
    let h = 1.0 / 64.0;
    for &(u, v) in &[(0.3f32, 0.7f32), (0.01, 0.99), (0.5, 0.5), (0.77, 0.123)] {
        let uv = V2::splat(glam::Vec2::new(u, v));
        let at = |s: &Sampler, lod: f32| tex.sample_level(s, uv, F4::splat(lod)).lane(0);
        let d_max = (0..tex.levels() - 1)
            .map(|d| {
                (at(&tri, d as f32 + 1.0) - at(&tri, d as f32))
                    .abs()
                    .max_element()
            })
            .fold(0.0f32, f32::max);
        assert!(d_max > 0.05, "the pattern must differ between levels");
        let bound = h * d_max + 1e-6;
        let (mut tri_jump, mut bil_jump) = (0.0f32, 0.0f32);
        let steps = (q / h) as usize;
        for i in 0..steps {
            let (l0, l1) = (i as f32 * h, (i + 1) as f32 * h);
            tri_jump = tri_jump.max((at(&tri, l1) - at(&tri, l0)).abs().max_element());
            bil_jump = bil_jump.max((at(&bil, l1) - at(&bil, l0)).abs().max_element());
        }
        assert!(
            tri_jump <= bound,
            "trilinear jumped {tri_jump} > {bound} at ({u}, {v})"
        );
        // The nearest-level filter does jump, so the bound is a real test.
        assert!(bil_jump > 4.0 * bound, "bilinear {bil_jump} vs {bound}");
    }
}

#[test]
fn no_nan_from_degenerate_derivatives() {
    let tex = pattern(16, 8);
    let specials = [
        0.0,
        -0.0,
        1e-30,
        1e30,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
    ];
    let uv = V2::new(F4::new(0.1, 0.2, 0.3, 0.4), F4::new(0.9, 0.8, 0.7, 0.6));
    for filter in [Filter::Nearest, Filter::Bilinear, Filter::Trilinear] {
        for aniso in [1, 4, 16] {
            let s = Sampler::new(filter).with_anisotropy(aniso);
            for &a in &specials {
                for &b in &specials {
                    let ddx = V2::new(F4::splat(a), F4::new(b, 0.0, 1.0, a));
                    let ddy = V2::new(F4::new(b, a, 0.0, 0.01), F4::splat(b));
                    let r = tex.sample_grad(&s, uv, ddx, ddy);
                    for c in [r.x, r.y, r.z, r.w] {
                        assert!(
                            c.finite_mask().count() == 4,
                            "{filter:?} x{aniso} {a} {b}: {c:?}"
                        );
                    }
                    let lod = tex.lod(&s, ddx, ddy);
                    assert!(lod.0.iter().all(|l| (0.0..=4.0).contains(l)), "{lod:?}");
                }
            }
        }
    }
    // A NaN lane in the quad (a helper lane gone wrong) reaches sample() as NaN uv and
    // NaN fine derivatives in its row and column.
    let uv = V2::new(
        F4::new(0.1, f32::NAN, 0.3, 0.4),
        F4::new(0.5, 0.5, 0.6, 0.6),
    );
    let r = tex.sample(&Sampler::new(Filter::Trilinear).with_anisotropy(16), uv);
    assert_eq!(r.x.finite_mask().count(), 4);
    let lod = tex.sample_level(&Sampler::default(), uv, F4::new(f32::NAN, -1.0, 99.0, 1.5));
    assert_eq!(lod.x.finite_mask().count(), 4);
}

fn temp_path(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("quadraster-texture-{}-{name}", std::process::id()))
}

#[test]
fn srgb_and_linear_loading() {
    let path = temp_path("grey188.png");
    image::RgbaImage::from_pixel(2, 1, image::Rgba([188, 188, 188, 188]))
        .save(&path)
        .unwrap();
    let srgb = Texture::load(&path, ColorSpace::Srgb).unwrap();
    let t = srgb.fetch(0, 1, 0);
    assert!((t[0] - 0.5029).abs() < 1e-4, "{}", t[0]);
    assert!((t[0] - 0.502_886_5).abs() < 1e-6, "{}", t[0]);
    assert_eq!(t[3], 188.0 / 255.0, "alpha is linear");
    let lin = Texture::load(&path, ColorSpace::Linear).unwrap();
    assert_eq!(lin.fetch(0, 0, 0), [188.0 / 255.0; 4]);
    assert_eq!(srgb.size(0), (2, 1));
    assert_eq!(srgb.levels(), 2);

    // 8-bit grey expands to RGB with alpha 1.
    image::GrayImage::from_pixel(1, 1, image::Luma([255]))
        .save(&path)
        .unwrap();
    assert_eq!(
        Texture::load(&path, ColorSpace::Srgb)
            .unwrap()
            .fetch(0, 0, 0),
        [1.0; 4]
    );

    // 16-bit sRGB: code 32768 (~0.5) decodes to ~0.2140.
    image::ImageBuffer::<image::Rgba<u16>, Vec<u16>>::from_pixel(
        1,
        1,
        image::Rgba([32768, 0, 65535, 65535]),
    )
    .save(&path)
    .unwrap();
    let t = Texture::load(&path, ColorSpace::Srgb)
        .unwrap()
        .fetch(0, 0, 0);
    assert!((t[0] - 0.214_04).abs() < 1e-4, "{}", t[0]);
    assert_eq!([t[1], t[2], t[3]], [0.0, 1.0, 1.0]);
    std::fs::remove_file(&path).unwrap();

    // OpenEXR is linear float: taken as stored, whatever the colour space says.
    let exr = temp_path("hdr.exr");
    image::Rgba32FImage::from_pixel(1, 1, image::Rgba([0.5, 2.0, -0.25, 1.0]))
        .save(&exr)
        .unwrap();
    let t = Texture::load(&exr, ColorSpace::Srgb).unwrap();
    assert_eq!(t.fetch(0, 0, 0), [0.5, 2.0, -0.25, 1.0]);
    std::fs::remove_file(&exr).unwrap();
}

#[test]
fn load_errors_name_the_file() {
    let missing = "scenes/textures/definitely-missing.png";
    let err = Texture::load(missing, ColorSpace::Srgb).unwrap_err();
    assert!(matches!(err, TextureError::NotFound { .. }));
    assert_eq!(err.to_string(), format!("{missing}: no such file"));

    let junk = temp_path("junk.png");
    std::fs::write(&junk, b"this is not a png").unwrap();
    let err = Texture::load(&junk, ColorSpace::Srgb).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.starts_with(&format!("{}: cannot decode: ", junk.display())),
        "{msg}"
    );
    assert!(std::error::Error::source(&err).is_some());
    std::fs::remove_file(&junk).unwrap();
}

#[test]
fn solid_and_fetch() {
    let t = Texture::solid([0.25, 0.5, 0.75, 1.0]);
    assert_eq!((t.levels(), t.size(0)), (1, (1, 1)));
    let uv = V2::new(F4::new(-3.0, 0.5, 7.25, 1e6), F4::splat(0.5));
    let r = t.sample(&Sampler::new(Filter::Trilinear).with_anisotropy(16), uv);
    // Equal texels, so only weight rounding separates the result from the colour.
    for (c, want) in [(r.x, 0.25), (r.y, 0.5), (r.z, 0.75), (r.w, 1.0)] {
        assert!(
            c.0.iter().all(|&x| (x - want).abs() < 1e-6),
            "{c:?} vs {want}"
        );
    }
}
