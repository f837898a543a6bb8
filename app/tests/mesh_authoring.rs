//! The paper's authoring on meshes (issue 12): a contrast map (controlled variance, seed
//! Fig. 4 middle and 16a) is followed on the boot, on the CPU and on the GPU alike; the
//! phase and intensity outputs have the distributions they promise, and the WGSL outputs
//! equal the CPU's point by point.

mod common;

use common::{gpu, root};
use gabornorm::diff::diff_images;
use gabornorm::gpu::{GpuMode, GpuRenderer};
use gabornorm::maps::{FrequencyMap, OrientationMap, VertexMap};
use gabornorm::mesh::TangentField;
use gabornorm::mesh::{Mesh, VertexAttribute};
use gabornorm::pipeline::{JobSettings, PreparedMesh, prepare};
use gabornorm::render::MaskedField;
use gabornorm::shading::Normalization;

/// The demo boot with `_MAP`: 0.2 at the toe, 1 at the top of the shaft, a smooth ramp
/// along the boot's longest axis (several stationarity scales long).
fn boot_with_map() -> Mesh {
    let mut mesh = Mesh::load(&root().join("meshes/boot.obj")).unwrap();
    let (lo, hi) = mesh.bounds();
    let extent = hi - lo;
    let axis = extent.max_position();
    let values = mesh
        .positions
        .iter()
        .map(|p| {
            let t = ((p[axis] - lo[axis]) / extent[axis]).clamp(0.0, 1.0);
            0.2 + 0.8 * t * t * (3.0 - 2.0 * t)
        })
        .collect();
    mesh.attributes.push(VertexAttribute {
        name: "_MAP".into(),
        components: 1,
        values,
    });
    mesh
}

fn job(side: u32) -> JobSettings {
    let mut job = gabornorm_cli::demo::demo_scenes(side, 1).remove(0).job;
    job.contrast_map = Some(VertexMap::Attribute("_MAP".into()));
    job
}

/// Per tile of `tile` x `tile` pixels fully on the mesh: (std of `field`, mean of `map`).
fn tiles(field: &MaskedField, map: &MaskedField, tile: usize) -> Vec<(f64, f64)> {
    let (w, h) = (field.field.width, field.field.height);
    let mut out = Vec::new();
    for ty in (0..h - tile + 1).step_by(tile) {
        for tx in (0..w - tile + 1).step_by(tile) {
            let pixels: Vec<usize> = (ty..ty + tile)
                .flat_map(|y| (tx..tx + tile).map(move |x| y * w + x))
                .collect();
            if !pixels.iter().all(|&i| field.covered[i]) {
                continue;
            }
            let n = pixels.len() as f64;
            let mean = pixels
                .iter()
                .map(|&i| f64::from(field.field.data[i]))
                .sum::<f64>()
                / n;
            let var = pixels
                .iter()
                .map(|&i| (f64::from(field.field.data[i]) - mean).powi(2))
                .sum::<f64>()
                / n;
            let m = pixels
                .iter()
                .map(|&i| f64::from(map.field.data[i]))
                .sum::<f64>()
                / n;
            out.push((var.sqrt(), m));
        }
    }
    out
}

fn cv(values: &[f64]) -> f64 {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    var.sqrt() / mean
}

/// The map rendered as a field (the interpolated vertex values), same view.
fn map_field(prepared: &PreparedMesh, job: &JobSettings) -> MaskedField {
    let map = prepared.shaded.contrast_map.as_ref().unwrap();
    gabornorm::render::render_scalar_with(
        &prepared.scene,
        &prepared.camera(job),
        job.render.width,
        job.render.height,
        || (),
        |_, hit| hit.interpolate_scalar(map),
    )
}

/// The local standard deviation of the normalized noise follows the map: over the 20 x 20
/// pixel tiles of a 320^2 render that lie on the boot (33, the map 0.39 to 1 over them),
/// std / map has a CV of 0.050 (limit 0.1), where the std alone varies with the map (CV
/// 0.31, required above 0.25) and the raw noise times the map follows it less than half as
/// well (CV 0.14: the boot's contrast oscillations remain).
#[test]
fn a_contrast_map_is_followed_on_the_boot() {
    let job = job(320);
    let prepared = prepare(boot_with_map(), &job).unwrap();
    let map = map_field(&prepared, &job);
    let normalized = prepared.render_unit_field(&job, Normalization::Vertex);
    let raw = prepared.render_unit_field(&job, Normalization::None);
    let stats = |field: &MaskedField| {
        let tiles = tiles(field, &map, 20);
        let ratio: Vec<f64> = tiles.iter().map(|(s, m)| s / m).collect();
        let std: Vec<f64> = tiles.iter().map(|(s, _)| *s).collect();
        (tiles.len(), cv(&ratio), cv(&std))
    };
    let (count, normalized_ratio, normalized_std) = stats(&normalized);
    let (_, raw_ratio, _) = stats(&raw);
    let maps: Vec<f64> = tiles(&normalized, &map, 20).iter().map(|t| t.1).collect();
    println!(
        "{count} tiles, map {:.2}..{:.2}: CV of std/map {normalized_ratio:.3} normalized, \
         {raw_ratio:.3} raw; CV of std alone {normalized_std:.3}",
        maps.iter().copied().fold(f64::INFINITY, f64::min),
        maps.iter().copied().fold(0.0, f64::max),
    );
    assert!(count >= 25, "{count} tiles");
    assert!(normalized_ratio < 0.1, "std / map CV {normalized_ratio}");
    assert!(
        normalized_std > 0.25,
        "the map changes the std: {normalized_std}"
    );
    assert!(raw_ratio > 2.0 * normalized_ratio, "raw {raw_ratio}");
}

