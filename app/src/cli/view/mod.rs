//! `gabornorm view`: the real-time path in a window (winit, egui through egui-wgpu). The
//! viewer owns its window, device and passes and draws with the library's embeddable GPU
//! API like any application: a [`GpuRenderer`] built by a background worker
//! ([`scene`]), a [`GpuView`] drawing it in the viewer's render pass, the contrast work
//! recorded into the viewer's encoder every frame (one pass: real time) or cached (several
//! passes). Its own parts are the controls ([`ui`]), the camera ([`orbit`]), the overlays
//! ([`overlay`]) and the timing ([`timing`]).
//!
//! The open viewer ([`Gfx`]) is in parts: the window and device ([`display`]), egui and
//! the panel ([`controls`]), the look and the mesh on screen ([`content`]), the mouse
//! ([`orbit::Input`]), the frame rate ([`timing::FrameTiming`]) and the scripted run with
//! the screenshots ([`script`]); [`frame`] draws a frame with them.

mod content;
mod controls;
mod display;
mod frame;
mod orbit;
mod overlay;
mod scene;
mod script;
mod timing;
mod ui;

use std::path::PathBuf;

use clap::Args;
use gabornorm::render::CameraSpec;
use gabornorm::{Error, Result};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::WindowId;

use super::render::{ExternalFilesArg, LookArgs};
use content::Content;
use controls::Controls;
use display::Display;
use orbit::{Input, Orbit};
use script::Script;
use timing::FrameTiming;

/// An overlay on the mesh.
#[derive(Clone, Copy, Debug, clap::ValueEnum, PartialEq, Eq)]
pub enum OverlayArg {
    /// The per-vertex contrast as a heat map (C / sigma).
    Heat,
    /// The mesh's edges.
    Wire,
    /// The surface window's samples.
    Samples,
}

/// Options of `gabornorm view`.
#[derive(Args, Debug)]
pub struct ViewArgs {
    /// Mesh file (.obj, .gltf, .glb).
    pub mesh: PathBuf,
    /// Preset file (JSON; the controls' Save writes one): its options apply first, the
    /// command line's after.
    #[arg(long)]
    pub preset: Option<PathBuf>,
    /// Scripted mode: draw N frames once the mesh is shown (and any --then-open has
    /// finished), write --screenshot if given, print the frame times, exit.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub frames: Option<u32>,
    /// Where the screenshot is written (the S key; the last frame of --frames).
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// Start with the controls hidden (H toggles them).
    #[arg(long)]
    pub no_ui: bool,
    /// Split view raw | normalized, divided at this fraction of the width.
    #[arg(long, value_parser = super::ranges::unit_open)]
    pub split: Option<f32>,
    /// Overlays, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub overlay: Vec<OverlayArg>,
    /// Real time in the vertex stage on meshes much finer than L (every vertex gathers its
    /// window; by default such meshes gather at nodes L/3 apart, estimated by compute
    /// passes every frame).
    #[arg(long)]
    pub vertex_stage: bool,
    /// Scripted mode: once the first mesh is shown, open this file as a drop would.
    #[arg(long)]
    pub then_open: Option<PathBuf>,
    /// Scripted mode: once the mesh is shown, load this preset as the controls' "load
    /// preset" does (the live path of every setting).
    #[arg(long)]
    pub then_load_preset: Option<PathBuf>,
    /// Where a glTF file's external buffers may be read from.
    #[arg(long, value_enum, default_value_t = ExternalFilesArg::Inside)]
    pub external_files: ExternalFilesArg,
    #[command(flatten)]
    pub look: LookArgs,
}

/// The one line printed where no window can be opened.
const NO_DISPLAY: &str = "no display: set DISPLAY or use `gabornorm render`";

