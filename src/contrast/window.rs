//! The surface window itself: one set of window samples on the mesh, shared by every vertex
//! ([`SurfaceWindow`]), and each gather point's neighbour list. The samples are a Poisson-disk
//! set of points on the triangles (spacing `h`, a fraction of `L`), each standing for the
//! surface area nearest to it; a gather point's neighbours are the samples within
//! [`WINDOW_RADIUS`] `L` whose normal agrees with its own ([`NORMAL_AGREEMENT`]). On a mesh
//! tessellated much finer than `L` the gather points are [`Nodes`], a subset of the vertices.
//! Both depend only on the mesh and `L`, so they are built once (within the memory budget and
//! [`MAX_NEIGHBOURS`]); the method and the contrast passes over the window are in
//! `contrast::surface`.
//!
//! The CPU twin of `shaders/window.wgsl` ([`SurfaceWindow::sums`] and [`SurfaceWindow::mean`]:
//! same neighbour order, same weights), hosted on the GPU by `gpu/contrast/window.rs`.

use rustc_hash::FxHashMap;

use glam::{IVec3, Vec3, Vec4};
use rayon::prelude::*;

use crate::error::{Change, Error, Remedy, Result, Setting};
use crate::hash::{stream, unit_float};
use crate::noise::SurfacePoint;

/// Window radius in units of `L`: the Gaussian's weight there is `exp(-4.5)`, and 1.1 % of
/// its mass lies beyond.
pub const WINDOW_RADIUS: f32 = 3.0;
/// Samples whose unit normal has a dot product below this with the vertex's are left out of
/// its window (60 degrees).
pub const NORMAL_AGREEMENT: f32 = 0.5;
/// The most neighbour entries (4 bytes each) or candidate samples a window may hold.
pub const MAX_NEIGHBOURS: usize = 1 << 28;
/// Spacing of the gather [`Nodes`], units of `L`: the contrast varies at the scale `L`, and
/// nodes a third of it apart resolve it: the plane tests keep the stationarity of a
/// per-vertex gather (half of `L` measured 0.18x raw after 5 passes where a third and the
/// per-vertex gather give 0.13-0.17x).
pub const NODE_SPACING: f32 = 1.0 / 3.0;
/// Nodes are used when they are at most this share of the vertices.
pub const MAX_NODE_SHARE: f64 = 0.5;
/// Key of the hash streams that place the candidates and order them for the selection.
const SELECTION_KEY: u32 = 0x5eed_d15c;
/// Candidates per `h^2` of surface for the Poisson-disk selection (enough to come close to a
/// maximal set).
const CANDIDATE_DENSITY: f32 = 8.0;

/// Window samples shared by all vertices of one mesh, and each vertex's neighbour list.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceWindow {
    /// Per sample: position (xyz) and the surface area it stands for (w).
    pub samples: Vec<Vec4>,
    /// Per sample: the shading point (interpolated normal and tangent).
    pub points: Vec<SurfacePoint>,
    /// Per sample: its triangle's vertices.
    pub corners: Vec<[u32; 3]>,
    /// Per sample: its barycentric weights in that triangle.
    pub barycentric: Vec<Vec3>,
    /// Sample spacing `h`, world units (the stencil's scale).
    pub spacing: f32,
    /// Gather point `g`'s neighbours are `neighbours[offsets[g] .. offsets[g + 1]]`; the
    /// gather points are the vertices, or the [`Nodes`] when there are some.
    pub offsets: Vec<u32>,
    /// Sample indices, ascending within each gather point's list.
    pub neighbours: Vec<u32>,
    /// The window's standard deviation `L`.
    pub stationarity: f32,
    /// The decimated gather points of a mesh tessellated much finer than `L`, and how the
    /// vertices interpolate them; `None` when every vertex gathers its own window.
    pub nodes: Option<Nodes>,
}

