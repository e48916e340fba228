//! References against the truth they should converge to: a render at `k` times the
//! resolution, box-downsampled. Each reference sample must filter over its own
//! `1/k`-pixel stratum (texture LOD, normal-map variance, glint footprints), not the
//! whole pixel's footprint; with the pixel's footprint a reference of a textured or
//! normal-mapped scene was further from the truth than one plain sample
//! (`lab/src/reference.rs`).

use quadraster::render::FrameOptions;
use quadraster::render::{render, RenderOptions};
use quadraster::scene::Scene;
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::target::Image;
use quadraster_lab::metrics;
use quadraster_lab::reference::{
    render_samples, render_supersampled, sample_footprint_scale, CacheDir, PixelFilter,
    ReferenceOptions,
};

/// Reference size (small enough for a debug `cargo test`) and supersampling factor.
const W: u32 = 40;
const H: u32 = 30;
const K: u32 = 8;

fn load(path: &str, width: u32, height: u32) -> Scene {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let mut s = quadraster::scene::load(std::path::Path::new(&format!("{root}/{path}"))).unwrap();
    s.width = width;
    s.height = height;
    // The unfiltered BRDF everywhere, as the reference shades.
    s.set_specular_aa(SpecularAa::None);
    s
}

/// `img` box-downsampled by `k`.
fn box_down(img: &Image, k: u32) -> Image {
    let (w, h) = (img.width / k, img.height / k);
    let mut out = Image::new(w, h, [0.0; 4]);
    for y in 0..h {
        for x in 0..w {
            let mut s = [0f64; 4];
            for j in 0..k {
                for i in 0..k {
                    let p = img.get(x * k + i, y * k + j);
                    for c in 0..4 {
                        s[c] += p[c] as f64;
                    }
                }
            }
            out.pixels[(y * w + x) as usize] = s.map(|v| (v / (k * k) as f64) as f32);
        }
    }
    out
}

/// `img` filtered down by `k` with a Gaussian of variance `sigma2` (low-res pixel^2)
/// on a 3x3 low-res pixel support, each output pixel normalised by its weights: an
/// implementation independent of the reference's.
fn gaussian_down(img: &Image, k: u32, sigma2: f64) -> Image {
    let (w, h) = (img.width / k, img.height / k);
    let mut out = Image::new(w, h, [0.0; 4]);
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            let (mut s, mut ws) = ([0f64; 4], 0f64);
            let (cx, cy) = (x as f64 + 0.5, y as f64 + 0.5);
            let k = k as i64;
            for sy in ((y - 1) * k).max(0)..((y + 2) * k).min(img.height as i64) {
                for sx in ((x - 1) * k).max(0)..((x + 2) * k).min(img.width as i64) {
                    let px = (sx as f64 + 0.5) / k as f64 - cx;
                    let py = (sy as f64 + 0.5) / k as f64 - cy;
                    let wt = (-(px * px + py * py) / (2.0 * sigma2)).exp();
                    let p = img.get(sx as u32, sy as u32);
                    for c in 0..4 {
                        s[c] += wt * p[c] as f64;
                    }
                    ws += wt;
                }
            }
            out.pixels[(y as u32 * w + x as u32) as usize] = s.map(|v| (v / ws) as f32);
        }
    }
    out
}

fn hi_res(path: &str) -> Image {
    render(&load(path, W * K, H * K), &RenderOptions::default())
        .unwrap()
        .data
}

fn opts(spp: u32, filter: PixelFilter) -> ReferenceOptions<'static> {
    ReferenceOptions {
        spp,
        cache: CacheDir::Off,
        filter,
        ..ReferenceOptions::default()
    }
}

struct Errors {
    reference: f64,
    plain: f64,
    pixel_footprint: f64,
}

