//! The floor of the contrast normalization, measured as a new user would see it: default
//! settings, 512^2 unlit renders of curved and real meshes, and a stationarity measure
//! written here (not the crate's `analysis` module): the coefficient of variation of the
//! local standard deviation in a mask-normalized Gaussian window of 20 px, over the pixels
//! whose window lies almost wholly on the surface. Each mesh's default render is held
//! against the method's floor at its own wavelength in pixels: image-space noise of that
//! wavelength renormalized in quality mode (seed Fig. 10) with the same `L`, measured the
//! same way.
//!
//! `GABORNORM_CONVERGENCE_TABLE=1` also prints the CV after 1 to 16 passes on both windows.

mod common;

use gabornorm::contrast::Window;
use gabornorm::field::Field;
use gabornorm::fourier::{RenormConfig, renormalize, synthesize};
use gabornorm::mesh::{Mesh, generate};
use gabornorm::pipeline::{JobSettings, PreparedMesh, prepare};
use gabornorm::render::{CameraSpec, MaskedField, RenderSettings};
use gabornorm::shading::Normalization;
use gabornorm::spectrum::Spectrum;

/// Image side of the measured renders.
const SIDE: u32 = 512;
/// The measure's window, pixels (about 1.7 wavelengths at the default frequency).
const WINDOW_PX: f32 = 20.0;
/// A pixel is measured when this share of its window's weight lies on the surface.
const INTERIOR: f32 = 0.95;

/// Separable Gaussian blur of std `sigma` px with zeros outside the image (so that a blur
/// of the mask says how much of each window lies on the surface).
fn blur(data: &[f64], width: usize, height: usize, sigma: f32) -> Vec<f64> {
    let radius = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f64> = (-radius..=radius)
        .map(|i| (-(i * i) as f64 / (2.0 * f64::from(sigma).powi(2))).exp())
        .collect();
    let total: f64 = kernel.iter().sum();
    let kernel: Vec<f64> = kernel.iter().map(|k| k / total).collect();
    let pass = |input: &[f64], along_x: bool| -> Vec<f64> {
        let mut out = vec![0.0; input.len()];
        for y in 0..height as isize {
            for x in 0..width as isize {
                let mut sum = 0.0;
                for (j, k) in kernel.iter().enumerate() {
                    let d = j as isize - radius;
                    let (sx, sy) = if along_x { (x + d, y) } else { (x, y + d) };
                    if sx >= 0 && sy >= 0 && sx < width as isize && sy < height as isize {
                        sum += k * input[sy as usize * width + sx as usize];
                    }
                }
                out[y as usize * width + x as usize] = sum;
            }
        }
        out
    };
    pass(&pass(data, true), false)
}

/// The CV of the local standard deviation of `values` (covered where `mask`), window
/// `sigma` px, normalized by the mask's own blur, over the pixels whose window lies at
/// least [`INTERIOR`] on the surface.
fn local_std_cv(values: &[f32], mask: &[bool], width: usize, height: usize, sigma: f32) -> f64 {
    let m: Vec<f64> = mask.iter().map(|&c| f64::from(u8::from(c))).collect();
    let x: Vec<f64> = values
        .iter()
        .zip(mask)
        .map(|(&v, &c)| if c { f64::from(v) } else { 0.0 })
        .collect();
    let x2: Vec<f64> = x.iter().map(|v| v * v).collect();
    let (weight, first, second) = (
        blur(&m, width, height, sigma),
        blur(&x, width, height, sigma),
        blur(&x2, width, height, sigma),
    );
    let stds: Vec<f64> = (0..values.len())
        .filter(|&i| mask[i] && weight[i] >= f64::from(INTERIOR))
        .map(|i| {
            let mean = first[i] / weight[i];
            (second[i] / weight[i] - mean * mean).max(0.0).sqrt()
        })
        .collect();
    assert!(
        stds.len() > 5000,
        "only {} interior pixels to measure",
        stds.len()
    );
    let n = stds.len() as f64;
    let mean = stds.iter().sum::<f64>() / n;
    let var = stds.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / n;
    var.sqrt() / mean
}

fn field_cv(field: &MaskedField) -> f64 {
    local_std_cv(
        &field.field.data,
        &field.covered,
        field.field.width,
        field.field.height,
        WINDOW_PX,
    )
}

/// A measured mesh: its name, the mesh, and the camera of its default render.
struct Case {
    name: &'static str,
    mesh: Mesh,
    camera: CameraSpec,
    /// The frequency, cycles per unit, where the default's would not give the orbit views'
    /// wavelength in pixels.
    frequency: Option<f32>,
}

