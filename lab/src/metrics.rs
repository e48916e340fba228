//! Image error metrics against a reference, in linear radiance unless stated.
//!
//! Every metric uses the RGB channels only (alpha is ignored) and averages per
//! channel: a mean "over pixels" is over `width * height * 3` values. Sizes must
//! match; a mismatch is an [`Error::Parameter`].
//!
//! * [`rmse`]: `sqrt(mean((I - R)^2))`.
//! * [`mean_absolute_error`]: `mean(|I - R|)`.
//! * [`mean_relative_error`]: `mean(|I - R| / (|R| + eps))` with
//!   `eps =` [`RELATIVE_EPSILON`] `= 0.01` (linear radiance; keeps black reference
//!   pixels from dominating).
//! * [`flip`]: NVIDIA's FLIP (LDR), through the `nv-flip` crate, on the 8-bit sRGB
//!   images of [`quadraster::resolve::to_rgb8`] (exposure, clamp, sRGB), at
//!   [`nv_flip::DEFAULT_PIXELS_PER_DEGREE`] (67); the mean of the error map.
//! * [`energy`]: the sum of radiance over all pixels (total radiance, diffuse and
//!   specular together, background included), per channel and as Rec. 709 luminance;
//!   [`energy_ratio`] is the luminance sum of an image over its reference's.
//! * [`flicker`]: for sequences `I_t` and references `R_t`, the mean over pixels,
//!   channels and frames `t >= 1` of `|(I_t - I_{t-1}) - (R_t - R_{t-1})|`: change
//!   between frames that the reference does not have. [`mean_temporal_difference`] is
//!   the same of one sequence against a constant reference, `mean |I_t - I_{t-1}|`.
//! * [`tone_mapped`]: what a person sees, the PNG output's 8-bit tone map
//!   ([`quadraster::resolve::tone_map_8bit`]: exposure, clamp, sRGB, round) over 255, so in
//!   `[0, 1]`. Linear flicker and error are dominated by a few bright highlights (a
//!   highlight of radiance 40 that moves counts 40 times a clamped white); on the
//!   tone-mapped image each pixel counts at most 1. [`flicker`] and [`rmse`] of
//!   tone-mapped images are the "display" columns of the stability study.
//! * [`error_temporal_std`]: for each pixel and channel the standard deviation over
//!   frames of the error `I_t - R_t`, averaged over pixels and channels: error that
//!   changes from frame to frame (flicker) rather than a steady bias.
//!
//! Sums are in `f64`.

use quadraster::resolve::{to_rgb8, Encoding};
use quadraster::target::Image;
use quadraster::Error;

/// The `eps` of [`mean_relative_error`], in linear radiance.
pub const RELATIVE_EPSILON: f64 = 0.01;

/// Rec. 709 luminance weights, for [`Energy::luminance`].
pub const LUMINANCE: [f64; 3] = [0.2126, 0.7152, 0.0722];

fn check_sizes(img: &Image, reference: &Image) -> Result<(), Error> {
    if img.width != reference.width || img.height != reference.height {
        return Err(Error::parameter(
            "image",
            format!(
                "size {}x{} differs from the reference's {}x{}",
                img.width, img.height, reference.width, reference.height
            ),
        ));
    }
    Ok(())
}

/// Mean over pixels and RGB channels of `f(image value, reference value)`.
fn mean_of(img: &Image, reference: &Image, f: impl Fn(f64, f64) -> f64) -> Result<f64, Error> {
    check_sizes(img, reference)?;
    let n = img.pixels.len() * 3;
    let sum: f64 = img
        .pixels
        .iter()
        .zip(&reference.pixels)
        .map(|(a, b)| (0..3).map(|c| f(a[c] as f64, b[c] as f64)).sum::<f64>())
        .sum();
    Ok(if n == 0 { 0.0 } else { sum / n as f64 })
}

/// Root mean square error, linear radiance.
pub fn rmse(img: &Image, reference: &Image) -> Result<f64, Error> {
    Ok(mean_of(img, reference, |a, b| (a - b) * (a - b))?.sqrt())
}

/// Mean absolute error, linear radiance.
pub fn mean_absolute_error(img: &Image, reference: &Image) -> Result<f64, Error> {
    mean_of(img, reference, |a, b| (a - b).abs())
}

