//! Line plots of series (linear or log scale) and the radial profile of a power spectrum they
//! often show.

use image::{Rgb, RgbImage};

use super::{BLACK, WHITE, draw_circle};
use crate::fourier::PowerSpectrum;

/// One curve of a [`line_plot`]: `values[i]` at abscissa `i` (equally spaced).
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub values: Vec<f32>,
    pub colour: Rgb<u8>,
}

/// A simple line plot on white with a black frame: every series stretched over the full
/// width, the y axis over `[lo, hi]` of all values (or `log10` of them with `log_y`, values
/// `<= 0` skipped), 5% padding.
pub fn line_plot(series: &[Series], width: u32, height: u32, log_y: bool) -> RgbImage {
    let mut img = RgbImage::from_pixel(width.max(8), height.max(8), WHITE);
    let (w, h) = (img.width() as f32, img.height() as f32);
    let tr = |v: f32| -> Option<f32> {
        if log_y {
            (v > 0.0).then(|| v.log10())
        } else {
            v.is_finite().then_some(v)
        }
    };
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for s in series {
        for v in s.values.iter().filter_map(|&v| tr(v)) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if hi <= lo {
        hi = lo + 1.0;
    }
    let pad = 0.05 * (hi - lo);
    let (lo, hi) = (lo - pad, hi + pad);
    for s in series {
        let n = s.values.len();
        if n == 0 {
            continue;
        }
        let pt = |i: usize| -> Option<(f32, f32)> {
            let y = tr(s.values[i])?;
            let x = if n > 1 {
                i as f32 / (n - 1) as f32
            } else {
                0.5
            };
            Some((
                2.0 + x * (w - 5.0),
                2.0 + (1.0 - (y - lo) / (hi - lo)) * (h - 5.0),
            ))
        };
        let mut prev = pt(0);
        if n == 1
            && let Some((x, y)) = prev
        {
            draw_circle(&mut img, x, y, 1.0, 2.0, s.colour);
        }
        for i in 1..n {
            let cur = pt(i);
            if let (Some(a), Some(b)) = (prev, cur) {
                draw_line(&mut img, a, b, s.colour);
            }
            prev = cur;
        }
    }
    let (wi, hi_) = (img.width(), img.height());
    for x in 0..wi {
        img.put_pixel(x, 0, BLACK);
        img.put_pixel(x, hi_ - 1, BLACK);
    }
    for y in 0..hi_ {
        img.put_pixel(0, y, BLACK);
        img.put_pixel(wi - 1, y, BLACK);
    }
    img
}

/// A 1-pixel line from `a` to `b` (clipped), by uniform stepping.
fn draw_line(image: &mut RgbImage, a: (f32, f32), b: (f32, f32), colour: Rgb<u8>) {
    let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
    for k in 0..=steps {
        let t = k as f32 / steps as f32;
        let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        let (xi, yi) = (x.round(), y.round());
        if xi >= 0.0 && yi >= 0.0 && (xi as u32) < image.width() && (yi as u32) < image.height() {
            image.put_pixel(xi as u32, yi as u32, colour);
        }
    }
}

/// The radial profile of a power spectrum: mean power in rings of one bin (of the smaller
/// side), from DC to the Nyquist frequency of that side, DC ring included.
pub fn radial_profile(spectrum: &PowerSpectrum) -> Vec<f32> {
    let n = spectrum.width.min(spectrum.height);
    let rings = n / 2 + 1;
    let mut sum = vec![0.0f64; rings];
    let mut count = vec![0usize; rings];
    for ky in 0..spectrum.height {
        for kx in 0..spectrum.width {
            let r = (spectrum.frequency(kx, ky).length() * n as f32).round() as usize;
            if r < rings {
                sum[r] += spectrum.get(kx, ky) as f64;
                count[r] += 1;
            }
        }
    }
    sum.iter()
        .zip(&count)
        .map(|(s, &c)| (s / c.max(1) as f64) as f32)
        .collect()
}
