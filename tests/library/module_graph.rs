//! The shape of the source tree, checked: no module imports one that imports it back.
//! (The lab and the CLI are crates of their own, so the library cannot import them.)
//!
//! Every `crate::` and `super::` path in `src/` (outside comments and the trailing
//! `#[cfg(test)]` module) is resolved to the deepest module file it names, which gives
//! a graph of files. A parent and its children use each other by design (`mod.rs`
//! declares and re-exports a child, the child uses its parent's items), so edges
//! between a module and its own ancestors are left out; any cycle left is a circle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Module path of a source file: `src/a/b.rs` and `src/a/b/mod.rs` are `a::b`.
/// A module path, `[]` for the crate root.
type Module = Vec<String>;
/// Who imports whom.
type Edges = BTreeMap<Module, BTreeSet<Module>>;

fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap();
    let mut parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    let last = parts.pop().unwrap();
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" {
        parts.push(stem.to_string());
    }
    parts
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            if path.file_name().unwrap() != "bin" {
                rust_files(&path, out);
            }
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The code of a file without comments, string literals and its test module.
fn code_of(text: &str) -> String {
    let text = match text.find("#[cfg(test)]\nmod tests") {
        Some(i) => &text[..i],
        None => text,
    };
    let mut out = String::new();
    for line in text.lines() {
        let mut in_str = false;
        let mut prev = ' ';
        let mut kept = String::new();
        let chars: Vec<char> = line.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            let c = chars[i];
            if !in_str && c == '/' && chars.get(i + 1) == Some(&'/') {
                break;
            }
            if c == '"' && prev != '\\' {
                in_str = !in_str;
            } else if !in_str {
                kept.push(c);
            }
            prev = c;
            i += 1;
        }
        out.push_str(&kept);
        out.push('\n');
    }
    out
}

/// Every path that starts at `anchor` (`crate::` or `super::`), with `use` groups
/// (`{a::B, c::{D, E}}`) expanded. Paths are returned without the anchor.
fn paths_after(code: &str, anchor: &str) -> Vec<Vec<String>> {
    fn ident_at(s: &[u8], mut i: usize) -> (String, usize) {
        let start = i;
        while i < s.len() && (s[i].is_ascii_alphanumeric() || s[i] == b'_') {
            i += 1;
        }
        (String::from_utf8_lossy(&s[start..i]).into_owned(), i)
    }
    fn skip_ws(s: &[u8], mut i: usize) -> usize {
        while i < s.len() && s[i].is_ascii_whitespace() {
            i += 1;
        }
        i
    }
    // Parses a path tail at `i` (after an anchor or `::`), pushing each full path.
    fn tail(s: &[u8], i: usize, prefix: Vec<String>, out: &mut Vec<Vec<String>>) -> usize {
        let i = skip_ws(s, i);
        if s.get(i) == Some(&b'{') {
            let mut j = i + 1;
            loop {
                j = skip_ws(s, j);
                match s.get(j) {
                    Some(b'}') | None => return j + 1,
                    Some(b',') => j += 1,
                    _ => j = tail(s, j, prefix.clone(), out),
                }
            }
        }
        let (id, j) = ident_at(s, i);
        if id.is_empty() {
            out.push(prefix);
            return j.max(i + 1);
        }
        let mut p = prefix;
        p.push(id);
        if s[j..].starts_with(b"::") {
            tail(s, j + 2, p, out)
        } else {
            out.push(p);
            j
        }
    }
    let s = code.as_bytes();
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(k) = code[from..].find(anchor) {
        let at = from + k;
        let boundary = at == 0 || !(s[at - 1].is_ascii_alphanumeric() || s[at - 1] == b'_');
        from = at + anchor.len();
        // `super::super::x` is handled by counting the anchors at this position.
        if boundary && !(anchor == "super::" && at >= 7 && &code[at - 7..at] == "super::") {
            let mut depth = 1;
            let mut j = from;
            while anchor == "super::" && code[j..].starts_with("super::") {
                depth += 1;
                j += 7;
            }
            let mut found = Vec::new();
            tail(s, j, Vec::new(), &mut found);
            for mut p in found {
                p.insert(0, format!("{depth}"));
                out.push(p);
            }
            from = j;
        }
    }
    out
}

