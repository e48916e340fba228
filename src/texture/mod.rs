//! Textures: mip chains, samplers and level-of-detail selection, done the way the Vulkan
//! specification says a GPU does them, four lanes of a quad at a time.
//!
//! Texture sampling is the classic consumer of quad derivatives: the mip level is chosen
//! from how fast the texture coordinates change between neighbouring pixels, and those
//! changes are exactly the `ddx`/`ddy` of [`crate::quad`]. This module follows, step by
//! step, the Vulkan specification chapter "Image Operations":
//!
//! * **"Scale Factor Operation, Level-of-Detail Operation and Image Level(s) Selection"**
//!   (`lod`): the derivatives of the normalised coordinates are scaled by the base
//!   level's size, `rho_x = sqrt((du/dx w)^2 + (dv/dx h)^2)`, `rho_y` likewise;
//!   isotropically `lambda = log2(max(rho_x, rho_y))`, clamped to `[0, levels - 1]`.
//!   `mipmapMode NEAREST` picks level `ceil(lambda + 0.5) - 1` (the spec's preferred
//!   rounding), `LINEAR` blends levels `floor(lambda)` and `floor(lambda) + 1` by
//!   `frac(lambda)`.
//! * **Anisotropy**, per the reference implementation in **EXT_texture_filter_anisotropic**
//!   (which the Vulkan chapter defers to for what "anisotropic" means):
//!   `N = min(ceil(rho_max / rho_min), maxAnisotropy)`, `lambda = log2(rho_max / N)`, and
//!   `N` samples at `uv + d_major (i / (N + 1) - 1/2)`, `i = 1..=N`, averaged, where
//!   `d_major` is the uv derivative along the longer screen axis. (Vulkan's own formula
//!   uses the unrounded ratio `eta`; the extension's `ceil` keeps `N` an integer sample
//!   count, so both the LOD and the sample pattern follow from one number.)
//! * **"Texel Filtering"** and **"Wrapping Operation"** (`sampler`): texel centres sit at
//!   `(i + 0.5) / size`; nearest takes `floor(u size)`, linear takes `i0 = floor(u size -
//!   0.5)` and `i0 + 1` weighted by the fraction; integer texel coordinates are then
//!   wrapped by `Repeat`, `ClampToEdge` or `MirrorRepeat`.
//!
//! Implicit LOD ([`Texture::sample`]) uses **fine** derivatives, `uv.ddx_fine()` and
//! `uv.ddy_fine()`, so every pixel gets its own footprint. The spec leaves the choice to
//! the implementation (some compute one LOD per quad); fine is the exact per-pixel answer
//! and what the LOD debug views should show. Explicit-LOD sampling
//! ([`Texture::sample_level`]) has no footprint and so no anisotropy, as in Vulkan.
//!
//! Mip levels (`mip`) are built by an exact box filter in linear space: each level is
//! `max(1, floor(size / 2))`, and a destination texel averages the source area it covers,
//! which for an odd size `2n + 1` means three taps with weights `(n - j, n, j + 1) / (2n +
//! 1)` rather than a 2x2 box with clamped reads. The clamped 2x2 box silently drops the
//! last row/column of an odd level and shifts the image by a fraction of a texel; the
//! three-tap filter keeps every level's mean equal to level 0's and its texel centres
//! aligned with the normalised coordinates the sampler uses.
//!
//! Everything is deterministic: plain IEEE arithmetic (no `mul_add`, which Rust never
//! introduces on its own), a portable `lod::log2` instead of the platform's `log2f`, and
//! no randomness. Colour data is linear RGBA `f32`; 8-bit sRGB images are decoded with the
//! exact sRGB EOTF ([`srgb_to_linear`]).

mod lod;
mod mip;
mod sampler;

use std::fmt;
use std::path::{Path, PathBuf};

pub use lod::LodInfo;
pub use sampler::{Address, Filter, Sampler};

/// How the colour channels of an integer-coded image file are encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum ColorSpace {
    /// sRGB-encoded (albedo, UI art): decoded to linear with the sRGB EOTF.
    #[default]
    Srgb,
    /// Already linear (normal maps, roughness, masks): only normalised.
    Linear,
}

/// Why a texture file could not be loaded. Every message starts with the file's path.
#[derive(Debug)]
pub enum TextureError {
    /// The file does not exist.
    NotFound {
        /// The file.
        path: PathBuf,
    },
    /// The file exists but could not be read.
    Io {
        /// The file.
        path: PathBuf,
        /// The read error.
        source: std::io::Error,
    },
    /// The file was read but is not an image `image` can decode.
    Decode {
        /// The file.
        path: PathBuf,
        /// The decoder's error.
        source: image::ImageError,
    },
    /// The image decoded to zero texels.
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The image is larger than a texture may be (checked from its header, before
    /// decoding): `limit` says what is allowed.
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Width in texels.
        width: u32,
        /// Height in texels.
        height: u32,
        /// What is allowed.
        limit: String,
    },
}

