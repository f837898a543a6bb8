//! The watertight ray/triangle test (Woop, Benthin & Wald 2013) the scene's BVH traversal runs
//! on each candidate triangle: no cracks between triangles that share an edge or a vertex.

use glam::{Vec3, Vec3A};
use obvhs::triangle::Triangle;

/// Per-ray constants of the watertight ray/triangle test (Woop, Benthin & Wald 2013).
#[derive(Clone, Copy, Debug)]
pub(super) struct WatertightRay {
    origin: Vec3A,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

impl WatertightRay {
    pub(super) fn new(origin: Vec3A, dir: Vec3A) -> Self {
        let a = dir.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        // Keep the winding of the projected triangle.
        if dir[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        WatertightRay {
            origin,
            kx,
            ky,
            kz,
            sx: dir[kx] / dir[kz],
            sy: dir[ky] / dir[kz],
            sz: 1.0 / dir[kz],
        }
    }

    /// The test's constants for the ray `origin + t·dir` with `dir` normalized, and that unit
    /// direction; `None` for a zero or non-finite direction or a non-finite origin.
    pub(super) fn normalized(origin: Vec3, dir: Vec3) -> Option<(Self, Vec3)> {
        let dir = dir.normalize_or_zero();
        if dir == Vec3::ZERO || !origin.is_finite() {
            return None;
        }
        Some((WatertightRay::new(origin.into(), dir.into()), dir))
    }

    /// `(t, [b0, b1, b2])` of the hit with `tri` for `t` in `(0, tmax)`, if any. The
    /// barycentric weights belong to `v0, v1, v2` and sum to 1.
    #[inline]
    pub(super) fn intersect(&self, tri: &Triangle, tmax: f32) -> Option<(f32, [f32; 3])> {
        let a = tri.v0 - self.origin;
        let b = tri.v1 - self.origin;
        let c = tri.v2 - self.origin;
        let (kx, ky, kz) = (self.kx, self.ky, self.kz);
        let ax = a[kx] - self.sx * a[kz];
        let ay = a[ky] - self.sy * a[kz];
        let bx = b[kx] - self.sx * b[kz];
        let by = b[ky] - self.sy * b[kz];
        let cx = c[kx] - self.sx * c[kz];
        let cy = c[ky] - self.sy * c[kz];
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        if u == 0.0 || v == 0.0 || w == 0.0 {
            // Exactly on an edge in single precision: decide in double precision.
            let (ax, ay, bx, by, cx, cy) = (
                ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64,
            );
            u = (cx * by - cy * bx) as f32;
            v = (ax * cy - ay * cx) as f32;
            w = (bx * ay - by * ax) as f32;
        }
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let az = self.sz * a[kz];
        let bz = self.sz * b[kz];
        let cz = self.sz * c[kz];
        let inv_det = 1.0 / det;
        let t = (u * az + v * bz + w * cz) * inv_det;
        if t > 0.0 && t < tmax {
            Some((t, [u * inv_det, v * inv_det, w * inv_det]))
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::super::Scene;
    use super::super::test_meshes::{Rng, cuboid, grid, icosphere};

    #[test]
    fn closed_mesh_is_watertight_at_edges_and_vertices() {
        // Rays aimed exactly at the vertices and edge midpoints of closed convex meshes, from
        // outside and towards the inside (so a ray that passes a hair beside the target still
        // enters the solid), must all hit: no cracks between triangles sharing an edge.
        let mut rng = Rng(7);
        for mesh in [
            icosphere(3),
            cuboid(Vec3::splat(2.0), Vec3::new(3.0, 2.5, 4.0)),
        ] {
            let scene = Scene::new(&mesh);
            let (min, max) = scene.bounds();
            let centre = 0.5 * (min + max);
            let mut targets: Vec<Vec3> = mesh.positions.clone();
            for t in &mesh.triangles {
                for k in 0..3 {
                    let a = mesh.positions[t[k] as usize];
                    let b = mesh.positions[t[(k + 1) % 3] as usize];
                    targets.push(0.5 * (a + b));
                    targets.push(a.lerp(b, 0.3));
                }
            }
            for (k, &target) in targets.iter().enumerate() {
                let inward = (centre - target).normalize();
                let dir = (inward + 0.3 * rng.unit_vector()).normalize();
                let origin = target - dir * rng.range(0.5, 5.0);
                let want = (target - origin).length();
                let hit = scene
                    .trace(origin, dir)
                    .unwrap_or_else(|| panic!("target {k} {target}: crack, the ray missed"));
                assert!(
                    (hit.distance - want).abs() < 1e-4 * (1.0 + want),
                    "target {k}: hit at {} instead of {want}",
                    hit.distance
                );
            }
        }
    }

    #[test]
    fn flat_grid_is_watertight_at_interior_edges_and_vertices() {
        // Axis-aligned grid: every triangle box is flat and its edges lie on box boundaries.
        let mesh = grid(16, -1.0, 1.0, -1.0, 1.0, 0.5);
        let scene = Scene::new(&mesh);
        let mut rng = Rng(11);
        let mut n = 0;
        for j in 1..32 {
            for i in 1..32 {
                // Vertices (both even), edge midpoints and cell centres, strictly inside.
                let target = Vec3::new(-1.0 + i as f32 / 16.0, 0.5, -1.0 + j as f32 / 16.0);
                for dir in [
                    Vec3::NEG_Y,
                    (Vec3::NEG_Y + 0.5 * rng.unit_vector()).normalize(),
                ] {
                    let dir = if dir.y >= -0.1 { Vec3::NEG_Y } else { dir };
                    let origin = target - dir * 2.0;
                    let hit = scene
                        .trace(origin, dir)
                        .unwrap_or_else(|| panic!("crack at {target} for {dir}"));
                    assert!((hit.distance - 2.0).abs() < 1e-5);
                    n += 1;
                }
            }
        }
        assert_eq!(n, 2 * 31 * 31);
    }
}
