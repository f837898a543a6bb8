//! Pictures in the layout of the seed's figures, all as [`RgbImage`]: fields through a LUT,
//! contrast fields (heat LUT), power spectra and spectra of variance (log scale, DC at the
//! centre), filters overlaid on spectra (red tint and contour), PSD snippets inset in a
//! texture's corner, line plots, hill-shaded height maps, a tiny bitmap font for panel
//! labels, and panel composition (grids with gaps).
//!
//! Conventions: a [`Field`] is row-major with `y` down, and so are the images. Spectrum plots
//! show frequencies `|f_x|, |f_y| <= max_frequency` (cycles per pixel) with DC at the centre,
//! `f_x` to the right and `f_y` *up* (the convention of [`crate::spectrum::PsdImage`]).

use glam::Vec2;
use image::{Rgb, RgbImage};

use crate::error::{Error, Result};
use crate::field::Field;
use crate::fourier::synth::psd_function;
use crate::fourier::variance::power_spectrum;
use crate::fourier::{PowerSpectrum, variance_spectrum};
use crate::lut::Lut;
use crate::spectrum::Spectrum;

/// White: the background of figure sheets.
pub const WHITE: Rgb<u8> = Rgb([255, 255, 255]);
/// Black.
pub const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
/// The seed's red (filters, windows).
pub const RED: Rgb<u8> = Rgb([230, 30, 30]);
/// The seed's green (zero-contrast loci, the window's transfer function).
pub const GREEN: Rgb<u8> = Rgb([40, 210, 60]);

fn to_u8(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

fn rgb_of(c: glam::Vec3) -> Rgb<u8> {
    Rgb([to_u8(c.x), to_u8(c.y), to_u8(c.z)])
}

fn mix(a: Rgb<u8>, b: Rgb<u8>, t: f32) -> Rgb<u8> {
    let t = t.clamp(0.0, 1.0);
    Rgb([0, 1, 2].map(|i| (a.0[i] as f32 * (1.0 - t) + b.0[i] as f32 * t).round() as u8))
}

// ---------------------------------------------------------------- fields

/// How the values of a field map onto `[0, 1]` before the LUT.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// `[lo, hi]` maps to `[0, 1]`.
    Fixed(f32, f32),
    /// The field's `[min, max]` (the seed's Fig. 7 convention).
    MinMax,
    /// `mean ± k std`.
    Sigma(f32),
}

/// The `[lo, hi]` interval `range` selects for `field`.
pub fn range_of(field: &Field, range: Range) -> (f32, f32) {
    match range {
        Range::Fixed(lo, hi) => (lo, hi),
        Range::MinMax => {
            let (lo, hi) = field
                .data
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                });
            if lo.is_finite() && hi > lo {
                (lo, hi)
            } else {
                (lo.min(0.0), lo.min(0.0) + 1.0)
            }
        }
        Range::Sigma(k) => {
            let (m, s) = (field.mean() as f32, field.std() as f32);
            let s = if s > 0.0 { s } else { 1.0 };
            (m - k * s, m + k * s)
        }
    }
}

/// `field` through `lut` after mapping `range` onto `[0, 1]` (values outside clamp).
pub fn field_image(field: &Field, range: Range, lut: &Lut) -> RgbImage {
    let (lo, hi) = range_of(field, range);
    let span = if hi > lo { hi - lo } else { 1.0 };
    RgbImage::from_fn(field.width as u32, field.height as u32, |x, y| {
        let v = field.get(x as usize, y as usize);
        rgb_of(lut.sample((v - lo) / span))
    })
}

/// A noise field in gray, `mean ± 3 std` to black..white.
pub fn gray_image(field: &Field) -> RgbImage {
    field_image(field, Range::Sigma(3.0), &Lut::gray())
}

/// A noise field through a colour LUT at the crate's LUT coordinate
/// `t = 0.5 + contrast * v`, `v` the field standardized to zero mean and unit std (the
/// convention of [`crate::shading::lut_coordinate`]).
pub fn lut_image(field: &Field, lut: &Lut, contrast: f32) -> RgbImage {
    let k = 0.5 / contrast.max(1e-6);
    field_image(field, Range::Sigma(k), lut)
}

