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

use std::f32::consts::{FRAC_PI_2, PI};
use std::path::Path;

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::field::Field;
use crate::fourier::fft::Complex32;
use crate::fourier::variance::{filter, gaussian_filter};
use crate::fourier::{
    Fft2, RenormConfig, RenormMode, Renormalized, Renormalizer, SpectralMask, amplitude,
    contrast_field, renormalize_with_amplitude, synthesize,
};
use crate::hash::pcg;
use crate::lut::Lut;
use crate::spectrum::{Lobe, Spectrum};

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

// ---------------------------------------------------------------- maps

/// A scalar map over the image: an orientation (radians), a frequency (cycles per pixel),
/// a contrast, a dominance weight...
pub enum Map<'a> {
    /// The same value everywhere.
    Constant(f32),
    /// An image (any size: stretched over the output with bilinear filtering).
    Field(&'a Field),
    /// A closure of the pixel coordinates `(x, y)` (column, row; `y` down).
    Function(&'a (dyn Fn(f32, f32) -> f32 + Sync)),
}

impl Map<'_> {
    /// The map sampled on a `width x height` grid.
    pub fn render(&self, width: usize, height: usize) -> Field {
        match self {
            Map::Constant(v) => Field {
                width,
                height,
                data: vec![*v; width * height],
            },
            Map::Field(f) => resample(f, width, height),
            Map::Function(f) => Field {
                width,
                height,
                data: (0..width * height)
                    .into_par_iter()
                    .map(|i| f((i % width) as f32, (i / width) as f32))
                    .collect(),
            },
        }
    }
}

/// Bilinear resampling of `field` to `width x height` (pixel centres aligned, edges clamped);
/// a copy when the size already matches.
pub fn resample(field: &Field, width: usize, height: usize) -> Field {
    if (field.width, field.height) == (width, height) {
        return field.clone();
    }
    let (sw, sh) = (field.width as f32, field.height as f32);
    let data = (0..width * height)
        .into_par_iter()
        .map(|i| {
            let u = ((i % width) as f32 + 0.5) * sw / width as f32 - 0.5;
            let v = ((i / width) as f32 + 0.5) * sh / height as f32 - 0.5;
            let u = u.clamp(0.0, sw - 1.0);
            let v = v.clamp(0.0, sh - 1.0);
            let (x0, y0) = (u.floor() as usize, v.floor() as usize);
            let (x1, y1) = (
                (x0 + 1).min(field.width - 1),
                (y0 + 1).min(field.height - 1),
            );
            let (tx, ty) = (u - x0 as f32, v - y0 as f32);
            let a = field.get(x0, y0) * (1.0 - tx) + field.get(x1, y0) * tx;
            let b = field.get(x0, y1) * (1.0 - tx) + field.get(x1, y1) * tx;
            a * (1.0 - ty) + b * ty
        })
        .collect();
    Field {
        width,
        height,
        data,
    }
}

/// Reads an image (PNG, JPEG) as luma in `[0, 1]`, resampled to `width x height`.
pub fn read_map(path: &Path, width: usize, height: usize) -> Result<Field> {
    Ok(resample(&crate::image_io::read_gray(path)?, width, height))
}

// ---------------------------------------------------------------- total normalization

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

// ---------------------------------------------------------------- Fig. 11: spots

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

// ---------------------------------------------------------------- Fig. 12: varying noise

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
pub fn reaction_diffusion(noise: &VaryingNoise, pattern_size: f32, passes: usize) -> Result<Field> {
    positive("pattern size", pattern_size)?;
    let scales: Vec<(f32, Field)> = noise
        .frequency_weights
        .iter()
        .map(|(f, w)| (pattern_size / f, w.clone()))
        .collect();
    total_normalize_varying(&noise.field, &scales, passes)
}

// ---------------------------------------------------------------- Fig. 13: content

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

// ---------------------------------------------------------------- Fig. 16a: contrast map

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

// ---------------------------------------------------------------- Fig. 16b, c: dominance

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

// ---------------------------------------------------------------- Fig. 17: layers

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

// ---------------------------------------------------------------- Fig. 1f: heights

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

/// The band-pass projection of `field` onto an amplitude spectrum (its spectrum multiplied
/// by `amplitude`): what of a drawing lies inside a noise's band (for measurements).
pub fn band_pass(field: &Field, amplitude: &SpectralMask) -> Result<Field> {
    filter(field, amplitude)
}

/// The local energy (Gaussian window of `sigma` pixels) of `field` filtered by `amplitude`:
/// how much of a given lobe is present where (for measurements). With an amplitude spectrum
/// the energy is weighted towards the lobe's centre; pass `amplitude.threshold(cut)` for the
/// plain energy inside the band (what the renormalization of that band makes stationary).
pub fn local_band_energy(field: &Field, amplitude: &SpectralMask, sigma: f32) -> Result<Field> {
    let b = band_pass(field, amplitude)?;
    let sq = map_values(&b, |v| v * v);
    gaussian_filter(&sq, sigma)
}

/// Pearson correlation of two fields of the same size.
pub fn correlation(a: &Field, b: &Field) -> Result<f64> {
    same_size(a, b, "correlation")?;
    let (ma, mb) = (a.mean(), b.mean());
    let (mut sab, mut saa, mut sbb) = (0.0f64, 0.0f64, 0.0f64);
    for (&x, &y) in a.data.iter().zip(&b.data) {
        let (x, y) = (x as f64 - ma, y as f64 - mb);
        sab += x * y;
        saa += x * x;
        sbb += y * y;
    }
    Ok(if saa > 0.0 && sbb > 0.0 {
        sab / (saa * sbb).sqrt()
    } else {
        0.0
    })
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
