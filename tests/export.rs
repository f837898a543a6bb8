//! The shader export (`gabornorm shader`, `gabornorm::export`).
//!
//! - Every target is checked by its own compiler: GLSL 4.30 and GLSL ES 3.00 by
//!   `glslangValidator`, HLSL by glslang's HLSL front end, SPIR-V by `spirv-val`; MSL and
//!   WGSL by naga's validator (the export translates only validated modules). The tools
//!   come from Debian's `glslang-tools` and `spirv-tools`; a missing tool FAILS the test
//!   unless `GABORNORM_SKIP_SHADER_TOOLS=1`, which skips loudly.
//! - The exported data read back on the GPU gives the material's noise: the WebGL2 data
//!   texture through `texture_bindings.wgsl` against the same noise through the buffers of
//!   `material.wgsl` (`GpuNoise`), point by point, and both against the CPU reference
//!   within the GPU-vs-CPU bound of tests/gpu_noise.rs.

mod common;

use std::path::Path;
use std::process::Command;

use gabornorm::export::{self, ExportLook, ShaderTarget, texture_bindings};
use gabornorm::gpu::GpuNoise;
use gabornorm::mesh::Mesh;
use gabornorm::noise::{GaborNoise, SurfacePoint};
use gabornorm::pipeline::JobSettings;
use gabornorm::shading::Normalization;
use glam::Vec3;
use wgpu::util::DeviceExt;

const TOOLS_SKIP_VAR: &str = "GABORNORM_SKIP_SHADER_TOOLS";

/// Runs `tool args`, or `None` (loudly) when the tools are skipped; a missing tool fails.
fn run_tool(tool: &str, args: &[&str], dir: &Path) -> Option<(bool, String)> {
    if common::skipped(TOOLS_SKIP_VAR, tool) {
        return None;
    }
    let out = Command::new(tool)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "{tool}: {e} (apt-get install glslang-tools spirv-tools, or set {TOOLS_SKIP_VAR}=1)"
            )
        });
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    Some((out.status.success(), text))
}

/// The sphere prepared with the default look and spectrum `psd`, and its export look.
fn sphere_look(psd: &str) -> (gabornorm::pipeline::PreparedMesh, ExportLook) {
    let mesh = Mesh::load(&common::root().join("meshes/sphere.obj")).unwrap();
    let mut job = JobSettings::default();
    job.noise.spectrum = match psd {
        "ring" => gabornorm::pipeline::SpectrumChoice::Ring,
        _ => gabornorm::pipeline::SpectrumChoice::BiLobe,
    };
    let prepared = gabornorm::pipeline::prepare(mesh, &job).unwrap();
    let look = ExportLook::new(&prepared, &job, Normalization::Vertex).unwrap();
    (prepared, look)
}