/// A missing map attribute or a texture map on a mesh without UVs is one error naming it,
/// before any work.
#[test]
fn a_map_the_mesh_cannot_provide_is_an_error() {
    let mut job = job(64);
    job.contrast_map = Some(VertexMap::Attribute("_ABSENT".into()));
    let Err(e) = prepare(boot_with_map(), &job) else {
        panic!("a missing attribute prepared")
    };
    assert!(
        e.to_string().contains("_ABSENT") && e.to_string().contains("_MAP"),
        "{e}"
    );
    let mut bare = gabornorm::mesh::generate::sphere(1.0, 2);
    bare.uvs = None;
    job.contrast_map = Some(VertexMap::Texture {
        name: "map.png".into(),
        image: std::sync::Arc::new(gabornorm::field::Field::zeros(2, 2)),
    });
    let Err(e) = prepare(bare, &job) else {
        panic!("a texture map without UVs prepared")
    };
    assert!(e.to_string().contains("map.png"), "{e}");
}

/// The GPU applies the map as the CPU does (the same interpolated factor on the same
/// normalized value): the one-sample GPU-vs-CPU bound of `tests/gpu_render.rs`, FLIP mean
/// 0.005; without the map on the GPU the difference is well beyond it.
#[test]
fn the_gpu_applies_the_contrast_map_as_the_cpu() {
    let Some(context) = gpu() else { return };
    let mut job = job(192);
    job.render.supersampling = 1;
    let mut prepared = prepare(boot_with_map(), &job).unwrap();
    let cpu = prepared.render_rgb(&job, Normalization::Vertex);
    let renderer = GpuRenderer::new(context, &prepared).unwrap();
    let gpu_image = renderer.render(&job, GpuMode::Cached).unwrap();
    let (report, _) = diff_images(&cpu, &gpu_image).unwrap();
    prepared.shaded.contrast_map = None;
    let unmapped = GpuRenderer::new(context, &prepared).unwrap();
    let without = unmapped.render(&job, GpuMode::Cached).unwrap();
    let (apart, _) = diff_images(&cpu, &without).unwrap();
    println!(
        "GPU vs CPU with the map: {report}; GPU without the map: FLIP {:.4}",
        apart.flip_mean
    );
    assert!(report.flip_mean <= 0.005, "{report}");
    assert!(
        apart.flip_mean > 2.0 * report.flip_mean.max(0.005),
        "{apart}"
    );
}

/// Outputs (issue 12.5). `unit` values of a field, where covered.
fn covered_values(field: &MaskedField) -> Vec<f64> {
    field
        .field
        .data
        .iter()
        .zip(&field.covered)
        .filter(|(_, c)| **c)
        .map(|(v, _)| f64::from(*v))
        .collect()
}

/// The phase is uniform on [-pi, pi): on the plane (bi-lobe noise, 10 pixels a wavelength,
/// 256^2 pixels, about 650 independent wavelength cells), the sawtooth output read back as
/// a phase fills 8 equal bins within 15 % of 1/8 each; the square profile has mean 0
/// within 0.05. The intensity's mean matches the Rayleigh value: |n_c| / C has mean
/// sqrt(pi/2) = 1.2533 within 3 % normalized, and |n_c| / sigma within 5 % raw (the
/// plane's raw contrast varies around sigma).
#[test]
fn phase_is_uniform_and_intensity_has_the_rayleigh_mean() {
    use gabornorm::shading::{NoiseOutput, PhaseProfile, RAYLEIGH_MEAN, RAYLEIGH_STD};
    let mut job = common::plane_job(3, 1);
    let prepared = prepare(gabornorm::mesh::generate::plane(1.0, 64), &job).unwrap();
    job.tone.output = NoiseOutput::Phase(PhaseProfile::Sawtooth);
    let phases: Vec<f64> = covered_values(&prepared.render_unit_field(&job, Normalization::Vertex))
        .iter()
        .map(|u| u * std::f64::consts::PI / 3f64.sqrt())
        .collect();
    let mut bins = [0usize; 8];
    for phi in &phases {
        let k = ((phi + std::f64::consts::PI) / (2.0 * std::f64::consts::PI) * 8.0) as usize;
        bins[k.min(7)] += 1;
    }
    let shares: Vec<f64> = bins
        .iter()
        .map(|&b| b as f64 / phases.len() as f64)
        .collect();
    println!(
        "phase bins (share of {} pixels): {shares:.4?}",
        phases.len()
    );
    assert!(
        phases
            .iter()
            .all(|p| p.abs() <= std::f64::consts::PI + 1e-4)
    );
    for share in &shares {
        assert!((share - 0.125).abs() < 0.15 * 0.125, "{shares:?}");
    }
    job.tone.output = NoiseOutput::Phase(PhaseProfile::Square);
    let square = covered_values(&prepared.render_unit_field(&job, Normalization::Vertex));
    let mean = square.iter().sum::<f64>() / square.len() as f64;
    assert!(
        square.iter().all(|v| v.abs() == 1.0) && mean.abs() < 0.05,
        "square mean {mean}"
    );

    job.tone.output = NoiseOutput::Intensity;
    for (normalization, limit) in [(Normalization::Vertex, 0.03), (Normalization::None, 0.05)] {
        let units = covered_values(&prepared.render_unit_field(&job, normalization));
        let modulus: Vec<f64> = units
            .iter()
            .map(|u| u * f64::from(RAYLEIGH_STD) + f64::from(RAYLEIGH_MEAN))
            .collect();
        let mean = modulus.iter().sum::<f64>() / modulus.len() as f64;
        println!(
            "intensity {normalization:?}: mean |n_c| / C {mean:.4} (Rayleigh {RAYLEIGH_MEAN:.4})"
        );
        assert!(
            modulus.iter().all(|m| *m >= -1e-4),
            "a modulus is not negative"
        );
        assert!(
            (mean / f64::from(RAYLEIGH_MEAN) - 1.0).abs() < limit,
            "{normalization:?}: mean {mean}"
        );
    }
}