/// Gather nodes: a Poisson-disk subset of the vertices, [`NODE_SPACING`] `L` apart, whose
/// windows are gathered instead of every vertex's (the contrast is band-limited at `L`, so
/// its cost follows the area in units of `L`, not the vertex count); each vertex takes the
/// normalized Gaussian-weighted mean of the nodes near it.
#[derive(Clone, Debug, PartialEq)]
pub struct Nodes {
    /// The vertex each node sits on.
    pub vertex: Vec<u32>,
    /// Vertex `v` interpolates `node[offsets[v] .. offsets[v + 1]]` with `weight` (summing
    /// to 1).
    pub offsets: Vec<u32>,
    pub node: Vec<u32>,
    pub weight: Vec<f32>,
}

impl Nodes {
    /// The value at vertex `v` interpolated from the per-node `values` (mirrors WGSL
    /// `surface_interpolate_main`).
    pub fn interpolate(&self, v: usize, values: &[f32]) -> f32 {
        let range = self.offsets[v] as usize..self.offsets[v + 1] as usize;
        self.node[range.clone()]
            .iter()
            .zip(&self.weight[range])
            .map(|(&n, &w)| w * values[n as usize])
            .sum()
    }

    /// [`Nodes::interpolate`] at every vertex.
    pub fn interpolate_all(&self, values: &[f32]) -> Vec<f32> {
        (0..self.offsets.len().saturating_sub(1))
            .into_par_iter()
            .map(|v| self.interpolate(v, values))
            .collect()
    }

    /// Chooses nodes [`NODE_SPACING`] `stationarity` apart among the vertices' shading
    /// `points`; `None` when they would be more than [`MAX_NODE_SHARE`] of the vertices
    /// (the mesh is about as coarse as the contrast: every vertex gathers).
    fn choose(points: &[SurfacePoint], stationarity: f32) -> Result<Option<Nodes>> {
        let spacing = NODE_SPACING * stationarity;
        // Cells as large as the interpolation radius: the 27 around a point hold every node
        // within it.
        let radius = 1.5 * spacing;
        let mut grid: FxHashMap<IVec3, Vec<u32>> = FxHashMap::default();
        let mut vertex: Vec<u32> = Vec::new();
        let covers = |n: u32, vertex: &[u32], p: &SurfacePoint| {
            let q = &points[vertex[n as usize] as usize];
            q.position.distance(p.position) < spacing && q.normal.dot(p.normal) >= NORMAL_AGREEMENT
        };
        // The node that covered the previous vertex is tried first: neighbouring vertices are
        // near in most files, so most lookups end there instead of in 27 cells. (Only whether
        // some node covers the vertex matters, not which.)
        let mut last: Option<u32> = None;
        for (v, p) in points.iter().enumerate() {
            if let Some(n) = last
                && covers(n, &vertex, p)
            {
                continue;
            }
            let cell = cell_of(p.position, radius);
            last = block(cell)
                .filter_map(|c| grid.get(&c))
                .flatten()
                .copied()
                .find(|&n| covers(n, &vertex, p));
            if last.is_none() {
                grid.entry(cell).or_default().push(vertex.len() as u32);
                vertex.push(v as u32);
            }
        }
        if vertex.len() as f64 > MAX_NODE_SHARE * points.len() as f64 {
            return Ok(None);
        }
        // Each vertex: the nodes within 1.5 spacings whose normals agree, Gaussian weights
        // of deviation half a spacing. The list is never empty: a vertex is a node, or the
        // selection skipped it for a node within a spacing whose normal agrees.
        let inv_two_s2 = 1.0 / (2.0 * (0.5 * spacing).powi(2));
        let (grid, nodes) = (&grid, &vertex);
        // The nodes of the 27 cells around `cell`, ascending.
        let block_nodes = |cell: IVec3, out: &mut Vec<u32>| {
            out.clear();
            out.extend(block(cell).filter_map(|c| grid.get(&c)).flatten());
            out.sort_unstable();
        };
        // Appends vertex `p`'s (node, weight) entries, ascending by node, from `candidates`
        // (the nodes around its cell).
        let near = |p: &SurfacePoint, candidates: &[u32], found: &mut Vec<(u32, f32)>| {
            let start = found.len();
            found.extend(candidates.iter().filter_map(|&n| {
                let q = &points[nodes[n as usize] as usize];
                let d2 = q.position.distance_squared(p.position);
                (d2 <= radius * radius && q.normal.dot(p.normal) >= NORMAL_AGREEMENT)
                    .then(|| (n, (-d2 * inv_two_s2).exp()))
            }));
            let list = &mut found[start..];
            let total: f32 = list.iter().map(|e| e.1).sum();
            list.iter_mut().for_each(|e| e.1 /= total);
        };
        // In chunks of vertices, each one flat list and its lengths (not a list per vertex:
        // a million small allocations on a scan). Neighbouring vertices share a cell in most
        // files: its nodes are gathered once for the run of vertices in it.
        const CHUNK: usize = 4096;
        let chunks: Vec<ChunkEntries> = points
            .par_chunks(CHUNK)
            .map(|chunk| {
                let mut found = Vec::with_capacity(8 * chunk.len());
                let (mut cell, mut candidates) = (None, Vec::new());
                let ends = chunk
                    .iter()
                    .map(|p| {
                        let here = cell_of(p.position, radius);
                        if cell != Some(here) {
                            block_nodes(here, &mut candidates);
                            cell = Some(here);
                        }
                        near(p, &candidates, &mut found);
                        found.len() as u32
                    })
                    .collect();
                (found, ends)
            })
            .collect();
        let total: usize = chunks.iter().map(|(found, _)| found.len()).sum();
        let mut offsets = crate::budget::try_vec("the node interpolation", points.len() + 1, 0)?;
        let mut node = Vec::with_capacity(total);
        let mut weight = Vec::with_capacity(total);
        let mut v = 0;
        // Each chunk is freed once copied: the lists are not held twice.
        for (found, ends) in chunks {
            let base = node.len() as u32;
            node.extend(found.iter().map(|e| e.0));
            weight.extend(found.iter().map(|e| e.1));
            for end in ends {
                offsets[v + 1] = base + end;
                v += 1;
            }
        }
        Ok(Some(Nodes {
            vertex,
            offsets,
            node,
            weight,
        }))
    }
}

