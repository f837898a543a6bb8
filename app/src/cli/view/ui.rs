//! The viewer's controls (egui): every option of the look, the viewer's own switches
//! (split view, overlays), the numbers (frame rate, GPU time per pass, counts) and the
//! file actions (open, save and load presets, screenshot).

use std::path::PathBuf;

use egui::{ComboBox, Slider, Ui};
use gabornorm::lut::Lut;
use gabornorm::pipeline::SpectrumChoice;

use crate::cli::render::{
    CameraArg, EstimatorArg, LookArgs, NormalizeArg, OutputArg, ProfileArg, WeightsArg, WindowArg,
};

/// The viewer's own switches (not part of a preset).
#[derive(Clone, Debug, PartialEq)]
pub struct Switches {
    /// Raw | normalized, divided at this fraction of the width.
    pub split: Option<f32>,
    pub heat: bool,
    pub wire: bool,
    pub samples: bool,
    /// Every vertex gathers its window, so that one pass runs in the vertex stage.
    pub vertex_stage: bool,
}

/// What the controls asked for this frame.
#[derive(Default)]
pub struct Actions {
    pub open: Option<PathBuf>,
    pub save_preset: Option<PathBuf>,
    pub load_preset: Option<PathBuf>,
    pub screenshot: bool,
    pub reset_view: bool,
}

/// The numbers shown.
pub struct Stats {
    pub fps: f32,
    pub frame_ms: f32,
    /// Per part ("contrast", "mesh", "UI"): milliseconds, and how they were measured.
    pub parts: Vec<(&'static str, Option<f32>)>,
    pub timing_source: &'static str,
    pub vertices: u32,
    pub triangles: u32,
    /// Of which subdivision added.
    pub added: usize,
    pub samples: u32,
    pub mode: String,
    pub adapter: String,
}

/// State of the panel between frames (text fields, the file browser).
pub struct Panel {
    pub psd_text: String,
    pub lut_text: String,
    pub contrast_map_text: String,
    pub orientation_map_text: String,
    pub frequency_map_text: String,
    pub dominance_map_text: String,
    pub layers_text: String,
    pub open_text: String,
    pub preset_text: String,
    pub browser: Option<Browser>,
}

/// A small file browser (folders and the mesh files in them).
pub struct Browser {
    pub dir: PathBuf,
    pub entries: Vec<(String, bool)>,
}

impl Browser {
    pub fn at(dir: PathBuf) -> Browser {
        let mut entries: Vec<(String, bool)> = std::fs::read_dir(&dir)
            .map(|read| {
                read.filter_map(|e| e.ok())
                    .filter_map(|e| {
                        let name = e.file_name().to_string_lossy().into_owned();
                        let is_dir = e.file_type().map(|t| t.is_dir()).unwrap_or(false);
                        let mesh = ["obj", "gltf", "glb"].iter().any(|ext| {
                            name.rsplit('.')
                                .next()
                                .is_some_and(|e| e.eq_ignore_ascii_case(ext))
                        });
                        (!name.starts_with('.') && (is_dir || mesh)).then_some((name, is_dir))
                    })
                    .collect()
            })
            .unwrap_or_default();
        entries.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        Browser { dir, entries }
    }
}

impl Panel {
    pub fn new(look: &LookArgs, mesh: &std::path::Path, preset: Option<&std::path::Path>) -> Panel {
        let mut panel = Panel {
            psd_text: String::new(),
            lut_text: String::new(),
            contrast_map_text: String::new(),
            orientation_map_text: String::new(),
            frequency_map_text: String::new(),
            dominance_map_text: String::new(),
            layers_text: String::new(),
            open_text: mesh.display().to_string(),
            preset_text: preset
                .map(|p| p.display().to_string())
                .unwrap_or_else(|| "gabornorm-preset.json".into()),
            browser: None,
        };
        panel.show_look(look);
        panel
    }