/// The phase output's contrast is constant by construction: on the raw boot (no
/// normalization), the local std of the phase (sine profile) varies across 20 x 20 tiles
/// less than half as much as the raw value's, whose contrast oscillates.
#[test]
fn the_phase_output_has_constant_contrast_without_normalization() {
    use gabornorm::shading::{NoiseOutput, PhaseProfile};
    let mut job = gabornorm_cli::demo::demo_scenes(256, 1).remove(0).job;
    let prepared = prepare(Mesh::load(&root().join("meshes/boot.obj")).unwrap(), &job).unwrap();
    let value = prepared.render_unit_field(&job, Normalization::None);
    job.tone.output = NoiseOutput::Phase(PhaseProfile::Sine);
    let phase = prepared.render_unit_field(&job, Normalization::None);
    let local = |field: &MaskedField| {
        let stds: Vec<f64> = tiles(field, field, 16).iter().map(|t| t.0).collect();
        cv(&stds)
    };
    let (value_cv, phase_cv) = (local(&value), local(&phase));
    println!("raw boot, CV of the local std: value {value_cv:.3}, phase {phase_cv:.3}");
    assert!(
        phase_cv < 0.5 * value_cv,
        "phase {phase_cv} vs value {value_cv}"
    );
}

/// WGSL `output_value` equals `shading::output_value` point by point, for every output and
/// with and without a contrast, on 4,096 samples (value and quadrature in [-3, 3] sigma, a
/// few exact zeros). Tolerances from Vulkan's precision rules (WGSL defers to them): atan2
/// within 4096 ulp (1e-3 rad at pi), sin within 2^-11 absolute, so the sine profile within
/// sqrt(2) (2^-11 + 1e-3) = 2.1e-3 and the sawtooth within sqrt(3) 1e-3 / pi = 5.5e-4; the
/// value and the intensity (a sqrt and a division, 1 and 2.5 ulp) within 1e-5 relative; the
/// square profile exactly, except within 1e-3 rad of a sign change.
#[test]
fn outputs_match_between_gpu_and_cpu_point_by_point() {
    use gabornorm::gpu::GpuNoise;
    use gabornorm::noise::NoiseSample;
    use gabornorm::shading::{NoiseOutput, PhaseProfile, ToneParams, output_value};
    let Some(context) = gpu() else { return };
    let configured = gabornorm::pipeline::configure(
        gabornorm::mesh::generate::plane(1.0, 4),
        &JobSettings::default(),
    )
    .unwrap();
    let sigma = configured.shaded.sigma;
    let mut gpu_noise = GpuNoise::new(context, &configured.shaded.noise).unwrap();
    let mut state = 12345u32;
    let mut next = || {
        state = gabornorm::hash::pcg(state);
        gabornorm::hash::unit_float(state) * 6.0 - 3.0
    };
    let mut samples: Vec<(NoiseSample, Option<f32>)> = (0..4096)
        .map(|i| {
            let sample = NoiseSample {
                value: next() * sigma,
                quadrature: next() * sigma,
            };
            let contrast = (i % 2 == 0).then(|| (0.5 + 0.25 * next().abs()) * sigma);
            (sample, contrast)
        })
        .collect();
    samples[0].0 = NoiseSample {
        value: 0.0,
        quadrature: 0.0,
    };
    samples[1].0.quadrature = 0.0;
    let outputs = [
        (NoiseOutput::Value, 1e-5, true),
        (NoiseOutput::Phase(PhaseProfile::Sine), 2.1e-3, false),
        (NoiseOutput::Phase(PhaseProfile::Sawtooth), 5.5e-4, false),
        (NoiseOutput::Phase(PhaseProfile::Square), 0.0, false),
        (NoiseOutput::Intensity, 1e-5, true),
    ];
    for (output, bound, relative) in outputs {
        let tone = ToneParams {
            output,
            ..ToneParams::default()
        };
        gpu_noise.set_tone(&tone, Normalization::Vertex);
        let gpu_values = gpu_noise.eval_output(&samples).unwrap();
        let mut worst = 0.0f32;
        for ((sample, contrast), g) in samples.iter().zip(&gpu_values) {
            let c = output_value(*sample, *contrast, sigma, tone.min_contrast, output);
            let phase = sample.quadrature.atan2(sample.value);
            if output == NoiseOutput::Phase(PhaseProfile::Square)
                && (phase.abs() < 1e-3 || (phase.abs() - std::f32::consts::PI).abs() < 1e-3)
            {
                continue;
            }
            let error = (g - c).abs() / if relative { c.abs().max(1.0) } else { 1.0 };
            worst = worst.max(error);
        }
        println!("{output:?}: largest GPU-CPU difference {worst:.2e} (bound {bound:.1e})");
        assert!(worst <= bound, "{output:?}: {worst}");
    }
}

