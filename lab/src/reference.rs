//! Supersampled reference images, cached on disk.
//!
//! A reference is `spp` full renders of the scene, each with a different sub-pixel
//! [`RenderOptions::jitter`], combined by a pixel filter ([`PixelFilter`]):
//! * **box** (the default): every sample lies inside the pixel's own square and weighs
//!   `1 / spp`; nothing is shared with neighbours (variance `1/12` pixel^2 an axis);
//! * **Gaussian** of variance `sigma2` an axis (default `1 / (2 pi)`, the Tokuyoshi 2021
//!   kernels' assumption; `0.25` is Tokuyoshi 2019's), truncated to a 3x3-pixel
//!   support: the sample of pass `o` at pixel `p` adds to each pixel `q` of `p`'s 3x3
//!   neighbourhood with weight `g(p + o - q)`, and each pixel is divided by the sum of
//!   its weights (so pixels on the image border are normalised over the neighbours
//!   they have).
//!
//! **Each sample has its own footprint**: every pass renders with
//! [`RenderOptions::footprint_scale`] `= 1/k`, so texture and normal-map LOD (with
//! Toksvig/LEAN variance), NDF filters and glint footprints filter over the sample's
//! `1/k`-pixel stratum rather than the whole pixel. Together with the stratum-centred
//! offsets this is a `k`-times-resolution render box-downsampled, up to the span the
//! quads' finite differences are taken over (`lab/tests/lab/reference_truth.rs` compares the two). With
//! the pixel's own footprint at every sample instead, the
//! textures would be pre-filtered over the pixel and then averaged over it again: on a
//! trilinear checker plane and a normal-mapped scene such a reference is further from
//! the truth than one plain sample. With per-sample shading of primary visibility and
//! point or directional lights this is the reference the specular-AA papers use (their
//! "many samples per pixel, unfiltered BRDF, same pixel filter").
//!
//! ## Sample pattern ([`sample_offsets`])
//! `k = ceil(sqrt(spp))`; the pixel is cut into `k x k` equal strata and one sample
//! is placed at the centre of each chosen stratum. When `spp = k^2` every stratum is
//! used (an ordered grid, mean offset exactly zero). Otherwise `spp` strata are chosen
//! deterministically by walking the R2 low-discrepancy sequence
//! (`p_i = frac(0.5 + i (1/g, 1/g^2))`, `g` the plastic number) and taking each
//! stratum the first time a point lands in it, until `spp` are taken (the walk stops
//! after `2^22` points; a row-major sweep would fill any stratum left, so every `spp`
//! gets one sample a stratum). The order of the offsets is the order of
//! selection. For `spp` not a square the mean offset is small but not zero.
//!
//! ## Cache
//! Results are stored as RGBA 32-bit float EXR under a cache directory
//! ([`CacheDir`]; default `$QUADRASTER_CACHE_DIR`, else `$CARGO_TARGET_DIR/quadraster-cache`,
//! else `target/quadraster-cache` relative to the working directory), named by a
//! 64-bit FNV-1a key ([`cache_key`]) of:
//! * a format tag ([`CACHE_FORMAT`]), the crate version and the code version
//!   ([`SOURCE_HASH`]: a hash of the library's and the lab's sources);
//! * the bytes of every file the scene was built from ([`quadraster::render::scene_files`]:
//!   the scene file, its meshes, their MTL libraries, the materials' textures and
//!   normal maps; missing files hash as "missing");
//! * the resolved [`Scene`] itself, field by field: size, background, ambient, camera,
//!   lights, every mesh's vertex data, transforms and materials (so a scene built in
//!   code, or one whose camera the caller replaced, has its own key);
//! * the sample count and pattern, the footprint rule, the pixel filter, and every field of the
//!   [`RenderOptions`] that changes the radiance (after the reference overrides).
//!
//! The field hashes destructure their structs exhaustively, so adding a field to
//! `Scene`, `Material`, `Camera`, `Light`, `Object`, `Mesh` or `RenderOptions` does
//! not compile until it is added to the key: the cache cannot silently go stale on a
//! new parameter, and with the code version in the key, not on a change of the
//! renderer's code either (a shading fix changes every image without changing any
//! input; any edit of a source file of the library or the lab gives new keys, and
//! files under other keys are left for the user to delete). Files are written to a unique temporary name and renamed into
//! place, so readers never see half a file; a file that fails to load or has the wrong
//! size is treated as a miss and rewritten.

