//! Fig. 12: spatially varying Gabor noise (orientation and frequency from maps) as a blend of
//! band-limited layers, and its total normalization into reaction-diffusion-like patterns.

use std::f32::consts::{FRAC_PI_2, PI};

use rayon::prelude::*;

use super::{Map, layer_seed, positive, total_normalize_varying};
use crate::error::{Error, Result};
use crate::field::Field;
use crate::fourier::synthesize;
use crate::spectrum::Spectrum;

/// What a spatially varying Gabor noise is made of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pattern {
    /// Bi-lobe layers: stripes whose orientation (and frequency) follow the maps.
    Stripes,
    /// Ring layers (blue noise): spots whose frequency follows the map; no orientation.
    Spots,
}

/// Settings of [`varying_gabor`].
#[derive(Clone, Debug, PartialEq)]
pub struct VaryingConfig {
    pub pattern: Pattern,
    /// Orientation layers over `[0, pi)` (stripes only).
    pub orientation_layers: usize,
    /// The frequency map is clamped to `[min, max]` cycles per pixel.
    pub frequency_range: (f32, f32),
    /// Frequency layers, geometrically spaced over the range (1 when min = max).
    pub frequency_layers: usize,
    /// Lobe width relative to the frequency.
    pub relative_width: f32,
    pub seed: u32,
}

impl Default for VaryingConfig {
    fn default() -> Self {
        VaryingConfig {
            pattern: Pattern::Stripes,
            orientation_layers: 8,
            frequency_range: (1.0 / 16.0, 1.0 / 16.0),
            frequency_layers: 1,
            relative_width: 0.125,
            seed: 1,
        }
    }
}

/// A spatially varying Gabor noise and its frequency partition.
#[derive(Clone, Debug, PartialEq)]
pub struct VaryingNoise {
    /// The noise: locally stationary, unit variance everywhere.
    pub field: Field,
    /// `(f_j, w_j)`: the frequency of each frequency layer and its weight over the image
    /// (a partition of unity), for [`total_normalize_varying`] at a scale per frequency.
    pub frequency_weights: Vec<(f32, Field)>,
}

/// Interpolation weights of `u` between integer nodes `0..n` as amplitude pairs: node `k`
/// gets `cos(pi/2 t)` and node `k + 1` gets `sin(pi/2 t)`, `t = u - k`, so the squared
/// weights sum to 1 (independent layers keep unit variance).
fn node_weights(u: f32, n: usize, periodic: bool) -> [(usize, f32); 2] {
    if n <= 1 {
        return [(0, 1.0), (0, 0.0)];
    }
    let (k, t) = if periodic {
        let u = u.rem_euclid(n as f32);
        let k = (u.floor() as usize).min(n - 1);
        (k, u - k as f32)
    } else {
        let u = u.clamp(0.0, (n - 1) as f32);
        let k = (u.floor() as usize).min(n - 2);
        (k, u - k as f32)
    };
    let next = if periodic { (k + 1) % n } else { k + 1 };
    [(k, (FRAC_PI_2 * t).cos()), (next, (FRAC_PI_2 * t).sin())]
}

