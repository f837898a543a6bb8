//! [`Field`]: the one scalar-image type of gabornorm (image-space noise, contrast fields,
//! PSD images, rendered unit-variance fields, power spectra), with the statistics and the
//! Gaussian blur every part of the crate uses.

use rayon::prelude::*;

use crate::error::{Error, Result};

/// A scalar image: `width x height` values, row-major (`x` fastest, `y` down).
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl Field {
    /// A field of zeros.
    pub fn zeros(width: usize, height: usize) -> Field {
        Field {
            width,
            height,
            data: vec![0.0; width * height],
        }
    }

    /// Wraps row-major `data`; fails when its length is not `width * height` or a side is 0.
    pub fn from_vec(width: usize, height: usize, data: Vec<f32>) -> Result<Field> {
        if width == 0 || height == 0 || data.len() != width * height {
            return Err(Error::param(format!(
                "a {width}x{height} field needs {} values, got {}",
                width * height,
                data.len()
            )));
        }
        Ok(Field {
            width,
            height,
            data,
        })
    }

    /// A field whose value at `(x, y)` is `f(x, y)`.
    pub fn from_fn(width: usize, height: usize, f: impl Fn(usize, usize) -> f32) -> Field {
        let data = (0..width * height)
            .map(|i| f(i % width, i / width))
            .collect();
        Field {
            width,
            height,
            data,
        }
    }

    /// The value at column `x`, row `y`.
    pub fn get(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    /// Mean of the values (accumulated in f64).
    pub fn mean(&self) -> f64 {
        mean(&self.data)
    }

    /// Standard deviation of the values (population, accumulated in f64).
    pub fn std(&self) -> f64 {
        let m = self.mean();
        variance_about(&self.data, m).sqrt()
    }

    /// Shifts and scales the values to zero mean and unit standard deviation (a constant
    /// field becomes all zeros).
    pub fn standardize(&mut self) {
        standardize(&mut self.data);
    }

    /// The seed's display convention (Fig. 10, last line): `0.5 + 0.5 x / max |x|` after
    /// removing the mean, so the values span at most `[0, 1]`.
    pub fn to_unit_range(&self) -> Field {
        let m = self.mean() as f32;
        let peak = self
            .data
            .iter()
            .fold(0.0f32, |acc, &v| acc.max((v - m).abs()));
        let scale = if peak > 0.0 { 0.5 / peak } else { 0.0 };
        Field {
            width: self.width,
            height: self.height,
            data: self.data.iter().map(|&v| 0.5 + (v - m) * scale).collect(),
        }
    }

    /// `left` and `right` next to each other (the shorter padded at the bottom with 0).
    pub fn side_by_side(left: &Field, right: &Field) -> Field {
        let (width, height) = (left.width + right.width, left.height.max(right.height));
        Field::from_fn(width, height, |x, y| {
            let (image, x) = if x < left.width {
                (left, x)
            } else {
                (right, x - left.width)
            };
            if y < image.height {
                image.get(x, y)
            } else {
                0.0
            }
        })
    }

    /// The separable Gaussian blur of standard deviation `sigma` pixels, truncated at
    /// `3 sigma`, with the given `edges`; `sigma <= 0` returns a copy. Rows and columns run
    /// in parallel. (The FFT toolkit's `fourier::gaussian_filter` computes the periodic
    /// blur in the frequency domain, faster for large `sigma`.)
    pub fn gaussian_blur(&self, sigma: f32, edges: Edges) -> Field {
        if sigma.is_nan() || sigma <= 0.0 || self.data.is_empty() {
            return self.clone();
        }
        let radius = (3.0 * sigma).ceil().max(1.0) as isize;
        let kernel: Vec<f32> = (-radius..=radius)
            .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
            .collect();
        let total: f32 = kernel.iter().sum();
        let kernel: Vec<f32> = kernel.iter().map(|k| k / total).collect();
        let index = |i: isize, len: usize| match edges {
            Edges::Clamp => i.clamp(0, len as isize - 1) as usize,
            Edges::Wrap => i.rem_euclid(len as isize) as usize,
        };
        let (w, h) = (self.width, self.height);
        let mut rows = vec![0.0f32; self.data.len()];
        rows.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            let line = &self.data[y * w..(y + 1) * w];
            for (x, out) in row.iter_mut().enumerate() {
                *out = kernel
                    .iter()
                    .enumerate()
                    .map(|(k, g)| g * line[index(x as isize + k as isize - radius, w)])
                    .sum();
            }
        });
        let mut data = vec![0.0f32; self.data.len()];
        data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            for (x, out) in row.iter_mut().enumerate() {
                *out = kernel
                    .iter()
                    .enumerate()
                    .map(|(k, g)| g * rows[index(y as isize + k as isize - radius, h) * w + x])
                    .sum();
            }
        });
        Field {
            width: w,
            height: h,
            data,
        }
    }
}

