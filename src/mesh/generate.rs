//! Procedural models: the work boot and the fedora of the README (after Lagae et al. 2009,
//! "Procedural noise using sparse Gabor convolution", Fig. 7), a plane and a sphere.
//!
//! The boot and the hat are signed distance fields (rounded extrusions, ellipses, capsules,
//! smooth unions and differences) polygonized with Naive Surface Nets on a grid twice as fine
//! as the requested resolution: one vertex per sign-changing cell at the mean of its edge
//! crossings, one quad per sign-changing grid edge (split along its shorter diagonal), after
//! removing the ambiguous grid faces that would make edges non-manifold. The vertices are
//! relaxed towards their neighbours' centroid and projected back onto the zero set with Newton
//! steps; quadric-error edge collapses (Garland & Heckbert) then bring the triangle count down
//! by four, which keeps the fine grid's vertices on rims and seams; a last projection puts the
//! vertices back on the surface, and the normals are the normalized SDF gradients. The uvs are
//! equirectangular (longitude, latitude) around a center inside each model, like the sphere's,
//! with the vertices on the seam duplicated.
//! Everything is deterministic: the same parameters give the same file.
//!
//! All models have Y up and a size of about one unit; the boot's toe points to +X and the
//! hat's front is +X as well.

use std::collections::HashMap;
use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::mesh::Mesh;
use crate::{Error, Result};

/// Default grid resolution of [`boot`] (cells along the longest side of its bounding box).
pub const DEFAULT_BOOT_RESOLUTION: u32 = 100;
/// Default grid resolution of [`hat`] (cells along the longest side of its bounding box).
pub const DEFAULT_HAT_RESOLUTION: u32 = 92;
/// Default side length of [`plane`].
pub const DEFAULT_PLANE_SIZE: f32 = 1.0;
/// Default number of segments per side of [`plane`].
pub const DEFAULT_PLANE_SEGMENTS: u32 = 128;
/// Default radius of [`sphere`].
pub const DEFAULT_SPHERE_RADIUS: f32 = 0.5;
/// Default number of icosahedron subdivisions of [`sphere`].
pub const DEFAULT_SPHERE_SUBDIVISIONS: u32 = 4;

/// Smallest grid resolution [`boot`] and [`hat`] accept; lower values are raised to it so that
/// the thinnest walls stay several cells thick and the meshes stay watertight.
pub const MIN_RESOLUTION: u32 = 64;
/// Largest grid resolution [`boot`] and [`hat`] accept; higher values are lowered to it (the
/// field is sampled on a grid twice as fine, so this already means ~50M samples and ~1M
/// triangles).
pub const MAX_RESOLUTION: u32 = 256;

/// Center of the boot's spherical uv mapping (on the shaft's axis).
const BOOT_UV_CENTER: Vec3 = Vec3::new(-0.25, 0.3, 0.0);
/// Center of the hat's spherical uv mapping.
const HAT_UV_CENTER: Vec3 = Vec3::new(0.0, 0.2, 0.0);

/// A laced leather work boot about one unit long (toe towards +X, sole on the plane y = 0):
/// flat sole with a protruding welt, heel block, rounded toe box with a toe-cap seam, rising
/// instep with crossed laces and hooks over the tongue, heel-counter seam, and an ankle-high
/// shaft open at the top with a padded collar.
///
/// `resolution` is the number of grid cells along the boot's length (clamped to
/// [`MIN_RESOLUTION`]..=[`MAX_RESOLUTION`]); the triangle count grows with its square,
/// [`DEFAULT_BOOT_RESOLUTION`] gives about 46k triangles.
pub fn boot(resolution: u32) -> Mesh {
    let bmin = Vec3::new(-0.53, -0.01, -0.25);
    let bmax = Vec3::new(0.53, 0.78, 0.25);
    let model = Boot::new();
    implicit_mesh(&|p| model.sdf(p), bmin, bmax, resolution, BOOT_UV_CENTER)
}

/// A fedora about one unit across (front towards +X, brim near y = 0): pinched crown with a
/// teardrop crease on top, a ribbon band with a bow proud of the crown's base, and a wide brim
/// curling up at the sides; the crown is hollow and open underneath.
///
/// `resolution` is the number of grid cells across the brim (clamped to
/// [`MIN_RESOLUTION`]..=[`MAX_RESOLUTION`]); the triangle count grows with its square,
/// [`DEFAULT_HAT_RESOLUTION`] gives about 46k triangles.
pub fn hat(resolution: u32) -> Mesh {
    let bmin = Vec3::new(-0.52, -0.06, -0.48);
    let bmax = Vec3::new(0.52, 0.38, 0.48);
    implicit_mesh(&hat_sdf, bmin, bmax, resolution, HAT_UV_CENTER)
}

/// A square of side `size` in the XZ plane, centered at the origin, facing +Y, split into
/// `segments` x `segments` cells of two triangles (uv (0,0) at (-x, +z), u along +X, v along -Z).
pub fn plane(size: f32, segments: u32) -> Mesh {
    let n = segments.max(1) as usize;
    let mut positions = Vec::with_capacity((n + 1) * (n + 1));
    let mut uvs = Vec::with_capacity((n + 1) * (n + 1));
    for j in 0..=n {
        for i in 0..=n {
            let u = i as f32 / n as f32;
            let v = j as f32 / n as f32;
            positions.push(Vec3::new((u - 0.5) * size, 0.0, (0.5 - v) * size));
            uvs.push(Vec2::new(u, v));
        }
    }
    let mut triangles = Vec::with_capacity(2 * n * n);
    let idx = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    for j in 0..n {
        for i in 0..n {
            // Counter-clockwise seen from +Y: (i,j) -> (i+1,j) -> (i+1,j+1) runs +X then -Z.
            triangles.push([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)]);
            triangles.push([idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)]);
        }
    }
    Mesh {
        origin: glam::DVec3::ZERO,
        normals: vec![Vec3::Y; positions.len()],
        positions,
        uvs: Some(uvs),
        triangles,
        ..Mesh::default()
    }
}

