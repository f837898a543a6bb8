//! The GPU render pipelines (`gabornorm::gpu::render`) against the CPU reference renderer,
//! the real-time path against the cached one, the refined cached contrast against
//! `contrast::vertex_contrast`, stationarity of the GPU render, reference images, tiling and
//! readback, and errors caught before any GPU work.
//!
//! GPU tests fail when no adapter is found, unless `GABORNORM_SKIP_GPU_TESTS=1` (see
//! `tests/common/mod.rs`). The numbers quoted below were measured on lavapipe (llvmpipe,
//! Mesa 22.3, LLVM 15, 256-bit) with `WGPU_BACKEND=vulkan`.
//!
//! # Tolerances
//! - **Refined contrast, GPU vs CPU.** Both sides land the window samples with the same CPU
//!   code, so they differ only in the window energies: WGSL `cos`/`sin`/`exp` accuracy and
//!   operation order (a few 1e-6 relative here; see `tests/gpu_noise.rs` for the bound),
//!   plus, rarely, a truncation test `s < 1` decided differently (one sample's energy off by
//!   ~0.05 |w| of a kernel, < 1e-3 of a 64-sample mean). A refinement pass is a smooth map
//!   (`C' = C sqrt(mean e / C(q)^2)`: relative input errors at most double per pass), so
//!   after 4 passes a 1e-6 input error stays < 1e-4. Required: 99.9 % of the vertices within
//!   1e-4 relative, all within 1e-2 (measured: median ~1e-6, max ~1e-5).
//! - **GPU vs CPU image.** One sample per pixel (pixel centres on both sides, same points):
//!   the noise differs by the WGSL accuracy above (~1e-3 of sigma, i.e. ~0.05/255 in the LUT
//!   coordinate) except where a value sits on the boot LUT's hard step, and silhouette
//!   pixels differ where rasterization coverage (edge at the pixel centre) and the
//!   watertight ray test disagree. FLIP mean <= 0.005 (measured 0.0020, 0.006 % of the
//!   pixels off by more than 2/255). With supersampling 2 the CPU averages a 2 x 2 grid of
//!   rays at sub-cell centres and the GPU 4x MSAA with every sample shaded at the standard
//!   rotated-grid positions: the noise (wavelength ~6 px at 256^2) is averaged over other
//!   points, so interior pixels differ by a few 1/255. FLIP mean <= 0.013 (measured 0.0083 to
//!   0.0088). That this is the sample pattern and nothing else is checked directly: the GPU at
//!   512^2 with one sample per pixel (the CPU's sub-cell centres exactly), averaged 2 x 2 in
//!   linear light, matches the CPU's supersampled image within the one-sample bound
//!   (measured 0.0019). Both bounds reject a lost normalization: the raw GPU render is FLIP
//!   ~0.021 from the normalized CPU one, and must be more than 1.3 x the bound away.
//! - **Real-time vs cached.** The same WGSL `windowed_variance` on the same vertices; the
//!   vertex stage projects the tangent itself where the cached pass gets the CPU's, an
//!   ULP-level difference. FLIP mean <= 1e-3 and at most 0.1 % of the pixels off by more than
//!   2/255 (measured: identical).
//! - **Tiles.** The tile's projection is the image's pre-multiplied by a scale and offset, so
//!   vertices move by a rounding error: FLIP mean <= 1e-3, <= 0.5 % of the pixels off by more
//!   than 2/255 (measured: none; max difference 1/255).
//! - **Reference images** (demo scenes at 192^2, supersampling 2, the command line's
//!   `render_jobs` path): FLIP mean <= 0.005. On lavapipe a rerun is bit-identical; another
//!   adapter changes cos/sin accuracy (values on the LUT step) and silhouette coverage, the
//!   one-sample GPU-vs-CPU difference (0.002); MSAA sample positions are the standard ones.
//!   Raw and normalized renders of each scene are more than twice the tolerance apart
//!   (measured: boot 0.018, hat 0.012), so a lost normalization, a wrong LUT, framing or
//!   lighting fails.

mod common;

use std::sync::OnceLock;
use std::time::Instant;