#[test]
fn every_target_passes_its_own_compiler() {
    let (_, look) = sphere_look("bilobe");
    let root = common::output_dir().join("export");
    for target in ShaderTarget::ALL {
        let files = export::export(&look, target).unwrap();
        let dir = root.join(target.name());
        let _ = std::fs::remove_dir_all(&dir);
        export::write_files(&dir, &files).unwrap();
        let manifest: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("gabornorm.json")).unwrap()).unwrap();
        for name in manifest["files"].as_array().unwrap() {
            assert!(dir.join(name.as_str().unwrap()).is_file(), "{name} listed");
        }
        let checks: Vec<(&str, Vec<&str>)> = match target {
            ShaderTarget::Glsl | ShaderTarget::GlslEs => vec![
                (
                    "glslangValidator",
                    vec!["-S", "vert", "gabornorm.vert.glsl"],
                ),
                (
                    "glslangValidator",
                    vec!["-S", "frag", "gabornorm.frag.glsl"],
                ),
            ],
            ShaderTarget::Hlsl => vec![
                // glslang's HLSL front end compiles to SPIR-V (its only HLSL output), which
                // spirv-val then checks.
                (
                    "glslangValidator",
                    vec![
                        "-D",
                        "-V",
                        "-S",
                        "vert",
                        "-e",
                        "gabornorm_vertex",
                        "-o",
                        "vert.spv",
                        "gabornorm.hlsl",
                    ],
                ),
                (
                    "glslangValidator",
                    vec![
                        "-D",
                        "-V",
                        "-S",
                        "frag",
                        "-e",
                        "gabornorm_fragment",
                        "-o",
                        "frag.spv",
                        "gabornorm.hlsl",
                    ],
                ),
                ("spirv-val", vec!["vert.spv"]),
                ("spirv-val", vec!["frag.spv"]),
            ],
            ShaderTarget::SpirV => vec![(
                "spirv-val",
                vec!["--target-env", "vulkan1.0", "gabornorm.spv"],
            )],
            // Translated from a module naga validated: its own validator's word.
            ShaderTarget::Wgsl | ShaderTarget::Msl => vec![],
        };
        for (tool, args) in checks {
            if let Some((ok, text)) = run_tool(tool, &args, &dir) {
                println!(
                    "{}: {tool} {}: {}",
                    target.name(),
                    args.join(" "),
                    text.trim()
                );
                assert!(ok, "{}: {tool} {args:?} failed:\n{text}", target.name());
            }
        }
    }
    // The WebGL2 variant reads no storage buffer.
    let es = std::fs::read_to_string(root.join("glsl-es/gabornorm.frag.glsl")).unwrap();
    assert!(es.starts_with("#version 300 es"), "{}", &es[..40]);
    assert!(
        !es.contains("buffer "),
        "GLSL ES must not use storage buffers"
    );
}

/// Random shading points around the noise's cells (the generator of tests/gpu_noise.rs).
fn points(noise: &GaborNoise, n: usize) -> Vec<SurfacePoint> {
    let mut state = 12345u32;
    let mut next = || {
        state = gabornorm::hash::pcg(state);
        gabornorm::hash::unit_float(state) * 2.0 - 1.0
    };
    let r = noise.radius();
    (0..n)
        .map(|_| {
            let p = Vec3::new(next(), next(), next()) * 4.0 * r;
            let normal = Vec3::new(next(), next(), next()).normalize_or(Vec3::Z);
            let direction = Vec3::new(next(), next(), next());
            SurfacePoint::with_projected_tangent(p, normal, direction)
                .with_frequency_scale(2f32.powf(next()))
        })
        .collect()
}

/// The test's compute stage over the export's WGSL (the data texture at group 0).
const EVAL_EXPORTED: &str = r#"
@group(2) @binding(0) var<storage, read> eval_points: array<vec4<f32>>;
@group(2) @binding(1) var<storage, read_write> eval_out: array<vec2<f32>>;

@compute @workgroup_size(64)
fn eval_exported(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&eval_out) {
        return;
    }
    load_noise_data();
    let p = eval_points[3u * i];
    let n = eval_points[3u * i + 1u];
    let t = eval_points[3u * i + 2u];
    eval_out[i] = gabor_surface(p.xyz, n.xyz, t.xyz, t.w);
}
"#;

/// Surface noise at `points` through an exported data texture (`width x height` RGBA32UI
/// texels as the file's little-endian bytes).
fn eval_through_texture(
    context: &gabornorm::gpu::GpuContext,
    (width, height, bytes): (u32, u32, &[u8]),
    points: &[SurfacePoint],
) -> Vec<[f32; 2]> {
    let device = context.device();
    let queue = context.queue();
    let texture = device.create_texture_with_data(
        queue,
        &wgpu::TextureDescriptor {
            label: Some("exported data"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba32Uint,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        bytes,
    );
    let input: Vec<[f32; 4]> = points
        .iter()
        .flat_map(|p| {
            [
                p.position.extend(0.0).to_array(),
                p.normal.extend(0.0).to_array(),
                p.tangent.extend(p.frequency_scale).to_array(),
            ]
        })
        .collect();
    let input = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&input),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let size = (points.len() * 8) as u64;
    let output = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let source = export::export_source(true) + EVAL_EXPORTED;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("exported noise"),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: None,
        layout: None,
        module: &module,
        entry_point: Some("eval_exported"),
        compilation_options: Default::default(),
        cache: None,
    });
    let data_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: wgpu::BindingResource::TextureView(&texture.create_view(&Default::default())),
        }],
    });
    let io_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(2),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: input.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: output.as_entire_binding(),
            },
        ],
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &data_group, &[]);
        pass.set_bind_group(2, &io_group, &[]);
        pass.dispatch_workgroups((points.len() as u32).div_ceil(64), 1, 1);
    }
    encoder.copy_buffer_to_buffer(&output, 0, &readback, 0, size);
    queue.submit([encoder.finish()]);
    readback
        .slice(..)
        .map_async(wgpu::MapMode::Read, |r| r.unwrap());
    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let values: Vec<[f32; 2]> =
        bytemuck::cast_slice(&readback.slice(..).get_mapped_range().unwrap()).to_vec();
    values
}

