//! The cached per-vertex contrast with refinement passes on the GPU: the twin of
//! [`crate::contrast::vertex_contrast`] for `iterations > 1` (`shaders/refine.wgsl`).
//!
//! The first pass stores the `M` window energies of every vertex (`window_energy`, the
//! per-sample term of the same `windowed_variance` the real-time vertex stage calls). Where
//! each window sample lands on the surface (three vertex indices and barycentric weights) is
//! found once on the CPU with a [`SurfaceProjector`] (the scene's ray caster), exactly as
//! the CPU reference does, and uploaded. Each further pass takes the largest contrast (the
//! floor is `1e-3` of it) and applies `C(p) <- C(p) sqrt(mean_k e_k / C(q_k)^2)`.

use glam::Vec3;
use rayon::prelude::*;
use wgpu::util::DeviceExt;

use super::compute::{GpuNoise, compute_pipeline};
use super::context::{ErrorScopes, GpuContext};
use super::params::pack_surface;
use super::shaders;
use crate::contrast::{ContrastConfig, SurfaceProjector, window_pattern, window_samples};
use crate::error::{Error, Result};
use crate::noise::SurfacePoint;

/// `shaders/refine.wgsl`.
pub const REFINE_WGSL: &str = include_str!("../../shaders/refine.wgsl");
/// `REFINE_WORKGROUP_SIZE` of `refine.wgsl`.
const WORKGROUP_SIZE: u32 = 64;
/// Window-sample evaluations per energies dispatch (as the compute passes of `GpuNoise`).
const WORK_PER_DISPATCH: usize = 1 << 21;
/// `REFINE_NO_LANDING` of `refine.wgsl`.
const NO_LANDING: u32 = u32::MAX;

/// Where a window sample landed: the vertices and barycentric weights of the surface point,
/// `None` where the projector found no surface within `2 L`.
pub type Landing = Option<([u32; 3], Vec3)>;

/// The landing point of every window sample of every vertex (`points.len() * M` entries,
/// vertex-major), computed exactly as [`crate::contrast::vertex_contrast`] does.
pub fn landing_points(
    projector: &dyn SurfaceProjector,
    points: &[SurfacePoint],
    config: &ContrastConfig,
) -> Vec<Landing> {
    let pattern = window_pattern(config.samples);
    points
        .par_iter()
        .flat_map_iter(|p| {
            window_samples(p, &pattern, config.stationarity)
                .map(|q| projector.project(q, p.normal, 2.0 * config.stationarity))
                .collect::<Vec<_>>()
        })
        .collect()
}

