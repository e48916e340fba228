//! Resolve: from linear float pixels to files a person opens.
//!
//! * EXR keeps the linear float values as they are (`image`'s OpenEXR encoder, RGBA
//!   32-bit float), so debug views that carry raw data (depth, derivatives) lose
//!   nothing.
//! * PNG is 8-bit sRGB. The tone map is documented and deliberately simple, so another
//!   program can reproduce it exactly: multiply by the exposure, clamp to [0, 1], apply
//!   the sRGB transfer function (IEC 61966-2-1), round to the nearest of 256 levels.
//!   Alpha is written as 255 (images are opaque).
//!
//! Files are written to a temporary name beside the destination and renamed into
//! place, so a failed or interrupted write never leaves a half-written image.

use std::path::Path;

use crate::target::{Image, TileTarget, TILE_SIZE};

/// The sRGB transfer function (linear to encoded), IEC 61966-2-1.
#[inline]
pub fn linear_to_srgb(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        x * 12.92
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// The documented tone map: `round(255 * srgb(clamp(exposure * x, 0, 1)))`.
///
/// Bit-identical to [`tone_map_8bit_direct`], but most values skip the `powf`: see
/// [`Srgb8Table`].
#[inline]
pub fn tone_map_8bit(x: f32, exposure: f32) -> u8 {
    srgb8_table().tone_map(x, exposure)
}

/// The tone map as documented, evaluated with `powf` every time (the reference
/// [`tone_map_8bit`] is checked against).
#[inline]
pub fn tone_map_8bit_direct(x: f32, exposure: f32) -> u8 {
    let v = (x * exposure).clamp(0.0, 1.0);
    let v = if v.is_nan() { 0.0 } else { v };
    encode_direct(v)
}

#[inline]
fn encode_direct(v: f32) -> u8 {
    (linear_to_srgb(v) * 255.0 + 0.5) as u8
}

/// Input ulps around every code threshold that the tests check densely.
///
/// Why the table is exact: the exact sRGB curve is increasing, and the computed one
/// (`powf`, correctly rounded to within an ulp on glibc, then three roundings) stays
/// within a few output ulps of it, so the computed code can only disagree with "the
/// number of thresholds at or below v" where the exact curve is within those few ulps
/// of a code boundary. One output ulp is at most about 6 input ulps (slope `1/2.4` in
/// log-log, amplified at most 2.4x by the `- 0.055` at the bottom of the power
/// segment; the linear segment is a product, monotonic as computed), so every such
/// place lies within a few dozen input ulps of the threshold found by bisection on the
/// computed curve. `tests` checks every value within `WINDOW` (4096, a margin of more
/// than 100) of every threshold against `powf`, and a stride through all of `[0, 1]`:
/// the computed curve is monotonic there, so one comparison with the threshold is
/// the code.
#[cfg(test)]
const WINDOW: u32 = 4096;
/// `f32` bits per bucket, as a shift.
const BUCKET_SHIFT: u32 = 16;

/// The 8-bit sRGB encode as a table over the bit patterns of `v` in `[0, 1]`: positive
/// floats order like their bits, so `bits >> 16` splits `[0, 1]` into 16257 buckets
/// of 65536 consecutive floats. Code thresholds are at least 2.2 buckets apart
/// everywhere in `[0, 1]` (checked when the table is built), so a bucket holds at
/// most one: the code is the bucket's first code plus one where `v` is at or past the
/// next threshold. No branch, no `powf`, 16 KB of codes and 1 KB of thresholds (and
/// the two packed in 64 KB of words for the AVX2 gather).
/// A large share of the buckets of [0.05, 1] hold a threshold, so a search or a `powf`
/// there would run on a large share of the pixels; the compare costs no more than the
/// lookup.
pub struct Srgb8Table {
    /// The code of each bucket's first float.
    base: Vec<u8>,
    /// `thresholds[k]`: the smallest bits whose code is at least `k` (`[0]` = 0,
    /// `[256]` = `u32::MAX`).
    thresholds: [u32; 257],
    /// Both reads of a bucket in one word, for one gather a value (`avx2`): the base
    /// code in bits 24..32, and in bits 0..17 the low 16 bits of the bucket's threshold
    /// (the next code's) where it lies in the bucket, else `0x10000`, which no low
    /// half reaches.
    packed: Vec<u32>,
}

impl Srgb8Table {
    fn new() -> Srgb8Table {
        // thresholds[k]: the smallest bits in [0, 1] whose computed code is >= k.
        let one = 1.0f32.to_bits();
        let mut thresholds = [0u32; 257];
        thresholds[256] = u32::MAX;
        for (k, t) in thresholds.iter_mut().enumerate().take(256).skip(1) {
            let (mut lo, mut hi) = (0u32, one); // code(hi) = 255 >= k
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if encode_direct(f32::from_bits(mid)) as usize >= k {
                    hi = mid;
                } else {
                    lo = mid + 1;
                }
            }
            *t = lo;
        }
        for k in 1..255 {
            // At most one threshold per bucket (see the type's doc).
            assert!(
                thresholds[k + 1] - thresholds[k] > 1 << BUCKET_SHIFT,
                "sRGB thresholds {k} and {} share a bucket",
                k + 1
            );
        }
        let n = (one >> BUCKET_SHIFT) as usize + 1;
        let base: Vec<u8> = (0..n)
            .map(|b| encode_direct(f32::from_bits((b as u32) << BUCKET_SHIFT)))
            .collect();
        let packed = (0..n)
            .map(|b| {
                let k: u8 = base[b];
                let t = thresholds[k as usize + 1];
                let low = if t >> BUCKET_SHIFT == b as u32 {
                    t & 0xffff
                } else {
                    0x1_0000
                };
                (k as u32) << 24 | low
            })
            .collect();
        Srgb8Table {
            base,
            thresholds,
            packed,
        }
    }

    /// The documented tone map of one channel, `round(255 * srgb(clamp(x * exposure,
    /// 0, 1)))` with NaN as 0: `max(0)` then `min(1)` (Rust's, which return the other
    /// operand for a NaN) give the same codes as the clamp without its NaN branch, and
    /// the sign bit is cleared for `-0.0` (code 0 either way), so the lookup needs no
    /// fallback. (The AVX2 row loop, `avx2`, reads both as one word of `packed`.)
    #[inline(always)]
    pub fn tone_map(&self, x: f32, exposure: f32) -> u8 {
        #[allow(clippy::manual_clamp)] // clamp keeps NaN; max(0) makes it 0
        let v = (x * exposure).max(0.0).min(1.0);
        let bits = v.to_bits() & 0x7fff_ffff;
        let k = self.base[(bits >> BUCKET_SHIFT) as usize];
        k + (bits >= self.thresholds[k as usize + 1]) as u8
    }

    /// `round(255 * srgb(v))` for `v` in `[0, 1]` (or `-0.0`).
    #[inline]
    pub fn encode(&self, v: f32) -> u8 {
        let bits = v.to_bits();
        match self.base.get((bits >> BUCKET_SHIFT) as usize) {
            Some(&k) => k + (bits >= self.thresholds[k as usize + 1]) as u8,
            None => encode_direct(v), // -0.0
        }
    }
}

