//! GPU frame times (`gabornorm::gpu::render`) against the CPU renderer, and how they grow
//! with the window samples M, the vertex count and the image size.
//!
//! Run: `cargo bench --bench gpu` (pin the adapter with `WGPU_BACKEND` / `WGPU_ADAPTER_NAME`;
//! without an adapter the benchmark prints why and measures nothing).
//!
//! A GPU frame is honest: the frame (pipeline, targets, bind groups) is built once, then each
//! iteration submits the draw (all tiles, MSAA resolve) and waits for the device to finish
//! (`device.poll(wait)`). Readback (copy to a staging buffer, map, unpad) is measured
//! separately (`*_with_readback`). The cached contrast is computed before the frames are
//! timed (its own cost is `contrast_pass/*`); the real-time frames include the vertex stage's
//! windowed variance every frame: with the default surface window one noise evaluation per
//! sample (a compute pass) and a gather per vertex; with the tangent window
//! (`*_tangent*`, `samples_m`) M noise evaluations per vertex.
//!
//! Frames use one sample per pixel unless named `msaa4` (4x MSAA, every sample shaded:
//! the equivalent of the CPU's supersampling 2, which is what `cpu_supersampling2` times).

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, SamplingMode, criterion_group, criterion_main};
use gabornorm::contrast::{ContrastConfig, Window, landing_points};
use gabornorm::gpu::{
    ContrastPass, ContrastSchedule, GpuContext, GpuMode, GpuRenderOptions, GpuRenderer,
    NoiseMaterial,
};
use gabornorm::mesh::Mesh;
use gabornorm::pipeline::{JobSettings, PreparedMesh, prepare};
use gabornorm::progress::NoProgress;
use gabornorm::shading::Normalization;
use gabornorm_cli::backend::shared_context;

fn context() -> Option<&'static GpuContext> {
    match shared_context() {
        Ok(c) => {
            eprintln!("GPU benchmarks on {}", c.describe());
            Some(c)
        }
        Err(e) => {
            eprintln!("no GPU benchmarks: {e}");
            None
        }
    }
}

/// The demo's boot scene at `side`^2, one sample per pixel.
fn boot_job(side: u32, samples: u32, iterations: u32) -> JobSettings {
    let mut job = gabornorm_cli::demo::demo_scenes(side, 1).remove(0).job;
    job.samples = samples;
    job.iterations = iterations;
    job
}

fn boot_mesh() -> Mesh {
    Mesh::load(
        &std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("meshes/boot.obj"),
    )
    .unwrap()
}

fn renderer(
    context: &GpuContext,
    prepared: &PreparedMesh,
    contrast: ContrastConfig,
    options: GpuRenderOptions,
) -> GpuRenderer {
    GpuRenderer::for_prepared(context, prepared, contrast, options).unwrap()
}

/// Computes `pass` once, as a cached pass does when the parameters change: record, submit
/// and wait for the device.
fn run_contrast_pass(context: &GpuContext, pass: &ContrastPass, material: &NoiseMaterial) {
    pass.invalidate();
    let mut encoder = context.device().create_command_encoder(&Default::default());
    pass.record(&mut encoder, material);
    context.queue().submit([encoder.finish()]);
    context
        .device()
        .poll(wgpu::PollType::wait_indefinitely())
        .unwrap();
}

/// Times `submit(false)` of a frame built once.
fn bench_frame(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    id: BenchmarkId,
    renderer: &GpuRenderer,
    job: &JobSettings,
    mode: GpuMode,
) {
    let frame = renderer.frame(job, mode).unwrap();
    frame.submit(false).unwrap();
    group.bench_function(id, |b| b.iter(|| frame.submit(false).unwrap()));
}

fn slow_group<'a>(
    c: &'a mut Criterion,
    name: &str,
) -> criterion::BenchmarkGroup<'a, criterion::measurement::WallTime> {
    let mut group = c.benchmark_group(name);
    group.sampling_mode(SamplingMode::Flat);
    group
}

