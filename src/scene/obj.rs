//! Wavefront OBJ loading: tobj parses, this module validates and triangulates.
//!
//! tobj (4.0) is asked for `single_index` meshes with `triangulate: false`,
//! because its own triangulation is a fan from the first vertex, which folds
//! concave polygons over themselves (Sponza has concave faces of up to 78
//! vertices). Each polygon is instead ear-clipped in its best-fit plane (Newell
//! normal), in f64, treating collinear corners as non-ears until nothing else
//! is left, so every n-gon yields exactly n - 2 triangles of its orientation.
//!
//! tobj resolves negative (relative) indices itself, but reports only an error
//! kind without a line, does not check index 0, silently misaligns attributes
//! of partially textured faces, and can overflow (a panic in debug builds) on a
//! negative texcoord index reaching before the first `vt`. So the file is first
//! scanned here, line by line, with the same rules; every message this module
//! returns names `file:line`. Faces without uvs in a file that has some are
//! pointed at a sentinel uv (`fill_missing_texcoords`) so the others keep theirs.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};

use super::error::SceneError;
use super::material::Material;
use super::mesh::Mesh;
use super::triangulate::triangulate_polygon;

/// One part of an OBJ file: all its faces that use one material.
#[derive(Debug, Clone)]
pub struct ObjPart {
    /// The triangulated faces; normals generated where the file has none.
    pub mesh: Mesh,
    /// The MTL material of these faces, if the file named one that exists.
    pub material: Option<Material>,
}

/// Load an OBJ file, one [`ObjPart`] per material (faces without a material
/// form one part). Polygons are ear-clipped; uvs are flipped to a top-left
/// origin (`v' = 1 - v`); meshes without normals get smooth normals.
pub fn load_obj(path: &Path) -> Result<Vec<ObjPart>, SceneError> {
    load_obj_recording(path, &mut Vec::new())
}

/// [`load_obj`], pushing every file it reads (the OBJ and its MTL libraries) to
/// `files`, for [`crate::scene::Scene::files`].
pub(crate) fn load_obj_recording(
    path: &Path,
    files: &mut Vec<PathBuf>,
) -> Result<Vec<ObjPart>, SceneError> {
    files.push(path.to_path_buf());
    let bytes = read_within_budget(path, "OBJ")?;
    let bytes = super::gzip::decompress_if_gzip(bytes)
        .map_err(|e| SceneError::new(path, format!("cannot read OBJ file: {e}")))?;
    let text = match std::str::from_utf8(&bytes) {
        Ok(t) => t,
        Err(e) => {
            let line = line_of(&bytes, e.valid_up_to());
            return Err(SceneError::at_line(path, line, "not valid UTF-8"));
        }
    };
    load_obj_from_str_recording(text, path, files)
}

/// Most corners one face may have: 10,000. Ear clipping is quadratic in a face's
/// corners (and worse for some concave ones), so a single face of 200,000 corners would
/// take minutes; no real mesh comes near the limit (Sponza's largest face has 78), and a
/// face over it is an error naming its line.
pub const MAX_FACE_CORNERS: usize = 10_000;

/// Bytes a face corner may cost once loaded, counted generously: tobj's single-index
/// vertex (position, uv, normal: 32) and index, the mesh's own vertex with a tangent
/// (48) and its share of the triangle indices (12), and the copies made on the way.
const BYTES_PER_CORNER: u64 = 160;

/// Reads a file the scene refers to, refusing one larger than the memory budget before
/// reading it. `what` names the kind of file in the messages.
pub(crate) fn read_within_budget(path: &Path, what: &str) -> Result<Vec<u8>, SceneError> {
    let cannot = |e: std::io::Error| SceneError::new(path, format!("cannot read {what} file: {e}"));
    let len = std::fs::metadata(path).map_err(cannot)?.len();
    crate::target::check_memory(len)
        .map_err(|m| SceneError::new(path, format!("{what} file is too large to read: {m}")))?;
    std::fs::read(path).map_err(cannot)
}

