//! A [`Chart`] drawn with plotters: title, axes and ticks, points, the Pareto front,
//! point labels, legend and footnote, the same calls for the SVG and the bitmap.

use std::ops::Range;
use std::sync::OnceLock;

use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::FontStyle;

use super::{pareto_front, Chart, ChartPoint};

/// DejaVu Sans 2.37 (`fonts/LICENSE`): text looks the same on every machine, with no
/// system font lookup.
static FONT_BYTES: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");

/// The name the font is registered under. The SVG writes it as its `font-family`, so
/// the names after the first are the fallbacks of a viewer without DejaVu Sans.
const FONT: &str = "DejaVu Sans, Verdana, Arial, sans-serif";

fn register_font() -> Result<(), String> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err("the bundled font could not be read".to_string())
    }
}

fn font(size: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FONT), size, FontStyle::Normal)
}

/// Width of `text` in pixels at `size`.
fn text_width(text: &str, size: f64) -> f64 {
    font(size)
        .box_size(text)
        .map_or(0.6 * size * text.chars().count() as f64, |(w, _)| {
            f64::from(w)
        })
}

/// Okabe-Ito colours (distinguishable with colour blindness), then two more.
const PALETTE: [(u8, u8, u8); 8] = [
    (0x00, 0x72, 0xB2),
    (0xD5, 0x5E, 0x00),
    (0x00, 0x9E, 0x73),
    (0xCC, 0x79, 0xA7),
    (0xE6, 0x9F, 0x00),
    (0x56, 0xB4, 0xE9),
    (0x6A, 0x3D, 0x9A),
    (0x44, 0x44, 0x44),
];

fn group_colour(group: usize) -> RGBColor {
    let (r, g, b) = PALETTE[group % PALETTE.len()];
    RGBColor(r, g, b)
}

const INK: RGBColor = RGBColor(0x22, 0x22, 0x22);
const GREY: RGBColor = RGBColor(0x55, 0x55, 0x55);

#[derive(Debug, Clone, Copy, PartialEq)]
enum Shape {
    Circle,
    Square,
    Triangle,
    Diamond,
}

fn group_shape(group: usize) -> Shape {
    [
        Shape::Circle,
        Shape::Square,
        Shape::Triangle,
        Shape::Diamond,
    ][group % 4]
}

/// An axis' range in drawing space (log10 of the value on a log axis).
#[derive(Debug, Clone, Copy)]
struct Axis {
    log: bool,
    lo: f64,
    hi: f64,
}

impl Axis {
    /// Where `v` falls, 0 at `lo` to 1 at `hi`; a value <= 0 on a log axis is at 0.
    fn frac(&self, v: f64) -> f64 {
        let t = if self.log {
            if v > 0.0 {
                v.log10()
            } else {
                self.lo
            }
        } else {
            v
        };
        ((t - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0)
    }

    fn from_values(values: &[f64], log: bool) -> Axis {
        let t: Vec<f64> = if log {
            values
                .iter()
                .filter(|v| **v > 0.0)
                .map(|v| v.log10())
                .collect()
        } else {
            values.to_vec()
        };
        if t.is_empty() {
            return Axis {
                log,
                lo: if log { -1.0 } else { 0.0 },
                hi: 1.0,
            };
        }
        let mut lo = t.iter().copied().fold(f64::INFINITY, f64::min);
        let mut hi = t.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if hi - lo <= 1e-9 * lo.abs().max(hi.abs()) || hi - lo < 1e-300 {
            let d = if log {
                0.5
            } else if lo == 0.0 {
                1.0
            } else {
                lo.abs() * 0.1
            };
            lo -= d;
            hi += d;
        }
        let pad = 0.07 * (hi - lo);
        Axis {
            log,
            lo: lo - pad,
            hi: hi + pad,
        }
    }
}

/// An axis with the ticks chosen for it, as a plotters coordinate: values map through
/// [`Axis::frac`] and the mesh's key points are these ticks.
#[derive(Debug, Clone)]
struct Scale {
    axis: Axis,
    /// Position in drawing space and text.
    major: Vec<(f64, String)>,
    minor: Vec<f64>,
}

impl Scale {
    fn value(&self, t: f64) -> f64 {
        if self.axis.log {
            10f64.powf(t)
        } else {
            t
        }
    }
}

impl Ranged for Scale {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let f = self.axis.frac(*value);
        (f64::from(limit.0) + f * f64::from(limit.1 - limit.0)).round() as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor.iter().map(|&t| self.value(t)).collect()
        } else {
            self.major.iter().map(|(t, _)| self.value(*t)).collect()
        }
    }

    fn range(&self) -> Range<f64> {
        self.value(self.axis.lo)..self.value(self.axis.hi)
    }
}

