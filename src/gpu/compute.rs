//! [`GpuNoise`]: a [`GaborNoise`] uploaded to the GPU, and the compute passes of
//! `shaders/eval.wgsl` (noise at given points, per-vertex contrast) with batching and
//! readback.

use std::collections::HashMap;
use std::sync::Mutex;

use glam::{Vec2, Vec3};
use wgpu::util::DeviceExt;

use super::context::{ErrorScopes, GpuContext};
use super::params::{
    GpuContrastParams, GpuParams, GpuToneParams, pack_2d, pack_3d, pack_surface, pattern_data,
    table_data,
};
use super::shaders;
use crate::contrast::ContrastConfig;
use crate::error::{Error, Result};
use crate::noise::{GaborNoise, NoiseSample, SurfacePoint};

/// Sample evaluations (points x window samples) per contrast dispatch: keeps one dispatch
/// well under a second on a mid-range GPU (driver watchdogs) while amortizing submission.
const CONTRAST_WORK_PER_DISPATCH: usize = 1 << 21;
/// Points per batch are a multiple of this, so that sub-ranges of one output buffer stay
/// aligned to any `min_storage_buffer_offset_alignment` (at most 256 bytes).
const BATCH_GRANULE: usize = 256;
/// Default cap on points per dispatch.
const DEFAULT_MAX_BATCH: usize = 1 << 20;

/// The noise bind group of a pipeline (the `bindings.wgsl` layout): the parameters uniform,
/// the sampling table and the window pattern. Owns its buffers.
pub struct NoiseBindGroup {
    pub bind_group: wgpu::BindGroup,
    pub params: wgpu::Buffer,
    pub pattern: wgpu::Buffer,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Kind {
    Noise2d,
    Solid,
    Surface,
    Contrast,
}

impl Kind {
    fn entry(self) -> &'static str {
        match self {
            Kind::Noise2d => shaders::EVAL_2D_ENTRY,
            Kind::Solid => shaders::EVAL_SOLID_ENTRY,
            Kind::Surface => shaders::EVAL_SURFACE_ENTRY,
            Kind::Contrast => shaders::VERTEX_CONTRAST_ENTRY,
        }
    }
    /// vec4s of input per point.
    fn input_vec4s(self) -> usize {
        match self {
            Kind::Noise2d | Kind::Solid => 1,
            Kind::Surface | Kind::Contrast => 3,
        }
    }
    /// f32s of output per point.
    fn output_floats(self) -> usize {
        match self {
            Kind::Contrast => 1,
            _ => 2,
        }
    }
}

/// A Gabor noise on the GPU: its parameters and sampling table uploaded, the compute
/// pipelines built on first use.
pub struct GpuNoise {
    device: wgpu::Device,
    queue: wgpu::Queue,
    limits: wgpu::Limits,
    params: GpuParams,
    table: wgpu::Buffer,
    noise_layout: wgpu::BindGroupLayout,
    eval_layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    /// Bind group 0 for the noise-only passes (no window pattern needed).
    eval_group: NoiseBindGroup,
    module: Mutex<Option<wgpu::ShaderModule>>,
    pipelines: Mutex<HashMap<Kind, wgpu::ComputePipeline>>,
    max_batch: usize,
    scope: ErrorScopes,
}

