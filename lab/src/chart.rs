//! Speed-against-accuracy charts of rendering methods.
//!
//! One point per method or configuration: time per frame on x, error against a
//! reference on y. The Pareto front (the points no other point beats in both time and
//! error) is ringed and connected, so the chart answers "what is the cheapest way to a
//! given quality" on its own. Either axis can be logarithmic, since spp sweeps span
//! orders of magnitude. The cost curves (`lab/examples/cost_curves.rs`) use the same chart
//! with work on x and milliseconds on y.
//!
//! A [`Chart`] is written three ways, by [`Chart::write`]:
//! - CSV (`label,group,time_ms,error,pareto`), to re-plot elsewhere ([`parse_csv`]
//!   reads it back; `lab/examples/redraw_charts.rs` redraws the committed charts from it);
//! - SVG and PNG, both drawn by [plotters](https://docs.rs/plotters) with the same
//!   calls, so they agree: the same ticks, the same label positions. The PNG is drawn
//!   at twice its size and averaged down, for smooth lines.
//!
//! The text is DejaVu Sans, bundled in `lab/src/chart/fonts/` (Bitstream Vera licence,
//! `fonts/LICENSE`) and registered with plotters' `ab_glyph` font table, so the PNG is
//! the same byte for byte on every machine and no system font is looked up. The SVG
//! names the font with fallbacks; its viewer draws the text.
//!
//! Labels are placed greedily, Pareto points first, at the first of several positions
//! around their point that overlaps no other label, marker or the front line, moving
//! further out (with a leader line) when the near ones are taken, and always inside
//! the plot.
//!
//! [`Chart::svg`], [`Chart::png`] and [`Chart::write`] refuse a chart with no points or
//! with a NaN or infinite value, naming the point. [`Chart::to_svg`] and
//! [`Chart::to_pixmap`] draw such a chart anyway, skipping those points and saying so
//! under the footnote ([`Chart::notes`]). A value <= 0 on a log axis is drawn on the
//! axis edge, with a note.
//!
//! ```
//! use quadraster_lab::chart::{Chart, ChartPoint};
//! let mut chart = Chart::new("Sponza, 1920x1080");
//! chart.log_x = true;
//! chart.points.push(ChartPoint::new("1 spp", "unfiltered N spp", 2.0, 0.12));
//! chart.points.push(ChartPoint::new("16 spp", "unfiltered N spp", 31.0, 0.03));
//! chart.points.push(ChartPoint::new("bilateral", "filtered 1 spp", 3.5, 0.04));
//! assert!(chart.to_csv().starts_with("label,group,time_ms,error,pareto\n"));
//! let png = chart.to_pixmap(800, 500);
//! assert_eq!((png.width(), png.height()), (800, 500));
//! ```

use std::path::{Path, PathBuf};

use tiny_skia::Pixmap;

mod data;
mod draw;

pub use data::{pareto_front, parse_csv};

/// The size [`Chart::write`] draws the PNG at, and the SVG's size.
pub const DEFAULT_WIDTH: u32 = 1200;
/// See [`DEFAULT_WIDTH`].
pub const DEFAULT_HEIGHT: u32 = 800;

/// The largest width or height [`Chart::png`] draws.
pub const MAX_SIZE: u32 = 8192;

/// One method or configuration: how long a frame took and how wrong it was.
#[derive(Debug, Clone, PartialEq)]
pub struct ChartPoint {
    /// Drawn beside the point, e.g. "16 spp".
    pub label: String,
    /// Points of one group share a colour and marker, e.g. "unfiltered N spp".
    pub group: String,
    /// Time per frame in milliseconds.
    pub time_ms: f64,
    /// Error against the reference, in whatever unit the y label names.
    pub error: f64,
}

impl ChartPoint {
    /// A point from its four fields.
    pub fn new(
        label: impl Into<String>,
        group: impl Into<String>,
        time_ms: f64,
        error: f64,
    ) -> Self {
        ChartPoint {
            label: label.into(),
            group: group.into(),
            time_ms,
            error,
        }
    }
}

