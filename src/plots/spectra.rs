//! Spectrum plots: power spectra, spectra of variance and theoretical PSDs on a log scale with
//! DC at the centre, filters overlaid on them, and circle outlines to mark frequencies.

use glam::Vec2;
use image::{Rgb, RgbImage};

use super::{mix, rgb_of};
use crate::error::{Error, Result};
use crate::field::Field;
use crate::fourier::power_spectrum;
use crate::fourier::psd_function;
use crate::fourier::{PowerSpectrum, variance_spectrum};
use crate::lut::Lut;
use crate::spectrum::Spectrum;

/// How a spectrum is drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct SpectrumPlot {
    /// Side of the square plot, pixels.
    pub size: u32,
    /// The plot spans `[-max_frequency, max_frequency]` on both axes, cycles per pixel
    /// (clamped to the Nyquist 0.5).
    pub max_frequency: f32,
    /// Log scale: `[max / 10^decades, max]` maps to `[0, 1]`.
    pub decades: f32,
    /// Colours, dark = no energy.
    pub lut: Lut,
    /// Zero the DC bin before scaling (the spectrum of variance has a huge DC spike, the
    /// squared mean variance, which is not a lobe).
    pub drop_dc: bool,
    /// Periodic Gaussian smoothing of the periodogram, in bins (0: none) to tame its speckle.
    pub smoothing: f32,
}

impl SpectrumPlot {
    /// A `size`-pixel plot up to `max_frequency`, 4 decades, gray, DC dropped, smoothed by
    /// one bin.
    pub fn new(size: u32, max_frequency: f32) -> SpectrumPlot {
        SpectrumPlot {
            size,
            max_frequency,
            decades: 4.0,
            lut: Lut::gray(),
            drop_dc: true,
            smoothing: 1.0,
        }
    }

    fn fmax(&self) -> f32 {
        self.max_frequency.clamp(1e-4, 0.5)
    }

    /// The frequency at the centre of plot pixel `(x, y)`.
    pub fn frequency(&self, x: f32, y: f32) -> Vec2 {
        let s = self.size as f32;
        let fmax = self.fmax();
        Vec2::new(
            ((x + 0.5) / s * 2.0 - 1.0) * fmax,
            (1.0 - (y + 0.5) / s * 2.0) * fmax,
        )
    }

    /// The plot position (pixel units, continuous) of frequency `f`.
    pub fn position(&self, f: Vec2) -> (f32, f32) {
        let s = self.size as f32;
        let fmax = self.fmax();
        (
            (f.x / fmax + 1.0) * 0.5 * s - 0.5,
            (1.0 - f.y / fmax) * 0.5 * s - 0.5,
        )
    }

    fn validate(&self) -> Result<()> {
        if self.size == 0 {
            return Err(Error::param("plot size must be positive"));
        }
        if !(self.max_frequency.is_finite() && self.max_frequency > 0.0) {
            return Err(Error::param(format!(
                "plot frequency range must be positive, got {}",
                self.max_frequency
            )));
        }
        if !(self.decades.is_finite() && self.decades > 0.0) {
            return Err(Error::param("plot decades must be positive"));
        }
        Ok(())
    }

    /// Maps `value` (with the plot's maximum `max`) to a colour on the log scale.
    fn colour(&self, value: f32, max: f32) -> Rgb<u8> {
        let t = if value > 0.0 && max > 0.0 {
            ((value / max).log10() / self.decades + 1.0).clamp(0.0, 1.0)
        } else {
            0.0
        };
        rgb_of(self.lut.sample(t))
    }
}

/// A power spectrum (full DFT grid, DC at `(0, 0)`, as [`power_spectrum`] returns it) drawn
/// on a log scale with DC at the centre. Each plot pixel shows the mean of the bins it
/// covers (or the nearest bin when zoomed in).
pub fn spectrum_image(spectrum: &PowerSpectrum, plot: &SpectrumPlot) -> Result<RgbImage> {
    plot.validate()?;
    let mut p = spectrum.clone();
    if plot.drop_dc && !p.data.is_empty() {
        p.data[0] = 0.0;
    }
    let p = p.smoothed(plot.smoothing);
    let (w, h) = (p.width as f32, p.height as f32);
    let s = plot.size as usize;
    // Bin range covered by plot pixel i along an axis of n bins.
    let bins = |i: usize, n: f32, flip: bool| -> (i64, i64) {
        let fmax = plot.fmax();
        let a = (i as f32 / s as f32 * 2.0 - 1.0) * fmax;
        let b = ((i + 1) as f32 / s as f32 * 2.0 - 1.0) * fmax;
        let (a, b) = if flip { (-b, -a) } else { (a, b) };
        let lo = (a * n).round() as i64;
        let hi = ((b * n).round() as i64 - 1).max(lo);
        (lo, hi)
    };
    let mut values = vec![0.0f32; s * s];
    for py in 0..s {
        let (y0, y1) = bins(py, h, true);
        for px in 0..s {
            let (x0, x1) = bins(px, w, false);
            let (mut acc, mut n) = (0.0f64, 0usize);
            for ky in y0..=y1 {
                for kx in x0..=x1 {
                    let (ix, iy) = (
                        kx.rem_euclid(p.width as i64) as usize,
                        ky.rem_euclid(p.height as i64) as usize,
                    );
                    acc += p.get(ix, iy) as f64;
                    n += 1;
                }
            }
            values[py * s + px] = (acc / n.max(1) as f64) as f32;
        }
    }
    let max = values.iter().copied().fold(0.0f32, f32::max);
    Ok(RgbImage::from_fn(plot.size, plot.size, |x, y| {
        plot.colour(values[y as usize * s + x as usize], max)
    }))
}

