//! Mesh loading (glTF 2.0, OBJ), smooth normals and subdivision, on meshes written here and on
//! the real-world test meshes of `tests/data/` (see its README.md).

mod common;

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use gabornorm::mesh::{Mesh, load_gltf_bytes, load_obj_bytes, smooth_normals};
use glam::{Mat4, Quat, Vec2, Vec3};

// ---------------------------------------------------------------------------------------------
// Helpers

use common::data;

/// A fresh, empty scratch folder for one test, removed when dropped.
struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn scratch(name: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("gabornorm-loaders-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    Scratch(dir)
}

fn write(dir: &Path, name: &str, data: impl AsRef<[u8]>) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, data).unwrap();
    p
}

fn base64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in data.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// Builds a one-buffer glTF with an embedded base64 buffer.
#[derive(Default)]
struct GltfBuilder {
    buf: Vec<u8>,
    views: Vec<String>,
    accessors: Vec<String>,
}

impl GltfBuilder {
    fn add(&mut self, bytes: &[u8], count: usize, component: u32, ty: &str) -> usize {
        while !self.buf.len().is_multiple_of(4) {
            self.buf.push(0);
        }
        let offset = self.buf.len();
        self.buf.extend_from_slice(bytes);
        self.views.push(format!(
            r#"{{"buffer":0,"byteOffset":{offset},"byteLength":{}}}"#,
            bytes.len()
        ));
        self.accessors.push(format!(
            r#"{{"bufferView":{},"componentType":{component},"count":{count},"type":"{ty}"}}"#,
            self.views.len() - 1
        ));
        self.accessors.len() - 1
    }

    fn vec3(&mut self, v: &[Vec3]) -> usize {
        let b: Vec<u8> = v
            .iter()
            .flat_map(|p| p.to_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        self.add(&b, v.len(), 5126, "VEC3")
    }

    fn vec2(&mut self, v: &[Vec2]) -> usize {
        let b: Vec<u8> = v
            .iter()
            .flat_map(|p| p.to_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        self.add(&b, v.len(), 5126, "VEC2")
    }

    fn indices_u16(&mut self, tris: &[[u32; 3]]) -> usize {
        let b: Vec<u8> = tris
            .iter()
            .flatten()
            .flat_map(|&i| (i as u16).to_le_bytes())
            .collect();
        self.add(&b, tris.len() * 3, 5123, "SCALAR")
    }

    fn finish(&self, meshes: &str, nodes: &str) -> String {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
"nodes":{nodes},"meshes":{meshes},
"buffers":[{{"byteLength":{},"uri":"data:application/octet-stream;base64,{}"}}],
"bufferViews":[{}],"accessors":[{}]}}"#,
            self.buf.len(),
            base64(&self.buf),
            self.views.join(","),
            self.accessors.join(",")
        )
    }
}

/// A cube of side 1 centred at the origin: 24 vertices (4 per face), per-face normals, UVs
/// unique per vertex, counter-clockwise seen from outside.
fn cube() -> Mesh {
    let faces = [
        (Vec3::X, Vec3::Y, Vec3::Z),
        (Vec3::NEG_X, Vec3::Z, Vec3::Y),
        (Vec3::Y, Vec3::Z, Vec3::X),
        (Vec3::NEG_Y, Vec3::X, Vec3::Z),
        (Vec3::Z, Vec3::X, Vec3::Y),
        (Vec3::NEG_Z, Vec3::Y, Vec3::X),
    ];
    let mut m = Mesh {
        uvs: Some(Vec::new()),
        ..Default::default()
    };
    for (f, (n, u, v)) in faces.into_iter().enumerate() {
        assert_eq!(u.cross(v), n);
        let base = m.positions.len() as u32;
        for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            m.positions.push((n + u * a + v * b) * 0.5);
            m.normals.push(n);
            m.uvs.as_mut().unwrap().push(Vec2::new(
                (f as f32 + (a + 1.0) * 0.4 + 0.1) / 6.0,
                (b + 1.0) * 0.4 + 0.1,
            ));
        }
        m.triangles.push([base, base + 1, base + 2]);
        m.triangles.push([base, base + 2, base + 3]);
    }
    m
}

fn obj_text(m: &Mesh, with_normals: bool) -> String {
    let mut s = String::from("# test cube\n");
    for p in &m.positions {
        s += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    for t in m.uvs.as_ref().unwrap() {
        s += &format!("vt {} {}\n", t.x, t.y);
    }
    if with_normals {
        for n in &m.normals {
            s += &format!("vn {} {} {}\n", n.x, n.y, n.z);
        }
    }
    for t in &m.triangles {
        s += "f";
        for i in t.map(|i| i + 1) {
            s += &if with_normals {
                format!(" {i}/{i}/{i}")
            } else {
                format!(" {i}/{i}")
            };
        }
        s += "\n";
    }
    s
}

/// glTF of `local` under a two-node hierarchy: node 0 (`translation`) → node 1 (`rotation`,
/// `scale`, the mesh). UVs are written in glTF's top-left convention.
fn cube_gltf(local: &Mesh, with_normals: bool, t: Vec3, r: Quat, s: Vec3) -> String {
    let mut b = GltfBuilder::default();
    let pos = b.vec3(&local.positions);
    let nrm = b.vec3(&local.normals);
    let flipped: Vec<Vec2> = local
        .uvs
        .as_ref()
        .unwrap()
        .iter()
        .map(|uv| Vec2::new(uv.x, 1.0 - uv.y))
        .collect();
    let uv = b.vec2(&flipped);
    let idx = b.indices_u16(&local.triangles);
    let normal_attr = if with_normals {
        format!(r#","NORMAL":{nrm}"#)
    } else {
        String::new()
    };
    let meshes = format!(
        r#"[{{"primitives":[{{"attributes":{{"POSITION":{pos}{normal_attr},"TEXCOORD_0":{uv}}},"indices":{idx}}}]}}]"#
    );
    let nodes = format!(
        r#"[{{"translation":[{},{},{}],"children":[1]}},
{{"rotation":[{},{},{},{}],"scale":[{},{},{}],"mesh":0}}]"#,
        t.x, t.y, t.z, r.x, r.y, r.z, r.w, s.x, s.y, s.z
    );
    b.finish(&meshes, &nodes)
}

fn assert_close3(a: &[Vec3], b: &[Vec3], tol: f32, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths differ");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((*x - *y).length() <= tol, "{what} {i}: {x:?} vs {y:?}");
    }
}

