//! An offscreen frame of the offline renderer: the image cut into tiles of at most the
//! device's texture side (each with its clip-space matrix, frame uniform and readback), the
//! pipelines' draws recorded per tile, and the tiles read back into one image.

use glam::{Mat4, Vec4};
use wgpu::util::DeviceExt;

use super::*;
use crate::gpu::TextureReadback;

/// A rectangle of the image, in pixels (y down).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Tile {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

/// The tiles of side at most `side` covering a `width x height` image, row by row.
fn tiles(width: u32, height: u32, side: u32) -> Vec<Tile> {
    let side = side.max(1);
    let mut out = Vec::new();
    for y in (0..height).step_by(side as usize) {
        for x in (0..width).step_by(side as usize) {
            out.push(Tile {
                x,
                y,
                width: side.min(width - x),
                height: side.min(height - y),
            });
        }
    }
    out
}

/// The matrix that maps the clip space of a `width x height` image to that of `tile`: the
/// tile's pixels fill its own viewport, with the same pixel centres.
fn tile_matrix(width: u32, height: u32, tile: Tile) -> Mat4 {
    let (w, h) = (width as f32, height as f32);
    let (x0, y0, tw, th) = (
        tile.x as f32,
        tile.y as f32,
        tile.width as f32,
        tile.height as f32,
    );
    Mat4::from_cols(
        Vec4::new(w / tw, 0.0, 0.0, (w - 2.0 * x0 - tw) / tw),
        Vec4::new(0.0, h / th, 0.0, (th - h + 2.0 * y0) / th),
        Vec4::new(0.0, 0.0, 1.0, 0.0),
        Vec4::new(0.0, 0.0, 0.0, 1.0),
    )
    .transpose()
}

impl GpuRenderer {
    pub(super) fn build_frame(
        &self,
        job: &JobSettings,
        mode: GpuMode,
        target: Target,
    ) -> Result<GpuFrame> {
        self.build_frame_through(None, job, mode, target)
    }

