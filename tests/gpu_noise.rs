//! The WGSL noise against its CPU reference (DESIGN.md section 2: every GPU stage has a CPU
//! port; compare with a tolerance, never bit for bit).
//!
//! # Tolerance
//! Both sides make identical integer decisions (cells, counts, positions, weights, table
//! indices: `hash.rs` and `hash.wgsl` share every bit), so the difference at a point comes
//! only from the floating-point evaluation of each contributing impulse `i` (weight `w_i`,
//! envelope `e_i = exp(-LN_20 s_i)`, `s_i < 1`):
//! - WGSL `cos`/`sin`: 2^-11 absolute on `[-pi, pi]` (the phase is reduced to
//!   `[-0.5, 0.5]` turns first), scaled by `|w_i| e_i`: **2^-11 sum |w_i| e_i**;
//! - WGSL `exp`: 3 + 2|x| ULP with `|x| <= LN_20`, i.e. < 10 ULP ~ 6e-7 relative; the CPU's
//!   polynomials: 1.7e-6 (envelope) and 1.2e-6 (sincos) absolute; phase rounding (FMA
//!   contraction, operation order, an isotropic table's rescale `sqrt(|f|^2 / |P f|^2)`): a
//!   few ULP of a phase of a few turns, ~1e-5 absolute at most; the f32 summation in another order: ~N eps sum |w_i| e_i. Together well under
//!   **2e-5 sum |w_i|**.
//!
//! The tight bound at a point is `B = 2^-11 sum |w_i| e_i + 2e-5 sum |w_i| + 1e-6`, computed
//! per point from the impulses themselves (sum over the impulses with `s_i < 1` in f64).
//! With ~N = 24..32 impulses per kernel, `sum |w_i| e_i` is ~8..11, so `B` is ~5e-3 against
//! a noise std of ~2..3.
//!
//! One more difference is legitimate: when `s_i` is within an ULP of 1, the two sides may
//! disagree on the truncation test `s_i < 1`, changing the value by `|w_i| e^-LN_20 =
//! 0.05 |w_i|`. So at most 0.1 % of the points may exceed `B`, and none may exceed
//! `B + 0.06 max |w|` (weights are in `[-1, 1]`).
//!
//! The contrast `C = sqrt(V)` inherits the bound: with `n_k` the CPU value at window sample
//! `k` and `B_k` its bound, `|dV| <= mean_k (2 |n_k| B_k + B_k^2)` (squared estimator) or
//! `mean_k (|n_k| B_k + |nq_k| B_k + B_k^2)` (envelope), plus the f32 rounding of the mean
//! (`2 M eps mean_k e_k`), and `|dC| = |dV| / (C_gpu + C_cpu)` exactly. The loose bound
//! replaces every `B_k` by `B_k + 0.06`.
//!
//! GPU tests fail when no adapter is found, unless `GABORNORM_SKIP_GPU_TESTS=1`.

mod common;

use std::io::Write;
use std::sync::OnceLock;
use std::time::Instant;

use gabornorm::contrast::{ContrastConfig, Estimator, Window, contrast_at_points};
use gabornorm::gpu::{GpuContext, GpuNoise, GpuOptions};
use gabornorm::hash::{cell_key, pcg, stream, unit_float};
use gabornorm::noise::LN_20;
use gabornorm::noise::{
    GaborNoise, ImpulseConfig, ImpulseCount, NoiseSample, SurfacePoint, WeightDistribution,
    impulse_count, impulse_weight,
};
use gabornorm::spectrum::Spectrum;
use glam::{Vec2, Vec3};

const SKIP_VAR: &str = "GABORNORM_SKIP_GPU_TESTS";

/// The shared context, or `None` (with a loud line on stderr) when GPU tests are skipped.
/// Panics, failing the test, when no adapter is usable.
fn gpu() -> Option<&'static GpuContext> {
    if std::env::var(SKIP_VAR).is_ok_and(|v| !v.is_empty() && v != "0") {
        // Straight to the stderr handle: the test harness captures `eprintln!`, and a
        // skipped GPU test must be visible.
        let _ = writeln!(std::io::stderr(), "SKIPPED: {SKIP_VAR} is set");
        return None;
    }
    static CONTEXT: OnceLock<Result<GpuContext, String>> = OnceLock::new();
    match CONTEXT.get_or_init(|| GpuContext::new(GpuOptions::default()).map_err(|e| e.to_string()))
    {
        Ok(context) => {
            println!("adapter: {}", context.describe());
            Some(context)
        }
        Err(e) => panic!("{e} (set {SKIP_VAR}=1 to skip the GPU tests)"),
    }
}

/// A small deterministic generator of uniforms in [0, 1) (the crate's PCG).
struct Rng(u32);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 = pcg(self.0);
        unit_float(self.0)
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next()
    }
    fn unit_vector(&mut self) -> Vec3 {
        let z = self.range(-1.0, 1.0);
        let phi = self.range(0.0, std::f32::consts::TAU);
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vec3::new(r * phi.cos(), r * phi.sin(), z)
    }
}