use common::snapshot::check_snapshot;
use common::{gpu, output_dir, plane_job, reference_dir, root};
use gabornorm::Error;
use gabornorm::analysis::contrast_cv;
use gabornorm::contrast::Window;
use gabornorm::diff::{Tolerance, diff_images};
use gabornorm::gpu::{GpuMode, GpuRenderOptions, GpuRenderer};
use gabornorm::mesh::{Mesh, generate};
use gabornorm::pipeline::{JobSettings, PreparedMesh, prepare};
use gabornorm::progress::NoProgress;
use gabornorm::render::RenderSettings;
use gabornorm::shading::Normalization;
use gabornorm_cli::backend::{Backend, render_job, render_jobs};
use gabornorm_cli::demo;

fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let start = Instant::now();
    let value = f();
    (value, start.elapsed().as_secs_f64())
}

/// The demo's boot scene (hexa-lobe spectrum, boot LUT) at `side`^2, supersampling 2, with
/// `iterations` contrast passes.
fn boot_job(side: u32, iterations: u32) -> JobSettings {
    let mut job = demo::demo_scenes(side, 2).remove(0).job;
    job.iterations = iterations;
    job
}

fn boot_mesh() -> Mesh {
    Mesh::load(&root().join("meshes/boot.obj")).unwrap()
}

/// meshes/boot.obj prepared (on the CPU, contrast included) for one or five passes; shared
/// by the tests of this binary.
/// The demo boot prepared with the default (surface) window.
fn prepared_boot(iterations: u32) -> &'static PreparedMesh {
    prepared_boot_with(iterations, Window::default())
}

/// The demo boot prepared with `window` (default or tangent), 1 or 5 passes.
fn prepared_boot_with(iterations: u32, window: Window) -> &'static PreparedMesh {
    static CELLS: [OnceLock<PreparedMesh>; 4] = [const { OnceLock::new() }; 4];
    let index = match (iterations, window) {
        (1, Window::Tangent) => 0,
        (5, Window::Tangent) => 1,
        (1, _) => 2,
        (5, _) => 3,
        _ => unreachable!(),
    };
    CELLS[index].get_or_init(|| {
        let mut job = boot_job(256, iterations);
        job.window = window;
        prepare(boot_mesh(), &job).unwrap()
    })
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

/// Averages 2 x 2 blocks in linear light and encodes to 8-bit sRGB (the CPU's averaging).
fn downsample_2x2(image: &image::RgbImage) -> image::RgbImage {
    use gabornorm::colour::{encode_srgb8, srgb_to_linear};
    let (w, h) = (image.width() / 2, image.height() / 2);
    image::RgbImage::from_fn(w, h, |x, y| {
        let mut sum = glam::Vec3::ZERO;
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let p = image.get_pixel(2 * x + dx, 2 * y + dy).0;
            sum += glam::Vec3::from_array(p.map(|c| srgb_to_linear(c as f32 / 255.0)));
        }
        image::Rgb(encode_srgb8(sum / 4.0))
    })
}

#[test]
fn refined_cached_contrast_matches_the_cpu() {
    let Some(context) = gpu() else { return };
    for (iterations, window) in [1, 5]
        .into_iter()
        .flat_map(|i| [(i, Window::Tangent), (i, Window::default())])
    {
        let prepared = prepared_boot_with(iterations, window);
        let renderer = GpuRenderer::new(context, prepared).unwrap();
        let (_, seconds) = timed(|| renderer.compute_cached_contrast().unwrap());
        let gpu_c = renderer.cached_contrast().unwrap();
        let cpu_c = prepared.shaded.vertex_contrast.as_ref().unwrap();
        assert_eq!(gpu_c.len(), cpu_c.len());
        let mut errors: Vec<f64> = gpu_c
            .iter()
            .zip(cpu_c)
            .map(|(&g, &c)| {
                assert!(g.is_finite() && g >= 0.0, "contrast {g}");
                (g as f64 - c as f64).abs() / (c as f64).max(1e-6)
            })
            .collect();
        errors.sort_by(f64::total_cmp);
        let (median, p999, max) = (
            percentile(&errors, 0.5),
            percentile(&errors, 0.999),
            errors[errors.len() - 1],
        );
        println!(
            "{} vertices, {iterations} passes, {window:?} window (M = {} if tangent): GPU \
             contrast in {seconds:.2} s; relative |C_gpu - C_cpu| median {median:.2e}, p99.9 \
             {p999:.2e}, max {max:.2e}",
            gpu_c.len(),
            prepared.contrast.samples
        );
        assert!(p999 <= 1e-4, "{iterations} passes: p99.9 {p999:.3e}");
        assert!(max <= 1e-2, "{iterations} passes: max {max:.3e}");
    }
}

