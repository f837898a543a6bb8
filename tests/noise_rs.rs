//! The CPU API in the ecosystem's convention: `GaborNoise` and `StationaryNoise2d` as
//! noise-rs sources, composed with noise-rs combinators, and single-point evaluation that
//! agrees with the batch evaluator.

use gabornorm::analysis::contrast_cv;
use gabornorm::contrast::{Estimator, StationaryNoise2d};
use gabornorm::field::Field;
use gabornorm::noise::{GaborNoise, ImpulseConfig};
use gabornorm::spectrum::Spectrum;
use glam::Vec2;
use noise::{Add, Blend, Constant, NoiseFn, ScaleBias, ScalePoint, TranslatePoint};

/// Stripes with a 16-unit wavelength and a narrow lobe (strong contrast oscillations).
fn stripes(seed: u32) -> GaborNoise {
    let spectrum = Spectrum::BiLobe {
        frequency: 1.0 / 16.0,
        orientation: 0.5,
        width: 1.0 / 16.0 / 12.0,
    };
    GaborNoise::new(
        spectrum.compile().unwrap(),
        ImpulseConfig {
            seed,
            ..ImpulseConfig::default()
        },
    )
    .unwrap()
}

fn grid(n: usize, step: f64) -> impl Iterator<Item = [f64; 2]> {
    (0..n * n).map(move |i| [(i % n) as f64 * step, (i / n) as f64 * step])
}

#[test]
fn noise_rs_combinators_see_the_gabor_values() {
    let gabor = stripes(1);
    let sigma = gabor.variance_2d().sqrt() as f64;
    let scaled = ScaleBias::new(&gabor).set_scale(0.5).set_bias(1.0);
    let shifted = Add::new(&gabor, Constant::new(2.0));
    let moved = TranslatePoint::new(&gabor).set_x_translation(3.0);
    let zoomed = ScalePoint::new(&gabor).set_all_scales(2.0, 2.0, 1.0, 1.0);
    for p in grid(20, 3.7) {
        let v = gabor.get(p);
        let raw = gabor.eval_2d(Vec2::new(p[0] as f32, p[1] as f32)).value as f64;
        assert!(
            (v - raw / sigma).abs() < 1e-6,
            "unit variance scaling at {p:?}"
        );
        assert!((scaled.get(p) - (0.5 * v + 1.0)).abs() < 1e-9);
        assert!((shifted.get(p) - (v + 2.0)).abs() < 1e-9);
        assert_eq!(moved.get(p), gabor.get([p[0] + 3.0, p[1]]));
        assert_eq!(zoomed.get(p), gabor.get([2.0 * p[0], 2.0 * p[1]]));
    }
    // 3D: solid noise.
    let solid = GaborNoise::new(
        Spectrum::Solid {
            frequency: glam::Vec3::new(0.05, 0.02, 0.03),
            width: 0.005,
        }
        .compile()
        .unwrap(),
        ImpulseConfig::default(),
    )
    .unwrap();
    let sigma3 = solid.variance_3d().sqrt() as f64;
    let zoomed3 = ScalePoint::new(&solid).set_all_scales(2.0, 3.0, 4.0, 1.0);
    for p in grid(10, 5.1) {
        let p3 = [p[0], p[1], 0.5 * p[0] - p[1]];
        let raw = solid
            .eval_solid(glam::Vec3::new(p3[0] as f32, p3[1] as f32, p3[2] as f32))
            .value as f64;
        assert!((solid.get(p3) - raw / sigma3).abs() < 1e-6);
        assert_eq!(
            zoomed3.get(p3),
            solid.get([2.0 * p3[0], 3.0 * p3[1], 4.0 * p3[2]])
        );
    }
    // A blend of the raw and the stationary noise by a constant control of 0.5 (noise-rs's
    // `Blend` weights the second source by the control): half of each.
    let stationary =
        StationaryNoise2d::new(gabor.clone(), 32.0, 16, Estimator::Envelope, 0.1).unwrap();
    let control = Constant::new(0.5);
    let blend = Blend::new(&gabor, &stationary, &control);
    for p in grid(5, 11.0) {
        let expected = 0.5 * (gabor.get(p) + stationary.get(p));
        assert!((blend.get(p) - expected).abs() < 1e-9);
    }
}

#[test]
fn noise_fn_values_have_zero_mean_and_unit_variance() {
    for seed in [1, 2] {
        let gabor = stripes(seed);
        // Points a wavelength apart over 64 x 64 wavelengths: about 4000 nearly independent
        // samples of a field whose contrast drifts; 5 % is well outside the estimate's noise
        // only if the scaling is wrong.
        let values: Vec<f64> = grid(256, 4.0).map(|p| gabor.get(p)).collect();
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        println!("seed {seed}: mean {mean:.3}, variance {var:.3}");
        assert!(mean.abs() < 0.05, "mean {mean}");
        assert!((var - 1.0).abs() < 0.1, "variance {var}");
    }
}

#[test]
fn stationary_noise_halves_the_contrast_oscillations() {
    let (n, wavelength) = (256usize, 16.0f32);
    let l = 2.0 * wavelength;
    let gabor = stripes(3);
    let stationary =
        StationaryNoise2d::new(gabor.clone(), l, 64, Estimator::Envelope, 0.1).unwrap();
    let image = |f: &dyn NoiseFn<f64, 2>| {
        Field::from_fn(n, n, |x, y| f.get([x as f64 + 0.5, y as f64 + 0.5]) as f32)
    };
    let raw = image(&gabor);
    let normalized = image(&stationary);
    let (cv_raw, cv_norm) = (contrast_cv(&raw, l), contrast_cv(&normalized, l));
    println!(
        "contrast CV at L = {l}: raw {cv_raw:.3}, stationary {cv_norm:.3} ({:.2}x)",
        cv_norm / cv_raw
    );
    // The single pass of the seed's real-time path: half of the variation or better (the
    // mesh path measures 0.44-0.50x, tests/stationarity.rs).
    assert!(cv_norm < 0.6 * cv_raw, "{cv_raw} -> {cv_norm}");
    assert!(
        (normalized.std() - 1.0).abs() < 0.15,
        "std {}",
        normalized.std()
    );
}

#[test]
fn single_points_agree_with_the_batch_evaluator_across_noises() {
    // Alternating two noises on one thread: the thread-local cells must follow the noise.
    let (a, b) = (stripes(1), stripes(2));
    let points: Vec<Vec2> = (0..2000)
        .map(|i| Vec2::new((i % 50) as f32 * 1.3, (i / 50) as f32 * 0.7))
        .collect();
    let batch_a = a.eval_2d_batch(&points);
    let batch_b = b.eval_2d_batch(&points);
    for (i, p) in points.iter().enumerate() {
        assert_eq!(a.eval_2d(*p), batch_a[i], "noise a at {p}");
        assert_eq!(b.eval_2d(*p), batch_b[i], "noise b at {p}");
    }
    // A clone shares the cells of the original and gives the same values.
    let c = a.clone();
    assert_eq!(c.eval_2d(points[7]), batch_a[7]);
}