fn noise(
    spectrum: Spectrum,
    n: f32,
    count: ImpulseCount,
    weights: WeightDistribution,
) -> GaborNoise {
    GaborNoise::new(
        spectrum.compile().unwrap(),
        ImpulseConfig {
            impulses_per_kernel: n,
            count,
            weights,
            seed: 0x5eed,
        },
    )
    .unwrap()
}

fn bilobe() -> Spectrum {
    Spectrum::BiLobe {
        frequency: 1.0 / 16.0,
        orientation: 0.3,
        width: 1.0 / 128.0,
    }
}

fn ring() -> Spectrum {
    Spectrum::Ring {
        frequency: 1.0 / 12.0,
        width: 1.0 / 64.0,
    }
}

fn solid() -> Spectrum {
    Spectrum::Solid {
        frequency: Vec3::new(0.05, 0.03, -0.04),
        width: 1.0 / 96.0,
    }
}

/// `(sum |w| e, sum |w|)` over the impulses with `s < 1` around `q` (cell units), in f64,
/// enumerated exactly as `GaborNoise` does.
fn impulse_sums(noise: &GaborNoise, q: Vec3, dims: usize) -> (f64, f64) {
    let config = noise.config();
    let cell = q.floor();
    let local = q - cell;
    let center = cell.as_ivec3();
    let z = if dims == 3 { -1..=1 } else { 0..=0 };
    let (mut sum_we, mut sum_w) = (0.0, 0.0);
    for dz in z {
        for dy in -1..=1 {
            for dx in -1..=1 {
                let key = cell_key(center.x + dx, center.y + dy, center.z + dz, config.seed);
                let count = impulse_count(
                    key,
                    config.count,
                    noise.fixed_count(dims),
                    noise.poisson_threshold(dims),
                );
                for i in 0..count {
                    let px = unit_float(stream(key, 4 * i)) as f64 + dx as f64;
                    let py = unit_float(stream(key, 4 * i + 1)) as f64 + dy as f64;
                    let pz = if dims == 3 {
                        unit_float(stream(key, 4 * i + 2)) as f64 + dz as f64
                    } else {
                        0.0
                    };
                    let d = [
                        local.x as f64 - px,
                        local.y as f64 - py,
                        local.z as f64 - pz,
                    ];
                    let s = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                    if s < 1.0 {
                        let w = impulse_weight(stream(key, 4 * i + 3), config.weights).abs() as f64;
                        sum_we += w * (-(LN_20 as f64) * s).exp();
                        sum_w += w;
                    }
                }
            }
        }
    }
    (sum_we, sum_w)
}

/// The tight per-point bound of the module doc.
fn tight_bound(noise: &GaborNoise, q: Vec3, dims: usize) -> f64 {
    let (sum_we, sum_w) = impulse_sums(noise, q, dims);
    sum_we / 2048.0 + 2e-5 * sum_w + 1e-6
}

/// The allowance for a truncation flip: 0.06 max |w| (weights lie in [-1, 1]).
const FLIP: f64 = 0.06;

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

/// Checks GPU against CPU samples with per-point bounds; prints the statistics.
fn check(label: &str, gpu: &[NoiseSample], cpu: &[NoiseSample], bounds: &[f64]) {
    assert_eq!(gpu.len(), cpu.len(), "{label}: result count");
    let mut errors = Vec::with_capacity(gpu.len());
    let mut ratio_max = 0.0f64;
    let mut over_tight = 0;
    let mut worst = (0.0f64, 0usize);
    let mut sum_std = 0.0f64;
    for (i, ((g, c), b)) in gpu.iter().zip(cpu).zip(bounds).enumerate() {
        assert!(
            g.value.is_finite() && g.quadrature.is_finite(),
            "{label}: non-finite at {i}"
        );
        let e = ((g.value - c.value).abs() as f64).max((g.quadrature - c.quadrature).abs() as f64);
        errors.push(e);
        ratio_max = ratio_max.max(e / b);
        if e > *b {
            over_tight += 1;
        }
        if e - (b + FLIP) > worst.0 - (bounds[worst.1] + FLIP) {
            worst = (e, i);
        }
        sum_std += (c.value as f64).powi(2);
    }
    let std = (sum_std / cpu.len() as f64).sqrt();
    let mut sorted = errors.clone();
    sorted.sort_by(f64::total_cmp);
    let median_bound = {
        let mut b = bounds.to_vec();
        b.sort_by(f64::total_cmp);
        percentile(&b, 0.5)
    };
    println!(
        "{label}: {} points, noise std {std:.3}; |gpu - cpu| max {:.2e}, median {:.2e}, \
         p99 {:.2e}; median tight bound {median_bound:.2e}, max error/bound {ratio_max:.3}, \
         {over_tight} over the tight bound",
        gpu.len(),
        sorted[sorted.len() - 1],
        percentile(&sorted, 0.5),
        percentile(&sorted, 0.99),
    );
    let (e, i) = worst;
    assert!(
        e <= bounds[i] + FLIP,
        "{label}: point {i}: error {e:.3e} exceeds even the loose bound {:.3e} (gpu {:?}, cpu {:?})",
        bounds[i] + FLIP,
        gpu[i],
        cpu[i]
    );
    assert!(
        over_tight * 1000 <= gpu.len(),
        "{label}: {over_tight} of {} points exceed the tight bound (at most 0.1 % may)",
        gpu.len()
    );
    // The comparison is meaningful: the noise is far larger than the differences.
    assert!(
        std > 100.0 * median_bound,
        "{label}: noise std {std} vs bound {median_bound}"
    );
}

