//! Mesh-level helpers shared by the models: equirectangular uvs with the seam vertices
//! duplicated, removal of unreferenced vertices, area-weighted normals, signed volume.

use std::collections::HashMap;

use glam::{Vec2, Vec3};

use crate::mesh::Mesh;

/// Sets equirectangular uvs around `center`: u = longitude / 2 pi around the vertical axis
/// through it (counter-clockwise seen from above, seam at -X), v = 1/2 + latitude / pi
/// (0 straight below the center, 1 straight above). Vertices on the seam are duplicated so that
/// no triangle straddles it, and a vertex on the axis itself gets one copy per triangle with the
/// mean longitude of the other two corners. (The few triangles the axis passes through keep a
/// stretched mapping: the unavoidable singularity of any such projection.)
pub(super) fn apply_spherical_uvs(mesh: &mut Mesh, center: Vec3) {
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
pub(super) fn area_weighted_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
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
pub(super) fn signed_volume(mesh: &Mesh) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| mesh.positions[v as usize].as_dvec3());
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}
