//! Renormalization of an image by its local contrast, exactly the loop of the seed's
//! Fig. 10, with FFT plans and buffers reused across iterations.
//!
//! One pass: subtract the mean, square, FFT, multiply by the filter (the low-pass of the
//! stationarity scale `L`, or a [`LobeFilter`]), inverse FFT, `abs`, `sqrt` gives the
//! contrast `C`; `C /= max C`; `gain = (minC + 1) / (minC + C)`; `im = mean + (im - mean)
//! gain`. Quality mode then reprofiles the spectrum: FFT of `im - mean`, multiply by the
//! footprint of the original spectrum (`K > 0`, or a smooth version), inverse FFT, rescale.
//!
//! The seed rescales to `[0, 1]` after each iteration; the loop is invariant to an affine
//! change of the image (the mean is subtracted and `C` is divided by its maximum), so here
//! the image is left unscaled between passes and standardized once at the end: the output
//! is `target_mean + target_contrast * im` with `im` at zero mean and unit std.
//! [`Field::to_unit_range`] gives the seed's `[0, 1]` rescale.
//!
//! Two shortcuts that change nothing beyond f32 rounding (tested): filter and footprint
//! values below `1e-9` of their maximum are set to zero and the spectrum columns where they
//! vanish are not transformed; with diagnostics off the gain is folded into the
//! reprofiling pass.

use std::ops::Range;

use rayon::prelude::*;

use super::fft::Fft2;
use super::lobes::LobeFilter;
use super::spectra::{HalfSpectrum, SpectralMask, column_multiplicity};
use super::synth::amplitude;
use super::variance::low_pass;
use crate::analysis::contrast_cv;
use crate::error::{Error, Result};
use crate::field::{self, Field};
use crate::spectrum::Spectrum;

/// Filter and footprint values below this fraction of their maximum are set to zero.
const FLUSH: f32 = 1e-9;

/// The footprint the spectrum is clamped to in quality mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Footprint {
    /// The seed's `Kernel > 0`: 1 where the amplitude `K` (max 1) is at least
    /// [`RenormConfig::footprint_cut`], 0 elsewhere.
    Binary,
    /// The smooth variant `1 - exp(-K / softness)` (`K` with max 1): 1 in the lobes' core,
    /// falling off like `K / softness` in their tails, no discontinuity.
    Smooth { softness: f32 },
}

/// Simple (one pass, Fig. 9b) or quality (passes with spectrum reprofiling, Fig. 9c).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RenormMode {
    /// One renormalization pass, no reprofiling.
    Simple,
    /// `iterations` passes, each followed by reprofiling onto `footprint`.
    Quality {
        iterations: usize,
        footprint: Footprint,
    },
}

/// The filter applied to the spectrum of variance to estimate the contrast.
#[derive(Clone, Debug, PartialEq)]
pub enum RenormFilter {
    /// The window of the stationarity scale: a Gaussian of std `1 / (2 pi L)` (seed's
    /// `LF_filter`, "keep only the central lobe").
    LowPass,
    /// A Gaussian low-pass of another scale `L'` pixels than the diagnostics window (std
    /// `1 / (2 pi L')`). A slightly smaller `L'` than the measurement window converges
    /// faster towards a flat contrast measured at `L` (see the tests).
    LowPassScale(f32),
    /// A lobe-selection filter (Fig. 14, 15).
    Lobes(LobeFilter),
}

/// Parameters of [`renormalize`].
#[derive(Clone, Debug, PartialEq)]
pub struct RenormConfig {
    /// Stationarity scale `L`: std, in pixels, of the Gaussian window (also the window of
    /// the contrast CV diagnostics).
    pub stationarity: f32,
    /// Simple or quality.
    pub mode: RenormMode,
    /// `minC` of the seed: the contrast floor relative to the maximum contrast (avoids
    /// dividing by 0). Default `1e-2`.
    pub min_contrast: f32,
    /// Mean of the output image. Default 0.
    pub target_mean: f32,
    /// Standard deviation of the output image. Default 1.
    pub target_contrast: f32,
    /// The filter of the spectrum of variance. Default [`RenormFilter::LowPass`].
    pub filter: RenormFilter,
    /// Where the binary footprint ends, and what "outside the footprint" means in the
    /// diagnostics: amplitude `K` (max 1) below this. Default `1e-3` (a Gaussian lobe's
    /// PSD below `1e-6` of its peak, beyond ~5.3 lobe widths).
    pub footprint_cut: f32,
    /// Measure the contrast CV after each pass (a direct Gaussian blur per pass: slow on
    /// big images) and the spectral energy outside the footprint. Default true.
    pub diagnostics: bool,
}

