//! Spectra on the DFT grid of a [`Field`], and how to read them.
//!
//! Conventions, used everywhere in [`crate::fourier`]:
//! - A [`Field`] is row-major, `x` (column) fastest; frequencies are in cycles per pixel,
//!   `f.x` along the columns and `f.y` along the rows.
//! - The forward transform is unnormalized, `X[k] = sum_n x[n] exp(-2 pi i k.n / N)`; the
//!   inverse carries the `1 / (width * height)`, so `inverse(forward(x)) = x`.
//! - A real field's spectrum is stored as a [`HalfSpectrum`]: the `width / 2 + 1`
//!   non-negative `kx` columns (the others follow from Hermitian symmetry), *column-major*
//!   (`data[kx * height + ky]`): that is the layout the FFT's column pass leaves, so the
//!   forward and inverse real transforms need one transpose each, not two.
//! - A [`SpectralMask`] is a real function on the same bins (amplitude, filter, footprint);
//!   a [`PowerSpectrum`] is the full grid, row-major, DC at `(0, 0)`, with its analysis
//!   (sums, centroids, peaks, smoothing, the DC-centred view).

use std::ops::Range;

use glam::Vec2;
use rayon::prelude::*;

use crate::field::{Edges, Field};
use rustfft::num_complex::Complex32;

/// The signed frequency, in cycles per sample, of DFT bin `k` of a length-`n` transform
/// (`k <= n / 2` maps to `k / n`, the others to `(k - n) / n`).
#[inline]
pub fn bin_frequency(k: usize, n: usize) -> f32 {
    if 2 * k <= n {
        k as f32 / n as f32
    } else {
        (k as f32 - n as f32) / n as f32
    }
}

/// How many bins of the full spectrum half-spectrum column `kx` stands for: 1 for the DC
/// column and (even widths) the Nyquist column, 2 for the others.
#[inline]
pub fn column_multiplicity(kx: usize, width: usize) -> f64 {
    if kx == 0 || 2 * kx == width { 1.0 } else { 2.0 }
}

/// The spectrum of a real `width x height` field: columns `kx = 0..=width/2`, stored
/// column-major (`data[kx * height + ky]`), unnormalized (see the module conventions).
#[derive(Clone, Debug, PartialEq)]
pub struct HalfSpectrum {
    pub width: usize,
    pub height: usize,
    pub data: Vec<Complex32>,
}

impl HalfSpectrum {
    /// An all-zero spectrum for a `width x height` field.
    pub fn zeros(width: usize, height: usize) -> HalfSpectrum {
        HalfSpectrum {
            width,
            height,
            data: vec![Complex32::new(0.0, 0.0); (width / 2 + 1) * height],
        }
    }

    /// Number of stored columns, `width / 2 + 1`.
    pub fn columns(&self) -> usize {
        self.width / 2 + 1
    }

    /// The coefficient of bin `(kx, ky)`, `kx <= width / 2`.
    pub fn get(&self, kx: usize, ky: usize) -> Complex32 {
        self.data[kx * self.height + ky]
    }

    /// The frequency (cycles per pixel) of bin `(kx, ky)`.
    pub fn frequency(&self, kx: usize, ky: usize) -> Vec2 {
        Vec2::new(
            kx as f32 / self.width as f32,
            bin_frequency(ky, self.height),
        )
    }

    /// Total energy `sum |X|^2` over the full spectrum (each stored column counted with its
    /// [`column_multiplicity`]); the field's `sum x^2` is this divided by `width * height`.
    pub fn energy(&self) -> f64 {
        self.weighted_energy(|_, _| 1.0)
    }

    /// Like [`HalfSpectrum::energy`], each bin weighted by `weight(kx, ky)`.
    fn weighted_energy(&self, weight: impl Fn(usize, usize) -> f64 + Sync) -> f64 {
        let h = self.height;
        self.data
            .par_chunks(h)
            .enumerate()
            .map(|(kx, col)| {
                let m = column_multiplicity(kx, self.width);
                col.iter()
                    .enumerate()
                    .map(|(ky, c)| m * weight(kx, ky) * c.norm_sqr() as f64)
                    .sum::<f64>()
            })
            .sum()
    }