    /// Fills the look's text fields from `look` (at start and when a preset is loaded).
    pub fn show_look(&mut self, look: &LookArgs) {
        self.psd_text = look.psd.clone();
        self.lut_text = look.lut.clone();
        self.contrast_map_text = look.noise.contrast_map.clone().unwrap_or_default();
        self.orientation_map_text = look.noise.orientation_map.clone().unwrap_or_default();
        self.frequency_map_text = look.noise.frequency_map.clone().unwrap_or_default();
        self.dominance_map_text = look.noise.dominance_map.clone().unwrap_or_default();
        self.layers_text = look.noise.layers.clone();
    }
}

/// A map's row: its text field, "use" (an empty field means no map) and "none".
fn map_row(ui: &mut Ui, label: &str, hint: &str, text: &mut String, map: &mut Option<String>) {
    ui.horizontal(|ui| {
        ui.label(label);
        ui.add(
            egui::TextEdit::singleline(text)
                .hint_text(hint)
                .desired_width(130.0),
        );
        if ui.button("use").clicked() {
            let trimmed = text.trim();
            *map = (!trimmed.is_empty()).then(|| trimmed.to_string());
        }
        if ui.button("none").clicked() {
            *map = None;
            text.clear();
        }
    });
}

/// Two logarithmic sliders for a frequency map's scales, written back as `LOW:HIGH`.
fn frequency_range_row(ui: &mut Ui, range: &mut String) {
    let (min, max) = gabornorm::maps::FrequencyMap::SCALE_RANGE;
    let (mut low, mut high) = crate::cli::ranges::parse_scale_range(range)
        .unwrap_or(gabornorm::maps::FrequencyMap::DEFAULT_RANGE);
    ui.horizontal(|ui| {
        let changed = ui
            .add(
                Slider::new(&mut low, min..=max)
                    .logarithmic(true)
                    .text("at 0"),
            )
            .changed()
            | ui.add(
                Slider::new(&mut high, min..=max)
                    .logarithmic(true)
                    .text("at 1"),
            )
            .changed();
        if changed {
            *range = format!("{low}:{high}");
        }
    });
}

fn combo<T: PartialEq + Copy>(ui: &mut Ui, label: &str, value: &mut T, options: &[(T, &str)]) {
    let current = options
        .iter()
        .find(|(v, _)| v == value)
        .map_or("?", |(_, name)| *name);
    ComboBox::from_label(label)
        .selected_text(current)
        .show_ui(ui, |ui| {
            for (v, name) in options {
                ui.selectable_value(value, *v, *name);
            }
        });
}

/// Draws the panel; edits `look` and `switches` in place, returns the file actions.
pub fn panel(
    ui: &mut Ui,
    look: &mut LookArgs,
    switches: &mut Switches,
    panel: &mut Panel,
    stats: &Stats,
    status: &str,
    message: Option<&str>,
) -> Actions {
    let mut actions = Actions::default();
    ui.label(format!(
        "{:.1} fps, {:.1} ms per frame",
        stats.fps, stats.frame_ms
    ));
    ui.label(format!("GPU time ({}):", stats.timing_source));
    for (name, ms) in &stats.parts {
        ui.label(match ms {
            Some(ms) => format!("  {name}: {ms:.2} ms"),
            None => format!("  {name}: -"),
        });
    }
    ui.label(format!(
        "{} vertices, {} triangles ({} by subdivision), {} window samples",
        stats.vertices, stats.triangles, stats.added, stats.samples
    ));
    ui.label(format!("mode: {}", stats.mode));
    ui.small(&stats.adapter);
    if !status.is_empty() {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label(status);
        });
    }
    if let Some(message) = message {
        ui.colored_label(egui::Color32::from_rgb(230, 90, 70), message);
    }
    ui.separator();

    egui::CollapsingHeader::new("Noise")
        .default_open(true)
        .show(ui, |ui| {
            ComboBox::from_label("spectrum")
                .selected_text(look.psd.clone())
                .show_ui(ui, |ui| {
                    for name in SpectrumChoice::NAMES {
                        if ui.selectable_label(look.psd == *name, *name).clicked() {
                            look.psd = name.to_string();
                            panel.psd_text = look.psd.clone();
                        }
                    }
                });
            ui.horizontal(|ui| {
                ui.label("PSD image");
                ui.add(egui::TextEdit::singleline(&mut panel.psd_text).desired_width(130.0));
                if ui.button("use").clicked() {
                    look.psd = panel.psd_text.clone();
                }
            });
            let mut auto = look.noise.frequency.is_none();
            ui.horizontal(|ui| {
                ui.checkbox(&mut auto, "auto frequency");
                if auto {
                    look.noise.frequency = None;
                } else {
                    let f = look.noise.frequency.get_or_insert(40.0);
                    ui.add(
                        Slider::new(f, 0.1..=1000.0)
                            .logarithmic(true)
                            .text("cycles/unit"),
                    );
                }
            });
            ui.add(Slider::new(&mut look.noise.orientation, -180.0..=180.0).text("orientation°"));
            ui.add(Slider::new(&mut look.noise.lobe_width, 0.02..=0.5).text("lobe width"));
            ui.add(
                Slider::new(&mut look.noise.impulses, 1.0..=256.0)
                    .logarithmic(true)
                    .text("impulses"),
            );
            ui.add(Slider::new(&mut look.noise.seed, 0..=1000).text("seed"));
            combo(
                ui,
                "weights",
                &mut look.noise.weights,
                &[
                    (WeightsArg::Bernoulli, "bernoulli"),
                    (WeightsArg::Uniform, "uniform"),
                ],
            );
            ui.checkbox(&mut look.noise.poisson, "Poisson impulse counts");
        });
    egui::CollapsingHeader::new("Contrast")
        .default_open(true)
        .show(ui, |ui| {
            combo(
                ui,
                "normalization",
                &mut look.normalize,
                &[
                    (NormalizeArg::Vertex, "vertex"),
                    (NormalizeArg::None, "none (raw)"),
                ],
            );
            ui.add(
                Slider::new(&mut look.noise.stationarity, 0.5..=32.0)
                    .logarithmic(true)
                    .text("L (wavelengths)"),
            );
            combo(
                ui,
                "estimator",
                &mut look.noise.estimator,
                &[
                    (EstimatorArg::Envelope, "envelope"),
                    (EstimatorArg::Squared, "squared"),
                ],
            );
            combo(
                ui,
                "window",
                &mut look.noise.window,
                &[
                    (WindowArg::Surface, "surface"),
                    (WindowArg::Tangent, "tangent"),
                ],
            );
            ui.add(Slider::new(&mut look.noise.iterations, 1..=16).text("passes"));
            ui.small("1 pass: estimated every frame (real time); more: refined one pass per frame");
            ui.checkbox(
                &mut switches.vertex_stage,
                "every vertex gathers (real time in the vertex stage)",
            );
            map_row(
                ui,
                "contrast map",
                "attribute:COLOR_0 or map.png",
                &mut panel.contrast_map_text,
                &mut look.noise.contrast_map,
            );
            map_row(
                ui,
                "orientation map",
                "attribute:_ANGLE or direction:_FLOW",
                &mut panel.orientation_map_text,
                &mut look.noise.orientation_map,
            );
            map_row(
                ui,
                "frequency map",
                "attribute:_SCALE or map.png",
                &mut panel.frequency_map_text,
                &mut look.noise.frequency_map,
            );
            frequency_range_row(ui, &mut look.noise.frequency_range);
            ui.horizontal(|ui| {
                ui.label("layers");
                ui.add(
                    egui::TextEdit::singleline(&mut panel.layers_text)
                        .hint_text("octaves:3, lobes, scales")
                        .desired_width(130.0),
                );
                if ui.button("use").clicked() {
                    look.noise.layers = panel.layers_text.trim().to_string();
                }
            });
            map_row(
                ui,
                "dominance map",
                "attribute:_DOM or map.png",
                &mut panel.dominance_map_text,
                &mut look.noise.dominance_map,
            );
        });
    egui::CollapsingHeader::new("Tone and view")
        .default_open(true)
        .show(ui, |ui| {
            ComboBox::from_label("LUT")
                .selected_text(look.lut.clone())
                .show_ui(ui, |ui| {
                    for name in Lut::names() {
                        if ui.selectable_label(look.lut == *name, *name).clicked() {
                            look.lut = name.to_string();
                            panel.lut_text = look.lut.clone();
                        }
                    }
                });
            ui.horizontal(|ui| {
                ui.label("LUT strip");
                ui.add(egui::TextEdit::singleline(&mut panel.lut_text).desired_width(130.0));
                if ui.button("use").clicked() {
                    look.lut = panel.lut_text.clone();
                }
            });
            ui.add(Slider::new(&mut look.noise.target_contrast, 0.0..=1.0).text("contrast"));
            ui.add(Slider::new(&mut look.noise.min_contrast, 0.0..=1.0).text("min contrast"));
            combo(
                ui,
                "output",
                &mut look.noise.noise_output,
                &[
                    (OutputArg::Value, "value"),
                    (OutputArg::Phase, "phase"),
                    (OutputArg::Intensity, "intensity"),
                ],
            );
            if look.noise.noise_output == OutputArg::Phase {
                combo(
                    ui,
                    "profile",
                    &mut look.noise.phase_profile,
                    &[
                        (ProfileArg::Sine, "sine"),
                        (ProfileArg::Sawtooth, "sawtooth"),
                        (ProfileArg::Square, "square"),
                    ],
                );
            }
            ui.checkbox(&mut look.unlit, "unlit");
            ui.checkbox(&mut look.filter, "filter by the pixel footprint");
            combo(
                ui,
                "camera",
                &mut look.camera,
                &[(CameraArg::Orbit, "orbit"), (CameraArg::Top, "top")],
            );
            let mut split = switches.split.is_some();
            ui.checkbox(&mut split, "split raw | normalized (drag the divider)");
            switches.split = match (split, switches.split) {
                (true, None) => Some(0.5),
                (true, s) => s,
                (false, _) => None,
            };
            ui.checkbox(&mut switches.heat, "contrast heat map");
            ui.checkbox(&mut switches.wire, "wireframe");
            ui.checkbox(&mut switches.samples, "window samples");
            if ui.button("reset view (R)").clicked() {
                actions.reset_view = true;
            }
        });
    egui::CollapsingHeader::new("Files")
        .default_open(false)
        .show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.add(egui::TextEdit::singleline(&mut panel.open_text).desired_width(130.0));
                if ui.button("open").clicked() {
                    actions.open = Some(panel.open_text.clone().into());
                }
                if ui.button("browse").clicked() {
                    let dir = std::path::Path::new(&panel.open_text)
                        .parent()
                        .filter(|p| p.is_dir())
                        .map(|p| p.to_path_buf())
                        .unwrap_or_else(|| PathBuf::from("."));
                    panel.browser = Some(Browser::at(dir));
                }
            });
            ui.horizontal(|ui| {
                ui.add(egui::TextEdit::singleline(&mut panel.preset_text).desired_width(130.0));
                if ui.button("save preset").clicked() {
                    actions.save_preset = Some(panel.preset_text.clone().into());
                }
                if ui.button("load preset").clicked() {
                    actions.load_preset = Some(panel.preset_text.clone().into());
                }
            });
            if ui.button("screenshot (S)").clicked() {
                actions.screenshot = true;
            }
            ui.small("drop a mesh file on the window to open it");
        });
    actions
}

/// The file browser window; returns the mesh picked.
pub fn browser(ctx: &egui::Context, panel: &mut Panel) -> Option<PathBuf> {
    let browser = panel.browser.as_mut()?;
    let mut picked = None;
    let mut open = true;
    let mut go = None;
    egui::Window::new("Open a mesh")
        .open(&mut open)
        .show(ctx, |ui| {
            ui.label(browser.dir.display().to_string());
            if ui.button("..").clicked() {
                go = Some(browser.dir.join(".."));
            }
            egui::ScrollArea::vertical()
                .max_height(300.0)
                .show(ui, |ui| {
                    for (name, is_dir) in &browser.entries {
                        let label = if *is_dir {
                            format!("{name}/")
                        } else {
                            name.clone()
                        };
                        if ui.button(label).clicked() {
                            let path = browser.dir.join(name);
                            if *is_dir {
                                go = Some(path);
                            } else {
                                picked = Some(path);
                            }
                        }
                    }
                });
        });
    if let Some(dir) = go {
        *browser = Browser::at(dir);
    }
    if picked.is_some() || !open {
        panel.browser = None;
    }
    if let Some(path) = &picked {
        panel.open_text = path.display().to_string();
    }
    picked
}