/// Random surface points over several cells (box of +-4 radii around an off-origin centre,
/// negative coordinates included), random normals and tangents; with `scaled`, random
/// frequency scales over a frequency map's whole range (log-uniform in [1/4, 4]).
fn surface_points(noise: &GaborNoise, n: usize, seed: u32, scaled: bool) -> Vec<SurfacePoint> {
    let mut rng = Rng(seed);
    let r = noise.radius();
    let centre = Vec3::new(1.7, -2.3, 0.4) * r;
    (0..n)
        .map(|_| {
            let p = centre
                + Vec3::new(
                    rng.range(-4.0, 4.0),
                    rng.range(-4.0, 4.0),
                    rng.range(-4.0, 4.0),
                ) * r;
            let point =
                SurfacePoint::with_projected_tangent(p, rng.unit_vector(), rng.unit_vector());
            let scale = if scaled {
                4f32.powf(rng.range(-1.0, 1.0))
            } else {
                1.0
            };
            point.with_frequency_scale(scale)
        })
        .collect()
}

fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let start = Instant::now();
    let value = f();
    (value, start.elapsed().as_secs_f64() * 1e3)
}

#[test]
fn surface_noise_matches_cpu() {
    let Some(context) = gpu() else { return };
    let cases = [
        (
            "surface bi-lobe, fixed, Bernoulli",
            noise(
                bilobe(),
                32.0,
                ImpulseCount::Fixed,
                WeightDistribution::Bernoulli,
            ),
        ),
        (
            "surface ring (isotropic table), Poisson, uniform",
            noise(
                ring(),
                24.0,
                ImpulseCount::Poisson,
                WeightDistribution::Uniform,
            ),
        ),
        (
            "surface solid (world table), Poisson, Bernoulli",
            noise(
                solid(),
                32.0,
                ImpulseCount::Poisson,
                WeightDistribution::Bernoulli,
            ),
        ),
        (
            "surface bi-lobe, Poisson, uniform",
            noise(
                bilobe(),
                24.0,
                ImpulseCount::Poisson,
                WeightDistribution::Uniform,
            ),
        ),
        (
            "surface bi-lobe, frequency scales in [1/4, 4]",
            noise(
                bilobe(),
                32.0,
                ImpulseCount::Fixed,
                WeightDistribution::Bernoulli,
            ),
        ),
        (
            "surface solid (world table), frequency scales in [1/4, 4]",
            noise(
                solid(),
                32.0,
                ImpulseCount::Fixed,
                WeightDistribution::Bernoulli,
            ),
        ),
    ];
    for (k, (label, noise)) in cases.iter().enumerate() {
        let scaled = label.contains("frequency scales");
        let points = surface_points(noise, 12_000, 100 + k as u32, scaled);
        let mut gpu_noise = GpuNoise::new(context, noise).unwrap();
        // Exercise the batching: 12 000 points in batches of 4096.
        gpu_noise.set_max_batch(4096);
        let (gpu_samples, gpu_ms) = timed(|| gpu_noise.eval_surface(&points).unwrap());
        let (cpu_samples, cpu_ms) = timed(|| noise.eval_surface_batch(&points));
        println!(
            "{label}: GPU {gpu_ms:.1} ms (first call compiles the pipeline), CPU {cpu_ms:.1} ms"
        );
        let bounds: Vec<f64> = points
            .iter()
            .map(|p| tight_bound(noise, p.position * noise.inv_radius(), 3))
            .collect();
        check(label, &gpu_samples, &cpu_samples, &bounds);
    }
}

