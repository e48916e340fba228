//! Specular antialiasing studies: speed against accuracy, and temporal stability.
//!
//! Library only: nothing here prints; every function returns its data (and a
//! [`Chart`]) for the CLI (`quadraster chart`, `quadraster stability`) or a test to show.
//!
//! ## What is compared
//! * **filtered 1 spp**: every NDF filter of [`StudyOptions::methods`], one sample a
//!   pixel at the pixel centre.
//! * **unfiltered N spp**: the plain BRDF ([`SpecularAa::None`]) supersampled with
//!   [`reference::render_supersampled`] at each of [`StudyOptions::unfiltered_spp`]
//!   (1, 4, 16, 64 by default). Its 1 spp point is the baseline `none`.
//! * **filtered + 4 spp**: every filter combined with [`StudyOptions::filtered_spp`]
//!   (4) samples a pixel, with the reference's own sample pattern
//!   ([`reference::sample_offsets`]), per-sample footprint (each sample's filter
//!   widens for its `1/k` stratum, [`reference::render_samples`]) and box filter,
//!   shading each sample filtered.
//!
//! ## What is measured
//! * **Time per frame**: the wall time of producing one frame of the colour view: for
//!   1 spp one full [`quadraster::render::render`] call (scene setup, vertex stage, binning, raster, shading,
//!   resolve); for N spp the N jittered [`quadraster::render::render`] calls and the averaging. Every
//!   configuration is rendered once untimed first (the warm-up, and the image that is
//!   measured), then timed in [`StudyOptions::frames_timed`] (K) rounds, each round
//!   timing every configuration once in turn, each round starting one configuration
//!   later (so a slow spell of a shared machine is spread over all of them, and no
//!   configuration always follows the same one); the median of its K times is
//!   reported. Metric
//!   computation is not timed.
//! * **Error** against a reference of [`StudyOptions::reference_spp`] (1024) samples a
//!   pixel, unfiltered BRDF, [`StudyOptions::reference_filter`] (box by default)
//!   ([`reference::reference`], disk-cached): RMSE and
//!   mean relative error in linear radiance, FLIP after the tone map (at
//!   [`StudyOptions::exposure`]), and the energy ratios below.
//! * **Energy ratio**: total luminance over the reference's ([`metrics::energy_ratio`]).
//!   Diffuse and ambient light are the same for every method, so this moves only with
//!   the specular part, diluted by the rest of the image.
//! * **Highlight energy ratio**: the same on the *specular-only* scene
//!   ([`specular_only`]: dielectric base colours, ambient and background set to black),
//!   rendered with the same method and sample count, against a specular-only reference
//!   of `min(reference_spp, 64)` samples (a total over the image converges much faster
//!   than its pixels do). 1 = the filter kept the highlights' energy.
//! * **Flicker** ([`stability`]): [`metrics::flicker`] of the 1 spp frames along a
//!   camera path against the reference sequence of
//!   [`StudyOptions::reference_spp_sequence`] (64) samples, and the mean RMSE over the
//!   frames; both again on the tone-mapped frames ([`metrics::tone_mapped`], what the
//!   PNGs show, where a bright highlight counts no more than white), with the
//!   tone-mapped error's temporal standard deviation ([`metrics::error_temporal_std`]).
//!
//! Every image is also checked for NaN and infinite values ([`non_finite`]); the
//! counts are in the rows.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use glam::Vec3;

use super::camera_path::CameraPath;
use super::chart::{Chart, ChartPoint};
use super::metrics;
use super::reference::{self, CacheDir, PixelFilter, ReferenceOptions, MAX_SPP};
use quadraster::render::FrameOptions;
use quadraster::render::RenderOptions;
use quadraster::scene::Scene;
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::target::Image;
use quadraster::Error;

/// Samples a pixel of the specular-only reference (at most; never more than
/// [`StudyOptions::reference_spp`]).
pub const HIGHLIGHT_REFERENCE_SPP: u32 = 64;

