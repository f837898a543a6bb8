//! An application that owns its wgpu device and render pass and draws a mesh with
//! gabornorm's noise material and contrast pass: the boot of the demo, normalized, every
//! frame's contrast computed on the GPU. Headless; writes `out/examples/embed_wgpu.png`.
//!
//! ```sh
//! cargo run --release --example embed_wgpu [SIDE]
//! ```
//!
//! What the application does itself: the instance, adapter, device and queue; its own
//! pipeline, with its own vertex and fragment stages written around the library's WGSL
//! (`NoiseMaterial::wgsl`) and its own bind group for the camera, light and colour LUT; the
//! render pass and the readback. What gabornorm gives it: the mesh buffers (`GpuMesh`), the
//! noise material (`NoiseMaterial`: bind group and WGSL) and the per-vertex contrast
//! recorded into the application's encoder (`ContrastPass`).

use std::error::Error;
use std::path::Path;

use gabornorm::contrast::Window;
use gabornorm::contrast::surface::SurfaceWindow;
use gabornorm::gpu::{
    ContrastPass, ContrastSchedule, GpuContext, GpuMesh, MeshData, NoiseMaterial, TextureReadback,
};
use gabornorm::lut::Lut;
use gabornorm::mesh::Mesh;
use gabornorm::pipeline::{JobSettings, SpectrumChoice, configure};
use gabornorm::render::{Camera, CameraSpec, Lighting};
use gabornorm::shading::Normalization;
use image::RgbImage;
use wgpu::util::DeviceExt;

/// The application's shader: the library (group 0) and the application's own bindings
/// (group 1) and stages. The contrast arrives as a vertex attribute (location 3) from the
/// buffer the contrast pass writes.
const APP_WGSL: &str = r#"
struct App {
    view_proj: mat4x4<f32>,
    // xyz: eye position.
    eye: vec4<f32>,
    // xyz: towards the light; w: ambient.
    light: vec4<f32>,
}
@group(1) @binding(0) var<uniform> app: App;
@group(1) @binding(1) var lut: texture_2d<f32>;
@group(1) @binding(2) var lut_sampler: sampler;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) direction: vec3<f32>,
    @location(3) contrast: f32,
    @location(4) frequency_scale: f32,
}

@vertex
fn vs_main(
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) direction: vec3<f32>,
    @location(3) contrast: f32,
    @location(6) frequency_scale: f32,
) -> VertexOut {
    return VertexOut(app.view_proj * vec4<f32>(position, 1.0), position, normal, direction, contrast, frequency_scale);
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    // The triangle's plane, turned to the viewer; the interpolated normal on its side.
    let view = app.eye.xyz - in.world;
    var ng = normalize_or(cross(dpdx(in.world), dpdy(in.world)), normalize(view));
    if dot(ng, view) < 0.0 {
        ng = -ng;
    }
    let n = shading_normal(in.normal, ng);
    // gabornorm's fragment logic: noise / max(C, minC sigma), then the LUT.
    let unit = gabornorm_unit_value(in.world, n, in.direction, in.frequency_scale, in.contrast);
    let srgb = sample_lut(lut, lut_sampler, lut_coordinate(unit, gabor.tone.target_contrast));
    let albedo = vec3<f32>(srgb_to_linear(srgb.x), srgb_to_linear(srgb.y), srgb_to_linear(srgb.z));
    let ambient = app.light.w;
    let lit = albedo * (ambient + (1.0 - ambient) * max(dot(n, app.light.xyz), 0.0));
    return vec4<f32>(lit, 1.0);
}
"#;

/// The application's uniform (96 bytes, as `App` in the shader).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct AppUniform {
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    light: [f32; 4],
}

/// The scene: the boot of `gabornorm demo` (hexa-lobe spectrum with narrow lobes, the
/// leather LUT, L = 1.5 wavelengths) at `side`^2, one sample per pixel.
pub fn scene(side: u32) -> JobSettings {
    let mut job = JobSettings::default();
    job.noise.spectrum = SpectrumChoice::Hexa;
    job.noise.frequency = Some(30.0);
    job.noise.relative_width = 0.08;
    job.stationarity_wavelengths = 1.5;
    job.lut = Lut::boot();
    job.camera = CameraSpec::Orbit {
        yaw_deg: 120.0,
        pitch_deg: 20.0,
        fov_deg: 27.0,
    };
    job.render.width = side;
    job.render.height = side;
    job.render.supersampling = 1;
    job
}

/// Opens the application's own headless device (the backend and adapter name may be pinned
/// with `WGPU_BACKEND` and `WGPU_ADAPTER_NAME`, as wgpu's examples do).
fn open_device() -> Result<(wgpu::Adapter, wgpu::Device, wgpu::Queue), Box<dyn Error>> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(wgpu::util::initialize_adapter_from_env_or_default(
        &instance, None,
    ))?;
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("embed_wgpu"),
        required_limits: adapter.limits(),
        ..Default::default()
    }))?;
    Ok((adapter, device, queue))
}

