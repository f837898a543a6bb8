//! Fig. 17: multiscale noise as one bi-lobe layer per lobe pair, normalized together or layer by
//! layer (which keeps the perceptual hierarchy of the scales).

use rayon::prelude::*;

use super::{layer_seed, map_values, positive, same_size, union_amplitude};
use crate::error::{Error, Result};
use crate::field::Field;
use crate::fourier::{
    RenormConfig, SpectralMask, amplitude, renormalize_with_amplitude, synthesize,
};
use crate::spectrum::{Lobe, Spectrum};

/// One layer of a multiscale noise.
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    /// The layer's noise (unit std).
    pub field: Field,
    /// Its amplitude spectrum (footprint).
    pub amplitude: SpectralMask,
    /// Its amplitude in the sum.
    pub weight: f32,
    /// Its own stationarity scale, pixels (used by [`normalize_layers_separately`]).
    pub stationarity: f32,
    /// Its dominant frequency, cycles per pixel.
    pub frequency: f32,
}

/// Splits a lobe spectrum into one bi-lobe layer per lobe pair, each synthesized
/// independently (unit std) with weight `sqrt(lobe weight / total)` (so the sum has the
/// spectrum's energy distribution) and stationarity `stationarity_wavelengths / |center|`.
pub fn bilobe_layers(
    spectrum: &Spectrum,
    width: usize,
    height: usize,
    seed: u32,
    stationarity_wavelengths: f32,
) -> Result<Vec<Layer>> {
    positive("stationarity", stationarity_wavelengths)?;
    let lobes = spectrum
        .lobes()
        .ok_or_else(|| Error::param("multiscale layers need a lobe spectrum"))?;
    spectrum.compile()?;
    let total: f32 = lobes.iter().map(|l| l.weight).sum();
    lobes
        .iter()
        .enumerate()
        .map(|(i, lobe)| {
            let s = Spectrum::Lobes(vec![Lobe {
                weight: 1.0,
                ..*lobe
            }]);
            let f = lobe.center.length();
            positive("lobe frequency", f)?;
            Ok(Layer {
                field: synthesize(&s, width, height, layer_seed(seed, i))?,
                amplitude: amplitude(&s, width, height)?,
                weight: (lobe.weight / total).sqrt(),
                stationarity: stationarity_wavelengths / f,
                frequency: f,
            })
        })
        .collect()
}

/// The plain weighted sum of the layers (no normalization): a realization of the full
/// spectrum.
pub fn sum_layers(layers: &[Layer]) -> Result<Field> {
    let first = layers
        .first()
        .ok_or_else(|| Error::param("no layer to sum"))?;
    let mut out = Field::zeros(first.field.width, first.field.height);
    for l in layers {
        same_size(&out, &l.field, "layers")?;
        out.data
            .par_iter_mut()
            .zip(l.field.data.par_iter())
            .for_each(|(o, &v)| *o += l.weight * v);
    }
    Ok(out)
}

/// Fig. 17 (left): the layers summed, then normalized together with `config` (footprint: the
/// union of the layers').
pub fn normalize_layers_together(layers: &[Layer], config: &RenormConfig) -> Result<Field> {
    let sum = sum_layers(layers)?;
    let amps: Vec<&SpectralMask> = layers.iter().map(|l| &l.amplitude).collect();
    let union = union_amplitude(&amps)?;
    Ok(renormalize_with_amplitude(&sum, Some(&union), config)?.image)
}

/// Fig. 17 (right): each layer normalized separately (with `config`, its stationarity scale
/// replaced by the layer's own), then summed with the layers' weights and standardized to
/// `config`'s mean and std. Each layer's share of the energy is then the same everywhere,
/// which keeps the perceptual hierarchy of the scales.
pub fn normalize_layers_separately(layers: &[Layer], config: &RenormConfig) -> Result<Field> {
    let mut normalized = Vec::with_capacity(layers.len());
    for l in layers {
        let c = RenormConfig {
            stationarity: l.stationarity,
            target_mean: 0.0,
            target_contrast: 1.0,
            ..config.clone()
        };
        normalized.push(Layer {
            field: renormalize_with_amplitude(&l.field, Some(&l.amplitude), &c)?.image,
            ..l.clone()
        });
    }
    let mut out = sum_layers(&normalized)?;
    out.standardize();
    let (tm, tc) = (config.target_mean, config.target_contrast);
    Ok(map_values(&out, |v| tm + tc * v))
}
