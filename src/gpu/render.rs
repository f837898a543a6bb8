//! The offline renderer: the noise-shaded mesh rasterized with wgpu (`shaders/render.wgsl`),
//! the GPU twin of [`PreparedMesh::render_rgb`] and [`PreparedMesh::render_unit_field`],
//! built on the embeddable API like any other application: a [`GpuMesh`], a
//! [`NoiseMaterial`] and [`ContrastPass`]es, with its own pipelines and targets.
//!
//! Four ways to get the per-vertex contrast `C = sqrt(V)` to the rasterizer ([`GpuMode`]):
//! none (raw noise divided by the analytic sigma), estimated in the vertex stage every frame
//! (the seed's Fig. 4: `local_contrast` for the tangent window, `surface_window_mean` after
//! a compute pass over the surface window's samples), written by a compute pass every frame,
//! or written once by the cached compute pass with the configured refinement passes. The
//! vertex stage and the compute passes call the same WGSL functions.
//!
//! The fragment stage shades like the CPU renderer (`gabornorm_unit_value` of
//! `shaders/shading.wgsl`): the interpolated normal turned to the viewer's side of the
//! triangle, the interpolated tangent direction projected onto it, `n / max(C, minC sigma)`,
//! target contrast, LUT (a 256 x 1 Rgba8Unorm texture, linear filtering), sRGB albedo to
//! linear, Lambert with ambient, into an Rgba8UnormSrgb target so MSAA resolves average in
//! linear light as the CPU averages its subpixel rays.
//!
//! Framing: the view-projection matrix is built from the CPU [`Camera`] framed on the
//! renderable triangles' bounds ([`crate::mesh::renderable_bounds`], as the CPU's scene), so
//! pixel centres `(x + 0.5, y + 0.5)` (y down) see the same points as the CPU's rays.
//! Images larger than a tile (at most `max_texture_dimension_2d`) are rendered tile by tile
//! with an adjusted projection. Supersampling `N >= 2` maps to 4x MSAA (where the formats
//! support it) with every sample shaded (sample-rate shading, like the CPU's `N x N` rays
//! per pixel; see [`GpuRenderOptions::sample_shading`]); `N = 1` to one sample at the pixel
//! centre.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3, Vec4};
use wgpu::util::DeviceExt;

use super::context::{ErrorScopes, GpuCapabilities, GpuContext};
use super::contrast::{ContrastPass, ContrastSchedule};
use super::material::{MaterialBinding, NoiseMaterial};
use super::mesh::{GpuMesh, MeshData};
use super::params::{GpuParams, GpuToneParams};
use super::reflect::{ReflectedLayout, Visibility};
use super::shaders;
use crate::colour::srgb_to_linear_vec3;
use crate::contrast::surface::SurfaceWindow;
use crate::contrast::{ContrastConfig, Landing, Window, landing_points};
use crate::error::{Error, Result};
use crate::field::Field;
use crate::noise::{GaborNoise, SurfacePoint};
use crate::pipeline::{JobSettings, PreparedMesh};
use crate::progress::NoProgress;
use crate::render::{Camera, Lighting, MaskedField};
use crate::shading::{Normalization, ToneParams};

mod frame;
mod pipelines;
mod texture;
mod view;
pub use frame::GpuFrame;
pub use texture::TexelLayout;
pub use view::{GpuView, ViewShading, ViewTarget};

/// Where the vertex contrast comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GpuMode {
    /// No normalization: the noise divided by the analytic global sigma.
    Raw,
    /// The vertex stage estimates the windowed variance every frame (single pass; the
    /// configured iterations are not used): [`ContrastSchedule::VertexStage`].
    RealTime,
    /// A compute pass writes the contrast every frame, with the configured passes; the
    /// vertex stage reads it as a vertex attribute: [`ContrastSchedule::EveryFrame`].
    RealTimeCompute,
    /// A compute pass writes the contrast once (with the configured refinement passes), the
    /// vertex stage reads it as a vertex attribute: [`ContrastSchedule::Cached`].
    Cached,
    /// A compute pass refines the contrast one pass per frame after each change of the noise
    /// until the configured passes are done (the frame after `k` frames shows the `k`-pass
    /// contrast), the vertex stage reads it as a vertex attribute:
    /// [`ContrastSchedule::Progressive`].
    Progressive,
}

