//! The CPU reference renderer: a scene (its triangles, an obvhs BVH for ray casting built on
//! first use), watertight ray/triangle tests, primary visibility by binning triangles over
//! the image, surface hits with barycentric interpolation, and the RGB and scalar renderers
//! built on them.
//!
//! Colour conventions: albedo closures return sRGB-encoded values in [0, 1]; shading and the
//! averaging of subpixel samples happen in linear light; the output is 8-bit sRGB.

mod renderers;
mod scene;
mod settings;
#[cfg(test)]
mod test_meshes;
mod visibility;
mod watertight;

pub use renderers::{MaskedField, render_rgb, render_rgb_with, render_scalar, render_scalar_with};
pub use scene::{Scene, SurfaceHit};
pub use settings::{Lighting, MAX_IMAGE_SIDE, MAX_SUPERSAMPLING, RenderSettings};