use std::path::{Path, PathBuf};

use quadraster::render::FrameOptions;
use quadraster::render::{RenderOptions, Renderer};
use quadraster::scene::{Camera, Light, Material, Mesh, Object, Scene};
use quadraster::target::Image;
use quadraster::views::View;
use quadraster::Error;

/// Most samples per pixel a reference takes.
pub const MAX_SPP: u32 = 1024;

/// Part of every cache key: bump it when a change of the renderer changes images.
pub const CACHE_FORMAT: &str = "quadraster-reference-v2";

/// The code version in the cache key: an FNV-1a hash of the library's and the lab's
/// Rust sources, computed by the lab's build script.
pub const SOURCE_HASH: &str = env!("QUADRASTER_SOURCE_HASH");

/// How a reference combines its samples into pixels (see the module doc).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum PixelFilter {
    /// The pixel's square, every sample `1 / spp`.
    #[default]
    Box,
    /// A Gaussian of variance `sigma2` (pixel^2, per axis) on a 3x3-pixel support.
    Gaussian { sigma2: f32 },
}

impl std::str::FromStr for PixelFilter {
    type Err = Error;
    fn from_str(text: &str) -> Result<PixelFilter, Error> {
        PixelFilter::parse(text)
    }
}

impl PixelFilter {
    /// The Gaussian the Tokuyoshi 2021 and normal-variance kernels assume,
    /// `sigma2 = 1 / (2 pi)` ([`quadraster::shading::specular_aa::TOKUYOSHI21_SIGMA2`]).
    pub const GAUSSIAN: PixelFilter = PixelFilter::Gaussian {
        sigma2: quadraster::shading::specular_aa::TOKUYOSHI21_SIGMA2,
    };
    /// Largest Gaussian variance: 3 sigma fits the 3x3-pixel support.
    pub const MAX_SIGMA2: f32 = 0.25;

    /// `box`, `gaussian` ([`Self::GAUSSIAN`]) or `gaussian:SIGMA2` (also as
    /// [`std::str::FromStr`]).
    pub fn parse(text: &str) -> Result<PixelFilter, Error> {
        let f = match text.split_once(':') {
            None if text == "box" => PixelFilter::Box,
            None if text == "gaussian" => PixelFilter::GAUSSIAN,
            Some(("gaussian", v)) => PixelFilter::Gaussian {
                sigma2: v.trim().parse().map_err(|_| {
                    Error::parameter(
                        "pixel_filter",
                        format!("gaussian:SIGMA2 needs a number, got {v:?}"),
                    )
                })?,
            },
            _ => {
                return Err(Error::parameter(
                    "pixel_filter",
                    format!("must be box, gaussian or gaussian:SIGMA2, got {text:?}"),
                ))
            }
        };
        f.validate()?;
        Ok(f)
    }

    /// Checks the variance: positive, finite, at most [`Self::MAX_SIGMA2`].
    pub fn validate(&self) -> Result<(), Error> {
        match *self {
            PixelFilter::Box => Ok(()),
            PixelFilter::Gaussian { sigma2 } => {
                if sigma2.is_finite() && sigma2 > 0.0 && sigma2 <= Self::MAX_SIGMA2 {
                    Ok(())
                } else {
                    Err(Error::parameter(
                        "pixel_filter",
                        format!(
                            "the Gaussian's variance must be in (0, {}] pixel^2, got {sigma2}",
                            Self::MAX_SIGMA2
                        ),
                    ))
                }
            }
        }
    }

