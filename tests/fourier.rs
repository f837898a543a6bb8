//! The image-space toolkit (issue 4): FFT against a direct DFT, random-phase synthesis, the
//! spectrum of variance against its theory, lobe-selection filters, and the renormalization
//! loop of the seed's Fig. 10 making the contrast stationary.
//!
//! Run: `cargo test --release --test fourier -- --nocapture` (prints the measured figures).

use gabornorm::analysis::contrast_cv;
use gabornorm::field::{Edges, Field};
use gabornorm::fourier::PowerSpectrum;
use gabornorm::fourier::*;
use gabornorm::fourier::{Complex32, Fft2, dft2_direct};
use gabornorm::fourier::{gaussian_filter, local_variance, power_spectrum, squared_deviation};
use gabornorm::fourier::{synthesize_reference, synthesize_with};
use gabornorm::hash::{pcg, unit_float};
use gabornorm::spectrum::{Lobe, PsdImage, QuadriArrangement, Spectrum};
use glam::Vec2;

const F0: f32 = 1.0 / 16.0;

fn bilobe(orientation: f32) -> Spectrum {
    Spectrum::BiLobe {
        frequency: F0,
        orientation,
        width: F0 / 8.0,
    }
}

fn quadri(arrangement: QuadriArrangement) -> Spectrum {
    Spectrum::QuadriLobe {
        frequency: F0,
        orientation: 0.3,
        width: F0 / 8.0,
        arrangement,
    }
}

fn noise_values(n: usize, seed: u32) -> Vec<f32> {
    (0..n)
        .map(|i| unit_float(pcg(i as u32 ^ pcg(seed))) * 2.0 - 1.0)
        .collect()
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// Mean of the variance spectra of several realizations (a less noisy periodogram).
fn mean_variance_spectrum(spectrum: &Spectrum, size: usize, seeds: u32) -> PowerSpectrum {
    let mut acc: Option<PowerSpectrum> = None;
    for seed in 1..=seeds {
        let im = synthesize(spectrum, size, size, seed).unwrap();
        let p = variance_spectrum(&im).unwrap();
        match &mut acc {
            None => acc = Some(p),
            Some(a) => a.data.iter_mut().zip(&p.data).for_each(|(a, b)| *a += b),
        }
    }
    let mut p = acc.unwrap();
    p.data[0] = 0.0; // the mean variance squared: a spike, not a lobe
    p
}

// ---------------------------------------------------------------- FFT against direct DFT

#[test]
fn fft_matches_direct_dft_on_small_fields() {
    for (w, h) in [(12usize, 10usize), (9, 7), (16, 16), (1, 5), (6, 1)] {
        let x = noise_values(w * h, (w * 31 + h) as u32);
        let mut fft = Fft2::new(w, h).unwrap();
        // Real forward vs direct DFT of the real field.
        let mut half = fft.make_spectrum();
        fft.forward(&x, &mut half);
        let xc: Vec<Complex32> = x.iter().map(|&v| Complex32::new(v, 0.0)).collect();
        let direct = dft2_direct(&xc, w, h, false);
        let mut err = 0.0f32;
        for kx in 0..=w / 2 {
            for ky in 0..h {
                err = err.max((half.get(kx, ky) - direct[ky * w + kx]).norm());
            }
        }
        assert!(
            err < 1e-4,
            "{w}x{h}: real forward differs from the DFT by {err}"
        );
        // Energy bookkeeping of the half spectrum (Parseval).
        let e_field: f64 = x.iter().map(|&v| (v as f64).powi(2)).sum();
        let e_spec = half.energy() / (w * h) as f64;
        assert!(
            (e_field - e_spec).abs() < 1e-4 * e_field,
            "{e_field} vs {e_spec}"
        );
        // Inverse brings the field back.
        let mut back = vec![0.0f32; w * h];
        fft.inverse(&mut half, &mut back);
        let err = max_abs_diff(&back, &x);
        assert!(err < 1e-5, "{w}x{h}: real round trip error {err}");
        // Full complex transforms vs direct, both directions.
        let z: Vec<Complex32> = x
            .iter()
            .zip(noise_values(w * h, 7))
            .map(|(&a, b)| Complex32::new(a, b))
            .collect();
        let mut zf = z.clone();
        fft.complex_forward(&mut zf);
        let direct = dft2_direct(&z, w, h, false);
        let err = zf
            .iter()
            .zip(&direct)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f32::max);
        assert!(err < 1e-4, "{w}x{h}: complex forward error {err}");
        let mut zi = z.clone();
        fft.complex_inverse(&mut zi);
        let direct = dft2_direct(&z, w, h, true);
        let err = zi
            .iter()
            .zip(&direct)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f32::max);
        assert!(err < 1e-5, "{w}x{h}: complex inverse error {err}");
    }
}

