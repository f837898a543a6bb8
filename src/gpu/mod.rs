//! The GPU path (wgpu): the noise, its contrast estimate and its shading in WGSL, as a
//! library another wgpu application embeds, and the offline renderer built on it.
//!
//! Embedding, with the application's own device and render pass:
//!
//! - [`GpuContext::from_device`] (or [`GpuContext::from_adapter`]): the caller's device and
//!   queue; nothing is installed on them. [`GpuContext::new`] opens a headless device of
//!   gabornorm's own.
//! - [`NoiseMaterial`]: a [`crate::noise::GaborNoise`] uploaded, the WGSL library the
//!   caller's shaders include ([`NoiseMaterial::wgsl`]), its bind group layout and bind
//!   group, cheap per-frame updates ([`NoiseMaterial::set_tone`], `set_noise`,
//!   `set_contrast`).
//! - [`GpuMesh`]: vertex and index buffers from slices ([`MeshData`]) or a
//!   [`crate::mesh::Mesh`].
//! - [`ContrastPass`]: records the per-vertex contrast into the caller's command encoder,
//!   every frame or cached ([`ContrastSchedule`]), for both windows; the caller's vertex
//!   stage reads [`ContrastPass::contrast_buffer`].
//!
//! Every GPU stage has its CPU reference (`noise`, `contrast`, `shading`): the WGSL makes the
//! same integer decisions and the tests compare them point by point (`tests/gpu_noise.rs`).
//! The rest: [`GpuNoise`] evaluates the noise at given points; [`GpuRenderer`] (`render.rs`)
//! renders a [`crate::pipeline::PreparedMesh`] offscreen (raw, real-time, cached; MSAA,
//! tiling, readback), and [`GpuView`] draws it in an application's own render pass (the
//! viewer's window).

mod codes;
mod context;
mod contrast;
mod eval;
mod material;
mod mesh;
mod params;
mod readback;
mod reflect;
mod render;
pub mod shaders;

pub use context::{GpuCapabilities, GpuContext, GpuOptions};
pub use contrast::{ContrastPass, ContrastSchedule};
pub use eval::GpuNoise;
pub use material::{MaterialBinding, NoiseMaterial};
pub use mesh::{GpuMesh, GpuVertex, MeshData};
pub use params::{
    GpuContrastParams, GpuLayerParams, GpuNoiseParams, GpuParams, GpuToneParams, MaterialData,
};
pub use readback::TextureReadback;
pub use render::{
    DEPTH_FORMAT, GpuFrame, GpuFrameParams, GpuMode, GpuRenderOptions, GpuRenderer, GpuView,
    MSAA_SAMPLES, RenderInputs, TexelLayout, ViewShading, ViewTarget, view_projection,
};
