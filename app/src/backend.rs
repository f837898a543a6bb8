//! Backend selection for the command line: render or bake a prepared job on the GPU when one
//! is usable, otherwise (or when asked) on the CPU reference renderer.
//!
//! The GPU context is created once per process ([`shared_context`]) and reused by every
//! render.

use std::sync::OnceLock;

use gabornorm::bake::{self, BakeSettings, Baked};
use gabornorm::gpu::TexelLayout;
use gabornorm::gpu::{
    GpuContext, GpuMode, GpuOptions, GpuRenderOptions, GpuRenderer, MeshData, RenderInputs,
};
use gabornorm::pipeline::{JobSettings, PreparedMesh};
use gabornorm::progress::{NoProgress, Progress};
use gabornorm::render::MaskedField;
use gabornorm::shading::Normalization;
use gabornorm::{Error, Result};

/// Where images are rendered.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Backend {
    /// A hardware GPU when one is usable, else the CPU (with a one-line warning).
    #[default]
    Auto,
    /// The GPU; an error when no adapter is usable.
    Gpu,
    /// The CPU reference renderer.
    Cpu,
}

/// The process-wide GPU context (adapter chosen by [`GpuContext::new`] with the default
/// options: `WGPU_BACKEND` and `WGPU_ADAPTER_NAME` are honoured). Created on first use; a
/// failure is remembered and returned again (as [`Error::Gpu`]) without retrying.
pub fn shared_context() -> Result<&'static GpuContext> {
    static CONTEXT: OnceLock<std::result::Result<GpuContext, String>> = OnceLock::new();
    CONTEXT
        .get_or_init(|| GpuContext::new(GpuOptions::default()).map_err(|e| e.to_string()))
        .as_ref()
        .map_err(|e| Error::Gpu(e.strip_prefix("GPU: ").unwrap_or(e).to_string()))
}

/// The CPU-fallback line of `Auto` is said once per process, however many images follow.
static FALLBACK_SAID: std::sync::Once = std::sync::Once::new();

/// The best adapter's information, found once per process without opening a device.
fn best_adapter() -> std::result::Result<&'static wgpu::AdapterInfo, &'static str> {
    static BEST: OnceLock<std::result::Result<wgpu::AdapterInfo, String>> = OnceLock::new();
    BEST.get_or_init(|| GpuContext::best_adapter(&GpuOptions::default()).map_err(|e| e.to_string()))
        .as_ref()
        .map_err(String::as_str)
}

/// The context `backend` renders on: `Some` for the GPU, `None` for the CPU. `Auto` takes a
/// hardware adapter (logged at info level); with none, or only a software one (lavapipe,
/// slower than the CPU ray tracer), it says so in one warning line and returns `None`,
/// without opening a device.
pub fn select(backend: Backend) -> Result<Option<&'static GpuContext>> {
    match backend {
        Backend::Cpu => Ok(None),
        Backend::Gpu => shared_context().map(Some),
        Backend::Auto => match best_adapter() {
            Ok(info) if info.device_type == wgpu::DeviceType::Cpu => {
                FALLBACK_SAID.call_once(|| {
                    log::warn!(
                        "only a software GPU adapter ({}); working on the CPU, which is \
                         faster (--backend gpu forces the adapter)",
                        info.name
                    )
                });
                Ok(None)
            }
            Ok(_) => match shared_context() {
                Ok(context) => {
                    log::info!("rendering on the GPU: {}", context.describe());
                    Ok(Some(context))
                }
                Err(e) => {
                    FALLBACK_SAID.call_once(|| log::warn!("{e}; working on the CPU"));
                    Ok(None)
                }
            },
            Err(e) => {
                FALLBACK_SAID.call_once(|| log::warn!("{e}; working on the CPU"));
                Ok(None)
            }
        },
    }
}

/// A renderer for `prepared` that uses the per-vertex contrast the CPU already computed
/// (`prepare` always computes it), so the GPU and CPU images agree; the GPU computes it
/// (cached compute pass with the refinement passes) only where it is missing.
fn renderer(context: &GpuContext, prepared: &PreparedMesh) -> Result<GpuRenderer> {
    let shaded = &prepared.shaded;
    let Some(contrast) = &shaded.vertex_contrast else {
        return GpuRenderer::new(context, prepared);
    };
    // The landing points only serve the GPU's own cached pass, which the CPU's contrast
    // replaces here.
    let renderer = GpuRenderer::with_options(
        context,
        RenderInputs {
            mesh: MeshData::shaded(shaded),
            noise: &shaded.noise,
            contrast: prepared.contrast,
            surface_window: shaded.surface_window.as_ref(),
            landing: None,
        },
        GpuRenderOptions::default(),
    )?;
    renderer.set_cached_contrast(contrast)?;
    Ok(renderer)
}

