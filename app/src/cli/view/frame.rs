//! One frame of the viewer: the device's errors and the worker's reports taken, the
//! controls' pass and their actions applied, the frame recorded (the contrast work, the
//! mesh pass with its overlays, the UI pass) and presented, and the numbers the controls
//! show.

use std::time::Instant;

use gabornorm::colour::srgb_to_linear_vec3;
use gabornorm::gpu::view_projection;
use gabornorm::gpu::{GpuMode, ViewShading};
use gabornorm::render::CameraSpec;
use gabornorm::{Error, Result};

use super::orbit::Orbit;
use super::ui::Stats;
use super::{Gfx, camera_spec, timing};

impl Gfx {
    /// One frame. `Ok(false)`: the scripted frames are done.
    pub(super) fn frame(&mut self) -> Result<bool> {
        if let Some(message) = self.display.take_gpu_error() {
            if message.contains("device was lost") {
                return Err(Error::Gpu(message));
            }
            self.content.message = Some(message);
        }
        self.content
            .take_reports(&mut self.display, &mut self.timing)?;
        if let Some(path) = self.script.then_open(self.content.ready()) {
            self.content.open(path);
        }

        // The controls.
        let before = self.content.look.clone();
        let vertex_stage_before = self.content.switches.vertex_stage;
        let stats = self.stats();
        let status = self
            .content
            .worker
            .status
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone();
        let scripted_preset = self.script.then_load_preset(self.content.ready());
        let pass = self.controls.run(
            &self.display.window,
            self.display.config.width,
            &mut self.content,
            &stats,
            &status,
        );
        let (output, mut actions) = (pass.output, pass.actions);
        if actions.load_preset.is_none() {
            actions.load_preset = scripted_preset;
        }
        if let Some(path) = actions.open.or(pass.picked) {
            self.content.open(path);
        }
        if let Some(path) = actions.load_preset.take() {
            match crate::cli::preset::read(&path, self.content.external_files) {
                Ok(look) => {
                    self.controls.panel.show_look(&look);
                    self.content.look = look;
                }
                Err(e) => {
                    // On stderr too, as a failed `--then-open` is: a scripted run says why.
                    log::error!("{e}");
                    self.content.message = Some(e.to_string());
                }
            }
        }
        if actions.reset_view {
            self.input.orbit = Orbit::new(camera_spec(&self.content.look));
        }
        self.content.apply_look(
            &before,
            vertex_stage_before,
            &mut self.display,
            &mut self.input.orbit,
        )?;
        if let Some(path) = actions.save_preset {
            let mut look = self.content.look.clone();
            if let CameraSpec::Orbit {
                yaw_deg, pitch_deg, ..
            } = self.input.orbit.spec
            {
                (look.yaw, look.pitch) = (yaw_deg, pitch_deg);
            }
            match crate::cli::preset::write(&path, &look) {
                Ok(()) => self.content.message = Some(format!("saved {}", path.display())),
                Err(e) => self.content.message = Some(e.to_string()),
            }
        }
        let screenshot = actions.screenshot || self.script.take_screenshot_request();

        let paint_jobs = self
            .controls
            .egui
            .tessellate(output.shapes, output.pixels_per_point);
        for (id, deltas) in &output.textures_delta.set {
            for delta in deltas {
                self.controls.renderer.update_texture(
                    &self.display.device,
                    &self.display.queue,
                    *id,
                    delta,
                );
            }
        }
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [self.display.config.width, self.display.config.height],
            pixels_per_point: output.pixels_per_point,
        };