/// Largest texture side accepted, in texels (the usual GPU `maxImageDimension2D`).
pub const MAX_TEXTURE_SIDE: u32 = 16384;

/// Bytes a texel of a colour texture costs while it is loaded, counted generously: the
/// decoded file (up to 16 for 32-bit float RGBA), its 8-bit RGBA copy (4), the linear
/// f32 texels (16) and their mip chain (a third more).
pub const TEXTURE_BYTES_PER_TEXEL: u64 = 48;

impl TextureError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            TextureError::NotFound { path }
            | TextureError::Io { path, .. }
            | TextureError::Decode { path, .. }
            | TextureError::Empty { path }
            | TextureError::TooLarge { path, .. } => path,
        }
    }
}

impl fmt::Display for TextureError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = self.path().display();
        match self {
            TextureError::NotFound { .. } => write!(f, "{p}: no such file"),
            TextureError::Io { source, .. } => write!(f, "{p}: cannot read: {source}"),
            TextureError::Decode { source, .. } => write!(f, "{p}: cannot decode: {source}"),
            TextureError::Empty { .. } => write!(f, "{p}: cannot decode: image has no texels"),
            TextureError::TooLarge {
                width,
                height,
                limit,
                ..
            } => write!(f, "{p}: the texture is {width}x{height} texels: {limit}"),
        }
    }
}

impl std::error::Error for TextureError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            TextureError::Io { source, .. } => Some(source),
            TextureError::Decode { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// The sRGB EOTF (IEC 61966-2-1): encoded value in `[0, 1]` to linear.
///
/// Evaluated in `f64` and rounded once to `f32`. For every 8-bit code `i / 255` (and
/// 16-bit code `i / 65535`) this is the correctly rounded value of the exact EOTF on any
/// libm: checked offline at 120-bit precision, the nearest f32 rounding tie is at least
/// 2.5e-10 (16-bit: 1.3e-13) relative away from every code's exact value, far more than
/// an f64 `pow` can err, so decoding is the same on every platform.
pub fn srgb_to_linear(encoded: f32) -> f32 {
    srgb_eotf(encoded as f64) as f32
}

fn srgb_eotf(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The 8-bit sRGB decode table: `srgb_to_linear(i / 255)` for every code.
fn srgb8_table() -> &'static [f32; 256] {
    static TABLE: std::sync::OnceLock<[f32; 256]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        // i / 255 in f64, not f32, so the table is the EOTF of the exact code value.
        std::array::from_fn(|i| srgb_eotf(i as f64 / 255.0) as f32)
    })
}

/// One level of a mip chain.
#[derive(Clone, Debug, PartialEq)]
struct Level {
    width: u32,
    height: u32,
    texels: Vec<[f32; 4]>,
}

/// A mip chain of linear RGBA `f32` images; level 0 is the full size, each next level
/// `max(1, floor(size / 2))`, down to 1x1 (or fewer levels for a hand-made chain).
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    levels: Vec<Level>,
}

/// Size of level `level` of a `width` x `height` chain.
pub fn mip_size(width: u32, height: u32, level: usize) -> (u32, u32) {
    let shift = level.min(31) as u32;
    ((width >> shift).max(1), (height >> shift).max(1))
}

/// Number of levels in a full chain down to 1x1: `floor(log2(max(w, h))) + 1`.
pub fn mip_level_count(width: u32, height: u32) -> usize {
    (32 - width.max(height).max(1).leading_zeros()) as usize
}

impl Texture {
    /// A texture from row-major linear RGBA texels, with its full mip chain generated.
    ///
    /// # Panics
    /// If a dimension is zero or `data.len() != width * height`.
    pub fn from_rgba32f(width: u32, height: u32, data: Vec<[f32; 4]>) -> Texture {
        check_level(width, height, &data, 0);
        let mut levels = vec![Level {
            width,
            height,
            texels: data,
        }];
        while let Some(last) = levels.last().filter(|l| l.width > 1 || l.height > 1) {
            let (texels, w, h) = mip::downsample(&last.texels, last.width, last.height);
            levels.push(Level {
                width: w,
                height: h,
                texels,
            });
        }
        Texture { levels }
    }