fn cases() -> Vec<Case> {
    let load = |rel: &str| Mesh::load(&common::data(rel)).unwrap();
    let orbit = CameraSpec::default();
    vec![
        Case {
            name: "plane",
            mesh: generate::plane(1.0, 128),
            camera: CameraSpec::Top,
            // Seen from the top the plane fills the image: 44 cycles across it give the
            // 11.6 px wavelength of the orbit views (the default's 28 give 18 px, and the
            // measure's window would be 1.1 wavelengths).
            frequency: Some(44.0),
        },
        Case {
            name: "sphere",
            mesh: generate::sphere(1.0, 4),
            camera: orbit,
            frequency: None,
        },
        Case {
            name: "boot",
            mesh: load("real/boot.obj"),
            camera: orbit,
            frequency: None,
        },
        Case {
            name: "hat",
            mesh: load("real/fedora_hat.obj"),
            camera: orbit,
            frequency: None,
        },
        Case {
            name: "bunny",
            mesh: load("real/bunny_small.obj"),
            camera: orbit,
            frequency: None,
        },
        Case {
            name: "suzanne",
            mesh: load("real/suzanne.obj"),
            camera: orbit,
            frequency: None,
        },
    ]
}

fn job(case: &Case, window: Window, iterations: u32) -> JobSettings {
    let mut job = JobSettings {
        window,
        iterations,
        camera: case.camera,
        render: RenderSettings {
            width: SIDE,
            height: SIDE,
            ..RenderSettings::default()
        },
        ..JobSettings::default()
    };
    job.noise.frequency = case.frequency;
    job
}

/// The dominant wavelength in pixels at the point the camera looks at (the mesh's centre).
fn wavelength_px(prepared: &PreparedMesh, job: &JobSettings) -> f32 {
    let camera = prepared.camera(job);
    let wavelength = 1.0 / prepared.shaded.noise.table().mean_frequency();
    let centre = glam::Vec3::ZERO;
    let towards = (centre - camera.position()).normalize();
    let across = towards.cross(glam::Vec3::Y).normalize_or(glam::Vec3::X);
    let a = camera.project(centre).unwrap();
    let b = camera.project(centre + across * wavelength).unwrap();
    a.distance(b)
}

/// The floor at wavelength `wavelength_px`: image-space bi-lobe noise (the default
/// spectrum) renormalized in quality mode at the measure's own window, mean over seeds.
fn floor_cv(wavelength_px: f32) -> f64 {
    let n = SIDE as usize;
    let f0 = 1.0 / wavelength_px;
    let spectrum = Spectrum::BiLobe {
        frequency: f0,
        orientation: 0.5,
        width: gabornorm::defaults::LOBE_WIDTH * f0,
    };
    let config = RenormConfig {
        diagnostics: false,
        ..RenormConfig::new(WINDOW_PX)
    };
    let seeds = 1..=3;
    let total: f64 = seeds
        .clone()
        .map(|seed| {
            let image: Field = synthesize(&spectrum, n, n, seed).unwrap();
            let out = renormalize(&image, &spectrum, &config).unwrap().image;
            local_std_cv(&out.data, &vec![true; n * n], n, n, WINDOW_PX)
        })
        .sum();
    total / seeds.count() as f64
}