/// Renders the boot at `side`^2 on a device of the application's own and reads it back.
pub fn render_boot(side: u32) -> Result<RgbImage, Box<dyn Error>> {
    let job = scene(side);
    let (adapter, device, queue) = open_device()?;
    println!("adapter: {}", adapter.get_info().name);

    // CPU side, once per mesh and L: subdivision, noise, tangent field, the surface window.
    let mesh = Mesh::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes/boot.obj"))?;
    let configured = configure(mesh, &job)?;
    let shaded = &configured.shaded;
    let contrast = configured.contrast;
    let Window::Surface { spacing } = contrast.window else {
        return Err("the demo uses the surface window".into());
    };
    let data = MeshData::of(&shaded.mesh, &shaded.tangents);
    let window = SurfaceWindow::build(
        &data.shading_points(),
        &shaded.mesh.triangles,
        contrast.stationarity,
        spacing * contrast.stationarity,
    )?;

    // gabornorm on the application's device.
    let gpu = GpuContext::from_adapter(&adapter, &device, &queue)?;
    let mut material = NoiseMaterial::new(&gpu, &shaded.noise, &contrast)?;
    material.set_tone(&job.tone, Normalization::Vertex);
    let gpu_mesh = GpuMesh::new(&gpu, data)?;
    let contrast_pass = ContrastPass::surface(
        &gpu,
        &material,
        &shaded.mesh.positions,
        &window,
        &contrast,
        ContrastSchedule::EveryFrame,
    )?;

    // The application's camera, light, LUT and pipeline.
    let bounds = gpu_mesh.bounds();
    let camera = Camera::frame(job.camera, bounds.0, bounds.1, side, side);
    let Lighting::Lambert { direction, ambient } = job.render.lighting else {
        return Err("the demo is lit".into());
    };
    let uniform = AppUniform {
        view_proj: gabornorm::gpu::view_projection(&camera, bounds).to_cols_array_2d(),
        eye: camera.position().extend(1.0).into(),
        light: direction.normalize().extend(ambient).into(),
    };
    let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("app uniform"),
        contents: bytemuck::bytes_of(&uniform),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let lut = device.create_texture_with_data(
        &queue,
        &wgpu::TextureDescriptor {
            label: Some("app LUT"),
            size: wgpu::Extent3d {
                width: gabornorm::lut::LUT_SIZE as u32,
                height: 1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        bytemuck::cast_slice(&job.lut.as_rgba8()),
    );
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    });
    let app_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("app"),
        entries: &[
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: true },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 2,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                count: None,
            },
        ],
    });
    let app_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("app"),
        layout: &app_layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(&lut.create_view(&Default::default())),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::Sampler(&sampler),
            },
        ],
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("app shader"),
        source: wgpu::ShaderSource::Wgsl((NoiseMaterial::wgsl(0) + APP_WGSL).into()),
    });
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("app"),
        bind_group_layouts: &[Some(material.layout()), Some(&app_layout)],
        immediate_size: 0,
    });
    let contrast_attribute = [ContrastPass::vertex_attribute(3)];
    let format = wgpu::TextureFormat::Rgba8UnormSrgb;
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("app"),
        layout: Some(&layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[
                Some(GpuMesh::vertex_layout()),
                Some(wgpu::VertexBufferLayout {
                    array_stride: 4,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &contrast_attribute,
                }),
            ],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: wgpu::TextureFormat::Depth32Float,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(format.into())],
        }),
        multiview_mask: None,
        cache: None,
    });
    let target = |format, usage| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some("app target"),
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
    let colour = target(
        format,
        wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
    );
    let depth = target(
        wgpu::TextureFormat::Depth32Float,
        wgpu::TextureUsages::RENDER_ATTACHMENT,
    );
    let readback = TextureReadback::new(&device, side, side, 4);

    // One frame: the contrast pass, then the application's render pass, in one encoder.
    let mut encoder = device.create_command_encoder(&Default::default());
    contrast_pass.record(&mut encoder, &material);
    {
        let background = job.render.background;
        let linear = |c: f32| gabornorm::colour::srgb_to_linear(c) as f64;
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("app frame"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &colour.create_view(&Default::default()),
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: linear(background.x),
                        g: linear(background.y),
                        b: linear(background.z),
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
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, material.bind_group(), &[]);
        pass.set_bind_group(1, &app_group, &[]);
        pass.set_vertex_buffer(0, gpu_mesh.vertex_buffer().slice(..));
        pass.set_vertex_buffer(1, contrast_pass.contrast_buffer().slice(..));
        pass.set_index_buffer(gpu_mesh.index_buffer().slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..gpu_mesh.index_count(), 0, 0..1);
    }
    readback.copy_from(&mut encoder, &colour);
    queue.submit([encoder.finish()]);

    let bytes = readback.read(&gpu, "reading the frame back")?;
    let rgb = bytes
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    Ok(RgbImage::from_raw(side, side, rgb).ok_or("frame size")?)
}

fn main() -> Result<(), Box<dyn Error>> {
    let side = match std::env::args().nth(1) {
        Some(s) => s.parse()?,
        None => 512,
    };
    let image = render_boot(side)?;
    std::fs::create_dir_all("out/examples")?;
    let path = Path::new("out/examples/embed_wgpu.png");
    gabornorm::image_io::write_rgb8(path, &image)?;
    println!("wrote {}", path.display());
    Ok(())
}
