//! Quadric-error edge-collapse simplification (Garland & Heckbert 1997) of the polygonized
//! models: [`simplify`], with its quadrics, collapse candidates and link-condition checks.

use glam::Vec3;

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
pub(super) fn simplify(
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
