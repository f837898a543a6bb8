//! Render pipelines: the noise-shaded mesh rasterized with wgpu (`shaders/render.wgsl`), the
//! GPU twin of [`PreparedMesh::render_rgb`] and [`PreparedMesh::render_unit_field`].
//!
//! Three ways to get the per-vertex contrast `C = sqrt(V)` to the rasterizer ([`GpuMode`]):
//! none (raw noise divided by the analytic sigma), estimated in the vertex stage every frame
//! (real-time, single pass), or read from a buffer a compute pass wrote once (cached, with
//! the configured refinement passes). The real-time vertex stage and the cached compute pass
//! call the same WGSL function: `surface_window_mean` (`shaders/window.wgsl`, after a
//! per-frame pass over the shared samples, [`super::window`]) for the surface window,
//! `windowed_variance` (`shaders/contrast.wgsl`; refinement in [`super::refine`]) for the
//! tangent window.
//!
//! The fragment stage shades like the CPU renderer: the interpolated normal turned to the
//! viewer's side of the triangle, the interpolated tangent direction projected onto it
//! (`SurfacePoint::with_projected_tangent`), `n / max(C, minC sigma)`, target contrast, LUT
//! (a 256 x 1 Rgba8Unorm texture, linear filtering), sRGB albedo to linear, Lambert with
//! ambient, into an Rgba8UnormSrgb target so MSAA resolves average in linear light as the CPU
//! averages its subpixel rays.
//!
//! Framing: the view-projection matrix is built from the CPU [`Camera`], so pixel centres
//! `(x + 0.5, y + 0.5)` (y down) see the same points as the CPU's rays. Images larger than a
//! tile (at most `max_texture_dimension_2d`) are rendered tile by tile with an adjusted
//! projection. Supersampling `N >= 2` maps to 4x MSAA (where the formats support it) with
//! every sample shaded (sample-rate shading, like the CPU's `N x N` rays per pixel; see
//! [`GpuRenderOptions::sample_shading`]); `N = 1` to one sample at the pixel centre.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3, Vec4};
use wgpu::util::DeviceExt;

use super::compute::{GpuNoise, NoiseBindGroup};
use super::context::{ErrorScopes, GpuContext};
use super::params::GpuToneParams;
use super::window::{self, GpuSurfaceWindow, SurfacePass};
use super::{refine, shaders};
use crate::contrast::surface::{self as surface_window, SurfaceWindow};
use crate::contrast::{ContrastConfig, Window};
use crate::error::{Error, Result};
use crate::noise::SurfacePoint;
use crate::pipeline::{JobSettings, PreparedMesh};
use crate::render::{Camera, Lighting, ScalarImage, Scene, srgb_to_linear_vec3};
use crate::shading::{Normalization, ShadedMesh, TangentField};

/// `shaders/render.wgsl` (with the `INTERPOLATION` token; see [`render_shader`]).
pub const RENDER_WGSL: &str = include_str!("../../shaders/render.wgsl");

/// Where the vertex contrast comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GpuMode {
    /// No normalization: the noise divided by the analytic global sigma.
    Raw,
    /// The vertex stage estimates the windowed variance every frame (single pass; the
    /// configured iterations are not used).
    RealTime,
    /// A compute pass writes the contrast once (with the configured refinement passes), the
    /// vertex stage reads it as a vertex attribute.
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

    fn entry(self) -> &'static str {
        match self {
            GpuMode::Raw => "vs_raw",
            GpuMode::RealTime => "vs_realtime",
            GpuMode::Cached => "vs_cached",
        }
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

/// WGSL `Frame` of `render.wgsl` (128 bytes): camera, light and lighting mode.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuFrameParams {
    /// World to clip space, column-major.
    pub view_proj: [[f32; 4]; 4],
    /// xyz: eye; w: 1 perspective, 0 orthographic.
    pub eye: [f32; 4],
    /// xyz: viewing direction.
    pub forward: [f32; 4],
    /// xyz: unit direction towards the light; w: ambient.
    pub light: [f32; 4],
    /// x: 0 unlit, 1 Lambert.
    pub mode: [u32; 4],
}