impl GpuMode {
    /// The mode that renders `normalization` (vertex normalization uses the cached contrast).
    pub fn for_normalization(normalization: Normalization) -> GpuMode {
        match normalization {
            Normalization::None => GpuMode::Raw,
            Normalization::Vertex => GpuMode::Cached,
        }
    }

    /// Whether the contrast reaches the vertex stage as a vertex buffer.
    fn reads_contrast_buffer(self) -> bool {
        matches!(
            self,
            GpuMode::RealTimeCompute | GpuMode::Cached | GpuMode::Progressive
        )
    }
}

/// Rendering choices that have no CPU counterpart.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GpuRenderOptions {
    /// With MSAA, shade every sample (sample-rate shading: the noise is supersampled like the
    /// CPU's `N x N` rays). False shades once per pixel (at the centroid), so MSAA only
    /// smooths silhouettes: cheaper, closer to a game's real-time frame.
    pub sample_shading: bool,
    /// Use MSAA (4x) for supersampling >= 2 where the formats support it.
    pub msaa: bool,
    /// Largest tile side in pixels (capped by the device's `max_texture_dimension_2d`).
    pub max_tile: u32,
}

impl Default for GpuRenderOptions {
    fn default() -> Self {
        GpuRenderOptions {
            sample_shading: true,
            msaa: true,
            max_tile: 2048,
        }
    }
}

/// The footprint filter's `Frame.forward.w`: 0 off; else the shaded sample's extent in units
/// of the pixel derivatives, `1 / sqrt(samples)` where MSAA shades every sample (as the CPU's
/// `N x N` subpixel rays filter by `1 / N` of a pixel), 1 where it shades once a pixel.
fn footprint_scale(filter: bool, samples: u32, interpolation: Interpolation) -> f32 {
    match (filter, interpolation) {
        (false, _) => 0.0,
        (true, Interpolation::Sample) => 1.0 / (samples as f32).sqrt(),
        (true, _) => 1.0,
    }
}

/// WGSL `Frame` of `render.wgsl` (128 bytes): camera, light and lighting mode.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuFrameParams {
    /// World to clip space, column-major.
    pub view_proj: [[f32; 4]; 4],
    /// xyz: eye; w: 1 perspective, 0 orthographic.
    pub eye: [f32; 4],
    /// xyz: viewing direction; w: the footprint filter (0 off, else the shaded sample's
    /// extent in pixel derivatives: `1 / sqrt(samples)` with per-sample MSAA shading).
    pub forward: [f32; 4],
    /// xyz: unit direction towards the light; w: ambient.
    pub light: [f32; 4],
    /// x: 0 unlit, 1 Lambert.
    pub mode: [u32; 4],
}