/// The 1-based line of byte `offset` of `bytes`.
fn line_of(bytes: &[u8], offset: usize) -> usize {
    bytes[..offset].iter().filter(|&&b| b == b'\n').count() + 1
}

/// [`load_obj`] on text already in memory; `path` names it in errors and
/// `mtllib` files are looked up next to it.
pub fn load_obj_from_str(text: &str, path: &Path) -> Result<Vec<ObjPart>, SceneError> {
    load_obj_from_str_recording(text, path, &mut Vec::new())
}

fn load_obj_from_str_recording(
    text: &str,
    path: &Path,
    files: &mut Vec<PathBuf>,
) -> Result<Vec<ObjPart>, SceneError> {
    let dir = path.parent().unwrap_or(Path::new(""));
    let counts = prevalidate(path, dir, text)?;
    files.extend(counts.mtllibs.iter().cloned());
    let without_lines;
    let text = if counts.lines {
        without_lines = drop_polylines(text);
        &without_lines
    } else {
        text
    };
    let patched;
    let text = if counts.texcoords > 0 && counts.corner_without_texcoord {
        patched = fill_missing_texcoords(text);
        &patched
    } else {
        text
    };

    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let mtl_error: RefCell<Option<SceneError>> = RefCell::new(None);
    let mut reader = std::io::BufReader::new(text.as_bytes());
    let (models, materials) = tobj::load_obj_buf(&mut reader, &options, |mtl_path| {
        let full = dir.join(mtl_path);
        let result = checked_mtl(&full).and_then(|text| {
            tobj::load_mtl_buf(&mut std::io::BufReader::new(text.as_bytes()))
                .map_err(|e| SceneError::new(&full, format!("material library: {e}")))
        });
        result.map_err(|e| {
            mtl_error.borrow_mut().get_or_insert(e);
            tobj::LoadError::MaterialParseError
        })
    })
    .map_err(|e| SceneError::new(path, format!("OBJ parse error: {e}")))?;
    if let Some(e) = mtl_error.into_inner() {
        return Err(e);
    }
    let materials = materials.unwrap_or_default();

    // Group models by material; BTreeMap keeps the output order deterministic.
    let mut groups: BTreeMap<Option<usize>, Vec<&tobj::Mesh>> = BTreeMap::new();
    for m in &models {
        groups.entry(m.mesh.material_id).or_default().push(&m.mesh);
    }
    let mut parts = Vec::new();
    for (material_id, meshes) in groups {
        let mut mesh = Mesh::default();
        let mut all_uvs = true;
        let mut all_normals = true;
        for m in meshes {
            append_tobj_mesh(&mut mesh, m, &mut all_uvs, &mut all_normals);
        }
        // Corners that had no vt point at the NaN sentinel: a part with only
        // those has no uvs; elsewhere they get (0, 0).
        if !all_uvs || mesh.uvs.iter().all(|uv| uv.is_nan()) {
            mesh.uvs.clear();
        }
        for uv in &mut mesh.uvs {
            if uv.is_nan() {
                *uv = Vec2::ZERO;
            }
        }
        if !all_normals {
            mesh.normals.clear();
        }
        if mesh.indices.is_empty() {
            continue;
        }
        mesh.tidy();
        let material = material_id
            .and_then(|i| materials.get(i))
            .map(|m| Material::from_mtl(m, dir));
        if let Some(t) = material
            .as_ref()
            .and_then(|m| m.base_color_texture.as_ref())
        {
            if !t.is_file() {
                return Err(SceneError::param(
                    path,
                    format!(
                        "material \"{}\" map_Kd",
                        material.as_ref().map_or("", |m| &m.name)
                    ),
                    format!("texture file {} not found", t.display()),
                ));
            }
        }
        parts.push(ObjPart { mesh, material });
    }
    if parts.is_empty() {
        return Err(SceneError::new(
            path,
            "has no faces (no \"f\" line with 3 or more corners): not an OBJ mesh, or one of \
             only points and lines",
        ));
    }
    Ok(parts)
}