#[test]
fn default_normalization_reaches_the_floor_on_every_mesh() {
    let table = std::env::var("GABORNORM_CONVERGENCE_TABLE").unwrap_or_default();
    let only = std::env::var("GABORNORM_CONVERGENCE_ONLY").unwrap_or_default();
    let defaults = JobSettings::default();
    let mut failures = Vec::new();
    for case in cases() {
        if !only.is_empty() && !only.split(',').any(|n| n == case.name) {
            continue;
        }
        let default_job = job(&case, defaults.window, defaults.iterations);
        let prepared = prepare(case.mesh.clone(), &default_job).unwrap();
        let raw = field_cv(&prepared.render_unit_field(&default_job, Normalization::None));
        let normalized = field_cv(&prepared.render_unit_field(&default_job, Normalization::Vertex));
        let lambda = wavelength_px(&prepared, &default_job);
        let floor = floor_cv(lambda);
        println!(
            "{}: wavelength {lambda:.1} px; raw CV {raw:.4}, default ({} passes) {normalized:.4} \
             ({:.2}x raw), floor {floor:.4}: {:+.0} %",
            case.name,
            defaults.iterations,
            normalized / raw,
            100.0 * (normalized / floor - 1.0)
        );
        if normalized > 1.25 * floor {
            failures.push(format!(
                "{}: {normalized:.4} vs floor {floor:.4}",
                case.name
            ));
        }
        for (window_name, window) in [("surface", Window::default()), ("tangent", Window::Tangent)]
        {
            if !(table == "1" || table == window_name) {
                continue;
            }
            {
                let row: Vec<String> = [1, 2, 3, 4, 5, 8, 10, 16]
                    .iter()
                    .map(|&passes| {
                        let job = job(&case, window, passes);
                        let prepared = prepare(case.mesh.clone(), &job).unwrap();
                        let cv = field_cv(&prepared.render_unit_field(&job, Normalization::Vertex));
                        format!("{passes}:{cv:.4}")
                    })
                    .collect();
                println!("  {} {window_name}: {}", case.name, row.join(" "));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "more than 25 % above the floor: {}",
        failures.join("; ")
    );
}

/// The radial profile of the power spectrum of `field`, standardized to unit total (rings
/// of one bin from DC to Nyquist, seed Fig. 9f).
fn radial_spectrum(field: &Field) -> Vec<f64> {
    let spectrum = gabornorm::fourier::power_spectrum(field).unwrap();
    let profile = gabornorm::plots::radial_profile(&spectrum);
    let total: f64 = profile.iter().skip(1).map(|&p| f64::from(p)).sum();
    profile
        .iter()
        .enumerate()
        .map(|(r, &p)| if r == 0 { 0.0 } else { f64::from(p) / total })
        .collect()
}

/// Half the L1 distance of two unit-total profiles: the share of the power that moved.
fn moved(a: &[f64], b: &[f64]) -> f64 {
    0.5 * a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>()
}

/// The share of the raw noise's radially averaged power that normalization moves, on the
/// plane seen from the top (the whole image is surface), for `passes` contrast passes,
/// mean over seeds; also the profiles of the last seed (raw, normalized).
fn spectrum_shift(passes: u32) -> (f64, Vec<f64>, Vec<f64>) {
    let case = &cases()[0];
    let seeds = [1, 2, 3];
    let mut total = 0.0;
    let mut profiles = (Vec::new(), Vec::new());
    for seed in seeds {
        let mut job = job(case, Window::default(), passes);
        job.noise.impulses.seed = seed;
        let prepared = prepare(case.mesh.clone(), &job).unwrap();
        let raw = radial_spectrum(&prepared.render_unit_field(&job, Normalization::None).field);
        let normalized = radial_spectrum(
            &prepared
                .render_unit_field(&job, Normalization::Vertex)
                .field,
        );
        total += moved(&raw, &normalized);
        profiles = (raw, normalized);
    }
    (total / seeds.len() as f64, profiles.0, profiles.1)
}

/// The share of the power the default may move. Measured on this plane (seeds 1-3) with the
/// plain passes of before the Chebyshev schedule: 1 pass 2.47 %, 5 passes 3.85 %, 16 passes
/// 4.72 %; the schedule's 5 passes, about as stationary as 16 plain ones, move 4.84 %.
/// Stationarity at scale `L` costs about the same spread of the lobes whatever the scheme;
/// the bound keeps the default at the 16 plain passes' level.
const SPECTRUM_SHIFT_BOUND: f64 = 0.05;

#[test]
fn default_normalization_keeps_the_spectrum() {
    let passes = JobSettings::default().iterations;
    let (single, _, _) = spectrum_shift(1);
    let (default, raw, normalized) = spectrum_shift(passes);
    println!(
        "radially averaged power moved by normalization: single pass {:.2} %, {passes} passes \
         {:.2} % (bound {:.2} %)",
        100.0 * single,
        100.0 * default,
        100.0 * SPECTRUM_SHIFT_BOUND
    );
    // The profiles for plots (`docs/convergence_spectrum.png`); a clean clone has no
    // `tests/output/` yet.
    let dir = common::output_dir();
    std::fs::create_dir_all(&dir).unwrap();
    let csv: String = raw
        .iter()
        .zip(&normalized)
        .enumerate()
        .map(|(r, (a, b))| format!("{},{a:.6e},{b:.6e}\n", r as f64 / f64::from(SIDE)))
        .collect();
    std::fs::write(
        dir.join("convergence_spectrum.csv"),
        format!("frequency,raw,normalized\n{csv}"),
    )
    .unwrap();
    assert!(
        default <= SPECTRUM_SHIFT_BOUND,
        "{passes} passes move {default:.4} of the power, more than {SPECTRUM_SHIFT_BOUND}"
    );
}