/// Non-empty, finite, unit normals, indices in range, per-vertex arrays of the right length.
fn assert_sane(m: &Mesh, what: &str) {
    m.validate(Path::new(what))
        .unwrap_or_else(|e| panic!("{what}: {e}"));
    assert!(
        !m.triangles.is_empty() && !m.positions.is_empty(),
        "{what}: empty"
    );
    for (i, n) in m.normals.iter().enumerate() {
        assert!(
            (n.length() - 1.0).abs() < 1e-4,
            "{what}: normal {i} = {n:?}"
        );
    }
    assert!(
        m.positions.iter().all(|p| p.is_finite()),
        "{what}: non-finite"
    );
    if let Some(uvs) = &m.uvs {
        assert_eq!(uvs.len(), m.positions.len(), "{what}: uv count");
    }
}

/// How many triangles use each (undirected) edge.
fn edge_use(tris: &[[u32; 3]]) -> HashMap<(u32, u32), usize> {
    let mut m = HashMap::new();
    for t in tris {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *m.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    m
}

/// Total length of the edges not shared by exactly two triangles (boundaries, non-manifold
/// edges): conforming subdivision keeps it, a crack adds to it.
fn open_edge_length(m: &Mesh) -> f64 {
    edge_use(&m.triangles)
        .iter()
        .filter(|&(_, &n)| n != 2)
        .map(|(&(a, b), &n)| {
            n as f64 * f64::from(m.positions[a as usize].distance(m.positions[b as usize]))
        })
        .sum()
}

fn key(p: Vec3) -> [i64; 3] {
    (p * 1e4).round().as_i64vec3().to_array()
}

// ---------------------------------------------------------------------------------------------
// Same geometry as glTF and as OBJ

#[test]
fn gltf_and_obj_of_the_same_geometry_load_the_same() {
    let dir = scratch("same");
    let local = cube();
    let (t, r, s) = (
        Vec3::new(1.0, -2.0, 3.5),
        Quat::from_rotation_y(0.5) * Quat::from_rotation_x(-0.3),
        Vec3::splat(2.0),
    );
    let world = Mat4::from_translation(t) * Mat4::from_scale_rotation_translation(s, r, Vec3::ZERO);
    let expected = Mesh {
        origin: glam::DVec3::ZERO,
        positions: local
            .positions
            .iter()
            .map(|&p| world.transform_point3(p))
            .collect(),
        normals: local.normals.iter().map(|&n| r * n).collect(),
        uvs: local.uvs.clone(),
        triangles: local.triangles.clone(),
        ..Mesh::default()
    };

    for with_normals in [true, false] {
        let tag = if with_normals { "normals" } else { "smooth" };
        let obj = write(
            &dir,
            &format!("cube_{tag}.obj"),
            obj_text(&expected, with_normals),
        );
        let gltf = write(
            &dir,
            &format!("cube_{tag}.gltf"),
            cube_gltf(&local, with_normals, t, r, s),
        );
        let a = Mesh::load(&obj).unwrap_or_else(|e| panic!("{e}"));
        let b = Mesh::load(&gltf).unwrap_or_else(|e| panic!("{e}"));
        assert_sane(&a, "obj");
        assert_sane(&b, "gltf");
        assert_eq!(a.triangles, b.triangles, "{tag}: triangles");
        assert_eq!(a.triangles, expected.triangles, "{tag}: triangles");
        assert_close3(
            &a.world_positions(),
            &expected.positions,
            1e-5,
            "obj position",
        );
        assert_close3(
            &b.world_positions(),
            &expected.positions,
            1e-5,
            "gltf position",
        );
        assert_close3(&a.normals, &b.normals, 1e-5, "normal (obj vs gltf)");
        if with_normals {
            assert_close3(&b.normals, &expected.normals, 1e-5, "gltf normal");
        } else {
            // Smooth normals of a cube, welded at the corners: along the corner diagonals.
            for (n, p) in b.normals.iter().zip(&local.positions) {
                let diag = (r * p.signum()).normalize();
                assert!((*n - diag).length() < 1e-4, "{n:?} vs {diag:?}");
            }
        }
        let (ua, ub) = (a.uvs.as_ref().unwrap(), b.uvs.as_ref().unwrap());
        for (i, (x, y)) in ua.iter().zip(ub).enumerate() {
            assert!((*x - *y).length() < 1e-6, "uv {i}: {x:?} vs {y:?}");
        }
        assert!(
            (a.surface_area() - 24.0).abs() < 1e-3,
            "{}",
            a.surface_area()
        );
    }
}

#[test]
fn mirroring_transform_flips_winding_and_keeps_normals_outward() {
    let dir = scratch("mirror");
    let local = cube();
    let path = write(
        &dir,
        "mirrored.gltf",
        cube_gltf(
            &local,
            true,
            Vec3::ZERO,
            Quat::from_rotation_z(0.25),
            Vec3::new(-1.0, 1.5, 1.0),
        ),
    );
    let m = Mesh::load(&path).unwrap();
    assert_sane(&m, "mirrored");
    let mut checked = 0;
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        let face = (b - a).cross(c - a).normalize();
        let centre = (a + b + c) / 3.0;
        assert!(face.dot(centre) > 0.0, "winding not flipped: {t:?}");
        for i in t {
            assert!(
                m.normals[*i as usize].dot(face) > 0.999,
                "vertex normal disagrees with face"
            );
        }
        checked += 1;
    }
    assert_eq!(checked, 12);
}