    /// `box` or `gaussian:SIGMA2` (what [`Self::parse`] reads back).
    pub fn name(&self) -> String {
        match *self {
            PixelFilter::Box => "box".into(),
            PixelFilter::Gaussian { sigma2 } => format!("gaussian:{sigma2}"),
        }
    }

    /// The variance an axis, pixel^2 (`1/12` for the box).
    pub fn variance(&self) -> f64 {
        match *self {
            PixelFilter::Box => 1.0 / 12.0,
            PixelFilter::Gaussian { sigma2 } => sigma2 as f64,
        }
    }
}

/// The footprint scale of each sample of an `spp`-sample reference: `1/k`, the side
/// of its stratum (`k = ceil(sqrt(spp))`, [`sample_offsets`]).
pub fn sample_footprint_scale(spp: u32) -> f32 {
    let k = (1..=32u32).find(|k| k * k >= spp).unwrap_or(32);
    1.0 / k as f32
}

/// 64-bit FNV-1a, a stable hash (same value on every platform, Rust version and run,
/// unlike `std`'s `DefaultHasher`).
#[derive(Clone, Copy, Debug)]
pub struct Fnv1a64(pub u64);

impl Default for Fnv1a64 {
    fn default() -> Self {
        Fnv1a64::new()
    }
}

impl Fnv1a64 {
    pub const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    pub const PRIME: u64 = 0x0000_0100_0000_01b3;

    pub fn new() -> Self {
        Fnv1a64(Self::OFFSET)
    }
    pub fn bytes(&mut self, data: &[u8]) -> &mut Self {
        for &b in data {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(Self::PRIME);
        }
        self
    }
    /// A length-prefixed byte string, so that ("ab", "c") and ("a", "bc") differ.
    pub fn field(&mut self, data: &[u8]) -> &mut Self {
        self.u64(data.len() as u64).bytes(data)
    }
    pub fn str(&mut self, s: &str) -> &mut Self {
        self.field(s.as_bytes())
    }
    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.bytes(&v.to_le_bytes())
    }
    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.bytes(&v.to_le_bytes())
    }
    /// By bit pattern (so `-0.0` and `0.0` differ, which only costs a cache miss).
    pub fn f32(&mut self, v: f32) -> &mut Self {
        self.u32(v.to_bits())
    }
    pub fn f32s(&mut self, v: &[f32]) -> &mut Self {
        self.u64(v.len() as u64);
        for &x in v {
            self.f32(x);
        }
        self
    }
    pub fn finish(&self) -> u64 {
        self.0
    }
}

/// The sub-pixel offsets (pixels, x right, y down, each in (-0.5, 0.5)) of the `spp`
/// samples of a reference pixel; see the module doc. `spp` must be 1..=[`MAX_SPP`].
pub fn sample_offsets(spp: u32) -> Result<Vec<[f32; 2]>, Error> {
    if !(1..=MAX_SPP).contains(&spp) {
        return Err(Error::parameter(
            "spp",
            format!("must be between 1 and {MAX_SPP}, got {spp}"),
        ));
    }
    let n = spp as usize;
    let k = (1..=32usize).find(|k| k * k >= n).expect("spp <= 1024");
    let mut used = vec![false; k * k];
    let mut cells = Vec::with_capacity(n);
    // The plastic number g solves g^3 = g + 1.
    let g = 1.324_717_957_244_746_f64;
    let (a1, a2) = (1.0 / g, 1.0 / (g * g));
    let mut i = 0u64;
    while cells.len() < n && i < 1 << 22 {
        let x = (0.5 + a1 * i as f64).fract();
        let y = (0.5 + a2 * i as f64).fract();
        let c = ((y * k as f64) as usize).min(k - 1) * k + ((x * k as f64) as usize).min(k - 1);
        if !used[c] {
            used[c] = true;
            cells.push(c);
        }
        i += 1;
    }
    for (c, u) in used.iter_mut().enumerate() {
        if cells.len() == n {
            break;
        }
        if !*u {
            *u = true;
            cells.push(c);
        }
    }
    let centre = |i: usize| ((i as f64 + 0.5) / k as f64 - 0.5) as f32;
    Ok(cells
        .iter()
        .map(|&c| [centre(c % k), centre(c / k)])
        .collect())
}

