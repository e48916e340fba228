//! The code version of the reference cache key (`reference::SOURCE_HASH`): an FNV-1a
//! hash of every Rust source of the library and the lab (their relative paths and
//! bytes, in sorted order), so a cached reference is never reused after a change to
//! the code that renders it. Cargo reruns this when a file under either `src/`
//! changes.

use std::path::{Path, PathBuf};

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            collect(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for (name, dir) in [
        ("lab", manifest.join("src")),
        ("library", manifest.join("../src")),
    ] {
        println!("cargo:rerun-if-changed={}", dir.display());
        let mut files = Vec::new();
        collect(&dir, &mut files);
        files.sort();
        for f in files {
            let rel = f.strip_prefix(&dir).unwrap_or(&f);
            eat(name.as_bytes());
            eat(rel.to_string_lossy().as_bytes());
            eat(&std::fs::read(&f).unwrap_or_default());
        }
    }
    println!("cargo:rustc-env=QUADRASTER_SOURCE_HASH={h:016x}");
}
