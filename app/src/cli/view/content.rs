//! What the window shows and how: the look the controls edit (and the one the renderer was
//! built for), the viewer's switches, the background worker and the renderer on screen, and
//! the one-line message; opening a file, taking the worker's reports, applying a changed
//! look.

use std::path::PathBuf;

use gabornorm::contrast::surface::Gather;
use gabornorm::gpu::{GpuContext, GpuMode, GpuView};
use gabornorm::lut::Lut;
use gabornorm::shading::ToneParams;
use gabornorm::{Error, Result};

use super::display::Display;
use super::orbit::Orbit;
use super::overlay::Overlays;
use super::scene::{Built, Report, Request, Worker};
use super::timing::FrameTiming;
use super::ui::Switches;
use super::{OverlayArg, ViewArgs, camera_spec};
use crate::cli::render::{LookArgs, NormalizeArg};

/// What is on screen: the renderer's view and overlays.
pub(super) struct Shown {
    pub(super) built: Built,
    pub(super) view: GpuView,
    pub(super) overlays: Overlays,
}

/// The look and the mesh: what is shown, what is being built, what the controls edit.
pub(super) struct Content {
    pub(super) worker: Worker,
    pub(super) shown: Option<Shown>,
    pub(super) look: LookArgs,
    /// The look the renderer on screen (or being built) was made for.
    built_look: LookArgs,
    pub(super) switches: Switches,
    generation: u64,
    /// A worker request not answered yet.
    waiting: Option<u64>,
    pub(super) message: Option<String>,
    /// Where a glTF file's and a preset's files may be read from.
    pub(super) external_files: gabornorm::mesh::ExternalFiles,
}

/// Where the surface window gathers.
fn gather(vertex_stage: bool) -> Gather {
    if vertex_stage {
        Gather::EveryVertex
    } else {
        Gather::Auto
    }
}

/// The look with the settings a frame applies directly (tone, LUT, normalization, camera,
/// lighting, footprint filter, supersampling, size) at their defaults: two looks with the same key share a
/// renderer.
fn rebuild_key(look: &LookArgs) -> LookArgs {
    let mut key = look.clone();
    key.normalize = NormalizeArg::Vertex;
    key.lut = String::new();
    key.noise.target_contrast = 0.0;
    key.noise.min_contrast = 0.0;
    key.noise.noise_output = crate::cli::render::OutputArg::Value;
    key.noise.phase_profile = crate::cli::render::ProfileArg::Sine;
    key.unlit = false;
    key.filter = false;
    key.yaw = 0.0;
    key.pitch = 0.0;
    key.fov = 1.0;
    key.camera = crate::cli::render::CameraArg::Orbit;
    key.supersampling = 1;
    key.size = crate::cli::Size::square(1);
    key
}

impl Content {
    /// The command line's look and switches; the worker starts on its mesh.
    pub(super) fn new(args: &ViewArgs, context: &GpuContext) -> Content {
        let options = args.external_files.load_options();
        let worker = Worker::start(context.clone(), options);
        worker.request(Request {
            generation: 0,
            file: Some(args.mesh.clone()),
            look: args.look.clone(),
            gather: gather(args.vertex_stage),
        });
        let switches = Switches {
            split: args.split,
            heat: args.overlay.contains(&OverlayArg::Heat),
            wire: args.overlay.contains(&OverlayArg::Wire),
            samples: args.overlay.contains(&OverlayArg::Samples),
            vertex_stage: args.vertex_stage,
        };
        Content {
            worker,
            shown: None,
            look: args.look.clone(),
            built_look: args.look.clone(),
            switches,
            generation: 0,
            waiting: Some(0),
            external_files: args.external_files.policy(),
            message: None,
        }
    }

    /// A mesh is on screen and no worker request is pending.
    pub(super) fn ready(&self) -> bool {
        self.shown.is_some() && self.waiting.is_none()
    }

    /// Loads `path` in the background; the mesh on screen stays until it is ready (or
    /// stays for good when it fails).
    pub(super) fn open(&mut self, path: PathBuf) {
        self.generation += 1;
        self.waiting = Some(self.generation);
        self.message = None;
        self.worker.request(Request {
            generation: self.generation,
            file: Some(path),
            look: self.look.clone(),
            gather: gather(self.switches.vertex_stage),
        });
    }