/// Filtered surface noise (`gabor_surface_filtered`) equals the CPU's
/// `eval_surface_filtered`: random points and scales as above, random footprints up to three
/// wavelengths long (and some zero), all three table frames. Filtering only shrinks each kernel's
/// gain, so the unfiltered per-point bounds hold; the variance kept agrees within 1e-4 (two
/// sums of squared gains in f32, their ratio's rounding is a few 1e-7 relative).
#[test]
fn filtered_surface_noise_matches_cpu() {
    use gabornorm::noise::Footprint;
    let Some(context) = gpu() else { return };
    for (label, noise) in [
        (
            "filtered bi-lobe",
            noise(
                bilobe(),
                32.0,
                ImpulseCount::Fixed,
                WeightDistribution::Bernoulli,
            ),
        ),
        (
            "filtered solid (world table)",
            noise(
                solid(),
                32.0,
                ImpulseCount::Poisson,
                WeightDistribution::Uniform,
            ),
        ),
        (
            "filtered ring (isotropic table)",
            noise(
                ring(),
                24.0,
                ImpulseCount::Poisson,
                WeightDistribution::Uniform,
            ),
        ),
    ] {
        let points = surface_points(&noise, 6000, 77, true);
        let wavelength = 1.0 / noise.table().mean_frequency();
        let mut rng = Rng(5);
        let footprints: Vec<Footprint> = points
            .iter()
            .enumerate()
            .map(|(i, _)| {
                let reach = if i % 10 == 0 { 0.0 } else { 3.0 * wavelength };
                Footprint {
                    dx: rng.unit_vector() * rng.range(0.0, reach),
                    dy: rng.unit_vector() * rng.range(0.0, reach),
                }
            })
            .collect();
        let gpu_noise = GpuNoise::new(context, &noise).unwrap();
        let gpu_samples = gpu_noise
            .eval_surface_filtered(&points, &footprints)
            .unwrap();
        let cpu_samples: Vec<_> = points
            .iter()
            .zip(&footprints)
            .map(|(p, f)| noise.eval_surface_filtered(p, f))
            .collect();
        let bounds: Vec<f64> = points
            .iter()
            .map(|p| tight_bound(&noise, p.position * noise.inv_radius(), 3))
            .collect();
        let values = |s: &[gabornorm::noise::FilteredSample]| -> Vec<NoiseSample> {
            s.iter().map(|f| f.sample).collect()
        };
        check(label, &values(&gpu_samples), &values(&cpu_samples), &bounds);
        let kept_error = gpu_samples
            .iter()
            .zip(&cpu_samples)
            .map(|(g, c)| (g.kept_variance - c.kept_variance).abs())
            .fold(0.0f32, f32::max);
        let mean_kept = cpu_samples.iter().map(|c| c.kept_variance).sum::<f32>() / 6000.0;
        println!(
            "{label}: kept variance max |gpu - cpu| {kept_error:.2e} (mean kept {mean_kept:.3})"
        );
        assert!(kept_error < 1e-4, "{label}: {kept_error}");
        assert!(
            mean_kept < 0.8,
            "{label}: the footprints filter ({mean_kept})"
        );
    }
}

#[test]
fn noise_2d_matches_cpu() {
    let Some(context) = gpu() else { return };
    let cases = [
        (
            "2D bi-lobe, fixed, Bernoulli",
            noise(
                bilobe(),
                32.0,
                ImpulseCount::Fixed,
                WeightDistribution::Bernoulli,
            ),
        ),
        (
            "2D ring (isotropic table, rescaled on the GPU), Poisson, uniform",
            noise(
                ring(),
                24.0,
                ImpulseCount::Poisson,
                WeightDistribution::Uniform,
            ),
        ),
        (
            "2D solid (world table), fixed, uniform",
            noise(
                solid(),
                32.0,
                ImpulseCount::Fixed,
                WeightDistribution::Uniform,
            ),
        ),
    ];
    for (k, (label, noise)) in cases.iter().enumerate() {
        let mut rng = Rng(200 + k as u32);
        let r = noise.radius();
        let points: Vec<Vec2> = (0..10_000)
            .map(|_| Vec2::new(rng.range(-5.0, 3.0), rng.range(-3.0, 5.0)) * r)
            .collect();
        let gpu_noise = GpuNoise::new(context, noise).unwrap();
        let (gpu_samples, gpu_ms) = timed(|| gpu_noise.eval_2d(&points).unwrap());
        let (cpu_samples, cpu_ms) = timed(|| noise.eval_2d_batch(&points));
        println!("{label}: GPU {gpu_ms:.1} ms, CPU {cpu_ms:.1} ms");
        let bounds: Vec<f64> = points
            .iter()
            .map(|p| tight_bound(noise, (*p * noise.inv_radius()).extend(0.0), 2))
            .collect();
        check(label, &gpu_samples, &cpu_samples, &bounds);
    }
}

#[test]
fn solid_noise_matches_cpu() {
    let Some(context) = gpu() else { return };
    let cases = [
        (
            "solid world spectrum, fixed, Bernoulli",
            noise(
                solid(),
                32.0,
                ImpulseCount::Fixed,
                WeightDistribution::Bernoulli,
            ),
        ),
        (
            "solid bi-lobe (tangent table), Poisson, uniform",
            noise(
                bilobe(),
                24.0,
                ImpulseCount::Poisson,
                WeightDistribution::Uniform,
            ),
        ),
    ];
    for (k, (label, noise)) in cases.iter().enumerate() {
        let mut rng = Rng(300 + k as u32);
        let r = noise.radius();
        let points: Vec<Vec3> = (0..10_000)
            .map(|_| {
                Vec3::new(
                    rng.range(-4.0, 4.0),
                    rng.range(-4.0, 4.0),
                    rng.range(-4.0, 4.0),
                ) * r
            })
            .collect();
        let gpu_noise = GpuNoise::new(context, noise).unwrap();
        let (gpu_samples, gpu_ms) = timed(|| gpu_noise.eval_solid(&points).unwrap());
        let (cpu_samples, cpu_ms) = timed(|| noise.eval_solid_batch(&points));
        println!("{label}: GPU {gpu_ms:.1} ms, CPU {cpu_ms:.1} ms");
        let bounds: Vec<f64> = points
            .iter()
            .map(|p| tight_bound(noise, *p * noise.inv_radius(), 3))
            .collect();
        check(label, &gpu_samples, &cpu_samples, &bounds);
    }
}

