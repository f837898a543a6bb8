//! The plane: [`plane`], a flat square grid facing +Y with uvs across it.

use glam::{Vec2, Vec3};

use crate::mesh::Mesh;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::test_support::{bounds, check_common, edge_uses};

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
}
