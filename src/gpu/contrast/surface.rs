//! The surface window's passes (`shaders/surface.wgsl`, `shaders/window.wgsl`), the GPU twin
//! of [`SurfaceWindow::contrast`]: the samples and neighbour lists uploaded once, then
//!
//! 1. `surface_energy_main`: the estimator's quantity at every sample (a 4-point stencil);
//! 2. `surface_gather_main`: `C(v) = sqrt(G_L * energies)` at every vertex (the same
//!    `surface_window_mean` a vertex stage calls);
//! 3. per refinement pass, `surface_ratio_main` (energy / `C(s)^2` at every sample, `C(s)`
//!    interpolated from its triangle) and a damped gather.
//!
//! Every bind group is made once; the passes ping-pong between the result buffer and a
//! scratch buffer and end in the result buffer.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

use super::{
    Dispatch, READ, UNIFORM, WRITE, bind, buffer_entry, compute_pipeline, storage_init, uniform,
    workgroups,
};
use crate::contrast::surface::SurfaceWindow;
use crate::error::{Change, Error, Remedy, Result, Setting};
use crate::gpu::context::{ErrorScopes, GpuContext};
use crate::gpu::material::NoiseMaterial;
use crate::gpu::params::pack_surface;
use crate::gpu::shaders;

/// WGSL `SurfaceParams` (16 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct SurfaceParams {
    count: u32,
    first_pass: u32,
    floor: f32,
    spacing: f32,
}

/// Size of the WGSL `SurfaceParams` (checked by reflection).
#[cfg(test)]
pub(crate) const SURFACE_PARAMS_SIZE: usize = size_of::<SurfaceParams>();

/// The uploaded window and the dispatches of every schedule.
pub(crate) struct SurfacePasses {
    energy: Dispatch,
    /// The first gather (energies into the result buffer).
    gather: Dispatch,
    /// Per refinement pass: the ratio and gather dispatches.
    refinements: Vec<[Dispatch; 2]>,
    /// Copies the scratch buffer into the result after an odd number of refinements.
    copy_back: Option<(wgpu::Buffer, wgpu::Buffer, u64)>,
    window_layout: wgpu::BindGroupLayout,
    energies_window: wgpu::BindGroup,
}