impl ValueFormatter<f64> for Scale {
    fn format_ext(&self, value: &f64) -> String {
        let t = if self.axis.log { value.log10() } else { *value };
        self.major
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .map(|m| m.1.clone())
            .unwrap_or_default()
    }
}

pub(super) struct Prepared {
    groups: Vec<String>,
    group_of: Vec<usize>,
    drawn: Vec<usize>,
    front: Vec<usize>,
    x: Axis,
    y: Axis,
    pub(super) notes: Vec<String>,
}

fn name_list(points: &[ChartPoint], idx: &[usize]) -> String {
    let mut names: Vec<String> = idx
        .iter()
        .take(3)
        .map(|&i| format!("\"{}\"", points[i].label))
        .collect();
    if idx.len() > 3 {
        names.push(format!("and {} more", idx.len() - 3));
    }
    names.join(", ")
}

fn plural(n: usize) -> &'static str {
    if n == 1 {
        "point"
    } else {
        "points"
    }
}

impl Chart {
    pub(super) fn prepare(&self) -> Prepared {
        let pts = &self.points;
        let mut groups: Vec<String> = Vec::new();
        let group_of = pts
            .iter()
            .map(|p| match groups.iter().position(|g| *g == p.group) {
                Some(i) => i,
                None => {
                    groups.push(p.group.clone());
                    groups.len() - 1
                }
            })
            .collect();
        let (drawn, skipped): (Vec<usize>, Vec<usize>) =
            (0..pts.len()).partition(|&i| pts[i].time_ms.is_finite() && pts[i].error.is_finite());
        let mut notes = Vec::new();
        if !skipped.is_empty() {
            notes.push(format!(
                "{} {} with a NaN or infinite value not drawn: {}.",
                skipped.len(),
                plural(skipped.len()),
                name_list(pts, &skipped)
            ));
        }
        let xs: Vec<f64> = drawn.iter().map(|&i| pts[i].time_ms).collect();
        let ys: Vec<f64> = drawn.iter().map(|&i| pts[i].error).collect();
        for (log, vals, what) in [(self.log_x, &xs, "time"), (self.log_y, &ys, "error")] {
            if !log {
                continue;
            }
            let bad: Vec<usize> = drawn
                .iter()
                .zip(vals.iter())
                .filter(|(_, v)| **v <= 0.0)
                .map(|(&i, _)| i)
                .collect();
            if !bad.is_empty() {
                notes.push(format!(
                    "{} {} with {what} <= 0 drawn on the edge of the log axis: {}.",
                    bad.len(),
                    plural(bad.len()),
                    name_list(pts, &bad)
                ));
            }
        }
        Prepared {
            groups,
            group_of,
            front: pareto_front(pts),
            x: Axis::from_values(&xs, self.log_x),
            y: Axis::from_values(&ys, self.log_y),
            drawn,
            notes,
        }
    }
}

// ---------------------------------------------------------------------------------
// Ticks

/// A number for a linear tick `v` on a grid of `step`.
fn format_linear(v: f64, step: f64) -> String {
    if v == 0.0 {
        return "0".to_string();
    }
    let mag = v.abs().log10().floor();
    let step_mag = step.log10().floor();
    if v.abs() >= 1e6 || v.abs() < 1e-4 {
        let digits = (mag - step_mag).clamp(0.0, 6.0) as usize;
        let s = format!("{v:.digits$e}");
        return s;
    }
    let decimals = (-step_mag).clamp(0.0, 9.0) as usize;
    format!("{v:.decimals$}")
}

/// `m` x 10^`d`, without float noise.
fn format_decade(m: u32, d: i32) -> String {
    if !(-4..=6).contains(&d) {
        return format!("{m}e{d}");
    }
    let v = f64::from(m) * 10f64.powi(d);
    let decimals = (-d).max(0) as usize;
    format!("{v:.decimals$}")
}

/// Ticks at 1, 2 or 5 x 10^k, about `n` of them, between `lo` and `hi`.
fn linear_ticks(lo: f64, hi: f64, n: usize) -> Vec<(f64, String)> {
    let raw = (hi - lo) / n.max(1) as f64;
    if !(raw > 0.0 && raw.is_finite()) {
        return Vec::new();
    }
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|k| k * mag)
        .find(|s| *s >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * mag);
    let k0 = (lo / step - 1e-9).ceil();
    let k1 = (hi / step + 1e-9).floor();
    if k1 - k0 >= 1000.0 || k1.is_nan() || k0.is_nan() {
        return Vec::new();
    }
    let mut ticks = Vec::new();
    let mut k = k0;
    while k <= k1 {
        let v = if k == 0.0 { 0.0 } else { k * step };
        ticks.push((v, format_linear(v, step)));
        k += 1.0;
    }
    ticks
}

