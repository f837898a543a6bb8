//! Statistics of the noise itself: mean, variance against the analytic formula, spectrum
//! peak, determinism and continuity across cells.

use std::f32::consts::PI;

use gabornorm::noise::{
    GaborNoise, ImpulseConfig, ImpulseCount, NoiseSample, SurfacePoint, WeightDistribution,
};
use gabornorm::spectrum::{PsdImage, Spectrum};
use glam::{Vec2, Vec3};

const F0: f32 = 1.0 / 16.0;

fn bilobe() -> Spectrum {
    Spectrum::BiLobe {
        frequency: F0,
        orientation: 0.5,
        width: F0 / 8.0,
    }
}

fn ring() -> Spectrum {
    Spectrum::Ring {
        frequency: F0,
        width: F0 / 6.0,
    }
}

/// A PSD image written to a PNG and read back: two blobs at (+-F0, F0/2) on a 64^2 image.
fn image_psd() -> Spectrum {
    let dir = std::env::temp_dir().join(format!("gabornorm-psd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("psd.png");
    let (w, h) = (64u32, 64u32);
    let max_f = 2.0 * F0;
    let img = image::GrayImage::from_fn(w, h, |x, y| {
        let f = Vec2::new(
            (x as f32 - 32.0) / 32.0 * max_f,
            (32.0 - y as f32) / 32.0 * max_f,
        );
        let d = (f - Vec2::new(F0, F0 / 2.0))
            .length()
            .min((f + Vec2::new(F0, F0 / 2.0)).length());
        image::Luma([(255.0 * (-(d / (F0 / 10.0)).powi(2)).exp()) as u8])
    });
    img.save(&path).unwrap();
    Spectrum::Image {
        psd: PsdImage::read(&path, max_f).unwrap(),
        bandwidth: Some(F0 / 10.0),
    }
}

fn config(seed: u32, count: ImpulseCount, weights: WeightDistribution) -> ImpulseConfig {
    ImpulseConfig {
        impulses_per_kernel: 32.0,
        count,
        weights,
        seed,
    }
}

/// Mean and variance of `value` over 16 seeds x a 256^2 grid of spacing 8 (2D) — about 50k
/// independent samples, so the variance is known to ~1 %.
fn plane_moments(
    spectrum: &Spectrum,
    count: ImpulseCount,
    weights: WeightDistribution,
    surface: bool,
) -> (f64, f64, f64) {
    let table = spectrum.compile().unwrap();
    let (mut sum, mut sum2, mut n, mut analytic) = (0.0f64, 0.0f64, 0usize, 0.0);
    for seed in 0..16 {
        let noise = GaborNoise::new(table.clone(), config(seed, count, weights)).unwrap();
        let samples: Vec<NoiseSample> = if surface {
            analytic = noise.variance_3d() as f64;
            let points: Vec<SurfacePoint> = (0..256 * 256)
                .map(|i| SurfacePoint {
                    position: Vec3::new((i % 256) as f32 * 8.0, 3.7, (i / 256) as f32 * 8.0),
                    normal: Vec3::Y,
                    tangent: Vec3::X,
                    frequency_scale: 1.0,
                })
                .collect();
            noise.eval_surface_batch(&points)
        } else {
            analytic = noise.variance_2d() as f64;
            let points: Vec<Vec2> = (0..256 * 256)
                .map(|i| Vec2::new((i % 256) as f32 * 8.0, (i / 256) as f32 * 8.0))
                .collect();
            noise.eval_2d_batch(&points)
        };
        for s in samples {
            sum += s.value as f64;
            sum2 += (s.value as f64).powi(2);
            n += 1;
        }
    }
    let mean = sum / n as f64;
    (mean, sum2 / n as f64 - mean * mean, analytic)
}

#[test]
fn variance_matches_the_analytic_formula() {
    let cases = [
        ("bilobe", bilobe()),
        ("ring", ring()),
        ("image", image_psd()),
    ];
    for (name, spectrum) in &cases {
        for (count, weights) in [
            (ImpulseCount::Fixed, WeightDistribution::Bernoulli),
            (ImpulseCount::Poisson, WeightDistribution::Uniform),
        ] {
            for surface in [false, true] {
                let (mean, var, analytic) = plane_moments(spectrum, count, weights, surface);
                let ratio = var / analytic;
                println!(
                    "{name:7} {count:?}/{weights:?} {}: mean {mean:+.4} var {var:.4} analytic {analytic:.4} ratio {ratio:.4}",
                    if surface { "surface" } else { "2D" }
                );
                assert!(mean.abs() < 0.03 * analytic.sqrt(), "{name}: mean {mean}");
                assert!((ratio - 1.0).abs() < 0.05, "{name}: variance ratio {ratio}");
            }
        }
    }
}

#[test]
fn quadrature_has_the_same_variance_and_is_uncorrelated() {
    let noise = GaborNoise::new(bilobe().compile().unwrap(), ImpulseConfig::default()).unwrap();
    let points: Vec<Vec2> = (0..256 * 256)
        .map(|i| Vec2::new((i % 256) as f32 * 8.0, (i / 256) as f32 * 8.0))
        .collect();
    let s = noise.eval_2d_batch(&points);
    let n = s.len() as f64;
    let vr = s.iter().map(|s| (s.value as f64).powi(2)).sum::<f64>() / n;
    let vq = s.iter().map(|s| (s.quadrature as f64).powi(2)).sum::<f64>() / n;
    let cross = s
        .iter()
        .map(|s| s.value as f64 * s.quadrature as f64)
        .sum::<f64>()
        / n;
    assert!((vq / vr - 1.0).abs() < 0.05, "{vq} vs {vr}");
    assert!(cross.abs() < 0.05 * vr, "correlation {cross}");
}

/// Periodogram of a 128^2 patch (spacing 1) by direct DFT on a polar grid; returns the
/// (frequency, angle mod pi) of the maximum.
fn spectrum_peak(noise: &GaborNoise) -> (f32, f32) {
    let n = 128;
    let points: Vec<Vec2> = (0..n * n)
        .map(|i| Vec2::new((i % n) as f32, (i / n) as f32))
        .collect();
    let values: Vec<f32> = noise
        .eval_2d_batch(&points)
        .iter()
        .map(|s| s.value)
        .collect();
    let mut best = (0.0f32, 0.0f32, 0.0f64);
    for fi in 1..=48 {
        let f = fi as f32 / 384.0; // up to 1/8 cycles per unit
        for ai in 0..90 {
            let angle = ai as f32 / 90.0 * PI;
            let k = Vec2::from_angle(angle) * f * std::f32::consts::TAU;
            let (mut re, mut im) = (0.0f64, 0.0f64);
            for (p, v) in points.iter().zip(&values) {
                let phase = k.dot(*p);
                re += (*v * phase.cos()) as f64;
                im += (*v * phase.sin()) as f64;
            }
            let power = re * re + im * im;
            if power > best.2 {
                best = (f, angle, power);
            }
        }
    }
    (best.0, best.1)
}

#[test]
fn power_spectrum_peaks_at_the_configured_frequency_and_orientation() {
    for orientation in [0.3f32, 1.9] {
        let spectrum = Spectrum::BiLobe {
            frequency: F0,
            orientation,
            width: F0 / 8.0,
        };
        let noise = GaborNoise::new(spectrum.compile().unwrap(), ImpulseConfig::default()).unwrap();
        let (f, angle) = spectrum_peak(&noise);
        let angle_error =
            ((angle - orientation.rem_euclid(PI) + PI / 2.0).rem_euclid(PI) - PI / 2.0).abs();
        println!("peak at f = {f:.4} (expected {F0}), angle {angle:.3} (expected {orientation})");
        // The lobe's std is F0/8; one periodogram realization peaks within a lobe width.
        assert!((f - F0).abs() <= F0 / 8.0, "peak frequency {f}");
        assert!(angle_error <= 0.15, "peak angle {angle}");
    }
}

#[test]
fn same_seed_is_identical_and_seeds_differ() {
    let table = ring().compile().unwrap();
    let a = GaborNoise::new(
        table.clone(),
        config(7, ImpulseCount::Poisson, WeightDistribution::Uniform),
    )
    .unwrap();
    let b = GaborNoise::new(
        table.clone(),
        config(7, ImpulseCount::Poisson, WeightDistribution::Uniform),
    )
    .unwrap();
    let c = GaborNoise::new(
        table,
        config(8, ImpulseCount::Poisson, WeightDistribution::Uniform),
    )
    .unwrap();
    let points: Vec<Vec3> = (0..4096)
        .map(|i| Vec3::new((i % 64) as f32 * 5.3, (i / 64) as f32 * 4.1, 2.0))
        .collect();
    let (va, vb, vc) = (
        a.eval_solid_batch(&points),
        b.eval_solid_batch(&points),
        c.eval_solid_batch(&points),
    );
    assert_eq!(va, vb, "same seed must give bit-identical values");
    let dot: f64 = va
        .iter()
        .zip(&vc)
        .map(|(x, y)| (x.value * y.value) as f64)
        .sum();
    let norm: f64 = va.iter().map(|x| (x.value as f64).powi(2)).sum();
    assert!(
        (dot / norm).abs() < 0.1,
        "seeds 7 and 8 are correlated: {}",
        dot / norm
    );
    // A point evaluated alone equals the same point in a batch (no hidden state).
    assert_eq!(a.eval_solid(points[1234]), va[1234]);
}

#[test]
fn no_jumps_across_cell_boundaries_beyond_the_truncation_level() {
    // Bernoulli weights: an impulse entering or leaving a kernel's support changes the value
    // by at most 0.05 (the kernel's value at the truncation radius).
    let noise = GaborNoise::new(bilobe().compile().unwrap(), ImpulseConfig::default()).unwrap();
    let r = noise.radius();
    let sigma = noise.variance_2d().sqrt();
    let eps = r * 1e-5;
    let mut worst_boundary = 0.0f32;
    for k in -20..20 {
        for j in 0..20 {
            let y = j as f32 * r * 0.37 + 0.1;
            // Crossing a vertical cell boundary x = k r, and a horizontal one.
            let x = k as f32 * r;
            let jump_x = (noise.eval_2d(Vec2::new(x + eps, y)).value
                - noise.eval_2d(Vec2::new(x - eps, y)).value)
                .abs();
            let jump_y = (noise.eval_2d(Vec2::new(y, x + eps)).value
                - noise.eval_2d(Vec2::new(y, x - eps)).value)
                .abs();
            worst_boundary = worst_boundary.max(jump_x).max(jump_y);
        }
    }
    println!("largest jump across a cell boundary: {worst_boundary:.2e} (sigma {sigma:.3})");
    assert!(
        worst_boundary <= 0.05 + 1e-3,
        "jump {worst_boundary} at a cell boundary"
    );

    // Along a fine line, every step stays within truncation level + slope * step.
    let step = r / 2000.0;
    let slope_bound = 2.0 * std::f32::consts::PI * noise.table().max_frequency() * 6.0 * sigma;
    let mut previous = noise.eval_2d(Vec2::new(-3.0 * r, 0.3 * r)).value;
    for i in 1..12_000 {
        let v = noise
            .eval_2d(Vec2::new(-3.0 * r + i as f32 * step, 0.3 * r))
            .value;
        assert!(
            (v - previous).abs() <= 0.05 * 2.0 + slope_bound * step,
            "jump at step {i}"
        );
        previous = v;
    }
}
