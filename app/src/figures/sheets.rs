//! The seventeen figure sheets of the seed's supplemental material, one function each.

use std::f32::consts::{PI, TAU};
use std::fmt::Write as _;

use glam::Vec2;
use image::RgbImage;

use super::*;
use crate::demo;

// ---------------------------------------------------------------- Fig. 1

pub(super) fn fig01(c: &Ctx) -> Result<FigureEntry> {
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

pub(super) fn fig02(c: &Ctx) -> Result<FigureEntry> {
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

pub(super) fn fig03(c: &Ctx) -> Result<FigureEntry> {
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

pub(super) fn fig04(c: &Ctx) -> Result<FigureEntry> {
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
             them at full size. Bottom row, the seed's Fig. 4 left on a mesh: bi-lobe strips \
             (stripes LUT) and blue-noise spots (ring noise totally normalized at L = 0.35 \
             wavelengths, the spot size, with the squared estimator, through the \
             peak-selecting LUT) on the hat, raw then normalized: \
             normalization evens the strips' contrast and the spots' size and density \
             (measured on the hat's brim in `tests/mesh_authoring.rs`).",
        );
    } else {
        caption.push_str(
            "\n\nThe mesh renders of the seed's Fig. 4 (boot and hat, raw vs normalized) are \
             produced by `gabornorm demo`.",
        );
    }
    Ok(entry(4, "the boot, image space and meshes", caption, files))
}

/// The demo's boot and hat, then the seed's Fig. 4 left on the hat: bi-lobe strips
/// (stripes LUT) and blue-noise spots (ring noise totally normalized, `L` = 0.35
/// wavelengths, squared estimator, spots LUT), each raw then normalized.
fn mesh_renders(c: &Ctx) -> Result<RgbImage> {
    use gabornorm::pipeline::SpectrumChoice;
    let side = (c.s as u32).clamp(64, 512);
    let mut scenes: Vec<(String, demo::DemoScene)> = demo::demo_scenes(side, 1)
        .into_iter()
        .map(|scene| (scene.name.to_string(), scene))
        .collect();
    let hat = demo::demo_scenes(side, 1).remove(1);
    let mut strips = hat.job.clone();
    strips.noise.spectrum = SpectrumChoice::BiLobe;
    strips.lut = Lut::stripes();
    let mut spots = hat.job.clone();
    spots.noise.spectrum = SpectrumChoice::Ring;
    // Total normalization: a window of the spot's size, and the squared estimator, whose
    // window sees each peak (the envelope's smooths them together: spot-area CV 0.54
    // against 0.37 on the hat's brim, `tests/mesh_authoring.rs`).
    spots.stationarity_wavelengths = 0.35;
    spots.estimator = gabornorm::contrast::Estimator::Squared;
    spots.lut = Lut::spots();
    for (label, job) in [("strips", strips), ("spots", spots)] {
        scenes.push((label.to_string(), demo::DemoScene { job, ..hat.clone() }));
    }
    let mut panels = Vec::new();
    for (label, demo::DemoScene { name, mut job }) in scenes {
        let mesh = demo::demo_mesh(&c.options.mesh_dir, name)?;
        if job.stationarity_wavelengths < 1.0 {
            // Spots of about 12 pixels a wavelength at 320^2, whatever the mesh's size.
            let (lo, hi) = mesh.bounds();
            job.noise.frequency = Some(24.0 / (hi - lo).length());
        }
        let prepared = gabornorm::pipeline::prepare(mesh, &job)?;
        for (n, what) in [
            (gabornorm::shading::Normalization::None, "raw"),
            (gabornorm::shading::Normalization::Vertex, "normalized"),
        ] {
            panels.push(lab(
                prepared.render_rgb(&job, n),
                &format!("{label} {what}"),
            ));
        }
    }
    Ok(c.sheet(&panels, 4))
}

// ---------------------------------------------------------------- Fig. 5

pub(super) fn fig05(c: &Ctx) -> Result<FigureEntry> {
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
    let first = gabornorm::fourier::power_spectrum(&realization(0))?;
    let mut mean = vec![0.0f32; s / 2];
    let runs = 100;
    for r in 0..runs {
        let p = gabornorm::fourier::power_spectrum(&realization(r))?;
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
            plots::spectrum_image(&gabornorm::fourier::power_spectrum(&windowed)?, &zoom)?,
            "modulus",
        ),
        lab(
            plots::spectrum_image(&gabornorm::fourier::power_spectrum(&sinus)?, &zoom)?,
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

pub(super) fn fig06(c: &Ctx) -> Result<FigureEntry> {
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

pub(super) fn fig07(c: &Ctx) -> Result<FigureEntry> {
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

pub(super) fn fig08(c: &Ctx) -> Result<FigureEntry> {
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

pub(super) fn fig09(c: &Ctx) -> Result<FigureEntry> {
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

pub(super) fn fig10(c: &Ctx) -> Result<FigureEntry> {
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

pub(super) fn fig11(c: &Ctx) -> Result<FigureEntry> {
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

pub(super) fn fig12(c: &Ctx) -> Result<FigureEntry> {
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

pub(super) fn fig13(c: &Ctx) -> Result<FigureEntry> {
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

pub(super) fn fig14(c: &Ctx) -> Result<FigureEntry> {
    lobe_selection_figure(c, 14, QuadriArrangement::Orthogonal, "fig14.png")
}

pub(super) fn fig15(c: &Ctx) -> Result<FigureEntry> {
    lobe_selection_figure(
        c,
        15,
        QuadriArrangement::Aligned { ratio: 2.0 },
        "fig15.png",
    )
}

// ---------------------------------------------------------------- Fig. 16, 17

pub(super) fn fig16(c: &Ctx) -> Result<FigureEntry> {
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

pub(super) fn fig17(c: &Ctx) -> Result<FigureEntry> {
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
    let band = |layers: &[&authoring::Layer]| -> Result<gabornorm::fourier::SpectralMask> {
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