/// Major ticks (position in drawing space, text) and minor tick positions.
type Ticks = (Vec<(f64, String)>, Vec<f64>);

fn log_ticks(lo: f64, hi: f64, n: usize) -> Ticks {
    let eps = 1e-9;
    let inside = |t: f64| t >= lo - eps && t <= hi + eps;
    let d_lo = lo.floor().clamp(-400.0, 400.0) as i32;
    let d_hi = hi.ceil().clamp(-400.0, 400.0) as i32;
    let decades: Vec<i32> = (d_lo..=d_hi).filter(|d| inside(f64::from(*d))).collect();
    // Within a few decades, as many multiples as the caller lets fit.
    let dense: &[&[u32]] = match decades.len() {
        0..=2 => &[&[1, 2, 3, 4, 5, 6, 7, 8, 9], &[1, 2, 3, 5], &[1, 2, 5]],
        3 => &[&[1, 2, 5]],
        _ => &[],
    };
    for mults in dense {
        if let Some(ticks) = log_multiples(lo, hi, n, mults) {
            return ticks;
        }
    }
    if decades.len() >= 2 {
        let stride = decades.len().div_ceil(n.max(1)).max(1);
        let majors: Vec<(f64, String)> = decades
            .iter()
            .step_by(stride)
            .map(|&d| (f64::from(d), format_decade(1, d)))
            .collect();
        let mut minors = Vec::new();
        if stride == 1 && decades.len() <= 12 {
            for d in d_lo..d_hi {
                for m in 2..=9u32 {
                    let t = f64::from(d) + f64::from(m).log10();
                    if inside(t) {
                        minors.push(t);
                    }
                }
            }
        } else if stride > 1 {
            minors = decades
                .iter()
                .enumerate()
                .filter(|(i, _)| i % stride != 0)
                .map(|(_, &d)| f64::from(d))
                .collect();
        }
        return (majors, minors);
    }
    for mults in [&[1u32, 2, 5][..], &[1, 3]] {
        if let Some(ticks) = log_multiples(lo, hi, n, mults) {
            return ticks;
        }
    }
    let majors = linear_ticks(10f64.powf(lo), 10f64.powf(hi), n)
        .into_iter()
        .filter(|(v, _)| *v > 0.0)
        .map(|(v, s)| (v.log10(), s))
        .filter(|(t, _)| inside(*t))
        .collect();
    (majors, Vec::new())
}

/// Majors at `mults` x 10^k, the other multiples minor; `None` unless 2..=n majors.
fn log_multiples(lo: f64, hi: f64, n: usize, mults: &[u32]) -> Option<Ticks> {
    let eps = 1e-9;
    let inside = |t: f64| t >= lo - eps && t <= hi + eps;
    let mut majors = Vec::new();
    let mut minors = Vec::new();
    let d_lo = lo.floor().clamp(-400.0, 400.0) as i32;
    let d_hi = hi.ceil().clamp(-400.0, 400.0) as i32;
    for d in d_lo..=d_hi {
        for m in 1..=9u32 {
            let t = f64::from(d) + f64::from(m).log10();
            if !inside(t) {
                continue;
            }
            if mults.contains(&m) {
                majors.push((t, format_decade(m, d)));
            } else {
                minors.push(t);
            }
        }
    }
    (majors.len() >= 2 && majors.len() <= n.max(2)).then_some((majors, minors))
}

fn axis_ticks(axis: &Axis, n: usize) -> Ticks {
    if axis.log {
        log_ticks(axis.lo, axis.hi, n)
    } else {
        (linear_ticks(axis.lo, axis.hi, n), Vec::new())
    }
}

/// The most ticks (up to `len / min_spacing`) whose labels keep `gap` apart, where
/// `size` is a label's extent along the axis.
fn fitted_ticks(
    axis: &Axis,
    len: f64,
    min_spacing: f64,
    size: impl Fn(&str) -> f64,
    gap: f64,
) -> Ticks {
    let most = ((len / min_spacing).floor().max(0.0) as usize).clamp(2, 20);
    let mut last = (Vec::new(), Vec::new());
    for n in (2..=most).rev() {
        let ticks = axis_ticks(axis, n);
        let fits = ticks.0.windows(2).all(|w| {
            let px = (w[1].0 - w[0].0).abs() / (axis.hi - axis.lo) * len;
            px >= (size(&w[0].1) + size(&w[1].1)) / 2.0 + gap
        });
        if fits {
            return ticks;
        }
        last = ticks;
    }
    if last.0.len() > 2 {
        // Nothing fits: keep the ends, which at least name the range.
        let first = last.0[0].clone();
        let end = last.0[last.0.len() - 1].clone();
        last.0 = vec![first, end];
    }
    last
}

