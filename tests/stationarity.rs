//! Contrast stationarity of the CPU render: the plane mesh seen from the top, bi-lobe
//! spectrum. The CV of the local standard deviation (Gaussian window of std L) of the
//! normalized noise must be at most a quarter of the raw noise's.

mod common;

use common::{PLANE_SIDE, plane_job};
use gabornorm::analysis::contrast_cv;
use gabornorm::mesh::generate;
use gabornorm::pipeline::{JobSettings, prepare};
use gabornorm::shading::Normalization;

/// (raw CV, normalized CV) on the plane for a seed and a number of contrast passes.
fn plane_cvs(seed: u32, iterations: u32) -> (f64, f64) {
    let side = PLANE_SIDE;
    let job = plane_job(seed, iterations);
    let prepared = prepare(generate::plane(1.0, 128), &job).unwrap();
    let l_px = prepared.contrast.stationarity * prepared.frame.scale as f32 * side as f32;
    assert!((l_px - 20.0).abs() < 1e-3);
    let cv = |n| {
        let field = prepared.render_unit_field(&job, n);
        assert_eq!(
            field.covered_count(),
            (side * side) as usize,
            "top view covers the image"
        );
        contrast_cv(&field.field, l_px)
    };
    (cv(Normalization::None), cv(Normalization::Vertex))
}

#[test]
fn normalized_plane_is_four_times_more_stationary_than_raw() {
    let passes = JobSettings::default().iterations;
    for seed in [1, 2] {
        let (raw, single) = plane_cvs(seed, 1);
        let (_, refined) = plane_cvs(seed, passes);
        println!(
            "seed {seed}: contrast CV raw {raw:.3}, single pass {single:.3} ({:.2} x raw), \
             {passes} passes {refined:.3} ({:.2} x raw)",
            single / raw,
            refined / raw
        );
        assert!(
            raw > 0.08,
            "raw noise should oscillate in contrast: CV {raw}"
        );
        assert!(single < 0.7 * raw, "a single pass must already help");
        assert!(
            refined <= 0.25 * raw,
            "{passes} passes: {refined} > raw {raw} / 4"
        );
    }
}

/// The default surface window on a hexa-lobe spectrum (the boot's), the case where its
/// sample spacing matters (the beats between lobes must not alias into the estimate), on a
/// fine plane (vertices L/10 apart) and a coarse one (L/2 after subdivision, like the boot's
/// sole): the samples lie on the triangles, so the tessellation must not matter.
#[test]
fn surface_window_keeps_a_hexa_lobe_plane_stationary() {
    use gabornorm::contrast::Window;
    use gabornorm::pipeline::SpectrumChoice;
    let side = PLANE_SIDE as usize;
    let passes = JobSettings::default().iterations;
    for segments in [128, 26] {
        let measure = |window: Window, iterations: u32| {
            let mut job = plane_job(1, iterations);
            job.noise.spectrum = SpectrumChoice::Hexa;
            job.window = window;
            let prepared = prepare(generate::plane(1.0, segments), &job).unwrap();
            let l_px = prepared.contrast.stationarity * prepared.frame.scale as f32 * side as f32;
            let cv = |n| contrast_cv(&prepared.render_unit_field(&job, n).field, l_px);
            (cv(Normalization::None), cv(Normalization::Vertex))
        };
        let (raw, single) = measure(Window::default(), 1);
        let (_, refined) = measure(Window::default(), passes);
        let (_, tangent) = measure(Window::Tangent, passes);
        println!(
            "hexa plane, {segments} segments: raw CV {raw:.4}; surface window single pass \
             {single:.4} ({:.2} x raw), {passes} passes {refined:.4} ({:.2} x); tangent window \
             {passes} passes {tangent:.4} ({:.2} x)",
            single / raw,
            refined / raw,
            tangent / raw,
        );
        assert!(
            raw > 0.05,
            "raw noise should oscillate in contrast: CV {raw}"
        );
        assert!(
            single < 0.7 * raw,
            "{segments} segments: single pass {single}"
        );
        assert!(
            refined <= 0.25 * raw,
            "{segments} segments: {refined} > raw {raw} / 4"
        );
    }
}
