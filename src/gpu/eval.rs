//! [`GpuNoise`]: the noise evaluated on the GPU at given points (`shaders/eval.wgsl`), in
//! batches, read back: the GPU twin of [`GaborNoise::eval_2d_batch`],
//! [`GaborNoise::eval_solid_batch`] and [`GaborNoise::eval_surface_batch`], and a blocking
//! per-vertex contrast (through [`ContrastPass`]) for tools and tests.

use std::collections::HashMap;
use std::sync::Mutex;

use glam::{Vec2, Vec3};
use wgpu::util::DeviceExt;

use super::codes::WORKGROUP_SIZE;
use super::context::{ErrorScopes, GpuContext};
use super::contrast::{ContrastPass, ContrastSchedule};
use super::material::NoiseMaterial;
use super::params::{pack_2d, pack_3d, pack_surface};
use super::reflect::{ReflectedLayout, Visibility};
use super::shaders;
use crate::contrast::{ContrastConfig, Landing, Window};
use crate::error::{Error, Result};
use crate::noise::{FilteredSample, Footprint, GaborNoise, NoiseSample, SurfacePoint};
use crate::shading::{Normalization, ToneParams};

/// Points per batch are a multiple of this, so that sub-ranges of one output buffer stay
/// aligned to any `min_storage_buffer_offset_alignment` (at most 256 bytes).
const BATCH_GRANULE: usize = 256;
/// Default cap on points per dispatch.
const DEFAULT_MAX_BATCH: usize = 1 << 20;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Kind {
    Noise2d,
    Solid,
    Surface,
    SurfaceFiltered,
    Output,
}

impl Kind {
    fn entry(self) -> &'static str {
        match self {
            Kind::Noise2d => "eval_2d_main",
            Kind::Solid => "eval_solid_main",
            Kind::Surface => "eval_surface_main",
            Kind::SurfaceFiltered => "eval_surface_filtered_main",
            Kind::Output => "eval_output_main",
        }
    }
    /// vec4s of input per point.
    fn input_vec4s(self) -> usize {
        match self {
            Kind::Noise2d | Kind::Solid | Kind::Output => 1,
            Kind::Surface => 3,
            Kind::SurfaceFiltered => 5,
        }
    }
    /// `(value, quadrature)`-sized pairs of output per point.
    fn output_pairs(self) -> usize {
        match self {
            Kind::SurfaceFiltered => 2,
            _ => 1,
        }
    }
}

/// A Gabor noise on the GPU: its [`NoiseMaterial`] and the evaluation pipelines, built on
/// first use.
pub struct GpuNoise {
    context: GpuContext,
    noise: GaborNoise,
    material: NoiseMaterial,
    eval_layout: ReflectedLayout,
    pipeline_layout: wgpu::PipelineLayout,
    module: Mutex<Option<wgpu::ShaderModule>>,
    pipelines: Mutex<HashMap<Kind, wgpu::ComputePipeline>>,
    max_batch: usize,
}

