//! Filtered noise (issue 12.6): each kernel convolved with the sample's footprint (Lagae and
//! Drettakis 2011, ray differentials on the CPU), normalized by the unfiltered vertex
//! contrast, the LUT blurred by the variance the filter removed.

mod common;

use gabornorm::diff::{DiffReport, diff_images};
use gabornorm::lut::Lut;
use gabornorm::pipeline::{JobSettings, NoiseSettings, PreparedMesh, SpectrumChoice, prepare};
use gabornorm::progress::NoProgress;
use gabornorm::render::{Camera, CameraSpec, Lighting, RenderSettings};
use gabornorm::shading::Normalization;
use glam::{Vec2, Vec3};
use image::RgbImage;

const SIDE: u32 = 128;

/// Blue noise (the ring: every orientation aliases somewhere) on a unit plane, 100 cycles
/// across, seen from 0.2 above it towards its far edge: about 6 pixels a wavelength in the
/// near rows, many wavelengths a pixel at the far edge.
fn horizon() -> (PreparedMesh, JobSettings, Camera) {
    let job = JobSettings {
        noise: NoiseSettings {
            spectrum: SpectrumChoice::Ring,
            frequency: Some(100.0),
            ..NoiseSettings::default()
        },
        stationarity_wavelengths: 2.0,
        camera: CameraSpec::Orbit {
            yaw_deg: 0.0,
            pitch_deg: 25.0,
            fov_deg: 50.0,
        },
        render: RenderSettings {
            width: SIDE,
            height: SIDE,
            supersampling: 1,
            lighting: Lighting::Unlit,
            ..RenderSettings::default()
        },
        ..JobSettings::default()
    };
    let prepared = prepare(gabornorm::mesh::generate::plane(1.0, 8), &job).unwrap();
    let camera = prepared
        .camera(&job)
        .zoomed_panned(Vec3::ZERO, 3.0, Vec2::ZERO);
    (prepared, job, camera)
}

/// The rows `rows` of `image`.
fn band(image: &RgbImage, rows: std::ops::Range<u32>) -> RgbImage {
    image::imageops::crop_imm(image, 0, rows.start, image.width(), rows.len() as u32).to_image()
}

/// The first row below the horizon: the first whose pixels are not all background.
fn horizon_row(image: &RgbImage) -> u32 {
    let background = *image.get_pixel(0, 0);
    (0..image.height())
        .find(|&y| (0..image.width()).any(|x| *image.get_pixel(x, y) != background))
        .unwrap()
}

