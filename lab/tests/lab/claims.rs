//! The claims check: every figure the documents state names its source, and the source
//! holds it (docs/testing.md, "The claims check").
//!
//! The documents are README.md, docs/*.md, crosscheck/README.md, lab/README.md and the
//! module docs (`//!` lines) of src/, lab/src, cli/src and crosscheck/src. Each has a
//! claims file `docs/claims/<path, '/' replaced by '-'>.toml` (only where it states a
//! figure). The check reads files only: no rendering.

use crate::common;

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

use toml::{Table, Value};

/// A figure found in a document: a number with a decimal point, an exponent or a unit.
#[derive(Debug, Clone, PartialEq)]
struct Figure {
    /// Document path relative to the root.
    doc: String,
    /// 1-based line.
    line: usize,
    /// The figure as the document shows it: number, optional space, unit.
    text: String,
    /// The number alone, as shown.
    number: String,
    /// The whole line (after code spans and links were blanked).
    line_text: String,
}

/// Units that make an integer a figure (a measurement), longest first so `ms` wins over
/// `s`. A unit must end at a non-alphanumeric character.
const UNITS: &[&str] = &[
    "GFLOP/s", "GB/s", "GiB", "MiB", "KiB", "MB", "GB", "kB", "KB", "ms", "µs", "us", "ns", "%",
    "x", "s",
];

/// Words before a number that make it a reference, not a figure (an equation, a section,
/// a version): the number is exempt by rule.
const REFERENCE_WORDS: &[&str] = &[
    "eq. ",
    "Eq. ",
    "eqs. ",
    "Eqs. ",
    "equation ",
    "Equation ",
    "section ",
    "Section ",
    "sec. ",
    "Sec. ",
    "§",
    "Table ",
    "table ",
    "Fig. ",
    "fig. ",
    "Figure ",
    "figure ",
    "version ",
    "Listing ",
    "listing ",
    "Algorithm ",
    "algorithm ",
    "chapter ",
    "Chapter ",
];

/// The documents under the check, relative to the root.
fn documents(root: &Path) -> Vec<String> {
    let mut docs = vec!["README.md".to_string()];
    let mut md: Vec<String> = fs::read_dir(root.join("docs"))
        .map(|dir| {
            dir.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".md"))
                .map(|n| format!("docs/{n}"))
                .collect()
        })
        .unwrap_or_default();
    md.sort();
    docs.extend(md);
    docs.push("crosscheck/README.md".into());
    docs.push("lab/README.md".into());
    for dir in ["src", "lab/src", "cli/src", "crosscheck/src"] {
        let mut rs = Vec::new();
        collect_rs(root, &root.join(dir), &mut rs);
        rs.sort();
        docs.extend(rs);
    }
    docs.retain(|d| root.join(d).is_file());
    docs
}

fn collect_rs(root: &Path, dir: &Path, out: &mut Vec<String>) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for e in entries.filter_map(|e| e.ok()) {
        let p = e.path();
        if p.is_dir() {
            collect_rs(root, &p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(rel(root, &p));
        }
    }
}

fn rel(root: &Path, p: &Path) -> String {
    p.strip_prefix(root)
        .unwrap_or(p)
        .to_string_lossy()
        .replace('\\', "/")
}

/// The claims file of a document.
fn claims_path(doc: &str) -> String {
    format!("docs/claims/{}.toml", doc.replace('/', "-"))
}

/// The lines of a document that the scan reads, with their 1-based numbers: for
/// markdown every line outside fenced code blocks tagged with a language (an untagged
/// or `text` block is sample output and is read); for Rust the `//!` lines outside code
/// blocks other than `text` ones (an untagged rustdoc block is Rust).
fn prose_lines(doc: &str, text: &str) -> Vec<(usize, String)> {
    let rust = doc.ends_with(".rs");
    let mut out = Vec::new();
    let mut fence: Option<bool> = None; // Some(read) inside a fence
    for (i, raw) in text.lines().enumerate() {
        let line = if rust {
            let t = raw.trim_start();
            match t.strip_prefix("//!") {
                Some(rest) => rest.to_string(),
                None => continue,
            }
        } else {
            raw.to_string()
        };
        let t = line.trim_start();
        if let Some(info) = t.strip_prefix("```") {
            fence = match fence {
                Some(_) => None,
                None => {
                    let info = info.trim();
                    // In rustdoc an untagged block is Rust.
                    Some(info == "text" || (info.is_empty() && !rust))
                }
            };
            continue;
        }
        if fence == Some(false) {
            continue;
        }
        out.push((i + 1, line));
    }
    out
}