    /// The full power spectrum `|X|^2`, expanded by Hermitian symmetry.
    pub fn power(&self) -> PowerSpectrum {
        let (w, h) = (self.width, self.height);
        let mut data = vec![0.0f32; w * h];
        data.par_chunks_mut(w).enumerate().for_each(|(ky, row)| {
            for (kx, p) in row.iter_mut().enumerate() {
                *p = if kx <= w / 2 {
                    self.get(kx, ky).norm_sqr()
                } else {
                    self.get(w - kx, (h - ky) % h).norm_sqr()
                };
            }
        });
        PowerSpectrum {
            width: w,
            height: h,
            data,
        }
    }
}

/// A real function sampled on the bins of a [`HalfSpectrum`] (same size and layout): an
/// amplitude spectrum, a filter or a footprint.
#[derive(Clone, Debug, PartialEq)]
pub struct SpectralMask {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl SpectralMask {
    /// Samples `f(frequency)` on every half-spectrum bin of a `width x height` field.
    pub fn from_fn(width: usize, height: usize, f: impl Fn(Vec2) -> f32 + Sync) -> SpectralMask {
        let mut data = vec![0.0f32; (width / 2 + 1) * height];
        data.par_chunks_mut(height)
            .enumerate()
            .for_each(|(kx, col)| {
                let fx = kx as f32 / width as f32;
                for (ky, v) in col.iter_mut().enumerate() {
                    *v = f(Vec2::new(fx, bin_frequency(ky, height)));
                }
            });
        SpectralMask {
            width,
            height,
            data,
        }
    }

    /// The value at bin `(kx, ky)`.
    pub fn get(&self, kx: usize, ky: usize) -> f32 {
        self.data[kx * self.height + ky]
    }

    /// Largest value.
    pub fn max(&self) -> f32 {
        self.data.iter().copied().fold(f32::NEG_INFINITY, f32::max)
    }

    /// Multiplies `spectrum` bin by bin by this mask.
    pub fn apply(&self, spectrum: &mut HalfSpectrum) {
        assert_eq!(
            (self.width, self.height),
            (spectrum.width, spectrum.height),
            "mask and spectrum sizes differ"
        );
        spectrum
            .data
            .par_chunks_mut(1 << 12)
            .zip(self.data.par_chunks(1 << 12))
            .for_each(|(s, m)| s.iter_mut().zip(m).for_each(|(s, &m)| *s *= m));
    }

    /// The smallest range of columns `kx` outside which the mask is exactly zero (empty
    /// when it is zero everywhere).
    pub fn active_columns(&self) -> Range<usize> {
        let h = self.height;
        let active = |kx: &usize| self.data[kx * h..(kx + 1) * h].iter().any(|&v| v != 0.0);
        let columns = self.width / 2 + 1;
        match (0..columns).find(active) {
            None => 0..0,
            Some(first) => first..(0..columns).rev().find(active).unwrap_or(first) + 1,
        }
    }

    /// Sets to zero the values whose magnitude is below `relative` times the largest
    /// magnitude (e.g. `1e-9`: far below f32 resolution), so that [`super::fft::Fft2::filter_real`] can
    /// skip the columns of a Gaussian's far tails.
    pub fn flush_below(&mut self, relative: f32) {
        let max = self.data.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        let cut = relative * max;
        self.data
            .iter_mut()
            .filter(|v| v.abs() < cut)
            .for_each(|v| *v = 0.0);
    }

    /// A 0/1 mask: 1 where this mask is `>= threshold`.
    pub fn threshold(&self, threshold: f32) -> SpectralMask {
        SpectralMask {
            width: self.width,
            height: self.height,
            data: self
                .data
                .iter()
                .map(|&v| if v >= threshold { 1.0 } else { 0.0 })
                .collect(),
        }
    }
}

/// A full power spectrum (or any real function on the full DFT grid), row-major, DC at
/// `(0, 0)` (not shifted).
#[derive(Clone, Debug, PartialEq)]
pub struct PowerSpectrum {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

/// A local maximum of a [`PowerSpectrum`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Peak {
    /// Where it is, cycles per pixel.
    pub frequency: Vec2,
    /// The (smoothed) value there.
    pub value: f32,
}

impl PowerSpectrum {
    /// The frequency (cycles per pixel) of bin `(kx, ky)`.
    pub fn frequency(&self, kx: usize, ky: usize) -> Vec2 {
        Vec2::new(
            bin_frequency(kx, self.width),
            bin_frequency(ky, self.height),
        )
    }