/// A specular antialiasing method under a name for tables and charts.
#[derive(Clone, Debug, PartialEq)]
pub struct Method {
    /// e.g. `"kaplanyan16 c=0.3"`.
    pub label: String,
    pub aa: SpecularAa,
}

impl Method {
    pub fn new(label: impl Into<String>, aa: SpecularAa) -> Method {
        Method {
            label: label.into(),
            aa,
        }
    }
}

/// The filters compared by default (the unfiltered `none` is always added by the
/// studies): Kaplanyan 2016 with Falcor's clamp 0.7 and with 0.3 (the later papers'
/// `kappa = 0.18`), Tokuyoshi 2019, Tokuyoshi 2021 full and axis-aligned, and the
/// normal-variance filter with the author's factor 1 and the ports' factor 2.
pub fn default_methods() -> Vec<Method> {
    use quadraster::shading::specular_aa::{NORMAL_VARIANCE_SIGMA2, TOKUYOSHI21_SIGMA2};
    debug_assert_eq!(NORMAL_VARIANCE_SIGMA2, TOKUYOSHI21_SIGMA2);
    vec![
        Method::new("kaplanyan16 c=0.7", SpecularAa::KAPLANYAN16),
        Method::new("kaplanyan16 c=0.3", SpecularAa::Kaplanyan16 { clamp: 0.3 }),
        Method::new("tokuyoshi19", SpecularAa::Tokuyoshi19),
        Method::new(
            "tokuyoshi21",
            SpecularAa::Tokuyoshi21 {
                axis_aligned: false,
            },
        ),
        Method::new(
            "tokuyoshi21-axis-aligned",
            SpecularAa::Tokuyoshi21 { axis_aligned: true },
        ),
        Method::new("normal-variance", SpecularAa::NORMAL_VARIANCE),
        Method::new(
            "normal-variance x2",
            SpecularAa::NormalVariance {
                sigma2: NORMAL_VARIANCE_SIGMA2,
                factor: 2.0,
            },
        ),
    ]
}

/// How to run a study.
#[derive(Clone)]
pub struct StudyOptions<'a> {
    /// Samples a pixel of the speed-accuracy reference, 1..=1024. Default 1024.
    pub reference_spp: u32,
    /// Samples a pixel of each frame of the stability reference sequence, 1..=1024.
    /// Default 64.
    pub reference_spp_sequence: u32,
    /// Timed frames K per configuration (after one warm-up), at least 1. Default 5.
    pub frames_timed: usize,
    /// The unfiltered sample counts. Default `[1, 4, 16, 64]`; each 1..=1024.
    pub unfiltered_spp: Vec<u32>,
    /// The sample count the filters are combined with; 0 leaves that group out.
    /// Default 4.
    pub filtered_spp: u32,
    /// The filters (not `none`, which every study adds). Default [`default_methods`].
    pub methods: Vec<Method>,
    /// Worker threads (`None`: one per core).
    pub threads: Option<usize>,
    /// Exposure of the tone map FLIP sees. Default 1.
    pub exposure: f32,
    /// Where references are cached.
    pub cache: CacheDir,
    /// The references' pixel filter. Default [`PixelFilter::Box`] (the methods'
    /// frames are always box-filtered).
    pub reference_filter: PixelFilter,
    /// Called with (passes done, passes in all) as the study goes; a pass is one
    /// full render (a reference's sample, a timed frame, a frame of a path). A cached
    /// reference skips its passes at once.
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
}

impl Default for StudyOptions<'_> {
    fn default() -> Self {
        StudyOptions {
            reference_spp: MAX_SPP,
            reference_spp_sequence: 64,
            frames_timed: 5,
            unfiltered_spp: vec![1, 4, 16, 64],
            filtered_spp: 4,
            methods: default_methods(),
            threads: None,
            exposure: 1.0,
            cache: CacheDir::Default,
            reference_filter: PixelFilter::Box,
            progress: None,
        }
    }
}

fn check_spp(name: &str, spp: u32) -> Result<(), Error> {
    if (1..=MAX_SPP).contains(&spp) {
        Ok(())
    } else {
        Err(Error::parameter(
            name,
            format!("must be between 1 and {MAX_SPP}, got {spp}"),
        ))
    }
}

