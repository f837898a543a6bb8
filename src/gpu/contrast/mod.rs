//! [`ContrastPass`]: the per-vertex contrast `C = sqrt(V)` on the GPU, recorded into the
//! caller's command encoder and written to a buffer of one `f32` per vertex that the
//! caller's vertex stage reads (as a vertex attribute, [`ContrastPass::vertex_attribute`],
//! or a storage buffer). The GPU twin of [`crate::contrast::mesh_contrast`], for both windows:
//!
//! - [`surface`]: the surface window (samples shared by all vertices; the CPU builds the
//!   samples and neighbour lists once, [`crate::contrast::surface::SurfaceWindow`]): a pass
//!   over the samples' energies, a gather per vertex, and per refinement pass a ratio pass
//!   and a gather (no further noise evaluations).
//! - [`tangent`]: the paper's tangent-plane window (`M` samples per vertex): the energies
//!   pass, and per refinement pass the largest contrast and the update, with the landing
//!   points of the window samples on the surface computed by the CPU
//!   ([`crate::contrast::landing_points`]).
//!
//! When the work runs is the [`ContrastSchedule`]: every frame, or cached until the
//! material's noise or estimator changes, or one pass per frame after each change until
//! converged, or only what a vertex-stage estimate needs.

pub mod surface;
pub mod tangent;
mod window;

use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

use wgpu::util::DeviceExt;

use super::context::{ErrorScopes, GpuContext};
use super::material::NoiseMaterial;
use crate::contrast::surface::SurfaceWindow;
use crate::contrast::{ContrastConfig, Landing, Window};
use crate::error::{Error, Result};
use crate::noise::SurfacePoint;

/// When a [`ContrastPass`] does its work.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ContrastSchedule {
    /// Every [`ContrastPass::record`] computes the contrast, with the configured passes (the
    /// real-time path: parameter changes take effect the next frame).
    EveryFrame,
    /// [`ContrastPass::record`] computes it when the material's noise or estimator changed
    /// since the last time ([`NoiseMaterial::generation`]), and records nothing otherwise.
    Cached,
    /// After each change of the material's noise or estimator, [`ContrastPass::record`]
    /// computes the first pass, and each later call one more refinement pass until the
    /// configured passes are done, then nothing: the real-time path that converges while the
    /// view holds still. The buffer after `k` calls holds the `k`-pass contrast, the same as
    /// [`ContrastSchedule::Cached`] with `k` passes ([`ContrastPass::progress`] says where it is).
    Progressive,
    /// The contrast is estimated in the caller's vertex stage (the seed's Fig. 4 shape):
    /// `local_contrast(p, n, t, scale)` for the tangent window, `surface_window_mean(vertex, p)`
    /// for the surface window, whose per-sample energies [`ContrastPass::record`] computes
    /// every frame and [`ContrastPass::vertex_stage_window`] binds. Single pass; no
    /// contrast buffer is written. Not for a surface window that gathers at nodes (its
    /// cost would grow with the vertex count again): use `EveryFrame` there.
    VertexStage,
}

/// The window's passes.
enum Passes {
    Surface(surface::SurfacePasses),
    Tangent(tangent::TangentPasses),
}

/// The per-vertex contrast of one mesh on the GPU (see the module documentation).
pub struct ContrastPass {
    context: GpuContext,
    schedule: ContrastSchedule,
    passes: Passes,
    /// The result, one `f32` per vertex (`STORAGE | VERTEX | COPY_SRC | COPY_DST`).
    contrast: wgpu::Buffer,
    vertex_count: u32,
    /// The material generation the buffer holds the contrast of (`u64::MAX`: none).
    computed: AtomicU64,
    /// The contrast passes the buffer holds (progressive schedule).
    passes_done: AtomicU32,
}

const NOT_COMPUTED: u64 = u64::MAX;

