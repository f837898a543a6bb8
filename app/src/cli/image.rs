//! The image-space commands: `gabornorm synth` (random-phase noise, raw or renormalized,
//! under optional content constraints and contrast maps), `gabornorm spectrum` (PSD and
//! spectrum-of-variance plots) and `gabornorm figures` (the seed's Fig. 1-17).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use crate::figures::{FigureOptions, write_figures};
use clap::{Args, ValueEnum};
use gabornorm::analysis::contrast_cv;
use gabornorm::authoring;
use gabornorm::defaults;
use gabornorm::field::Field;
use gabornorm::fourier::low_pass_value;
use gabornorm::fourier::{
    BumpWidth, Footprint, LobeFilter, LobeSelection, RenormConfig, RenormFilter, RenormMode,
    amplitude, contrast_field, renormalize_with_amplitude, synthesize,
};
use gabornorm::image_io;
use gabornorm::lut::Lut;
use gabornorm::pipeline::{NoiseSettings, SpectrumChoice};
use gabornorm::plots::{self, Range, SpectrumPlot};
use gabornorm::progress::NoProgress;
use gabornorm::shading::lut_coordinate;
use gabornorm::spectrum::Spectrum;
use gabornorm::{Error, Result};
use image::RgbImage;

use super::{Bars, Size, ranges};

/// Normalization of `synth` and `spectrum`.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum ModeArg {
    /// No normalization.
    Raw,
    /// One renormalization pass (seed Fig. 9b).
    Simple,
    /// Iterated renormalization with spectrum reprofiling (seed Fig. 9c).
    Quality,
}

/// Footprint of the quality mode's spectrum reprofiling.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum FootprintArg {
    /// `K > 0` (the seed's).
    Binary,
    /// `1 - exp(-K / softness)`.
    Smooth,
}

/// Lobe selection in the spectrum of variance (seed Fig. 14, 15).
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum SelectArg {
    /// Collect the central lobe only (the plain low-pass, as bumps).
    Central,
    /// Collect the central and interference lobes: removes the interferences.
    NoInterference,
    /// Collect the central and harmonic lobes: only the interferences remain.
    InterferenceOnly,
}

impl SelectArg {
    fn selection(self) -> LobeSelection {
        match self {
            SelectArg::Central => LobeSelection::CENTRAL,
            SelectArg::NoInterference => LobeSelection::REMOVE_INTERFERENCES,
            SelectArg::InterferenceOnly => LobeSelection::KEEP_ONLY_INTERFERENCES,
        }
    }
}

/// What `spectrum` plots.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum PlotArg {
    /// The power spectrum.
    Psd,
    /// The spectrum of variance.
    Variance,
    /// Both, side by side.
    Both,
}

/// Quality-mode iterations: 1 to 64 (the loop converges roughly as 1/k; 10 iterations reach
/// a contrast CV of 0.010 on the test's bi-lobe).
fn iterations(text: &str) -> std::result::Result<usize, String> {
    match text.trim().parse::<usize>() {
        Ok(n) if (1..=64).contains(&n) => Ok(n),
        _ => Err("must be a whole number from 1 to 64".into()),
    }
}