/// A speed-against-accuracy chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// Drawn at the top.
    pub title: String,
    /// The x axis' name with its unit, e.g. "time per frame (ms)".
    pub x_label: String,
    /// The y axis' name with its unit, e.g. "RMSE vs 4096 spp (linear RGB)".
    pub y_label: String,
    /// One line (wrapped when long) under the legend: machine, reference spp, ...
    pub footnote: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// The points, in any order.
    pub points: Vec<ChartPoint>,
}

impl Default for Chart {
    fn default() -> Self {
        Chart::new("")
    }
}

impl Chart {
    /// An empty chart with linear axes labelled "time per frame (ms)" and "error".
    pub fn new(title: impl Into<String>) -> Self {
        Chart {
            title: title.into(),
            x_label: "time per frame (ms)".to_string(),
            y_label: "error".to_string(),
            footnote: String::new(),
            log_x: false,
            log_y: false,
            points: Vec::new(),
        }
    }

    /// The points as CSV: a header `label,group,time_ms,error,pareto`, then one row per
    /// point in the chart's order. Fields with commas, quotes or line breaks are quoted
    /// (quotes doubled); numbers are written so that they read back exactly; `pareto`
    /// is `true` or `false`.
    pub fn to_csv(&self) -> String {
        data::to_csv(&self.points)
    }

