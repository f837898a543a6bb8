//! Layered noise on meshes (issue 12.3, seed Fig. 17 and 16b,c): layers normalized
//! separately keep their energy shares everywhere; a dominance map sets which lobe dominates
//! where.

mod common;

use gabornorm::fourier::Complex32;
use gabornorm::fourier::Fft2;
use gabornorm::layers::Layering;
use gabornorm::maps::VertexMap;
use gabornorm::mesh::Mesh;
use gabornorm::pipeline::{JobSettings, SpectrumChoice, prepare};
use gabornorm::shading::Normalization;
use glam::Vec2;

const TILE: usize = 32;

/// The periodogram of every `TILE`-pixel tile of `field` (Hann window, mean removed), as
/// `(tile centre x, energy per frequency bin)` with the bins' frequencies in cycles per
/// pixel.
fn tile_spectra(field: &gabornorm::field::Field) -> Vec<(usize, Vec<(Vec2, f64)>)> {
    let (w, h) = (field.width, field.height);
    let mut fft = Fft2::new(TILE, TILE).unwrap();
    let hann = |i: usize| {
        (std::f32::consts::PI * (i as f32 + 0.5) / TILE as f32)
            .sin()
            .powi(2)
    };
    let mut out = Vec::new();
    for ty in (0..h - TILE + 1).step_by(TILE) {
        for tx in (0..w - TILE + 1).step_by(TILE) {
            let values: Vec<f32> = (0..TILE * TILE)
                .map(|i| field.data[(ty + i / TILE) * w + tx + i % TILE])
                .collect();
            let mean = values.iter().sum::<f32>() / values.len() as f32;
            let mut data: Vec<Complex32> = values
                .iter()
                .enumerate()
                .map(|(i, v)| Complex32::new((v - mean) * hann(i % TILE) * hann(i / TILE), 0.0))
                .collect();
            fft.complex_forward(&mut data);
            let signed = |i: usize| {
                (if i < TILE / 2 {
                    i as f32
                } else {
                    i as f32 - TILE as f32
                }) / TILE as f32
            };
            let bins = data
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    (
                        Vec2::new(signed(i % TILE), signed(i / TILE)),
                        f64::from(c.norm_sqr()),
                    )
                })
                .collect();
            out.push((tx + TILE / 2, bins));
        }
    }
    out
}

/// The share of the local energy above `split` cycles per pixel: `field` split in two bands
/// (one FFT of the whole field), each band's energy smoothed by a Gaussian of std `sigma`
/// pixels, their ratio sampled every `sigma` pixels away from the borders.
fn band_shares(field: &gabornorm::field::Field, split: f32, sigma: f32) -> Vec<f64> {
    use gabornorm::field::{Edges, Field};
    let (w, h) = (field.width, field.height);
    let mut fft = Fft2::new(w, h).unwrap();
    let mut data: Vec<Complex32> = field.data.iter().map(|&v| Complex32::new(v, 0.0)).collect();
    fft.complex_forward(&mut data);
    let signed = |i: usize, n: usize| {
        (if i < n / 2 {
            i as f32
        } else {
            i as f32 - n as f32
        }) / n as f32
    };
    for (i, c) in data.iter_mut().enumerate() {
        if Vec2::new(signed(i % w, w), signed(i / w, h)).length() <= split {
            *c = Complex32::new(0.0, 0.0);
        }
    }
    fft.complex_inverse(&mut data);
    let high: Vec<f32> = data.iter().map(|c| c.re).collect();
    let energy = |f: &dyn Fn(usize) -> f32| {
        Field::from_vec(w, h, (0..w * h).map(|i| f(i) * f(i)).collect())
            .unwrap()
            .gaussian_blur(sigma, Edges::Clamp)
    };
    let e_high = energy(&|i| high[i]);
    let e_low = energy(&|i| field.data[i] - high[i]);
    let step = sigma as usize;
    let margin = 2 * step;
    let mut out = Vec::new();
    for y in (margin..h - margin).step_by(step) {
        for x in (margin..w - margin).step_by(step) {
            let (a, b) = (e_high.get(x, y) as f64, e_low.get(x, y) as f64);
            out.push(a / (a + b));
        }
    }
    out
}

fn mean_cv(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt() / mean)
}