/// Options of `gabornorm synth`: image-space noise, raw or renormalized.
#[derive(Args, Debug, Clone)]
pub struct SynthArgs {
    /// Output PNG.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Spectrum: bilobe, ring, quadri, quadri-aligned, hexa, hexa-multiscale, or a PSD image
    /// (grayscale, DC at the centre, borders at twice the frequency).
    #[arg(long, default_value = "ring")]
    pub psd: String,
    /// Image size, WIDTHxHEIGHT or one number for a square.
    #[arg(long, default_value_t = Size::square(defaults::SYNTH_SIDE as u32))]
    pub size: Size,
    /// Dominant frequency, cycles per pixel.
    #[arg(long, default_value_t = defaults::IMAGE_FREQUENCY, value_parser = ranges::pixel_frequency, allow_negative_numbers = true)]
    pub frequency: f32,
    /// Lobe width (frequency std) relative to the frequency.
    #[arg(long, default_value_t = defaults::LOBE_WIDTH, value_parser = ranges::positive, allow_negative_numbers = true)]
    pub lobe_width: f32,
    /// Orientation of the first lobe, degrees.
    #[arg(long, default_value_t = 0.0, value_parser = ranges::finite, allow_negative_numbers = true)]
    pub orientation: f32,
    /// Stationarity scale L (std of the Gaussian window), pixels.
    #[arg(short = 'L', long = "stationarity", default_value_t = defaults::IMAGE_STATIONARITY, value_parser = ranges::positive, allow_negative_numbers = true)]
    pub stationarity: f32,
    /// Normalization.
    #[arg(long, value_enum, default_value_t = ModeArg::Quality)]
    pub mode: ModeArg,
    /// Quality-mode iterations.
    #[arg(long, default_value_t = defaults::RENORM_ITERATIONS, value_parser = iterations)]
    pub iterations: usize,
    /// Quality-mode footprint.
    #[arg(long, value_enum, default_value_t = FootprintArg::Binary)]
    pub footprint: FootprintArg,
    /// Softness of the smooth footprint.
    #[arg(long, default_value_t = defaults::FOOTPRINT_SOFTNESS, value_parser = ranges::positive, allow_negative_numbers = true)]
    pub softness: f32,
    /// Lobe selection filter instead of the low-pass (lobe spectra only).
    #[arg(long, value_enum)]
    pub select: Option<SelectArg>,
    /// The seed's minC: contrast floor relative to the maximum contrast.
    #[arg(long, default_value_t = defaults::RENORM_MIN_CONTRAST, value_parser = ranges::positive, allow_negative_numbers = true)]
    pub min_contrast: f32,
    /// Colour LUT (gray, boot, spots, stripes, hat, heat, or a PNG strip) [default: gray].
    #[arg(long)]
    pub lut: Option<String>,
    /// Output contrast: LUT coordinate = 0.5 + contrast x (unit-variance noise).
    #[arg(long = "contrast", default_value_t = defaults::TARGET_CONTRAST, value_parser = ranges::positive, allow_negative_numbers = true)]
    pub target_contrast: f32,
    /// Also write the contrast field (local std at L) of the output (with --compare: raw |
    /// output) to this PNG (heat LUT; 16-bit gray with --16bit).
    #[arg(long, value_name = "C.png")]
    pub contrast_out: Option<PathBuf>,
    /// Write the field as 16-bit gray (LUT coordinate) instead of through the LUT.
    #[arg(long = "16bit")]
    pub sixteen_bit: bool,
    /// A drawing (image) for the content constraint: normalizes lerp(drawing, noise, w).
    #[arg(long, value_name = "IMG")]
    pub input: Option<PathBuf>,
    /// The noise's weight w in lerp(drawing, noise, w).
    #[arg(long, default_value_t = 0.5, value_parser = ranges::unit, allow_negative_numbers = true)]
    pub weight: f32,
    /// Target contrast map (image, luma in [0, 1]) multiplying the normalized noise.
    #[arg(long, value_name = "IMG")]
    pub contrast_map: Option<PathBuf>,
    /// Write the raw noise and the result side by side.
    #[arg(long)]
    pub compare: bool,
    /// Add a PSD snippet in the bottom right corner.
    #[arg(long)]
    pub inset: bool,
    /// Print the contrast CV before and after (a direct measurement: slow on big images).
    #[arg(long)]
    pub stats: bool,
    /// Random seed.
    #[arg(long, default_value_t = defaults::SEED)]
    pub seed: u32,
}

/// Options of `gabornorm spectrum`: PSD and spectrum-of-variance plots of a spectrum's noise
/// or of an image.
#[derive(Args, Debug, Clone)]
pub struct SpectrumArgs {
    /// Output PNG.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Spectrum (as for `synth`); with --input it only serves --select.
    #[arg(long, default_value = "bilobe")]
    pub psd: String,
    /// Analyse this image instead of a synthesized noise.
    #[arg(long, value_name = "IMG")]
    pub input: Option<PathBuf>,
    /// Size of the synthesized noise, WIDTHxHEIGHT or one number.
    #[arg(long, default_value_t = Size::square(defaults::SPECTRUM_SIDE as u32))]
    pub size: Size,
    /// Dominant frequency, cycles per pixel.
    #[arg(long, default_value_t = defaults::IMAGE_FREQUENCY, value_parser = ranges::pixel_frequency, allow_negative_numbers = true)]
    pub frequency: f32,
    /// Lobe width relative to the frequency.
    #[arg(long, default_value_t = defaults::LOBE_WIDTH, value_parser = ranges::positive, allow_negative_numbers = true)]
    pub lobe_width: f32,
    /// Orientation of the first lobe, degrees.
    #[arg(long, default_value_t = 0.0, value_parser = ranges::finite, allow_negative_numbers = true)]
    pub orientation: f32,
    /// Random seed.
    #[arg(long, default_value_t = defaults::SEED)]
    pub seed: u32,
    /// What to plot.
    #[arg(long, value_enum, default_value_t = PlotArg::Both)]
    pub plot: PlotArg,
    /// Overlay this lobe-selection filter (red) on the variance spectrum.
    #[arg(long, value_enum)]
    pub select: Option<SelectArg>,
    /// Overlay the low-pass window of the stationarity scale (green) on the variance spectrum.
    #[arg(long)]
    pub window: bool,
    /// Stationarity scale L, pixels (window overlay, normalization).
    #[arg(short = 'L', long = "stationarity", default_value_t = defaults::IMAGE_STATIONARITY, value_parser = ranges::positive, allow_negative_numbers = true)]
    pub stationarity: f32,
    /// Normalize the noise first (then the plots show the result's spectra).
    #[arg(long, value_enum, default_value_t = ModeArg::Raw)]
    pub mode: ModeArg,
    /// Largest frequency shown, cycles per pixel [default: 4 x frequency, 0.5 for --input].
    #[arg(long)]
    pub max_frequency: Option<f32>,
    /// Log-scale range, decades.
    #[arg(long, default_value_t = 4.0)]
    pub decades: f32,
    /// Side of each plot, pixels.
    #[arg(long, default_value_t = 384)]
    pub plot_size: u32,
    /// Heat colour map instead of gray.
    #[arg(long)]
    pub heat: bool,
}