/// Mean relative error `|I - R| / (|R| + 0.01)`.
pub fn mean_relative_error(img: &Image, reference: &Image) -> Result<f64, Error> {
    mean_of(img, reference, |a, b| {
        (a - b).abs() / (b.abs() + RELATIVE_EPSILON)
    })
}

fn flip_image(img: &Image, exposure: f32) -> nv_flip::FlipImageRgb8 {
    let rgb = to_rgb8(img, Encoding::Radiance { exposure });
    nv_flip::FlipImageRgb8::with_data(img.width, img.height, rgb.as_raw())
}

/// The FLIP error map (one value in [0, 1] a pixel, in every colour channel; alpha 1)
/// of `img` against `reference`, both tone-mapped with `exposure`.
pub fn flip_map(img: &Image, reference: &Image, exposure: f32) -> Result<Image, Error> {
    check_sizes(img, reference)?;
    let map = nv_flip::flip(
        flip_image(reference, exposure),
        flip_image(img, exposure),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    Ok(Image {
        width: img.width,
        height: img.height,
        pixels: map.to_vec().iter().map(|&v| [v, v, v, 1.0]).collect(),
    })
}

/// Mean FLIP of `img` against `reference`, both tone-mapped with `exposure`.
pub fn flip(img: &Image, reference: &Image, exposure: f32) -> Result<f64, Error> {
    let map = flip_map(img, reference, exposure)?;
    let n = map.pixels.len().max(1);
    Ok(map.pixels.iter().map(|p| p[0] as f64).sum::<f64>() / n as f64)
}

/// Total radiance of an image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Energy {
    /// Sum over pixels of each channel.
    pub rgb: [f64; 3],
    /// The same as Rec. 709 luminance.
    pub luminance: f64,
}

/// The sum of radiance over all pixels (total, not specular-only).
pub fn energy(img: &Image) -> Energy {
    let mut rgb = [0f64; 3];
    for p in &img.pixels {
        for c in 0..3 {
            rgb[c] += p[c] as f64;
        }
    }
    Energy {
        rgb,
        luminance: (0..3).map(|c| rgb[c] * LUMINANCE[c]).sum(),
    }
}

/// `energy(img).luminance / energy(reference).luminance` (1 = energy preserved; NaN
/// or infinite when the reference is black).
pub fn energy_ratio(img: &Image, reference: &Image) -> Result<f64, Error> {
    check_sizes(img, reference)?;
    Ok(energy(img).luminance / energy(reference).luminance)
}

fn check_sequence(seq: &[Image], what: &str) -> Result<(), Error> {
    if seq.len() < 2 {
        return Err(Error::parameter(
            what,
            format!("needs at least 2 frames, got {}", seq.len()),
        ));
    }
    seq.windows(2).try_for_each(|w| check_sizes(&w[1], &w[0]))
}

/// A sequence and its reference: each of at least 2 frames of one size, as many
/// frames in both, the same size in both.
fn check_sequence_pair(seq: &[Image], reference: &[Image]) -> Result<(), Error> {
    check_sequence(seq, "sequence")?;
    check_sequence(reference, "reference")?;
    if seq.len() != reference.len() {
        return Err(Error::parameter(
            "sequence",
            format!(
                "{} frames but the reference has {}",
                seq.len(),
                reference.len()
            ),
        ));
    }
    check_sizes(&seq[0], &reference[0])?;
    Ok(())
}

/// Temporal flicker of `seq` against `reference` (see the module doc).
pub fn flicker(seq: &[Image], reference: &[Image]) -> Result<f64, Error> {
    check_sequence_pair(seq, reference)?;
    let mut sum = 0f64;
    for t in 1..seq.len() {
        let (i1, i0, r1, r0) = (&seq[t], &seq[t - 1], &reference[t], &reference[t - 1]);
        for p in 0..i1.pixels.len() {
            for c in 0..3 {
                let di = i1.pixels[p][c] as f64 - i0.pixels[p][c] as f64;
                let dr = r1.pixels[p][c] as f64 - r0.pixels[p][c] as f64;
                sum += (di - dr).abs();
            }
        }
    }
    Ok(sum / ((seq.len() - 1) * seq[0].pixels.len() * 3).max(1) as f64)
}