/// A spatially varying Gabor noise (Fig. 12): the orientation (radians, modulo pi) and the
/// frequency (cycles per pixel) come from maps. It is synthesized in image space as a blend
/// of band-limited layers: `orientation_layers x frequency_layers` independent random-phase
/// noises, each a bi-lobe (or a ring, for [`Pattern::Spots`]) at one node orientation and
/// frequency, weighted per pixel by amplitude weights interpolating the map between the two
/// nearest nodes (squared weights summing to 1, so the variance is 1 everywhere). Where the
/// map is smooth over a few wavelengths the blend is locally a plain Gabor noise of the map's
/// orientation and frequency.
pub fn varying_gabor(
    width: usize,
    height: usize,
    orientation: &Map,
    frequency: &Map,
    config: &VaryingConfig,
) -> Result<VaryingNoise> {
    let (f_lo, f_hi) = config.frequency_range;
    positive("minimum frequency", f_lo)?;
    positive("maximum frequency", f_hi)?;
    positive("lobe width", config.relative_width)?;
    if f_hi < f_lo || f_hi > 0.5 {
        return Err(Error::param(format!(
            "frequency range [{f_lo}, {f_hi}] must be increasing and below 0.5 cycles per pixel"
        )));
    }
    let nf = if f_hi > f_lo {
        config.frequency_layers.max(2)
    } else {
        1
    };
    let no = match config.pattern {
        Pattern::Stripes => config.orientation_layers.max(1),
        Pattern::Spots => 1,
    };
    if no * nf > 256 {
        return Err(Error::param(format!(
            "{} layers is too many (at most 256)",
            no * nf
        )));
    }
    let node_freq = |j: usize| {
        if nf == 1 {
            f_lo
        } else {
            f_lo * (f_hi / f_lo).powf(j as f32 / (nf - 1) as f32)
        }
    };
    let theta = orientation.render(width, height);
    let freq = frequency.render(width, height);
    if theta.data.iter().chain(&freq.data).any(|v| !v.is_finite()) {
        return Err(Error::param(
            "orientation and frequency maps must be finite",
        ));
    }
    // Per-pixel amplitude weights of the frequency nodes and the orientation nodes.
    let log_ratio = if nf > 1 { (f_hi / f_lo).ln() } else { 1.0 };
    let fw: Vec<[(usize, f32); 2]> = freq
        .data
        .par_iter()
        .map(|&f| {
            let f = f.clamp(f_lo, f_hi);
            let u = if nf > 1 {
                (f / f_lo).ln() / log_ratio * (nf - 1) as f32
            } else {
                0.0
            };
            node_weights(u, nf, false)
        })
        .collect();
    let ow: Vec<[(usize, f32); 2]> = theta
        .data
        .par_iter()
        .map(|&t| node_weights(t / PI * no as f32, no, true))
        .collect();
    let mut field = Field::zeros(width, height);
    for j in 0..nf {
        for k in 0..no {
            let f = node_freq(j);
            let spectrum = match config.pattern {
                Pattern::Stripes => Spectrum::BiLobe {
                    frequency: f,
                    orientation: k as f32 * PI / no as f32,
                    width: config.relative_width * f,
                },
                Pattern::Spots => Spectrum::Ring {
                    frequency: f,
                    width: config.relative_width * f,
                },
            };
            let layer = synthesize(
                &spectrum,
                width,
                height,
                layer_seed(config.seed, j * no + k),
            )?;
            field
                .data
                .par_iter_mut()
                .zip(layer.data.par_iter())
                .zip(fw.par_iter().zip(ow.par_iter()))
                .for_each(|((out, &v), (fw, ow))| {
                    let a: f32 = fw.iter().filter(|n| n.0 == j).map(|n| n.1).sum();
                    let b: f32 = if no == 1 {
                        1.0
                    } else {
                        ow.iter().filter(|n| n.0 == k).map(|n| n.1).sum()
                    };
                    *out += a * b * v;
                });
        }
    }
    let frequency_weights = (0..nf)
        .map(|j| {
            let w = Field {
                width,
                height,
                data: fw
                    .par_iter()
                    .map(|n| {
                        let a: f32 = n.iter().filter(|n| n.0 == j).map(|n| n.1).sum();
                        a * a
                    })
                    .collect(),
            };
            (node_freq(j), w)
        })
        .collect();
    Ok(VaryingNoise {
        field,
        frequency_weights,
    })
}

/// Fig. 12: the reaction-diffusion-like field. Totally normalizes a varying noise with the
/// stationarity scale equal to the pattern size, `pattern_size` wavelengths of the local
/// frequency ([`total_normalize_varying`], `passes` simple passes, no spectrum reprofiling);
/// threshold the result with a LUT ([`Lut::stripes`] at 0.5, [`peaks_lut`] for spots).
///
/// [`Lut::stripes`]: crate::lut::Lut::stripes
/// [`peaks_lut`]: crate::authoring::peaks_lut
pub fn reaction_diffusion(noise: &VaryingNoise, pattern_size: f32, passes: usize) -> Result<Field> {
    positive("pattern size", pattern_size)?;
    let scales: Vec<(f32, Field)> = noise
        .frequency_weights
        .iter()
        .map(|(f, w)| (pattern_size / f, w.clone()))
        .collect();
    total_normalize_varying(&noise.field, &scales, passes)
}