impl RenormConfig {
    /// Quality mode with 5 iterations and the binary footprint at stationarity scale `L`.
    pub fn new(stationarity: f32) -> RenormConfig {
        RenormConfig {
            stationarity,
            mode: RenormMode::Quality {
                iterations: crate::defaults::RENORM_ITERATIONS,
                footprint: Footprint::Binary,
            },
            min_contrast: crate::defaults::RENORM_MIN_CONTRAST,
            target_mean: 0.0,
            target_contrast: 1.0,
            filter: RenormFilter::LowPass,
            footprint_cut: 1e-3,
            diagnostics: true,
        }
    }

    fn validate(&self) -> Result<()> {
        let positive = |name: &str, v: f32| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::param(format!("{name} must be positive, got {v}")))
            }
        };
        positive("stationarity scale", self.stationarity)?;
        positive("min contrast", self.min_contrast)?;
        positive("footprint cut", self.footprint_cut)?;
        if let RenormFilter::LowPassScale(l) = self.filter {
            positive("low-pass scale", l)?;
        }
        if !self.target_mean.is_finite() || !self.target_contrast.is_finite() {
            return Err(Error::param("target mean and contrast must be finite"));
        }
        if let RenormMode::Quality {
            iterations,
            footprint,
        } = self.mode
        {
            if iterations == 0 {
                return Err(Error::param("quality mode needs at least one iteration"));
            }
            if let Footprint::Smooth { softness } = footprint {
                positive("footprint softness", softness)?;
            }
        }
        Ok(())
    }
}

/// What one pass measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IterationStats {
    /// CV of the local std (window `L`, [`contrast_cv`]) after the pass.
    pub contrast_cv: Option<f64>,
    /// The same right after the gain, before reprofiling (quality mode).
    pub contrast_cv_before_reprofiling: Option<f64>,
    /// Spectral energy outside the footprint over the total, right after the gain, before
    /// reprofiling (quality mode; after reprofiling it is 0 for the binary footprint).
    pub outside_before_reprofiling: Option<f64>,
    /// `min C / max C` of the pass's contrast field.
    pub contrast_ratio: f32,
}

/// The result of [`renormalize`].
#[derive(Clone, Debug, PartialEq)]
pub struct Renormalized {
    /// The renormalized image, mean `target_mean`, std `target_contrast`.
    pub image: Field,
    /// The contrast field `C = sqrt(|filtered (im - mean)^2|)` of the last pass divided by
    /// its maximum (the seed's `imC`): the last pass multiplied the image by
    /// `(minC + 1) / (minC + C)`.
    pub contrast: Field,
    /// Contrast CV of the input (window `L`), when diagnostics are on.
    pub initial_cv: Option<f64>,
    /// Spectral energy of the output outside the footprint over its total, when diagnostics
    /// are on and an amplitude spectrum was given.
    pub outside_energy: Option<f64>,
    /// One entry per pass.
    pub iterations: Vec<IterationStats>,
}

