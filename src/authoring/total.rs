//! "Total" normalization with a spatially varying stationarity scale: the simple-mode passes
//! at small scales that the reaction-diffusion patterns build on.

use rayon::prelude::*;

use super::{positive, same_size, standardized};
use crate::error::{Error, Result};
use crate::field::Field;
use crate::fourier::contrast_field;

/// "Total" normalization (seed Fig. 7, third column; Fig. 12) with a spatially varying
/// stationarity scale: simple-mode renormalization passes at small scales `L` (about half a
/// wavelength, each wave divided by its own amplitude, saturating the dynamics). `scales` are
/// `(L_j, w_j)` pairs, the weights `w_j` a partition of unity over the image; each pass
/// estimates the contrast `C_j` at every `L_j` and divides by `sum_j w_j C_j` (the seed's
/// gain `(minC + 1) / (minC + C / max C)`, `minC = 1e-2`).
pub fn total_normalize_varying(
    field: &Field,
    scales: &[(f32, Field)],
    passes: usize,
) -> Result<Field> {
    if scales.is_empty() {
        return Err(Error::param(
            "varying normalization needs at least one scale",
        ));
    }
    if passes == 0 {
        return Err(Error::param("total normalization needs at least one pass"));
    }
    for (l, w) in scales {
        positive("stationarity scale", *l)?;
        same_size(field, w, "scale weight")?;
    }
    let min_c = 1e-2f32;
    let mut im = standardized(field);
    for _ in 0..passes {
        let mut c = vec![0.0f32; im.data.len()];
        for (l, w) in scales {
            if w.data.iter().all(|&v| v == 0.0) {
                continue;
            }
            let cj = contrast_field(&im, *l)?;
            c.par_iter_mut()
                .zip(cj.data.par_iter().zip(w.data.par_iter()))
                .for_each(|(c, (cj, w))| *c += w * cj);
        }
        let max = c.iter().copied().fold(0.0f32, f32::max);
        if max.is_nan() || max <= 0.0 {
            break;
        }
        let m = im.mean() as f32;
        im.data
            .par_iter_mut()
            .zip(c.par_iter())
            .for_each(|(v, &c)| *v = m + (*v - m) * (min_c + 1.0) / (min_c + c / max));
        im.standardize();
    }
    Ok(im)
}