/// Opens the viewer; returns when its window closes (or the scripted frames are done).
pub fn view(args: ViewArgs) -> Result<()> {
    let has = |name: &str| std::env::var_os(name).is_some_and(|v| !v.is_empty());
    if !has("DISPLAY") && !has("WAYLAND_DISPLAY") {
        return Err(Error::Display(NO_DISPLAY.into()));
    }
    args.look.job()?;
    if let Some(path) = &args.screenshot {
        gabornorm::image_io::check_png_output(path)?;
    }
    let event_loop = EventLoop::new().map_err(|e| Error::Display(format!("{NO_DISPLAY} ({e})")))?;
    let mut app = App {
        args,
        gfx: None,
        failure: None,
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| Error::Gpu(format!("the window's event loop failed: {e}")))?;
    match app.failure {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

struct App {
    args: ViewArgs,
    gfx: Option<Gfx>,
    failure: Option<Error>,
}

/// The viewer with its window open.
struct Gfx {
    display: Display,
    controls: Controls,
    content: Content,
    input: Input,
    timing: FrameTiming,
    script: Script,
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_some() {
            return;
        }
        match Gfx::new(event_loop, &self.args) {
            Ok(gfx) => self.gfx = Some(gfx),
            Err(e) => {
                self.failure = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let Some(gfx) = self.gfx.as_mut() else {
            return;
        };
        let consumed = gfx
            .controls
            .state
            .on_window_event(&gfx.display.window, &event)
            .consumed;
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => gfx.display.resize(size.width, size.height),
            WindowEvent::DroppedFile(path) => gfx.content.open(path),
            WindowEvent::RedrawRequested => match gfx.frame() {
                Ok(true) => gfx.display.window.request_redraw(),
                Ok(false) => event_loop.exit(),
                Err(e) => {
                    self.failure = Some(e);
                    event_loop.exit();
                }
            },
            WindowEvent::KeyboardInput { event, .. }
                if !consumed && event.state == ElementState::Pressed =>
            {
                match event.logical_key.as_ref() {
                    Key::Character("h") => gfx.controls.visible = !gfx.controls.visible,
                    Key::Character("r") => {
                        gfx.input.orbit = Orbit::new(camera_spec(&gfx.content.look))
                    }
                    Key::Character("f") => gfx.input.orbit.frame(),
                    Key::Character("s") | Key::Named(NamedKey::F12) => {
                        gfx.script.screenshot_requested = true
                    }
                    _ => {}
                }
            }
            WindowEvent::MouseInput { state, button, .. }
                if !consumed || state == ElementState::Released =>
            {
                let split = gfx.content.switches.split;
                let (_, width) = gfx.controls.view_columns(gfx.display.config.width);
                gfx.input.button(state, button, split, width);
            }
            WindowEvent::CursorMoved { mut position, .. } => {
                // In the 3D view's coordinates: right of the side panel.
                let (left, width) = gfx.controls.view_columns(gfx.display.config.width);
                position.x -= f64::from(left);
                let height = gfx.display.config.height;
                gfx.input
                    .moved(position, &mut gfx.content.switches.split, width, height);
            }
            WindowEvent::MouseWheel { delta, .. } if !consumed => gfx.input.wheel(delta),
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _: &ActiveEventLoop) {
        if let Some(gfx) = &self.gfx {
            gfx.display.window.request_redraw();
        }
    }
}

/// The look's camera.
fn camera_spec(look: &LookArgs) -> CameraSpec {
    look.job().map(|j| j.camera).unwrap_or_default()
}

impl Gfx {
    fn new(event_loop: &ActiveEventLoop, args: &ViewArgs) -> Result<Gfx> {
        let display = Display::new(event_loop, args)?;
        let controls = Controls::new(&display, args);
        let content = Content::new(args, &display.context);
        let timing = FrameTiming::new(&display.device, &display.queue);
        Ok(Gfx {
            controls,
            content,
            input: Input::new(camera_spec(&args.look)),
            timing,
            script: Script::new(args),
            display,
        })
    }
}
