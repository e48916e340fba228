//! The `quadraster` command: argument parsing, progress bars and printing, and nothing
//! the library lacks.

mod serve;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use glam::Vec3;
use quadraster::error::parameter;
use quadraster::raster::CullMode;
use quadraster::render::RenderOptions;
use quadraster::scene::{self, Scene};
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::views::{Quantity, View};
use quadraster::Error;

#[derive(Parser)]
#[command(
    name = "quadraster",
    version,
    about = "A CPU tile rasterizer that shades 2x2 quads with real ddx/ddy, as GPUs do"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file (.toml) or a bare mesh (.obj) to PNG or EXR.
    Render {
        #[command(flatten)]
        scene: SceneArgs,
        /// Output image; .png (8-bit sRGB, tone mapped) or .exr (linear float, raw data).
        #[arg(short, long, value_name = "FILE")]
        output: PathBuf,
        /// What to show: color, depth, normal, uv, coverage, overdraw, helpers,
        /// quad-grid, ddx-fine, ddy-fine, ddx-coarse, ddy-coarse, fwidth.
        #[arg(long, default_value = "color")]
        view: String,
        /// Exposure applied before the PNG tone map.
        #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
        exposure: f32,
        /// Print draw statistics and stage times.
        #[arg(long)]
        stats: bool,
        /// Write only this region of the PNG, as X,Y,W,H (for close-ups of quads).
        #[arg(long, value_name = "X,Y,W,H")]
        crop: Option<String>,
        /// Enlarge the PNG this many times (nearest); from 4 up, pixel and quad borders
        /// are drawn so lanes can be counted.
        #[arg(long, default_value_t = 1, allow_hyphen_values = true)]
        zoom: u32,
        /// A reference render: N stratified sub-pixel samples a pixel (1..=1024), each
        /// shaded with the unfiltered BRDF, box-filtered; cached on disk by scene and
        /// parameters (colour view only).
        #[arg(long, value_name = "N", allow_hyphen_values = true)]
        spp: Option<i64>,
        /// Pixel filter of the --spp reference: box, gaussian (variance 1/(2 pi) pixel^2,
        /// what the tokuyoshi21 kernels assume) or gaussian:SIGMA2 (at most 0.25).
        #[arg(long, value_name = "FILTER", default_value = "box")]
        pixel_filter: String,
    },
    /// Print the quad holding a pixel: lanes, coverage, helpers, barycentrics,
    /// depth, varyings, and the fine and coarse derivatives of a quantity.
    Inspect {
        #[command(flatten)]
        scene: SceneArgs,
        /// The pixel, as X,Y.
        #[arg(long, value_name = "X,Y")]
        pixel: String,
    },
    /// Serve the quad inspector as a web page: the image, zoomable to single pixels,
    /// the debug views, and each pixel's quad as `inspect` reports it.
    Serve {
        #[command(flatten)]
        scene: SceneArgs,
        /// Port to listen on; 0 picks a free one (printed at start).
        #[arg(long, default_value_t = 8000)]
        port: u16,
        /// Address to listen on. The default is loopback only: other machines cannot
        /// connect.
        #[arg(long, default_value = "127.0.0.1")]
        host: std::net::IpAddr,
    },
    /// Speed against accuracy of the specular antialiasing methods: every filter at
    /// 1 spp, the plain BRDF at 1, 4, 16, 64 spp, every filter with 4 spp, against a
    /// supersampled reference. Writes DIR/<scene>-chart.{csv,svg,png} and prints a
    /// markdown table.
    Chart {
        #[command(flatten)]
        scene: SceneArgs,
        /// Output directory (created if needed).
        #[arg(long, value_name = "DIR", default_value = "target/study")]
        out: PathBuf,
        /// Samples a pixel of the reference, 1..=1024 (cached on disk).
        #[arg(
            long,
            value_name = "N",
            default_value_t = 1024,
            allow_hyphen_values = true
        )]
        reference_spp: i64,
        /// Timed frames per configuration (the median is reported), after one warm-up.
        #[arg(
            long,
            value_name = "K",
            default_value_t = 5,
            allow_hyphen_values = true
        )]
        frames_timed: i64,
        /// Exposure of the tone map FLIP sees.
        #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
        exposure: f32,
        /// Pixel filter of the reference: box, gaussian (variance 1/(2 pi) pixel^2,
        /// what the tokuyoshi21 kernels assume) or gaussian:SIGMA2 (at most 0.25).
        #[arg(long, value_name = "FILTER", default_value = "box")]
        pixel_filter: String,
    },
    /// Temporal stability of the specular antialiasing methods along a slow camera
    /// path: flicker and mean RMSE against a supersampled reference sequence. Prints a
    /// markdown table and writes DIR/<scene>-stability-<path>.csv.
    Stability {
        #[command(flatten)]
        scene: SceneArgs,
        /// The camera path: pan (a quarter pixel a frame) or orbit.
        #[arg(long, default_value = "pan")]
        path: String,
        /// Frames along the path, at least 2.
        #[arg(long, default_value_t = 16, allow_hyphen_values = true)]
        frames: i64,
        /// Samples a pixel of each reference frame, 1..=1024 (cached on disk).
        #[arg(
            long,
            value_name = "N",
            default_value_t = 64,
            allow_hyphen_values = true
        )]
        reference_spp: i64,
        /// Output directory (created if needed).
        #[arg(long, value_name = "DIR", default_value = "target/study")]
        out: PathBuf,
        /// Pixel filter of the reference: box, gaussian (variance 1/(2 pi) pixel^2,
        /// what the tokuyoshi21 kernels assume) or gaussian:SIGMA2 (at most 0.25).
        #[arg(long, value_name = "FILTER", default_value = "box")]
        pixel_filter: String,
    },
}

