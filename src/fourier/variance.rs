//! The spectrum of variance (seed Fig. 6, 8, 9f) and the local variance at a stationarity
//! scale, computed with FFTs (periodic borders), plus the theory of where the variance
//! spectrum of a lobe spectrum has its lobes.
//!
//! The window of the stationarity scale `L` is the normalized Gaussian of std `L` pixels,
//! `G_L(x) = exp(-|x|^2 / (2 L^2)) / (2 pi L^2)`, whose Fourier transform is
//! `exp(-2 pi^2 L^2 |f|^2)`: a Gaussian of std `1 / (2 pi L)` cycles per pixel, 1 at DC.

use std::f32::consts::PI;

use glam::Vec2;
use rayon::prelude::*;

use super::fft::Fft2;
use super::spectra::{PowerSpectrum, SpectralMask};
use crate::error::{Error, Result};
use crate::field::{Field, mean};
use crate::spectrum::Lobe;

/// The transfer function of the window `G_L` at frequency `f`: `exp(-2 pi^2 L^2 |f|^2)`.
#[inline]
pub fn low_pass_value(f: Vec2, stationarity: f32) -> f32 {
    (-2.0 * PI * PI * stationarity * stationarity * f.length_squared()).exp()
}

/// Std, in cycles per pixel, of the low-pass of stationarity scale `L`: `1 / (2 pi L)`.
pub fn low_pass_width(stationarity: f32) -> f32 {
    1.0 / (2.0 * PI * stationarity)
}

/// The low-pass filter of stationarity scale `L` pixels on a `width x height` grid.
pub fn low_pass(width: usize, height: usize, stationarity: f32) -> SpectralMask {
    SpectralMask::from_fn(width, height, |f| low_pass_value(f, stationarity))
}

/// The periodogram `|FFT(im)|^2` of a field (full grid, DC at `(0, 0)`, unnormalized).
pub fn power_spectrum(field: &Field) -> Result<PowerSpectrum> {
    let mut fft = Fft2::new(field.width, field.height)?;
    let mut s = fft.make_spectrum();
    fft.forward(&field.data, &mut s);
    Ok(s.power())
}

/// `(im - mean)^2`, the instantaneous energy whose spectrum is the spectrum of variance.
pub fn squared_deviation(field: &Field) -> Field {
    let m = mean(&field.data) as f32;
    Field {
        width: field.width,
        height: field.height,
        data: field.data.par_iter().map(|&v| (v - m) * (v - m)).collect(),
    }
}

/// The spectrum of variance `|FFT((im - mean)^2)|^2` (full grid, DC at `(0, 0)`).
pub fn variance_spectrum(field: &Field) -> Result<PowerSpectrum> {
    power_spectrum(&squared_deviation(field))
}

/// Periodic convolution of `field` by the Gaussian window of std `sigma` pixels, via FFT.
pub fn gaussian_filter(field: &Field, sigma: f32) -> Result<Field> {
    filter(field, &low_pass(field.width, field.height, sigma))
}

/// Multiplies the spectrum of `field` by `mask` and transforms back (periodic borders).
pub fn filter(field: &Field, mask: &SpectralMask) -> Result<Field> {
    if (mask.width, mask.height) != (field.width, field.height) {
        return Err(Error::param("filter and field sizes differ"));
    }
    let mut fft = Fft2::new(field.width, field.height)?;
    let mut out = Field::zeros(field.width, field.height);
    fft.filter_real(&field.data, |v| v, mask, &mut out.data, |v| v);
    Ok(out)
}

/// The local variance `V = G_L * (im - mean)^2` at stationarity scale `L` pixels.
pub fn local_variance(field: &Field, stationarity: f32) -> Result<Field> {
    gaussian_filter(&squared_deviation(field), stationarity)
}

/// The contrast field `C = sqrt(|V|)` (local standard deviation at scale `L`).
pub fn contrast_field(field: &Field, stationarity: f32) -> Result<Field> {
    let mut v = local_variance(field, stationarity)?;
    v.data.par_iter_mut().for_each(|x| *x = x.abs().sqrt());
    Ok(v)
}

/// Which product of two lobes of the signal's spectrum a variance lobe comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarianceLobeKind {
    /// `f_a - f_a` for every lobe: the low-frequency lobe at 0, the contrast oscillation.
    Central,
    /// `f_a + f_a`: at `±2 center` of lobe pair `lobe` (the squared carrier).
    Harmonic { lobe: usize },
    /// `±center_a ± center_b` for two different lobe pairs `a < b`: their beats.
    Interference { a: usize, b: usize },
}

/// One lobe of the spectrum of variance predicted for a lobe spectrum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VarianceLobe {
    /// Where it is, cycles per unit.
    pub center: Vec2,
    /// Its std: `sqrt(w_a^2 + w_b^2)` for Gaussian lobes of stds `w_a`, `w_b` (the
    /// weight-averaged RMS for the merged central lobe).
    pub width: f32,
    /// Its relative energy in the expected variance spectrum (`2 S * S`, without the DC
    /// spike of the mean variance): products of the lobes' weights.
    pub weight: f32,
    /// Where it comes from.
    pub kind: VarianceLobeKind,
}

/// The lobes of the spectrum of variance of a Gaussian noise whose PSD is the lobe pairs
/// `lobes` (each at `±center`): the expected spectrum of `n^2` is the auto-convolution of the
/// PSD, so there is one lobe at `s_i + s_j` for every pair of signed lobes `s = ±center`.
/// Opposite lobes give the central lobe (all merged into one at 0), a lobe with itself gives
/// a harmonic at `±2 center`, and two different lobe pairs give four interference lobes at
/// `±(c_a - c_b)` and `±(c_a + c_b)`. For `n` lobe pairs: 1 central, `2 n` harmonic and
/// `2 n (n - 1)` interference lobes (9 for a quadri-lobe, seed Fig. 14).
pub fn variance_lobes(lobes: &[Lobe]) -> Vec<VarianceLobe> {
    // Signed lobes: (lobe index, center, width, weight of one of the two lobes).
    let signed: Vec<(usize, Vec2, f32, f32)> = lobes
        .iter()
        .enumerate()
        .flat_map(|(k, l)| {
            [
                (k, l.center, l.width, 0.5 * l.weight),
                (k, -l.center, l.width, 0.5 * l.weight),
            ]
        })
        .collect();
    let total: f32 = signed.iter().map(|s| s.3).sum();
    let mut out = Vec::new();
    let (mut cw, mut cw2) = (0.0f32, 0.0f32);
    for i in 0..signed.len() {
        for j in i..signed.len() {
            let (ka, ca, wa, ua) = signed[i];
            let (kb, cb, wb, ub) = signed[j];
            let weight = ua * ub * if i == j { 1.0 } else { 2.0 } / (total * total);
            let width2 = wa * wa + wb * wb;
            if ka == kb && i != j {
                cw += weight;
                cw2 += weight * width2;
            } else {
                out.push(VarianceLobe {
                    center: ca + cb,
                    width: width2.sqrt(),
                    weight,
                    kind: if i == j {
                        VarianceLobeKind::Harmonic { lobe: ka }
                    } else {
                        VarianceLobeKind::Interference { a: ka, b: kb }
                    },
                });
            }
        }
    }
    if cw > 0.0 {
        out.insert(
            0,
            VarianceLobe {
                center: Vec2::ZERO,
                width: (cw2 / cw).sqrt(),
                weight: cw,
                kind: VarianceLobeKind::Central,
            },
        );
    }
    out
}
