//! Noise authoring with renormalized noise (seed Fig. 1b, d-f, 11, 12, 13, 16, 17): every
//! feature is a function on image-space [`Field`]s, lengths in pixels, frequencies in cycles
//! per pixel, periodic borders (the fields come from FFT synthesis).
//!
//! Once the contrast of a noise is stationary, its values mean the same thing everywhere,
//! so non-linear maps become predictable:
//! - [`select_peaks`], [`peaks_lut`]: a LUT selecting the peaks of normalized blue noise gives
//!   points of even size and density (Fig. 11); [`find_spots`] and [`spot_stats`] measure them.
//! - [`varying_gabor`] + [`reaction_diffusion`]: spatially varying orientation or frequency,
//!   totally normalized (stationarity scale = pattern size), thresholded: reaction-diffusion
//!   like stripes and spots (Fig. 12).
//! - [`content_constraint`], [`renormalize_interactive`]: normalization of
//!   `lerp(drawing, noise, w)` (Fig. 13).
//! - [`apply_contrast_map`], [`contrast_controlled`]: an explicit contrast map (Fig. 16a).
//! - [`lobe_dominance`]: which lobe dominates where, from a map (Fig. 16b, c).
//! - [`bilobe_layers`], [`normalize_layers_separately`], [`normalize_layers_together`]:
//!   multiscale layers keeping their hierarchy (Fig. 17).
//! - [`local_amplitude`], [`relative_height`], [`height_profile`]: height maps relative to
//!   the local extrema (Fig. 1f).
//! - [`total_normalize_varying`]: simple-mode passes at a small
//!   stationarity scale, the "total" normalization several features build on.

mod content;
mod contrast_map;
mod dominance;
mod heights;
mod maps;
mod measure;
mod multiscale;
mod spots;
mod total;
mod varying;

pub use content::{content_constraint, renormalize_interactive, smiley_drawing};
pub use contrast_map::{apply_contrast_map, contrast_controlled};
pub use dominance::{lobe_dominance, lobe_dominance_spectra, union_amplitude};
pub use heights::{height_profile, local_amplitude, plateaus, relative_height, terraces};
pub use maps::{Map, read_map, resample};
pub use measure::{band_pass, correlation, local_band_energy};
pub use multiscale::{
    Layer, bilobe_layers, normalize_layers_separately, normalize_layers_together, sum_layers,
};
pub use spots::{
    BlueNoiseSpots, Spot, SpotStats, SpotsConfig, blue_noise_spots, cell_counts, density_cv,
    find_spots, local_maxima, peaks_lut, select_peaks, spot_stats,
};
pub use total::total_normalize_varying;
pub use varying::{Pattern, VaryingConfig, VaryingNoise, reaction_diffusion, varying_gabor};

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::field::Field;
use crate::hash::pcg;

fn same_size(a: &Field, b: &Field, what: &str) -> Result<()> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(Error::param(format!(
            "{what}: sizes differ, {}x{} vs {}x{}",
            a.width, a.height, b.width, b.height
        )));
    }
    Ok(())
}

fn positive(name: &str, v: f32) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::param(format!("{name} must be positive, got {v}")))
    }
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    if e1 <= e0 {
        return if x >= e0 { 1.0 } else { 0.0 };
    }
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn standardized(field: &Field) -> Field {
    let mut f = field.clone();
    f.standardize();
    f
}

fn map_values(field: &Field, f: impl Fn(f32) -> f32 + Sync) -> Field {
    Field {
        width: field.width,
        height: field.height,
        data: field.data.par_iter().map(|&v| f(v)).collect(),
    }
}

/// A seed per layer, decorrelated from the user's.
fn layer_seed(seed: u32, layer: usize) -> u32 {
    pcg(seed ^ pcg(0x1a7e_5eed ^ layer as u32))
}
