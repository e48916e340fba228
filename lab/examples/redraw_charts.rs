//! Redraws the committed charts from their committed CSV, measuring nothing.
//!
//! ```text
//! cargo run -p quadraster-lab --example redraw_charts [-- STEM...]
//! ```
//!
//! The CSV holds the points only; each chart's title, axis labels, log axes and
//! footnote are in [`CHARTS`] below, as the measuring run (`lab/examples/cost_curves.rs`,
//! `lab/examples/glint_table.rs`, `quadraster chart`) wrote them. Writes `STEM.png` and,
//! where one is committed, `STEM.svg`; the CSV is read, not rewritten (it must read
//! back to the same text, which checks that nothing was lost). With STEMs, only the
//! charts whose stem ends with one of them. A measuring run that rewrites a CSV
//! redraws its own chart; update the entry here when its footnote changes.

use std::path::{Path, PathBuf};

use quadraster_lab::chart::{parse_csv, Chart};

/// A committed chart: its stem under the repository (no extension) and its text.
struct Entry {
    stem: &'static str,
    title: &'static str,
    x_label: &'static str,
    y_label: &'static str,
    log_x: bool,
    log_y: bool,
    footnote: String,
}

const COST_NOTE: &str = "64x64 tiles; 2 logical cores, load average 0.4 at the start, median \
                         of 5; ring: the chart's Pareto mark, no meaning here";

fn specular_note(load: &str) -> String {
    format!(
        "2 logical cores (linux x86_64, load average {load} while timing), threads: one per \
         core. Reference: 1024 spp, plain BRDF, box filter. 320x240. Time: median of 5 \
         interleaved rounds after one warm-up; a frame is one full render() of the colour \
         view per sample, plus the averaging."
    )
}

const SPECULAR_Y: &str = "RMSE vs 1024 spp unfiltered (linear radiance)";
const SPECULAR_X: &str = "time per frame (ms, median of 5)";

fn charts() -> Vec<Entry> {
    let cost = |stem, title, x_label, log_x| Entry {
        stem,
        title,
        x_label,
        y_label: "ms per frame (median)",
        log_x,
        log_y: true,
        footnote: COST_NOTE.to_string(),
    };
    let specular = |stem, title, load: &str| Entry {
        stem,
        title,
        x_label: SPECULAR_X,
        y_label: SPECULAR_Y,
        log_x: true,
        log_y: true,
        footnote: specular_note(load),
    };
    vec![
        cost(
            "scenes/perf/charts/cost_triangles",
            "Cost against triangles (grid at 1920x1080, fixed screen area)",
            "triangles",
            true,
        ),
        cost(
            "scenes/perf/charts/cost_resolution",
            "Cost against resolution (65522-triangle grid)",
            "megapixels",
            true,
        ),
        cost(
            "scenes/perf/charts/cost_threads",
            "Cost against threads (65522-triangle grid, 1920x1080)",
            "rayon threads",
            false,
        ),
        Entry {
            stem: "scenes/glints/charts/snow_terrain_glints",
            title: "snow_terrain (320x240): glints, speed against accuracy (256 spp \
                        reference of each method)",
            x_label: "time per frame (ms, median of 5)",
            y_label: "RMSE vs 256 spp of the same glint method (linear radiance)",
            log_x: true,
            log_y: true,
            footnote: "2 logical cores (linux x86_64), load average 1.6 to 1.7. \
                           Reference: 256 spp of the same glint method, box filter. Time: \
                           median of 5 interleaved rounds after one warm-up; a frame is one \
                           render() of the colour view per sample, plus the averaging."
                .to_string(),
        },
        specular(
            "scenes/specular/charts/far_spheres-chart",
            "far_spheres (320x240): specular antialiasing, speed against accuracy",
            "5.5 to 5.6",
        ),
        specular(
            "scenes/specular/charts/glossy_teapot-chart",
            "glossy_teapot (320x240): specular antialiasing, speed against accuracy",
            "5.5 to 5.5",
        ),
        specular(
            "scenes/specular/charts/sponza_glossy-chart",
            "sponza_glossy (320x240): specular antialiasing, speed against accuracy",
            "5.6 to 5.1",
        ),
    ]
}

fn with_ext(stem: &Path, ext: &str) -> PathBuf {
    let mut name = stem.as_os_str().to_owned();
    name.push(".");
    name.push(ext);
    PathBuf::from(name)
}

fn redraw(root: &Path, e: &Entry) -> Result<(), Box<dyn std::error::Error>> {
    let stem = root.join(e.stem);
    let csv_path = with_ext(&stem, "csv");
    let csv = std::fs::read_to_string(&csv_path)
        .map_err(|err| format!("{}: {err}", csv_path.display()))?;
    let mut chart = Chart::new(e.title);
    chart.x_label = e.x_label.into();
    chart.y_label = e.y_label.into();
    chart.log_x = e.log_x;
    chart.log_y = e.log_y;
    chart.footnote = e.footnote.clone();
    chart.points = parse_csv(&csv).map_err(|err| format!("{}: {err}", csv_path.display()))?;
    if chart.to_csv() != csv.replace("\r\n", "\n") {
        return Err(format!(
            "{}: does not read back to the same text",
            csv_path.display()
        )
        .into());
    }
    let write = |path: PathBuf, bytes: &[u8]| -> Result<(), Box<dyn std::error::Error>> {
        quadraster::atomic_write::write_bytes(&path, bytes)
            .map_err(|err| format!("{}: {err}", path.display()))?;
        println!("wrote {}", path.display());
        Ok(())
    };
    let svg = with_ext(&stem, "svg");
    if svg.exists() {
        write(svg, chart.svg()?.as_bytes())?;
    }
    let png = chart.png(
        quadraster_lab::chart::DEFAULT_WIDTH,
        quadraster_lab::chart::DEFAULT_HEIGHT,
    )?;
    write(with_ext(&stem, "png"), &png)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let only: Vec<String> = std::env::args().skip(1).collect();
    let root = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    let mut done = 0;
    for e in charts() {
        if only.is_empty() || only.iter().any(|s| e.stem.ends_with(s.as_str())) {
            redraw(&root, &e)?;
            done += 1;
        }
    }
    if done == 0 {
        return Err(format!("no committed chart's stem ends with any of {only:?}").into());
    }
    Ok(())
}