// ---------------------------------------------------------------------------------
// Point labels

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Box2 {
    pub(super) x0: f64,
    pub(super) y0: f64,
    pub(super) x1: f64,
    pub(super) y1: f64,
}

impl Box2 {
    pub(super) fn overlap(&self, o: &Box2) -> f64 {
        let w = self.x1.min(o.x1) - self.x0.max(o.x0);
        let h = self.y1.min(o.y1) - self.y0.max(o.y0);
        if w > 0.0 && h > 0.0 {
            w * h
        } else {
            0.0
        }
    }
    fn area(&self) -> f64 {
        (self.x1 - self.x0) * (self.y1 - self.y0)
    }
    fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }
    /// Shifted the least to lie inside `o` (left/top win when it is too big).
    fn shifted_inside(&self, o: &Box2) -> Box2 {
        let dx = if self.x1 > o.x1 { o.x1 - self.x1 } else { 0.0 };
        let dx = if self.x0 + dx < o.x0 {
            o.x0 - self.x0
        } else {
            dx
        };
        let dy = if self.y1 > o.y1 { o.y1 - self.y1 } else { 0.0 };
        let dy = if self.y0 + dy < o.y0 {
            o.y0 - self.y0
        } else {
            dy
        };
        Box2 {
            x0: self.x0 + dx,
            y0: self.y0 + dy,
            x1: self.x1 + dx,
            y1: self.y1 + dy,
        }
    }
}

/// A drawn point, in pixels.
pub(super) struct Mark {
    pub(super) x: f64,
    pub(super) y: f64,
    pub(super) index: usize,
    group: usize,
    pareto: bool,
}

pub(super) struct Label {
    pub(super) text: String,
    /// The white box behind the text.
    pub(super) bg: Box2,
    /// From the point to the box, when the label had to move away.
    leader: Option<[f64; 4]>,
}

/// Places each mark's label: Pareto points first, then by x; at the first candidate
/// position around the point that touches no other label, marker or the front line,
/// else the least bad one, moving further out (with a leader line) when the near ones
/// are taken; always inside the plot.
fn place_labels(
    pts: &[ChartPoint],
    marks: &[Mark],
    front: &[(f64, f64)],
    plot: Box2,
    size: f64,
    r: f64,
) -> Vec<Label> {
    let pad = 0.2 * size;
    let h = 1.15 * size + 2.0 * pad;
    let obstacles: Vec<Box2> = marks
        .iter()
        .map(|m| {
            let e = if m.pareto { 1.6 * r } else { r } + 1.0;
            Box2 {
                x0: m.x - e,
                y0: m.y - e,
                x1: m.x + e,
                y1: m.y + e,
            }
        })
        .collect();
    // Samples along the front line, to keep labels off it.
    let mut front_samples = Vec::new();
    for w in front.windows(2) {
        let (dx, dy) = (w[1].0 - w[0].0, w[1].1 - w[0].1);
        let n = ((dx.hypot(dy) / (0.2 * size)).ceil() as usize).clamp(1, 2000);
        for k in 0..=n {
            let f = k as f64 / n as f64;
            front_samples.push((w[0].0 + f * dx, w[0].1 + f * dy));
        }
    }
    let mut order: Vec<usize> = (0..marks.len()).collect();
    order.sort_by(|&a, &b| {
        (!marks[a].pareto)
            .cmp(&!marks[b].pareto)
            .then(marks[a].x.total_cmp(&marks[b].x))
            .then(a.cmp(&b))
    });
    let mut placed: Vec<Option<Label>> = (0..marks.len()).map(|_| None).collect();
    let mut taken: Vec<Box2> = Vec::new();
    for &k in &order {
        let m = &marks[k];
        let label = &pts[m.index].label;
        if label.is_empty() {
            continue;
        }
        let w = text_width(label, size) + 2.0 * pad;
        let mut best: Option<(f64, Box2, usize)> = None;
        'rings: for ring in 0..5 {
            let g = 1.6 * r + 0.15 * size + ring as f64 * 1.2 * h;
            let d = g * std::f64::consts::FRAC_1_SQRT_2;
            let candidates = [
                (m.x + g, m.y - h / 2.0),
                (m.x - g - w, m.y - h / 2.0),
                (m.x + d, m.y - d - h),
                (m.x + d, m.y + d),
                (m.x - d - w, m.y - d - h),
                (m.x - d - w, m.y + d),
                (m.x - w / 2.0, m.y - g - h),
                (m.x - w / 2.0, m.y + g),
            ];
            for (x0, y0) in candidates {
                let b = Box2 {
                    x0,
                    y0,
                    x1: x0 + w,
                    y1: y0 + h,
                };
                let outside = b.area() - b.overlap(&plot);
                let hits: f64 = taken
                    .iter()
                    .chain(obstacles.iter())
                    .map(|o| b.overlap(o))
                    .sum();
                let line = front_samples
                    .iter()
                    .filter(|(x, y)| b.contains(*x, *y))
                    .count() as f64;
                // Later rings cost a little, so a slightly covered near spot can win
                // over a clear one far away only when the far one is also covered.
                let cost = hits + 4.0 * outside + 0.3 * line * size;
                if cost == 0.0 {
                    best = Some((0.0, b, ring));
                    break 'rings;
                }
                let cost = cost + ring as f64 * h * h;
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, b, ring));
                }
            }
        }
        let Some((_, b, ring)) = best else { continue };
        let b = b.shifted_inside(&plot);
        let leader = if ring > 0 {
            let (cx, cy) = (m.x.clamp(b.x0, b.x1), m.y.clamp(b.y0, b.y1));
            let (dx, dy) = (cx - m.x, cy - m.y);
            let len = dx.hypot(dy);
            (len > 1.6 * r + 3.0).then(|| {
                let f = (1.6 * r) / len;
                [m.x + dx * f, m.y + dy * f, cx, cy]
            })
        } else {
            None
        };
        taken.push(b);
        placed[k] = Some(Label {
            text: label.clone(),
            bg: b,
            leader,
        });
    }
    placed.into_iter().flatten().collect()
}