/// Two octaves of a bi-lobe (16 and 5.3 pixels a wavelength, weights 1 and 1/2, so the fine
/// layer's share of the energy is 0.2), each normalized with `L` = 2 of its own wavelengths:
/// the fine layer's local share (energy above 0.12 cycles per pixel, smoothed over 16
/// pixels) has mean 0.209 and CV 0.178 across the plane (limits 0.2 +- 0.03 and 0.6x raw);
/// raw (each layer divided by its sigma only), the same mean but CV 0.377, because each
/// layer's own contrast oscillations move the share. At 8 and 12 pixels of smoothing: CV
/// 0.42 / 0.28 separately against 0.59 / 0.47 raw.
#[test]
fn octaves_normalized_separately_keep_their_energy_shares() {
    let side = common::PLANE_SIDE as f32;
    let mut job = common::plane_job(3, JobSettings::default().iterations);
    job.noise.frequency = Some(side / 16.0);
    job.layering = Layering::parse("octaves:2:3:0.5").unwrap();
    let prepared = prepare(gabornorm::mesh::generate::plane(1.0, 64), &job).unwrap();
    assert_eq!(prepared.shaded.layers.len(), 1);
    let share = |normalization| {
        mean_cv(&band_shares(
            &prepared.render_unit_field(&job, normalization).field,
            0.12,
            16.0,
        ))
    };
    let (mean_separate, cv_separate) = share(Normalization::Vertex);
    let (mean_raw, cv_raw) = share(Normalization::None);
    println!(
        "fine layer's share: separately normalized {mean_separate:.3} (CV {cv_separate:.3}), \
         raw {mean_raw:.3} (CV {cv_raw:.3})"
    );
    assert!((mean_separate - 0.2).abs() < 0.03, "{mean_separate}");
    assert!(cv_separate < 0.6 * cv_raw, "{cv_separate} vs {cv_raw}");
}

/// The plane with `_DOM`: 0 on the left edge to 1 on the right.
fn plane_with_dominance() -> Mesh {
    common::plane_with_ramp("_DOM", 1.0)
}

/// A quadri-lobe spectrum split into its two lobe pairs (30 and 120 degrees in the tangent
/// frame), the dominance ramp moving the energy from the first to the second across the
/// plane: per column of 32-pixel tiles, the second lobe's share of the two lobes' energy
/// (bins within 20 degrees of each lobe) against the map's `m^2 / ((1 - m)^2 + m^2)`: mean
/// error 0.032 over the 8 columns (limit 0.06; 0.006 against 0.004 at the left, 0.994
/// against 0.996 at the right). The mix stays stationary: contrast CV 0.023, raw 0.143.
#[test]
fn a_dominance_map_sets_which_lobe_dominates() {
    let mut job = common::plane_job(4, JobSettings::default().iterations);
    job.noise.spectrum = SpectrumChoice::Quadri;
    job.layering = Layering::Lobes;
    job.dominance_map = Some(VertexMap::Attribute("_DOM".into()));
    let prepared = prepare(plane_with_dominance(), &job).unwrap();
    assert_eq!(prepared.shaded.layers.len(), 1);
    let field = prepared
        .render_unit_field(&job, Normalization::Vertex)
        .field;
    let spectra = tile_spectra(&field);
    let near = |f: Vec2, degrees: f32| {
        let axis = Vec2::from_angle(degrees.to_radians());
        let length = f.length();
        length > 0.0 && (f.dot(axis) / length).abs() > 20f32.to_radians().cos()
    };
    // The image's y axis may run against the plane's: the lobes appear at 30 and 120
    // degrees, or at -30 and -120; the pair that holds the energy says which.
    let energy_at = |first: f32, second: f32| -> f64 {
        spectra
            .iter()
            .flat_map(|(_, bins)| bins.iter())
            .filter(|b| near(b.0, first) || near(b.0, second))
            .map(|b| b.1)
            .sum()
    };
    let sign = if energy_at(30.0, 120.0) >= energy_at(-30.0, -120.0) {
        1.0
    } else {
        -1.0
    };
    let side = common::PLANE_SIDE as f64;
    let mut columns: std::collections::BTreeMap<usize, Vec<f64>> = Default::default();
    for (x, bins) in &spectra {
        let first: f64 = bins
            .iter()
            .filter(|b| near(b.0, sign * 30.0))
            .map(|b| b.1)
            .sum();
        let second: f64 = bins
            .iter()
            .filter(|b| near(b.0, sign * 120.0))
            .map(|b| b.1)
            .sum();
        columns
            .entry(*x)
            .or_default()
            .push(second / (first + second));
    }
    let mut errors = Vec::new();
    for (x, shares) in &columns {
        let share = shares.iter().sum::<f64>() / shares.len() as f64;
        let m = *x as f64 / side;
        let expected = m * m / ((1.0 - m).powi(2) + m * m);
        println!("column at x {x}: second lobe's share {share:.3}, the map's {expected:.3}");
        errors.push((share - expected).abs());
    }
    let mean_error = errors.iter().sum::<f64>() / errors.len() as f64;
    let l_px = prepared.contrast.stationarity * prepared.frame.scale as f32 * side as f32;
    let cv = gabornorm::analysis::contrast_cv(&field, l_px);
    let raw = gabornorm::analysis::contrast_cv(
        &prepared.render_unit_field(&job, Normalization::None).field,
        l_px,
    );
    println!("mean share error {mean_error:.3}; contrast CV {cv:.3} (raw {raw:.3})");
    assert!(mean_error < 0.06, "{mean_error}");
    assert!(cv < 0.5 * raw, "{cv} vs {raw}");
}