/// A chunk of vertices' (node, weight) entries, one after the other, and where each vertex's
/// ends.
type ChunkEntries = (Vec<(u32, f32)>, Vec<u32>);

fn cell_of(p: Vec3, size: f32) -> IVec3 {
    (p / size).floor().as_ivec3()
}

/// The 27 cells around `cell`.
fn block(cell: IVec3) -> impl Iterator<Item = IVec3> {
    (-1..=1).flat_map(move |z| {
        (-1..=1).flat_map(move |y| (-1..=1).map(move |x| cell + IVec3::new(x, y, z)))
    })
}

/// A candidate sample: triangle, barycentric weights, position, area share.
struct Candidate {
    triangle: u32,
    weights: Vec3,
    position: Vec3,
    area: f32,
}

/// Uniform random points on the triangles, about `CANDIDATE_DENSITY` per `spacing^2`, each
/// carrying an equal share of its triangle's area (triangles smaller than a share: see
/// `plan`).
fn candidates(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    spacing: f32,
    stationarity: f32,
) -> Result<Vec<Candidate>> {
    let per_area = CANDIDATE_DENSITY / (spacing * spacing);
    // Per triangle (count, area share): about `per_area` candidates per unit area. The
    // triangles smaller than one candidate's area share candidates in file order: their
    // expected counts accumulate, and a triangle gets one each time the sum passes a whole
    // number, standing for `1 / per_area`. The count follows the area, not the number of
    // triangles, and nearby triangles (near in order in most files) share them evenly.
    let mut small = 0.0f64;
    let plan: Vec<(u32, f32)> = triangles
        .iter()
        .map(|tri| {
            let [a, b, c] = tri.map(|v| positions[v as usize]);
            let area = 0.5 * (b - a).cross(c - a).length();
            let expected = area * per_area;
            if expected >= 1.0 {
                let count = expected.round();
                (count as u32, area / count)
            } else {
                let before = (small + 0.5).floor();
                small += f64::from(expected);
                (((small + 0.5).floor() - before) as u32, 1.0 / per_area)
            }
        })
        .collect();
    // Counted first: the candidates (and the selection's order and grid) are checked
    // against the memory budget before any is made.
    let total: f64 = plan.iter().map(|&(count, _)| f64::from(count)).sum();
    let relative = f64::from(spacing / stationarity);
    let remedies = |count: f64| {
        window_remedies(
            relative,
            relative * (count / MAX_NEIGHBOURS as f64).sqrt().max(1.0) * 1.1,
        )
    };
    if total > MAX_NEIGHBOURS as f64 {
        return Err(Error::too_large(
            format!(
                "surface window: {total:.0} candidate samples at spacing {relative:.3} L, over \
                 the limit of {MAX_NEIGHBOURS}"
            ),
            remedies(total),
        ));
    }
    let bytes = total * (size_of::<Candidate>() + 16) as f64;
    crate::budget::check(
        "the surface window's candidate samples",
        bytes as u64,
        || remedies(bytes / crate::budget::memory_budget() as f64 * MAX_NEIGHBOURS as f64),
    )?;
    let mut out = Vec::with_capacity(total as usize);
    for (t, tri) in triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|v| positions[v as usize]);
        let (count, share) = plan[t];
        let key = stream(SELECTION_KEY, t as u32);
        for j in 0..count {
            let r = unit_float(stream(key, 2 * j)).sqrt();
            let u = unit_float(stream(key, 2 * j + 1));
            let weights = Vec3::new(1.0 - r, r * (1.0 - u), r * u);
            out.push(Candidate {
                triangle: t as u32,
                weights,
                position: a * weights.x + b * weights.y + c * weights.z,
                area: share,
            });
        }
    }
    Ok(out)
}