/// Periodic direct Gaussian blur, kernel normalized, radius 6 sigma.
fn periodic_blur(v: &[f32], w: usize, h: usize, sigma: f32) -> Vec<f32> {
    let r = (6.0 * sigma).ceil() as isize;
    let k: Vec<f64> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * (sigma as f64).powi(2))).exp())
        .collect();
    let t: f64 = k.iter().sum();
    let mut rows = vec![0.0f64; w * h];
    for y in 0..h {
        for x in 0..w {
            rows[y * w + x] = (-r..=r)
                .map(|i| {
                    k[(i + r) as usize]
                        * v[y * w + (x as isize + i).rem_euclid(w as isize) as usize] as f64
                })
                .sum::<f64>()
                / t;
        }
    }
    let mut out = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            out[y * w + x] = ((-r..=r)
                .map(|i| {
                    k[(i + r) as usize]
                        * rows[(y as isize + i).rem_euclid(h as isize) as usize * w + x]
                })
                .sum::<f64>()
                / t) as f32;
        }
    }
    out
}

#[test]
fn fft_gaussian_window_matches_direct_blurs() {
    let (w, h, sigma) = (96usize, 80usize, 3.0f32);
    let field = Field::from_vec(w, h, noise_values(w * h, 3)).unwrap();
    let fft_blur = gaussian_filter(&field, sigma).unwrap();
    // Against a periodic direct blur: everywhere.
    let periodic = periodic_blur(&field.data, w, h, sigma);
    let err = max_abs_diff(&fft_blur.data, &periodic);
    println!("G_L * x: FFT vs periodic direct blur, max error {err:.2e}");
    assert!(err < 1e-5, "FFT blur vs periodic direct blur: {err}");
    // Against Field::gaussian_blur (clamped, 3-sigma truncated): away from the borders.
    let clamped = field.gaussian_blur(sigma, Edges::Clamp);
    let margin = (3.0 * sigma).ceil() as usize;
    let mut err = 0.0f32;
    for y in margin..h - margin {
        for x in margin..w - margin {
            err = err.max((fft_blur.get(x, y) - clamped.get(x, y)).abs());
        }
    }
    let scale = field.std() as f32;
    println!(
        "G_L * x: FFT vs Field::gaussian_blur (interior), max error {err:.2e} (std {scale:.3})"
    );
    // The 3-sigma truncation of the direct kernel alone accounts for a few 1e-3 of the std.
    assert!(
        err < 5e-3 * scale,
        "FFT blur vs clamped blur in the interior: {err}"
    );
    // The local variance is the blurred squared deviation.
    let v = local_variance(&field, sigma).unwrap();
    let direct = periodic_blur(&squared_deviation(&field).data, w, h, sigma);
    assert!(max_abs_diff(&v.data, &direct) < 1e-5);
    let c = contrast_field(&field, sigma).unwrap();
    assert!(
        c.data
            .iter()
            .zip(&v.data)
            .all(|(c, v)| (c * c - v.abs()).abs() < 1e-5)
    );
}

#[test]
fn fused_filter_pass_equals_forward_mask_inverse() {
    for (w, h) in [(45usize, 38usize), (64, 50)] {
        let x = noise_values(w * h, 11);
        let mask = low_pass(w, h, 2.5);
        let mut fft = Fft2::new(w, h).unwrap();
        let mut s = fft.make_spectrum();
        fft.forward(&x.iter().map(|v| v * v).collect::<Vec<_>>(), &mut s);
        let energy = s.energy();
        mask.apply(&mut s);
        let mut separate = vec![0.0f32; w * h];
        fft.inverse(&mut s, &mut separate);
        let separate: Vec<f32> = separate.iter().map(|v| v.abs().sqrt()).collect();
        let mut fused = vec![0.0f32; w * h];
        let stats = fft.filter_real_with(
            &x,
            |_, row, dst| dst.iter_mut().zip(row).for_each(|(d, &v)| *d = v * v),
            0..w / 2 + 1,
            |kx, col| {
                let m = gabornorm::fourier::column_multiplicity(kx, w);
                let e: f64 = col.iter().map(|c| m * c.norm_sqr() as f64).sum();
                col.iter_mut()
                    .enumerate()
                    .for_each(|(ky, c)| *c *= mask.get(kx, ky));
                [e, 1.0]
            },
            &mut fused,
            |v| v.abs().sqrt(),
        );
        assert!(max_abs_diff(&fused, &separate) < 1e-6);
        assert!((stats.spectral[0] - energy).abs() < 1e-6 * energy);
        assert_eq!(stats.spectral[1], (w / 2 + 1) as f64);
        let max = separate.iter().copied().fold(f32::MIN, f32::max);
        let sum: f64 = separate.iter().map(|&v| v as f64).sum();
        assert!((stats.max - max).abs() < 1e-6 && (stats.sum - sum).abs() < 1e-4 * sum);
    }
}

