//! CPU noise evaluation and per-vertex contrast.
//!
//! Run: `cargo bench --bench noise`. Throughput is in points (elements) per second; kernel
//! evaluations per second are points/s times the impulses per kernel (64 here, the 2009
//! reference setting).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use gabornorm::contrast::{ContrastConfig, Estimator, Window, contrast_at_points};
use gabornorm::noise::{
    Footprint, GaborNoise, ImpulseConfig, ImpulseCount, SurfacePoint, WeightDistribution,
};
use gabornorm::spectrum::Spectrum;
use glam::{Vec2, Vec3};
use std::hint::black_box;

/// The 2009 reference's kernel: a = 0.05, so a kernel std of a / (2 sqrt(pi)) cycles/px
/// (sqrt(pi) written out: `sqrt` is not const).
const REFERENCE_WIDTH: f32 = 0.05 / (2.0 * 1.772_453_9);

fn noise(count: ImpulseCount, weights: WeightDistribution, impulses: f32) -> GaborNoise {
    // The 2009 reference's bi-lobe at F0 = 0.0625 cycles/px.
    let spectrum = Spectrum::BiLobe {
        frequency: 0.0625,
        orientation: 0.5,
        width: REFERENCE_WIDTH,
    };
    noise_of(spectrum, count, weights, impulses)
}

fn noise_of(
    spectrum: Spectrum,
    count: ImpulseCount,
    weights: WeightDistribution,
    impulses: f32,
) -> GaborNoise {
    GaborNoise::new(
        spectrum.compile().unwrap(),
        ImpulseConfig {
            impulses_per_kernel: impulses,
            count,
            weights,
            seed: 1,
        },
    )
    .unwrap()
}

/// A straightforward scalar port of the 2009 reference implementation (Lagae et al.'s
/// `noise` class): per point, the 3x3 cells, a sequential LCG seeded per cell, a Poisson
/// count by Knuth's method, and `exp`/`cos` from libm for every impulse. It is the baseline
/// the "10x faster per core" is measured against, in the same run.
struct Reference2009 {
    k: f32,
    a: f32,
    f0: f32,
    omega0: f32,
    kernel_radius: f32,
    impulse_density: f32,
    offset: u32,
}

impl Reference2009 {
    fn new(impulses_per_kernel: f32) -> Self {
        let a = 0.05f32;
        let kernel_radius = (-(0.05f32).ln() / std::f32::consts::PI).sqrt() / a;
        Reference2009 {
            k: 1.0,
            a,
            f0: 0.0625,
            omega0: 0.5,
            kernel_radius,
            impulse_density: impulses_per_kernel
                / (std::f32::consts::PI * kernel_radius * kernel_radius),
            offset: 1,
        }
    }

    fn eval(&self, x: f32, y: f32) -> f32 {
        let x = x / self.kernel_radius;
        let y = y / self.kernel_radius;
        let (int_x, int_y) = (x.floor(), y.floor());
        let (frac_x, frac_y) = (x - int_x, y - int_y);
        let mut noise = 0.0;
        for di in -1..=1 {
            for dj in -1..=1 {
                noise += self.cell(
                    int_x as i32 + di,
                    int_y as i32 + dj,
                    frac_x - di as f32,
                    frac_y - dj as f32,
                );
            }
        }
        noise
    }

    fn cell(&self, i: i32, j: i32, x: f32, y: f32) -> f32 {
        let mut state = ((j as u32).wrapping_mul(1 << 16) ^ (i as u32)).wrapping_add(self.offset);
        if state == 0 {
            state = 1;
        }
        let mut uniform = move || {
            state = state.wrapping_mul(3_039_177_861);
            state as f32 / 4_294_967_296.0
        };
        let mean = self.impulse_density * self.kernel_radius * self.kernel_radius;
        let g = (-mean).exp();
        let mut count = 0u32;
        let mut t = uniform();
        while t > g {
            t *= uniform();
            count += 1;
        }
        let mut noise = 0.0;
        for _ in 0..count {
            let (xi, yi) = (uniform(), uniform());
            let wi = uniform() * 2.0 - 1.0;
            let (dx, dy) = ((x - xi) * self.kernel_radius, (y - yi) * self.kernel_radius);
            if dx * dx + dy * dy < self.kernel_radius * self.kernel_radius {
                let envelope =
                    self.k * (-std::f32::consts::PI * self.a * self.a * (dx * dx + dy * dy)).exp();
                let phase = 2.0
                    * std::f32::consts::PI
                    * self.f0
                    * (dx * self.omega0.cos() + dy * self.omega0.sin());
                noise += wi * envelope * phase.cos();
            }
        }
        noise
    }
}

fn image_points(side: usize) -> Vec<Vec2> {
    (0..side * side)
        .map(|i| Vec2::new((i % side) as f32, (i / side) as f32))
        .collect()
}