#[test]
fn triangle_strips_and_fans_are_converted() {
    let dir = scratch("strips");
    let quad = [
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
        Vec3::new(1.0, 2.0, 0.0),
    ];
    let fan = [
        Vec3::new(5.0, 0.0, 0.0),
        Vec3::new(6.0, 0.0, 0.0),
        Vec3::new(6.0, 1.0, 0.0),
        Vec3::new(5.0, 1.0, 0.0),
    ];
    let mut b = GltfBuilder::default();
    let s = b.vec3(&quad);
    let f = b.vec3(&fan);
    let l = b.vec3(&fan);
    let meshes = format!(
        r#"[{{"primitives":[{{"attributes":{{"POSITION":{s}}},"mode":5}},
{{"attributes":{{"POSITION":{f}}},"mode":6}},{{"attributes":{{"POSITION":{l}}},"mode":1}}]}}]"#
    );
    let path = write(&dir, "strip.gltf", b.finish(&meshes, r#"[{"mesh":0}]"#));
    let m = Mesh::load(&path).unwrap();
    assert_sane(&m, "strip");
    // 4 from the strip, 2 from the fan, none from the lines.
    assert_eq!(m.triangles.len(), 6);
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        assert!((b - a).cross(c - a).z > 0.0, "clockwise triangle {t:?}");
    }
    assert!((m.surface_area() - 3.0).abs() < 1e-6);
    // Lines only → no triangles → an error, not an empty mesh.
    let mut b = GltfBuilder::default();
    let l = b.vec3(&fan);
    let meshes = format!(r#"[{{"primitives":[{{"attributes":{{"POSITION":{l}}},"mode":3}}]}}]"#);
    let path = write(&dir, "lines.gltf", b.finish(&meshes, r#"[{"mesh":0}]"#));
    let e = Mesh::load(&path).unwrap_err().to_string();
    assert!(e.contains("lines.gltf") && e.contains("triangle"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// Shared test meshes

fn loadable_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n != "unsupported") {
                loadable_files(&p, out);
            }
        } else if p
            .extension()
            .is_some_and(|e| e == "obj" || e == "gltf" || e == "glb")
        {
            out.push(p);
        }
    }
}

#[test]
fn every_shared_mesh_loads_with_the_expected_triangle_count() {
    let expected: HashMap<&str, usize> = [
        ("boot.obj", 39_906),
        ("icosphere.obj", 1280),
        ("bunny_small.obj", 6598),
        ("box.glb", 12),
        ("Box.gltf", 12),
        ("box_embedded.gltf", 12),
        ("box_vertex_colors.glb", 12),
        ("two_cubes.glb", 24),
        // 6 meshes: (2880 + 240 + 372 + 36 + 186 + 2 × 3456) / 3, the last one instanced twice.
        ("shape_collection.glb", 3542),
        ("sparse_accessor_embedded.gltf", 12),
        ("triangle_without_indices_embedded.gltf", 1),
        ("simple_meshes_embedded.gltf", 2),
        ("fox.glb", 576),
        ("kenney_alien.glb", 292),
        ("barycentric_embedded.gltf", 2),
        ("MaterialsVariantsShoe.gltf", 22_700),
    ]
    .into_iter()
    .collect();
    let mut files = Vec::new();
    loadable_files(&data("gltf"), &mut files);
    loadable_files(&data("real"), &mut files);
    assert!(files.len() >= 19, "only {} test meshes found", files.len());
    let mut seen = HashSet::new();
    for f in &files {
        let name = f.file_name().unwrap().to_str().unwrap();
        let m = Mesh::load(f).unwrap_or_else(|e| panic!("{e}"));
        assert_sane(&m, name);
        if let Some(&n) = expected.get(name) {
            assert_eq!(m.triangles.len(), n, "{name}: triangle count");
            seen.insert(name);
        }
        // OBJ quads: at least one triangle per face line.
        if name.ends_with(".obj") {
            let text = std::fs::read_to_string(f).unwrap();
            let faces = text.lines().filter(|l| l.starts_with("f ")).count();
            assert!(m.triangles.len() >= faces, "{name}");
        }
    }
    assert_eq!(seen.len(), expected.len(), "missing: {:?}", {
        let mut v: Vec<_> = expected.keys().filter(|k| !seen.contains(*k)).collect();
        v.sort();
        v
    });
}

#[test]
fn uvs_are_loaded_where_the_files_have_them() {
    for (rel, has) in [
        ("real/fedora_hat.obj", true),
        ("real/shoes01.obj", true),
        ("real/shoe_gltf/MaterialsVariantsShoe.gltf", true),
        ("gltf/box_vertex_colors.glb", true),
        ("gltf/kenney_alien.glb", true),
        ("real/boot.obj", false),
        ("gltf/box.glb", false),
    ] {
        let m = Mesh::load(&data(rel)).unwrap();
        assert_eq!(m.uvs.is_some(), has, "{rel}");
        if let Some(t) = m.uv_tangents() {
            for (i, (t, n)) in t.iter().zip(&m.normals).enumerate() {
                assert!((t.length() - 1.0).abs() < 1e-4, "{rel}: tangent {i} {t:?}");
                assert!(t.dot(*n).abs() < 1e-3, "{rel}: tangent {i} not ⟂ normal");
            }
        }
    }
}

/// Vertex colours and application-specific attributes are kept, as stored; at most
/// `MAX_VERTEX_ATTRIBUTES` of them, an unreadable one is skipped (the mesh still loads), and
/// one that only some primitives have is dropped, except a colour (white where missing).
#[test]
fn extra_vertex_attributes_are_kept_within_bounds() {
    let colours = Mesh::load(&data("gltf/box_vertex_colors.glb")).unwrap();
    let colour = colours
        .attributes
        .iter()
        .find(|a| a.name == "COLOR_0")
        .unwrap();
    assert!((3..=4).contains(&colour.components));
    assert!(colour.values.iter().all(|v| (0.0..=1.0).contains(v)));
    assert!(colour.values.iter().any(|&v| v < 0.99), "not all white");
    let custom = Mesh::load(&data("gltf/barycentric_embedded.gltf")).unwrap();
    let names: Vec<&str> = custom.attributes.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, ["__BARYCENTRIC", "COLOR_0"]);

    let dir = scratch("gltf_attributes");
    // Ten custom attributes over the position accessor, one pointing nowhere.
    let many = triangle_gltf(|s| {
        let extra: String = (0..10).map(|k| format!(r#","_A{k}":0"#)).collect();
        s.replace(
            r#""POSITION":0"#,
            &format!(r#""POSITION":0{extra},"_BROKEN":9"#),
        )
    });
    let m = Mesh::load(&write(&dir, "many.gltf", many)).unwrap();
    assert_eq!(m.attributes.len(), gabornorm::mesh::MAX_VERTEX_ATTRIBUTES);
    assert!(
        m.attributes
            .iter()
            .all(|a| a.components == 3 && a.values.len() == 9)
    );
    // Two primitives; only the first has _A and COLOR_0.
    let mixed = triangle_gltf(|s| {
        let primitive = r#"{"attributes":{"POSITION":0},"indices":1}"#;
        s.replace(
            primitive,
            &format!(
                r#"{{"attributes":{{"POSITION":0,"_A":0,"COLOR_0":0}},"indices":1}},{primitive}"#
            ),
        )
    });
    let m = Mesh::load(&write(&dir, "mixed.gltf", mixed)).unwrap();
    assert_eq!(m.triangles.len(), 2);
    let names: Vec<&str> = m.attributes.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, ["COLOR_0"]);
    assert_eq!(&m.attributes[0].values[9..], &[1.0; 9]);
    assert_eq!(m.triangle_parts, Some(vec![0, 1]));
}

#[test]
fn gltf_node_transforms_and_instancing() {
    // Mesh 5 (2304 vertices) is instanced by the last two nodes, at x = +6 and x = −6; the
    // loader walks the scene in document order, so the two copies are the last vertices.
    let m = Mesh::load(&data("gltf/shape_collection.glb")).unwrap();
    assert_eq!(m.positions.len(), 1984 + 240 + 192 + 24 + 128 + 2 * 2304);
    let n = m.positions.len();
    let world = m.world_positions();
    let (plus, minus) = (&world[n - 4608..n - 2304], &world[n - 2304..]);
    for (p, q) in plus.iter().zip(minus) {
        assert!(
            (*p - Vec3::new(12.0, 0.0, 0.0) - *q).length() < 1e-5,
            "{p:?} vs {q:?}"
        );
    }
    assert_close3(
        &m.normals[n - 4608..n - 2304],
        &m.normals[n - 2304..],
        1e-6,
        "normals",
    );
    assert!(plus.iter().all(|p| p.x > 4.0) && minus.iter().all(|p| p.x < -4.0));
    let tail = &m.triangles[m.triangles.len() - 1152..];
    assert!(
        tail.iter().flatten().all(|&i| i as usize >= n - 2304),
        "instance indices"
    );

    // simple_meshes: one triangle, instanced at x = 0 and x = 1.
    let m = Mesh::load(&data("gltf/simple_meshes_embedded.gltf")).unwrap();
    let keys: HashSet<[i64; 3]> = m.world_positions().iter().map(|&p| key(p)).collect();
    for p in [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [2.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
    ] {
        assert!(keys.contains(&key(Vec3::from_array(p))), "missing {p:?}");
    }

    // two_cubes: TRS translations ±2, no normals in the file (smooth ones computed).
    let m = Mesh::load(&data("gltf/two_cubes.glb")).unwrap();
    let (lo, hi) = m.bounds();
    assert!(
        lo.x < -1.5 && hi.x > 1.5,
        "translations not applied: {lo:?} {hi:?}"
    );
    assert!(
        m.world_positions().iter().all(|p| p.x.abs() > 0.5),
        "a cube sits at the origin"
    );

    // box.glb: a −90° rotation about X on the parent node; normals stay axis-aligned.
    let m = Mesh::load(&data("gltf/box.glb")).unwrap();
    let (lo, hi) = m.bounds();
    let centre = (lo + hi) * 0.5;
    for n in &m.normals {
        assert!((n.abs().max_element() - 1.0).abs() < 1e-5, "{n:?}");
    }
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        let face = (b - a).cross(c - a).normalize();
        assert!(
            face.dot(m.normals[t[0] as usize]) > 0.99,
            "winding vs normal"
        );
        assert!(face.dot((a + b + c) / 3.0 - centre) > 0.0, "inward face");
    }
}

#[test]
fn sparse_accessor_values_are_applied() {
    let m = Mesh::load(&data("gltf/sparse_accessor_embedded.gltf")).unwrap();
    assert_eq!(m.positions.len(), 14);
    let keys: HashSet<[i64; 3]> = m.world_positions().iter().map(|&p| key(p)).collect();
    // Elements 8, 10, 12 are replaced by the sparse values.
    for p in [[1.0, 2.0, 0.0], [3.0, 3.0, 0.0], [5.0, 4.0, 0.0]] {
        assert!(
            keys.contains(&key(Vec3::from_array(p))),
            "sparse value {p:?} missing"
        );
    }
    for p in [[1.0, 1.0, 0.0], [3.0, 1.0, 0.0], [5.0, 1.0, 0.0]] {
        assert!(
            !keys.contains(&key(Vec3::from_array(p))),
            "base value {p:?} not replaced"
        );
    }
    // Unchanged base values are still there.
    for p in [
        [0.0, 1.0, 0.0],
        [2.0, 1.0, 0.0],
        [6.0, 1.0, 0.0],
        [6.0, 0.0, 0.0],
    ] {
        assert!(
            keys.contains(&key(Vec3::from_array(p))),
            "base value {p:?} missing"
        );
    }
}

#[test]
fn unsupported_extensions_fail_with_a_clear_error() {
    for (rel, file, exts) in [
        (
            "gltf/unsupported/box_draco/BoxDraco.gltf",
            "BoxDraco.gltf",
            &["KHR_draco_mesh_compression"][..],
        ),
        (
            "gltf/unsupported/box_meshopt.glb",
            "box_meshopt.glb",
            &["EXT_meshopt_compression", "KHR_mesh_quantization"][..],
        ),
        (
            "gltf/unsupported/unknown_required_ext/ACMEBox.gltf",
            "ACMEBox.gltf",
            &["ACME_gizmo"][..],
        ),
    ] {
        let e = Mesh::load(&data(rel)).expect_err(rel).to_string();
        assert!(e.contains(file), "{rel}: error does not name the file: {e}");
        for ext in exts {
            assert!(e.contains(ext), "{rel}: error does not name {ext}: {e}");
        }
        assert!(!e.contains('\n'), "{rel}: multi-line error: {e}");
    }
    // Every file in unsupported/ fails (new cases included).
    let mut files = Vec::new();
    let root = data("gltf/unsupported");
    for e in std::fs::read_dir(&root).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            for f in std::fs::read_dir(&p).unwrap() {
                files.push(f.unwrap().path());
            }
        } else {
            files.push(p);
        }
    }
    let files: Vec<_> = files
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "gltf" || e == "glb"))
        .collect();
    assert!(files.len() >= 3);
    for f in files {
        assert!(Mesh::load(&f).is_err(), "{} loaded", f.display());
    }
}