    /// The value at bin `(kx, ky)`.
    pub fn get(&self, kx: usize, ky: usize) -> f32 {
        self.data[ky * self.width + kx]
    }

    /// Sum of the values whose frequency satisfies `select`.
    pub fn sum_where(&self, select: impl Fn(Vec2) -> bool) -> f64 {
        let mut total = 0.0;
        for ky in 0..self.height {
            for kx in 0..self.width {
                if select(self.frequency(kx, ky)) {
                    total += self.get(kx, ky) as f64;
                }
            }
        }
        total
    }

    /// Power-weighted mean frequency and standard deviation (per axis, averaged) of the bins
    /// whose frequency satisfies `select`; `None` when they hold no power.
    pub fn centroid_where(&self, select: impl Fn(Vec2) -> bool) -> Option<(Vec2, f32)> {
        let (mut sw, mut sf, mut sf2) = (0.0f64, [0.0f64; 2], 0.0f64);
        for ky in 0..self.height {
            for kx in 0..self.width {
                let f = self.frequency(kx, ky);
                if select(f) {
                    let p = self.get(kx, ky) as f64;
                    sw += p;
                    sf[0] += p * f.x as f64;
                    sf[1] += p * f.y as f64;
                    sf2 += p * f.length_squared() as f64;
                }
            }
        }
        if sw <= 0.0 {
            return None;
        }
        let c = [sf[0] / sw, sf[1] / sw];
        let var = (sf2 / sw - c[0] * c[0] - c[1] * c[1]).max(0.0) / 2.0;
        Some((Vec2::new(c[0] as f32, c[1] as f32), var.sqrt() as f32))
    }

    /// The spectrum blurred by a periodic Gaussian of `sigma` bins (to find lobes in a noisy
    /// periodogram); `sigma <= 0` returns a copy.
    pub fn smoothed(&self, sigma: f32) -> PowerSpectrum {
        let field = Field {
            width: self.width,
            height: self.height,
            data: self.data.clone(),
        };
        PowerSpectrum {
            width: self.width,
            height: self.height,
            data: field.gaussian_blur(sigma, Edges::Wrap).data,
        }
    }

    /// Up to `count` strict local maxima (3x3, periodic), strongest first, at least
    /// `separation` cycles per pixel apart (weaker maxima closer to a stronger one are
    /// dropped), among the bins whose frequency satisfies `select`.
    pub fn peaks(&self, count: usize, separation: f32, select: impl Fn(Vec2) -> bool) -> Vec<Peak> {
        let (w, h) = (self.width, self.height);
        let mut candidates = Vec::new();
        for ky in 0..h {
            for kx in 0..w {
                let v = self.get(kx, ky);
                let f = self.frequency(kx, ky);
                if !select(f) {
                    continue;
                }
                let mut is_max = true;
                'n: for dy in [h - 1, 0, 1] {
                    for dx in [w - 1, 0, 1] {
                        if (dx, dy) != (0, 0) && self.get((kx + dx) % w, (ky + dy) % h) >= v {
                            is_max = false;
                            break 'n;
                        }
                    }
                }
                if is_max {
                    candidates.push(Peak {
                        frequency: f,
                        value: v,
                    });
                }
            }
        }
        candidates.sort_by(|a, b| b.value.total_cmp(&a.value));
        let mut out: Vec<Peak> = Vec::new();
        for c in candidates {
            if out.len() == count {
                break;
            }
            if out
                .iter()
                .all(|p| (p.frequency - c.frequency).length() >= separation)
            {
                out.push(c);
            }
        }
        out
    }

    /// The spectrum with DC moved to the centre (for display).
    pub fn shifted(&self) -> PowerSpectrum {
        let (w, h) = (self.width, self.height);
        let mut data = vec![0.0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                data[((y + h / 2) % h) * w + (x + w / 2) % w] = self.get(x, y);
            }
        }
        PowerSpectrum {
            width: w,
            height: h,
            data,
        }
    }
}
