//! Texture-space rasterization for baking (`shaders/texture.wgsl`): the GPU twin of
//! `bake/texture.rs` (the CPU reference). Each triangle is drawn at its texture coordinates
//! into an `N x N` target and `texture.wgsl`'s `fs_bake` shades the texel centres inside it with the same WGSL as the
//! renders (noise, vertex-contrast normalization, LUT). The texels it covers come back; the
//! CPU shades the border texels around the triangles and fills the gutters.

use glam::Vec2;
use wgpu::util::DeviceExt;

use super::{GpuRenderer, view::lut_texture};
use crate::error::{Error, Result};
use crate::gpu::TextureReadback;
use crate::gpu::contrast::ContrastPass;
use crate::gpu::mesh::{GpuMesh, GpuVertex, MeshData};
use crate::gpu::render::GpuMode;
use crate::gpu::shaders;
use crate::lut::Lut;
use crate::shading::ToneParams;

/// A UV layout over a mesh: texture coordinates (the crate's v-up convention) per layout
/// vertex, the triangles indexing them (the mesh's, in order) and the mesh vertex each
/// layout vertex copies.
#[derive(Clone, Copy, Debug)]
pub struct TexelLayout<'a> {
    pub uvs: &'a [Vec2],
    pub triangles: &'a [[u32; 3]],
    pub xref: &'a [u32],
}