#[derive(Args)]
struct SceneArgs {
    /// Scene file (.toml) or mesh (.obj).
    input: PathBuf,
    /// Image width in pixels (overrides the scene).
    #[arg(long, allow_hyphen_values = true)]
    width: Option<u32>,
    /// Image height in pixels (overrides the scene).
    #[arg(long, allow_hyphen_values = true)]
    height: Option<u32>,
    /// Camera position, as X,Y,Z.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    eye: Option<String>,
    /// Point the camera looks at, as X,Y,Z.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    target: Option<String>,
    /// Camera up vector, as X,Y,Z.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    up: Option<String>,
    /// Vertical field of view in degrees.
    #[arg(long, allow_hyphen_values = true)]
    fov: Option<f32>,
    /// Near plane distance.
    #[arg(long, allow_hyphen_values = true)]
    near: Option<f32>,
    /// Far plane distance.
    #[arg(long, allow_hyphen_values = true)]
    far: Option<f32>,
    /// Worker threads (default: one per core). The image is identical for any count.
    #[arg(long, allow_hyphen_values = true)]
    threads: Option<usize>,
    /// Cull back faces (counter-clockwise in NDC is front, as in wgpu).
    #[arg(long)]
    cull_back: bool,
    /// Specular antialiasing for every material, overriding the scene: none,
    /// kaplanyan16, tokuyoshi19, tokuyoshi21, tokuyoshi21-axis-aligned,
    /// normal-variance (each with its documented default parameters).
    #[arg(long, value_name = "METHOD")]
    specular_aa: Option<String>,
    /// Quantity for derivative views and the inspector: uv.x, uv.y, depth, normal.x,
    /// normal.y, normal.z, position.x, position.y, position.z, hpp.x, hpp.y, ndoth.
    #[arg(long, default_value = "uv.x")]
    quantity: String,
}

/// The default of `--quantity`, which only the derivative views and `inspect` read.
const DEFAULT_QUANTITY: &str = "uv.x";

/// An error for the first option of `given` that was given but that this command would
/// ignore: an option that does nothing must not look as if it had done something.
fn refuse_ignored(given: &[(&str, bool)], why: &str) -> Result<(), Error> {
    match given.iter().find(|(_, g)| *g) {
        Some((name, _)) => Err(parameter(name, format!("has no effect {why}"))),
        None => Ok(()),
    }
}

/// Most worker threads `--threads` accepts. Each is an OS thread with its own stack;
/// ten thousand took 20 s to start, and no machine this runs on has more cores than this.
const MAX_THREADS: usize = 1024;

/// Refuses an output path that is one of the files the scene was built from (a texture
/// is a .png like the output), so a render cannot overwrite its own input.
fn check_output_is_not_an_input(scene: &Scene, output: &Path) -> Result<(), Error> {
    let Ok(out) = output.canonicalize() else {
        return Ok(()); // does not exist yet, so it is no input
    };
    // Every file the scene was read from, textures and normal maps included.
    let inputs = quadraster::render::scene_files(scene);
    match inputs
        .iter()
        .find(|p| p.canonicalize().is_ok_and(|p| p == out))
    {
        Some(p) => Err(parameter(
            "--output",
            format!(
                "{} is {}, an input of the scene; it would be overwritten",
                output.display(),
                p.display()
            ),
        )),
        None => Ok(()),
    }
}

/// Checks, before a long render, that a file can be created in the output's directory,
/// so a read-only or full directory is reported at once, with the system's reason
/// (the EXR encoder reports a failed write as "Format error decoding OpenExr").
fn check_output_writable(output: &Path) -> Result<(), Error> {
    let dir = match output.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let probe = dir.join(format!(".quadraster-probe-{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(Error::Write {
            path: output.to_path_buf(),
            message: format!("cannot create a file in {}: {e}", dir.display()),
        }),
    }
}