#[test]
fn gpu_render_matches_the_cpu_render() {
    let Some(context) = gpu() else { return };
    for iterations in [1, 5] {
        let prepared = prepared_boot(iterations);
        // The GPU's own cached contrast (compute pass + refinement), which matches the CPU's
        // (previous test).
        let renderer = GpuRenderer::new(context, prepared).unwrap();
        for (supersampling, bound) in [(1, 0.005), (2, 0.013)] {
            let mut job = boot_job(256, iterations);
            job.render.supersampling = supersampling;
            let (cpu, cpu_s) = timed(|| prepared.render_rgb(&job, Normalization::Vertex));
            let (gpu_image, gpu_s) = timed(|| renderer.render(&job, GpuMode::Cached).unwrap());
            let (report, diff) = diff_images(&cpu, &gpu_image).unwrap();
            println!(
                "boot 256^2, {iterations} passes, supersampling {supersampling} (GPU {} \
                 samples): CPU {cpu_s:.2} s, GPU {gpu_s:.2} s; {report}",
                renderer.sample_count(supersampling)
            );
            if report.flip_mean > bound {
                let dir = output_dir();
                std::fs::create_dir_all(&dir).unwrap();
                let stem = format!("gpu_vs_cpu_boot_{iterations}_{supersampling}");
                cpu.save(dir.join(format!("{stem}.cpu.png"))).unwrap();
                gpu_image.save(dir.join(format!("{stem}.gpu.png"))).unwrap();
                diff.save(dir.join(format!("{stem}.diff.png"))).unwrap();
                panic!("{stem}: FLIP mean {} > {bound}", report.flip_mean);
            }
            if iterations == 5 && supersampling == 2 {
                // What the MSAA pattern changes: the GPU at twice the resolution, one sample
                // per pixel (the CPU's 2 x 2 sub-cell centres exactly), averaged in linear
                // light, is the CPU's supersampled image up to the one-sample bound.
                let mut fine = job.clone();
                fine.render.width *= 2;
                fine.render.height *= 2;
                fine.render.supersampling = 1;
                let fine = renderer.render(&fine, GpuMode::Cached).unwrap();
                let (report, _) = diff_images(&cpu, &downsample_2x2(&fine)).unwrap();
                println!("  GPU 512^2 x 1 sample, averaged 2 x 2, vs CPU: {report}");
                assert!(report.flip_mean <= 0.005, "{report}");
            }
            if iterations == 5 && supersampling == 1 {
                // The one-sample bound is tight enough to see a lost normalization: the raw
                // GPU render differs from the normalized CPU one well beyond it. (With 4x
                // MSAA the bound covers sample-pattern differences of the same size.)
                let raw = renderer.render(&job, GpuMode::Raw).unwrap();
                let (wrong, _) = diff_images(&cpu, &raw).unwrap();
                println!(
                    "  GPU raw vs CPU normalized: FLIP mean {:.4}",
                    wrong.flip_mean
                );
                assert!(wrong.flip_mean > 1.3 * bound, "{wrong}");
            }
        }
    }
}

#[test]
fn real_time_and_cached_pipelines_agree() {
    let Some(context) = gpu() else { return };
    for window in [Window::default(), Window::Tangent] {
        let prepared = prepared_boot_with(1, window);
        let renderer = GpuRenderer::new(context, prepared).unwrap();
        if !renderer.supports_real_time() {
            panic!(
                "{}: no storage buffers in vertex shaders",
                context.describe()
            );
        }
        let mut job = boot_job(128, 1);
        job.render.supersampling = 1;
        let (cached, cached_s) = timed(|| renderer.render(&job, GpuMode::Cached).unwrap());
        // The vertex-stage estimate and the every-frame compute pass call the same WGSL
        // functions as the cached pass (single pass here): the same image.
        for mode in [GpuMode::RealTime, GpuMode::RealTimeCompute] {
            let (real_time, real_time_s) = timed(|| renderer.render(&job, mode).unwrap());
            let (report, _) = diff_images(&cached, &real_time).unwrap();
            println!(
                "boot 128^2, {window:?} window: cached {cached_s:.2} s (contrast pass \
                 included), {mode:?} {real_time_s:.2} s ({} vertices); {report}",
                prepared.shaded.mesh.positions.len(),
            );
            report
                .check(&Tolerance::flip_mean(1e-3).with_differing_pixels(1e-3))
                .unwrap();
        }
    }
}

