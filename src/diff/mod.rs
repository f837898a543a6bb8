//! Image comparison for regression diffs: NVIDIA's FLIP (LDR) metric through the `nv-flip`
//! crate, plus simple per-pixel statistics (mean and maximum absolute difference, RMSE, PSNR,
//! fraction of differing pixels). (The snapshot harness of the tests is `tests/common/snapshot.rs`.)
//!
//! FLIP always works on 8-bit sRGB; the simple statistics are computed at the precision of the
//! inputs (16-bit gray PNGs keep their 16 bits, see [`diff_files`]).

use std::fmt;
use std::path::Path;

use image::{DynamicImage, RgbImage};

use crate::{Error, Result};

/// A channel differing by more than this (in [0, 1] units) makes a pixel count as differing.
pub const DIFFERING_THRESHOLD: f64 = 2.0 / 255.0;

/// The result of comparing a test image against a reference.
///
/// FLIP values are per-pixel perceptual errors in [0, 1] (0: indistinguishable); the FLIP
/// percentiles are exact (nearest rank over all pixels), not FLIP's bucketed histogram. The
/// simple statistics are in [0, 1] units per channel sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiffReport {
    /// Mean FLIP error: the single number the FLIP authors recommend.
    pub flip_mean: f32,
    /// Largest FLIP error of any pixel.
    pub flip_max: f32,
    /// Median FLIP error.
    pub flip_p50: f32,
    /// 95th percentile of the FLIP error.
    pub flip_p95: f32,
    /// 99th percentile of the FLIP error.
    pub flip_p99: f32,
    /// Mean absolute difference over all channel samples, in [0, 1].
    pub mean_abs: f32,
    /// Largest absolute difference of any channel sample, in [0, 1].
    pub max_abs: f32,
    /// Root mean square difference over all channel samples, in [0, 1].
    pub rmse: f32,
    /// Peak signal-to-noise ratio `20 log10(1 / rmse)` in dB; infinite for identical images.
    pub psnr_db: f32,
    /// Fraction of pixels with any channel differing by more than 2/255.
    pub differing_pixels: f64,
    /// The same FLIP mean over the foreground only, when the images share a background:
    /// a colour all four corners of both images have. Foreground pixels are those where
    /// either image differs from it by more than 2/255 in a channel; a small object on a
    /// large background no longer hides its differences in the mean.
    pub foreground: Option<Foreground>,
    /// Largest difference of the alpha channels (an image without one is opaque), in
    /// [0, 1]: an opaque image and a transparent one with the same colours are not equal.
    pub alpha_max_abs: f32,
    pub width: u32,
    pub height: u32,
}

/// The foreground part of a [`DiffReport`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Foreground {
    /// Fraction of the pixels in the foreground.
    pub fraction: f64,
    /// Mean FLIP error over the foreground (0 when it is empty).
    pub flip_mean: f32,
}

impl fmt::Display for DiffReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}x{}: FLIP mean {:.4} p50 {:.4} p95 {:.4} p99 {:.4} max {:.4} | \
             |d| mean {:.5} max {:.4} | RMSE {:.5} PSNR {} | differing {:.3}%",
            self.width,
            self.height,
            self.flip_mean,
            self.flip_p50,
            self.flip_p95,
            self.flip_p99,
            self.flip_max,
            self.mean_abs,
            self.max_abs,
            self.rmse,
            if self.psnr_db.is_finite() {
                format!("{:.2} dB", self.psnr_db)
            } else {
                "inf dB".to_string()
            },
            self.differing_pixels * 100.0,
        )?;
        if let Some(fg) = self.foreground {
            write!(
                f,
                " | foreground {:.1}%: FLIP mean {:.4}",
                fg.fraction * 100.0,
                fg.flip_mean
            )?;
        }
        if self.alpha_max_abs > 0.0 {
            write!(f, " | alpha |d| max {:.4}", self.alpha_max_abs)?;
        }
        Ok(())
    }
}