/// Options of `gabornorm figures`.
#[derive(Args, Debug, Clone)]
pub struct FiguresArgs {
    /// Output folder (PNG figures, index.md, index.html).
    #[arg(default_value = "out/figures")]
    pub dir: PathBuf,
    /// Side of one panel, pixels.
    #[arg(long, default_value_t = defaults::FIGURE_PANEL)]
    pub size: usize,
    /// Skip Fig. 4's mesh renders.
    #[arg(long)]
    pub no_meshes: bool,
    /// Folder with boot.obj and hat.obj (generated in memory where missing).
    #[arg(long, default_value = "meshes")]
    pub meshes: PathBuf,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Random seed.
    #[arg(long, default_value_t = defaults::SEED)]
    pub seed: u32,
}

/// The 2D spectrum named by `psd` at `frequency` cycles per pixel.
fn cli_spectrum(psd: &str, frequency: f32, lobe_width: f32, orientation: f32) -> Result<Spectrum> {
    let choice = SpectrumChoice::parse(psd)?;
    if choice == SpectrumChoice::Solid {
        return Err(Error::param(
            "'solid' is a 3D spectrum: image-space noise needs a 2D one",
        ));
    }
    NoiseSettings {
        spectrum: choice,
        orientation_deg: orientation,
        relative_width: lobe_width,
        ..NoiseSettings::default()
    }
    .spectrum(frequency)
}

/// The normalization options shared by `synth` and `spectrum`.
struct RenormChoice {
    mode: ModeArg,
    stationarity: f32,
    iterations: usize,
    footprint: FootprintArg,
    softness: f32,
    min_contrast: f32,
    select: Option<SelectArg>,
}

impl RenormChoice {
    /// The renormalization config (diagnostics off); `spectrum` serves the lobe selection.
    fn config(&self, spectrum: Option<&Spectrum>) -> Result<RenormConfig> {
        let mut config = RenormConfig::new(self.stationarity);
        config.diagnostics = false;
        config.min_contrast = self.min_contrast;
        config.mode = match self.mode {
            ModeArg::Raw | ModeArg::Simple => RenormMode::Simple,
            ModeArg::Quality => RenormMode::Quality {
                iterations: self.iterations,
                footprint: match self.footprint {
                    FootprintArg::Binary => Footprint::Binary,
                    FootprintArg::Smooth => Footprint::Smooth {
                        softness: self.softness,
                    },
                },
            },
        };
        if let Some(sel) = self.select {
            let spectrum =
                spectrum.ok_or_else(|| Error::param("--select needs a lobe spectrum (--psd)"))?;
            config.filter = RenormFilter::Lobes(LobeFilter::new(
                spectrum,
                sel.selection(),
                BumpWidth::LobeScale(2.0),
            )?);
        }
        Ok(config)
    }
}