/// An icosphere of `radius` centered at the origin: an icosahedron with vertices at the poles,
/// each triangle split into four `subdivisions` times (20 * 4^subdivisions triangles), with
/// equirectangular uvs (u = longitude, v = latitude, seam at -X, one pole vertex per polar
/// triangle).
pub fn sphere(radius: f32, subdivisions: u32) -> Mesh {
    let subdivisions = subdivisions.min(8);
    // Icosahedron with a vertex at each pole and two rings of five at y = +-1/sqrt(5).
    let mut dirs = vec![Vec3::Y];
    let y = 1.0 / 5f32.sqrt();
    let r = 2.0 / 5f32.sqrt();
    for ring in 0..2 {
        for i in 0..5 {
            let a = std::f32::consts::TAU * (i as f32 + 0.5 * ring as f32) / 5.0;
            let yy = if ring == 0 { y } else { -y };
            dirs.push(Vec3::new(r * a.cos(), yy, -r * a.sin()));
        }
    }
    dirs.push(Vec3::NEG_Y);
    let mut tris: Vec<[u32; 3]> = Vec::new();
    for i in 0..5u32 {
        let (a, b) = (1 + i, 1 + (i + 1) % 5);
        let (c, d) = (6 + i, 6 + (i + 1) % 5);
        tris.push([0, a, b]);
        tris.push([a, c, b]);
        tris.push([b, c, d]);
        tris.push([11, d, c]);
    }
    for _ in 0..subdivisions {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut midpoint = |a: u32, b: u32, dirs: &mut Vec<Vec3>| -> u32 {
            let key = (a.min(b), a.max(b));
            *mid.entry(key).or_insert_with(|| {
                dirs.push((dirs[a as usize] + dirs[b as usize]).normalize());
                (dirs.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(tris.len() * 4);
        for &[a, b, c] in &tris {
            let ab = midpoint(a, b, &mut dirs);
            let bc = midpoint(b, c, &mut dirs);
            let ca = midpoint(c, a, &mut dirs);
            next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    let mut mesh = Mesh {
        origin: glam::DVec3::ZERO,
        positions: dirs.iter().map(|&d| d * radius).collect(),
        normals: dirs,
        uvs: None,
        triangles: tris,
        ..Mesh::default()
    };
    // Make sure the winding is outward (it is by construction; this guards the table above).
    debug_assert!(signed_volume(&mesh) > 0.0);
    apply_spherical_uvs(&mut mesh, Vec3::ZERO);
    mesh
}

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

/// A file name, the call that makes the mesh (for the header), and that call.
type MeshJob = (&'static str, String, fn() -> Mesh);

/// Writes `boot.obj`, `hat.obj`, `plane.obj` and `sphere.obj` with the default parameters into
/// `dir` (created if missing) and returns their paths in that order.
pub fn write_all(dir: &Path) -> Result<Vec<PathBuf>> {
    fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let jobs: [MeshJob; 4] = [
        (
            "boot.obj",
            format!("boot({DEFAULT_BOOT_RESOLUTION})"),
            || boot(DEFAULT_BOOT_RESOLUTION),
        ),
        ("hat.obj", format!("hat({DEFAULT_HAT_RESOLUTION})"), || {
            hat(DEFAULT_HAT_RESOLUTION)
        }),
        (
            "plane.obj",
            format!("plane({DEFAULT_PLANE_SIZE:?}, {DEFAULT_PLANE_SEGMENTS})"),
            || plane(DEFAULT_PLANE_SIZE, DEFAULT_PLANE_SEGMENTS),
        ),
        (
            "sphere.obj",
            format!("sphere({DEFAULT_SPHERE_RADIUS:?}, {DEFAULT_SPHERE_SUBDIVISIONS})"),
            || sphere(DEFAULT_SPHERE_RADIUS, DEFAULT_SPHERE_SUBDIVISIONS),
        ),
    ];
    let mut paths = Vec::with_capacity(jobs.len());
    for (name, call, make) in jobs {
        let path = dir.join(name);
        let mesh = make();
        let header = format!(
            "# Generated by gabornorm {}: gabornorm::mesh::generate::{call} \
             (src/mesh/generate.rs; `gabornorm generate-meshes DIR` rewrites it).\n\
             # Y up, about one unit across, counter-clockwise faces seen from outside.\n",
            env!("CARGO_PKG_VERSION"),
        );
        write_obj_with_header(&mesh, &path, &header)?;
        log::info!(
            "wrote {} ({} vertices, {} triangles)",
            path.display(),
            mesh.positions.len(),
            mesh.triangles.len()
        );
        paths.push(path);
    }
    Ok(paths)
}

// ---------------------------------------------------------------------------------------------
// OBJ output
// ---------------------------------------------------------------------------------------------

fn write_obj_with_header(mesh: &Mesh, path: &Path, header: &str) -> Result<()> {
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

// ---------------------------------------------------------------------------------------------
// SDF helpers
// ---------------------------------------------------------------------------------------------

/// Polynomial smooth minimum with blending radius `k`.
fn smin(a: f32, b: f32, k: f32) -> f32 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// Polynomial smooth maximum with blending radius `k`.
fn smax(a: f32, b: f32, k: f32) -> f32 {
    -smin(-a, -b, k)
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Rounded extrusion of a 2D distance `d2` between heights `y0` and `y1`, edges rounded by `r`.
fn extrude(d2: f32, y: f32, y0: f32, y1: f32, r: f32) -> f32 {
    let wx = d2 + r;
    let wy = (y - 0.5 * (y0 + y1)).abs() - (0.5 * (y1 - y0) - r);
    wx.max(wy).min(0.0) + Vec2::new(wx.max(0.0), wy.max(0.0)).length() - r
}

/// Approximate distance to an axis-aligned ellipse with semi-axes `r` (exact on the axes).
fn ellipse(p: Vec2, r: Vec2) -> f32 {
    let k0 = (p / r).length();
    let k1 = (p / (r * r)).length();
    if k1 < 1e-12 {
        -r.min_element()
    } else {
        k0 * (k0 - 1.0) / k1
    }
}

/// Approximate distance to an axis-aligned ellipsoid with semi-axes `r`.
fn ellipsoid(p: Vec3, r: Vec3) -> f32 {
    let k0 = (p / r).length();
    let k1 = (p / (r * r)).length();
    if k1 < 1e-12 {
        -r.min_element()
    } else {
        k0 * (k0 - 1.0) / k1
    }
}

/// Distance to the 2D hull of two discs (centers `a`, `b`, radii `ra`, `rb`).
fn uneven_capsule(p: Vec2, a: Vec2, b: Vec2, ra: f32, rb: f32) -> f32 {
    let ab = b - a;
    let h = ab.length();
    let dir = ab / h;
    let d = p - a;
    let q = Vec2::new(d.perp_dot(dir).abs(), d.dot(dir));
    let bb = (ra - rb) / h;
    let aa = (1.0 - bb * bb).sqrt();
    let k = q.dot(Vec2::new(-bb, aa));
    if k < 0.0 {
        q.length() - ra
    } else if k > aa * h {
        (q - Vec2::new(0.0, h)).length() - rb
    } else {
        q.dot(Vec2::new(aa, bb)) - ra
    }
}

// ---------------------------------------------------------------------------------------------
// The boot
// ---------------------------------------------------------------------------------------------

/// Signed distance to the outline of the boot's upper seen from above (x along the length).
fn boot_footprint(x: f32, z: f32) -> f32 {
    let p = Vec2::new(x, z);
    let d = uneven_capsule(
        p,
        Vec2::new(-0.325, 0.0),
        Vec2::new(0.295, 0.012),
        0.14,
        0.178,
    );
    // A slight waist under the arch on the inner (+Z) side.
    let arch = Vec2::new(x + 0.06, z - 0.35).length() - 0.2;
    smax(d, -arch, 0.06)
}

/// Height of the upper's top line: the toe box rising along the instep to a smooth plateau
/// inside the shaft.
fn boot_top(x: f32) -> f32 {
    let t = (0.33 - x).max(0.0);
    smin(0.17 + 0.95 * t.powf(1.6), 0.46, 0.12)
}

/// The outer surface of the leather (upper and shaft, before seams, laces and the opening).
fn boot_leather(p: Vec3) -> f32 {
    let (x, y, z) = (p.x, p.y, p.z);
    let fp = boot_footprint(x, z);
    let yb = y - boot_bend(x);
    // Upper: the footprint extruded up to `boot_top`, top edges rounded by a large radius.
    let r = 0.085;
    let top = boot_top(x);
    let slope = (boot_top(x + 1e-3) - boot_top(x - 1e-3)) / 2e-3;
    let dy_top = (y - (top - r)) / (1.0 + slope * slope).sqrt();
    let w = Vec2::new(fp + r, dy_top);
    let upper = w.max_element().min(0.0) + w.max(Vec2::ZERO).length() - r;
    let upper = upper.max(0.03 - yb);
    // Shaft: an elliptic tube leaning slightly forward, rim rounded, its section morphing
    // into the back part of the footprint towards the heel.
    let q = boot_shaft_xz(p);
    let heel_part = smax(fp, q.x - 0.12, 0.1);
    let section = heel_part + (ellipse(q, BOOT_SHAFT) - heel_part) * smoothstep(0.15, 0.6, y);
    let shaft = extrude(section, y, 0.04, BOOT_RIM, 0.03);
    smin(upper, shaft, 0.12)
}

/// Rise of the bottom of the last from the ball of the foot (x > -0.02) to the heel.
fn boot_bend(x: f32) -> f32 {
    0.055 * smoothstep(-0.02, -0.2, x)
}

/// Semi-axes of the shaft's elliptic section, and the height of its rim.
const BOOT_SHAFT: Vec2 = Vec2::new(0.195, 0.152);
const BOOT_RIM: f32 = 0.7;
const BOOT_WALL: f32 = 0.034;

/// Horizontal position relative to the (forward-leaning) axis of the shaft.
fn boot_shaft_xz(p: Vec3) -> Vec2 {
    Vec2::new(p.x - (-0.255 + 0.06 * (p.y - 0.1)), p.z)
}

fn boot_sole(p: Vec3) -> f32 {
    let (x, y, z) = (p.x, p.y, p.z);
    let fp = boot_footprint(x, z);
    // The outsole and the welt follow the bottom of the last; the heel block fills the gap
    // below its back part.
    let yb = y - boot_bend(x);
    let outsole = extrude(fp - 0.024, yb, 0.0, 0.048, 0.012);
    let welt = extrude(fp - 0.042, yb, 0.046, 0.072, 0.008);
    let heel = smax(extrude(fp - 0.02, y, 0.0, 0.065, 0.01), x + 0.19, 0.012);
    smin(smin(outsole, welt, 0.008), heel, 0.008)
}

fn capsule(p: Vec3, a: Vec3, b: Vec3, r: f32) -> f32 {
    let pa = p - a;
    let ba = b - a;
    let t = (pa.dot(ba) / ba.length_squared()).clamp(0.0, 1.0);
    (pa - ba * t).length() - r
}

/// The boot: the leather surface plus the lacing computed on it once.
struct Boot {
    /// Lace segments (capsules of radius `BOOT_LACE`).
    laces: Vec<(Vec3, Vec3)>,
    /// Lace hooks and eyelets.
    hooks: Vec<Vec3>,
    /// Bounding box of the lacing, for a cheap early-out.
    lo: Vec3,
    hi: Vec3,
}

const BOOT_LACE: f32 = 0.011;
const BOOT_HOOK: f32 = 0.014;
/// Depth of the tongue below the quarters.
const BOOT_RECESS: f32 = 0.008;
/// Centre of the fan of rays that finds the lacing line, and its angular range.
const BOOT_PIVOT: Vec2 = Vec2::new(-0.22, 0.2);
const BOOT_LACING: (f32, f32) = (0.16, 1.2);

impl Boot {
    fn new() -> Self {
        let sdf = |p: Vec3| boot_leather(p);
        let e = 1e-3;
        let normal = |p: Vec3| gradient(&sdf, p, e).normalize_or(Vec3::X);
        let onto = |p: Vec3| project(&sdf, p, e, 0.05);
        // The lacing line: where rays from the pivot (in the plane z = 0) leave the leather.
        let surface_at = |a: f32| -> Vec3 {
            let dir = Vec2::from_angle(a);
            let mut t = 0.0;
            let at = |t: f32| {
                let q = BOOT_PIVOT + dir * t;
                Vec3::new(q.x, q.y, 0.0)
            };
            while sdf(at(t + 0.004)) < 0.0 && t < 1.0 {
                t += 0.004;
            }
            let (mut lo, mut hi) = (t, t + 0.004);
            for _ in 0..30 {
                let mid = 0.5 * (lo + hi);
                if sdf(at(mid)) < 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            at(0.5 * (lo + hi))
        };
        let samples = 256;
        let line: Vec<Vec3> = (0..=samples)
            .map(|i| {
                let s = i as f32 / samples as f32;
                surface_at(BOOT_LACING.0 + (BOOT_LACING.1 - BOOT_LACING.0) * s)
            })
            .collect();
        let mut arc = vec![0.0f32];
        for w in line.windows(2) {
            arc.push(arc.last().copied().unwrap_or(0.0) + (w[1] - w[0]).length());
        }
        let total = arc.last().copied().unwrap_or(1.0);
        let point_at = |s: f32| -> Vec3 {
            let target = s * total;
            let i = arc.partition_point(|&a| a < target).clamp(1, samples);
            let t = (target - arc[i - 1]) / (arc[i] - arc[i - 1]).max(1e-9);
            line[i - 1].lerp(line[i], t)
        };
        let pairs = 7;
        let mut rows: Vec<[Vec3; 2]> = Vec::new();
        for k in 0..pairs {
            let s = 0.06 + 0.86 * k as f32 / (pairs - 1) as f32;
            let c = point_at(s);
            // The eyelet rows spread slightly towards the top.
            let half = 0.042 + 0.012 * s;
            rows.push([-1.0f32, 1.0].map(|side| onto(c + Vec3::Z * side * half)));
        }
        let lift = |p: Vec3, amount: f32| p + normal(p) * amount;
        let mut laces = Vec::new();
        // A straight bar through the lowest pair, then crossings between consecutive pairs.
        let bar_mid = lift(
            onto(0.5 * (rows[0][0] + rows[0][1])),
            0.3 * BOOT_LACE - BOOT_RECESS,
        );
        let low = rows[0].map(|p| lift(p, 0.6 * BOOT_LACE));
        laces.push((low[0], bar_mid));
        laces.push((bar_mid, low[1]));
        for k in 0..pairs - 1 {
            for side in 0..2 {
                let a = lift(rows[k][side], 0.6 * BOOT_LACE);
                let b = lift(rows[k + 1][1 - side], 0.6 * BOOT_LACE);
                // The crossing rests on the recessed tongue (no thin gap below it).
                let m = lift(
                    onto(0.5 * (a + b)),
                    (0.3 + 0.7 * side as f32) * BOOT_LACE - BOOT_RECESS,
                );
                laces.push((a, m));
                laces.push((m, b));
            }
        }
        let hooks: Vec<Vec3> = rows
            .iter()
            .flatten()
            .map(|&p| lift(p, 0.45 * BOOT_HOOK))
            .collect();
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for &(a, b) in &laces {
            lo = lo.min(a).min(b);
            hi = hi.max(a).max(b);
        }
        for &p in &hooks {
            lo = lo.min(p);
            hi = hi.max(p);
        }
        let pad = Vec3::splat(0.04);
        Boot {
            laces,
            hooks,
            lo: lo - pad,
            hi: hi + pad,
        }
    }

    fn sdf(&self, p: Vec3) -> f32 {
        let (x, y) = (p.x, p.y);
        let mut d = boot_leather(p);

        // The tongue shows, recessed, between the edges of the quarters along the lacing.
        let rel = Vec2::new(x, y) - BOOT_PIVOT;
        let ang = rel.y.atan2(rel.x);
        let zone = (BOOT_LACING.0 + 0.02 - ang).max(ang - 1.4) * rel.length();
        let strip = (-d - BOOT_RECESS).max(p.z.abs() - 0.03).max(zone);
        d = smax(d, -strip, 0.02);

        // Seams: the toe cap, and the heel counter, grooves where a plane meets the leather.
        let cap_plane = Vec2::new(x - 0.2, y - 0.12).dot(Vec2::new(0.94, -0.34));
        let groove = Vec2::new(cap_plane, d).length() - 0.007;
        d = smax(d, -groove, 0.006);
        let counter_plane = Vec2::new(x + 0.14, y - 0.09).dot(Vec2::new(0.6, 0.8));
        let groove = Vec2::new(counter_plane, d).length() - 0.006;
        d = smax(d, -groove.max(x + 0.1), 0.006);

        // Laces and hooks.
        if p.cmpge(self.lo).all() && p.cmple(self.hi).all() {
            let mut lace = f32::INFINITY;
            for &(a, b) in &self.laces {
                lace = lace.min(capsule(p, a, b, BOOT_LACE));
            }
            for &c in &self.hooks {
                lace = lace.min((p - c).length() - BOOT_HOOK);
            }
            d = smin(d, lace, 0.012);
        }

        // Opening at the top, a padded collar around it, the top of the tongue inside it.
        let q = boot_shaft_xz(p);
        let cavity = extrude(ellipse(q, BOOT_SHAFT - BOOT_WALL), y, 0.44, 1.2, 0.06);
        d = smax(d, -cavity, 0.01);
        let ring = Vec2::new(
            ellipse(q, BOOT_SHAFT - 0.5 * BOOT_WALL),
            y - (BOOT_RIM - 0.005),
        )
        .length()
            - 0.025;
        d = smin(d, ring, 0.012);
        // The tongue: a curved tab just inside the front wall, rising above the collar.
        let shell = ellipse(q, BOOT_SHAFT - BOOT_WALL - 0.009).abs() - 0.011;
        let tab = Vec2::new(p.z.abs() - 0.062 + 0.03, (y - 0.66).abs() - 0.095 + 0.03);
        let tab = tab.max(Vec2::ZERO).length() + tab.max_element().min(0.0) - 0.03;
        let tongue = smax(smax(shell, tab, 0.01), -q.x, 0.01);
        d = smin(d, tongue, 0.01);

        smin(d, boot_sole(p), 0.01)
    }
}

// ---------------------------------------------------------------------------------------------
// The hat
// ---------------------------------------------------------------------------------------------

const HAT_CROWN_HEIGHT: f32 = 0.35;
const HAT_WALL: f32 = 0.022;
const HAT_BRIM: f32 = 0.026;

/// Height of the crown's top (flat minus the teardrop crease running front to back).
fn hat_top(x: f32, z: f32) -> f32 {
    let u = (x / 0.26).clamp(-1.5, 1.5);
    let width = 0.045 + 0.05 * (0.5 - 0.5 * u.clamp(-1.0, 1.0));
    let depth = 0.085 * smoothstep(-1.05, -0.6, u);
    HAT_CROWN_HEIGHT - depth * (-(z / width) * (z / width)).exp()
}

/// Signed distance (approximate) to the crown's side wall, an oval column tapering upwards
/// with two pinches at the front.
fn hat_crown_side(p: Vec3) -> f32 {
    let t = (p.y / HAT_CROWN_HEIGHT).clamp(0.0, 1.0);
    let semi = Vec2::new(0.275 - 0.055 * t, 0.232 - 0.04 * t);
    let theta = p.z.atan2(p.x);
    let lift = smoothstep(0.08, 0.34, p.y);
    let mut pinch = 0.0;
    for side in [-1.0f32, 1.0] {
        let a = (theta - side * 0.75) / 0.38;
        pinch += 0.06 * (-a * a).exp() * lift;
    }
    ellipse(Vec2::new(p.x, p.z), semi) + pinch
}

fn hat_crown(p: Vec3) -> f32 {
    let e = 1e-3;
    let top = hat_top(p.x, p.z);
    let gx = (hat_top(p.x + e, p.z) - hat_top(p.x - e, p.z)) / (2.0 * e);
    let gz = (hat_top(p.x, p.z + e) - hat_top(p.x, p.z - e)) / (2.0 * e);
    let d_top = (p.y - top) / (1.0 + gx * gx + gz * gz).sqrt();
    smax(hat_crown_side(p), d_top, 0.1)
}

fn hat_brim(p: Vec3) -> f32 {
    let semi = Vec2::new(0.5, 0.46);
    let q = Vec2::new(p.x, p.z) / semi;
    let rho = q.length();
    let rho0 = 0.56;
    let t = ((rho - rho0) / (1.0 - rho0)).clamp(0.0, 1.0);
    let c2 = if rho > 1e-6 { (q.x / rho).powi(2) } else { 1.0 };
    let s2 = 1.0 - c2;
    // Curl: up at the sides, a little down at the front, a little up at the back.
    let amp = 0.05 * s2 + c2 * if p.x > 0.0 { -0.04 } else { 0.045 };
    let yc = amp * t * t;
    let slope = 2.0 * amp * t / ((1.0 - rho0) * 0.48);
    let dy = (p.y - yc).abs() / (1.0 + slope * slope).sqrt() - 0.5 * HAT_BRIM;
    let dr = ellipse(Vec2::new(p.x, p.z), semi);
    let rr = 0.5 * HAT_BRIM - 1e-3;
    let w = Vec2::new(dr + rr, dy + rr);
    w.max_element().min(0.0) + w.max(Vec2::ZERO).length() - rr
}

fn hat_sdf(p: Vec3) -> f32 {
    let crown = hat_crown(p);
    let brim_bottom = -0.5 * HAT_BRIM;
    let outer = smin(crown.max(brim_bottom - p.y), hat_brim(p), 0.02);

    // Ribbon band around the base of the crown, and a bow on the wearer's left (-Z).
    let side = hat_crown_side(p);
    let band_y = 0.5 * HAT_BRIM + 0.032;
    let band = smax(side - 0.013, (p.y - band_y).abs() - 0.036, 0.016);
    // The bow lives in coordinates that follow the band: arc length, height, and distance
    // out of the band's surface.
    let bow_angle = -1.86f32;
    let b = Vec3::new(
        (p.z.atan2(p.x) - bow_angle) * 0.24,
        p.y - band_y,
        side - 0.013 + 0.004,
    );
    let knot = ellipsoid(b, Vec3::new(0.014, 0.021, 0.024));
    // Two loops, narrow at the knot and widening outwards like a bow tie.
    let flare = 0.018 + 0.22 * b.x.abs().min(0.065);
    let wings = ellipsoid(
        Vec3::new(b.x.abs() - 0.032, b.y, b.z),
        Vec3::new(0.034, flare, 0.016),
    );
    let bow = smin(knot, wings, 0.01);
    let trim = smin(band, bow, 0.008);
    let d = smin(outer, trim, 0.012);

    // Hollow: the crown shrunk by the wall thickness, open downwards through the brim.
    smax(d, -(crown + HAT_WALL), 0.01)
}

// ---------------------------------------------------------------------------------------------
// Polygonization
// ---------------------------------------------------------------------------------------------

fn gradient(sdf: &(dyn Fn(Vec3) -> f32 + Sync), p: Vec3, e: f32) -> Vec3 {
    Vec3::new(
        sdf(p + Vec3::X * e) - sdf(p - Vec3::X * e),
        sdf(p + Vec3::Y * e) - sdf(p - Vec3::Y * e),
        sdf(p + Vec3::Z * e) - sdf(p - Vec3::Z * e),
    ) / (2.0 * e)
}

/// Moves `p` onto the zero set of `sdf` with a few Newton steps, each at most `max_step` long.
fn project(sdf: &(dyn Fn(Vec3) -> f32 + Sync), mut p: Vec3, e: f32, max_step: f32) -> Vec3 {
    for _ in 0..6 {
        let d = sdf(p);
        if d.abs() < 1e-6 {
            break;
        }
        let g = gradient(sdf, p, e);
        let g2 = g.length_squared();
        if g2 < 1e-12 {
            break;
        }
        let step = g * (d / g2);
        let len = step.length();
        p -= if len > max_step {
            step * (max_step / len)
        } else {
            step
        };
    }
    p
}

/// Polygonizes the zero set of `sdf` inside `bmin..bmax` and adds smooth normals and
/// spherical uvs around `center`.
fn implicit_mesh(
    sdf: &(dyn Fn(Vec3) -> f32 + Sync),
    bmin: Vec3,
    bmax: Vec3,
    resolution: u32,
    center: Vec3,
) -> Mesh {
    let res = resolution.clamp(MIN_RESOLUTION, MAX_RESOLUTION);
    let h = (bmax - bmin).max_element() / res as f32;
    // Polygonize twice as finely, then simplify back to the triangle count of the requested
    // resolution: thin rims and seams keep the fine grid's vertices, flat parts get coarser.
    let fine = 0.5 * h;
    let (positions, triangles) = surface_nets(sdf, bmin, bmax, fine);
    let positions = relax(sdf, positions, &triangles, fine, 2);
    let target = triangles.len() / 4;
    let (positions, triangles) = simplify(positions, triangles, target, 2.5 * h);
    let positions: Vec<Vec3> = positions
        .par_iter()
        .map(|&p| project(sdf, p, 0.25 * fine, fine))
        .collect();
    let e = 0.25 * fine;
    // Normals: the SDF gradient, except where the mesh could not follow the field (features
    // below the grid's resolution) and the area-weighted face normal disagrees with it.
    let face = area_weighted_normals(&positions, &triangles);
    let normals: Vec<Vec3> = positions
        .par_iter()
        .zip(face.par_iter())
        .map(|(&p, &f)| {
            let g = gradient(sdf, p, e).normalize_or(f);
            if g.dot(f) < 0.5 { f } else { g }
        })
        .collect();
    let mut mesh = Mesh {
        origin: glam::DVec3::ZERO,
        positions,
        normals,
        uvs: None,
        triangles,
        ..Mesh::default()
    };
    apply_spherical_uvs(&mut mesh, center);
    mesh
}

/// Naive Surface Nets on a grid of spacing `h` covering `bmin..bmax` plus a margin.
fn surface_nets(
    sdf: &(dyn Fn(Vec3) -> f32 + Sync),
    bmin: Vec3,
    bmax: Vec3,
    h: f32,
) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let origin = bmin - Vec3::splat(2.0 * h);
    let ext = (bmax - bmin) / h;
    let n = [
        ext.x.ceil() as usize + 5,
        ext.y.ceil() as usize + 5,
        ext.z.ceil() as usize + 5,
    ];
    let (nx, ny, nz) = (n[0], n[1], n[2]);
    let sample =
        |i: usize, j: usize, k: usize| origin + Vec3::new(i as f32, j as f32, k as f32) * h;

    // Samples, z-major slices evaluated in parallel; the boundary is forced outside so that the
    // surface is always closed.
    let mut vals = vec![0f32; nx * ny * nz];
    vals.par_chunks_mut(nx * ny)
        .enumerate()
        .for_each(|(k, slice)| {
            for j in 0..ny {
                for i in 0..nx {
                    let boundary =
                        i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1;
                    let v = sdf(sample(i, j, k));
                    slice[j * nx + i] = if boundary { v.max(h) } else { v };
                }
            }
        });
    resolve_ambiguous_faces(&mut vals, n);
    let at = |i: usize, j: usize, k: usize| vals[(k * ny + j) * nx + i];

    // One vertex per cell with a sign change, at the mean of its edge crossings.
    const CORNERS: [[usize; 3]; 8] = [
        [0, 0, 0],
        [1, 0, 0],
        [0, 1, 0],
        [1, 1, 0],
        [0, 0, 1],
        [1, 0, 1],
        [0, 1, 1],
        [1, 1, 1],
    ];
    const EDGES: [[usize; 2]; 12] = [
        [0, 1],
        [2, 3],
        [4, 5],
        [6, 7],
        [0, 2],
        [1, 3],
        [4, 6],
        [5, 7],
        [0, 4],
        [1, 5],
        [2, 6],
        [3, 7],
    ];
    let (cx, cy, cz) = (nx - 1, ny - 1, nz - 1);
    let per_slice: Vec<Vec<(usize, Vec3)>> = (0..cz)
        .into_par_iter()
        .map(|k| {
            let mut out = Vec::new();
            for j in 0..cy {
                for i in 0..cx {
                    let mut v = [0f32; 8];
                    let mut mask = 0u32;
                    for (c, o) in CORNERS.iter().enumerate() {
                        v[c] = at(i + o[0], j + o[1], k + o[2]);
                        if v[c] < 0.0 {
                            mask |= 1 << c;
                        }
                    }
                    if mask == 0 || mask == 0xff {
                        continue;
                    }
                    let mut sum = Vec3::ZERO;
                    let mut cnt = 0.0;
                    for [a, b] in EDGES {
                        if ((mask >> a) & 1) != ((mask >> b) & 1) {
                            let t = v[a] / (v[a] - v[b]);
                            let pa = Vec3::new(
                                CORNERS[a][0] as f32,
                                CORNERS[a][1] as f32,
                                CORNERS[a][2] as f32,
                            );
                            let pb = Vec3::new(
                                CORNERS[b][0] as f32,
                                CORNERS[b][1] as f32,
                                CORNERS[b][2] as f32,
                            );
                            sum += pa + (pb - pa) * t;
                            cnt += 1.0;
                        }
                    }
                    let local = sum / cnt;
                    let p = origin + (Vec3::new(i as f32, j as f32, k as f32) + local) * h;
                    out.push(((k * cy + j) * cx + i, p));
                }
            }
            out
        })
        .collect();
    let mut cell_vertex = vec![u32::MAX; cx * cy * cz];
    let mut positions = Vec::new();
    for slice in per_slice {
        for (cell, p) in slice {
            cell_vertex[cell] = positions.len() as u32;
            positions.push(p);
        }
    }
    let cell = |i: usize, j: usize, k: usize| cell_vertex[(k * cy + j) * cx + i];

    // One quad per grid edge with a sign change, joining the four cells around it,
    // counter-clockwise seen from the outside.
    let quads_per_slice: Vec<Vec<[u32; 4]>> = (1..nz - 1)
        .into_par_iter()
        .map(|k| {
            let mut out = Vec::new();
            for j in 1..ny - 1 {
                for i in 1..nx - 1 {
                    let inside = at(i, j, k) < 0.0;
                    for axis in 0..3 {
                        let (i2, j2, k2) = match axis {
                            0 => (i + 1, j, k),
                            1 => (i, j + 1, k),
                            _ => (i, j, k + 1),
                        };
                        if (at(i2, j2, k2) < 0.0) == inside {
                            continue;
                        }
                        // Cells (b, c) offsets in the plane of the two other axes, ordered
                        // counter-clockwise around +axis.
                        let c = |db: usize, dc: usize| -> u32 {
                            match axis {
                                0 => cell(i, j - 1 + db, k - 1 + dc),
                                1 => cell(i - 1 + dc, j, k - 1 + db),
                                _ => cell(i - 1 + db, j - 1 + dc, k),
                            }
                        };
                        let mut q = [c(0, 0), c(1, 0), c(1, 1), c(0, 1)];
                        if !inside {
                            q.reverse();
                        }
                        out.push(q);
                    }
                }
            }
            out
        })
        .collect();
    let mut triangles = Vec::new();
    for quads in quads_per_slice {
        for q in quads {
            let p = q.map(|v| positions[v as usize]);
            if (p[0] - p[2]).length_squared() <= (p[1] - p[3]).length_squared() {
                triangles.push([q[0], q[1], q[2]]);
                triangles.push([q[0], q[2], q[3]]);
            } else {
                triangles.push([q[0], q[1], q[3]]);
                triangles.push([q[1], q[2], q[3]]);
            }
        }
    }
    (positions, triangles)
}

/// Removes the grid faces whose corners alternate in sign around the face (inside on one
/// diagonal, outside on the other), the only configuration that makes Surface Nets emit an
/// edge shared by four quads: the outside corner nearer to the surface is moved inside, and
/// this repeats until no such face is left (it terminates, the inside only grows). Such faces
/// occur where a sheet thinner than about two cells is cut obliquely by the grid, and the
/// change bridges it as the field does between the samples.
fn resolve_ambiguous_faces(vals: &mut [f32], n: [usize; 3]) {
    let (nx, ny, nz) = (n[0], n[1], n[2]);
    let stride = [1, nx, nx * ny];
    loop {
        let v: &[f32] = vals;
        let flips: Vec<usize> = (1..nz - 1)
            .into_par_iter()
            .flat_map_iter(|k| {
                let mut out = Vec::new();
                for j in 1..ny - 1 {
                    for i in 1..nx - 1 {
                        let base = (k * ny + j) * nx + i;
                        // Faces spanned by two axes, with this sample as their lowest corner.
                        for (a, b) in [(0, 1), (1, 2), (2, 0)] {
                            let c = [
                                base,
                                base + stride[a],
                                base + stride[a] + stride[b],
                                base + stride[b],
                            ];
                            if c.iter().any(|&x| x >= v.len()) {
                                continue;
                            }
                            let s = c.map(|x| v[x] < 0.0);
                            if s[0] == s[2] && s[1] == s[3] && s[0] != s[1] {
                                let (p, q) = if s[0] { (c[1], c[3]) } else { (c[0], c[2]) };
                                out.push(if v[p] <= v[q] { p } else { q });
                            }
                        }
                    }
                }
                out
            })
            .collect();
        let mut changed = false;
        for x in flips {
            let (i, j, k) = (x % nx, (x / nx) % ny, x / (nx * ny));
            let interior = i > 0 && j > 0 && k > 0 && i < nx - 1 && j < ny - 1 && k < nz - 1;
            if interior && vals[x] >= 0.0 {
                vals[x] = -1e-7;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
}

/// A symmetric 4x4 error quadric (Garland & Heckbert 1997), upper triangle row by row.
#[derive(Clone, Copy, Default)]
struct Quadric([f64; 10]);

impl Quadric {
    /// The squared distance to the plane `n . p + d = 0`, times `w`.
    fn plane(n: glam::DVec3, d: f64, w: f64) -> Self {
        let (a, b, c) = (n.x, n.y, n.z);
        Quadric(
            [
                a * a,
                a * b,
                a * c,
                a * d,
                b * b,
                b * c,
                b * d,
                c * c,
                c * d,
                d * d,
            ]
            .map(|x| x * w),
        )
    }

    fn add(&mut self, o: &Quadric) {
        for (a, b) in self.0.iter_mut().zip(o.0) {
            *a += b;
        }
    }

    fn eval(&self, p: glam::DVec3) -> f64 {
        let q = &self.0;
        let (x, y, z) = (p.x, p.y, p.z);
        q[0] * x * x
            + 2.0 * q[1] * x * y
            + 2.0 * q[2] * x * z
            + 2.0 * q[3] * x
            + q[4] * y * y
            + 2.0 * q[5] * y * z
            + 2.0 * q[6] * y
            + q[7] * z * z
            + 2.0 * q[8] * z
            + q[9]
    }

    /// The point minimizing the quadric, when well defined.
    fn minimizer(&self) -> Option<glam::DVec3> {
        let q = &self.0;
        let m =
            glam::DMat3::from_cols_array(&[q[0], q[1], q[2], q[1], q[4], q[5], q[2], q[5], q[7]]);
        let det = m.determinant();
        let scale = (q[0] + q[4] + q[7]).powi(3);
        if det.abs() <= 1e-9 * scale.abs().max(1e-300) {
            return None;
        }
        Some(m.inverse() * -glam::DVec3::new(q[3], q[6], q[8]))
    }
}

#[derive(PartialEq)]
struct Candidate {
    cost: f64,
    u: u32,
    v: u32,
    stamp_u: u32,
    stamp_v: u32,
    target: Vec3,
}

impl Eq for Candidate {}

impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Candidate {
    /// Reversed, so that the standard max-heap pops the cheapest collapse first (ties broken
    /// by the vertex ids for determinism).
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        other
            .cost
            .total_cmp(&self.cost)
            .then_with(|| other.u.cmp(&self.u))
            .then_with(|| other.v.cmp(&self.v))
    }
}

/// 1 for an equilateral triangle, 0 for a degenerate one.
fn triangle_quality(a: Vec3, b: Vec3, c: Vec3) -> f32 {
    let area2 = (b - a).cross(c - a).length();
    let l = (b - a).length_squared() + (c - b).length_squared() + (a - c).length_squared();
    if l <= 0.0 {
        0.0
    } else {
        2.0 * 3f32.sqrt() * area2 / l
    }
}

/// Quadric-error edge-collapse simplification of a closed manifold mesh down to `target`
/// triangles, keeping it manifold (link condition), without fold-overs or slivers, and with no
/// edge longer than `max_edge`. Ties and ordering are deterministic.
fn simplify(
    mut positions: Vec<Vec3>,
    mut triangles: Vec<[u32; 3]>,
    target: usize,
    max_edge: f32,
) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    use std::collections::BinaryHeap;
    let nv = positions.len();
    let mut quadrics = vec![Quadric::default(); nv];
    let mut faces_of: Vec<Vec<u32>> = vec![Vec::new(); nv];
    let mut mean_area = 0.0f64;
    for (f, t) in triangles.iter().enumerate() {
        let [a, b, c] = t.map(|v| positions[v as usize].as_dvec3());
        let cr = (b - a).cross(c - a);
        let area = 0.5 * cr.length();
        mean_area += area;
        if area > 0.0 {
            let n = cr / (2.0 * area);
            let q = Quadric::plane(n, -n.dot(a), area);
            for &v in t {
                quadrics[v as usize].add(&q);
            }
        }
        for &v in t {
            faces_of[v as usize].push(f as u32);
        }
    }
    mean_area /= triangles.len().max(1) as f64;
    // Prefer short edges where the error is equal (flat parts): keeps triangles even.
    let length_weight = 0.005 * mean_area;
    let mut alive_face = vec![true; triangles.len()];
    let mut alive_vertex = vec![true; nv];
    let mut stamp = vec![0u32; nv];
    let mut alive = triangles.len();

    let evaluate = |u: u32, v: u32, positions: &[Vec3], quadrics: &[Quadric], stamp: &[u32]| {
        let mut q = quadrics[u as usize];
        q.add(&quadrics[v as usize]);
        let (pu, pv) = (positions[u as usize], positions[v as usize]);
        let mid = 0.5 * (pu + pv);
        let len = (pu - pv).length();
        let mut best = (q.eval(mid.as_dvec3()), mid);
        if let Some(m) = q.minimizer() {
            let m32 = m.as_vec3();
            if (m32 - mid).length() <= len {
                best = (q.eval(m), m32);
            }
        }
        for p in [pu, pv] {
            let c = q.eval(p.as_dvec3());
            if c < best.0 {
                best = (c, p);
            }
        }
        Candidate {
            cost: best.0.max(0.0) + length_weight * (len as f64).powi(2),
            u,
            v,
            stamp_u: stamp[u as usize],
            stamp_v: stamp[v as usize],
            target: best.1,
        }
    };

    let mut heap = BinaryHeap::new();
    for t in &triangles {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            if a < b {
                heap.push(evaluate(a, b, &positions, &quadrics, &stamp));
            }
        }
    }

    let mut ring_u: Vec<u32> = Vec::new();
    let mut ring_v: Vec<u32> = Vec::new();
    while alive > target {
        let Some(c) = heap.pop() else { break };
        let (u, v) = (c.u as usize, c.v as usize);
        if !alive_vertex[u] || !alive_vertex[v] || stamp[u] != c.stamp_u || stamp[v] != c.stamp_v {
            continue;
        }
        // Link condition: the one-rings of u and v share exactly the two opposite vertices.
        one_ring(u, &faces_of, &triangles, &mut ring_u);
        one_ring(v, &faces_of, &triangles, &mut ring_v);
        let shared = ring_u
            .iter()
            .filter(|w| ring_v.binary_search(w).is_ok())
            .count();
        let shared_faces = faces_of[u]
            .iter()
            .filter(|&&f| triangles[f as usize].contains(&c.v))
            .count();
        if shared != 2 || shared_faces != 2 || ring_u.len() < 4 || ring_v.len() < 4 {
            continue;
        }
        // Geometric checks on the faces that move.
        let p = c.target;
        let mut ok = true;
        for &f in faces_of[u].iter().chain(&faces_of[v]) {
            let t = triangles[f as usize];
            if t.contains(&c.u) && t.contains(&c.v) {
                continue;
            }
            let old = t.map(|w| positions[w as usize]);
            let new = t.map(|w| {
                if w == c.u || w == c.v {
                    p
                } else {
                    positions[w as usize]
                }
            });
            let n_old = (old[1] - old[0]).cross(old[2] - old[0]).normalize_or_zero();
            let n_new = (new[1] - new[0]).cross(new[2] - new[0]).normalize_or_zero();
            let q_new = triangle_quality(new[0], new[1], new[2]);
            let q_old = triangle_quality(old[0], old[1], old[2]);
            let too_long = (0..3).any(|i| (new[i] - new[(i + 1) % 3]).length() > max_edge);
            if n_new.dot(n_old) < 0.5 || (q_new < 0.3 && q_new < q_old) || too_long {
                ok = false;
                break;
            }
        }
        if !ok {
            continue;
        }
        // Collapse v into u.
        for &f in &faces_of[v] {
            let t = &mut triangles[f as usize];
            if t.contains(&c.u) {
                if alive_face[f as usize] {
                    alive_face[f as usize] = false;
                    alive -= 1;
                }
            } else {
                for w in t.iter_mut() {
                    if *w == c.v {
                        *w = c.u;
                    }
                }
            }
        }
        let moved = std::mem::take(&mut faces_of[v]);
        faces_of[u].extend(moved);
        faces_of[u].retain(|&f| alive_face[f as usize]);
        faces_of[u].sort_unstable();
        faces_of[u].dedup();
        positions[u] = p;
        let qv = quadrics[v];
        quadrics[u].add(&qv);
        alive_vertex[v] = false;
        stamp[u] += 1;
        one_ring(u, &faces_of, &triangles, &mut ring_u);
        for &w in &ring_u {
            let (a, b) = (c.u.min(w), c.u.max(w));
            heap.push(evaluate(a, b, &positions, &quadrics, &stamp));
        }
    }

    // Compact.
    let mut remap = vec![u32::MAX; nv];
    let mut out_pos = Vec::new();
    for (v, &a) in alive_vertex.iter().enumerate() {
        if a && !faces_of[v].is_empty() {
            remap[v] = out_pos.len() as u32;
            out_pos.push(positions[v]);
        }
    }
    let out_tri = triangles
        .iter()
        .zip(&alive_face)
        .filter(|(_, a)| **a)
        .map(|(t, _)| t.map(|v| remap[v as usize]))
        .collect();
    (out_pos, out_tri)
}

/// The sorted neighbours of vertex `x` through its faces.
fn one_ring(x: usize, faces_of: &[Vec<u32>], triangles: &[[u32; 3]], out: &mut Vec<u32>) {
    out.clear();
    for &f in &faces_of[x] {
        out.extend(triangles[f as usize].iter().filter(|&&w| w as usize != x));
    }
    out.sort_unstable();
    out.dedup();
}

/// Vertex neighbours (compressed rows) from the triangle edges.
fn neighbours(n: usize, triangles: &[[u32; 3]]) -> (Vec<usize>, Vec<u32>) {
    let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(triangles.len() * 6);
    for t in triangles {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            pairs.push((a, b));
            pairs.push((b, a));
        }
    }
    pairs.par_sort_unstable();
    pairs.dedup();
    let mut start = vec![0usize; n + 1];
    for &(a, _) in &pairs {
        start[a as usize + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    (start, pairs.into_iter().map(|(_, b)| b).collect())
}

/// `iterations` rounds of moving each vertex half-way to its neighbours' centroid and
/// projecting it back onto the surface, then a final projection.
fn relax(
    sdf: &(dyn Fn(Vec3) -> f32 + Sync),
    mut positions: Vec<Vec3>,
    triangles: &[[u32; 3]],
    h: f32,
    iterations: usize,
) -> Vec<Vec3> {
    let (start, adj) = neighbours(positions.len(), triangles);
    let e = 0.25 * h;
    for it in 0..=iterations {
        let lambda = if it == iterations { 0.0 } else { 0.5 };
        let prev = &positions;
        positions = (0..prev.len())
            .into_par_iter()
            .map(|v| {
                let nb = &adj[start[v]..start[v + 1]];
                let mut p = prev[v];
                if lambda > 0.0 && !nb.is_empty() {
                    let c = nb.iter().map(|&u| prev[u as usize]).sum::<Vec3>() / nb.len() as f32;
                    p += (c - p) * lambda;
                }
                project(sdf, p, e, h)
            })
            .collect();
    }
    positions
}

/// Sets equirectangular uvs around `center`: u = longitude / 2 pi around the vertical axis
/// through it (counter-clockwise seen from above, seam at -X), v = 1/2 + latitude / pi
/// (0 straight below the center, 1 straight above). Vertices on the seam are duplicated so that
/// no triangle straddles it, and a vertex on the axis itself gets one copy per triangle with the
/// mean longitude of the other two corners. (The few triangles the axis passes through keep a
/// stretched mapping: the unavoidable singularity of any such projection.)
fn apply_spherical_uvs(mesh: &mut Mesh, center: Vec3) {
    let axis = Vec2::new(center.x, center.z);
    let v_of = |p: Vec3| {
        let r = (Vec2::new(p.x, p.z) - axis).length();
        0.5 + (p.y - center.y).atan2(r) / std::f32::consts::PI
    };
    let lon = |p: Vec3| -> Option<f32> {
        let d = Vec2::new(p.x, p.z) - axis;
        if d.length_squared() < 1e-12 {
            None
        } else {
            // Longitude increasing counter-clockwise seen from above (+Y), seam at -X.
            Some(0.5 + (-d.y).atan2(d.x) / std::f32::consts::TAU)
        }
    };
    let mut uvs: Vec<Vec2> = mesh
        .positions
        .iter()
        .map(|&p| Vec2::new(lon(p).unwrap_or(0.0), v_of(p)))
        .collect();
    let on_axis: Vec<bool> = mesh.positions.iter().map(|&p| lon(p).is_none()).collect();
    let mut wrapped: HashMap<u32, u32> = HashMap::new();
    let add = |mesh: &mut Mesh, uvs: &mut Vec<Vec2>, src: u32, uv: Vec2| -> u32 {
        mesh.positions.push(mesh.positions[src as usize]);
        mesh.normals.push(mesh.normals[src as usize]);
        uvs.push(uv);
        (mesh.positions.len() - 1) as u32
    };
    for t in 0..mesh.triangles.len() {
        let tri = mesh.triangles[t];
        let us: Vec<f32> = tri
            .iter()
            .filter(|&&v| !on_axis[v as usize])
            .map(|&v| uvs[v as usize].x)
            .collect();
        let lo = us.iter().copied().fold(f32::INFINITY, f32::min);
        let hi = us.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let straddles = hi - lo > 0.5;
        let mut new = tri;
        for c in 0..3 {
            let v = tri[c];
            if straddles && !on_axis[v as usize] && uvs[v as usize].x < 0.5 {
                new[c] = *wrapped.entry(v).or_insert_with(|| {
                    let uv = uvs[v as usize] + Vec2::X;
                    add(mesh, &mut uvs, v, uv)
                });
            }
        }
        for c in 0..3 {
            let v = tri[c];
            if on_axis[v as usize] {
                let others: Vec<f32> = (0..3)
                    .filter(|&o| !on_axis[tri[o] as usize])
                    .map(|o| uvs[new[o] as usize].x)
                    .collect();
                let u = if others.is_empty() {
                    0.5
                } else {
                    others.iter().sum::<f32>() / others.len() as f32
                };
                let uv = Vec2::new(u, uvs[v as usize].y);
                new[c] = add(mesh, &mut uvs, v, uv);
            }
        }
        mesh.triangles[t] = new;
    }
    // Vertices on the axis (the sphere's poles) are now only referenced through their
    // per-triangle copies: drop the originals.
    mesh.uvs = Some(uvs);
    compact(mesh);
}

/// Removes vertices no triangle references.
fn compact(mesh: &mut Mesh) {
    let n = mesh.positions.len();
    let mut used = vec![false; n];
    for t in &mesh.triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    if used.iter().all(|&u| u) {
        return;
    }
    let mut remap = vec![u32::MAX; n];
    let mut next = 0u32;
    for v in 0..n {
        if used[v] {
            remap[v] = next;
            next += 1;
        }
    }
    let keep = |xs: &mut Vec<_>| {
        let mut i = 0;
        xs.retain(|_| {
            let k = used[i];
            i += 1;
            k
        });
    };
    keep(&mut mesh.positions);
    keep(&mut mesh.normals);
    if let Some(uvs) = mesh.uvs.as_mut() {
        let mut i = 0;
        uvs.retain(|_| {
            let k = used[i];
            i += 1;
            k
        });
    }
    for t in &mut mesh.triangles {
        *t = t.map(|v| remap[v as usize]);
    }
}

/// Unit area-weighted vertex normals (+Y for a vertex whose faces cancel out).
fn area_weighted_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut acc = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|v| positions[v as usize]);
        let n = (b - a).cross(c - a);
        for &v in t {
            acc[v as usize] += n;
        }
    }
    acc.into_iter().map(|n| n.normalize_or(Vec3::Y)).collect()
}

/// Signed volume enclosed by the mesh (positive when the faces wind outward).
fn signed_volume(mesh: &Mesh) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| mesh.positions[v as usize].as_dvec3());
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::OnceLock;

    fn boot_mesh() -> &'static Mesh {
        static M: OnceLock<Mesh> = OnceLock::new();
        M.get_or_init(|| boot(DEFAULT_BOOT_RESOLUTION))
    }

    fn hat_mesh() -> &'static Mesh {
        static M: OnceLock<Mesh> = OnceLock::new();
        M.get_or_init(|| hat(DEFAULT_HAT_RESOLUTION))
    }

    fn sphere_mesh() -> Mesh {
        sphere(DEFAULT_SPHERE_RADIUS, DEFAULT_SPHERE_SUBDIVISIONS)
    }

    /// Canonical vertex ids, merging the copies made for the uv seam (same position bits).
    fn welded(mesh: &Mesh) -> Vec<u32> {
        let mut ids: HashMap<[u32; 3], u32> = HashMap::new();
        mesh.positions
            .iter()
            .map(|p| {
                let next = ids.len() as u32;
                *ids.entry(p.to_array().map(f32::to_bits)).or_insert(next)
            })
            .collect()
    }

    /// How many triangles use each undirected edge (after welding).
    fn edge_uses(mesh: &Mesh) -> HashMap<(u32, u32), u32> {
        let w = welded(mesh);
        let mut uses = HashMap::new();
        for t in &mesh.triangles {
            for e in 0..3 {
                let (a, b) = (w[t[e] as usize], w[t[(e + 1) % 3] as usize]);
                *uses.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
        uses
    }

    /// Each directed edge appears once: consistent orientation across every edge.
    fn consistently_oriented(mesh: &Mesh) -> bool {
        let w = welded(mesh);
        let mut directed = std::collections::HashSet::new();
        mesh.triangles.iter().all(|t| {
            (0..3).all(|e| directed.insert((w[t[e] as usize], w[t[(e + 1) % 3] as usize])))
        })
    }

    fn bounds(mesh: &Mesh) -> (Vec3, Vec3) {
        mesh.positions.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        )
    }

    /// Mean over triangle corners of (vertex normal . face normal), and the share of corners
    /// whose vertex normal points away from the face.
    fn normal_agreement(mesh: &Mesh) -> (f64, f64) {
        let mut sum = 0.0f64;
        let mut against = 0usize;
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|v| mesh.positions[v as usize]);
            let n = (b - a).cross(c - a).normalize();
            for &v in t {
                let d = mesh.normals[v as usize].dot(n);
                sum += d as f64;
                if d < 0.0 {
                    against += 1;
                }
            }
        }
        let corners = 3.0 * mesh.triangles.len() as f64;
        (sum / corners, against as f64 / corners)
    }

    /// Whether the vertical line through `c` crosses the triangle's projection on XZ.
    fn around_axis(t: [Vec3; 3], c: Vec3) -> bool {
        let e = |u: Vec3, w: Vec3| (w.x - u.x) * (c.z - u.z) - (w.z - u.z) * (c.x - u.x);
        let s = [e(t[0], t[1]), e(t[1], t[2]), e(t[2], t[0])];
        s.iter().all(|&x| x >= 0.0) || s.iter().all(|&x| x <= 0.0)
    }

    fn check_common(name: &str, mesh: &Mesh, uv_center: Vec3) {
        let n = mesh.positions.len();
        assert_eq!(mesh.normals.len(), n, "{name}: one normal per vertex");
        let uvs = mesh.uvs.as_ref().expect("uvs present");
        assert_eq!(uvs.len(), n, "{name}: one uv per vertex");
        assert!(uvs.iter().all(|t| t.is_finite()), "{name}: finite uvs");
        assert!(
            mesh.positions.iter().all(|p| p.is_finite()),
            "{name}: finite positions"
        );
        for nn in &mesh.normals {
            assert!(
                (nn.length() - 1.0).abs() < 1e-4,
                "{name}: normal {nn} is not unit"
            );
        }
        let mut used = vec![false; n];
        for t in &mesh.triangles {
            assert!(
                t.iter().all(|&v| (v as usize) < n),
                "{name}: index out of range"
            );
            assert!(
                t[0] != t[1] && t[1] != t[2] && t[0] != t[2],
                "{name}: repeated index"
            );
            let [a, b, c] = t.map(|v| mesh.positions[v as usize]);
            let area = 0.5 * (b - a).cross(c - a).length();
            assert!(
                area > 1e-10,
                "{name}: degenerate triangle {t:?} (area {area})"
            );
            let us = t.map(|v| uvs[v as usize].x);
            let span = us.iter().copied().fold(f32::NEG_INFINITY, f32::max)
                - us.iter().copied().fold(f32::INFINITY, f32::min);
            let corners = t.map(|v| mesh.positions[v as usize]);
            assert!(
                span < 0.5 || around_axis(corners, uv_center),
                "{name}: triangle {t:?} straddles the u wrap"
            );
            for &v in t {
                used[v as usize] = true;
            }
        }
        assert!(used.iter().all(|&u| u), "{name}: unreferenced vertices");
        let (mean, against) = normal_agreement(mesh);
        assert!(mean > 0.9, "{name}: mean normal agreement {mean}");
        assert!(
            against < 0.005,
            "{name}: {against} of corners have flipped normals"
        );
    }

    fn check_closed(name: &str, mesh: &Mesh) {
        let uses = edge_uses(mesh);
        let bad = uses.values().filter(|&&u| u != 2).count();
        assert_eq!(
            bad, 0,
            "{name}: {bad} edges not shared by exactly two triangles"
        );
        assert!(consistently_oriented(mesh), "{name}: inconsistent winding");
        assert!(signed_volume(mesh) > 0.0, "{name}: faces wind inwards");
    }

    #[test]
    fn boot_is_a_closed_boot_sized_mesh() {
        let m = boot_mesh();
        assert!(
            m.triangles.len() >= 20_000,
            "{} triangles",
            m.triangles.len()
        );
        check_common("boot", m, BOOT_UV_CENTER);
        check_closed("boot", m);
        let (lo, hi) = bounds(m);
        let size = hi - lo;
        assert!((0.9..1.1).contains(&size.x), "boot length {}", size.x);
        assert!(
            size.x > size.y && size.x > 1.8 * size.z,
            "boot proportions {size}"
        );
        assert!(
            size.y > 0.5,
            "the shaft rises above the ankle: height {}",
            size.y
        );
        assert!(lo.y.abs() < 2e-3, "the sole stands on y = 0: {}", lo.y);
        // The toe (+X) is lower than the top of the shaft (back half).
        let top_front = m
            .positions
            .iter()
            .filter(|p| p.x > 0.3)
            .map(|p| p.y)
            .fold(0.0f32, f32::max);
        let top_back = m
            .positions
            .iter()
            .filter(|p| p.x < -0.1)
            .map(|p| p.y)
            .fold(0.0f32, f32::max);
        assert!(top_front < 0.3 && top_back > 0.65, "{top_front} {top_back}");
    }

    #[test]
    fn hat_is_a_closed_hat_sized_mesh() {
        let m = hat_mesh();
        assert!(
            m.triangles.len() >= 20_000,
            "{} triangles",
            m.triangles.len()
        );
        check_common("hat", m, HAT_UV_CENTER);
        check_closed("hat", m);
        let (lo, hi) = bounds(m);
        let size = hi - lo;
        assert!((0.9..1.1).contains(&size.x), "hat diameter {}", size.x);
        assert!(
            size.x > 2.0 * size.y && size.z > 2.0 * size.y,
            "hat proportions {size}"
        );
        // The crown is hollow: straight above the center, there are both an outer and an inner
        // top (a vertical ray from below crosses the surface at least twice above the brim).
        let crossings = m
            .triangles
            .iter()
            .filter(|t| {
                let [a, b, c] = t.map(|v| m.positions[v as usize]);
                let p = Vec2::new(0.1, 0.0);
                let e = |u: Vec3, w: Vec3| (w.x - u.x) * (p.y - u.z) - (w.z - u.z) * (p.x - u.x);
                let (s0, s1, s2) = (e(a, b), e(b, c), e(c, a));
                (s0 > 0.0 && s1 > 0.0 && s2 > 0.0) || (s0 < 0.0 && s1 < 0.0 && s2 < 0.0)
            })
            .count();
        assert_eq!(crossings, 2, "outer and inner crown top above (0.1, 0)");
    }

    /// Share of the triangles facing away from the mapping's center whose uv triangle winds
    /// counter-clockwise like the triangle itself (an unmirrored, OpenGL-convention mapping).
    fn uv_winding_agreement(mesh: &Mesh, center: Vec3) -> f64 {
        let uvs = mesh.uvs.as_ref().unwrap();
        let (mut good, mut total) = (0usize, 0usize);
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|v| mesh.positions[v as usize]);
            let outward = ((a + b + c) / 3.0 - center).normalize();
            if (b - a).cross(c - a).normalize().dot(outward) < 0.5 {
                continue;
            }
            let [ta, tb, tc] = t.map(|v| uvs[v as usize]);
            total += 1;
            if (tb - ta).perp_dot(tc - ta) > 0.0 {
                good += 1;
            }
        }
        good as f64 / total.max(1) as f64
    }

    #[test]
    fn uvs_are_not_mirrored() {
        for (name, m, c) in [
            ("boot", boot_mesh(), BOOT_UV_CENTER),
            ("hat", hat_mesh(), HAT_UV_CENTER),
        ] {
            let share = uv_winding_agreement(m, c);
            assert!(share > 0.99, "{name}: {share}");
        }
        assert_eq!(uv_winding_agreement(&sphere_mesh(), Vec3::ZERO), 1.0);
        let p = plane(1.0, 4);
        let uvs = p.uvs.as_ref().unwrap();
        for t in &p.triangles {
            let [ta, tb, tc] = t.map(|v| uvs[v as usize]);
            assert!((tb - ta).perp_dot(tc - ta) > 0.0);
        }
    }

    #[test]
    fn low_resolutions_stay_watertight() {
        for m in [boot(0), hat(MIN_RESOLUTION)] {
            check_closed("low-resolution model", &m);
        }
    }

    #[test]
    fn sphere_is_a_closed_round_mesh() {
        let m = sphere_mesh();
        check_common("sphere", &m, Vec3::ZERO);
        check_closed("sphere", &m);
        assert!(m.positions.len() >= 2000);
        for (p, n) in m.positions.iter().zip(&m.normals) {
            assert!((p.length() - DEFAULT_SPHERE_RADIUS).abs() < 1e-5);
            assert!(n.dot(*p / DEFAULT_SPHERE_RADIUS) > 0.9999);
        }
        let exact = 4.0 / 3.0 * std::f64::consts::PI * (DEFAULT_SPHERE_RADIUS as f64).powi(3);
        let v = signed_volume(&m);
        assert!((v / exact - 1.0).abs() < 0.02, "volume {v} vs {exact}");
        assert_eq!(m, sphere_mesh(), "deterministic");
    }

    #[test]
    fn plane_is_a_flat_upward_grid() {
        let m = plane(2.0, 8);
        assert_eq!(m.positions.len(), 81);
        assert_eq!(m.triangles.len(), 128);
        check_common("plane", &m, Vec3::new(9.0, 0.0, 9.0));
        let (lo, hi) = bounds(&m);
        assert_eq!(
            (lo, hi),
            (Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 0.0, 1.0))
        );
        assert!(m.normals.iter().all(|&n| n == Vec3::Y));
        for t in &m.triangles {
            let [a, b, c] = t.map(|v| m.positions[v as usize]);
            assert!((b - a).cross(c - a).normalize().dot(Vec3::Y) > 0.9999);
        }
        let boundary = edge_uses(&m).values().filter(|&&u| u == 1).count();
        assert_eq!(boundary, 4 * 8);
        let uvs = m.uvs.as_ref().unwrap();
        assert!(
            uvs.iter()
                .all(|t| (0.0..=1.0).contains(&t.x) && (0.0..=1.0).contains(&t.y))
        );
    }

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