/// Where references are cached.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum CacheDir {
    /// `$QUADRASTER_CACHE_DIR`, else `$CARGO_TARGET_DIR/quadraster-cache`, else
    /// `target/quadraster-cache` (relative to the working directory).
    #[default]
    Default,
    /// This directory (created if needed).
    Dir(PathBuf),
    /// No cache: always render, never write.
    Off,
}

impl CacheDir {
    /// The directory, or `None` when caching is off.
    pub fn path(&self) -> Option<PathBuf> {
        match self {
            CacheDir::Off => None,
            CacheDir::Dir(p) => Some(p.clone()),
            CacheDir::Default => Some(if let Some(d) = std::env::var_os("QUADRASTER_CACHE_DIR") {
                PathBuf::from(d)
            } else if let Some(t) = std::env::var_os("CARGO_TARGET_DIR") {
                PathBuf::from(t).join("quadraster-cache")
            } else {
                PathBuf::from("target").join("quadraster-cache")
            }),
        }
    }
}

/// Progress of a reference: the pass (sample) being rendered and its tiles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReferenceProgress {
    /// Passes finished before this one.
    pub pass: usize,
    /// Passes in all (= spp).
    pub passes: usize,
    /// Tiles of this pass done (over all draws), and in all.
    pub tiles_done: usize,
    pub tiles_total: usize,
}

/// How to make a reference.
#[derive(Clone)]
pub struct ReferenceOptions<'a> {
    /// Samples per pixel, 1..=[`MAX_SPP`].
    pub spp: u32,
    /// The options of every pass, as the caller configured them. The view must be
    /// [`View::Color`]. `jitter`, `footprint_scale` and `progress` are replaced per
    /// pass, and
    /// [`unfiltered_pass`] applies the reference's own overrides.
    pub render: RenderOptions<'a>,
    pub cache: CacheDir,
    /// How samples become pixels. Default [`PixelFilter::Box`].
    pub filter: PixelFilter,
    /// Called as each pass makes progress (not at all on a cache hit).
    pub progress: Option<&'a (dyn Fn(ReferenceProgress) + Sync)>,
}

impl Default for ReferenceOptions<'_> {
    fn default() -> Self {
        ReferenceOptions {
            spp: 256,
            render: RenderOptions::default(),
            cache: CacheDir::Default,
            filter: PixelFilter::Box,
            progress: None,
        }
    }
}

/// A reference image and where it came from.
#[derive(Clone, Debug)]
pub struct Reference {
    /// Linear radiance (RGBA, alpha averaged too).
    pub image: Image,
    pub spp: u32,
    /// The cache key ([`cache_key`]).
    pub key: u64,
    /// Whether it was read from the cache rather than rendered.
    pub from_cache: bool,
    /// The cache file (read or written), if caching is on.
    pub path: Option<PathBuf>,
}

/// The reference's overrides of the scene and of the caller's options.
///
/// **THE place to force the unfiltered BRDF.** Reference shading must use the plain
/// BRDF, whatever specular-AA method the caller (or the scene's materials) picked.
/// When the per-material specular-AA methods land, set the method to "none" here:
/// on every `scene.materials[i]` if the method lives in the material, and/or on
/// `opts` if it lives in [`RenderOptions`]. Everything downstream (every pass, and
/// the cache key, which is computed from what this returns) then follows.
pub fn unfiltered_pass<'a>(scene: &Scene, opts: &RenderOptions<'a>) -> (Scene, RenderOptions<'a>) {
    let mut scene = scene.clone();
    let mut opts = *opts;
    opts.frame.jitter = [0.0, 0.0];
    opts.frame.footprint_scale = 1.0;
    opts.frame.progress = None;
    // The reference shades every sample with the unfiltered BRDF: supersampling, not
    // NDF filtering, is what integrates the pixel footprint here.
    scene.set_specular_aa(quadraster::shading::specular_aa::SpecularAa::None);
    (scene, opts)
}