/// The ways out of a surface window that is too large: a coarser spacing (from `relative` to
/// `fits`, units of `L`) or the tangent window.
fn window_remedies(relative: f64, fits: f64) -> Vec<Remedy> {
    vec![
        Remedy::new(
            Setting::WindowSpacing,
            Change::Raise {
                from: relative,
                to: fits,
                unit: " L",
            },
        ),
        Remedy::new(Setting::Window, Change::Set("tangent")),
    ]
}

/// Where a [`SurfaceWindow`] gathers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Gather {
    /// At [`Nodes`] when they are at most [`MAX_NODE_SHARE`] of the vertices, else at every
    /// vertex.
    #[default]
    Auto,
    /// At every vertex (the reference the nodes are tested against).
    EveryVertex,
}

impl SurfaceWindow {
    /// Builds the window of a mesh given by its shading `points` (one per vertex, unit
    /// normals) and `triangles`, for standard deviation `stationarity` and sample spacing
    /// `spacing` (world units), gathering at nodes when the mesh is much finer than `L`.
    pub fn build(
        points: &[SurfacePoint],
        triangles: &[[u32; 3]],
        stationarity: f32,
        spacing: f32,
    ) -> Result<SurfaceWindow> {
        Self::build_with(points, triangles, stationarity, spacing, Gather::Auto)
    }

    /// [`SurfaceWindow::build`] with the choice of gather points.
    pub fn build_with(
        points: &[SurfacePoint],
        triangles: &[[u32; 3]],
        stationarity: f32,
        spacing: f32,
        gather_at: Gather,
    ) -> Result<SurfaceWindow> {
        if !(stationarity.is_finite() && stationarity > 0.0 && spacing.is_finite() && spacing > 0.0)
        {
            return Err(Error::param(format!(
                "surface window: L = {stationarity} and spacing {spacing} must be positive"
            )));
        }
        if points.len() > u32::MAX as usize {
            return Err(Error::param("surface window: too many vertices"));
        }
        let positions: Vec<Vec3> = points.iter().map(|p| p.position).collect();
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(Error::param(format!(
                "surface window: vertex {i} is not finite"
            )));
        }
        if let Some(t) = triangles
            .iter()
            .position(|t| t.iter().any(|&v| v as usize >= points.len()))
        {
            return Err(Error::param(format!(
                "surface window: triangle {t} names a missing vertex"
            )));
        }
        let candidates = candidates(&positions, triangles, spacing, stationarity)?;