    /// A frame through `camera`, or the job's camera framed on the mesh.
    pub(super) fn build_frame_through(
        &self,
        camera: Option<&Camera>,
        job: &JobSettings,
        mode: GpuMode,
        target: Target,
    ) -> Result<GpuFrame> {
        let mode = self.effective_mode(mode);
        // Every check before any GPU work.
        job.render.validate()?;
        job.camera.validate()?;
        let tone = job.tone;
        tone.validate()?;
        if mode == GpuMode::RealTime && !self.caps.vertex_storage {
            return Err(Error::Gpu(format!(
                "{} cannot read storage buffers in vertex shaders: the vertex-stage real-time \
                 mode needs them (use the compute real-time or the cached mode)",
                self.context.describe()
            )));
        }
        if target == Target::Unit && !self.caps.rg32float_target {
            return Err(Error::Gpu(format!(
                "{} cannot render to Rg32Float",
                self.context.describe()
            )));
        }
        let (width, height) = (job.render.width, job.render.height);
        let samples = match target {
            Target::Rgb | Target::Heat => self.sample_count(job.render.supersampling),
            Target::Unit => 1,
        };
        if target == Target::Rgb && job.render.supersampling >= 2 && samples == 1 {
            log::warn!(
                "{}: no {MSAA_SAMPLES}x MSAA for these formats, rendering one sample per pixel",
                self.context.describe()
            );
        }
        let interpolation = if samples == 1 {
            Interpolation::Center
        } else if self.options.sample_shading && self.caps.sample_shading {
            Interpolation::Sample
        } else {
            Interpolation::Centroid
        };
        let footprint = footprint_scale(job.render.filter, samples, interpolation);
        let pipeline = self.pipeline(PipelineKey {
            mode,
            target,
            format: target.format(),
            samples,
            interpolation,
        })?;
        let (contrast, contrast_pass) = match mode {
            GpuMode::Raw => (None, None),
            GpuMode::Cached => (Some(self.cached_buffer()?), None),
            GpuMode::RealTimeCompute => {
                let pass = self.contrast_pass(ContrastSchedule::EveryFrame)?;
                (Some(pass.contrast_buffer().clone()), Some(pass))
            }
            GpuMode::Progressive => {
                let pass = self.contrast_pass(ContrastSchedule::Progressive)?;
                (Some(pass.contrast_buffer().clone()), Some(pass))
            }
            GpuMode::RealTime => (
                None,
                Some(self.contrast_pass(ContrastSchedule::VertexStage)?),
            ),
        };
        let window_group = self.vertex_stage(mode)?.1.map(|(_, group)| group);
        let noise = self.tone_binding(&tone, mode)?;

        let bounds = self.mesh.bounds();
        let camera = camera
            .copied()
            .unwrap_or_else(|| Camera::frame(job.camera, bounds.0, bounds.1, width, height));
        let view_proj = view_projection(&camera, bounds);
        let light = match job.render.lighting {
            Lighting::Unlit => Vec4::ZERO,
            Lighting::Lambert { direction, ambient } => {
                direction.normalize_or_zero().extend(ambient)
            }
        };
        let mode_bits = crate::gpu::codes::lighting(&job.render.lighting);
        let perspective = camera.pixel_size_world().is_none();
        let side = self
            .options
            .max_tile
            .clamp(1, self.caps.max_texture_side.max(1));
        let tile_list = tiles(width, height, side);
        let (target_w, target_h) = (width.min(side), height.min(side));
        let bpp = target.bytes_per_pixel();
        let device = self.context.device();

        self.scope.run("setting up the frame", || {
            let lut = view::lut_texture(self, &job.lut, job.render.filter, "gabornorm LUT");
            let lut_view = lut.create_view(&Default::default());
            let texture = |label, format, sample_count, usage| {
                device.create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: wgpu::Extent3d {
                        width: target_w,
                        height: target_h,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
            };
            let resolve = texture(
                "gabornorm colour",
                target.format(),
                1,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            );
            let msaa = (samples > 1).then(|| {
                texture(
                    "gabornorm colour (multisampled)",
                    target.format(),
                    samples,
                    wgpu::TextureUsages::RENDER_ATTACHMENT,
                )
                .create_view(&Default::default())
            });
            let depth = texture(
                "gabornorm depth",
                DEPTH_FORMAT,
                samples,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            )
            .create_view(&Default::default());
            let tile_targets = tile_list
                .iter()
                .map(|&tile| {
                    let params = GpuFrameParams {
                        view_proj: (tile_matrix(width, height, tile) * view_proj)
                            .to_cols_array_2d(),
                        eye: camera.position().extend(perspective as u32 as f32).into(),
                        forward: camera.forward().extend(footprint).into(),
                        light: light.into(),
                        mode: [mode_bits, 0, 0, 0],
                    };
                    let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("gabornorm frame"),
                        contents: bytemuck::bytes_of(&params),
                        usage: wgpu::BufferUsages::UNIFORM,
                    });
                    let bind_group = self.frame_bind_group(&uniform, &lut_view);
                    let readback = TextureReadback::new(device, tile.width, tile.height, bpp);
                    TileTarget {
                        tile,
                        bind_group,
                        readback,
                    }
                })
                .collect();
            let clear = match target {
                Target::Rgb | Target::Heat => {
                    let bg = srgb_to_linear_vec3(job.render.background);
                    wgpu::Color {
                        r: bg.x as f64,
                        g: bg.y as f64,
                        b: bg.z as f64,
                        a: 1.0,
                    }
                }
                Target::Unit => wgpu::Color::TRANSPARENT,
            };
            GpuFrame {
                context: self.context.clone(),
                scope: ErrorScopes::new(device),
                pipeline,
                noise,
                vertices: self.mesh.vertex_buffer().clone(),
                indices: self.mesh.index_buffer().clone(),
                index_count: self.mesh.index_count(),
                contrast,
                contrast_pass: contrast_pass.map(|p| {
                    (
                        p,
                        self.material.bind_group().clone(),
                        self.material.generation(),
                    )
                }),
                window_group,
                resolve,
                msaa,
                depth,
                clear,
                tiles: tile_targets,
                width,
                height,
                target,
                copied: AtomicBool::new(false),
            }
        })
    }
}