/// Fig. 11's figures of a raw and a normalized field, measured as the image-space test
/// `normalized_spots_are_even` measures them, over the pixels where `inside` holds: each
/// field standardized there and thresholded at 1.4 std; the spot-area CV of the spots
/// `counted` keeps (by centroid); the share of the raw field's positive strict local maxima
/// (9 x 9 pixels, all inside) that no spot pixel comes within 3 pixels of. Returns
/// `[(area CV, missed share); 2]`, raw then normalized.
fn spot_figures(
    raw: &gabornorm::field::Field,
    normalized: &gabornorm::field::Field,
    inside: &dyn Fn(usize, usize) -> bool,
    counted: &dyn Fn(glam::Vec2) -> bool,
) -> [(f64, f64); 2] {
    use gabornorm::authoring::{find_spots, local_maxima, spot_stats};
    use gabornorm::field::Field;
    const THRESHOLD: f64 = 1.4;
    let (w, h) = (raw.width, raw.height);
    // Outside pixels as +inf: no maximum next to them survives.
    let walled = Field::from_fn(w, h, |x, y| match inside(x, y) {
        true => raw.get(x, y),
        false => f32::INFINITY,
    });
    let maxima: Vec<(usize, usize)> = local_maxima(&walled, 4)
        .into_iter()
        .filter(|&(x, y, v)| inside(x, y) && v > 0.0)
        .map(|(x, y, _)| (x, y))
        .collect();
    [raw, normalized].map(|field| {
        let values: Vec<f64> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| inside(x, y))
            .map(|(x, y)| f64::from(field.get(x, y)))
            .collect();
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        let std =
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64).sqrt();
        let mask = Field::from_fn(w, h, |x, y| match inside(x, y) {
            false => f32::NAN,
            true => f32::from(u8::from(
                (f64::from(field.get(x, y)) - mean) / std > THRESHOLD,
            )),
        });
        let spots: Vec<_> = find_spots(&mask, 0.5)
            .into_iter()
            .filter(|s| counted(s.centroid))
            .collect();
        let covered = |x: usize, y: usize| {
            (-3i64..=3).any(|dy| {
                (-3i64..=3).any(|dx| {
                    let xx = (x as i64 + dx).rem_euclid(w as i64) as usize;
                    let yy = (y as i64 + dy).rem_euclid(h as i64) as usize;
                    mask.get(xx, yy) == 1.0
                })
            })
        };
        let missed = maxima.iter().filter(|&&(x, y)| !covered(x, y)).count();
        (
            spot_stats(&spots, w, h).area_cv,
            missed as f64 / maxima.len() as f64,
        )
    })
}

