//! The tangent window's passes (`shaders/tangent.wgsl`), the GPU twin of `contrast/tangent.rs`:
//! [`crate::contrast::vertex_contrast`]: `M` window samples per vertex in its tangent plane.
//!
//! 1. `refine_energies_main`: the single-pass contrast `sqrt(mean_k e_k)`, the same
//!    `window_energy` a vertex stage's `local_contrast` sums; with refinement passes to follow
//!    it also stores the `M` energies of every vertex.
//! 2. per refinement pass, `refine_max_main` (the largest contrast: the floor is `1e-3` of
//!    it) then `refine_pass_main`: `C(p) <- C(p) exp(d)`, with the log step `d` of the
//!    Chebyshev schedule (`contrast::schedule`) over `u = 0.5 ln mean_k e_k / C(q_k)^2`,
//!    `C(q_k)` the contrast interpolated where window sample `k` landed on the surface
//!    (computed once by the CPU, [`crate::contrast::landing_points`]).
//!
//! Vertices are dispatched in ranges that keep each dispatch under a work budget (`M` noise
//! evaluations per vertex) and the dispatch size limit.

use bytemuck::{Pod, Zeroable};

use super::{Dispatch, PingPong, compute_pipeline, storage_init, uniform};
use crate::contrast::Landing;
use crate::contrast::schedule::{PassWeights, pass_weights};
use crate::error::{Error, Result};
use crate::gpu::codes::{NO_LANDING, WORKGROUP_SIZE};
use crate::gpu::context::{ErrorScopes, GpuContext};
use crate::gpu::material::NoiseMaterial;
use crate::gpu::params::pack_surface;
use crate::gpu::reflect::ReflectedLayout;
use crate::gpu::shaders;
use crate::noise::SurfacePoint;

/// Window-sample evaluations per energies dispatch: keeps one dispatch well under a second
/// on a mid-range GPU (driver watchdogs) while amortizing the dispatch.
const WORK_PER_DISPATCH: usize = 1 << 21;

/// WGSL `RefineParams` (32 bytes): the vertex range of one dispatch and its pass's weights.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct RefineParams {
    first: u32,
    count: u32,
    store_energies: u32,
    momentum: f32,
    gain: f32,
    _pad: [u32; 3],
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

/// The dispatches of one tangent-window contrast.
pub(crate) struct TangentPasses {
    /// The first pass, one dispatch per vertex range.
    energies: Vec<Dispatch>,
    /// Per refinement pass: the dispatches of the maximum, then of the update.
    refinements: Vec<(Vec<Dispatch>, Vec<Dispatch>)>,
    /// The atomic maximum, cleared before each refinement pass.
    max: Option<wgpu::Buffer>,
    /// The per-vertex log steps of the schedule, cleared before the first pass.
    log_steps: Option<wgpu::Buffer>,
    copy_back: Option<PingPong>,
}

impl TangentPasses {
    /// No dispatches (the vertex stage estimates the contrast itself).
    pub(crate) fn empty() -> TangentPasses {
        TangentPasses {
            energies: Vec::new(),
            refinements: Vec::new(),
            max: None,
            log_steps: None,
            copy_back: None,
        }
    }

