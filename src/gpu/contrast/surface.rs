//! The surface window's passes (`shaders/surface.wgsl`, `shaders/window.wgsl`), the GPU twin
//! of [`SurfaceWindow::contrast`]: the samples and neighbour lists uploaded once, then
//!
//! 1. `surface_energy_main`: the estimator's quantity at every sample (a 4-point stencil);
//! 2. `surface_gather_main`: `C(v) = sqrt(G_L * energies)` at every vertex (the same
//!    `surface_window_mean` a vertex stage calls);
//! 3. per refinement pass, `surface_ratio_main` (energy / `C(s)^2` at every sample, `C(s)`
//!    interpolated from its triangle) and a gather that takes the step of the Chebyshev
//!    schedule (`contrast::schedule`; its weights are each pass's uniform).
//!
//! A window with [`crate::contrast::surface::Nodes`] gathers at the nodes instead, and
//! `surface_interpolate_main` turns each gather into vertex contrasts.
//!
//! Every bind group is made once; the passes ping-pong between two buffers (the result and
//! a scratch buffer, or two node buffers) and end in the result buffer.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

use super::window::WindowGroup;
use super::{Dispatch, PingPong, compute_pipeline, storage_init, uniform, workgroups};
use crate::contrast::schedule::{PassWeights, pass_weights};
use crate::contrast::surface::SurfaceWindow;
use crate::error::{Change, Error, Remedy, Result, Setting};
use crate::gpu::context::{ErrorScopes, GpuContext};
use crate::gpu::material::NoiseMaterial;
use crate::gpu::params::pack_surface;
use crate::gpu::shaders;

/// WGSL `SurfaceParams` (32 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct SurfaceParams {
    count: u32,
    first_pass: u32,
    floor: f32,
    spacing: f32,
    momentum: f32,
    gain: f32,
    _pad: [u32; 2],
}