impl ContrastPass {
    /// The surface window's passes for the mesh whose vertex positions are `positions`,
    /// with the samples and neighbour lists `window` the CPU built for it (and for
    /// `config.stationarity`; see [`SurfaceWindow::build`]).
    pub fn surface(
        context: &GpuContext,
        material: &NoiseMaterial,
        positions: &[glam::Vec3],
        window: &SurfaceWindow,
        config: &ContrastConfig,
        schedule: ContrastSchedule,
    ) -> Result<ContrastPass> {
        config.validate()?;
        let Window::Surface { spacing } = config.window else {
            return Err(Error::param(
                "ContrastPass::surface needs the surface window",
            ));
        };
        if !window.built_for(config.stationarity, spacing * config.stationarity) {
            return Err(Error::param(
                "the surface window was built for another stationarity scale or spacing",
            ));
        }
        if schedule == ContrastSchedule::VertexStage && window.nodes.is_some() {
            return Err(Error::param(
                "the surface window gathers at nodes (a mesh tessellated much finer than L): a \
                 vertex stage cannot gather per vertex; use ContrastSchedule::EveryFrame",
            ));
        }
        let contrast = Self::result_buffer(context, positions.len())?;
        let iterations = match schedule {
            ContrastSchedule::VertexStage => 1,
            _ => config.iterations,
        };
        let passes = surface::SurfacePasses::new(
            context,
            material,
            window,
            positions,
            material.sigma() * crate::contrast::surface::FLOOR,
            iterations,
            &contrast,
        )?;
        Ok(Self::with_passes(
            context,
            schedule,
            Passes::Surface(passes),
            contrast,
            positions.len(),
        ))
    }

    /// The tangent window's passes at the vertices' shading `points`. Refinement passes
    /// (`config.iterations > 1`) need `landing`, where each window sample lands on the
    /// surface ([`crate::contrast::landing_points`]: `points.len() * M` entries); without it
    /// the pass is the single-pass estimate.
    pub fn tangent(
        context: &GpuContext,
        material: &NoiseMaterial,
        points: &[SurfacePoint],
        config: &ContrastConfig,
        landing: Option<&[Landing]>,
        schedule: ContrastSchedule,
    ) -> Result<ContrastPass> {
        config.validate()?;
        if material.params().contrast.samples != config.samples {
            return Err(Error::param(format!(
                "the material's window pattern has {} samples, the contrast config {}",
                material.params().contrast.samples,
                config.samples
            )));
        }
        let contrast = Self::result_buffer(context, points.len())?;
        let iterations = match (schedule, landing) {
            (ContrastSchedule::VertexStage, _) | (_, None) => 1,
            (_, Some(_)) => config.iterations,
        };
        let passes = match schedule {
            ContrastSchedule::VertexStage => None,
            _ => Some(tangent::TangentPasses::new(
                context,
                material,
                points,
                config.samples,
                iterations,
                landing,
                &contrast,
            )?),
        };
        let passes = match passes {
            Some(p) => p,
            None => tangent::TangentPasses::empty(),
        };
        Ok(Self::with_passes(
            context,
            schedule,
            Passes::Tangent(passes),
            contrast,
            points.len(),
        ))
    }

    fn with_passes(
        context: &GpuContext,
        schedule: ContrastSchedule,
        passes: Passes,
        contrast: wgpu::Buffer,
        vertex_count: usize,
    ) -> ContrastPass {
        ContrastPass {
            context: context.clone(),
            schedule,
            passes,
            contrast,
            vertex_count: vertex_count as u32,
            computed: AtomicU64::new(NOT_COMPUTED),
            passes_done: AtomicU32::new(0),
        }
    }

    fn result_buffer(context: &GpuContext, vertices: usize) -> Result<wgpu::Buffer> {
        let size = (vertices.max(1) * 4) as u64;
        if size > context.max_storage_binding() {
            return Err(Error::Gpu(format!(
                "{vertices} vertices need a {size}-byte contrast buffer, over the device's \
                 {}-byte storage binding limit",
                context.max_storage_binding()
            )));
        }
        let device = context.device();
        ErrorScopes::new(device).run("allocating the contrast buffer", || {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gabornorm vertex contrast"),
                size,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::VERTEX
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        })
    }