impl StudyOptions<'_> {
    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), Error> {
        check_spp("reference_spp", self.reference_spp)?;
        check_spp("reference_spp_sequence", self.reference_spp_sequence)?;
        if self.frames_timed == 0 {
            return Err(Error::parameter("frames_timed", "must be at least 1"));
        }
        for &s in &self.unfiltered_spp {
            check_spp("unfiltered_spp", s)?;
        }
        if self.filtered_spp != 0 {
            check_spp("filtered_spp", self.filtered_spp)?;
        }
        self.reference_filter.validate()?;
        if self.threads == Some(0) {
            return Err(Error::parameter("threads", "must be at least 1"));
        }
        if !(self.exposure.is_finite() && self.exposure > 0.0) {
            return Err(Error::parameter(
                "exposure",
                format!("must be a positive number, got {}", self.exposure),
            ));
        }
        Ok(())
    }

    fn render_options(&self) -> RenderOptions<'static> {
        RenderOptions {
            frame: FrameOptions {
                threads: self.threads,
                exposure: self.exposure,
                ..Default::default()
            },
            ..RenderOptions::default()
        }
    }

    fn reference_options(&self, spp: u32) -> ReferenceOptions<'static> {
        ReferenceOptions {
            spp,
            render: self.render_options(),
            cache: self.cache.clone(),
            filter: self.reference_filter,
            progress: None,
        }
    }
}

/// Counts passes and reports them.
struct Progress<'a> {
    done: AtomicUsize,
    total: usize,
    report: Option<&'a (dyn Fn(usize, usize) + Sync)>,
}

impl Progress<'_> {
    fn add(&self, n: usize) {
        let done = self.done.fetch_add(n, Ordering::Relaxed) + n;
        if let Some(r) = self.report {
            r(done.min(self.total), self.total);
        }
    }
}

/// The number of NaN or infinite values (RGB channels) in an image.
pub fn non_finite(img: &Image) -> usize {
    img.pixels
        .iter()
        .map(|p| p[..3].iter().filter(|v| !v.is_finite()).count())
        .sum()
}

/// The scene with only its specular reflection left: dielectric materials
/// (`metallic == 0`) lose their base colour and texture (no diffuse, no ambient), metals
/// (`metallic == 1`) keep theirs (it is their F0; they have no diffuse), ambient and
/// background become black. A material with `0 < metallic < 1` keeps its diffuse part
/// (its F0 needs the base colour); none of the study scenes has one.
pub fn specular_only(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    s.background = Vec3::ZERO;
    s.ambient = Vec3::ZERO;
    for m in &mut s.materials {
        if m.metallic == 0.0 {
            m.base_color = Vec3::ZERO;
            m.base_color_texture = None;
        }
    }
    s
}

/// One frame of `scene` with every material's method set to `aa`, `spp` samples a
/// pixel (the reference's pattern, per-sample footprint and box filter; 1 = the pixel
/// centre). Unfiltered frames come from [`reference::render_supersampled`], filtered
/// ones from [`reference::render_samples`] with the filter kept.
pub fn render_frame(
    scene: &Scene,
    aa: SpecularAa,
    spp: u32,
    opts: &RenderOptions,
) -> Result<Image, Error> {
    let mut scene = scene.clone();
    scene.set_specular_aa(aa);
    if aa.is_none() {
        return reference::render_supersampled(
            &scene,
            &ReferenceOptions {
                spp,
                render: *opts,
                cache: CacheDir::Off,
                filter: PixelFilter::Box,
                progress: None,
            },
        );
    }
    reference::render_samples(&scene, opts, spp, PixelFilter::Box, None)
}

/// Which group of the chart a configuration is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    /// A filter at 1 spp.
    Filtered,
    /// The plain BRDF at N spp.
    Unfiltered,
    /// A filter at [`StudyOptions::filtered_spp`] spp.
    FilteredSupersampled,
}