#[test]
fn pruned_filter_pass_matches_the_full_one() {
    // A flushed low-pass keeps a few columns; the skipped ones change nothing visible.
    let (w, h) = (256usize, 192usize);
    let x = noise_values(w * h, 5);
    let full = low_pass(w, h, 12.0);
    let mut pruned = full.clone();
    pruned.flush_below(1e-9);
    let active = pruned.active_columns();
    println!(
        "low-pass L = 12 on {w}x{h}: active columns {active:?} of {}",
        w / 2 + 1
    );
    assert!(active.start == 0 && active.end < w / 8);
    let mut fft = Fft2::new(w, h).unwrap();
    let (mut a, mut b) = (vec![0.0f32; w * h], vec![0.0f32; w * h]);
    fft.filter_real(&x, |v| v * v, &pruned, &mut a, |v| v);
    let hh = h;
    fft.filter_real_with(
        &x,
        |_, row, dst| dst.iter_mut().zip(row).for_each(|(d, &v)| *d = v * v),
        0..w / 2 + 1,
        |kx, col| {
            col.iter_mut()
                .zip(&full.data[kx * hh..(kx + 1) * hh])
                .for_each(|(c, &m)| *c *= m);
            [0.0; 2]
        },
        &mut b,
        |v| v,
    );
    assert!(max_abs_diff(&a, &b) < 1e-6, "{}", max_abs_diff(&a, &b));
    // A band of columns away from 0 (a footprint), against forward/mask/inverse.
    let band = SpectralMask::from_fn(w, h, |f| {
        if (f.x - 0.1).abs() < 0.03 && f.y.abs() < 0.05 {
            1.0
        } else {
            0.0
        }
    });
    let active = band.active_columns();
    assert!(active.start > 0 && active.end < w / 2);
    fft.filter_real(&x, |v| v, &band, &mut a, |v| v);
    let mut s = fft.make_spectrum();
    fft.forward(&x, &mut s);
    band.apply(&mut s);
    fft.inverse(&mut s, &mut b);
    assert!(max_abs_diff(&a, &b) < 1e-6, "{}", max_abs_diff(&a, &b));
}

// ---------------------------------------------------------------- synthesis

#[test]
fn synthesis_is_real_standardized_deterministic_and_peaks_at_the_lobes() {
    let spectrum = bilobe(0.5);
    let lobe = Vec2::from_angle(0.5) * F0;
    for (w, h) in [(256usize, 256usize), (300, 200), (257, 131)] {
        let im = synthesize(&spectrum, w, h, 7).unwrap();
        assert_eq!(im.data.len(), w * h);
        assert!(im.mean().abs() < 1e-5, "{w}x{h}: mean {}", im.mean());
        assert!((im.std() - 1.0).abs() < 1e-4, "{w}x{h}: std {}", im.std());
        // Real output and the seed's formula: Re(IFFT(K exp(2 pi i U))) with the same U.
        let psd = gabornorm::fourier::psd_function(&spectrum).unwrap();
        let reference = synthesize_reference(|f| psd(f).sqrt(), w, h, 7).unwrap();
        let err = max_abs_diff(&im.data, &reference.data);
        assert!(
            err < 1e-4,
            "{w}x{h}: Hermitian C2R vs Re(complex IFFT): {err}"
        );
        // Deterministic per seed.
        assert_eq!(im, synthesize(&spectrum, w, h, 7).unwrap());
        // The periodogram's two strongest lobes are at +-center (within 1.5 bins).
        let raw = power_spectrum(&im).unwrap();
        let peaks = raw.smoothed(1.5).peaks(2, 0.02, |_| true);
        let bin = 1.0 / w.min(h) as f32;
        println!(
            "synthesis {w}x{h}: periodogram peaks {:?} (lobes at +-{lobe})",
            peaks.iter().map(|p| p.frequency).collect::<Vec<_>>()
        );
        assert_eq!(peaks.len(), 2);
        for peak in &peaks {
            let d = (peak.frequency - lobe)
                .length()
                .min((peak.frequency + lobe).length());
            assert!(
                d < 1.5 * bin,
                "{w}x{h}: peak at {} is {d} from a lobe",
                peak.frequency
            );
        }
        // Almost all the energy lies within 4 lobe widths of the lobes.
        let total = raw.sum_where(|_| true);
        let near = raw.sum_where(|f| (f - lobe).length().min((f + lobe).length()) < 4.0 * F0 / 8.0);
        assert!(
            near > 0.99 * total,
            "{w}x{h}: {near} of {total} near the lobes"
        );
    }
}

