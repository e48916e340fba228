//! `quadraster chart` and `quadraster stability`: the lab's studies of the specular
//! antialiasing methods, as tables on stdout and charts and CSV in a folder.

use std::path::Path;

use std::io::IsTerminal;

use quadraster::views::Quantity;
use quadraster::Error;

use crate::args::{count_in, create_dir, positive, refuse_ignored, SceneArgs};

/// A progress bar of study passes, on stderr when it is a terminal.
pub(crate) fn study_bar(what: &str) -> Option<indicatif::ProgressBar> {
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

pub(crate) fn run_chart(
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
            ("--quantity", args.quantity != Quantity::UvX),
        ],
        "on chart",
    )?;
    positive("--exposure", exposure)?;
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

pub(crate) fn run_stability(
    args: &SceneArgs,
    path: quadraster_lab::camera_path::PathKind,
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
            ("--quantity", args.quantity != Quantity::UvX),
        ],
        "on stability",
    )?;
    let reference_spp = count_in(
        "--reference-spp",
        reference_spp,
        1,
        quadraster_lab::reference::MAX_SPP as i64,
    )?;
    let scene = args.load()?;
    // The reference frames and one method's frames are all kept (16 bytes a pixel each).
    let kept = 2 * frames as u64 * scene.width as u64 * scene.height as u64 * 16;
    quadraster::target::check_memory(kept).map_err(|m| {
        Error::parameter(
            "--frames",
            format!(
                "{frames} frames of {}x{} kept for the comparison {m}",
                scene.width, scene.height
            ),
        )
    })?;
    create_dir(out)?;
    let camera_path = CameraPath::slow(path, scene.camera, scene.height);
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
    // A deferred run's files are named apart from the forward run's, beside them.
    let (name, shading) = match scene.shading {
        quadraster::deferred::Shading::Forward => (study::scene_name(&scene), String::new()),
        quadraster::deferred::Shading::Deferred(source) => (
            format!("{}-deferred-{}", study::scene_name(&scene), source.name()),
            format!(
                ", deferred shading (footprint from {}; the reference forward)",
                source.name()
            ),
        ),
    };
    let csv = out.join(format!("{name}-stability-{path}.csv"));
    std::fs::write(&csv, study::stability_csv(&result)).map_err(|e| Error::Write {
        path: csv.clone(),
        message: e.to_string(),
    })?;
    let charts = result
        .chart
        .write(out.join(format!("{name}-stability-{path}-chart")))?;
    println!(
        "{}{shading}, {}x{}, {path}, {frames} frames, reference {} spp a frame, {} filter (its own motion: {:.5}, tone-mapped {:.5})\n",
        study::scene_name(&scene),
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