    /// Records this frame's work into `encoder` (see [`ContrastSchedule`]); returns whether
    /// anything was recorded. `material` must be the one the pass was made with.
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder, material: &NoiseMaterial) -> bool {
        self.encode(encoder, material.bind_group(), material.generation())
    }

    /// [`ContrastPass::record`] with the material's bind group and generation given apart
    /// (the offline renderer's frames keep clones of them).
    pub(crate) fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        noise: &wgpu::BindGroup,
        generation: u64,
    ) -> bool {
        match self.schedule {
            ContrastSchedule::Cached if self.computed.load(Ordering::Acquire) == generation => {
                false
            }
            ContrastSchedule::VertexStage => match &self.passes {
                Passes::Surface(p) => {
                    p.encode_energies(encoder, noise);
                    true
                }
                Passes::Tangent(_) => false,
            },
            ContrastSchedule::Progressive => {
                let done = match self.computed.load(Ordering::Acquire) == generation {
                    true => self.passes_done.load(Ordering::Acquire),
                    false => 0,
                };
                if done >= self.pass_count() {
                    return false;
                }
                self.encode_passes(encoder, noise, done..done + 1);
                self.computed.store(generation, Ordering::Release);
                self.passes_done.store(done + 1, Ordering::Release);
                true
            }
            ContrastSchedule::EveryFrame | ContrastSchedule::Cached => {
                self.encode_passes(encoder, noise, 0..u32::MAX);
                self.computed.store(generation, Ordering::Release);
                self.passes_done.store(self.pass_count(), Ordering::Release);
                true
            }
        }
    }

    fn encode_passes(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        noise: &wgpu::BindGroup,
        passes: std::ops::Range<u32>,
    ) {
        match &self.passes {
            Passes::Surface(p) => p.encode(encoder, noise, passes),
            Passes::Tangent(p) => p.encode(encoder, noise, passes),
        }
    }

    /// Number of contrast passes the pass computes (the first and the refinements).
    pub fn pass_count(&self) -> u32 {
        match &self.passes {
            Passes::Surface(p) => p.pass_count(),
            Passes::Tangent(p) => p.pass_count(),
        }
    }

    /// `(done, total)`: how many of the [`ContrastPass::pass_count`] passes the contrast
    /// buffer holds for `material`'s current generation (0 when it holds another
    /// generation's; `total` when done). The progressive schedule shows it as
    /// "refining done/total".
    pub fn progress(&self, material: &NoiseMaterial) -> (u32, u32) {
        let done = match self.computed.load(Ordering::Acquire) == material.generation() {
            true => self.passes_done.load(Ordering::Acquire),
            false => 0,
        };
        (done, self.pass_count())
    }

    /// Forgets the cached contrast: the next [`ContrastPass::record`] computes it (a
    /// progressive one starts again from its first pass).
    pub fn invalidate(&self) {
        self.computed.store(NOT_COMPUTED, Ordering::Release);
        self.passes_done.store(0, Ordering::Release);
    }

    /// When the pass does its work.
    pub fn schedule(&self) -> ContrastSchedule {
        self.schedule
    }

    /// The per-vertex contrast, one `f32` per vertex (usage `STORAGE | VERTEX | COPY_SRC |
    /// COPY_DST`): valid after the work [`ContrastPass::record`] recorded was submitted.
    pub fn contrast_buffer(&self) -> &wgpu::Buffer {
        &self.contrast
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> u32 {
        self.vertex_count
    }

    /// The contrast buffer as a vertex attribute: `Float32` at `location`, 4 bytes per
    /// vertex (`wgpu::VertexBufferLayout { array_stride: 4, step_mode: Vertex, attributes:
    /// &[ContrastPass::vertex_attribute(3)] }`).
    pub const fn vertex_attribute(location: u32) -> wgpu::VertexAttribute {
        wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Float32,
            offset: 0,
            shader_location: location,
        }
    }

    /// With [`ContrastSchedule::VertexStage`] and the surface window: the layout and bind
    /// group of the window over this frame's sample energies, for a vertex stage that
    /// includes [`crate::gpu::shaders::window_module`] at the same group.
    pub fn vertex_stage_window(&self) -> Option<(&wgpu::BindGroupLayout, &wgpu::BindGroup)> {
        match (&self.passes, self.schedule) {
            (Passes::Surface(p), ContrastSchedule::VertexStage) => Some(p.energies_window()),
            _ => None,
        }
    }

    /// Replaces the contrast by `values` (one per vertex, e.g. the CPU's), valid for the
    /// material's current generation: a [`ContrastSchedule::Cached`] pass then records
    /// nothing until the material changes.
    pub fn upload(&self, values: &[f32], material: &NoiseMaterial) -> Result<()> {
        if values.len() != self.vertex_count as usize {
            return Err(Error::param(format!(
                "{} contrast values for {} vertices",
                values.len(),
                self.vertex_count
            )));
        }
        self.context
            .queue()
            .write_buffer(&self.contrast, 0, bytemuck::cast_slice(values));
        self.computed
            .store(material.generation(), Ordering::Release);
        self.passes_done.store(self.pass_count(), Ordering::Release);
        Ok(())
    }

    /// Computes the contrast now if the schedule asks for it (records, submits) and reads
    /// it back, waiting for the device: a blocking convenience for tools and tests.
    pub fn compute_and_read(&self, material: &NoiseMaterial) -> Result<Vec<f32>> {
        if self.schedule == ContrastSchedule::VertexStage {
            return Err(Error::param(
                "a vertex-stage contrast pass writes no contrast buffer to read",
            ));
        }
        let device = self.context.device();
        ErrorScopes::new(device).run("computing the vertex contrast", || {
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("gabornorm contrast"),
            });
            self.record(&mut encoder, material);
            self.context.queue().submit([encoder.finish()]);
        })?;
        let bytes = self
            .context
            .read_buffer(&self.contrast, "reading the vertex contrast back")?;
        let mut values: Vec<f32> = bytemuck::pod_collect_to_vec(&bytes);
        values.truncate(self.vertex_count as usize);
        Ok(values)
    }
}

