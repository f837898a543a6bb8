//! Scalar maps over the image (constant, image or closure) that drive the varying features,
//! and the bilinear resampling that fits an image map to the output size.

use std::path::Path;

use rayon::prelude::*;

use crate::error::Result;
use crate::field::Field;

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
