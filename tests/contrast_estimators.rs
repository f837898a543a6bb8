//! The two windowed-variance estimators against the dense ground truth (DESIGN.md section 3):
//! bi-lobe spectrum, wavelength 16, lobe width 1/128, L = 2 wavelengths.

use gabornorm::contrast::{ContrastConfig, Estimator, Window, contrast_at_points, dense_variance};
use gabornorm::hash::pcg;
use gabornorm::noise::{GaborNoise, ImpulseConfig, SurfacePoint};
use gabornorm::spectrum::Spectrum;
use glam::Vec3;

/// Median and 95th percentile of |sqrt(V_est) - sqrt(V_true)| / sqrt(V_true).
fn errors(estimate: &[f32], truth: &[f64]) -> (f64, f64) {
    let mut e: Vec<f64> = estimate
        .iter()
        .zip(truth)
        .map(|(a, b)| ((*a as f64 - b) / b).abs())
        .collect();
    e.sort_by(f64::total_cmp);
    (e[e.len() / 2], e[e.len() * 95 / 100])
}

#[test]
fn envelope_estimator_is_within_two_percent_and_squared_errors_are_reported() {
    let noise = GaborNoise::new(
        Spectrum::BiLobe {
            frequency: 1.0 / 16.0,
            orientation: 0.3,
            width: 1.0 / 128.0,
        }
        .compile()
        .unwrap(),
        ImpulseConfig::default(),
    )
    .unwrap();
    let stationarity = 32.0;
    // Random points on a tilted plane (not axis aligned, to exercise the tangent frame).
    let normal = Vec3::new(0.3, 1.0, -0.2).normalize();
    let points: Vec<SurfacePoint> = (0..400)
        .map(|i| {
            let h = pcg(i);
            let p = Vec3::new((h & 0xffff) as f32 * 0.1, 0.0, (h >> 16) as f32 * 0.1);
            SurfacePoint::with_projected_tangent(p - normal * normal.dot(p), normal, Vec3::X)
        })
        .collect();
    let truth: Vec<f64> = points
        .iter()
        .map(|p| dense_variance(&noise, p, stationarity).sqrt())
        .collect();
    let mean = truth.iter().sum::<f64>() / truth.len() as f64;
    let cv =
        (truth.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / truth.len() as f64).sqrt() / mean;
    println!("ground-truth contrast CV {cv:.3} (DESIGN.md: ~0.14 at L = 2 wavelengths)");
    assert!(
        (0.08..0.25).contains(&cv),
        "the raw contrast should vary: CV {cv}"
    );

    let mut previous_squared = f64::INFINITY;
    for samples in [16, 64, 256] {
        let mut row = format!("M = {samples:3}:");
        for estimator in [Estimator::Squared, Estimator::Envelope] {
            let config = ContrastConfig {
                estimator,
                window: Window::Tangent,
                samples,
                stationarity,
                iterations: 1,
            };
            let c = contrast_at_points(&noise, &points, &config).unwrap();
            let (median, p95) = errors(&c, &truth);
            row += &format!(
                "  {estimator:?} median {:.2} % p95 {:.2} %",
                median * 100.0,
                p95 * 100.0
            );
            match estimator {
                Estimator::Envelope if samples == 64 => {
                    assert!(median <= 0.02, "envelope M={samples}: median {median}")
                }
                Estimator::Squared => {
                    assert!(median < previous_squared, "squared error must fall with M");
                    previous_squared = median;
                }
                _ => {}
            }
        }
        println!("{row}");
    }
    assert!(
        previous_squared < 0.03,
        "squared estimator at M=256: {previous_squared}"
    );
}
