//! Measurements for the authoring features: the band-pass part of a field, its local energy in
//! a band, and the correlation of two fields.

use super::{map_values, same_size};
use crate::error::Result;
use crate::field::Field;
use crate::fourier::SpectralMask;
use crate::fourier::{filter, gaussian_filter};

/// The band-pass projection of `field` onto an amplitude spectrum (its spectrum multiplied
/// by `amplitude`): what of a drawing lies inside a noise's band (for measurements).
pub fn band_pass(field: &Field, amplitude: &SpectralMask) -> Result<Field> {
    filter(field, amplitude)
}

/// The local energy (Gaussian window of `sigma` pixels) of `field` filtered by `amplitude`:
/// how much of a given lobe is present where (for measurements). With an amplitude spectrum
/// the energy is weighted towards the lobe's centre; pass `amplitude.threshold(cut)` for the
/// plain energy inside the band (what the renormalization of that band makes stationary).
pub fn local_band_energy(field: &Field, amplitude: &SpectralMask, sigma: f32) -> Result<Field> {
    let b = band_pass(field, amplitude)?;
    let sq = map_values(&b, |v| v * v);
    gaussian_filter(&sq, sigma)
}

/// Pearson correlation of two fields of the same size.
pub fn correlation(a: &Field, b: &Field) -> Result<f64> {
    same_size(a, b, "correlation")?;
    let (ma, mb) = (a.mean(), b.mean());
    let (mut sab, mut saa, mut sbb) = (0.0f64, 0.0f64, 0.0f64);
    for (&x, &y) in a.data.iter().zip(&b.data) {
        let (x, y) = (x as f64 - ma, y as f64 - mb);
        sab += x * y;
        saa += x * x;
        sbb += y * y;
    }
    Ok(if saa > 0.0 && sbb > 0.0 {
        sab / (saa * sbb).sqrt()
    } else {
        0.0
    })
}