impl Group {
    /// The chart's group name.
    pub fn name(&self, filtered_spp: u32) -> String {
        match self {
            Group::Filtered => "filtered 1 spp".into(),
            Group::Unfiltered => "unfiltered N spp".into(),
            Group::FilteredSupersampled => format!("filtered + {filtered_spp} spp"),
        }
    }
}

/// One configuration of the speed-accuracy study.
#[derive(Clone, Debug, PartialEq)]
pub struct SpeedAccuracyRow {
    /// `"none"` or the filter's label.
    pub method: String,
    pub aa: SpecularAa,
    pub group: Group,
    pub spp: u32,
    /// Median time per frame over the K timed frames, milliseconds.
    pub time_ms: f64,
    /// Every timed frame, milliseconds, in order.
    pub times_ms: Vec<f64>,
    pub rmse: f64,
    pub mean_relative_error: f64,
    pub flip: f64,
    /// Total luminance over the reference's.
    pub energy_ratio: f64,
    /// Specular-only luminance over the specular-only reference's.
    pub highlight_energy_ratio: f64,
    /// NaN or infinite channel values in the frame (and its specular-only frame).
    pub non_finite: usize,
}

/// The result of [`speed_accuracy`].
#[derive(Clone, Debug)]
pub struct SpeedAccuracy {
    /// In order: the unfiltered sample counts, the filters at 1 spp, the filters with
    /// [`StudyOptions::filtered_spp`].
    pub rows: Vec<SpeedAccuracyRow>,
    /// Time (x, log) against RMSE (y, log), one point a row.
    pub chart: Chart,
    pub reference_spp: u32,
    /// Whether the reference came from the cache.
    pub reference_from_cache: bool,
    pub width: u32,
    pub height: u32,
    /// Logical cores the machine reports.
    pub cores: usize,
    /// The 1-minute load average before and after the timed rounds, where readable.
    pub load_average: (Option<f64>, Option<f64>),
}

impl SpeedAccuracy {
    /// The row of the unfiltered BRDF at 1 spp, if it was measured.
    pub fn baseline(&self) -> Option<&SpeedAccuracyRow> {
        self.rows
            .iter()
            .find(|r| r.group == Group::Unfiltered && r.spp == 1)
    }