/// Blanks what the scan skips on a line: inline code spans (outside sample-output
/// blocks these are commands, flags and identifiers), URLs and markdown link targets.
fn blank_skipped(line: &str) -> String {
    let mut s: Vec<char> = line.chars().collect();
    // Code spans.
    let mut i = 0;
    while i < s.len() {
        if s[i] == '`' {
            if let Some(j) = (i + 1..s.len()).find(|&j| s[j] == '`') {
                for c in &mut s[i..=j] {
                    *c = ' ';
                }
                i = j + 1;
                continue;
            }
        }
        i += 1;
    }
    let mut out: String = s.into_iter().collect();
    // URLs and link targets.
    for start in ["https://", "http://", "](", "<http"] {
        while let Some(p) = out.find(start) {
            let end = out[p..]
                .find(|c: char| c.is_whitespace() || c == ')' || c == '>')
                .map(|e| p + e.max(start.len()))
                .unwrap_or(out.len());
            let blank = " ".repeat(out[p..end].chars().count());
            out.replace_range(p..end, &blank);
        }
    }
    out
}

/// The figures on one line. A figure is a number (digits, optionally `.digits`,
/// optionally an exponent `e-4`) that has a decimal point or an exponent or is followed
/// (directly or after one space) by a unit of [`UNITS`]. Not figures, by rule: a number
/// inside a word or identifier (`avx2`, `f32x8`), a dimension `WxH` (`1920x1080`,
/// `2x2`), a dotted version (`0.30.1`), and a number after one of [`REFERENCE_WORDS`].
fn scan_line(line: &str) -> Vec<(String, String)> {
    let c: Vec<char> = line.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < c.len() {
        if !c[i].is_ascii_digit()
            || (i > 0 && (c[i - 1].is_alphanumeric() || c[i - 1] == '_' || c[i - 1] == '.'))
        {
            i += 1;
            continue;
        }
        let start = i;
        while i < c.len() && c[i].is_ascii_digit() {
            i += 1;
        }
        let mut decimal = false;
        if i + 1 < c.len() && c[i] == '.' && c[i + 1].is_ascii_digit() {
            i += 1;
            while i < c.len() && c[i].is_ascii_digit() {
                i += 1;
            }
            decimal = true;
        }
        // A dotted version: 1.2.3.
        if decimal && i + 1 < c.len() && c[i] == '.' && c[i + 1].is_ascii_digit() {
            while i < c.len() && (c[i].is_ascii_digit() || c[i] == '.') {
                i += 1;
            }
            continue;
        }
        let mut exponent = false;
        if i + 1 < c.len() && (c[i] == 'e' || c[i] == 'E') {
            let mut j = i + 1;
            if j < c.len() && (c[j] == '-' || c[j] == '+') {
                j += 1;
            }
            if j < c.len() && c[j].is_ascii_digit() {
                while j < c.len() && c[j].is_ascii_digit() {
                    j += 1;
                }
                i = j;
                exponent = true;
            }
        }
        let number: String = c[start..i].iter().collect();
        // Inside an identifier (`f32x8`, `3d`) or a dimension (`1920x1080`, `2x2`).
        let rest: String = c[i..].iter().collect();
        if rest.starts_with('x') && rest[1..].starts_with(|ch: char| ch.is_ascii_digit()) {
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == 'x') {
                i += 1;
            }
            continue;
        }
        let mut unit = None;
        for gap in ["", " "] {
            if !rest.starts_with(gap) {
                continue;
            }
            let after = &rest[gap.len()..];
            if let Some(u) = UNITS.iter().find(|u| {
                after.starts_with(*u)
                    && !after[u.len()..].starts_with(|ch: char| ch.is_alphanumeric() || ch == '_')
            }) {
                // `x` needs no gap: "4 x" is a product, not a factor.
                if !(gap == " " && *u == "x") {
                    unit = Some(format!("{gap}{u}"));
                    break;
                }
            }
        }
        if unit.is_none()
            && !decimal
            && !exponent
            && rest.starts_with(|ch: char| ch.is_alphabetic() || ch == '_')
        {
            // `3d`, `8bit`: part of a word.
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            continue;
        }
        let before: String = c[..start].iter().collect();
        // `Apache-2.0`, `HTTP/1.1`: a name's version.
        let named = (before.ends_with('-') || before.ends_with('/'))
            && before[..before.len() - 1].ends_with(|ch: char| ch.is_alphabetic());
        let reference = named
            || REFERENCE_WORDS.iter().any(|w| {
                // A whole word: "table 3", not "portable 3".
                before.ends_with(w)
                    && !before[..before.len() - w.len()].ends_with(|ch: char| ch.is_alphanumeric())
            })
            || before.ends_with("(eq. ")
            || before.ends_with('#');
        if reference {
            continue;
        }
        // The first end of a range `134-137 ms` is a figure like the second.
        let range_start = !decimal
            && !exponent
            && unit.is_none()
            && rest.starts_with('-')
            && scan_line(&rest[1..]).first().is_some_and(|(t, _)| {
                rest[1..].starts_with(t.as_str()) && t.contains(|ch: char| !ch.is_ascii_digit())
            });
        if decimal || exponent || unit.is_some() || range_start {
            let text = match &unit {
                Some(u) => format!("{number}{u}"),
                None => number.clone(),
            };
            i += unit.as_ref().map_or(0, |u| u.chars().count());
            out.push((text, number));
        }
    }
    out
}