#[test]
fn synthesis_seeds_are_uncorrelated() {
    // A broadband spectrum (tens of thousands of modes): independent phases give a
    // correlation of order 1/sqrt(modes) between seeds.
    let broad = Spectrum::Ring {
        frequency: 0.25,
        width: 0.08,
    };
    let a = synthesize(&broad, 256, 256, 7).unwrap();
    for seed in [8u32, 9, 1000] {
        let b = synthesize(&broad, 256, 256, seed).unwrap();
        let corr: f64 = a
            .data
            .iter()
            .zip(&b.data)
            .map(|(x, y)| (x * y) as f64)
            .sum::<f64>()
            / (256.0 * 256.0);
        assert!(corr.abs() < 0.03, "seeds 7 and {seed} correlate by {corr}");
    }
}

#[test]
fn synthesis_from_a_psd_image_and_a_ring() {
    // One bright PSD pixel at +0.5 max frequency on x: stripes of that frequency.
    let image = Field::from_fn(64, 64, |x, y| (x == 48 && y == 32) as u8 as f32);
    let spectrum = Spectrum::Image {
        psd: PsdImage {
            image,
            max_frequency: 0.2,
        },
        bandwidth: None,
    };
    let im = synthesize(&spectrum, 256, 256, 3).unwrap();
    assert!((im.std() - 1.0).abs() < 1e-4);
    let p = power_spectrum(&im).unwrap();
    let total = p.sum_where(|_| true);
    // The pixel covers fx in [0.1, 0.106), fy in (-0.006, 0]: all the energy is there
    // (bilinear footprint: within one PSD pixel of it), at +-f.
    let near = p.sum_where(|f| {
        let g = if f.x < 0.0 { -f } else { f };
        (g.x - 0.103).abs() < 0.0065 && (g.y + 0.003).abs() < 0.0065
    });
    assert!(
        near > 0.999 * total,
        "PSD image: {near} of {total} at the bright pixel"
    );
    // A ring: the energy sits at radius f0.
    let ring = Spectrum::Ring {
        frequency: 0.1,
        width: 0.005,
    };
    let im = synthesize(&ring, 200, 240, 4).unwrap();
    let p = power_spectrum(&im).unwrap();
    let (sw, sr) = (0..p.height).fold((0.0f64, 0.0f64), |acc, ky| {
        (0..p.width).fold(acc, |(sw, sr), kx| {
            let v = p.get(kx, ky) as f64;
            (sw + v, sr + v * p.frequency(kx, ky).length() as f64)
        })
    });
    let mean_radius = sr / sw;
    println!("ring: mean radius of the periodogram {mean_radius:.4} (f0 = 0.1)");
    assert!(
        (mean_radius - 0.1).abs() < 0.003,
        "ring radius {mean_radius}"
    );
    // No energy on the grid: zeros from the generic path (not NaNs), an error from synthesize.
    assert!(
        synthesize_with(|_| 0.0, 8, 8, 1)
            .unwrap()
            .data
            .iter()
            .all(|&v| v == 0.0)
    );
    let far = Spectrum::BiLobe {
        frequency: 3.0,
        orientation: 0.0,
        width: 0.001,
    };
    assert!(synthesize(&far, 8, 8, 1).is_err());
}

// ---------------------------------------------------------------- spectrum of variance