/// A plane receding to the horizon, one sample a pixel: filtered, it agrees with the 16 x 16
/// supersampled unfiltered reference where the unfiltered render aliases. Over the plane's
/// rows FLIP is 0.051 filtered and 0.109 unfiltered (limits: 0.06, and at most 0.6x the
/// unfiltered); in the far band (the 16 rows below the horizon, where a pixel spans several
/// wavelengths) 0.045 against 0.181 (limits 0.06 and above 0.12). By bands of 16 rows from
/// the horizon: 0.045 / 0.074 / 0.064 / 0.056 / 0.041 / 0.033 filtered, 0.181 / 0.227 / 0.133
/// / 0.070 / 0.040 / 0.041 unfiltered. The near rows' 0.03-0.04 is the point sampling of
/// detail a 1-sample render keeps whatever its filter; the middle bands, where the footprint
/// is one to three wavelengths long, carry the approximation of filtering the harmonic only
/// (the envelope is not widened). A wider Gaussian than the pixel box's variance (1/12) did
/// worse: 0.040 at 0.15, 0.048 at 0.25 (at 128^2, 8 x 8 reference, where 1/12 gave 0.037).
#[test]
fn a_filtered_horizon_matches_the_supersampled_reference() {
    let (prepared, mut job, camera) = horizon();
    let render = |job: &JobSettings| {
        prepared.render_rgb_through(&camera, job, Normalization::Vertex, &NoProgress)
    };
    let plain = render(&job);
    job.render.filter = true;
    let filtered = render(&job);
    job.render.filter = false;
    job.render.supersampling = 16;
    let reference = render(&job);
    let top = horizon_row(&reference);
    let compare = |image: &RgbImage, rows: std::ops::Range<u32>| -> DiffReport {
        diff_images(&band(&reference, rows.clone()), &band(image, rows))
            .unwrap()
            .0
    };
    let plane = top..SIDE;
    let far = top..top + 16;
    let (plain_all, filtered_all) = (compare(&plain, plane.clone()), compare(&filtered, plane));
    let (plain_far, filtered_far) = (compare(&plain, far.clone()), compare(&filtered, far));
    let dir = common::scratch("filtering");
    for (name, image) in [
        ("plain", &plain),
        ("filtered", &filtered),
        ("reference", &reference),
    ] {
        image.save(dir.join(format!("horizon-{name}.png"))).unwrap();
    }
    for start in (top..SIDE).step_by(16) {
        let rows = start..(start + 16).min(SIDE);
        println!(
            "rows {rows:?}: FLIP unfiltered {:.4}, filtered {:.4}",
            compare(&plain, rows.clone()).flip_mean,
            compare(&filtered, rows.clone()).flip_mean
        );
    }
    println!(
        "horizon at row {top}; FLIP over the plane: unfiltered {:.4}, filtered {:.4}; far band: \
         unfiltered {:.4}, filtered {:.4}",
        plain_all.flip_mean, filtered_all.flip_mean, plain_far.flip_mean, filtered_far.flip_mean
    );
    assert!(filtered_all.flip_mean < 0.06, "{filtered_all}");
    assert!(
        filtered_all.flip_mean < 0.6 * plain_all.flip_mean,
        "{filtered_all} vs {plain_all}"
    );
    assert!(filtered_far.flip_mean < 0.06, "{filtered_far}");
    assert!(plain_far.flip_mean > 0.12, "{plain_far}");
}

/// The LUT stays meaningful in the distance: with a hard black/white threshold LUT (a mask),
/// the far band of the filtered render has the mean colour of the supersampled reference
/// (sRGB 0.735: half the area white, averaged in linear light), not the LUT's middle entry
/// (0.5), where noise that is only faded to its mean would land. Measured: reference 0.731,
/// filtered 0.733 (limit 0.05 off).
#[test]
fn the_blurred_lut_keeps_the_distant_mean_colour() {
    let (prepared, mut job, camera) = horizon();
    job.lut = Lut::from_stops(&[(0.5, [0, 0, 0]), (0.5, [255, 255, 255])]).unwrap();
    let render = |job: &JobSettings| {
        prepared.render_rgb_through(&camera, job, Normalization::Vertex, &NoProgress)
    };
    job.render.filter = true;
    let filtered = render(&job);
    job.render.filter = false;
    job.render.supersampling = 16;
    let reference = render(&job);
    let top = horizon_row(&reference);
    let mean = |image: &RgbImage| {
        let b = band(image, top + 1..top + 9);
        b.pixels().map(|p| f64::from(p[0]) / 255.0).sum::<f64>() / f64::from(b.width() * b.height())
    };
    let (reference_mean, filtered_mean) = (mean(&reference), mean(&filtered));
    let middle = f64::from(job.lut.sample(0.5).x);
    println!(
        "far band mean sRGB: reference {reference_mean:.3}, filtered {filtered_mean:.3}, the \
         LUT's middle {middle:.3}"
    );
    assert!((filtered_mean - reference_mean).abs() < 0.05);
    assert!((middle - reference_mean).abs() > 0.15);
}