fn scan(doc: &str, text: &str) -> Vec<Figure> {
    let mut figs = Vec::new();
    for (line, raw) in prose_lines(doc, text) {
        let blanked = blank_skipped(&raw);
        for (text, number) in scan_line(&blanked) {
            figs.push(Figure {
                doc: doc.to_string(),
                line,
                text,
                number,
                line_text: raw.clone(),
            });
        }
    }
    figs
}

/// Reads files below a root, remembering which ones it read (the tests copy those).
struct Tree {
    root: PathBuf,
    read: BTreeSet<String>,
}

impl Tree {
    fn read(&mut self, path: &str) -> Result<String, String> {
        self.read.insert(path.to_string());
        fs::read_to_string(self.root.join(path)).map_err(|e| format!("cannot read {path}: {e}"))
    }
}

/// The first number in a string (a table cell such as "1.07x" or "661.8 ms", a constant's
/// right-hand side such as `1.5e-3_f32`), digits separated by `_` or `,` joined.
fn first_number(s: &str) -> Option<f64> {
    first_number_at(s).map(|(v, _)| v)
}

/// [`first_number`] and the byte offset just past it.
fn first_number_at(s: &str) -> Option<(f64, usize)> {
    let c: Vec<char> = s.chars().collect();
    let mut i = 0;
    while i < c.len() {
        let starts = c[i].is_ascii_digit()
            && (i == 0 || !(c[i - 1].is_alphanumeric() || c[i - 1] == '_'))
            || (c[i] == '-'
                && i + 1 < c.len()
                && c[i + 1].is_ascii_digit()
                && (i == 0 || !c[i - 1].is_alphanumeric()));
        if !starts {
            i += 1;
            continue;
        }
        let mut t = String::new();
        if c[i] == '-' {
            t.push('-');
            i += 1;
        }
        while i < c.len() && (c[i].is_ascii_digit() || c[i] == '_') {
            if c[i] != '_' {
                t.push(c[i]);
            }
            i += 1;
        }
        if i + 1 < c.len() && c[i] == '.' && c[i + 1].is_ascii_digit() {
            t.push('.');
            i += 1;
            while i < c.len() && (c[i].is_ascii_digit() || c[i] == '_') {
                if c[i] != '_' {
                    t.push(c[i]);
                }
                i += 1;
            }
        }
        if i + 1 < c.len() && (c[i] == 'e' || c[i] == 'E') {
            let mut j = i + 1;
            let mut e = String::from("e");
            if c[j] == '-' || c[j] == '+' {
                e.push(c[j]);
                j += 1;
            }
            if j < c.len() && c[j].is_ascii_digit() {
                while j < c.len() && c[j].is_ascii_digit() {
                    e.push(c[j]);
                    j += 1;
                }
                t.push_str(&e);
                i = j;
            }
        }
        let end: usize = c[..i].iter().map(|ch| ch.len_utf8()).sum();
        return t.parse().ok().map(|v| (v, end));
    }
    None
}

