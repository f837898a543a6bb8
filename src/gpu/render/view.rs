//! A [`GpuRenderer`]'s mesh drawn in an application's own render pass (a window's surface,
//! an editor's viewport), with the same pipelines, shaders and contrast passes as the
//! offline frames: [`GpuView`]. The application owns the device, the encoder, the pass and
//! its targets (colour of any format, depth [`DEPTH_FORMAT`]); the view owns a camera
//! uniform, the LUT and the material bound with the tone. `gabornorm view` is its first
//! client.

use std::collections::HashMap;
use std::sync::Arc;

use glam::Vec4;

use super::{
    DEPTH_FORMAT, GpuFrameParams, GpuMode, GpuRenderer, Interpolation, PipelineKey, Target,
    view_projection,
};
use crate::error::Result;
use crate::gpu::contrast::{ContrastPass, ContrastSchedule};
use crate::gpu::material::MaterialBinding;
use crate::gpu::shaders;
use crate::lut::Lut;
use crate::render::{Camera, Lighting};
use crate::shading::ToneParams;

/// The application's render target: colour format and MSAA sample count (its depth
/// attachment is [`DEPTH_FORMAT`] with the same count).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ViewTarget {
    pub format: wgpu::TextureFormat,
    pub samples: u32,
}

/// What the fragment stage shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ViewShading {
    /// The noise through the LUT, lit (what the offline renderer draws).
    Noise,
    /// The interpolated vertex contrast `C / sigma` as a heat map (0.5 and below at the
    /// bottom of the heat LUT, 1 in the middle, 1.5 and above at the top), lit.
    ContrastHeat,
}

/// The per-mode state of a view: pipeline, contrast source and the window group.
struct Draw {
    pipeline: wgpu::RenderPipeline,
    contrast: Option<wgpu::Buffer>,
    pass: Option<Arc<ContrastPass>>,
    window_group: Option<wgpu::BindGroup>,
}

/// A mesh drawn in the application's render pass: [`GpuView::set_camera`] and
/// [`GpuView::set_tone`] when they change, [`GpuView::record`] before the pass (the
/// real-time modes' contrast work), [`GpuView::draw`] inside it.
pub struct GpuView {
    renderer: Arc<GpuRenderer>,
    target: ViewTarget,
    interpolation: Interpolation,
    uniform: wgpu::Buffer,
    lut: wgpu::Texture,
    frame_group: wgpu::BindGroup,
    heat_group: wgpu::BindGroup,
    tone: ToneParams,
    filter: bool,
    bindings: HashMap<bool, MaterialBinding>,
    draws: HashMap<(GpuMode, ViewShading), Draw>,
}

/// The LUT texture of `lut`: 256 x 1, or its [`crate::lut::LutStack`] (256 x
/// `LUT_BLUR_ROWS`) for `blurred` (filtered) renders.
pub(super) fn lut_texture(
    renderer: &GpuRenderer,
    lut: &Lut,
    blurred: bool,
    label: &str,
) -> wgpu::Texture {
    use wgpu::util::DeviceExt;
    let (rows, texels) = lut_texels(lut, blurred);
    renderer.context.device().create_texture_with_data(
        renderer.context.queue(),
        &wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: crate::lut::LUT_SIZE as u32,
                height: rows,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        bytemuck::cast_slice(&texels),
    )
}

/// The rows and RGBA8 texels of [`lut_texture`].
fn lut_texels(lut: &Lut, blurred: bool) -> (u32, Vec<[u8; 4]>) {
    if blurred {
        (
            crate::lut::LUT_BLUR_ROWS as u32,
            lut.blur_stack().as_rgba8(),
        )
    } else {
        (1, lut.as_rgba8())
    }
}