    /// A texture from a hand-made mip chain (tests, debug textures that colour each level):
    /// `levels[l]` must hold `mip_size(width, height, l)` texels. A chain may stop before
    /// 1x1, as a Vulkan image may have fewer levels than the full chain.
    ///
    /// # Panics
    /// If a dimension is zero, `levels` is empty or longer than the full chain, or a level
    /// has the wrong number of texels.
    pub fn from_mip_chain(width: u32, height: u32, levels: Vec<Vec<[f32; 4]>>) -> Texture {
        assert!(
            !levels.is_empty() && levels.len() <= mip_level_count(width, height),
            "a {width}x{height} mip chain has 1..={} levels, not {}",
            mip_level_count(width, height),
            levels.len()
        );
        let levels = levels
            .into_iter()
            .enumerate()
            .map(|(l, texels)| {
                let (w, h) = mip_size(width, height, l);
                check_level(w, h, &texels, l);
                Level {
                    width: w,
                    height: h,
                    texels,
                }
            })
            .collect();
        Texture { levels }
    }

    /// A 1x1 texture of one colour.
    pub fn solid(color: [f32; 4]) -> Texture {
        Texture::from_rgba32f(1, 1, vec![color])
    }

    /// Loads an image file (any format the `image` crate was built with: PNG, OpenEXR) and
    /// generates its mip chain.
    ///
    /// `color_space` applies to integer-coded files (8- and 16-bit): `Srgb` decodes the
    /// colour channels with the sRGB EOTF, `Linear` only normalises them; alpha is always
    /// linear. Float files (OpenEXR) are linear by definition and taken as stored, as
    /// Vulkan has no sRGB float formats either. Grey images are expanded to RGB, missing
    /// alpha is 1.
    pub fn load(path: impl AsRef<Path>, color_space: ColorSpace) -> Result<Texture, TextureError> {
        let (width, height, data) = Texture::decode_file(path, color_space)?;
        Ok(Texture::from_rgba32f(width, height, data))
    }

    /// Decodes an image file as [`Texture::load`] does, without building a mip chain:
    /// `(width, height, row-major RGBA texels)`. For data that must be transformed
    /// before it is mip-filtered (normal maps are decoded to `[-1, 1]` first).
    pub fn decode_file(
        path: impl AsRef<Path>,
        color_space: ColorSpace,
    ) -> Result<(u32, u32, Vec<[f32; 4]>), TextureError> {
        Texture::decode_file_within(path, color_space, TEXTURE_BYTES_PER_TEXEL)
    }

