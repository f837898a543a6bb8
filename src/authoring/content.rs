//! Fig. 13: content constraints, the normalization of a drawing lerped with a noise, in one
//! call or iteration by iteration with a painting callback.

use rayon::prelude::*;

use super::{map_values, same_size, standardized};
use crate::error::{Error, Result};
use crate::field::Field;
use crate::fourier::{
    RenormConfig, RenormMode, Renormalized, Renormalizer, SpectralMask, renormalize_with_amplitude,
};

/// Fig. 13: normalization of `lerp(drawing, noise, w) = (1 - w) drawing + w noise`, both
/// standardized first (so `w = 0.5` is an equal-energy mix; `w = 1` is the noise alone).
/// `amplitude` is the noise's amplitude spectrum (the footprint of quality mode).
///
/// In quality mode the spectrum is clamped to the noise's footprint at every iteration: the
/// drawing survives through its part inside the band (its edges and strokes at the noise's
/// scale), which the renormalization raises to the common contrast, so drawn shapes appear
/// *made of* the noise's pattern and the contrast stays stationary. In simple mode the
/// drawing's low frequencies also survive (a brighter or darker patch of noise).
pub fn content_constraint(
    drawing: &Field,
    noise: &Field,
    weight: f32,
    amplitude: &SpectralMask,
    config: &RenormConfig,
) -> Result<Renormalized> {
    same_size(drawing, noise, "drawing and noise")?;
    if !(0.0..=1.0).contains(&weight) {
        return Err(Error::param(format!(
            "weight w must be in [0, 1], got {weight}"
        )));
    }
    let d = standardized(drawing);
    let n = standardized(noise);
    let mix = Field {
        width: n.width,
        height: n.height,
        data: d
            .data
            .par_iter()
            .zip(n.data.par_iter())
            .map(|(&d, &n)| (1.0 - weight) * d + weight * n)
            .collect(),
    };
    renormalize_with_amplitude(&mix, Some(amplitude), config)
}

/// The interactive variant of Fig. 13: the quality loop run one iteration at a time, with
/// `paint(iteration, image)` called before each iteration (it may draw into the image, as a
/// user painting over the noise during the loop). The image is standardized between
/// iterations. Returns the final image (mean and std of `config`).
pub fn renormalize_interactive(
    field: &Field,
    amplitude: &SpectralMask,
    config: &RenormConfig,
    mut paint: impl FnMut(usize, &mut Field),
) -> Result<Field> {
    let (iterations, footprint) = match config.mode {
        RenormMode::Quality {
            iterations,
            footprint,
        } => (iterations, footprint),
        RenormMode::Simple => (1, crate::fourier::Footprint::Binary),
    };
    let one = RenormConfig {
        mode: match config.mode {
            RenormMode::Simple => RenormMode::Simple,
            RenormMode::Quality { .. } => RenormMode::Quality {
                iterations: 1,
                footprint,
            },
        },
        target_mean: 0.0,
        target_contrast: 1.0,
        diagnostics: false,
        ..config.clone()
    };
    let mut r = Renormalizer::new(field.width, field.height, Some(amplitude), &one)?;
    let mut im = field.clone();
    for i in 0..iterations {
        paint(i, &mut im);
        if (im.width, im.height) != (field.width, field.height) {
            return Err(Error::param("the paint callback changed the image size"));
        }
        im = r.run(&im)?.image;
    }
    let (tm, tc) = (config.target_mean, config.target_contrast);
    Ok(map_values(&im, |v| tm + tc * v))
}

/// A smiley drawn with strokes `stroke` pixels wide (1 on the strokes, 0 elsewhere): the
/// drawing of the seed's Fig. 13, an input of [`content_constraint`].
pub fn smiley_drawing(size: usize, stroke: f32) -> Field {
    let s = size as f32;
    Field::from_fn(size, size, |x, y| {
        let (x, y) = (x as f32 + 0.5 - s / 2.0, y as f32 + 0.5 - s / 2.0);
        let r = (x * x + y * y).sqrt();
        let face = (r - 0.38 * s).abs() < stroke / 2.0;
        let eye = |ex: f32| ((x - ex).powi(2) + (y + 0.12 * s).powi(2)).sqrt() < 0.05 * s;
        let mouth = (r - 0.22 * s).abs() < stroke / 2.0 && y > 0.08 * s;
        if face || eye(-0.14 * s) || eye(0.14 * s) || mouth {
            1.0
        } else {
            0.0
        }
    })
}
