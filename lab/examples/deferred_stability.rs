//! Deferred shading on the stability paths: the flicker of each footprint source
//! (`lighting`, `gbuffer`, `roughness`) beside forward's, for three NDF filters, along
//! the slow camera paths of `quadraster stability` (glossy_teapot panned, far_spheres
//! orbited), against the same per-frame references.
//!
//! ```text
//! cargo run --release -p quadraster-lab --example deferred_stability [-- --frames N --reference-spp S --out DIR]
//! ```
//!
//! Every frame is one `quadraster::render::render` call (pixel centres) with the
//! scene's `shading` set; flicker and RMSE are those of `quadraster stability`
//! (`metrics::flicker`, `metrics::rmse`) on the tone-mapped frames (exposure 1), the
//! reference `S` (default 64) spp a frame with the filter off, box pixel filter.
//! Writes `DIR/stability.md` and `DIR/stability-SCENE-PATH.{svg,png}` (DIR default
//! `scenes/specular/charts/deferred`).

use std::fmt::Write as _;
use std::path::PathBuf;

use quadraster::deferred::DeferredFootprint;
use quadraster::render::RenderOptions;
use quadraster::scene::{Scene, Shading};
use quadraster::shading::specular_aa::SpecularAa;
use quadraster::target::Image;
use quadraster_lab::camera_path::{CameraPath, PathKind};
use quadraster_lab::chart::{Chart, ChartPoint};
use quadraster_lab::metrics;
use quadraster_lab::reference::{self, CacheDir, PixelFilter, ReferenceOptions};

const PATHS: [(&str, PathKind); 2] = [
    ("glossy_teapot", PathKind::Pan),
    ("far_spheres", PathKind::Orbit),
];

const FILTERS: [SpecularAa; 3] = [
    SpecularAa::Tokuyoshi21 {
        axis_aligned: false,
    },
    SpecularAa::KAPLANYAN16,
    SpecularAa::NORMAL_VARIANCE,
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut frames = 16u32;
    let mut ref_spp = 64u32;
    let mut out = PathBuf::from("scenes/specular/charts/deferred");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--frames" => frames = value()?.parse()?,
            "--reference-spp" => ref_spp = value()?.parse()?,
            "--out" => out = value()?.into(),
            _ => return Err(format!("unknown argument {a:?}").into()),
        }
    }
    if frames < 2 {
        return Err(format!("--frames needs at least 2, got {frames}").into());
    }
    std::fs::create_dir_all(&out)?;
    let mut md = String::new();
    writeln!(md, "# Deferred shading on the stability paths\n")?;
    writeln!(
        md,
        "`cargo run --release -p quadraster-lab --example deferred_stability -- --frames {frames} \
         --reference-spp {ref_spp}` (scenes/regenerate.sh deferred-stability). Each frame one \
         `render::render` (pixel centres); flicker: mean |dI - dR| between consecutive frames, \
         tone-mapped (exposure 1), against {ref_spp} spp references with the filter off; RMSE: \
         the mean over the frames, tone-mapped. \"vs forward\": the source's flicker over \
         forward's with the same filter.\n"
    )?;
    let exposure = 1.0;
    let display = |img: &Image| metrics::tone_mapped(img, exposure);
    for (name, kind) in PATHS {
        let path = std::path::Path::new("scenes/specular").join(format!("{name}.toml"));
        let scene = quadraster::scene::load(&path)?;
        let cameras = CameraPath::slow(kind, scene.camera, scene.height).frames(frames);
        let ref_opts = ReferenceOptions {
            spp: ref_spp,
            render: RenderOptions::default(),
            cache: CacheDir::Default,
            filter: PixelFilter::Box,
            progress: None,
        };
        let mut refs = Vec::new();
        for c in &cameras {
            let mut s = scene.clone();
            s.camera = *c;
            refs.push(display(&reference::reference(&s, &ref_opts)?.image));
        }
        let ref_motion = metrics::mean_temporal_difference(&refs)?;
        let kind_name = match kind {
            PathKind::Pan => "pan",
            PathKind::Orbit => "orbit",
        };
        writeln!(
            md,
            "## {name}, {kind_name}, {frames} frames ({}x{}; the references' own frame-to-frame motion {ref_motion:.5})\n",
            scene.width, scene.height
        )?;
        writeln!(
            md,
            "| filter | shading | flicker | vs forward | mean RMSE |\n|---|---|---|---|---|"
        )?;
        let run = |aa: SpecularAa, shading: Shading| -> Result<(f64, f64), quadraster::Error> {
            let mut seq = Vec::new();
            let mut rmse = 0.0;
            for (c, r) in cameras.iter().zip(&refs) {
                let mut s: Scene = scene.clone();
                s.camera = *c;
                s.set_specular_aa(aa);
                s.shading = shading;
                let img = display(&quadraster::render::render(&s, &RenderOptions::default())?.data);
                rmse += metrics::rmse(&img, r)?;
                seq.push(img);
            }
            Ok((metrics::flicker(&seq, &refs)?, rmse / cameras.len() as f64))
        };
        let mut chart = Chart::new(format!(
            "{name}: deferred and forward over {frames} frames ({kind_name})"
        ));
        chart.x_label = "flicker, tone-mapped (mean |dI - dR|, display units)".into();
        chart.y_label = "mean RMSE, tone-mapped (display units)".into();
        chart.footnote = format!(
            "{}x{}, reference {ref_spp} spp a frame (box filter), exposure {exposure}",
            scene.width, scene.height
        );
        let (f0, e0) = run(SpecularAa::None, Shading::Forward)?;
        writeln!(md, "| none | forward | {f0:.5} | - | {e0:.5} |")?;
        chart
            .points
            .push(ChartPoint::new("none forward", "unfiltered", f0, e0));
        for aa in FILTERS {
            let (ff, ef) = run(aa, Shading::Forward)?;
            writeln!(md, "| {} | forward | {ff:.5} | 1.00 | {ef:.5} |", aa.name())?;
            chart.points.push(ChartPoint::new(
                format!("{} forward", aa.name()),
                "forward",
                ff,
                ef,
            ));
            for source in DeferredFootprint::ALL {
                let (f, e) = run(aa, Shading::Deferred(source))?;
                writeln!(
                    md,
                    "| {} | deferred {} | {f:.5} | {:.2} | {e:.5} |",
                    aa.name(),
                    source.name(),
                    f / ff
                )?;
                chart.points.push(ChartPoint::new(
                    format!("{} {}", aa.name(), source.name()),
                    format!("deferred {}", source.name()),
                    f,
                    e,
                ));
            }
            eprintln!("{name}: {}", aa.name());
        }
        writeln!(md)?;
        chart.write(out.join(format!("stability-{name}-{kind_name}")))?;
    }
    std::fs::write(out.join("stability.md"), md)?;
    Ok(())
}