/// A compute pipeline for `entry` of `module` whose bind group `i` has layout `groups[i]`.
pub(crate) fn compute_pipeline(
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

/// A storage-buffer layout entry.
pub(crate) fn storage_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    read_only: bool,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

impl GpuNoise {
    /// Uploads `noise` (parameters and sampling table) to the device of `context`.
    pub fn new(context: &GpuContext, noise: &GaborNoise) -> Result<GpuNoise> {
        let device = context.device().clone();
        let scope = ErrorScopes::new(&device);
        let mut visibility = wgpu::ShaderStages::COMPUTE | wgpu::ShaderStages::FRAGMENT;
        if context.supports_vertex_storage() {
            visibility |= wgpu::ShaderStages::VERTEX;
        }
        let (table, noise_layout, eval_layout, pipeline_layout) =
            scope.run("uploading the noise", || {
                let table = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("gabornorm noise table"),
                    contents: bytemuck::cast_slice(&table_data(noise)),
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                });
                let noise_layout =
                    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                        label: Some("gabornorm noise bind group"),
                        entries: &[
                            wgpu::BindGroupLayoutEntry {
                                binding: 0,
                                visibility,
                                ty: wgpu::BindingType::Buffer {
                                    ty: wgpu::BufferBindingType::Uniform,
                                    has_dynamic_offset: false,
                                    min_binding_size: wgpu::BufferSize::new(
                                        size_of::<GpuParams>() as u64
                                    ),
                                },
                                count: None,
                            },
                            storage_entry(1, visibility, true),
                            storage_entry(2, visibility, true),
                        ],
                    });
                let eval_layout =
                    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                        label: Some("gabornorm eval bind group"),
                        entries: &[
                            storage_entry(0, wgpu::ShaderStages::COMPUTE, true),
                            storage_entry(1, wgpu::ShaderStages::COMPUTE, false),
                        ],
                    });
                let pipeline_layout =
                    device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                        label: Some("gabornorm eval pipeline layout"),
                        bind_group_layouts: &[Some(&noise_layout), Some(&eval_layout)],
                        immediate_size: 0,
                    });
                (table, noise_layout, eval_layout, pipeline_layout)
            })?;
        let params = GpuParams::new(noise);
        // The noise-only passes read no window pattern: a one-sample placeholder.
        let eval_group = make_bind_group(
            &scope,
            &device,
            &noise_layout,
            &table,
            &params,
            &[[0.0, 0.0]],
        )?;
        Ok(GpuNoise {
            queue: context.queue().clone(),
            limits: device.limits(),
            params,
            table,
            noise_layout,
            eval_layout,
            pipeline_layout,
            eval_group,
            device,
            module: Mutex::new(None),
            pipelines: Mutex::new(HashMap::new()),
            max_batch: DEFAULT_MAX_BATCH,
            scope,
        })
    }

    /// The uniform as uploaded for the noise-only passes (no contrast configured).
    pub fn params(&self) -> GpuParams {
        self.params
    }

    /// The sampling table buffer (binding 1 of the noise bind group).
    pub fn table_buffer(&self) -> &wgpu::Buffer {
        &self.table
    }

    /// The layout of the noise bind group (`bindings.wgsl`), visible to compute and fragment
    /// stages, and to vertex stages where the device allows storage buffers there.
    pub fn noise_bind_group_layout(&self) -> &wgpu::BindGroupLayout {
        &self.noise_layout
    }

    /// A noise bind group for a pipeline (compute or render) with the contrast estimator of
    /// `contrast` (its window pattern uploaded) and the tone `tone`.
    pub fn create_bind_group(
        &self,
        contrast: &ContrastConfig,
        tone: GpuToneParams,
    ) -> Result<NoiseBindGroup> {
        contrast.validate()?;
        let params = GpuParams {
            contrast: GpuContrastParams::new(contrast),
            tone,
            ..self.params
        };
        make_bind_group(
            &self.scope,
            &self.device,
            &self.noise_layout,
            &self.table,
            &params,
            &pattern_data(contrast.samples),
        )
    }

    /// Caps the points per dispatch (rounded down to a multiple of 256, at least 256); the
    /// device limits may lower it further. For tests of the batching and for slow devices.
    pub fn set_max_batch(&mut self, points: usize) {
        self.max_batch = (points / BATCH_GRANULE).max(1) * BATCH_GRANULE;
    }

    /// Points per dispatch for `kind`: the cap, the dispatch size limit, the storage binding
    /// and buffer size limits, and for contrast the work budget.
    fn batch_size(&self, kind: Kind, samples: u32) -> usize {
        let l = &self.limits;
        let in_bytes = 16 * kind.input_vec4s() as u64;
        let out_bytes = 4 * kind.output_floats() as u64;
        let per_point = in_bytes.max(out_bytes);
        let binding = l.max_storage_buffer_binding_size.min(l.max_buffer_size);
        let mut n = self
            .max_batch
            .min(
                l.max_compute_workgroups_per_dimension as usize
                    * shaders::EVAL_WORKGROUP_SIZE as usize,
            )
            .min((binding / per_point) as usize);
        if kind == Kind::Contrast {
            n = n.min(CONTRAST_WORK_PER_DISPATCH / samples.max(1) as usize);
        }
        (n / BATCH_GRANULE).max(1) * BATCH_GRANULE
    }

    fn pipeline(&self, kind: Kind) -> Result<wgpu::ComputePipeline> {
        let mut pipelines = self.pipelines.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(p) = pipelines.get(&kind) {
            return Ok(p.clone());
        }
        let module = {
            let mut module = self.module.lock().unwrap_or_else(|e| e.into_inner());
            match &*module {
                Some(m) => m.clone(),
                None => {
                    let source = shaders::eval_shader();
                    let m = self.scope.run("compiling shaders/eval.wgsl", || {
                        self.device
                            .create_shader_module(wgpu::ShaderModuleDescriptor {
                                label: Some("gabornorm eval.wgsl"),
                                source: wgpu::ShaderSource::Wgsl(source.into()),
                            })
                    })?;
                    *module = Some(m.clone());
                    m
                }
            }
        };
        let pipeline =
            self.scope
                .run(&format!("building the {} pipeline", kind.entry()), || {
                    self.device
                        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                            label: Some(kind.entry()),
                            layout: Some(&self.pipeline_layout),
                            module: &module,
                            entry_point: Some(kind.entry()),
                            compilation_options: Default::default(),
                            cache: None,
                        })
                })?;
        pipelines.insert(kind, pipeline.clone());
        Ok(pipeline)
    }

    /// 2D noise at `points` (world units).
    pub fn eval_2d(&self, points: &[Vec2]) -> Result<Vec<NoiseSample>> {
        let input: Vec<[f32; 4]> = points.iter().map(|p| pack_2d(*p)).collect();
        let out = self.run(Kind::Noise2d, &input, &self.eval_group, 0)?;
        Ok(samples(&out))
    }

    /// Solid noise at `points`.
    pub fn eval_solid(&self, points: &[Vec3]) -> Result<Vec<NoiseSample>> {
        let input: Vec<[f32; 4]> = points.iter().map(|p| pack_3d(*p)).collect();
        let out = self.run(Kind::Solid, &input, &self.eval_group, 0)?;
        Ok(samples(&out))
    }

    /// Surface noise at shading points.
    pub fn eval_surface(&self, points: &[SurfacePoint]) -> Result<Vec<NoiseSample>> {
        let input: Vec<[f32; 4]> = points.iter().flat_map(pack_surface).collect();
        let out = self.run(Kind::Surface, &input, &self.eval_group, 0)?;
        Ok(samples(&out))
    }

    /// The contrast `C = sqrt(V)` at every point, read back: the GPU twin of
    /// `contrast::contrast_at_points`, a single pass (the real-time estimate;
    /// `config.iterations` is not used, refinement passes run on the CPU).
    pub fn vertex_contrast(
        &self,
        points: &[SurfacePoint],
        config: &ContrastConfig,
    ) -> Result<Vec<f32>> {
        let group = self.create_bind_group(config, self.params.tone)?;
        let input: Vec<[f32; 4]> = points.iter().flat_map(pack_surface).collect();
        self.run(Kind::Contrast, &input, &group, config.samples)
    }

    /// The cached contrast pass (single pass, as [`GpuNoise::vertex_contrast`]): the
    /// contrast at every point into a new GPU buffer of one
    /// `f32` per point (usage `STORAGE | VERTEX | COPY_SRC`), left on the device for the
    /// render pipelines.
    pub fn vertex_contrast_buffer(
        &self,
        points: &[SurfacePoint],
        config: &ContrastConfig,
    ) -> Result<wgpu::Buffer> {
        let group = self.create_bind_group(config, self.params.tone)?;
        let input: Vec<[f32; 4]> = points.iter().flat_map(pack_surface).collect();
        let size = (points.len().max(1) * 4) as u64;
        if size > self.limits.max_buffer_size {
            return Err(Error::Gpu(format!(
                "{} vertices need a {size}-byte contrast buffer, over the device's {}-byte limit",
                points.len(),
                self.limits.max_buffer_size
            )));
        }
        let buffer = self.scope.run("allocating the contrast buffer", || {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gabornorm vertex contrast"),
                size,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::VERTEX
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        })?;
        self.dispatch_batches(
            Kind::Contrast,
            &input,
            &group,
            config.samples,
            Output::Into(&buffer),
        )?;
        Ok(buffer)
    }

    /// Reads back a buffer of `f32`s (it needs `COPY_SRC` usage), e.g. the one of
    /// [`GpuNoise::vertex_contrast_buffer`].
    pub fn read_f32_buffer(&self, buffer: &wgpu::Buffer) -> Result<Vec<f32>> {
        let size = buffer.size();
        let staging = self.scope.run("reading a buffer back", || {
            let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gabornorm readback"),
                size,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let mut encoder = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("gabornorm readback"),
                });
            encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, size);
            self.queue.submit([encoder.finish()]);
            staging
        })?;
        self.read_back(&staging, "reading a buffer back")
    }

    /// Runs `kind` over `input` in batches and reads the results back.
    fn run(
        &self,
        kind: Kind,
        input: &[[f32; 4]],
        group: &NoiseBindGroup,
        samples: u32,
    ) -> Result<Vec<f32>> {
        let mut out = Vec::with_capacity(input.len() / kind.input_vec4s() * kind.output_floats());
        self.dispatch_batches(kind, input, group, samples, Output::Readback(&mut out))?;
        Ok(out)
    }

    fn dispatch_batches(
        &self,
        kind: Kind,
        input: &[[f32; 4]],
        group: &NoiseBindGroup,
        samples: u32,
        mut output: Output<'_>,
    ) -> Result<()> {
        let points = input.len() / kind.input_vec4s();
        if points == 0 {
            return Ok(());
        }
        let pipeline = self.pipeline(kind)?;
        let batch = self.batch_size(kind, samples);
        let mut start = 0;
        while start < points {
            let n = batch.min(points - start);
            let chunk = &input[start * kind.input_vec4s()..(start + n) * kind.input_vec4s()];
            let out_bytes = (n * kind.output_floats() * 4) as u64;
            let what = format!("{} on points {start}..{}", kind.entry(), start + n);
            let staging = self.scope.run(&what, || {
                let input_buffer =
                    self.device
                        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                            label: Some("gabornorm eval input"),
                            contents: bytemuck::cast_slice(chunk),
                            usage: wgpu::BufferUsages::STORAGE,
                        });
                let (target, offset, staging) = match &output {
                    Output::Into(buffer) => (
                        (*buffer).clone(),
                        (start * kind.output_floats() * 4) as u64,
                        None,
                    ),
                    Output::Readback(_) => {
                        let target = self.device.create_buffer(&wgpu::BufferDescriptor {
                            label: Some("gabornorm eval output"),
                            size: out_bytes,
                            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                            mapped_at_creation: false,
                        });
                        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
                            label: Some("gabornorm eval staging"),
                            size: out_bytes,
                            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                            mapped_at_creation: false,
                        });
                        (target, 0, Some(staging))
                    }
                };
                let eval_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("gabornorm eval bind group"),
                    layout: &self.eval_layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: input_buffer.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                                buffer: &target,
                                offset,
                                size: wgpu::BufferSize::new(out_bytes),
                            }),
                        },
                    ],
                });
                let mut encoder =
                    self.device
                        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                            label: Some("gabornorm eval"),
                        });
                {
                    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                        label: Some(kind.entry()),
                        timestamp_writes: None,
                    });
                    pass.set_pipeline(&pipeline);
                    pass.set_bind_group(0, &group.bind_group, &[]);
                    pass.set_bind_group(1, &eval_group, &[]);
                    pass.dispatch_workgroups(
                        (n as u32).div_ceil(shaders::EVAL_WORKGROUP_SIZE),
                        1,
                        1,
                    );
                }
                if let Some(staging) = &staging {
                    encoder.copy_buffer_to_buffer(&target, 0, staging, 0, out_bytes);
                }
                self.queue.submit([encoder.finish()]);
                staging
            })?;
            match (&mut output, staging) {
                (Output::Readback(out), Some(staging)) => {
                    let data = self.read_back(&staging, &what)?;
                    out.extend_from_slice(&data);
                }
                _ => {
                    self.device
                        .poll(wgpu::PollType::wait_indefinitely())
                        .map_err(|e| Error::Gpu(format!("{what}: {e}")))?;
                }
            }
            start += n;
        }
        Ok(())
    }

    /// Maps `staging` (after the submitted copy into it), waits, and returns its floats.
    fn read_back(&self, staging: &wgpu::Buffer, what: &str) -> Result<Vec<f32>> {
        let (tx, rx) = std::sync::mpsc::channel();
        staging.map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(format!("{what}: waiting for the device: {e}")))?;
        rx.recv()
            .map_err(|_| Error::Gpu(format!("{what}: the readback was dropped")))?
            .map_err(|e| Error::Gpu(format!("{what}: mapping the results: {e}")))?;
        let data = {
            let view = staging
                .get_mapped_range(..)
                .map_err(|e| Error::Gpu(format!("{what}: reading the results: {e}")))?;
            bytemuck::pod_collect_to_vec::<u8, f32>(&view)
        };
        staging.unmap();
        Ok(data)
    }
}

/// A noise bind group (`bindings.wgsl`) holding `params`, the table and `pattern`.
fn make_bind_group(
    scope: &ErrorScopes,
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    table: &wgpu::Buffer,
    params: &GpuParams,
    pattern: &[[f32; 2]],
) -> Result<NoiseBindGroup> {
    scope.run("creating the noise bind group", || {
        let params_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("gabornorm params"),
            contents: bytemuck::bytes_of(params),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let pattern_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("gabornorm window pattern"),
            contents: bytemuck::cast_slice(pattern),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("gabornorm noise bind group"),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: params_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: table.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: pattern_buffer.as_entire_binding(),
                },
            ],
        });
        NoiseBindGroup {
            bind_group,
            params: params_buffer,
            pattern: pattern_buffer,
        }
    })
}

/// Where a batched pass writes.
enum Output<'a> {
    Readback(&'a mut Vec<f32>),
    Into(&'a wgpu::Buffer),
}

fn samples(pairs: &[f32]) -> Vec<NoiseSample> {
    pairs
        .chunks_exact(2)
        .map(|c| NoiseSample {
            value: c[0],
            quadrature: c[1],
        })
        .collect()
}
