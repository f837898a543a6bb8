//! Local contrast estimation: the windowed variance `V = (G_L * n^2)` at a surface point,
//! over a Gaussian window of standard deviation `L` (the stationarity scale) in the tangent
//! plane, and its square root, the contrast `C` that normalization divides by.
//!
//! Two estimators share one sample pattern (seed Fig. 4; DESIGN.md section 3): the paper's
//! squared sum of `n^2`, and the envelope estimator averaging `0.5 |n_c|^2`, which has the
//! same low-frequency content but no `2 f0` ripple to alias and so needs far fewer samples.
//! A dense, regular-grid ground truth serves the tests.

use glam::Vec2;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::noise::{Evaluator, GaborNoise, SurfacePoint};

/// Which quantity the window averages.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Estimator {
    /// `n^2`, as in the paper and the design card.
    Squared,
    /// `0.5 |n_c|^2` from the quadrature pair: no `2 f0` ripple, lower error per sample.
    #[default]
    Envelope,
}

/// How to estimate the local variance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContrastConfig {
    pub estimator: Estimator,
    /// Number of window samples `M`.
    pub samples: u32,
    /// Stationarity scale `L`: the window's standard deviation, world units.
    pub stationarity: f32,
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

/// The windowed variance at `point` with a precomputed `pattern` (from [`window_pattern`]).
pub fn windowed_variance(
    evaluator: &mut Evaluator<'_>,
    point: &SurfacePoint,
    pattern: &[Vec2],
    config: &ContrastConfig,
) -> f32 {
    let bitangent = point.bitangent();
    let mut sum = 0.0f32;
    for uv in pattern {
        let offset = (point.tangent * uv.x + bitangent * uv.y) * config.stationarity;
        let sample = evaluator.eval_surface(&SurfacePoint {
            position: point.position + offset,
            ..*point
        });
        sum += match config.estimator {
            Estimator::Squared => sample.value * sample.value,
            Estimator::Envelope => sample.energy(),
        };
    }
    sum / pattern.len().max(1) as f32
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

/// The contrast `C = sqrt(V)` at every point, in parallel; a progress bar on stderr when
/// `progress` is set (e.g. the vertices of a mesh).
pub fn contrast_at_points(
    noise: &GaborNoise,
    points: &[SurfacePoint],
    config: &ContrastConfig,
    progress: bool,
) -> Result<Vec<f32>> {
    config.validate()?;
    let pattern = window_pattern(config.samples);
    let bar = if progress {
        let bar = indicatif::ProgressBar::new(points.len() as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "contrast {bar:40} {pos}/{len} vertices ({eta} left)",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut out = vec![0.0f32; points.len()];
    out.par_chunks_mut(256)
        .zip(points.par_chunks(256))
        .for_each_init(
            || noise.evaluator(),
            |evaluator, (out, points)| {
                for (c, p) in out.iter_mut().zip(points) {
                    *c = windowed_variance(evaluator, p, &pattern, config)
                        .max(0.0)
                        .sqrt();
                }
                bar.inc(points.len() as u64);
            },
        );
    bar.finish_and_clear();
    Ok(out)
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