/// RMSE to the truth of the `K x K` reference, of one plain sample, and of the same
/// samples each with the whole pixel's footprint (the reference before the fix).
fn errors(path: &str) -> Errors {
    let truth = box_down(&hi_res(path), K);
    let scene = load(path, W, H);
    let spp = K * K;
    assert_eq!(sample_footprint_scale(spp), 1.0 / K as f32);
    let reference = render_supersampled(&scene, &opts(spp, PixelFilter::Box)).unwrap();
    let plain = render(&scene, &RenderOptions::default()).unwrap().data;
    // The old reference: jittered, every sample with the pixel's footprint.
    let offsets = quadraster_lab::reference::sample_offsets(spp).unwrap();
    let mut old = vec![[0f64; 4]; (W * H) as usize];
    for &jitter in &offsets {
        let img = render(
            &scene,
            &RenderOptions {
                frame: FrameOptions {
                    jitter,
                    ..Default::default()
                },
                ..RenderOptions::default()
            },
        )
        .unwrap()
        .data;
        for (s, p) in old.iter_mut().zip(&img.pixels) {
            for c in 0..4 {
                s[c] += p[c] as f64 / spp as f64;
            }
        }
    }
    let old = Image {
        width: W,
        height: H,
        pixels: old.iter().map(|s| s.map(|v| v as f32)).collect(),
    };
    let e = Errors {
        reference: metrics::rmse(&reference, &truth).unwrap(),
        plain: metrics::rmse(&plain, &truth).unwrap(),
        pixel_footprint: metrics::rmse(&old, &truth).unwrap(),
    };
    println!(
        "{path}: RMSE to the {K}x truth: reference {:.5}, pixel-footprint reference {:.5}, \
         1 spp {:.5}",
        e.reference, e.pixel_footprint, e.plain
    );
    e
}

/// Done when the reference's error to the truth is at most a quarter of one sample's.
fn check(path: &str, e: &Errors) {
    assert!(
        e.reference <= 0.25 * e.plain,
        "{path}: reference {:.5} vs 1 spp {:.5}",
        e.reference,
        e.plain
    );
}

#[test]
fn glossy_teapot_reference_converges_to_the_high_resolution_render() {
    let path = "scenes/specular/glossy_teapot.toml";
    check(path, &errors(path));
}

#[test]
fn checker_plane_reference_converges_to_the_high_resolution_render() {
    let path = "scenes/checker_plane.toml";
    let e = errors(path);
    check(path, &e);
    // The per-sample footprint is what makes the difference here.
    assert!(
        e.pixel_footprint > 2.0 * e.reference,
        "{:.5}",
        e.pixel_footprint
    );
}

#[test]
fn normal_mapped_reference_converges_to_the_high_resolution_render() {
    let path = "scenes/specular/normal_mapped.toml";
    let e = errors(path);
    check(path, &e);
    assert!(
        e.pixel_footprint > 2.0 * e.reference,
        "{:.5}",
        e.pixel_footprint
    );
}

/// The Gaussian pixel filter against the high-resolution render filtered by the same
/// Gaussian (3x3-pixel support, computed here independently): close, and far closer
/// than the box reference is to it.
#[test]
fn gaussian_reference_matches_the_gaussian_filtered_truth() {
    let path = "scenes/checker_plane.toml";
    let hi = hi_res(path);
    let scene = load(path, W, H);
    for filter in [
        PixelFilter::GAUSSIAN,
        PixelFilter::Gaussian { sigma2: 0.25 },
    ] {
        let PixelFilter::Gaussian { sigma2 } = filter else {
            unreachable!()
        };
        let truth = gaussian_down(&hi, K, sigma2 as f64);
        let g = render_supersampled(&scene, &opts(K * K, filter)).unwrap();
        let b = render_supersampled(&scene, &opts(K * K, PixelFilter::Box)).unwrap();
        let (eg, eb) = (
            metrics::rmse(&g, &truth).unwrap(),
            metrics::rmse(&b, &truth).unwrap(),
        );
        println!(
            "{}: gaussian {eg:.5}, box {eb:.5} to the Gaussian truth",
            filter.name()
        );
        assert!(eg < 0.25 * eb, "{}: {eg} vs box {eb}", filter.name());
    }
}

