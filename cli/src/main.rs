//! The `quadraster` command: argument parsing, progress bars and printing, and nothing
//! the library lacks. One file a subcommand; what they share is in `args.rs`.

mod args;
mod inspect;
mod render;
mod serve;
mod study;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use quadraster::views::View;
use quadraster::Error;
use quadraster_lab::reference::PixelFilter;

use args::SceneArgs;
use render::Presentation;

/// The shader factory of scene materials with a WGSL `shader` file: `render`,
/// `inspect` and `serve` prepare scenes with it.
pub(crate) static SHADERS: std::sync::LazyLock<quadraster_wgsl::SceneShaders> =
    std::sync::LazyLock::new(quadraster_wgsl::SceneShaders::default);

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
        view: View,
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
        pixel_filter: PixelFilter,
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
        pixel_filter: PixelFilter,
    },
    /// Temporal stability of the specular antialiasing methods along a slow camera
    /// path: flicker and mean RMSE against a supersampled reference sequence. Prints a
    /// markdown table and writes DIR/<scene>-stability-<path>.csv.
    Stability {
        #[command(flatten)]
        scene: SceneArgs,
        /// The camera path: pan (a quarter pixel a frame) or orbit.
        #[arg(long, default_value = "pan")]
        path: quadraster_lab::camera_path::PathKind,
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
        pixel_filter: PixelFilter,
    },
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
            None if *pixel_filter != PixelFilter::Box => Err(Error::parameter(
                "--pixel-filter",
                "only with --spp (it is how a reference's samples become pixels)",
            )),
            Some(_) if crop.is_some() || *zoom != 1 => Err(Error::parameter(
                if crop.is_some() { "--crop" } else { "--zoom" },
                "not available with --spp (a reference is written whole, at its size)",
            )),
            Some(n) => {
                render::run_reference(scene, output, *view, *n, *exposure, *stats, *pixel_filter)
            }
            None => render::run_render(
                scene,
                output,
                *view,
                &Presentation {
                    exposure: *exposure,
                    stats: *stats,
                    crop: crop.as_deref(),
                    zoom: *zoom,
                },
            ),
        },
        Command::Inspect { scene, pixel } => inspect::run_inspect(scene, pixel),
        Command::Serve { scene, port, host } => serve::run(scene, *host, *port),
        Command::Chart {
            scene,
            out,
            reference_spp,
            frames_timed,
            exposure,
            pixel_filter,
        } => study::run_chart(
            scene,
            out,
            *reference_spp,
            *frames_timed,
            *exposure,
            *pixel_filter,
        ),
        Command::Stability {
            scene,
            path,
            frames,
            reference_spp,
            out,
            pixel_filter,
        } => study::run_stability(scene, *path, *frames, *reference_spp, out, *pixel_filter),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