        // Poisson-disk selection in a hashed order: a candidate becomes a sample when no
        // sample lies within `spacing`, so every candidate ends up within `spacing` of one.
        let mut order: Vec<u32> = (0..candidates.len() as u32).collect();
        order.sort_by_key(|&i| (stream(SELECTION_KEY.rotate_left(7), i), i));
        let mut grid: FxHashMap<IVec3, Vec<u32>> = FxHashMap::default();
        let mut chosen: Vec<u32> = Vec::new();
        for &i in &order {
            let p = candidates[i as usize].position;
            let cell = cell_of(p, spacing);
            let taken = block(cell).any(|c| {
                grid.get(&c).is_some_and(|list| {
                    list.iter().any(|&s| {
                        candidates[chosen[s as usize] as usize].position.distance(p) < spacing
                    })
                })
            });
            if !taken {
                grid.entry(cell).or_default().push(chosen.len() as u32);
                chosen.push(i);
            }
        }

        // Each candidate's area goes to its nearest sample (a discrete Voronoi partition),
        // found in parallel, summed in candidate order.
        let nearest: Vec<Option<u32>> = candidates
            .par_iter()
            .map(|candidate| {
                let p = candidate.position;
                block(cell_of(p, spacing))
                    .filter_map(|c| grid.get(&c))
                    .flatten()
                    .map(|&s| {
                        let q = candidates[chosen[s as usize] as usize].position;
                        (q.distance_squared(p), s)
                    })
                    .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
                    .map(|(_, s)| s)
            })
            .collect();
        let mut sample_area = vec![0.0f32; chosen.len()];
        for (candidate, nearest) in candidates.iter().zip(nearest) {
            if let Some(s) = nearest {
                sample_area[s as usize] += candidate.area;
            }
        }
        let chosen: Vec<&Candidate> = chosen.iter().map(|&i| &candidates[i as usize]).collect();
        let samples: Vec<Vec4> = chosen
            .iter()
            .zip(&sample_area)
            .map(|(c, &a)| c.position.extend(a))
            .collect();
        let corners: Vec<[u32; 3]> = chosen
            .iter()
            .map(|c| triangles[c.triangle as usize])
            .collect();
        let barycentric: Vec<Vec3> = chosen.iter().map(|c| c.weights).collect();
        let sample_points: Vec<SurfacePoint> = chosen
            .iter()
            .zip(&corners)
            .map(|(c, corner)| {
                let [a, b, d] = corner.map(|v| &points[v as usize]);
                let w = c.weights;
                SurfacePoint::with_projected_tangent(
                    c.position,
                    (a.normal * w.x + b.normal * w.y + d.normal * w.z).normalize_or(a.normal),
                    a.tangent * w.x + b.tangent * w.y + d.tangent * w.z,
                )
                .with_frequency_scale(
                    a.frequency_scale * w.x + b.frequency_scale * w.y + d.frequency_scale * w.z,
                )
            })
            .collect();