/// Greedy word wrap to lines at most `max_w` pixels wide (a longer word keeps a line
/// to itself).
fn wrap(text: &str, max_w: f64, size: f64) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        let longer = if line.is_empty() {
            word.to_string()
        } else {
            format!("{line} {word}")
        };
        if !line.is_empty() && text_width(&longer, size) > max_w {
            lines.push(std::mem::replace(&mut line, word.to_string()));
        } else {
            line = longer;
        }
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

// ---------------------------------------------------------------------------------
// Drawing

/// What was drawn where, in pixels (for the tests).
#[cfg_attr(not(test), allow(dead_code))]
pub(super) struct Drawn {
    pub(super) plot: Box2,
    pub(super) marks: Vec<Mark>,
    pub(super) labels: Vec<Label>,
    pub(super) x_ticks: Vec<String>,
    pub(super) y_ticks: Vec<String>,
    pub(super) foot: Vec<String>,
}

/// Text and line sizes relative to a 1200 x 800 chart.
fn scale_of(width: u32, height: u32) -> f64 {
    (f64::from(width) / 1200.0)
        .min(f64::from(height) / 800.0)
        .clamp(0.5, 4.0)
}

fn marker<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    shape: Shape,
    (x, y): (i32, i32),
    r: f64,
    colour: RGBColor,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let style = colour.filled();
    let at = |dx: f64, dy: f64| (x + dx.round() as i32, y + dy.round() as i32);
    match shape {
        Shape::Circle => root.draw(&Circle::new((x, y), r.round() as i32, style)),
        Shape::Square => {
            let a = 0.85 * r;
            root.draw(&Rectangle::new([at(-a, -a), at(a, a)], style))
        }
        Shape::Triangle => {
            let a = 1.2 * r;
            root.draw(&Polygon::new(
                vec![at(0.0, -a), at(0.87 * a, 0.5 * a), at(-0.87 * a, 0.5 * a)],
                style,
            ))
        }
        Shape::Diamond => {
            let a = 1.2 * r;
            root.draw(&Polygon::new(
                vec![at(0.0, -a), at(a, 0.0), at(0.0, a), at(-a, 0.0)],
                style,
            ))
        }
    }
}