/// A contrast or variance field with the heat LUT, `[min, max]` remapped to `[0, 1]`.
pub fn contrast_image(contrast: &Field) -> RgbImage {
    field_image(contrast, Range::MinMax, &Lut::heat())
}

/// A contrast field with the heat LUT, `[0, max]` remapped to `[0, 1]` (keeps the zero: shows
/// the *amount* of variation, where [`contrast_image`] stretches it).
pub fn contrast_image_from_zero(contrast: &Field) -> RgbImage {
    let (_, hi) = range_of(contrast, Range::MinMax);
    field_image(contrast, Range::Fixed(0.0, hi.max(1e-12)), &Lut::heat())
}

/// The seed's Fig. 1c display: the texture in dimmed gray with its contrast field added in
/// red, `[0, max]` of the contrast over no tint .. full red.
pub fn contrast_overlay(texture: &Field, contrast: &Field) -> Result<RgbImage> {
    same_size(texture, contrast)?;
    let base = gray_image(texture);
    let (_, hi) = range_of(contrast, Range::MinMax);
    let hi = hi.max(1e-12);
    Ok(RgbImage::from_fn(base.width(), base.height(), |x, y| {
        let c = (contrast.get(x as usize, y as usize) / hi).clamp(0.0, 1.0);
        let p = base.get_pixel(x, y).0;
        let g = p[0] as f32 / 255.0;
        // Dim the texture, add the contrast as red.
        Rgb([
            to_u8(0.35 * g + 0.75 * c),
            to_u8(0.35 * g * (1.0 - 0.6 * c)),
            to_u8(0.35 * g * (1.0 - 0.6 * c)),
        ])
    }))
}

fn same_size(a: &Field, b: &Field) -> Result<()> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(Error::param(format!(
            "field sizes differ: {}x{} vs {}x{}",
            a.width, a.height, b.width, b.height
        )));
    }
    Ok(())
}

/// Paints `colour` over `image` with opacity `alpha` where `mask(x, y)` holds (e.g. the
/// zero-contrast locus of Fig. 9a).
pub fn overlay_mask(
    image: &mut RgbImage,
    mask: impl Fn(u32, u32) -> bool,
    colour: Rgb<u8>,
    alpha: f32,
) {
    for (x, y, p) in image.enumerate_pixels_mut() {
        if mask(x, y) {
            *p = mix(*p, colour, alpha);
        }
    }
}

/// A hill-shaded height map: Lambert shading of the surface `z = scale * height` under a
/// light from the upper left, times `lut(t)` with `t` the height's `[min, max]` remap (pass
/// [`Lut::gray`] for plain relief). `scale` is in pixels per height unit.
pub fn hillshade(height: &Field, scale: f32, lut: &Lut) -> RgbImage {
    let (w, h) = (height.width, height.height);
    let (lo, hi) = range_of(height, Range::MinMax);
    let span = (hi - lo).max(1e-12);
    let light = glam::Vec3::new(-1.0, -1.0, 2.0).normalize();
    RgbImage::from_fn(w as u32, h as u32, |x, y| {
        let (x, y) = (x as usize, y as usize);
        let at = |xx: usize, yy: usize| height.get(xx.min(w - 1), yy.min(h - 1));
        let dx = (at(x + 1, y) - at(x.saturating_sub(1), y)) * 0.5 * scale;
        let dy = (at(x, y + 1) - at(x, y.saturating_sub(1))) * 0.5 * scale;
        let n = glam::Vec3::new(-dx, -dy, 1.0).normalize();
        let shade = 0.3 + 0.85 * n.dot(light).max(0.0);
        let c = lut.sample((height.get(x, y) - lo) / span);
        rgb_of(c * shade)
    })
}

// ---------------------------------------------------------------- spectra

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

/// Draws a filled axis-aligned rectangle (clipped).
fn fill_rect(image: &mut RgbImage, x: u32, y: u32, w: u32, h: u32, colour: Rgb<u8>) {
    for yy in y..(y + h).min(image.height()) {
        for xx in x..(x + w).min(image.width()) {
            image.put_pixel(xx, yy, colour);
        }
    }
}