/// A source value formatted as the document shows its number: the same count of decimals,
/// or the same mantissa decimals in scientific notation.
fn format_like(value: f64, shown: &str) -> String {
    if let Some(e) = shown.find(['e', 'E']) {
        let mantissa = &shown[..e];
        let d = mantissa.find('.').map_or(0, |p| mantissa.len() - p - 1);
        // Rust writes 5.3e-4; `same_number` also takes 5.3e-04 and 5.3E-4.
        return format!("{value:.d$e}");
    }
    let d = shown.find('.').map_or(0, |p| shown.len() - p - 1);
    let s = format!("{value:.d$}");
    if s.starts_with('-') && s.trim_start_matches(['-', '0', '.']).is_empty() {
        return s[1..].to_string();
    }
    s
}

fn same_number(shown: &str, formatted: &str) -> bool {
    if shown == formatted {
        return true;
    }
    // Scientific forms with different exponent spelling.
    if shown.contains(['e', 'E']) {
        let norm = |s: &str| {
            let (m, e) = s.split_once(['e', 'E']).unwrap_or((s, "0"));
            (m.to_string(), e.parse::<i32>().unwrap_or(i32::MIN))
        };
        return norm(shown) == norm(formatted);
    }
    false
}

fn cells(line: &str) -> Vec<String> {
    let t = line.trim();
    let t = t.strip_prefix('|').unwrap_or(t);
    let t = t.strip_suffix('|').unwrap_or(t);
    t.split('|').map(|c| clean_cell(c.trim())).collect()
}

/// A cell without markdown emphasis or code ticks, so keys read as shown.
fn clean_cell(c: &str) -> String {
    c.replace(['`', '*'], "").trim().to_string()
}

/// A table: its header cells and its rows of cells.
type Cells = (Vec<String>, Vec<Vec<String>>);

/// The markdown tables of a file.
fn md_tables(text: &str) -> Vec<Cells> {
    let lines: Vec<&str> = text.lines().collect();
    let mut tables = Vec::new();
    let mut i = 0;
    while i + 1 < lines.len() {
        let sep = lines[i + 1].trim();
        let is_sep = sep.starts_with('|')
            && sep.contains("---")
            && sep.chars().all(|ch| "|-: ".contains(ch));
        if lines[i].trim().starts_with('|') && is_sep {
            let header = cells(lines[i]);
            let mut rows = Vec::new();
            let mut j = i + 2;
            while j < lines.len() && lines[j].trim().starts_with('|') {
                rows.push(cells(lines[j]));
                j += 1;
            }
            tables.push((header, rows));
            i = j;
        } else {
            i += 1;
        }
    }
    tables
}

fn csv_table(text: &str) -> Cells {
    let mut lines = text
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
    let header = lines
        .next()
        .map(|h| h.split(',').map(|c| c.trim().to_string()).collect())
        .unwrap_or_default();
    let rows = lines
        .map(|l| l.split(',').map(|c| c.trim().to_string()).collect())
        .collect();
    (header, rows)
}

fn str_list(v: Option<&Value>) -> Option<Vec<String>> {
    match v? {
        Value::String(s) => Some(vec![s.clone()]),
        Value::Array(a) => Some(
            a.iter()
                .map(|x| match x {
                    Value::String(s) => s.clone(),
                    other => other.to_string(),
                })
                .collect(),
        ),
        other => Some(vec![other.to_string()]),
    }
}

fn get_str<'a>(t: &'a Table, k: &str) -> Option<&'a str> {
    t.get(k).and_then(Value::as_str)
}