// ---------------------------------------------------------------------------------------------
// Malformed input: always an Err, never a panic

fn assert_err_names(path: &Path, what: &str) -> String {
    let e = Mesh::load(path)
        .err()
        .unwrap_or_else(|| panic!("{what}: {} loaded", path.display()))
        .to_string();
    let name = path.file_name().unwrap().to_str().unwrap();
    assert!(
        e.contains(name),
        "{what}: error does not name the file: {e}"
    );
    assert!(!e.contains('\n'), "{what}: multi-line error: {e}");
    e
}

#[test]
fn malformed_files_are_errors() {
    let dir = scratch("malformed");
    let glb = std::fs::read(data("gltf/box.glb")).unwrap();
    let e = assert_err_names(
        &write(&dir, "truncated.glb", &glb[..glb.len() / 2]),
        "truncated",
    );
    assert!(e.contains("truncated"), "{e}");
    assert_err_names(
        &write(&dir, "garbage.gltf", "{\"asset\": {\"version\": [1, 2"),
        "garbage",
    );
    assert_err_names(
        &write(&dir, "binary.gltf", [0u8, 159, 146, 150, 7, 7]),
        "binary",
    );
    let e = assert_err_names(
        &write(&dir, "range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"),
        "out-of-range OBJ face",
    );
    assert!(
        e.to_lowercase().contains("bounds") || e.contains("range"),
        "{e}"
    );
    assert_err_names(
        &write(&dir, "zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"),
        "0 index",
    );
    assert_err_names(
        &write(&dir, "nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
        "NaN",
    );
    assert_err_names(
        &write(&dir, "nofaces.obj", "v 0 0 0\nv 1 0 0\n"),
        "no faces",
    );
    assert_err_names(&write(&dir, "text.obj", "hello world\n\u{0}\u{1}"), "text");
    for name in ["empty.obj", "empty.gltf", "empty.glb"] {
        let e = assert_err_names(&write(&dir, name, ""), name);
        assert!(e.contains("empty"), "{e}");
    }
    let e = assert_err_names(&dir.join("does_not_exist.obj"), "nonexistent");
    assert!(!e.is_empty());
    assert_err_names(&dir.join("does_not_exist.glb"), "nonexistent glb");
    let e = assert_err_names(&write(&dir, "mesh.stl", "solid x"), "stl");
    assert!(e.contains("stl"), "{e}");
    assert_err_names(&write(&dir, "noextension", "v 0 0 0"), "no extension");
    assert_err_names(&write(&dir, "json.glb", "{}"), "json in .glb");
    assert_err_names(
        &write(&dir, "v1.gltf", r#"{"asset":{"version":"1.0"}}"#),
        "glTF 1",
    );
    assert_err_names(
        &write(&dir, "nothing.gltf", r#"{"asset":{"version":"2.0"}}"#),
        "no mesh",
    );
}

/// A targeted edit of a glTF's JSON text.
type Edit = Box<dyn Fn(String) -> String>;

/// A valid little glTF with one triangle, whose JSON can then be broken in targeted ways.
fn triangle_gltf(edit: impl Fn(String) -> String) -> String {
    let mut b = GltfBuilder::default();
    let p = b.vec3(&[Vec3::ZERO, Vec3::X, Vec3::Y]);
    let i = b.indices_u16(&[[0, 1, 2]]);
    let meshes =
        format!(r#"[{{"primitives":[{{"attributes":{{"POSITION":{p}}},"indices":{i}}}]}}]"#);
    edit(b.finish(&meshes, r#"[{"mesh":0}]"#))
}

#[test]
fn malformed_gltf_structures_are_errors() {
    let dir = scratch("gltf_structures");
    let ok = write(&dir, "ok.gltf", triangle_gltf(|s| s));
    assert_eq!(Mesh::load(&ok).unwrap().triangles.len(), 1);

    let cases: Vec<(&str, Edit)> = vec![
        (
            "cycle.gltf",
            Box::new(|s| {
                s.replace(
                    r#"[{"mesh":0}]"#,
                    r#"[{"mesh":0,"children":[1]},{"children":[0]}]"#,
                )
            }),
        ),
        (
            "badnode.gltf",
            Box::new(|s| s.replace(r#""nodes":[0]"#, r#""nodes":[7]"#)),
        ),
        (
            "badmesh.gltf",
            Box::new(|s| s.replace(r#"{"mesh":0}"#, r#"{"mesh":3}"#)),
        ),
        (
            "badscene.gltf",
            Box::new(|s| s.replace(r#""scene":0"#, r#""scene":4"#)),
        ),
        (
            "badaccessor.gltf",
            Box::new(|s| s.replace(r#""POSITION":0"#, r#""POSITION":9"#)),
        ),
        (
            "badview.gltf",
            Box::new(|s| s.replace(r#""bufferView":1"#, r#""bufferView":5"#)),
        ),
        (
            "badbuffer.gltf",
            Box::new(|s| {
                s.replace(
                    r#""buffer":0,"byteOffset":0"#,
                    r#""buffer":2,"byteOffset":0"#,
                )
            }),
        ),
        (
            "bigcount.gltf",
            Box::new(|s| {
                s.replace(
                    r#""count":3,"type":"VEC3""#,
                    r#""count":4000000000,"type":"VEC3""#,
                )
            }),
        ),
        (
            "zerocount.gltf",
            Box::new(|s| s.replace(r#""count":3,"type":"VEC3""#, r#""count":0,"type":"VEC3""#)),
        ),
        (
            "offset.gltf",
            Box::new(|s| {
                s.replace(
                    r#""byteOffset":0,"byteLength":36"#,
                    r#""byteOffset":99999,"byteLength":36"#,
                )
            }),
        ),
        (
            "index.gltf",
            Box::new(|s| {
                s.replace(
                    r#""count":3,"type":"SCALAR""#,
                    r#""count":3,"type":"SCALAR","byteOffset":2"#,
                )
            }),
        ),
        (
            "shortbuffer.gltf",
            Box::new(|s| s.replace(r#""byteLength":42,"uri""#, r#""byteLength":4200,"uri""#)),
        ),
        (
            "base64.gltf",
            Box::new(|s| s.replace("base64,", "base64,*")),
        ),
        (
            "external.gltf",
            Box::new(|s| {
                s.replace(
                    r#""uri":"data:application/octet-stream;base64,"#,
                    r#""uri":"missing.bin","x":""#,
                )
            }),
        ),
        (
            "http.gltf",
            Box::new(|s| {
                s.replace(
                    r#""uri":"data:application/octet-stream;base64,"#,
                    r#""uri":"https://example.invalid/a.bin","x":""#,
                )
            }),
        ),
        (
            "nouri.gltf",
            Box::new(|s| {
                s.replace(
                    r#""uri":"data:application/octet-stream;base64,"#,
                    r#""x":""#,
                )
            }),
        ),
        (
            "type.gltf",
            Box::new(|s| s.replace(r#""type":"VEC3""#, r#""type":"VEC2""#)),
        ),
        (
            "component.gltf",
            Box::new(|s| s.replace(r#""componentType":5126"#, r#""componentType":5127"#)),
        ),
        (
            "quantized.gltf",
            Box::new(|s| s.replace(r#""componentType":5126"#, r#""componentType":5123"#)),
        ),
        (
            "matrix.gltf",
            Box::new(|s| {
                s.replace(
                    r#"{"mesh":0}"#,
                    r#"{"mesh":0,"matrix":[1,0,0,0,0,1,0,0,0,0,1,0,0,0,0]}"#,
                )
            }),
        ),
        (
            "nanmatrix.gltf",
            Box::new(|s| s.replace(r#"{"mesh":0}"#, r#"{"mesh":0,"scale":[1e39,1,1]}"#)),
        ),
        (
            "required.gltf",
            Box::new(|s| {
                s.replacen(
                    '{',
                    r#"{"extensionsRequired":["KHR_draco_mesh_compression"],"#,
                    1,
                )
            }),
        ),
    ];
    for (name, edit) in &cases {
        let json = triangle_gltf(edit);
        assert_ne!(json, triangle_gltf(|s| s), "{name}: edit did not apply");
        let path = write(&dir, name, json);
        assert_err_names(&path, name);
    }
    // An index that is out of range.
    let mut b = GltfBuilder::default();
    let p = b.vec3(&[Vec3::ZERO, Vec3::X, Vec3::Y]);
    let i = b.indices_u16(&[[0, 1, 3]]);
    let meshes =
        format!(r#"[{{"primitives":[{{"attributes":{{"POSITION":{p}}},"indices":{i}}}]}}]"#);
    let path = write(
        &dir,
        "index_range.gltf",
        b.finish(&meshes, r#"[{"mesh":0}]"#),
    );
    let e = assert_err_names(&path, "index out of range");
    assert!(e.contains("out of range"), "{e}");
    // Harmless required extensions (materials only) do not stop loading.
    let path = write(
        &dir,
        "unlit.gltf",
        triangle_gltf(|s| s.replacen('{', r#"{"extensionsRequired":["KHR_materials_unlit"],"#, 1)),
    );
    assert_eq!(Mesh::load(&path).unwrap().triangles.len(), 1);
}

/// A tiny deterministic generator for the mutation tests.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> usize {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 33) as usize
    }
}

fn load_checked(bytes: &[u8], dir: Option<&Path>, name: &str) {
    let path = Path::new(name);
    let r = if name.ends_with(".obj") {
        load_obj_bytes(bytes, path)
    } else {
        load_gltf_bytes(bytes, dir, path, &Default::default())
    };
    // Either outcome is fine; what is loaded must be consistent, and nothing may panic.
    if let Ok(m) = r
        && m.validate(path).is_ok()
    {
        let _ = m.bounds();
        let _ = m.uv_tangents();
    }
}

#[test]
fn truncated_and_mutated_files_never_panic() {
    let glb = std::fs::read(data("gltf/box.glb")).unwrap();
    for len in 0..glb.len() {
        load_checked(&glb[..len], None, "box.glb");
    }
    let mut rng = Lcg(7);
    for _ in 0..2000 {
        let mut b = glb.clone();
        for _ in 0..1 + rng.next() % 4 {
            let i = rng.next() % b.len();
            b[i] = rng.next() as u8;
        }
        load_checked(&b, None, "box.glb");
    }
    // Digit mutations keep the JSON valid and move offsets, counts and indices around.
    for rel in [
        "gltf/sparse_accessor_embedded.gltf",
        "gltf/box_embedded.gltf",
        "gltf/simple_meshes_embedded.gltf",
    ] {
        let text = std::fs::read(data(rel)).unwrap();
        let digits: Vec<usize> = (0..text.len())
            .filter(|&i| text[i].is_ascii_digit() && !text[..i].ends_with(b"base64,"))
            .collect();
        for _ in 0..1500 {
            let mut b = text.clone();
            for _ in 0..1 + rng.next() % 3 {
                let i = digits[rng.next() % digits.len()];
                b[i] = b'0' + (rng.next() % 10) as u8;
            }
            load_checked(&b, None, "mutated.gltf");
        }
    }
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvn 0 0 1\n\
               f 1/1/1 2/2/1 3/1/1\nf -1/-1/-1 -2/-2/-1 -3/-1/-1 2/1/1\n";
    let bytes = obj.as_bytes();
    for _ in 0..3000 {
        let mut b = bytes.to_vec();
        for _ in 0..1 + rng.next() % 3 {
            let i = rng.next() % b.len();
            b[i] = b"0123456789-/ nf\n"[rng.next() % 16];
        }
        load_checked(&b, None, "mutated.obj");
    }
}

// ---------------------------------------------------------------------------------------------
// Normals and subdivision

#[test]
fn icosphere_smooth_normals_point_outward_and_match_the_sphere() {
    let m = Mesh::load(&data("real/icosphere.obj")).unwrap();
    assert_eq!(m.positions.len(), 642);
    let centre = m.positions.iter().sum::<Vec3>() / m.positions.len() as f32;
    let direct = smooth_normals(&m.positions, &m.triangles);
    for normals in [&m.normals, &direct] {
        let mut worst = 1.0f32;
        for (p, n) in m.positions.iter().zip(normals.iter()) {
            let radial = (*p - centre).normalize();
            assert!(n.dot(*p - centre) > 0.0, "inward normal at {p:?}");
            worst = worst.min(n.dot(radial));
        }
        // Within about 1° of the analytic normal everywhere.
        assert!(worst > 1f32.to_radians().cos(), "worst cos {worst}");
    }
}

#[test]
fn subdivision_bounds_edges_keeps_watertightness_and_area() {
    let mut m = Mesh::load(&data("real/icosphere.obj")).unwrap();
    let uses = edge_use(&m.triangles);
    assert!(uses.values().all(|&n| n == 2), "icosphere is not closed");
    let area = m.surface_area();
    let h = m.max_edge_length() / 3.3;
    let before = m.triangles.len();
    let report = m.subdivide_to_max_edge(h).unwrap();
    assert_eq!(report.triangles_before, before);
    assert_eq!(report.triangles_after, m.triangles.len());
    assert!(report.triangles_after >= before * 9, "{report:?}");
    assert!(report.rounds >= 2, "{report:?}");
    assert_sane(&m, "subdivided icosphere");
    assert!(
        m.max_edge_length() <= h * (1.0 + 1e-5),
        "{} > {h}",
        m.max_edge_length()
    );
    let uses = edge_use(&m.triangles);
    assert!(
        uses.values().all(|&n| n == 2),
        "cracks: {} edges not shared by exactly two triangles",
        uses.values().filter(|&&n| n != 2).count()
    );
    assert!((m.surface_area() - area).abs() / area < 1e-4);
    // Euler characteristic of a sphere: V − E + F = 2 (no duplicated midpoints).
    let (v, e, f) = (
        m.positions.len() as i64,
        uses.len() as i64,
        m.triangles.len() as i64,
    );
    assert_eq!(v - e + f, 2);

    // A mesh with UVs and open boundaries: the shoe.
    let mut shoe = Mesh::load(&data("real/shoe_gltf/MaterialsVariantsShoe.gltf")).unwrap();
    let area = shoe.surface_area();
    let boundary_before = open_edge_length(&shoe);
    let h = shoe.mean_edge_length() * 0.7;
    shoe.subdivide_to_max_edge(h).unwrap();
    assert_sane(&shoe, "subdivided shoe");
    assert!(shoe.max_edge_length() <= h * (1.0 + 1e-5));
    assert!((shoe.surface_area() - area).abs() / area < 1e-4);
    // Boundary edges may be split, but no crack appears: the boundary keeps its length.
    let boundary_after = open_edge_length(&shoe);
    assert!(boundary_before > 0.0, "the shoe has no boundary");
    assert!(
        (boundary_after - boundary_before).abs() / boundary_before < 1e-4,
        "boundary length {boundary_before} → {boundary_after}"
    );
    assert!(shoe.uv_tangents().is_some());

    // Runaway growth is refused and leaves the mesh as it was.
    let mut boot = Mesh::load(&data("real/boot.obj")).unwrap();
    let copy = boot.clone();
    let e = boot.subdivide_to_max_edge(boot.mean_edge_length() / 1000.0);
    assert!(e.unwrap_err().to_string().contains("triangles"));
    assert_eq!(boot, copy);
}

#[test]
fn subdivision_of_the_boot_is_conforming() {
    let mut m = Mesh::load(&data("real/boot.obj")).unwrap();
    let before = edge_use(&m.triangles);
    let closed_before = before.values().all(|&n| n == 2);
    let open_length_before = open_edge_length(&m);
    let area = m.surface_area();
    let h = m.mean_edge_length() * 0.8;
    m.subdivide_to_max_edge(h).unwrap();
    assert!(m.max_edge_length() <= h * (1.0 + 1e-5));
    assert!((m.surface_area() - area).abs() / area < 1e-4);
    assert_sane(&m, "subdivided boot");
    let after = edge_use(&m.triangles);
    if closed_before {
        assert!(
            after.values().all(|&n| n == 2),
            "subdivision opened the boot"
        );
    }
    let (ob, oa) = (open_length_before, open_edge_length(&m));
    assert!(
        (oa - ob).abs() <= 1e-4 * ob.max(1e-9),
        "open edges {ob} → {oa}"
    );
}

/// External glTF buffers: by default only regular files inside the asset's folder, read up
/// to the declared `byteLength` and refused on any other length; `Anywhere` and `Forbidden`
/// widen or close the policy.
#[test]
fn external_buffers_stay_inside_the_asset_folder() {
    use gabornorm::mesh::{ExternalFiles, LoadOptions};
    let root = scratch("confined");
    let assets = root.join("assets");
    std::fs::create_dir_all(assets.join("sub")).unwrap();
    let gltf = std::fs::read_to_string(data("gltf/box_separate/Box.gltf")).unwrap();
    let bin = std::fs::read(data("gltf/box_separate/Box0.bin")).unwrap();
    write(&assets, "Box0.bin", &bin);
    write(&assets.join("sub"), "b.bin", &bin);
    write(&root, "outside.bin", &bin);
    std::os::unix::fs::symlink(root.join("outside.bin"), assets.join("link.bin")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", assets.join("zero.bin")).unwrap();
    let mut long = bin.clone();
    long.extend_from_slice(&[0; 100]);
    write(&assets, "long.bin", &long);
    write(&assets, "short.bin", &bin[..600]);
    let with_uri = |name: &str, uri: &str| {
        write(
            &assets,
            name,
            gltf.replace("\"Box0.bin\"", &format!("\"{uri}\"")),
        )
    };
    let load = |path: &Path, external_files| {
        Mesh::load_with(
            path,
            &LoadOptions {
                external_files,
                ..LoadOptions::default()
            },
        )
    };
    let inside = ExternalFiles::InsideAssetFolder;
    for (uri, ok) in [
        ("Box0.bin", true),
        ("sub/b.bin", true),
        ("./sub/b.bin", true),
        ("../outside.bin", false),
        ("/etc/passwd", false),
        ("/dev/zero", false),
        ("file:///etc/passwd", false),
        ("link.bin", false),
        ("zero.bin", false),
        ("sub", false),
        ("long.bin", false),
        ("short.bin", false),
        ("missing.bin", false),
    ] {
        let path = with_uri("case.gltf", uri);
        let result = Mesh::load(&path);
        match (&result, ok) {
            (Ok(m), true) => assert_eq!(m.triangles.len(), 12, "{uri}"),
            (Err(e), false) => {
                let e = e.to_string();
                println!("{uri}: {e}");
                assert!(e.contains("case.gltf") && !e.contains('\n'), "{uri}: {e}");
            }
            (r, _) => panic!("{uri}: expected ok = {ok}, got {r:?}"),
        }
    }
    // The lengths are part of the file's contract: the messages say which.
    let e = Mesh::load(&with_uri("long.gltf", "long.bin"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("748") && e.contains("648"), "{e}");
    let e = Mesh::load(&with_uri("short.gltf", "short.bin"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("600") && e.contains("648"), "{e}");
    // Trusted assets may reach outside; a closed policy refuses even the asset's own folder.
    let outside = with_uri("outside.gltf", "../outside.bin");
    assert_eq!(
        load(&outside, ExternalFiles::Anywhere)
            .unwrap()
            .triangles
            .len(),
        12
    );
    assert!(load(&outside, inside).is_err());
    let own = with_uri("own.gltf", "Box0.bin");
    let e = load(&own, ExternalFiles::Forbidden)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not allowed"), "{e}");
    // Not even `Anywhere` reads a device.
    assert!(load(&with_uri("dev.gltf", "/dev/zero"), ExternalFiles::Anywhere).is_err());
    // A data URI whose length disagrees with byteLength.
    let embedded = std::fs::read_to_string(data("gltf/box_embedded.gltf")).unwrap();
    let wrong = embedded.replacen("\"byteLength\": 648", "\"byteLength\": 640", 1);
    assert_ne!(wrong, embedded, "the test edits the buffer's byteLength");
    let e = Mesh::load(&write(&assets, "wrong.gltf", wrong))
        .unwrap_err()
        .to_string();
    assert!(e.contains("byteLength"), "{e}");
    // A file over the size limit is refused before it is read.
    let small = LoadOptions {
        max_file_bytes: 100,
        ..LoadOptions::default()
    };
    let e = Mesh::load_with(&own, &small).unwrap_err().to_string();
    assert!(e.contains("max_file_bytes) (100)"), "{e}");
}

/// OBJ leniency decided: a UTF-8 byte order mark is skipped; a face that refers to a missing
/// texture coordinate or normal is an error naming the line (the parser would drop them
/// silently); negative (relative) references work.
#[test]
fn obj_byte_order_marks_and_face_references() {
    let dir = scratch("obj-references");
    let quad = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n";
    let bom = write(
        &dir,
        "bom.obj",
        format!("\u{FEFF}{quad}f 1/1/1 2/2/1 3/3/1 4/4/1\n"),
    );
    let m = Mesh::load(&bom).unwrap();
    assert_eq!((m.triangles.len(), m.uvs.is_some()), (2, true));
    let relative = write(
        &dir,
        "relative.obj",
        format!("{quad}f -4/-4/-1 -3/-3/-1 -2/-2/-1\n"),
    );
    assert_eq!(Mesh::load(&relative).unwrap().triangles.len(), 1);
    for (name, face, what) in [
        ("vt.obj", "f 1/1/1 2/2/1 3/9/1", "texture coordinate 9"),
        ("vn.obj", "f 1/1/1 2/2/1 3/3/2", "normal 2"),
        ("v.obj", "f 1 2 7", "vertex 7"),
        ("neg.obj", "f 1/-5 2/2 3/3", "texture coordinate -5"),
        ("zero.obj", "f 0 1 2", "vertex 0"),
        ("word.obj", "f 1 2 x", "'x' is not a face corner"),
    ] {
        let path = write(&dir, name, format!("{quad}{face}\n"));
        let e = Mesh::load(&path).unwrap_err().to_string();
        println!("{e}");
        assert!(e.contains("line 10") && e.contains(what), "{name}: {e}");
    }
}