/// Bounds a [`DiffReport`] must stay within. Every bound is inclusive; `None` is unbounded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    /// Largest allowed mean FLIP error (over the pixels `pixels` selects).
    pub flip_mean: f32,
    /// Which pixels `flip_mean` averages over.
    pub pixels: Pixels,
    /// Largest allowed FLIP error of any pixel.
    pub flip_max: Option<f32>,
    /// Largest allowed fraction of differing pixels (see [`DiffReport::differing_pixels`]).
    pub differing_pixels: Option<f64>,
}

impl Tolerance {
    /// A tolerance on the mean FLIP error only.
    pub fn flip_mean(flip_mean: f32) -> Self {
        Tolerance {
            flip_mean,
            pixels: Pixels::All,
            flip_max: None,
            differing_pixels: None,
        }
    }

    /// This tolerance with its FLIP mean over the foreground where the images have a
    /// background (over all pixels where they do not).
    pub fn over_foreground(self) -> Self {
        Tolerance {
            pixels: Pixels::Foreground,
            ..self
        }
    }

    /// This tolerance with a bound on the largest per-pixel FLIP error.
    pub fn with_flip_max(self, flip_max: f32) -> Self {
        Tolerance {
            flip_max: Some(flip_max),
            ..self
        }
    }

    /// This tolerance with a bound on the fraction of differing pixels.
    pub fn with_differing_pixels(self, fraction: f64) -> Self {
        Tolerance {
            differing_pixels: Some(fraction),
            ..self
        }
    }

    /// Rejects negative or non-finite bounds and fractions above 1.
    pub fn validate(&self) -> Result<()> {
        if !(self.flip_mean.is_finite() && self.flip_mean >= 0.0) {
            return Err(Error::param(format!(
                "FLIP mean threshold must be a finite number >= 0, got {}",
                self.flip_mean
            )));
        }
        if let Some(m) = self.flip_max
            && !(m.is_finite() && m >= 0.0)
        {
            return Err(Error::param(format!(
                "FLIP max threshold must be a finite number >= 0, got {m}"
            )));
        }
        if let Some(d) = self.differing_pixels
            && !(0.0..=1.0).contains(&d)
        {
            return Err(Error::param(format!(
                "differing-pixel fraction must be in [0, 1], got {d}"
            )));
        }
        Ok(())
    }
}

/// The pixels a FLIP mean bound applies to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Pixels {
    /// Every pixel.
    #[default]
    All,
    /// The foreground ([`DiffReport::foreground`]) when there is a background, else every
    /// pixel.
    Foreground,
}

impl Default for Tolerance {
    /// Mean FLIP error at most 0.05, nothing else bounded.
    fn default() -> Self {
        Tolerance::flip_mean(0.05)
    }
}

impl DiffReport {
    /// Whether every bound of `tolerance` holds.
    pub fn within(&self, tolerance: &Tolerance) -> bool {
        self.check(tolerance).is_ok()
    }

    /// `Ok` when every bound of `tolerance` holds, otherwise a message naming each bound that
    /// failed with the measured value. A NaN measurement fails its bound.
    pub fn check(&self, tolerance: &Tolerance) -> Result<(), String> {
        let mut failed = Vec::new();
        let (mean, over) = match (tolerance.pixels, self.foreground) {
            (Pixels::Foreground, Some(fg)) => (fg.flip_mean, " over the foreground"),
            _ => (self.flip_mean, ""),
        };
        if exceeds(mean, tolerance.flip_mean) {
            failed.push(format!(
                "FLIP mean{over} {mean:.5} > {}",
                tolerance.flip_mean
            ));
        }
        if let Some(max) = tolerance.flip_max
            && exceeds(self.flip_max, max)
        {
            failed.push(format!("FLIP max {:.5} > {max}", self.flip_max));
        }
        if let Some(frac) = tolerance.differing_pixels
            && exceeds(self.differing_pixels, frac)
        {
            failed.push(format!(
                "differing pixels {:.5} > {frac}",
                self.differing_pixels
            ));
        }
        // Colours compare as they are stored; transparency always counts.
        if exceeds(f64::from(self.alpha_max_abs), ALPHA_TOLERANCE) {
            failed.push(format!(
                "alpha differs by up to {:.4} (> 2/255)",
                self.alpha_max_abs
            ));
        }
        if failed.is_empty() {
            Ok(())
        } else {
            Err(failed.join("; "))
        }
    }
}