/// The filtered kernels at the noise level: a zero footprint gives the unfiltered noise
/// (within 2e-5; tangent and world tables); a footprint of length `D` along a bi-lobe's wave
/// vector keeps `A^2 = exp(-(pi^2 / 3) (f D)^2)` of the variance, and the `kept_variance`
/// the evaluator reports (the mean of `A^2` over 16 table frequencies) is that share: the
/// filtered variance over 20,000 points and the reported share each within 5 % of `A^2` at
/// `f D` = 0.25, 0.5 and 0.8 (equal to 4 digits, the lobe being narrow). On a ring each
/// orientation keeps its own share: at `f D` = 0.5 and 1 the variance kept is 0.684 and
/// 0.335, the reported share 0.691 and 0.347, the circle's mean of `A^2` 0.691 and 0.347.
#[test]
fn filtered_kernels_keep_the_variance_they_report() {
    use gabornorm::noise::{Footprint, GaborNoise, ImpulseConfig, SurfacePoint};
    use gabornorm::spectrum::Spectrum;
    let frequency = 1.0 / 16.0;
    let table = |spectrum: Spectrum| spectrum.compile().unwrap();
    let bilobe = Spectrum::BiLobe {
        frequency,
        orientation: 0.0,
        width: 1.0 / 192.0,
    };
    let solid = Spectrum::Solid {
        frequency: Vec3::new(0.05, 0.03, -0.04),
        width: 1.0 / 96.0,
    };
    let points: Vec<SurfacePoint> = (0..20_000)
        .map(|i| {
            let p = Vec3::new((i % 200) as f32 * 5.3, 0.7, (i / 200) as f32 * 5.3);
            SurfacePoint::with_projected_tangent(p, Vec3::Y, Vec3::X)
        })
        .collect();
    for spectrum in [bilobe.clone(), solid] {
        let noise = GaborNoise::new(table(spectrum), ImpulseConfig::default()).unwrap();
        for p in points.iter().take(2000) {
            let f = noise.eval_surface_filtered(p, &Footprint::default());
            let plain = noise.eval_surface(p);
            // The filtered envelope is an `exp` of its own (2e-6 from the polynomial's).
            assert!(
                (f.sample.value - plain.value).abs() < 2e-5,
                "{f:?} vs {plain:?}"
            );
            assert!((f.sample.quadrature - plain.quadrature).abs() < 2e-5);
            assert_eq!(f.kept_variance, 1.0);
        }
    }
    let variance = |values: &[f32]| {
        values.iter().map(|&v| f64::from(v).powi(2)).sum::<f64>() / values.len() as f64
    };
    // The ring: each orientation attenuated by its own A, so the share kept is the mean of
    // A^2 over the circle, which the reported share estimates from table frequencies.
    let ring = Spectrum::Ring {
        frequency,
        width: 1.0 / 192.0,
    };
    let ring_noise = GaborNoise::new(table(ring), ImpulseConfig::default()).unwrap();
    let ring_plain: Vec<f32> = points
        .iter()
        .map(|p| ring_noise.eval_surface(p).value)
        .collect();
    for cycles in [0.5f32, 1.0] {
        let footprint = Footprint {
            dx: Vec3::X * (cycles / frequency),
            dy: Vec3::ZERO,
        };
        let filtered: Vec<_> = points
            .iter()
            .map(|p| ring_noise.eval_surface_filtered(p, &footprint))
            .collect();
        let expected = (0..3600)
            .map(|k| {
                let c = (k as f64 / 3600.0 * std::f64::consts::TAU).cos();
                (-(std::f64::consts::PI.powi(2) / 3.0) * f64::from(cycles * cycles) * c * c).exp()
            })
            .sum::<f64>()
            / 3600.0;
        let values: Vec<f32> = filtered.iter().map(|f| f.sample.value).collect();
        let ratio = variance(&values) / variance(&ring_plain);
        let reported = filtered
            .iter()
            .map(|f| f64::from(f.kept_variance))
            .sum::<f64>()
            / points.len() as f64;
        println!(
            "ring, f D = {cycles}: variance kept {ratio:.4}, reported {reported:.4}, mean A^2 \
             {expected:.4}"
        );
        assert!(
            (ratio / expected - 1.0).abs() < 0.05,
            "{ratio} vs {expected}"
        );
        assert!(
            (reported / expected - 1.0).abs() < 0.05,
            "{reported} vs {expected}"
        );
    }

    let noise = GaborNoise::new(table(bilobe), ImpulseConfig::default()).unwrap();
    let plain: Vec<f32> = points.iter().map(|p| noise.eval_surface(p).value).collect();
    for cycles in [0.25f32, 0.5, 0.8] {
        let footprint = Footprint {
            dx: Vec3::X * (cycles / frequency),
            dy: Vec3::ZERO,
        };
        let filtered: Vec<_> = points
            .iter()
            .map(|p| noise.eval_surface_filtered(p, &footprint))
            .collect();
        let expected = f64::from((-(std::f32::consts::PI.powi(2) / 3.0) * cycles * cycles).exp());
        let values: Vec<f32> = filtered.iter().map(|f| f.sample.value).collect();
        let ratio = variance(&values) / variance(&plain);
        let reported = filtered
            .iter()
            .map(|f| f64::from(f.kept_variance))
            .sum::<f64>()
            / points.len() as f64;
        println!(
            "f D = {cycles}: variance kept {ratio:.4}, reported {reported:.4}, A^2 {expected:.4}"
        );
        assert!(
            (ratio / expected - 1.0).abs() < 0.05,
            "{ratio} vs {expected}"
        );
        assert!(
            (reported / expected - 1.0).abs() < 0.05,
            "{reported} vs {expected}"
        );
    }
}