/// `img` as the PNG output shows it, in `[0, 1]` (see the module doc); alpha kept.
pub fn tone_mapped(img: &Image, exposure: f32) -> Image {
    let mut out = img.clone();
    for p in &mut out.pixels {
        for c in &mut p[..3] {
            *c = quadraster::resolve::tone_map_8bit(*c, exposure) as f32 / 255.0;
        }
    }
    out
}

/// Mean over pixels and channels of the standard deviation over frames of `I_t - R_t`
/// (population deviation, `1/T`; see the module doc). At least 2 frames.
pub fn error_temporal_std(seq: &[Image], reference: &[Image]) -> Result<f64, Error> {
    check_sequence_pair(seq, reference)?;
    let (n, t) = (seq[0].pixels.len(), seq.len() as f64);
    let mut total = 0f64;
    for p in 0..n {
        for c in 0..3 {
            let err = |i: &Image, r: &Image| i.pixels[p][c] as f64 - r.pixels[p][c] as f64;
            let mean = seq
                .iter()
                .zip(reference)
                .map(|(i, r)| err(i, r))
                .sum::<f64>()
                / t;
            let var = seq
                .iter()
                .zip(reference)
                .map(|(i, r)| (err(i, r) - mean).powi(2))
                .sum::<f64>()
                / t;
            total += var.sqrt();
        }
    }
    Ok(total / (n * 3).max(1) as f64)
}

/// `mean |I_t - I_{t-1}|` over pixels, channels and frames `t >= 1`.
pub fn mean_temporal_difference(seq: &[Image]) -> Result<f64, Error> {
    check_sequence(seq, "sequence")?;
    let still: Vec<Image> = seq.iter().map(|_| seq[0].clone()).collect();
    flicker(seq, &still)
}

/// The single-image metrics together.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Comparison {
    pub rmse: f64,
    pub mean_absolute_error: f64,
    pub mean_relative_error: f64,
    /// Mean FLIP at the given exposure.
    pub flip: f64,
    /// Luminance energy over the reference's.
    pub energy_ratio: f64,
}

