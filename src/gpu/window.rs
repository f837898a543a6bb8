//! The surface window on the GPU (`shaders/window.wgsl`, `shaders/surface.wgsl`): the
//! samples and neighbour lists of a [`SurfaceWindow`] uploaded once, a compute pass that
//! evaluates the estimator's quantity at every sample (every frame in real-time mode), and
//! the gather and refinement passes of the cached contrast. The real-time vertex stage
//! (`vs_realtime_surface` in `render.wgsl`) and the cached gather pass call the same
//! `surface_window_mean`.

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::compute::{GpuNoise, compute_pipeline, storage_entry};
use super::context::{ErrorScopes, GpuContext};
use super::params::pack_surface;
use super::shaders;
use crate::contrast::ContrastConfig;
use crate::contrast::surface::SurfaceWindow;
use crate::error::{Error, Result};
use crate::noise::SurfacePoint;

/// `shaders/window.wgsl`.
pub const WINDOW_WGSL: &str = include_str!("../../shaders/window.wgsl");
/// `shaders/surface.wgsl`.
pub const SURFACE_WGSL: &str = include_str!("../../shaders/surface.wgsl");
/// The bind group index of the window in every pipeline that uses it.
pub const WINDOW_GROUP: u32 = 2;
const WORKGROUP_SIZE: u32 = 64;

/// WGSL `SurfaceParams` (16 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct SurfaceParams {
    count: u32,
    first_pass: u32,
    floor: f32,
    spacing: f32,
}

/// The compute shader: the library at group 0, the window (group 2) and its passes.
pub fn surface_shader() -> String {
    shaders::library(0)
        + &shaders::compose(&[("window.wgsl", WINDOW_WGSL), ("surface.wgsl", SURFACE_WGSL)])
}

