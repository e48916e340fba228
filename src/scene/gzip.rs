//! Gzip-compressed mesh files (`mesh.obj.gz`), read as if they were the plain file.
//!
//! The large meshes in `scenes/meshes/` are stored compressed (`gzip -9`) to keep the
//! repository small. A file is decompressed when it starts with the gzip magic bytes
//! `1f 8b` (RFC 1952), whatever its name: an OBJ is text and can never start with
//! `0x1f`, so no plain file is mistaken for a compressed one. Multi-member files
//! (`cat a.gz b.gz`) decompress to the concatenation, as `gunzip` does.

use std::io::Read;
use std::path::Path;

/// The first two bytes of every gzip member (RFC 1952, section 2.3.1).
const MAGIC: [u8; 2] = [0x1f, 0x8b];

/// Whether `path` names a compressed OBJ (`*.obj.gz`, any case).
pub fn is_obj_gz(path: &Path) -> bool {
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .map(str::to_ascii_lowercase);
    name.is_some_and(|n| n.ends_with(".obj.gz"))
}

/// The bytes of the mesh file at `path`, decompressed if it is gzip data.
#[cfg(test)]
pub fn read_mesh_file(path: &Path) -> std::io::Result<Vec<u8>> {
    decompress_if_gzip(std::fs::read(path)?)
}

/// `raw` decompressed if it is gzip data, else `raw` itself. The decompressed size is
/// held to the memory budget ([`crate::target::memory_budget`]): a small file that
/// inflates without end is an error, not an abort.
pub fn decompress_if_gzip(raw: Vec<u8>) -> std::io::Result<Vec<u8>> {
    if !raw.starts_with(&MAGIC) {
        return Ok(raw);
    }
    let budget = crate::target::memory_budget().map_err(std::io::Error::other)?;
    let mut out = Vec::with_capacity(raw.len() * 4);
    flate2::read::MultiGzDecoder::new(raw.as_slice())
        .take(budget.saturating_add(1))
        .read_to_end(&mut out)
        .map_err(|e| std::io::Error::new(e.kind(), format!("not valid gzip data: {e}")))?;
    if out.len() as u64 > budget {
        return Err(std::io::Error::other(format!(
            "decompresses to more than the memory budget ({budget} bytes)"
        )));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn gz(data: &[u8]) -> Vec<u8> {
        let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
        e.write_all(data).unwrap();
        e.finish().unwrap()
    }

    fn temp(name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("quadraster-gzip-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    }

    #[test]
    fn plain_and_compressed_files_read_the_same() {
        let text = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
        let plain = temp("plain.obj", text);
        let packed = temp("packed.obj.gz", &gz(text));
        assert_eq!(read_mesh_file(&plain).unwrap(), text);
        assert_eq!(read_mesh_file(&packed).unwrap(), text);
        // Two members decompress to the concatenation.
        let two = temp("two.obj.gz", &[gz(b"v 0 0 0\n"), gz(b"v 1 0 0\n")].concat());
        assert_eq!(read_mesh_file(&two).unwrap(), b"v 0 0 0\nv 1 0 0\n");
    }

    #[test]
    fn truncated_gzip_is_an_error_naming_gzip() {
        let data = gz(&b"v 0 0 0\n".repeat(1000));
        let p = temp("cut.obj.gz", &data[..data.len() / 2]);
        let e = read_mesh_file(&p).unwrap_err();
        assert!(e.to_string().contains("gzip"), "{e}");
    }

    #[test]
    fn only_obj_gz_names_count() {
        assert!(is_obj_gz(Path::new("a/sponza.obj.gz")));
        assert!(is_obj_gz(Path::new("SPONZA.OBJ.GZ")));
        assert!(!is_obj_gz(Path::new("a/sponza.obj")));
        assert!(!is_obj_gz(Path::new("a/scene.toml.gz")));
    }
}