/// Saves an image, with a plain message where the EXR encoder's would mislead.
fn save(
    img: &quadraster::target::Image,
    output: &Path,
    encoding: quadraster::resolve::Encoding,
) -> Result<(), Error> {
    quadraster::resolve::save(img, output, encoding).map_err(|e| match e {
        Error::Write { path, message } if message.contains("OpenExr") => Error::Write {
            path,
            message: format!("the EXR file could not be written ({message})"),
        },
        e => e,
    })
}

/// A specular antialiasing method by name, with its default parameters.
fn parse_specular_aa(name: &str) -> Result<SpecularAa, Error> {
    SpecularAa::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = SpecularAa::ALL.iter().map(|m| m.name()).collect();
        parameter(
            "--specular-aa",
            format!("unknown method \"{name}\" (one of: {})", names.join(", ")),
        )
    })
}

fn parse_vec3(name: &str, s: &str) -> Result<Vec3, Error> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let nums: Result<Vec<f32>, _> = parts.iter().map(|p| p.parse::<f32>()).collect();
    match nums {
        Ok(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => Ok(Vec3::new(v[0], v[1], v[2])),
        _ => Err(parameter(
            name,
            format!("expected three finite numbers X,Y,Z, got \"{s}\""),
        )),
    }
}

impl SceneArgs {
    /// Loads the scene and applies the overrides, validating each.
    fn load(&self) -> Result<Scene, Error> {
        // Options are checked before the (possibly slow) scene load.
        let max = quadraster::target::MAX_TARGET_SIZE;
        for (name, v) in [("--width", self.width), ("--height", self.height)] {
            if let Some(v) = v {
                if v == 0 || v > max {
                    return Err(parameter(
                        name,
                        format!("must be between 1 and {max}, got {v}"),
                    ));
                }
            }
        }
        if let (Some(w), Some(h)) = (self.width, self.height) {
            quadraster::target::Target::check_size(w, h)?;
        }
        match self.threads {
            Some(0) => return Err(parameter("--threads", "must be at least 1")),
            Some(n) if n > MAX_THREADS => {
                return Err(parameter(
                    "--threads",
                    format!("must be at most {MAX_THREADS}, got {n}"),
                ))
            }
            _ => {}
        }
        let aa = self
            .specular_aa
            .as_deref()
            .map(parse_specular_aa)
            .transpose()?;
        let mut scene = scene::load(&self.input)?;
        if let Some(aa) = aa {
            scene.set_specular_aa(aa);
        }
        if let Some(w) = self.width {
            scene.width = w;
        }
        if let Some(h) = self.height {
            scene.height = h;
        }
        quadraster::target::Target::check_size(scene.width, scene.height)?;
        let cam = &mut scene.camera;
        if let Some(s) = &self.eye {
            cam.eye = parse_vec3("--eye", s)?;
        }
        if let Some(s) = &self.target {
            cam.target = parse_vec3("--target", s)?;
        }
        if let Some(s) = &self.up {
            cam.up = parse_vec3("--up", s)?;
        }
        if let Some(f) = self.fov {
            cam.fov_y_degrees = f;
        }
        if let Some(n) = self.near {
            cam.near = n;
        }
        if let Some(f) = self.far {
            cam.far = f;
        }
        let overridden: Vec<&str> = [
            ("--eye", self.eye.is_some()),
            ("--target", self.target.is_some()),
            ("--up", self.up.is_some()),
            ("--fov", self.fov.is_some()),
            ("--near", self.near.is_some()),
            ("--far", self.far.is_some()),
        ]
        .iter()
        .filter(|(_, set)| *set)
        .map(|(n, _)| *n)
        .collect();
        scene::check_camera(cam, None).map_err(|m| {
            let name = if overridden.is_empty() {
                format!("{}: camera", self.input.display())
            } else {
                format!("camera (with {})", overridden.join(", "))
            };
            parameter(&name, m.to_string())
        })?;
        Ok(scene)
    }

    fn quantity(&self) -> Result<Quantity, Error> {
        Quantity::parse(&self.quantity).ok_or_else(|| {
            let names: Vec<&str> = Quantity::ALL.iter().map(|(n, _)| *n).collect();
            parameter(
                "--quantity",
                format!(
                    "unknown quantity \"{}\" (one of: {})",
                    self.quantity,
                    names.join(", ")
                ),
            )
        })
    }

    fn cull(&self) -> CullMode {
        if self.cull_back {
            CullMode::Back
        } else {
            CullMode::None
        }
    }
}