/// Spots and peaks on meshes (issue 12.4, seed Fig. 11): ring noise totally normalized
/// (`L` = 0.35 wavelengths, about the spot size, so that every peak reaches about the same
/// height; squared estimator, the default 5 contrast passes), on the hat's brim seen from
/// the top at the image-space test's 16 pixels a wavelength, measured by [`spot_figures`]
/// over three seeds, against image-space blue noise (256^2, the same seeds, ring and `L`)
/// normalized in quality mode and in one simple pass, measured the same way in the same run.
///
/// Measured (area CV, missed peaks): hat raw 0.725, 30.3 %; hat normalized 0.374, 1.0 %;
/// image raw 0.601, 26.2 %; image quality 0.356, 1.2 %; image single pass 0.414, 7.0 %.
/// At `L` = 0.3 (the image-space test's): hat 0.421, 0.0 %; image quality 0.346, 0.5 %
/// (the mesh's contrast passes flatten more at a window below the spot size). The envelope
/// estimator gives 0.536 at 0.35: total normalization needs the squared one.
#[test]
fn normalized_ring_noise_gives_even_spots_on_the_hat() {
    use gabornorm::authoring::{SpotsConfig, blue_noise_spots};
    use gabornorm::contrast::Estimator;
    use gabornorm::fourier::RenormMode;
    use gabornorm::pipeline::SpectrumChoice;
    const SEEDS: u32 = 3;
    const SIDE: u32 = 512;
    const WAVELENGTH_PX: f32 = 16.0;
    const STATIONARITY: f32 = 0.35;
    // The mean over seeds of each (area CV, missed) pair.
    let mean = |figures: &[[(f64, f64); 2]]| {
        let n = figures.len() as f64;
        [0, 1].map(|k| {
            figures.iter().fold((0.0, 0.0), |(cv, missed), f| {
                (cv + f[k].0 / n, missed + f[k].1 / n)
            })
        })
    };
    let loaded = Mesh::load(&root().join("meshes/hat.obj")).unwrap();
    let (lo, hi) = loaded.bounds();
    let mut hat = Vec::new();
    for seed in 1..=SEEDS {
        let mut job = gabornorm_cli::demo::demo_scenes(SIDE, 1).remove(1).job;
        job.camera = gabornorm::render::CameraSpec::Top;
        job.noise.spectrum = SpectrumChoice::Ring;
        job.noise.impulses.seed = seed;
        job.stationarity_wavelengths = STATIONARITY;
        job.estimator = Estimator::Squared;
        // The top view's pixel (the larger of the x and z extents over the side).
        let pixel = (hi.x - lo.x).max(hi.z - lo.z) / SIDE as f32;
        job.noise.frequency = Some(1.0 / (WAVELENGTH_PX * pixel));
        let prepared = prepare(loaded.clone(), &job).unwrap();
        let raw = prepared.render_unit_field(&job, Normalization::None);
        let normalized = prepared.render_unit_field(&job, Normalization::Vertex);
        let w = raw.field.width;
        let half = w as f32 / 2.0;
        let radius = |x: f32, y: f32| (x - half).hypot(y - half) / half;
        // The brim: the flat annulus that faces the camera (the crown is seen at grazing
        // angles, where foreshortening, not the noise, sets the spots' areas). Spots within
        // half a wavelength of its edges are left out (the edges cut them).
        let brim = |x: usize, y: usize| {
            (0.66..0.92).contains(&radius(x as f32, y as f32)) && raw.covered[y * w + x]
        };
        let margin = 0.5 * WAVELENGTH_PX / half;
        let counted = |c: glam::Vec2| (0.66 + margin..0.92 - margin).contains(&radius(c.x, c.y));
        let figures = spot_figures(&raw.field, &normalized.field, &brim, &counted);
        println!("hat, seed {seed}: (area CV, missed) raw, normalized {figures:.3?}");
        hat.push(figures);
    }
    let mut image = Vec::new();
    for seed in 1..=SEEDS {
        for mode in [RenormMode::Simple, SpotsConfig::default().mode] {
            let config = SpotsConfig {
                seed,
                mode,
                frequency: 1.0 / WAVELENGTH_PX,
                stationarity_wavelengths: STATIONARITY,
                ..SpotsConfig::default()
            };
            let s = blue_noise_spots(256, 256, &config).unwrap();
            let figures = spot_figures(&s.raw, &s.normalized, &|_, _| true, &|_| true);
            println!("image, seed {seed}, {mode:?}: {figures:.3?}");
            image.push((mode == RenormMode::Simple, figures));
        }
    }
    let [hat_raw, hat_norm] = mean(&hat);
    let pick = |simple: bool| -> Vec<_> {
        image
            .iter()
            .filter(|m| m.0 == simple)
            .map(|m| m.1)
            .collect()
    };
    let [image_raw, image_simple] = mean(&pick(true));
    let [_, image_quality] = mean(&pick(false));
    println!(
        "mean over {SEEDS} seeds (area CV, missed): hat raw {hat_raw:.3?}, normalized \
         {hat_norm:.3?}; image raw {image_raw:.3?}, single pass {image_simple:.3?}, quality \
         {image_quality:.3?}"
    );
    // The image-space test's own criteria...
    assert!(hat_norm.0 < 0.75 * hat_raw.0, "{hat_norm:?} vs {hat_raw:?}");
    assert!(hat_norm.1 < 0.5 * hat_raw.1, "{hat_norm:?} vs {hat_raw:?}");
    // ...and its figures: the spot-area CV within 10 % of image-space quality mode's, and
    // below a single pass's; at most one point more missed peaks.
    assert!(
        hat_norm.0 < 1.1 * image_quality.0 && hat_norm.0 < image_simple.0,
        "{hat_norm:?} vs {image_quality:?}, {image_simple:?}"
    );
    assert!(
        hat_norm.1 <= image_quality.1 + 0.01,
        "{hat_norm:?} vs {image_quality:?}"
    );
}

/// Orientation fields (issue 12.2). The test plane (bi-lobe at 30 degrees, 10 pixels a
/// wavelength, top view) with `_ANGLE`: 0 on the left edge to 0.5 half turns (90 degrees) on
/// the right, a smooth ramp.
fn plane_with_angle() -> Mesh {
    common::plane_with_ramp("_ANGLE", 0.5)
}

fn oriented_job() -> JobSettings {
    let mut job = common::plane_job(1, JobSettings::default().iterations);
    job.orientation_map = Some(OrientationMap::Angle(VertexMap::Attribute("_ANGLE".into())));
    job
}

/// Per column of `tile`-pixel tiles: the dominant gradient orientation of `field` (the
/// stripes' wave vector; structure tensor over the column's tiles, radians in [0, pi)), one
/// value per tile.
fn tile_orientations(field: &gabornorm::field::Field, tile: usize) -> Vec<(usize, f64)> {
    let (w, h) = (field.width, field.height);
    let at = |x: usize, y: usize| f64::from(field.data[y * w + x]);
    let mut out = Vec::new();
    for ty in (1..h - tile).step_by(tile) {
        for tx in (1..w - tile).step_by(tile) {
            let (mut jxx, mut jxy, mut jyy) = (0.0, 0.0, 0.0);
            for y in ty..ty + tile {
                for x in tx..tx + tile {
                    let gx = 0.5 * (at(x + 1, y) - at(x - 1, y));
                    let gy = 0.5 * (at(x, y + 1) - at(x, y - 1));
                    jxx += gx * gx;
                    jxy += gx * gy;
                    jyy += gy * gy;
                }
            }
            let angle = 0.5 * (2.0 * jxy).atan2(jxx - jyy);
            out.push((tx + tile / 2, angle.rem_euclid(std::f64::consts::PI)));
        }
    }
    out
}

/// The distance between two orientations (period pi).
fn orientation_gap(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::PI);
    d.min(std::f64::consts::PI - d)
}

