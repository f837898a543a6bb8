//! Conforming edge-length subdivision.
//!
//! [`Mesh::subdivide_to_max_edge`] repeatedly splits every edge longer than the limit at its
//! midpoint and re-triangulates each triangle by the pattern of its split edges (1→2, 1→3 or
//! 1→4 triangles). Midpoints are keyed by the sorted edge, so the two triangles of an edge
//! share its midpoint and no cracks (T-junctions) appear: a closed mesh stays closed. The
//! surface is unchanged (new vertices lie on the old triangles); normals and UVs are
//! interpolated, normals renormalized.
//!
//! Every new edge is either at most the limit or at most √3/2 of the longest edge of its
//! parent triangle, so the process ends after O(log(longest / limit)) rounds.

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use super::Mesh;
use crate::{Error, Result};

/// Default most triangles [`Mesh::subdivide_to_max_edge`] may produce (the memory budget
/// may lower it: [`subdivision_limit`]).
pub const MAX_SUBDIVIDED_TRIANGLES: usize = 20_000_000;

/// Bytes a subdivided triangle costs at its peak (the triangle, its share of vertices with
/// normals and UVs, the edge-midpoint map of the round, the copy the next round makes).
pub const BYTES_PER_SUBDIVIDED_TRIANGLE: u64 = 160;

/// The most triangles a subdivision may produce: [`MAX_SUBDIVIDED_TRIANGLES`], or fewer
/// where the memory budget ([`crate::budget`]) does not hold that many.
pub fn subdivision_limit() -> usize {
    let by_budget = crate::budget::memory_budget() / BYTES_PER_SUBDIVIDED_TRIANGLE;
    MAX_SUBDIVIDED_TRIANGLES.min(by_budget.min(usize::MAX as u64) as usize)
}

/// Rounds after which subdivision gives up (never reached with finite positions).
const MAX_ROUNDS: usize = 100;

/// What a subdivision did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SubdivisionReport {
    pub triangles_before: usize,
    pub triangles_after: usize,
    /// Splitting rounds performed (0 when no edge was too long).
    pub rounds: usize,
}

/// The sorted key of an edge.
#[inline]
fn edge_key(a: u32, b: u32) -> (u32, u32) {
    if a < b { (a, b) } else { (b, a) }
}

/// A subdivision round's triangles, with their parts when the mesh has parts.
type Round = (Vec<[u32; 3]>, Option<Vec<u32>>);

/// Splits triangle `t` by the midpoints `m` of its edges `(t0,t1)`, `(t1,t2)`, `(t2,t0)`.
fn split(t: [u32; 3], m: [Option<u32>; 3], positions: &[Vec3]) -> ([[u32; 3]; 4], usize) {
    let mut out = [[0u32; 3]; 4];
    let marked = m.iter().filter(|x| x.is_some()).count();
    let rot = |k: usize| {
        (
            [t[k % 3], t[(k + 1) % 3], t[(k + 2) % 3]],
            [m[k % 3], m[(k + 1) % 3], m[(k + 2) % 3]],
        )
    };
    let dist2 = |a: u32, b: u32| match (positions.get(a as usize), positions.get(b as usize)) {
        (Some(p), Some(q)) => p.distance_squared(*q),
        _ => 0.0,
    };
    match marked {
        1 => {
            let k = m.iter().position(Option::is_some).unwrap_or(0);
            let ([a, b, c], [Some(mid), _, _]) = rot(k) else {
                out[0] = t;
                return (out, 1);
            };
            out[0] = [a, mid, c];
            out[1] = [mid, b, c];
            (out, 2)
        }
        2 => {
            // Rotate so that the unsplit edge is (v2, v0).
            let u = m.iter().position(Option::is_none).unwrap_or(2);
            let ([v0, v1, v2], [Some(m0), Some(m1), None]) = rot(u + 1) else {
                out[0] = t;
                return (out, 1);
            };
            out[0] = [m0, v1, m1];
            // Split the quad (v0, m0, m1, v2) along its shorter diagonal.
            if dist2(v0, m1) <= dist2(m0, v2) {
                out[1] = [v0, m0, m1];
                out[2] = [v0, m1, v2];
            } else {
                out[1] = [v0, m0, v2];
                out[2] = [m0, m1, v2];
            }
            (out, 3)
        }
        3 => {
            let ([v0, v1, v2], [Some(m0), Some(m1), Some(m2)]) = rot(0) else {
                out[0] = t;
                return (out, 1);
            };
            out[0] = [v0, m0, m2];
            out[1] = [m0, v1, m1];
            out[2] = [m2, m1, v2];
            out[3] = [m0, m1, m2];
            (out, 4)
        }
        _ => {
            out[0] = t;
            (out, 1)
        }
    }
}