/// A storage-buffer layout entry (the helper of [`super::compute`]).
fn storage(
    binding: u32,
    read_only: bool,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayoutEntry {
    storage_entry(binding, visibility, read_only)
}

fn uniform(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// Workgroups for `count` threads: `(x, y)` with `x <= max` (2D when over the limit).
fn workgroups(count: u32, max: u32) -> (u32, u32) {
    let groups = count.div_ceil(WORKGROUP_SIZE).max(1);
    let x = groups.min(max.max(1));
    (x, groups.div_ceil(x))
}

/// One compute pass to encode: pipeline, group 1, group 2 (when used) and the workgroups.
pub struct SurfacePass {
    pipeline: wgpu::ComputePipeline,
    group1: wgpu::BindGroup,
    window: Option<wgpu::BindGroup>,
    groups: (u32, u32),
}

impl SurfacePass {
    /// Records the pass into `encoder` with the noise bind group `noise` at group 0.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, noise: &wgpu::BindGroup) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("gabornorm surface window"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, noise, &[]);
        pass.set_bind_group(1, &self.group1, &[]);
        if let Some(w) = &self.window {
            pass.set_bind_group(WINDOW_GROUP, w, &[]);
        }
        pass.dispatch_workgroups(self.groups.0, self.groups.1, 1);
    }
}

/// A [`SurfaceWindow`] on the device, with its passes.
pub struct GpuSurfaceWindow {
    device: wgpu::Device,
    queue: wgpu::Queue,
    scope: ErrorScopes,
    sample_count: u32,
    vertex_count: u32,
    max_groups: u32,
    floor: f32,
    spacing: f32,
    samples: wgpu::Buffer,
    offsets: wgpu::Buffer,
    neighbours: wgpu::Buffer,
    sample_points: wgpu::Buffer,
    sample_corners: wgpu::Buffer,
    sample_weights: wgpu::Buffer,
    positions: wgpu::Buffer,
    energies: wgpu::Buffer,
    window_layout: wgpu::BindGroupLayout,
    layouts: [wgpu::BindGroupLayout; 3],
    pipelines: [wgpu::ComputePipeline; 3],
}

const ENERGY: usize = 0;
const GATHER: usize = 1;
const RATIO: usize = 2;

impl GpuSurfaceWindow {
    /// Uploads `window` (built for the mesh whose shading points are `points`) and builds
    /// the passes; `floor` is the refinement's contrast floor (`surface::FLOOR x sigma`).
    /// Checks every buffer against the device's storage binding limit first.
    pub fn new(
        context: &GpuContext,
        noise: &GpuNoise,
        window: &SurfaceWindow,
        points: &[SurfacePoint],
        floor: f32,
    ) -> Result<GpuSurfaceWindow> {
        if window.vertex_count() != points.len() {
            return Err(Error::param(format!(
                "surface window built for {} vertices, used with {}",
                window.vertex_count(),
                points.len()
            )));
        }
        let device = context.device();
        let limits = device.limits();
        let largest = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        let n = points.len();
        let s = window.samples.len();
        for (what, bytes) in [
            ("neighbour lists", window.neighbours.len() as u64 * 4),
            ("sample points", s as u64 * 48),
            ("vertex positions", n as u64 * 16),
        ] {
            if bytes > largest {
                return Err(Error::Gpu(format!(
                    "surface window: {bytes} bytes of {what}, over the device's {largest}-byte \
                     storage binding limit (raise the window spacing, or use the tangent window)"
                )));
            }
        }
        let scope = ErrorScopes::new(device);
        let init = |label: &str, contents: &[u8], usage| {
            // Storage bindings cannot be empty.
            let padded;
            let contents = if contents.is_empty() {
                padded = [0u8; 16];
                &padded[..]
            } else {
                contents
            };
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
        };
        let sample_points: Vec<[f32; 4]> = window.points.iter().flat_map(pack_surface).collect();
        let sample_weights: Vec<[f32; 4]> = window
            .barycentric
            .iter()
            .map(|w| w.extend(0.0).into())
            .collect();
        let positions: Vec<[f32; 4]> = points
            .iter()
            .map(|p| p.position.extend(0.0).into())
            .collect();
        let samples: Vec<[f32; 4]> = window.samples.iter().map(|s| (*s).into()).collect();
        let read = wgpu::BufferUsages::STORAGE;
        let stages = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::COMPUTE;
        scope.run("uploading the surface window", || {
            let layout = |label, entries: &[wgpu::BindGroupLayoutEntry]| {
                device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some(label),
                    entries,
                })
            };
            let window_layout = layout(
                "gabornorm surface window",
                &[
                    storage(0, true, stages),
                    storage(1, true, stages),
                    storage(2, true, stages),
                    storage(3, true, stages),
                ],
            );
            let c = wgpu::ShaderStages::COMPUTE;
            let layouts = [
                layout(
                    "gabornorm surface energy",
                    &[uniform(0), storage(1, true, c), storage(2, false, c)],
                ),
                layout(
                    "gabornorm surface gather",
                    &[
                        uniform(0),
                        storage(4, true, c),
                        storage(7, true, c),
                        storage(8, false, c),
                    ],
                ),
                layout(
                    "gabornorm surface ratio",
                    &[
                        uniform(0),
                        storage(3, true, c),
                        storage(4, true, c),
                        storage(5, true, c),
                        storage(9, true, c),
                        storage(6, false, c),
                    ],
                ),
            ];
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("gabornorm surface.wgsl"),
                source: wgpu::ShaderSource::Wgsl(surface_shader().into()),
            });
            let pipeline = |entry: &str, group1: &wgpu::BindGroupLayout, with_window: bool| {
                let mut groups = vec![noise.noise_bind_group_layout(), group1];
                if with_window {
                    groups.push(&window_layout);
                }
                compute_pipeline(device, &module, entry, &groups)
            };
            let pipelines = [
                pipeline("surface_energy_main", &layouts[ENERGY], false),
                pipeline("surface_gather_main", &layouts[GATHER], true),
                pipeline("surface_ratio_main", &layouts[RATIO], false),
            ];
            GpuSurfaceWindow {
                device: device.clone(),
                queue: context.queue().clone(),
                scope: ErrorScopes::new(device),
                sample_count: s as u32,
                vertex_count: n as u32,
                max_groups: limits.max_compute_workgroups_per_dimension,
                floor,
                spacing: window.spacing,
                samples: init(
                    "gabornorm window samples",
                    bytemuck::cast_slice(&samples),
                    read,
                ),
                offsets: init(
                    "gabornorm window offsets",
                    bytemuck::cast_slice(&window.offsets),
                    read,
                ),
                neighbours: init(
                    "gabornorm window neighbours",
                    bytemuck::cast_slice(&window.neighbours),
                    read,
                ),
                sample_points: init(
                    "gabornorm window sample points",
                    bytemuck::cast_slice(&sample_points),
                    read,
                ),
                sample_corners: init(
                    "gabornorm window sample corners",
                    bytemuck::cast_slice(&window.corners),
                    read,
                ),
                sample_weights: init(
                    "gabornorm window sample weights",
                    bytemuck::cast_slice(&sample_weights),
                    read,
                ),
                positions: init(
                    "gabornorm vertex positions",
                    bytemuck::cast_slice(&positions),
                    read,
                ),
                energies: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("gabornorm window energies"),
                    size: (s.max(4) * 4) as u64,
                    usage: wgpu::BufferUsages::STORAGE,
                    mapped_at_creation: false,
                }),
                window_layout,
                layouts,
                pipelines,
            }
        })
    }

    /// The layout of the window bind group (group 2), visible to vertex and compute stages.
    pub fn window_layout(&self) -> &wgpu::BindGroupLayout {
        &self.window_layout
    }

    fn bind(
        &self,
        layout: &wgpu::BindGroupLayout,
        entries: &[(u32, &wgpu::Buffer)],
    ) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = entries
            .iter()
            .map(|(binding, buffer)| wgpu::BindGroupEntry {
                binding: *binding,
                resource: buffer.as_entire_binding(),
            })
            .collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("gabornorm surface window"),
            layout,
            entries: &entries,
        })
    }

    fn params(&self, count: u32, first_pass: bool) -> wgpu::Buffer {
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("gabornorm surface params"),
                contents: bytemuck::bytes_of(&SurfaceParams {
                    count,
                    first_pass: first_pass as u32,
                    floor: self.floor,
                    spacing: self.spacing,
                }),
                usage: wgpu::BufferUsages::UNIFORM,
            })
    }

    /// The window bind group averaging `values` (one f32 per sample).
    fn window_group(&self, values: &wgpu::Buffer) -> wgpu::BindGroup {
        self.bind(
            &self.window_layout,
            &[
                (0, &self.samples),
                (1, &self.offsets),
                (2, &self.neighbours),
                (3, values),
            ],
        )
    }

    /// The window bind group over the sample energies, for the real-time vertex stage.
    pub fn energies_window_group(&self) -> Result<wgpu::BindGroup> {
        self.scope.run("binding the surface window", || {
            self.window_group(&self.energies)
        })
    }

    /// The pass that evaluates the estimator's quantity at every sample into the energies
    /// buffer (run it before every real-time frame, with the frame's noise bind group).
    pub fn energy_pass(&self) -> Result<SurfacePass> {
        self.scope.run("setting up the surface energy pass", || {
            self.make_energy_pass()
        })
    }

    fn make_energy_pass(&self) -> SurfacePass {
        SurfacePass {
            pipeline: self.pipelines[ENERGY].clone(),
            group1: self.bind(
                &self.layouts[ENERGY],
                &[
                    (0, &self.params(self.sample_count, true)),
                    (1, &self.sample_points),
                    (2, &self.energies),
                ],
            ),
            window: None,
            groups: workgroups(self.sample_count, self.max_groups),
        }
    }

    /// The cached per-vertex contrast with `config.iterations` passes, in a new buffer of
    /// one f32 per vertex (usage `STORAGE | VERTEX | COPY_SRC | COPY_DST`): the GPU twin of
    /// [`SurfaceWindow::contrast`].
    pub fn contrast_buffer(
        &self,
        noise: &GpuNoise,
        config: &ContrastConfig,
    ) -> Result<wgpu::Buffer> {
        config.validate()?;
        let group = noise.create_bind_group(config, noise.params().tone)?;
        let n = self.vertex_count;
        let usage = wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::VERTEX
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST;
        let result = self
            .scope
            .run("computing the surface-window contrast", || {
                let buffer = |label| {
                    self.device.create_buffer(&wgpu::BufferDescriptor {
                        label: Some(label),
                        size: (n.max(1) * 4) as u64,
                        usage,
                        mapped_at_creation: false,
                    })
                };
                let (mut current, mut next) = (
                    buffer("gabornorm vertex contrast"),
                    buffer("gabornorm vertex contrast"),
                );
                let ratios = self.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("gabornorm window ratios"),
                    size: (self.sample_count.max(4) * 4) as u64,
                    usage: wgpu::BufferUsages::STORAGE,
                    mapped_at_creation: false,
                });
                let energy_window = self.window_group(&self.energies);
                let ratio_window = self.window_group(&ratios);
                let gather = |first: bool,
                              previous: &wgpu::Buffer,
                              out: &wgpu::Buffer,
                              window: &wgpu::BindGroup| SurfacePass {
                    pipeline: self.pipelines[GATHER].clone(),
                    group1: self.bind(
                        &self.layouts[GATHER],
                        &[
                            (0, &self.params(n, first)),
                            (4, previous),
                            (7, &self.positions),
                            (8, out),
                        ],
                    ),
                    window: Some(window.clone()),
                    groups: workgroups(n, self.max_groups),
                };
                let mut encoder = self.device.create_command_encoder(&Default::default());
                self.make_energy_pass()
                    .encode(&mut encoder, &group.bind_group);
                // `previous` is unused on the first pass; any vertex-sized buffer binds.
                gather(true, &next, &current, &energy_window)
                    .encode(&mut encoder, &group.bind_group);
                for _ in 1..config.iterations {
                    let ratio = SurfacePass {
                        pipeline: self.pipelines[RATIO].clone(),
                        group1: self.bind(
                            &self.layouts[RATIO],
                            &[
                                (0, &self.params(self.sample_count, false)),
                                (3, &self.energies),
                                (4, &current),
                                (5, &self.sample_corners),
                                (6, &ratios),
                                (9, &self.sample_weights),
                            ],
                        ),
                        window: None,
                        groups: workgroups(self.sample_count, self.max_groups),
                    };
                    ratio.encode(&mut encoder, &group.bind_group);
                    gather(false, &current, &next, &ratio_window)
                        .encode(&mut encoder, &group.bind_group);
                    std::mem::swap(&mut current, &mut next);
                }
                self.queue.submit([encoder.finish()]);
                current
            })?;
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(format!("surface-window contrast: {e}")))?;
        Ok(result)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use wgpu::naga;

    #[test]
    fn surface_shader_validates() {
        let source = surface_shader();
        let module = naga::front::wgsl::parse_str(&source)
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string(&source)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(&source)));
    }

    #[test]
    fn workgroups_split_into_rows_over_the_limit() {
        assert_eq!(workgroups(0, 65535), (1, 1));
        assert_eq!(workgroups(64 * 10, 65535), (10, 1));
        assert_eq!(workgroups(64 * 70000, 65535), (65535, 2));
    }
}
