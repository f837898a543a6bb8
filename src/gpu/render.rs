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
use super::readback::TextureReadback;
use super::reflect::{ReflectedLayout, Visibility};
use super::shaders;
use crate::contrast::surface::SurfaceWindow;
use crate::contrast::{ContrastConfig, Landing, Window, landing_points};
use crate::error::{Error, Result};
use crate::field::Field;
use crate::noise::{GaborNoise, SurfacePoint};
use crate::pipeline::{JobSettings, PreparedMesh};
use crate::progress::NoProgress;
use crate::render::{Camera, Lighting, MaskedField, srgb_to_linear_vec3};
use crate::shading::{Normalization, ToneParams};

mod texture;
mod view;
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
        matches!(self, GpuMode::RealTimeCompute | GpuMode::Cached)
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

/// A rectangle of the image, in pixels (y down).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Tile {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

/// The tiles of side at most `side` covering a `width x height` image, row by row.
fn tiles(width: u32, height: u32, side: u32) -> Vec<Tile> {
    let side = side.max(1);
    let mut out = Vec::new();
    for y in (0..height).step_by(side as usize) {
        for x in (0..width).step_by(side as usize) {
            out.push(Tile {
                x,
                y,
                width: side.min(width - x),
                height: side.min(height - y),
            });
        }
    }
    out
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

/// The matrix that maps the clip space of a `width x height` image to that of `tile`: the
/// tile's pixels fill its own viewport, with the same pixel centres.
fn tile_matrix(width: u32, height: u32, tile: Tile) -> Mat4 {
    let (w, h) = (width as f32, height as f32);
    let (x0, y0, tw, th) = (
        tile.x as f32,
        tile.y as f32,
        tile.width as f32,
        tile.height as f32,
    );
    Mat4::from_cols(
        Vec4::new(w / tw, 0.0, 0.0, (w - 2.0 * x0 - tw) / tw),
        Vec4::new(0.0, h / th, 0.0, (th - h + 2.0 * y0) / th),
        Vec4::new(0.0, 0.0, 1.0, 0.0),
        Vec4::new(0.0, 0.0, 0.0, 1.0),
    )
    .transpose()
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

    fn module(&self, interpolation: Interpolation) -> Result<wgpu::ShaderModule> {
        let mut modules = self.modules.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(m) = modules.get(&interpolation) {
            return Ok(m.clone());
        }
        let source = shaders::render_shader(interpolation.attribute());
        let module = self.scope.run("compiling shaders/render.wgsl", || {
            self.context
                .device()
                .create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some("gabornorm render.wgsl"),
                    source: wgpu::ShaderSource::Wgsl(source.into()),
                })
        })?;
        modules.insert(interpolation, module.clone());
        Ok(module)
    }

    /// The vertex entry point of `mode` and, for the vertex-stage surface window, the layout
    /// of its window group.
    fn vertex_stage(
        &self,
        mode: GpuMode,
    ) -> Result<(
        &'static str,
        Option<(wgpu::BindGroupLayout, wgpu::BindGroup)>,
    )> {
        Ok(match mode {
            GpuMode::Raw => ("vs_raw", None),
            GpuMode::RealTimeCompute | GpuMode::Cached => ("vs_cached", None),
            GpuMode::RealTime => match &self.window {
                None => ("vs_realtime", None),
                Some(_) => {
                    let pass = self.contrast_pass(ContrastSchedule::VertexStage)?;
                    let (layout, group) = pass
                        .vertex_stage_window()
                        .ok_or_else(|| Error::Gpu("no vertex-stage window".into()))?;
                    ("vs_realtime_surface", Some((layout.clone(), group.clone())))
                }
            },
        })
    }

    fn pipeline(&self, key: PipelineKey) -> Result<wgpu::RenderPipeline> {
        if let Some(p) = self
            .pipelines
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(&key)
        {
            return Ok(p.clone());
        }
        let module = self.module(key.interpolation)?;
        let (entry, window) = self.vertex_stage(key.mode)?;
        let contrast_attribute = [ContrastPass::vertex_attribute(3)];
        let mut buffers = vec![Some(GpuMesh::vertex_layout())];
        if key.mode.reads_contrast_buffer() {
            buffers.push(Some(wgpu::VertexBufferLayout {
                array_stride: 4,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &contrast_attribute,
            }));
        }
        let label = format!("gabornorm {entry} {:?} x{}", key.target, key.samples);
        let device = self.context.device();
        let pipeline = self
            .scope
            .run(&format!("building the {label} pipeline"), || {
                let mut groups = vec![
                    Some(self.material.layout()),
                    Some(&self.frame_layout.layout),
                ];
                if let Some((layout, _)) = &window {
                    groups.push(Some(layout));
                }
                let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some(&label),
                    bind_group_layouts: &groups,
                    immediate_size: 0,
                });
                device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(&label),
                    layout: Some(&layout),
                    vertex: wgpu::VertexState {
                        module: &module,
                        entry_point: Some(entry),
                        compilation_options: Default::default(),
                        buffers: &buffers,
                    },
                    primitive: wgpu::PrimitiveState {
                        topology: wgpu::PrimitiveTopology::TriangleList,
                        // The CPU ray caster sees both sides of every triangle.
                        cull_mode: None,
                        ..Default::default()
                    },
                    depth_stencil: Some(wgpu::DepthStencilState {
                        format: DEPTH_FORMAT,
                        depth_write_enabled: Some(true),
                        depth_compare: Some(wgpu::CompareFunction::Less),
                        stencil: Default::default(),
                        bias: Default::default(),
                    }),
                    multisample: wgpu::MultisampleState {
                        count: key.samples,
                        mask: !0,
                        alpha_to_coverage_enabled: false,
                    },
                    fragment: Some(wgpu::FragmentState {
                        module: &module,
                        entry_point: Some(key.target.entry()),
                        compilation_options: Default::default(),
                        targets: &[Some(wgpu::ColorTargetState {
                            format: key.format,
                            blend: None,
                            write_mask: wgpu::ColorWrites::ALL,
                        })],
                    }),
                    multiview_mask: None,
                    cache: None,
                })
            })?;
        self.pipelines
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(key, pipeline.clone());
        Ok(pipeline)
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

    fn build_frame(&self, job: &JobSettings, mode: GpuMode, target: Target) -> Result<GpuFrame> {
        self.build_frame_through(None, job, mode, target)
    }

    /// A frame through `camera`, or the job's camera framed on the mesh.
    fn build_frame_through(
        &self,
        camera: Option<&Camera>,
        job: &JobSettings,
        mode: GpuMode,
        target: Target,
    ) -> Result<GpuFrame> {
        let mode = self.effective_mode(mode);
        // Every check before any GPU work.
        job.render.validate()?;
        job.camera.validate()?;
        let tone = job.tone;
        tone.validate()?;
        if mode == GpuMode::RealTime && !self.caps.vertex_storage {
            return Err(Error::Gpu(format!(
                "{} cannot read storage buffers in vertex shaders: the vertex-stage real-time \
                 mode needs them (use the compute real-time or the cached mode)",
                self.context.describe()
            )));
        }
        if target == Target::Unit && !self.caps.rg32float_target {
            return Err(Error::Gpu(format!(
                "{} cannot render to Rg32Float",
                self.context.describe()
            )));
        }
        let (width, height) = (job.render.width, job.render.height);
        let samples = match target {
            Target::Rgb | Target::Heat => self.sample_count(job.render.supersampling),
            Target::Unit => 1,
        };
        if target == Target::Rgb && job.render.supersampling >= 2 && samples == 1 {
            log::warn!(
                "{}: no {MSAA_SAMPLES}x MSAA for these formats, rendering one sample per pixel",
                self.context.describe()
            );
        }
        let interpolation = if samples == 1 {
            Interpolation::Center
        } else if self.options.sample_shading && self.caps.sample_shading {
            Interpolation::Sample
        } else {
            Interpolation::Centroid
        };
        let footprint = footprint_scale(job.render.filter, samples, interpolation);
        let pipeline = self.pipeline(PipelineKey {
            mode,
            target,
            format: target.format(),
            samples,
            interpolation,
        })?;
        let (contrast, contrast_pass) = match mode {
            GpuMode::Raw => (None, None),
            GpuMode::Cached => (Some(self.cached_buffer()?), None),
            GpuMode::RealTimeCompute => {
                let pass = self.contrast_pass(ContrastSchedule::EveryFrame)?;
                (Some(pass.contrast_buffer().clone()), Some(pass))
            }
            GpuMode::RealTime => (
                None,
                Some(self.contrast_pass(ContrastSchedule::VertexStage)?),
            ),
        };
        let window_group = self.vertex_stage(mode)?.1.map(|(_, group)| group);
        let noise = self.tone_binding(&tone, mode)?;

        let bounds = self.mesh.bounds();
        let camera = camera
            .copied()
            .unwrap_or_else(|| Camera::frame(job.camera, bounds.0, bounds.1, width, height));
        let view_proj = view_projection(&camera, bounds);
        let light = match job.render.lighting {
            Lighting::Unlit => Vec4::ZERO,
            Lighting::Lambert { direction, ambient } => {
                direction.normalize_or_zero().extend(ambient)
            }
        };
        let mode_bits = crate::gpu::codes::lighting(&job.render.lighting);
        let perspective = camera.pixel_size_world().is_none();
        let side = self
            .options
            .max_tile
            .clamp(1, self.caps.max_texture_side.max(1));
        let tile_list = tiles(width, height, side);
        let (target_w, target_h) = (width.min(side), height.min(side));
        let bpp = target.bytes_per_pixel();
        let device = self.context.device();

        self.scope.run("setting up the frame", || {
            let lut = view::lut_texture(self, &job.lut, job.render.filter, "gabornorm LUT");
            let lut_view = lut.create_view(&Default::default());
            let texture = |label, format, sample_count, usage| {
                device.create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: wgpu::Extent3d {
                        width: target_w,
                        height: target_h,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
            };
            let resolve = texture(
                "gabornorm colour",
                target.format(),
                1,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            );
            let msaa = (samples > 1).then(|| {
                texture(
                    "gabornorm colour (multisampled)",
                    target.format(),
                    samples,
                    wgpu::TextureUsages::RENDER_ATTACHMENT,
                )
                .create_view(&Default::default())
            });
            let depth = texture(
                "gabornorm depth",
                DEPTH_FORMAT,
                samples,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            )
            .create_view(&Default::default());
            let tile_targets = tile_list
                .iter()
                .map(|&tile| {
                    let params = GpuFrameParams {
                        view_proj: (tile_matrix(width, height, tile) * view_proj)
                            .to_cols_array_2d(),
                        eye: camera.position().extend(perspective as u32 as f32).into(),
                        forward: camera.forward().extend(footprint).into(),
                        light: light.into(),
                        mode: [mode_bits, 0, 0, 0],
                    };
                    let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("gabornorm frame"),
                        contents: bytemuck::bytes_of(&params),
                        usage: wgpu::BufferUsages::UNIFORM,
                    });
                    let bind_group = self.frame_bind_group(&uniform, &lut_view);
                    let readback = TextureReadback::new(device, tile.width, tile.height, bpp);
                    TileTarget {
                        tile,
                        bind_group,
                        readback,
                    }
                })
                .collect();
            let clear = match target {
                Target::Rgb | Target::Heat => {
                    let bg = srgb_to_linear_vec3(job.render.background);
                    wgpu::Color {
                        r: bg.x as f64,
                        g: bg.y as f64,
                        b: bg.z as f64,
                        a: 1.0,
                    }
                }
                Target::Unit => wgpu::Color::TRANSPARENT,
            };
            GpuFrame {
                context: self.context.clone(),
                scope: ErrorScopes::new(device),
                pipeline,
                noise,
                vertices: self.mesh.vertex_buffer().clone(),
                indices: self.mesh.index_buffer().clone(),
                index_count: self.mesh.index_count(),
                contrast,
                contrast_pass: contrast_pass.map(|p| {
                    (
                        p,
                        self.material.bind_group().clone(),
                        self.material.generation(),
                    )
                }),
                window_group,
                resolve,
                msaa,
                depth,
                clear,
                tiles: tile_targets,
                width,
                height,
                target,
                copied: AtomicBool::new(false),
            }
        })
    }
}