impl GpuView {
    /// A view of `renderer` for passes with `target`, showing `lut` with `tone`.
    pub fn new(
        renderer: Arc<GpuRenderer>,
        target: ViewTarget,
        lut: &Lut,
        tone: ToneParams,
    ) -> Result<GpuView> {
        let device = renderer.context.device();
        let (uniform, lut_texture, frame_group, heat_group) =
            renderer.scope.run("setting up the view", || {
                let uniform = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("gabornorm view frame"),
                    size: size_of::<GpuFrameParams>() as u64,
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                // The stack, so that the footprint filter can be switched on and off.
                let texture = lut_texture(&renderer, lut, true, "gabornorm view LUT");
                let heat = lut_texture(&renderer, &Lut::heat(), false, "gabornorm heat LUT");
                let frame_group =
                    renderer.frame_bind_group(&uniform, &texture.create_view(&Default::default()));
                let heat_group =
                    renderer.frame_bind_group(&uniform, &heat.create_view(&Default::default()));
                (uniform, texture, frame_group, heat_group)
            })?;
        let interpolation = if target.samples == 1 {
            Interpolation::Center
        } else if renderer.options.sample_shading && renderer.caps.sample_shading {
            Interpolation::Sample
        } else {
            Interpolation::Centroid
        };
        let mut view = GpuView {
            renderer,
            target,
            interpolation,
            uniform,
            lut: lut_texture,
            frame_group,
            heat_group,
            tone,
            filter: false,
            bindings: HashMap::new(),
            draws: HashMap::new(),
        };
        view.set_tone(tone)?;
        Ok(view)
    }

    /// The renderer drawn.
    pub fn renderer(&self) -> &Arc<GpuRenderer> {
        &self.renderer
    }

    /// The target the pipelines are built for.
    pub fn target(&self) -> ViewTarget {
        self.target
    }

    /// Points the view through `camera` (its size is the viewport's), lit by `lighting`.
    pub fn set_camera(&self, camera: &Camera, lighting: Lighting) {
        let bounds = self.renderer.mesh.bounds();
        let light = match lighting {
            Lighting::Unlit => Vec4::ZERO,
            Lighting::Lambert { direction, ambient } => {
                direction.normalize_or_zero().extend(ambient)
            }
        };
        let mode = crate::gpu::codes::lighting(&lighting);
        let perspective = camera.pixel_size_world().is_none();
        let params = GpuFrameParams {
            view_proj: view_projection(camera, bounds).to_cols_array_2d(),
            eye: camera.position().extend(perspective as u32 as f32).into(),
            forward: camera
                .forward()
                .extend(super::footprint_scale(
                    self.filter,
                    self.target.samples,
                    self.interpolation,
                ))
                .into(),
            light: light.into(),
            mode: [mode, 0, 0, 0],
        };
        self.renderer
            .context
            .queue()
            .write_buffer(&self.uniform, 0, bytemuck::bytes_of(&params));
    }

    /// Filters the noise by each sample's footprint (`RenderSettings::filter`), from the next
    /// [`GpuView::set_camera`] on.
    pub fn set_filter(&mut self, filter: bool) {
        self.filter = filter;
    }