/// A constant image stays constant under the Gaussian, borders included (weights are
/// normalised per pixel), and filtered frames of any method take the same path.
#[test]
fn gaussian_weights_are_normalised_and_filters_are_checked() {
    let mut scene = load("scenes/checker_plane.toml", 16, 12);
    scene.objects.clear();
    let img = render_samples(
        &scene,
        &RenderOptions::default(),
        9,
        PixelFilter::GAUSSIAN,
        None,
    )
    .unwrap();
    let bg = scene.background;
    for p in &img.pixels {
        for c in 0..3 {
            assert!((p[c] - bg[c]).abs() < 1e-6, "{p:?}");
        }
    }
    for bad in [
        "gauss",
        "gaussian:0",
        "gaussian:0.3",
        "gaussian:x",
        "gaussian:nan",
    ] {
        let e = PixelFilter::parse(bad).unwrap_err().to_string();
        assert!(e.contains("pixel_filter"), "{bad}: {e}");
    }
    assert_eq!(PixelFilter::parse("box").unwrap(), PixelFilter::Box);
    assert_eq!(
        PixelFilter::parse("gaussian").unwrap(),
        PixelFilter::GAUSSIAN
    );
    let g = PixelFilter::parse("gaussian:0.25").unwrap();
    assert_eq!(PixelFilter::parse(&g.name()).unwrap(), g);
    let bad = render_samples(
        &scene,
        &RenderOptions::default(),
        4,
        PixelFilter::Gaussian { sigma2: -1.0 },
        None,
    );
    assert!(bad.is_err());
    let bad = render(
        &scene,
        &RenderOptions {
            frame: FrameOptions {
                footprint_scale: 0.0,
                ..Default::default()
            },
            ..RenderOptions::default()
        },
    );
    assert!(bad.unwrap_err().to_string().contains("footprint_scale"));
}

/// The footprint scale reaches the NDF filters and the glints too: `k x k` samples of a
/// filtered or glinting material, each with its stratum's footprint, match the same
/// material rendered at `k` times the resolution and box-downsampled, and much better
/// than the same samples with the pixel's footprint.
#[test]
fn filtered_and_glint_supersamples_match_the_high_resolution_render() {
    let t21 = SpecularAa::Tokuyoshi21 {
        axis_aligned: false,
    };
    for (path, aa) in [
        ("scenes/specular/glossy_teapot.toml", Some(t21)),
        ("scenes/glints/snow_plane.toml", None),
    ] {
        let at = |w, h| {
            let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
            let mut s =
                quadraster::scene::load(std::path::Path::new(&format!("{root}/{path}"))).unwrap();
            (s.width, s.height) = (w, h);
            if let Some(aa) = aa {
                s.set_specular_aa(aa);
            }
            s
        };
        let truth = box_down(
            &render(&at(W * K, H * K), &RenderOptions::default())
                .unwrap()
                .data,
            K,
        );
        let scene = at(W, H);
        let spp = K * K;
        let samples = render_samples(
            &scene,
            &RenderOptions::default(),
            spp,
            PixelFilter::Box,
            None,
        )
        .unwrap();
        let mut old = vec![[0f64; 4]; (W * H) as usize];
        for &jitter in &quadraster_lab::reference::sample_offsets(spp).unwrap() {
            let opts = RenderOptions {
                frame: FrameOptions {
                    jitter,
                    ..Default::default()
                },
                ..RenderOptions::default()
            };
            for (s, p) in old
                .iter_mut()
                .zip(&render(&scene, &opts).unwrap().data.pixels)
            {
                for c in 0..4 {
                    s[c] += p[c] as f64 / spp as f64;
                }
            }
        }
        let old = Image {
            width: W,
            height: H,
            pixels: old.iter().map(|s| s.map(|v| v as f32)).collect(),
        };
        let (e, e_old) = (
            metrics::rmse(&samples, &truth).unwrap(),
            metrics::rmse(&old, &truth).unwrap(),
        );
        println!("{path} {aa:?}: sample footprint {e:.5}, pixel footprint {e_old:.5}");
        assert!(e < 0.5 * e_old, "{path}: {e} vs {e_old}");
    }
}