/// A rectangle of the image, in pixels (y down).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tile {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

/// The tiles of side at most `side` covering a `width x height` image, row by row.
pub fn tiles(width: u32, height: u32, side: u32) -> Vec<Tile> {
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
pub fn tile_matrix(width: u32, height: u32, tile: Tile) -> Mat4 {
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
pub fn render_shader(interpolation: &str) -> String {
    shaders::library(0)
        + &shaders::compose(&[
            ("window.wgsl", window::WINDOW_WGSL),
            (
                "render.wgsl",
                &RENDER_WGSL.replace("INTERPOLATION", interpolation),
            ),
        ])
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Target {
    /// Lit colour, Rgba8UnormSrgb.
    Rgb,
    /// (unit value, covered), Rg32Float, one sample.
    Unit,
}

impl Target {
    fn format(self) -> wgpu::TextureFormat {
        match self {
            Target::Rgb => wgpu::TextureFormat::Rgba8UnormSrgb,
            Target::Unit => wgpu::TextureFormat::Rg32Float,
        }
    }
    fn bytes_per_pixel(self) -> u32 {
        match self {
            Target::Rgb => 4,
            Target::Unit => 8,
        }
    }
    fn entry(self) -> &'static str {
        match self {
            Target::Rgb => "fs_rgb",
            Target::Unit => "fs_unit",
        }
    }
}

const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// MSAA sample count used for supersampling >= 2.
pub const MSAA_SAMPLES: u32 = 4;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct PipelineKey {
    mode: GpuMode,
    target: Target,
    samples: u32,
    interpolation: Interpolation,
}

/// One vertex: position, normal, tangent direction (36 bytes).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
    direction: [f32; 3],
}

/// What the adapter allows.
#[derive(Clone, Copy, Debug)]
struct Capabilities {
    msaa: bool,
    sample_shading: bool,
    vertex_storage: bool,
    unit_target: bool,
    max_side: u32,
}

/// A prepared mesh on the GPU: vertex and index buffers, the noise, the render pipelines
/// (built on first use) and the cached contrast (computed on first use).
pub struct GpuRenderer<'a> {
    context: &'a GpuContext,
    shaded: &'a ShadedMesh,
    scene: &'a Scene,
    contrast: ContrastConfig,
    options: GpuRenderOptions,
    caps: Capabilities,
    noise: GpuNoise,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    frame_layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    sampler: wgpu::Sampler,
    modules: Mutex<HashMap<Interpolation, wgpu::ShaderModule>>,
    pipelines: Mutex<HashMap<PipelineKey, wgpu::RenderPipeline>>,
    cached: Mutex<Option<wgpu::Buffer>>,
    /// The surface window and the layout of the real-time pipelines that read it (group 2),
    /// when the contrast uses the surface window.
    surface: Option<(GpuSurfaceWindow, wgpu::PipelineLayout)>,
    scope: ErrorScopes,
}

impl std::fmt::Debug for GpuRenderer<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuRenderer")
            .field("adapter", &self.context.describe())
            .field("vertices", &self.shaded.mesh.positions.len())
            .field("triangles", &(self.index_count / 3))
            .field("options", &self.options)
            .finish_non_exhaustive()
    }
}

/// The tangent direction of vertex `i`, as `ShadedMesh::vertex_point` uses it.
fn vertex_direction(tangents: &TangentField, i: usize) -> Vec3 {
    match tangents {
        TangentField::Direction(d) => *d,
        TangentField::Vertex(t) => t[i],
    }
}

impl<'a> GpuRenderer<'a> {
    /// Uploads `prepared` (mesh, noise, contrast settings) with the default options.
    pub fn new(context: &'a GpuContext, prepared: &'a PreparedMesh) -> Result<Self> {
        Self::with_options(
            context,
            &prepared.shaded,
            &prepared.scene,
            prepared.contrast,
            GpuRenderOptions::default(),
        )
    }