/// A reusable renormalizer for one image size: FFT plans, filter, footprint and every
/// working buffer are allocated once; [`Renormalizer::run`] allocates only its outputs (and,
/// with diagnostics, what the measurements need).
///
/// Each pass is two fused FFT filter passes ([`Fft2::filter_real_with`]), with every
/// elementwise step folded into them: the squaring into the first forward row pass, the
/// filter (footprint) multiplication into the column pass, `abs`/`sqrt` and the reductions
/// (max contrast, next mean) into the inverse row pass, and the gain into the second pass's
/// forward row pass (the gained image is never stored; with diagnostics on, or in simple
/// mode, it is, to be measured). The columns where the filter or the footprint vanish are
/// skipped. The image is standardized once, at the end (the loop is scale invariant).
///
/// Buffers of the image size alive during a run: the image, the contrast and a spare
/// buffer (f32), the FFT's two staging buffers (`width/2+1` columns of complex: one f32
/// image each), the filter, footprint and support masks (half-grid f32: half an image
/// each): 6.5 f32 images, 26 bytes per pixel, plus the outputs.
pub struct Renormalizer {
    width: usize,
    height: usize,
    config: RenormConfig,
    fft: Fft2,
    filter: SpectralMask,
    filter_columns: Range<usize>,
    footprint: Option<SpectralMask>,
    footprint_columns: Range<usize>,
    support: Option<SpectralMask>,
    im: Vec<f32>,
    energy: Vec<f32>,
    spare: Vec<f32>,
}

impl Renormalizer {
    /// Prepares the renormalization of `width x height` images. `amplitude` is the
    /// amplitude spectrum `K` (from [`super::synth::amplitude`]); quality mode needs it, and
    /// without it the outside-footprint diagnostics are skipped.
    pub fn new(
        width: usize,
        height: usize,
        amplitude: Option<&SpectralMask>,
        config: &RenormConfig,
    ) -> Result<Renormalizer> {
        config.validate()?;
        let fft = Fft2::new(width, height)?;
        if let Some(k) = amplitude
            && (k.width, k.height) != (width, height)
        {
            return Err(Error::param("amplitude spectrum and image sizes differ"));
        }
        let mut filter = match &config.filter {
            RenormFilter::LowPass => low_pass(width, height, config.stationarity),
            RenormFilter::LowPassScale(l) => low_pass(width, height, *l),
            RenormFilter::Lobes(lobes) => lobes.mask(width, height),
        };
        // Gaussian tails below 1e-9 are invisible in f32 results; dropping them lets the
        // filter pass skip most spectrum columns.
        filter.flush_below(FLUSH);
        let normalized = amplitude.map(|k| {
            let max = k.max();
            let scale = if max > 0.0 { 1.0 / max } else { 0.0 };
            SpectralMask {
                width,
                height,
                data: k.data.iter().map(|&v| v * scale).collect(),
            }
        });
        let support = normalized
            .as_ref()
            .map(|k| k.threshold(config.footprint_cut));
        let footprint = match config.mode {
            RenormMode::Simple => None,
            RenormMode::Quality { footprint, .. } => {
                let Some(k) = normalized.as_ref() else {
                    return Err(Error::param(
                        "quality mode needs the amplitude spectrum of the footprint",
                    ));
                };
                let mut mask = match footprint {
                    Footprint::Binary => support.clone().expect("support exists with K"),
                    Footprint::Smooth { softness } => SpectralMask {
                        width,
                        height,
                        data: k
                            .data
                            .iter()
                            .map(|&v| 1.0 - (-v / softness).exp())
                            .collect(),
                    },
                };
                // The seed reprofiles `im - mean`: the DC bin is always dropped.
                mask.data[0] = 0.0;
                mask.flush_below(FLUSH);
                Some(mask)
            }
        };
        Ok(Renormalizer {
            width,
            height,
            config: config.clone(),
            fft,
            filter_columns: filter.active_columns(),
            filter,
            footprint_columns: footprint
                .as_ref()
                .map_or(0..0, SpectralMask::active_columns),
            footprint,
            support,
            im: vec![0.0; width * height],
            energy: vec![0.0; width * height],
            spare: vec![0.0; width * height],
        })
    }