/// The process's [`Srgb8Table`], built on first use (about 24k `powf` calls).
pub fn srgb8_table() -> &'static Srgb8Table {
    static TABLE: std::sync::OnceLock<Srgb8Table> = std::sync::OnceLock::new();
    TABLE.get_or_init(Srgb8Table::new)
}

/// How an [`Image`]'s values become 8-bit PNG values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Encoding {
    /// Linear radiance: exposure, clamp, sRGB transfer.
    Radiance {
        /// Multiplies the radiance before the clamp.
        exposure: f32,
    },
    /// Values already meant for display in [0, 1] (false colours of debug views):
    /// clamp and quantise, no transfer function.
    Display,
}

/// An image file format, chosen from the extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// PNG: 8-bit sRGB, tone mapped.
    Png,
    /// OpenEXR: linear float, raw data.
    Exr,
}

impl Format {
    /// The format for a path's extension (`.png` or `.exr`, any case).
    pub fn from_path(path: &Path) -> Option<Format> {
        match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "png" => Some(Format::Png),
            "exr" => Some(Format::Exr),
            _ => None,
        }
    }
}

/// Converts an image to 8-bit RGB (rows in parallel; the result does not depend on the
/// number of threads).
pub fn to_rgb8(img: &Image, encoding: Encoding) -> image::RgbImage {
    use rayon::prelude::*;
    let w = img.width as usize;
    let mut out = vec![0u8; w * img.height as usize * 3];
    let rows = out
        .par_chunks_mut(w * 3)
        .zip(img.pixels.par_chunks(w.max(1)));
    match encoding {
        Encoding::Radiance { exposure } => {
            let table = srgb8_table();
            rows.for_each(|(o, p)| tone_map_row(table, PixelLayout::Rgb8, p, o, exposure))
        }
        Encoding::Display => rows.for_each(|(o, p)| {
            for (o, p) in o.chunks_exact_mut(3).zip(p) {
                for c in 0..3 {
                    let v = p[c].clamp(0.0, 1.0);
                    o[c] = if v.is_nan() {
                        0
                    } else {
                        (v * 255.0 + 0.5) as u8
                    };
                }
            }
        }),
    }
    image::RgbImage::from_raw(img.width, img.height, out).expect("buffer matches the size")
}