/// The view-projection matrix of `camera` (wgpu clip space: x right, y up, depth in [0, 1])
/// with the depth range fitted to the box `bounds`: the continuous pixel `(px, py)` of the
/// CPU camera (y down) is at NDC `(2 px / w - 1, 1 - 2 py / h)`, so the rasterizer's pixel
/// centres are the CPU rays' (`Camera::ray`, `Camera::project`).
pub fn view_projection(camera: &Camera, bounds: (Vec3, Vec3)) -> Mat4 {
    let (w, h) = (camera.width() as f32, camera.height() as f32);
    let (eye, right, up, forward) = (
        camera.position(),
        camera.right(),
        camera.up(),
        camera.forward(),
    );
    let (lo, hi) = bounds;
    let (mut z_min, mut z_max) = (f32::INFINITY, f32::NEG_INFINITY);
    for i in 0..8 {
        let c = Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        );
        let z = (c - eye).dot(forward);
        z_min = z_min.min(z);
        z_max = z_max.max(z);
    }
    if !(z_min.is_finite() && z_max.is_finite()) {
        (z_min, z_max) = (0.0, 1.0);
    }
    let margin = 0.01 * (z_max - z_min) + 1e-6 * (1.0 + z_max.abs());
    let row = |v: Vec3, s: f32| Vec4::new(v.x * s, v.y * s, v.z * s, -v.dot(eye) * s);
    let view_z = row(forward, 1.0);
    let (rx, ry, rz, rw) = match camera.pixel_size_world() {
        None => {
            let tan_half = (0.5 * camera.fov_y_deg().unwrap_or(35.0).to_radians()).tan();
            let far = z_max + margin;
            let near = (z_min - margin).max(far * 1e-4);
            // z_ndc = far (z - near) / ((far - near) z); w = z.
            let a = far / (far - near);
            (
                row(right, 1.0 / (tan_half * w / h)),
                row(up, 1.0 / tan_half),
                view_z * a - Vec4::new(0.0, 0.0, 0.0, near * a),
                view_z,
            )
        }
        Some(pixel_size) => {
            let near = z_min - margin;
            let far = z_max + margin;
            let s = 1.0 / (far - near);
            (
                row(right, 2.0 / (w * pixel_size)),
                row(up, 2.0 / (h * pixel_size)),
                view_z * s - Vec4::new(0.0, 0.0, 0.0, near * s),
                Vec4::new(0.0, 0.0, 0.0, 1.0),
            )
        }
    };
    Mat4::from_cols(rx, ry, rz, rw).transpose()
}

/// How the varyings are interpolated (the `INTERPOLATION` token of `render.wgsl`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Interpolation {
    /// Pixel centres (one sample).
    Center,
    /// Once per pixel with MSAA, inside the triangle.
    Centroid,
    /// Every MSAA sample shaded.
    Sample,
}

impl Interpolation {
    fn attribute(self) -> &'static str {
        match self {
            Interpolation::Center => "",
            Interpolation::Centroid => "@interpolate(perspective, centroid)",
            Interpolation::Sample => "@interpolate(perspective, sample)",
        }
    }
}

/// The render shader: the library at group 0 and `render.wgsl` with the varyings'
/// interpolation (`""`, `"@interpolate(perspective, centroid)"` or `"@interpolate(perspective,
/// sample)"`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Target {
    /// Lit colour, Rgba8UnormSrgb.
    Rgb,
    /// (unit value, covered), Rg32Float, one sample.
    Unit,
    /// The vertex contrast as a heat map (`C / sigma - 0.5` through the LUT, lit), a colour
    /// format: [`view::ViewShading::ContrastHeat`].
    Heat,
}

impl Target {
    /// The offscreen frames' format.
    fn format(self) -> wgpu::TextureFormat {
        match self {
            Target::Rgb | Target::Heat => wgpu::TextureFormat::Rgba8UnormSrgb,
            Target::Unit => wgpu::TextureFormat::Rg32Float,
        }
    }
    fn bytes_per_pixel(self) -> u32 {
        match self {
            Target::Rgb | Target::Heat => 4,
            Target::Unit => 8,
        }
    }
    fn entry(self) -> &'static str {
        match self {
            Target::Rgb => "fs_rgb",
            Target::Unit => "fs_unit",
            Target::Heat => "fs_heat",
        }
    }
}

/// The depth format of every render pass the renderer draws in (an application's pass that
/// draws a [`GpuView`] has a depth attachment of this format).
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// MSAA sample count used for supersampling >= 2.
pub const MSAA_SAMPLES: u32 = 4;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct PipelineKey {
    mode: GpuMode,
    target: Target,
    format: wgpu::TextureFormat,
    samples: u32,
    interpolation: Interpolation,
}