/// The rendered stripes follow the field: per 32-pixel tile of the 256^2 top view (49
/// tiles), the structure tensor's orientation against the field's (offset read off the left
/// column for the lobe's own 30 degrees and the image's handedness) has a mean error of 2.6
/// degrees (limit 5) across the 90 degree turn, and the right columns have turned 71 degrees
/// from the left (their field: 76 to 87). The normalized noise stays stationary where the
/// orientation varies: contrast CV 0.011 with the field, 0.023 on the unturned plane (limit
/// 1.3x that) and 0.075 raw (limit half of it).
#[test]
fn an_orientation_field_is_followed_and_stays_stationary() {
    let job = oriented_job();
    let prepared = prepare(plane_with_angle(), &job).unwrap();
    let normalized = prepared.render_unit_field(&job, Normalization::Vertex);
    let tile = 32;
    let measured = tile_orientations(&normalized.field, tile);
    let side = job.render.width as f64;
    let left: Vec<f64> = measured
        .iter()
        .filter(|(x, _)| *x == 1 + tile / 2)
        .map(|(_, a)| *a)
        .collect();
    // The image's y axis may run against the plane's: the field turns the way the lobe's
    // own 30 degrees appear. The left column sits at the field's turn there.
    let left_mean = left.iter().sum::<f64>() / left.len() as f64;
    let handed = if left_mean < std::f64::consts::FRAC_PI_2 {
        1.0
    } else {
        -1.0
    };
    let field_turn = |x: usize| 0.5 * std::f64::consts::PI * (x as f64 / side);
    let base = left_mean - handed * field_turn(1 + tile / 2);
    let errors: Vec<f64> = measured
        .iter()
        .map(|&(x, a)| orientation_gap(a, base + handed * field_turn(x)).to_degrees())
        .collect();
    let mean_error = errors.iter().sum::<f64>() / errors.len() as f64;
    let right_turn: Vec<f64> = measured
        .iter()
        .filter(|(x, _)| *x > 200)
        .map(|(_, a)| orientation_gap(*a, base).to_degrees())
        .collect();
    let right_turn = right_turn.iter().sum::<f64>() / right_turn.len() as f64;

    let l_px = prepared.contrast.stationarity * prepared.frame.scale as f32 * side as f32;
    let raw = prepared.render_unit_field(&job, Normalization::None);
    let cv_turned = gabornorm::analysis::contrast_cv(&normalized.field, l_px);
    let cv_raw = gabornorm::analysis::contrast_cv(&raw.field, l_px);
    let mut plain = job.clone();
    plain.orientation_map = None;
    let unturned = prepare(plane_with_angle(), &plain).unwrap();
    let cv_plain = gabornorm::analysis::contrast_cv(
        &unturned
            .render_unit_field(&plain, Normalization::Vertex)
            .field,
        l_px,
    );
    println!(
        "{} tiles: mean orientation error {mean_error:.2} deg (left column at {:.1} deg), \
         right columns turned {right_turn:.1} deg; contrast CV turned {cv_turned:.3}, \
         unturned {cv_plain:.3}, raw {cv_raw:.3}",
        errors.len(),
        base.to_degrees()
    );
    assert!(mean_error < 5.0, "mean orientation error {mean_error} deg");
    assert!(right_turn > 60.0, "the right edge turned {right_turn} deg");
    assert!(cv_turned < 1.3 * cv_plain, "CV {cv_turned} vs {cv_plain}");
    assert!(cv_turned < 0.5 * cv_raw, "CV {cv_turned} vs raw {cv_raw}");
}

/// The GPU renders the turned field as the CPU does: one sample per pixel, the noise differs
/// by the WGSL accuracy (~1e-3 of sigma, `tests/gpu_render.rs`), so pixels are within 3/255
/// (measured 2/255, mean 0.24/255) and FLIP is no worse than the unturned plane's own GPU vs
/// CPU (both 0.0064: this plane's 6-pixel stripes make FLIP see 1/255 steps; the boot's
/// 0.005 bound does not carry over). The unturned GPU render is far from the turned one. A
/// direction attribute along the turned tangents gives the angle map's field exactly, and a
/// missing or wrong-sized direction attribute is one error naming it.
#[test]
fn orientation_fields_agree_on_the_gpu_and_as_directions() {
    let mut job = oriented_job();
    job.render.width = 160;
    job.render.height = 160;
    job.render.supersampling = 1;
    let prepared = prepare(plane_with_angle(), &job).unwrap();

    // The same field as a direction attribute (in the plane, the turned x axis).
    let mut with_direction = plane_with_angle();
    let directions: Vec<f32> = {
        let angle = &with_direction.attributes[0].values;
        let turned = OrientationMap::Angle(VertexMap::Attribute("_ANGLE".into()))
            .resolve(&with_direction, &TangentField::Direction(glam::Vec3::X))
            .unwrap();
        assert_eq!(turned.len(), angle.len());
        turned.iter().flat_map(|d| d.to_array()).collect()
    };
    with_direction.attributes.push(VertexAttribute {
        name: "_FLOW".into(),
        components: 3,
        values: directions,
    });
    let mut direction_job = job.clone();
    direction_job.orientation_map = Some(OrientationMap::parse("direction:_FLOW").unwrap());
    let by_direction = prepare(with_direction.clone(), &direction_job).unwrap();
    let (a, b) = (
        prepared.render_rgb(&job, Normalization::Vertex),
        by_direction.render_rgb(&direction_job, Normalization::Vertex),
    );
    let (same, _) = diff_images(&a, &b).unwrap();
    println!("angle map vs direction attribute: {same}");
    assert!(same.flip_mean < 0.002, "{same}");

    for (spec, expect) in [
        ("direction:_NONE", "_NONE"),
        ("direction:_ANGLE", "components"),
    ] {
        let mut bad = job.clone();
        bad.orientation_map = Some(OrientationMap::parse(spec).unwrap());
        let Err(e) = prepare(with_direction.clone(), &bad) else {
            panic!("{spec} prepared")
        };
        assert!(e.to_string().contains(expect), "{spec}: {e}");
    }
    assert!(OrientationMap::parse("direction:").is_err());

    let Some(context) = gpu() else { return };
    let renderer = GpuRenderer::new(context, &prepared).unwrap();
    let gpu_image = renderer.render(&job, GpuMode::Cached).unwrap();
    let (report, _) = diff_images(&a, &gpu_image).unwrap();
    let mut plain = job.clone();
    plain.orientation_map = None;
    let unturned = prepare(plane_with_angle(), &plain).unwrap();
    let unturned_gpu = GpuRenderer::new(context, &unturned)
        .unwrap()
        .render(&plain, GpuMode::Cached)
        .unwrap();
    let (apart, _) = diff_images(&a, &unturned_gpu).unwrap();
    let plain_cpu = unturned.render_rgb(&plain, Normalization::Vertex);
    let (plain_pair, _) = diff_images(&plain_cpu, &unturned_gpu).unwrap();
    println!(
        "GPU vs CPU with the orientation field: {report}; without it: {plain_pair}; turned \
         CPU vs unturned GPU: FLIP {:.4}",
        apart.flip_mean
    );
    assert!(report.max_abs <= 3.0 / 255.0, "{report}");
    assert!(report.mean_abs <= 0.5 / 255.0, "{report}");
    assert!(
        report.flip_mean <= 1.2 * plain_pair.flip_mean.max(0.005),
        "{report} vs {plain_pair}"
    );
    assert!(apart.flip_mean > 0.05, "{apart}");
}

