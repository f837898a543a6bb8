//! The image-space toolkit: 2D FFTs and quality-mode renormalization (5 iterations, the
//! seed's bi-lobe, L = 24 px, diagnostics off).
//!
//! Run: `cargo bench --bench fourier` (`cargo bench --bench fourier -- none` for the
//! summary alone). After criterion's groups a summary is printed per size: one real
//! forward+inverse 2D pair, one complex pair, one fused filter pass over all columns, the
//! two fused passes of an iteration as the loop runs them (pruned to the columns where the
//! low-pass or the footprint is non-zero), a quality run, the share of the run spent in
//! those FFT passes, the run against 10 real pairs (the unfused, unpruned cost of the FFTs
//! alone: 2 pairs per iteration), and the memory held by the renormalizer's buffers.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use gabornorm::fourier::HalfSpectrum;
use gabornorm::fourier::{Complex32, Fft2};
use gabornorm::fourier::{RenormConfig, Renormalizer, SpectralMask, amplitude, synthesize};
use gabornorm::spectrum::Spectrum;

const SIZES: [usize; 3] = [512, 1024, 2048];
const ITERATIONS: usize = 5;

fn spectrum() -> Spectrum {
    Spectrum::BiLobe {
        frequency: 1.0 / 16.0,
        orientation: 0.5,
        width: 1.0 / 128.0,
    }
}

fn config() -> RenormConfig {
    RenormConfig {
        diagnostics: false,
        ..RenormConfig::new(24.0)
    }
}

struct Setup {
    fft: Fft2,
    field: gabornorm::field::Field,
    renormalizer: Renormalizer,
}

fn setup(n: usize) -> Setup {
    let s = spectrum();
    let field = synthesize(&s, n, n, 1).unwrap();
    let k = amplitude(&s, n, n).unwrap();
    Setup {
        fft: Fft2::new(n, n).unwrap(),
        renormalizer: Renormalizer::new(n, n, Some(&k), &config()).unwrap(),
        field,
    }
}

fn real_pair(fft: &mut Fft2, spectrum: &mut HalfSpectrum, input: &[f32], output: &mut [f32]) {
    fft.forward(input, spectrum);
    fft.inverse(spectrum, output);
}

fn benches(c: &mut Criterion) {
    let mut group = c.benchmark_group("fft2_real_pair");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(4));
    for n in SIZES {
        let mut s = setup(n);
        let mut spectrum = s.fft.make_spectrum();
        let mut out = vec![0.0f32; n * n];
        group.bench_function(BenchmarkId::from_parameter(n), |b| {
            b.iter(|| {
                real_pair(
                    &mut s.fft,
                    &mut spectrum,
                    black_box(&s.field.data),
                    &mut out,
                )
            })
        });
    }
    group.finish();
    let mut group = c.benchmark_group("fft2_complex_pair");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(4));
    for n in SIZES {
        let mut fft = Fft2::new(n, n).unwrap();
        let mut data = vec![Complex32::new(0.5, 0.25); n * n];
        group.bench_function(BenchmarkId::from_parameter(n), |b| {
            b.iter(|| {
                fft.complex_forward(black_box(&mut data));
                fft.complex_inverse(&mut data);
            })
        });
    }
    group.finish();
    let mut group = c.benchmark_group("renorm_quality5");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8));
    for n in SIZES {
        let mut s = setup(n);
        group.bench_function(BenchmarkId::from_parameter(n), |b| {
            b.iter(|| s.renormalizer.run(black_box(&s.field)).unwrap())
        });
    }
    group.finish();
}

/// Fastest wall time of `runs` calls (after one warm-up call): the least disturbed by
/// other processes on a shared machine.
fn fastest(runs: usize, mut f: impl FnMut()) -> f64 {
    f();
    let t: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .collect();
    t.into_iter().fold(f64::INFINITY, f64::min)
}

fn summary(_: &mut Criterion) {
    println!(
        "\nsummary ({} rayon threads), fastest of 5 to 11 runs, milliseconds:\n\
         size | real pair | complex pair | fused pass, all columns | low-pass pass (pruned) | \
         footprint pass (pruned) | quality x{ITERATIONS} run | share in FFT passes | run / 10 real pairs | \
         Renormalizer::new | buffers",
        rayon::current_num_threads()
    );
    for n in SIZES {
        let runs = if n >= 2048 { 5 } else { 11 };
        let mut s = setup(n);
        let k = amplitude(&spectrum(), n, n).unwrap();
        let start = Instant::now();
        black_box(Renormalizer::new(n, n, Some(&k), &config()).unwrap());
        let setup_time = start.elapsed().as_secs_f64();
        let mut out = vec![0.0f32; n * n];
        let mut spectrum = s.fft.make_spectrum();
        let pair = fastest(runs, || {
            real_pair(&mut s.fft, &mut spectrum, &s.field.data, &mut out)
        });
        let mut data = vec![Complex32::new(0.5, 0.25); n * n];
        let complex = fastest(runs, || {
            s.fft.complex_forward(&mut data);
            s.fft.complex_inverse(&mut data);
        });
        // The two fused passes of an iteration, as the loop runs them.
        let mut low = gabornorm::fourier::low_pass(n, n, 24.0);
        low.flush_below(1e-9);
        let mut footprint = k.threshold(1e-3 * k.max());
        footprint.data[0] = 0.0;
        let mut pass = |mask: &SpectralMask, all: bool, input: &[f32], out: &mut [f32]| {
            let h = n;
            let active = if all {
                0..n / 2 + 1
            } else {
                mask.active_columns()
            };
            fastest(runs, || {
                s.fft.filter_real_with(
                    input,
                    |_, row, dst| dst.iter_mut().zip(row).for_each(|(d, &v)| *d = v * v),
                    active.clone(),
                    |kx, col| {
                        let m = &mask.data[kx * h..(kx + 1) * h];
                        col.iter_mut().zip(m).for_each(|(c, &m)| *c *= m);
                        [0.0; 2]
                    },
                    out,
                    |v| v.abs().sqrt(),
                );
            })
        };
        let fused_all = pass(&low, true, &s.field.data, &mut out);
        let low_pass = pass(&low, false, &s.field.data, &mut out);
        let foot = pass(&footprint, false, &s.field.data, &mut out);
        let run = fastest(runs, || {
            black_box(s.renormalizer.run(&s.field).unwrap());
        });
        let in_passes = ITERATIONS as f64 * (low_pass + foot);
        // im + contrast + spare (f32), the FFT's two staging buffers (N/2+1 columns of complex
        // each), filter + footprint + support masks (N/2 f32 each): 6.5 f32 images; the
        // outputs (image, contrast) add 2.
        let mib = (n * n * 4) as f64 / (1 << 20) as f64;
        println!(
            "{n:>5} | {:7.2} | {:7.2} | {:7.2} | {:7.2} | {:7.2} | {:7.1} | {:5.1} % | {:4.2} | {:6.1} | {:.0} MiB (+{:.0} MiB outputs)",
            pair * 1e3,
            complex * 1e3,
            fused_all * 1e3,
            low_pass * 1e3,
            foot * 1e3,
            run * 1e3,
            100.0 * in_passes / run,
            run / (2.0 * ITERATIONS as f64 * pair),
            setup_time * 1e3,
            6.5 * mib,
            2.0 * mib,
        );
        println!(
            "      active columns: low-pass {:?}, footprint {:?} of {}",
            low.active_columns(),
            footprint.active_columns(),
            n / 2 + 1
        );
    }
}

criterion_group!(fourier, benches, summary);
criterion_main!(fourier);