/// The byte layout of an 8-bit frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixelLayout {
    /// Red, green, blue, alpha (255).
    Rgba8,
    /// Red, green, blue.
    Rgb8,
}

impl PixelLayout {
    /// Bytes a pixel.
    pub fn channels(self) -> usize {
        match self {
            PixelLayout::Rgba8 => 4,
            PixelLayout::Rgb8 => 3,
        }
    }
}

/// A caller's 8-bit frame that tile workers write into, each its own tile's pixels:
/// the tone map of [`to_rgb8`] (`Encoding::Radiance { exposure }`), fused into the
/// frame's last draw, so there is no float image and no pass over the target after
/// the draws. The bytes equal `to_rgb8(&target.resolve_color(), ..)`'s (plus alpha 255
/// for RGBA), whatever the number of threads (`tests/library/frame_api.rs`).
pub(crate) struct Srgb8Sink<'a> {
    ptr: *mut u8,
    len: usize,
    width: usize,
    layout: PixelLayout,
    exposure: f32,
    table: &'static Srgb8Table,
    _out: std::marker::PhantomData<&'a mut [u8]>,
}

// SAFETY: workers write through `ptr` only in `write_tile`, each into the rows and
// columns of its own tile, which no other tile shares; the borrow of the buffer is held
// for the sink's lifetime.
unsafe impl Sync for Srgb8Sink<'_> {}

impl<'a> Srgb8Sink<'a> {
    /// A sink over `out`, which must be `width * height * layout.channels()` bytes.
    pub(crate) fn new(
        out: &'a mut [u8],
        width: u32,
        height: u32,
        layout: PixelLayout,
        exposure: f32,
    ) -> Srgb8Sink<'a> {
        assert_eq!(
            out.len(),
            width as usize * height as usize * layout.channels()
        );
        Srgb8Sink {
            ptr: out.as_mut_ptr(),
            len: out.len(),
            width: width as usize,
            layout,
            exposure,
            table: srgb8_table(),
            _out: std::marker::PhantomData,
        }
    }

    /// Tone-maps `tile`'s pixels into their places in the frame.
    pub(crate) fn write_tile(&self, tile: &TileTarget<'_>) {
        let ch = self.layout.channels();
        let n = tile.width as usize;
        for y in 0..tile.height as usize {
            let src = &tile.color[y * TILE_SIZE as usize..][..n];
            let start = ((tile.y0 as usize + y) * self.width + tile.x0 as usize) * ch;
            assert!(start + n * ch <= self.len);
            // SAFETY: in bounds (checked above); the tile's row `y` is written by this
            // worker only (see the Sync impl).
            let dst = unsafe { std::slice::from_raw_parts_mut(self.ptr.add(start), n * ch) };
            tone_map_row(self.table, self.layout, src, dst, self.exposure);
        }
    }
}

