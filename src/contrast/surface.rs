//! The surface window: one set of window samples on the mesh, shared by every vertex.
//!
//! The tangent-plane window (`Window::Tangent`) gives each vertex its own M samples, so a
//! frame evaluates the noise `vertices x M` times although neighbouring vertices' windows
//! overlap almost entirely. Here the samples are a Poisson-disk subset of the vertices
//! (spacing `h`, a fraction of `L`), each standing for the surface area nearest to it. The
//! estimator's quantity (`n^2` or `0.5 |n_c|^2`) is evaluated once per sample, and each vertex
//! gathers the Gaussian-weighted mean over the samples within `3 L` whose normal is within
//! 60 degrees of its own (the other side of a thin sheet, or beyond a sharp crease, is another
//! window):
//!
//! `V(p) = sum_k a_k G_L(|p - s_k|) e_k / sum_k a_k G_L(|p - s_k|)`.
//!
//! The neighbour lists depend only on the mesh and `L`, so they are built once; the noise
//! parameters can change every frame at the cost of one evaluation per sample. Refinement
//! passes need no ray casting: every sample is a vertex, whose current contrast is known,
//! so a pass is `C^2(p) <- C^2(p) G_L*(e / C^2)(p)`, the same gather with `e_k / C^2(s_k)`.
//!
//! `shaders/window.wgsl` is the GPU twin of [`SurfaceWindow::mean`] (same neighbour order,
//! same weights).

use std::collections::HashMap;

use glam::{IVec3, Vec3, Vec4};
use rayon::prelude::*;

use super::{ContrastConfig, Estimator, VertexContrast};
use crate::error::{Error, Result};
use crate::hash::stream;
use crate::noise::{GaborNoise, SurfacePoint};

/// Window radius in units of `L`: the Gaussian's weight there is `exp(-4.5)`, and 1.1 % of
/// its mass lies beyond.
pub const WINDOW_RADIUS: f32 = 3.0;
/// Samples whose unit normal has a dot product below this with the vertex's are left out of
/// its window (60 degrees).
pub const NORMAL_AGREEMENT: f32 = 0.5;
/// The most neighbour entries a window may hold (4 bytes each).
pub const MAX_NEIGHBOURS: usize = 1 << 28;
/// The contrast floor of the refinement passes, relative to the noise's global sigma.
pub const FLOOR: f32 = 1e-3;
/// Key of the hash stream that orders the vertices for the Poisson-disk selection.
const SELECTION_KEY: u32 = 0x5eed_d15c;

/// Window samples shared by all vertices of one mesh, and each vertex's neighbour list.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceWindow {
    /// The vertex each sample sits on.
    pub sample_vertices: Vec<u32>,
    /// Per sample: position (xyz) and the surface area it stands for (w).
    pub samples: Vec<Vec4>,
    /// Vertex `v`'s neighbours are `neighbours[offsets[v] .. offsets[v + 1]]`.
    pub offsets: Vec<u32>,
    /// Sample indices, ascending within each vertex's list.
    pub neighbours: Vec<u32>,
    /// The window's standard deviation `L`.
    pub stationarity: f32,
}

fn cell_of(p: Vec3, size: f32) -> IVec3 {
    (p / size).floor().as_ivec3()
}

/// The 27 cells around `cell`.
fn block(cell: IVec3) -> impl Iterator<Item = IVec3> {
    (-1..=1).flat_map(move |z| {
        (-1..=1).flat_map(move |y| (-1..=1).map(move |x| cell + IVec3::new(x, y, z)))
    })
}