/// Draws `chart` on `root` with text and lines scaled by `s` (1 at 1200 x 800).
/// `bitmap` moves top-anchored text down to where an SVG viewer puts it.
fn draw<DB: DrawingBackend>(
    chart: &Chart,
    root: &DrawingArea<DB, Shift>,
    s: f64,
    bitmap: bool,
) -> Result<Drawn, String> {
    fn err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> String {
        format!("drawing failed: {e}")
    }
    let p = chart.prepare();
    let pts = &chart.points;
    let (w, h) = root.dim_in_pixel();
    let (w, h) = (f64::from(w), f64::from(h));
    root.fill(&WHITE).map_err(err)?;

    let fs = 17.0 * s;
    let fs_title = 24.0 * s;
    let fs_desc = 18.0 * s;
    let fs_foot = 14.5 * s;
    let m = 16.0 * s;
    let line = |width: f64| ((width * s).round() as u32).max(1);
    // ab_glyph puts a top-anchored text's baseline half its size down, SVG viewers
    // 0.76 em down: the bitmap's own text moves down to match.
    let drop = |size: f64| if bitmap { 0.12 * size } else { 0.0 };
    let text = |t: &str, x: f64, y: f64, size: f64, colour: &RGBColor| {
        root.draw(&Text::new(
            t.to_string(),
            (x.round() as i32, (y + drop(size)).round() as i32),
            font(size).color(colour),
        ))
        .map_err(err)
    };

    // Title, smaller when it would not fit.
    let mut top = m;
    if !chart.title.trim().is_empty() {
        let mut size = fs_title;
        while size > fs && text_width(&chart.title, size) > w - 2.0 * m {
            size -= 0.5 * s;
        }
        let tw = text_width(&chart.title, size);
        text(&chart.title, ((w - tw) / 2.0).max(m), top, size, &INK)?;
        top += 1.45 * size;
    }

    // Bottom: legend rows, then the footnote and notes.
    let slot = 1.9 * fs;
    let mut entries: Vec<(Option<usize>, String)> = p
        .groups
        .iter()
        .enumerate()
        .map(|(i, g)| {
            let name = if g.is_empty() { "(no group)" } else { g };
            (Some(i), name.to_string())
        })
        .collect();
    if !p.front.is_empty() {
        entries.push((None, "Pareto front".to_string()));
    }
    let mut legend = Vec::new();
    let (mut row, mut x) = (0usize, m);
    for (kind, name) in entries {
        let iw = slot + text_width(&name, fs);
        if x > m && x + iw > w - m {
            row += 1;
            x = m;
        }
        legend.push((row, x, kind, name));
        x += iw + 1.4 * fs;
    }
    let legend_rows = if legend.is_empty() { 0 } else { row + 1 };
    let legend_h = 1.55 * fs;
    let mut foot_src: Vec<String> = Vec::new();
    if !chart.footnote.trim().is_empty() {
        foot_src.push(chart.footnote.clone());
    }
    foot_src.extend(p.notes.iter().map(|n| format!("Note: {n}")));
    let foot: Vec<String> = foot_src
        .iter()
        .flat_map(|t| wrap(t, w - 2.0 * m, fs_foot))
        .collect();
    let foot_h = 1.35 * fs_foot;
    let bottom = (h
        - m
        - foot.len() as f64 * foot_h
        - legend_rows as f64 * legend_h
        - if legend_rows > 0 { 0.3 * fs } else { 0.0 })
    .max(top + 60.0 * s);

    // Axes: the y ticks decide the left label area, then the x ticks fit the rest.
    let tick = (5.0 * s).round().max(1.0);
    let x_area = 2.0 * tick
        + 1.1 * fs
        + if chart.x_label.is_empty() {
            0.0
        } else {
            0.3 * fs + 1.05 * fs_desc
        };
    let top_margin = 0.6 * fs;
    let plot_h = (bottom - top - x_area - top_margin).max(10.0);
    let (y_major, y_minor) = fitted_ticks(&p.y, plot_h, 2.4 * fs, |_| fs, 0.6 * fs);
    let y_tick_w = y_major
        .iter()
        .map(|(_, t)| text_width(t, fs))
        .fold(0.0, f64::max);
    let y_area = 2.0 * tick
        + y_tick_w
        + if chart.y_label.is_empty() {
            0.0
        } else {
            0.3 * fs + 1.15 * fs_desc
        };
    let right = 2.0 * fs;
    let plot_w = (w - m - y_area - right).max(10.0);
    let (x_major, x_minor) = fitted_ticks(&p.x, plot_w, 6.0 * fs, |t| text_width(t, fs), 1.5 * fs);
    let x_ticks: Vec<String> = x_major.iter().map(|t| t.1.clone()).collect();
    let y_ticks: Vec<String> = y_major.iter().map(|t| t.1.clone()).collect();
    let xs = Scale {
        axis: p.x,
        major: x_major,
        minor: x_minor,
    };
    let ys = Scale {
        axis: p.y,
        major: y_major,
        minor: y_minor,
    };

    let area = root.clone().shrink(
        (0, top.round() as i32),
        (w as u32, (bottom - top).round().max(1.0) as u32),
    );
    let mut cc = ChartBuilder::on(&area)
        .margin_left(m.round() as u32)
        .margin_right(right.round() as u32)
        .margin_top(top_margin.round() as u32)
        .x_label_area_size(x_area.round() as u32)
        .y_label_area_size(y_area.round() as u32)
        .build_cartesian_2d(xs, ys)
        .map_err(err)?;
    {
        let mut mesh = cc.configure_mesh();
        mesh.label_style(font(fs).color(&INK))
            .axis_desc_style(font(fs_desc).color(&INK))
            .bold_line_style(RGBColor(0, 0, 0).mix(0.13).stroke_width(line(1.0)))
            .light_line_style(RGBColor(0, 0, 0).mix(0.05).stroke_width(line(1.0)))
            .axis_style(GREY.stroke_width(line(1.0)))
            .set_all_tick_mark_size(tick as i32);
        if !chart.x_label.is_empty() {
            mesh.x_desc(chart.x_label.clone());
        }
        if !chart.y_label.is_empty() {
            mesh.y_desc(chart.y_label.clone());
        }
        mesh.draw().map_err(err)?;
    }
    let (px, py) = cc.plotting_area().get_pixel_range();
    let plot = Box2 {
        x0: f64::from(px.start),
        y0: f64::from(py.start),
        x1: f64::from(px.end - 1),
        y1: f64::from(py.end - 1),
    };
    root.draw(&Rectangle::new(
        [(px.start, py.start), (px.end - 1, py.end - 1)],
        GREY.mix(0.7).stroke_width(line(1.0)),
    ))
    .map_err(err)?;

    // Points, the front through its points, rings round them.
    let marks: Vec<Mark> = p
        .drawn
        .iter()
        .map(|&i| {
            let (x, y) = cc.backend_coord(&(pts[i].time_ms, pts[i].error));
            Mark {
                x: f64::from(x),
                y: f64::from(y),
                index: i,
                group: p.group_of[i],
                pareto: p.front.contains(&i),
            }
        })
        .collect();
    let pixel = |x: f64, y: f64| (x.round() as i32, y.round() as i32);
    let front: Vec<(f64, f64)> = p
        .front
        .iter()
        .filter_map(|&i| marks.iter().find(|m| m.index == i).map(|m| (m.x, m.y)))
        .collect();
    let r = 5.0 * s;
    let ring = 1.65 * r;
    let ring_style = INK.stroke_width(line(1.6));
    if front.len() > 1 {
        root.draw(&DashedPathElement::new(
            front.iter().map(|&(x, y)| pixel(x, y)).collect::<Vec<_>>(),
            (7.0 * s).round() as u32,
            (5.0 * s).round() as u32,
            INK.mix(0.75).stroke_width(line(1.6)),
        ))
        .map_err(err)?;
    }
    let labels = place_labels(pts, &marks, &front, plot, fs, r);
    for l in &labels {
        if let Some([x0, y0, x1, y1]) = l.leader {
            root.draw(&PathElement::new(
                vec![pixel(x0, y0), pixel(x1, y1)],
                GREY.mix(0.8).stroke_width(line(1.0)),
            ))
            .map_err(err)?;
        }
    }
    for mk in marks.iter().filter(|mk| mk.pareto) {
        let c = pixel(mk.x, mk.y);
        root.draw(&Circle::new(c, ring.round() as i32, WHITE.filled()))
            .map_err(err)?;
        root.draw(&Circle::new(c, ring.round() as i32, ring_style))
            .map_err(err)?;
    }
    for mk in &marks {
        let (shape, colour) = (group_shape(mk.group), group_colour(mk.group));
        marker(root, shape, pixel(mk.x, mk.y), r, colour).map_err(err)?;
    }
    let pad = 0.2 * fs;
    for l in &labels {
        let b = l.bg;
        root.draw(&Rectangle::new(
            [pixel(b.x0, b.y0), pixel(b.x1, b.y1)],
            WHITE.mix(0.85).filled(),
        ))
        .map_err(err)?;
        text(&l.text, b.x0 + pad, b.y0 + pad, fs, &INK)?;
    }

    // Legend and footnote.
    let legend_top = bottom + 0.3 * fs;
    for (row, x, kind, name) in &legend {
        let row_top = legend_top + *row as f64 * legend_h;
        let c = pixel(x + 0.7 * fs, row_top + 0.5 * fs);
        match kind {
            Some(g) => marker(root, group_shape(*g), c, r, group_colour(*g)).map_err(err)?,
            None => {
                root.draw(&Circle::new(c, ring.round() as i32, ring_style))
                    .map_err(err)?;
            }
        }
        text(name, x + slot, row_top, fs, &INK)?;
    }
    let foot_top = legend_top + legend_rows as f64 * legend_h;
    for (i, l) in foot.iter().enumerate() {
        text(l, m, foot_top + i as f64 * foot_h, fs_foot, &GREY)?;
    }

    Ok(Drawn {
        plot,
        marks,
        labels,
        x_ticks,
        y_ticks,
        foot,
    })
}

