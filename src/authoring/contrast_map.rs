//! Fig. 16a: explicit contrast control, a normalized noise multiplied by a target contrast map.

use rayon::prelude::*;

use super::same_size;
use crate::error::Result;
use crate::field::Field;
use crate::fourier::{RenormConfig, SpectralMask, renormalize_with_amplitude};

/// Fig. 16a: explicit contrast control, `normalized * map`. The local standard deviation of
/// the output follows the map wherever the input's contrast is stationary and the map varies
/// slowly at the stationarity scale.
pub fn apply_contrast_map(normalized: &Field, map: &Field) -> Result<Field> {
    same_size(normalized, map, "contrast map")?;
    Ok(Field {
        width: map.width,
        height: map.height,
        data: normalized
            .data
            .par_iter()
            .zip(map.data.par_iter())
            .map(|(&v, &m)| v * m)
            .collect(),
    })
}

/// Fig. 16a end to end: renormalize `noise` with `config` (quality mode for a "totally"
/// stationary contrast, zero mean and unit std), then multiply by the target contrast map.
pub fn contrast_controlled(
    noise: &Field,
    amplitude: &SpectralMask,
    config: &RenormConfig,
    map: &Field,
) -> Result<Field> {
    same_size(noise, map, "contrast map")?;
    let config = RenormConfig {
        target_mean: 0.0,
        target_contrast: 1.0,
        ..config.clone()
    };
    let r = renormalize_with_amplitude(noise, Some(amplitude), &config)?;
    apply_contrast_map(&r.image, map)
}