/// `value > bound`, or either is NaN.
fn exceeds<T: PartialOrd>(value: T, bound: T) -> bool {
    !matches!(
        value.partial_cmp(&bound),
        Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal)
    )
}

/// FLIP part of a report.
struct FlipStats {
    mean: f32,
    max: f32,
    p50: f32,
    p95: f32,
    p99: f32,
    foreground: Option<Foreground>,
}

/// The colour all four corners of both images share, if any.
fn shared_background(reference: &RgbImage, test: &RgbImage) -> Option<image::Rgb<u8>> {
    let (w, h) = reference.dimensions();
    let colour = *reference.get_pixel(0, 0);
    let corners = [(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1)];
    corners
        .iter()
        .all(|&(x, y)| *reference.get_pixel(x, y) == colour && *test.get_pixel(x, y) == colour)
        .then_some(colour)
}

/// Whether pixel `p` differs from `colour` by more than 2/255 in a channel.
fn differs_from(p: &image::Rgb<u8>, colour: &image::Rgb<u8>) -> bool {
    p.0.iter().zip(colour.0).any(|(&a, b)| a.abs_diff(b) > 2)
}

/// Simple per-sample statistics.
struct PixelStats {
    mean_abs: f64,
    max_abs: f64,
    rmse: f64,
    differing_pixels: f64,
}

fn check_sizes(reference: (u32, u32), test: (u32, u32)) -> Result<()> {
    if reference != test {
        return Err(Error::param(format!(
            "cannot compare images of different sizes: reference is {}x{}, test is {}x{}",
            reference.0, reference.1, test.0, test.1
        )));
    }
    if reference.0 == 0 || reference.1 == 0 {
        return Err(Error::param(format!(
            "cannot compare empty images ({}x{})",
            reference.0, reference.1
        )));
    }
    Ok(())
}

/// Nearest-rank percentile of sorted values, `p` in [0, 1].
fn percentile(sorted: &[f32], p: f64) -> f32 {
    let n = sorted.len();
    let rank = (p * n as f64).ceil() as usize;
    sorted[rank.clamp(1, n) - 1]
}