/// The power spectrum of `field` (its periodogram), drawn by [`spectrum_image`].
pub fn psd_plot(field: &Field, plot: &SpectrumPlot) -> Result<RgbImage> {
    spectrum_image(&power_spectrum(field)?, plot)
}

/// The spectrum of variance of `field` (power spectrum of `(field - mean)^2`), drawn by
/// [`spectrum_image`].
pub fn variance_spectrum_plot(field: &Field, plot: &SpectrumPlot) -> Result<RgbImage> {
    spectrum_image(&variance_spectrum(field)?, plot)
}

/// The theoretical PSD of `spectrum` (its smooth density, no realization noise), sampled at
/// the plot's pixel centres on its log scale: the "snippets" of the seed.
pub fn theoretical_psd_plot(spectrum: &Spectrum, plot: &SpectrumPlot) -> Result<RgbImage> {
    plot.validate()?;
    let psd = psd_function(spectrum)?;
    let s = plot.size as usize;
    let values: Vec<f32> = (0..s * s)
        .map(|i| psd(plot.frequency((i % s) as f32, (i / s) as f32)).max(0.0))
        .collect();
    let max = values.iter().copied().fold(0.0f32, f32::max);
    Ok(RgbImage::from_fn(plot.size, plot.size, |x, y| {
        plot.colour(values[y as usize * s + x as usize], max)
    }))
}

/// Overlays a frequency-domain filter (values in `[0, 1]`) on a spectrum plot: tints towards
/// `colour` in proportion to the filter and draws its `level` contour in `colour` (the red
/// filters of Fig. 14, 15; the green window of Fig. 6).
pub fn overlay_filter(
    image: &mut RgbImage,
    plot: &SpectrumPlot,
    filter: impl Fn(Vec2) -> f32,
    colour: Rgb<u8>,
    level: f32,
) {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let values: Vec<f32> = (0..w * h)
        .map(|i| filter(plot.frequency((i % w) as f32, (i / w) as f32)).clamp(0.0, 1.0))
        .collect();
    for y in 0..h {
        for x in 0..w {
            let v = values[y * w + x];
            let inside = v >= level;
            let edge = [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)]
                .iter()
                .any(|&(dx, dy)| {
                    let (xx, yy) = (x as i64 + dx, y as i64 + dy);
                    xx >= 0
                        && yy >= 0
                        && (xx as usize) < w
                        && (yy as usize) < h
                        && (values[yy as usize * w + xx as usize] >= level) != inside
                });
            let p = image.get_pixel_mut(x as u32, y as u32);
            *p = if edge && inside {
                colour
            } else {
                mix(*p, colour, 0.3 * v)
            };
        }
    }
}

/// Draws a circle outline of `radius` pixels centred at `(cx, cy)`, `thickness` pixels wide.
pub fn draw_circle(
    image: &mut RgbImage,
    cx: f32,
    cy: f32,
    radius: f32,
    thickness: f32,
    colour: Rgb<u8>,
) {
    let r1 = radius + thickness * 0.5;
    let r0 = (radius - thickness * 0.5).max(0.0);
    let (x0, x1) = ((cx - r1).floor().max(0.0) as u32, (cx + r1).ceil() as u32);
    let (y0, y1) = ((cy - r1).floor().max(0.0) as u32, (cy + r1).ceil() as u32);
    for y in y0..=y1.min(image.height().saturating_sub(1)) {
        for x in x0..=x1.min(image.width().saturating_sub(1)) {
            let d = ((x as f32 - cx).powi(2) + (y as f32 - cy).powi(2)).sqrt();
            if d >= r0 && d <= r1 {
                image.put_pixel(x, y, colour);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spectrum_plot_puts_a_lobe_where_its_frequency_is() {
        // A pure cosine at (8, 0) cycles per 64 pixels: peaks at +-1/8 on the x axis.
        let n = 64;
        let f = Field::from_fn(n, n, |x, _| (std::f32::consts::TAU * x as f32 / 8.0).cos());
        let mut plot = SpectrumPlot::new(65, 0.25);
        plot.smoothing = 0.0;
        let img = psd_plot(&f, &plot).unwrap();
        let (px, py) = plot.position(Vec2::new(0.125, 0.0));
        let bright = img.get_pixel(px.round() as u32, py.round() as u32).0[0];
        assert!(bright > 250, "{bright}");
        let (qx, qy) = plot.position(Vec2::new(0.0, 0.125));
        assert!(img.get_pixel(qx.round() as u32, qy.round() as u32).0[0] < 10);
    }
}