/// The chart as an SVG document of `width` x `height`, and what was drawn where.
pub(super) fn svg(chart: &Chart, width: u32, height: u32) -> Result<(String, Drawn), String> {
    register_font()?;
    let mut out = String::new();
    let drawn = {
        let root = SVGBackend::with_string(&mut out, (width, height)).into_drawing_area();
        let drawn = draw(chart, &root, scale_of(width, height), false)?;
        root.present().map_err(|e| format!("drawing failed: {e}"))?;
        drawn
    };
    Ok((out, drawn))
}

/// Drawn at twice the size and averaged down, for smooth lines and markers.
const SUPERSAMPLE: u32 = 2;

/// The chart as `width` x `height` RGB8 pixels, rows top to bottom.
pub(super) fn rgb(chart: &Chart, width: u32, height: u32) -> Result<Vec<u8>, String> {
    register_font()?;
    let k = SUPERSAMPLE;
    let (w2, h2) = (width * k, height * k);
    let mut big = vec![255u8; w2 as usize * h2 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut big, (w2, h2)).into_drawing_area();
        draw(chart, &root, scale_of(width, height) * f64::from(k), true)?;
        root.present().map_err(|e| format!("drawing failed: {e}"))?;
    }
    let (w, k) = (width as usize, k as usize);
    let mut out = vec![0u8; w * height as usize * 3];
    for (i, px) in out.chunks_exact_mut(3).enumerate() {
        let (x, y) = (i % w, i / w);
        for (c, v) in px.iter_mut().enumerate() {
            let mut sum = 0u32;
            for dy in 0..k {
                let row = (y * k + dy) * w * k;
                for dx in 0..k {
                    sum += u32::from(big[(row + x * k + dx) * 3 + c]);
                }
            }
            let n = (k * k) as u32;
            *v = ((sum + n / 2) / n) as u8;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::coord::ranged1d::{BoldPoints, LightPoints};

    #[test]
    fn ticks_read_well() {
        assert_eq!(format_decade(1, -3), "0.001");
        assert_eq!(format_decade(5, 2), "500");
        assert_eq!(format_decade(1, 6), "1000000");
        assert_eq!(format_decade(1, 7), "1e7");
        let t: Vec<String> = linear_ticks(0.0, 1.0, 5).into_iter().map(|t| t.1).collect();
        assert_eq!(t, ["0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        let t: Vec<String> = linear_ticks(-3.0, 12.0, 4)
            .into_iter()
            .map(|t| t.1)
            .collect();
        assert_eq!(t, ["0", "5", "10"]);
        let (major, minor) = log_ticks(-2.2, 1.3, 10);
        let labels: Vec<&str> = major.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["0.01", "0.1", "1", "10"]);
        assert!(!minor.is_empty());
        // Three decades: 1, 2 and 5 when there is room, else the decades.
        let (major, _) = log_ticks(-0.4, 2.3, 10);
        let labels: Vec<&str> = major.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["0.5", "1", "2", "5", "10", "20", "50", "100"]);
        let (major, _) = log_ticks(-0.4, 2.3, 4);
        let labels: Vec<&str> = major.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["1", "10", "100"]);
        for (n, want) in [
            (10, &["2", "3", "4", "5", "6", "7"][..]),
            (3, &["2", "3", "5"]),
            (2, &["2", "5"]),
        ] {
            let (major, _) = log_ticks(0.1, 0.9, n);
            let labels: Vec<&str> = major.iter().map(|t| t.1.as_str()).collect();
            assert_eq!(labels, want, "{n} ticks at most");
        }
    }

    #[test]
    fn the_scale_maps_and_names_its_ticks() {
        let axis = Axis::from_values(&[1.0, 1000.0], true);
        let (major, minor) = axis_ticks(&axis, 5);
        let s = Scale { axis, major, minor };
        let limit = (100, 900);
        let (lo, hi) = (s.map(&1.0, limit), s.map(&1000.0, limit));
        assert!(lo > 100 && hi < 900 && lo < hi, "{lo} {hi}");
        // Log: 10 sits a third of the way from 1 to 1000.
        let ten = s.map(&10.0, limit);
        assert!((f64::from(ten - lo) - f64::from(hi - lo) / 3.0).abs() <= 1.0);
        assert_eq!(s.map(&-5.0, limit), 100, "<= 0 on a log axis: the edge");
        let points = s.key_points(BoldPoints(10));
        let names: Vec<String> = points.iter().map(|v| s.format_ext(v)).collect();
        assert_eq!(names, ["1", "10", "100", "1000"]);
        assert!(s.key_points(LightPoints::new(10, 100)).len() > 10);
    }
}
