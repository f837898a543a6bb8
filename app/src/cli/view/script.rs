//! The scripted run and the screenshots: `--then-open` and `--then-load-preset` once the
//! mesh is shown, the `--frames` counted and timed once everything is loaded and their
//! times printed, and the screenshot (`--screenshot`, the S key, the controls' button)
//! drawn again into a texture and written as a PNG.

use std::path::{Path, PathBuf};
use std::time::Instant;

use gabornorm::gpu::{GpuContext, TextureReadback};
use gabornorm::{Error, Result};

use super::{Gfx, ViewArgs};

/// What the command line scripts, and the screenshots asked for.
pub(super) struct Script {
    then_open: Option<PathBuf>,
    then_load_preset: Option<PathBuf>,
    /// The scripted frames still to draw (`None`: not scripted).
    frames_left: Option<u32>,
    /// The scripted frames' times.
    frame_ms: Vec<f32>,
    /// `--screenshot`.
    screenshot: Option<PathBuf>,
    /// The S key asked for a screenshot.
    pub(super) screenshot_requested: bool,
    screenshot_count: u32,
}

impl Script {
    pub(super) fn new(args: &ViewArgs) -> Script {
        Script {
            then_open: args.then_open.clone(),
            then_load_preset: args.then_load_preset.clone(),
            frames_left: args.frames,
            frame_ms: Vec::new(),
            screenshot: args.screenshot.clone(),
            screenshot_requested: false,
            screenshot_count: 0,
        }
    }

    /// `--frames` was given.
    pub(super) fn scripted(&self) -> bool {
        self.frames_left.is_some()
    }

    /// `--then-open`'s file, once the mesh is shown and nothing is pending (`ready`).
    pub(super) fn then_open(&mut self, ready: bool) -> Option<PathBuf> {
        if ready { self.then_open.take() } else { None }
    }

    /// `--then-load-preset`'s file, once the mesh is shown, nothing is pending (`ready`)
    /// and `--then-open` is done.
    pub(super) fn then_load_preset(&mut self, ready: bool) -> Option<PathBuf> {
        if ready && self.then_open.is_none() {
            self.then_load_preset.take()
        } else {
            None
        }
    }

    /// The S key's request, taken.
    pub(super) fn take_screenshot_request(&mut self) -> bool {
        std::mem::take(&mut self.screenshot_requested)
    }
}

impl Gfx {
    /// After a frame (started at `started`) is presented: the screenshot if `screenshot`,
    /// and the scripted frames, counted once the mesh is shown and nothing is pending or
    /// scripted to load. `Ok(false)`: the scripted frames are done (the last one written to
    /// `--screenshot` if given, their times printed).
    pub(super) fn finish_frame(
        &mut self,
        paint_jobs: &[egui::ClippedPrimitive],
        screen: &egui_wgpu::ScreenDescriptor,
        screenshot: bool,
        started: Instant,
    ) -> Result<bool> {
        let ready = self.content.ready()
            && self.script.then_open.is_none()
            && self.script.then_load_preset.is_none();
        if screenshot && self.content.shown.is_some() {
            self.screenshot(paint_jobs, screen)?;
        }
        if let Some(left) = self.script.frames_left
            && ready
        {
            self.script
                .frame_ms
                .push((Instant::now() - started).as_secs_f32() * 1e3);
            if left <= 1 {
                if self.script.screenshot.is_some() {
                    self.screenshot(paint_jobs, screen)?;
                }
                self.report_frames();
                return Ok(false);
            }
            self.script.frames_left = Some(left - 1);
        }
        Ok(true)
    }

    /// Draws the frame again into a texture and writes it as a PNG (`--screenshot`, or
    /// `gabornorm-view-N.png` in the current folder).
    fn screenshot(
        &mut self,
        paint_jobs: &[egui::ClippedPrimitive],
        screen: &egui_wgpu::ScreenDescriptor,
    ) -> Result<()> {
        let path = match &self.script.screenshot {
            Some(path) => path.clone(),
            None => {
                self.script.screenshot_count += 1;
                PathBuf::from(format!(
                    "gabornorm-view-{}.png",
                    self.script.screenshot_count
                ))
            }
        };
        let display = &self.display;
        let (width, height) = (display.config.width, display.config.height);
        let texture = display.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("gabornorm screenshot"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: display.config.format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[display.config.format.add_srgb_suffix()],
        });
        self.draw(&texture, paint_jobs, screen, false)?;
        let image = read_texture(&self.display.context, &texture, self.display.config.format)?;
        write_screenshot(&path, &image)?;
        crate::say!("wrote {}", path.display());
        self.content.message = Some(format!("wrote {}", path.display()));
        Ok(())
    }

    /// Prints the scripted frames' times (the benchmark reads this line).
    fn report_frames(&self) {
        let mut sorted = self.script.frame_ms.clone();
        sorted.sort_by(f32::total_cmp);
        let mean = sorted.iter().sum::<f32>() / sorted.len().max(1) as f32;
        let median = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
        crate::say!(
            "frames: {} at {}x{}, mean {mean:.2} ms, median {median:.2} ms, mode {}",
            sorted.len(),
            self.display.config.width,
            self.display.config.height,
            self.stats().mode
        );
    }
}

/// The texture's pixels as RGB (BGRA formats swapped).
fn read_texture(
    context: &GpuContext,
    texture: &wgpu::Texture,
    format: wgpu::TextureFormat,
) -> Result<image::RgbImage> {
    let (width, height) = (texture.width(), texture.height());
    let readback = TextureReadback::new(context.device(), width, height, 4);
    let mut encoder = context.device().create_command_encoder(&Default::default());
    readback.copy_from(&mut encoder, texture);
    context.queue().submit([encoder.finish()]);
    let bytes = readback.read(context, "reading the screenshot back")?;
    let bgra = matches!(
        format,
        wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
    );
    let mut rgb = Vec::with_capacity((width * height * 3) as usize);
    for p in bytes.chunks_exact(4) {
        if bgra {
            rgb.extend_from_slice(&[p[2], p[1], p[0]]);
        } else {
            rgb.extend_from_slice(&[p[0], p[1], p[2]]);
        }
    }
    image::RgbImage::from_raw(width, height, rgb)
        .ok_or_else(|| Error::Gpu("screenshot size mismatch".into()))
}

fn write_screenshot(path: &Path, image: &image::RgbImage) -> Result<()> {
    gabornorm::image_io::write_rgb8(path, image)
}
