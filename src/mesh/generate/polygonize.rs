//! Polygonization of a signed distance field: Naive Surface Nets on a fine grid (after
//! removing the ambiguous grid faces), relaxation and Newton projection onto the zero set,
//! simplification back to the requested resolution, normals and uvs ([`implicit_mesh`]).

use glam::Vec3;
use rayon::prelude::*;

use super::geometry::{apply_spherical_uvs, area_weighted_normals};
use super::simplify::simplify;
use super::{MAX_RESOLUTION, MIN_RESOLUTION};
use crate::mesh::Mesh;

pub(super) fn gradient(sdf: &(dyn Fn(Vec3) -> f32 + Sync), p: Vec3, e: f32) -> Vec3 {
    Vec3::new(
        sdf(p + Vec3::X * e) - sdf(p - Vec3::X * e),
        sdf(p + Vec3::Y * e) - sdf(p - Vec3::Y * e),
        sdf(p + Vec3::Z * e) - sdf(p - Vec3::Z * e),
    ) / (2.0 * e)
}

/// Moves `p` onto the zero set of `sdf` with a few Newton steps, each at most `max_step` long.
pub(super) fn project(
    sdf: &(dyn Fn(Vec3) -> f32 + Sync),
    mut p: Vec3,
    e: f32,
    max_step: f32,
) -> Vec3 {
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
pub(super) fn implicit_mesh(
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
