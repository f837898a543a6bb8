//! Fields as pictures: values through a LUT over a chosen range, contrast fields with the heat
//! LUT, the Fig. 1c contrast overlay, masks painted over images, hill-shaded height maps.

use image::{Rgb, RgbImage};

use super::{mix, rgb_of, to_u8};
use crate::error::{Error, Result};
use crate::field::Field;
use crate::lut::Lut;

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