/// What a [`GpuRenderer`] draws: the mesh as slices, its noise and contrast settings, and the
/// data the CPU precomputes for the contrast passes (handed over, never a BVH).
pub struct RenderInputs<'a> {
    pub mesh: MeshData<'a>,
    pub noise: &'a GaborNoise,
    pub contrast: ContrastConfig,
    /// The surface window the CPU built for this mesh and `contrast` (built here when
    /// `None` and the window is the surface one).
    pub surface_window: Option<&'a SurfaceWindow>,
    /// Where the tangent window's samples land on the surface
    /// ([`crate::contrast::landing_points`]); without them the tangent window's cached
    /// contrast is the single pass.
    pub landing: Option<&'a [Landing]>,
}

/// A mesh on the GPU with its noise, render pipelines (built on first use), contrast passes
/// (built on first use) and the cached contrast (computed on first use, or uploaded).
pub struct GpuRenderer {
    context: GpuContext,
    options: GpuRenderOptions,
    caps: GpuCapabilities,
    mesh: GpuMesh,
    material: NoiseMaterial,
    contrast: ContrastConfig,
    positions: Vec<Vec3>,
    points: Vec<SurfacePoint>,
    window: Option<SurfaceWindow>,
    landing: Option<Vec<Landing>>,
    frame_layout: ReflectedLayout,
    sampler: wgpu::Sampler,
    modules: Mutex<HashMap<Interpolation, wgpu::ShaderModule>>,
    pipelines: Mutex<HashMap<PipelineKey, wgpu::RenderPipeline>>,
    passes: Mutex<HashMap<ContrastSchedule, Arc<ContrastPass>>>,
    cached: Mutex<Option<wgpu::Buffer>>,
    scope: ErrorScopes,
}

impl std::fmt::Debug for GpuRenderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuRenderer")
            .field("adapter", &self.context.describe())
            .field("vertices", &self.mesh.vertex_count())
            .field("triangles", &(self.mesh.index_count() / 3))
            .field("options", &self.options)
            .finish_non_exhaustive()
    }
}

impl GpuRenderer {
    /// Uploads `prepared` (mesh, noise, contrast settings, its surface window; for the
    /// tangent window's refinement passes the landing points, found with its scene) with
    /// the default options.
    pub fn new(context: &GpuContext, prepared: &PreparedMesh) -> Result<Self> {
        Self::for_prepared(
            context,
            prepared,
            prepared.contrast,
            GpuRenderOptions::default(),
        )
    }

    /// [`GpuRenderer::new`] with other contrast settings (same stationarity scale) and
    /// options, e.g. the tangent window for comparison.
    pub fn for_prepared(
        context: &GpuContext,
        prepared: &PreparedMesh,
        contrast: ContrastConfig,
        options: GpuRenderOptions,
    ) -> Result<Self> {
        let shaded = &prepared.shaded;
        let landing = (contrast.window == Window::Tangent && contrast.iterations > 1).then(|| {
            let points: Vec<SurfacePoint> = (0..shaded.mesh.positions.len())
                .map(|i| shaded.vertex_point(i))
                .collect();
            landing_points(&prepared.scene, &points, &contrast, &NoProgress)
        });
        Self::with_options(
            context,
            RenderInputs {
                mesh: MeshData::shaded(shaded),
                noise: &shaded.noise,
                contrast,
                surface_window: shaded.surface_window.as_ref(),
                landing: landing.as_deref(),
            },
            options,
        )
    }