    /// A row's time over the baseline's (NaN without a baseline).
    pub fn cost_ratio(&self, row: &SpeedAccuracyRow) -> f64 {
        self.baseline()
            .map_or(f64::NAN, |b| row.time_ms / b.time_ms)
    }
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// The 1-minute load average (Linux `/proc/loadavg`), `None` where it cannot be read:
/// a machine shared with other work times everything slower and noisier.
pub fn load_average() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// The logical core count (1 when unknown).
pub fn core_count() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// A short name of the scene for titles: the file stem of its source.
pub fn scene_name(scene: &Scene) -> String {
    scene
        .source
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".into())
}

/// Each method at 1 spp, the unfiltered BRDF at N spp, each filter with 4 spp: time
/// per frame and error against the reference (see the module doc).
pub fn speed_accuracy(scene: &Scene, opts: &StudyOptions) -> Result<SpeedAccuracy, Error> {
    opts.validate()?;
    quadraster::target::Target::check_size(scene.width, scene.height)?;
    let mut configs: Vec<(String, SpecularAa, Group, u32)> = opts
        .unfiltered_spp
        .iter()
        .map(|&s| ("none".to_string(), SpecularAa::None, Group::Unfiltered, s))
        .collect();
    for m in &opts.methods {
        configs.push((m.label.clone(), m.aa, Group::Filtered, 1));
    }
    if opts.filtered_spp > 0 {
        for m in &opts.methods {
            configs.push((
                m.label.clone(),
                m.aa,
                Group::FilteredSupersampled,
                opts.filtered_spp,
            ));
        }
    }
    let highlight_spp = opts.reference_spp.min(HIGHLIGHT_REFERENCE_SPP);
    let k = opts.frames_timed;
    let total = opts.reference_spp as usize
        + highlight_spp as usize
        + configs
            .iter()
            .map(|c| (k + 2) * c.3 as usize)
            .sum::<usize>();
    let progress = Progress {
        done: AtomicUsize::new(0),
        total,
        report: opts.progress,
    };
    let reference = reference::reference(scene, &opts.reference_options(opts.reference_spp))?;
    progress.add(opts.reference_spp as usize);
    let spec_scene = specular_only(scene);
    let spec_reference = reference::reference(&spec_scene, &opts.reference_options(highlight_spp))?;
    progress.add(highlight_spp as usize);
    let spec_reference_energy = metrics::energy(&spec_reference.image).luminance;

    let render_opts = opts.render_options();
    // Every configuration's frame once, untimed: the warm-up, and the image measured
    // (each frame of a configuration is the same, bit for bit).
    let mut rows = Vec::with_capacity(configs.len());
    for (method, aa, group, spp) in configs {
        let img = render_frame(scene, aa, spp, &render_opts)?;
        progress.add(spp as usize);
        let spec = render_frame(&spec_scene, aa, spp, &render_opts)?;
        progress.add(spp as usize);
        let c = metrics::compare(&img, &reference.image, opts.exposure)?;
        rows.push(SpeedAccuracyRow {
            method,
            aa,
            group,
            spp,
            time_ms: f64::NAN,
            times_ms: Vec::with_capacity(k),
            rmse: c.rmse,
            mean_relative_error: c.mean_relative_error,
            flip: c.flip,
            energy_ratio: c.energy_ratio,
            highlight_energy_ratio: metrics::energy(&spec).luminance / spec_reference_energy,
            non_finite: non_finite(&img) + non_finite(&spec),
        });
    }
    let load_before = load_average();
    // Then K rounds, each timing every configuration once, so that a slow spell of
    // the machine is shared among the configurations rather than landing on one.
    let n = rows.len();
    for round in 0..k {
        // Each round starts at another configuration, so that none of them always
        // follows the same one (what ran just before moves a short frame's time).
        for j in 0..n {
            let r = &mut rows[(round + j) % n];
            let start = Instant::now();
            let frame = render_frame(scene, r.aa, r.spp, &render_opts)?;
            r.times_ms.push(start.elapsed().as_secs_f64() * 1e3);
            std::hint::black_box(&frame);
            progress.add(r.spp as usize);
        }
    }
    for r in &mut rows {
        r.time_ms = median(&r.times_ms);
    }
    let load_after = load_average();

    let name = scene_name(scene);
    let mut chart = Chart::new(format!(
        "{name} ({}x{}): specular antialiasing, speed against accuracy",
        scene.width, scene.height
    ));
    chart.log_x = true;
    chart.log_y = true;
    chart.x_label = format!("time per frame (ms, median of {k})");
    chart.y_label = format!(
        "RMSE vs {} spp unfiltered (linear radiance)",
        opts.reference_spp
    );
    let threads = opts
        .threads
        .map_or_else(|| "one per core".to_string(), |t| t.to_string());
    let load = match (load_before, load_after) {
        (Some(a), Some(b)) => format!(", load average {a:.1} to {b:.1} while timing"),
        _ => String::new(),
    };
    chart.footnote = format!(
        "{} logical cores ({} {}{load}), threads: {threads}. Reference: {} spp, plain BRDF, {} filter. \
         {}x{}. Time: median of {k} interleaved rounds after one warm-up; a frame is one full \
         render() of the colour view per sample, plus the averaging.",
        core_count(),
        std::env::consts::OS,
        std::env::consts::ARCH,
        opts.reference_spp,
        opts.reference_filter.name(),
        scene.width,
        scene.height,
    );
    for r in &rows {
        let label = match r.group {
            Group::Filtered => r.method.clone(),
            Group::Unfiltered => format!("{} spp", r.spp),
            Group::FilteredSupersampled => format!("{} + {}", r.method, r.spp),
        };
        chart.points.push(ChartPoint::new(
            label,
            r.group.name(opts.filtered_spp),
            r.time_ms,
            r.rmse,
        ));
    }
    Ok(SpeedAccuracy {
        rows,
        chart,
        reference_spp: opts.reference_spp,
        reference_from_cache: reference.from_cache,
        width: scene.width,
        height: scene.height,
        cores: core_count(),
        load_average: (load_before, load_after),
    })
}

/// One method of the stability study.
#[derive(Clone, Debug, PartialEq)]
pub struct StabilityRow {
    /// `"none"` or the filter's label.
    pub method: String,
    pub aa: SpecularAa,
    /// Samples a pixel of its frames (1 for every method; the unfiltered
    /// [`StudyOptions::filtered_spp`] row is there for comparison).
    pub spp: u32,
    /// [`metrics::flicker`] against the reference sequence.
    pub flicker: f64,
    /// Mean over the frames of the RMSE against that frame's reference.
    pub mean_rmse: f64,
    /// [`metrics::flicker`] of the tone-mapped frames ([`metrics::tone_mapped`] at
    /// [`StudyOptions::exposure`], what the PNGs show) against the tone-mapped
    /// references.
    pub display_flicker: f64,
    /// Mean over the frames of the tone-mapped RMSE.
    pub display_mean_rmse: f64,
    /// [`metrics::error_temporal_std`] of the tone-mapped frames.
    pub display_error_std: f64,
    /// NaN or infinite channel values over all frames.
    pub non_finite: usize,
}

/// The result of [`stability`].
#[derive(Clone, Debug)]
pub struct Stability {
    /// `none` at 1 spp, each filter at 1 spp, then `none` at
    /// [`StudyOptions::filtered_spp`] (if not 0) for comparison.
    pub rows: Vec<StabilityRow>,
    pub frames: u32,
    pub reference_spp: u32,
    /// The reference sequence's own mean frame-to-frame change
    /// ([`metrics::mean_temporal_difference`]): the motion a method should have.
    pub reference_motion: f64,
    /// The same of the tone-mapped references.
    pub display_reference_motion: f64,
    /// Tone-mapped flicker (x) against tone-mapped mean RMSE (y), one point a row,
    /// the Pareto front the steadiest and most accurate.
    pub chart: Chart,
}

impl Stability {
    /// The row of `none` at 1 spp.
    pub fn baseline(&self) -> Option<&StabilityRow> {
        self.rows.iter().find(|r| r.aa.is_none() && r.spp == 1)
    }

