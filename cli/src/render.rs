//! `quadraster render`: a frame (any view) to PNG or EXR, cropped and zoomed, or with
//! `--spp` a supersampled reference.

use std::path::Path;

use quadraster::render::FrameOptions;
use quadraster::render::RenderOptions;
use quadraster::views::{Quantity, View};
use quadraster::Error;

use crate::args::{
    check_output_is_not_an_input, check_output_writable, positive, progress_bar, refuse_ignored,
    save, SceneArgs,
};

/// Display options of a render.
pub(crate) struct Presentation<'a> {
    pub exposure: f32,
    pub stats: bool,
    pub crop: Option<&'a str>,
    pub zoom: u32,
}

pub(crate) fn parse_crop(s: &str) -> Result<[u32; 4], Error> {
    let v: Result<Vec<u32>, _> = s.split(',').map(|p| p.trim().parse::<u32>()).collect();
    match v {
        Ok(v) if v.len() == 4 && v[2] > 0 && v[3] > 0 => Ok([v[0], v[1], v[2], v[3]]),
        _ => Err(Error::parameter(
            "--crop",
            format!("expected X,Y,W,H with W and H at least 1, got \"{s}\""),
        )),
    }
}

/// Checks the size of the cropped and zoomed PNG before it is allocated: its pixel
/// count must fit the image's u32 indexing and its memory the budget.
pub(crate) fn check_zoomed_size(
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
        return Err(Error::parameter(
            name,
            format!("the {w}x{h} region zoomed {zoom} times is {zw}x{zh} pixels, more than an image can hold (2^32 pixels)"),
        ));
    }
    // The magnified float image (16 bytes a pixel) and its 8-bit copy (3).
    quadraster::target::check_memory(zw * zh * 19).map_err(|m| {
        Error::parameter(
            name,
            format!("the {w}x{h} region zoomed {zoom} times ({zw}x{zh} pixels) {m}"),
        )
    })
}

pub(crate) fn run_render(
    args: &SceneArgs,
    output: &Path,
    view: View,
    p: &Presentation,
) -> Result<(), Error> {
    let (exposure, stats) = (p.exposure, p.stats);
    if !(1..=64).contains(&p.zoom) {
        return Err(Error::parameter(
            "--zoom",
            format!("must be between 1 and 64, got {}", p.zoom),
        ));
    }
    let crop = p.crop.map(parse_crop).transpose()?;
    let view = view.with_quantity(args.quantity);
    if quadraster::resolve::Format::from_path(output).is_none() {
        return Err(Error::parameter(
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
        return Err(Error::parameter(
            "--output",
            format!(
                "{}: directory {} does not exist",
                output.display(),
                dir.display()
            ),
        ));
    }
    positive("--exposure", exposure)?;
    let is_exr =
        quadraster::resolve::Format::from_path(output) == Some(quadraster::resolve::Format::Exr);
    refuse_ignored(
        &[(
            "--quantity",
            args.quantity != Quantity::UvX && !matches!(view, View::Derivative(..)),
        )],
        "on this view (only the derivative views ddx-fine, ddy-fine, ddx-coarse, ddy-coarse and \
         fwidth read it)",
    )?;
    refuse_ignored(
        &[("--exposure", is_exr && exposure != 1.0)],
        "on an .exr output (it holds the raw values; exposure is for the PNG tone map)",
    )?;
    if is_exr && (crop.is_some() || p.zoom > 1) {
        return Err(Error::parameter(
            if crop.is_some() { "--crop" } else { "--zoom" },
            "only for .png output (an .exr holds the raw data of the whole image)",
        ));
    }
    let scene = args.load()?;
    if let Some([x, y, _, _]) = crop {
        if x >= scene.width || y >= scene.height {
            return Err(Error::parameter(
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
        frame: FrameOptions {
            threads: args.threads,
            exposure,
            cull: args.cull(),
            progress: Some(&report),
            jitter: [0.0, 0.0],
            footprint_scale: 1.0,
        },
    };
    let is_exr =
        quadraster::resolve::Format::from_path(output) == Some(quadraster::resolve::Format::Exr);
    let mut renderer = quadraster::render::Renderer::with_shaders(&scene, &*crate::SHADERS)?;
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

pub(crate) fn print_stats(s: &quadraster::raster::DrawStats) {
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
pub(crate) fn run_reference(
    args: &SceneArgs,
    output: &Path,
    view: View,
    spp: i64,
    exposure: f32,
    stats: bool,
    filter: quadraster_lab::reference::PixelFilter,
) -> Result<(), Error> {
    use quadraster_lab::reference::{reference, ReferenceOptions, ReferenceProgress, MAX_SPP};
    if !(1..=MAX_SPP as i64).contains(&spp) {
        return Err(Error::parameter(
            "--spp",
            format!("must be between 1 and {MAX_SPP}, got {spp}"),
        ));
    }
    if view != View::Color {
        return Err(Error::parameter(
            "--spp",
            format!("references are of the colour view, not \"{}\"", view.slug()),
        ));
    }
    if quadraster::resolve::Format::from_path(output).is_none() {
        return Err(Error::parameter(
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
            ("--quantity", args.quantity != Quantity::UvX),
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
            frame: FrameOptions {
                threads: args.threads,
                exposure,
                cull: args.cull(),
                ..Default::default()
            },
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
pub(crate) fn reference_cache() -> quadraster_lab::reference::CacheDir {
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