/// The value a claim's source holds, or why it cannot be read.
fn source_value(tree: &mut Tree, claim: &Table) -> Result<f64, String> {
    let file = get_str(claim, "file").ok_or("no `file` (and no `exempt`)")?;
    let text = tree.read(file)?;
    let value = if let Some(name) = get_str(claim, "constant") {
        if let Some(test) = get_str(claim, "test") {
            if !text.contains(&format!("fn {test}(")) {
                return Err(format!("{file} has no test `fn {test}(`"));
            }
        }
        constant(&text, name).ok_or_else(|| format!("{file} has no numeric constant `{name}`"))?
    } else if let Some(after) = get_str(claim, "after") {
        let nth = claim
            .get("nth")
            .and_then(Value::as_integer)
            .unwrap_or(1)
            .max(1) as usize;
        // The label's k-th occurrence (`after_occurrence`, default the first).
        let k = claim
            .get("after_occurrence")
            .and_then(Value::as_integer)
            .unwrap_or(1)
            .max(1) as usize;
        let p = text
            .match_indices(after)
            .nth(k - 1)
            .map(|(p, _)| p)
            .ok_or_else(|| format!("{file} does not contain {after:?} (occurrence {k})"))?;
        let mut rest = &text[p + after.len()..];
        let mut v = None;
        for _ in 0..nth {
            let (n, end) = first_number_at(rest)
                .ok_or_else(|| format!("{file}: fewer than {nth} numbers after {after:?}"))?;
            v = Some(n);
            rest = &rest[end..];
        }
        v.expect("nth >= 1")
    } else {
        let column = get_str(claim, "column").ok_or("no `column`, `after` or `constant`")?;
        let candidates: Vec<Cells> = if file.ends_with(".csv") {
            vec![csv_table(&text)]
        } else {
            md_tables(&text)
        };
        let tables: Vec<(usize, &Cells)> = candidates
            .iter()
            .enumerate()
            .filter(|(_, (h, _))| h.iter().any(|c| c == column))
            .filter(|(i, _)| {
                claim
                    .get("table")
                    .and_then(Value::as_integer)
                    .is_none_or(|t| t as usize == i + 1)
            })
            .collect();
        if tables.is_empty() {
            return Err(format!("{file} has no table with column {column:?}"));
        }
        let reduce = get_str(claim, "reduce");
        let key = str_list(claim.get("row"));
        // Rows a `reduce` leaves out, each a key like `row`.
        let exclude: Vec<Vec<String>> = match claim.get("exclude") {
            Some(Value::Array(a)) => a.iter().filter_map(|k| str_list(Some(k))).collect(),
            Some(other) => vec![str_list(Some(other)).unwrap_or_default()],
            None => Vec::new(),
        };
        let mut found = Vec::new();
        let nth = claim
            .get("column_nth")
            .and_then(Value::as_integer)
            .unwrap_or(1)
            .max(1) as usize;
        for (_, (header, rows)) in &tables {
            // The nth column of that name (tables may repeat a header such as "vs none").
            let Some(col) = header
                .iter()
                .enumerate()
                .filter(|(_, c)| *c == column)
                .map(|(i, _)| i)
                .nth(nth - 1)
            else {
                return Err(format!("{file}: no column {column:?} number {nth}"));
            };
            for row in rows {
                // A key cell `abc*` matches any cell starting with `abc` (`*`: any).
                let starts = |k: &Vec<String>| {
                    k.len() <= row.len()
                        && k.iter().zip(row).all(|(a, b)| match a.strip_suffix('*') {
                            Some(prefix) => b.starts_with(prefix),
                            None => a == b,
                        })
                };
                let matches = match &key {
                    Some(k) => starts(k),
                    None => reduce.is_some(),
                } && !exclude.iter().any(starts);
                if matches {
                    if let Some(v) = row.get(col).and_then(|c| first_number(c)) {
                        found.push(v);
                    }
                }
            }
        }
        match reduce {
            Some("min") => found.into_iter().reduce(f64::min),
            Some("max") => found.into_iter().reduce(f64::max),
            Some(other) => return Err(format!("unknown reduce {other:?} (min or max)")),
            None if found.len() > 1 => {
                return Err(format!(
                    "{file}: row {:?} column {column:?} matches {} rows: give `table`",
                    key.clone().unwrap_or_default(),
                    found.len()
                ))
            }
            None => found.pop(),
        }
        .ok_or_else(|| {
            format!(
                "{file} has no row {:?} with a number in column {column:?}",
                key.clone().unwrap_or_default()
            )
        })?
    };
    // A ratio or share: the value over the sum of the `over` locators (each a table of
    // the same keys; `file` defaults to the claim's).
    let value = match claim.get("over") {
        None => value,
        Some(over) => {
            let parts: Vec<&Value> = match over {
                Value::Array(a) => a.iter().collect(),
                one => vec![one],
            };
            let mut sum = 0.0;
            for part in parts {
                // A number is a definition (a frame's pixel count), a table a locator.
                if let Some(n) = part.as_float().or(part.as_integer().map(|i| i as f64)) {
                    sum += n;
                    continue;
                }
                let Some(part) = part.as_table() else {
                    return Err("`over` holds numbers and locator tables".into());
                };
                let mut part = part.clone();
                if !part.contains_key("file") {
                    part.insert("file".into(), Value::String(file.to_string()));
                }
                sum += source_value(tree, &part).map_err(|e| format!("over: {e}"))?;
            }
            value / sum
        }
    };
    // A product (`times`, locators like `over`) and a shift (`offset`, e.g. -1 for
    // "within x% of 1").
    let value = match claim.get("times") {
        None => value,
        Some(times) => {
            let parts: Vec<&Value> = match times {
                Value::Array(a) => a.iter().collect(),
                one => vec![one],
            };
            let mut product = value;
            for part in parts {
                let Some(part) = part.as_table() else {
                    return Err("`times` holds locator tables".into());
                };
                let mut part = part.clone();
                if !part.contains_key("file") {
                    part.insert("file".into(), Value::String(file.to_string()));
                }
                product *= source_value(tree, &part).map_err(|e| format!("times: {e}"))?;
            }
            product
        }
    };
    let value = value
        + claim
            .get("offset")
            .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
            .unwrap_or(0.0);
    let scale = claim
        .get("scale")
        .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
        .unwrap_or(1.0);
    Ok(value * scale)
}

