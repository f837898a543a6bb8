//! The two windowed-variance estimators against the dense ground truth (DESIGN.md section 3):
//! bi-lobe spectrum, wavelength 16, lobe width 1/128, L = 2 wavelengths.

mod common;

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

/// The node-gathered surface window (a mesh tessellated much finer than `L`) against every
/// vertex gathering its own window: the same contrast within 1 % RMS and 5 % at worst, on
/// the first pass and after refinement passes (measured 0.21 % / 1.1 % and 0.42 % / 2.3 %).
#[test]
fn node_gathered_contrast_equals_the_per_vertex_gather() {
    use gabornorm::contrast::surface::{Gather, SurfaceWindow};
    use gabornorm::mesh::generate;
    // A unit sphere of 10,242 vertices (edges about 0.035) and L = 0.15.
    let mesh = generate::sphere(1.0, 5);
    let stationarity = 0.15;
    let noise = GaborNoise::new(
        Spectrum::BiLobe {
            frequency: 2.0 / stationarity,
            orientation: 0.3,
            width: 0.2 * 2.0 / stationarity,
        }
        .compile()
        .unwrap(),
        ImpulseConfig::default(),
    )
    .unwrap();
    let points = common::surface_points(&mesh);
    let spacing = Window::DEFAULT_SPACING * stationarity;
    let build = |gather| {
        SurfaceWindow::build_with(&points, &mesh.triangles, stationarity, spacing, gather).unwrap()
    };
    let (nodes, full) = (build(Gather::Auto), build(Gather::EveryVertex));
    let node_count = nodes
        .nodes
        .as_ref()
        .expect("nodes on a fine mesh")
        .vertex
        .len();
    assert_eq!(nodes.samples, full.samples, "the same samples");
    let energies = full.energies(&noise, Estimator::Envelope);
    let floor = 1e-3;
    for iterations in [1, 3] {
        let a = nodes
            .contrast(&points, &energies, iterations, floor, true)
            .contrast;
        let b = full
            .contrast(&points, &energies, iterations, floor, true)
            .contrast;
        let relative: Vec<f64> = a
            .iter()
            .zip(&b)
            .map(|(x, y)| f64::from((x - y).abs() / y))
            .collect();
        let rms = (relative.iter().map(|r| r * r).sum::<f64>() / relative.len() as f64).sqrt();
        let worst = relative.iter().cloned().fold(0.0, f64::max);
        println!(
            "{} vertices, {node_count} nodes ({:.1}x fewer gathers, {} vs {} neighbour entries), \
             {iterations} pass(es): relative difference RMS {:.2} %, max {:.2} %",
            points.len(),
            points.len() as f64 / node_count as f64,
            nodes.neighbours.len(),
            full.neighbours.len(),
            100.0 * rms,
            100.0 * worst
        );
        assert!(rms < 0.01 && worst < 0.05, "RMS {rms}, max {worst}");
    }
}