/// A progress bar on stderr when it is a terminal and the frame is big enough to wait
/// for.
fn progress_bar(scene: &Scene) -> Option<indicatif::ProgressBar> {
    let work = scene.width as u64 * scene.height as u64 * scene.objects.len().max(1) as u64;
    if !std::io::stderr().is_terminal() || work < 1_000_000 {
        return None;
    }
    let bar = indicatif::ProgressBar::new(1000);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} rendering [{bar:40}] {percent}% {elapsed}",
        )
        .unwrap()
        .progress_chars("=> "),
    );
    Some(bar)
}

/// Display options of a render.
struct Presentation<'a> {
    exposure: f32,
    stats: bool,
    crop: Option<&'a str>,
    zoom: u32,
}

fn parse_crop(s: &str) -> Result<[u32; 4], Error> {
    let v: Result<Vec<u32>, _> = s.split(',').map(|p| p.trim().parse::<u32>()).collect();
    match v {
        Ok(v) if v.len() == 4 && v[2] > 0 && v[3] > 0 => Ok([v[0], v[1], v[2], v[3]]),
        _ => Err(parameter(
            "--crop",
            format!("expected X,Y,W,H with W and H at least 1, got \"{s}\""),
        )),
    }
}

/// Checks the size of the cropped and zoomed PNG before it is allocated: its pixel
/// count must fit the image's u32 indexing and its memory the budget.
fn check_zoomed_size(
    crop: Option<[u32; 4]>,
    zoom: u32,
    width: u32,
    height: u32,
) -> Result<(), Error> {
    // The crop as `views::magnify` clamps it to the image.
    let [x, y, w, h] = crop.unwrap_or([0, 0, width, height]);
    let w = w.min(width.saturating_sub(x)) as u64;
    let h = h.min(height.saturating_sub(y)) as u64;
    let (zw, zh) = (w * zoom as u64, h * zoom as u64);
    let name = if zoom > 1 { "--zoom" } else { "--crop" };
    if zw * zh > u32::MAX as u64 || zw > u32::MAX as u64 || zh > u32::MAX as u64 {
        return Err(parameter(
            name,
            format!("the {w}x{h} region zoomed {zoom} times is {zw}x{zh} pixels, more than an image can hold (2^32 pixels)"),
        ));
    }
    // The magnified float image (16 bytes a pixel) and its 8-bit copy (3).
    quadraster::target::check_memory(zw * zh * 19).map_err(|m| {
        parameter(
            name,
            format!("the {w}x{h} region zoomed {zoom} times ({zw}x{zh} pixels) {m}"),
        )
    })
}