struct TileTarget {
    tile: Tile,
    bind_group: wgpu::BindGroup,
    readback: TextureReadback,
}

/// One prepared frame: pipeline, bind groups, targets and readback buffers. Owns (clones
/// of) every GPU object it uses.
pub struct GpuFrame {
    context: GpuContext,
    scope: ErrorScopes,
    pipeline: wgpu::RenderPipeline,
    /// The material bound with this frame's tone (group 0 of the draw).
    noise: MaterialBinding,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    /// The contrast vertex buffer (cached and compute real-time modes).
    contrast: Option<wgpu::Buffer>,
    /// Recorded before the first tile of every submission (the real-time modes), with the
    /// material's own bind group and generation.
    contrast_pass: Option<(Arc<ContrastPass>, wgpu::BindGroup, u64)>,
    /// The window bind group of the vertex-stage surface-window pipeline.
    window_group: Option<wgpu::BindGroup>,
    resolve: wgpu::Texture,
    msaa: Option<wgpu::TextureView>,
    depth: wgpu::TextureView,
    clear: wgpu::Color,
    tiles: Vec<TileTarget>,
    width: u32,
    height: u32,
    target: Target,
    copied: AtomicBool,
}

impl GpuFrame {
    /// Image size in pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Number of tiles the image is drawn in.
    pub fn tile_count(&self) -> usize {
        self.tiles.len()
    }