    /// Renormalizes `input` (any mean and scale).
    pub fn run(&mut self, input: &Field) -> Result<Renormalized> {
        let (w, h) = (self.width, self.height);
        if (input.width, input.height) != (w, h) {
            return Err(Error::param(format!(
                "renormalizer planned for {w}x{h}, got a {}x{} image",
                input.width, input.height
            )));
        }
        let (sum, finite) = input
            .data
            .par_chunks(1 << 14)
            .map(|c| {
                (
                    c.iter().map(|&v| v as f64).sum::<f64>(),
                    c.iter().all(|v| v.is_finite()),
                )
            })
            .reduce(|| (0.0, true), |a, b| (a.0 + b.0, a.1 && b.1));
        if !finite {
            return Err(Error::param("the image has non-finite values"));
        }
        let n = (w * h) as f64;
        let config = self.config.clone();
        let diagnostics = config.diagnostics;
        // Diagnostics only: the measure copies the image into a field of its own.
        let cv = |values: &[f32]| {
            diagnostics.then(|| {
                let field = Field {
                    width: w,
                    height: h,
                    data: values.to_vec(),
                };
                contrast_cv(&field, config.stationarity)
            })
        };
        let initial_cv = cv(&input.data);
        let passes = match config.mode {
            RenormMode::Simple => 1,
            RenormMode::Quality { iterations, .. } => iterations,
        };
        // Fused: the gain goes into the reprofiling pass and the first passes read the input
        // directly. Otherwise the image is copied and gained in place, to be measured.
        let fused = self.footprint.is_some() && !diagnostics;
        let Renormalizer {
            fft,
            filter,
            filter_columns,
            footprint,
            footprint_columns,
            support,
            im,
            energy,
            spare,
            ..
        } = self;
        if !fused {
            im.copy_from_slice(&input.data);
        }
        let mut on_input = fused;
        let mut mean = (sum / n) as f32;
        // Sum and sum of squares of `im` when the last pass measured them.
        let mut moments: Option<(f64, f64)> = None;
        let mut iterations = Vec::with_capacity(passes);
        let mut contrast = Vec::new();
        let min_rel = config.min_contrast;
        for pass in 0..passes {
            let source: &[f32] = if on_input { &input.data } else { im };
            // Renormalization: C = sqrt|IFFT(filter FFT((im - mean)^2))|.
            let m = mean;
            let c_stats = fft.filter_real_with(
                source,
                |_, row, dst| {
                    dst.iter_mut()
                        .zip(row)
                        .for_each(|(d, &v)| *d = (v - m) * (v - m))
                },
                filter_columns.clone(),
                |kx, col| {
                    let f = &filter.data[kx * h..(kx + 1) * h];
                    col.iter_mut().zip(f).for_each(|(c, &f)| *c *= f);
                    [0.0; 2]
                },
                energy,
                |v| v.abs().sqrt(),
            );
            let (min_c, max_c) = (c_stats.min, c_stats.max);
            let inv_max = if max_c > 0.0 { 1.0 / max_c } else { 0.0 };
            let contrast_ratio = min_c * inv_max;
            let gain =
                move |v: f32, c: f32| m + (v - m) * (min_rel + 1.0) / (min_rel + c * inv_max);
            if pass + 1 == passes {
                contrast = energy.par_iter().map(|&c| c * inv_max).collect();
            }
            let mut stats = IterationStats {
                contrast_cv: None,
                contrast_cv_before_reprofiling: None,
                outside_before_reprofiling: None,
                contrast_ratio,
            };
            let energy: &[f32] = energy;
            if !fused {
                im.par_chunks_mut(1 << 14)
                    .zip(energy.par_chunks(1 << 14))
                    .for_each(|(im, c)| im.iter_mut().zip(c).for_each(|(v, &c)| *v = gain(*v, c)));
            }
            if let Some(footprint) = footprint.as_ref() {
                stats.contrast_cv_before_reprofiling = cv(im);
                // Spectrum reprofiling: FFT(im - mean) (the footprint drops DC), clamp to the
                // footprint, IFFT; with diagnostics, measures the energy outside the support
                // on the way (so every column is transformed).
                let support = support.as_ref().filter(|_| diagnostics);
                let active = if support.is_some() {
                    0..w / 2 + 1
                } else {
                    footprint_columns.clone()
                };
                let source: &[f32] = if on_input { &input.data } else { im };
                let p_stats = fft.filter_real_with(
                    source,
                    |y, row, dst| {
                        if fused {
                            let c = &energy[y * w..(y + 1) * w];
                            for ((d, &v), &c) in dst.iter_mut().zip(row).zip(c) {
                                *d = gain(v, c);
                            }
                        } else {
                            dst.copy_from_slice(row);
                        }
                    },
                    active,
                    |kx, col| {
                        let mut sums = [0.0f64; 2];
                        if let Some(support) = support {
                            let mult = column_multiplicity(kx, w);
                            let sup = &support.data[kx * h..(kx + 1) * h];
                            for (ky, (c, &s)) in col.iter().zip(sup).enumerate() {
                                if kx == 0 && ky == 0 {
                                    continue;
                                }
                                let e = mult * c.norm_sqr() as f64;
                                sums[1] += e;
                                if s == 0.0 {
                                    sums[0] += e;
                                }
                            }
                        }
                        let f = &footprint.data[kx * h..(kx + 1) * h];
                        col.iter_mut().zip(f).for_each(|(c, &f)| *c *= f);
                        sums
                    },
                    spare,
                    |v| v,
                );
                std::mem::swap(im, spare);
                on_input = false;
                if support.is_some() {
                    let [outside, total] = p_stats.spectral;
                    stats.outside_before_reprofiling =
                        Some(if total > 0.0 { outside / total } else { 0.0 });
                }
                mean = (p_stats.sum / n) as f32;
                moments = Some((p_stats.sum, p_stats.sum_sq));
            } else {
                mean = field::mean(im) as f32;
                moments = None;
            }
            stats.contrast_cv = cv(im);
            iterations.push(stats);
        }
        let (s1, s2) = moments.unwrap_or_else(|| {
            im.par_chunks(1 << 14)
                .map(|c| {
                    c.iter().fold((0.0f64, 0.0f64), |(a, b), &v| {
                        (a + v as f64, b + (v as f64) * (v as f64))
                    })
                })
                .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1))
        });
        let m = s1 / n;
        let sd = (s2 / n - m * m).max(0.0).sqrt();
        let scale = if sd > 0.0 {
            (config.target_contrast as f64 / sd) as f32
        } else {
            0.0
        };
        let (m, tm) = (m as f32, config.target_mean);
        let image = Field {
            width: w,
            height: h,
            data: im.par_iter().map(|&v| tm + (v - m) * scale).collect(),
        };
        let outside_energy = match (support.as_ref(), diagnostics) {
            (Some(support), true) => {
                let mut spectrum = fft.make_spectrum();
                fft.forward(&image.data, &mut spectrum);
                spectrum.data[0] = Default::default();
                Some(outside_ratio(&spectrum, support))
            }
            _ => None,
        };
        Ok(Renormalized {
            image,
            contrast: Field {
                width: w,
                height: h,
                data: contrast,
            },
            initial_cv,
            outside_energy,
            iterations,
        })
    }
}