/// A Rust constant's value: `const NAME: T = 1.5e-3;` (or `static`, or `let NAME = ..`).
fn constant(text: &str, name: &str) -> Option<f64> {
    for pat in [
        format!("const {name}:"),
        format!("static {name}:"),
        format!("let {name} ="),
        format!("let {name}:"),
    ] {
        if let Some(p) = text.find(&pat) {
            let rest = &text[p + pat.len()..];
            let eq = rest.find('=')?;
            let end = rest.find(';')?;
            return first_number(&rest[eq + 1..end]);
        }
    }
    None
}

/// Runs the check below `root`: the errors (empty when every figure holds) and the files
/// it read.
fn check(root: &Path) -> (Vec<String>, BTreeSet<String>) {
    let mut tree = Tree {
        root: root.to_path_buf(),
        read: BTreeSet::new(),
    };
    let mut errors = Vec::new();
    for doc in documents(root) {
        let Ok(text) = tree.read(&doc) else { continue };
        let figures = scan(&doc, &text);
        let cpath = claims_path(&doc);
        let claims: Vec<Table> = if root.join(&cpath).is_file() {
            let ctext = match tree.read(&cpath) {
                Ok(t) => t,
                Err(e) => {
                    errors.push(e);
                    continue;
                }
            };
            match ctext.parse::<Table>() {
                Ok(t) => match t.get("claim") {
                    Some(Value::Array(a)) => {
                        a.iter().filter_map(|v| v.as_table().cloned()).collect()
                    }
                    _ => Vec::new(),
                },
                Err(e) => {
                    errors.push(format!("{cpath}: not TOML: {e}"));
                    continue;
                }
            }
        } else {
            Vec::new()
        };
        let mut pending = 0;
        let mut used = vec![0usize; claims.len()];
        for (n, f) in figures.iter().enumerate() {
            // Which figure of this text on its line (for `occurrence`), 1-based.
            let nth = figures[..n]
                .iter()
                .filter(|g| g.line == f.line && g.text == f.text)
                .count() as i64
                + 1;
            let hit = claims.iter().position(|c| {
                get_str(c, "text") == Some(f.text.as_str())
                    && get_str(c, "context").is_none_or(|ctx| f.line_text.contains(ctx))
                    && c.get("occurrence")
                        .and_then(Value::as_integer)
                        .is_none_or(|k| k == nth)
            });
            match hit {
                Some(k) => used[k] += 1,
                None => errors.push(format!(
                    "{}:{}: figure {:?} has no claim in {cpath} (line: {:?})",
                    f.doc,
                    f.line,
                    f.text,
                    f.line_text.trim()
                )),
            }
        }
        for (k, c) in claims.iter().enumerate() {
            let text = get_str(c, "text").unwrap_or("");
            let ctx = get_str(c, "context").unwrap_or("");
            let name = format!("{cpath} claim #{} {text:?} (context {ctx:?})", k + 1);
            if used[k] == 0 {
                errors.push(format!("{name}: matches no figure of {doc}"));
                continue;
            }
            if c.contains_key("exempt") {
                continue;
            }
            // A measured figure whose output is not committed yet: a debt the test
            // prints, never a pass of the figure.
            if c.contains_key("pending") {
                pending += 1;
                continue;
            }
            let shown = scan_line(text)
                .first()
                .map(|(_, n)| n.clone())
                .unwrap_or_else(|| text.to_string());
            match source_value(&mut tree, c) {
                Err(e) => errors.push(format!("{name}: {e}")),
                Ok(v) => {
                    let formatted = format_like(v, &shown);
                    if !same_number(&shown, &formatted) {
                        errors.push(format!(
                            "{name}: the source ({}) holds {v} = {formatted} as shown, the document says {shown}",
                            get_str(c, "file").unwrap_or("?")
                        ));
                    }
                }
            }
        }
        if pending > 0 {
            eprintln!(
                "claims: {doc}: {pending} figures pending (no committed output yet; see {cpath})"
            );
        }
    }
    (errors, tree.read)
}

