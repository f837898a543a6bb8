//! The `gabornorm` command line: argument parsing (clap, defaults from
//! [`gabornorm::defaults`]) and the subcommands, each a thin client of the library. Every
//! failure becomes one line on stderr and a non-zero exit; progress bars (indicatif) and
//! "wrote ..." lines are drawn here, never by the library.

mod bake;
mod diff;
mod image;
mod meshes;
pub mod preset;
mod progress;
mod render;
mod shader;
#[cfg(feature = "viewer")]
mod view;

use std::ffi::OsString;
use std::path::PathBuf;

use clap::{Parser, Subcommand};
use gabornorm::render::MAX_IMAGE_SIDE;
use gabornorm::{Error, Remedy, Result, Setting};

pub use progress::Bars;

/// Stationary procedural Gabor noise on meshes (Neyret & Heitz 2016).
#[derive(Parser, Debug)]
#[command(name = "gabornorm", version, about, long_about = None)]
pub struct Cli {
    /// Log more (-v: info, -vv: debug).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a mesh (OBJ, glTF, GLB) with surface Gabor noise.
    #[command(args_override_self = true)]
    Render(render::RenderArgs),
    /// Show a mesh in a window with live controls (the real-time path; see --help).
    #[cfg(feature = "viewer")]
    #[command(args_override_self = true)]
    View(view::ViewArgs),
    /// Export a mesh with its per-vertex contrast (`_CONTRAST`) and a baked noise texture
    /// as a glTF binary.
    #[command(args_override_self = true)]
    Bake(bake::BakeArgs),
    /// Export one look's normalized noise as shaders (WGSL, GLSL, GLSL ES, HLSL, MSL,
    /// SPIR-V) with its data, LUT and a JSON manifest, for another engine.
    #[command(args_override_self = true)]
    Shader(shader::ShaderArgs),
    /// Render the boot and the hat, raw vs normalized, into a folder.
    Demo(render::DemoArgs),
    /// Compare two images (FLIP and per-pixel statistics). Exit status 0: within the
    /// tolerance; 1: the images differ; 2: they cannot be compared (unreadable, different
    /// sizes, bad options).
    Diff(diff::DiffArgs),
    /// Synthesize an image-space noise (random-phase Fourier), raw or renormalized.
    Synth(image::SynthArgs),
    /// Plot the power spectrum and the spectrum of variance of a noise or an image.
    Spectrum(image::SpectrumArgs),
    /// Regenerate every figure of the seed (PNG + index.md/index.html).
    Figures(image::FiguresArgs),
    /// Regenerate the procedural meshes (boot, hat, plane, sphere) as OBJ files.
    GenerateMeshes {
        /// Output folder.
        #[arg(default_value = "meshes")]
        dir: PathBuf,
    },
}

impl Command {
    /// The files and folders the command writes (what an interrupted run must clean up).
    pub fn outputs(&self) -> Vec<PathBuf> {
        match self {
            Command::Render(args) => vec![args.output.clone()],
            Command::Demo(args) => vec![args.dir.clone()],
            Command::Bake(args) => {
                let mut outputs = vec![args.output.clone()];
                if args.shader.is_some() {
                    outputs.push(shader::folder_beside(&args.output));
                }
                outputs
            }
            Command::Shader(args) => vec![args.output.clone()],
            #[cfg(feature = "viewer")]
            Command::View(args) => args.screenshot.iter().cloned().collect(),
            Command::Diff(args) => args.heatmap.iter().cloned().collect(),
            Command::Synth(args) => std::iter::once(args.output.clone())
                .chain(args.contrast_out.clone())
                .collect(),
            Command::Spectrum(args) => vec![args.output.clone()],
            Command::Figures(args) => vec![args.dir.clone()],
            Command::GenerateMeshes { dir } => vec![dir.clone()],
        }
    }
}