/// The documented tone map of a row of pixels into `dst` (`layout`'s bytes a pixel,
/// alpha 255): [`Srgb8Table::tone_map`] on every channel, eight pixels at a time at
/// [`crate::simd::SimdLevel::Avx2`] and above ([`avx2`]), with the same bytes.
#[inline]
pub(crate) fn tone_map_row(
    table: &Srgb8Table,
    layout: PixelLayout,
    src: &[[f32; 4]],
    dst: &mut [u8],
    exposure: f32,
) {
    let ch = layout.channels();
    assert_eq!(dst.len(), src.len() * ch);
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if crate::simd::level() >= crate::simd::SimdLevel::Avx2 {
        // SAFETY: the level was detected (AVX2 and FMA among its features).
        done = unsafe { avx2::tone_map_row(table, layout, src, dst, exposure) };
    }
    let (src, dst) = (&src[done..], &mut dst[done * ch..]);
    let t = table;
    let e = exposure;
    match layout {
        PixelLayout::Rgba8 => {
            for (o, p) in dst.chunks_exact_mut(4).zip(src) {
                o.copy_from_slice(&[
                    t.tone_map(p[0], e),
                    t.tone_map(p[1], e),
                    t.tone_map(p[2], e),
                    255,
                ]);
            }
        }
        PixelLayout::Rgb8 => {
            for (o, p) in dst.chunks_exact_mut(3).zip(src) {
                o.copy_from_slice(&[
                    t.tone_map(p[0], e),
                    t.tone_map(p[1], e),
                    t.tone_map(p[2], e),
                ]);
            }
        }
    }
}