/// Every single-image metric of `img` against `reference`.
pub fn compare(img: &Image, reference: &Image, exposure: f32) -> Result<Comparison, Error> {
    Ok(Comparison {
        rmse: rmse(img, reference)?,
        mean_absolute_error: mean_absolute_error(img, reference)?,
        mean_relative_error: mean_relative_error(img, reference)?,
        flip: flip(img, reference, exposure)?,
        energy_ratio: energy_ratio(img, reference)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(w: u32, h: u32, f: impl Fn(u32, u32) -> [f32; 3]) -> Image {
        let mut i = Image::new(w, h, [0.0; 4]);
        for y in 0..h {
            for x in 0..w {
                let [r, g, b] = f(x, y);
                i.set(x, y, [r, g, b, 1.0]);
            }
        }
        i
    }

    #[test]
    fn rmse_of_itself_is_zero_and_of_known_images_hand_computed() {
        let a = img(7, 5, |x, y| [x as f32 * 0.1, y as f32 * 0.3, 0.5]);
        assert_eq!(rmse(&a, &a).unwrap(), 0.0);
        assert_eq!(mean_relative_error(&a, &a).unwrap(), 0.0);
        // 2x1: pixel 0 differs by (1, 0, 0), pixel 1 by (0, 2, 2):
        // mean square = (1 + 4 + 4) / 6 = 1.5, rmse = sqrt(1.5).
        let r = img(2, 1, |_, _| [0.0; 3]);
        let b = img(2, 1, |x, _| {
            if x == 0 {
                [1.0, 0.0, 0.0]
            } else {
                [0.0, 2.0, 2.0]
            }
        });
        assert!((rmse(&b, &r).unwrap() - 1.5f64.sqrt()).abs() < 1e-12);
        assert!((mean_absolute_error(&b, &r).unwrap() - 5.0 / 6.0).abs() < 1e-12);
        // Relative, reference 0: |d| / 0.01 -> (100 + 200 + 200) / 6.
        assert!((mean_relative_error(&b, &r).unwrap() - 500.0 / 6.0).abs() < 1e-9);
        // Reference 1, image 1.5 everywhere: 0.5 / 1.01.
        let one = img(3, 3, |_, _| [1.0; 3]);
        let more = img(3, 3, |_, _| [1.5; 3]);
        assert!((mean_relative_error(&more, &one).unwrap() - 0.5 / 1.01).abs() < 1e-9);
        assert!(rmse(&a, &r).is_err());
    }

    #[test]
    fn tone_mapped_clamps_highlights_and_error_std_sees_only_changing_error() {
        // A highlight of 40 becomes 1, as on the PNG; 0.5 becomes round(255 srgb(0.5)).
        let hot = img(2, 1, |x, _| if x == 0 { [40.0; 3] } else { [0.5; 3] });
        let t = tone_mapped(&hot, 1.0);
        assert_eq!(t.get(0, 0)[0], 1.0);
        assert_eq!(
            t.get(1, 0)[0],
            quadraster::resolve::tone_map_8bit(0.5, 1.0) as f32 / 255.0
        );
        assert_eq!(
            tone_mapped(&hot, 0.01).get(0, 0)[0],
            quadraster::resolve::tone_map_8bit(0.4, 1.0) as f32 / 255.0
        );
        // A constant bias has no temporal deviation; an error alternating +-d has d.
        let r: Vec<Image> = (0..4)
            .map(|i| img(3, 2, |x, _| [x as f32 + i as f32; 3]))
            .collect();
        let biased: Vec<Image> = r
            .iter()
            .map(|f| img(3, 2, |x, y| [f.get(x, y)[0] + 0.25; 3]))
            .collect();
        assert_eq!(error_temporal_std(&biased, &r).unwrap(), 0.0);
        let alternating: Vec<Image> = r
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let d = if i % 2 == 0 { 0.1 } else { -0.1 };
                img(3, 2, |x, y| [f.get(x, y)[0] + d; 3])
            })
            .collect();
        let s = error_temporal_std(&alternating, &r).unwrap();
        assert!((s - 0.1).abs() < 1e-6, "{s}");
        assert!(error_temporal_std(&r[..1], &r[..1]).is_err());
        assert!(error_temporal_std(&r, &r[..3]).is_err());
    }

    #[test]
    fn flip_of_identical_is_zero_and_of_very_different_is_large() {
        let a = img(64, 48, |x, y| {
            let c = ((x / 4 + y / 4) % 2) as f32;
            [c, c * 0.5, 0.2]
        });
        assert_eq!(flip(&a, &a, 1.0).unwrap(), 0.0);
        let inverse = img(64, 48, |x, y| {
            let c = 1.0 - ((x / 4 + y / 4) % 2) as f32;
            [c, 1.0 - c * 0.5, 0.9]
        });
        let f = flip(&inverse, &a, 1.0).unwrap();
        println!("FLIP of inverted checker {f}");
        assert!(f > 0.5, "FLIP of very different images {f}");
        let white = img(64, 48, |_, _| [1.0; 3]);
        let black = img(64, 48, |_, _| [0.0; 3]);
        let f = flip(&white, &black, 1.0).unwrap();
        assert!(f > 0.5, "FLIP of white against black {f}");
    }

    #[test]
    fn energy_sums_radiance() {
        let a = img(4, 2, |x, _| [x as f32, 1.0, 0.0]);
        let e = energy(&a);
        assert_eq!(e.rgb, [12.0, 8.0, 0.0]);
        assert!((e.luminance - (12.0 * 0.2126 + 8.0 * 0.7152)).abs() < 1e-12);
        assert!((energy_ratio(&a, &a).unwrap() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn flicker_of_reference_is_zero_and_of_static_is_reference_motion() {
        // A moving reference: a bright column travelling right one pixel a frame.
        let moving: Vec<Image> = (0..5)
            .map(|t| {
                img(8, 4, |x, _| {
                    if x == t + 1 {
                        [2.0, 1.0, 0.5]
                    } else {
                        [0.1; 3]
                    }
                })
            })
            .collect();
        assert_eq!(flicker(&moving, &moving).unwrap(), 0.0);
        let still: Vec<Image> = (0..5).map(|_| moving[0].clone()).collect();
        let f = flicker(&still, &moving).unwrap();
        let m = mean_temporal_difference(&moving).unwrap();
        assert_eq!(f, m);
        // By hand: each step changes two columns (4 pixels each) by (1.9, 0.9, 0.4):
        // sum 2 * 4 * 3.2 = 25.6 over 32 pixels * 3 channels.
        assert!((m - 25.6 / 96.0).abs() < 1e-6, "{m}");
        assert!(flicker(&still[..1], &moving[..1]).is_err());
        assert!(flicker(&still, &moving[..4]).is_err());
    }
}
