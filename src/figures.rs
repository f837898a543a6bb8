//! Regenerates every figure of the seed (Neyret & Heitz 2016, supplemental: Fig. 1-17) as
//! PNG sheets laid out like the originals, plus an index page (`index.md` and `index.html`)
//! with captions paraphrasing the seed's; and the image-space commands `synth`, `spectrum`
//! and `figures` (their clap [`Args`] and run functions, wired into [`crate::cli`]).
//!
//! Everything is image space (FFT synthesis, [`crate::fourier`], [`crate::authoring`])
//! except Fig. 4's mesh renders, which go through [`crate::pipeline`] like `gabornorm demo`.
//! The look does not depend on the panel size: the wavelength is `size / 16` pixels
//! (at least 8), every length scales with it.

use std::f32::consts::{PI, TAU};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, ValueEnum};
use glam::Vec2;
use image::RgbImage;

use crate::authoring::{self, Map, Pattern, VaryingConfig};
use crate::error::{Error, Result};
use crate::fourier::variance::{low_pass_value, squared_deviation};
use crate::fourier::{
    BumpWidth, Field, Footprint, LobeFilter, LobeSelection, PowerSpectrum, RenormConfig,
    RenormFilter, RenormMode, Renormalizer, amplitude, contrast_field, local_variance, renormalize,
    renormalize_with_amplitude, synthesize, variance_spectrum,
};
use crate::hash::{pcg, stream, unit_float};
use crate::image_io::write_rgb8;
use crate::lut::Lut;
use crate::plots::{self, Range, SpectrumPlot, WHITE};
use crate::spectrum::{Lobe, QuadriArrangement, Spectrum};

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

/// Options of [`write_figures_with`].
#[derive(Clone, Debug, PartialEq)]
pub struct FigureOptions {
    /// Side of one panel, pixels (at least 32).
    pub size: usize,
    /// Show a progress bar on stderr.
    pub progress: bool,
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
            size: 256,
            progress: true,
            meshes: true,
            mesh_dir: PathBuf::from("meshes"),
            seed: 1,
        }
    }
}

/// Writes every figure of the seed into `out_dir` (created if needed) at `size` pixels per
/// panel, with a progress bar when `progress`, then `index.md` and `index.html`. Returns
/// the entries in figure order.
pub fn write_figures(out_dir: &Path, size: usize, progress: bool) -> Result<Vec<FigureEntry>> {
    write_figures_with(
        out_dir,
        &FigureOptions {
            size,
            progress,
            ..FigureOptions::default()
        },
    )
}

type FigureFn = fn(&Ctx) -> Result<FigureEntry>;

