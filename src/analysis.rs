//! Image-space measurements of stationarity: the local standard deviation under a Gaussian
//! window and its coefficient of variation (the number the tests and the README report).

use crate::field::{Edges, Field};

/// The local standard deviation `sqrt(G_sigma * (v - mean)^2)` of a zero-mean-ish field
/// (Gaussian window of std `sigma` pixels, borders clamped).
pub fn local_std(field: &Field, sigma: f32) -> Field {
    let mean = field.mean() as f32;
    let squared = Field {
        data: field.data.iter().map(|&v| (v - mean).powi(2)).collect(),
        ..field.clone()
    };
    let mut blurred = squared.gaussian_blur(sigma, Edges::Clamp);
    blurred.data.iter_mut().for_each(|v| *v = v.max(0.0).sqrt());
    blurred
}

/// The local standard deviation of a masked render: `field` where `covered` (row-major
/// like it), a Gaussian window of std `sigma` pixels normalized by its weight on the covered
/// pixels, so that the background does not darken the silhouettes; 0 where not covered.
pub fn masked_local_std(field: &Field, covered: &[bool], sigma: f32) -> Field {
    let masked = |f: &dyn Fn(f32) -> f32| Field {
        data: field
            .data
            .iter()
            .zip(covered)
            .map(|(&v, &c)| if c { f(v) } else { 0.0 })
            .collect(),
        ..field.clone()
    };
    let blur = |f: Field| f.gaussian_blur(sigma, Edges::Clamp);
    let weight = blur(masked(&|_| 1.0));
    let first = blur(masked(&|v| v));
    let second = blur(masked(&|v| v * v));
    let data = (0..field.data.len())
        .map(|i| {
            let w = weight.data[i];
            if !covered[i] || w <= 0.0 {
                return 0.0;
            }
            let mean = first.data[i] / w;
            (second.data[i] / w - mean * mean).max(0.0).sqrt()
        })
        .collect();
    Field {
        data,
        ..field.clone()
    }
}

/// Coefficient of variation (std / mean) of the values inside the rectangle that excludes
/// a `margin`-pixel border.
fn interior_cv(field: &Field, margin: usize) -> f64 {
    let mut samples = Vec::new();
    for y in margin..field.height.saturating_sub(margin) {
        for x in margin..field.width.saturating_sub(margin) {
            samples.push(field.get(x, y) as f64);
        }
    }
    let n = samples.len().max(1) as f64;
    let mean = samples.iter().sum::<f64>() / n;
    let var = samples.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    var.sqrt() / mean
}

/// The stationarity measure: CV of the local std (window `sigma` px) away from the border.
pub fn contrast_cv(field: &Field, sigma: f32) -> f64 {
    let margin = (3.0 * sigma).ceil() as usize;
    interior_cv(&local_std(field, sigma), margin)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masked_local_std_ignores_the_background() {
        // A carrier of std 1/sqrt(2) on the left half, background (0) on the right: at the
        // silhouette the masked window still sees the carrier's std, the plain one half of it.
        let (w, h) = (128usize, 32usize);
        let v = Field::from_fn(w, h, |x, _| {
            if x < w / 2 {
                (x as f32 * 1.3).sin()
            } else {
                0.0
            }
        });
        let covered: Vec<bool> = (0..w * h).map(|i| i % w < w / 2).collect();
        let masked = masked_local_std(&v, &covered, 6.0);
        let edge = masked.get(w / 2 - 1, h / 2);
        assert!((edge - 0.707).abs() < 0.05, "{edge}");
        assert_eq!(masked.get(w / 2 + 3, h / 2), 0.0);
        assert!(local_std(&v, 6.0).get(w / 2 - 1, h / 2) < 0.6);
    }

    #[test]
    fn modulated_field_has_the_expected_cv() {
        // sin carrier with a slow amplitude 1 + 0.5 sin: local std follows the amplitude.
        let (w, h) = (256usize, 64usize);
        let v = Field::from_fn(w, h, |x, _| {
            let x = x as f32;
            (1.0 + 0.5 * (x / 40.0).sin()) * (x * 1.3).sin()
        });
        let cv = contrast_cv(&v, 4.0);
        // CV of 1 + 0.5 sin is 0.5 / sqrt(2) = 0.354.
        assert!((cv - 0.354).abs() < 0.05, "{cv}");
        let flat = Field::from_fn(w, h, |x, _| (x as f32 * 1.3).sin());
        assert!(contrast_cv(&flat, 4.0) < 0.05);
    }
}
