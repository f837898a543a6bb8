//! Fig. 11: points of even size and density from a LUT selecting the peaks of normalized blue
//! noise, and the measurements of the spots (connected components, statistics, local maxima).

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use super::{map_values, positive, smoothstep, standardized};
use crate::error::Result;
use crate::field::Field;
use crate::fourier::{RenormConfig, RenormMode, synthesize};
use crate::lut::Lut;
use crate::spectrum::Spectrum;

/// A LUT selecting the peaks: `0` below `threshold` standard deviations, `1` above, with a
/// smooth step of half-width `softness` (both in units of the field's std; the field is
/// standardized first). On normalized blue noise the result is a set of points (Fig. 11).
pub fn select_peaks(field: &Field, threshold: f32, softness: f32) -> Field {
    let v = standardized(field);
    let s = softness.max(0.0);
    map_values(&v, |x| smoothstep(threshold - s, threshold + s, x))
}

/// The colour LUT form of [`select_peaks`], for the crate's LUT coordinate
/// `t = 0.5 + contrast * v` (`v` in standard deviations): `background` below the threshold,
/// `spot` above.
pub fn peaks_lut(
    threshold: f32,
    softness: f32,
    contrast: f32,
    background: [u8; 3],
    spot: [u8; 3],
) -> Lut {
    let c = |p: [u8; 3]| Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32) / 255.0;
    let (bg, fg) = (c(background), c(spot));
    let k = contrast.max(1e-6);
    let s = softness.max(0.0);
    Lut::from_fn(move |t| bg.lerp(fg, smoothstep(threshold - s, threshold + s, (t - 0.5) / k)))
}

/// A connected spot of a mask.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spot {
    /// Pixels in the spot.
    pub area: usize,
    /// Its centre, pixels (in `[0, width) x [0, height)`, periodic).
    pub centroid: Vec2,
}

/// The 4-connected components of `mask > level`, the image taken as periodic (a spot
/// crossing a border is one spot), in scan order of their first pixel.
pub fn find_spots(mask: &Field, level: f32) -> Vec<Spot> {
    let (w, h) = (mask.width, mask.height);
    let mut seen = vec![false; w * h];
    let mut spots = Vec::new();
    let mut stack = Vec::new();
    for start in 0..w * h {
        if seen[start] || mask.data[start].is_nan() || mask.data[start] <= level {
            continue;
        }
        seen[start] = true;
        stack.push((start, 0i64, 0i64));
        let (sx, sy) = ((start % w) as f64, (start / w) as f64);
        let (mut area, mut ox, mut oy) = (0usize, 0.0f64, 0.0f64);
        while let Some((i, dx, dy)) = stack.pop() {
            area += 1;
            ox += dx as f64;
            oy += dy as f64;
            let (x, y) = (i % w, i / w);
            for (nx, ny, ddx, ddy) in [
                ((x + 1) % w, y, 1i64, 0i64),
                ((x + w - 1) % w, y, -1, 0),
                (x, (y + 1) % h, 0, 1),
                (x, (y + h - 1) % h, 0, -1),
            ] {
                let j = ny * w + nx;
                if !seen[j] && mask.data[j] > level {
                    seen[j] = true;
                    stack.push((j, dx + ddx, dy + ddy));
                }
            }
        }
        let cx = (sx + ox / area as f64).rem_euclid(w as f64);
        let cy = (sy + oy / area as f64).rem_euclid(h as f64);
        spots.push(Spot {
            area,
            centroid: Vec2::new(cx as f32, cy as f32),
        });
    }
    spots
}

/// Statistics of a set of spots.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotStats {
    pub count: usize,
    pub mean_area: f64,
    /// Coefficient of variation of the areas.
    pub area_cv: f64,
    /// Spots whose centre lies in each quadrant (top left, top right, bottom left, bottom
    /// right).
    pub quadrant_counts: [usize; 4],
    /// Coefficient of variation of the quadrant counts.
    pub quadrant_cv: f64,
}

fn cv(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = values.clone().count().max(1) as f64;
    let mean = values.clone().sum::<f64>() / n;
    let var = values.map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, if mean != 0.0 { var.sqrt() / mean } else { 0.0 })
}

/// Count, mean area, area CV and per-quadrant counts of `spots` in a `width x height` image.
pub fn spot_stats(spots: &[Spot], width: usize, height: usize) -> SpotStats {
    let mut quadrant_counts = [0usize; 4];
    for s in spots {
        let q = usize::from(s.centroid.x >= width as f32 / 2.0)
            + 2 * usize::from(s.centroid.y >= height as f32 / 2.0);
        quadrant_counts[q] += 1;
    }
    let (mean_area, area_cv) = cv(spots.iter().map(|s| s.area as f64));
    let (_, quadrant_cv) = cv(quadrant_counts.iter().map(|&c| c as f64));
    SpotStats {
        count: spots.len(),
        mean_area,
        area_cv,
        quadrant_counts,
        quadrant_cv,
    }
}