    /// Ok when the chart can be drawn as given: at least one point, and every time and
    /// error finite. The error names the chart and the first bad point.
    pub fn check(&self) -> Result<(), quadraster::Error> {
        let name = format!("chart {:?}", self.title);
        if self.points.is_empty() {
            return Err(quadraster::Error::parameter(&name, "no points to draw"));
        }
        for (i, p) in self.points.iter().enumerate() {
            for (field, v) in [("time_ms", p.time_ms), ("error", p.error)] {
                if !v.is_finite() {
                    return Err(quadraster::Error::parameter(
                        &format!("{name} point {i} ({:?}) {field}", p.label),
                        format!("{v} is not a finite number"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The chart as an SVG document of [`DEFAULT_WIDTH`] x [`DEFAULT_HEIGHT`], after
    /// [`Chart::check`].
    pub fn svg(&self) -> Result<String, quadraster::Error> {
        self.check()?;
        draw::svg(self, DEFAULT_WIDTH, DEFAULT_HEIGHT)
            .map(|(svg, _)| svg)
            .map_err(|m| quadraster::Error::parameter("chart svg", m))
    }

    /// The chart as a PNG file's bytes, `width` x `height` (each 1..=[`MAX_SIZE`]),
    /// after [`Chart::check`].
    pub fn png(&self, width: u32, height: u32) -> Result<Vec<u8>, quadraster::Error> {
        self.check()?;
        for (name, v) in [("chart png width", width), ("chart png height", height)] {
            if !(1..=MAX_SIZE).contains(&v) {
                return Err(quadraster::Error::parameter(
                    name,
                    format!("{v} is outside 1..={MAX_SIZE}"),
                ));
            }
        }
        let rgb = draw::rgb(self, width, height)
            .map_err(|m| quadraster::Error::parameter("chart png", m))?;
        encode_png(&rgb, width, height).map_err(|m| quadraster::Error::parameter("chart png", m))
    }

    /// The chart as an SVG document of [`DEFAULT_WIDTH`] x [`DEFAULT_HEIGHT`], drawn
    /// even when [`Chart::check`] fails: points with a NaN or infinite value are left
    /// out and named under the footnote; an empty chart has empty axes.
    pub fn to_svg(&self) -> String {
        match draw::svg(self, DEFAULT_WIDTH, DEFAULT_HEIGHT) {
            Ok((svg, _)) => svg,
            Err(m) => fallback_svg(&m),
        }
    }

    /// The chart drawn on a white pixmap of `width` x `height` (each clamped to
    /// 1..=[`MAX_SIZE`]), drawn as [`Chart::to_svg`] draws it.
    pub fn to_pixmap(&self, width: u32, height: u32) -> Pixmap {
        let (width, height) = (width.clamp(1, MAX_SIZE), height.clamp(1, MAX_SIZE));
        let mut pixmap = Pixmap::new(width, height).expect("a size within 1..=MAX_SIZE");
        match draw::rgb(self, width, height) {
            Ok(rgb) => {
                for (out, px) in pixmap
                    .data_mut()
                    .chunks_exact_mut(4)
                    .zip(rgb.chunks_exact(3))
                {
                    out.copy_from_slice(&[px[0], px[1], px[2], 255]);
                }
            }
            Err(_) => pixmap.fill(tiny_skia::Color::WHITE),
        }
        pixmap
    }

    /// Writes `STEM.csv`, `STEM.svg` and `STEM.png` (the PNG at [`DEFAULT_WIDTH`] x
    /// [`DEFAULT_HEIGHT`]), each through a temporary file renamed into place, so no
    /// half-written file is left under the final name. When `dir_or_stem` is an
    /// existing directory (or ends with a path separator) the stem is `chart` inside
    /// it. Missing parent directories are created. Returns the three paths. A chart
    /// that fails [`Chart::check`] writes nothing.
    pub fn write(&self, dir_or_stem: impl AsRef<Path>) -> Result<Vec<PathBuf>, quadraster::Error> {
        let given = dir_or_stem.as_ref();
        let as_text = given.to_string_lossy();
        let is_dir = given.is_dir() || as_text.ends_with('/') || as_text.ends_with('\\');
        let stem = if is_dir {
            given.join("chart")
        } else {
            given.to_path_buf()
        };
        let with_ext = |ext: &str| {
            let mut name = stem.clone().into_os_string();
            name.push(".");
            name.push(ext);
            PathBuf::from(name)
        };
        let (csv, svg, png) = (with_ext("csv"), with_ext("svg"), with_ext("png"));
        // Everything drawn before anything is written.
        let svg_text = self.svg()?;
        let png_bytes = self.png(DEFAULT_WIDTH, DEFAULT_HEIGHT)?;
        if let Some(parent) = csv.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(|e| write_error(parent, &e))?;
        }
        write_atomically(&csv, self.to_csv().as_bytes())?;
        write_atomically(&svg, svg_text.as_bytes())?;
        write_atomically(&png, &png_bytes)?;
        Ok(vec![csv, svg, png])
    }

    /// The notes the chart adds under its footnote about points it could not draw as
    /// given (NaN skipped, values <= 0 clamped on a log axis). Empty when all is well.
    pub fn notes(&self) -> Vec<String> {
        self.prepare().notes
    }
}

fn encode_png(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>, String> {
    use image::ImageEncoder as _;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(rgb, width, height, image::ExtendedColorType::Rgb8)
        .map_err(|e| format!("PNG encoding failed: {e}"))?;
    Ok(out)
}

/// What [`Chart::to_svg`] returns when drawing failed: a blank page with the reason.
fn fallback_svg(message: &str) -> String {
    let escaped = message
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;");
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{DEFAULT_WIDTH}\" \
         height=\"{DEFAULT_HEIGHT}\"><text x=\"20\" y=\"40\">{escaped}</text></svg>\n"
    )
}

fn write_error(path: &Path, e: &dyn std::fmt::Display) -> quadraster::Error {
    quadraster::Error::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), quadraster::Error> {
    quadraster::atomic_write::write_bytes(path, bytes).map_err(|e| write_error(path, &e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(label: &str, group: &str, t: f64, e: f64) -> ChartPoint {
        ChartPoint::new(label, group, t, e)
    }

    fn demo() -> Chart {
        let mut c = Chart::new("test chart");
        c.footnote = "machine: test; reference 4096 spp".into();
        c.log_x = true;
        c.log_y = true;
        for (i, n) in [1, 4, 16, 64].iter().enumerate() {
            let n = f64::from(*n);
            c.points.push(pt(
                &format!("{n} spp"),
                "unfiltered N spp",
                2.0 * n,
                0.1 / n.sqrt() + 0.001 * i as f64,
            ));
        }
        c.points
            .push(pt("bilateral, 3x3", "filtered 1 spp", 3.0, 0.04));
        c.points.push(pt("box", "filtered 1 spp", 2.5, 0.09));
        c
    }

    fn is_white(pm: &Pixmap, x: f64, y: f64) -> bool {
        let p = pm.pixel(x.round() as u32, y.round() as u32).unwrap();
        (p.red(), p.green(), p.blue()) == (255, 255, 255)
    }

    #[test]
    fn pareto_front_of_hand_made_points() {
        let pts = vec![
            pt("a", "", 1.0, 10.0),     // fastest: on
            pt("b", "", 2.0, 5.0),      // on
            pt("c", "", 3.0, 6.0),      // dominated by b
            pt("d", "", 4.0, 1.0),      // most accurate: on
            pt("e", "", 2.0, 5.0),      // identical to b: on
            pt("f", "", 4.0, 1.5),      // same time as d, worse: off
            pt("g", "", f64::NAN, 0.0), // skipped
            pt("h", "", 5.0, 1.0),      // same error as d, slower: off
        ];
        assert_eq!(pareto_front(&pts), vec![0, 1, 4, 3]);
        assert_eq!(pareto_front(&[]), Vec::<usize>::new());
        assert_eq!(pareto_front(&pts[..1]), vec![0]);
    }

    #[test]
    fn csv_round_trips_awkward_labels() {
        let mut c = Chart::new("t");
        c.points = vec![
            pt("bilateral, 3x3", "filtered, 1 spp", 1.25, 0.1),
            pt("say \"hi\"", "g", 1e-7, 12345.678),
            pt("two\nlines", "g", 3.0, f64::NAN),
            pt("plain", "", 0.1 + 0.2, -0.0),
        ];
        let csv = c.to_csv();
        assert!(csv.starts_with("label,group,time_ms,error,pareto\n"));
        assert!(csv.contains("\"bilateral, 3x3\",\"filtered, 1 spp\",1.25,0.1,"));
        let back = parse_csv(&csv).unwrap();
        assert_eq!(back.len(), 4);
        for (a, b) in c.points.iter().zip(&back) {
            assert_eq!(a.label, b.label);
            assert_eq!(a.group, b.group);
            assert_eq!(a.time_ms.to_bits(), b.time_ms.to_bits());
            assert!(
                a.error.to_bits() == b.error.to_bits() || (a.error.is_nan() && b.error.is_nan())
            );
        }
        assert!(parse_csv("nope\n").is_err());
        let err = parse_csv("label,group,time_ms,error\na,b,x,1\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 2"), "{err}");
    }

    /// Checks that every element opened is closed, in order.
    fn balanced(svg: &str) -> Result<(), String> {
        let mut stack: Vec<String> = Vec::new();
        let mut rest = svg;
        while let Some(start) = rest.find('<') {
            let end = rest[start..].find('>').ok_or("unclosed <")? + start;
            let tag = &rest[start + 1..end];
            rest = &rest[end + 1..];
            if tag.starts_with('?') || tag.starts_with('!') {
                continue;
            }
            if let Some(name) = tag.strip_prefix('/') {
                let open = stack.pop().ok_or(format!("</{name}> without opening"))?;
                if open != name.trim() {
                    return Err(format!("<{open}> closed by </{name}>"));
                }
            } else if !tag.ends_with('/') {
                let name = tag.split_whitespace().next().unwrap_or("").to_string();
                stack.push(name);
            }
        }
        if stack.is_empty() {
            Ok(())
        } else {
            Err(format!("unclosed: {stack:?}"))
        }
    }

    fn xml_escape(s: &str) -> String {
        s.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
            .replace('"', "&quot;")
            .replace('\'', "&#39;")
    }

    /// The layout the SVG at `w` x `h` was drawn with.
    fn layout(c: &Chart, w: u32, h: u32) -> draw::Drawn {
        draw::svg(c, w, h).unwrap().1
    }

    #[test]
    fn svg_is_balanced_and_names_every_point() {
        let mut c = demo();
        c.points.push(pt("<&> odd", "x", 10.0, 0.05));
        let svg = c.svg().unwrap();
        assert_eq!(svg, c.to_svg());
        balanced(&svg).unwrap();
        assert!(svg.starts_with("<svg"));
        for p in &c.points {
            let label = xml_escape(&p.label);
            assert!(
                svg.contains(&format!(">{label}</text>"))
                    || svg.contains(&format!(">\n{label}\n</text>")),
                "{}",
                p.label
            );
        }
        assert!(svg.contains("test chart") && svg.contains("reference 4096 spp"));
        assert!(svg.contains("Pareto front"));
        assert!(svg.contains("font-family=\"DejaVu Sans"));
        assert!(!svg.contains("NaN") && !svg.contains("inf\""));
    }

    #[test]
    fn png_has_its_size_and_draws_the_points() {
        let c = demo();
        for (w, h) in [(1200, 800), (500, 300)] {
            let pm = c.to_pixmap(w, h);
            assert_eq!((pm.width(), pm.height()), (w, h));
            let l = layout(&c, w, h);
            assert_eq!(l.marks.len(), c.points.len());
            for m in &l.marks {
                assert!(!is_white(&pm, m.x, m.y), "point {} not drawn", m.index);
            }
            // Text was drawn: the title's band is not blank, and is dark somewhere.
            let inked = (0..h / 12)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .any(|(x, y)| pm.pixel(x, y).unwrap().red() < 100);
            assert!(inked);
            let png = image::load_from_memory(&c.png(w, h).unwrap())
                .unwrap()
                .to_rgb8();
            assert_eq!(png.dimensions(), (w, h));
            let same = png
                .pixels()
                .zip(pm.pixels())
                .all(|(a, b)| a.0 == [b.red(), b.green(), b.blue()]);
            assert!(same, "png() and to_pixmap() differ");
        }
        assert_eq!(c.to_pixmap(0, 0).width(), 1);
    }

    #[test]
    fn same_chart_same_bytes() {
        let c = demo();
        let (svg, png) = (c.svg().unwrap(), c.png(600, 400).unwrap());
        assert_eq!(svg, demo().svg().unwrap());
        assert_eq!(png, demo().png(600, 400).unwrap());
        // And the bytes do depend on the data.
        let mut other = demo();
        other.points[0].error *= 2.0;
        assert_ne!(svg, other.svg().unwrap());
        assert_ne!(png, other.png(600, 400).unwrap());
    }

    #[test]
    fn empty_or_non_finite_charts_are_refused_by_name() {
        let dir = std::env::temp_dir().join(format!("quadraster-chart-bad-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let empty = Chart::new("nothing");
        for err in [
            empty.check().unwrap_err(),
            empty.svg().unwrap_err(),
            empty.png(100, 100).unwrap_err(),
            empty.write(dir.join("empty")).unwrap_err(),
        ] {
            let msg = err.to_string();
            assert!(
                msg.contains("\"nothing\"") && msg.contains("no points"),
                "{msg}"
            );
        }
        for (t, e, field) in [
            (f64::NAN, 1.0, "time_ms"),
            (1.0, f64::INFINITY, "error"),
            (f64::NEG_INFINITY, 1.0, "time_ms"),
        ] {
            let mut c = demo();
            c.points.insert(1, pt("broken", "g", t, e));
            let msg = c.write(dir.join("bad")).unwrap_err().to_string();
            assert!(
                msg.contains("point 1 (\"broken\")") && msg.contains(field),
                "{msg}"
            );
            assert!(c.png(100, 100).is_err() && c.svg().is_err());
            // Still drawable, with a note, by the lenient calls.
            assert!(c.to_svg().contains("not drawn"));
        }
        assert!(!dir.exists(), "a refused chart wrote files");
        let msg = demo().png(0, 10).unwrap_err().to_string();
        assert!(msg.contains("chart png width"), "{msg}");
    }

    #[test]
    fn awkward_data_is_drawn_with_notes() {
        let mut c = Chart::new("edge cases");
        c.log_x = true;
        c.log_y = true;
        c.points = vec![
            pt("zero time", "a", 0.0, 0.1),
            pt("negative error", "a", 5.0, -1.0),
            pt("nan", "b", f64::NAN, 0.1),
            pt("inf", "b", 1.0, f64::INFINITY),
            pt("ok", "b", 10.0, 0.01),
        ];
        let notes = c.notes();
        assert_eq!(notes.len(), 3, "{notes:?}");
        assert!(notes[0].contains("\"nan\"") && notes[0].contains("\"inf\""));
        assert!(notes[1].contains("time <= 0") && notes[1].contains("zero time"));
        assert!(notes[2].contains("error <= 0") && notes[2].contains("negative error"));
        let l = layout(&c, 1200, 800);
        assert_eq!(l.marks.len(), 3);
        assert!(l.foot.iter().any(|t| t.contains("Note:")));
        for m in &l.marks {
            assert!(m.x.is_finite() && m.y.is_finite());
            assert!(m.x >= l.plot.x0 && m.x <= l.plot.x1 && m.y >= l.plot.y0 && m.y <= l.plot.y1);
        }
        balanced(&c.to_svg()).unwrap();

        // One point; identical points; nothing at all.
        for pts in [
            vec![pt("only", "g", 3.0, 0.5)],
            vec![pt("same", "g", 3.0, 0.5), pt("same too", "g", 3.0, 0.5)],
            vec![],
            vec![pt("zero", "g", 0.0, 0.0)],
            vec![
                pt("tiny", "g", 1e-300, 1e-300),
                pt("huge", "h", 1e300, 1e300),
            ],
        ] {
            for log in [false, true] {
                let mut c = Chart::new("degenerate");
                c.log_x = log;
                c.log_y = log;
                c.points = pts.clone();
                let l = layout(&c, 1200, 800);
                assert!(
                    l.x_ticks.len() >= 2 && l.y_ticks.len() >= 2,
                    "{pts:?} log {log}"
                );
                let pm = c.to_pixmap(600, 400);
                for m in &l.marks {
                    assert!(m.x.is_finite() && m.y.is_finite());
                }
                assert_eq!(pm.width(), 600);
                balanced(&c.to_svg()).unwrap();
            }
        }
    }

    #[test]
    fn labels_stay_inside_and_apart() {
        let mut c = Chart::new("edges");
        c.points = vec![
            pt(
                "a very long label at the top right corner",
                "g",
                100.0,
                100.0,
            ),
            pt("another long label at the bottom left", "g", 0.0, 0.0),
            pt("top left label", "h", 0.0, 100.0),
            pt("bottom right label", "h", 100.0, 0.0),
        ];
        for i in 0..6 {
            c.points.push(pt(
                &format!("cluster {i}"),
                "k",
                50.0 + f64::from(i) * 0.1,
                50.0,
            ));
        }
        let l = layout(&c, 1200, 800);
        assert_eq!(l.labels.len(), c.points.len());
        for lab in &l.labels {
            let b = lab.bg;
            assert!(
                b.x0 >= l.plot.x0 - 0.01 && b.x1 <= l.plot.x1 + 0.01,
                "{}",
                lab.text
            );
            assert!(
                b.y0 >= l.plot.y0 - 0.01 && b.y1 <= l.plot.y1 + 0.01,
                "{}",
                lab.text
            );
        }
        for (i, a) in l.labels.iter().enumerate() {
            for b in &l.labels[i + 1..] {
                assert_eq!(a.bg.overlap(&b.bg), 0.0, "{} overlaps {}", a.text, b.text);
            }
        }
    }

    #[test]
    fn write_puts_three_files_in_place() {
        let dir = std::env::temp_dir().join(format!("quadraster-chart-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let files = demo().write(dir.join("sub").join("demo.v1")).unwrap();
        let names: Vec<String> = files
            .iter()
            .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["demo.v1.csv", "demo.v1.svg", "demo.v1.png"]);
        let png = image::open(&files[2]).unwrap();
        assert_eq!((png.width(), png.height()), (DEFAULT_WIDTH, DEFAULT_HEIGHT));
        let files = demo().write(&dir).unwrap();
        assert!(files[0].ends_with("chart.csv"));
        let leftovers: Vec<_> = std::fs::read_dir(dir.join("sub"))
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
            .collect();
        assert!(leftovers.is_empty());
        // A file where a directory must be: the error names the path.
        let blocker = dir.join("file");
        std::fs::write(&blocker, b"x").unwrap();
        let err = demo()
            .write(blocker.join("x").join("chart"))
            .unwrap_err()
            .to_string();
        assert!(err.contains(&*blocker.to_string_lossy()), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