impl Mesh {
    /// Subdivides until no edge is longer than `max_edge`, producing at most
    /// [`subdivision_limit`] triangles (the rounds, limits and errors of
    /// `subdivide_to_max_edge_limited`).
    pub fn subdivide_to_max_edge(&mut self, max_edge: f32) -> Result<SubdivisionReport> {
        self.subdivide_to_max_edge_limited(max_edge, subdivision_limit())
    }

    /// About how many triangles subdividing to `max_edge` makes, in one pass over the
    /// triangles and without allocating: a triangle whose longest edge is `k` times the
    /// limit splits into about `4^ceil(log2 k)` (its long edges halve each round, slivers
    /// included), at least the area bound. Within a factor of about two of the result.
    pub fn estimate_subdivided_triangles(&self, max_edge: f32) -> f64 {
        let by_edges = self.sum_over_triangles(|[a, b, c]| {
            let longest = a.distance(b).max(b.distance(c)).max(c.distance(a));
            let ratio = f64::from(longest) / f64::from(max_edge);
            if ratio > 1.0 {
                4f64.powf(ratio.log2().ceil())
            } else {
                1.0
            }
        });
        let by_area = self.surface_area() / (3f64.sqrt() / 4.0 * f64::from(max_edge).powi(2));
        by_edges.max(by_area)
    }

    /// Conforming subdivision until no edge is longer than `max_edge`.
    ///
    /// Fails with [`Error::InvalidParameter`] when `max_edge` is not a positive finite number,
    /// when the mesh is inconsistent (index out of range, per-vertex arrays of the wrong
    /// length), or when the result would have more than `max_triangles` triangles (checked
    /// before allocating each round, and up front from the surface area). On error the
    /// mesh is left unchanged.
    fn subdivide_to_max_edge_limited(
        &mut self,
        max_edge: f32,
        max_triangles: usize,
    ) -> Result<SubdivisionReport> {
        if !(max_edge.is_finite() && max_edge > 0.0) {
            return Err(Error::param(format!(
                "subdivision edge length must be a positive finite number, not {max_edge}"
            )));
        }
        let n0 = self.positions.len();
        if self.normals.len() != n0
            || self.uvs.as_ref().is_some_and(|u| u.len() != n0)
            || self
                .attributes
                .iter()
                .any(|a| a.components == 0 || a.values.len() != a.components * n0)
            || self
                .triangle_parts
                .as_ref()
                .is_some_and(|p| p.len() != self.triangles.len())
        {
            return Err(Error::param(
                "cannot subdivide a mesh whose normals, UVs, attributes or triangle parts \
                 do not match its vertices and triangles",
            ));
        }
        if self
            .triangles
            .par_iter()
            .any(|t| t.iter().any(|&i| i as usize >= n0))
        {
            return Err(Error::param(
                "cannot subdivide a mesh with out-of-range vertex indices",
            ));
        }
        let before = self.triangles.len();
        let estimate = self.estimate_subdivided_triangles(max_edge);
        if estimate > max_triangles as f64 {
            return Err(Error::param(format!(
                "subdividing to edges ≤ {max_edge} would make about {estimate:.0} triangles, \
                 more than the limit of {max_triangles} (the memory budget); allow longer edges"
            )));
        }

        let h2 = max_edge * max_edge;
        let original = std::mem::take(&mut self.triangles);
        let original_parts = self.triangle_parts.take();
        let mut current: Option<Round> = None;
        let mut rounds = 0usize;
        let outcome = loop {
            let (tris, parts) = match &current {
                Some((t, p)) => (t.as_slice(), p.as_deref()),
                None => (original.as_slice(), original_parts.as_deref()),
            };
            match self.subdivision_round(tris, parts, h2, max_triangles, max_edge) {
                Ok(Some(next)) => current = Some(next),
                Ok(None) => break Ok(()),
                Err(e) => break Err(e),
            }
            rounds += 1;
            if rounds > MAX_ROUNDS {
                break Err(Error::param(format!(
                    "subdivision to edges ≤ {max_edge} did not converge in {MAX_ROUNDS} rounds"
                )));
            }
        };
        match outcome {
            Ok(()) => {
                (self.triangles, self.triangle_parts) =
                    current.unwrap_or((original, original_parts));
                let report = SubdivisionReport {
                    triangles_before: before,
                    triangles_after: self.triangles.len(),
                    rounds,
                };
                log::debug!("subdivision to edges ≤ {max_edge}: {report:?}");
                Ok(report)
            }
            Err(e) => {
                self.triangles = original;
                self.triangle_parts = original_parts;
                self.positions.truncate(n0);
                self.normals.truncate(n0);
                if let Some(uvs) = &mut self.uvs {
                    uvs.truncate(n0);
                }
                for attribute in &mut self.attributes {
                    attribute.values.truncate(n0 * attribute.components);
                }
                Err(e)
            }
        }
    }