/// An application's own render pass and target (`GpuView`, what the viewer and any
/// embedding application draw with), in each mode, equals the offline frame of the same
/// renderer: the same pipelines, the camera uniform and the contrast work recorded into the
/// application's encoder.
#[test]
fn a_view_in_the_applications_pass_equals_the_offline_frame() {
    use gabornorm::gpu::{GpuView, ViewShading, ViewTarget};
    let Some(context) = gpu() else { return };
    let prepared = prepared_boot(1);
    let renderer = std::sync::Arc::new(GpuRenderer::new(context, prepared).unwrap());
    let mut job = boot_job(128, 1);
    job.render.supersampling = 1;
    let (side, format) = (128u32, wgpu::TextureFormat::Rgba8UnormSrgb);
    let target = ViewTarget { format, samples: 1 };
    let mut view = GpuView::new(renderer.clone(), target, &job.lut, job.tone).unwrap();
    let camera = gabornorm::render::Camera::frame(
        job.camera,
        renderer.mesh().bounds().0,
        renderer.mesh().bounds().1,
        side,
        side,
    );
    view.set_camera(&camera, job.render.lighting);
    let device = context.device();
    let texture = |format, usage| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some("application target"),
            size: wgpu::Extent3d {
                width: side,
                height: side,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
    };
    let colour = texture(
        format,
        wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
    );
    let depth = texture(
        gabornorm::gpu::DEPTH_FORMAT,
        wgpu::TextureUsages::RENDER_ATTACHMENT,
    );
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("application readback"),
        size: 4 * side as u64 * side as u64,
        usage: wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    for mode in [
        GpuMode::Raw,
        GpuMode::RealTime,
        GpuMode::RealTimeCompute,
        GpuMode::Cached,
    ] {
        let expected = renderer.render(&job, mode).unwrap();
        let mut encoder = device.create_command_encoder(&Default::default());
        view.prepare(mode, ViewShading::Noise).unwrap();
        view.record(&mut encoder, &[mode]).unwrap();
        {
            let background = gabornorm::colour::srgb_to_linear_vec3(job.render.background);
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("application pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &colour.create_view(&Default::default()),
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: background.x as f64,
                            g: background.y as f64,
                            b: background.z as f64,
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth.create_view(&Default::default()),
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
            assert!(view.draw(&mut pass, mode, ViewShading::Noise));
        }
        encoder.copy_texture_to_buffer(
            colour.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(4 * side),
                    rows_per_image: Some(side),
                },
            },
            colour.size(),
        );
        context.queue().submit([encoder.finish()]);
        let bytes = context.read_buffer(&readback, "reading the view").unwrap();
        let rgb: Vec<u8> = bytes
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        let drawn = image::RgbImage::from_raw(side, side, rgb).unwrap();
        let (report, _) = diff_images(&expected, &drawn).unwrap();
        println!("{mode:?}: view vs offline frame: {report}");
        report
            .check(&Tolerance::flip_mean(1e-3).with_differing_pixels(1e-3))
            .unwrap();
    }
}

