//! The GPU path: a headless wgpu context, the WGSL port of the noise, contrast and shading
//! code, and compute passes that evaluate the noise and the per-vertex contrast.
//!
//! Every GPU stage has its CPU reference (`noise`, `contrast`, `shading`); the tests in
//! `tests/gpu_noise.rs` check that both agree within WGSL's accuracy rules. The shader
//! sources live in `shaders/` and are composed by plain concatenation ([`shaders`]); the
//! uniform that configures them is [`GpuParams`], shared by the compute passes here and by
//! the render pipelines.
//!
//! - [`GpuContext`]: adapter selection (honours `WGPU_BACKEND` and `WGPU_ADAPTER_NAME`),
//!   capability checks, device and queue.
//! - [`GpuNoise`]: one [`crate::noise::GaborNoise`] uploaded (parameters and sampling
//!   table), with `eval_2d`, `eval_solid`, `eval_surface` and `vertex_contrast`.
//! - [`refine`]: the cached contrast with refinement passes (`iterations > 1`), tangent window.
//! - [`window`]: the surface window (shared samples): per-frame energies, gather and
//!   refinement passes.
//! - [`GpuRenderer`] ([`render`]): the render pipelines (raw, real-time, cached), MSAA,
//!   tiling and readback; [`backend`]: `--backend auto|gpu|cpu` for the command line.

pub mod backend;
pub mod compute;
pub mod context;
pub mod params;
pub mod refine;
pub mod render;
pub mod shaders;
pub mod window;

pub use backend::{Backend, render_job, render_jobs, render_unit_field_job, shared_context};

pub use compute::{GpuNoise, NoiseBindGroup};
pub use context::{GpuContext, GpuOptions};
pub use params::{GpuContrastParams, GpuNoiseParams, GpuParams, GpuToneParams};
pub use render::{GpuFrame, GpuMode, GpuRenderOptions, GpuRenderer};
