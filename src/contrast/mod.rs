//! Local contrast estimation: the windowed variance `V = (G_L * n^2)` at a surface point,
//! over a Gaussian window of standard deviation `L` (the stationarity scale) in the tangent
//! plane, and its square root, the contrast `C` that normalization divides by. The estimators
//! and the window pattern are the CPU twins of `shaders/contrast.wgsl`.
//!
//! Two estimators share one sample pattern (seed Fig. 4; DESIGN.md section 3): the paper's
//! squared sum of `n^2`, and the envelope estimator averaging `0.5 |n_c|^2`, which has the
//! same low-frequency content but no `2 f0` ripple to alias and so needs far fewer samples.
//! A dense, regular-grid ground truth serves the tests.
//!
//! Two windows ([`Window`]): each vertex's own pattern of `M` samples in its tangent plane
//! (the paper's per-vertex estimate), or samples on the surface shared by all vertices
//! ([`surface`]), which costs one noise evaluation per sample instead of `M` per vertex.

pub mod schedule;
pub mod surface;
mod tangent;
mod window;

pub use tangent::{
    Landing, SurfaceProjector, VertexContrast, contrast_at_points, landing_points, vertex_contrast,
    window_samples,
};

use glam::Vec2;

use crate::error::{Error, Result};
use crate::noise::{Evaluator, GaborNoise, SurfacePoint};
use crate::progress::Progress;

/// Which quantity the window averages.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Estimator {
    /// `n^2`, as in the paper and the design card.
    Squared,
    /// `0.5 |n_c|^2` from the quadrature pair: no `2 f0` ripple, lower error per sample.
    #[default]
    Envelope,
}

/// Where the window samples lie.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Window {
    /// `M` samples per vertex on a fixed pattern in the vertex's tangent plane; refinement
    /// passes land them on the surface by ray casting.
    Tangent,
    /// Samples on the surface shared by all vertices, `spacing x L` apart ([`surface`]).
    Surface {
        /// Sample spacing in units of `L`.
        spacing: f32,
    },
}

impl Window {
    /// The surface window's default spacing, `L / 6` (a third of a wavelength at the default
    /// `L` of two wavelengths), each sample averaging a 4-point stencil. On a hexa-lobe plane
    /// (5 passes, normalized contrast CV relative to raw) it gives 0.19x on a fine and on a
    /// coarse mesh, against 0.14x and 0.20x for the tangent window; coarser spacings let the
    /// beats between lobes alias into the estimate (L/4: 0.19x and 0.25x). A bi-lobe gives
    /// 0.16-0.17x for all of them.
    pub const DEFAULT_SPACING: f32 = 1.0 / 6.0;
}

impl Default for Window {
    fn default() -> Self {
        Window::Surface {
            spacing: Window::DEFAULT_SPACING,
        }
    }
}

/// How to estimate the local variance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContrastConfig {
    pub estimator: Estimator,
    pub window: Window,
    /// Number of window samples `M` per vertex (tangent window only).
    pub samples: u32,
    /// Stationarity scale `L`: the window's standard deviation, world units.
    pub stationarity: f32,
    /// Renormalization passes: 1 is the paper's real-time estimate; each further pass
    /// re-estimates the variance of the already normalized noise (the fixed point of
    /// `C^2 <- C^2 G_L * (n^2 / C^2)`, the per-vertex analogue of the seed's Fig. 10 loop).
    pub iterations: u32,
}

impl ContrastConfig {
    /// Checks the ranges (at least one sample, at most 4096; `L` positive and finite).
    pub fn validate(&self) -> Result<()> {
        if !(1..=4096).contains(&self.samples) {
            return Err(Error::param(format!(
                "contrast samples must be in [1, 4096], got {}",
                self.samples
            )));
        }
        if !(1..=16).contains(&self.iterations) {
            return Err(Error::param(format!(
                "contrast iterations must be in [1, 16], got {}",
                self.iterations
            )));
        }
        if let Window::Surface { spacing } = self.window
            && !(0.02..=1.0).contains(&spacing)
        {
            return Err(Error::param(format!(
                "surface window spacing must be in [0.02, 1] (units of L), got {spacing}"
            )));
        }
        if !(self.stationarity.is_finite() && self.stationarity > 0.0) {
            return Err(Error::param(format!(
                "stationarity scale must be positive, got {}",
                self.stationarity
            )));
        }
        Ok(())
    }
}

/// The window sample pattern for `m` samples, in units of `L`: a Fibonacci spiral whose
/// radii follow the 2D Gaussian's radial quantiles, so every sample has the same weight.
pub fn window_pattern(m: u32) -> Vec<Vec2> {
    const GOLDEN_ANGLE: f32 = 2.399_963_2;
    (0..m)
        .map(|k| {
            let quantile = (k as f32 + 0.5) / m as f32;
            let radius = (-2.0 * (1.0 - quantile).ln()).sqrt();
            Vec2::from_angle(k as f32 * GOLDEN_ANGLE) * radius
        })
        .collect()
}

/// 2D Gabor noise divided by its local contrast at every point: the paper's single pass with
/// the tangent window in the plane (`M` pattern samples at scale `L`, squared or envelope
/// estimator, contrast floored at `minC sigma`), a unit-variance field whose contrast no
/// longer drifts at scale `L`. For point-by-point use where there is no mesh (noise-rs style;
/// with the `noise` feature it is a `noise::NoiseFn<f64, 2>`); each point costs `M + 1`
/// evaluations of the noise.
#[derive(Clone, Debug)]
pub struct StationaryNoise2d {
    noise: GaborNoise,
    pattern: Vec<Vec2>,
    estimator: Estimator,
    stationarity: f32,
    floor: f32,
}

