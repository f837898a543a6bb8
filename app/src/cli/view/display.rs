//! The window and what draws into it: the surface and its configuration, the device and
//! queue (with the library's [`GpuContext`] on them, and the sink of the device's own
//! errors), and the depth and multisampled targets of the mesh pass; resizing, the surface's
//! texture of each frame, presenting it, and the targets' creation.

use std::sync::{Arc, Mutex};

use gabornorm::gpu::DEPTH_FORMAT;
use gabornorm::gpu::{GpuContext, ViewTarget};
use gabornorm::{Error, Result};
use winit::event_loop::ActiveEventLoop;
use winit::window::Window;

use super::{NO_DISPLAY, ViewArgs};

/// The window, its surface, the device and the mesh pass's targets.
pub(super) struct Display {
    pub(super) window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    pub(super) config: wgpu::SurfaceConfiguration,
    pub(super) device: wgpu::Device,
    pub(super) queue: wgpu::Queue,
    pub(super) context: GpuContext,
    pub(super) depth: wgpu::TextureView,
    pub(super) msaa: Option<wgpu::TextureView>,
    pub(super) samples: u32,
    /// The device's uncaptured error or loss, not shown yet.
    gpu_error: Arc<Mutex<Option<String>>>,
}

fn depth_and_msaa(
    device: &wgpu::Device,
    config: &wgpu::SurfaceConfiguration,
    samples: u32,
) -> (wgpu::TextureView, Option<wgpu::TextureView>) {
    let texture = |format, samples| {
        device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some("gabornorm view target"),
                size: wgpu::Extent3d {
                    width: config.width.max(1),
                    height: config.height.max(1),
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats: &[],
            })
            .create_view(&Default::default())
    };
    let depth = texture(DEPTH_FORMAT, samples);
    let msaa = (samples > 1).then(|| texture(config.format.add_srgb_suffix(), samples));
    (depth, msaa)
}

impl Display {
    /// Opens the window, its device and its surface (configured), with single-sampled
    /// targets.
    pub(super) fn new(event_loop: &ActiveEventLoop, args: &ViewArgs) -> Result<Display> {
        let size = args.look.size;
        let attributes = Window::default_attributes()
            .with_title(format!("gabornorm view {}", args.mesh.display()))
            .with_inner_size(winit::dpi::PhysicalSize::new(size.width, size.height));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .map_err(|e| Error::Display(format!("{NO_DISPLAY} ({e})")))?,
        );
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(
                Box::new(event_loop.owned_display_handle()),
            ));
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| Error::Gpu(format!("cannot present to the window: {e}")))?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            compatible_surface: Some(&surface),
            ..Default::default()
        }))
        .map_err(|e| Error::Gpu(format!("no adapter can present to the window: {e}")))?;
        let wanted =
            wgpu::Features::TIMESTAMP_QUERY | wgpu::Features::TIMESTAMP_QUERY_INSIDE_ENCODERS;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("gabornorm view"),
            required_features: adapter.features() & wanted,
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| Error::Gpu(format!("cannot open {}: {e}", adapter.get_info().name)))?;
        // wgpu's default handler panics on an uncaptured error; the viewer shows it instead.
        let gpu_error = Arc::new(Mutex::new(None));
        let sink = gpu_error.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            log::error!("GPU: {e}");
            *sink.lock().unwrap_or_else(|p| p.into_inner()) = Some(format!("GPU: {e}"));
        }));
        let lost = gpu_error.clone();
        device.set_device_lost_callback(move |reason, message| {
            *lost.lock().unwrap_or_else(|p| p.into_inner()) =
                Some(format!("the GPU device was lost ({reason:?}): {message}"));
        });
        let context = GpuContext::from_adapter(&adapter, &device, &queue)?;
        let caps = surface.get_capabilities(&adapter);
        // The surface is configured in its non-sRGB format, which egui expects, with the sRGB
        // view the mesh pass draws through (it writes linear light, encoded on store).
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| f.is_srgb())
            .or(caps.formats.first().copied())
            .ok_or_else(|| Error::Gpu("the window's surface offers no format".into()))?;
        let ui_format = format.remove_srgb_suffix();
        let inner = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format: ui_format,
            width: inner.width.max(1),
            height: inner.height.max(1),
            present_mode: if args.frames.is_some() {
                wgpu::PresentMode::AutoNoVsync
            } else {
                wgpu::PresentMode::AutoVsync
            },
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![format],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&device, &config);
        let (depth, msaa) = depth_and_msaa(&device, &config, 1);
        Ok(Display {
            window,
            surface,
            config,
            device,
            queue,
            context,
            depth,
            msaa,
            samples: 1,
            gpu_error,
        })
    }

    pub(super) fn resize(&mut self, width: u32, height: u32) {
        if width == 0 || height == 0 {
            return;
        }
        self.config.width = width;
        self.config.height = height;
        self.surface.configure(&self.device, &self.config);
        (self.depth, self.msaa) = depth_and_msaa(&self.device, &self.config, self.samples);
    }

    /// New depth and multisampled targets with `samples` samples.
    pub(super) fn set_samples(&mut self, samples: u32) {
        self.samples = samples;
        (self.depth, self.msaa) = depth_and_msaa(&self.device, &self.config, samples);
    }

    /// The target a [`gabornorm::gpu::GpuView`] draws into here: the surface's sRGB view,
    /// `samples` samples.
    pub(super) fn view_target(&self, samples: u32) -> ViewTarget {
        ViewTarget {
            format: self.config.format.add_srgb_suffix(),
            samples,
        }
    }

    /// The device's error since the last call (an uncaptured error, or the device's loss).
    pub(super) fn take_gpu_error(&self) -> Option<String> {
        self.gpu_error
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()
    }

    /// The surface's texture for this frame; `None`: no frame now (the surface was
    /// outdated and is configured again, or it timed out or is occluded).
    pub(super) fn surface_texture(&self) -> Result<Option<wgpu::SurfaceTexture>> {
        match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => Ok(Some(t)),
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.device, &self.config);
                Ok(None)
            }
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                Ok(None)
            }
            other => Err(Error::Gpu(format!(
                "the window's surface failed: {other:?}"
            ))),
        }
    }

    pub(super) fn present(&self, texture: wgpu::SurfaceTexture) {
        self.window.pre_present_notify();
        self.queue.present(texture);
    }
}
