//! Panel composition: snippets inset in a corner (the PSD snippet of a texture), grids, rows and
//! columns of panels with gaps, nearest-neighbour rescaling.

use image::{Rgb, RgbImage};

use super::{SpectrumPlot, WHITE, theoretical_psd_plot};
use crate::error::Result;
use crate::spectrum::Spectrum;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plots::{GREEN, RED};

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
}