// ---------------------------------------------------------------- composition

/// A corner of an image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Corner {
    TopLeft,
    TopRight,
    BottomLeft,
    BottomRight,
}

/// `base` with `snippet` pasted in `corner`, `margin` pixels from the edges, with a 1-pixel
/// white frame (clipped when the snippet is larger than the base).
pub fn inset(base: &RgbImage, snippet: &RgbImage, corner: Corner, margin: u32) -> RgbImage {
    let mut out = base.clone();
    let (bw, bh) = base.dimensions();
    let (sw, sh) = snippet.dimensions();
    let x0 = match corner {
        Corner::TopLeft | Corner::BottomLeft => margin as i64,
        _ => bw as i64 - margin as i64 - sw as i64,
    };
    let y0 = match corner {
        Corner::TopLeft | Corner::TopRight => margin as i64,
        _ => bh as i64 - margin as i64 - sh as i64,
    };
    for y in -1..=sh as i64 {
        for x in -1..=sw as i64 {
            let (xx, yy) = (x0 + x, y0 + y);
            if xx < 0 || yy < 0 || xx >= bw as i64 || yy >= bh as i64 {
                continue;
            }
            let p = if x < 0 || y < 0 || x == sw as i64 || y == sh as i64 {
                WHITE
            } else {
                *snippet.get_pixel(x as u32, y as u32)
            };
            out.put_pixel(xx as u32, yy as u32, p);
        }
    }
    out
}

/// `texture` with the theoretical PSD of `spectrum` as a small black snippet in its bottom
/// right corner (side `fraction` of the texture's smaller side), showing frequencies up to
/// `max_frequency`.
pub fn with_psd_inset(
    texture: &RgbImage,
    spectrum: &Spectrum,
    max_frequency: f32,
    fraction: f32,
) -> Result<RgbImage> {
    let side = ((texture.width().min(texture.height()) as f32 * fraction).round() as u32).max(8);
    let mut plot = SpectrumPlot::new(side, max_frequency);
    plot.decades = 2.5;
    let snippet = theoretical_psd_plot(spectrum, &plot)?;
    Ok(inset(texture, &snippet, Corner::BottomRight, 3))
}

/// Places `panels` left to right, top to bottom, `columns` per row, `gap` pixels of
/// `background` between them and around nothing; each cell is as large as the largest panel
/// of its row and column, panels sit at the top left of their cell.
pub fn grid(panels: &[RgbImage], columns: usize, gap: u32, background: Rgb<u8>) -> RgbImage {
    if panels.is_empty() {
        return RgbImage::from_pixel(1, 1, background);
    }
    let columns = columns.clamp(1, panels.len());
    let rows = panels.len().div_ceil(columns);
    let mut col_w = vec![0u32; columns];
    let mut row_h = vec![0u32; rows];
    for (i, p) in panels.iter().enumerate() {
        col_w[i % columns] = col_w[i % columns].max(p.width());
        row_h[i / columns] = row_h[i / columns].max(p.height());
    }
    let width = col_w.iter().sum::<u32>() + gap * (columns as u32 - 1);
    let height = row_h.iter().sum::<u32>() + gap * (rows as u32 - 1);
    let mut out = RgbImage::from_pixel(width.max(1), height.max(1), background);
    for (i, p) in panels.iter().enumerate() {
        let (c, r) = (i % columns, i / columns);
        let x0 = col_w[..c].iter().sum::<u32>() + gap * c as u32;
        let y0 = row_h[..r].iter().sum::<u32>() + gap * r as u32;
        image::imageops::replace(&mut out, p, x0 as i64, y0 as i64);
    }
    out
}

/// Panels side by side in one row.
pub fn row(panels: &[RgbImage], gap: u32) -> RgbImage {
    grid(panels, panels.len().max(1), gap, WHITE)
}

/// Panels stacked in one column.
pub fn column(panels: &[RgbImage], gap: u32) -> RgbImage {
    grid(panels, 1, gap, WHITE)
}

/// Nearest-neighbour rescale to `width x height`.
pub fn resize(image: &RgbImage, width: u32, height: u32) -> RgbImage {
    image::imageops::resize(
        image,
        width.max(1),
        height.max(1),
        image::imageops::FilterType::Nearest,
    )
}