/// Area per vertex: a third of every adjacent triangle's.
fn vertex_areas(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<f32> {
    let mut areas = vec![0.0f32; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let third = (b - a).cross(c - a).length() / 6.0;
        for &i in t {
            areas[i as usize] += third;
        }
    }
    areas
}

impl SurfaceWindow {
    /// Builds the window of a mesh given by its shading `points` (one per vertex, unit
    /// normals) and `triangles`, for standard deviation `stationarity` and sample spacing
    /// `spacing` (world units).
    pub fn build(
        points: &[SurfacePoint],
        triangles: &[[u32; 3]],
        stationarity: f32,
        spacing: f32,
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

        // Poisson-disk selection in a hashed order: a vertex becomes a sample when no sample
        // lies within `spacing`, so every vertex ends up within `spacing` of one.
        let mut order: Vec<u32> = (0..positions.len() as u32).collect();
        order.sort_by_key(|&i| (stream(SELECTION_KEY, i), i));
        let mut grid: HashMap<IVec3, Vec<u32>> = HashMap::new();
        let mut sample_vertices = Vec::new();
        for &v in &order {
            let p = positions[v as usize];
            let cell = cell_of(p, spacing);
            let taken = block(cell).any(|c| {
                grid.get(&c).is_some_and(|list| {
                    list.iter().any(|&s| {
                        positions[sample_vertices[s as usize] as usize].distance(p) < spacing
                    })
                })
            });
            if !taken {
                grid.entry(cell)
                    .or_default()
                    .push(sample_vertices.len() as u32);
                sample_vertices.push(v);
            }
        }

        // Each vertex's area goes to its nearest sample (a discrete Voronoi partition).
        let areas = vertex_areas(&positions, triangles);
        let mut sample_area = vec![0.0f32; sample_vertices.len()];
        for (v, p) in positions.iter().enumerate() {
            let nearest = block(cell_of(*p, spacing))
                .filter_map(|c| grid.get(&c))
                .flatten()
                .map(|&s| {
                    (
                        positions[sample_vertices[s as usize] as usize].distance_squared(*p),
                        s,
                    )
                })
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            if let Some((_, s)) = nearest {
                sample_area[s as usize] += areas[v];
            }
        }
        let samples: Vec<Vec4> = sample_vertices
            .iter()
            .zip(&sample_area)
            .map(|(&v, &a)| positions[v as usize].extend(a))
            .collect();

        // Neighbour lists over a grid of cells as large as the window radius.
        let radius = WINDOW_RADIUS * stationarity;
        let mut coarse: HashMap<IVec3, Vec<u32>> = HashMap::new();
        for (s, sample) in samples.iter().enumerate() {
            coarse
                .entry(cell_of(sample.truncate(), radius))
                .or_default()
                .push(s as u32);
        }
        let lists: Vec<Vec<u32>> = points
            .par_iter()
            .map(|point| {
                let mut list: Vec<u32> = block(cell_of(point.position, radius))
                    .filter_map(|c| coarse.get(&c))
                    .flatten()
                    .copied()
                    .filter(|&s| {
                        let s = s as usize;
                        samples[s].truncate().distance_squared(point.position) <= radius * radius
                            && points[sample_vertices[s] as usize].normal.dot(point.normal)
                                >= NORMAL_AGREEMENT
                    })
                    .collect();
                list.sort_unstable();
                list
            })
            .collect();
        let total: usize = lists.iter().map(Vec::len).sum();
        if total > MAX_NEIGHBOURS {
            return Err(Error::param(format!(
                "surface window: {} vertices x {:.0} neighbours on average is over the limit of \
                 {MAX_NEIGHBOURS} entries (raise the window spacing, or use the tangent window)",
                points.len(),
                total as f64 / points.len().max(1) as f64
            )));
        }
        let mut offsets = Vec::with_capacity(points.len() + 1);
        let mut neighbours = Vec::with_capacity(total);
        offsets.push(0u32);
        for list in lists {
            neighbours.extend_from_slice(&list);
            offsets.push(neighbours.len() as u32);
        }
        Ok(SurfaceWindow {
            sample_vertices,
            samples,
            offsets,
            neighbours,
            stationarity,
        })
    }

    /// Number of vertices the window was built for.
    pub fn vertex_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Mean neighbour count per vertex.
    pub fn mean_neighbours(&self) -> f64 {
        self.neighbours.len() as f64 / self.vertex_count().max(1) as f64
    }

    /// The Gaussian-weighted mean of the per-sample `values` over vertex `vertex`'s window
    /// (`position` is the vertex's position); 0 for an empty window. Mirrors WGSL
    /// `surface_window_mean`.
    pub fn mean(&self, vertex: usize, position: Vec3, values: &[f32]) -> f32 {
        let inv_two_l2 = 1.0 / (2.0 * self.stationarity * self.stationarity);
        let (mut sum, mut weights) = (0.0f32, 0.0f32);
        for &s in &self.neighbours[self.offsets[vertex] as usize..self.offsets[vertex + 1] as usize]
        {
            let sample = self.samples[s as usize];
            let d2 = sample.truncate().distance_squared(position);
            let w = sample.w * (-d2 * inv_two_l2).exp();
            sum += w * values[s as usize];
            weights += w;
        }
        if weights > 0.0 { sum / weights } else { 0.0 }
    }

    /// The estimator's quantity at every sample (`points`: the mesh's shading points).
    pub fn energies(
        &self,
        noise: &GaborNoise,
        points: &[SurfacePoint],
        estimator: Estimator,
    ) -> Vec<f32> {
        self.sample_vertices
            .par_iter()
            .map_init(
                || noise.evaluator(),
                |evaluator, &v| {
                    let s = evaluator.eval_surface(&points[v as usize]);
                    match estimator {
                        Estimator::Squared => s.value * s.value,
                        Estimator::Envelope => s.energy(),
                    }
                },
            )
            .collect()
    }

    /// The per-vertex contrast from the sample `energies`: a first pass `sqrt(G_L * e)`, then
    /// `iterations - 1` refinement passes, with contrasts floored at `floor`.
    pub fn contrast(
        &self,
        points: &[SurfacePoint],
        energies: &[f32],
        iterations: u32,
        floor: f32,
    ) -> VertexContrast {
        // `C(v) = scale(v) sqrt(G_L * values)`, with `scale` the previous contrast, floored.
        let gather = |values: &[f32], previous: Option<&[f32]>| -> Vec<f32> {
            (0..self.vertex_count())
                .into_par_iter()
                .map(|v| {
                    let scale = previous.map_or(1.0, |c| c[v].max(floor));
                    scale * self.mean(v, points[v].position, values).max(0.0).sqrt()
                })
                .collect()
        };
        let first_pass = gather(energies, None);
        let mut contrast = first_pass.clone();
        for _ in 1..iterations {
            let ratios: Vec<f32> = self
                .sample_vertices
                .iter()
                .zip(energies)
                .map(|(&v, &e)| {
                    let c = contrast[v as usize].max(floor);
                    e / (c * c)
                })
                .collect();
            contrast = gather(&ratios, Some(&contrast));
        }
        VertexContrast {
            contrast,
            first_pass,
        }
    }
}

/// The per-vertex contrast with the surface window of `config` (see the module docs).
pub fn surface_vertex_contrast(
    noise: &GaborNoise,
    points: &[SurfacePoint],
    triangles: &[[u32; 3]],
    config: &ContrastConfig,
    spacing: f32,
) -> Result<VertexContrast> {
    let window = SurfaceWindow::build(
        points,
        triangles,
        config.stationarity,
        spacing * config.stationarity,
    )?;
    let energies = window.energies(noise, points, config.estimator);
    let floor = FLOOR * noise.variance_3d().sqrt();
    Ok(window.contrast(points, &energies, config.iterations, floor))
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
    fn samples_cover_the_surface_at_the_spacing() {
        let (points, triangles) = plane_points(64);
        let spacing = 0.05;
        let w = SurfaceWindow::build(&points, &triangles, 0.1, spacing).unwrap();
        // Poisson disk: samples at least `spacing` apart, every vertex within `spacing`.
        for (i, a) in w.samples.iter().enumerate() {
            for b in &w.samples[i + 1..] {
                assert!(a.truncate().distance(b.truncate()) >= spacing);
            }
        }
        for p in &points {
            assert!(
                w.samples
                    .iter()
                    .any(|s| s.truncate().distance(p.position) < spacing)
            );
        }
        let area: f32 = w.samples.iter().map(|s| s.w).sum();
        assert!(
            (area - 1.0).abs() < 1e-4,
            "areas sum to the plane's: {area}"
        );
    }

    #[test]
    fn mean_of_a_constant_is_the_constant_and_sheets_stay_apart() {
        // Two parallel sheets 0.01 apart with opposite normals: no vertex sees the other.
        let (mut points, mut triangles) = plane_points(16);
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
            .sample_vertices
            .iter()
            .map(|&v| if v < n { 2.0 } else { 5.0 })
            .collect();
        for (v, p) in points.iter().enumerate() {
            let expected = if (v as u32) < n { 2.0 } else { 5.0 };
            assert!((w.mean(v, p.position, &values) - expected).abs() < 1e-5);
        }
    }

    #[test]
    fn bad_spacing_is_an_error() {
        let (points, triangles) = plane_points(4);
        assert!(SurfaceWindow::build(&points, &triangles, 0.1, 0.0).is_err());
        assert!(SurfaceWindow::build(&points, &triangles, f32::NAN, 0.1).is_err());
    }
}