        let Some(surface_texture) = self.display.surface_texture()? else {
            return Ok(true);
        };
        let started = Instant::now();
        let timed = self.draw(&surface_texture.texture, &paint_jobs, &screen, true)?;
        self.display.present(surface_texture);
        for id in &output.textures_delta.free {
            self.controls.renderer.free_texture(id);
        }
        if let Some(timer) = &mut self.timing.timer {
            timer.after_submit(timed);
        }
        // Scripted frames wait for the GPU so that each frame time is the whole frame's.
        let scripted = self.script.scripted();
        if scripted {
            let _ = self
                .display
                .device
                .poll(wgpu::PollType::wait_indefinitely());
        } else {
            let _ = self.display.device.poll(wgpu::PollType::Poll);
        }
        self.timing.frame_done();
        self.finish_frame(&paint_jobs, &screen, screenshot, started)
    }

    pub(super) fn stats(&self) -> Stats {
        let (vertices, triangles, added, samples) =
            self.content.shown.as_ref().map_or((0, 0, 0, 0), |s| {
                (
                    s.built.renderer.mesh().vertex_count(),
                    s.built.renderer.mesh().index_count() / 3,
                    s.built.triangles_added,
                    s.overlays.sample_count(),
                )
            });
        let (parts, source) = match &self.timing.timer {
            Some(timer) => (
                timing::PARTS
                    .iter()
                    .zip(timer.last)
                    .map(|(name, ms)| (*name, ms))
                    .collect(),
                if timer.inside_encoders {
                    "timestamp queries"
                } else {
                    "timestamp queries; contrast not timed"
                },
            ),
            None => (Vec::new(), "no timestamp queries: frame time is CPU-side"),
        };
        let mode = match self.content.shown.as_ref() {
            Some(s) => {
                let mode = s
                    .built
                    .renderer
                    .effective_mode(self.content.normalized_mode());
                let name = match mode {
                    GpuMode::Raw => "raw",
                    GpuMode::RealTime => "real time (vertex stage, every frame)",
                    GpuMode::RealTimeCompute => "real time (compute, every frame)",
                    GpuMode::Cached => "cached (refined)",
                    GpuMode::Progressive => "progressive",
                };
                let name = match s.view.progress(mode) {
                    Some((done, total)) if done < total => format!("refining {done}/{total}"),
                    Some((_, total)) => format!("refined ({total} passes)"),
                    None => name.to_string(),
                };
                format!("{name}, {} MSAA", self.display.samples)
            }
            None => "loading".into(),
        };
        Stats {
            fps: self.timing.fps,
            frame_ms: 1e3 / self.timing.fps.max(1e-3),
            parts,
            timing_source: source,
            vertices,
            triangles,
            added,
            samples,
            mode,
            adapter: self.display.context.describe(),
        }
    }

    /// Records and submits one frame into `texture` (the surface's, or the screenshot's;
    /// the mesh through its sRGB view, the UI through its own format); returns which parts
    /// were timed. `timed`: a presented frame, whose contrast work is recorded; otherwise the
    /// screenshot's redraw of the last one.
    pub(super) fn draw(
        &mut self,
        texture: &wgpu::Texture,
        paint_jobs: &[egui::ClippedPrimitive],
        screen: &egui_wgpu::ScreenDescriptor,
        timed: bool,
    ) -> Result<[bool; 3]> {
        let mut encoder =
            self.display
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("gabornorm view frame"),
                });
        let timer = self.timing.timer.as_ref().filter(|_| timed);
        let target = &texture.create_view(&wgpu::TextureViewDescriptor {
            format: Some(texture.format().add_srgb_suffix()),
            ..Default::default()
        });
        let ui_target = &texture.create_view(&Default::default());
        let (width, height) = (self.display.config.width, self.display.config.height);
        // The 3D view: the window right of the side panel.
        let (left, view_width) = self.controls.view_columns(width);
        let normalized = self.content.normalized_mode();
        let split = self
            .content
            .switches
            .split
            .filter(|_| self.content.shown.is_some());
        let shading = if self.content.switches.heat && normalized != GpuMode::Raw {
            ViewShading::ContrastHeat
        } else {
            ViewShading::Noise
        };
        let lighting = self
            .content
            .look
            .job()
            .map(|j| j.render.lighting)
            .unwrap_or_default();
        let mut contrast_timed = false;
        if let Some(shown) = &mut self.content.shown {
            let bounds = shown.built.renderer.mesh().bounds();
            let camera = self.input.orbit.camera(bounds, view_width, height);
            shown.view.set_filter(self.content.look.filter);
            shown.view.set_camera(&camera, lighting);
            shown.overlays.set_camera(
                &self.display.queue,
                view_projection(&camera, bounds),
                view_width,
                height,
            );
            let modes: Vec<GpuMode> = match split {
                Some(_) => vec![GpuMode::Raw, normalized],
                None => vec![normalized],
            };
            shown.view.prepare(normalized, shading)?;
            if let Some(t) = timer {
                t.write(&mut encoder, 0);
            }
            // A screenshot draws the presented frame again: the progressive passes must not
            // advance there (every other mode's contrast buffer still holds this frame's).
            if timed {
                contrast_timed = shown.view.record(&mut encoder, &modes)?;
            } else {
                for &mode in &modes {
                    shown.view.prepare(mode, ViewShading::Noise)?;
                }
            }
            if let Some(t) = timer {
                t.write(&mut encoder, 1);
            }
        }
        let background =
            srgb_to_linear_vec3(gabornorm::render::RenderSettings::default().background);
        {
            let (view, resolve_target) = match &self.display.msaa {
                Some(msaa) => (msaa, Some(target)),
                None => (target, None),
            };
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("gabornorm view mesh"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target,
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
                    view: &self.display.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: timer.map(|t| t.pass_writes(1)),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if let Some(shown) = &self.content.shown {
                pass.set_viewport(left as f32, 0.0, view_width as f32, height as f32, 0.0, 1.0);
                pass.set_scissor_rect(left, 0, view_width, height);
                match split {
                    Some(s) => {
                        let x = ((s * view_width as f32) as u32)
                            .clamp(1, view_width.saturating_sub(1).max(1));
                        pass.set_scissor_rect(left, 0, x, height);
                        shown.view.draw(&mut pass, GpuMode::Raw, ViewShading::Noise);
                        pass.set_scissor_rect(left + x, 0, view_width - x, height);
                        shown.view.draw(&mut pass, normalized, shading);
                        pass.set_scissor_rect(left, 0, view_width, height);
                    }
                    None => {
                        shown.view.draw(&mut pass, normalized, shading);
                    }
                }
                if self.content.switches.wire {
                    shown
                        .overlays
                        .draw_wire(&mut pass, shown.built.renderer.mesh());
                }
                if self.content.switches.samples {
                    shown.overlays.draw_samples(&mut pass);
                }
            }
        }
        let ui_commands = self.controls.renderer.update_buffers(
            &self.display.device,
            &self.display.queue,
            &mut encoder,
            paint_jobs,
            screen,
        );
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("gabornorm view UI"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: ui_target,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Load,
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: timer.map(|t| t.pass_writes(2)),
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime();
            self.controls.renderer.render(&mut pass, paint_jobs, screen);
        }
        if let Some(t) = timer {
            t.resolve(&mut encoder);
        }
        self.display
            .queue
            .submit(ui_commands.into_iter().chain([encoder.finish()]));
        Ok([
            contrast_timed && timer.is_some_and(|t| t.inside_encoders),
            timer.is_some(),
            timer.is_some() && !paint_jobs.is_empty(),
        ])
    }
}