// ---------------------------------------------------------------- line plots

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

// ---------------------------------------------------------------- text

/// Rows of a 5x7 glyph, bit 4 leftmost; `None` for characters the font lacks.
fn glyph(c: char) -> Option<[u8; 7]> {
    let rows = |s: [&str; 7]| {
        let mut g = [0u8; 7];
        for (i, r) in s.iter().enumerate() {
            g[i] = u8::from_str_radix(r, 2).unwrap_or(0);
        }
        g
    };
    Some(rows(match c.to_ascii_uppercase() {
        'A' => [
            "01110", "10001", "10001", "11111", "10001", "10001", "10001",
        ],
        'B' => [
            "11110", "10001", "10001", "11110", "10001", "10001", "11110",
        ],
        'C' => [
            "01110", "10001", "10000", "10000", "10000", "10001", "01110",
        ],
        'D' => [
            "11110", "10001", "10001", "10001", "10001", "10001", "11110",
        ],
        'E' => [
            "11111", "10000", "10000", "11110", "10000", "10000", "11111",
        ],
        'F' => [
            "11111", "10000", "10000", "11110", "10000", "10000", "10000",
        ],
        'G' => [
            "01110", "10001", "10000", "10111", "10001", "10001", "01111",
        ],
        'H' => [
            "10001", "10001", "10001", "11111", "10001", "10001", "10001",
        ],
        'I' => [
            "01110", "00100", "00100", "00100", "00100", "00100", "01110",
        ],
        'J' => [
            "00111", "00010", "00010", "00010", "00010", "10010", "01100",
        ],
        'K' => [
            "10001", "10010", "10100", "11000", "10100", "10010", "10001",
        ],
        'L' => [
            "10000", "10000", "10000", "10000", "10000", "10000", "11111",
        ],
        'M' => [
            "10001", "11011", "10101", "10101", "10001", "10001", "10001",
        ],
        'N' => [
            "10001", "10001", "11001", "10101", "10011", "10001", "10001",
        ],
        'O' => [
            "01110", "10001", "10001", "10001", "10001", "10001", "01110",
        ],
        'P' => [
            "11110", "10001", "10001", "11110", "10000", "10000", "10000",
        ],
        'Q' => [
            "01110", "10001", "10001", "10001", "10101", "10010", "01101",
        ],
        'R' => [
            "11110", "10001", "10001", "11110", "10100", "10010", "10001",
        ],
        'S' => [
            "01111", "10000", "10000", "01110", "00001", "00001", "11110",
        ],
        'T' => [
            "11111", "00100", "00100", "00100", "00100", "00100", "00100",
        ],
        'U' => [
            "10001", "10001", "10001", "10001", "10001", "10001", "01110",
        ],
        'V' => [
            "10001", "10001", "10001", "10001", "10001", "01010", "00100",
        ],
        'W' => [
            "10001", "10001", "10001", "10101", "10101", "10101", "01010",
        ],
        'X' => [
            "10001", "10001", "01010", "00100", "01010", "10001", "10001",
        ],
        'Y' => [
            "10001", "10001", "01010", "00100", "00100", "00100", "00100",
        ],
        'Z' => [
            "11111", "00001", "00010", "00100", "01000", "10000", "11111",
        ],
        '0' => [
            "01110", "10001", "10011", "10101", "11001", "10001", "01110",
        ],
        '1' => [
            "00100", "01100", "00100", "00100", "00100", "00100", "01110",
        ],
        '2' => [
            "01110", "10001", "00001", "00010", "00100", "01000", "11111",
        ],
        '3' => [
            "11111", "00010", "00100", "00010", "00001", "10001", "01110",
        ],
        '4' => [
            "00010", "00110", "01010", "10010", "11111", "00010", "00010",
        ],
        '5' => [
            "11111", "10000", "11110", "00001", "00001", "10001", "01110",
        ],
        '6' => [
            "00110", "01000", "10000", "11110", "10001", "10001", "01110",
        ],
        '7' => [
            "11111", "00001", "00010", "00100", "01000", "01000", "01000",
        ],
        '8' => [
            "01110", "10001", "10001", "01110", "10001", "10001", "01110",
        ],
        '9' => [
            "01110", "10001", "10001", "01111", "00001", "00010", "01100",
        ],
        '(' => [
            "00010", "00100", "01000", "01000", "01000", "00100", "00010",
        ],
        ')' => [
            "01000", "00100", "00010", "00010", "00010", "00100", "01000",
        ],
        '=' => [
            "00000", "00000", "11111", "00000", "11111", "00000", "00000",
        ],
        '.' => [
            "00000", "00000", "00000", "00000", "00000", "01100", "01100",
        ],
        ',' => [
            "00000", "00000", "00000", "00000", "01100", "00100", "01000",
        ],
        ':' => [
            "00000", "01100", "01100", "00000", "01100", "01100", "00000",
        ],
        '-' => [
            "00000", "00000", "00000", "11111", "00000", "00000", "00000",
        ],
        '+' => [
            "00000", "00100", "00100", "11111", "00100", "00100", "00000",
        ],
        '/' => [
            "00000", "00001", "00010", "00100", "01000", "10000", "00000",
        ],
        '%' => [
            "11000", "11001", "00010", "00100", "01000", "10011", "00011",
        ],
        '|' => [
            "00100", "00100", "00100", "00100", "00100", "00100", "00100",
        ],
        '<' => [
            "00010", "00100", "01000", "10000", "01000", "00100", "00010",
        ],
        '>' => [
            "01000", "00100", "00010", "00001", "00010", "00100", "01000",
        ],
        '*' => [
            "00000", "00100", "10101", "01110", "10101", "00100", "00000",
        ],
        ' ' => ["00000"; 7],
        _ => return None,
    }))
}

