//! The tangent window: `M` samples in each vertex's tangent plane (the paper's per-vertex
//! estimate), the single pass and the refinement passes that divide each sample's energy by
//! the contrast where it landed on the surface. The CPU twin of `gpu/contrast/tangent.rs`
//! (`shaders/tangent.wgsl`).

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use super::schedule::{accelerates, log_update, pass_weights};
use super::{ContrastConfig, Estimator, window_pattern};
use crate::error::Result;
use crate::noise::{Evaluator, GaborNoise, SurfacePoint};
use crate::progress::{NoProgress, Progress};

/// The window sample positions around `point`: `p + L (u t + v b)` for each pattern entry.
pub fn window_samples<'p>(
    point: &'p SurfacePoint,
    pattern: &'p [Vec2],
    stationarity: f32,
) -> impl Iterator<Item = Vec3> + 'p {
    let bitangent = point.bitangent();
    pattern
        .iter()
        .map(move |uv| point.position + (point.tangent * uv.x + bitangent * uv.y) * stationarity)
}

/// The estimator's quantity (`n^2` or `0.5 |n_c|^2`) at each window sample, into `out`
/// (one entry per pattern entry). Returns their mean, the windowed variance.
fn window_energies(
    evaluator: &mut Evaluator<'_>,
    point: &SurfacePoint,
    pattern: &[Vec2],
    config: &ContrastConfig,
    out: &mut [f32],
) -> f32 {
    for (e, position) in out
        .iter_mut()
        .zip(window_samples(point, pattern, config.stationarity))
    {
        let sample = evaluator.eval_surface(&SurfacePoint { position, ..*point });
        *e = match config.estimator {
            Estimator::Squared => sample.value * sample.value,
            Estimator::Envelope => sample.energy(),
        };
    }
    out.iter().sum::<f32>() / out.len().max(1) as f32
}

/// Finds the surface point below a tangent-plane window sample, for the refinement passes:
/// the vertices and barycentric weights of the surface near `sample` along `normal`.
pub trait SurfaceProjector: Sync {
    fn project(&self, sample: Vec3, normal: Vec3, max_distance: f32) -> Landing;
}

/// Where a window sample landed on the surface: the vertices and barycentric weights of the
/// surface point, `None` where the projector found no surface within `2 L`.
pub type Landing = Option<([u32; 3], Vec3)>;

/// Where every tangent-window sample of every vertex lands on the surface
/// (`points.len() * M` entries, vertex-major): what the refinement passes interpolate the
/// contrast at, on the CPU ([`vertex_contrast`]) and on the GPU alike.
pub fn landing_points(
    projector: &dyn SurfaceProjector,
    points: &[SurfacePoint],
    config: &ContrastConfig,
    progress: &dyn Progress,
) -> Vec<Landing> {
    let pattern = window_pattern(config.samples);
    progress.begin("projecting window samples", points.len() as u64);
    let landing = points
        .par_iter()
        .flat_map_iter(|p| {
            progress.advance(1);
            window_samples(p, &pattern, config.stationarity)
                .map(|q| projector.project(q, p.normal, 2.0 * config.stationarity))
                .collect::<Vec<_>>()
        })
        .collect();
    progress.end();
    landing
}

/// The contrast `C = sqrt(V)` at every point with the tangent window (single pass), in
/// parallel.
pub fn contrast_at_points(
    noise: &GaborNoise,
    points: &[SurfacePoint],
    config: &ContrastConfig,
) -> Result<Vec<f32>> {
    Ok(vertex_contrast(noise, points, config, None, &NoProgress)?.contrast)
}

/// Per-vertex contrast with optional refinement passes.
#[derive(Clone, Debug, PartialEq)]
pub struct VertexContrast {
    /// `sqrt(V)` per vertex after the last pass.
    pub contrast: Vec<f32>,
    /// The single-pass (real-time) estimate, kept for comparison.
    pub first_pass: Vec<f32>,
}

/// The contrast at the vertices `points` of a mesh with the tangent window (whatever
/// `config.window` says). Pass 1 is the mean of the window energies; when
/// `config.iterations > 1` and a `projector` is given, each further pass divides every
/// window sample's energy by the current contrast interpolated at the sample's surface
/// point, `u = 0.5 ln mean_k e_k / C^2(q_k)`, and takes the step of the Chebyshev schedule
/// over it (`contrast::schedule`; with plain steps `C^2(p) <- C^2(p) mean_k e_k / C^2(q_k)`).
pub fn vertex_contrast(
    noise: &GaborNoise,
    points: &[SurfacePoint],
    config: &ContrastConfig,
    projector: Option<&dyn SurfaceProjector>,
    progress: &dyn Progress,
) -> Result<VertexContrast> {
    config.validate()?;
    let pattern = window_pattern(config.samples);
    let m = pattern.len();
    let refine = config.iterations > 1 && projector.is_some();
    progress.begin("contrast", points.len() as u64);
    // Energies are kept per sample only when refinement passes will reuse them.
    let mut energies = vec![0.0f32; if refine { points.len() * m } else { 0 }];
    let variance: Vec<f32> = if refine {
        energies
            .par_chunks_mut(m)
            .zip(points)
            .map_init(
                || noise.evaluator(),
                |evaluator, (stored, p)| {
                    progress.advance(1);
                    window_energies(evaluator, p, &pattern, config, stored)
                },
            )
            .collect()
    } else {
        points
            .par_iter()
            .map_init(
                || (noise.evaluator(), vec![0.0f32; m]),
                |(evaluator, scratch), p| {
                    progress.advance(1);
                    window_energies(evaluator, p, &pattern, config, scratch)
                },
            )
            .collect()
    };
    progress.end();
    let first_pass: Vec<f32> = variance.iter().map(|v| v.max(0.0).sqrt()).collect();
    let Some(projector) = projector.filter(|_| refine) else {
        return Ok(VertexContrast {
            contrast: first_pass.clone(),
            first_pass,
        });
    };

    // Where each window sample lands on the surface (computed once for all passes).
    let landing = landing_points(projector, points, config, progress);
    let mut contrast = first_pass.clone();
    let mut steps = vec![0.0f32; points.len()];
    // Plain passes (see `schedule::accelerates`); the twins keep the schedule's form.
    let accelerated = accelerates(false, config.stationarity, noise.table().mean_frequency());
    for pass in 0..config.iterations - 1 {
        let previous = contrast.clone();
        let floor = previous.iter().fold(0.0f32, |a, &b| a.max(b)) * 1e-3;
        let weights = pass_weights(pass, accelerated);
        (contrast.par_iter_mut(), steps.par_iter_mut())
            .into_par_iter()
            .enumerate()
            .for_each(|(i, (c, step))| {
                let own = previous[i].max(floor);
                let mut ratio = 0.0f32;
                for k in 0..m {
                    let at_sample = match landing[i * m + k] {
                        Some((v, b)) => {
                            b.x * previous[v[0] as usize]
                                + b.y * previous[v[1] as usize]
                                + b.z * previous[v[2] as usize]
                        }
                        None => own,
                    }
                    .max(floor);
                    ratio += energies[i * m + k] / (at_sample * at_sample);
                }
                *step = weights.step(*step, log_update(ratio / m as f32, 0.5));
                *c = own * step.exp();
            });
    }
    Ok(VertexContrast {
        contrast,
        first_pass,
    })
}