    /// Draws every tile (clear, draw, MSAA resolve), one submission per tile, and waits for
    /// the device to finish. With `copy`, each tile is also copied into its readback buffer
    /// (a GPU-side copy; [`GpuFrame::read_rgb`] maps them).
    pub fn submit(&self, copy: bool) -> Result<()> {
        let resolve_view = self.resolve.create_view(&Default::default());
        for (index, t) in self.tiles.iter().enumerate() {
            let what = format!(
                "drawing the tile at ({}, {}) of {}x{}",
                t.tile.x, t.tile.y, self.width, self.height
            );
            self.scope.run(&what, || {
                let mut encoder =
                    self.context
                        .device()
                        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                            label: Some("gabornorm frame"),
                        });
                if let Some((pass, noise, generation)) =
                    self.contrast_pass.as_ref().filter(|_| index == 0)
                {
                    pass.encode(&mut encoder, noise, *generation);
                }
                {
                    let (view, resolve_target, store) = match &self.msaa {
                        Some(msaa) => (msaa, Some(&resolve_view), wgpu::StoreOp::Discard),
                        None => (&resolve_view, None, wgpu::StoreOp::Store),
                    };
                    let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                        label: Some("gabornorm noise"),
                        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                            view,
                            depth_slice: None,
                            resolve_target,
                            ops: wgpu::Operations {
                                load: wgpu::LoadOp::Clear(self.clear),
                                store,
                            },
                        })],
                        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                            view: &self.depth,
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
                    pass.set_viewport(
                        0.0,
                        0.0,
                        t.tile.width as f32,
                        t.tile.height as f32,
                        0.0,
                        1.0,
                    );
                    pass.set_scissor_rect(0, 0, t.tile.width, t.tile.height);
                    pass.set_pipeline(&self.pipeline);
                    pass.set_bind_group(0, self.noise.bind_group(), &[]);
                    pass.set_bind_group(1, &t.bind_group, &[]);
                    if let Some(window) = &self.window_group {
                        pass.set_bind_group(shaders::WINDOW_GROUP, window, &[]);
                    }
                    pass.set_vertex_buffer(0, self.vertices.slice(..));
                    if let Some(contrast) = &self.contrast {
                        pass.set_vertex_buffer(1, contrast.slice(..));
                    }
                    pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..self.index_count, 0, 0..1);
                }
                if copy {
                    t.readback.copy_from(&mut encoder, &self.resolve);
                }
                self.context.queue().submit([encoder.finish()]);
            })?;
            self.context.wait(&what)?;
        }
        self.copied.store(copy, Ordering::Release);
        Ok(())
    }

    /// The whole image, tightly packed rows (y down) of `bytes_per_pixel` bytes, from the
    /// readback buffers of the last `submit(true)`.
    fn read_bytes(&self) -> Result<Vec<u8>> {
        if !self.copied.load(Ordering::Acquire) {
            return Err(Error::Gpu(
                "the frame was not submitted with copy = true before reading it back".into(),
            ));
        }
        let bpp = self.target.bytes_per_pixel() as usize;
        let readbacks: Vec<&TextureReadback> = self.tiles.iter().map(|t| &t.readback).collect();
        let tiles = TextureReadback::read_all(&self.context, &readbacks, "reading the frame back")?;
        let row = self.width as usize * bpp;
        let mut out = vec![0u8; row * self.height as usize];
        for (t, bytes) in self.tiles.iter().zip(&tiles) {
            let tile_row = t.tile.width as usize * bpp;
            for (y, src) in bytes.chunks_exact(tile_row).enumerate() {
                let dst_start = (t.tile.y as usize + y) * row + t.tile.x as usize * bpp;
                out[dst_start..dst_start + tile_row].copy_from_slice(src);
            }
        }
        Ok(out)
    }

    /// The colour image (8-bit sRGB) of the last `submit(true)`.
    pub fn read_rgb(&self) -> Result<image::RgbImage> {
        if self.target != Target::Rgb {
            return Err(Error::Gpu("not a colour frame".into()));
        }
        let rgba = self.read_bytes()?;
        let rgb: Vec<u8> = rgba
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        image::RgbImage::from_raw(self.width, self.height, rgb)
            .ok_or_else(|| Error::Gpu("readback size mismatch".into()))
    }

    pub(super) fn read_unit(&self) -> Result<MaskedField> {
        let bytes = self.read_bytes()?;
        let pairs: Vec<f32> = bytemuck::pod_collect_to_vec(&bytes);
        let (values, covered) = pairs
            .chunks_exact(2)
            .map(|p| {
                if p[1] > 0.5 {
                    (p[0], true)
                } else {
                    (0.0, false)
                }
            })
            .unzip();
        Ok(MaskedField {
            field: Field {
                width: self.width as usize,
                height: self.height as usize,
                data: values,
            },
            covered,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::to_pixels;
    use super::*;
    use crate::render::CameraSpec;
    use glam::{Vec2, Vec3};

    #[test]
    fn tile_matrix_keeps_pixel_centres() {
        let (w, h) = (1000, 700);
        let m = view_projection(
            &Camera::frame(CameraSpec::default(), Vec3::splat(-1.0), Vec3::ONE, w, h),
            (Vec3::splat(-1.0), Vec3::ONE),
        );
        let camera = Camera::frame(CameraSpec::default(), Vec3::splat(-1.0), Vec3::ONE, w, h);
        let all = tiles(w, h, 300);
        assert_eq!(all.len(), 4 * 3);
        assert_eq!(
            all.iter().map(|t| t.width * t.height).sum::<u32>(),
            w * h,
            "tiles cover the image once"
        );
        for tile in all {
            let mt = tile_matrix(w, h, tile) * m;
            let (px, py) = (tile.x as f32 + 3.5, tile.y as f32 + 7.5);
            let (o, d) = camera.ray(px, py);
            let (pixel, _) = to_pixels(mt, o + d * 5.0, tile.width, tile.height);
            assert!(
                (pixel - Vec2::new(3.5, 7.5)).length() < 2e-3,
                "{tile:?}: {pixel}"
            );
        }
    }
}