/// Tight and loose bounds on |C_gpu - C_cpu| at `point` (module doc).
fn contrast_bounds(
    noise: &GaborNoise,
    point: &SurfacePoint,
    config: &ContrastConfig,
    c_gpu: f32,
    c_cpu: f32,
) -> (f64, f64) {
    let pattern = gabornorm::contrast::window_pattern(config.samples);
    let bitangent = point.bitangent();
    let mut evaluator = noise.evaluator();
    let (mut dv_tight, mut dv_loose, mut energy) = (0.0f64, 0.0f64, 0.0f64);
    for uv in &pattern {
        let position =
            point.position + (point.tangent * uv.x + bitangent * uv.y) * config.stationarity;
        let s = evaluator.eval_surface(&SurfacePoint { position, ..*point });
        let b = tight_bound(noise, position * noise.inv_radius(), 3);
        let (v, q) = (s.value.abs() as f64, s.quadrature.abs() as f64);
        let dv = |b: f64| match config.estimator {
            Estimator::Squared => 2.0 * v * b + b * b,
            Estimator::Envelope => v * b + q * b + b * b,
        };
        dv_tight += dv(b);
        dv_loose += dv(b + FLIP);
        energy += match config.estimator {
            Estimator::Squared => v * v,
            Estimator::Envelope => s.energy() as f64,
        };
    }
    let m = pattern.len() as f64;
    let rounding = 2.0 * m * f32::EPSILON as f64 * energy / m;
    let denominator = (c_gpu as f64 + c_cpu as f64).max(1e-12);
    (
        (dv_tight / m + rounding) / denominator,
        (dv_loose / m + rounding) / denominator,
    )
}

#[test]
fn vertex_contrast_matches_cpu() {
    let Some(context) = gpu() else { return };
    let noise = noise(
        bilobe(),
        32.0,
        ImpulseCount::Fixed,
        WeightDistribution::Bernoulli,
    );
    let gpu_noise = GpuNoise::new(context, &noise).unwrap();
    let points = surface_points(&noise, 1500, 400, true);
    for (estimator, samples) in [
        (Estimator::Squared, 16),
        (Estimator::Envelope, 16),
        (Estimator::Squared, 64),
        (Estimator::Envelope, 64),
    ] {
        let config = ContrastConfig {
            estimator,
            window: Window::Tangent,
            samples,
            stationarity: 32.0,
            iterations: 1,
        };
        let (gpu_c, gpu_ms) = timed(|| gpu_noise.vertex_contrast(&points, &config, None).unwrap());
        let (cpu_c, cpu_ms) = timed(|| contrast_at_points(&noise, &points, &config).unwrap());
        assert_eq!(gpu_c.len(), points.len());
        let label = format!("contrast {estimator:?} M = {samples}");
        let mut errors = Vec::new();
        let mut over_tight = 0;
        let mut ratio_max = 0.0f64;
        for (i, p) in points.iter().enumerate() {
            let (g, c) = (gpu_c[i], cpu_c[i]);
            assert!(g.is_finite() && g >= 0.0, "{label}: contrast {g} at {i}");
            let e = (g - c).abs() as f64;
            let (tight, loose) = contrast_bounds(&noise, p, &config, g, c);
            assert!(
                e <= loose,
                "{label}: vertex {i}: gpu {g}, cpu {c}, loose bound {loose:.3e}"
            );
            if e > tight {
                over_tight += 1;
            }
            ratio_max = ratio_max.max(e / tight);
            errors.push(e / c.max(1e-6) as f64);
        }
        errors.sort_by(f64::total_cmp);
        println!(
            "{label}: GPU {gpu_ms:.1} ms, CPU {cpu_ms:.1} ms; relative |C_gpu - C_cpu| max {:.2e}, \
             median {:.2e}; max error/bound {ratio_max:.3}, {over_tight} over the tight bound",
            errors[errors.len() - 1],
            percentile(&errors, 0.5)
        );
        assert!(
            over_tight * 1000 <= points.len(),
            "{label}: {over_tight} of {} vertices exceed the tight bound",
            points.len()
        );
    }
}

