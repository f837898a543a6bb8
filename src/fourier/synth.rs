//! Random-phase Fourier synthesis (seed Fig. 10, first line):
//! `im = Re(IFFT(K exp(2 pi i U)))`, with `K = sqrt(PSD)` sampled on the FFT grid and `U`
//! uniform per bin from the crate's PCG hash, so a seed always gives the same image.
//!
//! `Re(IFFT(Z))` is the inverse of the Hermitian part `(Z(k) + conj(Z(-k))) / 2`, which is
//! what is built here on the half spectrum and sent through the complex-to-real inverse: the
//! output is real by construction and equals the seed's formula for the same `U`.

use std::f32::consts::{PI, TAU};

use glam::Vec2;
use rayon::prelude::*;
use rustfft::num_complex::Complex32;

use super::fft::Fft2;
use super::spectra::{HalfSpectrum, SpectralMask, bin_frequency};
use crate::error::{Error, Result};
use crate::field::Field;
use crate::hash::{pcg, stream, unit_float};
use crate::spectrum::{Lobe, PsdImage, Spectrum};

/// The power spectral density of `spectrum` as a function of frequency (cycles per
/// pixel), up to a constant factor.
///
/// Lobes are normalized 2D Gaussians of std `width` at `±center`, weighted by `weight`; a
/// ring is a radial Gaussian; a PSD image is bilinearly resampled (zero outside it, its
/// `bandwidth` is ignored: the image is taken as the PSD itself); a `Solid` spectrum is the
/// lobe pair at its frequency's `(x, y)`.
pub fn psd_function(spectrum: &Spectrum) -> Result<Box<dyn Fn(Vec2) -> f32 + Send + Sync>> {
    spectrum.compile()?; // validates every parameter
    Ok(match spectrum {
        Spectrum::Ring { frequency, width } => {
            let (f0, w) = (*frequency, *width);
            Box::new(move |f: Vec2| {
                let d = f.length() - f0;
                (-d * d / (2.0 * w * w)).exp()
            })
        }
        Spectrum::Image { psd, .. } => {
            let psd = psd.clone();
            Box::new(move |f: Vec2| sample_psd(&psd, f))
        }
        Spectrum::Solid { frequency, width } => lobe_psd(vec![Lobe {
            center: frequency.truncate(),
            width: *width,
            weight: 1.0,
        }]),
        _ => lobe_psd(spectrum.lobes().unwrap_or_default()),
    })
}

fn lobe_psd(lobes: Vec<Lobe>) -> Box<dyn Fn(Vec2) -> f32 + Send + Sync> {
    Box::new(move |f: Vec2| {
        lobes
            .iter()
            .map(|l| {
                let norm = l.weight / (2.0 * TAU * l.width * l.width);
                let s = -0.5 / (l.width * l.width);
                norm * ((s * (f - l.center).length_squared()).exp()
                    + (s * (f + l.center).length_squared()).exp())
            })
            .sum()
    })
}

/// Bilinear sample of a PSD image at frequency `f` (pixel `i` covers the frequencies of
/// `PsdImage`'s `[i, i + 1)` coordinates, as in its sampling table), zero outside.
fn sample_psd(psd: &PsdImage, f: Vec2) -> f32 {
    let (w, h) = (psd.image.width, psd.image.height);
    let half_w = w as f32 * 0.5;
    let half_h = h as f32 * 0.5;
    // Continuous pixel coordinates, pixel centres at integers.
    let u = f.x / psd.max_frequency * half_w + half_w - 0.5;
    let v = half_h - f.y / psd.max_frequency * half_h - 0.5;
    if !(u > -1.0 && v > -1.0 && u < w as f32 && v < h as f32) {
        return 0.0;
    }
    let (x0, y0) = (u.floor(), v.floor());
    let (tx, ty) = (u - x0, v - y0);
    let at = |x: f32, y: f32| -> f32 {
        if x < 0.0 || y < 0.0 || x >= w as f32 || y >= h as f32 {
            0.0
        } else {
            psd.image.get(x as usize, y as usize).max(0.0)
        }
    };
    (1.0 - ty) * ((1.0 - tx) * at(x0, y0) + tx * at(x0 + 1.0, y0))
        + ty * ((1.0 - tx) * at(x0, y0 + 1.0) + tx * at(x0 + 1.0, y0 + 1.0))
}