impl GpuNoise {
    /// Uploads `noise` to the device of `context`.
    pub fn new(context: &GpuContext, noise: &GaborNoise) -> Result<GpuNoise> {
        let contrast = ContrastConfig {
            estimator: Default::default(),
            window: Window::Tangent,
            samples: 1,
            stationarity: 1.0,
            iterations: 1,
        };
        let material = NoiseMaterial::new(context, noise, &contrast)?;
        let device = context.device();
        let interface = shaders::eval_interface()?;
        let (eval_layout, pipeline_layout) =
            ErrorScopes::new(device).run("setting up the noise evaluation", || {
                let eval_layout = interface.layout(
                    device,
                    "gabornorm eval points",
                    1,
                    &[],
                    Visibility::All(wgpu::ShaderStages::COMPUTE),
                );
                let pipeline_layout =
                    device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                        label: Some("gabornorm eval pipeline layout"),
                        bind_group_layouts: &[Some(material.layout()), Some(&eval_layout.layout)],
                        immediate_size: 0,
                    });
                (eval_layout, pipeline_layout)
            })?;
        Ok(GpuNoise {
            context: context.clone(),
            noise: noise.clone(),
            material,
            eval_layout,
            pipeline_layout,
            module: Mutex::new(None),
            pipelines: Mutex::new(HashMap::new()),
            max_batch: DEFAULT_MAX_BATCH,
        })
    }

    /// The material the evaluations bind.
    pub fn material(&self) -> &NoiseMaterial {
        &self.material
    }

    /// Caps the points per dispatch (rounded down to a multiple of 256, at least 256); the
    /// device limits may lower it further. For tests of the batching and for slow devices.
    pub fn set_max_batch(&mut self, points: usize) {
        self.max_batch = (points / BATCH_GRANULE).max(1) * BATCH_GRANULE;
    }

    /// Points per dispatch for `kind`: the cap, the dispatch size limit and the storage
    /// binding limit.
    fn batch_size(&self, kind: Kind) -> usize {
        let limits = self.context.device().limits();
        let per_point = (16 * kind.input_vec4s()) as u64;
        let n = self
            .max_batch
            .min(limits.max_compute_workgroups_per_dimension as usize * WORKGROUP_SIZE as usize)
            .min((self.context.max_storage_binding() / per_point) as usize);
        (n / BATCH_GRANULE).max(1) * BATCH_GRANULE
    }

    fn pipeline(&self, kind: Kind) -> Result<wgpu::ComputePipeline> {
        let mut pipelines = self.pipelines.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(p) = pipelines.get(&kind) {
            return Ok(p.clone());
        }
        let device = self.context.device();
        let scope = ErrorScopes::new(device);
        let module = {
            let mut module = self.module.lock().unwrap_or_else(|e| e.into_inner());
            match &*module {
                Some(m) => m.clone(),
                None => {
                    let source = shaders::eval_shader();
                    let m = scope.run("compiling shaders/eval.wgsl", || {
                        device.create_shader_module(wgpu::ShaderModuleDescriptor {
                            label: Some("gabornorm eval.wgsl"),
                            source: wgpu::ShaderSource::Wgsl(source.into()),
                        })
                    })?;
                    *module = Some(m.clone());
                    m
                }
            }
        };
        let pipeline = scope.run(&format!("building the {} pipeline", kind.entry()), || {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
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
        self.run(Kind::Noise2d, &input)
    }

    /// Solid noise at `points`.
    pub fn eval_solid(&self, points: &[Vec3]) -> Result<Vec<NoiseSample>> {
        let input: Vec<[f32; 4]> = points.iter().map(|p| pack_3d(*p)).collect();
        self.run(Kind::Solid, &input)
    }

    /// Surface noise at shading points.
    pub fn eval_surface(&self, points: &[SurfacePoint]) -> Result<Vec<NoiseSample>> {
        let input: Vec<[f32; 4]> = points.iter().flat_map(pack_surface).collect();
        self.run(Kind::Surface, &input)
    }

    /// Filtered surface noise at shading points, each with its footprint: the GPU twin of
    /// [`crate::noise::Evaluator::eval_surface_filtered`].
    pub fn eval_surface_filtered(
        &self,
        points: &[SurfacePoint],
        footprints: &[Footprint],
    ) -> Result<Vec<FilteredSample>> {
        if points.len() != footprints.len() {
            return Err(Error::param(format!(
                "{} footprints for {} points",
                footprints.len(),
                points.len()
            )));
        }
        let input: Vec<[f32; 4]> = points
            .iter()
            .zip(footprints)
            .flat_map(|(p, f)| {
                let [a, b, c] = pack_surface(p);
                [a, b, c, pack_3d(f.dx), pack_3d(f.dy)]
            })
            .collect();
        Ok(self
            .run(Kind::SurfaceFiltered, &input)?
            .chunks_exact(2)
            .map(|pair| FilteredSample {
                sample: pair[0],
                kept_variance: pair[1].value,
            })
            .collect())
    }

    /// Sets the tone the output evaluations use ([`GpuNoise::eval_output`]).
    pub fn set_tone(&mut self, tone: &ToneParams, normalization: Normalization) {
        self.material.set_tone(tone, normalization);
    }

    /// WGSL `output_value` (shading.wgsl) of each sample with its local contrast (`None`:
    /// none), under the tone set with [`GpuNoise::set_tone`]: the GPU twin of
    /// [`crate::shading::output_value`].
    pub fn eval_output(&self, samples: &[(NoiseSample, Option<f32>)]) -> Result<Vec<f32>> {
        let input: Vec<[f32; 4]> = samples
            .iter()
            .map(|(s, c)| {
                [
                    s.value,
                    s.quadrature,
                    c.unwrap_or(0.0),
                    f32::from(u8::from(c.is_some())),
                ]
            })
            .collect();
        Ok(self
            .run(Kind::Output, &input)?
            .into_iter()
            .map(|pair| pair.value)
            .collect())
    }

    /// The tangent-window contrast `C = sqrt(V)` at every point with `config`, read back:
    /// the GPU twin of [`crate::contrast::vertex_contrast`], refined through `landing` (see
    /// [`ContrastPass::tangent`]) when `config.iterations > 1`. Blocks until done.
    pub fn vertex_contrast(
        &self,
        points: &[SurfacePoint],
        config: &ContrastConfig,
        landing: Option<&[Landing]>,
    ) -> Result<Vec<f32>> {
        let material = NoiseMaterial::new(&self.context, &self.noise, config)?;
        if points.is_empty() {
            return Ok(Vec::new());
        }
        ContrastPass::tangent(
            &self.context,
            &material,
            points,
            config,
            landing,
            ContrastSchedule::Cached,
        )?
        .compute_and_read(&material)
    }

    /// Runs `kind` over `input` in batches and reads the `(value, quadrature)` pairs back
    /// (`kind.output_pairs()` a point).
    fn run(&self, kind: Kind, input: &[[f32; 4]]) -> Result<Vec<NoiseSample>> {
        let points = input.len() / kind.input_vec4s();
        let mut out = Vec::with_capacity(points);
        if points == 0 {
            return Ok(out);
        }
        let pipeline = self.pipeline(kind)?;
        let batch = self.batch_size(kind);
        let device = self.context.device();
        let scope = ErrorScopes::new(device);
        let mut start = 0;
        while start < points {
            let n = batch.min(points - start);
            let chunk = &input[start * kind.input_vec4s()..(start + n) * kind.input_vec4s()];
            let out_bytes = (n * 8 * kind.output_pairs()) as u64;
            let what = format!("{} on points {start}..{}", kind.entry(), start + n);
            let staging = scope.run(&what, || {
                let input_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("gabornorm eval input"),
                    contents: bytemuck::cast_slice(chunk),
                    usage: wgpu::BufferUsages::STORAGE,
                });
                let output = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("gabornorm eval output"),
                    size: out_bytes,
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                    mapped_at_creation: false,
                });
                let staging = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("gabornorm eval staging"),
                    size: out_bytes,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                let group = self.eval_layout.bind_buffers(
                    device,
                    &[("eval_input", &input_buffer), ("eval_output", &output)],
                );
                let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("gabornorm eval"),
                });
                {
                    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                        label: Some(kind.entry()),
                        timestamp_writes: None,
                    });
                    pass.set_pipeline(&pipeline);
                    pass.set_bind_group(0, self.material.bind_group(), &[]);
                    pass.set_bind_group(1, &group, &[]);
                    pass.dispatch_workgroups((n as u32).div_ceil(WORKGROUP_SIZE), 1, 1);
                }
                encoder.copy_buffer_to_buffer(&output, 0, &staging, 0, out_bytes);
                self.context.queue().submit([encoder.finish()]);
                staging
            })?;
            let bytes = self.context.map_staging(&staging, &what)?;
            let pairs: Vec<f32> = bytemuck::pod_collect_to_vec(&bytes);
            out.extend(pairs.chunks_exact(2).map(|c| NoiseSample {
                value: c[0],
                quadrature: c[1],
            }));
            start += n;
        }
        if out.len() != points * kind.output_pairs() {
            return Err(Error::Gpu(format!(
                "{} results for {points} points",
                out.len()
            )));
        }
        Ok(out)
    }
}