/// The embedding API's schedules: a cached pass records once per material generation (tone
/// changes keep it, noise and estimator changes invalidate it, an upload stands for a
/// computation), an every-frame pass records every time, and both write the same numbers
/// into the buffer the caller's vertex stage reads.
#[test]
fn contrast_pass_schedules_follow_the_material() {
    use gabornorm::gpu::{ContrastPass, ContrastSchedule, NoiseMaterial};
    use gabornorm::shading::{Normalization, ToneParams};
    let Some(context) = gpu() else { return };
    let noise = noise(
        bilobe(),
        32.0,
        ImpulseCount::Fixed,
        WeightDistribution::Bernoulli,
    );
    let points = surface_points(&noise, 700, 9, false);
    let config = ContrastConfig {
        estimator: Estimator::Envelope,
        window: Window::Tangent,
        samples: 16,
        stationarity: 32.0,
        iterations: 1,
    };
    let mut material = NoiseMaterial::new(context, &noise, &config).unwrap();
    let pass = |schedule| {
        ContrastPass::tangent(context, &material, &points, &config, None, schedule).unwrap()
    };
    let (cached, every_frame) = (
        pass(ContrastSchedule::Cached),
        pass(ContrastSchedule::EveryFrame),
    );
    let device = context.device();
    let record = |pass: &ContrastPass, material: &NoiseMaterial| {
        let mut encoder = device.create_command_encoder(&Default::default());
        let recorded = pass.record(&mut encoder, material);
        context.queue().submit([encoder.finish()]);
        recorded
    };
    assert!(record(&cached, &material));
    assert!(!record(&cached, &material), "nothing changed");
    material.set_tone(&ToneParams::default(), Normalization::None);
    assert!(
        !record(&cached, &material),
        "the tone does not change the contrast"
    );
    assert!(record(&every_frame, &material) && record(&every_frame, &material));
    let read = |pass: &ContrastPass| -> Vec<f32> {
        let bytes = context.read_buffer(pass.contrast_buffer(), "test").unwrap();
        bytemuck::pod_collect_to_vec(&bytes)
    };
    assert_eq!(cached.contrast_buffer().size(), 4 * points.len() as u64);
    let first = read(&cached);
    assert_eq!(first, read(&every_frame));
    let cpu = contrast_at_points(&noise, &points, &config).unwrap();
    let worst = first
        .iter()
        .zip(&cpu)
        .map(|(g, c)| ((g - c) / c).abs())
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-3, "GPU vs CPU contrast: {worst}");
    // Another seed: the cached pass computes again, and the contrast changes.
    let other = GaborNoise::new(
        bilobe().compile().unwrap(),
        ImpulseConfig {
            seed: 77,
            ..*noise.config()
        },
    )
    .unwrap();
    material.set_noise(&other);
    assert!(record(&cached, &material));
    assert_ne!(read(&cached), first);
    // An uploaded contrast stands for the current generation.
    cached.upload(&cpu, &material).unwrap();
    assert!(!record(&cached, &material));
    assert_eq!(read(&cached), cpu);
    assert!(cached.upload(&cpu[1..], &material).is_err());
    cached.invalidate();
    assert!(record(&cached, &material));
    // A vertex-stage tangent pass records nothing: the vertex stage does the work.
    let vertex_stage = ContrastPass::tangent(
        context,
        &material,
        &points,
        &config,
        None,
        ContrastSchedule::VertexStage,
    )
    .unwrap();
    assert!(!record(&vertex_stage, &material));
    assert!(vertex_stage.vertex_stage_window().is_none());
    // A material whose pattern does not match the config is refused.
    let other_m = ContrastConfig {
        samples: 64,
        ..config
    };
    assert!(
        ContrastPass::tangent(
            context,
            &material,
            &points,
            &other_m,
            None,
            ContrastSchedule::Cached
        )
        .is_err()
    );
}

#[test]
fn empty_inputs_and_bad_configs() {
    let Some(context) = gpu() else { return };
    let noise = noise(
        bilobe(),
        32.0,
        ImpulseCount::Fixed,
        WeightDistribution::Bernoulli,
    );
    let gpu_noise = GpuNoise::new(context, &noise).unwrap();
    assert!(gpu_noise.eval_2d(&[]).unwrap().is_empty());
    assert!(gpu_noise.eval_surface(&[]).unwrap().is_empty());
    let bad = ContrastConfig {
        estimator: Estimator::Envelope,
        window: Window::Tangent,
        samples: 0,
        stationarity: 32.0,
        iterations: 1,
    };
    let points = surface_points(&noise, 4, 1, false);
    assert!(gpu_noise.vertex_contrast(&points, &bad, None).is_err());
    assert!(
        gpu_noise
            .vertex_contrast(&[], &ContrastConfig { samples: 4, ..bad }, None)
            .unwrap()
            .is_empty()
    );
}

#[test]
fn missing_adapter_is_an_error_not_a_panic() {
    // Needs no GPU: a name no adapter has.
    let err = GpuContext::new(GpuOptions {
        require_hardware: false,
        adapter_name: Some("no-such-adapter-anywhere".into()),
    })
    .unwrap_err()
    .to_string();
    println!("{err}");
    assert!(err.starts_with("GPU: no usable GPU adapter"), "{err}");
    assert!(!err.contains('\n'), "{err}");
}