/// Frequency fields (issue 12.2). The test plane (bi-lobe at 30 degrees, 10 pixels a
/// wavelength) with `_SCALE`: 0 on the left edge to 1 on the right, so that the default range
/// scales the frequency from 1/2 to 2, by equal ratios per pixel (20 to 5 pixels a wavelength).
fn plane_with_scale() -> Mesh {
    common::plane_with_ramp("_SCALE", 1.0)
}

fn scaled_job() -> JobSettings {
    let mut job = common::plane_job(1, JobSettings::default().iterations);
    job.frequency_map = Some(
        FrequencyMap::new(
            VertexMap::Attribute("_SCALE".into()),
            FrequencyMap::DEFAULT_RANGE,
        )
        .unwrap(),
    );
    job
}

/// The local frequency of `field` (cycles per pixel) per `tile`-pixel tile, with the tile's
/// centre column: the rms frequency from the ratio of the gradient's energy to the value's,
/// `R = mean |grad n|^2 / mean n^2`, inverting the central difference's response to stripes
/// at `angle` (`R = sin^2(2 pi f cos a) + sin^2(2 pi f sin a)`), so that 5-pixel stripes are
/// not read 17 % too coarse.
fn tile_frequencies(field: &gabornorm::field::Field, tile: usize, angle: f64) -> Vec<(usize, f64)> {
    use std::f64::consts::TAU;
    let (w, h) = (field.width, field.height);
    let at = |x: usize, y: usize| f64::from(field.data[y * w + x]);
    let response =
        |f: f64| (TAU * f * angle.cos()).sin().powi(2) + (TAU * f * angle.sin()).sin().powi(2);
    let mut out = Vec::new();
    for ty in (1..h - tile).step_by(tile) {
        for tx in (1..w - tile).step_by(tile) {
            let (mut gradient, mut value) = (0.0, 0.0);
            for y in ty..ty + tile {
                for x in tx..tx + tile {
                    let gx = 0.5 * (at(x + 1, y) - at(x - 1, y));
                    let gy = 0.5 * (at(x, y + 1) - at(x, y - 1));
                    gradient += gx * gx + gy * gy;
                    value += at(x, y).powi(2);
                }
            }
            let ratio = gradient / value;
            // The response rises monotonically up to f = 0.25 / cos(a).
            let (mut lo, mut hi) = (0.0, 0.25 / angle.cos().max(angle.sin()));
            for _ in 0..50 {
                let mid = 0.5 * (lo + hi);
                if response(mid) < ratio {
                    lo = mid
                } else {
                    hi = mid
                }
            }
            out.push((tx + tile / 2, 0.5 * (lo + hi)));
        }
    }
    out
}