/// How [`Field::gaussian_blur`] treats the border.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Edges {
    /// The border values extend outwards (images).
    Clamp,
    /// The field is periodic (FFT-synthesized noise, spectra).
    Wrap,
}

/// Mean of a slice, accumulated in f64 in parallel.
pub(crate) fn mean(values: &[f32]) -> f64 {
    let sum: f64 = values
        .par_chunks(1 << 14)
        .map(|c| c.iter().map(|&v| v as f64).sum::<f64>())
        .sum();
    sum / values.len().max(1) as f64
}

/// Mean squared deviation from `m`, accumulated in f64 in parallel.
fn variance_about(values: &[f32], m: f64) -> f64 {
    let sum: f64 = values
        .par_chunks(1 << 14)
        .map(|c| c.iter().map(|&v| (v as f64 - m).powi(2)).sum::<f64>())
        .sum();
    sum / values.len().max(1) as f64
}

/// Zero mean, unit std in place (constant input becomes zeros): one reduction, one write.
pub(crate) fn standardize(values: &mut [f32]) {
    let (s1, s2) = values
        .par_chunks(1 << 14)
        .map(|c| {
            c.iter().fold((0.0f64, 0.0f64), |(a, b), &v| {
                (a + v as f64, b + (v as f64) * (v as f64))
            })
        })
        .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    let n = values.len().max(1) as f64;
    let m = s1 / n;
    let var = (s2 / n - m * m).max(0.0);
    let scale = if var > 0.0 {
        (1.0 / var.sqrt()) as f32
    } else {
        0.0
    };
    let m = m as f32;
    values
        .par_chunks_mut(1 << 14)
        .for_each(|c| c.iter_mut().for_each(|v| *v = (*v - m) * scale));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blur_preserves_constants_and_mass() {
        for edges in [Edges::Clamp, Edges::Wrap] {
            let flat = Field::from_fn(40, 30, |_, _| 2.0);
            let blurred = flat.gaussian_blur(3.0, edges);
            assert!(blurred.data.iter().all(|x| (x - 2.0).abs() < 1e-5));
            let impulse = Field::from_fn(41, 41, |x, y| (x == 20 && y == 20) as u8 as f32);
            let b = impulse.gaussian_blur(2.0, edges);
            assert!((b.data.iter().sum::<f32>() - 1.0).abs() < 1e-4);
            // Second moment along x equals sigma^2.
            let m2: f32 = (0..41 * 41)
                .map(|i| b.data[i] * ((i % 41) as f32 - 20.0).powi(2))
                .sum();
            assert!((m2 - 4.0).abs() < 0.05, "{m2}");
        }
    }

    #[test]
    fn wrapped_blur_is_periodic_and_clamped_blur_is_not() {
        // A bright first column: wrapping spreads it to the last column, clamping does not.
        let edge = Field::from_fn(16, 4, |x, _| (x == 0) as u8 as f32);
        let wrapped = edge.gaussian_blur(1.0, Edges::Wrap);
        let clamped = edge.gaussian_blur(1.0, Edges::Clamp);
        assert!((wrapped.get(15, 0) - wrapped.get(1, 0)).abs() < 1e-6);
        assert!(clamped.get(15, 0) < 1e-6);
    }

    #[test]
    fn side_by_side_pads_the_shorter_field() {
        let a = Field::from_fn(2, 2, |_, _| 1.0);
        let b = Field::from_fn(3, 1, |_, _| 2.0);
        let ab = Field::side_by_side(&a, &b);
        assert_eq!((ab.width, ab.height), (5, 2));
        assert_eq!(ab.get(1, 1), 1.0);
        assert_eq!(ab.get(4, 0), 2.0);
        assert_eq!(ab.get(4, 1), 0.0);
    }
}