#[test]
fn variance_spectrum_lobes_are_where_the_theory_puts_them() {
    let spectrum = bilobe(0.5);
    let n = 512;
    let bin = 1.0 / n as f32;
    let theory = variance_lobes(&spectrum.lobes().unwrap());
    assert_eq!(theory.len(), 3, "a bi-lobe: central + two harmonics");
    assert_eq!(theory[0].kind, VarianceLobeKind::Central);
    let harmonic = theory
        .iter()
        .find(|l| matches!(l.kind, VarianceLobeKind::Harmonic { .. }))
        .unwrap();
    assert!((harmonic.center.length() - 2.0 * F0).abs() < 1e-6);
    let p = mean_variance_spectrum(&spectrum, n, 4);
    // Peaks of the smoothed spectrum: three lobes, at 0 and +-2 f0.
    let smooth = p.smoothed(2.0);
    let peaks = smooth.peaks(3, 0.05, |_| true);
    println!(
        "variance spectrum peaks: {:?}; theory: {:?}",
        peaks.iter().map(|p| p.frequency).collect::<Vec<_>>(),
        theory.iter().map(|l| l.center).collect::<Vec<_>>()
    );
    assert_eq!(peaks.len(), 3);
    for lobe in &theory {
        let nearest = peaks
            .iter()
            .map(|p| (p.frequency - lobe.center).length())
            .fold(f32::INFINITY, f32::min);
        assert!(
            nearest < 2.0 * bin,
            "no peak within 2 bins of the predicted lobe {:?} ({nearest})",
            lobe.center
        );
    }
    // Centroid and width of the harmonic lobe, and width of the central lobe.
    let radius = 4.0 * harmonic.width;
    let (centroid, width) = p
        .centroid_where(|f| (f - harmonic.center).length() < radius)
        .unwrap();
    let (_, central_width) = p.centroid_where(|f| f.length() < radius).unwrap();
    println!(
        "harmonic lobe: centroid {centroid} (theory {}), std {width:.4} (theory {:.4}); central std {central_width:.4} (theory {:.4})",
        harmonic.center, harmonic.width, theory[0].width
    );
    assert!((centroid - harmonic.center).length() < 0.5 * bin);
    // Windowed to 4 sigma, a 2D Gaussian's per-axis std is 0.95 of its std.
    assert!((width / harmonic.width - 0.95).abs() < 0.1, "{width}");
    assert!(
        (central_width / theory[0].width - 0.95).abs() < 0.1,
        "{central_width}"
    );
    // The three lobes hold nearly all the variance spectrum's energy (DC spike excluded).
    let total = p.sum_where(|_| true);
    let in_lobes = p.sum_where(|f| {
        theory
            .iter()
            .any(|l| (f - l.center).length() < 4.0 * l.width)
    });
    assert!(in_lobes > 0.99 * total, "{in_lobes} of {total}");
}

#[test]
fn lobe_filters_select_what_they_claim() {
    let spectrum = quadri(QuadriArrangement::Orthogonal);
    let lobes = spectrum.lobes().unwrap();
    let theory = variance_lobes(&lobes);
    let count =
        |pred: fn(&VarianceLobeKind) -> bool| theory.iter().filter(|l| pred(&l.kind)).count();
    assert_eq!(theory.len(), 9, "Fig. 14: nine lobes");
    assert_eq!(count(|k| matches!(k, VarianceLobeKind::Central)), 1);
    assert_eq!(count(|k| matches!(k, VarianceLobeKind::Harmonic { .. })), 4);
    assert_eq!(
        count(|k| matches!(k, VarianceLobeKind::Interference { .. })),
        4
    );
    let (c1, c2) = (lobes[0].center, lobes[1].center);
    for expected in [c1 - c2, c2 - c1, c1 + c2, -c1 - c2] {
        assert!(
            theory
                .iter()
                .any(|l| matches!(l.kind, VarianceLobeKind::Interference { .. })
                    && (l.center - expected).length() < 1e-6)
        );
    }
    let n = 256;
    let p = mean_variance_spectrum(&spectrum, n, 4);
    let near_kind = |f: Vec2, pred: &dyn Fn(&VarianceLobeKind) -> bool| {
        theory
            .iter()
            .any(|l| pred(&l.kind) && (f - l.center).length() < 3.0 * l.width)
    };
    let is_int = |k: &VarianceLobeKind| matches!(k, VarianceLobeKind::Interference { .. });
    let is_central = |k: &VarianceLobeKind| matches!(k, VarianceLobeKind::Central);
    let is_harm = |k: &VarianceLobeKind| matches!(k, VarianceLobeKind::Harmonic { .. });
    for (name, selection, claims) in [
        (
            "interferences",
            LobeSelection::INTERFERENCES,
            [false, false, true],
        ),
        ("central", LobeSelection::CENTRAL, [true, false, false]),
        (
            "remove interferences",
            LobeSelection::REMOVE_INTERFERENCES,
            [true, false, true],
        ),
        (
            "keep only interferences",
            LobeSelection::KEEP_ONLY_INTERFERENCES,
            [true, true, false],
        ),
    ] {
        let filter = LobeFilter::new(&spectrum, selection, BumpWidth::LobeScale(2.0)).unwrap();
        let mask = filter.mask(n, n);
        // Filtered energy per region: sum P m^2 near each kind of lobe, over P there.
        let mut captured = [0.0f64; 3];
        let mut present = [0.0f64; 3];
        for ky in 0..n {
            for kx in 0..n {
                let f = p.frequency(kx, ky);
                let v = p.get(kx, ky) as f64;
                let m = filter.value(f) as f64;
                for (i, pred) in [
                    &is_central as &dyn Fn(&VarianceLobeKind) -> bool,
                    &is_harm,
                    &is_int,
                ]
                .into_iter()
                .enumerate()
                {
                    if near_kind(f, pred) {
                        present[i] += v;
                        captured[i] += v * m * m;
                    }
                }
            }
        }
        let fractions: Vec<f64> = (0..3).map(|i| captured[i] / present[i]).collect();
        println!(
            "filter '{name}': fraction of the variance spectrum's energy passed near central {:.3}, harmonics {:.3}, interferences {:.3}",
            fractions[0], fractions[1], fractions[2]
        );
        for i in 0..3 {
            if claims[i] {
                assert!(
                    fractions[i] > 0.5,
                    "{name}: selects only {:.3} of region {i}",
                    fractions[i]
                );
            } else {
                assert!(
                    fractions[i] < 1e-3,
                    "{name}: leaks {:.3e} of region {i}",
                    fractions[i]
                );
            }
        }
        // The mask is the filter sampled on the half grid, and 1 at its selected centres.
        assert!(
            (mask.get(3, 5) - filter.value(Vec2::new(3.0 / n as f32, 5.0 / n as f32))).abs() < 1e-6
        );
        for b in &filter.bumps {
            assert!((filter.value(b.center) - 1.0).abs() < 1e-6);
        }
    }
}

