//! The viewer's overlays over the mesh: its wireframe and the surface window's samples
//! (`shaders/overlay.wgsl`), drawn in the mesh's pass after the mesh, reading the
//! renderer's vertex buffer. The per-vertex contrast heat map is the library's
//! [`gabornorm::gpu::ViewShading::ContrastHeat`], not an overlay.

use bytemuck::{Pod, Zeroable};
use gabornorm::gpu::DEPTH_FORMAT;
use gabornorm::gpu::{GpuMesh, GpuRenderer, ViewTarget};
use glam::Mat4;
use wgpu::util::DeviceExt;

/// A sample's half side, pixels.
const SAMPLE_HALF_SIDE: f32 = 1.0;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct OverlayUniform {
    view_proj: [[f32; 4]; 4],
    viewport: [f32; 4],
    colour: [f32; 4],
}

/// Overlay pipelines and buffers for one renderer.
pub struct Overlays {
    wire: wgpu::RenderPipeline,
    samples: wgpu::RenderPipeline,
    edges: wgpu::Buffer,
    edge_count: u32,
    sample_positions: Option<(wgpu::Buffer, u32)>,
    wire_uniform: wgpu::Buffer,
    sample_uniform: wgpu::Buffer,
    wire_group: wgpu::BindGroup,
    sample_group: wgpu::BindGroup,
}

impl Overlays {
    pub fn new(
        device: &wgpu::Device,
        renderer: &GpuRenderer,
        edges: &[[u32; 2]],
        target: ViewTarget,
    ) -> Overlays {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("gabornorm overlay.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("overlay.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("gabornorm overlay"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("gabornorm overlay"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let wire_vertex = [wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Float32x3,
            offset: 0,
            shader_location: 0,
        }];
        let sample_vertex = [wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Float32x4,
            offset: 0,
            shader_location: 0,
        }];
        let pipeline = |label: &str, entry: &str, topology, buffer: wgpu::VertexBufferLayout| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    buffers: &[Some(buffer)],
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(false),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: target.samples,
                    ..Default::default()
                },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_colour"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: target.format,
                        blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let wire = pipeline(
            "gabornorm wireframe",
            "vs_wire",
            wgpu::PrimitiveTopology::LineList,
            wgpu::VertexBufferLayout {
                array_stride: GpuMesh::vertex_layout().array_stride,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wire_vertex,
            },
        );
        let samples = pipeline(
            "gabornorm window samples",
            "vs_sample",
            wgpu::PrimitiveTopology::TriangleList,
            wgpu::VertexBufferLayout {
                array_stride: 16,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &sample_vertex,
            },
        );
        let edges_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("gabornorm wireframe edges"),
            contents: bytemuck::cast_slice(edges),
            usage: wgpu::BufferUsages::INDEX,
        });
        let sample_positions = renderer.surface_window().map(|window| {
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("gabornorm window samples"),
                contents: bytemuck::cast_slice(&window.samples),
                usage: wgpu::BufferUsages::VERTEX,
            });
            (buffer, window.samples.len() as u32)
        });
        let uniform = |label| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size_of::<OverlayUniform>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let wire_uniform = uniform("gabornorm wireframe uniform");
        let sample_uniform = uniform("gabornorm samples uniform");
        let group = |buffer: &wgpu::Buffer| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("gabornorm overlay"),
                layout: &layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: buffer.as_entire_binding(),
                }],
            })
        };
        Overlays {
            wire,
            samples,
            edge_count: (edges.len() * 2) as u32,
            edges: edges_buffer,
            sample_positions,
            wire_group: group(&wire_uniform),
            sample_group: group(&sample_uniform),
            wire_uniform,
            sample_uniform,
        }
    }

    /// Number of window samples (0 for the tangent window, whose samples are per vertex).
    pub fn sample_count(&self) -> u32 {
        self.sample_positions.as_ref().map_or(0, |s| s.1)
    }

    /// Writes this frame's camera.
    pub fn set_camera(&self, queue: &wgpu::Queue, view_proj: Mat4, width: u32, height: u32) {
        let viewport = [width as f32, height as f32, SAMPLE_HALF_SIDE, 0.0];
        let write = |buffer, colour| {
            let uniform = OverlayUniform {
                view_proj: view_proj.to_cols_array_2d(),
                viewport,
                colour,
            };
            queue.write_buffer(buffer, 0, bytemuck::bytes_of(&uniform));
        };
        write(&self.wire_uniform, [1.0, 1.0, 1.0, 0.35]);
        write(&self.sample_uniform, [0.1, 0.9, 1.0, 0.9]);
    }

    /// Draws the wireframe.
    pub fn draw_wire(&self, pass: &mut wgpu::RenderPass<'_>, mesh: &GpuMesh) {
        pass.set_pipeline(&self.wire);
        pass.set_bind_group(0, &self.wire_group, &[]);
        pass.set_vertex_buffer(0, mesh.vertex_buffer().slice(..));
        pass.set_index_buffer(self.edges.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..self.edge_count, 0, 0..1);
    }

    /// Draws the window's samples.
    pub fn draw_samples(&self, pass: &mut wgpu::RenderPass<'_>) {
        if let Some((buffer, count)) = &self.sample_positions {
            pass.set_pipeline(&self.samples);
            pass.set_bind_group(0, &self.sample_group, &[]);
            pass.set_vertex_buffer(0, buffer.slice(..));
            pass.draw(0..6, 0..*count);
        }
    }
}