/// Runs FLIP (LDR, default pixels per degree) and returns its statistics and magma heat-map.
/// The images must have the same, non-zero size.
fn flip_rgb8(reference: &RgbImage, test: &RgbImage) -> (FlipStats, RgbImage) {
    let (w, h) = reference.dimensions();
    let r = nv_flip::FlipImageRgb8::with_data(w, h, reference.as_raw());
    let t = nv_flip::FlipImageRgb8::with_data(w, h, test.as_raw());
    let error_map = nv_flip::flip(r, t, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    let heat = error_map.apply_color_lut(&nv_flip::magma_lut());
    let heatmap = RgbImage::from_raw(heat.width(), heat.height(), heat.to_vec())
        .expect("FLIP heat-map has the size of its inputs");

    let mut values = error_map.to_vec();
    let mean = (values.iter().map(|&v| v as f64).sum::<f64>() / values.len() as f64) as f32;
    let foreground = shared_background(reference, test).map(|bg| {
        let (sum, count) = reference
            .pixels()
            .zip(test.pixels())
            .zip(&values)
            .filter(|((a, b), _)| differs_from(a, &bg) || differs_from(b, &bg))
            .fold((0.0f64, 0usize), |(s, n), (_, &v)| (s + v as f64, n + 1));
        Foreground {
            fraction: count as f64 / values.len() as f64,
            flip_mean: if count > 0 {
                (sum / count as f64) as f32
            } else {
                0.0
            },
        }
    });
    values.sort_unstable_by(f32::total_cmp);
    let stats = FlipStats {
        mean,
        max: *values.last().expect("non-empty image"),
        p50: percentile(&values, 0.50),
        p95: percentile(&values, 0.95),
        p99: percentile(&values, 0.99),
        foreground,
    };
    (stats, heatmap)
}

/// Statistics over interleaved samples with `channels` samples per pixel; `to_unit` maps a
/// sample to [0, 1].
fn pixel_stats<T: Copy>(
    reference: &[T],
    test: &[T],
    channels: usize,
    to_unit: impl Fn(T) -> f64,
) -> PixelStats {
    debug_assert_eq!(reference.len(), test.len());
    debug_assert!(channels > 0 && reference.len().is_multiple_of(channels));
    let mut sum_abs = 0.0f64;
    let mut sum_sq = 0.0f64;
    let mut max_abs = 0.0f64;
    let mut differing = 0usize;
    // Margin so that exactly 2/255 (after float rounding) does not count as differing.
    let threshold = DIFFERING_THRESHOLD + 1e-6;
    for (a, b) in reference
        .chunks_exact(channels)
        .zip(test.chunks_exact(channels))
    {
        let mut pixel_differs = false;
        for (&x, &y) in a.iter().zip(b) {
            let d = (to_unit(x) - to_unit(y)).abs();
            sum_abs += d;
            sum_sq += d * d;
            max_abs = max_abs.max(d);
            pixel_differs |= d > threshold;
        }
        differing += pixel_differs as usize;
    }
    let samples = reference.len().max(1) as f64;
    let pixels = (reference.len() / channels).max(1) as f64;
    PixelStats {
        mean_abs: sum_abs / samples,
        max_abs,
        rmse: (sum_sq / samples).sqrt(),
        differing_pixels: differing as f64 / pixels,
    }
}

fn make_report(flip: FlipStats, px: PixelStats, width: u32, height: u32) -> DiffReport {
    let psnr_db = if px.rmse > 0.0 {
        (-20.0 * px.rmse.log10()) as f32
    } else {
        f32::INFINITY
    };
    DiffReport {
        flip_mean: flip.mean,
        flip_max: flip.max,
        flip_p50: flip.p50,
        flip_p95: flip.p95,
        flip_p99: flip.p99,
        mean_abs: px.mean_abs as f32,
        max_abs: px.max_abs as f32,
        rmse: px.rmse as f32,
        psnr_db,
        differing_pixels: px.differing_pixels,
        foreground: flip.foreground,
        alpha_max_abs: 0.0,
        width,
        height,
    }
}

/// The alpha difference a comparison allows, whatever its tolerance: 2/255, as for
/// `differing_pixels`.
const ALPHA_TOLERANCE: f64 = 2.0 / 255.0;

/// Largest difference of the two images' alpha (1 where an image has none), in [0, 1], at
/// 8-bit precision.
fn alpha_max_abs(reference: &DynamicImage, test: &DynamicImage) -> f32 {
    if !reference.color().has_alpha() && !test.color().has_alpha() {
        return 0.0;
    }
    use image::GenericImageView;
    // Pixel by pixel in 8 bits (no converted copies of the images: diff's memory budget).
    reference
        .pixels()
        .zip(test.pixels())
        .map(|((.., a), (.., b))| a.0[3].abs_diff(b.0[3]))
        .max()
        .map_or(0.0, |d| f32::from(d) / 255.0)
}

/// Compares `test` against `reference` (8-bit sRGB): FLIP plus the simple statistics.
/// Returns the report and FLIP's magma heat-map (black: no visible error, yellow-white: large).
/// Images of different sizes or empty images are an [`Error::InvalidParameter`].
pub fn diff_images(reference: &RgbImage, test: &RgbImage) -> Result<(DiffReport, RgbImage)> {
    check_sizes(reference.dimensions(), test.dimensions())?;
    let (flip, heatmap) = flip_rgb8(reference, test);
    let px = pixel_stats(reference.as_raw(), test.as_raw(), 3, |v: u8| {
        v as f64 / 255.0
    });
    let (w, h) = reference.dimensions();
    Ok((make_report(flip, px, w, h), heatmap))
}

/// Compares two decoded images; see [`diff_files`].
pub fn diff_dynamic(
    reference: &DynamicImage,
    test: &DynamicImage,
) -> Result<(DiffReport, RgbImage)> {
    let (w, h) = (reference.width(), reference.height());
    check_sizes((w, h), (test.width(), test.height()))?;
    let (flip, heatmap) = flip_rgb8(&reference.to_rgb8(), &test.to_rgb8());
    let unit = |v: u16| v as f64 / 65535.0;
    // 8-bit samples widen to 16 bits exactly (v · 257), so 16-bit statistics lose nothing.
    let gray = |i: &DynamicImage| i.color().channel_count() <= 2;
    let px = if gray(reference) && gray(test) {
        pixel_stats(
            reference.to_luma16().as_raw(),
            test.to_luma16().as_raw(),
            1,
            unit,
        )
    } else {
        pixel_stats(
            reference.to_rgb16().as_raw(),
            test.to_rgb16().as_raw(),
            3,
            unit,
        )
    };
    let mut report = make_report(flip, px, w, h);
    report.alpha_max_abs = alpha_max_abs(reference, test);
    Ok((report, heatmap))
}

/// Memory a comparison takes per pixel: the two decoded images, their linear and Lab
/// copies, FLIP's filtered planes and the heat-map (two 8000^2 PNGs took 5.5 GB, 86 bytes a
/// pixel).
pub const DIFF_BYTES_PER_PIXEL: u64 = 96;

/// Compares the image file `b` (test) against `a` (reference). Any decodable image works;
/// the colours are compared as stored (alpha is not composited), and alpha differences beyond
/// 2/255 always fail the comparison ([`DiffReport::alpha_max_abs`]). FLIP runs on the 8-bit sRGB conversion of both; the simple statistics
/// use 16-bit precision, on the gray channel when both images are grayscale (e.g. the 16-bit
/// gray PNGs of `--raw` output) and on RGB otherwise.
pub fn diff_files(a: &Path, b: &Path) -> Result<(DiffReport, RgbImage)> {
    use crate::image_io::{decode_image, image_dimensions, read_image_bytes};
    let (bytes_a, bytes_b) = (read_image_bytes(a)?, read_image_bytes(b)?);
    // Checked against the memory budget from the headers, before anything is decoded.
    let (w, h) = image_dimensions(&bytes_a, a)?;
    let (wb, hb) = image_dimensions(&bytes_b, b)?;
    let pixels = u64::from(w.max(wb)) * u64::from(h.max(hb));
    crate::budget::check(
        &format!(
            "comparing {} ({w}x{h}) with {} ({wb}x{hb})",
            a.display(),
            b.display()
        ),
        pixels.saturating_mul(DIFF_BYTES_PER_PIXEL),
        Vec::new,
    )?;
    let reference = decode_image(&bytes_a, a)?;
    let test = decode_image(&bytes_b, b)?;
    diff_dynamic(&reference, &test).map_err(|e| match e {
        Error::InvalidParameter(reason) => {
            Error::param(format!("{} vs {}: {reason}", a.display(), b.display()))
        }
        other => other,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::Field;
    use crate::image_io;
    use image::Rgb;
    use std::fs;
    use std::path::PathBuf;

    pub(super) fn temp_dir(tag: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("gabornorm-imgdiff-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    /// A smooth colourful pattern with some edges.
    pub(super) fn pattern(w: u32, h: u32, shift: u32) -> RgbImage {
        RgbImage::from_fn(w, h, |x, y| {
            let xs = x + shift;
            let stripes = if (xs / 8).is_multiple_of(2) { 200 } else { 40 };
            Rgb([(xs * 255 / (w + shift)) as u8, (y * 255 / h) as u8, stripes])
        })
    }

    /// Deterministic per-sample offsets in [-amp, amp].
    pub(super) fn perturb(img: &RgbImage, amp: i32) -> RgbImage {
        let mut out = img.clone();
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        for v in out.iter_mut() {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let off = (state % (2 * amp as u64 + 1)) as i32 - amp;
            *v = (*v as i32 + off).clamp(0, 255) as u8;
        }
        out
    }

    fn strict() -> Tolerance {
        Tolerance {
            flip_mean: 0.0,
            pixels: Pixels::All,
            flip_max: Some(0.0),
            differing_pixels: Some(0.0),
        }
    }

    #[test]
    fn identical_images_have_zero_error() {
        let img = pattern(64, 48, 0);
        let (r, heat) = diff_images(&img, &img).unwrap();
        assert_eq!(r.flip_mean, 0.0);
        assert_eq!(r.flip_max, 0.0);
        assert_eq!(r.flip_p99, 0.0);
        assert_eq!((r.mean_abs, r.max_abs, r.rmse), (0.0, 0.0, 0.0));
        assert_eq!(r.differing_pixels, 0.0);
        assert!(r.psnr_db.is_infinite() && r.psnr_db > 0.0);
        assert_eq!((r.width, r.height), (64, 48));
        assert_eq!(heat.dimensions(), (64, 48));
        assert!(r.within(&strict()));
        assert!(r.within(&Tolerance::default()));
        let line = r.to_string();
        assert!(!line.contains('\n'), "{line}");
        assert!(line.contains("inf dB") && line.contains("64x48"), "{line}");
    }

    #[test]
    fn small_perturbation_passes() {
        let img = pattern(96, 64, 0);
        let noisy = perturb(&img, 3);
        let (r, _) = diff_images(&img, &noisy).unwrap();
        assert!(r.flip_mean > 0.0, "{r}");
        assert!(r.flip_mean < 0.05, "{r}");
        assert!(r.flip_p50 <= r.flip_p95 && r.flip_p95 <= r.flip_p99 && r.flip_p99 <= r.flip_max);
        assert!(r.mean_abs > 0.0 && r.max_abs <= 3.0 / 255.0 + 1e-6, "{r}");
        assert!(r.differing_pixels > 0.0 && r.differing_pixels < 1.0, "{r}");
        assert!(r.psnr_db > 40.0 && r.psnr_db.is_finite(), "{r}");
        assert!(r.within(&Tolerance::flip_mean(0.05)));
        assert!(!r.within(&strict()));

        // ±2 never counts as differing.
        let (r2, _) = diff_images(&img, &perturb(&img, 2)).unwrap();
        assert!(r2.mean_abs > 0.0);
        assert_eq!(r2.differing_pixels, 0.0, "{r2}");
    }

    #[test]
    fn large_changes_fail() {
        let img = pattern(96, 64, 0);
        let inverted = RgbImage::from_fn(96, 64, |x, y| {
            let p = img.get_pixel(x, y).0;
            Rgb([255 - p[0], 255 - p[1], 255 - p[2]])
        });
        let (r, heat) = diff_images(&img, &inverted).unwrap();
        assert!(r.flip_mean > 0.2, "{r}");
        assert!(!r.within(&Tolerance::flip_mean(0.05)));
        let msg = r.check(&Tolerance::flip_mean(0.05)).unwrap_err();
        assert!(msg.contains("FLIP mean"), "{msg}");
        // The heat-map is not black where the error is large.
        assert!(
            heat.pixels()
                .any(|p| p.0.iter().map(|&c| c as u32).sum::<u32>() > 300)
        );

        // Stripes shifted by half a period.
        let shifted = pattern(96, 64, 8);
        let (r, _) = diff_images(&img, &shifted).unwrap();
        assert!(r.flip_mean > 0.05, "{r}");
        assert!(r.differing_pixels > 0.5, "{r}");
        assert!(!r.within(&Tolerance::default()));
    }

    #[test]
    fn tolerance_bounds_report_what_failed() {
        let img = pattern(64, 64, 0);
        let mut changed = img.clone();
        // One very different pixel: tiny mean, large max.
        changed.put_pixel(10, 10, Rgb([255, 0, 255]));
        let (r, _) = diff_images(&img, &changed).unwrap();
        assert!(r.within(&Tolerance::flip_mean(0.05)), "{r}");
        let t = Tolerance::flip_mean(0.05).with_flip_max(0.1);
        let msg = r.check(&t).unwrap_err();
        assert!(
            msg.contains("FLIP max") && !msg.contains("FLIP mean"),
            "{msg}"
        );
        let t = Tolerance::flip_mean(0.05).with_differing_pixels(0.0);
        let msg = r.check(&t).unwrap_err();
        assert!(msg.contains("differing pixels"), "{msg}");
        assert!((r.differing_pixels - 1.0 / 4096.0).abs() < 1e-12);
        assert!(r.within(&Tolerance::flip_mean(0.05).with_differing_pixels(0.001)));
        assert!(Tolerance::flip_mean(-1.0).validate().is_err());
        assert!(Tolerance::flip_mean(f32::NAN).validate().is_err());
        assert!(
            Tolerance::default()
                .with_differing_pixels(1.5)
                .validate()
                .is_err()
        );
        assert!(Tolerance::default().with_flip_max(0.5).validate().is_ok());
        // A NaN measurement fails.
        let nan = DiffReport {
            flip_mean: f32::NAN,
            ..r
        };
        assert!(!nan.within(&Tolerance::flip_mean(1.0)));
        assert!(exceeds(0.5, 0.25) && !exceeds(0.25, 0.25) && exceeds(f64::NAN, 1.0));
    }

    #[test]
    fn size_mismatch_is_an_error() {
        let err = diff_images(&pattern(10, 10, 0), &pattern(10, 11, 0)).unwrap_err();
        assert!(matches!(err, Error::InvalidParameter(_)));
        let msg = err.to_string();
        assert!(msg.contains("10x10") && msg.contains("10x11"), "{msg}");
        assert!(diff_images(&RgbImage::new(0, 0), &RgbImage::new(0, 0)).is_err());
    }

    #[test]
    fn files_gray16_keep_full_precision() {
        let dir = temp_dir("files");
        let (w, h) = (40u32, 30u32);
        // Values on the 16-bit grid, and the same one step higher: invisible in 8 bits.
        let base = Field::from_fn(w as usize, h as usize, |x, y| (y * 40 + x) as f32 * 50.0);
        let plus1 = Field {
            data: base.data.iter().map(|v| v + 1.0).collect(),
            ..base.clone()
        };
        let pa = dir.join("a.png");
        let pb = dir.join("b.png");
        image_io::write_gray16(&pa, &base, 0.0, 65535.0).unwrap();
        image_io::write_gray16(&pb, &plus1, 0.0, 65535.0).unwrap();
        let (r, heat) = diff_files(&pa, &pb).unwrap();
        assert_eq!(heat.dimensions(), (w, h));
        assert!((r.mean_abs as f64 - 1.0 / 65535.0).abs() < 1e-9, "{r}");
        assert!((r.max_abs as f64 - 1.0 / 65535.0).abs() < 1e-9, "{r}");
        assert_eq!(r.differing_pixels, 0.0);
        assert!(r.flip_mean < 0.01, "{r}");

        // Gray 16 vs the same content as 8-bit RGB: compares fine, tiny error.
        let rgb = RgbImage::from_fn(w, h, |x, y| {
            let v = base.get(x as usize, y as usize) as u32;
            let v8 = ((v + 128) / 257) as u8;
            Rgb([v8, v8, v8])
        });
        let pc = dir.join("c.png");
        image_io::write_rgb8(&pc, &rgb).unwrap();
        let (r, _) = diff_files(&pa, &pc).unwrap();
        assert!(r.max_abs <= 0.5 / 255.0 + 1e-6, "{r}");
        assert_eq!(r.differing_pixels, 0.0);
        assert!(r.flip_mean < 0.01, "{r}");

        // 8-bit RGB files give the same report as the in-memory comparison.
        let img = pattern(w, h, 0);
        let noisy = perturb(&img, 3);
        image_io::write_rgb8(&pa, &img).unwrap();
        image_io::write_rgb8(&pb, &noisy).unwrap();
        let (from_files, _) = diff_files(&pa, &pb).unwrap();
        let (in_memory, _) = diff_images(&img, &noisy).unwrap();
        assert_eq!(from_files.flip_mean, in_memory.flip_mean);
        assert_eq!(from_files.differing_pixels, in_memory.differing_pixels);
        assert!((from_files.rmse - in_memory.rmse).abs() < 1e-6);

        // Errors name the files.
        image_io::write_rgb8(&pb, &pattern(w + 1, h, 0)).unwrap();
        let msg = diff_files(&pa, &pb).unwrap_err().to_string();
        assert!(msg.contains("a.png") && msg.contains("b.png"), "{msg}");
        let msg = diff_files(&pa, &dir.join("missing.png"))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("missing.png"), "{msg}");
        fs::remove_dir_all(&dir).ok();
    }
}