/// Parses the command line. A `--preset` file's options are applied before the typed ones,
/// which win. clap's own errors (usage, `--help`) exit here as clap does; a bad preset is
/// an error.
pub fn parse() -> Result<Cli> {
    let argv: Vec<OsString> = std::env::args_os().collect();
    let cli = Cli::parse_from(&argv);
    let (name, preset, files) = match &cli.command {
        Command::Render(args) => ("render", args.preset.clone(), args.external_files),
        Command::Bake(args) => ("bake", args.preset.clone(), args.external_files),
        Command::Shader(args) => ("shader", args.preset.clone(), args.external_files),
        #[cfg(feature = "viewer")]
        Command::View(args) => ("view", args.preset.clone(), args.external_files),
        _ => return Ok(cli),
    };
    match preset {
        Some(preset) => Ok(Cli::parse_from(preset::merge(
            &argv,
            name,
            &preset,
            files.policy(),
        )?)),
        None => Ok(cli),
    }
}

/// A remedy of a [`gabornorm::Error::TooLarge`] in terms of this command line's options.
pub fn remedy(remedy: &Remedy) -> String {
    let flag = match remedy.setting {
        Setting::Stationarity => "-L",
        Setting::Frequency => "--frequency",
        Setting::WindowSpacing => "--window-spacing",
        Setting::ImageSize => "--size",
        Setting::Subdivision => return "pass --no-subdivide".into(),
        Setting::Window => return "use --window tangent".into(),
        Setting::MemoryBudget => {
            return remedy.describe(&format!(
                "{} (now the memory budget)",
                gabornorm::budget::BUDGET_VAR
            ));
        }
    };
    remedy.describe(flag)
}

/// Runs a parsed command line. `Ok(false)` means the command ran but its check failed
/// (`diff` above the tolerance, already reported): exit non-zero without another message.
pub fn run(cli: Cli) -> Result<bool> {
    match cli.command {
        Command::Render(args) => render::render(&args).map(|()| true),
        Command::Demo(args) => render::demo(&args).map(|()| true),
        Command::Bake(args) => bake::run(&args).map(|()| true),
        Command::Shader(args) => shader::run(&args).map(|()| true),
        #[cfg(feature = "viewer")]
        Command::View(args) => view::view(args).map(|()| true),
        Command::Diff(args) => diff::run(&args),
        Command::Synth(args) => image::synth(&args).map(|()| true),
        Command::Spectrum(args) => image::spectrum(&args).map(|()| true),
        Command::Figures(args) => image::figures(&args).map(|()| true),
        Command::GenerateMeshes { dir } => {
            std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
            for path in meshes::write_all(&dir)? {
                crate::say!("wrote {}", path.display());
            }
            Ok(true)
        }
    }
}

/// An image size on the command line: `WIDTHxHEIGHT`, or one number for a square, each
/// side in `1..=MAX_IMAGE_SIDE`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Size {
    pub width: u32,
    pub height: u32,
}

impl Size {
    pub const fn square(side: u32) -> Size {
        Size {
            width: side,
            height: side,
        }
    }
}

impl std::fmt::Display for Size {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}x{}", self.width, self.height)
    }
}

impl std::str::FromStr for Size {
    type Err = String;

    fn from_str(text: &str) -> std::result::Result<Size, String> {
        let parse = |s: &str| {
            s.trim()
                .parse::<u32>()
                .ok()
                .filter(|&v| (1..=MAX_IMAGE_SIDE).contains(&v))
                .ok_or_else(|| {
                    format!("'{text}' is not a size like 512 or 512x256 (1..{MAX_IMAGE_SIDE})")
                })
        };
        match text.split_once(['x', 'X']) {
            Some((w, h)) => Ok(Size {
                width: parse(w)?,
                height: parse(h)?,
            }),
            None => parse(text).map(Size::square),
        }
    }
}