/// The tone map eight pixels at a time in AVX2: [`Srgb8Table::tone_map`]'s codes, its
/// two table reads a channel as one gather of eight words of the packed table
/// (`Srgb8Table::packed`: the base code and the bucket's threshold in one word, so the
/// second read does not wait on the first). The gather is cheaper than evaluating the
/// transfer function: a polynomial approximation of the power segment (its lanes near a
/// code boundary looked up) measured slower on the whole K16 plane frame, and
/// two dependent gathers (the base code, then its threshold) slower than scalar reads.
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2 {
    use super::{PixelLayout, Srgb8Table};
    use std::arch::x86_64::*;

    /// [`Srgb8Table::tone_map`]'s codes of eight clamped values, one gather of the
    /// packed table a value: `base + (low >= threshold)`.
    #[inline(always)]
    unsafe fn table_codes(table: &Srgb8Table, v: __m256) -> __m256i {
        let bits = _mm256_castps_si256(v);
        let e = _mm256_i32gather_epi32::<4>(
            table.packed.as_ptr() as *const i32,
            _mm256_srli_epi32::<16>(bits),
        );
        let low = _mm256_and_si256(bits, _mm256_set1_epi32(0xffff));
        let thr = _mm256_and_si256(e, _mm256_set1_epi32(0x1_ffff));
        // -1 where low < threshold: code = base + 1 - (low < threshold).
        let below = _mm256_cmpgt_epi32(thr, low);
        _mm256_add_epi32(
            _mm256_srli_epi32::<24>(e),
            _mm256_add_epi32(below, _mm256_set1_epi32(1)),
        )
    }

    /// `max(0)`, `min(1)` and the sign bit cleared, as [`Srgb8Table::tone_map`].
    #[inline(always)]
    unsafe fn clamped(x: __m256, exposure: __m256) -> __m256 {
        // max_ps returns its second operand for a NaN: 0, as Rust's max.
        let v = _mm256_min_ps(
            _mm256_max_ps(_mm256_mul_ps(x, exposure), _mm256_setzero_ps()),
            _mm256_set1_ps(1.0),
        );
        _mm256_and_ps(v, _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff)))
    }

    /// Eight pixels' codes as RGBA bytes (alpha 255) in pixel order. The four loaded
    /// registers (two RGBA pixels each) are transposed into one register of eight
    /// reds, one of greens and one of blues (six shuffles), so the codes are computed
    /// on 24 colour values rather than on 32 with the alphas, and each pixel's four
    /// bytes are `r | g << 8 | b << 16 | 255 << 24` in one 32-bit lane.
    #[inline(always)]
    unsafe fn eight(table: &Srgb8Table, px: &[[f32; 4]], exposure: __m256) -> [u8; 32] {
        let p = px.as_ptr() as *const f32;
        let x = [
            _mm256_loadu_ps(p),
            _mm256_loadu_ps(p.add(8)),
            _mm256_loadu_ps(p.add(16)),
            _mm256_loadu_ps(p.add(24)),
        ];
        // Within each 128-bit half (pixels 2j and 2j + 1 of register j): after the
        // unpacks and shuffles, lanes 0..8 of a channel register hold pixels 0, 2, 4,
        // 6, 1, 3, 5, 7.
        let t0 = _mm256_unpacklo_ps(x[0], x[1]);
        let t1 = _mm256_unpackhi_ps(x[0], x[1]);
        let t2 = _mm256_unpacklo_ps(x[2], x[3]);
        let t3 = _mm256_unpackhi_ps(x[2], x[3]);
        let rgb = [
            _mm256_shuffle_ps::<0b01_00_01_00>(t0, t2),
            _mm256_shuffle_ps::<0b11_10_11_10>(t0, t2),
            _mm256_shuffle_ps::<0b01_00_01_00>(t1, t3),
        ];
        let mut packed = _mm256_set1_epi32(0xff00_0000u32 as i32);
        for (c, &x) in rgb.iter().enumerate() {
            let k = table_codes(table, clamped(x, exposure));
            let shifted = match c {
                0 => k,
                1 => _mm256_slli_epi32::<8>(k),
                _ => _mm256_slli_epi32::<16>(k),
            };
            packed = _mm256_or_si256(packed, shifted);
        }
        // Lanes to pixel order.
        let b = _mm256_permutevar8x32_epi32(packed, _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7));
        let mut out = [0u8; 32];
        _mm256_storeu_si256(out.as_mut_ptr() as *mut __m256i, b);
        out
    }

    /// Tone-maps the longest multiple of eight pixels of `src` into `dst`; returns how
    /// many pixels it did.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(crate) unsafe fn tone_map_row(
        table: &Srgb8Table,
        layout: PixelLayout,
        src: &[[f32; 4]],
        dst: &mut [u8],
        exposure: f32,
    ) -> usize {
        let e = _mm256_set1_ps(exposure);
        let n = src.len() / 8 * 8;
        match layout {
            PixelLayout::Rgba8 => {
                for (o, p) in dst.chunks_exact_mut(32).zip(src[..n].chunks_exact(8)) {
                    o.copy_from_slice(&eight(table, p, e));
                }
            }
            PixelLayout::Rgb8 => {
                for (o, p) in dst.chunks_exact_mut(24).zip(src[..n].chunks_exact(8)) {
                    let b = eight(table, p, e);
                    for (o, b) in o.chunks_exact_mut(3).zip(b.chunks_exact(4)) {
                        o.copy_from_slice(&b[..3]);
                    }
                }
            }
        }
        n
    }
}

/// A row-major float [`Image`] that tile workers copy their tiles' colour into, each
/// as soon as its tile is drawn for the last time: the resolve of
/// [`crate::target::Target::resolve_color`] fused into the frame's last draw (the
/// tile still in cache, no pass over the target after the draws). The pixels equal
/// `resolve_color`'s, bit for bit. The image starts uninitialised (so a reused
/// allocation is neither zeroed nor faulted in again) and the sink counts the pixels
/// written, which its owner checks before reading them.
pub(crate) struct ImageSink<'a> {
    ptr: *mut [f32; 4],
    len: usize,
    width: usize,
    written: std::sync::atomic::AtomicUsize,
    _out: std::marker::PhantomData<&'a mut [std::mem::MaybeUninit<[f32; 4]>]>,
}