fn bench_noise(c: &mut Criterion) {
    let mut group = c.benchmark_group("noise_2d_256x256");
    let points = image_points(256);
    group.throughput(Throughput::Elements(points.len() as u64));
    let reference = Reference2009::new(64.0);
    group.bench_function(BenchmarkId::new("one_core", "reference_2009_scalar"), |b| {
        b.iter(|| {
            let mut acc = 0.0f32;
            for p in &points {
                acc += reference.eval(p.x, p.y);
            }
            black_box(acc)
        })
    });
    for (name, count, weights) in [
        (
            "poisson_uniform",
            ImpulseCount::Poisson,
            WeightDistribution::Uniform,
        ),
        (
            "fixed_bernoulli",
            ImpulseCount::Fixed,
            WeightDistribution::Bernoulli,
        ),
    ] {
        let noise = noise(count, weights, 64.0);
        group.bench_function(BenchmarkId::new("one_core", name), |b| {
            b.iter(|| {
                let mut evaluator = noise.evaluator();
                let mut acc = 0.0f32;
                for p in &points {
                    acc += evaluator.eval_2d(*p).value;
                }
                black_box(acc)
            })
        });
        group.bench_function(BenchmarkId::new("all_cores", name), |b| {
            b.iter(|| black_box(noise.eval_2d_batch(&points)))
        });
    }
    group.finish();

    let mut group = c.benchmark_group("noise_surface_128x128");
    let surface: Vec<SurfacePoint> = image_points(128)
        .iter()
        .map(|p| {
            SurfacePoint::with_projected_tangent(
                Vec3::new(p.x, 0.5 * p.y, p.y),
                Vec3::new(0.0, 1.0, -0.5).normalize(),
                Vec3::X,
            )
        })
        .collect();
    group.throughput(Throughput::Elements(surface.len() as u64));
    let n = noise(ImpulseCount::Fixed, WeightDistribution::Bernoulli, 64.0);
    group.bench_function("one_core", |b| {
        b.iter(|| {
            let mut evaluator = n.evaluator();
            let mut acc = 0.0f32;
            for p in &surface {
                acc += evaluator.eval_surface(p).value;
            }
            black_box(acc)
        })
    });
    // The same points filtered by their spacing (the footprint of a 128^2 render of them):
    // the cost of `--filter` (one more exp and two squared sums a kernel).
    let footprint = Footprint {
        dx: Vec3::X,
        dy: Vec3::new(0.0, 0.5, 1.0),
    };
    group.bench_function("filtered_one_core", |b| {
        b.iter(|| {
            let mut evaluator = n.evaluator();
            let mut acc = 0.0f32;
            for p in &surface {
                acc += evaluator.eval_surface_filtered(p, &footprint).sample.value;
            }
            black_box(acc)
        })
    });
    // A ring of the same kernel and impulses: an isotropic table's lifted frequencies, each
    // projected and rescaled to its magnitude (one division and one square root a kernel).
    let ring = noise_of(
        Spectrum::Ring {
            frequency: 0.0625,
            width: REFERENCE_WIDTH,
        },
        ImpulseCount::Fixed,
        WeightDistribution::Bernoulli,
        64.0,
    );
    group.bench_function("isotropic_one_core", |b| {
        b.iter(|| {
            let mut evaluator = ring.evaluator();
            let mut acc = 0.0f32;
            for p in &surface {
                acc += evaluator.eval_surface(p).value;
            }
            black_box(acc)
        })
    });
    group.finish();
}

fn bench_vertex_contrast(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes/boot.obj");
    let mesh = gabornorm::mesh::Mesh::load(&path)
        .expect("meshes/boot.obj (run gabornorm generate-meshes)");
    let (lo, hi) = mesh.bounds();
    let f0 = 40.0 / (hi - lo).length();
    let noise = GaborNoise::new(
        Spectrum::HexaLobe {
            frequencies: vec![f0],
            orientation: 0.0,
            width: f0 / 8.0,
        }
        .compile()
        .unwrap(),
        ImpulseConfig::default(),
    )
    .unwrap();
    let points: Vec<SurfacePoint> = mesh
        .positions
        .iter()
        .zip(&mesh.normals)
        .map(|(p, n)| SurfacePoint::with_projected_tangent(*p, *n, Vec3::X))
        .collect();
    let mut group = c.benchmark_group("boot_vertex_contrast");
    group.sample_size(10);
    group.throughput(Throughput::Elements(points.len() as u64));
    for samples in [16, 64] {
        let config = ContrastConfig {
            estimator: Estimator::Envelope,
            window: Window::Tangent,
            samples,
            stationarity: 2.0 / f0,
            iterations: 1,
        };
        group.bench_function(BenchmarkId::new("envelope_all_cores", samples), |b| {
            b.iter(|| black_box(contrast_at_points(&noise, &points, &config).unwrap()))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_noise, bench_vertex_contrast);
criterion_main!(benches);