impl StationaryNoise2d {
    /// `noise` normalized at stationarity scale `stationarity` (world units) with `samples`
    /// window samples and `estimator`; `min_contrast` is the floor as a fraction of sigma.
    pub fn new(
        noise: GaborNoise,
        stationarity: f32,
        samples: u32,
        estimator: Estimator,
        min_contrast: f32,
    ) -> Result<StationaryNoise2d> {
        ContrastConfig {
            estimator,
            window: Window::Tangent,
            samples,
            stationarity,
            iterations: 1,
        }
        .validate()?;
        if !(0.0..=1.0).contains(&min_contrast) {
            return Err(Error::param(format!(
                "min contrast must be in [0, 1], got {min_contrast}"
            )));
        }
        Ok(StationaryNoise2d {
            floor: min_contrast * noise.variance_2d().sqrt(),
            noise,
            pattern: window_pattern(samples),
            estimator,
            stationarity,
        })
    }

    /// The noise being normalized.
    pub fn noise(&self) -> &GaborNoise {
        &self.noise
    }

    /// The local contrast `C = sqrt(V)` at `p`.
    pub fn contrast(&self, p: Vec2) -> f32 {
        self.noise.with_evaluator(|e| self.contrast_with(e, p))
    }

    fn contrast_with(&self, evaluator: &mut Evaluator<'_>, p: Vec2) -> f32 {
        let sum: f32 = self
            .pattern
            .iter()
            .map(|&uv| {
                let s = evaluator.eval_2d(p + uv * self.stationarity);
                match self.estimator {
                    Estimator::Squared => s.value * s.value,
                    Estimator::Envelope => s.energy(),
                }
            })
            .sum();
        (sum / self.pattern.len() as f32).max(0.0).sqrt()
    }

    /// The normalized, unit-variance value at `p`: `n(p) / max(C(p), minC sigma)`.
    pub fn eval(&self, p: Vec2) -> f32 {
        self.noise.with_evaluator(|e| {
            let c = self.contrast_with(e, p);
            e.eval_2d(p).value / c.max(self.floor)
        })
    }
}

/// The normalized 2D noise at `(x, y)`, unit variance: a noise-rs source (feature `noise`).
#[cfg(feature = "noise")]
impl ::noise::NoiseFn<f64, 2> for StationaryNoise2d {
    fn get(&self, [x, y]: [f64; 2]) -> f64 {
        self.eval(Vec2::new(x as f32, y as f32)) as f64
    }
}

/// Ground truth for tests: the Gaussian-weighted mean of `n^2` over a regular grid in the
/// tangent plane, spacing at most an eighth of the shortest wavelength (and `L / 4`),
/// out to `+-3 L`.
pub fn dense_variance(noise: &GaborNoise, point: &SurfacePoint, stationarity: f32) -> f64 {
    let shortest_wavelength = 1.0 / noise.table().max_frequency();
    let spacing = (shortest_wavelength / 8.0).min(stationarity / 4.0);
    let half = (3.0 * stationarity / spacing).ceil() as i32;
    let bitangent = point.bitangent();
    let mut evaluator = noise.evaluator();
    let (mut sum, mut weights) = (0.0f64, 0.0f64);
    for j in -half..=half {
        for i in -half..=half {
            let uv = Vec2::new(i as f32, j as f32) * spacing;
            let w = (-(uv.length_squared() / (2.0 * stationarity * stationarity)) as f64).exp();
            let sample = evaluator.eval_surface(&SurfacePoint {
                position: point.position + point.tangent * uv.x + bitangent * uv.y,
                ..*point
            });
            sum += w * (sample.value as f64).powi(2);
            weights += w;
        }
    }
    sum / weights
}

/// The contrast at the vertices of a mesh (shading `points`, `triangles`) with the window
/// of `config`: [`vertex_contrast`] for the tangent window (refined through `projector`),
/// [`surface::surface_vertex_contrast`] for the surface window, which is returned too.
pub fn mesh_contrast(
    noise: &GaborNoise,
    points: &[SurfacePoint],
    triangles: &[[u32; 3]],
    config: &ContrastConfig,
    projector: Option<&dyn SurfaceProjector>,
    progress: &dyn Progress,
) -> Result<(VertexContrast, Option<surface::SurfaceWindow>)> {
    config.validate()?;
    match config.window {
        Window::Tangent => Ok((
            vertex_contrast(noise, points, config, projector, progress)?,
            None,
        )),
        Window::Surface { spacing } => {
            let (contrast, window) =
                surface::surface_vertex_contrast(noise, points, triangles, config, spacing)?;
            Ok((contrast, Some(window)))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pattern_has_unit_gaussian_second_moment() {
        let pattern = window_pattern(4096);
        let mean = pattern.iter().copied().sum::<Vec2>() / 4096.0;
        let second = pattern.iter().map(|p| p.x * p.x).sum::<f32>() / 4096.0;
        assert!(mean.length() < 0.01, "{mean}");
        assert!((second - 1.0).abs() < 0.02, "{second}");
    }
}