fn frames_1024(c: &mut Criterion) {
    let Some(context) = context() else { return };
    let job = boot_job(1024, 64, 5);
    let prepared = prepare(boot_mesh(), &job).unwrap();
    eprintln!(
        "boot: {} vertices, {} triangles",
        prepared.shaded.mesh.positions.len(),
        prepared.shaded.mesh.triangles.len()
    );
    let r = renderer(
        context,
        &prepared,
        prepared.contrast,
        GpuRenderOptions::default(),
    );
    r.compute_cached_contrast().unwrap();
    // The paper's per-vertex tangent-plane window (M = 64 noise evaluations per vertex in
    // the vertex stage) for comparison with the default surface window.
    let tangent = renderer(
        context,
        &prepared,
        ContrastConfig {
            window: Window::Tangent,
            ..prepared.contrast
        },
        GpuRenderOptions::default(),
    );
    let mut group = slow_group(c, "frame_boot_1024");
    for (name, mode, r) in [
        ("gpu_raw", GpuMode::Raw, &r),
        ("gpu_real_time", GpuMode::RealTime, &r),
        ("gpu_real_time_compute", GpuMode::RealTimeCompute, &r),
        ("gpu_real_time_tangent_m64", GpuMode::RealTime, &tangent),
        ("gpu_cached", GpuMode::Cached, &r),
    ] {
        bench_frame(&mut group, BenchmarkId::from_parameter(name), r, &job, mode);
    }
    let frame = r.frame(&job, GpuMode::Cached).unwrap();
    group.bench_function("gpu_cached_with_readback", |b| {
        b.iter(|| {
            frame.submit(true).unwrap();
            black_box(frame.read_rgb().unwrap())
        })
    });
    group.bench_function("cpu", |b| {
        b.iter(|| black_box(prepared.render_rgb(&job, Normalization::Vertex)))
    });
    group.finish();
}