    /// The dispatches of `iterations` passes over the vertices' shading `points` with `m`
    /// window samples each, writing into `result`; `landing` (required for `iterations >
    /// 1`) holds `points.len() * m` entries.
    pub(crate) fn new(
        context: &GpuContext,
        material: &NoiseMaterial,
        points: &[SurfacePoint],
        m: u32,
        iterations: u32,
        landing: Option<&[Landing]>,
        result: &wgpu::Buffer,
    ) -> Result<TangentPasses> {
        let n = points.len();
        let m = m as usize;
        let refine = iterations > 1;
        let landing = match (refine, landing) {
            (false, _) => &[][..],
            (true, Some(l)) => l,
            (true, None) => {
                return Err(Error::param(
                    "refinement passes of the tangent window need the landing points",
                ));
            }
        };
        if refine && landing.len() != n * m {
            return Err(Error::param(format!(
                "{} landing points for {n} vertices x {m} samples",
                landing.len()
            )));
        }
        if let Some((i, v)) = landing.iter().enumerate().find_map(|(i, l)| {
            l.and_then(|(v, _)| v.iter().any(|&v| v as usize >= n).then_some((i, v)))
        }) {
            return Err(Error::param(format!(
                "landing point {i} names vertices {v:?}, but there are {n}"
            )));
        }
        let largest = context.max_storage_binding();
        let stored = if refine { n * m } else { 0 };
        for (what, bytes) in [
            ("window energies", stored as u64 * 4),
            ("landing points", stored as u64 * 24),
            ("shading points", n as u64 * 48),
        ] {
            if bytes > largest {
                return Err(Error::Gpu(format!(
                    "tangent window: {n} vertices x {m} samples need {bytes} bytes of {what}, \
                     over the device's {largest}-byte storage binding limit (use fewer samples, \
                     or the surface window)"
                )));
            }
        }
        let device = context.device();
        let max_groups = device.limits().max_compute_workgroups_per_dimension as usize;
        let packed_points: Vec<[f32; 4]> = points.iter().flat_map(pack_surface).collect();
        let packed_landing = pack_landing(landing);
        let interface = shaders::tangent_interface()?;
        ErrorScopes::new(device).run("setting up the tangent-window passes", || {
            let first_layout = interface.entry_layout(device, 1, "refine_energies_main");
            let max_layout = interface.entry_layout(device, 1, "refine_max_main");
            let pass_layout = interface.entry_layout(device, 1, "refine_pass_main");
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("gabornorm tangent.wgsl"),
                source: wgpu::ShaderSource::Wgsl(shaders::tangent_shader().into()),
            });
            let pipeline = |entry, group1: &ReflectedLayout| {
                compute_pipeline(device, &module, entry, &[material.layout(), &group1.layout])
            };
            let first_pipeline = pipeline("refine_energies_main", &first_layout);
            let max_pipeline = pipeline("refine_max_main", &max_layout);
            let pass_pipeline = pipeline("refine_pass_main", &pass_layout);

            let points_buffer = storage_init(
                device,
                "gabornorm tangent window points",
                bytemuck::cast_slice(&packed_points),
            );
            let energies = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gabornorm tangent window energies"),
                size: (stored.max(4) * 4) as u64,
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            });
            let landing_buffer = storage_init(
                device,
                "gabornorm landing points",
                bytemuck::cast_slice(&packed_landing),
            );
            let max = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gabornorm contrast max"),
                size: 4,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let log_steps = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gabornorm contrast log steps"),
                size: result.size(),
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let scratch = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gabornorm vertex contrast (scratch)"),
                size: result.size(),
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            // Vertex ranges: the energies pass is heavy (M noise evaluations per vertex).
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
            let dispatches = |batch: usize,
                              pipeline: &wgpu::ComputePipeline,
                              weights: PassWeights,
                              group1: &dyn Fn(&wgpu::Buffer) -> wgpu::BindGroup|
             -> Vec<Dispatch> {
                ranges(batch)
                    .into_iter()
                    .map(|(first, count)| {
                        let params = uniform(
                            device,
                            "gabornorm refine params",
                            &RefineParams {
                                first,
                                count,
                                store_energies: refine as u32,
                                momentum: weights.momentum,
                                gain: weights.gain,
                                _pad: [0; 3],
                            },
                        );
                        Dispatch {
                            pipeline: pipeline.clone(),
                            group1: group1(&params),
                            group2: None,
                            workgroups: (count.div_ceil(WORKGROUP_SIZE), 1),
                        }
                    })
                    .collect()
            };
            let first_weights = PassWeights {
                momentum: 0.0,
                gain: 0.0,
            };
            let energies_dispatches =
                dispatches(heavy, &first_pipeline, first_weights, &|params| {
                    first_layout.bind_buffers(
                        device,
                        &[
                            ("refine", params),
                            ("refine_points", &points_buffer),
                            ("refine_energies_out", &energies),
                            ("refine_first_out", result),
                        ],
                    )
                });
            let mut refinements = Vec::new();
            let (mut current, mut next) = (result, &scratch);
            // The accelerated weights; the shader takes plain passes where the material's
            // `ContrastParams::accelerated` says so (for the tangent window, always).
            for k in 0..iterations.saturating_sub(1) {
                let maximum = dispatches(light, &max_pipeline, first_weights, &|params| {
                    max_layout.bind_buffers(
                        device,
                        &[
                            ("refine", params),
                            ("refine_current", current),
                            ("refine_max_bits", &max),
                        ],
                    )
                });
                let update = dispatches(heavy, &pass_pipeline, pass_weights(k, true), &|params| {
                    pass_layout.bind_buffers(
                        device,
                        &[
                            ("refine", params),
                            ("refine_current", current),
                            ("refine_energies", &energies),
                            ("refine_landing", &landing_buffer),
                            ("refine_max_value", &max),
                            ("refine_next", next),
                            ("refine_steps", &log_steps),
                        ],
                    )
                });
                refinements.push((maximum, update));
                std::mem::swap(&mut current, &mut next);
            }
            TangentPasses {
                energies: energies_dispatches,
                refinements,
                max: refine.then_some(max),
                log_steps: refine.then_some(log_steps),
                copy_back: Some(PingPong {
                    scratch: scratch.clone(),
                    result: result.clone(),
                }),
            }
        })
    }

    /// Number of contrast passes (the first and the refinements).
    pub(crate) fn pass_count(&self) -> u32 {
        1 + self.refinements.len() as u32
    }

    /// The contrast passes `passes` (0: the first pass), ending with the contrast of the last
    /// of them in the result buffer. A range that does not start at 0 continues the passes
    /// recorded before it.
    pub(crate) fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        noise: &wgpu::BindGroup,
        passes: std::ops::Range<u32>,
    ) {
        let passes = passes.start..passes.end.min(self.pass_count());
        if passes.is_empty() || self.energies.is_empty() {
            return;
        }
        let run = |encoder: &mut wgpu::CommandEncoder, dispatches: &[Dispatch]| {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("gabornorm tangent window"),
                timestamp_writes: None,
            });
            for d in dispatches {
                d.encode(&mut pass, noise);
            }
        };
        if passes.start == 0 {
            if let Some(steps) = &self.log_steps {
                encoder.clear_buffer(steps, 0, None);
            }
            run(encoder, &self.energies);
        }
        for k in passes.start.max(1)..passes.end {
            let (maximum, update) = &self.refinements[k as usize - 1];
            if let Some(max) = &self.max {
                encoder.clear_buffer(max, 0, None);
            }
            run(encoder, maximum);
            run(encoder, update);
        }
        if let Some(ping_pong) = &self.copy_back {
            ping_pong.settle(encoder, passes.end - 1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::shaders::reflect::{layout, validate};
    use glam::Vec3;

    #[test]
    fn the_uniform_is_laid_out_as_the_wgsl_declares_it() {
        let (members, span) = layout(&validate(&shaders::tangent_shader()), "RefineParams");
        assert_eq!(span as usize, size_of::<RefineParams>());
        let names: Vec<&str> = members.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "first",
                "count",
                "store_energies",
                "momentum",
                "gain",
                "_pad0",
                "_pad1",
                "_pad2"
            ]
        );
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