    /// The row of a method by label.
    pub fn row(&self, method: &str) -> Option<&StabilityRow> {
        self.rows.iter().find(|r| r.method == method && r.spp == 1)
    }
}

/// Flicker and mean RMSE of every method along `path` (frames `0..frames`, at least 2),
/// against the reference sequence of [`StudyOptions::reference_spp_sequence`].
pub fn stability(
    scene: &Scene,
    path: CameraPath,
    frames: u32,
    opts: &StudyOptions,
) -> Result<Stability, Error> {
    opts.validate()?;
    quadraster::target::Target::check_size(scene.width, scene.height)?;
    if frames < 2 {
        return Err(Error::parameter(
            "frames",
            format!("needs at least 2 frames, got {frames}"),
        ));
    }
    let cameras = path.frames(frames);
    let mut configs: Vec<(String, SpecularAa, u32)> = vec![("none".into(), SpecularAa::None, 1)];
    configs.extend(opts.methods.iter().map(|m| (m.label.clone(), m.aa, 1)));
    if opts.filtered_spp > 0 {
        configs.push(("none".into(), SpecularAa::None, opts.filtered_spp));
    }
    let ref_spp = opts.reference_spp_sequence;
    let total =
        frames as usize * (ref_spp as usize + configs.iter().map(|c| c.2 as usize).sum::<usize>());
    let progress = Progress {
        done: AtomicUsize::new(0),
        total,
        report: opts.progress,
    };
    let ref_opts = opts.reference_options(ref_spp);
    let mut references = Vec::with_capacity(cameras.len());
    for c in &cameras {
        let mut s = scene.clone();
        s.camera = *c;
        // The truth does not depend on how a frame is shaded: a deferred scene's rows
        // are measured against the forward reference (the same cached frames).
        s.shading = quadraster::deferred::Shading::Forward;
        references.push(reference::reference(&s, &ref_opts)?.image);
        progress.add(ref_spp as usize);
    }
    let render_opts = opts.render_options();
    let display = |img: &Image| metrics::tone_mapped(img, opts.exposure);
    let display_refs: Vec<Image> = references.iter().map(display).collect();
    let mut rows = Vec::with_capacity(configs.len());
    for (method, aa, spp) in configs {
        let mut seq = Vec::with_capacity(cameras.len());
        let mut display_seq = Vec::with_capacity(cameras.len());
        let (mut rmse_sum, mut display_rmse_sum) = (0.0, 0.0);
        let mut bad = 0;
        for ((c, r), dr) in cameras.iter().zip(&references).zip(&display_refs) {
            let mut s = scene.clone();
            s.camera = *c;
            let img = render_frame(&s, aa, spp, &render_opts)?;
            progress.add(spp as usize);
            rmse_sum += metrics::rmse(&img, r)?;
            let d = display(&img);
            display_rmse_sum += metrics::rmse(&d, dr)?;
            bad += non_finite(&img);
            seq.push(img);
            display_seq.push(d);
        }
        let n = cameras.len() as f64;
        rows.push(StabilityRow {
            method,
            aa,
            spp,
            flicker: metrics::flicker(&seq, &references)?,
            mean_rmse: rmse_sum / n,
            display_flicker: metrics::flicker(&display_seq, &display_refs)?,
            display_mean_rmse: display_rmse_sum / n,
            display_error_std: metrics::error_temporal_std(&display_seq, &display_refs)?,
            non_finite: bad,
        });
    }
    let mut chart = Chart::new(format!(
        "{}: stability over {frames} frames",
        scene_name(scene)
    ));
    chart.x_label = "flicker, tone-mapped (mean |dI - dR|, display units)".into();
    chart.y_label = "mean RMSE, tone-mapped (display units)".into();
    chart.footnote = format!(
        "{}x{}, reference {ref_spp} spp a frame ({} filter), exposure {}",
        scene.width,
        scene.height,
        opts.reference_filter.name(),
        opts.exposure
    );
    chart.points = rows
        .iter()
        .map(|r| {
            ChartPoint::new(
                format!("{} {} spp", r.method, r.spp),
                if r.aa.is_none() {
                    "unfiltered"
                } else {
                    "filtered"
                },
                r.display_flicker,
                r.display_mean_rmse,
            )
        })
        .collect();
    Ok(Stability {
        rows,
        frames,
        reference_spp: ref_spp,
        reference_motion: metrics::mean_temporal_difference(&references)?,
        display_reference_motion: metrics::mean_temporal_difference(&display_refs)?,
        chart,
    })
}

/// The stability rows as CSV: `method,spp,flicker,mean_rmse,display_flicker,
/// display_mean_rmse,display_error_std,non_finite` (display: tone-mapped).
pub fn stability_csv(s: &Stability) -> String {
    let mut out = String::from(
        "method,spp,flicker,mean_rmse,display_flicker,display_mean_rmse,display_error_std,non_finite\n",
    );
    for r in &s.rows {
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{}\n",
            r.method,
            r.spp,
            r.flicker,
            r.mean_rmse,
            r.display_flicker,
            r.display_mean_rmse,
            r.display_error_std,
            r.non_finite
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
    }

    #[test]
    fn options_are_checked() {
        let ok = StudyOptions::default();
        assert!(ok.validate().is_ok());
        for bad in [
            StudyOptions {
                reference_spp: 0,
                ..StudyOptions::default()
            },
            StudyOptions {
                reference_spp: 1025,
                ..StudyOptions::default()
            },
            StudyOptions {
                frames_timed: 0,
                ..StudyOptions::default()
            },
            StudyOptions {
                exposure: f32::NAN,
                ..StudyOptions::default()
            },
        ] {
            assert!(bad.validate().is_err());
        }
    }
}