/// Energy of `spectrum` where `support` is 0, over its total energy (0 for a zero spectrum).
fn outside_ratio(spectrum: &HalfSpectrum, support: &SpectralMask) -> f64 {
    let h = spectrum.height;
    let (outside, total) = spectrum
        .data
        .par_chunks(h)
        .zip(support.data.par_chunks(h))
        .enumerate()
        .map(|(kx, (col, sup))| {
            let m = column_multiplicity(kx, spectrum.width);
            col.iter()
                .zip(sup)
                .fold((0.0f64, 0.0f64), |(o, t), (c, &s)| {
                    let e = m * c.norm_sqr() as f64;
                    (if s == 0.0 { o + e } else { o }, t + e)
                })
        })
        .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    if total > 0.0 { outside / total } else { 0.0 }
}

/// Renormalizes `field`, whose power spectrum is `spectrum` (for the footprint and the
/// diagnostics), with `config`.
pub fn renormalize(
    field: &Field,
    spectrum: &Spectrum,
    config: &RenormConfig,
) -> Result<Renormalized> {
    let k = amplitude(spectrum, field.width, field.height)?;
    Renormalizer::new(field.width, field.height, Some(&k), config)?.run(field)
}

/// Renormalizes `field` with an explicit amplitude spectrum `K` on its half grid (needed in
/// quality mode; `None` is allowed in simple mode).
pub fn renormalize_with_amplitude(
    field: &Field,
    amplitude: Option<&SpectralMask>,
    config: &RenormConfig,
) -> Result<Renormalized> {
    Renormalizer::new(field.width, field.height, amplitude, config)?.run(field)
}