#[test]
fn every_figure_in_the_documents_holds() {
    let (errors, _) = check(&common::root());
    assert!(
        errors.is_empty(),
        "{} claims problems:\n{}",
        errors.len(),
        errors.join("\n")
    );
}

/// A copy of the files the check reads, to plant faults in.
fn copy_tree() -> (common::TempDir, Vec<(String, String)>) {
    let root = common::root();
    let (_, read) = check(&root);
    let dir = common::TempDir::new("claims");
    let mut files = Vec::new();
    for f in read {
        let to = dir.path().join(&f);
        fs::create_dir_all(to.parent().expect("a file has a parent")).expect("mkdir");
        let text = fs::read_to_string(root.join(&f)).expect("read");
        fs::write(&to, &text).expect("write");
        files.push((f, text));
    }
    (dir, files)
}

/// The first sourced claim (not exempt) of a document, as (text, context, file).
fn first_sourced_claim(root: &Path, doc: &str) -> Table {
    let text = fs::read_to_string(root.join(claims_path(doc))).expect("claims file");
    let t: Table = text.parse().expect("toml");
    t["claim"]
        .as_array()
        .expect("claims")
        .iter()
        .filter_map(Value::as_table)
        .find(|c| {
            !c.contains_key("exempt") && get_str(c, "column").is_some() && c.contains_key("row")
        })
        .expect("a sourced table claim")
        .clone()
}

#[test]
fn a_figure_changed_by_one_digit_fails() {
    let (dir, _) = copy_tree();
    let doc = "docs/performance.md";
    let claim = first_sourced_claim(dir.path(), doc);
    let shown = get_str(&claim, "text").expect("text");
    let path = dir.path().join(doc);
    let text = fs::read_to_string(&path).expect("doc");
    // Change the last digit of the figure where it first appears.
    let p = text
        .lines()
        .scan(0, |off, l| {
            let o = *off;
            *off += l.len() + 1;
            Some((o, l))
        })
        .find(|(_, l)| {
            l.contains(shown) && get_str(&claim, "context").is_none_or(|c| l.contains(c))
        })
        .map(|(o, l)| o + l.find(shown).expect("contains"))
        .expect("the figure is in the document");
    let digit = p + shown.rfind(|c: char| c.is_ascii_digit()).expect("a digit");
    let old = text.as_bytes()[digit];
    let new = if old == b'9' { b'8' } else { old + 1 };
    let mut bytes = text.into_bytes();
    bytes[digit] = new;
    fs::write(&path, bytes).expect("write");
    let (errors, _) = check(dir.path());
    eprintln!("{}", errors.join("\n"));
    assert!(
        errors
            .iter()
            .any(|e| e.starts_with(doc) && e.contains("has no claim")),
        "changing {shown:?} in {doc} went unnoticed: {errors:?}"
    );
    assert!(
        errors.iter().any(|e| e.contains("matches no figure")),
        "the claim for {shown:?} should be left unmatched: {errors:?}"
    );
}

#[test]
fn a_source_row_removed_fails() {
    let (dir, _) = copy_tree();
    let claim = first_sourced_claim(dir.path(), "docs/performance.md");
    let file = get_str(&claim, "file").expect("file");
    let key = str_list(claim.get("row")).expect("a row key");
    let path = dir.path().join(file);
    let text = fs::read_to_string(&path).expect("source");
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| {
            let c = if file.ends_with(".csv") {
                l.split(',').map(|c| c.trim().to_string()).collect()
            } else {
                cells(l)
            };
            !(key.len() <= c.len() && key.iter().zip(&c).all(|(a, b)| a == b))
        })
        .collect();
    assert!(
        kept.len() < text.lines().count(),
        "the row {key:?} is in {file}"
    );
    fs::write(&path, kept.join("\n")).expect("write");
    let (errors, _) = check(dir.path());
    eprintln!("{}", errors.join("\n"));
    assert!(
        errors
            .iter()
            .any(|e| e.contains(file) && e.contains("has no row")),
        "removing row {key:?} of {file} went unnoticed: {errors:?}"
    );
}

