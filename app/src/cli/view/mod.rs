//! `gabornorm view`: the real-time path in a window (winit, egui through egui-wgpu). The
//! viewer owns its window, device and passes and draws with the library's embeddable GPU
//! API like any application: a [`GpuRenderer`] built by a background worker
//! ([`scene`]), a [`GpuView`] drawing it in the viewer's render pass, the contrast work
//! recorded into the viewer's encoder every frame (one pass: real time) or cached (several
//! passes). Its own parts are the controls ([`ui`]), the camera ([`orbit`]), the overlays
//! ([`overlay`]) and the timing ([`timing`]).

mod orbit;
mod overlay;
mod scene;
mod timing;
mod ui;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use clap::Args;
use gabornorm::colour::srgb_to_linear_vec3;
use gabornorm::gpu::{DEPTH_FORMAT, view_projection};
use gabornorm::gpu::{GpuContext, GpuMode, GpuView, TextureReadback, ViewShading, ViewTarget};
use gabornorm::lut::Lut;
use gabornorm::render::CameraSpec;
use gabornorm::shading::ToneParams;
use gabornorm::{Error, Result};
use glam::Vec2;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use super::render::{ExternalFilesArg, LookArgs, NormalizeArg};
use gabornorm::contrast::surface::Gather;
use orbit::Orbit;
use overlay::Overlays;
use scene::{Built, Report, Request, Worker};
use timing::GpuTimer;
use ui::{Panel, Stats, Switches};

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

/// What is on screen: the renderer's view and overlays.
struct Shown {
    built: Built,
    view: GpuView,
    overlays: Overlays,
}

/// Mouse drags.
#[derive(Clone, Copy, PartialEq)]
enum Drag {
    None,
    Orbit,
    Pan,
    Divider,
}

struct Gfx {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    device: wgpu::Device,
    queue: wgpu::Queue,
    context: GpuContext,
    egui: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    worker: Worker,
    shown: Option<Shown>,
    depth: wgpu::TextureView,
    msaa: Option<wgpu::TextureView>,
    samples: u32,
    timer: Option<GpuTimer>,
    orbit: Orbit,
    look: LookArgs,
    /// The look the renderer on screen (or being built) was made for.
    built_look: LookArgs,
    switches: Switches,
    panel: Panel,
    show_ui: bool,
    generation: u64,
    /// A worker request not answered yet.
    waiting: Option<u64>,
    message: Option<String>,
    gpu_error: Arc<Mutex<Option<String>>>,
    then_open: Option<PathBuf>,
    then_load_preset: Option<PathBuf>,
    frames_left: Option<u32>,
    frame_ms: Vec<f32>,
    last_frame: Instant,
    recent_ms: std::collections::VecDeque<f32>,
    fps: f32,
    cursor: Vec2,
    drag: Drag,
    screenshot_requested: bool,
    screenshot_count: u32,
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
        let consumed = gfx.egui_state.on_window_event(&gfx.window, &event).consumed;
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => gfx.resize(size.width, size.height),
            WindowEvent::DroppedFile(path) => gfx.open(path),
            WindowEvent::RedrawRequested => match gfx.frame(&self.args) {
                Ok(true) => gfx.window.request_redraw(),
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
                    Key::Character("h") => gfx.show_ui = !gfx.show_ui,
                    Key::Character("r") => gfx.orbit = Orbit::new(camera_spec(&gfx.look)),
                    Key::Character("f") => gfx.orbit.frame(),
                    Key::Character("s") | Key::Named(NamedKey::F12) => {
                        gfx.screenshot_requested = true
                    }
                    _ => {}
                }
            }
            WindowEvent::MouseInput { state, button, .. }
                if !consumed || state == ElementState::Released =>
            {
                gfx.drag = match (state, button) {
                    (ElementState::Released, _) => Drag::None,
                    (ElementState::Pressed, MouseButton::Left) if gfx.near_divider() => {
                        Drag::Divider
                    }
                    (ElementState::Pressed, MouseButton::Left) => Drag::Orbit,
                    (ElementState::Pressed, MouseButton::Right | MouseButton::Middle) => Drag::Pan,
                    _ => gfx.drag,
                };
            }
            WindowEvent::CursorMoved { position, .. } => {
                let now = Vec2::new(position.x as f32, position.y as f32);
                let delta = now - gfx.cursor;
                gfx.cursor = now;
                match gfx.drag {
                    Drag::Orbit => gfx.orbit.rotate(delta),
                    Drag::Pan => gfx.orbit.drag_pan(delta, gfx.config.height as f32),
                    Drag::Divider => {
                        gfx.switches.split =
                            Some((now.x / gfx.config.width.max(1) as f32).clamp(0.01, 0.99))
                    }
                    Drag::None => {}
                }
            }
            WindowEvent::MouseWheel { delta, .. } if !consumed => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                gfx.orbit.scroll(lines);
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _: &ActiveEventLoop) {
        if let Some(gfx) = &self.gfx {
            gfx.window.request_redraw();
        }
    }
}