/// The rendered stripes follow the frequency field: per 32-pixel tile of the 256^2 top view
/// (49 tiles), the rms frequency against the field's. The lobes move and keep their width
/// (the envelope is unchanged), so a tile at scale `s` has the rms frequency
/// `sqrt((s f0)^2 + w^2)`, with the lobe's own width `w` read off the unscaled plane: the mean
/// error is 3.9 % (limit 7 %), and the right column's frequency is 2.48x the left's (field
/// 2.83x at the column centres, expected rms 2.61x, limit 10 % off). The normalized noise stays stationary where the
/// frequency varies: contrast CV 0.018 with the field, 0.023 unscaled (limit 1.3x that) and
/// 0.096 raw (limit half of it).
#[test]
fn a_frequency_field_is_followed_and_stays_stationary() {
    let job = scaled_job();
    let prepared = prepare(plane_with_scale(), &job).unwrap();
    let normalized = prepared.render_unit_field(&job, Normalization::Vertex);
    let (tile, angle) = (32, 30f64.to_radians());
    let side = job.render.width as f64;
    let measured = tile_frequencies(&normalized.field, tile, angle);

    let mut plain = job.clone();
    plain.frequency_map = None;
    let unscaled = prepare(plane_with_scale(), &plain).unwrap();
    let unscaled_field = unscaled.render_unit_field(&plain, Normalization::Vertex);
    let plain_rms = tile_frequencies(&unscaled_field.field, tile, angle);
    let plain_rms = plain_rms.iter().map(|p| p.1).sum::<f64>() / plain_rms.len() as f64;
    let f0 = 0.1; // `plane_job`: 10 pixels a wavelength
    let width2 = (plain_rms * plain_rms - f0 * f0).max(0.0);

    let field = scaled_job().frequency_map.unwrap();
    let expected = |x: usize| {
        let s = f64::from(field.scale(x as f32 / side as f32));
        ((s * f0).powi(2) + width2).sqrt()
    };
    let errors: Vec<f64> = measured
        .iter()
        .map(|&(x, f)| (f / expected(x) - 1.0).abs())
        .collect();
    let mean_error = errors.iter().sum::<f64>() / errors.len() as f64;
    let column = |x: usize| {
        let c: Vec<f64> = measured.iter().filter(|p| p.0 == x).map(|p| p.1).collect();
        c.iter().sum::<f64>() / c.len() as f64
    };
    let (left, right) = (1 + tile / 2, 1 + tile / 2 + 6 * tile);
    let spread = column(right) / column(left);
    let expected_spread = expected(right) / expected(left);

    let l_px = prepared.contrast.stationarity * prepared.frame.scale as f32 * side as f32;
    let raw = prepared.render_unit_field(&job, Normalization::None);
    let cv_scaled = gabornorm::analysis::contrast_cv(&normalized.field, l_px);
    let cv_raw = gabornorm::analysis::contrast_cv(&raw.field, l_px);
    let cv_plain = gabornorm::analysis::contrast_cv(&unscaled_field.field, l_px);
    println!(
        "{} tiles: mean rms-frequency error {:.1} % (unscaled plane {plain_rms:.4} cycles/px, \
         lobe width {:.4}); right / left column {spread:.2} (expected {expected_spread:.2}); \
         contrast CV scaled {cv_scaled:.3}, unscaled {cv_plain:.3}, raw {cv_raw:.3}",
        errors.len(),
        100.0 * mean_error,
        width2.sqrt()
    );
    assert!(mean_error < 0.07, "mean frequency error {mean_error}");
    assert!(
        (spread / expected_spread - 1.0).abs() < 0.1,
        "right / left {spread} vs {expected_spread}"
    );
    assert!(cv_scaled < 1.3 * cv_plain, "CV {cv_scaled} vs {cv_plain}");
    assert!(cv_scaled < 0.5 * cv_raw, "CV {cv_scaled} vs raw {cv_raw}");
}

/// The GPU renders the frequency field as the CPU does (tolerances as for the orientation
/// field: the same plane, the same WGSL accuracy), and a field that would leave the scales a
/// kernel supports, or reads a missing attribute, is one error naming it.
#[test]
fn frequency_fields_agree_on_the_gpu_and_fail_cleanly() {
    let mut job = scaled_job();
    job.render.width = 160;
    job.render.height = 160;
    job.render.supersampling = 1;
    let prepared = prepare(plane_with_scale(), &job).unwrap();
    let cpu_image = prepared.render_rgb(&job, Normalization::Vertex);

    let map = || VertexMap::Attribute("_SCALE".into());
    for range in [(0.1, 2.0), (0.5, 8.0), (f32::NAN, 1.0)] {
        let e = FrequencyMap::new(map(), range).unwrap_err().to_string();
        assert!(e.contains("[0.25, 4]"), "{range:?}: {e}");
    }
    let mut missing = job.clone();
    missing.frequency_map =
        Some(FrequencyMap::new(VertexMap::Attribute("_NONE".into()), (0.5, 2.0)).unwrap());
    let Err(e) = prepare(plane_with_scale(), &missing) else {
        panic!("a missing frequency attribute prepared")
    };
    assert!(e.to_string().contains("_NONE"), "{e}");

    let Some(context) = gpu() else { return };
    let gpu_image = GpuRenderer::new(context, &prepared)
        .unwrap()
        .render(&job, GpuMode::Cached)
        .unwrap();
    let (report, _) = diff_images(&cpu_image, &gpu_image).unwrap();
    let mut plain = job.clone();
    plain.frequency_map = None;
    let unscaled = prepare(plane_with_scale(), &plain).unwrap();
    let unscaled_gpu = GpuRenderer::new(context, &unscaled)
        .unwrap()
        .render(&plain, GpuMode::Cached)
        .unwrap();
    let (apart, _) = diff_images(&cpu_image, &unscaled_gpu).unwrap();
    let (plain_pair, _) = diff_images(
        &unscaled.render_rgb(&plain, Normalization::Vertex),
        &unscaled_gpu,
    )
    .unwrap();
    println!(
        "GPU vs CPU with the frequency field: {report}; without it: {plain_pair}; scaled CPU \
         vs unscaled GPU: FLIP {:.4}",
        apart.flip_mean
    );
    assert!(report.max_abs <= 3.0 / 255.0, "{report}");
    assert!(report.mean_abs <= 0.5 / 255.0, "{report}");
    assert!(
        report.flip_mean <= 1.2 * plain_pair.flip_mean.max(0.005),
        "{report} vs {plain_pair}"
    );
    assert!(apart.flip_mean > 0.05, "{apart}");
}