    /// Replaces the colour LUT.
    pub fn set_lut(&self, lut: &Lut) {
        let (rows, texels) = lut_texels(lut, true);
        self.renderer.context.queue().write_texture(
            self.lut.as_image_copy(),
            bytemuck::cast_slice(&texels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * crate::lut::LUT_SIZE as u32),
                rows_per_image: Some(rows),
            },
            self.lut.size(),
        );
    }

    /// Sets the target contrast and the contrast floor.
    pub fn set_tone(&mut self, tone: ToneParams) -> Result<()> {
        tone.validate()?;
        self.tone = tone;
        self.bindings.clear();
        for mode in [GpuMode::Raw, GpuMode::Cached] {
            let binding = self.renderer.tone_binding(&tone, mode)?;
            self.bindings.insert(mode == GpuMode::Raw, binding);
        }
        Ok(())
    }

    /// Builds what drawing `mode` with `shading` needs (pipeline, contrast source), once;
    /// [`GpuView::draw`] calls it, an application may call it ahead to keep the first frame
    /// short. The cached mode computes its contrast here (submitted and waited for).
    pub fn prepare(&mut self, mode: GpuMode, shading: ViewShading) -> Result<()> {
        let mode = self.renderer.effective_mode(mode);
        if self.draws.contains_key(&(mode, shading)) {
            return Ok(());
        }
        let renderer = &self.renderer;
        let target = match shading {
            ViewShading::Noise => Target::Rgb,
            ViewShading::ContrastHeat => Target::Heat,
        };
        let pipeline = renderer.pipeline(PipelineKey {
            mode,
            target,
            format: self.target.format,
            samples: self.target.samples,
            interpolation: self.interpolation,
        })?;
        let (contrast, pass) = match mode {
            GpuMode::Raw => (None, None),
            GpuMode::Cached => (Some(renderer.cached_buffer()?), None),
            GpuMode::RealTimeCompute => {
                let pass = renderer.contrast_pass(ContrastSchedule::EveryFrame)?;
                (Some(pass.contrast_buffer().clone()), Some(pass))
            }
            GpuMode::Progressive => {
                let pass = renderer.contrast_pass(ContrastSchedule::Progressive)?;
                (Some(pass.contrast_buffer().clone()), Some(pass))
            }
            GpuMode::RealTime => (
                None,
                Some(renderer.contrast_pass(ContrastSchedule::VertexStage)?),
            ),
        };
        let window_group = renderer.vertex_stage(mode)?.1.map(|(_, group)| group);
        self.draws.insert(
            (mode, shading),
            Draw {
                pipeline,
                contrast,
                pass,
                window_group,
            },
        );
        Ok(())
    }

    /// Records this frame's contrast work for the modes it will draw (the real-time modes
    /// estimate every frame, the progressive one takes its next pass until converged; the
    /// cached one records nothing) into `encoder`, before the render pass. Returns whether
    /// anything was recorded.
    pub fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        modes: &[GpuMode],
    ) -> Result<bool> {
        let mut recorded = false;
        let mut seen = Vec::new();
        for &mode in modes {
            let mode = self.renderer.effective_mode(mode);
            if seen.contains(&mode) {
                continue;
            }
            seen.push(mode);
            self.prepare(mode, ViewShading::Noise)?;
            if let Some(pass) = self
                .draws
                .get(&(mode, ViewShading::Noise))
                .and_then(|d| d.pass.as_ref())
            {
                recorded |= pass.record(encoder, &self.renderer.material);
            }
        }
        Ok(recorded)
    }

    /// `(done, total)` contrast passes of the progressive mode ([`GpuMode::Progressive`]):
    /// "refining done/total" until they are equal; `None` for the other modes or before
    /// the mode was prepared.
    pub fn progress(&self, mode: GpuMode) -> Option<(u32, u32)> {
        let mode = self.renderer.effective_mode(mode);
        let draw = self.draws.get(&(mode, ViewShading::Noise))?;
        match mode {
            GpuMode::Progressive => draw
                .pass
                .as_ref()
                .map(|pass| pass.progress(&self.renderer.material)),
            _ => None,
        }
    }

    /// Draws the mesh in `mode` with `shading` into `pass` (its viewport and scissor are the
    /// caller's). [`GpuView::prepare`] must have been called for them (it is by
    /// [`GpuView::record`] for the noise shading); otherwise nothing is drawn and `false` is
    /// returned.
    pub fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        mode: GpuMode,
        shading: ViewShading,
    ) -> bool {
        let mode = self.renderer.effective_mode(mode);
        let Some(draw) = self.draws.get(&(mode, shading)) else {
            return false;
        };
        let Some(binding) = self.bindings.get(&(mode == GpuMode::Raw)) else {
            return false;
        };
        let mesh = &self.renderer.mesh;
        pass.set_pipeline(&draw.pipeline);
        pass.set_bind_group(0, binding.bind_group(), &[]);
        let frame = match shading {
            ViewShading::Noise => &self.frame_group,
            ViewShading::ContrastHeat => &self.heat_group,
        };
        pass.set_bind_group(1, frame, &[]);
        if let Some(window) = &draw.window_group {
            pass.set_bind_group(shaders::WINDOW_GROUP, window, &[]);
        }
        pass.set_vertex_buffer(0, mesh.vertex_buffer().slice(..));
        if let Some(contrast) = &draw.contrast {
            pass.set_vertex_buffer(1, contrast.slice(..));
        }
        pass.set_index_buffer(mesh.index_buffer().slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..mesh.index_count(), 0, 0..1);
        true
    }

    /// The depth format of the passes this view draws in.
    pub const DEPTH_FORMAT: wgpu::TextureFormat = DEPTH_FORMAT;
}
