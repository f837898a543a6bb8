//! Reading textures back to the CPU, in one place: a staging buffer with the row padding
//! wgpu requires ([`TextureReadback`]), the copy recorded into the caller's encoder, and
//! the mapped rows returned tightly packed. The offline renderer (one per tile), the bake,
//! the viewer's screenshots and the embedding example all read their images through it.

use crate::error::{Error, Result};
use crate::gpu::GpuContext;

/// A staging buffer for one `width x height` region of a texture with `bytes_per_pixel`
/// bytes a texel.
pub struct TextureReadback {
    buffer: wgpu::Buffer,
    width: u32,
    height: u32,
    bytes_per_pixel: u32,
    padded_row: u32,
}

impl TextureReadback {
    /// A staging buffer for `width x height` texels of `bytes_per_pixel` bytes.
    pub fn new(
        device: &wgpu::Device,
        width: u32,
        height: u32,
        bytes_per_pixel: u32,
    ) -> TextureReadback {
        let padded_row = (width * bytes_per_pixel).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        TextureReadback {
            buffer: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gabornorm texture readback"),
                size: u64::from(padded_row) * u64::from(height),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            width,
            height,
            bytes_per_pixel,
            padded_row,
        }
    }

    /// Records the copy of `texture`'s region at the origin (mip 0) into the buffer.
    pub fn copy_from(&self, encoder: &mut wgpu::CommandEncoder, texture: &wgpu::Texture) {
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &self.buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row),
                    rows_per_image: Some(self.height),
                },
            },
            wgpu::Extent3d {
                width: self.width,
                height: self.height,
                depth_or_array_layers: 1,
            },
        );
    }

    /// The texels of the submitted copy, tightly packed rows (row 0 first), blocking until
    /// the device is done.
    pub fn read(&self, context: &GpuContext, what: &str) -> Result<Vec<u8>> {
        Ok(Self::read_all(context, &[self], what)?.remove(0))
    }

    /// [`Self::read`] for several readbacks submitted together: all are mapped, then the
    /// device is waited on once.
    pub fn read_all(
        context: &GpuContext,
        readbacks: &[&TextureReadback],
        what: &str,
    ) -> Result<Vec<Vec<u8>>> {
        let buffers: Vec<&wgpu::Buffer> = readbacks.iter().map(|r| &r.buffer).collect();
        context.map_all(&buffers, what)?;
        readbacks
            .iter()
            .map(|readback| {
                let tight = {
                    let view = readback
                        .buffer
                        .get_mapped_range(..)
                        .map_err(|e| Error::Gpu(format!("{what}: {e}")))?;
                    let row = (readback.width * readback.bytes_per_pixel) as usize;
                    view.chunks_exact(readback.padded_row as usize)
                        .take(readback.height as usize)
                        .flat_map(|line| &line[..row])
                        .copied()
                        .collect()
                };
                readback.buffer.unmap();
                Ok(tight)
            })
            .collect()
    }
}