fn graph() -> (BTreeSet<Module>, Edges) {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(&src, f)).collect();
    let resolve = |path: &[String]| -> Vec<String> {
        let mut best = Vec::new();
        for n in 0..=path.len() {
            if modules.contains(&path[..n]) {
                best = path[..n].to_vec();
            }
        }
        best
    };
    let mut edges: Edges = BTreeMap::new();
    for file in &files {
        let me = module_of(&src, file);
        let code = code_of(&std::fs::read_to_string(file).unwrap());
        let mut targets = Vec::new();
        for p in paths_after(&code, "crate::") {
            targets.push(resolve(&p[1..]));
        }
        for p in paths_after(&code, "super::") {
            let depth: usize = p[0].parse().unwrap();
            // `a/b.rs` and `a/b/mod.rs` are both `a::b`, whose `super` is `a`.
            let base_len = me.len().saturating_sub(depth);
            let mut full = me[..base_len].to_vec();
            full.extend_from_slice(&p[1..]);
            targets.push(resolve(&full));
        }
        let set = edges.entry(me.clone()).or_default();
        for t in targets {
            let ancestor_or_child = t.starts_with(&me) || me.starts_with(&t);
            if !ancestor_or_child {
                set.insert(t);
            }
        }
    }
    (modules, edges)
}

fn name(m: &[String]) -> String {
    if m.is_empty() {
        "crate".into()
    } else {
        m.join("::")
    }
}

#[test]
fn no_module_imports_one_that_imports_it_back() {
    let (modules, edges) = graph();
    assert!(modules.len() > 40, "found only {} modules", modules.len());
    // Depth-first search for a cycle; report the first with its path.
    fn visit(
        m: &Vec<String>,
        edges: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        state: &mut BTreeMap<Vec<String>, u8>,
        stack: &mut Vec<Vec<String>>,
    ) -> Option<Vec<Vec<String>>> {
        state.insert(m.clone(), 1);
        stack.push(m.clone());
        for t in edges.get(m).into_iter().flatten() {
            match state.get(t).copied().unwrap_or(0) {
                1 => {
                    let i = stack.iter().position(|s| s == t).unwrap();
                    let mut cycle = stack[i..].to_vec();
                    cycle.push(t.clone());
                    return Some(cycle);
                }
                0 => {
                    if let Some(c) = visit(t, edges, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(m.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for m in &modules {
        if state.get(m).copied().unwrap_or(0) == 0 {
            if let Some(cycle) = visit(m, &edges, &mut state, &mut Vec::new()) {
                let names: Vec<String> = cycle.iter().map(|m| name(m)).collect();
                panic!("import circle: {}", names.join(" -> "));
            }
        }
    }
}

/// The same at the top level: `render` (with its children) and `views` (with theirs)
/// may not use each other both ways, even through different files.
#[test]
fn no_top_level_module_imports_one_that_imports_it_back() {
    let (_, edges) = graph();
    let mut top: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (from, to) in &edges {
        let Some(a) = from.first() else { continue };
        for t in to {
            if let Some(b) = t.first() {
                if a != b {
                    top.entry(a.clone()).or_default().insert(b.clone());
                }
            }
        }
    }
    // Reachability by repeated relaxation: small graph, clear code.
    let names: Vec<String> = top.keys().cloned().collect();
    for a in &names {
        let mut seen = BTreeSet::new();
        let mut todo: Vec<String> = top[a].iter().cloned().collect();
        while let Some(b) = todo.pop() {
            if seen.insert(b.clone()) {
                todo.extend(top.get(&b).into_iter().flatten().cloned());
            }
        }
        assert!(
            !seen.contains(a),
            "{a} is on an import circle: it imports {:?}, one of which leads back",
            top[a]
        );
    }
}

#[test]
fn the_checker_sees_paths_in_groups_and_super_chains() {
    let code = code_of(
        "use crate::{quad::{Quad, F4}, wide::Lanes};\nuse super::super::x::Y; // crate::not\nlet s = \"crate::nope\";\n",
    );
    let crate_paths = paths_after(&code, "crate::");
    let want: Vec<Vec<String>> = vec![
        vec!["1".into(), "quad".into(), "Quad".into()],
        vec!["1".into(), "quad".into(), "F4".into()],
        vec!["1".into(), "wide".into(), "Lanes".into()],
    ];
    assert_eq!(crate_paths, want);
    let super_paths = paths_after(&code, "super::");
    assert_eq!(
        super_paths,
        vec![vec!["2".to_string(), "x".into(), "Y".into()]]
    );
}