    /// Uploads a shaded mesh; `scene` (its ray caster) frames the camera and lands the
    /// window samples of the refinement passes. Checks the mesh, the tangent field and the
    /// contrast settings before any GPU work.
    pub fn with_options(
        context: &'a GpuContext,
        shaded: &'a ShadedMesh,
        scene: &'a Scene,
        contrast: ContrastConfig,
        options: GpuRenderOptions,
    ) -> Result<Self> {
        let mesh = &shaded.mesh;
        mesh.validate(Path::new("<gpu mesh>"))?;
        contrast.validate()?;
        if let TangentField::Vertex(t) = &shaded.tangents
            && t.len() != mesh.positions.len()
        {
            return Err(Error::param(format!(
                "{} tangents for {} vertices",
                t.len(),
                mesh.positions.len()
            )));
        }
        if !(shaded.sigma.is_finite() && shaded.sigma > 0.0) {
            return Err(Error::param(format!(
                "the noise's sigma must be positive, got {}",
                shaded.sigma
            )));
        }
        let index_count = mesh.triangles.len() * 3;
        if index_count > u32::MAX as usize {
            return Err(Error::param("too many triangles for one draw"));
        }
        let device = context.device();
        let limits = device.limits();
        let vertex_bytes = (mesh.positions.len() * size_of::<Vertex>()) as u64;
        if vertex_bytes > limits.max_buffer_size {
            return Err(Error::Gpu(format!(
                "{} vertices need a {vertex_bytes}-byte vertex buffer, over the device's {}-byte \
                 limit",
                mesh.positions.len(),
                limits.max_buffer_size
            )));
        }

        let adapter = context.adapter();
        let features = |f| adapter.get_texture_format_features(f);
        let downlevel = adapter.get_downlevel_capabilities().flags;
        let caps = Capabilities {
            msaa: features(Target::Rgb.format())
                .flags
                .sample_count_supported(MSAA_SAMPLES)
                && features(DEPTH_FORMAT)
                    .flags
                    .sample_count_supported(MSAA_SAMPLES),
            sample_shading: downlevel.contains(wgpu::DownlevelFlags::MULTISAMPLED_SHADING),
            vertex_storage: context.supports_vertex_storage(),
            unit_target: features(Target::Unit.format())
                .allowed_usages
                .contains(wgpu::TextureUsages::RENDER_ATTACHMENT),
            max_side: limits.max_texture_dimension_2d,
        };

        let noise = GpuNoise::new(context, &shaded.noise)?;
        let scope = ErrorScopes::new(device);
        let vertices: Vec<Vertex> = (0..mesh.positions.len())
            .map(|i| Vertex {
                position: mesh.positions[i].into(),
                normal: mesh.normals[i].into(),
                direction: vertex_direction(&shaded.tangents, i).into(),
            })
            .collect();
        let (vertex_buffer, index_buffer, frame_layout, pipeline_layout, sampler) =
            scope.run("uploading the mesh", || {
                let vertex_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("gabornorm vertices"),
                    contents: bytemuck::cast_slice(&vertices),
                    usage: wgpu::BufferUsages::VERTEX,
                });
                let index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("gabornorm indices"),
                    contents: bytemuck::cast_slice(&mesh.triangles),
                    usage: wgpu::BufferUsages::INDEX,
                });
                let frame_layout =
                    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                        label: Some("gabornorm frame bind group"),
                        entries: &[
                            wgpu::BindGroupLayoutEntry {
                                binding: 0,
                                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                                ty: wgpu::BindingType::Buffer {
                                    ty: wgpu::BufferBindingType::Uniform,
                                    has_dynamic_offset: false,
                                    min_binding_size: wgpu::BufferSize::new(
                                        size_of::<GpuFrameParams>() as u64,
                                    ),
                                },
                                count: None,
                            },
                            wgpu::BindGroupLayoutEntry {
                                binding: 1,
                                visibility: wgpu::ShaderStages::FRAGMENT,
                                ty: wgpu::BindingType::Texture {
                                    sample_type: wgpu::TextureSampleType::Float {
                                        filterable: true,
                                    },
                                    view_dimension: wgpu::TextureViewDimension::D2,
                                    multisampled: false,
                                },
                                count: None,
                            },
                            wgpu::BindGroupLayoutEntry {
                                binding: 2,
                                visibility: wgpu::ShaderStages::FRAGMENT,
                                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                                count: None,
                            },
                        ],
                    });
                let pipeline_layout =
                    device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                        label: Some("gabornorm render pipeline layout"),
                        bind_group_layouts: &[
                            Some(noise.noise_bind_group_layout()),
                            Some(&frame_layout),
                        ],
                        immediate_size: 0,
                    });
                let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
                    label: Some("gabornorm LUT sampler"),
                    address_mode_u: wgpu::AddressMode::ClampToEdge,
                    address_mode_v: wgpu::AddressMode::ClampToEdge,
                    address_mode_w: wgpu::AddressMode::ClampToEdge,
                    mag_filter: wgpu::FilterMode::Linear,
                    min_filter: wgpu::FilterMode::Linear,
                    ..Default::default()
                });
                (
                    vertex_buffer,
                    index_buffer,
                    frame_layout,
                    pipeline_layout,
                    sampler,
                )
            })?;
        let surface = match contrast.window {
            Window::Tangent => None,
            Window::Surface { spacing } => {
                let points: Vec<SurfacePoint> = (0..mesh.positions.len())
                    .map(|i| shaded.vertex_point(i))
                    .collect();
                let spacing = spacing * contrast.stationarity;
                // The window the CPU contrast was computed with, when it fits these settings.
                let built;
                let cpu = match &shaded.surface_window {
                    Some(w)
                        if w.built_for(contrast.stationarity, spacing)
                            && w.vertex_count() == points.len() =>
                    {
                        w
                    }
                    _ => {
                        built = SurfaceWindow::build(
                            &points,
                            &mesh.triangles,
                            contrast.stationarity,
                            spacing,
                        )?;
                        &built
                    }
                };
                let floor = surface_window::FLOOR * shaded.sigma;
                let gpu = GpuSurfaceWindow::new(context, &noise, cpu, &points, floor)?;
                let layout = scope.run("building the surface-window pipeline layout", || {
                    device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                        label: Some("gabornorm real-time surface-window pipeline layout"),
                        bind_group_layouts: &[
                            Some(noise.noise_bind_group_layout()),
                            Some(&frame_layout),
                            Some(gpu.window_layout()),
                        ],
                        immediate_size: 0,
                    })
                })?;
                Some((gpu, layout))
            }
        };
        Ok(GpuRenderer {
            context,
            shaded,
            scene,
            contrast,
            options,
            caps,
            noise,
            vertices: vertex_buffer,
            indices: index_buffer,
            index_count: index_count as u32,
            frame_layout,
            pipeline_layout,
            sampler,
            modules: Mutex::new(HashMap::new()),
            pipelines: Mutex::new(HashMap::new()),
            cached: Mutex::new(None),
            surface,
            scope,
        })
    }

    /// The contrast settings the renderer uses (those of the prepared mesh).
    pub fn contrast_config(&self) -> &ContrastConfig {
        &self.contrast
    }

    /// The uploaded noise (for further compute passes).
    pub fn noise(&self) -> &GpuNoise {
        &self.noise
    }

    /// Whether this adapter can run [`GpuMode::RealTime`] (storage buffers in vertex shaders).
    pub fn supports_real_time(&self) -> bool {
        self.caps.vertex_storage
    }

    /// The MSAA sample count a render with `supersampling` uses.
    pub fn sample_count(&self, supersampling: u32) -> u32 {
        if supersampling >= 2 && self.options.msaa && self.caps.msaa {
            MSAA_SAMPLES
        } else {
            1
        }
    }

    fn vertex_points(&self) -> Vec<SurfacePoint> {
        (0..self.shaded.mesh.positions.len())
            .map(|i| self.shaded.vertex_point(i))
            .collect()
    }

    /// The cached contrast buffer, computed on first use: for the tangent window the compute
    /// pass of [`GpuNoise::vertex_contrast_buffer`], plus the refinement passes when
    /// `iterations > 1`; for the surface window [`GpuSurfaceWindow::contrast_buffer`].
    fn cached_buffer(&self) -> Result<wgpu::Buffer> {
        let mut cached = self.cached.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(buffer) = &*cached {
            return Ok(buffer.clone());
        }
        let buffer = match &self.surface {
            Some((window, _)) => window.contrast_buffer(&self.noise, &self.contrast)?,
            None => refine::refined_contrast_buffer(
                self.context,
                &self.noise,
                &self.vertex_points(),
                &self.contrast,
                self.scene,
            )?,
        };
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
        self.noise.read_f32_buffer(&buffer)
    }

    /// Replaces the cached contrast by `contrast` (one value per vertex), e.g. the CPU's
    /// [`ShadedMesh::vertex_contrast`], so that [`GpuMode::Cached`] renders use it.
    pub fn set_cached_contrast(&self, contrast: &[f32]) -> Result<()> {
        let n = self.shaded.mesh.positions.len();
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
                    usage: wgpu::BufferUsages::STORAGE
                        | wgpu::BufferUsages::VERTEX
                        | wgpu::BufferUsages::COPY_SRC
                        | wgpu::BufferUsages::COPY_DST,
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
        let source = render_shader(interpolation.attribute());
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
        let vertex_attributes = wgpu::vertex_attr_array![
            0 => Float32x3,
            1 => Float32x3,
            2 => Float32x3,
        ];
        let contrast_attributes = wgpu::vertex_attr_array![3 => Float32];
        let mut buffers = vec![Some(wgpu::VertexBufferLayout {
            array_stride: size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &vertex_attributes,
        })];
        if key.mode == GpuMode::Cached {
            buffers.push(Some(wgpu::VertexBufferLayout {
                array_stride: 4,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &contrast_attributes,
            }));
        }
        let surface_layout = match (&self.surface, key.mode) {
            (Some((_, layout)), GpuMode::RealTime) => Some(layout),
            _ => None,
        };
        let entry = match surface_layout {
            Some(_) => "vs_realtime_surface",
            None => key.mode.entry(),
        };
        let label = format!("gabornorm {entry} {:?} x{}", key.target, key.samples);
        let pipeline = self
            .scope
            .run(&format!("building the {label} pipeline"), || {
                self.context
                    .device()
                    .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                        label: Some(&label),
                        layout: Some(surface_layout.unwrap_or(&self.pipeline_layout)),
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
                                format: key.target.format(),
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
    /// lighting, tone, LUT; the contrast settings are the prepared mesh's).
    pub fn render(&self, job: &JobSettings, mode: GpuMode) -> Result<image::RgbImage> {
        let frame = self.frame(job, mode)?;
        frame.submit(true)?;
        frame.read_rgb()
    }

    /// The unit-variance noise field, one sample per pixel centre, unlit (the GPU twin of
    /// [`PreparedMesh::render_unit_field`]).
    pub fn render_unit_field(&self, job: &JobSettings, mode: GpuMode) -> Result<ScalarImage> {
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

    fn build_frame(&self, job: &JobSettings, mode: GpuMode, target: Target) -> Result<GpuFrame> {
        // Every check before any GPU work.
        job.render.validate()?;
        job.camera.validate()?;
        let tone = job.tone;
        if !(0.0..=10.0).contains(&tone.target_contrast)
            || !(0.0..=1.0).contains(&tone.min_contrast)
        {
            return Err(Error::param(
                "target contrast must be in [0, 10] and min contrast in [0, 1]",
            ));
        }
        if mode == GpuMode::RealTime && !self.caps.vertex_storage {
            return Err(Error::Gpu(format!(
                "{} cannot read storage buffers in vertex shaders: the real-time mode needs \
                 them (use the cached mode)",
                self.context.describe()
            )));
        }
        if target == Target::Unit && !self.caps.unit_target {
            return Err(Error::Gpu(format!(
                "{} cannot render to Rg32Float",
                self.context.describe()
            )));
        }
        let (width, height) = (job.render.width, job.render.height);
        let samples = match target {
            Target::Rgb => self.sample_count(job.render.supersampling),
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
        let pipeline = self.pipeline(PipelineKey {
            mode,
            target,
            samples,
            interpolation,
        })?;
        let contrast = match mode {
            GpuMode::Cached => Some(self.cached_buffer()?),
            _ => None,
        };
        // Real-time with the surface window: the sample energies are evaluated before every
        // frame and the vertex stage gathers them.
        let (energy_pass, window_group) = match (&self.surface, mode) {
            (Some((window, _)), GpuMode::RealTime) => (
                Some(window.energy_pass()?),
                Some(window.energies_window_group()?),
            ),
            _ => (None, None),
        };
        let normalization = match mode {
            GpuMode::Raw => Normalization::None,
            _ => Normalization::Vertex,
        };
        let noise_group = self.noise.create_bind_group(
            &self.contrast,
            GpuToneParams::new(self.shaded.sigma, &tone, normalization),
        )?;

        let bounds = self.scene.bounds();
        let camera = Camera::frame(job.camera, bounds.0, bounds.1, width, height);
        let view_proj = view_projection(&camera, bounds);
        let (light, mode_bits) = match job.render.lighting {
            Lighting::Unlit => (Vec4::ZERO, 0),
            Lighting::Lambert { direction, ambient } => {
                (direction.normalize_or_zero().extend(ambient), 1)
            }
        };
        let perspective = camera.pixel_size_world().is_none();
        let side = self.options.max_tile.clamp(1, self.caps.max_side.max(1));
        let tile_list = tiles(width, height, side);
        let (target_w, target_h) = (width.min(side), height.min(side));
        let bpp = target.bytes_per_pixel();
        let device = self.context.device();

        self.scope.run("setting up the frame", || {
            let lut = device.create_texture_with_data(
                self.context.queue(),
                &wgpu::TextureDescriptor {
                    label: Some("gabornorm LUT"),
                    size: wgpu::Extent3d {
                        width: crate::lut::LUT_SIZE as u32,
                        height: 1,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format: wgpu::TextureFormat::Rgba8Unorm,
                    usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                    view_formats: &[],
                },
                wgpu::util::TextureDataOrder::LayerMajor,
                bytemuck::cast_slice(&job.lut.as_rgba8()),
            );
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
                        forward: camera.forward().extend(0.0).into(),
                        light: light.into(),
                        mode: [mode_bits, 0, 0, 0],
                    };
                    let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("gabornorm frame"),
                        contents: bytemuck::bytes_of(&params),
                        usage: wgpu::BufferUsages::UNIFORM,
                    });
                    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some("gabornorm frame bind group"),
                        layout: &self.frame_layout,
                        entries: &[
                            wgpu::BindGroupEntry {
                                binding: 0,
                                resource: uniform.as_entire_binding(),
                            },
                            wgpu::BindGroupEntry {
                                binding: 1,
                                resource: wgpu::BindingResource::TextureView(&lut_view),
                            },
                            wgpu::BindGroupEntry {
                                binding: 2,
                                resource: wgpu::BindingResource::Sampler(&self.sampler),
                            },
                        ],
                    });
                    let padded_row = (tile.width * bpp)
                        .div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
                        * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
                    let staging = device.create_buffer(&wgpu::BufferDescriptor {
                        label: Some("gabornorm frame readback"),
                        size: padded_row as u64 * tile.height as u64,
                        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                        mapped_at_creation: false,
                    });
                    TileTarget {
                        tile,
                        bind_group,
                        staging,
                        padded_row,
                    }
                })
                .collect();
            let clear = match target {
                Target::Rgb => {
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
                device: device.clone(),
                queue: self.context.queue().clone(),
                scope: ErrorScopes::new(device),
                pipeline,
                noise_group,
                vertices: self.vertices.clone(),
                indices: self.indices.clone(),
                index_count: self.index_count,
                contrast,
                energy_pass,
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
    staging: wgpu::Buffer,
    padded_row: u32,
}

/// One prepared frame: pipeline, bind groups, targets and readback buffers. Owns (clones
/// of) every GPU object it uses.
pub struct GpuFrame {
    device: wgpu::Device,
    queue: wgpu::Queue,
    scope: ErrorScopes,
    pipeline: wgpu::RenderPipeline,
    noise_group: NoiseBindGroup,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    contrast: Option<wgpu::Buffer>,
    /// Run before the first tile: the surface window's per-frame energies.
    energy_pass: Option<SurfacePass>,
    /// Group 2 of the real-time surface-window pipeline.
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
                    self.device
                        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                            label: Some("gabornorm frame"),
                        });
                if let Some(energies) = self.energy_pass.as_ref().filter(|_| index == 0) {
                    energies.encode(&mut encoder, &self.noise_group.bind_group);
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
                    pass.set_bind_group(0, &self.noise_group.bind_group, &[]);
                    pass.set_bind_group(1, &t.bind_group, &[]);
                    if let Some(window) = &self.window_group {
                        pass.set_bind_group(window::WINDOW_GROUP, window, &[]);
                    }
                    pass.set_vertex_buffer(0, self.vertices.slice(..));
                    if let Some(contrast) = &self.contrast {
                        pass.set_vertex_buffer(1, contrast.slice(..));
                    }
                    pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..self.index_count, 0, 0..1);
                }
                if copy {
                    encoder.copy_texture_to_buffer(
                        wgpu::TexelCopyTextureInfo {
                            texture: &self.resolve,
                            mip_level: 0,
                            origin: wgpu::Origin3d::ZERO,
                            aspect: wgpu::TextureAspect::All,
                        },
                        wgpu::TexelCopyBufferInfo {
                            buffer: &t.staging,
                            layout: wgpu::TexelCopyBufferLayout {
                                offset: 0,
                                bytes_per_row: Some(t.padded_row),
                                rows_per_image: Some(t.tile.height),
                            },
                        },
                        wgpu::Extent3d {
                            width: t.tile.width,
                            height: t.tile.height,
                            depth_or_array_layers: 1,
                        },
                    );
                }
                self.queue.submit([encoder.finish()]);
            })?;
            self.device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| Error::Gpu(format!("{what}: {e}")))?;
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
        let (tx, rx) = std::sync::mpsc::channel();
        for (i, t) in self.tiles.iter().enumerate() {
            let tx = tx.clone();
            t.staging.map_async(wgpu::MapMode::Read, .., move |r| {
                let _ = tx.send((i, r));
            });
        }
        drop(tx);
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(format!("reading the frame back: {e}")))?;
        for (i, r) in rx.iter() {
            r.map_err(|e| Error::Gpu(format!("mapping tile {i} of the frame: {e}")))?;
        }
        let row = self.width as usize * bpp;
        let mut out = vec![0u8; row * self.height as usize];
        for t in &self.tiles {
            {
                let view = t
                    .staging
                    .get_mapped_range(..)
                    .map_err(|e| Error::Gpu(format!("reading the frame back: {e}")))?;
                let tile_row = t.tile.width as usize * bpp;
                for y in 0..t.tile.height as usize {
                    let src = &view[y * t.padded_row as usize..][..tile_row];
                    let dst_start = (t.tile.y as usize + y) * row + t.tile.x as usize * bpp;
                    out[dst_start..dst_start + tile_row].copy_from_slice(src);
                }
            }
            t.staging.unmap();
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

    fn read_unit(&self) -> Result<ScalarImage> {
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
        Ok(ScalarImage {
            width: self.width,
            height: self.height,
            values,
            covered,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::CameraSpec;
    use glam::Vec2;

    fn validate(source: &str) {
        let module = wgpu::naga::front::wgsl::parse_str(source)
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string(source)));
        wgpu::naga::valid::Validator::new(
            wgpu::naga::valid::ValidationFlags::all(),
            wgpu::naga::valid::Capabilities::all(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(source)));
    }

    #[test]
    fn render_shader_validates_for_every_interpolation() {
        for i in [
            Interpolation::Center,
            Interpolation::Centroid,
            Interpolation::Sample,
        ] {
            validate(&render_shader(i.attribute()));
        }
    }

    #[test]
    fn frame_params_are_128_bytes() {
        assert_eq!(size_of::<GpuFrameParams>(), 128);
        assert_eq!(size_of::<Vertex>(), 36);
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