fn run_render(args: &SceneArgs, output: &Path, view: &str, p: &Presentation) -> Result<(), Error> {
    let (exposure, stats) = (p.exposure, p.stats);
    if !(1..=64).contains(&p.zoom) {
        return Err(parameter(
            "--zoom",
            format!("must be between 1 and 64, got {}", p.zoom),
        ));
    }
    let crop = p.crop.map(parse_crop).transpose()?;
    let quantity = args.quantity()?;
    let view_name = view;
    let view = View::parse(view, quantity).ok_or_else(|| {
        parameter(
            "--view",
            format!(
                "unknown view \"{view}\" (one of: {})",
                View::NAMES.join(", ")
            ),
        )
    })?;
    if quadraster::resolve::Format::from_path(output).is_none() {
        return Err(parameter(
            "--output",
            format!(
                "{}: unknown image format (use .png or .exr)",
                output.display()
            ),
        ));
    }
    let dir = match output.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(parameter(
            "--output",
            format!(
                "{}: directory {} does not exist",
                output.display(),
                dir.display()
            ),
        ));
    }
    if !(exposure.is_finite() && exposure > 0.0) {
        return Err(parameter(
            "--exposure",
            format!("must be a positive number, got {exposure}"),
        ));
    }
    let is_exr =
        quadraster::resolve::Format::from_path(output) == Some(quadraster::resolve::Format::Exr);
    refuse_ignored(
        &[(
            "--quantity",
            args.quantity != DEFAULT_QUANTITY
                && !view_name.starts_with("dd")
                && view_name != "fwidth",
        )],
        "on this view (only the derivative views ddx-fine, ddy-fine, ddx-coarse, ddy-coarse and \
         fwidth read it)",
    )?;
    refuse_ignored(
        &[("--exposure", is_exr && exposure != 1.0)],
        "on an .exr output (it holds the raw values; exposure is for the PNG tone map)",
    )?;
    if is_exr && (crop.is_some() || p.zoom > 1) {
        return Err(parameter(
            if crop.is_some() { "--crop" } else { "--zoom" },
            "only for .png output (an .exr holds the raw data of the whole image)",
        ));
    }
    let scene = args.load()?;
    if let Some([x, y, _, _]) = crop {
        if x >= scene.width || y >= scene.height {
            return Err(parameter(
                "--crop",
                format!(
                    "origin {x},{y} is outside the {}x{} image",
                    scene.width, scene.height
                ),
            ));
        }
    }
    if crop.is_some() || p.zoom > 1 {
        check_zoomed_size(crop, p.zoom, scene.width, scene.height)?;
    }
    check_output_is_not_an_input(&scene, output)?;
    check_output_writable(output)?;
    let bar = progress_bar(&scene);
    let report = |done: usize, total: usize| {
        if let Some(b) = &bar {
            b.set_position((done * 1000 / total.max(1)) as u64);
        }
    };
    let opts = RenderOptions {
        view,
        threads: args.threads,
        exposure,
        cull: args.cull(),
        progress: Some(&report),
        jitter: [0.0, 0.0],
        footprint_scale: 1.0,
    };
    let is_exr =
        quadraster::resolve::Format::from_path(output) == Some(quadraster::resolve::Format::Exr);
    let mut renderer = quadraster::render::Renderer::new(&scene)?;
    if view == View::Color && !is_exr && crop.is_none() && p.zoom == 1 {
        // The PNG of the colour view: the tone map reads the tiled target and writes
        // the 8-bit buffer in one pass (no float image in between).
        let mut rgb = vec![0u8; scene.width as usize * scene.height as usize * 3];
        let s =
            renderer.render_srgb8_into(&opts, quadraster::render::PixelLayout::Rgb8, &mut rgb)?;
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        quadraster::resolve::save_rgb8_png(scene.width, scene.height, rgb, output)?;
        eprintln!(
            "wrote {} ({}x{}, {})",
            output.display(),
            scene.width,
            scene.height,
            view.slug()
        );
        if stats {
            print_stats(&s);
        }
        return Ok(());
    }
    let rendered = renderer.render(&opts)?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if is_exr {
        save(
            &rendered.data,
            output,
            quadraster::resolve::Encoding::Display,
        )?;
    } else if crop.is_some() || p.zoom > 1 {
        let [x, y, w, h] = crop.unwrap_or([0, 0, scene.width, scene.height]);
        // Magnify in display space, so the tone map runs first.
        let display = match rendered.encoding {
            quadraster::resolve::Encoding::Radiance { exposure } => {
                quadraster::render::display_of_radiance(rendered.display(), exposure)
            }
            quadraster::resolve::Encoding::Display => rendered.display().clone(),
        };
        let big = quadraster::views::magnify(&display, x, y, w, h, p.zoom);
        save(&big, output, quadraster::resolve::Encoding::Display)?;
    } else {
        save(rendered.display(), output, rendered.encoding)?;
    }
    eprintln!(
        "wrote {} ({}x{}, {})",
        output.display(),
        scene.width,
        scene.height,
        view.slug()
    );
    if let Some(legend) = &rendered.legend {
        eprintln!("  {legend}");
    }
    if stats {
        print_stats(&rendered.stats);
    }
    Ok(())
}

fn print_stats(s: &quadraster::raster::DrawStats) {
    eprintln!(
        "  triangles {} in, {} after clip/cull; bin entries {}; quads shaded {} ({} live lanes, {} helper lanes, {} quads depth-culled)",
        s.triangles_in, s.triangles_setup, s.bin_entries, s.quads.quads_shaded, s.quads.live_lanes, s.quads.helper_lanes, s.quads.quads_depth_culled
    );
    eprintln!(
        "  vertex {:.2?}, setup {:.2?}, binning {:.2?}, raster+shade {:.2?}",
        s.time_vertex, s.time_setup, s.time_binning, s.time_raster_shade
    );
}