// SAFETY: workers write through `ptr` only in `write_tile`, each into the rows and
// columns of its own tile, which no other tile shares; the borrow of the image is held
// for the sink's lifetime.
unsafe impl Sync for ImageSink<'_> {}

impl<'a> ImageSink<'a> {
    /// A sink over the rows of `width` pixels of `out`.
    pub(crate) fn new(
        out: &'a mut [std::mem::MaybeUninit<[f32; 4]>],
        width: usize,
    ) -> ImageSink<'a> {
        assert_eq!(out.len() % width.max(1), 0);
        ImageSink {
            ptr: out.as_mut_ptr() as *mut [f32; 4],
            len: out.len(),
            width,
            written: std::sync::atomic::AtomicUsize::new(0),
            _out: std::marker::PhantomData,
        }
    }

    /// Pixels written so far (each tile's once, so the image is whole at its length).
    pub(crate) fn written(&self) -> usize {
        self.written.load(std::sync::atomic::Ordering::Acquire)
    }

    /// Copies `tile`'s colour into its place in the image.
    pub(crate) fn write_tile(&self, tile: &TileTarget<'_>) {
        let n = tile.width as usize;
        for y in 0..tile.height as usize {
            let src = &tile.color[y * TILE_SIZE as usize..][..n];
            let start = (tile.y0 as usize + y) * self.width + tile.x0 as usize;
            assert!(start + n <= self.len);
            // SAFETY: in bounds (checked above); the tile's row `y` is written by this
            // worker only (see the Sync impl); raw copies, as the destination may be
            // uninitialised.
            unsafe { std::ptr::copy_nonoverlapping(src.as_ptr(), self.ptr.add(start), n) };
        }
        let pixels = n * tile.height as usize;
        self.written
            .fetch_add(pixels, std::sync::atomic::Ordering::Release);
    }
}

/// Saves 8-bit RGB bytes (row-major, `width * height * 3`) as PNG, atomically.
pub fn save_rgb8_png(
    width: u32,
    height: u32,
    rgb: Vec<u8>,
    path: &Path,
) -> Result<(), crate::Error> {
    let img =
        image::RgbImage::from_raw(width, height, rgb).ok_or_else(|| crate::Error::Parameter {
            name: "rgb".into(),
            message: format!("not a {width}x{height} RGB8 buffer"),
        })?;
    write_atomically(path, |p| img.save_with_format(p, image::ImageFormat::Png))
}

/// Writes through a temporary file and renames it into place ([`crate::atomic_write`]).
fn write_atomically(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), image::ImageError>,
) -> Result<(), crate::Error> {
    crate::atomic_write::write_with(path, write).map_err(|message| crate::Error::Write {
        path: path.to_path_buf(),
        message,
    })
}