#[test]
fn gpu_render_of_the_plane_is_stationary() {
    let Some(context) = gpu() else { return };
    let passes = JobSettings::default().iterations;
    for seed in [1, 2] {
        let job = plane_job(seed, passes);
        let side = job.render.width;
        let prepared = prepare(generate::plane(1.0, 128), &job).unwrap();
        let l_px = prepared.contrast.stationarity * prepared.frame.scale as f32 * side as f32;
        assert!((l_px - 20.0).abs() < 1e-3);
        // The GPU computes its own cached contrast (compute pass + refinement passes).
        let renderer = GpuRenderer::new(context, &prepared).unwrap();
        let cv = |mode| {
            let field = renderer.render_unit_field(&job, mode).unwrap();
            assert_eq!(
                field.covered_count(),
                (side * side) as usize,
                "top view covers the image"
            );
            (contrast_cv(&field.field, l_px), field)
        };
        let (raw, raw_field) = cv(GpuMode::Raw);
        let (refined, _) = cv(GpuMode::Cached);
        // The GPU field is the CPU's, up to WGSL's accuracy.
        let cpu_field = prepared.render_unit_field(&job, Normalization::None);
        let max_diff = raw_field
            .field
            .data
            .iter()
            .zip(&cpu_field.field.data)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        let mut line = format!(
            "seed {seed}: GPU contrast CV raw {raw:.3}, cached {passes} passes {refined:.3} \
             ({:.2} x raw); max |GPU - CPU| of the raw unit field {max_diff:.2e}",
            refined / raw
        );
        if seed == 1 {
            // This plane is finer than L: its window gathers at nodes, so the real time is
            // the every-frame compute passes, the configured ones.
            let (every_frame, _) = cv(GpuMode::RealTime);
            line += &format!(
                ", real time ({passes} passes every frame) {every_frame:.3} ({:.2} x raw)",
                every_frame / raw
            );
            assert!(every_frame < 0.7 * raw, "the real time must already help");
        }
        println!("{line}");
        assert!(
            max_diff < 0.05,
            "raw unit field differs from the CPU's by {max_diff}"
        );
        assert!(
            raw > 0.08,
            "raw noise should oscillate in contrast: CV {raw}"
        );
        assert!(
            refined <= 0.25 * raw,
            "{passes} passes: {refined} > raw {raw} / 4"
        );
    }
}