    /// The mode the normalized side draws in: 1 pass is the real-time estimate every
    /// frame, more are refined one per frame after each change until converged.
    pub(super) fn normalized_mode(&self) -> GpuMode {
        match (self.look.normalize, self.look.noise.iterations) {
            (NormalizeArg::None, _) => GpuMode::Raw,
            (_, 1) => GpuMode::RealTime,
            _ => GpuMode::Progressive,
        }
    }

    fn tone(&self) -> ToneParams {
        self.look.noise.tone()
    }

    /// Takes the worker's reports: a built renderer goes on screen (with the targets of
    /// its sample count, in the window titled after its file, the recent frame times
    /// forgotten); a failure is shown and the current mesh stays.
    pub(super) fn take_reports(
        &mut self,
        display: &mut Display,
        timing: &mut FrameTiming,
    ) -> Result<()> {
        while let Some(report) = self.worker.poll() {
            match report {
                Report::Built(built) => {
                    if self.waiting == Some(built.generation) {
                        self.waiting = None;
                    }
                    log::info!(
                        "{}: ready in {:.2} s ({} vertices)",
                        built.path.display(),
                        built.seconds,
                        built.renderer.mesh().vertex_count()
                    );
                    let samples = built.renderer.sample_count(self.look.supersampling);
                    let target = display.view_target(samples);
                    let lut = Lut::parse(&self.look.lut).unwrap_or_else(|_| Lut::gray());
                    let view = GpuView::new(built.renderer.clone(), target, &lut, self.tone())?;
                    let overlays =
                        Overlays::new(&display.device, &built.renderer, &built.edges, target);
                    if samples != display.samples {
                        display.set_samples(samples);
                    }
                    display
                        .window
                        .set_title(&format!("gabornorm view {}", built.path.display()));
                    timing.forget_recent();
                    self.shown = Some(Shown {
                        built: *built,
                        view,
                        overlays,
                    });
                }
                Report::Failed {
                    generation,
                    message,
                } => {
                    if self.waiting == Some(generation) {
                        self.waiting = None;
                    }
                    log::error!("{message}");
                    if self.shown.is_none() {
                        // Nothing to keep showing: the first mesh failed.
                        return Err(Error::param(message));
                    }
                    self.message = Some(message);
                }
            }
        }
        Ok(())
    }

    /// Applies what changed in the look since `before`: the frame's own settings at once
    /// (the camera to `orbit`, the sample count to the display's targets), the rest by a
    /// rebuild in the background.
    pub(super) fn apply_look(
        &mut self,
        before: &LookArgs,
        vertex_stage_before: bool,
        display: &mut Display,
        orbit: &mut Orbit,
    ) -> Result<()> {
        let look = self.look.clone();
        if look.job().is_err() {
            // A value the controls cannot produce (a text field): reported, not applied.
            if let Err(e) = look.job() {
                self.message = Some(e.to_string());
            }
            self.look = before.clone();
            return Ok(());
        }
        if rebuild_key(&look) != rebuild_key(&self.built_look)
            || self.switches.vertex_stage != vertex_stage_before
        {
            self.built_look = look.clone();
            self.generation += 1;
            self.waiting = Some(self.generation);
            self.worker.request(Request {
                generation: self.generation,
                file: None,
                look: look.clone(),
                gather: gather(self.switches.vertex_stage),
            });
        }
        if (look.yaw, look.pitch, look.fov, look.camera)
            != (before.yaw, before.pitch, before.fov, before.camera)
        {
            *orbit = Orbit::new(camera_spec(&look));
        }
        if let Some(shown) = &mut self.shown {
            if look.lut != before.lut {
                shown.view.set_lut(&Lut::parse(&look.lut)?);
            }
            let tone = look.noise.tone();
            if tone != before.noise.tone() {
                shown.view.set_tone(tone)?;
            }
            if look.supersampling != before.supersampling {
                let samples = shown.built.renderer.sample_count(look.supersampling);
                let target = display.view_target(samples);
                shown.view = GpuView::new(
                    shown.built.renderer.clone(),
                    target,
                    &Lut::parse(&look.lut)?,
                    tone,
                )?;
                shown.overlays = Overlays::new(
                    &display.device,
                    &shown.built.renderer,
                    &shown.built.edges,
                    target,
                );
                display.set_samples(samples);
            }
        }
        Ok(())
    }
}
