//! Fig. 16b, c: which lobe dominates where, from a map: pre-normalized noises lerped by the map
//! and renormalized with the union of their footprints.

use rayon::prelude::*;

use super::{layer_seed, same_size};
use crate::error::{Error, Result};
use crate::field::Field;
use crate::fourier::{
    RenormConfig, SpectralMask, amplitude, renormalize_with_amplitude, synthesize,
};
use crate::spectrum::Spectrum;

/// The footprint of a sum of noises: the bin-wise maximum of amplitude spectra (each scaled
/// to a maximum of 1).
pub fn union_amplitude(parts: &[&SpectralMask]) -> Result<SpectralMask> {
    let first = parts
        .first()
        .ok_or_else(|| Error::param("no amplitude spectrum to combine"))?;
    let mut out = SpectralMask {
        width: first.width,
        height: first.height,
        data: vec![0.0; first.data.len()],
    };
    for k in parts {
        if (k.width, k.height) != (first.width, first.height) {
            return Err(Error::param("amplitude spectra of different sizes"));
        }
        let max = k.max();
        let s = if max > 0.0 { 1.0 / max } else { 0.0 };
        out.data
            .iter_mut()
            .zip(&k.data)
            .for_each(|(o, &v)| *o = o.max(v * s));
    }
    Ok(out)
}

/// Fig. 16b, c: explicit control of which lobe dominates where. Both noises are
/// pre-normalized separately (each with its own footprint, `config`), lerped by the
/// dominance map (`0`: `a` only, `1`: `b` only), and the mix is renormalized (footprint:
/// the union of both). Pre-normalizing makes the lerp mean the same thing everywhere: without
/// it, the lobes' own contrast oscillations would decide the dominance as much as the map.
pub fn lobe_dominance(
    a: &Field,
    amplitude_a: &SpectralMask,
    b: &Field,
    amplitude_b: &SpectralMask,
    dominance: &Field,
    config: &RenormConfig,
) -> Result<Field> {
    same_size(a, b, "dominance noises")?;
    same_size(a, dominance, "dominance map")?;
    let unit = RenormConfig {
        target_mean: 0.0,
        target_contrast: 1.0,
        ..config.clone()
    };
    let na = renormalize_with_amplitude(a, Some(amplitude_a), &unit)?.image;
    let nb = renormalize_with_amplitude(b, Some(amplitude_b), &unit)?.image;
    let mix = Field {
        width: a.width,
        height: a.height,
        data: na
            .data
            .par_iter()
            .zip(nb.data.par_iter())
            .zip(dominance.data.par_iter())
            .map(|((&x, &y), &d)| {
                let d = d.clamp(0.0, 1.0);
                (1.0 - d) * x + d * y
            })
            .collect(),
    };
    let union = union_amplitude(&[amplitude_a, amplitude_b])?;
    Ok(renormalize_with_amplitude(&mix, Some(&union), config)?.image)
}

/// [`lobe_dominance`] for two spectra: synthesizes both noises (seeds derived from `seed`).
pub fn lobe_dominance_spectra(
    spectrum_a: &Spectrum,
    spectrum_b: &Spectrum,
    dominance: &Field,
    config: &RenormConfig,
    seed: u32,
) -> Result<Field> {
    let (w, h) = (dominance.width, dominance.height);
    let a = synthesize(spectrum_a, w, h, layer_seed(seed, 0))?;
    let b = synthesize(spectrum_b, w, h, layer_seed(seed, 1))?;
    let ka = amplitude(spectrum_a, w, h)?;
    let kb = amplitude(spectrum_b, w, h)?;
    lobe_dominance(&a, &ka, &b, &kb, dominance, config)
}