    /// Uploads `inputs`. Checks the mesh and the contrast settings before any GPU work.
    pub fn with_options(
        context: &GpuContext,
        inputs: RenderInputs<'_>,
        options: GpuRenderOptions,
    ) -> Result<Self> {
        inputs.mesh.validate()?;
        inputs.contrast.validate()?;
        let sigma = inputs.noise.variance_3d().sqrt();
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(Error::param(format!(
                "the noise's sigma must be positive, got {sigma}"
            )));
        }
        let points = inputs.mesh.shading_points();
        let window = match inputs.contrast.window {
            Window::Tangent => None,
            Window::Surface { spacing } => {
                let spacing = spacing * inputs.contrast.stationarity;
                match inputs.surface_window {
                    Some(w)
                        if w.built_for(inputs.contrast.stationarity, spacing)
                            && w.vertex_count() == points.len() =>
                    {
                        Some(w.clone())
                    }
                    _ => Some(SurfaceWindow::build(
                        &points,
                        inputs.mesh.triangles,
                        inputs.contrast.stationarity,
                        spacing,
                    )?),
                }
            }
        };
        let mesh = GpuMesh::new(context, inputs.mesh)?;
        let layers: Vec<(&GaborNoise, f32)> = inputs
            .mesh
            .layers
            .iter()
            .map(|l| (&l.noise, l.weight))
            .collect();
        let material = NoiseMaterial::layered(
            context,
            inputs.noise,
            inputs.mesh.weight,
            &layers,
            &inputs.contrast,
        )?;
        let device = context.device();
        let scope = ErrorScopes::new(device);
        let interface = shaders::render_interface()?;
        let (frame_layout, sampler) = scope.run("setting up the renderer", || {
            let frame_layout = interface.layout(
                device,
                "gabornorm frame bind group",
                1,
                &[],
                Visibility::Used,
            );
            let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("gabornorm LUT sampler"),
                address_mode_u: wgpu::AddressMode::ClampToEdge,
                address_mode_v: wgpu::AddressMode::ClampToEdge,
                address_mode_w: wgpu::AddressMode::ClampToEdge,
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                ..Default::default()
            });
            (frame_layout, sampler)
        })?;
        Ok(GpuRenderer {
            context: context.clone(),
            options,
            caps: context.capabilities(),
            mesh,
            material,
            contrast: inputs.contrast,
            positions: inputs.mesh.positions.to_vec(),
            points,
            window,
            landing: inputs.landing.map(<[Landing]>::to_vec),
            frame_layout,
            sampler,
            modules: Mutex::new(HashMap::new()),
            pipelines: Mutex::new(HashMap::new()),
            passes: Mutex::new(HashMap::new()),
            cached: Mutex::new(None),
            scope,
        })
    }

    /// The uploaded noise.
    pub fn material(&self) -> &NoiseMaterial {
        &self.material
    }

    /// Whether this adapter can run [`GpuMode::RealTime`] (storage buffers in vertex shaders).
    pub fn supports_real_time(&self) -> bool {
        self.caps.vertex_storage
    }

    /// The MSAA sample count a render with `supersampling` uses.
    pub fn sample_count(&self, supersampling: u32) -> u32 {
        if supersampling >= 2 && self.options.msaa && self.caps.msaa4 {
            MSAA_SAMPLES
        } else {
            1
        }
    }

    /// The contrast pass of `schedule`, built on first use.
    pub fn contrast_pass(&self, schedule: ContrastSchedule) -> Result<Arc<ContrastPass>> {
        let mut passes = self.passes.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(p) = passes.get(&schedule) {
            return Ok(p.clone());
        }
        let pass = Arc::new(match &self.window {
            Some(window) => ContrastPass::surface(
                &self.context,
                &self.material,
                &self.positions,
                window,
                &self.contrast,
                schedule,
            )?,
            None => ContrastPass::tangent(
                &self.context,
                &self.material,
                &self.points,
                &self.contrast,
                self.landing.as_deref(),
                schedule,
            )?,
        });
        passes.insert(schedule, pass.clone());
        Ok(pass)
    }

    /// The cached contrast buffer: uploaded, or computed on first use by the cached contrast
    /// pass (submitted, waited for).
    fn cached_buffer(&self) -> Result<wgpu::Buffer> {
        let mut cached = self.cached.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(buffer) = &*cached {
            return Ok(buffer.clone());
        }
        let pass = self.contrast_pass(ContrastSchedule::Cached)?;
        let device = self.context.device();
        self.scope.run("computing the cached contrast", || {
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("gabornorm cached contrast"),
            });
            pass.record(&mut encoder, &self.material);
            self.context.queue().submit([encoder.finish()]);
        })?;
        self.context.wait("computing the cached contrast")?;
        let buffer = pass.contrast_buffer().clone();
        *cached = Some(buffer.clone());
        Ok(buffer)
    }

    /// Computes the cached contrast now (it is otherwise computed by the first
    /// [`GpuMode::Cached`] render), e.g. to time it apart from the frames.
    pub fn compute_cached_contrast(&self) -> Result<()> {
        self.cached_buffer().map(|_| ())
    }

    /// The cached per-vertex contrast, read back (computed first if needed).
    pub fn cached_contrast(&self) -> Result<Vec<f32>> {
        let buffer = self.cached_buffer()?;
        let bytes = self
            .context
            .read_buffer(&buffer, "reading the contrast back")?;
        let mut values: Vec<f32> = bytemuck::pod_collect_to_vec(&bytes);
        values.truncate(self.mesh.vertex_count() as usize);
        Ok(values)
    }

    /// Replaces the cached contrast by `contrast` (one value per vertex), e.g. the CPU's
    /// [`crate::shading::ShadedMesh::vertex_contrast`], so that [`GpuMode::Cached`] renders
    /// use it.
    pub fn set_cached_contrast(&self, contrast: &[f32]) -> Result<()> {
        let n = self.mesh.vertex_count() as usize;
        if contrast.len() != n {
            return Err(Error::param(format!(
                "{} contrast values for {n} vertices",
                contrast.len()
            )));
        }
        let buffer = self.scope.run("uploading the vertex contrast", || {
            self.context
                .device()
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("gabornorm vertex contrast"),
                    contents: bytemuck::cast_slice(contrast),
                    usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_SRC,
                })
        })?;
        *self.cached.lock().unwrap_or_else(|e| e.into_inner()) = Some(buffer);
        Ok(())
    }

    /// Renders the LUT-coloured, lit image of `job` (camera, size, supersampling, background,
    /// lighting, tone, LUT; the contrast settings are the renderer's).
    pub fn render(&self, job: &JobSettings, mode: GpuMode) -> Result<image::RgbImage> {
        let frame = self.frame(job, mode)?;
        frame.submit(true)?;
        frame.read_rgb()
    }

    /// [`GpuRenderer::render`] through `camera` instead of the job's (the twin of
    /// [`PreparedMesh::render_rgb_through`]).
    pub fn render_through(
        &self,
        camera: &Camera,
        job: &JobSettings,
        mode: GpuMode,
    ) -> Result<image::RgbImage> {
        let frame = self.build_frame_through(Some(camera), job, mode, Target::Rgb)?;
        frame.submit(true)?;
        frame.read_rgb()
    }

    /// The unit-variance noise field, one sample per pixel centre, unlit (the GPU twin of
    /// [`PreparedMesh::render_unit_field`]).
    pub fn render_unit_field(&self, job: &JobSettings, mode: GpuMode) -> Result<MaskedField> {
        let frame = self.build_frame(job, mode, Target::Unit)?;
        frame.submit(true)?;
        frame.read_unit()
    }

    /// Everything a colour frame needs (pipeline, targets, bind groups, readback buffers)
    /// without drawing it: [`GpuFrame::submit`] draws (and waits), [`GpuFrame::read_rgb`]
    /// reads back. For benchmarks that time the frame apart from the setup and readback.
    pub fn frame(&self, job: &JobSettings, mode: GpuMode) -> Result<GpuFrame> {
        self.build_frame(job, mode, Target::Rgb)
    }

    /// The mode that renders `mode` on this mesh: a window that gathers at nodes cannot be
    /// gathered per vertex in the vertex stage, so its real time is the every-frame compute
    /// passes (the same single-pass estimate when one pass is configured).
    pub fn effective_mode(&self, mode: GpuMode) -> GpuMode {
        match (&self.window, mode) {
            (Some(window), GpuMode::RealTime) if window.nodes.is_some() => GpuMode::RealTimeCompute,
            _ => mode,
        }
    }

    /// The uploaded mesh.
    pub fn mesh(&self) -> &GpuMesh {
        &self.mesh
    }

    /// The surface window the contrast passes gather (`None` for the tangent window).
    pub fn surface_window(&self) -> Option<&SurfaceWindow> {
        self.window.as_ref()
    }

    /// The contrast settings.
    pub fn contrast(&self) -> &ContrastConfig {
        &self.contrast
    }

    /// The frame bind group (group 1 of `render.wgsl`): `params` and the 256 x 1 LUT.
    fn frame_bind_group(&self, uniform: &wgpu::Buffer, lut: &wgpu::TextureView) -> wgpu::BindGroup {
        self.frame_layout.bind(
            self.context.device(),
            &[
                ("frame", uniform.as_entire_binding()),
                ("lut_texture", wgpu::BindingResource::TextureView(lut)),
                ("lut_sampler", wgpu::BindingResource::Sampler(&self.sampler)),
            ],
        )
    }

    /// The material bound with `tone` for `mode` (raw: the global sigma; otherwise the
    /// vertex contrast).
    fn tone_binding(&self, tone: &ToneParams, mode: GpuMode) -> Result<MaterialBinding> {
        let normalization = match mode {
            GpuMode::Raw => Normalization::None,
            _ => Normalization::Vertex,
        };
        self.material.binding(&GpuParams {
            tone: GpuToneParams::new(self.material.sigma(), tone, normalization),
            ..*self.material.params()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::CameraSpec;
    use glam::Vec2;

    #[test]
    fn frame_params_are_laid_out_as_the_wgsl_declares_them() {
        use crate::gpu::shaders::reflect::{layout, validate};
        assert_eq!(size_of::<GpuFrameParams>(), 128);
        let (_, span) = layout(&validate(&shaders::render_shader("")), "Frame");
        assert_eq!(span as usize, size_of::<GpuFrameParams>());
    }

    /// NDC of `p` through `m`, as continuous pixel coordinates of a `w x h` image (y down).
    pub(super) fn to_pixels(m: Mat4, p: Vec3, w: u32, h: u32) -> (Vec2, f32) {
        let c = m * p.extend(1.0);
        let ndc = c.truncate() / c.w;
        (
            Vec2::new(
                0.5 * (ndc.x + 1.0) * w as f32,
                0.5 * (1.0 - ndc.y) * h as f32,
            ),
            ndc.z,
        )
    }

    #[test]
    fn view_projection_matches_the_cpu_camera() {
        let (lo, hi) = (Vec3::new(-1.0, -0.5, -2.0), Vec3::new(2.0, 1.5, 1.0));
        for spec in [
            CameraSpec::default(),
            CameraSpec::Top,
            CameraSpec::Orbit {
                yaw_deg: 120.0,
                pitch_deg: 20.0,
                fov_deg: 35.0,
            },
        ] {
            for (w, h) in [(256, 256), (300, 200), (128, 400)] {
                let camera = Camera::frame(spec, lo, hi, w, h);
                let m = view_projection(&camera, (lo, hi));
                for (px, py) in [(0.5, 0.5), (10.5, 100.5), (w as f32 - 0.5, h as f32 / 2.0)] {
                    let (o, d) = camera.ray(px, py);
                    // The point on the ray at the depth of the box's centre.
                    let t = (0.5 * (lo + hi) - o).dot(camera.forward()) / d.dot(camera.forward());
                    let (pixel, z) = to_pixels(m, o + d * t, w, h);
                    assert!(
                        (pixel - Vec2::new(px, py)).length() < 2e-3,
                        "{spec:?} {w}x{h}: ray through ({px}, {py}) lands at {pixel}"
                    );
                    assert!(
                        (0.0..=1.0).contains(&z),
                        "{spec:?} {w}x{h} ({px}, {py}): depth {z}"
                    );
                }
                // The whole box is inside the depth range.
                for i in 0..8 {
                    let c = Vec3::new(
                        if i & 1 == 0 { lo.x } else { hi.x },
                        if i & 2 == 0 { lo.y } else { hi.y },
                        if i & 4 == 0 { lo.z } else { hi.z },
                    );
                    let (_, z) = to_pixels(m, c, w, h);
                    assert!((0.0..=1.0).contains(&z), "{spec:?}: corner depth {z}");
                }
            }
        }
    }
}