impl GpuRenderer {
    /// The sRGB colours of the texel centres inside the triangles of `layout` in a `size x
    /// size` texture (row 0 at the top), `None` elsewhere: `mesh` (the renderer's mesh)
    /// shaded with the renderer's noise, normalized by `contrast` (one value per mesh
    /// vertex), through `lut` with `tone`; with `filter`, the noise filtered by each texel's
    /// footprint and the LUT blurred by what it removed (`bake::texture::TexelLook::filter`).
    #[allow(clippy::too_many_arguments)] // the texel layout's inputs and the look, as the CPU's
    pub fn bake_texels(
        &self,
        mesh: MeshData<'_>,
        contrast: &[f32],
        layout: TexelLayout<'_>,
        size: u32,
        lut: &Lut,
        tone: &ToneParams,
        filter: bool,
    ) -> Result<Vec<Option<[u8; 3]>>> {
        mesh.validate()?;
        tone.validate()?;
        let n = mesh.positions.len();
        if contrast.len() != n
            || layout.xref.len() != layout.uvs.len()
            || layout.xref.iter().any(|&i| i as usize >= n)
            || layout
                .triangles
                .iter()
                .flatten()
                .any(|&i| i as usize >= layout.uvs.len())
        {
            return Err(Error::param(
                "the layout or the contrast does not match the mesh",
            ));
        }
        if size == 0 || size > self.caps.max_texture_side {
            return Err(Error::Gpu(format!(
                "{}: a {size}x{size} texture is over the device's {} texels",
                self.context.describe(),
                self.caps.max_texture_side
            )));
        }
        crate::budget::check(
            "the baked texture on the GPU",
            size as u64 * size as u64 * 8,
            Vec::new,
        )?;
        let device = self.context.device();
        let vertices: Vec<GpuVertex> = layout
            .xref
            .iter()
            .map(|&i| mesh.gpu_vertex(i as usize))
            .collect();
        let contrast: Vec<f32> = layout.xref.iter().map(|&i| contrast[i as usize]).collect();
        let indices: Vec<u32> = layout.triangles.iter().flatten().copied().collect();
        let module = self.scope.run("compiling shaders/texture.wgsl", || {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("gabornorm texture.wgsl"),
                source: wgpu::ShaderSource::Wgsl(shaders::texture_shader().into()),
            })
        })?;
        let noise = self.tone_binding(tone, GpuMode::Cached)?;
        let format = wgpu::TextureFormat::Rgba8Unorm;
        let readback = self.scope.run("baking the texture", || {
            let buffer = |label, contents: &[u8], usage| {
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents,
                    usage,
                })
            };
            let vertex_buffer = buffer(
                "gabornorm bake vertices",
                bytemuck::cast_slice(&vertices),
                wgpu::BufferUsages::VERTEX,
            );
            let contrast_buffer = buffer(
                "gabornorm bake contrast",
                bytemuck::cast_slice(&contrast),
                wgpu::BufferUsages::VERTEX,
            );
            let uv_buffer = buffer(
                "gabornorm bake uvs",
                bytemuck::cast_slice(layout.uvs),
                wgpu::BufferUsages::VERTEX,
            );
            let index_buffer = buffer(
                "gabornorm bake indices",
                bytemuck::cast_slice(&indices),
                wgpu::BufferUsages::INDEX,
            );
            // Only the footprint filter of the frame is read: the texel is the footprint.
            let frame_params = super::GpuFrameParams {
                forward: [0.0, 0.0, 0.0, if filter { 1.0 } else { 0.0 }],
                ..bytemuck::Zeroable::zeroed()
            };
            let frame_uniform = buffer(
                "gabornorm bake frame",
                bytemuck::bytes_of(&frame_params),
                wgpu::BufferUsages::UNIFORM,
            );
            let lut = lut_texture(self, lut, filter, "gabornorm bake LUT");
            let frame =
                self.frame_bind_group(&frame_uniform, &lut.create_view(&Default::default()));
            let layout_desc = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("gabornorm bake"),
                bind_group_layouts: &[
                    Some(self.material.layout()),
                    Some(&self.frame_layout.layout),
                ],
                immediate_size: 0,
            });
            let contrast_attribute = [ContrastPass::vertex_attribute(3)];
            let uv_attribute = [wgpu::VertexAttribute {
                format: wgpu::VertexFormat::Float32x2,
                offset: 0,
                shader_location: 4,
            }];
            let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("gabornorm bake"),
                layout: Some(&layout_desc),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_bake"),
                    compilation_options: Default::default(),
                    buffers: &[
                        Some(GpuMesh::vertex_layout()),
                        Some(wgpu::VertexBufferLayout {
                            array_stride: 4,
                            step_mode: wgpu::VertexStepMode::Vertex,
                            attributes: &contrast_attribute,
                        }),
                        Some(wgpu::VertexBufferLayout {
                            array_stride: 8,
                            step_mode: wgpu::VertexStepMode::Vertex,
                            attributes: &uv_attribute,
                        }),
                    ],
                },
                primitive: wgpu::PrimitiveState {
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: None,
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_bake"),
                    compilation_options: Default::default(),
                    targets: &[Some(format.into())],
                }),
                multiview_mask: None,
                cache: None,
            });
            let target = device.create_texture(&wgpu::TextureDescriptor {
                label: Some("gabornorm bake target"),
                size: wgpu::Extent3d {
                    width: size,
                    height: size,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            });
            let mut encoder = device.create_command_encoder(&Default::default());
            {
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("gabornorm bake"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &target.create_view(&Default::default()),
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_pipeline(&pipeline);
                pass.set_bind_group(0, noise.bind_group(), &[]);
                pass.set_bind_group(1, &frame, &[]);
                pass.set_vertex_buffer(0, vertex_buffer.slice(..));
                pass.set_vertex_buffer(1, contrast_buffer.slice(..));
                pass.set_vertex_buffer(2, uv_buffer.slice(..));
                pass.set_index_buffer(index_buffer.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..indices.len() as u32, 0, 0..1);
            }
            let readback = TextureReadback::new(device, size, size, 4);
            readback.copy_from(&mut encoder, &target);
            self.context.queue().submit([encoder.finish()]);
            readback
        })?;
        let bytes = readback.read(&self.context, "reading the baked texture back")?;
        Ok(bytes
            .chunks_exact(4)
            .map(|p| (p[3] > 127).then_some([p[0], p[1], p[2]]))
            .collect())
    }
}