impl SurfacePasses {
    /// Uploads `window` (built for the mesh whose vertex positions are `positions`) and
    /// makes the dispatches of `iterations` passes writing into `result`; `floor` is the
    /// refinement's contrast floor (`surface::FLOOR x sigma`). Checks every buffer against
    /// the device's storage binding limit first.
    pub(crate) fn new(
        context: &GpuContext,
        material: &NoiseMaterial,
        window: &SurfaceWindow,
        positions: &[Vec3],
        floor: f32,
        iterations: u32,
        result: &wgpu::Buffer,
    ) -> Result<SurfacePasses> {
        if window.vertex_count() != positions.len() {
            return Err(Error::param(format!(
                "surface window built for {} vertices, used with {}",
                window.vertex_count(),
                positions.len()
            )));
        }
        let largest = context.max_storage_binding();
        let n = positions.len() as u32;
        let s = window.samples.len() as u32;
        for (what, bytes) in [
            ("neighbour lists", window.neighbours.len() as u64 * 4),
            ("sample points", s as u64 * 48),
            ("vertex positions", n as u64 * 16),
        ] {
            if bytes > largest {
                let relative = f64::from(window.spacing / window.stationarity);
                return Err(Error::too_large(
                    format!(
                        "surface window: {bytes} bytes of {what}, over the device's \
                         {largest}-byte storage binding limit"
                    ),
                    vec![
                        Remedy::new(
                            Setting::WindowSpacing,
                            Change::Raise {
                                from: relative,
                                to: relative * (bytes as f64 / largest as f64).sqrt() * 1.1,
                                unit: " L",
                            },
                        ),
                        Remedy::new(Setting::Window, Change::Set("tangent")),
                    ],
                ));
            }
        }
        let device = context.device();
        let max_groups = device.limits().max_compute_workgroups_per_dimension;
        let sample_points: Vec<[f32; 4]> = window.points.iter().flat_map(pack_surface).collect();
        let sample_weights: Vec<[f32; 4]> = window
            .barycentric
            .iter()
            .map(|w| w.extend(0.0).into())
            .collect();
        let vertex_positions: Vec<[f32; 4]> =
            positions.iter().map(|p| p.extend(0.0).into()).collect();
        let samples: Vec<[f32; 4]> = window.samples.iter().map(|s| (*s).into()).collect();
        ErrorScopes::new(device).run("uploading the surface window", || {
            let layout = |label, entries: &[wgpu::BindGroupLayoutEntry]| {
                device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some(label),
                    entries,
                })
            };
            let c = wgpu::ShaderStages::COMPUTE;
            let mut window_stages = c;
            if context.capabilities().vertex_storage {
                window_stages |= wgpu::ShaderStages::VERTEX;
            }
            let window_layout = layout(
                "gabornorm surface window",
                &[
                    buffer_entry(0, READ, window_stages),
                    buffer_entry(1, READ, window_stages),
                    buffer_entry(2, READ, window_stages),
                    buffer_entry(3, READ, window_stages),
                ],
            );
            let energy_layout = layout(
                "gabornorm surface energy",
                &[
                    buffer_entry(0, UNIFORM, c),
                    buffer_entry(1, READ, c),
                    buffer_entry(2, WRITE, c),
                ],
            );
            let gather_layout = layout(
                "gabornorm surface gather",
                &[
                    buffer_entry(0, UNIFORM, c),
                    buffer_entry(4, READ, c),
                    buffer_entry(7, READ, c),
                    buffer_entry(8, WRITE, c),
                ],
            );
            let ratio_layout = layout(
                "gabornorm surface ratio",
                &[
                    buffer_entry(0, UNIFORM, c),
                    buffer_entry(3, READ, c),
                    buffer_entry(4, READ, c),
                    buffer_entry(5, READ, c),
                    buffer_entry(9, READ, c),
                    buffer_entry(6, WRITE, c),
                ],
            );
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("gabornorm surface.wgsl"),
                source: wgpu::ShaderSource::Wgsl(shaders::surface_shader().into()),
            });
            let noise_layout = material.layout();
            let energy_pipeline = compute_pipeline(
                device,
                &module,
                "surface_energy_main",
                &[noise_layout, &energy_layout],
            );
            let gather_pipeline = compute_pipeline(
                device,
                &module,
                "surface_gather_main",
                &[noise_layout, &gather_layout, &window_layout],
            );
            let ratio_pipeline = compute_pipeline(
                device,
                &module,
                "surface_ratio_main",
                &[noise_layout, &ratio_layout],
            );

            let samples = storage_init(
                device,
                "gabornorm window samples",
                bytemuck::cast_slice(&samples),
            );
            let offsets = storage_init(
                device,
                "gabornorm window offsets",
                bytemuck::cast_slice(&window.offsets),
            );
            let neighbours = storage_init(
                device,
                "gabornorm window neighbours",
                bytemuck::cast_slice(&window.neighbours),
            );
            let sample_points = storage_init(
                device,
                "gabornorm window sample points",
                bytemuck::cast_slice(&sample_points),
            );
            let corners = storage_init(
                device,
                "gabornorm window sample corners",
                bytemuck::cast_slice(&window.corners),
            );
            let weights = storage_init(
                device,
                "gabornorm window sample weights",
                bytemuck::cast_slice(&sample_weights),
            );
            let positions = storage_init(
                device,
                "gabornorm vertex positions",
                bytemuck::cast_slice(&vertex_positions),
            );
            let per_sample = |label| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: (s.max(4) * 4) as u64,
                    usage: wgpu::BufferUsages::STORAGE,
                    mapped_at_creation: false,
                })
            };
            let energies = per_sample("gabornorm window energies");
            let ratios = per_sample("gabornorm window ratios");
            let scratch = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gabornorm vertex contrast (scratch)"),
                size: result.size(),
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            let params = |count, first_pass: bool| {
                uniform(
                    device,
                    "gabornorm surface params",
                    &SurfaceParams {
                        count,
                        first_pass: first_pass as u32,
                        floor,
                        spacing: window.spacing,
                    },
                )
            };
            let (sample_params, first_gather, refine_gather) =
                (params(s, true), params(n, true), params(n, false));
            let window_over = |values: &wgpu::Buffer| {
                bind(
                    device,
                    &window_layout,
                    &[(0, &samples), (1, &offsets), (2, &neighbours), (3, values)],
                )
            };
            let energies_window = window_over(&energies);
            let ratios_window = window_over(&ratios);
            let over_samples = workgroups(s, max_groups);
            let over_vertices = workgroups(n, max_groups);
            let gather = |params: &wgpu::Buffer,
                          previous: &wgpu::Buffer,
                          out: &wgpu::Buffer,
                          window: &wgpu::BindGroup| Dispatch {
                pipeline: gather_pipeline.clone(),
                group1: bind(
                    device,
                    &gather_layout,
                    &[(0, params), (4, previous), (7, &positions), (8, out)],
                ),
                group2: Some(window.clone()),
                workgroups: over_vertices,
            };
            let energy = Dispatch {
                pipeline: energy_pipeline,
                group1: bind(
                    device,
                    &energy_layout,
                    &[(0, &sample_params), (1, &sample_points), (2, &energies)],
                ),
                group2: None,
                workgroups: over_samples,
            };
            // `previous` is unused on the first pass; any vertex-sized buffer binds.
            let first = gather(&first_gather, &scratch, result, &energies_window);
            let mut refinements = Vec::new();
            let (mut current, mut next) = (result, &scratch);
            for _ in 1..iterations {
                let ratio = Dispatch {
                    pipeline: ratio_pipeline.clone(),
                    group1: bind(
                        device,
                        &ratio_layout,
                        &[
                            (0, &sample_params),
                            (3, &energies),
                            (4, current),
                            (5, &corners),
                            (9, &weights),
                            (6, &ratios),
                        ],
                    ),
                    group2: None,
                    workgroups: over_samples,
                };
                refinements.push([ratio, gather(&refine_gather, current, next, &ratios_window)]);
                std::mem::swap(&mut current, &mut next);
            }
            let copy_back = iterations
                .is_multiple_of(2)
                .then(|| (scratch.clone(), result.clone(), result.size()));
            SurfacePasses {
                energy,
                gather: first,
                refinements,
                copy_back,
                window_layout,
                energies_window,
            }
        })
    }

    /// The sample energies only (the vertex-stage schedule).
    pub(crate) fn encode_energies(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        noise: &wgpu::BindGroup,
    ) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("gabornorm surface energies"),
            timestamp_writes: None,
        });
        self.energy.encode(&mut pass, noise);
    }

    /// Every pass, ending with the contrast in the result buffer.
    pub(crate) fn encode(&self, encoder: &mut wgpu::CommandEncoder, noise: &wgpu::BindGroup) {
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("gabornorm surface window"),
                timestamp_writes: None,
            });
            self.energy.encode(&mut pass, noise);
            self.gather.encode(&mut pass, noise);
            for [ratio, gather] in &self.refinements {
                ratio.encode(&mut pass, noise);
                gather.encode(&mut pass, noise);
            }
        }
        if let Some((scratch, result, size)) = &self.copy_back {
            encoder.copy_buffer_to_buffer(scratch, 0, result, 0, *size);
        }
    }

    /// The window bind group over the sample energies and its layout.
    pub(crate) fn energies_window(&self) -> (&wgpu::BindGroupLayout, &wgpu::BindGroup) {
        (&self.window_layout, &self.energies_window)
    }
}