/// `gabornorm synth`: synthesizes an image-space noise (random-phase Fourier synthesis),
/// optionally under a content constraint (`--input`, `--weight`), renormalizes it (`--mode`),
/// applies a contrast map, and writes it through a LUT (or as 16-bit gray), plus optionally
/// its contrast field.
pub fn synth(args: &SynthArgs) -> Result<()> {
    image_io::check_png_output(&args.output)?;
    if let Some(p) = &args.contrast_out {
        image_io::check_png_output(p)?;
    }
    let (w, h) = (args.size.width as usize, args.size.height as usize);
    let spectrum = cli_spectrum(&args.psd, args.frequency, args.lobe_width, args.orientation)?;
    let config = RenormChoice {
        mode: args.mode,
        stationarity: args.stationarity,
        iterations: args.iterations,
        footprint: args.footprint,
        softness: args.softness,
        min_contrast: args.min_contrast,
        select: args.select,
    }
    .config(Some(&spectrum))?;
    let lut = match &args.lut {
        Some(name) => Lut::parse(name)?,
        None => Lut::gray(),
    };
    let drawing = args
        .input
        .as_deref()
        .map(|p| authoring::read_map(p, w, h))
        .transpose()?;
    let map = args
        .contrast_map
        .as_deref()
        .map(|p| authoring::read_map(p, w, h))
        .transpose()?;
    let start = Instant::now();
    let raw = synthesize(&spectrum, w, h, args.seed)?;
    let k = amplitude(&spectrum, w, h)?;
    let mut out = match (&drawing, args.mode) {
        (Some(d), ModeArg::Raw) => {
            let mut d = d.clone();
            d.standardize();
            let mut m = Field {
                data: d
                    .data
                    .iter()
                    .zip(&raw.data)
                    .map(|(&d, &n)| (1.0 - args.weight) * d + args.weight * n)
                    .collect(),
                ..raw.clone()
            };
            m.standardize();
            m
        }
        (Some(d), _) => authoring::content_constraint(d, &raw, args.weight, &k, &config)?.image,
        (None, ModeArg::Raw) => raw.clone(),
        (None, _) => renormalize_with_amplitude(&raw, Some(&k), &config)?.image,
    };
    if let Some(m) = &map {
        out = authoring::apply_contrast_map(&out, m)?;
    }
    let stats = args.stats.then(|| {
        let cv = |f: &Field| contrast_cv(f, args.stationarity);
        (cv(&raw), cv(&out))
    });
    let staged = if args.sixteen_bit {
        // The LUT coordinate 0.5 + contrast * v over 16 bits (v standardized, except for a
        // contrast-mapped output, whose scale is the map's).
        let coordinates = |f: &Field, absolute: bool| -> Field {
            let mut v = f.clone();
            if !absolute {
                v.standardize();
            }
            v.data
                .iter_mut()
                .for_each(|v| *v = lut_coordinate(*v, args.target_contrast));
            v
        };
        let result = coordinates(&out, map.is_some());
        let field = if args.compare {
            Field::side_by_side(&coordinates(&raw, false), &result)
        } else {
            result
        };
        image_io::stage_gray16(&args.output, &field, 0.0, 1.0)?
    } else {
        let result = colour(&out, &lut, args.target_contrast, map.is_some());
        let img = if args.compare {
            let before = plots::lut_image(&raw, &lut, args.target_contrast);
            image_io::side_by_side(&before, &result, 0, plots::WHITE)
        } else {
            result
        };
        let img = if args.inset {
            plots::with_psd_inset(&img, &spectrum, 3.0 * args.frequency, 0.2)?
        } else {
            img
        };
        image_io::stage_rgb8(&args.output, &img)?
    };
    // Both outputs are staged before either is put in place: a failure leaves neither.
    let contrast_staged = match &args.contrast_out {
        None => None,
        Some(path) => {
            let c_out = contrast_field(&out, args.stationarity)?;
            let c_field = if args.compare {
                Field::side_by_side(&contrast_field(&raw, args.stationarity)?, &c_out)
            } else {
                c_out
            };
            Some(if args.sixteen_bit {
                let (_, hi) = plots::range_of(&c_field, Range::MinMax);
                image_io::stage_gray16(path, &c_field, 0.0, hi)?
            } else {
                image_io::stage_rgb8(path, &plots::contrast_image_from_zero(&c_field))?
            })
        }
    };
    staged.commit()?;
    if let (Some(staged), Some(path)) = (contrast_staged, &args.contrast_out) {
        staged.commit()?;
        crate::say!("wrote {}", path.display());
    }
    let mut line = format!(
        "wrote {} ({w}x{h}, {:?}) in {:.2} s",
        args.output.display(),
        args.mode,
        start.elapsed().as_secs_f32()
    );
    if let Some((a, b)) = stats {
        let _ = write!(
            line,
            "; contrast CV at L = {}: {a:.4} -> {b:.4}",
            args.stationarity
        );
    }
    crate::say!("{line}");
    Ok(())
}