/// Width in pixels of `text` drawn at `scale` by [`draw_text`].
fn text_width(text: &str, scale: u32) -> u32 {
    (text.chars().count() as u32 * 6).saturating_sub(1) * scale
}

/// Draws `text` (upper case 5x7 bitmap font; unknown characters become `?`-less blanks) with
/// its top left at `(x, y)`, each font pixel a `scale x scale` block.
pub fn draw_text(image: &mut RgbImage, x: u32, y: u32, text: &str, scale: u32, colour: Rgb<u8>) {
    let scale = scale.max(1);
    for (i, c) in text.chars().enumerate() {
        let Some(g) = glyph(c) else { continue };
        let gx = x + i as u32 * 6 * scale;
        for (r, bits) in g.iter().enumerate() {
            for col in 0..5u32 {
                if bits & (1 << (4 - col)) != 0 {
                    fill_rect(
                        image,
                        gx + col * scale,
                        y + r as u32 * scale,
                        scale,
                        scale,
                        colour,
                    );
                }
            }
        }
    }
}

/// A panel label: `text` in white on a black box at the top left corner (scale 1 below 200
/// pixels of width, else 2).
pub fn label(image: &mut RgbImage, text: &str) {
    if text.is_empty() {
        return;
    }
    let scale = if image.width() < 200 { 1 } else { 2 };
    let (tw, th) = (text_width(text, scale), 7 * scale);
    fill_rect(image, 0, 0, tw + 4 * scale, th + 4 * scale, BLACK);
    draw_text(image, 2 * scale, 2 * scale, text, scale, WHITE);
}

/// `image` with a label (see [`label`]).
pub fn labelled(mut image: RgbImage, text: &str) -> RgbImage {
    label(&mut image, text);
    image
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_places_panels_with_gaps() {
        let a = RgbImage::from_pixel(10, 5, RED);
        let b = RgbImage::from_pixel(4, 8, GREEN);
        let g = grid(&[a.clone(), b.clone(), b, a], 2, 3, WHITE);
        assert_eq!(g.dimensions(), (10 + 3 + 10, 8 + 3 + 8));
        assert_eq!(*g.get_pixel(0, 0), RED);
        assert_eq!(*g.get_pixel(13, 0), GREEN);
        assert_eq!(*g.get_pixel(11, 0), WHITE);
        assert_eq!(*g.get_pixel(0, 11), GREEN);
        assert_eq!(*g.get_pixel(13, 11), RED);
    }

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
