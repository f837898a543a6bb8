//! Image-space measurements of stationarity: the local standard deviation under a Gaussian
//! window and its coefficient of variation (the number the tests and the README report).

/// Separable Gaussian blur of a `width x height` field with standard deviation `sigma`
/// pixels, truncated at 3 sigma, edges clamped.
pub fn gaussian_blur(values: &[f32], width: usize, height: usize, sigma: f32) -> Vec<f32> {
    let radius = (3.0 * sigma).ceil().max(1.0) as isize;
    let kernel: Vec<f32> = (-radius..=radius)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let total: f32 = kernel.iter().sum();
    let kernel: Vec<f32> = kernel.iter().map(|k| k / total).collect();
    let blur_line = |get: &dyn Fn(isize) -> f32, len: usize, out: &mut dyn FnMut(usize, f32)| {
        for i in 0..len {
            let mut acc = 0.0;
            for (k, w) in kernel.iter().enumerate() {
                let j = (i as isize + k as isize - radius).clamp(0, len as isize - 1);
                acc += w * get(j);
            }
            out(i, acc);
        }
    };
    let mut rows = vec![0.0f32; values.len()];
    for y in 0..height {
        let line = &values[y * width..(y + 1) * width];
        blur_line(&|j| line[j as usize], width, &mut |i, v| {
            rows[y * width + i] = v
        });
    }
    let mut out = vec![0.0f32; values.len()];
    for x in 0..width {
        blur_line(&|j| rows[j as usize * width + x], height, &mut |i, v| {
            out[i * width + x] = v
        });
    }
    out
}

/// The local standard deviation `sqrt(G_sigma * (v - mean)^2)` of a zero-mean-ish field.
pub fn local_std(values: &[f32], width: usize, height: usize, sigma: f32) -> Vec<f32> {
    let mean = values.iter().map(|&v| v as f64).sum::<f64>() / values.len().max(1) as f64;
    let squared: Vec<f32> = values.iter().map(|&v| (v - mean as f32).powi(2)).collect();
    gaussian_blur(&squared, width, height, sigma)
        .into_iter()
        .map(|v| v.max(0.0).sqrt())
        .collect()
}

/// Coefficient of variation (std / mean) of the values inside the rectangle that excludes
/// a `margin`-pixel border.
pub fn interior_cv(values: &[f32], width: usize, height: usize, margin: usize) -> f64 {
    let mut samples = Vec::new();
    for y in margin..height.saturating_sub(margin) {
        for x in margin..width.saturating_sub(margin) {
            samples.push(values[y * width + x] as f64);
        }
    }
    let n = samples.len().max(1) as f64;
    let mean = samples.iter().sum::<f64>() / n;
    let var = samples.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    var.sqrt() / mean
}

/// The stationarity measure: CV of the local std (window `sigma` px) away from the border.
pub fn contrast_cv(values: &[f32], width: usize, height: usize, sigma: f32) -> f64 {
    let margin = (3.0 * sigma).ceil() as usize;
    interior_cv(
        &local_std(values, width, height, sigma),
        width,
        height,
        margin,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blur_preserves_constants_and_mass() {
        let v = vec![2.0f32; 40 * 30];
        assert!(
            gaussian_blur(&v, 40, 30, 3.0)
                .iter()
                .all(|x| (x - 2.0).abs() < 1e-5)
        );
        let mut impulse = vec![0.0f32; 41 * 41];
        impulse[20 * 41 + 20] = 1.0;
        let b = gaussian_blur(&impulse, 41, 41, 2.0);
        assert!((b.iter().sum::<f32>() - 1.0).abs() < 1e-4);
        // Second moment along x equals sigma^2.
        let m2: f32 = (0..41 * 41)
            .map(|i| b[i] * ((i % 41) as f32 - 20.0).powi(2))
            .sum();
        assert!((m2 - 4.0).abs() < 0.05, "{m2}");
    }

    #[test]
    fn modulated_field_has_the_expected_cv() {
        // sin carrier with a slow amplitude 1 + 0.5 sin: local std follows the amplitude.
        let (w, h) = (256usize, 64usize);
        let v: Vec<f32> = (0..w * h)
            .map(|i| {
                let x = (i % w) as f32;
                (1.0 + 0.5 * (x / 40.0).sin()) * (x * 1.3).sin()
            })
            .collect();
        let cv = contrast_cv(&v, w, h, 4.0);
        // CV of 1 + 0.5 sin is 0.5 / sqrt(2) = 0.354.
        assert!((cv - 0.354).abs() < 0.05, "{cv}");
        let flat: Vec<f32> = (0..w * h).map(|i| ((i % w) as f32 * 1.3).sin()).collect();
        assert!(contrast_cv(&flat, w, h, 4.0) < 0.05);
    }
}