/// Where the surface window gathers.
fn gather(vertex_stage: bool) -> Gather {
    if vertex_stage {
        Gather::EveryVertex
    } else {
        Gather::Auto
    }
}

/// The look's camera.
fn camera_spec(look: &LookArgs) -> CameraSpec {
    look.job().map(|j| j.camera).unwrap_or_default()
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
    key.noise.noise_output = super::render::OutputArg::Value;
    key.noise.phase_profile = super::render::ProfileArg::Sine;
    key.unlit = false;
    key.filter = false;
    key.yaw = 0.0;
    key.pitch = 0.0;
    key.fov = 1.0;
    key.camera = super::render::CameraArg::Orbit;
    key.supersampling = 1;
    key.size = super::Size::square(1);
    key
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

impl Gfx {
    fn new(event_loop: &ActiveEventLoop, args: &ViewArgs) -> Result<Gfx> {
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
        let egui = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(device.limits().max_texture_dimension_2d as usize),
        );
        let egui_renderer =
            egui_wgpu::Renderer::new(&device, ui_format, egui_wgpu::RendererOptions::default());
        let options = args.external_files.load_options();
        let worker = Worker::start(context.clone(), options);
        worker.request(Request {
            generation: 0,
            file: Some(args.mesh.clone()),
            look: args.look.clone(),
            gather: gather(args.vertex_stage),
        });
        let (depth, msaa) = depth_and_msaa(&device, &config, 1);
        let timer = GpuTimer::new(&device, &queue);
        let switches = Switches {
            split: args.split,
            heat: args.overlay.contains(&OverlayArg::Heat),
            wire: args.overlay.contains(&OverlayArg::Wire),
            samples: args.overlay.contains(&OverlayArg::Samples),
            vertex_stage: args.vertex_stage,
        };
        Ok(Gfx {
            panel: Panel::new(&args.look, &args.mesh, args.preset.as_deref()),
            window,
            surface,
            config,
            device,
            queue,
            context,
            egui,
            egui_state,
            egui_renderer,
            worker,
            shown: None,
            depth,
            msaa,
            samples: 1,
            timer,
            orbit: Orbit::new(camera_spec(&args.look)),
            look: args.look.clone(),
            built_look: args.look.clone(),
            switches,
            show_ui: !args.no_ui,
            generation: 0,
            waiting: Some(0),
            message: None,
            gpu_error,
            then_open: args.then_open.clone(),
            then_load_preset: args.then_load_preset.clone(),
            frames_left: args.frames,
            frame_ms: Vec::new(),
            last_frame: Instant::now(),
            recent_ms: Default::default(),
            fps: 0.0,
            cursor: Vec2::ZERO,
            drag: Drag::None,
            screenshot_requested: false,
            screenshot_count: 0,
        })
    }

    fn resize(&mut self, width: u32, height: u32) {
        if width == 0 || height == 0 {
            return;
        }
        self.config.width = width;
        self.config.height = height;
        self.surface.configure(&self.device, &self.config);
        (self.depth, self.msaa) = depth_and_msaa(&self.device, &self.config, self.samples);
    }

    /// Loads `path` in the background; the mesh on screen stays until it is ready (or
    /// stays for good when it fails).
    fn open(&mut self, path: PathBuf) {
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

    fn near_divider(&self) -> bool {
        self.switches
            .split
            .is_some_and(|s| (self.cursor.x - s * self.config.width as f32).abs() < 6.0)
    }

    /// The mode the normalized side draws in: 1 pass is the real-time estimate every
    /// frame, more are cached.
    fn normalized_mode(&self) -> GpuMode {
        match (self.look.normalize, self.look.noise.iterations) {
            (NormalizeArg::None, _) => GpuMode::Raw,
            (_, 1) => GpuMode::RealTime,
            _ => GpuMode::Cached,
        }
    }

    fn tone(&self) -> ToneParams {
        self.look.noise.tone()
    }

    /// Takes the worker's reports: a built renderer goes on screen; a failure is shown and
    /// the current mesh stays.
    fn take_reports(&mut self) -> Result<()> {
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
                    let target = ViewTarget {
                        format: self.config.format.add_srgb_suffix(),
                        samples,
                    };
                    let lut = Lut::parse(&self.look.lut).unwrap_or_else(|_| Lut::gray());
                    let view = GpuView::new(built.renderer.clone(), target, &lut, self.tone())?;
                    let overlays =
                        Overlays::new(&self.device, &built.renderer, &built.edges, target);
                    if samples != self.samples {
                        self.samples = samples;
                        (self.depth, self.msaa) =
                            depth_and_msaa(&self.device, &self.config, samples);
                    }
                    self.window
                        .set_title(&format!("gabornorm view {}", built.path.display()));
                    self.recent_ms.clear();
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

    /// Applies what changed in the look: the frame's own settings at once, the rest by a
    /// rebuild in the background.
    fn apply_look(&mut self, before: &LookArgs, vertex_stage_before: bool) -> Result<()> {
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
            self.orbit = Orbit::new(camera_spec(&look));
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
                let target = ViewTarget {
                    format: self.config.format.add_srgb_suffix(),
                    samples,
                };
                shown.view = GpuView::new(
                    shown.built.renderer.clone(),
                    target,
                    &Lut::parse(&look.lut)?,
                    tone,
                )?;
                shown.overlays = Overlays::new(
                    &self.device,
                    &shown.built.renderer,
                    &shown.built.edges,
                    target,
                );
                self.samples = samples;
                (self.depth, self.msaa) = depth_and_msaa(&self.device, &self.config, samples);
            }
        }
        Ok(())
    }

    /// One frame. `Ok(false)`: the scripted frames are done.
    fn frame(&mut self, args: &ViewArgs) -> Result<bool> {
        if let Some(message) = self
            .gpu_error
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()
        {
            if message.contains("device was lost") {
                return Err(Error::Gpu(message));
            }
            self.message = Some(message);
        }
        self.take_reports()?;
        if self.shown.is_some()
            && self.waiting.is_none()
            && let Some(path) = self.then_open.take()
        {
            self.open(path);
        }

        // The controls.
        let before = self.look.clone();
        let vertex_stage_before = self.switches.vertex_stage;
        let raw_input = self.egui_state.take_egui_input(&self.window);
        let stats = self.stats();
        let status = self
            .worker
            .status
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone();
        let mut actions = ui::Actions::default();
        let scripted_preset =
            if self.shown.is_some() && self.waiting.is_none() && self.then_open.is_none() {
                self.then_load_preset.take()
            } else {
                None
            };
        let mut picked = None;
        let show_ui = self.show_ui;
        let split = self.switches.split;
        let (look, switches, panel, message) = (
            &mut self.look,
            &mut self.switches,
            &mut self.panel,
            self.message.as_deref(),
        );
        let width = self.config.width as f32;
        let output = self.egui.run_pass(raw_input, |ctx| {
            if show_ui {
                egui::Window::new("gabornorm")
                    .default_pos([8.0, 8.0])
                    .default_width(280.0)
                    .show(ctx, |ui| {
                        egui::ScrollArea::vertical().show(ui, |ui| {
                            actions =
                                ui::panel(ui, look, switches, panel, &stats, &status, message);
                        });
                    });
                picked = ui::browser(ctx, panel);
            }
            if let Some(split) = split {
                let x = split * width / ctx.pixels_per_point();
                let painter = ctx.layer_painter(egui::LayerId::background());
                let height = ctx.content_rect().height();
                painter.line_segment(
                    [egui::pos2(x, 0.0), egui::pos2(x, height)],
                    egui::Stroke::new(2.0, egui::Color32::WHITE),
                );
            }
        });
        self.egui_state
            .handle_platform_output(&self.window, output.platform_output);
        if actions.load_preset.is_none() {
            actions.load_preset = scripted_preset;
        }
        if let Some(path) = actions.open.or(picked) {
            self.open(path);
        }
        if let Some(path) = actions.load_preset.take() {
            match super::preset::read(&path) {
                Ok(look) => {
                    self.panel.show_look(&look);
                    self.look = look;
                }
                Err(e) => self.message = Some(e.to_string()),
            }
        }
        if actions.reset_view {
            self.orbit = Orbit::new(camera_spec(&self.look));
        }
        self.apply_look(&before, vertex_stage_before)?;
        if let Some(path) = actions.save_preset {
            let mut look = self.look.clone();
            if let CameraSpec::Orbit {
                yaw_deg, pitch_deg, ..
            } = self.orbit.spec
            {
                (look.yaw, look.pitch) = (yaw_deg, pitch_deg);
            }
            match super::preset::write(&path, &look) {
                Ok(()) => self.message = Some(format!("saved {}", path.display())),
                Err(e) => self.message = Some(e.to_string()),
            }
        }
        let screenshot = actions.screenshot || std::mem::take(&mut self.screenshot_requested);

        let paint_jobs = self.egui.tessellate(output.shapes, output.pixels_per_point);
        for (id, deltas) in &output.textures_delta.set {
            for delta in deltas {
                self.egui_renderer
                    .update_texture(&self.device, &self.queue, *id, delta);
            }
        }
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [self.config.width, self.config.height],
            pixels_per_point: output.pixels_per_point,
        };

        let surface_texture = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.device, &self.config);
                return Ok(true);
            }
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                return Ok(true);
            }
            other => {
                return Err(Error::Gpu(format!(
                    "the window's surface failed: {other:?}"
                )));
            }
        };
        let started = Instant::now();
        let timed = self.draw(&surface_texture.texture, &paint_jobs, &screen, true)?;
        self.window.pre_present_notify();
        self.queue.present(surface_texture);
        for id in &output.textures_delta.free {
            self.egui_renderer.free_texture(id);
        }
        if let Some(timer) = &mut self.timer {
            timer.after_submit(timed);
        }
        // Scripted frames wait for the GPU so that each frame time is the whole frame's.
        let scripted = self.frames_left.is_some();
        if scripted {
            let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
        } else {
            let _ = self.device.poll(wgpu::PollType::Poll);
        }
        let now = Instant::now();
        let ms = (now - self.last_frame).as_secs_f32() * 1e3;
        self.last_frame = now;
        // The mean of the last ten frame intervals (forgotten when a new mesh is shown).
        if self.recent_ms.len() == 10 {
            self.recent_ms.pop_front();
        }
        self.recent_ms.push_back(ms);
        self.fps = 1e3 * self.recent_ms.len() as f32 / self.recent_ms.iter().sum::<f32>().max(1e-3);
        let ready = self.shown.is_some()
            && self.waiting.is_none()
            && self.then_open.is_none()
            && self.then_load_preset.is_none();
        if screenshot && self.shown.is_some() {
            self.screenshot(args, &paint_jobs, &screen)?;
        }
        if let Some(left) = self.frames_left
            && ready
        {
            self.frame_ms
                .push((Instant::now() - started).as_secs_f32() * 1e3);
            if left <= 1 {
                if args.screenshot.is_some() {
                    self.screenshot(args, &paint_jobs, &screen)?;
                }
                self.report_frames();
                return Ok(false);
            }
            self.frames_left = Some(left - 1);
        }
        Ok(true)
    }

    fn stats(&self) -> Stats {
        let (vertices, triangles, added, samples) = self.shown.as_ref().map_or((0, 0, 0, 0), |s| {
            (
                s.built.renderer.mesh().vertex_count(),
                s.built.renderer.mesh().index_count() / 3,
                s.built.triangles_added,
                s.overlays.sample_count(),
            )
        });
        let (parts, source) = match &self.timer {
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
        let mode = match self.shown.as_ref() {
            Some(s) => {
                let mode = s.built.renderer.effective_mode(self.normalized_mode());
                let name = match mode {
                    GpuMode::Raw => "raw",
                    GpuMode::RealTime => "real time (vertex stage, every frame)",
                    GpuMode::RealTimeCompute => "real time (compute, every frame)",
                    GpuMode::Cached => "cached (refined)",
                };
                format!("{name}, {} MSAA", self.samples)
            }
            None => "loading".into(),
        };
        Stats {
            fps: self.fps,
            frame_ms: 1e3 / self.fps.max(1e-3),
            parts,
            timing_source: source,
            vertices,
            triangles,
            added,
            samples,
            mode,
            adapter: self.context.describe(),
        }
    }

    /// Records and submits one frame into `texture` (the surface's, or the screenshot's;
    /// the mesh through its sRGB view, the UI through its own format); returns which parts
    /// were timed.
    fn draw(
        &mut self,
        texture: &wgpu::Texture,
        paint_jobs: &[egui::ClippedPrimitive],
        screen: &egui_wgpu::ScreenDescriptor,
        timed: bool,
    ) -> Result<[bool; 3]> {
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("gabornorm view frame"),
            });
        let timer = self.timer.as_ref().filter(|_| timed);
        let target = &texture.create_view(&wgpu::TextureViewDescriptor {
            format: Some(texture.format().add_srgb_suffix()),
            ..Default::default()
        });
        let ui_target = &texture.create_view(&Default::default());
        let (width, height) = (self.config.width, self.config.height);
        let normalized = self.normalized_mode();
        let split = self.switches.split.filter(|_| self.shown.is_some());
        let shading = if self.switches.heat && normalized != GpuMode::Raw {
            ViewShading::ContrastHeat
        } else {
            ViewShading::Noise
        };
        let lighting = self
            .look
            .job()
            .map(|j| j.render.lighting)
            .unwrap_or_default();
        let mut contrast_timed = false;
        if let Some(shown) = &mut self.shown {
            let bounds = shown.built.renderer.mesh().bounds();
            let camera = self.orbit.camera(bounds, width, height);
            shown.view.set_filter(self.look.filter);
            shown.view.set_camera(&camera, lighting);
            shown
                .overlays
                .set_camera(&self.queue, view_projection(&camera, bounds), width, height);
            let modes: Vec<GpuMode> = match split {
                Some(_) => vec![GpuMode::Raw, normalized],
                None => vec![normalized],
            };
            shown.view.prepare(normalized, shading)?;
            if let Some(t) = timer {
                t.write(&mut encoder, 0);
            }
            contrast_timed = shown.view.record(&mut encoder, &modes)?;
            if let Some(t) = timer {
                t.write(&mut encoder, 1);
            }
        }
        let background =
            srgb_to_linear_vec3(gabornorm::render::RenderSettings::default().background);
        {
            let (view, resolve_target) = match &self.msaa {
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
                    view: &self.depth,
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
            if let Some(shown) = &self.shown {
                match split {
                    Some(s) => {
                        let x =
                            ((s * width as f32) as u32).clamp(1, width.saturating_sub(1).max(1));
                        pass.set_scissor_rect(0, 0, x, height);
                        shown.view.draw(&mut pass, GpuMode::Raw, ViewShading::Noise);
                        pass.set_scissor_rect(x, 0, width - x, height);
                        shown.view.draw(&mut pass, normalized, shading);
                        pass.set_scissor_rect(0, 0, width, height);
                    }
                    None => {
                        shown.view.draw(&mut pass, normalized, shading);
                    }
                }
                if self.switches.wire {
                    shown
                        .overlays
                        .draw_wire(&mut pass, shown.built.renderer.mesh());
                }
                if self.switches.samples {
                    shown.overlays.draw_samples(&mut pass);
                }
            }
        }
        let ui_commands = self.egui_renderer.update_buffers(
            &self.device,
            &self.queue,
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
            self.egui_renderer.render(&mut pass, paint_jobs, screen);
        }
        if let Some(t) = timer {
            t.resolve(&mut encoder);
        }
        self.queue
            .submit(ui_commands.into_iter().chain([encoder.finish()]));
        Ok([
            contrast_timed && timer.is_some_and(|t| t.inside_encoders),
            timer.is_some(),
            timer.is_some() && !paint_jobs.is_empty(),
        ])
    }

    /// Draws the frame again into a texture and writes it as a PNG (`--screenshot`, or
    /// `gabornorm-view-N.png` in the current folder).
    fn screenshot(
        &mut self,
        args: &ViewArgs,
        paint_jobs: &[egui::ClippedPrimitive],
        screen: &egui_wgpu::ScreenDescriptor,
    ) -> Result<()> {
        let path = match &args.screenshot {
            Some(path) => path.clone(),
            None => {
                self.screenshot_count += 1;
                PathBuf::from(format!("gabornorm-view-{}.png", self.screenshot_count))
            }
        };
        let (width, height) = (self.config.width, self.config.height);
        let texture = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("gabornorm screenshot"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: self.config.format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[self.config.format.add_srgb_suffix()],
        });
        self.draw(&texture, paint_jobs, screen, false)?;
        let image = read_texture(&self.context, &texture, self.config.format)?;
        write_screenshot(&path, &image)?;
        println!("wrote {}", path.display());
        self.message = Some(format!("wrote {}", path.display()));
        Ok(())
    }

    /// Prints the scripted frames' times (the benchmark reads this line).
    fn report_frames(&self) {
        let mut sorted = self.frame_ms.clone();
        sorted.sort_by(f32::total_cmp);
        let mean = sorted.iter().sum::<f32>() / sorted.len().max(1) as f32;
        let median = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
        println!(
            "frames: {} at {}x{}, mean {mean:.2} ms, median {median:.2} ms, mode {}",
            sorted.len(),
            self.config.width,
            self.config.height,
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
