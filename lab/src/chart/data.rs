//! The chart's data, apart from its drawing: CSV written and read back, and the
//! Pareto front.

use std::fmt::Write as _;

use super::ChartPoint;

/// The indices of the points on the Pareto front, by increasing time (then error).
///
/// A point is on the front when no other point is at least as fast and at least as
/// accurate while strictly better in one of the two. Identical points are all on the
/// front (neither beats the other). Points with a NaN or infinite value take no part.
pub fn pareto_front(points: &[ChartPoint]) -> Vec<usize> {
    let finite: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].time_ms.is_finite() && points[i].error.is_finite())
        .collect();
    let dominated = |p: &ChartPoint| {
        finite.iter().any(|&j| {
            let q = &points[j];
            q.time_ms <= p.time_ms
                && q.error <= p.error
                && (q.time_ms < p.time_ms || q.error < p.error)
        })
    };
    let mut front: Vec<usize> = finite
        .iter()
        .copied()
        .filter(|&i| !dominated(&points[i]))
        .collect();
    front.sort_by(|&a, &b| {
        let (p, q) = (&points[a], &points[b]);
        p.time_ms
            .total_cmp(&q.time_ms)
            .then(p.error.total_cmp(&q.error))
            .then(a.cmp(&b))
    });
    front
}

/// The points as CSV: a header `label,group,time_ms,error,pareto`, then one row per
/// point in the given order.
pub(super) fn to_csv(points: &[ChartPoint]) -> String {
    let front = pareto_front(points);
    let mut out = String::from("label,group,time_ms,error,pareto\n");
    for (i, p) in points.iter().enumerate() {
        let _ = writeln!(
            out,
            "{},{},{},{},{}",
            csv_field(&p.label),
            csv_field(&p.group),
            p.time_ms,
            p.error,
            front.contains(&i)
        );
    }
    out
}

/// Reads points back from [`super::Chart::to_csv`]'s output (the `pareto` column, if any, is
/// ignored: it is recomputed). Errors name the line.
pub fn parse_csv(text: &str) -> Result<Vec<ChartPoint>, quadraster::Error> {
    let rows = csv_rows(text).map_err(|m| quadraster::Error::parameter("csv", m))?;
    let mut rows = rows.into_iter();
    match rows.next() {
        Some((_, header))
            if header.len() >= 4 && header[..4] == ["label", "group", "time_ms", "error"] => {}
        _ => {
            return Err(quadraster::Error::parameter(
                "csv line 1",
                "expected the header label,group,time_ms,error[,pareto]",
            ))
        }
    }
    let mut points = Vec::new();
    for (line, row) in rows {
        if row.len() == 1 && row[0].is_empty() {
            continue;
        }
        let name = format!("csv line {line}");
        if row.len() < 4 {
            return Err(quadraster::Error::parameter(
                &name,
                format!("expected at least 4 fields, found {}", row.len()),
            ));
        }
        let number = |field: &str, what: &str| {
            field.trim().parse::<f64>().map_err(|_| {
                quadraster::Error::parameter(&name, format!("{what} {field:?} is not a number"))
            })
        };
        points.push(ChartPoint {
            time_ms: number(&row[2], "time_ms")?,
            error: number(&row[3], "error")?,
            label: row[0].clone(),
            group: row[1].clone(),
        });
    }
    Ok(points)
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Splits CSV text into rows of fields, each with its starting line number.
fn csv_rows(text: &str) -> Result<Vec<(usize, Vec<String>)>, String> {
    let mut rows = Vec::new();
    let (mut row, mut field) = (Vec::new(), String::new());
    let (mut line, mut row_line) = (1usize, 1usize);
    let mut chars = text.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        if quoted {
            match c {
                '"' if chars.peek() == Some(&'"') => {
                    chars.next();
                    field.push('"');
                }
                '"' => quoted = false,
                _ => {
                    if c == '\n' {
                        line += 1;
                    }
                    field.push(c);
                }
            }
            continue;
        }
        match c {
            '"' if field.is_empty() => quoted = true,
            ',' => row.push(std::mem::take(&mut field)),
            '\r' if chars.peek() == Some(&'\n') => {}
            '\n' => {
                row.push(std::mem::take(&mut field));
                rows.push((row_line, std::mem::take(&mut row)));
                line += 1;
                row_line = line;
            }
            _ => field.push(c),
        }
    }
    if quoted {
        return Err(format!("line {row_line}: unterminated quoted field"));
    }
    if !field.is_empty() || !row.is_empty() {
        row.push(field);
        rows.push((row_line, row));
    }
    Ok(rows)
}