/// Through the LUT: a contrast-mapped field keeps its absolute scale (the map is the
/// contrast), others are standardized by [`plots::lut_image`].
fn colour(field: &Field, lut: &Lut, contrast: f32, absolute: bool) -> RgbImage {
    if absolute {
        let k = 0.5 / contrast.max(1e-6);
        plots::field_image(field, Range::Fixed(-k, k), lut)
    } else {
        plots::lut_image(field, lut, contrast)
    }
}

/// `gabornorm spectrum`: PSD and spectrum-of-variance plots (log scale, DC at the centre) of
/// a spectrum's noise or of an input image, with an optional lobe filter (red) or
/// stationarity window (green) overlaid on the variance spectrum.
pub fn spectrum(args: &SpectrumArgs) -> Result<()> {
    image_io::check_png_output(&args.output)?;
    if args.plot_size < 16 || args.plot_size > 4096 {
        return Err(Error::param("--plot-size must be in [16, 4096]"));
    }
    let needs_spectrum =
        args.input.is_none() || args.select.is_some() || args.mode == ModeArg::Quality;
    let spectrum = if needs_spectrum {
        Some(cli_spectrum(
            &args.psd,
            args.frequency,
            args.lobe_width,
            args.orientation,
        )?)
    } else {
        None
    };
    let field = match &args.input {
        Some(path) => image_io::read_gray(path)?,
        None => {
            let s = spectrum
                .as_ref()
                .ok_or_else(|| Error::param("no spectrum"))?;
            synthesize(
                s,
                args.size.width as usize,
                args.size.height as usize,
                args.seed,
            )?
        }
    };
    let field = if args.mode == ModeArg::Raw {
        field
    } else {
        let config = RenormChoice {
            mode: args.mode,
            stationarity: args.stationarity,
            iterations: defaults::RENORM_ITERATIONS,
            footprint: FootprintArg::Binary,
            softness: defaults::FOOTPRINT_SOFTNESS,
            min_contrast: defaults::RENORM_MIN_CONTRAST,
            select: args.select,
        }
        .config(spectrum.as_ref())?;
        let k = match &spectrum {
            Some(s) => Some(amplitude(s, field.width, field.height)?),
            None => None,
        };
        renormalize_with_amplitude(&field, k.as_ref(), &config)?.image
    };
    let max_f = args.max_frequency.unwrap_or(if args.input.is_some() {
        0.5
    } else {
        4.0 * args.frequency
    });
    let mut plot = SpectrumPlot::new(args.plot_size, max_f);
    plot.decades = args.decades;
    if args.heat {
        plot.lut = Lut::heat();
    }
    let mut panels = Vec::new();
    if matches!(args.plot, PlotArg::Psd | PlotArg::Both) {
        panels.push(plots::labelled(plots::psd_plot(&field, &plot)?, "psd"));
    }
    if matches!(args.plot, PlotArg::Variance | PlotArg::Both) {
        let mut v = plots::variance_spectrum_plot(&field, &plot)?;
        if args.window {
            let l = args.stationarity;
            plots::overlay_filter(&mut v, &plot, |f| low_pass_value(f, l), plots::GREEN, 0.5);
        }
        if let (Some(sel), Some(s)) = (args.select, &spectrum) {
            let filter = LobeFilter::new(s, sel.selection(), BumpWidth::LobeScale(2.0))?;
            plots::overlay_filter(&mut v, &plot, |f| filter.value(f), plots::RED, 0.5);
        }
        panels.push(plots::labelled(v, "variance"));
    }
    image_io::write_rgb8(&args.output, &plots::row(&panels, 4))?;
    crate::say!(
        "wrote {} ({}x{} field, frequencies up to {max_f} cycles/px)",
        args.output.display(),
        field.width,
        field.height
    );
    Ok(())
}

/// `gabornorm figures OUTDIR`: every figure of the seed, plus `index.md` and `index.html`.
pub fn figures(args: &FiguresArgs) -> Result<()> {
    let start = Instant::now();
    let options = FigureOptions {
        size: args.size,
        meshes: !args.no_meshes,
        mesh_dir: args.meshes.clone(),
        seed: args.seed,
    };
    let entries = if args.quiet {
        write_figures(&args.dir, &options, &NoProgress)?
    } else {
        write_figures(&args.dir, &options, &Bars::new())?
    };
    let files: usize = entries.iter().map(|e| e.files.len()).sum();
    crate::say!(
        "wrote {} figures ({files} files) and {} in {:.1} s",
        entries.len(),
        args.dir.join("index.md").display(),
        start.elapsed().as_secs_f32()
    );
    Ok(())
}