/// `render --spp N`: the supersampled, unfiltered reference, from the cache when it is
/// there.
fn run_reference(
    args: &SceneArgs,
    output: &Path,
    view: &str,
    spp: i64,
    exposure: f32,
    stats: bool,
    filter: quadraster_lab::reference::PixelFilter,
) -> Result<(), Error> {
    use quadraster_lab::reference::{reference, ReferenceOptions, ReferenceProgress, MAX_SPP};
    if !(1..=MAX_SPP as i64).contains(&spp) {
        return Err(parameter(
            "--spp",
            format!("must be between 1 and {MAX_SPP}, got {spp}"),
        ));
    }
    if view != "color" && view != "colour" {
        return Err(parameter(
            "--spp",
            format!("references are of the colour view, not \"{view}\""),
        ));
    }
    if quadraster::resolve::Format::from_path(output).is_none() {
        return Err(parameter(
            "--output",
            format!(
                "{}: unknown image format (use .png or .exr)",
                output.display()
            ),
        ));
    }
    let is_exr =
        quadraster::resolve::Format::from_path(output) == Some(quadraster::resolve::Format::Exr);
    refuse_ignored(
        &[
            ("--stats", stats),
            ("--quantity", args.quantity != DEFAULT_QUANTITY),
        ],
        "with --spp",
    )?;
    refuse_ignored(
        &[("--exposure", is_exr && exposure != 1.0)],
        "on an .exr output (it holds the raw values; exposure is for the PNG tone map)",
    )?;
    let scene = args.load()?;
    check_output_is_not_an_input(&scene, output)?;
    check_output_writable(output)?;
    let cache = reference_cache();
    let bar = progress_bar(&scene).inspect(|b| b.set_length(spp as u64));
    let report = |p: ReferenceProgress| {
        if let Some(b) = &bar {
            b.set_position(p.pass as u64);
        }
    };
    let opts = ReferenceOptions {
        spp: spp as u32,
        render: RenderOptions {
            threads: args.threads,
            exposure,
            cull: args.cull(),
            ..RenderOptions::default()
        },
        cache,
        filter,
        progress: Some(&report),
    };
    let cache_dir = opts.cache.path();
    let r = match reference(&scene, &opts) {
        // The cache was writable when probed but the file could not be stored (a full
        // disk, a race): the image was computed and lost with the error, so it is
        // computed once more without the cache rather than not written at all.
        Err(Error::Write { path, message })
            if cache_dir.as_ref().is_some_and(|d| path.starts_with(d)) =>
        {
            eprintln!(
                "warning: cannot write the reference cache file {} ({message}); rendering \
                 again without the cache",
                path.display()
            );
            reference(
                &scene,
                &ReferenceOptions {
                    cache: quadraster_lab::reference::CacheDir::Off,
                    ..opts.clone()
                },
            )?
        }
        r => r?,
    };
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let encoding = match quadraster::resolve::Format::from_path(output) {
        Some(quadraster::resolve::Format::Exr) => quadraster::resolve::Encoding::Display,
        _ => quadraster::resolve::Encoding::Radiance { exposure },
    };
    save(&r.image, output, encoding)?;
    eprintln!(
        "wrote {} ({}x{}, reference of {} spp, unfiltered BRDF, {} filter{})",
        output.display(),
        scene.width,
        scene.height,
        r.spp,
        filter.name(),
        if r.from_cache { ", from the cache" } else { "" }
    );
    Ok(())
}

/// The reference cache, if a file can be written there; else a warning and no cache,
/// so an unwritable cache costs the reuse, not the render.
fn reference_cache() -> quadraster_lab::reference::CacheDir {
    use quadraster_lab::reference::CacheDir;
    let Some(dir) = CacheDir::Default.path() else {
        return CacheDir::Off;
    };
    let probe = dir.join(format!(".quadraster-probe-{}", std::process::id()));
    let result = std::fs::create_dir_all(&dir).and_then(|()| {
        std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&probe)
            .map(drop)
    });
    match result {
        Ok(()) => {
            let _ = std::fs::remove_file(&probe);
            CacheDir::Default
        }
        Err(e) => {
            eprintln!(
                "warning: cannot write the reference cache in {} ({e}); rendering without it",
                dir.display()
            );
            CacheDir::Off
        }
    }
}

fn run_inspect(args: &SceneArgs, pixel: &str) -> Result<(), Error> {
    refuse_ignored(
        &[("--threads", args.threads.is_some())],
        "on inspect (it shades one quad)",
    )?;
    let quantity = args.quantity()?;
    let scene = args.load()?;
    let bad = || {
        parameter(
            "--pixel",
            format!(
                "expected X,Y inside the {}x{} image, got \"{pixel}\"",
                scene.width, scene.height
            ),
        )
    };
    let (x, y) = pixel.split_once(',').ok_or_else(bad)?;
    let (x, y): (u32, u32) = (
        x.trim().parse().map_err(|_| bad())?,
        y.trim().parse().map_err(|_| bad())?,
    );
    if x >= scene.width || y >= scene.height {
        return Err(bad());
    }
    let report = quadraster::inspect::inspect(&scene, x, y, quantity, args.cull())?;
    print!("{report}");
    Ok(())
}

fn run_serve(args: &SceneArgs, host: std::net::IpAddr, port: u16) -> Result<(), Error> {
    let opts = serve::ServeOptions {
        host,
        port,
        threads: args.threads,
        cull: args.cull(),
        quantity: args.quantity()?,
    };
    let server = serve::Server::bind(args.load()?, opts)?;
    let reach = if server.addr().ip().is_loopback() {
        "loopback only: other machines cannot connect"
    } else {
        "NOT loopback: other machines can connect"
    };
    println!(
        "serving {} at http://{}/ ({reach}; Ctrl-C stops)",
        args.input.display(),
        server.addr()
    );
    server.run();
    Ok(())
}

/// A count option in `lo..=hi`.
fn count_in(name: &str, v: i64, lo: i64, hi: i64) -> Result<u32, Error> {
    if (lo..=hi).contains(&v) {
        Ok(v as u32)
    } else {
        Err(parameter(
            name,
            format!("must be between {lo} and {hi}, got {v}"),
        ))
    }
}