fn scaling(c: &mut Criterion) {
    let Some(context) = context() else { return };
    // Window samples M: the real-time frame (the vertex stage evaluates M samples per
    // vertex) and the cached contrast pass, at 256^2 where the vertex work dominates.
    let job = boot_job(256, 64, 1);
    let prepared = prepare(boot_mesh(), &job).unwrap();
    let mut group = slow_group(c, "samples_m");
    for m in [16u32, 64] {
        let contrast = ContrastConfig {
            samples: m,
            window: Window::Tangent,
            ..prepared.contrast
        };
        let r = renderer(context, &prepared, contrast, GpuRenderOptions::default());
        bench_frame(
            &mut group,
            BenchmarkId::new("gpu_real_time_256", m),
            &r,
            &job,
            GpuMode::RealTime,
        );
        let points: Vec<_> = (0..prepared.shaded.mesh.positions.len())
            .map(|i| prepared.shaded.vertex_point(i))
            .collect();
        let material = NoiseMaterial::new(context, &prepared.shaded.noise, &contrast).unwrap();
        let single = ContrastPass::tangent(
            context,
            &material,
            &points,
            &contrast,
            None,
            ContrastSchedule::Cached,
        )
        .unwrap();
        group.bench_function(BenchmarkId::new("contrast_pass", m), |b| {
            b.iter(|| run_contrast_pass(context, &single, &material))
        });
        if m == 64 {
            // Five passes: the first with its energies, four refinements (landing points
            // computed once on the CPU beforehand).
            let refined = ContrastConfig {
                iterations: 5,
                ..contrast
            };
            let landing = landing_points(&prepared.scene, &points, &refined, &NoProgress);
            let pass = ContrastPass::tangent(
                context,
                &material,
                &points,
                &refined,
                Some(&landing),
                ContrastSchedule::Cached,
            )
            .unwrap();
            group.bench_function(BenchmarkId::new("contrast_pass_refined_5", m), |b| {
                b.iter(|| run_contrast_pass(context, &pass, &material))
            });
            group.bench_function(BenchmarkId::new("cpu_landing_points", m), |b| {
                b.iter(|| {
                    black_box(landing_points(
                        &prepared.scene,
                        &points,
                        &refined,
                        &NoProgress,
                    ))
                })
            });
        }
    }
    group.finish();

    // Vertex count: the boot and the boot with every edge split (about 4x the vertices),
    // M = 16, 256^2.
    let job16 = boot_job(256, 16, 1);
    let mut fine_mesh = boot_mesh();
    fine_mesh
        .subdivide_to_max_edge(0.5 * fine_mesh.max_edge_length())
        .unwrap();
    let mut group = slow_group(c, "vertices");
    for (name, mesh) in [("boot", boot_mesh()), ("boot_subdivided", fine_mesh)] {
        let prepared = prepare(mesh, &job16).unwrap();
        let n = prepared.shaded.mesh.positions.len();
        eprintln!("{name}: {n} vertices");
        let r = renderer(
            context,
            &prepared,
            prepared.contrast,
            GpuRenderOptions::default(),
        );
        bench_frame(
            &mut group,
            BenchmarkId::new("gpu_real_time_256_surface", n),
            &r,
            &job16,
            GpuMode::RealTime,
        );
        let r = renderer(
            context,
            &prepared,
            ContrastConfig {
                window: Window::Tangent,
                ..prepared.contrast
            },
            GpuRenderOptions::default(),
        );
        r.compute_cached_contrast().unwrap();
        bench_frame(
            &mut group,
            BenchmarkId::new("gpu_real_time_256_m16", n),
            &r,
            &job16,
            GpuMode::RealTime,
        );
        bench_frame(
            &mut group,
            BenchmarkId::new("gpu_cached_256", n),
            &r,
            &job16,
            GpuMode::Cached,
        );
    }
    group.finish();

    // Image size: cached frames at 512^2 and 1024^2, one sample per pixel; 4x MSAA at
    // 512^2 with every sample shaded and with one shade per pixel; the CPU at supersampling
    // 2 for the same 512^2 image.
    let job = boot_job(1024, 64, 1);
    let prepared = prepare(boot_mesh(), &job).unwrap();
    let r = renderer(
        context,
        &prepared,
        prepared.contrast,
        GpuRenderOptions::default(),
    );
    r.set_cached_contrast(prepared.shaded.vertex_contrast.as_ref().unwrap())
        .unwrap();
    let per_pixel = renderer(
        context,
        &prepared,
        prepared.contrast,
        GpuRenderOptions {
            sample_shading: false,
            ..Default::default()
        },
    );
    per_pixel
        .set_cached_contrast(prepared.shaded.vertex_contrast.as_ref().unwrap())
        .unwrap();
    let mut group = slow_group(c, "image_size");
    for side in [512u32, 1024] {
        let mut job = job.clone();
        job.render.width = side;
        job.render.height = side;
        bench_frame(
            &mut group,
            BenchmarkId::new("gpu_cached", side),
            &r,
            &job,
            GpuMode::Cached,
        );
        if side == 512 {
            job.render.supersampling = 2;
            bench_frame(
                &mut group,
                BenchmarkId::new("gpu_cached_msaa4", side),
                &r,
                &job,
                GpuMode::Cached,
            );
            bench_frame(
                &mut group,
                BenchmarkId::new("gpu_cached_msaa4_pixel_shading", side),
                &per_pixel,
                &job,
                GpuMode::Cached,
            );
            group.bench_function(BenchmarkId::new("cpu_supersampling2", side), |b| {
                b.iter(|| black_box(prepared.render_rgb(&job, Normalization::Vertex)))
            });
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(1))
        .measurement_time(Duration::from_secs(5));
    targets = frames_1024, scaling
}
criterion_main!(benches);