/// The GPU filters as the CPU does: the horizon plane filtered on the GPU (screen derivatives
/// for the footprint, the LUT stack as a 256 x 64 texture) against the CPU's filtered render
/// (ray differentials), over the plane's rows: FLIP 0.0091, |d| mean 0.37/255, max 3/255
/// (limits 0.012, 0.75/255, 4/255). Unfiltered, the same pair is 0.0002 apart: what filtering
/// adds is the footprint's finite difference, one-sided within each 2x2 quad on the GPU
/// (`dpdx`), towards the next pixel on the CPU, which differ by the footprint's change over a
/// pixel (large near the horizon). Filtered CPU against unfiltered GPU: 0.107.
#[test]
fn the_gpu_filters_as_the_cpu_does() {
    use gabornorm::gpu::{GpuMode, GpuRenderer};
    let Some(context) = common::gpu() else { return };
    let (prepared, mut job, camera) = horizon();
    let renderer = GpuRenderer::new(context, &prepared).unwrap();
    let mut pair = |filter: bool| {
        job.render.filter = filter;
        let cpu = prepared.render_rgb_through(&camera, &job, Normalization::Vertex, &NoProgress);
        let gpu = renderer
            .render_through(&camera, &job, GpuMode::Cached)
            .unwrap();
        (cpu, gpu)
    };
    let (cpu, gpu) = pair(true);
    let (cpu_plain, gpu_plain) = pair(false);
    let top = horizon_row(&cpu);
    let plane = |image: &RgbImage| band(image, top..SIDE);
    let (filtered, _) = diff_images(&plane(&cpu), &plane(&gpu)).unwrap();
    let (unfiltered, _) = diff_images(&plane(&cpu_plain), &plane(&gpu_plain)).unwrap();
    let (apart, _) = diff_images(&plane(&cpu), &plane(&gpu_plain)).unwrap();
    println!(
        "GPU vs CPU filtered: {filtered}; unfiltered: {unfiltered}; filtered CPU vs unfiltered \
         GPU: FLIP {:.4}",
        apart.flip_mean
    );
    assert!(unfiltered.flip_mean < 0.002, "{unfiltered}");
    assert!(filtered.flip_mean < 0.012, "{filtered}");
    assert!(filtered.mean_abs <= 0.75 / 255.0, "{filtered}");
    assert!(filtered.max_abs <= 4.0 / 255.0, "{filtered}");
    assert!(apart.flip_mean > 0.05, "{apart}");
}