#[test]
fn reference_images_of_the_demo_scenes() {
    if gpu().is_none() {
        return;
    }
    let tolerance = Tolerance::flip_mean(0.005);
    let mut failures = Vec::new();
    for demo::DemoScene { name, job } in demo::demo_scenes(192, 2) {
        let mesh = demo::demo_mesh(&root().join("meshes"), name).unwrap();
        let prepared = prepare(mesh, &job).unwrap();
        // The command line's path: one renderer for both, the prepared contrast.
        let images = render_jobs(
            &prepared,
            &job,
            &[Normalization::None, Normalization::Vertex],
            Backend::Gpu,
            &NoProgress,
        )
        .unwrap();
        for (suffix, image) in ["raw", "normalized"].iter().zip(&images) {
            let stem = format!("gpu_{name}_{suffix}");
            match check_snapshot(&stem, image, &reference_dir(), &output_dir(), &tolerance) {
                Ok(report) => println!("{stem}: {report}"),
                Err(e) => failures.push(e),
            }
        }
        // The tolerance would catch a lost normalization (raw vs normalized: boot 0.0098,
        // hat 0.0075, its ring oscillating less).
        let (report, _) = diff_images(&images[0], &images[1]).unwrap();
        println!(
            "{name}: raw vs normalized FLIP mean {:.5}",
            report.flip_mean
        );
        assert!(
            report.flip_mean > 1.25 * tolerance.flip_mean,
            "{name}: {report}"
        );
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn tiles_and_padded_rows_give_the_same_image() {
    let Some(context) = gpu() else { return };
    let prepared = prepared_boot(1);
    let mut job = boot_job(256, 1);
    // 300 x 200: rows of 1200 bytes (not a multiple of 256); tiles of 128 leave 44 x 72 ones.
    job.render.width = 300;
    job.render.height = 200;
    let whole = GpuRenderer::new(context, prepared).unwrap();
    let tiled = GpuRenderer::for_prepared(
        context,
        prepared,
        prepared.contrast,
        GpuRenderOptions {
            max_tile: 128,
            ..Default::default()
        },
    )
    .unwrap();
    let contrast = prepared.shaded.vertex_contrast.as_ref().unwrap();
    whole.set_cached_contrast(contrast).unwrap();
    tiled.set_cached_contrast(contrast).unwrap();
    assert_eq!(whole.frame(&job, GpuMode::Raw).unwrap().tile_count(), 1);
    assert_eq!(tiled.frame(&job, GpuMode::Raw).unwrap().tile_count(), 6);
    let a = whole.render(&job, GpuMode::Cached).unwrap();
    let b = tiled.render(&job, GpuMode::Cached).unwrap();
    assert_eq!(a.dimensions(), (300, 200));
    let (report, _) = diff_images(&a, &b).unwrap();
    println!("300x200 whole vs 6 tiles: {report}");
    report
        .check(&Tolerance::flip_mean(1e-3).with_differing_pixels(5e-3))
        .unwrap();
    // And the CPU frames it the same way (no offset, no flip).
    let cpu = prepared.render_rgb(&job, Normalization::Vertex);
    let (report, _) = diff_images(&cpu, &b).unwrap();
    println!("300x200 tiled vs CPU: {report}");
    assert!(report.flip_mean < 0.02, "{report}");
}

#[test]
fn bad_inputs_fail_before_any_gpu_work() {
    // Draco-compressed glTF: a mesh error naming the extension.
    let draco = common::data("gltf/unsupported/box_draco/BoxDraco.gltf");
    let e = Mesh::load(&draco).unwrap_err();
    println!("{e}");
    assert!(matches!(e, Error::Mesh { .. }), "{e}");
    assert!(e.to_string().contains("Draco"), "{e}");
    // Zero window samples: rejected by prepare.
    let mesh = generate::plane(1.0, 8);
    let mut job = plane_job(1, 1);
    job.samples = 0;
    let e = prepare(mesh.clone(), &job).err().unwrap();
    println!("{e}");
    assert!(matches!(e, Error::InvalidParameter(_)), "{e}");
    // A size of 0 or supersampling 0 at render time, with the GPU backend: rejected before
    // looking for an adapter (so this holds without one).
    let job = plane_job(1, 1);
    let prepared = prepare(mesh, &job).unwrap();
    for bad in [
        JobSettings {
            render: RenderSettings {
                width: 0,
                ..job.render
            },
            ..job.clone()
        },
        JobSettings {
            render: RenderSettings {
                supersampling: 0,
                ..job.render
            },
            ..job.clone()
        },
    ] {
        let e = render_job(&prepared, &bad, Normalization::Vertex, Backend::Gpu).unwrap_err();
        println!("{e}");
        assert!(matches!(e, Error::InvalidParameter(_)), "{e}");
    }
    let Some(context) = gpu() else { return };
    let renderer = GpuRenderer::new(context, &prepared).unwrap();
    let bad = JobSettings {
        render: RenderSettings {
            height: 0,
            ..job.render
        },
        ..job.clone()
    };
    let e = renderer.render(&bad, GpuMode::Raw).unwrap_err();
    assert!(matches!(e, Error::InvalidParameter(_)), "{e}");
    // A malformed mesh (an index out of range) is rejected before anything is uploaded.
    let mut broken = prepare(generate::plane(1.0, 8), &job).unwrap();
    broken.shaded.mesh.triangles[3] = [0, 1, 100_000];
    let e = GpuRenderer::new(context, &broken).unwrap_err();
    println!("{e}");
    assert!(matches!(e, Error::InvalidParameter(_)), "{e}");
    assert!(e.to_string().contains("100000"), "{e}");
    // Wrong contrast length.
    assert!(renderer.set_cached_contrast(&[1.0; 3]).is_err());
}

/// The hostile table's scale rows on the GPU (issue 9): the icosphere scaled by 1e-5 and
/// 1e6 and moved to x = 1e6 renders the image of the original (FLIP <= 0.005, the GPU/CPU
/// bound), real time and cached; the local frame puts all of them in the same f32 range.
#[test]
fn any_scale_renders_the_same_on_the_gpu() {
    use gabornorm::mesh::load_obj_bytes;
    let Some(context) = gpu() else { return };
    let copy = |scale: f64, offset: f64| -> Mesh {
        let text = common::icosphere_obj(scale, offset);
        load_obj_bytes(text.as_bytes(), std::path::Path::new("icosphere.obj")).unwrap()
    };
    let mut job = JobSettings::default();
    job.render.width = 128;
    job.render.height = 128;
    job.render.supersampling = 1;
    let render = |mesh: Mesh, mode| {
        let prepared = prepare(mesh, &job).unwrap();
        GpuRenderer::new(context, &prepared)
            .unwrap()
            .render(&job, mode)
            .unwrap()
    };
    for mode in [GpuMode::Cached, GpuMode::RealTime] {
        let unit = render(copy(1.0, 0.0), mode);
        for (scale, offset) in [(1e-5, 0.0), (1e6, 0.0), (1.0, 1e6)] {
            let (report, _) = diff_images(&unit, &render(copy(scale, offset), mode)).unwrap();
            println!("{mode:?}, scale {scale:e}, offset {offset:e}: {report}");
            report.check(&Tolerance::flip_mean(0.005)).unwrap();
        }
    }
}