/// Six words per landing: three indices then the three weights' bits; [`NO_LANDING`] in the
/// first word where the sample did not land.
fn pack_landing(landing: &[Landing]) -> Vec<u32> {
    landing
        .iter()
        .flat_map(|l| match l {
            Some((v, b)) => [
                v[0],
                v[1],
                v[2],
                b.x.to_bits(),
                b.y.to_bits(),
                b.z.to_bits(),
            ],
            None => [NO_LANDING, 0, 0, 0, 0, 0],
        })
        .collect()
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct RefineParams {
    first: u32,
    count: u32,
    _pad: [u32; 2],
}

fn buffer_entry(binding: u32, ty: wgpu::BufferBindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

const UNIFORM: wgpu::BufferBindingType = wgpu::BufferBindingType::Uniform;
const READ: wgpu::BufferBindingType = wgpu::BufferBindingType::Storage { read_only: true };
const WRITE: wgpu::BufferBindingType = wgpu::BufferBindingType::Storage { read_only: false };

/// The contrast at every vertex `points` with `config.iterations` passes, left in a new GPU
/// buffer of one `f32` per point (usage `STORAGE | VERTEX | COPY_SRC | COPY_DST`), like
/// [`GpuNoise::vertex_contrast_buffer`] (which this calls for a single pass). Window samples
/// land on the surface through `projector` (the CPU's ray caster).
pub fn refined_contrast_buffer(
    context: &GpuContext,
    noise: &GpuNoise,
    points: &[SurfacePoint],
    config: &ContrastConfig,
    projector: &dyn SurfaceProjector,
) -> Result<wgpu::Buffer> {
    config.validate()?;
    if config.iterations == 1 || points.is_empty() {
        return noise.vertex_contrast_buffer(points, config);
    }
    let landing = landing_points(projector, points, config);
    refined_contrast_buffer_with(context, noise, points, config, &landing)
}

/// [`refined_contrast_buffer`] with the landing points given (from [`landing_points`]).
pub fn refined_contrast_buffer_with(
    context: &GpuContext,
    noise: &GpuNoise,
    points: &[SurfacePoint],
    config: &ContrastConfig,
    landing: &[Landing],
) -> Result<wgpu::Buffer> {
    config.validate()?;
    let n = points.len();
    let m = config.samples as usize;
    if landing.len() != n * m {
        return Err(Error::param(format!(
            "{} landing points for {n} vertices x {m} samples",
            landing.len()
        )));
    }
    if config.iterations == 1 || n == 0 {
        return noise.vertex_contrast_buffer(points, config);
    }
    if let Some((i, v)) = landing.iter().enumerate().find_map(|(i, l)| {
        l.and_then(|(v, _)| v.iter().any(|&v| v as usize >= n).then_some((i, v)))
    }) {
        return Err(Error::param(format!(
            "landing point {i} names vertices {v:?}, but there are {n}"
        )));
    }
    let device = context.device();
    let queue = context.queue();
    let limits = device.limits();
    let largest = limits
        .max_storage_buffer_binding_size
        .min(limits.max_buffer_size);
    for (what, bytes) in [
        ("window energies", (n * m * 4) as u64),
        ("landing points", (n * m * 24) as u64),
        ("shading points", (n * 48) as u64),
    ] {
        if bytes > largest {
            return Err(Error::Gpu(format!(
                "refined contrast: {n} vertices x {m} samples need {bytes} bytes of {what}, over \
                 the device's {largest}-byte storage binding limit (use fewer samples, or the CPU)"
            )));
        }
    }
    let scope = ErrorScopes::new(device);
    let group = noise.create_bind_group(config, noise.params().tone)?;

    let source = shaders::library(0) + &shaders::compose(&[("refine.wgsl", REFINE_WGSL)]);
    let layout = |entries: &[wgpu::BindGroupLayoutEntry]| {
        device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("gabornorm refine bind group"),
            entries,
        })
    };
    let (layouts, pipelines) = scope.run("building the refinement pipelines", || {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("gabornorm refine.wgsl"),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let layouts = [
            layout(&[
                buffer_entry(0, UNIFORM),
                buffer_entry(1, READ),
                buffer_entry(2, WRITE),
                buffer_entry(3, WRITE),
            ]),
            layout(&[
                buffer_entry(0, UNIFORM),
                buffer_entry(4, READ),
                buffer_entry(5, WRITE),
            ]),
            layout(&[
                buffer_entry(0, UNIFORM),
                buffer_entry(4, READ),
                buffer_entry(6, READ),
                buffer_entry(7, READ),
                buffer_entry(8, READ),
                buffer_entry(9, WRITE),
            ]),
        ];
        let entries = [
            "refine_energies_main",
            "refine_max_main",
            "refine_pass_main",
        ];
        let pipelines: Vec<wgpu::ComputePipeline> = layouts
            .iter()
            .zip(entries)
            .map(|(l, entry)| {
                compute_pipeline(
                    device,
                    &module,
                    entry,
                    &[noise.noise_bind_group_layout(), l],
                )
            })
            .collect();
        (layouts, pipelines)
    })?;

    let contrast_usage = wgpu::BufferUsages::STORAGE
        | wgpu::BufferUsages::VERTEX
        | wgpu::BufferUsages::COPY_SRC
        | wgpu::BufferUsages::COPY_DST;
    let packed_points: Vec<[f32; 4]> = points.iter().flat_map(pack_surface).collect();
    let packed_landing = pack_landing(landing);
    let (points_buffer, energies, mut current, mut next, landing_buffer, max_buffer) =
        scope.run("allocating the refinement buffers", || {
            let storage = |label, size: usize, usage| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: size as u64,
                    usage,
                    mapped_at_creation: false,
                })
            };
            (
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("gabornorm refine points"),
                    contents: bytemuck::cast_slice(&packed_points),
                    usage: wgpu::BufferUsages::STORAGE,
                }),
                storage(
                    "gabornorm window energies",
                    n * m * 4,
                    wgpu::BufferUsages::STORAGE,
                ),
                storage("gabornorm vertex contrast", n * 4, contrast_usage),
                storage("gabornorm vertex contrast", n * 4, contrast_usage),
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("gabornorm landing points"),
                    contents: bytemuck::cast_slice(&packed_landing),
                    usage: wgpu::BufferUsages::STORAGE,
                }),
                storage(
                    "gabornorm contrast max",
                    4,
                    wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                ),
            )
        })?;

    // Vertex ranges: the energies pass is heavy (M noise evaluations per vertex), keep each
    // dispatch within the work budget and the dispatch size limit.
    let max_groups = limits.max_compute_workgroups_per_dimension as usize;
    let heavy = (WORK_PER_DISPATCH / m.max(1)).clamp(
        WORKGROUP_SIZE as usize,
        max_groups * WORKGROUP_SIZE as usize,
    );
    let light = max_groups * WORKGROUP_SIZE as usize;
    let ranges = |batch: usize| -> Vec<(u32, u32)> {
        (0..n)
            .step_by(batch)
            .map(|s| (s as u32, batch.min(n - s) as u32))
            .collect()
    };
    let params_buffer = |(first, count): (u32, u32)| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("gabornorm refine params"),
            contents: bytemuck::bytes_of(&RefineParams {
                first,
                count,
                _pad: [0; 2],
            }),
            usage: wgpu::BufferUsages::UNIFORM,
        })
    };
    let bind = |layout: &wgpu::BindGroupLayout, entries: &[(u32, &wgpu::Buffer)]| {
        let entries: Vec<wgpu::BindGroupEntry> = entries
            .iter()
            .map(|(binding, buffer)| wgpu::BindGroupEntry {
                binding: *binding,
                resource: buffer.as_entire_binding(),
            })
            .collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("gabornorm refine bind group"),
            layout,
            entries: &entries,
        })
    };
    let wait = |what: &str| {
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| Error::Gpu(format!("{what}: {e}")))
    };
    let dispatch = |encoder: &mut wgpu::CommandEncoder,
                    pipeline: &wgpu::ComputePipeline,
                    group1: &wgpu::BindGroup,
                    count: u32| {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("gabornorm refine"),
            timestamp_writes: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &group.bind_group, &[]);
        pass.set_bind_group(1, group1, &[]);
        pass.dispatch_workgroups(count.div_ceil(WORKGROUP_SIZE), 1, 1);
    };

    // Pass 1: energies and the single-pass contrast, one submission per range.
    for range in ranges(heavy) {
        let what = format!("contrast pass 1 on vertices {}..", range.0);
        scope.run(&what, || {
            let params = params_buffer(range);
            let group1 = bind(
                &layouts[0],
                &[
                    (0, &params),
                    (1, &points_buffer),
                    (2, &energies),
                    (3, &current),
                ],
            );
            let mut encoder = device.create_command_encoder(&Default::default());
            dispatch(&mut encoder, &pipelines[0], &group1, range.1);
            queue.submit([encoder.finish()]);
        })?;
        wait(&what)?;
    }
    // Passes 2..: the maximum, then the refinement, one submission per pass.
    for pass in 2..=config.iterations {
        let what = format!("contrast pass {pass}");
        scope.run(&what, || {
            let mut encoder = device.create_command_encoder(&Default::default());
            encoder.clear_buffer(&max_buffer, 0, None);
            for range in ranges(light) {
                let params = params_buffer(range);
                let group1 = bind(
                    &layouts[1],
                    &[(0, &params), (4, &current), (5, &max_buffer)],
                );
                dispatch(&mut encoder, &pipelines[1], &group1, range.1);
            }
            for range in ranges(heavy) {
                let params = params_buffer(range);
                let group1 = bind(
                    &layouts[2],
                    &[
                        (0, &params),
                        (4, &current),
                        (6, &energies),
                        (7, &landing_buffer),
                        (8, &max_buffer),
                        (9, &next),
                    ],
                );
                dispatch(&mut encoder, &pipelines[2], &group1, range.1);
            }
            queue.submit([encoder.finish()]);
        })?;
        wait(&what)?;
        std::mem::swap(&mut current, &mut next);
    }
    Ok(current)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refine_shader_validates() {
        let source = shaders::library(0) + &shaders::compose(&[("refine.wgsl", REFINE_WGSL)]);
        let module = wgpu::naga::front::wgsl::parse_str(&source)
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string(&source)));
        wgpu::naga::valid::Validator::new(
            wgpu::naga::valid::ValidationFlags::all(),
            wgpu::naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(&source)));
    }

    #[test]
    fn landing_packs_six_words() {
        let packed = pack_landing(&[Some(([1, 2, 3], Vec3::new(0.25, 0.5, 0.25))), None]);
        assert_eq!(packed.len(), 12);
        assert_eq!(&packed[..3], &[1, 2, 3]);
        assert_eq!(f32::from_bits(packed[4]), 0.5);
        assert_eq!(packed[6], NO_LANDING);
    }
}