    /// One round: splits every edge of `tris` longer than √h2. Appends the midpoints to the
    /// vertex arrays and returns the new triangles with their parts (each child its
    /// parent's), or `None` when no edge is too long.
    fn subdivision_round(
        &mut self,
        tris: &[[u32; 3]],
        parts: Option<&[u32]>,
        h2: f32,
        max_triangles: usize,
        max_edge: f32,
    ) -> Result<Option<Round>> {
        let positions = &self.positions;
        let too_long =
            |(a, b): (u32, u32)| positions[b as usize].distance_squared(positions[a as usize]) > h2;
        let mut edges: Vec<(u32, u32)> = tris
            .par_iter()
            .flat_map_iter(|t| {
                [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]
                    .into_iter()
                    .map(|(a, b)| edge_key(a, b))
                    .filter(|&e| too_long(e))
            })
            .collect();
        if edges.is_empty() {
            return Ok(None);
        }
        edges.par_sort_unstable();
        edges.dedup();

        let lookup = |a: u32, b: u32, base: u32| {
            edges
                .binary_search(&edge_key(a, b))
                .ok()
                .map(|k| base + k as u32)
        };
        let after: usize = tris
            .par_iter()
            .map(|t| {
                1 + [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]
                    .into_iter()
                    .filter(|&(a, b)| lookup(a, b, 0).is_some())
                    .count()
            })
            .sum();
        if after > max_triangles {
            return Err(Error::param(format!(
                "subdividing to edges ≤ {max_edge} needs more than {max_triangles} triangles \
                 (next round alone makes {after}); allow longer edges"
            )));
        }
        let base = self.positions.len();
        if base + edges.len() > u32::MAX as usize {
            return Err(Error::param(
                "subdivision would need more than 2^32 − 1 vertices",
            ));
        }

        let (new_p, new_n): (Vec<Vec3>, Vec<Vec3>) = edges
            .par_iter()
            .map(|&(a, b)| {
                let (a, b) = (a as usize, b as usize);
                let p = (positions[a] + positions[b]) * 0.5;
                let (na, nb) = (self.normals[a], self.normals[b]);
                (p, (na + nb).try_normalize().unwrap_or(na))
            })
            .unzip();
        let new_uv: Option<Vec<Vec2>> = self.uvs.as_ref().map(|uvs| {
            edges
                .par_iter()
                .map(|&(a, b)| uvs[a as usize] * 0.5 + uvs[b as usize] * 0.5)
                .collect()
        });
        self.positions.extend(new_p);
        self.normals.extend(new_n);
        if let (Some(uvs), Some(new_uv)) = (&mut self.uvs, new_uv) {
            uvs.extend(new_uv);
        }
        for attribute in &mut self.attributes {
            let k = attribute.components;
            let midpoints: Vec<f32> = edges
                .par_iter()
                .flat_map_iter(|&(a, b)| {
                    let (a, b) = (a as usize * k, b as usize * k);
                    let values = &attribute.values;
                    (0..k).map(move |c| 0.5 * values[a + c] + 0.5 * values[b + c])
                })
                .collect();
            attribute.values.extend(midpoints);
        }

        let base = base as u32;
        let positions = &self.positions;
        // Each triangle's children, tagged with its part (0 without parts).
        let children: Vec<([u32; 3], u32)> = tris
            .par_iter()
            .enumerate()
            .flat_map_iter(|(i, &t)| {
                let m = [
                    lookup(t[0], t[1], base),
                    lookup(t[1], t[2], base),
                    lookup(t[2], t[0], base),
                ];
                let part = parts.map_or(0, |p| p[i]);
                let (out, n) = split(t, m, positions);
                out.into_iter().take(n).map(move |child| (child, part))
            })
            .collect();
        let (next, next_parts): (Vec<[u32; 3]>, Vec<u32>) = children.into_par_iter().unzip();
        let next_parts = parts.map(|_| next_parts);
        Ok(Some((next, next_parts)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn triangle(len: f32) -> Mesh {
        Mesh {
            origin: glam::DVec3::ZERO,
            positions: vec![Vec3::ZERO, Vec3::X * len, Vec3::Y * len],
            normals: vec![Vec3::Z; 3],
            uvs: Some(vec![Vec2::ZERO, Vec2::X, Vec2::Y]),
            triangles: vec![[0, 1, 2]],
            ..Mesh::default()
        }
    }

    #[test]
    fn no_op_when_short_enough() {
        let mut m = triangle(1.0);
        let r = m.subdivide_to_max_edge(2.0).unwrap();
        assert_eq!((r.triangles_before, r.triangles_after, r.rounds), (1, 1, 0));
        assert_eq!(m, triangle(1.0));
    }

    #[test]
    fn splits_and_interpolates() {
        let mut m = triangle(4.0);
        let r = m.subdivide_to_max_edge(1.0).unwrap();
        assert!(r.triangles_after > 16, "{r:?}");
        assert!(m.max_edge_length() <= 1.0 + 1e-6);
        assert!((m.surface_area() - 8.0).abs() < 1e-4);
        let uvs = m.uvs.as_ref().unwrap();
        for (p, uv) in m.positions.iter().zip(uvs) {
            assert!((*uv * 4.0 - p.truncate()).length() < 1e-5);
        }
    }

    /// Two triangles of two parts, with a colour that is the position: every midpoint's
    /// colour is its position (linear interpolation) and every child keeps the part of the
    /// triangle it lies in.
    #[test]
    fn attributes_interpolate_and_children_keep_their_part() {
        let mut m = triangle(4.0);
        m.positions.push(Vec3::new(4.0, 4.0, 0.0));
        m.normals.push(Vec3::Z);
        m.uvs.as_mut().unwrap().push(Vec2::ONE);
        m.triangles.push([1, 3, 2]);
        m.triangle_parts = Some(vec![7, 3]);
        m.attributes.push(crate::mesh::VertexAttribute {
            name: "COLOR_0".into(),
            components: 3,
            values: m.positions.iter().flat_map(|p| p.to_array()).collect(),
        });
        m.subdivide_to_max_edge(1.0).unwrap();
        assert!(m.validate(std::path::Path::new("two")).is_ok());
        let colour = &m.attributes[0];
        for (i, p) in m.positions.iter().enumerate() {
            assert!((Vec3::from_slice(colour.get(i)) - *p).length() < 1e-5);
        }
        let parts = m.triangle_parts.as_ref().unwrap();
        for (t, &part) in m.triangles.iter().zip(parts) {
            let centre = t.iter().map(|&i| m.positions[i as usize]).sum::<Vec3>() / 3.0;
            // Triangle 0 is below the diagonal x + y = 4, triangle 1 above it.
            let expected = if centre.x + centre.y < 4.0 { 7 } else { 3 };
            assert_eq!(part, expected, "{centre}");
        }
        // A failed subdivision leaves attributes and parts as they were.
        let before = m.clone();
        assert!(m.subdivide_to_max_edge_limited(0.001, 100).is_err());
        assert_eq!(m, before);
    }

    #[test]
    fn bad_parameters_and_limits() {
        let mut m = triangle(100.0);
        for h in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            assert!(m.subdivide_to_max_edge(h).is_err());
        }
        let err = m.subdivide_to_max_edge_limited(0.01, 1000).unwrap_err();
        assert!(err.to_string().contains("1000"), "{err}");
        assert_eq!(m, triangle(100.0));
        // The up-front bound passes (sliver of tiny area) but a round exceeds the limit.
        let mut sliver = Mesh {
            origin: glam::DVec3::ZERO,
            positions: vec![Vec3::ZERO, Vec3::X * 1000.0, Vec3::new(500.0, 1e-6, 0.0)],
            normals: vec![Vec3::Z; 3],
            uvs: None,
            triangles: vec![[0, 1, 2]],
            ..Mesh::default()
        };
        let before = sliver.clone();
        assert!(sliver.subdivide_to_max_edge_limited(0.001, 10_000).is_err());
        assert_eq!(sliver, before);
        let mut broken = triangle(1.0);
        broken.triangles.push([0, 1, 7]);
        assert!(broken.subdivide_to_max_edge(0.1).is_err());
    }
}
