//! Smooth vertex normals.
//!
//! Normals are angle-weighted averages of the incident face normals (Thürmer & Wüthrich 1998),
//! which, unlike area or uniform weighting, do not depend on how a surface is triangulated.
//! Vertices at the same position (exactly equal coordinates) are welded for the averaging, so
//! seams where a file splits vertices (UV seams, per-face vertices of non-indexed glTF, OBJ
//! `v/vt` splits) get the same, smooth normal on both sides.
//!
//! Every returned normal is unit length: a vertex that touches no triangle, or only
//! degenerate ones, gets [`FALLBACK_NORMAL`].

use rustc_hash::FxHashMap;

use glam::{DVec3, Vec3};

/// The normal given to vertices whose normal cannot be derived from the surface.
pub const FALLBACK_NORMAL: Vec3 = Vec3::Z;

/// A hashable key for an exact position; `-0.0` and `0.0` map to the same key.
fn position_key(p: Vec3) -> [u32; 3] {
    // Adding 0.0 turns -0.0 into +0.0 and leaves every other value unchanged.
    [
        (p.x + 0.0).to_bits(),
        (p.y + 0.0).to_bits(),
        (p.z + 0.0).to_bits(),
    ]
}

/// Angle-weighted smooth normals, one per position, welding vertices at equal positions.
///
/// Triangles with an out-of-range index are ignored (never a panic); degenerate triangles
/// contribute nothing.
pub fn smooth_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    // Weld: group[i] is the representative slot of vertex i.
    let mut slots: FxHashMap<[u32; 3], u32> =
        FxHashMap::with_capacity_and_hasher(positions.len(), Default::default());
    let group: Vec<u32> = positions
        .iter()
        .map(|&p| {
            let next = slots.len() as u32;
            *slots.entry(position_key(p)).or_insert(next)
        })
        .collect();
    let mut accum = vec![Vec3::ZERO; slots.len()];
    drop(slots);

    for tri in triangles {
        let (Some(&a), Some(&b), Some(&c)) = (
            positions.get(tri[0] as usize),
            positions.get(tri[1] as usize),
            positions.get(tri[2] as usize),
        ) else {
            continue;
        };
        let Some(face) = face_normal(a, b, c) else {
            continue;
        };
        let corners = [(a, b, c), (b, c, a), (c, a, b)];
        for (k, (p, q, r)) in corners.into_iter().enumerate() {
            let (Some(e1), Some(e2)) = (direction(p, q), direction(p, r)) else {
                continue;
            };
            let angle = e1.dot(e2).clamp(-1.0, 1.0).acos() as f32;
            if angle.is_finite()
                && let Some(&g) = group.get(tri[k] as usize)
                && let Some(acc) = accum.get_mut(g as usize)
            {
                *acc += face * angle;
            }
        }
    }

    group
        .iter()
        .map(|&g| {
            accum
                .get(g as usize)
                .copied()
                .unwrap_or(Vec3::ZERO)
                .normalize_or(FALLBACK_NORMAL)
        })
        .collect()
}

/// Makes every normal unit length: normalizes the usable ones and replaces the unusable ones
/// (zero, non-finite) by the smooth normal of the surface there, or [`FALLBACK_NORMAL`].
///
/// Returns how many normals had to be replaced.
pub fn repair_normals(normals: &mut [Vec3], positions: &[Vec3], triangles: &[[u32; 3]]) -> usize {
    let mut bad = 0usize;
    for n in normals.iter_mut() {
        match n.try_normalize() {
            Some(u) => *n = u,
            None => {
                *n = Vec3::NAN;
                bad += 1;
            }
        }
    }
    if bad > 0 {
        let smooth = smooth_normals(positions, triangles);
        for (i, n) in normals.iter_mut().enumerate() {
            if n.is_nan() {
                *n = smooth.get(i).copied().unwrap_or(FALLBACK_NORMAL);
            }
        }
    }
    bad
}

/// Unit normal of a triangle (counter-clockwise winding), or `None` when degenerate.
///
/// Computed in f64: the cross product of f32 edges squares their length, which overflows
/// f32 for meshes of size 1e19 and underflows it below 1e-19 (any f32 coordinate's square
/// fits in f64).
pub fn face_normal(a: Vec3, b: Vec3, c: Vec3) -> Option<Vec3> {
    let (a, b, c) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
    (b - a)
        .cross(c - a)
        .try_normalize()
        .map(|n| n.as_vec3())
        .filter(|n| n.is_normalized())
}

/// The unit direction from `p` to `q` in f64 (see [`face_normal`]), or `None` when they
/// coincide.
fn direction(p: Vec3, q: Vec3) -> Option<DVec3> {
    (q.as_dvec3() - p.as_dvec3()).try_normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isolated_and_degenerate_vertices_fall_back() {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(5.0, 5.0, 5.0)];
        let n = smooth_normals(&p, &[[0, 1, 2], [0, 0, 1], [0, 1, 99]]);
        assert_eq!(n.len(), 4);
        for v in &n[..3] {
            assert!((*v - Vec3::Z).length() < 1e-6);
        }
        assert_eq!(n[3], FALLBACK_NORMAL);
    }

    #[test]
    fn welded_vertices_share_a_normal() {
        // Two triangles of a roof meeting at a ridge, with the ridge vertices duplicated.
        let p = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(-1.0, 0.0, 1.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let n = smooth_normals(&p, &[[0, 2, 1], [3, 5, 4]]);
        assert!((n[0] - n[3]).length() < 1e-6);
        assert!((n[0] - Vec3::Z).length() < 1e-5, "{:?}", n[0]);
    }
}
