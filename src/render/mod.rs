//! The CPU reference renderer: camera framing, each sample's closest hit (binned primary
//! visibility; ray casting through an obvhs BVH for other rays), shading.
//! The GPU twin is the offline renderer (`gpu::render`, `shaders/render.wgsl`).

mod camera;
mod cpu;

pub use camera::{Camera, CameraSpec};
pub use cpu::{
    Lighting, MAX_IMAGE_SIDE, MAX_SUPERSAMPLING, MaskedField, RenderSettings, Scene, SurfaceHit,
    render_rgb, render_rgb_with, render_scalar, render_scalar_with,
};