/// The bi-lobe noise of 16 impulses (fixed count, Bernoulli weights), its window `L` of two
/// wavelengths, and a sphere six windows across (`subdivisions` of the icosahedron: 5 gives
/// edges below `L / 2`), as the surface-window tests use them.
fn sphere_of_windows(subdivisions: u32) -> (GaborNoise, f32, gabornorm::mesh::Mesh) {
    let noise = noise(
        bilobe(),
        16.0,
        ImpulseCount::Fixed,
        WeightDistribution::Bernoulli,
    );
    let stationarity = 2.0 / noise.table().mean_frequency();
    let mesh = gabornorm::mesh::generate::sphere(6.0 * stationarity, subdivisions);
    (noise, stationarity, mesh)
}

/// The surface window's passes (`gpu::contrast::surface`: stencil energies, gather,
/// refinement with interpolated sample contrasts) equal the CPU's `SurfaceWindow::contrast`
/// for both estimators, on a sphere (curved: normals vary, the 60-degree cut matters), with
/// the gather at every vertex and at nodes (the sphere is finer than L: edges of L / 5), and a
/// frequency field (scales 1/2 to 2 around the sphere) that the samples interpolate.
#[test]
fn surface_window_contrast_matches_cpu() {
    use gabornorm::contrast::surface::{FLOOR, Gather, SurfaceWindow};
    use gabornorm::gpu::{ContrastPass, ContrastSchedule, NoiseMaterial};
    let Some(context) = gpu() else { return };
    let (noise, stationarity, mesh) = sphere_of_windows(5);
    let points: Vec<SurfacePoint> = common::surface_points(&mesh)
        .into_iter()
        .zip(&mesh.normals)
        .map(|(p, n)| p.with_frequency_scale(2f32.powf(n.y)))
        .collect();
    let floor = FLOOR * noise.variance_3d().sqrt();
    for (gather, estimator) in [
        (Gather::EveryVertex, Estimator::Squared),
        (Gather::EveryVertex, Estimator::Envelope),
        (Gather::Auto, Estimator::Envelope),
    ] {
        let window = SurfaceWindow::build_with(
            &points,
            &mesh.triangles,
            stationarity,
            stationarity / 6.0,
            gather,
        )
        .unwrap();
        assert_eq!(window.nodes.is_some(), gather == Gather::Auto);
        for iterations in [1, 4] {
            let config = ContrastConfig {
                estimator,
                window: Window::Surface { spacing: 1.0 / 6.0 },
                samples: 1,
                stationarity,
                iterations,
            };
            let energies = window.energies(&noise, estimator);
            let cpu = window
                .contrast(&points, &energies, iterations, floor, true)
                .contrast;
            let material = NoiseMaterial::new(context, &noise, &config).unwrap();
            let gpu = ContrastPass::surface(
                context,
                &material,
                &mesh.positions,
                &window,
                &config,
                ContrastSchedule::Cached,
            )
            .unwrap()
            .compute_and_read(&material)
            .unwrap();
            assert_eq!(gpu.len(), cpu.len());
            let worst = cpu
                .iter()
                .zip(&gpu)
                .map(|(&c, &g)| (g as f64 - c as f64).abs() / (c as f64).max(1e-6))
                .fold(0.0, f64::max);
            println!(
                "{gather:?}, {estimator:?}, {iterations} passes, {} vertices, {} gather points, \
                 {} samples, {:.0} neighbours: max relative |C_gpu - C_cpu| {worst:.2e}",
                points.len(),
                window.gather_count(),
                window.samples.len(),
                window.mean_neighbours()
            );
            // Each energy averages four squared noise values whose error is bounded as in
            // surface_noise_matches_cpu (~1e-5 of sigma at most); the gather and passes only
            // average and rescale them, so 1e-4 relative leaves a 50x margin over the ~2e-6
            // measured on lavapipe.
            assert!(
                worst <= 1e-4,
                "{estimator:?}, {iterations} passes: {worst:.3e}"
            );
        }
    }
}