/// The text of an MTL file, checked line by line so tobj never sees a line it would
/// panic on (`Kd 1` made it index past the end of its numbers) or reject without a
/// line number. A colour of one number is grey (`Kd r` means `Kd r r r`, as the MTL
/// specification says) and is written out in full for tobj.
fn checked_mtl(path: &Path) -> Result<String, SceneError> {
    let bytes = read_within_budget(path, "material library")?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        SceneError::at_line(path, line_of(&bytes, e.valid_up_to()), "not valid UTF-8")
    })?;
    let mut out = String::with_capacity(text.len());
    for (i, line) in text.lines().enumerate() {
        let err = |msg: String| SceneError::at_line(path, i + 1, msg);
        let mut words = line.split_whitespace();
        let keyword = words.next().unwrap_or("");
        let args: Vec<&str> = words.collect();
        let numbers = || -> Result<Vec<f32>, SceneError> {
            args.iter()
                .map(|s| match s.parse::<f32>() {
                    Ok(x) if x.is_finite() => Ok(x),
                    Ok(_) => Err(err(format!("{keyword} value \"{s}\" is not finite"))),
                    Err(_) => Err(err(format!("{keyword} value \"{s}\" is not a number"))),
                })
                .collect()
        };
        match keyword {
            "Ka" | "Kd" | "Ks" | "Ke" => {
                let v = numbers()?;
                match v.len() {
                    3 => {}
                    1 => {
                        out.push_str(&format!("{keyword} {0} {0} {0}\n", v[0]));
                        continue;
                    }
                    n => {
                        return Err(err(format!(
                            "{keyword} needs 3 numbers (r g b) or 1 (grey), got {n}"
                        )))
                    }
                }
            }
            "Ns" | "Ni" | "d" if numbers()?.len() != 1 => {
                return Err(err(format!("{keyword} needs 1 number, got {}", args.len())));
            }
            "illum" if args.len() != 1 || args[0].parse::<u8>().is_err() => {
                return Err(err(format!(
                    "illum needs one illumination model number (0 to 10), got \"{}\"",
                    args.join(" ")
                )));
            }
            "newmtl" if args.is_empty() => {
                return Err(err("newmtl without a material name".into()));
            }
            k if (k.starts_with("map_") || k == "bump") && args.is_empty() => {
                return Err(err(format!("{k} without a file name")));
            }
            _ => {}
        }
        out.push_str(line);
        out.push('\n');
    }
    Ok(out)
}

/// Append one tobj mesh, triangulating its polygons.
fn append_tobj_mesh(out: &mut Mesh, m: &tobj::Mesh, all_uvs: &mut bool, all_normals: &mut bool) {
    let base = out.positions.len() as u32;
    let n = m.positions.len() / 3;
    let positions: Vec<Vec3> = m
        .positions
        .chunks_exact(3)
        .map(|p| Vec3::new(p[0], p[1], p[2]))
        .collect();
    // single_index leaves attributes short when only some vertices have them.
    *all_uvs &= m.texcoords.len() == 2 * n;
    *all_normals &= m.normals.len() == 3 * n;
    if *all_uvs {
        out.uvs.extend(
            m.texcoords
                .chunks_exact(2)
                .map(|t| Vec2::new(t[0], 1.0 - t[1])),
        );
    }
    if *all_normals {
        out.normals.extend(
            m.normals
                .chunks_exact(3)
                .map(|v| Vec3::new(v[0], v[1], v[2])),
        );
    }
    let valid = |i: u32| (i as usize) < n;
    if m.face_arities.is_empty() {
        for t in m.indices.chunks_exact(3) {
            if t.iter().all(|&i| valid(i)) {
                out.indices.extend(t.iter().map(|&i| base + i));
            }
        }
    } else {
        let mut start = 0usize;
        let mut corners = Vec::new();
        for &arity in &m.face_arities {
            let end = (start + arity as usize).min(m.indices.len());
            let face = &m.indices[start..end];
            start = end;
            if face.len() < 3 || !face.iter().all(|&i| valid(i)) {
                continue;
            }
            if face.len() == 3 {
                out.indices.extend(face.iter().map(|&i| base + i));
                continue;
            }
            corners.clear();
            corners.extend(face.iter().map(|&i| positions[i as usize]));
            for tri in triangulate_polygon(&corners) {
                out.indices
                    .extend(tri.iter().map(|&k| base + face[k as usize]));
            }
        }
    }
    out.positions.extend(positions);
}