/// The cache key of the reference of `scene` with `opts` (see the module doc).
pub fn cache_key(scene: &Scene, opts: &ReferenceOptions) -> u64 {
    let (scene, render_opts) = unfiltered_pass(scene, &opts.render);
    key_of(&scene, &render_opts, opts.spp, opts.filter)
}

fn key_of(scene: &Scene, opts: &RenderOptions, spp: u32, filter: PixelFilter) -> u64 {
    let mut h = Fnv1a64::new();
    h.str(CACHE_FORMAT)
        .str(env!("CARGO_PKG_VERSION"))
        .str(SOURCE_HASH);
    h.str("pattern: centred strata, R2 selection; footprint: the stratum")
        .u32(spp);
    match filter {
        PixelFilter::Box => h.str("filter: box"),
        PixelFilter::Gaussian { sigma2 } => h.str("filter: gaussian 3x3").f32(sigma2),
    };
    hash_render_options(&mut h, opts);
    hash_files(&mut h, scene);
    hash_scene(&mut h, scene);
    h.finish()
}

/// Every field of the options that can change the radiance. Exhaustive on purpose.
fn hash_render_options(h: &mut Fnv1a64, opts: &RenderOptions) {
    let RenderOptions {
        view,
        frame:
            FrameOptions {
                threads: _,  // results do not depend on the thread count
                exposure: _, // PNG tone map only; the reference is linear
                cull,
                progress: _,
                jitter,
                footprint_scale,
            },
    } = *opts;
    h.str(&view.slug()).str(&format!("{cull:?}"));
    h.f32(jitter[0]).f32(jitter[1]).f32(footprint_scale);
}

fn hash_file(h: &mut Fnv1a64, path: &Path) {
    h.str(&path.to_string_lossy());
    match std::fs::read(path) {
        Ok(bytes) => h.str("bytes").field(&bytes),
        Err(_) => h.str("missing"),
    };
}

fn hash_files(h: &mut Fnv1a64, scene: &Scene) {
    // The same list the prepared scene keeps (`PreparedScene::files`).
    let files = quadraster::render::scene_files(scene);
    h.u64(files.len() as u64);
    for f in &files {
        hash_file(h, f);
    }
}

fn hash_vec3(h: &mut Fnv1a64, v: glam::Vec3) {
    h.f32s(&v.to_array());
}

fn hash_camera(h: &mut Fnv1a64, c: &Camera) {
    let Camera {
        eye,
        target,
        up,
        fov_y_degrees,
        near,
        far,
    } = *c;
    for v in [eye, target, up] {
        hash_vec3(h, v);
    }
    h.f32(fov_y_degrees).f32(near).f32(far);
}

fn hash_mesh(h: &mut Fnv1a64, m: &Mesh) {
    let Mesh {
        positions,
        normals,
        uvs,
        tangents,
        indices,
    } = m;
    let flat3 = |v: &[glam::Vec3]| v.iter().flat_map(|p| p.to_array()).collect::<Vec<_>>();
    h.f32s(&flat3(positions)).f32s(&flat3(normals));
    h.f32s(&uvs.iter().flat_map(|p| p.to_array()).collect::<Vec<_>>());
    h.f32s(
        &tangents
            .iter()
            .flat_map(|p| p.to_array())
            .collect::<Vec<_>>(),
    );
    h.u64(indices.len() as u64);
    for &i in indices {
        h.u32(i);
    }
}