/// The embedding entry point: gabornorm on a device the test opened itself. The caller's
/// uncaptured-error handler stays in place (gabornorm installs none on a device it did not
/// create), the material and a contrast pass run on it, a new window pattern size
/// reallocates the material's pattern, and a device below the passes' limits is refused with
/// one line.
#[test]
fn a_caller_owned_device_runs_the_material_and_keeps_its_handlers() {
    use gabornorm::gpu::{ContrastPass, ContrastSchedule, NoiseMaterial};
    use std::sync::Arc;
    use std::sync::atomic::{AtomicUsize, Ordering};
    if gpu().is_none() {
        return;
    }
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(wgpu::util::initialize_adapter_from_env_or_default(
        &instance, None,
    ))
    .unwrap();
    let open = |limits: wgpu::Limits| {
        pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            required_limits: limits,
            ..Default::default()
        }))
        .unwrap()
    };
    let (device, queue) = open(adapter.limits());
    let errors = Arc::new(AtomicUsize::new(0));
    let seen = errors.clone();
    device.on_uncaptured_error(Arc::new(move |_: wgpu::Error| {
        seen.fetch_add(1, Ordering::SeqCst);
    }));
    let context = GpuContext::from_device(&device, &queue).unwrap();
    println!("caller's device: {context:?}");
    let noise = noise(
        bilobe(),
        32.0,
        ImpulseCount::Fixed,
        WeightDistribution::Bernoulli,
    );
    let points = surface_points(&noise, 300, 5, false);
    let config = ContrastConfig {
        estimator: Estimator::Envelope,
        window: Window::Tangent,
        samples: 16,
        stationarity: 32.0,
        iterations: 1,
    };
    let mut material = NoiseMaterial::new(&context, &noise, &config).unwrap();
    let wider = ContrastConfig {
        samples: 64,
        ..config
    };
    let generation = material.generation();
    material.set_contrast(&wider).unwrap();
    assert!(material.generation() > generation);
    assert_eq!(material.params().contrast.samples, 64);
    let gpu_c = ContrastPass::tangent(
        &context,
        &material,
        &points,
        &wider,
        None,
        ContrastSchedule::Cached,
    )
    .unwrap()
    .compute_and_read(&material)
    .unwrap();
    let cpu_c = contrast_at_points(&noise, &points, &wider).unwrap();
    let worst = gpu_c
        .iter()
        .zip(&cpu_c)
        .map(|(g, c)| ((g - c) / c).abs())
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-3, "GPU vs CPU on the caller's device: {worst}");
    assert_eq!(errors.load(Ordering::SeqCst), 0, "no error so far");
    // An error outside gabornorm's scopes reaches the caller's own handler.
    let _ = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("invalid on purpose"),
        size: 16,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    assert_eq!(errors.load(Ordering::SeqCst), 1, "the caller's handler ran");
    // A device with WebGL2's limits (no storage buffers) is refused in one line.
    let (small, small_queue) = open(wgpu::Limits::downlevel_webgl2_defaults());
    let e = GpuContext::from_device(&small, &small_queue)
        .unwrap_err()
        .to_string();
    println!("{e}");
    assert!(e.contains("storage buffers") && !e.contains('\n'), "{e}");
}

/// The progressive schedule: after `k` records the buffer holds the `k`-pass contrast (the
/// cached pass of `k` passes, to the float; the schedule's weights depend on the pass number
/// only), `progress` counts them, it stops at the configured passes and a new noise starts
/// it again from the first.
#[test]
fn progressive_contrast_after_k_records_is_the_k_pass_contrast() {
    use gabornorm::contrast::surface::SurfaceWindow;
    use gabornorm::gpu::{ContrastPass, ContrastSchedule, NoiseMaterial};
    let Some(context) = gpu() else { return };
    let (noise, stationarity, mesh) = sphere_of_windows(4);
    let points = common::surface_points(&mesh);
    let window =
        SurfaceWindow::build(&points, &mesh.triangles, stationarity, stationarity / 6.0).unwrap();
    let config = |iterations| ContrastConfig {
        estimator: Estimator::Envelope,
        window: Window::Surface { spacing: 1.0 / 6.0 },
        samples: 1,
        stationarity,
        iterations,
    };
    let mut material = NoiseMaterial::new(context, &noise, &config(5)).unwrap();
    let make = |iterations, schedule| {
        ContrastPass::surface(
            context,
            &material,
            &mesh.positions,
            &window,
            &config(iterations),
            schedule,
        )
        .unwrap()
    };
    let progressive = make(5, ContrastSchedule::Progressive);
    let device = context.device();
    let record = |pass: &ContrastPass, material: &NoiseMaterial| {
        let mut encoder = device.create_command_encoder(&Default::default());
        let recorded = pass.record(&mut encoder, material);
        context.queue().submit([encoder.finish()]);
        recorded
    };
    let read = |pass: &ContrastPass| -> Vec<f32> {
        let bytes = context.read_buffer(pass.contrast_buffer(), "test").unwrap();
        bytemuck::pod_collect_to_vec(&bytes)
    };
    assert_eq!(progressive.progress(&material), (0, 5));
    for k in 1..=5 {
        assert!(record(&progressive, &material), "pass {k} recorded");
        assert_eq!(progressive.progress(&material), (k, 5));
        let cached = make(k, ContrastSchedule::Cached)
            .compute_and_read(&material)
            .unwrap();
        assert_eq!(read(&progressive), cached, "{k} records against {k} passes");
    }
    assert!(!record(&progressive, &material), "converged: nothing more");
    material.set_noise(
        &GaborNoise::new(
            bilobe().compile().unwrap(),
            ImpulseConfig {
                seed: 91,
                ..*noise.config()
            },
        )
        .unwrap(),
    );
    assert_eq!(
        progressive.progress(&material),
        (0, 5),
        "a new noise restarts"
    );
    assert!(record(&progressive, &material));
    assert_eq!(progressive.progress(&material), (1, 5));
}
