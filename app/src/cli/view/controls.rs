//! The controls: egui (its context, its input from the window and its renderer on the
//! device), the panel's own state and whether the controls are shown; one pass of the UI a
//! frame (the panel of [`super::ui`] docked in a collapsible side panel that the 3D view
//! leaves free, the file browser, the split view's divider).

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
    /// The side panel is open (its » and « buttons); collapsed it is a narrow strip.
    expanded: bool,
    /// Physical pixels the side panel takes at the window's left after the last UI pass.
    panel_width: u32,
}

/// The side panel's default width, points.
const PANEL_WIDTH: f32 = 300.0;
/// The collapsed panel's width, points.
const COLLAPSED_WIDTH: f32 = 28.0;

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
            expanded: true,
            panel_width: 0,
        }
    }

    /// The 3D view's part of a window `width` pixels wide: its left edge and width, right
    /// of the side panel (the whole window when the controls are hidden).
    pub(super) fn view_columns(&self, width: u32) -> (u32, u32) {
        let left = if self.visible {
            self.panel_width.min(width.saturating_sub(1))
        } else {
            0
        };
        (left, (width - left).max(1))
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
        let (expanded, mut panel_right) = (&mut self.expanded, 0.0f32);
        let mut output = self.egui.run_pass(raw_input, |ctx| {
            if show_ui {
                // Docked at the left: the 3D view is the rest of the window
                // ([`Controls::panel_width`]), never under the controls.
                ctx.root_ui(|ui| {
                    let response = egui::Panel::show_switched(
                        ui,
                        expanded,
                        egui::Panel::left("gabornorm controls (collapsed)")
                            .resizable(false)
                            .exact_size(COLLAPSED_WIDTH),
                        egui::Panel::left("gabornorm controls")
                            .resizable(true)
                            .default_size(PANEL_WIDTH)
                            .size_range(160.0..=480.0),
                        |ui, is_expanded| {
                            if !is_expanded {
                                return ui.button("»").on_hover_text("show the controls").clicked();
                            }
                            let collapse = ui
                                .horizontal(|ui| {
                                    ui.strong("gabornorm");
                                    ui.button("«").on_hover_text("hide the controls").clicked()
                                })
                                .inner;
                            egui::ScrollArea::vertical().show(ui, |ui| {
                                actions =
                                    ui::panel(ui, look, switches, panel, stats, status, message);
                            });
                            collapse
                        },
                    );
                    panel_right = response.response.rect.right();
                    if response.inner {
                        *expanded = !*expanded;
                    }
                });
                picked = ui::browser(ctx, panel);
            }
            if let Some(split) = split {
                let left = panel_right;
                let x = left + split * (width / ctx.pixels_per_point() - left);
                let painter = ctx.layer_painter(egui::LayerId::background());
                let height = ctx.content_rect().height();
                painter.line_segment(
                    [egui::pos2(x, 0.0), egui::pos2(x, height)],
                    egui::Stroke::new(2.0, egui::Color32::WHITE),
                );
            }
        });
        self.panel_width = (panel_right * output.pixels_per_point).round().max(0.0) as u32;
        self.state
            .handle_platform_output(window, std::mem::take(&mut output.platform_output));
        Pass {
            output,
            actions,
            picked,
        }
    }
}