        // The gather points: the vertices, or nodes among them on a finely tessellated mesh.
        let nodes = match gather_at {
            Gather::Auto => Nodes::choose(points, stationarity)?,
            Gather::EveryVertex => None,
        };
        let gather: std::borrow::Cow<[SurfacePoint]> = match &nodes {
            Some(n) => n.vertex.iter().map(|&v| points[v as usize]).collect(),
            None => points.into(),
        };
        // Neighbour lists over a grid of cells as large as the window radius.
        let radius = WINDOW_RADIUS * stationarity;
        let mut coarse: FxHashMap<IVec3, Vec<u32>> = FxHashMap::default();
        for (s, sample) in samples.iter().enumerate() {
            coarse
                .entry(cell_of(sample.truncate(), radius))
                .or_default()
                .push(s as u32);
        }
        let (coarse, all_samples, all_points) = (&coarse, &samples, &sample_points);
        let neighbours_of = |point: &SurfacePoint| {
            let (position, normal) = (point.position, point.normal);
            block(cell_of(position, radius))
                .filter_map(move |c| coarse.get(&c))
                .flatten()
                .copied()
                .filter(move |&s| {
                    let s = s as usize;
                    all_samples[s].truncate().distance_squared(position) <= radius * radius
                        && all_points[s].normal.dot(normal) >= NORMAL_AGREEMENT
                })
        };
        // Estimated from an even subset of the vertices before anything is allocated, then
        // counted exactly, and filled into one allocation.
        let stride = (gather.len() / 512).max(1);
        let subset: Vec<usize> = (0..gather.len()).step_by(stride).collect();
        let sampled: usize = subset
            .par_iter()
            .map(|&v| neighbours_of(&gather[v]).count())
            .sum();
        let estimate = sampled as f64 / subset.len().max(1) as f64 * gather.len() as f64;
        let relative = f64::from(spacing / stationarity);
        let advice = |entries: f64| {
            window_remedies(
                relative,
                relative * (entries / MAX_NEIGHBOURS as f64).sqrt().max(1.0) * 1.1,
            )
        };
        if estimate > 1.2 * MAX_NEIGHBOURS as f64 {
            return Err(Error::too_large(
                format!(
                    "surface window: {} vertices x about {:.0} neighbours is over the limit of \
                     {MAX_NEIGHBOURS} entries",
                    gather.len(),
                    estimate / gather.len().max(1) as f64,
                ),
                advice(estimate),
            ));
        }
        let bytes = (estimate * 4.0) as u64 + gather.len() as u64 * 8;
        crate::budget::check("the surface window's neighbour lists", bytes, || {
            advice(bytes as f64 / crate::budget::memory_budget() as f64 * MAX_NEIGHBOURS as f64)
        })?;
        let counts: Vec<usize> = gather
            .par_iter()
            .map(|p| neighbours_of(p).count())
            .collect();
        let total: usize = counts.iter().sum();
        if total > MAX_NEIGHBOURS {
            return Err(Error::too_large(
                format!(
                    "surface window: {} vertices x {:.0} neighbours on average is over the \
                     limit of {MAX_NEIGHBOURS} entries",
                    gather.len(),
                    total as f64 / gather.len().max(1) as f64,
                ),
                advice(total as f64),
            ));
        }
        let mut offsets = Vec::with_capacity(gather.len() + 1);
        offsets.push(0u32);
        for &c in &counts {
            offsets.push(offsets[offsets.len() - 1] + c as u32);
        }
        let mut neighbours =
            crate::budget::try_vec("the surface window's neighbour lists", total, 0u32)?;
        let mut lists: Vec<&mut [u32]> = Vec::with_capacity(gather.len());
        let mut rest = neighbours.as_mut_slice();
        for &c in &counts {
            let (list, tail) = rest.split_at_mut(c);
            lists.push(list);
            rest = tail;
        }
        lists
            .into_par_iter()
            .zip(gather.par_iter())
            .for_each(|(list, point)| {
                for (slot, s) in list.iter_mut().zip(neighbours_of(point)) {
                    *slot = s;
                }
                list.sort_unstable();
            });
        Ok(SurfaceWindow {
            samples,
            points: sample_points,
            corners,
            barycentric,
            spacing,
            offsets,
            neighbours,
            stationarity,
            nodes,
        })
    }

    /// Whether this window was built for standard deviation `stationarity` and spacing
    /// `spacing` (world units).
    pub fn built_for(&self, stationarity: f32, spacing: f32) -> bool {
        self.stationarity == stationarity && self.spacing == spacing
    }

    /// Number of vertices the window was built for.
    pub fn vertex_count(&self) -> usize {
        match &self.nodes {
            Some(nodes) => nodes.offsets.len() - 1,
            None => self.gather_count(),
        }
    }

    /// Number of gather points (the nodes, or the vertices).
    pub fn gather_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// The vertex that gather point `g` sits on.
    pub fn gather_vertex(&self, g: usize) -> usize {
        match &self.nodes {
            Some(nodes) => nodes.vertex[g] as usize,
            None => g,
        }
    }

    /// Mean neighbour count per gather point.
    pub fn mean_neighbours(&self) -> f64 {
        self.neighbours.len() as f64 / self.gather_count().max(1) as f64
    }

    /// Per-vertex values from per-gather-point `values` (the same values without nodes).
    pub fn to_vertices(&self, values: Vec<f32>) -> Vec<f32> {
        match &self.nodes {
            Some(nodes) => nodes.interpolate_all(&values),
            None => values,
        }
    }

    /// Vertex `v`'s value from per-gather-point `values`: [`SurfaceWindow::to_vertices`] at
    /// one vertex.
    pub fn vertex_value(&self, v: usize, values: &[f32]) -> f32 {
        match &self.nodes {
            Some(nodes) => nodes.interpolate(v, values),
            None => values[v],
        }
    }

    /// The weighted sum of the per-sample `values` over gather point `vertex`'s window
    /// (`position` is its position) and the sum of the weights
    /// `a_k exp(-|p - s_k|^2 / (2 L^2))`. Mirrors WGSL `surface_window_sums`.
    pub fn sums(&self, vertex: usize, position: Vec3, values: &[f32]) -> (f32, f32) {
        let inv_two_l2 = 1.0 / (2.0 * self.stationarity * self.stationarity);
        let (mut sum, mut weights) = (0.0f32, 0.0f32);
        for &s in &self.neighbours[self.offsets[vertex] as usize..self.offsets[vertex + 1] as usize]
        {
            let w = window_weight(self.samples[s as usize], position, inv_two_l2);
            sum += w * values[s as usize];
            weights += w;
        }
        (sum, weights)
    }

    /// [`SurfaceWindow::sums`] at gather point `g` with the weights of
    /// [`SurfaceWindow::window_weights`]: the same sums, to the bit.
    pub fn sums_with_weights(&self, g: usize, weights: &[f32], values: &[f32]) -> (f32, f32) {
        let range = self.offsets[g] as usize..self.offsets[g + 1] as usize;
        let (mut sum, mut total) = (0.0f32, 0.0f32);
        for (&s, &w) in self.neighbours[range.clone()].iter().zip(&weights[range]) {
            sum += w * values[s as usize];
            total += w;
        }
        (sum, total)
    }

    /// The weights of [`SurfaceWindow::sums`] at every gather point (`points` are the
    /// vertices' shading points), one per entry of `neighbours`: what repeated sums over the
    /// same windows share.
    pub fn window_weights(&self, points: &[SurfacePoint]) -> Vec<f32> {
        let inv_two_l2 = 1.0 / (2.0 * self.stationarity * self.stationarity);
        let mut weights = vec![0.0f32; self.neighbours.len()];
        let mut rest = weights.as_mut_slice();
        let mut lists = Vec::with_capacity(self.gather_count());
        for g in 0..self.gather_count() {
            let len = (self.offsets[g + 1] - self.offsets[g]) as usize;
            let (list, tail) = rest.split_at_mut(len);
            lists.push((g, list));
            rest = tail;
        }
        lists.into_par_iter().for_each(|(g, list)| {
            let position = points[self.gather_vertex(g)].position;
            let neighbours = &self.neighbours[self.offsets[g] as usize..];
            for (w, &s) in list.iter_mut().zip(neighbours) {
                *w = window_weight(self.samples[s as usize], position, inv_two_l2);
            }
        });
        weights
    }

    /// The Gaussian-weighted mean of the per-sample `values` over gather point `vertex`'s
    /// window; 0 for an empty window. Mirrors WGSL `surface_window_mean`.
    pub fn mean(&self, vertex: usize, position: Vec3, values: &[f32]) -> f32 {
        let (sum, weights) = self.sums(vertex, position, values);
        if weights > 0.0 { sum / weights } else { 0.0 }
    }
}