/// A uniform buffer holding `value` (the passes' per-dispatch parameters).
fn uniform<T: bytemuck::Pod>(device: &wgpu::Device, label: &str, value: &T) -> wgpu::Buffer {
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: bytemuck::bytes_of(value),
        usage: wgpu::BufferUsages::UNIFORM,
    })
}

/// A read-only storage buffer holding `contents` (at least 16 bytes: storage bindings
/// cannot be empty).
fn storage_init(device: &wgpu::Device, label: &str, contents: &[u8]) -> wgpu::Buffer {
    let padded = [0u8; 16];
    let contents = if contents.is_empty() {
        &padded[..]
    } else {
        contents
    };
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents,
        usage: wgpu::BufferUsages::STORAGE,
    })
}

/// A compute pipeline for `entry` of `module` whose bind group `i` has layout `groups[i]`.
fn compute_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    entry: &str,
    groups: &[&wgpu::BindGroupLayout],
) -> wgpu::ComputePipeline {
    let groups: Vec<Option<&wgpu::BindGroupLayout>> = groups.iter().copied().map(Some).collect();
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(entry),
        bind_group_layouts: &groups,
        immediate_size: 0,
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(entry),
        layout: Some(&layout),
        module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    })
}

/// One dispatch to record: the pipeline, its group-1 (and optional group-2) bind group, the
/// workgroup counts.
struct Dispatch {
    pipeline: wgpu::ComputePipeline,
    group1: wgpu::BindGroup,
    group2: Option<wgpu::BindGroup>,
    workgroups: (u32, u32),
}

impl Dispatch {
    fn encode(&self, pass: &mut wgpu::ComputePass<'_>, noise: &wgpu::BindGroup) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, noise, &[]);
        pass.set_bind_group(1, &self.group1, &[]);
        if let Some(g) = &self.group2 {
            pass.set_bind_group(super::shaders::WINDOW_GROUP, g, &[]);
        }
        pass.dispatch_workgroups(self.workgroups.0, self.workgroups.1, 1);
    }
}

/// The scratch buffer a window's passes ping-pong with and the result: pass `p` (0 the
/// first) writes the result when `p` is even, the scratch buffer when it is odd.
struct PingPong {
    scratch: wgpu::Buffer,
    result: wgpu::Buffer,
}

impl PingPong {
    /// After the passes up to `last`: copies the scratch buffer into the result when the
    /// last pass wrote it.
    fn settle(&self, encoder: &mut wgpu::CommandEncoder, last: u32) {
        if last % 2 == 1 {
            encoder.copy_buffer_to_buffer(&self.scratch, 0, &self.result, 0, self.result.size());
        }
    }
}

/// Workgroups for `count` threads: `(x, y)` with `x <= max` (2D when over the limit; the
/// shaders rebuild the index from `num_workgroups`).
fn workgroups(count: u32, max: u32) -> (u32, u32) {
    let groups = count.div_ceil(super::codes::WORKGROUP_SIZE).max(1);
    let x = groups.min(max.max(1));
    (x, groups.div_ceil(x))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn workgroups_split_into_rows_over_the_limit() {
        assert_eq!(workgroups(0, 65535), (1, 1));
        assert_eq!(workgroups(64 * 10, 65535), (10, 1));
        assert_eq!(workgroups(64 * 70000, 65535), (65535, 2));
    }

    #[test]
    fn the_contrast_attribute_sits_at_the_asked_location() {
        let attribute = ContrastPass::vertex_attribute(3);
        assert_eq!(attribute.shader_location, 3);
        assert_eq!(attribute.format.size(), 4);
    }
}
