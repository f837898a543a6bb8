//! The controls' window: egui (its context, its input from the window and its renderer on
//! the device), the panel's own state and whether the controls are shown; one pass of the
//! UI a frame (the panel of [`super::ui`], the file browser, the split view's divider).

use std::path::PathBuf;

use winit::window::Window;

use super::ViewArgs;
use super::content::Content;
use super::display::Display;
use super::ui::{self, Panel, Stats};

/// egui and the panel.
pub(super) struct Controls {
    pub(super) egui: egui::Context,
    pub(super) state: egui_winit::State,
    pub(super) renderer: egui_wgpu::Renderer,
    pub(super) panel: Panel,
    /// The controls are shown (H toggles them).
    pub(super) visible: bool,
}

/// What one pass of the UI gave: egui's output (its platform output already handled), the
/// controls' actions and the mesh picked in the file browser.
pub(super) struct Pass {
    pub(super) output: egui::FullOutput,
    pub(super) actions: ui::Actions,
    pub(super) picked: Option<PathBuf>,
}

impl Controls {
    pub(super) fn new(display: &Display, args: &ViewArgs) -> Controls {
        let egui = egui::Context::default();
        let state = egui_winit::State::new(
            egui.clone(),
            egui::ViewportId::ROOT,
            &display.window,
            Some(display.window.scale_factor() as f32),
            None,
            Some(display.device.limits().max_texture_dimension_2d as usize),
        );
        let renderer = egui_wgpu::Renderer::new(
            &display.device,
            display.config.format,
            egui_wgpu::RendererOptions::default(),
        );
        Controls {
            egui,
            state,
            renderer,
            panel: Panel::new(&args.look, &args.mesh, args.preset.as_deref()),
            visible: !args.no_ui,
        }
    }

    /// One pass of the UI in `window` (`width` pixels wide): the panel edits the look and
    /// the switches of `content` in place and shows its message.
    pub(super) fn run(
        &mut self,
        window: &Window,
        width: u32,
        content: &mut Content,
        stats: &Stats,
        status: &str,
    ) -> Pass {
        let raw_input = self.state.take_egui_input(window);
        let mut actions = ui::Actions::default();
        let mut picked = None;
        let show_ui = self.visible;
        let split = content.switches.split;
        let (look, switches, panel, message) = (
            &mut content.look,
            &mut content.switches,
            &mut self.panel,
            content.message.as_deref(),
        );
        let width = width as f32;
        let mut output = self.egui.run_pass(raw_input, |ctx| {
            if show_ui {
                egui::Window::new("gabornorm")
                    .default_pos([8.0, 8.0])
                    .default_width(280.0)
                    .show(ctx, |ui| {
                        egui::ScrollArea::vertical().show(ui, |ui| {
                            actions = ui::panel(ui, look, switches, panel, stats, status, message);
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
        self.state
            .handle_platform_output(window, std::mem::take(&mut output.platform_output));
        Pass {
            output,
            actions,
            picked,
        }
    }
}
