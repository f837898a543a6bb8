//! The surface window: one set of window samples on the mesh, shared by every vertex.
//!
//! The tangent-plane window (`Window::Tangent`) gives each vertex its own M samples, so a
//! frame evaluates the noise `vertices x M` times although neighbouring vertices' windows
//! overlap almost entirely. Here the samples are a Poisson-disk set of points on the
//! triangles (spacing `h`, a fraction of `L`, independent of the tessellation), each standing
//! for the surface area nearest to it. The estimator's quantity (`n^2` or `0.5 |n_c|^2`) is
//! averaged over a 4-point stencil around each sample ([`STENCIL`]: about the evaluation
//! density of a spacing `h / 2` for the neighbour lists of a spacing `h`), and each vertex
//! gathers the Gaussian-weighted mean over the samples within `3 L` whose normal is within
//! 60 degrees of its own (the other side of a thin sheet, or beyond a sharp crease, is
//! another window):
//!
//! `V(p) = sum_k a_k G_L(|p - s_k|) e_k / sum_k a_k G_L(|p - s_k|)`.
//!
//! The samples and neighbour lists depend only on the mesh and `L`, so they are built once;
//! the noise parameters can change every frame at the cost of four evaluations per sample.
//! Refinement passes need no ray casting: a sample's contrast is the interpolation of its
//! triangle's vertex contrasts (what the fragment stage sees there), so a pass is
//! `C^2(p) <- C^2(p) G_L*(e / C^2)(p)`, the same gather with `e_k / C^2(s_k)`.
//!
//! On a mesh tessellated much finer than `L` (a scan) the gather runs at [`Nodes`], a
//! Poisson-disk subset of the vertices [`NODE_SPACING`] `L` apart, and each vertex
//! interpolates the nodes near it: the contrast is band-limited at `L`, so its cost follows
//! the area in units of `L`, not the vertex count (test
//! `node_gathered_contrast_equals_the_per_vertex_gather` bounds the difference).
//!
//! This module is the CPU twin of `shaders/surface.wgsl`: [`SurfaceWindow::energies`] and
//! the passes of [`SurfaceWindow::contrast`] (same neighbour order, same weights), hosted on
//! the GPU by `gpu/contrast/surface.rs`. The window itself (samples, nodes, neighbour lists,
//! the gather [`SurfaceWindow::mean`]) is built in `contrast/window.rs`, the CPU twin of
//! `shaders/window.wgsl`; its items are re-exported here.

use glam::Vec3;
use rayon::prelude::*;

use super::schedule::{accelerates, log_update, pass_weights};
pub use super::window::{
    Gather, MAX_NEIGHBOURS, MAX_NODE_SHARE, NODE_SPACING, NORMAL_AGREEMENT, Nodes, SurfaceWindow,
    WINDOW_RADIUS,
};
use super::{ContrastConfig, Estimator, VertexContrast};
use crate::error::Result;
use crate::noise::{GaborNoise, SurfacePoint};

/// The contrast floor of the refinement passes, relative to the noise's global sigma.
pub const FLOOR: f32 = 1e-3;
/// Offsets of the stencil points around a sample, units of `h`, in the sample's tangent
/// frame `(t, b)`: a rotated 2 x 2 grid (WGSL `SURFACE_STENCIL` in surface.wgsl).
pub const STENCIL: [[f32; 2]; 4] = [
    [0.125, 0.375],
    [0.375, -0.125],
    [-0.125, -0.375],
    [-0.375, 0.125],
];

impl SurfaceWindow {
    /// The estimator's quantity at every sample, averaged over the [`STENCIL`] around it in
    /// the sample's tangent frame (mirrors WGSL `surface_energy_main`).
    pub fn energies(&self, noise: &GaborNoise, estimator: Estimator) -> Vec<f32> {
        // The samples are stored in the hashed order of their selection; evaluated in a
        // spatial order, consecutive points share the evaluator's cells (a cache: the values
        // do not depend on the order).
        let order = spatial_order(&self.points);
        let in_order: Vec<f32> = order
            .par_iter()
            .map_init(
                || noise.evaluator(),
                |evaluator, &k| {
                    let point = &self.points[k as usize];
                    let bitangent = point.bitangent();
                    let mut sum = 0.0f32;
                    for [u, v] in STENCIL {
                        let position =
                            point.position + (point.tangent * u + bitangent * v) * self.spacing;
                        let s = evaluator.eval_surface(&SurfacePoint { position, ..*point });
                        sum += match estimator {
                            Estimator::Squared => s.value * s.value,
                            Estimator::Envelope => s.energy(),
                        };
                    }
                    sum / STENCIL.len() as f32
                },
            )
            .collect();
        let mut energies = vec![0.0f32; self.points.len()];
        for (&k, e) in order.iter().zip(in_order) {
            energies[k as usize] = e;
        }
        energies
    }

    /// The contrast at sample `k` interpolated from its corners' vertex contrasts
    /// (`contrast(v)` at vertex `v`), floored (mirrors WGSL `surface_ratio_main`).
    pub fn sample_contrast(&self, k: usize, contrast: impl Fn(usize) -> f32, floor: f32) -> f32 {
        let [a, b, c] = self.corners[k].map(|v| contrast(v as usize));
        let w = self.barycentric[k];
        (w.x * a + w.y * b + w.z * c).max(floor)
    }

