//! Test-only: the default models built once, and the mesh checks (closed, consistently wound,
//! unit normals agreeing with the faces, uvs not straddling the seam) their unit tests share.

use std::collections::HashMap;
use std::sync::OnceLock;

use glam::Vec3;

use super::geometry::signed_volume;
use super::{
    DEFAULT_BOOT_RESOLUTION, DEFAULT_HAT_RESOLUTION, DEFAULT_SPHERE_RADIUS,
    DEFAULT_SPHERE_SUBDIVISIONS, boot, hat, sphere,
};
use crate::mesh::Mesh;

pub(super) fn boot_mesh() -> &'static Mesh {
    static M: OnceLock<Mesh> = OnceLock::new();
    M.get_or_init(|| boot(DEFAULT_BOOT_RESOLUTION))
}

pub(super) fn hat_mesh() -> &'static Mesh {
    static M: OnceLock<Mesh> = OnceLock::new();
    M.get_or_init(|| hat(DEFAULT_HAT_RESOLUTION))
}

pub(super) fn sphere_mesh() -> Mesh {
    sphere(DEFAULT_SPHERE_RADIUS, DEFAULT_SPHERE_SUBDIVISIONS)
}

/// Canonical vertex ids, merging the copies made for the uv seam (same position bits).
pub(super) fn welded(mesh: &Mesh) -> Vec<u32> {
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
pub(super) fn edge_uses(mesh: &Mesh) -> HashMap<(u32, u32), u32> {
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
pub(super) fn consistently_oriented(mesh: &Mesh) -> bool {
    let w = welded(mesh);
    let mut directed = std::collections::HashSet::new();
    mesh.triangles
        .iter()
        .all(|t| (0..3).all(|e| directed.insert((w[t[e] as usize], w[t[(e + 1) % 3] as usize]))))
}

pub(super) fn bounds(mesh: &Mesh) -> (Vec3, Vec3) {
    mesh.positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    )
}

/// Mean over triangle corners of (vertex normal . face normal), and the share of corners
/// whose vertex normal points away from the face.
pub(super) fn normal_agreement(mesh: &Mesh) -> (f64, f64) {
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
pub(super) fn around_axis(t: [Vec3; 3], c: Vec3) -> bool {
    let e = |u: Vec3, w: Vec3| (w.x - u.x) * (c.z - u.z) - (w.z - u.z) * (c.x - u.x);
    let s = [e(t[0], t[1]), e(t[1], t[2]), e(t[2], t[0])];
    s.iter().all(|&x| x >= 0.0) || s.iter().all(|&x| x <= 0.0)
}

pub(super) fn check_common(name: &str, mesh: &Mesh, uv_center: Vec3) {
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

pub(super) fn check_closed(name: &str, mesh: &Mesh) {
    let uses = edge_uses(mesh);
    let bad = uses.values().filter(|&&u| u != 2).count();
    assert_eq!(
        bad, 0,
        "{name}: {bad} edges not shared by exactly two triangles"
    );
    assert!(consistently_oriented(mesh), "{name}: inconsistent winding");
    assert!(signed_volume(mesh) > 0.0, "{name}: faces wind inwards");
}