/// Saves an image as PNG or EXR, chosen by the extension.
pub fn save(img: &Image, path: &Path, encoding: Encoding) -> Result<(), crate::Error> {
    match Format::from_path(path) {
        Some(Format::Png) => {
            let rgb = to_rgb8(img, encoding);
            write_atomically(path, |p| rgb.save_with_format(p, image::ImageFormat::Png))
        }
        Some(Format::Exr) => {
            let data: Vec<f32> = img.pixels.iter().flatten().copied().collect();
            let buf = image::Rgba32FImage::from_raw(img.width, img.height, data)
                .expect("pixel count matches the size");
            write_atomically(path, |p| {
                buf.save_with_format(p, image::ImageFormat::OpenExr)
            })
        }
        None => Err(crate::Error::Parameter {
            name: "output".into(),
            message: format!(
                "{}: unknown image format (use .png or .exr)",
                path.display()
            ),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tone_map_fixed_points() {
        assert_eq!(tone_map_8bit(0.0, 1.0), 0);
        assert_eq!(tone_map_8bit(1.0, 1.0), 255);
        assert_eq!(tone_map_8bit(5.0, 1.0), 255);
        assert_eq!(tone_map_8bit(f32::NAN, 1.0), 0);
        // 0.5029 linear is sRGB 188.
        assert_eq!(tone_map_8bit(0.5029, 1.0), 188);
        assert_eq!(tone_map_8bit(-0.0, 1.0), 0);
        assert_eq!(tone_map_8bit(-3.0, 1.0), 0);
        assert_eq!(tone_map_8bit(f32::INFINITY, 1.0), 255);
        assert_eq!(tone_map_8bit(f32::NEG_INFINITY, 1.0), 0);
        // The branch-free form against the documented one, exposure included.
        let mut h = 1u32;
        for _ in 0..1_000_000 {
            h = h.wrapping_mul(747796405).wrapping_add(2891336453);
            let x = f32::from_bits(h);
            for e in [1.0f32, 0.37, 4.0] {
                assert_eq!(
                    tone_map_8bit(x, e),
                    tone_map_8bit_direct(x, e),
                    "{x:e} x {e}"
                );
            }
        }
    }

    /// The row tone map (AVX2 where the CPU has it) gives the scalar table's bytes on
    /// both layouts, on values around every code threshold, specials and exposures.
    #[test]
    fn row_tone_map_is_the_table_bit_for_bit() {
        let table = srgb8_table();
        let mut vals: Vec<f32> = vec![
            0.0,
            -0.0,
            1.0,
            0.5029,
            f32::NAN,
            -f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -3.0,
            5.0,
            0.003_130_8,
            1e-40,
            f32::MIN_POSITIVE,
        ];
        for k in 1..256 {
            let t = table.thresholds[k];
            for d in 0..64u32 {
                vals.push(f32::from_bits(t.saturating_sub(d)));
                vals.push(f32::from_bits(t + d));
            }
        }
        let mut h = 7u32;
        for _ in 0..200_000 {
            h = h.wrapping_mul(747796405).wrapping_add(2891336453);
            vals.push(f32::from_bits(h));
            vals.push((h >> 8) as f32 / (1u32 << 24) as f32);
        }
        let px: Vec<[f32; 4]> = vals
            .chunks(3)
            .map(|c| {
                [
                    c[0],
                    *c.get(1).unwrap_or(&0.2),
                    *c.get(2).unwrap_or(&0.7),
                    1.0,
                ]
            })
            .collect();
        for layout in [PixelLayout::Rgba8, PixelLayout::Rgb8] {
            for e in [1.0f32, 0.37, 4.0] {
                let ch = layout.channels();
                let mut got = vec![0u8; px.len() * ch];
                tone_map_row(table, layout, &px, &mut got, e);
                for (i, p) in px.iter().enumerate() {
                    for c in 0..3 {
                        assert_eq!(
                            got[i * ch + c],
                            table.tone_map(p[c], e),
                            "{:e} x {e} ({layout:?})",
                            p[c]
                        );
                    }
                    if ch == 4 {
                        assert_eq!(got[i * 4 + 3], 255);
                    }
                }
            }
        }
    }

    /// The table against `powf` on every float within `WINDOW` of every code
    /// threshold (where a wrong table would be wrong first) and on a stride of 61
    /// floats through all of [0, 1] (17 million values).
    #[test]
    fn table_is_bit_identical_to_powf() {
        let table = srgb8_table();
        let one = 1.0f32.to_bits();
        let mut checked = 0u64;
        let mut check = |b: u32| {
            let v = f32::from_bits(b);
            assert_eq!(table.encode(v), encode_direct(v), "v = {v:e} (bits {b:#x})");
            assert_eq!(table.tone_map(v, 1.0), encode_direct(v), "tone_map({v:e})");
            checked += 1;
        };
        let mut prev = encode_direct(0.0);
        for b in (0..=one).step_by(61) {
            check(b);
            let code = encode_direct(f32::from_bits(b));
            if code != prev {
                // A threshold lies in (b - 61, b]: check its neighbourhood densely.
                let lo = b.saturating_sub(WINDOW + 61);
                for d in lo..=(b + WINDOW).min(one) {
                    check(d);
                }
                prev = code;
            }
        }
        check(one);
        assert!(checked > 17_000_000);
    }
}