struct TileTarget {
    tile: Tile,
    bind_group: wgpu::BindGroup,
    readback: TextureReadback,
}

/// One prepared frame: pipeline, bind groups, targets and readback buffers. Owns (clones
/// of) every GPU object it uses.
pub struct GpuFrame {
    context: GpuContext,
    scope: ErrorScopes,
    pipeline: wgpu::RenderPipeline,
    /// The material bound with this frame's tone (group 0 of the draw).
    noise: MaterialBinding,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    /// The contrast vertex buffer (cached and compute real-time modes).
    contrast: Option<wgpu::Buffer>,
    /// Recorded before the first tile of every submission (the real-time modes), with the
    /// material's own bind group and generation.
    contrast_pass: Option<(Arc<ContrastPass>, wgpu::BindGroup, u64)>,
    /// The window bind group of the vertex-stage surface-window pipeline.
    window_group: Option<wgpu::BindGroup>,
    resolve: wgpu::Texture,
    msaa: Option<wgpu::TextureView>,
    depth: wgpu::TextureView,
    clear: wgpu::Color,
    tiles: Vec<TileTarget>,
    width: u32,
    height: u32,
    target: Target,
    copied: AtomicBool,
}

impl GpuFrame {
    /// Image size in pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Number of tiles the image is drawn in.
    pub fn tile_count(&self) -> usize {
        self.tiles.len()
    }

