//! Pictures in the layout of the seed's figures, all as [`RgbImage`]: fields through a LUT,
//! contrast fields (heat LUT), power spectra and spectra of variance (log scale, DC at the
//! centre), filters overlaid on spectra (red tint and contour), PSD snippets inset in a
//! texture's corner, line plots, hill-shaded height maps, a tiny bitmap font for panel
//! labels, and panel composition (grids with gaps).
//!
//! Conventions: a [`Field`] is row-major with `y` down, and so are the images. Spectrum plots
//! show frequencies `|f_x|, |f_y| <= max_frequency` (cycles per pixel) with DC at the centre,
//! `f_x` to the right and `f_y` *up* (the convention of [`crate::spectrum::PsdImage`]).
//!
//! [`RgbImage`]: image::RgbImage
//! [`Field`]: crate::field::Field

mod compose;
mod fields;
mod font;
mod lines;
mod spectra;

pub use compose::{Corner, column, grid, inset, resize, row, with_psd_inset};
pub use fields::{
    Range, contrast_image, contrast_image_from_zero, contrast_overlay, field_image, gray_image,
    hillshade, lut_image, overlay_mask, range_of,
};
pub use font::{draw_text, label, labelled};
pub use lines::{Series, line_plot, radial_profile};
pub use spectra::{
    SpectrumPlot, draw_circle, overlay_filter, psd_plot, spectrum_image, theoretical_psd_plot,
    variance_spectrum_plot,
};

use image::Rgb;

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