/// Value parsers of the ranged options: clap reports a failure as `invalid value 'TEXT' for
/// '--option <X>': REASON`, quoting what the user typed and naming the option.
pub(crate) mod ranges {
    /// A finite number that fits an `f32` (parsed wide, so that `1e308` is said to be too
    /// large rather than "inf").
    fn number(text: &str) -> Result<f32, String> {
        let wide: f64 = text
            .trim()
            .parse()
            .map_err(|_| "not a number".to_string())?;
        if !wide.is_finite() {
            return Err("not a finite number".into());
        }
        if wide.abs() > f64::from(f32::MAX) {
            return Err(format!("too large (at most {:e})", f32::MAX));
        }
        Ok(wide as f32)
    }

    fn within(text: &str, lo: f32, hi: f32, open: bool) -> Result<f32, String> {
        let v = number(text)?;
        let inside = if open {
            v > lo && v < hi
        } else {
            v >= lo && v <= hi
        };
        if inside {
            Ok(v)
        } else if open {
            Err(format!("must be between {lo} and {hi}, both excluded"))
        } else {
            Err(format!("must be between {lo} and {hi}"))
        }
    }

    /// Any finite number (angles).
    pub fn finite(text: &str) -> Result<f32, String> {
        number(text)
    }

    /// Greater than zero.
    pub fn positive(text: &str) -> Result<f32, String> {
        let v = number(text)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err("must be greater than 0".into())
        }
    }

    /// In `[0, 1]`.
    pub fn unit(text: &str) -> Result<f32, String> {
        within(text, 0.0, 1.0, false)
    }

    /// A LUT contrast, in `[0, 10]`.
    pub fn contrast(text: &str) -> Result<f32, String> {
        within(text, 0.0, 10.0, false)
    }

    /// The surface window's spacing in units of `L`, in `[0.02, 1]`.
    pub fn spacing(text: &str) -> Result<f32, String> {
        within(text, 0.02, 1.0, false)
    }

    /// Impulses per kernel, in `[1, 1024]`.
    pub fn impulses(text: &str) -> Result<f32, String> {
        within(text, 1.0, 1024.0, false)
    }

    /// In `(0, 1)`, both excluded (the split view's divider).
    #[cfg(feature = "viewer")]
    pub fn unit_open(text: &str) -> Result<f32, String> {
        within(text, 0.0, 1.0, true)
    }

    /// A field of view in degrees, in `(0, 180)`.
    pub fn fov(text: &str) -> Result<f32, String> {
        within(text, 0.0, 180.0, true)
    }

    /// Two frequency scales `LOW:HIGH`, each in `FrequencyMap::SCALE_RANGE` (the text is
    /// kept; [`parse_scale_range`] reads it).
    pub fn scale_range(text: &str) -> Result<String, String> {
        parse_scale_range(text).map(|_| text.to_string())
    }

    /// The scales of a `LOW:HIGH` text.
    pub fn parse_scale_range(text: &str) -> Result<(f32, f32), String> {
        let (lo, hi) = gabornorm::maps::FrequencyMap::SCALE_RANGE;
        let expected = || "expected LOW:HIGH, e.g. 0.5:2".to_string();
        let (low, high) = text.split_once(':').ok_or_else(expected)?;
        if high.contains(':') {
            return Err(expected());
        }
        Ok((within(low, lo, hi, false)?, within(high, lo, hi, false)?))
    }

    /// A layering (`gabornorm::layers::Layering::parse`; the text is kept).
    pub fn layering(text: &str) -> Result<String, String> {
        gabornorm::layers::Layering::parse(text)
            .map(|_| text.to_string())
            .map_err(|e| e.to_string())
    }

    /// An image-space frequency in cycles per pixel, in `(0, 0.5)`.
    pub fn pixel_frequency(text: &str) -> Result<f32, String> {
        within(text, 0.0, 0.5, true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn argument_definitions_are_consistent() {
        Cli::command().debug_assert();
    }

    /// Range errors say what is wrong with the text as typed.
    #[test]
    fn range_errors_describe_the_typed_text() {
        assert!(ranges::finite("1e308").unwrap_err().contains("too large"));
        assert_eq!(ranges::finite("abc").unwrap_err(), "not a number");
        assert_eq!(ranges::finite("inf").unwrap_err(), "not a finite number");
        assert_eq!(ranges::finite("3e38"), Ok(3e38));
        let three = ranges::parse_scale_range("1:2:3").unwrap_err();
        assert!(three.contains("LOW:HIGH"), "{three}");
    }

    /// Values an option is fuzzed with: empty, signs, limits of the number types, odd
    /// spellings, separators.
    const HOSTILE_VALUES: [&str; 20] = [
        "",
        "0",
        "-0",
        "-1",
        "1",
        "0.5",
        "1e38",
        "-1e38",
        "1e-45",
        "nan",
        "inf",
        "-inf",
        "99999",
        "4294967296",
        "512x0",
        "8x8",
        "1,5",
        "0x10",
        "ümlaut",
        "--",
    ];

    /// The option parser fuzzed (the brief's "option parser" target): random subcommands
    /// with random options of theirs and hostile values parse to a command or to clap's
    /// error, and a parsed `render` turns into settings or an error, never a panic. Cases:
    /// `GABORNORM_FUZZ_CASES` (default 200).
    #[test]
    fn option_parser_never_panics() {
        use proptest::prelude::*;
        let command = Cli::command();
        let commands: Vec<(String, Vec<String>)> = command
            .get_subcommands()
            .map(|sub| {
                let options = sub
                    .get_arguments()
                    .filter_map(|a| a.get_long().map(|l| format!("--{l}")))
                    .collect();
                (sub.get_name().to_string(), options)
            })
            .collect();
        let cases = std::env::var("GABORNORM_FUZZ_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(200);
        let words = proptest::collection::vec(
            (any::<usize>(), 0..HOSTILE_VALUES.len(), any::<bool>()),
            0..12,
        );
        proptest!(ProptestConfig::with_cases(cases), |(which in 0..commands.len(), words in words)| {
            let (name, options) = &commands[which];
            let mut args = vec!["gabornorm".to_string(), name.clone(), "m.obj".into()];
            for (option, value, separate) in words {
                let Some(option) = options.get(option % options.len().max(1)) else {
                    break;
                };
                let value = HOSTILE_VALUES[value];
                if separate {
                    args.push(option.clone());
                    args.push(value.into());
                } else {
                    args.push(format!("{option}={value}"));
                }
            }
            if let Ok(cli) = Cli::try_parse_from(&args)
                && let Command::Render(render) = cli.command
            {
                let _ = render.job();
            }
        });
    }

    #[test]
    fn sizes_parse_as_squares_or_rectangles_within_the_limit() {
        let size = |text: &str| text.parse::<Size>();
        assert_eq!(size("512"), Ok(Size::square(512)));
        assert_eq!(size("300x200").map(|s| (s.width, s.height)), Ok((300, 200)));
        assert_eq!(size(" 8 X 9 ").map(|s| (s.width, s.height)), Ok((8, 9)));
        assert_eq!(
            Size::square(7).to_string().parse::<Size>(),
            Ok(Size::square(7))
        );
        for bad in ["0", "x", "12x", "-3", "99999", "1.5"] {
            assert!(size(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn defaults_come_from_the_library_defaults() {
        use gabornorm::pipeline::JobSettings;
        let cli = Cli::try_parse_from(["gabornorm", "render", "m.obj", "-o", "o.png"]).unwrap();
        let Command::Render(args) = cli.command else {
            panic!("not a render")
        };
        let job = args.job().unwrap();
        let default = JobSettings::default();
        assert_eq!(job.noise, default.noise);
        assert_eq!(
            job.stationarity_wavelengths,
            default.stationarity_wavelengths
        );
        assert_eq!(job.estimator, default.estimator);
        assert_eq!(job.window, default.window);
        assert_eq!(job.samples, default.samples);
        assert_eq!(job.iterations, default.iterations);
        assert_eq!(job.tone, default.tone);
        assert_eq!(job.camera, default.camera);
        assert_eq!(job.render, default.render);
        assert_eq!(job.subdivide, default.subdivide);
    }
}