/// Renders `job` raw or normalized on `backend` (see [`render_jobs`]).
pub fn render_job(
    prepared: &PreparedMesh,
    job: &JobSettings,
    normalization: Normalization,
    backend: Backend,
) -> Result<image::RgbImage> {
    let mut images = render_jobs(prepared, job, &[normalization], backend, &NoProgress)?;
    Ok(images.remove(0))
}

/// Renders `job` once per entry of `normalizations` (e.g. raw and normalized for a
/// side-by-side) on `backend`, reusing one GPU renderer (pipelines, uploaded mesh).
///
/// - `Cpu`: [`PreparedMesh::render_rgb_with_progress`] (the rows go to `progress`).
/// - `Gpu`: [`GpuRenderer::render`] (raw: [`GpuMode::Raw`]; vertex: [`GpuMode::Cached`] with
///   the prepared per-vertex contrast); an [`Error::Gpu`] when no adapter is usable.
/// - `Auto`: the GPU when an adapter is usable, else one warning and the CPU; a GPU failure
///   during the render also falls back to the CPU with a warning.
///
/// The job is validated first (size, supersampling, camera, tone), before any GPU work.
pub fn render_jobs(
    prepared: &PreparedMesh,
    job: &JobSettings,
    normalizations: &[Normalization],
    backend: Backend,
    progress: &dyn Progress,
) -> Result<Vec<image::RgbImage>> {
    job.render.validate()?;
    job.camera.validate()?;
    let cpu = || {
        normalizations
            .iter()
            .map(|&n| prepared.render_rgb_with_progress(job, n, progress))
            .collect::<Vec<_>>()
    };
    let Some(context) = select(backend)? else {
        return Ok(cpu());
    };
    let gpu = || -> Result<Vec<image::RgbImage>> {
        let renderer = renderer(context, prepared)?;
        normalizations
            .iter()
            .map(|&n| renderer.render(job, GpuMode::for_normalization(n)))
            .collect()
    };
    match gpu() {
        Ok(images) => Ok(images),
        Err(e @ Error::Gpu(_)) if backend == Backend::Auto => {
            log::warn!("{e}; rendering on the CPU");
            Ok(cpu())
        }
        Err(e) => Err(e),
    }
}

/// The unit-variance field (one sample per pixel, unlit; the `--16bit` output) on
/// `backend`, with the same fallbacks as [`render_jobs`].
pub fn render_unit_field_job(
    prepared: &PreparedMesh,
    job: &JobSettings,
    normalization: Normalization,
    backend: Backend,
) -> Result<MaskedField> {
    job.render.validate()?;
    job.camera.validate()?;
    let Some(context) = select(backend)? else {
        return Ok(prepared.render_unit_field(job, normalization));
    };
    let gpu = || {
        renderer(context, prepared)?
            .render_unit_field(job, GpuMode::for_normalization(normalization))
    };
    match gpu() {
        Ok(field) => Ok(field),
        Err(e @ Error::Gpu(_)) if backend == Backend::Auto => {
            log::warn!("{e}; rendering on the CPU");
            Ok(prepared.render_unit_field(job, normalization))
        }
        Err(e) => Err(e),
    }
}

/// Bakes `prepared` (see [`bake::bake`]) with the texture's inside texels shaded on
/// `backend`: the GPU's texture-space rasterization (`GpuRenderer::bake_texels`, the same
/// WGSL as the renders) or the CPU reference; `Auto` falls back to the CPU with a warning
/// when the GPU fails.
pub fn bake_job(
    prepared: &PreparedMesh,
    job: &JobSettings,
    settings: &BakeSettings,
    backend: Backend,
) -> Result<Baked> {
    let Some(context) = select(backend)? else {
        return bake::bake(prepared, job, settings);
    };
    let gpu = || -> Result<Baked> {
        let renderer = renderer(context, prepared)?;
        let shaded = &prepared.shaded;
        let contrast = shaded
            .vertex_contrast
            .as_deref()
            .ok_or_else(|| Error::param("the vertex contrast must be computed before baking"))?;
        let shade = |layout: &bake::atlas::Layout, side: u32| {
            renderer.bake_texels(
                MeshData::shaded(shaded),
                contrast,
                TexelLayout {
                    uvs: &layout.uvs,
                    triangles: &layout.triangles,
                    xref: &layout.xref,
                },
                side,
                &job.lut,
                &job.tone,
                job.render.filter,
            )
        };
        bake::bake_with(prepared, job, settings, Some(&shade))
    };
    match gpu() {
        Err(e @ Error::Gpu(_)) if backend == Backend::Auto => {
            log::warn!("{e}; baking on the CPU");
            bake::bake(prepared, job, settings)
        }
        other => other,
    }
}
