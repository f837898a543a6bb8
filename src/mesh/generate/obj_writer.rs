//! Wavefront OBJ output: [`write_obj`], and the atomic write (temporary file, then rename)
//! with a header that [`super::write_all`] shares.

use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::mesh::Mesh;
use crate::{Error, Result};

/// Writes `mesh` as a Wavefront OBJ file (`v`, `vt` when the mesh has uvs, `vn`, and
/// `f a/a/a` faces with one shared index per vertex, or `f a//a` without uvs) atomically: into
/// a temporary file in the same folder, renamed over `path` once complete. The mesh is
/// [validated](Mesh::validate) first.
pub fn write_obj(mesh: &Mesh, path: &Path) -> Result<()> {
    let header = format!(
        "# Written by gabornorm {} (gabornorm::mesh::generate::write_obj).\n",
        env!("CARGO_PKG_VERSION")
    );
    write_obj_with_header(mesh, path, &header)
}

/// [`write_obj`] with `header` (comment lines, each starting with `#`) in place of the
/// default one.
pub fn write_obj_with_header(mesh: &Mesh, path: &Path, header: &str) -> Result<()> {
    mesh.validate(path)?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let file_name = path
        .file_name()
        .ok_or_else(|| Error::param(format!("{}: not a file path", path.display())))?;
    let tmp = dir.join(format!(
        ".{}.tmp{}",
        file_name.to_string_lossy(),
        std::process::id()
    ));
    let io = |e| Error::io(&tmp, e);
    let result = fs::File::create(&tmp).map_err(io).and_then(|file| {
        let mut w = BufWriter::new(file);
        write_obj_to(&mut w, mesh, header).map_err(io)?;
        let file = w.into_inner().map_err(|e| io(e.into_error()))?;
        file.sync_all().map_err(io)?;
        fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
    });
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

fn write_obj_to(w: &mut impl Write, mesh: &Mesh, header: &str) -> std::io::Result<()> {
    w.write_all(header.as_bytes())?;
    writeln!(
        w,
        "# {} vertices, {} triangles",
        mesh.positions.len(),
        mesh.triangles.len()
    )?;
    let num = |x: f32, decimals: usize| {
        let mut s = String::new();
        push_num(&mut s, x, decimals);
        s
    };
    for p in &mesh.positions {
        writeln!(w, "v {} {} {}", num(p.x, 6), num(p.y, 6), num(p.z, 6))?;
    }
    if let Some(uvs) = &mesh.uvs {
        for t in uvs {
            writeln!(w, "vt {} {}", num(t.x, 5), num(t.y, 5))?;
        }
    }
    for n in &mesh.normals {
        writeln!(w, "vn {} {} {}", num(n.x, 5), num(n.y, 5), num(n.z, 5))?;
    }
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| i + 1);
        if mesh.uvs.is_some() {
            writeln!(w, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}")?;
        } else {
            writeln!(w, "f {a}//{a} {b}//{b} {c}//{c}")?;
        }
    }
    Ok(())
}

/// Appends `x` with `decimals` digits after the point, trailing zeros (and a bare "-0") removed.
fn push_num(s: &mut String, x: f32, decimals: usize) {
    let mut t = format!("{x:.decimals$}");
    if t.contains('.') {
        while t.ends_with('0') {
            t.pop();
        }
        if t.ends_with('.') {
            t.pop();
        }
    }
    if t == "-0" {
        t = "0".into();
    }
    s.push_str(&t);
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::mesh::generate::plane;

    #[test]
    fn obj_output_round_trips_the_counts() {
        let dir = std::env::temp_dir().join(format!("gabornorm-generate-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("plane.obj");
        let m = plane(1.0, 3);
        write_obj(&m, &path).unwrap();
        let text = fs::read_to_string(&path).unwrap();
        let count = |prefix: &str| text.lines().filter(|l| l.starts_with(prefix)).count();
        assert!(text.starts_with("# Written by gabornorm"));
        assert_eq!(count("v "), 16);
        assert_eq!(count("vt "), 16);
        assert_eq!(count("vn "), 16);
        assert_eq!(count("f "), 18);
        let face = text.lines().find(|l| l.starts_with("f ")).unwrap();
        let first = face.split_whitespace().nth(1).unwrap();
        let parts: Vec<&str> = first.split('/').collect();
        assert!(
            parts.len() == 3 && parts[0] == parts[1] && parts[1] == parts[2],
            "{face}"
        );
        // Parsed back, positions match to the written precision.
        let v: Vec<Vec3> = text
            .lines()
            .filter(|l| l.starts_with("v "))
            .map(|l| {
                let c: Vec<f32> = l[2..].split(' ').map(|x| x.parse().unwrap()).collect();
                Vec3::new(c[0], c[1], c[2])
            })
            .collect();
        for (a, b) in v.iter().zip(&m.positions) {
            assert!((*a - *b).abs().max_element() < 1e-5);
        }
        // Only the final file is left (the temporary one was renamed).
        let names: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("plane.obj")]);
        // A mesh without uvs writes `f a//a`.
        let mut bare = m.clone();
        bare.uvs = None;
        write_obj(&bare, &path).unwrap();
        let text = fs::read_to_string(&path).unwrap();
        assert!(!text.contains("\nvt ") && text.contains("f 1//1 "));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn numbers_are_short_and_exact_enough() {
        let mut s = String::new();
        for x in [0.5f32, -0.0, 1.0, -0.1234567, 1e-9] {
            push_num(&mut s, x, 6);
            s.push(' ');
        }
        assert_eq!(s, "0.5 0 1 -0.123457 0 ");
    }
}