/// The GPU renders layered noise as the CPU does (`gabornorm_layered_unit_value`, the
/// layers' tables after the first's, their contrasts as vertex attributes): two octaves,
/// and the dominance ramp over the quadri-lobe's two lobes, each against the CPU render at
/// one sample a pixel. FLIP 0.0066 and 0.0064 against the single noise's own 0.0067 (limit
/// 1.2x that), |d| mean 0.37/255 (limit 0.5/255), max 2/255 and 4/255 (one pixel in
/// 25,600 over 2/255; limit 4/255). Filtered, FLIP 0.0108 (limit 0.012, the footprint's
/// finite differences as in `tests/filtering.rs`).
#[test]
fn the_gpu_renders_layers_as_the_cpu_does() {
    use gabornorm::diff::diff_images;
    use gabornorm::gpu::{GpuMode, GpuRenderer};
    let Some(context) = common::gpu() else { return };
    let side = common::PLANE_SIDE as f32;
    let mut octaves = common::plane_job(3, JobSettings::default().iterations);
    octaves.noise.frequency = Some(side / 16.0);
    octaves.layering = Layering::parse("octaves:2:3:0.5").unwrap();
    let mut dominance = common::plane_job(4, JobSettings::default().iterations);
    dominance.noise.spectrum = SpectrumChoice::Quadri;
    dominance.layering = Layering::Lobes;
    dominance.dominance_map = Some(VertexMap::Attribute("_DOM".into()));
    let mut filtered = octaves.clone();
    filtered.render.filter = true;
    let mut single = octaves.clone();
    single.layering = Layering::Single;
    let mut reports = Vec::new();
    for (name, mut job) in [
        ("single", single),
        ("octaves", octaves),
        ("dominance", dominance),
        ("octaves filtered", filtered),
    ] {
        job.render.width = 160;
        job.render.height = 160;
        job.render.supersampling = 1;
        let prepared = prepare(plane_with_dominance(), &job).unwrap();
        let cpu = prepared.render_rgb(&job, Normalization::Vertex);
        let gpu = GpuRenderer::new(context, &prepared)
            .unwrap()
            .render(&job, GpuMode::Cached)
            .unwrap();
        let (report, _) = diff_images(&cpu, &gpu).unwrap();
        println!("{name}: GPU vs CPU {report}");
        reports.push(report);
    }
    let own = reports[0].flip_mean.max(0.005);
    for (k, report) in reports.iter().enumerate().skip(1) {
        assert!(report.max_abs <= 4.0 / 255.0, "{report}");
        assert!(report.differing_pixels < 0.001, "{report}");
        assert!(report.mean_abs <= 0.5 / 255.0, "{report}");
        let limit = if k == 3 { 0.012 } else { 1.2 * own };
        assert!(report.flip_mean <= limit, "{report} vs {limit}");
    }
}