    /// [`Texture::decode_file`] for a caller whose texels cost `bytes_per_texel` once
    /// loaded: the file's size, and the image's size from its header, are checked
    /// against [`MAX_TEXTURE_SIDE`] and the memory budget
    /// ([`crate::target::check_memory`]) before the file is read or decoded.
    pub fn decode_file_within(
        path: impl AsRef<Path>,
        color_space: ColorSpace,
        bytes_per_texel: u64,
    ) -> Result<(u32, u32, Vec<[f32; 4]>), TextureError> {
        let path = path.as_ref();
        let io = |e: std::io::Error| match e.kind() {
            std::io::ErrorKind::NotFound => TextureError::NotFound { path: path.into() },
            _ => TextureError::Io {
                path: path.into(),
                source: e,
            },
        };
        let len = std::fs::metadata(path).map_err(io)?.len();
        if let Err(m) = crate::target::check_memory(len) {
            return Err(TextureError::Io {
                path: path.into(),
                source: std::io::Error::other(format!("the file is too large to read: {m}")),
            });
        }
        let bytes = std::fs::read(path).map_err(io)?;
        let decode = |source| TextureError::Decode {
            path: path.into(),
            source,
        };
        fn reader<'b>(
            bytes: &'b [u8],
            path: &Path,
        ) -> Result<image::ImageReader<std::io::Cursor<&'b [u8]>>, TextureError> {
            let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
                .with_guessed_format()
                .map_err(|e| TextureError::Decode {
                    path: path.into(),
                    source: image::ImageError::IoError(e),
                })?;
            // Content sniffing first; the extension only where the magic bytes say nothing.
            if reader.format().is_none() {
                if let Ok(format) = image::ImageFormat::from_path(path) {
                    reader.set_format(format);
                }
            }
            Ok(reader)
        }
        // The header only: nothing of the image's size is allocated yet.
        let (width, height) = reader(&bytes, path)?.into_dimensions().map_err(decode)?;
        let too_large = |limit: String| TextureError::TooLarge {
            path: path.into(),
            width,
            height,
            limit,
        };
        if width > MAX_TEXTURE_SIDE || height > MAX_TEXTURE_SIDE {
            return Err(too_large(format!(
                "more than the {MAX_TEXTURE_SIDE} texels a side allowed"
            )));
        }
        crate::target::check_memory(width as u64 * height as u64 * bytes_per_texel)
            .map_err(|m| too_large(format!("loading it {m}")))?;
        let mut reader = reader(&bytes, path)?;
        // The header was checked: lift the decoder's own 512 MiB default, which the budget
        // above replaces.
        reader.no_limits();
        let img = reader.decode().map_err(decode)?;
        let (width, height) = (img.width(), img.height());
        if width == 0 || height == 0 {
            return Err(TextureError::Empty { path: path.into() });
        }
        use image::ColorType as C;
        let srgb = color_space == ColorSpace::Srgb;
        let data: Vec<[f32; 4]> = match img.color() {
            C::L8 | C::La8 | C::Rgb8 | C::Rgba8 => {
                let table = srgb8_table();
                let decode = |c: u8| {
                    if srgb {
                        table[c as usize]
                    } else {
                        c as f32 / 255.0
                    }
                };
                img.to_rgba8()
                    .pixels()
                    .map(|p| {
                        [
                            decode(p[0]),
                            decode(p[1]),
                            decode(p[2]),
                            p[3] as f32 / 255.0,
                        ]
                    })
                    .collect()
            }
            C::L16 | C::La16 | C::Rgb16 | C::Rgba16 => {
                let decode = |c: u16| {
                    if srgb {
                        srgb_eotf(c as f64 / 65535.0) as f32
                    } else {
                        c as f32 / 65535.0
                    }
                };
                img.to_rgba16()
                    .pixels()
                    .map(|p| {
                        [
                            decode(p[0]),
                            decode(p[1]),
                            decode(p[2]),
                            p[3] as f32 / 65535.0,
                        ]
                    })
                    .collect()
            }
            _ => img.to_rgba32f().pixels().map(|p| p.0).collect(),
        };
        Ok((width, height, data))
    }

    /// Number of mip levels.
    #[inline]
    pub fn levels(&self) -> usize {
        self.levels.len()
    }

    /// `(width, height)` of level `level`.
    ///
    /// # Panics
    /// If `level >= self.levels()`.
    #[inline]
    pub fn size(&self, level: usize) -> (u32, u32) {
        let l = &self.levels[level];
        (l.width, l.height)
    }

    /// Texel `(x, y)` of level `level` (`texelFetch`: no filtering, no wrapping).
    ///
    /// # Panics
    /// If the level or the texel is out of range.
    pub fn fetch(&self, level: usize, x: u32, y: u32) -> [f32; 4] {
        let l = &self.levels[level];
        assert!(
            x < l.width && y < l.height,
            "texel ({x}, {y}) outside level {level} of size {}x{}",
            l.width,
            l.height
        );
        l.texels[(y as usize) * (l.width as usize) + x as usize]
    }

    /// All texels of level `level`, row-major.
    #[inline]
    pub fn level_texels(&self, level: usize) -> &[[f32; 4]] {
        &self.levels[level].texels
    }
}

fn check_level(width: u32, height: u32, data: &[[f32; 4]], level: usize) {
    assert!(width > 0 && height > 0, "texture of size {width}x{height}");
    assert_eq!(
        data.len(),
        width as usize * height as usize,
        "level {level} is {width}x{height} but has {} texels",
        data.len()
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_eotf_known_values() {
        let t = srgb8_table();
        assert_eq!(t[0], 0.0);
        assert_eq!(t[255], 1.0);
        assert!((t[188] - 0.502_886_5).abs() < 1e-6, "{}", t[188]);
        // Linear segment: 10 / 255 = 0.0392 < 0.04045.
        assert_eq!(t[10], (10.0f64 / 255.0 / 12.92) as f32);
        assert!(t.windows(2).all(|w| w[0] < w[1]));
        assert!((srgb_to_linear(188.0 / 255.0) - t[188]).abs() < 1e-7);
    }

    #[test]
    fn chain_sizes_and_counts() {
        assert_eq!(mip_level_count(256, 256), 9);
        assert_eq!(mip_level_count(5, 3), 3);
        assert_eq!(mip_level_count(1, 1), 1);
        assert_eq!(mip_level_count(1, 7), 3);
        assert_eq!(mip_size(5, 3, 1), (2, 1));
        assert_eq!(mip_size(5, 3, 2), (1, 1));
        let t = Texture::from_rgba32f(1, 7, vec![[1.0; 4]; 7]);
        assert_eq!(t.levels(), 3);
        assert_eq!(t.size(2), (1, 1));
        assert_eq!(t.fetch(2, 0, 0), [1.0; 4]);
    }

    #[test]
    #[should_panic(expected = "has 3 texels")]
    fn wrong_length_panics() {
        Texture::from_rgba32f(2, 2, vec![[0.0; 4]; 3]);
    }

    #[test]
    fn errors_name_the_file() {
        let e = Texture::load("scenes/textures/missing.png", ColorSpace::Srgb).unwrap_err();
        assert_eq!(e.to_string(), "scenes/textures/missing.png: no such file");
    }
}