/// The files a host loads, read back: the data texture on the GPU gives the material's
/// noise (its buffers, through `GpuNoise`) point by point, and the CPU's within the
/// GPU-vs-CPU bound; the table file and the manifest's uniforms are the noise's.
#[test]
fn the_exported_files_give_the_materials_noise() {
    let Some(context) = common::gpu() else {
        return;
    };
    for psd in ["bilobe", "ring"] {
        let (prepared, look) = sphere_look(psd);
        let noise = &prepared.shaded.noise;
        let files = export::export(&look, ShaderTarget::GlslEs).unwrap();
        let file = |name: &str| &files.iter().find(|f| f.name == name).unwrap().bytes;
        let manifest: serde_json::Value = serde_json::from_slice(file("gabornorm.json")).unwrap();
        let data = manifest["resources"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["wgsl"] == "gabor_data")
            .unwrap();
        let (width, height) = (
            data["width"].as_u64().unwrap() as u32,
            data["height"].as_u64().unwrap() as u32,
        );
        let uniforms = &manifest["uniforms"]["noise"];
        assert_eq!(uniforms["seed"], noise.config().seed, "{psd}");
        assert_eq!(
            uniforms["inv_radius"].as_f64().unwrap() as f32,
            noise.inv_radius()
        );
        assert_eq!(
            manifest["uniforms"]["tone"]["sigma"].as_f64().unwrap() as f32,
            noise.variance_3d().sqrt()
        );
        let table: Vec<f32> = file("gabornorm_table.bin")
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        for (entry, f) in table.chunks_exact(4).zip(noise.cell_frequencies()) {
            assert_eq!(&entry[..3], &f.to_array(), "{psd}: the table file");
        }
        // The packing of the library is the one the file holds.
        let packed = texture_bindings::pack(&look.data);
        assert_eq!(&packed.to_le_bytes(), file("gabornorm_data.bin"));

        let pts = points(noise, 4096);
        let exported =
            eval_through_texture(context, (width, height, file("gabornorm_data.bin")), &pts);
        let buffers = GpuNoise::new(context, noise)
            .unwrap()
            .eval_surface(&pts)
            .unwrap();
        let (mut max_buffers, mut max_cpu, mut rms) = (0f32, 0f32, 0f64);
        for ((e, b), p) in exported.iter().zip(&buffers).zip(&pts) {
            let cpu = noise.eval_surface(p);
            max_buffers = max_buffers
                .max((e[0] - b.value).abs())
                .max((e[1] - b.quadrature).abs());
            max_cpu = max_cpu
                .max((e[0] - cpu.value).abs())
                .max((e[1] - cpu.quadrature).abs());
            rms += (cpu.value as f64).powi(2);
        }
        let std = (rms / pts.len() as f64).sqrt();
        println!(
            "{psd}: exported data texture vs the material's buffers max {max_buffers:.2e}, vs \
             CPU max {max_cpu:.2e} (noise std {std:.3}, {} points)",
            pts.len()
        );
        // The same arithmetic on the same bits: equal but for a driver's freedom to contract.
        assert!(max_buffers <= 1e-6 * std as f32, "{psd}: {max_buffers}");
        // tests/gpu_noise.rs's per-point bound is 2^-11 per kernel term (about 1e-5 here).
        assert!(max_cpu <= 1e-3 * std as f32, "{psd}: {max_cpu}");
        assert!(std > 0.05, "{psd}: the noise is not flat ({std})");
    }
}
