//! The sphere: [`sphere`], a subdivided icosahedron with equirectangular uvs.

use std::collections::HashMap;

use glam::Vec3;

use super::geometry::{apply_spherical_uvs, signed_volume};
use crate::mesh::Mesh;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::DEFAULT_SPHERE_RADIUS;
    use crate::mesh::generate::test_support::{check_closed, check_common, sphere_mesh};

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
}
