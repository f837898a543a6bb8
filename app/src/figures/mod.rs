//! Regenerates every figure of the seed (Neyret & Heitz 2016, supplemental: Fig. 1-17) as
//! PNG sheets laid out like the originals (`sheets.rs`), plus an index page (`index.md` and
//! `index.html`, `index.rs`) with captions paraphrasing the seed's.
//!
//! Everything is image space (FFT synthesis, [`gabornorm::fourier`], [`gabornorm::authoring`])
//! except Fig. 4's mesh renders, which go through [`gabornorm::pipeline`] like `gabornorm demo`.
//! The look does not depend on the panel size: the wavelength is `size / 16` pixels
//! (at least 8), every length scales with it.

mod index;
mod sheets;

use std::path::{Path, PathBuf};
use std::time::Instant;

use image::RgbImage;

use gabornorm::authoring::{self, Map, Pattern, VaryingConfig, smiley_drawing};
use gabornorm::defaults;
use gabornorm::field::Field;
use gabornorm::fourier::{
    BumpWidth, LobeFilter, LobeSelection, PowerSpectrum, RenormConfig, RenormFilter, RenormMode,
    Renormalizer, amplitude, contrast_field, local_variance, renormalize, synthesize,
    variance_spectrum,
};
use gabornorm::fourier::{low_pass_value, squared_deviation};
use gabornorm::hash::{pcg, stream, unit_float};
use gabornorm::image_io::write_rgb8;
use gabornorm::lut::Lut;
use gabornorm::plots::{self, Range, SpectrumPlot, WHITE};
use gabornorm::progress::Progress;
use gabornorm::spectrum::{Lobe, QuadriArrangement, Spectrum};
use gabornorm::{Error, Result};

/// One figure written by [`write_figures`].
#[derive(Clone, Debug, PartialEq)]
pub struct FigureEntry {
    /// The seed's figure number.
    pub number: u32,
    /// Short title.
    pub title: String,
    /// Caption (Markdown), paraphrasing the seed's and saying what each panel is.
    pub caption: String,
    /// Files written, relative to the output folder.
    pub files: Vec<String>,
    /// Seconds it took.
    pub seconds: f64,
}

/// Options of [`write_figures`].
#[derive(Clone, Debug, PartialEq)]
pub struct FigureOptions {
    /// Side of one panel, pixels (at least 32).
    pub size: usize,
    /// Render Fig. 4's meshes (boot and hat, raw vs normalized; a few seconds).
    pub meshes: bool,
    /// Folder with `boot.obj` and `hat.obj` (generated in memory where missing).
    pub mesh_dir: PathBuf,
    /// Base seed.
    pub seed: u32,
}

impl Default for FigureOptions {
    fn default() -> Self {
        FigureOptions {
            size: defaults::FIGURE_PANEL,
            meshes: true,
            mesh_dir: PathBuf::from("meshes"),
            seed: defaults::SEED,
        }
    }
}

type FigureFn = fn(&Ctx) -> Result<FigureEntry>;

/// Writes every figure of the seed into `out_dir` (created if needed), then `index.md` and
/// `index.html`, reporting one stage (`figures`, one unit per figure) to `progress`.
/// Returns the entries in figure order.
pub fn write_figures(
    out_dir: &Path,
    options: &FigureOptions,
    progress: &dyn Progress,
) -> Result<Vec<FigureEntry>> {
    if options.size < 32 || options.size > 4096 {
        return Err(Error::param(format!(
            "figure panel size must be in [32, 4096], got {}",
            options.size
        )));
    }
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let ctx = Ctx::new(out_dir, options);
    use sheets::*;
    let figures: Vec<(u32, FigureFn)> = vec![
        (1, fig01),
        (2, fig02),
        (3, fig03),
        (4, fig04),
        (5, fig05),
        (6, fig06),
        (7, fig07),
        (8, fig08),
        (9, fig09),
        (10, fig10),
        (11, fig11),
        (12, fig12),
        (13, fig13),
        (14, fig14),
        (15, fig15),
        (16, fig16),
        (17, fig17),
    ];
    progress.begin("figures", figures.len() as u64);
    let mut entries = Vec::with_capacity(figures.len());
    for (_, f) in figures {
        let start = Instant::now();
        let mut entry = f(&ctx)?;
        entry.seconds = start.elapsed().as_secs_f64();
        entries.push(entry);
        progress.advance(1);
    }
    progress.end();
    index::write_index(out_dir, &entries, options)?;
    Ok(entries)
}

// ---------------------------------------------------------------- shared settings

/// Light background and dark spots for the peak LUTs.
const CREAM: [u8; 3] = [236, 222, 190];
const BROWN: [u8; 3] = [48, 32, 24];