/// The amplitude spectrum `K = sqrt(PSD)` of `spectrum` on the half-spectrum grid of a
/// `width x height` field, scaled to a maximum of 1.
pub fn amplitude(spectrum: &Spectrum, width: usize, height: usize) -> Result<SpectralMask> {
    let psd = psd_function(spectrum)?;
    let mut k = SpectralMask::from_fn(width, height, |f| psd(f).max(0.0).sqrt());
    let max = k.max();
    if !(max > 0.0 && max.is_finite()) {
        return Err(Error::param(format!(
            "the spectrum has no energy on a {width}x{height} grid"
        )));
    }
    k.data.iter_mut().for_each(|v| *v /= max);
    Ok(k)
}

/// The uniform phase variable `U` of full-grid bin `(kx, ky)` for `seed`.
#[inline]
pub fn phase(seed: u32, width: usize, kx: usize, ky: usize) -> f32 {
    unit_float(stream(pcg(seed ^ 0x5eed_f00d), (ky * width + kx) as u32))
}

/// Random-phase synthesis from any amplitude function `k(f)` (cycles per pixel): real,
/// zero mean, unit standard deviation (all zeros when `k` vanishes on the grid).
pub fn synthesize_with(
    k: impl Fn(Vec2) -> f32 + Sync,
    width: usize,
    height: usize,
    seed: u32,
) -> Result<Field> {
    let mut fft = Fft2::new(width, height)?;
    let mut spectrum = HalfSpectrum::zeros(width, height);
    spectrum
        .data
        .par_chunks_mut(height)
        .enumerate()
        .for_each(|(kx, col)| {
            let mkx = (width - kx) % width;
            for (ky, z) in col.iter_mut().enumerate() {
                let mky = (height - ky) % height;
                let f = Vec2::new(bin_frequency(kx, width), bin_frequency(ky, height));
                let a = k(f) * 0.5;
                let b = k(-f) * 0.5;
                let pa = TAU * phase(seed, width, kx, ky);
                let pb = -TAU * phase(seed, width, mkx, mky);
                *z = Complex32::from_polar(a, pa) + Complex32::from_polar(b, pb);
            }
        });
    let mut field = Field::zeros(width, height);
    fft.inverse(&mut spectrum, &mut field.data);
    field.standardize();
    Ok(field)
}

/// Random-phase synthesis of a `width x height` field with power spectrum `spectrum`:
/// real, zero mean, unit standard deviation, deterministic per `seed`, any size.
pub fn synthesize(spectrum: &Spectrum, width: usize, height: usize, seed: u32) -> Result<Field> {
    let psd = psd_function(spectrum)?;
    let field = synthesize_with(|f| psd(f).max(0.0).sqrt(), width, height, seed)?;
    if field.data.iter().all(|&v| v == 0.0) {
        return Err(Error::param(format!(
            "the spectrum has no energy on a {width}x{height} grid"
        )));
    }
    Ok(field)
}

/// The seed's formula evaluated literally with a full complex inverse FFT,
/// `Re(IFFT(K exp(2 pi i U)))`, standardized: the reference [`synthesize_with`] must match.
pub fn synthesize_reference(
    k: impl Fn(Vec2) -> f32,
    width: usize,
    height: usize,
    seed: u32,
) -> Result<Field> {
    let mut fft = Fft2::new(width, height)?;
    let mut z: Vec<Complex32> = (0..width * height)
        .map(|i| {
            let (kx, ky) = (i % width, i / width);
            let f = Vec2::new(bin_frequency(kx, width), bin_frequency(ky, height));
            Complex32::from_polar(k(f), 2.0 * PI * phase(seed, width, kx, ky))
        })
        .collect();
    fft.complex_inverse(&mut z);
    let mut field = Field::from_vec(width, height, z.iter().map(|c| c.re).collect())?;
    field.standardize();
    Ok(field)
}