/// A progress bar of study passes, on stderr when it is a terminal.
fn study_bar(what: &str) -> Option<indicatif::ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(1);
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{spinner}} {what} [{{bar:40}}] {{pos}}/{{len}} renders {{elapsed}} (eta {{eta}})"
        ))
        .unwrap()
        .progress_chars("=> "),
    );
    Some(bar)
}

fn create_dir(out: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(out).map_err(|e| Error::Write {
        path: out.to_path_buf(),
        message: e.to_string(),
    })
}

fn run_chart(
    args: &SceneArgs,
    out: &Path,
    reference_spp: i64,
    frames_timed: i64,
    exposure: f32,
    reference_filter: quadraster_lab::reference::PixelFilter,
) -> Result<(), Error> {
    use quadraster_lab::study::{self, StudyOptions};
    let reference_spp = count_in(
        "--reference-spp",
        reference_spp,
        1,
        quadraster_lab::reference::MAX_SPP as i64,
    )?;
    let frames_timed = count_in("--frames-timed", frames_timed, 1, 1000)?;
    refuse_ignored(
        &[
            ("--cull-back", args.cull_back),
            ("--quantity", args.quantity != DEFAULT_QUANTITY),
        ],
        "on chart",
    )?;
    if !(exposure.is_finite() && exposure > 0.0) {
        return Err(parameter(
            "--exposure",
            format!("must be a positive number, got {exposure}"),
        ));
    }
    let scene = args.load()?;
    create_dir(out)?;
    let bar = study_bar("chart");
    let report = |done: usize, total: usize| {
        if let Some(b) = &bar {
            b.set_length(total as u64);
            b.set_position(done as u64);
        }
    };
    let opts = StudyOptions {
        reference_spp,
        frames_timed: frames_timed as usize,
        threads: args.threads,
        exposure,
        reference_filter,
        progress: Some(&report),
        ..StudyOptions::default()
    };
    let result = study::speed_accuracy(&scene, &opts)?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let name = study::scene_name(&scene);
    let files = result.chart.write(out.join(format!("{name}-chart")))?;
    let load = match result.load_average {
        (Some(a), Some(b)) => format!(", load average {a:.1} to {b:.1}"),
        _ => String::new(),
    };
    println!(
        "{name}, {}x{}, reference {} spp{}, {} cores{load}, median of {frames_timed} interleaved rounds\n",
        result.width,
        result.height,
        result.reference_spp,
        if result.reference_from_cache {
            " (cached)"
        } else {
            ""
        },
        result.cores
    );
    println!("| method | spp | ms/frame | cost vs none 1 spp | RMSE | rel. error | FLIP | energy ratio | highlight energy ratio |");
    println!("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    for r in &result.rows {
        println!(
            "| {} | {} | {:.2} | {:.2}x | {:.4} | {:.4} | {:.4} | {:.3} | {:.3} |{}",
            r.method,
            r.spp,
            r.time_ms,
            result.cost_ratio(r),
            r.rmse,
            r.mean_relative_error,
            r.flip,
            r.energy_ratio,
            r.highlight_energy_ratio,
            if r.non_finite > 0 {
                format!(" {} NaN/Inf values", r.non_finite)
            } else {
                String::new()
            }
        );
    }
    for f in files {
        eprintln!("wrote {}", f.display());
    }
    Ok(())
}