struct Ctx<'a> {
    dir: &'a Path,
    options: &'a FigureOptions,
    /// Panel side.
    s: usize,
    /// Dominant frequency, cycles per pixel.
    f0: f32,
    /// Wavelength, pixels.
    lambda: f32,
    seed: u32,
}

impl Ctx<'_> {
    fn new<'a>(dir: &'a Path, options: &'a FigureOptions) -> Ctx<'a> {
        let lambda = (options.size as f32 / 16.0).max(8.0);
        Ctx {
            dir,
            options,
            s: options.size,
            f0: 1.0 / lambda,
            lambda,
            seed: options.seed,
        }
    }

    fn seed(&self, k: u32) -> u32 {
        pcg(self.seed.wrapping_mul(0x9e37_79b9) ^ k)
    }

    fn bilobe(&self, orientation: f32) -> Spectrum {
        Spectrum::BiLobe {
            frequency: self.f0,
            orientation,
            width: self.f0 / 8.0,
        }
    }

    fn ring(&self) -> Spectrum {
        Spectrum::Ring {
            frequency: self.f0,
            width: self.f0 / 8.0,
        }
    }

    fn hexa(&self, frequencies: Vec<f32>) -> Spectrum {
        Spectrum::HexaLobe {
            frequencies,
            orientation: 0.0,
            width: self.f0 / 8.0,
        }
    }

    fn quadri(&self, arrangement: QuadriArrangement) -> Spectrum {
        Spectrum::QuadriLobe {
            frequency: self.f0,
            orientation: 0.3,
            width: self.f0 / 8.0,
            arrangement,
        }
    }

    fn noise(&self, spectrum: &Spectrum, k: u32) -> Result<Field> {
        synthesize(spectrum, self.s, self.s, self.seed(k))
    }

    /// Quality mode, 5 iterations, binary footprint, no diagnostics.
    fn quality(&self, stationarity: f32) -> RenormConfig {
        RenormConfig {
            diagnostics: false,
            ..RenormConfig::new(stationarity)
        }
    }

    fn simple(&self, stationarity: f32) -> RenormConfig {
        RenormConfig {
            mode: RenormMode::Simple,
            ..self.quality(stationarity)
        }
    }

    /// The default stationarity scale, 1.5 wavelengths.
    fn l(&self) -> f32 {
        1.5 * self.lambda
    }

    fn plot(&self, max_frequency: f32) -> SpectrumPlot {
        SpectrumPlot::new(self.s as u32, max_frequency)
    }

    fn save(&self, name: &str, image: &RgbImage) -> Result<String> {
        write_rgb8(self.dir.join(name), image)?;
        Ok(name.to_string())
    }

    fn gap(&self) -> u32 {
        (self.s as u32 / 64).max(2)
    }

    fn sheet(&self, panels: &[RgbImage], columns: usize) -> RgbImage {
        plots::grid(panels, columns, self.gap(), WHITE)
    }

    fn inset(&self, image: &RgbImage, spectrum: &Spectrum) -> Result<RgbImage> {
        plots::with_psd_inset(image, spectrum, 3.0 * self.f0, 0.25)
    }
}

fn entry(number: u32, title: &str, caption: String, files: Vec<String>) -> FigureEntry {
    FigureEntry {
        number,
        title: title.to_string(),
        caption,
        files,
        seconds: 0.0,
    }
}

fn lab(image: RgbImage, text: &str) -> RgbImage {
    plots::labelled(image, text)
}

fn peaks(threshold: f32) -> Lut {
    authoring::peaks_lut(threshold, 0.08, 0.2, CREAM, BROWN)
}

fn terrain() -> Lut {
    Lut::from_stops(&[
        (0.0, [60, 80, 55]),
        (0.45, [120, 130, 80]),
        (0.7, [200, 190, 150]),
        (1.0, [238, 230, 208]),
    ])
    .unwrap_or_else(|_| Lut::gray())
}

fn cells_lut() -> Lut {
    Lut::from_stops(&[
        (0.0, [30, 40, 25]),
        (0.14, [30, 40, 25]),
        (0.26, [150, 190, 110]),
        (1.0, [225, 245, 190]),
    ])
    .unwrap_or_else(|_| Lut::gray())
}

/// Mean of the variance spectra of `seeds` realizations, DC zeroed.
fn mean_variance_spectrum(c: &Ctx, spectrum: &Spectrum, seeds: u32) -> Result<PowerSpectrum> {
    let mut acc: Option<PowerSpectrum> = None;
    for k in 0..seeds {
        let p = variance_spectrum(&c.noise(spectrum, 800 + k)?)?;
        match &mut acc {
            None => acc = Some(p),
            Some(a) => a.data.iter_mut().zip(&p.data).for_each(|(a, b)| *a += b),
        }
    }
    let mut p = acc.ok_or_else(|| Error::param("no realization"))?;
    p.data[0] = 0.0;
    Ok(p)
}