fn hash_material(h: &mut Fnv1a64, m: &Material) {
    let Material {
        name,
        base_color,
        base_color_texture,
        texture_filter,
        max_anisotropy,
        uv_scale,
        roughness,
        metallic,
        specular,
        anisotropic_roughness,
        ndf,
        specular_aa,
        glints,
        normal_map,
        normal_map_strength,
        normal_map_filtering,
        shader,
    } = m;
    // Only materials with a shader file add to the hash (its bytes are in the files).
    if let Some(s) = shader {
        h.str("shader").str(&format!("{s:?}"));
    }
    // Only materials with a normal map hash it, so every other key stays as it was.
    if let Some(p) = normal_map {
        h.str("normal map")
            .str(&p.to_string_lossy())
            .str(normal_map_filtering.name());
        h.u32(normal_map_strength.to_bits());
    }
    h.str(name);
    hash_vec3(h, *base_color);
    match base_color_texture {
        Some(p) => h.str("texture").str(&p.to_string_lossy()),
        None => h.str("no texture"),
    };
    h.str(&format!("{texture_filter:?}")).u32(*max_anisotropy);
    h.f32s(&uv_scale.to_array())
        .f32(*roughness)
        .f32(*metallic)
        .f32(*specular);
    match anisotropic_roughness {
        Some(a) => h.str("anisotropic").f32s(&a.to_array()),
        None => h.str("isotropic"),
    };
    // Debug formatting prints every parameter of the method (floats in full).
    h.str(&format!("{ndf:?}")).str(&format!("{specular_aa:?}"));
    // Only glint materials add to the hash.
    if let Some(g) = glints {
        h.str(&format!("{g:?}"));
    }
}

fn hash_scene(h: &mut Fnv1a64, s: &Scene) {
    let Scene {
        source: _, // its bytes are hashed with the files; the path does not change pixels
        files: _,  // hashed by content in the key's file section
        width,
        height,
        background,
        ambient,
        camera,
        lights,
        shading,
        objects,
        materials,
    } = s;
    // Forward (every scene before deferred shading existed) adds nothing: its keys stand.
    if *shading != quadraster::deferred::Shading::Forward {
        h.str(&shading.slug());
    }
    h.u32(*width).u32(*height);
    hash_vec3(h, *background);
    hash_vec3(h, *ambient);
    hash_camera(h, camera);
    h.u64(lights.len() as u64);
    for l in lights {
        match *l {
            Light::Point {
                position,
                color,
                intensity,
            } => {
                h.str("point");
                hash_vec3(h, position);
                hash_vec3(h, color);
                h.f32(intensity);
            }
            Light::Directional {
                direction,
                color,
                intensity,
            } => {
                h.str("directional");
                hash_vec3(h, direction);
                hash_vec3(h, color);
                h.f32(intensity);
            }
        }
    }
    h.u64(materials.len() as u64);
    for m in materials {
        hash_material(h, m);
    }
    h.u64(objects.len() as u64);
    for o in objects {
        let Object {
            mesh,
            transform,
            material,
        } = o;
        hash_mesh(h, mesh);
        h.f32s(&transform.to_cols_array()).u64(*material as u64);
    }
}

/// The cache file of a key.
fn cache_file(dir: &Path, key: u64, scene: &Scene, spp: u32) -> PathBuf {
    dir.join(format!(
        "ref-{key:016x}-{}x{}-{spp}spp.exr",
        scene.width, scene.height
    ))
}

fn load_cached(path: &Path, width: u32, height: u32) -> Option<Image> {
    let img = image::open(path).ok()?.into_rgba32f();
    if img.width() != width || img.height() != height {
        return None;
    }
    let pixels = img
        .as_raw()
        .chunks_exact(4)
        .map(|c| [c[0], c[1], c[2], c[3]])
        .collect();
    Some(Image {
        width,
        height,
        pixels,
    })
}

/// Writes an RGBA float EXR through a temporary file unique to this process and call,
/// renamed into place.
fn store(path: &Path, img: &Image) -> Result<(), Error> {
    let write_err = |message: String| Error::Write {
        path: path.to_path_buf(),
        message,
    };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| write_err(e.to_string()))?;
    }
    let data: Vec<f32> = img.pixels.iter().flatten().copied().collect();
    let buf = image::Rgba32FImage::from_raw(img.width, img.height, data)
        .expect("pixel count matches the size");
    quadraster::atomic_write::write_with(path, |tmp| {
        buf.save_with_format(tmp, image::ImageFormat::OpenExr)
    })
    .map_err(write_err)
}