    /// The per-vertex contrast from the sample `energies`: a first pass `sqrt(G_L * e)`, then
    /// `iterations - 1` refinement passes on the Chebyshev schedule if `accelerated`
    /// (`contrast::schedule::accelerates`), plain ones otherwise,
    /// with contrasts floored at `floor`. A refinement pass's update is weighted by the
    /// fraction of a full window its samples cover ([`refinement_exponent`]): where the
    /// surface offers little window (thin or fast-turning features) the estimate is noisy,
    /// and the passes would otherwise amplify it.
    pub fn contrast(
        &self,
        points: &[SurfacePoint],
        energies: &[f32],
        iterations: u32,
        floor: f32,
        accelerated: bool,
    ) -> VertexContrast {
        // Every pass sums over the same windows with the same Gaussian weights: they are
        // computed once (the arithmetic of `sums`, so the sums are the same to the bit).
        let weights = self.window_weights(points);
        let weighted_sums = |g: usize, values: &[f32]| self.sums_with_weights(g, &weights, values);
        // The first pass: `C(g) = sqrt(G_L * e)` at every gather point; vertices interpolate
        // the nodes.
        let first_nodes: Vec<f32> = (0..self.gather_count())
            .into_par_iter()
            .map(|g| {
                let (sum, total) = weighted_sums(g, energies);
                let mean = if total > 0.0 { sum / total } else { 0.0 };
                mean.max(0.0).sqrt()
            })
            .collect();
        let first_pass = self.to_vertices(first_nodes.clone());
        let mut at_nodes = first_nodes;
        let mut steps = vec![0.0f32; self.gather_count()];
        for pass in 0..iterations.saturating_sub(1) {
            // A sample's contrast is what the fragment stage sees there: its triangle's
            // vertex contrasts, interpolated. Only the samples' corners are interpolated from
            // the nodes between passes; every vertex only at the end.
            let ratios: Vec<f32> = energies
                .par_iter()
                .enumerate()
                .map(|(k, &e)| {
                    let c = self.sample_contrast(k, |v| self.vertex_value(v, &at_nodes), floor);
                    e / (c * c)
                })
                .collect();
            let weights = pass_weights(pass, accelerated);
            (at_nodes.par_iter_mut(), steps.par_iter_mut())
                .into_par_iter()
                .enumerate()
                .for_each(|(g, (c, step))| {
                    let (sum, total) = weighted_sums(g, &ratios);
                    let mean = if total > 0.0 { sum / total } else { 0.0 };
                    let update = log_update(mean, refinement_exponent(total, self.stationarity));
                    *step = weights.step(*step, update);
                    *c = c.max(floor) * step.exp();
                });
        }
        let contrast = if iterations > 1 {
            self.to_vertices(at_nodes)
        } else {
            first_pass.clone()
        };
        VertexContrast {
            contrast,
            first_pass,
        }
    }
}

/// The indices of `points` along a Morton curve over their bounding box (1024 cells an
/// axis), ties in index order.
fn spatial_order(points: &[SurfacePoint]) -> Vec<u32> {
    let (lo, hi) = points.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(p.position), hi.max(p.position)),
    );
    let scale = 1023.0 / (hi - lo).max_element().max(f32::MIN_POSITIVE);
    // Spreads the 10 low bits of `x` three bits apart.
    let spread = |x: u32| {
        let mut x = x & 0x3ff;
        x = (x | (x << 16)) & 0x0300_00ff;
        x = (x | (x << 8)) & 0x0300_f00f;
        x = (x | (x << 4)) & 0x030c_30c3;
        (x | (x << 2)) & 0x0924_9249
    };
    let key = |p: &SurfacePoint| {
        let q = ((p.position - lo) * scale).as_uvec3();
        spread(q.x) | (spread(q.y) << 1) | (spread(q.z) << 2)
    };
    let mut order: Vec<u32> = (0..points.len() as u32).collect();
    order.sort_by_cached_key(|&k| (key(&points[k as usize]), k));
    order
}

/// The exponent of a refinement pass's ratio at a vertex whose window weights sum to
/// `weights`: `0.5 min(1, weights / (2 pi L^2))`, the full square root where the samples
/// cover a whole flat window (area-weighted Gaussian of integral `2 pi L^2`). Mirrors WGSL
/// `surface_refinement_exponent`.
pub fn refinement_exponent(weights: f32, stationarity: f32) -> f32 {
    let full = 2.0 * std::f32::consts::PI * stationarity * stationarity;
    0.5 * (weights / full).clamp(0.0, 1.0)
}

/// The per-vertex contrast with the surface window of `config` (see the module docs), and
/// the window, for reuse (the GPU path uploads it rather than building it again).
pub fn surface_vertex_contrast(
    noise: &GaborNoise,
    points: &[SurfacePoint],
    triangles: &[[u32; 3]],
    config: &ContrastConfig,
    spacing: f32,
) -> Result<(VertexContrast, SurfaceWindow)> {
    let window = SurfaceWindow::build(
        points,
        triangles,
        config.stationarity,
        spacing * config.stationarity,
    )?;
    log::info!(
        "surface window: {} samples {:.4} apart, gathered at {} {} ({:.0} neighbours each, \
         {:.1} MB of lists){}",
        window.samples.len(),
        window.spacing,
        window.gather_count(),
        if window.nodes.is_some() {
            "nodes"
        } else {
            "vertices"
        },
        window.mean_neighbours(),
        window.neighbours.len() as f64 * 4e-6,
        match &window.nodes {
            Some(nodes) => format!(
                ", interpolated to {} vertices ({:.1} nodes each)",
                window.vertex_count(),
                nodes.node.len() as f64 / window.vertex_count().max(1) as f64
            ),
            None => String::new(),
        }
    );
    let energies = window.energies(noise, config.estimator);
    let floor = FLOOR * noise.variance_3d().sqrt();
    let accelerated = accelerates(true, config.stationarity, noise.table().mean_frequency());
    let contrast = window.contrast(points, &energies, config.iterations, floor, accelerated);
    Ok((contrast, window))
}