/// Spots per cell of a `cells x cells` grid over the image (by centre), row-major.
pub fn cell_counts(spots: &[Spot], width: usize, height: usize, cells: usize) -> Vec<usize> {
    let cells = cells.max(1);
    let mut counts = vec![0usize; cells * cells];
    for s in spots {
        let cx = ((s.centroid.x / width as f32 * cells as f32) as usize).min(cells - 1);
        let cy = ((s.centroid.y / height as f32 * cells as f32) as usize).min(cells - 1);
        counts[cy * cells + cx] += 1;
    }
    counts
}

/// Coefficient of variation of [`cell_counts`]: how evenly the spots cover the image.
pub fn density_cv(spots: &[Spot], width: usize, height: usize, cells: usize) -> f64 {
    cv(cell_counts(spots, width, height, cells)
        .iter()
        .map(|&c| c as f64))
    .1
}

/// The strict local maxima of `field` over a `(2 radius + 1)^2` neighbourhood (periodic):
/// `(x, y, value)`.
pub fn local_maxima(field: &Field, radius: usize) -> Vec<(usize, usize, f32)> {
    let (w, h) = (field.width, field.height);
    let r = radius.max(1) as i64;
    (0..w * h)
        .into_par_iter()
        .filter_map(|i| {
            let (x, y) = ((i % w) as i64, (i / w) as i64);
            let v = field.data[i];
            for dy in -r..=r {
                for dx in -r..=r {
                    if (dx, dy) == (0, 0) {
                        continue;
                    }
                    let xx = (x + dx).rem_euclid(w as i64) as usize;
                    let yy = (y + dy).rem_euclid(h as i64) as usize;
                    let u = field.data[yy * w + xx];
                    // Ties broken by scan order so plateaus give one maximum.
                    if u > v || (u == v && (dy, dx) < (0, 0)) {
                        return None;
                    }
                }
            }
            Some((x as usize, y as usize, v))
        })
        .collect()
}

/// The ingredients of Fig. 11: blue noise (a ring at `frequency`), its peaks before and
/// after normalization.
#[derive(Clone, Debug, PartialEq)]
pub struct BlueNoiseSpots {
    /// The raw noise, standardized.
    pub raw: Field,
    /// The normalized noise, standardized.
    pub normalized: Field,
    /// [`select_peaks`] of the raw noise.
    pub raw_spots: Field,
    /// [`select_peaks`] of the normalized noise.
    pub spots: Field,
}

/// Settings of [`blue_noise_spots`].
#[derive(Clone, Debug, PartialEq)]
pub struct SpotsConfig {
    /// Ring radius, cycles per pixel.
    pub frequency: f32,
    /// Ring width relative to the frequency.
    pub relative_width: f32,
    /// Stationarity scale of the normalization, in wavelengths. About 0.3 ("total"
    /// normalization, stationarity scale = spot size) makes every peak reach about the same
    /// height; 2 gives a stationary contrast whose peaks still vary like a Gaussian's.
    pub stationarity_wavelengths: f32,
    /// Normalization mode (quality reprofiling keeps the spots round).
    pub mode: RenormMode,
    /// Peak threshold, standard deviations.
    pub threshold: f32,
    /// Half-width of the threshold's smooth step, standard deviations.
    pub softness: f32,
    pub seed: u32,
}

impl Default for SpotsConfig {
    fn default() -> Self {
        SpotsConfig {
            frequency: 1.0 / 16.0,
            relative_width: 0.125,
            stationarity_wavelengths: 0.3,
            mode: RenormMode::Quality {
                iterations: 5,
                footprint: crate::fourier::Footprint::Binary,
            },
            threshold: 1.3,
            softness: 0.1,
            seed: 1,
        }
    }
}

/// Fig. 11: points obtained with a LUT selecting the peaks of blue noise, raw and
/// normalized at `stationarity_wavelengths / frequency` pixels.
pub fn blue_noise_spots(
    width: usize,
    height: usize,
    config: &SpotsConfig,
) -> Result<BlueNoiseSpots> {
    positive("frequency", config.frequency)?;
    positive("stationarity", config.stationarity_wavelengths)?;
    let spectrum = Spectrum::Ring {
        frequency: config.frequency,
        width: config.relative_width * config.frequency,
    };
    let raw = synthesize(&spectrum, width, height, config.seed)?;
    let renorm = RenormConfig {
        mode: config.mode,
        diagnostics: false,
        ..RenormConfig::new(config.stationarity_wavelengths / config.frequency)
    };
    let normalized = crate::fourier::renormalize(&raw, &spectrum, &renorm)?.image;
    Ok(BlueNoiseSpots {
        raw_spots: select_peaks(&raw, config.threshold, config.softness),
        spots: select_peaks(&normalized, config.threshold, config.softness),
        raw,
        normalized,
    })
}