/// Renders the supersampled image without touching the cache (the overrides of
/// [`unfiltered_pass`] applied).
pub fn render_supersampled(scene: &Scene, opts: &ReferenceOptions) -> Result<Image, Error> {
    let (scene, base) = unfiltered_pass(scene, &opts.render);
    supersample(&scene, &base, opts)
}

fn supersample(
    scene: &Scene,
    base: &RenderOptions,
    opts: &ReferenceOptions,
) -> Result<Image, Error> {
    render_samples(scene, base, opts.spp, opts.filter, opts.progress)
}

/// `spp` jittered renders of `scene` as it is (no overrides: its materials' filters
/// are kept), each sample with the footprint of its stratum
/// ([`sample_footprint_scale`]), combined by `filter`: the reference's sampling, for
/// supersampled frames of any method. `base.jitter` and `base.footprint_scale` are
/// replaced per pass.
pub fn render_samples(
    scene: &Scene,
    base: &RenderOptions,
    spp: u32,
    filter: PixelFilter,
    progress: Option<&(dyn Fn(ReferenceProgress) + Sync)>,
) -> Result<Image, Error> {
    if base.view != View::Color {
        return Err(Error::parameter(
            "view",
            format!(
                "a reference averages radiance: use the colour view, not {}",
                base.view.slug()
            ),
        ));
    }
    filter.validate()?;
    let offsets = sample_offsets(spp)?;
    let footprint_scale = sample_footprint_scale(spp);
    let passes = offsets.len();
    let (w, h) = (scene.width as usize, scene.height as usize);
    let mut sum = vec![[0f64; 4]; w * h];
    let mut weight = vec![0f64; w * h];
    // One prepared renderer for every pass: textures decoded once, target reused.
    let mut renderer = Renderer::new(scene)?;
    let mut img = Image::new(1, 1, [0.0; 4]);
    for (pass, &jitter) in offsets.iter().enumerate() {
        let report = |tiles_done: usize, tiles_total: usize| {
            if let Some(p) = progress {
                p(ReferenceProgress {
                    pass,
                    passes,
                    tiles_done,
                    tiles_total,
                });
            }
        };
        let pass_opts = RenderOptions {
            frame: FrameOptions {
                jitter,
                footprint_scale,
                progress: Some(&report),
                ..base.frame
            },
            ..*base
        };
        renderer.render_into(&pass_opts, &mut img)?;
        match filter {
            PixelFilter::Box => {
                for (s, p) in sum.iter_mut().zip(&img.pixels) {
                    for c in 0..4 {
                        s[c] += p[c] as f64;
                    }
                }
            }
            PixelFilter::Gaussian { sigma2 } => {
                splat_gaussian(&mut sum, &mut weight, &img, jitter, sigma2 as f64)
            }
        }
    }
    let pixels = match filter {
        PixelFilter::Box => {
            let inv = 1.0 / passes as f64;
            sum.iter().map(|s| s.map(|v| (v * inv) as f32)).collect()
        }
        PixelFilter::Gaussian { .. } => sum
            .iter()
            .zip(&weight)
            .map(|(s, &wt)| s.map(|v| (v / wt) as f32))
            .collect(),
    };
    Ok(Image {
        width: scene.width,
        height: scene.height,
        pixels,
    })
}