    /// Draws every tile (clear, draw, MSAA resolve), one submission per tile, and waits for
    /// the device to finish. With `copy`, each tile is also copied into its readback buffer
    /// (a GPU-side copy; [`GpuFrame::read_rgb`] maps them).
    pub fn submit(&self, copy: bool) -> Result<()> {
        let resolve_view = self.resolve.create_view(&Default::default());
        for (index, t) in self.tiles.iter().enumerate() {
            let what = format!(
                "drawing the tile at ({}, {}) of {}x{}",
                t.tile.x, t.tile.y, self.width, self.height
            );
            self.scope.run(&what, || {
                let mut encoder =
                    self.context
                        .device()
                        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                            label: Some("gabornorm frame"),
                        });
                if let Some((pass, noise, generation)) =
                    self.contrast_pass.as_ref().filter(|_| index == 0)
                {
                    pass.encode(&mut encoder, noise, *generation);
                }
                {
                    let (view, resolve_target, store) = match &self.msaa {
                        Some(msaa) => (msaa, Some(&resolve_view), wgpu::StoreOp::Discard),
                        None => (&resolve_view, None, wgpu::StoreOp::Store),
                    };
                    let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                        label: Some("gabornorm noise"),
                        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                            view,
                            depth_slice: None,
                            resolve_target,
                            ops: wgpu::Operations {
                                load: wgpu::LoadOp::Clear(self.clear),
                                store,
                            },
                        })],
                        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                            view: &self.depth,
                            depth_ops: Some(wgpu::Operations {
                                load: wgpu::LoadOp::Clear(1.0),
                                store: wgpu::StoreOp::Discard,
                            }),
                            stencil_ops: None,
                        }),
                        timestamp_writes: None,
                        occlusion_query_set: None,
                        multiview_mask: None,
                    });
                    pass.set_viewport(
                        0.0,
                        0.0,
                        t.tile.width as f32,
                        t.tile.height as f32,
                        0.0,
                        1.0,
                    );
                    pass.set_scissor_rect(0, 0, t.tile.width, t.tile.height);
                    pass.set_pipeline(&self.pipeline);
                    pass.set_bind_group(0, self.noise.bind_group(), &[]);
                    pass.set_bind_group(1, &t.bind_group, &[]);
                    if let Some(window) = &self.window_group {
                        pass.set_bind_group(shaders::WINDOW_GROUP, window, &[]);
                    }
                    pass.set_vertex_buffer(0, self.vertices.slice(..));
                    if let Some(contrast) = &self.contrast {
                        pass.set_vertex_buffer(1, contrast.slice(..));
                    }
                    pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..self.index_count, 0, 0..1);
                }
                if copy {
                    t.readback.copy_from(&mut encoder, &self.resolve);
                }
                self.context.queue().submit([encoder.finish()]);
            })?;
            self.context.wait(&what)?;
        }
        self.copied.store(copy, Ordering::Release);
        Ok(())
    }

    /// The whole image, tightly packed rows (y down) of `bytes_per_pixel` bytes, from the
    /// readback buffers of the last `submit(true)`.
    fn read_bytes(&self) -> Result<Vec<u8>> {
        if !self.copied.load(Ordering::Acquire) {
            return Err(Error::Gpu(
                "the frame was not submitted with copy = true before reading it back".into(),
            ));
        }
        let bpp = self.target.bytes_per_pixel() as usize;
        let readbacks: Vec<&TextureReadback> = self.tiles.iter().map(|t| &t.readback).collect();
        let tiles = TextureReadback::read_all(&self.context, &readbacks, "reading the frame back")?;
        let row = self.width as usize * bpp;
        let mut out = vec![0u8; row * self.height as usize];
        for (t, bytes) in self.tiles.iter().zip(&tiles) {
            let tile_row = t.tile.width as usize * bpp;
            for (y, src) in bytes.chunks_exact(tile_row).enumerate() {
                let dst_start = (t.tile.y as usize + y) * row + t.tile.x as usize * bpp;
                out[dst_start..dst_start + tile_row].copy_from_slice(src);
            }
        }
        Ok(out)
    }

    /// The colour image (8-bit sRGB) of the last `submit(true)`.
    pub fn read_rgb(&self) -> Result<image::RgbImage> {
        if self.target != Target::Rgb {
            return Err(Error::Gpu("not a colour frame".into()));
        }
        let rgba = self.read_bytes()?;
        let rgb: Vec<u8> = rgba
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        image::RgbImage::from_raw(self.width, self.height, rgb)
            .ok_or_else(|| Error::Gpu("readback size mismatch".into()))
    }

    fn read_unit(&self) -> Result<MaskedField> {
        let bytes = self.read_bytes()?;
        let pairs: Vec<f32> = bytemuck::pod_collect_to_vec(&bytes);
        let (values, covered) = pairs
            .chunks_exact(2)
            .map(|p| {
                if p[1] > 0.5 {
                    (p[0], true)
                } else {
                    (0.0, false)
                }
            })
            .unzip();
        Ok(MaskedField {
            field: Field {
                width: self.width as usize,
                height: self.height as usize,
                data: values,
            },
            covered,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::CameraSpec;
    use glam::Vec2;

    #[test]
    fn frame_params_are_128_bytes() {
        assert_eq!(size_of::<GpuFrameParams>(), 128);
    }

    /// NDC of `p` through `m`, as continuous pixel coordinates of a `w x h` image (y down).
    fn to_pixels(m: Mat4, p: Vec3, w: u32, h: u32) -> (Vec2, f32) {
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

    #[test]
    fn tile_matrix_keeps_pixel_centres() {
        let (w, h) = (1000, 700);
        let m = view_projection(
            &Camera::frame(CameraSpec::default(), Vec3::splat(-1.0), Vec3::ONE, w, h),
            (Vec3::splat(-1.0), Vec3::ONE),
        );
        let camera = Camera::frame(CameraSpec::default(), Vec3::splat(-1.0), Vec3::ONE, w, h);
        let all = tiles(w, h, 300);
        assert_eq!(all.len(), 4 * 3);
        assert_eq!(
            all.iter().map(|t| t.width * t.height).sum::<u32>(),
            w * h,
            "tiles cover the image once"
        );
        for tile in all {
            let mt = tile_matrix(w, h, tile) * m;
            let (px, py) = (tile.x as f32 + 3.5, tile.y as f32 + 7.5);
            let (o, d) = camera.ray(px, py);
            let (pixel, _) = to_pixels(mt, o + d * 5.0, tile.width, tile.height);
            assert!(
                (pixel - Vec2::new(3.5, 7.5)).length() < 2e-3,
                "{tile:?}: {pixel}"
            );
        }
    }
}