#[test]
fn renormalizing_with_a_lobe_filter_flattens_the_selected_lobes() {
    // Fig. 14 b, c, d on an orthogonal quadri-lobe: what the filter collects is divided out.
    let spectrum = quadri(QuadriArrangement::Orthogonal);
    let theory = variance_lobes(&spectrum.lobes().unwrap());
    let n = 256;
    let energy_near = |p: &PowerSpectrum, pred: &dyn Fn(&VarianceLobeKind) -> bool| {
        p.sum_where(|f| {
            theory
                .iter()
                .any(|l| pred(&l.kind) && (f - l.center).length() < 3.0 * l.width)
        })
    };
    let is_int = |k: &VarianceLobeKind| matches!(k, VarianceLobeKind::Interference { .. });
    let is_harm = |k: &VarianceLobeKind| matches!(k, VarianceLobeKind::Harmonic { .. });
    // Mean over 3 seeds of (interference energy) / (harmonic energy) in the variance
    // spectrum of the simple-mode output.
    let ratio = |selection: Option<LobeSelection>, width: BumpWidth| {
        let mut total = 0.0;
        for seed in 1..=3 {
            let im = synthesize(&spectrum, n, n, seed).unwrap();
            let out = match selection {
                None => im,
                Some(sel) => {
                    let config = RenormConfig {
                        mode: RenormMode::Simple,
                        diagnostics: false,
                        filter: RenormFilter::Lobes(
                            LobeFilter::new(&spectrum, sel, width).unwrap(),
                        ),
                        ..RenormConfig::new(16.0)
                    };
                    renormalize(&im, &spectrum, &config).unwrap().image
                }
            };
            let p = variance_spectrum(&out).unwrap();
            total += energy_near(&p, &is_int) / energy_near(&p, &is_harm);
        }
        total / 3.0
    };
    for width in [BumpWidth::Stationarity(16.0), BumpWidth::LobeScale(2.0)] {
        let raw = ratio(None, width);
        let central = ratio(Some(LobeSelection::CENTRAL), width);
        let removed = ratio(Some(LobeSelection::REMOVE_INTERFERENCES), width);
        let kept = ratio(Some(LobeSelection::KEEP_ONLY_INTERFERENCES), width);
        println!(
            "{width:?}: interference / harmonic energy in the variance spectrum: raw {raw:.3}, central {central:.3}, remove interferences {removed:.3}, keep only interferences {kept:.3}"
        );
        assert!(
            removed < 0.5 * central,
            "removing interferences: {removed} vs {central}"
        );
        let gain = if matches!(width, BumpWidth::LobeScale(_)) {
            2.0
        } else {
            1.4
        };
        assert!(
            kept > gain * central,
            "keeping only interferences: {kept} vs {central}"
        );
    }
}

// ---------------------------------------------------------------- renormalization