/// Check every line tobj will read, so errors carry a line number and tobj
/// never sees an index it would mishandle.
/// What the pre-scan learnt about a valid file.
struct ObjCounts {
    /// Number of `vt` lines.
    texcoords: usize,
    /// Some face corner has no vt index.
    corner_without_texcoord: bool,
    /// The file has `l` (polyline) lines.
    lines: bool,
    /// The `mtllib` files, resolved next to the OBJ (each checked to exist).
    mtllibs: Vec<PathBuf>,
}

/// The text with every `l` (polyline) line made a comment: tobj reads an `l` of three
/// points as a triangle, but a polyline has no area and is never drawn.
fn drop_polylines(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        if line.split_whitespace().next() == Some("l") {
            out.push('#');
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

/// Give every face corner without a vt index a sentinel `vt NaN NaN`,
/// inserted as the file's first uv (so positive vt indices move up by one;
/// relative ones are unchanged). tobj's single-index mode stores uvs only for
/// corners that have them, so mixing textured and untextured faces (as Sponza
/// does) would shift every later uv onto the wrong vertex. The sentinel must
/// come before the faces: tobj builds a model whenever `usemtl`, `o` or `g`
/// ends one, with the uvs read so far.
fn fill_missing_texcoords(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + text.len() / 8);
    out.push_str("vt NaN NaN\n");
    for line in text.lines() {
        let mut words = line.split_whitespace();
        if words.next() != Some("f") {
            out.push_str(line);
            out.push('\n');
            continue;
        }
        out.push('f');
        for corner in words {
            out.push(' ');
            let mut parts = corner.split('/');
            out.push_str(parts.next().unwrap_or(""));
            out.push('/');
            match parts.next() {
                None | Some("") => out.push('1'),
                Some(vt) => match vt.parse::<i64>() {
                    Ok(i) if i > 0 => out.push_str(&(i + 1).to_string()),
                    _ => out.push_str(vt),
                },
            }
            if let Some(vn) = parts.next() {
                out.push('/');
                out.push_str(vn);
            }
        }
        out.push('\n');
    }
    out
}

fn prevalidate(path: &Path, dir: &Path, text: &str) -> Result<ObjCounts, SceneError> {
    // Positive indices may refer forward (tobj resolves them after reading
    // the whole file); negative ones count back from the current line.
    let mut total = [0usize; 3];
    for line in text.lines() {
        match line.split_whitespace().next() {
            Some("v") => total[0] += 1,
            Some("vt") => total[1] += 1,
            Some("vn") => total[2] += 1,
            _ => {}
        }
    }
    let (mut nv, mut nvt, mut nvn) = (0usize, 0usize, 0usize);
    let mut corner_without_texcoord = false;
    let mut corners = 0u64;
    let mut lines = false;
    let mut mtllibs = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let lineno = i + 1;
        let err = |msg: String| SceneError::at_line(path, lineno, msg);
        let mut words = line.split_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        let numbers = |what: &str, min: usize, max: usize| -> Result<Vec<f32>, SceneError> {
            let vals: Vec<&str> = line.split_whitespace().skip(1).collect();
            if vals.len() < min || vals.len() > max {
                return Err(err(format!(
                    "{what} needs {min}{} numbers, got {}",
                    if max > min {
                        format!(" to {max}")
                    } else {
                        String::new()
                    },
                    vals.len()
                )));
            }
            vals.iter()
                .map(|s| match s.parse::<f32>() {
                    Ok(x) if x.is_finite() => Ok(x),
                    Ok(_) => Err(err(format!("{what} component \"{s}\" is not finite"))),
                    Err(_) => Err(err(format!("{what} component \"{s}\" is not a number"))),
                })
                .collect()
        };
        match keyword {
            "v" => {
                let vals = numbers("position", 3, 6)?;
                match vals.len() {
                    3 | 6 => {}
                    4 if vals[3] == 0.0 => return Err(err("position has w = 0".into())),
                    4 => {}
                    k => {
                        return Err(err(format!(
                            "position needs 3, 4 (x y z w) or 6 (x y z r g b) numbers, got {k}"
                        )))
                    }
                }
                nv += 1;
            }
            "vt" => {
                numbers("texture coordinate", 2, 3)?;
                nvt += 1;
            }
            "vn" => {
                numbers("normal", 3, 3)?;
                nvn += 1;
            }
            "f" | "l" => {
                lines |= keyword == "l";
                let mut count = 0;
                for vertex in words {
                    count += 1;
                    if count > MAX_FACE_CORNERS {
                        return Err(err(format!(
                            "{} has more than {MAX_FACE_CORNERS} corners (the limit of one face)",
                            if keyword == "f" { "face" } else { "line" }
                        )));
                    }
                    let parts: Vec<&str> = vertex.split('/').collect();
                    if parts.len() > 3 {
                        return Err(err(format!(
                            "face vertex \"{vertex}\" has more than v/vt/vn"
                        )));
                    }
                    if keyword == "f" && parts.get(1).is_none_or(|vt| vt.is_empty()) {
                        corner_without_texcoord = true;
                    }
                    if parts[0].is_empty() {
                        return Err(err(format!(
                            "face vertex \"{vertex}\" has no position index"
                        )));
                    }
                    let kinds = [
                        ("positions", nv, total[0]),
                        ("texture coordinates", nvt, total[1]),
                        ("normals", nvn, total[2]),
                    ];
                    for (part, (what, before, all)) in parts.iter().zip(kinds) {
                        if part.is_empty() {
                            continue;
                        }
                        let index: i64 = part
                            .parse()
                            .map_err(|_| err(format!("face index \"{part}\" is not an integer")))?;
                        if index == 0 {
                            return Err(err(
                                "face index 0 is invalid (OBJ indices start at 1)".into()
                            ));
                        }
                        let have = if index < 0 { before } else { all };
                        let resolved = if index < 0 {
                            have as i64 + index
                        } else {
                            index - 1
                        };
                        if resolved < 0 || resolved >= have as i64 {
                            return Err(err(format!(
                                "face index {index} out of range (mesh has {have} {what}{})",
                                if index < 0 { " before this line" } else { "" }
                            )));
                        }
                    }
                }
                if keyword == "f" && count < 3 {
                    return Err(err(format!("face has {count} vertices, needs at least 3")));
                }
                corners += count as u64;
            }
            "usemtl" if words.next().is_none() => {
                return Err(err("usemtl without a material name".into()));
            }
            // tobj splits these at the first space only: a tab would make the name empty.
            "usemtl" | "mtllib" if !line.trim_start()[keyword.len()..].starts_with(' ') => {
                return Err(err(format!(
                    "separate {keyword} from its argument with a space (not a tab)"
                )));
            }
            "mtllib" => {
                let name = line
                    .trim()
                    .split_once(char::is_whitespace)
                    .map_or("", |x| x.1.trim());
                let full = dir.join(name);
                if name.is_empty() || !full.is_file() {
                    return Err(err(format!(
                        "material library \"{name}\" not found (looked for {})",
                        full.display()
                    )));
                }
                mtllibs.push(full);
            }
            _ => {}
        }
    }
    let vertices = (total[0] + total[1] + total[2]) as u64;
    let bytes = text.len() as u64 + vertices * 16 + corners * BYTES_PER_CORNER;
    crate::target::check_memory(bytes).map_err(|m| {
        SceneError::new(
            path,
            format!("mesh of {vertices} vertices and {corners} face corners {m}"),
        )
    })?;
    Ok(ObjCounts {
        texcoords: total[1],
        corner_without_texcoord,
        lines,
        mtllibs,
    })
}