fn run_stability(
    args: &SceneArgs,
    path: &str,
    frames: i64,
    reference_spp: i64,
    out: &Path,
    reference_filter: quadraster_lab::reference::PixelFilter,
) -> Result<(), Error> {
    use quadraster_lab::camera_path::CameraPath;
    use quadraster_lab::study::{self, StudyOptions};
    let frames = count_in("--frames", frames, 2, 10_000)?;
    refuse_ignored(
        &[
            ("--cull-back", args.cull_back),
            ("--quantity", args.quantity != DEFAULT_QUANTITY),
        ],
        "on stability",
    )?;
    let reference_spp = count_in(
        "--reference-spp",
        reference_spp,
        1,
        quadraster_lab::reference::MAX_SPP as i64,
    )?;
    if !CameraPath::NAMES.contains(&path) {
        return Err(parameter(
            "--path",
            format!(
                "unknown path \"{path}\" (one of: {})",
                CameraPath::NAMES.join(", ")
            ),
        ));
    }
    let scene = args.load()?;
    // The reference frames and one method's frames are all kept (16 bytes a pixel each).
    let kept = 2 * frames as u64 * scene.width as u64 * scene.height as u64 * 16;
    quadraster::target::check_memory(kept).map_err(|m| {
        parameter(
            "--frames",
            format!(
                "{frames} frames of {}x{} kept for the comparison {m}",
                scene.width, scene.height
            ),
        )
    })?;
    create_dir(out)?;
    let camera_path =
        CameraPath::from_name(path, scene.camera, scene.height).expect("checked above");
    let bar = study_bar("stability");
    let report = |done: usize, total: usize| {
        if let Some(b) = &bar {
            b.set_length(total as u64);
            b.set_position(done as u64);
        }
    };
    let opts = StudyOptions {
        reference_spp_sequence: reference_spp,
        threads: args.threads,
        reference_filter,
        progress: Some(&report),
        ..StudyOptions::default()
    };
    let result = study::stability(&scene, camera_path, frames, &opts)?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let name = study::scene_name(&scene);
    let csv = out.join(format!("{name}-stability-{path}.csv"));
    std::fs::write(&csv, study::stability_csv(&result)).map_err(|e| Error::Write {
        path: csv.clone(),
        message: e.to_string(),
    })?;
    let charts = result
        .chart
        .write(out.join(format!("{name}-stability-{path}-chart")))?;
    println!(
        "{name}, {}x{}, {path}, {frames} frames, reference {} spp a frame, {} filter (its own motion: {:.5}, tone-mapped {:.5})\n",
        scene.width,
        scene.height,
        result.reference_spp,
        reference_filter.name(),
        result.reference_motion,
        result.display_reference_motion
    );
    let base = result.baseline().cloned();
    let vs = |v: f64, b: Option<f64>| v / b.unwrap_or(f64::NAN);
    println!("| method | spp | flicker | vs none | mean RMSE | vs none | flicker, tone-mapped | vs none | RMSE, tone-mapped | vs none | error std, tone-mapped |");
    println!("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    for r in &result.rows {
        let b = base.as_ref();
        println!(
            "| {} | {} | {:.5} | {:.2}x | {:.4} | {:.2}x | {:.5} | {:.2}x | {:.4} | {:.2}x | {:.4} |{}",
            r.method,
            r.spp,
            r.flicker,
            vs(r.flicker, b.map(|b| b.flicker)),
            r.mean_rmse,
            vs(r.mean_rmse, b.map(|b| b.mean_rmse)),
            r.display_flicker,
            vs(r.display_flicker, b.map(|b| b.display_flicker)),
            r.display_mean_rmse,
            vs(r.display_mean_rmse, b.map(|b| b.display_mean_rmse)),
            r.display_error_std,
            if r.non_finite > 0 {
                format!(" {} NaN/Inf values", r.non_finite)
            } else {
                String::new()
            }
        );
    }
    eprintln!("wrote {}", csv.display());
    for f in charts {
        eprintln!("wrote {}", f.display());
    }
    Ok(())
}

/// `--pixel-filter`, parsed.
fn pixel_filter_arg(text: &str) -> Result<quadraster_lab::reference::PixelFilter, Error> {
    quadraster_lab::reference::PixelFilter::parse(text).map_err(|e| match e {
        Error::Parameter { message, .. } => parameter("--pixel-filter", message),
        e => e,
    })
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(w) = quadraster::simd::level_request_warning() {
        eprintln!("warning: {w}");
    }
    let result = match &cli.command {
        Command::Render {
            scene,
            output,
            view,
            exposure,
            stats,
            crop,
            zoom,
            spp,
            pixel_filter,
        } => match spp {
            None if pixel_filter != "box" => Err(parameter(
                "--pixel-filter",
                "only with --spp (it is how a reference's samples become pixels)",
            )),
            Some(_) if crop.is_some() || *zoom != 1 => Err(parameter(
                if crop.is_some() { "--crop" } else { "--zoom" },
                "not available with --spp (a reference is written whole, at its size)",
            )),
            Some(n) => pixel_filter_arg(pixel_filter)
                .and_then(|f| run_reference(scene, output, view, *n, *exposure, *stats, f)),
            None => run_render(
                scene,
                output,
                view,
                &Presentation {
                    exposure: *exposure,
                    stats: *stats,
                    crop: crop.as_deref(),
                    zoom: *zoom,
                },
            ),
        },
        Command::Inspect { scene, pixel } => run_inspect(scene, pixel),
        Command::Serve { scene, port, host } => run_serve(scene, *host, *port),
        Command::Chart {
            scene,
            out,
            reference_spp,
            frames_timed,
            exposure,
            pixel_filter,
        } => pixel_filter_arg(pixel_filter)
            .and_then(|f| run_chart(scene, out, *reference_spp, *frames_timed, *exposure, f)),
        Command::Stability {
            scene,
            path,
            frames,
            reference_spp,
            out,
            pixel_filter,
        } => pixel_filter_arg(pixel_filter)
            .and_then(|f| run_stability(scene, path, *frames, *reference_spp, out, f)),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
