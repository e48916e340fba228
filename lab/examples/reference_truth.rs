//! How close references are to the image they should converge to: a render at `k`
//! times the resolution (unfiltered BRDF, one sample a pixel), filtered down by the
//! same pixel filter. For each scene, the RMSE (linear radiance) to that truth of:
//! the `k x k`-sample reference (each sample with its stratum's footprint,
//! `lab/src/reference.rs`), the same samples each with the whole pixel's footprint
//! (the reference before `CACHE_FORMAT` v2), and one plain sample at the pixel
//! centre; with the box filter and with the Gaussian of variance `1 / (2 pi)`.
//!
//! ```text
//! cargo run -p quadraster-lab --example reference_truth [-- --size WxH --k K --out FILE.md]
//! ```
//!
//! Defaults: 160x120, k = 16 (256 spp against a 2560x1920 render). The committed
//! output is `scenes/specular/charts/reference_truth.md`.

use quadraster::render::FrameOptions;
use quadraster::render::{render, RenderOptions};
use quadraster::scene::Scene;
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::target::Image;
use quadraster_lab::metrics;
use quadraster_lab::reference::{render_samples, sample_offsets, PixelFilter};

const SCENES: [(&str, &str); 3] = [
    (
        "glossy teapot (no textures)",
        "scenes/specular/glossy_teapot.toml",
    ),
    (
        "checker plane (trilinear, 16x aniso)",
        "scenes/checker_plane.toml",
    ),
    (
        "normal-mapped (Toksvig plane, LEAN sphere)",
        "scenes/specular/normal_mapped.toml",
    ),
];

fn load(path: &str, w: u32, h: u32) -> Result<Scene, Box<dyn std::error::Error>> {
    let mut s = quadraster::scene::load(std::path::Path::new(path))?;
    s.width = w;
    s.height = h;
    s.set_specular_aa(SpecularAa::None);
    Ok(s)
}

/// `img` filtered down by `k`: the box (`sigma2 = None`) or a Gaussian of variance
/// `sigma2` (low-res pixel^2) on a 3x3-pixel support, normalised per pixel.
fn filter_down(img: &Image, k: u32, sigma2: Option<f64>) -> Image {
    let (w, h) = (img.width / k, img.height / k);
    let mut out = Image::new(w, h, [0.0; 4]);
    let reach = if sigma2.is_some() { 1 } else { 0 };
    let k = k as i64;
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            let (mut s, mut ws) = ([0f64; 4], 0f64);
            for sy in ((y - reach) * k).max(0)..((y + 1 + reach) * k).min(img.height as i64) {
                for sx in ((x - reach) * k).max(0)..((x + 1 + reach) * k).min(img.width as i64) {
                    let wt = match sigma2 {
                        None => 1.0,
                        Some(s2) => {
                            let px = (sx as f64 + 0.5) / k as f64 - (x as f64 + 0.5);
                            let py = (sy as f64 + 0.5) / k as f64 - (y as f64 + 0.5);
                            (-(px * px + py * py) / (2.0 * s2)).exp()
                        }
                    };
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

/// The samples of `render_samples`, each with the pixel's footprint (scale 1).
fn pixel_footprint_reference(scene: &Scene, spp: u32) -> Result<Image, quadraster::Error> {
    let offsets = sample_offsets(spp)?;
    let mut sum = vec![[0f64; 4]; (scene.width * scene.height) as usize];
    for &jitter in &offsets {
        let opts = RenderOptions {
            frame: FrameOptions {
                jitter,
                ..Default::default()
            },
            ..RenderOptions::default()
        };
        for (s, p) in sum.iter_mut().zip(&render(scene, &opts)?.data.pixels) {
            for c in 0..4 {
                s[c] += p[c] as f64 / offsets.len() as f64;
            }
        }
    }
    Ok(Image {
        width: scene.width,
        height: scene.height,
        pixels: sum.iter().map(|s| s.map(|v| v as f32)).collect(),
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (mut w, mut h, mut k, mut out) = (160u32, 120u32, 16u32, None);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--size" => {
                let v = value()?;
                let (a, b) = v.split_once('x').ok_or("--size: WxH")?;
                (w, h) = (a.parse()?, b.parse()?);
            }
            "--k" => k = value()?.parse()?,
            "--out" => out = Some(value()?),
            _ => return Err(format!("unknown argument {a}").into()),
        }
    }
    if !(1..=32).contains(&k) {
        return Err("--k: must be between 1 and 32".into());
    }
    let spp = k * k;
    let sigma2 = quadraster::shading::specular_aa::TOKUYOSHI21_SIGMA2;
    let mut md = format!(
        "RMSE (linear radiance) to the truth: a {}x{} render, unfiltered BRDF, filtered \
         down to {w}x{h} by the pixel filter. References: {spp} spp ({k}x{k} strata).\n\
         `cargo run -p quadraster-lab --example reference_truth -- --size {w}x{h} --k {k}`\n\n\
         | scene | filter | reference, sample footprint | reference, pixel footprint (v1) | 1 spp | reference / 1 spp |\n\
         | --- | --- | ---: | ---: | ---: | ---: |\n",
        w * k,
        h * k
    );
    for (name, path) in SCENES {
        let hi = render(&load(path, w * k, h * k)?, &RenderOptions::default())?.data;
        let scene = load(path, w, h)?;
        let plain = render(&scene, &RenderOptions::default())?.data;
        let old_box = pixel_footprint_reference(&scene, spp)?;
        for (filter, truth_sigma2) in [
            (PixelFilter::Box, None),
            (PixelFilter::Gaussian { sigma2 }, Some(sigma2 as f64)),
        ] {
            let truth = filter_down(&hi, k, truth_sigma2);
            let reference = render_samples(&scene, &RenderOptions::default(), spp, filter, None)?;
            let e_ref = metrics::rmse(&reference, &truth)?;
            let e_plain = metrics::rmse(&plain, &truth)?;
            // The old reference had only the box.
            let e_old = match filter {
                PixelFilter::Box => format!("{:.4}", metrics::rmse(&old_box, &truth)?),
                _ => "-".into(),
            };
            md.push_str(&format!(
                "| {name} | {} | {e_ref:.4} | {e_old} | {e_plain:.4} | {:.3} |\n",
                filter.name(),
                e_ref / e_plain
            ));
        }
    }
    print!("{md}");
    if let Some(p) = out {
        std::fs::write(&p, &md)?;
        eprintln!("wrote {p}");
    }
    Ok(())
}