/// Sample `sample`'s (position, area) weight in the window around `position`:
/// `a exp(-|p - s|^2 / (2 L^2))`, `inv_two_l2 = 1 / (2 L^2)`.
#[inline]
fn window_weight(sample: Vec4, position: Vec3, inv_two_l2: f32) -> f32 {
    let d2 = sample.truncate().distance_squared(position);
    sample.w * (-d2 * inv_two_l2).exp()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate;

    fn plane_points(segments: u32) -> (Vec<SurfacePoint>, Vec<[u32; 3]>) {
        let mesh = generate::plane(1.0, segments);
        let points = mesh
            .positions
            .iter()
            .zip(&mesh.normals)
            .map(|(&p, &n)| SurfacePoint::with_projected_tangent(p, n, Vec3::X))
            .collect();
        (points, mesh.triangles)
    }

    #[test]
    fn precomputed_weights_give_the_same_sums() {
        let (points, triangles) = plane_points(48);
        for gather in [Gather::Auto, Gather::EveryVertex] {
            let w = SurfaceWindow::build_with(&points, &triangles, 0.2, 0.05, gather).unwrap();
            let weights = w.window_weights(&points);
            assert_eq!(weights.len(), w.neighbours.len());
            let values: Vec<f32> = (0..w.samples.len()).map(|k| (k % 7) as f32 + 0.5).collect();
            for g in 0..w.gather_count() {
                let position = points[w.gather_vertex(g)].position;
                assert_eq!(
                    w.sums_with_weights(g, &weights, &values),
                    w.sums(g, position, &values)
                );
            }
        }
    }

    #[test]
    fn samples_cover_the_surface_at_the_spacing() {
        let (points, triangles) = plane_points(64);
        let spacing = 0.05;
        let w = SurfaceWindow::build(&points, &triangles, 0.1, spacing).unwrap();
        // Poisson disk: samples at least `spacing` apart, every vertex close to one (every
        // candidate is within `spacing`, and candidates are about spacing / 3 apart), the
        // areas summing to the plane's.
        for (i, a) in w.samples.iter().enumerate() {
            for b in &w.samples[i + 1..] {
                assert!(a.truncate().distance(b.truncate()) >= spacing);
            }
        }
        for p in &points {
            assert!(
                w.samples
                    .iter()
                    .any(|s| s.truncate().distance(p.position) < 1.5 * spacing)
            );
        }
        // Its triangles are smaller than a candidate's share (0.39 of one): the areas sum to
        // the plane's within one share.
        let area: f32 = w.samples.iter().map(|s| s.w).sum();
        let share = spacing * spacing / 8.0;
        assert!(
            (area - 1.0).abs() < share,
            "areas sum to the plane's: {area}"
        );
    }

    #[test]
    fn mean_of_a_constant_is_the_constant_and_sheets_stay_apart() {
        // Two parallel sheets 0.01 apart with opposite normals: no vertex sees the other.
        let (mut points, mut triangles) = plane_points(32);
        let n = points.len() as u32;
        let below: Vec<SurfacePoint> = points
            .iter()
            .map(|p| {
                SurfacePoint::with_projected_tangent(
                    p.position - Vec3::Y * 0.01,
                    -p.normal,
                    Vec3::X,
                )
            })
            .collect();
        triangles.extend(triangles.clone().iter().map(|t| t.map(|i| i + n)));
        points.extend(below);
        let w = SurfaceWindow::build(&points, &triangles, 0.2, 0.05).unwrap();
        let values: Vec<f32> = w
            .corners
            .iter()
            .map(|c| if c[0] < n { 2.0 } else { 5.0 })
            .collect();
        assert!(w.nodes.is_some(), "the plane is finer than L: nodes gather");
        for g in 0..w.gather_count() {
            let v = w.gather_vertex(g);
            let expected = if (v as u32) < n { 2.0 } else { 5.0 };
            assert!((w.mean(g, points[v].position, &values) - expected).abs() < 1e-5);
        }
        // Interpolated to the vertices, each sheet keeps its own value.
        let vertices = w.to_vertices((0..w.gather_count()).map(|g| values_at(&w, g)).collect());
        for (v, value) in vertices.iter().enumerate() {
            let expected = if (v as u32) < n { 2.0 } else { 5.0 };
            assert!((value - expected).abs() < 1e-5, "vertex {v}: {value}");
        }
    }

    /// 2 on the upper sheet's gather points, 5 on the lower's.
    fn values_at(w: &SurfaceWindow, g: usize) -> f32 {
        if w.gather_vertex(g) < w.vertex_count() / 2 {
            2.0
        } else {
            5.0
        }
    }

    #[test]
    fn bad_spacing_is_an_error() {
        let (points, triangles) = plane_points(4);
        assert!(SurfaceWindow::build(&points, &triangles, 0.1, 0.0).is_err());
        assert!(SurfaceWindow::build(&points, &triangles, f32::NAN, 0.1).is_err());
    }
}