/// The uploaded window and the dispatches of every schedule.
pub(crate) struct SurfacePasses {
    energy: Dispatch,
    /// Per contrast pass: the first gather (and interpolation) after the energies, then per
    /// refinement pass the ratio and gather (and interpolation) dispatches.
    passes: Vec<Vec<Dispatch>>,
    /// The per-gather-point log steps of the schedule, cleared before the first pass.
    log_steps: wgpu::Buffer,
    /// Copies the scratch buffer into the result after an odd-numbered refinement (vertex
    /// gathers ping-pong between the two).
    copy_back: Option<PingPong>,
    window_group: WindowGroup,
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
        let g = window.gather_count() as u32;
        let s = window.samples.len() as u32;
        let interpolation_entries = window.nodes.as_ref().map_or(0, |nodes| nodes.node.len());
        for (what, bytes) in [
            ("neighbour lists", window.neighbours.len() as u64 * 4),
            ("sample points", s as u64 * 48),
            ("gather positions", u64::from(g) * 16),
            (
                "node interpolation entries",
                interpolation_entries as u64 * 4,
            ),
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
        let gather_positions: Vec<[f32; 4]> = (0..g as usize)
            .map(|k| positions[window.gather_vertex(k)].extend(0.0).into())
            .collect();
        let interface = shaders::surface_interface()?;
        ErrorScopes::new(device).run("uploading the surface window", || {
            let c = wgpu::ShaderStages::COMPUTE;
            let mut window_stages = c;
            if context.capabilities().vertex_storage {
                window_stages |= wgpu::ShaderStages::VERTEX;
            }
            let window_group = WindowGroup::new(device, interface, window, window_stages);
            let energy_layout = interface.entry_layout(device, 1, "surface_energy_main");
            let gather_layout = interface.entry_layout(device, 1, "surface_gather_main");
            let interpolate_layout = interface.entry_layout(device, 1, "surface_interpolate_main");
            let ratio_layout = interface.entry_layout(device, 1, "surface_ratio_main");
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("gabornorm surface.wgsl"),
                source: wgpu::ShaderSource::Wgsl(shaders::surface_shader().into()),
            });
            let noise_layout = material.layout();
            let energy_pipeline = compute_pipeline(
                device,
                &module,
                "surface_energy_main",
                &[noise_layout, &energy_layout.layout],
            );
            let gather_pipeline = compute_pipeline(
                device,
                &module,
                "surface_gather_main",
                &[noise_layout, &gather_layout.layout, window_group.layout()],
            );
            let ratio_pipeline = compute_pipeline(
                device,
                &module,
                "surface_ratio_main",
                &[noise_layout, &ratio_layout.layout],
            );
            let interpolate_pipeline = compute_pipeline(
                device,
                &module,
                "surface_interpolate_main",
                &[noise_layout, &interpolate_layout.layout],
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
                "gabornorm gather positions",
                bytemuck::cast_slice(&gather_positions),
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
            let contrast_buffer = |label, size| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size,
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                    mapped_at_creation: false,
                })
            };
            // The accelerated weights; the shader takes plain passes where the material's
            // `ContrastParams::accelerated` says so (`schedule::accelerates`).
            let params = |count, refinement: Option<u32>| {
                let weights = refinement.map_or(
                    PassWeights {
                        momentum: 0.0,
                        gain: 0.0,
                    },
                    |k| pass_weights(k, true),
                );
                uniform(
                    device,
                    "gabornorm surface params",
                    &SurfaceParams {
                        count,
                        first_pass: refinement.is_none() as u32,
                        floor,
                        spacing: window.spacing,
                        momentum: weights.momentum,
                        gain: weights.gain,
                        _pad: [0; 2],
                    },
                )
            };
            let (sample_params, first_gather, vertex_params) =
                (params(s, None), params(g, None), params(n, None));
            let log_steps = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gabornorm contrast log steps"),
                size: u64::from(g.max(4)) * 4,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let energies_window = window_group.over(device, &energies);
            let ratios_window = window_group.over(device, &ratios);
            let over_samples = workgroups(s, max_groups);
            let gather = |params: &wgpu::Buffer,
                          previous: &wgpu::Buffer,
                          out: &wgpu::Buffer,
                          window: &wgpu::BindGroup| Dispatch {
                pipeline: gather_pipeline.clone(),
                group1: gather_layout.bind_buffers(
                    device,
                    &[
                        ("surface", params),
                        ("surface_contrast", previous),
                        ("surface_positions", &positions),
                        ("surface_contrast_out", out),
                        ("surface_steps", &log_steps),
                    ],
                ),
                group2: Some(window.clone()),
                workgroups: workgroups(g, max_groups),
            };
            let ratio = |current: &wgpu::Buffer| Dispatch {
                pipeline: ratio_pipeline.clone(),
                group1: ratio_layout.bind_buffers(
                    device,
                    &[
                        ("surface", &sample_params),
                        ("surface_energies", &energies),
                        ("surface_contrast", current),
                        ("surface_sample_corners", &corners),
                        ("surface_sample_weights", &weights),
                        ("surface_ratios_out", &ratios),
                    ],
                ),
                group2: None,
                workgroups: over_samples,
            };
            let energy = Dispatch {
                pipeline: energy_pipeline,
                group1: energy_layout.bind_buffers(
                    device,
                    &[
                        ("surface", &sample_params),
                        ("surface_points", &sample_points),
                        ("surface_energies_out", &energies),
                    ],
                ),
                group2: None,
                workgroups: over_samples,
            };
            let mut passes = Vec::new();
            let mut copy_back = None;
            match &window.nodes {
                None => {
                    // Gathers at the vertices, ping-ponging between the result and a scratch
                    // buffer (`previous` is unused on the first pass; any buffer binds).
                    let scratch =
                        contrast_buffer("gabornorm vertex contrast (scratch)", result.size());
                    passes.push(vec![gather(
                        &first_gather,
                        &scratch,
                        result,
                        &energies_window,
                    )]);
                    let (mut current, mut next) = (result, &scratch);
                    for k in 0..iterations.saturating_sub(1) {
                        let params = params(g, Some(k));
                        passes.push(vec![
                            ratio(current),
                            gather(&params, current, next, &ratios_window),
                        ]);
                        std::mem::swap(&mut current, &mut next);
                    }
                    copy_back = Some(PingPong {
                        scratch: scratch.clone(),
                        result: result.clone(),
                    });
                }
                Some(nodes) => {
                    // Gathers at the nodes (ping-pong between two node buffers), each pass
                    // interpolated into the result, which the ratio pass reads.
                    let interpolation = [
                        storage_init(
                            device,
                            "gabornorm node offsets",
                            bytemuck::cast_slice(&nodes.offsets),
                        ),
                        storage_init(
                            device,
                            "gabornorm node entries",
                            bytemuck::cast_slice(&nodes.node),
                        ),
                        storage_init(
                            device,
                            "gabornorm node weights",
                            bytemuck::cast_slice(&nodes.weight),
                        ),
                    ];
                    let node_size = u64::from(g.max(1)) * 4;
                    let (a, b) = (
                        contrast_buffer("gabornorm node contrast", node_size),
                        contrast_buffer("gabornorm node contrast (scratch)", node_size),
                    );
                    let interpolate = |from: &wgpu::Buffer| Dispatch {
                        pipeline: interpolate_pipeline.clone(),
                        group1: interpolate_layout.bind_buffers(
                            device,
                            &[
                                ("surface", &vertex_params),
                                ("surface_contrast", from),
                                ("surface_interpolation_offsets", &interpolation[0]),
                                ("surface_interpolation_nodes", &interpolation[1]),
                                ("surface_interpolation_weights", &interpolation[2]),
                                ("surface_contrast_out", result),
                            ],
                        ),
                        group2: None,
                        workgroups: workgroups(n, max_groups),
                    };
                    passes.push(vec![
                        gather(&first_gather, &b, &a, &energies_window),
                        interpolate(&a),
                    ]);
                    let (mut current, mut next) = (&a, &b);
                    for k in 0..iterations.saturating_sub(1) {
                        let params = params(g, Some(k));
                        passes.push(vec![
                            ratio(result),
                            gather(&params, current, next, &ratios_window),
                            interpolate(next),
                        ]);
                        std::mem::swap(&mut current, &mut next);
                    }
                }
            }
            SurfacePasses {
                energy,
                passes,
                log_steps,
                copy_back,
                window_group,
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

    /// Number of contrast passes (the first and the refinements).
    pub(crate) fn pass_count(&self) -> u32 {
        self.passes.len() as u32
    }

    /// The contrast passes `passes` (0: the energies and the first pass), ending with the
    /// contrast of the last of them in the result buffer. A range that does not start at 0
    /// continues the passes recorded before it.
    pub(crate) fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        noise: &wgpu::BindGroup,
        passes: std::ops::Range<u32>,
    ) {
        let passes = passes.start..passes.end.min(self.pass_count());
        if passes.is_empty() {
            return;
        }
        if passes.start == 0 {
            encoder.clear_buffer(&self.log_steps, 0, None);
        }
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("gabornorm surface window"),
                timestamp_writes: None,
            });
            if passes.start == 0 {
                self.energy.encode(&mut pass, noise);
            }
            for k in passes.clone() {
                for dispatch in &self.passes[k as usize] {
                    dispatch.encode(&mut pass, noise);
                }
            }
        }
        if let Some(ping_pong) = &self.copy_back {
            ping_pong.settle(encoder, passes.end - 1);
        }
    }

    /// The window bind group over the sample energies and its layout.
    pub(crate) fn energies_window(&self) -> (&wgpu::BindGroupLayout, &wgpu::BindGroup) {
        (self.window_group.layout(), &self.energies_window)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::shaders::reflect::{layout, validate};

    #[test]
    fn the_uniform_is_laid_out_as_the_wgsl_declares_it() {
        let (_, span) = layout(&validate(&shaders::surface_shader()), "SurfaceParams");
        assert_eq!(span as usize, size_of::<SurfaceParams>());
    }
}