/// Adds the samples of one pass (every pixel at its centre plus `offset`) to their
/// 3x3 neighbourhoods with Gaussian weights.
fn splat_gaussian(
    sum: &mut [[f64; 4]],
    weight: &mut [f64],
    img: &Image,
    offset: [f32; 2],
    sigma2: f64,
) {
    // Weight of the sample at pixel p for pixel p + d, a separable product: the sample
    // lies at (offset - d) from that pixel's centre.
    let g = |o: f32| [-1i64, 0, 1].map(|d| (-(o as f64 - d as f64).powi(2) / (2.0 * sigma2)).exp());
    let (gx, gy) = (g(offset[0]), g(offset[1]));
    let (w, h) = (img.width as i64, img.height as i64);
    for y in 0..h {
        for x in 0..w {
            let p = img.pixels[(y * w + x) as usize];
            for (j, wy) in gy.iter().enumerate() {
                let qy = y + j as i64 - 1;
                if !(0..h).contains(&qy) {
                    continue;
                }
                for (i, wx) in gx.iter().enumerate() {
                    let qx = x + i as i64 - 1;
                    if !(0..w).contains(&qx) {
                        continue;
                    }
                    let q = (qy * w + qx) as usize;
                    let wt = wx * wy;
                    for c in 0..4 {
                        sum[q][c] += wt * p[c] as f64;
                    }
                    weight[q] += wt;
                }
            }
        }
    }
}

/// The reference of `scene`: from the cache when its key is there, else rendered
/// ([`render_supersampled`]) and stored.
pub fn reference(scene: &Scene, opts: &ReferenceOptions) -> Result<Reference, Error> {
    let (scene, base) = unfiltered_pass(scene, &opts.render);
    opts.filter.validate()?;
    let key = key_of(&scene, &base, opts.spp, opts.filter);
    let path = opts
        .cache
        .path()
        .map(|d| cache_file(&d, key, &scene, opts.spp));
    if let Some(p) = &path {
        if let Some(image) = load_cached(p, scene.width, scene.height) {
            return Ok(Reference {
                image,
                spp: opts.spp,
                key,
                from_cache: true,
                path,
            });
        }
    }
    let image = supersample(&scene, &base, opts)?;
    if let Some(p) = &path {
        store(p, &image)?;
    }
    Ok(Reference {
        image,
        spp: opts.spp,
        key,
        from_cache: false,
        path,
    })
}

/// References of `scene` seen through each of `cameras` in turn (for flicker).
pub fn reference_sequence(
    scene: &Scene,
    cameras: &[Camera],
    opts: &ReferenceOptions,
) -> Result<Vec<Reference>, Error> {
    cameras
        .iter()
        .map(|c| {
            let mut s = scene.clone();
            s.camera = *c;
            reference(&s, opts)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_known_values() {
        // Published FNV-1a 64 test vectors.
        assert_eq!(Fnv1a64::new().finish(), 0xcbf2_9ce4_8422_2325);
        assert_eq!(Fnv1a64::new().bytes(b"a").finish(), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(
            Fnv1a64::new().bytes(b"foobar").finish(),
            0x8594_4171_f739_67e8
        );
    }

    #[test]
    fn offsets_are_stratified_and_distinct() {
        for spp in [1, 2, 3, 4, 5, 10, 16, 17, 100, 255, 256, 1000, 1024] {
            let o = sample_offsets(spp).unwrap();
            assert_eq!(o.len(), spp as usize);
            let k = (spp as f32).sqrt().ceil() as usize;
            let mut cells: Vec<_> = o
                .iter()
                .map(|p| {
                    assert!((-0.5..0.5).contains(&p[0]) && (-0.5..0.5).contains(&p[1]));
                    (
                        ((p[0] + 0.5) * k as f32) as usize,
                        ((p[1] + 0.5) * k as f32) as usize,
                    )
                })
                .collect();
            cells.sort();
            cells.dedup();
            assert_eq!(cells.len(), spp as usize, "spp {spp}: one sample a stratum");
        }
        assert_eq!(sample_offsets(1).unwrap(), vec![[0.0, 0.0]]);
        // A full grid is centred.
        let mean = sample_offsets(256)
            .unwrap()
            .iter()
            .fold([0f64; 2], |a, p| [a[0] + p[0] as f64, a[1] + p[1] as f64]);
        assert!(mean[0].abs() < 1e-4 && mean[1].abs() < 1e-4);
        assert!(sample_offsets(0).is_err() && sample_offsets(1025).is_err());
    }
}
