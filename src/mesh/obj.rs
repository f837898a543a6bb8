//! Wavefront OBJ loading (via `tobj`).
//!
//! Faces are triangulated (fans) and indexed with a single index per vertex, so a vertex
//! used with different UVs or normals is split; all objects and groups of the file are merged
//! into one mesh. Normals from the file are used when every vertex has one, otherwise smooth
//! normals are computed ([`super::smooth_normals`]). UVs are kept (as in the file, `v` up)
//! when every vertex has one. Materials (`mtllib`) are not read.

use std::io::Cursor;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use glam::{DVec3, Vec2};

use super::Mesh;
use super::normals::{repair_normals, smooth_normals};
use crate::{Error, Result};

/// Loads an OBJ file. The result is not [validated](Mesh::validate) yet: [`Mesh::load`] does.
pub fn load_obj(path: &Path) -> Result<Mesh> {
    let bytes = super::read_bounded(
        path,
        super::LoadOptions::default().max_file_bytes,
        super::FILE_LIMIT,
    )?;
    load_obj_bytes(&bytes, path)
}

/// Checks that every face's vertex, texture-coordinate and normal references (`f v/vt/vn`,
/// 1-based or negative, relative to the elements declared so far) exist, naming the first
/// line that refers to a missing one: the parser would otherwise drop or misplace the
/// texture coordinates and normals of such a face without a word.
fn check_face_references(bytes: &[u8]) -> std::result::Result<(), String> {
    // A byte scanner, without decoding or allocating: this runs over every line of files
    // with millions of faces. Only lines starting with `v `, `vt `, `vn ` and `f ` matter.
    let (mut v, mut vt, mut vn) = (0i64, 0i64, 0i64);
    for (number, line) in bytes.split(|&b| b == b'\n').enumerate() {
        let line = line.trim_ascii_start();
        let (head, rest) = match line.iter().position(|b| b.is_ascii_whitespace()) {
            Some(end) => (&line[..end], &line[end..]),
            None => (line, &line[line.len()..]),
        };
        match head {
            b"v" => v += 1,
            b"vt" => vt += 1,
            b"vn" => vn += 1,
            b"f" => {
                let corners = rest
                    .split(|b| b.is_ascii_whitespace())
                    .filter(|w| !w.is_empty());
                for corner in corners {
                    let text = || String::from_utf8_lossy(corner);
                    for (index, (kind, count)) in corner.split(|&b| b == b'/').zip([
                        ("vertex", v),
                        ("texture coordinate", vt),
                        ("normal", vn),
                    ]) {
                        if index.is_empty() {
                            continue;
                        }
                        let Some(i) = parse_index(index) else {
                            return Err(format!(
                                "invalid OBJ: line {}: '{}' is not a face corner",
                                number + 1,
                                text()
                            ));
                        };
                        if i == 0 || i > count || i < -count {
                            return Err(format!(
                                "invalid OBJ: line {}: face corner '{}' refers to {kind} {i}, \
                                 but {count} are declared before it",
                                number + 1,
                                text()
                            ));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// An OBJ index: optional `-`, then at most 18 decimal digits (larger is no index).
fn parse_index(text: &[u8]) -> Option<i64> {
    let (negative, digits) = match text.split_first() {
        Some((b'-', rest)) => (true, rest),
        Some((b'+', rest)) => (false, rest),
        _ => (false, text),
    };
    if digits.is_empty() || digits.len() > 18 {
        return None;
    }
    let mut value = 0i64;
    for &d in digits {
        if !d.is_ascii_digit() {
            return None;
        }
        value = value * 10 + i64::from(d - b'0');
    }
    Some(if negative { -value } else { value })
}

/// Parses OBJ text into a mesh that passes [`Mesh::validate`]; `path` only names the file in
/// errors.
pub fn load_obj_bytes(bytes: &[u8], path: &Path) -> Result<Mesh> {
    // A UTF-8 byte order mark (some Windows exporters write one) is not part of the text.
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    if bytes.is_empty() {
        return Err(Error::mesh(path, "file is empty"));
    }
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
    };
    // Materials are not needed: report "not loaded" for every `mtllib` (tobj then just keeps
    // the error aside), which also keeps MTL parsing out of the way.
    let parse = || {
        tobj::load_obj_buf(&mut Cursor::new(bytes), &options, |_| {
            Err(tobj::LoadError::OpenFileFailed)
        })
    };
    // tobj is not written to be robust against hostile input (its index arithmetic can
    // overflow); a panic inside it must still come out as an error, never as a crash.
    // The reference check and the parse read the same bytes independently: they run side
    // by side (on the 1 M-vertex boot, 0.6 s of the check beside 2.7 s of parsing), and the
    // check's message wins, as if it had run first.
    let (references, parsed) = rayon::join(
        || check_face_references(bytes),
        || catch_unwind(AssertUnwindSafe(parse)),
    );
    references.map_err(|reason| Error::mesh(path, reason))?;
    let models = match parsed {
        Ok(Ok((models, _materials))) => models,
        Ok(Err(e)) => return Err(Error::mesh(path, format!("invalid OBJ: {e}"))),
        Err(_) => return Err(Error::mesh(path, "invalid OBJ: the OBJ parser failed")),
    };

    let mut positions = Vec::new();
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    let mut triangles = Vec::new();
    let mut all_normals = true;
    let mut all_uvs = true;

    for model in &models {
        let m = &model.mesh;
        if m.positions.len() % 3 != 0 || m.indices.len() % 3 != 0 {
            return Err(Error::mesh(
                path,
                format!(
                    "invalid OBJ: object '{}' has incomplete vertex data",
                    model.name
                ),
            ));
        }
        let nv = m.positions.len() / 3;
        let base = positions.len();
        if base + nv > u32::MAX as usize {
            return Err(Error::mesh(path, "OBJ has more than 2^32 − 1 vertices"));
        }
        positions.extend(
            m.positions
                .chunks_exact(3)
                .map(|c| DVec3::new(c[0], c[1], c[2])),
        );
        if m.normals.len() == 3 * nv {
            normals.extend(
                m.normals
                    .chunks_exact(3)
                    .map(|c| DVec3::new(c[0], c[1], c[2]).normalize_or_zero().as_vec3()),
            );
        } else {
            all_normals = false;
        }
        if m.texcoords.len() == 2 * nv {
            uvs.extend(
                m.texcoords
                    .chunks_exact(2)
                    .map(|c| Vec2::new(c[0] as f32, c[1] as f32)),
            );
        } else {
            all_uvs = false;
        }
        for (t, c) in m.indices.chunks_exact(3).enumerate() {
            if let Some(&bad) = c.iter().find(|&&i| i as usize >= nv) {
                return Err(Error::mesh(
                    path,
                    format!(
                        "invalid OBJ: face {t} of object '{}' refers to vertex {bad} of {nv}",
                        model.name
                    ),
                ));
            }
            let b = base as u32;
            triangles.push([c[0] + b, c[1] + b, c[2] + b]);
        }
    }

    if positions.is_empty() || triangles.is_empty() {
        return Err(Error::mesh(path, "OBJ has no faces"));
    }
    // Parsed in f64 and stored relative to the centre: a model placed far from the world
    // origin keeps its shape.
    let (origin, positions) = super::centred(&positions);
    if let Some(p) = positions.iter().find(|p| !p.is_finite()) {
        return Err(Error::mesh(
            path,
            format!(
                "invalid OBJ: a vertex at {p} (from the centre) is outside the range of 32-bit floats"
            ),
        ));
    }
    let normals = if all_normals {
        let mut normals = normals;
        let fixed = repair_normals(&mut normals, &positions, &triangles);
        if fixed > 0 {
            log::warn!(
                "{}: {fixed} zero or invalid normals replaced by smooth normals",
                path.display()
            );
        }
        normals
    } else {
        if !normals.is_empty() {
            log::warn!(
                "{}: only some vertices have normals; computing smooth normals for all",
                path.display()
            );
        }
        smooth_normals(&positions, &triangles)
    };
    let uvs = if all_uvs {
        Some(uvs)
    } else {
        if !uvs.is_empty() {
            log::warn!(
                "{}: only some vertices have texture coordinates; dropping them all",
                path.display()
            );
        }
        None
    };
    let mesh = Mesh {
        origin,
        positions,
        normals,
        uvs,
        triangles,
        ..Mesh::default()
    };
    mesh.validate(path)?;
    Ok(mesh)
}