fn cvs(r: &Renormalized) -> String {
    r.iterations
        .iter()
        .map(|i| format!("{:.4}", i.contrast_cv.unwrap()))
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn renormalization_makes_contrast_stationary() {
    // The seed's setting: bi-lobe of wavelength 16 px and width f0/8, 512^2, L = 24 px.
    let spectrum = bilobe(0.5);
    let (n, l) = (512usize, 24.0f32);
    let k = amplitude(&spectrum, n, n).unwrap();
    let simple_config = RenormConfig {
        mode: RenormMode::Simple,
        ..RenormConfig::new(l)
    };
    let quality_config = RenormConfig::new(l); // quality, 5 iterations, binary footprint
    let mut simple = Renormalizer::new(n, n, Some(&k), &simple_config).unwrap();
    let mut quality = Renormalizer::new(n, n, Some(&k), &quality_config).unwrap();
    let seeds = 4;
    let (mut initial_sum, mut simple_sum, mut quality_sum) = (0.0, 0.0, 0.0);
    for seed in 1..=seeds {
        let im = synthesize(&spectrum, n, n, seed).unwrap();
        let s = simple.run(&im).unwrap();
        let q = quality.run(&im).unwrap();
        let initial = q.initial_cv.unwrap();
        let simple_cv = s.iterations[0].contrast_cv.unwrap();
        let final_cv = q.iterations.last().unwrap().contrast_cv.unwrap();
        let outside = q.outside_energy.unwrap();
        let before = q
            .iterations
            .last()
            .unwrap()
            .outside_before_reprofiling
            .unwrap();
        println!(
            "seed {seed}: raw CV {initial:.4}; simple {simple_cv:.4} (outside footprint {:.2e}); quality per iteration {} ; outside footprint {outside:.2e} (before the last reprofiling {before:.2e})",
            s.outside_energy.unwrap(),
            cvs(&q)
        );
        // Against the direct measurement on the returned image.
        let direct = contrast_cv(&q.image, l);
        assert!((direct - final_cv).abs() < 1e-4);
        assert!((q.image.mean()).abs() < 1e-4 && (q.image.std() - 1.0).abs() < 1e-3);
        // Without diagnostics the reprofiling skips the columns outside the footprint: the
        // same image.
        let fast = renormalize(
            &im,
            &spectrum,
            &RenormConfig {
                diagnostics: false,
                ..quality_config.clone()
            },
        )
        .unwrap();
        assert!(max_abs_diff(&fast.image.data, &q.image.data) < 1e-4);
        assert!(
            initial > 0.15,
            "seed {seed}: raw noise should oscillate, CV {initial}"
        );
        assert!(simple_cv < 0.5 * initial);
        assert!(
            q.iterations
                .windows(2)
                .all(|w| w[1].contrast_cv.unwrap() < w[0].contrast_cv.unwrap()),
            "quality iterations should decrease the CV: {}",
            cvs(&q)
        );
        assert!(final_cv < 0.025, "seed {seed}: quality CV {final_cv}");
        assert!(
            outside <= 1e-6,
            "seed {seed}: energy outside the footprint {outside:e}"
        );
        initial_sum += initial;
        simple_sum += simple_cv;
        quality_sum += final_cv;
    }
    let (initial, simple_cv, quality_cv) = (
        initial_sum / seeds as f64,
        simple_sum / seeds as f64,
        quality_sum / seeds as f64,
    );
    println!(
        "mean over {seeds} seeds: raw {initial:.4}, simple {simple_cv:.4}, quality(5) {quality_cv:.4}"
    );
    assert!(quality_cv <= 0.02, "mean quality CV {quality_cv}");

    // Investigation (printed, one seed): smooth footprint, a slightly wider low-pass.
    let im = synthesize(&spectrum, n, n, 1).unwrap();
    let smooth = renormalize(
        &im,
        &spectrum,
        &RenormConfig {
            mode: RenormMode::Quality {
                iterations: 5,
                footprint: Footprint::Smooth { softness: 0.05 },
            },
            ..RenormConfig::new(l)
        },
    )
    .unwrap();
    let wider = renormalize(
        &im,
        &spectrum,
        &RenormConfig {
            filter: RenormFilter::LowPassScale(16.0),
            ..RenormConfig::new(l)
        },
    )
    .unwrap();
    println!(
        "seed 1, smooth footprint: {} (outside {:.2e}); low-pass at 16 px, measured at 24 px: {}",
        cvs(&smooth),
        smooth.outside_energy.unwrap(),
        cvs(&wider)
    );
    assert!(wider.iterations.last().unwrap().contrast_cv.unwrap() < 0.01);
    // The [0, 1] rescale of the seed.
    let unit = wider.image.to_unit_range();
    assert!(unit.data.iter().all(|v| (0.0..=1.0).contains(v)));
}

#[test]
fn renormalization_honours_its_targets_and_rejects_bad_input() {
    let spectrum = bilobe(0.0);
    let im = synthesize(&spectrum, 96, 64, 2).unwrap();
    let config = RenormConfig {
        target_mean: 0.5,
        target_contrast: 0.2,
        diagnostics: false,
        ..RenormConfig::new(12.0)
    };
    let r = renormalize(&im, &spectrum, &config).unwrap();
    assert!((r.image.mean() - 0.5).abs() < 1e-4);
    assert!((r.image.std() - 0.2).abs() < 1e-4);
    assert_eq!(r.iterations.len(), 5);
    assert!(r.initial_cv.is_none() && r.outside_energy.is_none());
    assert!(r.contrast.data.iter().all(|c| c.is_finite() && *c >= 0.0));
    let max = r.contrast.data.iter().copied().fold(0.0f32, f32::max);
    assert!((max - 1.0).abs() < 1e-6, "contrast max {max}");
    // Simple mode: the contrast is the input's local std at L over its maximum, and the
    // output is the input times the seed's gain (standardized).
    let simple = renormalize(
        &im,
        &spectrum,
        &RenormConfig {
            mode: RenormMode::Simple,
            ..config.clone()
        },
    )
    .unwrap();
    let c = contrast_field(&im, 12.0).unwrap();
    let cmax = c.data.iter().copied().fold(0.0f32, f32::max);
    assert!(
        c.data
            .iter()
            .zip(&simple.contrast.data)
            .all(|(a, b)| (a / cmax - b).abs() < 1e-5)
    );
    let mut expected = Field::from_fn(96, 64, |x, y| {
        let c = simple.contrast.get(x, y);
        im.get(x, y) * 1.01 / (0.01 + c)
    });
    expected.standardize();
    let got: Vec<f32> = simple.image.data.iter().map(|v| (v - 0.5) / 0.2).collect();
    assert!(
        max_abs_diff(&got, &expected.data) < 1e-3,
        "{}",
        max_abs_diff(&got, &expected.data)
    );
    // Quality mode without a footprint, bad parameters, mismatched sizes: errors.
    assert!(renormalize_with_amplitude(&im, None, &config).is_err());
    let simple = RenormConfig {
        mode: RenormMode::Simple,
        ..config.clone()
    };
    assert!(renormalize_with_amplitude(&im, None, &simple).is_ok());
    for bad in [
        RenormConfig {
            stationarity: 0.0,
            ..config.clone()
        },
        RenormConfig {
            min_contrast: -1.0,
            ..config.clone()
        },
        RenormConfig {
            mode: RenormMode::Quality {
                iterations: 0,
                footprint: Footprint::Binary,
            },
            ..config.clone()
        },
    ] {
        assert!(renormalize(&im, &spectrum, &bad).is_err());
    }
    let k = amplitude(&spectrum, 32, 32).unwrap();
    assert!(renormalize_with_amplitude(&im, Some(&k), &config).is_err());
    let mut nan = im.clone();
    nan.data[5] = f32::NAN;
    assert!(renormalize(&nan, &spectrum, &config).is_err());
    assert!(
        LobeFilter::new(
            &Spectrum::Ring {
                frequency: 0.1,
                width: 0.01
            },
            LobeSelection::CENTRAL,
            BumpWidth::LobeScale(2.0)
        )
        .is_err()
    );
    // A lobe list with one pair has no interference lobes to select.
    let one = [Lobe {
        center: Vec2::new(0.1, 0.0),
        width: 0.01,
        weight: 1.0,
    }];
    assert!(
        LobeFilter::from_lobes(
            &one,
            LobeSelection::INTERFERENCES,
            BumpWidth::LobeScale(2.0)
        )
        .is_err()
    );
}

/// A PSD image too small to describe a frequency is refused by name, not used.
#[test]
fn tiny_psd_images_are_refused() {
    let dir = std::env::temp_dir().join(format!("gabornorm-psd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for side in [1u32, 3] {
        let path = dir.join(format!("psd{side}.png"));
        gabornorm::image_io::write_rgb8(
            &path,
            &image::RgbImage::from_pixel(side, side, image::Rgb([255; 3])),
        )
        .unwrap();
        let e = PsdImage::read(&path, 0.1).unwrap_err().to_string();
        assert!(
            e.contains(&format!("psd{side}.png")) && e.contains("at least 4 x 4"),
            "{e}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