/// [`write_figures`] with every option.
pub fn write_figures_with(out_dir: &Path, options: &FigureOptions) -> Result<Vec<FigureEntry>> {
    if options.size < 32 || options.size > 4096 {
        return Err(Error::param(format!(
            "figure panel size must be in [32, 4096], got {}",
            options.size
        )));
    }
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let ctx = Ctx::new(out_dir, options);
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
    let bar = if options.progress {
        let bar = indicatif::ProgressBar::new(figures.len() as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "figures [{bar:30}] {pos}/{len} {msg} ({elapsed})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut entries = Vec::with_capacity(figures.len());
    for (number, f) in figures {
        bar.set_message(format!("Fig. {number}"));
        let start = Instant::now();
        let mut entry = f(&ctx)?;
        entry.seconds = start.elapsed().as_secs_f64();
        entries.push(entry);
        bar.inc(1);
    }
    bar.finish_and_clear();
    write_index(out_dir, &entries, options)?;
    Ok(entries)
}

/// The Markdown and HTML index pages.
fn write_index(out_dir: &Path, entries: &[FigureEntry], options: &FigureOptions) -> Result<()> {
    let total: f64 = entries.iter().map(|e| e.seconds).sum();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Figures of Neyret & Heitz 2016, regenerated by gabornorm\n\n\
         *Understanding and controlling contrast oscillations in stochastic texture algorithms \
         using Spectrum of Variance* (supplemental material). Panels of {s}x{s} pixels, \
         generated by `gabornorm figures` in {total:.1} s. Spectra are drawn on a log scale \
         with DC at the centre (f_y up); contrast fields use the heat LUT.\n",
        s = options.size
    );
    let mut html = String::from(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>gabornorm figures</title>\
         <style>body{font-family:sans-serif;max-width:1100px;margin:auto}img{max-width:100%}\
         figure{margin:2em 0}pre{background:#f4f4f4;padding:.5em}</style></head><body>\n\
         <h1>Figures of Neyret &amp; Heitz 2016, regenerated by gabornorm</h1>\n",
    );
    for e in entries {
        let _ = writeln!(md, "## Figure {}: {}\n", e.number, e.title);
        for f in &e.files {
            if f.ends_with(".png") {
                let _ = writeln!(md, "![Figure {} ({f})]({f})\n", e.number);
            } else {
                let _ = writeln!(md, "File: [{f}]({f})\n");
            }
        }
        let _ = writeln!(md, "{}\n", e.caption.trim());
        let _ = writeln!(
            html,
            "<figure><h2>Figure {}: {}</h2>",
            e.number,
            escape(&e.title)
        );
        for f in &e.files {
            if f.ends_with(".png") {
                let _ = writeln!(html, "<img src=\"{f}\" alt=\"Figure {}\">", e.number);
            } else {
                let _ = writeln!(html, "<p><a href=\"{f}\">{f}</a></p>");
            }
        }
        let _ = writeln!(
            html,
            "<figcaption>{}</figcaption></figure>",
            markdown_to_html(&e.caption)
        );
    }
    html.push_str("</body></html>\n");
    write_text(&out_dir.join("index.md"), &md)?;
    write_text(&out_dir.join("index.html"), &html)
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Just enough Markdown for the captions: paragraphs, ``` code blocks, `code`, *emphasis*.
fn markdown_to_html(md: &str) -> String {
    let mut out = String::new();
    let mut in_code = false;
    let mut para = String::new();
    let flush = |para: &mut String, out: &mut String| {
        if !para.trim().is_empty() {
            let mut p = String::new();
            for (i, part) in escape(para.trim()).split('`').enumerate() {
                if i % 2 == 1 {
                    let _ = write!(p, "<code>{part}</code>");
                } else {
                    p.push_str(part);
                }
            }
            let _ = writeln!(out, "<p>{p}</p>");
        }
        para.clear();
    };
    for line in md.lines() {
        if line.trim_start().starts_with("```") {
            if in_code {
                out.push_str("</pre>\n");
            } else {
                flush(&mut para, &mut out);
                out.push_str("<pre>");
            }
            in_code = !in_code;
        } else if in_code {
            let _ = writeln!(out, "{}", escape(line));
        } else if line.trim().is_empty() {
            flush(&mut para, &mut out);
        } else {
            para.push_str(line);
            para.push(' ');
        }
    }
    if in_code {
        out.push_str("</pre>\n");
    }
    flush(&mut para, &mut out);
    out
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).map_err(|e| Error::io(path, e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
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

/// A smiley drawn with strokes `stroke` pixels wide (1 on the strokes, 0 elsewhere): the
/// drawing of Fig. 13.
pub fn smiley_drawing(size: usize, stroke: f32) -> Field {
    let s = size as f32;
    Field::from_fn(size, size, |x, y| {
        let (x, y) = (x as f32 + 0.5 - s / 2.0, y as f32 + 0.5 - s / 2.0);
        let r = (x * x + y * y).sqrt();
        let face = (r - 0.38 * s).abs() < stroke / 2.0;
        let eye = |ex: f32| ((x - ex).powi(2) + (y + 0.12 * s).powi(2)).sqrt() < 0.05 * s;
        let mouth = (r - 0.22 * s).abs() < stroke / 2.0 && y > 0.08 * s;
        if face || eye(-0.14 * s) || eye(0.14 * s) || mouth {
            1.0
        } else {
            0.0
        }
    })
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

// ---------------------------------------------------------------- Fig. 1

fn fig01(c: &Ctx) -> Result<FigureEntry> {
    let (bi, ring) = (c.bilobe(0.5), c.ring());
    let l = c.l();
    let raw = c.noise(&bi, 1)?;
    let norm = renormalize(&raw, &bi, &c.quality(l))?.image;
    let ring_raw = c.noise(&ring, 2)?;
    let ring_total = renormalize(&ring_raw, &ring, &c.quality(0.3 * c.lambda))?.image;
    // (d) cellular: walls at the zero crossings of the height relative to the extrema.
    let h = authoring::relative_height(&c.noise(&ring, 3)?, 0.0)?;
    let cells = Field {
        data: h.data.iter().map(|v| v.abs()).collect(),
        ..h.clone()
    };
    // (e) content constraint.
    let drawing = smiley_drawing(c.s, 0.5 * c.lambda);
    let k_ring = amplitude(&ring, c.s, c.s)?;
    let content =
        authoring::content_constraint(&drawing, &c.noise(&ring, 4)?, 0.4, &k_ring, &c.quality(l))?;
    // (f) height map: four terraces between every trough and crest.
    let height = authoring::relative_height(&c.noise(&ring, 5)?, 0.2 * c.lambda)?;
    let relief = authoring::height_profile(&height, authoring::terraces(4, 0.3));
    let lut = peaks(1.5);
    let panels = vec![
        lab(plots::gray_image(&raw), "(a) raw"),
        lab(plots::lut_image(&ring_raw, &lut, 0.2), "(b) raw + lut"),
        lab(
            plots::contrast_overlay(&raw, &contrast_field(&raw, l)?)?,
            "(c) raw",
        ),
        lab(plots::gray_image(&norm), "(a) normalized"),
        lab(
            plots::lut_image(&ring_total, &lut, 0.2),
            "(b) normalized + lut",
        ),
        lab(
            plots::contrast_overlay(&norm, &contrast_field(&norm, l)?)?,
            "(c) normalized",
        ),
        lab(
            plots::field_image(&cells, Range::Fixed(0.0, 1.0), &cells_lut()),
            "(d) cellular",
        ),
        lab(
            plots::lut_image(&content.image, &Lut::stripes(), 0.2),
            "(e) content",
        ),
        lab(
            plots::hillshade(&relief, 0.5 * c.lambda, &terrain()),
            "(f) height map",
        ),
    ];
    let file = c.save("fig01.png", &c.sheet(&panels, 3))?;
    Ok(entry(
        1,
        "contrast oscillations and what controlling them allows",
        format!(
            "Power-spectrum based texturing (Gabor noise, Fourier synthesis) shows unexpected \
             low-frequency contrast variations even though its spectrum has no low frequency \
             (top row). They defeat non-linear authoring such as a colour LUT. The \
             renormalization controls the stationarity (middle row). Columns: (a) bi-lobe noise, \
             raw vs quality-normalized (L = {l:.0} px, 5 iterations); (b) a LUT selecting the \
             peaks of blue noise, raw vs totally normalized (L = {lt:.1} px): even, \
             reaction-diffusion-like spots; (c) the contrast field (local std at scale L) in \
             red over the texture: it oscillates on the raw noise and is flat after. Bottom \
             row, authoring made possible: (d) cellular-like pattern (walls at the zero \
             crossings of the height relative to the local extrema), (e) content constraint \
             (normalization of lerp(drawing, noise, 0.4), see Fig. 13), (f) height map \
             parametrized relative to the local extrema (four terraces between every trough \
             and crest, hill shaded).",
            lt = 0.3 * c.lambda
        ),
        vec![file],
    ))
}

// ---------------------------------------------------------------- Fig. 2, 3

fn fig02(c: &Ctx) -> Result<FigureEntry> {
    let bi = c.bilobe(0.3);
    let hexa = c.hexa(vec![c.f0]);
    let ring = c.ring();
    let a = c.noise(&bi, 21)?;
    let b = c.noise(&hexa, 22)?;
    let r = c.noise(&ring, 23)?;
    let panels = vec![
        c.inset(&plots::gray_image(&a), &bi)?,
        c.inset(&plots::lut_image(&b, &Lut::boot(), 0.2), &hexa)?,
        c.inset(&plots::lut_image(&r, &Lut::spots(), 0.2), &ring)?,
    ];
    let file = c.save("fig02.png", &c.sheet(&panels, 3))?;
    Ok(entry(
        2,
        "typical results of Lagae et al. 2009 (raw)",
        "Results in the style of Figure 7 of [Lagae et al. 2009]: raw Gabor noises show contrast \
         oscillations (left: bi-lobe, gray) even though their power spectra (black snippets, \
         bottom right) have no low frequency, and pleasant but totally uncontrolled \
         heterogeneities once a colour LUT is applied (middle: the three-orientation boot \
         spectrum with the boot's leather LUT, whose hard step turns the oscillations into \
         blotches; right: blue noise with a spot LUT, spots missing in low-contrast regions)."
            .to_string(),
        vec![file],
    ))
}

fn fig03(c: &Ctx) -> Result<FigureEntry> {
    let (bi, ring) = (c.bilobe(0.0), c.ring());
    let a = c.noise(&bi, 31)?;
    let b = c.noise(&ring, 32)?;
    let l = c.l();
    let panels = vec![
        lab(c.inset(&plots::gray_image(&a), &bi)?, "bi-lobe"),
        lab(c.inset(&plots::gray_image(&b), &ring)?, "blue noise"),
        lab(plots::contrast_image(&contrast_field(&a, l)?), "contrast"),
        lab(plots::contrast_image(&contrast_field(&b, l)?), "contrast"),
    ];
    let file = c.save("fig03.png", &c.sheet(&panels, 2))?;
    Ok(entry(
        3,
        "bi-lobe and blue noise",
        format!(
            "Bi-lobe (left) and blue noise (right), raw. Despite no low frequency in the PSD \
             (black snippets), the contrast of the generated texture varies at low frequency. \
             Bottom: their contrast fields (local std at L = {l:.0} px, [min, max] remapped, heat \
             LUT)."
        ),
        vec![file],
    ))
}

// ---------------------------------------------------------------- Fig. 4

fn fig04(c: &Ctx) -> Result<FigureEntry> {
    let hexa = c.hexa(vec![c.f0]);
    let raw = c.noise(&hexa, 41)?;
    let norm = renormalize(&raw, &hexa, &c.quality(c.l()))?.image;
    let psd = c.plot(3.0 * c.f0);
    let panels = vec![
        lab(plots::theoretical_psd_plot(&hexa, &psd)?, "(a) psd"),
        lab(plots::gray_image(&raw), "(b) raw"),
        lab(plots::lut_image(&raw, &Lut::boot(), 0.2), "(b) raw + lut"),
        lab(plots::psd_plot(&norm, &psd)?, "psd after"),
        lab(plots::gray_image(&norm), "(c) normalized"),
        lab(
            plots::lut_image(&norm, &Lut::boot(), 0.2),
            "(c) normalized + lut",
        ),
    ];
    let mut files = vec![c.save("fig04.png", &c.sheet(&panels, 3))?];
    let mut caption = format!(
        "Image-space version of the boot's noise: (a) a PSD imitating the one of [Lagae et al. \
         2009]'s boot (three lobe pairs 60 degrees apart); (b) the raw noise texture, without \
         and with the boot's colour LUT; (c) the renormalized texture (quality mode, L = {:.0} \
         px), without and with the LUT: the blotches are gone. Bottom left: the measured PSD \
         after normalization (unchanged footprint).",
        c.l()
    );
    if c.options.meshes {
        files.push(c.save("fig04_mesh.png", &mesh_renders(c)?)?);
        caption.push_str(
            "\n\n`fig04_mesh.png`: the mesh path of the seed's Fig. 4 (per-vertex contrast, \
             sparse-convolution surface Gabor noise), rendered by the CPU reference renderer \
             exactly as `gabornorm demo` does: the boot (hexa-lobe, boot LUT) and the hat (blue \
             noise, felt LUT), each raw (left) vs normalized (right). `gabornorm demo` writes \
             them at full size.",
        );
    } else {
        caption.push_str(
            "\n\nThe mesh renders of the seed's Fig. 4 (boot and hat, raw vs normalized) are \
             produced by `gabornorm demo`.",
        );
    }
    Ok(entry(4, "the boot, image space and meshes", caption, files))
}

fn mesh_renders(c: &Ctx) -> Result<RgbImage> {
    let side = (c.s as u32).clamp(64, 512);
    let mut panels = Vec::new();
    for (name, mut job) in crate::cli::demo_scenes(side, 1)? {
        job.render.progress = false;
        let mesh = crate::cli::demo_mesh(&c.options.mesh_dir, name)?;
        let prepared = crate::pipeline::prepare(mesh, &job, false)?;
        for (n, what) in [
            (crate::shading::Normalization::None, "raw"),
            (crate::shading::Normalization::Vertex, "normalized"),
        ] {
            panels.push(lab(prepared.render_rgb(&job, n), &format!("{name} {what}")));
        }
    }
    Ok(c.sheet(&panels, 4))
}

// ---------------------------------------------------------------- Fig. 5

fn fig05(c: &Ctx) -> Result<FigureEntry> {
    let s = c.s;
    let n = s as f32;
    // Left: an inharmonic sinus (non-integer number of periods), windowed so it wraps C1.
    let freq = Vec2::new(10.37, 4.21) / n;
    let window = |x: usize| (PI * (x as f32 + 0.5) / n).sin().powi(2);
    let sinus = Field::from_fn(s, s, |x, y| {
        let p = Vec2::new(x as f32, y as f32);
        (TAU * freq.dot(p)).cos()
    });
    let windowed = Field::from_fn(s, s, |x, y| sinus.get(x, y) * window(x) * window(y));
    let mut zoom = c.plot(24.0 / n);
    zoom.smoothing = 0.0;
    zoom.decades = 6.0;
    zoom.drop_dc = false;
    // Right: white noise by points with Bernoulli weights, one realization and the mean of 100.
    let points = s * s / 8;
    let realization = |r: u32| -> Field {
        let key = pcg(c.seed(50) ^ pcg(r));
        let mut f = Field::zeros(s, s);
        for i in 0..points as u32 {
            let x = (unit_float(stream(key, 3 * i)) * n) as usize % s;
            let y = (unit_float(stream(key, 3 * i + 1)) * n) as usize % s;
            let w = if stream(key, 3 * i + 2) & 1 == 0 {
                1.0
            } else {
                -1.0
            };
            f.data[y * s + x] += w;
        }
        f
    };
    let cut = |p: &PowerSpectrum| -> Vec<f32> {
        (1..=s / 2).map(|kx| p.get(kx, 0) / points as f32).collect()
    };
    let first = crate::fourier::variance::power_spectrum(&realization(0))?;
    let mut mean = vec![0.0f32; s / 2];
    let runs = 100;
    for r in 0..runs {
        let p = crate::fourier::variance::power_spectrum(&realization(r))?;
        mean.iter_mut()
            .zip(cut(&p))
            .for_each(|(m, v)| *m += v / runs as f32);
    }
    let mut white = c.plot(0.5);
    white.decades = 2.0;
    white.smoothing = 0.0;
    white.drop_dc = false;
    let flatness = {
        let m = mean.iter().sum::<f32>() / mean.len() as f32;
        (mean.iter().map(|v| (v - m).powi(2)).sum::<f32>() / mean.len() as f32).sqrt() / m
    };
    let panels = vec![
        lab(
            plots::field_image(&windowed, Range::Fixed(-1.0, 1.0), &Lut::gray()),
            "windowed sinus",
        ),
        lab(
            plots::spectrum_image(&crate::fourier::variance::power_spectrum(&windowed)?, &zoom)?,
            "modulus",
        ),
        lab(
            plots::spectrum_image(&crate::fourier::variance::power_spectrum(&sinus)?, &zoom)?,
            "no window",
        ),
        lab(plots::spectrum_image(&first, &white)?, "white psd"),
        lab(
            plots::line_plot(
                &[
                    plots::Series {
                        values: cut(&first),
                        colour: image::Rgb([120, 120, 120]),
                    },
                    plots::Series {
                        values: mean.clone(),
                        colour: plots::RED,
                    },
                ],
                c.s as u32,
                c.s as u32,
                false,
            ),
            "cut: 1 vs 100",
        ),
    ];
    let file = c.save("fig05.png", &c.sheet(&panels, 5))?;
    Ok(entry(
        5,
        "inharmonic sinus and white noise",
        format!(
            "Left: an inharmonic sinus (10.37 x 4.21 periods across the image) windowed by a \
             smooth kernel (sin^2 in x and y) so that it wraps with continuous derivatives, and \
             its Fourier modulus (log power, 6 decades, {z:.0} bins around DC): compact, where \
             the same sinus without window (third panel) leaks along the axes. Right: the PSD of \
             one realization of white noise made of {points} points with Bernoulli (+-1) \
             weights (full spectrum, 2 decades), and a cut along f_y = 0 (gray: one \
             realization, red: average of {runs} realizations, PSD / points): the average \
             converges towards the flat PSD (relative std {flatness:.3}).",
            z = 24.0
        ),
        vec![file],
    ))
}

// ---------------------------------------------------------------- Fig. 6, 7, 8

fn fig06(c: &Ctx) -> Result<FigureEntry> {
    let bi = c.bilobe(0.5);
    let n = c.noise(&bi, 61)?;
    let sq = squared_deviation(&n);
    let l = c.l();
    let plot = c.plot(3.0 * c.f0);
    let mut var = plots::variance_spectrum_plot(&n, &plot)?;
    plots::overlay_filter(&mut var, &plot, |f| low_pass_value(f, l), plots::GREEN, 0.1);
    let panels = vec![
        lab(plots::gray_image(&n), "noise"),
        lab(
            plots::field_image(&sq, Range::MinMax, &Lut::gray()),
            "square",
        ),
        lab(plots::psd_plot(&n, &plot)?, "spectrum"),
        lab(var, "spectrum of square"),
    ];
    let file = c.save("fig06.png", &c.sheet(&panels, 2))?;
    Ok(entry(
        6,
        "spectrum of a bi-lobe noise and of its square",
        format!(
            "Top: a bi-lobe noise and its square. Bottom: the spectrum of the noise (left) and \
             of its square (right), log scale up to 3 f0. The windowed second moment of the \
             signal is the latter filtered by F(w), the window's transfer function (green: its \
             10 % contour and tint, window std L = {l:.0} px): it keeps the central \
             low-frequency lobe of the squared signal's spectrum, i.e. low-frequency contrast \
             variations in image space (the lobes at +-2 f0 are the squared carrier)."
        ),
        vec![file],
    ))
}

fn fig07(c: &Ctx) -> Result<FigureEntry> {
    let ring = c.ring();
    let raw = c.noise(&ring, 71)?;
    let scales = [2.0 * c.lambda, c.lambda, c.lambda / 3.0, c.lambda / 10.0];
    let mut top = Vec::new();
    let mut bottom = Vec::new();
    let centre = c.s as f32 / 2.0 - 0.5;
    for &l in &scales {
        let r = renormalize(&raw, &ring, &c.simple(l))?;
        top.push(lab(plots::gray_image(&r.image), &format!("l = {l:.1}")));
        let mut img = plots::contrast_image(&r.contrast);
        plots::draw_circle(&mut img, centre, centre, l, 1.5, plots::RED);
        bottom.push(img);
    }
    top.extend(bottom);
    let file = c.save("fig07.png", &c.sheet(&top, 4))?;
    Ok(entry(
        7,
        "blue noise normalized at different stationarity scales",
        format!(
            "Top: blue noise (wavelength {lw:.0} px) normalized (simple mode) with stationarity \
             scales (window std) L = {a:.1}, {b:.1}, {d:.1} and {e:.1} px. Bottom: the corresponding \
             normalization field, i.e. the variance filtered at the window size (its std L \
             drawn as the red circle), sqrt, [min, max] remapped to [0, 1]. The lower its \
             frequency, the lower the amplitude of its variations. Third column: the \
             stationarity scale is that of the waves (window diameter 2 L = 2/3 wavelength), each \
             wave saturates the dynamics. Fourth \
             column: a window of a few pixels forces the texture into regions of min vs max \
             value, with sudden transitions as wide as the stationarity scale.",
            lw = c.lambda,
            a = scales[0],
            b = scales[1],
            d = scales[2],
            e = scales[3]
        ),
        vec![file],
    ))
}

fn fig08(c: &Ctx) -> Result<FigureEntry> {
    let ring = c.ring();
    let pairs = 4;
    let lobes = Spectrum::Lobes(
        (0..pairs)
            .map(|k| Lobe {
                center: Vec2::from_angle(k as f32 * PI / pairs as f32) * c.f0,
                width: c.f0 / 8.0,
                weight: 1.0,
            })
            .collect(),
    );
    let plot = c.plot(3.0 * c.f0);
    let mut vplot = plot.clone();
    vplot.decades = 2.5;
    let mut panels = Vec::new();
    for (spectrum, name) in [(&ring, "ring"), (&lobes, "lobes")] {
        let v = mean_variance_spectrum(c, spectrum, 4)?;
        let profile: Vec<f32> = plots::radial_profile(&v)
            .into_iter()
            .take((2.5 * c.f0 * c.s as f32).ceil() as usize + 1)
            .skip(1)
            .collect();
        panels.push(lab(plots::theoretical_psd_plot(spectrum, &plot)?, name));
        panels.push(lab(plots::spectrum_image(&v, &vplot)?, "variance spectrum"));
        panels.push(lab(
            plots::line_plot(
                &[plots::Series {
                    values: profile,
                    colour: plots::BLACK,
                }],
                c.s as u32,
                c.s as u32,
                true,
            ),
            "radial, log",
        ));
    }
    let file = c.save("fig08.png", &c.sheet(&panels, 3))?;
    Ok(entry(
        8,
        "blue noise: central lobe vs series of lobes",
        format!(
            "Top: with a blue-noise spectrum (left, ring of radius f0), the auto-convolution of \
             the ring gives a central lobe that is not well separated from the ring of \
             'high-frequency' lobes in the variance spectrum (middle: mean of 4 realizations, \
             log scale over 2.5 decades up to 3 f0; right: its radial profile from DC to 2.5 f0, log scale): if \
             full renormalization is the goal, the exact stationarity scale to choose is \
             arbitrary. Bottom: the ring approximated by a series of {pairs} lobe pairs: the \
             variance spectrum has isolated lobes and a separate central lobe (the dip after \
             the first peak of the profile)."
        ),
        vec![file],
    ))
}

// ---------------------------------------------------------------- Fig. 9, 10

fn fig09(c: &Ctx) -> Result<FigureEntry> {
    let bi = c.bilobe(0.5);
    let l = c.l();
    let raw = c.noise(&bi, 91)?;
    let simple = renormalize(&raw, &bi, &c.simple(l))?.image;
    let quality = renormalize(&raw, &bi, &c.quality(l))?.image;
    let a = authoring::local_amplitude(&raw)?;
    let mean_a = a.mean() as f32;
    let mut raw_img = plots::gray_image(&raw);
    plots::overlay_mask(
        &mut raw_img,
        |x, y| a.get(x as usize, y as usize) < 0.15 * mean_a,
        plots::GREEN,
        0.9,
    );
    let half = (c.s as u32 - c.gap()) / 2;
    let mut small = SpectrumPlot::new(half, 3.0 * c.f0);
    small.decades = 3.0;
    let spectra = plots::grid(
        &[
            plots::psd_plot(&raw, &small)?,
            plots::variance_spectrum_plot(&raw, &small)?,
            plots::psd_plot(&quality, &small)?,
            plots::variance_spectrum_plot(&quality, &small)?,
        ],
        2,
        c.gap(),
        WHITE,
    );
    let panels = vec![
        lab(raw_img, "(a) raw"),
        lab(plots::gray_image(&simple), "(b) simple"),
        lab(plots::gray_image(&quality), "(c) quality"),
        lab(
            plots::field_image(&squared_deviation(&raw), Range::MinMax, &Lut::gray()),
            "(d) squared",
        ),
        lab(
            plots::contrast_image(&local_variance(&raw, l)?),
            "(e) windowed variance",
        ),
        lab(spectra, "(f)"),
    ];
    let file = c.save("fig09.png", &c.sheet(&panels, 3))?;
    Ok(entry(
        9,
        "simple vs quality normalization of a bi-lobe noise",
        format!(
            "(a) Raw bi-lobe Gabor noise; the zero-contrast loci (local amplitude below 15 % of \
             its mean) are marked in green. (b) Simple normalization (one pass, L = {l:.0} px), \
             showing the loci of sudden inversion. (c) The high-quality scheme: 5 iterations of \
             normalization and spectrum reprofiling. (d) The squared signal. (e) The windowed \
             variance, i.e. the low-pass filtered squared signal (heat LUT). (f) Signal spectrum \
             (left) and variance spectrum (right) before (top) and after (bottom) the quality \
             normalization: the spectrum keeps its footprint, the variance spectrum loses its \
             central lobe."
        ),
        vec![file],
    ))
}

const SEED_CODE: &str = "im = real(ifft2(Kernel.*exp(2*I*pi*rand))); % Gabor noise
imf_footprint = (Kernel>0);      % template for spectrum reprofiling
% imf_footprint = Gauss(0,KernelRadius);  % smooth variant
minC = 1e-2;                     % to avoid div0 when normalizing
for i = 1:N % --- iterations (for Quality mode)
    % --- renormalization (for both modes) ------
    immean = mean(im(:));
    imE = (im-immean).^2;
    imEf = fft2(imE);            % variance spectrum
    imEf .*= LF_filter;          % keep only central lobe of variance spectrum
    imE = real(ifft2(imEf));     % envelope (i.e. LF) of contrast variations
    imE = abs(imE);              % get rid of (rare & small) negative values
    imC = sqrt(imE);             % variance -> contrast ( = std-dev )
    imC /= max(imC(:));          % normalized contrast: max = 1 -> keep untouched
    imK = (minC+1) / (minC+imC); % renormalization factor
    im = immean + (im-immean).*imK;
    % --- spectrum reprofiling (for Quality mode) -----
    immean = mean(im(:));
    imf = fft2(im-immean);
    imf .*= imf_footprint;       % clamping spectrum to its initial footprint
    im = real(ifft2(imf));       % to smooth-out high slopes at degenerated locus
    im = .5+.5*im/max(abs(im)(:)); % normalize image to [0,1]
end";

fn fig10(c: &Ctx) -> Result<FigureEntry> {
    let bi = c.bilobe(0.5);
    let l = c.l();
    let raw = c.noise(&bi, 101)?;
    let k = amplitude(&bi, c.s, c.s)?;
    let config = RenormConfig::new(l);
    let q = Renormalizer::new(c.s, c.s, Some(&k), &config)?.run(&raw)?;
    let s = Renormalizer::new(
        c.s,
        c.s,
        Some(&k),
        &RenormConfig {
            mode: RenormMode::Simple,
            ..config.clone()
        },
    )?
    .run(&raw)?;
    let initial = q.initial_cv.unwrap_or(0.0) as f32;
    let mut quality = vec![initial];
    quality.extend(
        q.iterations
            .iter()
            .map(|i| i.contrast_cv.unwrap_or(0.0) as f32),
    );
    let simple_cv = s.iterations[0].contrast_cv.unwrap_or(0.0) as f32;
    let mut simple = vec![initial, simple_cv];
    simple.resize(quality.len(), simple_cv);
    let mut plot = plots::line_plot(
        &[
            plots::Series {
                values: simple.clone(),
                colour: image::Rgb([120, 120, 120]),
            },
            plots::Series {
                values: quality.clone(),
                colour: plots::RED,
            },
        ],
        (2 * c.s) as u32,
        c.s as u32,
        true,
    );
    let y = plot.height().saturating_sub(20);
    plots::draw_text(
        &mut plot,
        8,
        y - 12,
        "gray: simple",
        1,
        image::Rgb([120, 120, 120]),
    );
    plots::draw_text(
        &mut plot,
        8,
        y,
        "red: quality, log cv vs iteration",
        1,
        plots::RED,
    );
    let file = c.save("fig10.png", &lab(plot, "contrast cv per iteration"))?;
    let list = quality
        .iter()
        .map(|v| format!("{v:.3}"))
        .collect::<Vec<_>>()
        .join(", ");
    Ok(entry(
        10,
        "the quality normalization loop (pseudo-code)",
        format!(
            "The seed's Octave/Matlab pseudo-code for quality normalization, relying on the \
             FFT:\n\n```\n{SEED_CODE}\n```\n\nIn gabornorm it is `fourier::Renormalizer` \
             (`RenormMode::Quality {{ iterations, footprint }}`; `Footprint::Binary` is \
             `Kernel > 0`, `Footprint::Smooth` the smooth variant; `RenormFilter::LowPass` is \
             `LF_filter`, a Gaussian of std 1 / (2 pi L); the image is kept at zero mean and \
             unit std instead of [0, 1], the loop being affine invariant). The plot measures it \
             on a {s}x{s} bi-lobe noise (wavelength {lw:.0} px, L = {l:.0} px): contrast CV \
             (std / mean of the local std at L, log scale) per iteration, red: quality mode \
             ({list}), gray: simple mode (one pass, {simple_cv:.3}).",
            s = c.s,
            lw = c.lambda
        ),
        vec![file],
    ))
}

// ---------------------------------------------------------------- Fig. 11, 12, 13

fn fig11(c: &Ctx) -> Result<FigureEntry> {
    let thresholds = [1.0f32, 1.3, 1.6];
    let rows = [
        (None, "raw"),
        (Some(2.0f32), "l = 2 wl"),
        (Some(0.3), "l = 0.3 wl"),
    ];
    let mut panels = Vec::new();
    let mut stats = String::new();
    let ring = c.ring();
    let raw = c.noise(&ring, 111)?;
    for (wl, name) in rows {
        let field = match wl {
            None => raw.clone(),
            Some(w) => renormalize(&raw, &ring, &c.quality(w * c.lambda))?.image,
        };
        for &t in &thresholds {
            let spots = authoring::find_spots(&authoring::select_peaks(&field, t, 0.0), 0.5);
            let st = authoring::spot_stats(&spots, c.s, c.s);
            let _ = write!(
                stats,
                "{name}, t = {t}: {} spots, area CV {:.2}, density CV {:.2}; ",
                st.count,
                st.area_cv,
                authoring::density_cv(&spots, c.s, c.s, 4)
            );
            panels.push(lab(
                plots::lut_image(&field, &peaks(t), 0.2),
                &format!("{name} t = {t}"),
            ));
        }
    }
    let file = c.save("fig11.png", &c.sheet(&panels, 3))?;
    Ok(entry(
        11,
        "points from the peaks of normalized blue noise",
        format!(
            "Point-like distributions obtained with a LUT selecting the peaks of blue noise \
             (columns: thresholds 1.0, 1.3 and 1.6 std, smaller and smaller spots). Rows: raw \
             noise; normalized at L = 2 wavelengths (stationary contrast, but peaks still vary \
             like a Gaussian's); totally normalized at L = 0.3 wavelength (quality mode): every \
             peak reaches about the same height. The better the normalization, the smaller the \
             spots can be with no miss and no excessive deformation. Measured: {}",
            stats.trim_end_matches("; ")
        ),
        vec![file],
    ))
}

fn fig12(c: &Ctx) -> Result<FigureEntry> {
    let s = c.s;
    let n = s as f32;
    let f0 = c.f0;
    let centre = n / 2.0;
    let vortex = move |x: f32, y: f32| (y - centre).atan2(x - centre) + 1.2;
    let gradient = move |x: f32, _y: f32| f0 * (0.6 + 1.0 * x / n);
    let radial = move |x: f32, y: f32| {
        let r = ((x - centre).powi(2) + (y - centre).powi(2)).sqrt() / (0.7 * n);
        f0 * (1.5 - 0.9 * r.min(1.0))
    };
    // An "image" orientation map: very smooth random field, as if painted.
    let painted = {
        let smooth = Spectrum::Ring {
            frequency: 1.0 / n,
            width: 0.5 / n,
        };
        let mut m = synthesize(&smooth, s, s, c.seed(120))?;
        m.data.iter_mut().for_each(|v| *v *= 0.8);
        m
    };
    let base = VaryingConfig {
        seed: c.seed(121),
        ..VaryingConfig::default()
    };
    let fixed = VaryingConfig {
        frequency_range: (f0, f0),
        ..base.clone()
    };
    let ranged = VaryingConfig {
        frequency_range: (0.6 * f0, 1.6 * f0),
        frequency_layers: 5,
        ..base.clone()
    };
    let a = authoring::varying_gabor(s, s, &Map::Function(&vortex), &Map::Constant(f0), &fixed)?;
    let b = authoring::varying_gabor(
        s,
        s,
        &Map::Constant(0.6),
        &Map::Function(&gradient),
        &ranged,
    )?;
    let d = authoring::varying_gabor(
        s,
        s,
        &Map::Constant(0.0),
        &Map::Function(&radial),
        &VaryingConfig {
            pattern: Pattern::Spots,
            ..ranged.clone()
        },
    )?;
    let e = authoring::varying_gabor(
        s,
        s,
        &Map::Field(&painted),
        &Map::Function(&gradient),
        &ranged,
    )?;
    let pattern = 0.35;
    let map_inset = |img: RgbImage, map: &Field| {
        let m = plots::resize(
            &plots::field_image(map, Range::MinMax, &Lut::gray()),
            s as u32 / 4,
            s as u32 / 4,
        );
        plots::inset(&img, &m, plots::Corner::BottomRight, 3)
    };
    let field_of = |f: &(dyn Fn(f32, f32) -> f32 + Sync)| Map::Function(f).render(s, s);
    let vortex_map = field_of(&|x, y| vortex(x, y).rem_euclid(PI));
    let gradient_map = field_of(&gradient);
    let radial_map = field_of(&radial);
    let panels = vec![
        lab(
            map_inset(
                plots::lut_image(
                    &authoring::reaction_diffusion(&a, pattern, 2)?,
                    &Lut::stripes(),
                    0.2,
                ),
                &vortex_map,
            ),
            "orientation",
        ),
        lab(
            map_inset(
                plots::lut_image(
                    &authoring::reaction_diffusion(&b, pattern, 2)?,
                    &Lut::stripes(),
                    0.2,
                ),
                &gradient_map,
            ),
            "frequency",
        ),
        lab(
            map_inset(
                plots::lut_image(
                    &authoring::reaction_diffusion(&d, 0.3, 2)?,
                    &peaks(1.2),
                    0.2,
                ),
                &radial_map,
            ),
            "spots, frequency",
        ),
        lab(
            map_inset(
                plots::lut_image(
                    &authoring::reaction_diffusion(&e, pattern, 2)?,
                    &Lut::stripes(),
                    0.2,
                ),
                &painted,
            ),
            "painted orientation",
        ),
        lab(plots::gray_image(&a.field), "raw"),
        lab(plots::gray_image(&b.field), "raw"),
        lab(plots::gray_image(&d.field), "raw"),
        lab(plots::gray_image(&e.field), "raw"),
    ];
    let file = c.save("fig12.png", &c.sheet(&panels, 4))?;
    Ok(entry(
        12,
        "reaction-diffusion-like patterns",
        format!(
            "Reaction-diffusion looking patterns obtained by applying a colour LUT (a threshold) \
             on a totally normalized (stationarity scale = pattern size, {pattern} wavelength of \
             the local frequency, 2 simple passes), spatially varying Gabor noise. No spectrum \
             reprofiling. The varying noise blends band-limited layers (8 orientations x 5 \
             frequencies) weighted by the maps (insets, bottom right). Top, left to right: \
             stripes whose orientation follows a vortex; stripes whose frequency grows to the \
             right; spots whose frequency decreases away from the centre; stripes oriented by a \
             painted (image) map, frequency growing to the right. Bottom: the raw varying noises."
        ),
        vec![file],
    ))
}

fn fig13(c: &Ctx) -> Result<FigureEntry> {
    let drawing = smiley_drawing(c.s, 0.5 * c.lambda);
    let l = c.l();
    let weights = [0.3f32, 0.5, 0.7];
    let mut panels = vec![lab(
        plots::field_image(&drawing, Range::Fixed(0.0, 1.0), &Lut::gray()),
        "drawing",
    )];
    let ring = c.ring();
    let bi = c.bilobe(0.0);
    let mut second = Vec::new();
    for (spectrum, name, row) in [(&ring, "blue", 0), (&bi, "bi-lobe", 1)] {
        let noise = c.noise(spectrum, 130 + row)?;
        let k = amplitude(spectrum, c.s, c.s)?;
        let out = if row == 0 { &mut panels } else { &mut second };
        for &w in &weights {
            let r = authoring::content_constraint(&drawing, &noise, w, &k, &c.quality(l))?;
            out.push(lab(
                plots::lut_image(&r.image, &Lut::stripes(), 0.2),
                &format!("{name} w = {w}"),
            ));
        }
        if row == 0 {
            // Interactive: the drawing painted over the image during the first iterations.
            let mut d = drawing.clone();
            d.standardize();
            let mut n0 = noise.clone();
            n0.standardize();
            let painted = authoring::renormalize_interactive(&n0, &k, &c.quality(l), |i, im| {
                if i < 3 {
                    im.standardize();
                    im.data
                        .iter_mut()
                        .zip(&d.data)
                        .for_each(|(v, &dv)| *v = 0.6 * *v + 0.4 * dv);
                }
            })?;
            second.push(lab(
                plots::lut_image(&painted, &Lut::stripes(), 0.2),
                "painted during loop",
            ));
        }
    }
    panels.extend(second);
    let file = c.save("fig13.png", &c.sheet(&panels, 4))?;
    Ok(entry(
        13,
        "content constraints",
        format!(
            "Normalization of lerp(drawing, noise, w) (both standardized, w the noise's weight) \
             with different noises and weights, quality mode (L = {l:.0} px, 5 iterations, \
             reprofiling onto the noise's footprint), thresholded at the mean. Top: the drawing, \
             then blue noise with w = 0.3, 0.5, 0.7. Bottom left: the drawing painted over the \
             noise during the iterations loop instead (40 % blend before each of the first 3 \
             iterations), which gives similar results; then a bi-lobe noise with w = 0.3, 0.5, \
             0.7 (only the drawing's strokes whose orientation fits the lobes survive the \
             reprofiling)."
        ),
        vec![file],
    ))
}

// ---------------------------------------------------------------- Fig. 14, 15

fn lobe_selection_figure(
    c: &Ctx,
    number: u32,
    arrangement: QuadriArrangement,
    file: &str,
) -> Result<FigureEntry> {
    let spectrum = c.quadri(arrangement);
    let raw = c.noise(&spectrum, 140 + number)?;
    let reach = match arrangement {
        QuadriArrangement::Orthogonal => 2.6,
        QuadriArrangement::Aligned { ratio } => 2.0 * ratio + 0.6,
    };
    let mut vplot = c.plot(reach * c.f0);
    vplot.decades = 3.0;
    let psd = c.plot(match arrangement {
        QuadriArrangement::Orthogonal => 2.0 * c.f0,
        QuadriArrangement::Aligned { ratio } => (ratio + 0.7) * c.f0,
    });
    let before = variance_spectrum(&raw)?;
    let mut top = vec![lab(
        plots::theoretical_psd_plot(&spectrum, &psd)?,
        "(a) psd",
    )];
    let mut bottom = vec![lab(plots::spectrum_image(&before, &vplot)?, "(a) variance")];
    let mut textures = vec![lab(plots::gray_image(&raw), "raw")];
    for (selection, name) in [
        (LobeSelection::CENTRAL, "(b) central"),
        (LobeSelection::REMOVE_INTERFERENCES, "(c) no interference"),
        (
            LobeSelection::KEEP_ONLY_INTERFERENCES,
            "(d) only interferences",
        ),
    ] {
        let lobe_filter = LobeFilter::new(&spectrum, selection, BumpWidth::LobeScale(2.0))?;
        let mut img = plots::spectrum_image(&before, &vplot)?;
        plots::overlay_filter(&mut img, &vplot, |f| lobe_filter.value(f), plots::RED, 0.5);
        top.push(lab(img, name));
        let config = RenormConfig {
            filter: RenormFilter::Lobes(lobe_filter),
            ..c.quality(c.l())
        };
        let out = renormalize(&raw, &spectrum, &config)?.image;
        bottom.push(lab(plots::variance_spectrum_plot(&out, &vplot)?, "after"));
        textures.push(lab(plots::gray_image(&out), "after"));
    }
    top.extend(bottom);
    top.extend(textures);
    let name = c.save(file, &c.sheet(&top, 4))?;
    let what = match arrangement {
        QuadriArrangement::Orthogonal => {
            "The variance spectrum of a quadri-lobe Gabor noise (two lobe pairs 90 degrees \
             apart) shows 9 lobes: 4 correspond to the initial lobes (their harmonics at \
             +-2 f), 4 to interferences between lobes (at +-f_a +- f_b), plus the \
             low-frequency lobe."
                .to_string()
        }
        QuadriArrangement::Aligned { ratio } => format!(
            "Same as Fig. 14 with aligned quadri-lobes (two lobe pairs on one axis, at f0 and \
             {ratio} f0, so that the variance lobes do not overlap): the interference lobes lie \
             on the axis too, one of them at {d:.0} f0 between the central lobe and the \
             harmonics.",
            d = ratio - 1.0
        ),
    };
    Ok(entry(
        number,
        match arrangement {
            QuadriArrangement::Orthogonal => "lobe selection, orthogonal quadri-lobe",
            QuadriArrangement::Aligned { .. } => "lobe selection, aligned quadri-lobe",
        },
        format!(
            "{what} Besides the simple filtering-out of the central lobe (b), the filter can \
             also collect the interference lobes, removing the interferences (c), or collect \
             the central and harmonic lobes so that only the interferences are kept (d). (a) \
             top and bottom: initial spectrum and variance spectrum. (b, c, d) top and bottom: \
             variance spectrum before and after the selected normalization (quality mode, 5 \
             iterations; the filter's Gaussian bumps are twice the predicted lobe widths). In red: the filter selecting the \
             features collected for renormalizing the signal. Third row (extra): the textures, \
             raw and after each normalization."
        ),
        vec![name],
    ))
}

fn fig14(c: &Ctx) -> Result<FigureEntry> {
    lobe_selection_figure(c, 14, QuadriArrangement::Orthogonal, "fig14.png")
}

fn fig15(c: &Ctx) -> Result<FigureEntry> {
    lobe_selection_figure(
        c,
        15,
        QuadriArrangement::Aligned { ratio: 2.0 },
        "fig15.png",
    )
}

// ---------------------------------------------------------------- Fig. 16, 17

fn fig16(c: &Ctx) -> Result<FigureEntry> {
    let s = c.s;
    let n = s as f32;
    let l = c.l();
    // (a) a smooth periodic contrast map in [0.1, 1].
    let map = Field::from_fn(s, s, |x, y| {
        let (u, v) = (TAU * x as f32 / n, TAU * y as f32 / n);
        0.1 + 0.9 * (0.5 + 0.5 * u.sin() * v.cos())
    });
    let ring = c.ring();
    let k_ring = amplitude(&ring, s, s)?;
    let controlled =
        authoring::contrast_controlled(&c.noise(&ring, 161)?, &k_ring, &c.quality(l), &map)?;
    // (b) orthogonal lobes, a soft disc; (c) aligned lobes, a left-right wave.
    let disc = Field::from_fn(s, s, |x, y| {
        let r = ((x as f32 - n / 2.0).powi(2) + (y as f32 - n / 2.0).powi(2)).sqrt() / n;
        1.0 - ((r - 0.3) / 0.04).clamp(-1.0, 1.0) * 0.5 - 0.5
    });
    let wave = Field::from_fn(s, s, |x, _| {
        (0.5 + 0.8 * (TAU * x as f32 / n).sin()).clamp(0.0, 1.0)
    });
    let f0 = c.f0;
    let w = f0 / 8.0;
    let lobe = |f: f32, o: f32| Spectrum::BiLobe {
        frequency: f,
        orientation: o,
        width: w,
    };
    let (oa, ob) = (lobe(f0, 0.3), lobe(f0, 0.3 + PI / 2.0));
    let (aa, ab) = (lobe(f0, 0.3), lobe(2.0 * f0, 0.3));
    let orth = authoring::lobe_dominance_spectra(&oa, &ob, &disc, &c.quality(l), c.seed(162))?;
    let aligned = authoring::lobe_dominance_spectra(&aa, &ab, &wave, &c.quality(l), c.seed(163))?;
    let gray01 = |f: &Field| plots::field_image(f, Range::Fixed(0.0, 1.0), &Lut::gray());
    let orth_spectrum = c.quadri(QuadriArrangement::Orthogonal);
    let aligned_spectrum = c.quadri(QuadriArrangement::Aligned { ratio: 2.0 });
    let panels = vec![
        lab(gray01(&map), "(a) contrast map"),
        lab(gray01(&disc), "(b) dominance map"),
        lab(gray01(&wave), "(c) dominance map"),
        lab(
            c.inset(
                &plots::field_image(&controlled, Range::Sigma(3.0), &Lut::gray()),
                &ring,
            )?,
            "(a) result",
        ),
        lab(
            c.inset(&plots::gray_image(&orth), &orth_spectrum)?,
            "(b) result",
        ),
        lab(
            c.inset(&plots::gray_image(&aligned), &aligned_spectrum)?,
            "(c) result",
        ),
    ];
    let file = c.save("fig16.png", &c.sheet(&panels, 3))?;
    Ok(entry(
        16,
        "explicit contrast and lobe dominance",
        format!(
            "(a) Explicit contrast control: the totally renormalized signal (blue noise, quality \
             mode, L = {l:.0} px) multiplied by a target contrast map (top, 0.1 to 1). (b, c) \
             Explicit control of the lobe preference: the two lobe pairs' noises are \
             pre-normalized separately, lerped according to a dominance map (top: white = the \
             second pair), and re-normalized (footprint: the union). PSD = orthogonal (b) vs \
             aligned (c, second pair at 2 f0) quadri-lobes."
        ),
        vec![file],
    ))
}

fn fig17(c: &Ctx) -> Result<FigureEntry> {
    let spectrum = c.hexa(vec![c.f0, 2.0 * c.f0]);
    let layers = authoring::bilobe_layers(&spectrum, c.s, c.s, c.seed(170), 1.5)?;
    let sum = authoring::sum_layers(&layers)?;
    let together = authoring::normalize_layers_together(&layers, &c.quality(c.l()))?;
    let separate = authoring::normalize_layers_separately(&layers, &c.quality(c.l()))?;
    // Fine-scale share of the local energy.
    let fine: Vec<_> = layers.iter().filter(|l| l.frequency > 1.5 * c.f0).collect();
    let coarse: Vec<_> = layers
        .iter()
        .filter(|l| l.frequency <= 1.5 * c.f0)
        .collect();
    let band = |layers: &[&authoring::Layer]| -> Result<crate::fourier::SpectralMask> {
        let amps: Vec<_> = layers.iter().map(|l| &l.amplitude).collect();
        Ok(authoring::union_amplitude(&amps)?.threshold(0.01))
    };
    let (k_fine, k_coarse) = (band(&fine)?, band(&coarse)?);
    let share = |f: &Field| -> Result<(Field, f64)> {
        let ef = authoring::local_band_energy(f, &k_fine, 2.0 * c.lambda)?;
        let ec = authoring::local_band_energy(f, &k_coarse, 2.0 * c.lambda)?;
        let data: Vec<f32> = ef
            .data
            .iter()
            .zip(&ec.data)
            .map(|(&a, &b)| a / (a + b).max(1e-12))
            .collect();
        let field = Field { data, ..ef };
        let (m, sd) = (field.mean(), field.std());
        Ok((field, sd / m))
    };
    let (s_sum, cv_sum) = share(&sum)?;
    let (s_tog, cv_tog) = share(&together)?;
    let (s_sep, cv_sep) = share(&separate)?;
    let heat01 = |f: &Field| plots::field_image(f, Range::Fixed(0.0, 1.0), &Lut::heat());
    let panels = vec![
        lab(c.inset(&plots::gray_image(&sum), &spectrum)?, "raw"),
        lab(plots::gray_image(&together), "together"),
        lab(plots::gray_image(&separate), "separately"),
        lab(heat01(&s_sum), "fine share"),
        lab(heat01(&s_tog), "fine share"),
        lab(heat01(&s_sep), "fine share"),
    ];
    let file = c.save("fig17.png", &c.sheet(&panels, 3))?;
    Ok(entry(
        17,
        "multiscale layers normalized separately",
        format!(
            "For multiscale lobes (here aligned hexa-lobes at f0 and 2 f0), the bi-lobe layers \
             can be normalized separately (right, each at 1.5 of its own wavelengths) rather \
             than together (middle, L = {l:.0} px), to preserve the perceptual hierarchy. Left: \
             the raw sum. Bottom: the fine scale's share of the local energy (energy in each \
             scale's band, window std two coarse wavelengths, heat LUT over [0, 1]); its CV is {cv_sum:.3} raw, {cv_tog:.3} \
             normalized together (the common gain leaves the shares as they were) and \
             {cv_sep:.3} normalized separately.",
            l = c.l()
        ),
        vec![file],
    ))
}

// ---------------------------------------------------------------- CLI pieces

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

fn parse_size(text: &str) -> std::result::Result<(usize, usize), String> {
    let parse = |s: &str| {
        s.trim()
            .parse::<usize>()
            .ok()
            .filter(|&v| (1..=16384).contains(&v))
            .ok_or_else(|| format!("'{text}' is not a size like 1024 or 512x256 (1..16384)"))
    };
    match text.split_once(['x', 'X']) {
        Some((w, h)) => Ok((parse(w)?, parse(h)?)),
        None => {
            let side = parse(text)?;
            Ok((side, side))
        }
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
    #[arg(long, default_value = "1024", value_parser = parse_size)]
    pub size: (usize, usize),
    /// Dominant frequency, cycles per pixel.
    #[arg(long, default_value_t = 0.0625)]
    pub frequency: f32,
    /// Lobe width (frequency std) relative to the frequency.
    #[arg(long, default_value_t = 0.125)]
    pub lobe_width: f32,
    /// Orientation of the first lobe, degrees.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub orientation: f32,
    /// Stationarity scale L (std of the Gaussian window), pixels.
    #[arg(short = 'L', long = "stationarity", default_value_t = 32.0)]
    pub stationarity: f32,
    /// Normalization.
    #[arg(long, value_enum, default_value_t = ModeArg::Quality)]
    pub mode: ModeArg,
    /// Quality-mode iterations.
    #[arg(long, default_value_t = 5)]
    pub iterations: usize,
    /// Quality-mode footprint.
    #[arg(long, value_enum, default_value_t = FootprintArg::Binary)]
    pub footprint: FootprintArg,
    /// Softness of the smooth footprint.
    #[arg(long, default_value_t = 0.05)]
    pub softness: f32,
    /// Lobe selection filter instead of the low-pass (lobe spectra only).
    #[arg(long, value_enum)]
    pub select: Option<SelectArg>,
    /// The seed's minC: contrast floor relative to the maximum contrast.
    #[arg(long, default_value_t = 1e-2)]
    pub min_contrast: f32,
    /// Colour LUT (gray, boot, spots, stripes, hat, heat, or a PNG strip) [default: gray].
    #[arg(long)]
    pub lut: Option<String>,
    /// Output contrast: LUT coordinate = 0.5 + contrast x (unit-variance noise).
    #[arg(long = "contrast", default_value_t = 0.2)]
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
    #[arg(long, default_value_t = 0.5)]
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
    #[arg(long, default_value_t = 1)]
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
    #[arg(long, default_value = "512", value_parser = parse_size)]
    pub size: (usize, usize),
    /// Dominant frequency, cycles per pixel.
    #[arg(long, default_value_t = 0.0625)]
    pub frequency: f32,
    /// Lobe width relative to the frequency.
    #[arg(long, default_value_t = 0.125)]
    pub lobe_width: f32,
    /// Orientation of the first lobe, degrees.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub orientation: f32,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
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
    #[arg(short = 'L', long = "stationarity", default_value_t = 32.0)]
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
    #[arg(long, default_value_t = 256)]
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
    #[arg(long, default_value_t = 1)]
    pub seed: u32,
}

fn check_png(path: &Path) -> Result<()> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
    {
        Ok(())
    } else {
        Err(Error::image(path, "the output must be a .png file"))
    }
}

/// The 2D spectrum named by `psd` at `frequency` cycles per pixel.
fn cli_spectrum(psd: &str, frequency: f32, lobe_width: f32, orientation: f32) -> Result<Spectrum> {
    if !(frequency.is_finite() && frequency > 0.0 && frequency < 0.5) {
        return Err(Error::param(format!(
            "frequency must be in (0, 0.5) cycles per pixel, got {frequency}"
        )));
    }
    let choice = crate::pipeline::SpectrumChoice::parse(psd)?;
    if choice == crate::pipeline::SpectrumChoice::Solid {
        return Err(Error::param(
            "'solid' is a 3D spectrum: image-space noise needs a 2D one",
        ));
    }
    crate::pipeline::NoiseSettings {
        spectrum: choice,
        orientation_deg: orientation,
        relative_width: lobe_width,
        ..crate::pipeline::NoiseSettings::default()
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
        if !(self.stationarity.is_finite() && self.stationarity > 0.0) {
            return Err(Error::param(format!(
                "stationarity scale L must be positive, got {}",
                self.stationarity
            )));
        }
        if self.mode == ModeArg::Quality && self.iterations == 0 {
            return Err(Error::param("--iterations must be at least 1"));
        }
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
pub fn run_synth(args: &SynthArgs) -> Result<()> {
    check_png(&args.output)?;
    if let Some(p) = &args.contrast_out {
        check_png(p)?;
    }
    if !(0.0..=1.0).contains(&args.weight) {
        return Err(Error::param(format!(
            "--weight must be in [0, 1], got {}",
            args.weight
        )));
    }
    if !(args.target_contrast.is_finite() && args.target_contrast > 0.0) {
        return Err(Error::param("--contrast must be positive"));
    }
    let (w, h) = args.size;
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
        let cv = |f: &Field| crate::analysis::contrast_cv(&f.data, w, h, args.stationarity);
        (cv(&raw), cv(&out))
    });
    let width = if args.compare { 2 * w } else { w };
    if args.sixteen_bit {
        // The LUT coordinate 0.5 + contrast * v over 16 bits (v standardized, except for a
        // contrast-mapped output, whose scale is the map's).
        let coord = |f: &Field, absolute: bool| -> Vec<u16> {
            let mut v = f.clone();
            if !absolute {
                v.standardize();
            }
            v.data
                .iter()
                .map(|&v| {
                    ((0.5 + args.target_contrast * v).clamp(0.0, 1.0) * 65535.0).round() as u16
                })
                .collect()
        };
        let result = coord(&out, map.is_some());
        let values = if args.compare {
            interleave(&coord(&raw, false), &result, w, h)
        } else {
            result
        };
        crate::image_io::write_gray16(&args.output, width as u32, h as u32, &values)?;
    } else {
        let result = colour(&out, &lut, args.target_contrast, map.is_some());
        let img = if args.compare {
            plots::before_after(
                &plots::lut_image(&raw, &lut, args.target_contrast),
                &result,
                0,
            )
        } else {
            result
        };
        let img = if args.inset {
            plots::with_psd_inset(&img, &spectrum, 3.0 * args.frequency, 0.2)?
        } else {
            img
        };
        write_rgb8(&args.output, &img)?;
    }
    if let Some(path) = &args.contrast_out {
        let c_out = contrast_field(&out, args.stationarity)?;
        let c_field = if args.compare {
            side_by_side_fields(&contrast_field(&raw, args.stationarity)?, &c_out)?
        } else {
            c_out
        };
        if args.sixteen_bit {
            let (_, hi) = plots::range_of(&c_field, Range::MinMax);
            c_field.write_png16(path, 0.0, hi)?;
        } else {
            write_rgb8(path, &plots::contrast_image_from_zero(&c_field))?;
        }
        println!("wrote {}", path.display());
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
    println!("{line}");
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

fn side_by_side_fields(a: &Field, b: &Field) -> Result<Field> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(Error::param("side by side fields differ in size"));
    }
    let (w, h) = (a.width, a.height);
    let data = interleave(&a.data, &b.data, w, h);
    Field::from_vec(2 * w, h, data)
}

fn interleave<T: Copy>(a: &[T], b: &[T], w: usize, h: usize) -> Vec<T> {
    let mut out = Vec::with_capacity(2 * w * h);
    for y in 0..h {
        out.extend_from_slice(&a[y * w..(y + 1) * w]);
        out.extend_from_slice(&b[y * w..(y + 1) * w]);
    }
    out
}

/// `gabornorm spectrum`: PSD and spectrum-of-variance plots (log scale, DC at the centre) of
/// a spectrum's noise or of an input image, with an optional lobe filter (red) or
/// stationarity window (green) overlaid on the variance spectrum.
pub fn run_spectrum(args: &SpectrumArgs) -> Result<()> {
    check_png(&args.output)?;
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
        Some(path) => {
            let g = crate::image_io::read_gray(path)?;
            Field::from_vec(g.width as usize, g.height as usize, g.values)
                .map_err(|_| Error::image(path, "the image is empty"))?
        }
        None => {
            let s = spectrum
                .as_ref()
                .ok_or_else(|| Error::param("no spectrum"))?;
            synthesize(s, args.size.0, args.size.1, args.seed)?
        }
    };
    let field = if args.mode == ModeArg::Raw {
        field
    } else {
        let config = RenormChoice {
            mode: args.mode,
            stationarity: args.stationarity,
            iterations: 5,
            footprint: FootprintArg::Binary,
            softness: 0.05,
            min_contrast: 1e-2,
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
        panels.push(lab(plots::psd_plot(&field, &plot)?, "psd"));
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
        panels.push(lab(v, "variance"));
    }
    write_rgb8(&args.output, &plots::row(&panels, 4))?;
    println!(
        "wrote {} ({}x{} field, frequencies up to {max_f} cycles/px)",
        args.output.display(),
        field.width,
        field.height
    );
    Ok(())
}

/// `gabornorm figures OUTDIR`: every figure of the seed, plus `index.md` and `index.html`.
pub fn run_figures(args: &FiguresArgs) -> Result<()> {
    let start = Instant::now();
    let entries = write_figures_with(
        &args.dir,
        &FigureOptions {
            size: args.size,
            progress: !args.quiet,
            meshes: !args.no_meshes,
            mesh_dir: args.meshes.clone(),
            seed: args.seed,
        },
    )?;
    let files: usize = entries.iter().map(|e| e.files.len()).sum();
    println!(
        "wrote {} figures ({files} files) and {} in {:.1} s",
        entries.len(),
        args.dir.join("index.md").display(),
        start.elapsed().as_secs_f32()
    );
    Ok(())
}
