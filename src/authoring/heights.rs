//! Fig. 1f: height maps relative to the local extrema, from the local amplitude (monogenic
//! signal) of a band-pass noise, and the height profiles designed on them.

use rayon::prelude::*;

use super::{map_values, smoothstep};
use crate::error::{Error, Result};
use crate::field::Field;
use crate::fourier::Complex32;
use crate::fourier::Fft2;
use crate::fourier::gaussian_filter;

/// The local amplitude (envelope) of a band-pass field: the modulus of its monogenic signal,
/// `A = sqrt(n^2 + R_x(n)^2 + R_y(n)^2)` with `R` the Riesz transform (multiplier
/// `-i f / |f|`), computed by FFT on the mean-removed field. For a narrow-band noise, `A` is
/// the height the local wave would reach at its crest; `n = A cos(phase)`.
pub fn local_amplitude(field: &Field) -> Result<Field> {
    let (w, h) = (field.width, field.height);
    let mut fft = Fft2::new(w, h)?;
    let m = field.mean() as f32;
    let centred: Vec<f32> = field.data.par_iter().map(|&v| v - m).collect();
    let mut spectrum = fft.make_spectrum();
    fft.forward(&centred, &mut spectrum);
    let mut rx = spectrum.clone();
    let mut ry = spectrum.clone();
    for kx in 0..spectrum.columns() {
        for ky in 0..h {
            let f = spectrum.frequency(kx, ky);
            let l = f.length();
            // The Nyquist bins are their own mirror: an odd multiplier must vanish there.
            let nyquist = (2 * kx == w) || (2 * ky == h);
            let (mx, my) = if l > 0.0 && !nyquist {
                (f.x / l, f.y / l)
            } else {
                (0.0, 0.0)
            };
            let i = kx * h + ky;
            rx.data[i] *= Complex32::new(0.0, -mx);
            ry.data[i] *= Complex32::new(0.0, -my);
        }
    }
    let mut bx = vec![0.0f32; w * h];
    let mut by = vec![0.0f32; w * h];
    fft.inverse(&mut rx, &mut bx);
    fft.inverse(&mut ry, &mut by);
    Ok(Field {
        width: w,
        height: h,
        data: centred
            .par_iter()
            .zip(bx.par_iter().zip(by.par_iter()))
            .map(|(&n, (&x, &y))| (n * n + x * x + y * y).sqrt())
            .collect(),
    })
}

/// Fig. 1f, a height map relative to the local extrema. Interpretation: the height is the
/// noise divided by its local amplitude ([`local_amplitude`], optionally smoothed by a
/// Gaussian of `smoothing` pixels, 0 for none), `h = n / A`, which is `cos(phase)`: every
/// local maximum reaches ~1 and every minimum ~-1 whatever the raw noise's local contrast.
/// This is the limit of the renormalization when the stationarity scale shrinks to the
/// wave itself (each wave saturates the dynamics, Fig. 7), done exactly with the envelope
/// instead of by iterating. A profile ([`height_profile`]) can then be designed relative to
/// the extrema: plateaus at 80 % of the crests, sharp ridges, terraces.
pub fn relative_height(field: &Field, smoothing: f32) -> Result<Field> {
    let mut a = local_amplitude(field)?;
    if smoothing > 0.0 {
        a = gaussian_filter(&a, smoothing)?;
    } else if smoothing < 0.0 || !smoothing.is_finite() {
        return Err(Error::param(format!(
            "amplitude smoothing must be >= 0, got {smoothing}"
        )));
    }
    let m = field.mean() as f32;
    let max_a = a.data.iter().copied().fold(0.0f32, f32::max);
    let floor = 1e-3 * max_a.max(f32::MIN_POSITIVE);
    Ok(Field {
        width: field.width,
        height: field.height,
        data: field
            .data
            .par_iter()
            .zip(a.data.par_iter())
            .map(|(&v, &a)| ((v - m) / a.max(floor)).clamp(-1.5, 1.5))
            .collect(),
    })
}

/// Applies a height profile `profile(h)` to a relative height map (values ~ in `[-1, 1]`).
pub fn height_profile(height: &Field, profile: impl Fn(f32) -> f32 + Sync) -> Field {
    map_values(height, profile)
}

/// A profile for [`height_profile`]: flat-topped plateaus from `level` (relative to the
/// crests at 1) with a smooth cliff of half-width `softness`, then the wave below.
pub fn plateaus(level: f32, softness: f32) -> impl Fn(f32) -> f32 + Sync {
    move |h| {
        let base = 0.25 * (h + 1.0);
        let top = smoothstep(level - softness, level + softness, h);
        base + top * (1.0 - base)
    }
}

/// A profile for [`height_profile`]: `steps` flat terraces between the troughs (-1) and the
/// crests (1), joined by smooth risers (`sharpness` in (0, 1], 1 = steepest): since every
/// crest is at 1, every hill gets the same number of terraces.
pub fn terraces(steps: usize, sharpness: f32) -> impl Fn(f32) -> f32 + Sync {
    let steps = steps.max(1) as f32;
    let k = sharpness.clamp(1e-3, 1.0);
    move |h| {
        let u = ((h.clamp(-1.0, 1.0) + 1.0) * 0.5) * steps;
        let base = u.floor().min(steps - 1.0);
        let t = u - base;
        // Flat for most of each step, a smoothstep riser at its end.
        let r = ((t - (1.0 - k)) / k).clamp(0.0, 1.0);
        (base + r * r * (3.0 - 2.0 * r)) / steps
    }
}