/// Changes the last digit of the first number after `at` in a copied file.
fn bump_digit_after(path: &Path, at: &str) {
    let text = fs::read_to_string(path).expect("read");
    let p = text
        .find(at)
        .unwrap_or_else(|| panic!("{at:?} in {}", path.display()))
        + at.len();
    let (_, end) = first_number_at(&text[p..]).expect("a number");
    let digit = p + text[p..p + end]
        .rfind(|c: char| c.is_ascii_digit())
        .expect("a digit");
    let mut bytes = text.into_bytes();
    bytes[digit] = if bytes[digit] == b'9' {
        b'8'
    } else {
        bytes[digit] + 1
    };
    fs::write(path, bytes).expect("write");
}

#[test]
fn a_source_value_changed_fails() {
    let (dir, _) = copy_tree();
    let claim = first_sourced_claim(dir.path(), "docs/performance.md");
    let file = get_str(&claim, "file").expect("file");
    let key = str_list(claim.get("row")).expect("a row key");
    // The row's line, then the cell of the claim's column in it.
    let text = fs::read_to_string(dir.path().join(file)).expect("source");
    let column = get_str(&claim, "column").expect("column");
    let tables = md_tables(&text);
    let (header, _) = tables
        .iter()
        .find(|(h, _)| h.iter().any(|c| c == column))
        .expect("the table");
    let col = header.iter().position(|c| c == column).expect("column");
    let line = text
        .lines()
        .find(|l| {
            let c = cells(l);
            key.len() <= c.len() && key.iter().zip(&c).all(|(a, b)| a == b)
        })
        .expect("the row");
    let cell_start = line.match_indices('|').nth(col).expect("cells").0;
    bump_digit_after(&dir.path().join(file), &line[..cell_start + 1]);
    let (errors, _) = check(dir.path());
    eprintln!("{}", errors.join("\n"));
    assert!(
        errors
            .iter()
            .any(|e| e.contains(file) && e.contains("the document says")),
        "changing {file} row {key:?} column {column:?} went unnoticed: {errors:?}"
    );
}

#[test]
fn a_code_constant_changed_fails() {
    let (dir, _) = copy_tree();
    let file = "crosscheck/src/compare.rs";
    bump_digit_after(
        &dir.path().join(file),
        "pub const GLINT_OVER_TOL_RATE: f64 = ",
    );
    let (errors, _) = check(dir.path());
    eprintln!("{}", errors.join("\n"));
    assert!(
        errors
            .iter()
            .any(|e| e.contains("\"5%\"") && e.contains(file) && e.contains("the document says")),
        "changing GLINT_OVER_TOL_RATE went unnoticed: {errors:?}"
    );
}

#[test]
fn the_scan_finds_figures_and_skips_definitions() {
    let figs: Vec<String> = scan_line(
        "661.8 ms at 1920x1080 on 2x2 quads, 26.0% and 0.68x; 5.3e-4 (eq. 12.3), wgpu 25.0.2, avx2, f32x8, 12 ms, 4 x 3, Apache-2.0, 88-121 ms, table 2.5, portable 1.5",
    )
    .into_iter()
    .map(|(t, _)| t)
    .collect();
    assert_eq!(
        figs,
        ["661.8 ms", "26.0%", "0.68x", "5.3e-4", "12 ms", "88", "121 ms", "1.5"]
    );
    assert!(scan_line(&blank_skipped("see `0.5` and https://a.b/1.2 [x](y/3.4)")).is_empty());
    let lines = prose_lines("a.md", "1.5\n```sh\n2.5\n```\n```\n3.5\n```\n");
    let shown: Vec<&str> = lines.iter().map(|(_, l)| l.as_str()).collect();
    assert_eq!(shown, ["1.5", "3.5"]);
    assert_eq!(format_like(0.54321, "0.54"), "0.54");
    assert_eq!(format_like(0.000532, "5.3e-4"), "5.3e-4");
    assert_eq!(first_number("| 1.07x |"), Some(1.07));
    assert_eq!(constant("const TOL: f32 = 1.5e-3;", "TOL"), Some(1.5e-3));
}
