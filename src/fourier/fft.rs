//! Fields, spectra and a planner-caching 2D FFT for any image size.
//!
//! Conventions, used everywhere in [`crate::fourier`]:
//! - A [`Field`] is row-major, `x` (column) fastest; frequencies are in cycles per pixel,
//!   `f.x` along the columns and `f.y` along the rows.
//! - The forward transform is unnormalized, `X[k] = sum_n x[n] exp(-2 pi i k.n / N)`; the
//!   inverse carries the `1 / (width * height)`, so `inverse(forward(x)) = x`.
//! - A real field's spectrum is stored as a [`HalfSpectrum`]: the `width / 2 + 1`
//!   non-negative `kx` columns (the others follow from Hermitian symmetry), *column-major*
//!   (`data[kx * height + ky]`): that is the layout the column pass leaves, so the forward and
//!   inverse real transforms need one transpose each, not two.
//!
//! The real transform runs realfft over the rows, a cache-blocked transpose, then rustfft
//! over the columns; rows and columns are split into blocks processed in parallel by rayon,
//! each block owning its scratch buffers, so no allocation happens after [`Fft2::new`]
//! (and, for the complex transforms and the fused filter pass, their first call).

use std::f64::consts::TAU;
use std::ops::Range;
use std::sync::{Arc, Mutex, OnceLock};

use glam::Vec2;
use rayon::prelude::*;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};

/// The complex sample type of the spectra (rustfft's `Complex<f32>`).
pub use rustfft::num_complex::Complex32;

use crate::error::{Error, Result};
use crate::field::{Edges, Field};

/// The signed frequency, in cycles per sample, of DFT bin `k` of a length-`n` transform
/// (`k <= n / 2` maps to `k / n`, the others to `(k - n) / n`).
#[inline]
pub fn bin_frequency(k: usize, n: usize) -> f32 {
    if 2 * k <= n {
        k as f32 / n as f32
    } else {
        (k as f32 - n as f32) / n as f32
    }
}

/// How many bins of the full spectrum half-spectrum column `kx` stands for: 1 for the DC
/// column and (even widths) the Nyquist column, 2 for the others.
#[inline]
pub fn column_multiplicity(kx: usize, width: usize) -> f64 {
    if kx == 0 || 2 * kx == width { 1.0 } else { 2.0 }
}

/// The spectrum of a real `width x height` field: columns `kx = 0..=width/2`, stored
/// column-major (`data[kx * height + ky]`), unnormalized (see the module conventions).
#[derive(Clone, Debug, PartialEq)]
pub struct HalfSpectrum {
    pub width: usize,
    pub height: usize,
    pub data: Vec<Complex32>,
}

impl HalfSpectrum {
    /// An all-zero spectrum for a `width x height` field.
    pub fn zeros(width: usize, height: usize) -> HalfSpectrum {
        HalfSpectrum {
            width,
            height,
            data: vec![Complex32::new(0.0, 0.0); (width / 2 + 1) * height],
        }
    }

    /// Number of stored columns, `width / 2 + 1`.
    pub fn columns(&self) -> usize {
        self.width / 2 + 1
    }

    /// The coefficient of bin `(kx, ky)`, `kx <= width / 2`.
    pub fn get(&self, kx: usize, ky: usize) -> Complex32 {
        self.data[kx * self.height + ky]
    }

    /// The frequency (cycles per pixel) of bin `(kx, ky)`.
    pub fn frequency(&self, kx: usize, ky: usize) -> Vec2 {
        Vec2::new(
            kx as f32 / self.width as f32,
            bin_frequency(ky, self.height),
        )
    }

    /// Total energy `sum |X|^2` over the full spectrum (each stored column counted with its
    /// [`column_multiplicity`]); the field's `sum x^2` is this divided by `width * height`.
    pub fn energy(&self) -> f64 {
        self.weighted_energy(|_, _| 1.0)
    }

    /// Like [`HalfSpectrum::energy`], each bin weighted by `weight(kx, ky)`.
    fn weighted_energy(&self, weight: impl Fn(usize, usize) -> f64 + Sync) -> f64 {
        let h = self.height;
        self.data
            .par_chunks(h)
            .enumerate()
            .map(|(kx, col)| {
                let m = column_multiplicity(kx, self.width);
                col.iter()
                    .enumerate()
                    .map(|(ky, c)| m * weight(kx, ky) * c.norm_sqr() as f64)
                    .sum::<f64>()
            })
            .sum()
    }

    /// The full power spectrum `|X|^2`, expanded by Hermitian symmetry.
    pub fn power(&self) -> PowerSpectrum {
        let (w, h) = (self.width, self.height);
        let mut data = vec![0.0f32; w * h];
        data.par_chunks_mut(w).enumerate().for_each(|(ky, row)| {
            for (kx, p) in row.iter_mut().enumerate() {
                *p = if kx <= w / 2 {
                    self.get(kx, ky).norm_sqr()
                } else {
                    self.get(w - kx, (h - ky) % h).norm_sqr()
                };
            }
        });
        PowerSpectrum {
            width: w,
            height: h,
            data,
        }
    }
}

/// A real function sampled on the bins of a [`HalfSpectrum`] (same size and layout): an
/// amplitude spectrum, a filter or a footprint.
#[derive(Clone, Debug, PartialEq)]
pub struct SpectralMask {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl SpectralMask {
    /// Samples `f(frequency)` on every half-spectrum bin of a `width x height` field.
    pub fn from_fn(width: usize, height: usize, f: impl Fn(Vec2) -> f32 + Sync) -> SpectralMask {
        let mut data = vec![0.0f32; (width / 2 + 1) * height];
        data.par_chunks_mut(height)
            .enumerate()
            .for_each(|(kx, col)| {
                let fx = kx as f32 / width as f32;
                for (ky, v) in col.iter_mut().enumerate() {
                    *v = f(Vec2::new(fx, bin_frequency(ky, height)));
                }
            });
        SpectralMask {
            width,
            height,
            data,
        }
    }

    /// The value at bin `(kx, ky)`.
    pub fn get(&self, kx: usize, ky: usize) -> f32 {
        self.data[kx * self.height + ky]
    }

    /// Largest value.
    pub fn max(&self) -> f32 {
        self.data.iter().copied().fold(f32::NEG_INFINITY, f32::max)
    }

    /// Multiplies `spectrum` bin by bin by this mask.
    pub fn apply(&self, spectrum: &mut HalfSpectrum) {
        assert_eq!(
            (self.width, self.height),
            (spectrum.width, spectrum.height),
            "mask and spectrum sizes differ"
        );
        spectrum
            .data
            .par_chunks_mut(1 << 12)
            .zip(self.data.par_chunks(1 << 12))
            .for_each(|(s, m)| s.iter_mut().zip(m).for_each(|(s, &m)| *s *= m));
    }

    /// The smallest range of columns `kx` outside which the mask is exactly zero (empty
    /// when it is zero everywhere).
    pub fn active_columns(&self) -> Range<usize> {
        let h = self.height;
        let active = |kx: &usize| self.data[kx * h..(kx + 1) * h].iter().any(|&v| v != 0.0);
        let columns = self.width / 2 + 1;
        match (0..columns).find(active) {
            None => 0..0,
            Some(first) => first..(0..columns).rev().find(active).unwrap_or(first) + 1,
        }
    }

    /// Sets to zero the values whose magnitude is below `relative` times the largest
    /// magnitude (e.g. `1e-9`: far below f32 resolution), so that [`Fft2::filter_real`] can
    /// skip the columns of a Gaussian's far tails.
    pub fn flush_below(&mut self, relative: f32) {
        let max = self.data.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        let cut = relative * max;
        self.data
            .iter_mut()
            .filter(|v| v.abs() < cut)
            .for_each(|v| *v = 0.0);
    }

    /// A 0/1 mask: 1 where this mask is `>= threshold`.
    pub fn threshold(&self, threshold: f32) -> SpectralMask {
        SpectralMask {
            width: self.width,
            height: self.height,
            data: self
                .data
                .iter()
                .map(|&v| if v >= threshold { 1.0 } else { 0.0 })
                .collect(),
        }
    }
}

/// A full power spectrum (or any real function on the full DFT grid), row-major, DC at
/// `(0, 0)` (not shifted).
#[derive(Clone, Debug, PartialEq)]
pub struct PowerSpectrum {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

/// A local maximum of a [`PowerSpectrum`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Peak {
    /// Where it is, cycles per pixel.
    pub frequency: Vec2,
    /// The (smoothed) value there.
    pub value: f32,
}

impl PowerSpectrum {
    /// The frequency (cycles per pixel) of bin `(kx, ky)`.
    pub fn frequency(&self, kx: usize, ky: usize) -> Vec2 {
        Vec2::new(
            bin_frequency(kx, self.width),
            bin_frequency(ky, self.height),
        )
    }

    /// The value at bin `(kx, ky)`.
    pub fn get(&self, kx: usize, ky: usize) -> f32 {
        self.data[ky * self.width + kx]
    }

    /// Sum of the values whose frequency satisfies `select`.
    pub fn sum_where(&self, select: impl Fn(Vec2) -> bool) -> f64 {
        let mut total = 0.0;
        for ky in 0..self.height {
            for kx in 0..self.width {
                if select(self.frequency(kx, ky)) {
                    total += self.get(kx, ky) as f64;
                }
            }
        }
        total
    }

    /// Power-weighted mean frequency and standard deviation (per axis, averaged) of the bins
    /// whose frequency satisfies `select`; `None` when they hold no power.
    pub fn centroid_where(&self, select: impl Fn(Vec2) -> bool) -> Option<(Vec2, f32)> {
        let (mut sw, mut sf, mut sf2) = (0.0f64, [0.0f64; 2], 0.0f64);
        for ky in 0..self.height {
            for kx in 0..self.width {
                let f = self.frequency(kx, ky);
                if select(f) {
                    let p = self.get(kx, ky) as f64;
                    sw += p;
                    sf[0] += p * f.x as f64;
                    sf[1] += p * f.y as f64;
                    sf2 += p * f.length_squared() as f64;
                }
            }
        }
        if sw <= 0.0 {
            return None;
        }
        let c = [sf[0] / sw, sf[1] / sw];
        let var = (sf2 / sw - c[0] * c[0] - c[1] * c[1]).max(0.0) / 2.0;
        Some((Vec2::new(c[0] as f32, c[1] as f32), var.sqrt() as f32))
    }

    /// The spectrum blurred by a periodic Gaussian of `sigma` bins (to find lobes in a noisy
    /// periodogram); `sigma <= 0` returns a copy.
    pub fn smoothed(&self, sigma: f32) -> PowerSpectrum {
        let field = Field {
            width: self.width,
            height: self.height,
            data: self.data.clone(),
        };
        PowerSpectrum {
            width: self.width,
            height: self.height,
            data: field.gaussian_blur(sigma, Edges::Wrap).data,
        }
    }

    /// Up to `count` strict local maxima (3x3, periodic), strongest first, at least
    /// `separation` cycles per pixel apart (weaker maxima closer to a stronger one are
    /// dropped), among the bins whose frequency satisfies `select`.
    pub fn peaks(&self, count: usize, separation: f32, select: impl Fn(Vec2) -> bool) -> Vec<Peak> {
        let (w, h) = (self.width, self.height);
        let mut candidates = Vec::new();
        for ky in 0..h {
            for kx in 0..w {
                let v = self.get(kx, ky);
                let f = self.frequency(kx, ky);
                if !select(f) {
                    continue;
                }
                let mut is_max = true;
                'n: for dy in [h - 1, 0, 1] {
                    for dx in [w - 1, 0, 1] {
                        if (dx, dy) != (0, 0) && self.get((kx + dx) % w, (ky + dy) % h) >= v {
                            is_max = false;
                            break 'n;
                        }
                    }
                }
                if is_max {
                    candidates.push(Peak {
                        frequency: f,
                        value: v,
                    });
                }
            }
        }
        candidates.sort_by(|a, b| b.value.total_cmp(&a.value));
        let mut out: Vec<Peak> = Vec::new();
        for c in candidates {
            if out.len() == count {
                break;
            }
            if out
                .iter()
                .all(|p| (p.frequency - c.frequency).length() >= separation)
            {
                out.push(c);
            }
        }
        out
    }

    /// The spectrum with DC moved to the centre (for display).
    pub fn shifted(&self) -> PowerSpectrum {
        let (w, h) = (self.width, self.height);
        let mut data = vec![0.0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                data[((y + h / 2) % h) * w + (x + w / 2) % w] = self.get(x, y);
            }
        }
        PowerSpectrum {
            width: w,
            height: h,
            data,
        }
    }
}

/// What a fused filter pass ([`Fft2::filter_real_with`]) measured on the way.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassStats {
    /// The two sums returned by the spectral callback, added over all columns.
    pub spectral: [f64; 2],
    /// Sum of the output values (row partial sums in f32, rows added in f64).
    pub sum: f64,
    /// Sum of the squared output values.
    pub sum_sq: f64,
    /// Smallest output value.
    pub min: f32,
    /// Largest output value.
    pub max: f32,
}

impl PassStats {
    fn empty() -> PassStats {
        PassStats {
            spectral: [0.0; 2],
            sum: 0.0,
            sum_sq: 0.0,
            min: f32::INFINITY,
            max: f32::NEG_INFINITY,
        }
    }

    fn merge(a: PassStats, b: PassStats) -> PassStats {
        PassStats {
            spectral: [a.spectral[0] + b.spectral[0], a.spectral[1] + b.spectral[1]],
            sum: a.sum + b.sum,
            sum_sq: a.sum_sq + b.sum_sq,
            min: a.min.min(b.min),
            max: a.max.max(b.max),
        }
    }
}

/// The process-wide planners: plans are built once per length and shared (`Arc`).
fn planners() -> &'static Mutex<(FftPlanner<f32>, RealFftPlanner<f32>)> {
    static PLANNERS: OnceLock<Mutex<(FftPlanner<f32>, RealFftPlanner<f32>)>> = OnceLock::new();
    PLANNERS.get_or_init(|| Mutex::new((FftPlanner::new(), RealFftPlanner::new())))
}

/// Scratch owned by one parallel block.
struct Lane {
    row: Vec<f32>,
    scratch: Vec<Complex32>,
}

/// A 2D FFT plan for one `width x height` size: real-to-complex forward, complex-to-real
/// inverse, and full complex transforms, with all buffers allocated up front (the complex
/// ones on first use).
pub struct Fft2 {
    width: usize,
    height: usize,
    r2c: Arc<dyn RealToComplex<f32>>,
    c2r: Arc<dyn ComplexToReal<f32>>,
    col_forward: Arc<dyn Fft<f32>>,
    col_inverse: Arc<dyn Fft<f32>>,
    row_forward: Arc<dyn Fft<f32>>,
    row_inverse: Arc<dyn Fft<f32>>,
    /// Row-major `height x (width/2+1)` staging buffer of the real transforms.
    work: Vec<Complex32>,
    /// Column-major staging buffer of the complex transforms (`width * height`, lazy).
    complex_work: Vec<Complex32>,
    /// Column-major half spectrum of the fused filter pass (lazy).
    columns: Vec<Complex32>,
    lanes: Vec<Lane>,
}

impl Fft2 {
    /// Plans the transforms of a `width x height` field (any size; plans are cached
    /// process-wide, so a second plan of the same size is cheap).
    pub fn new(width: usize, height: usize) -> Result<Fft2> {
        if width == 0 || height == 0 {
            return Err(Error::param(format!(
                "FFT size must be positive, got {width}x{height}"
            )));
        }
        let (r2c, c2r, col_forward, col_inverse, row_forward, row_inverse) = {
            let mut guard = planners().lock().unwrap_or_else(|e| e.into_inner());
            let (complex, real) = &mut *guard;
            (
                real.plan_fft_forward(width),
                real.plan_fft_inverse(width),
                complex.plan_fft_forward(height),
                complex.plan_fft_inverse(height),
                complex.plan_fft_forward(width),
                complex.plan_fft_inverse(width),
            )
        };
        let scratch_len = [
            r2c.get_scratch_len(),
            c2r.get_scratch_len(),
            col_forward.get_inplace_scratch_len(),
            col_inverse.get_inplace_scratch_len(),
            row_forward.get_inplace_scratch_len(),
            row_inverse.get_inplace_scratch_len(),
        ]
        .into_iter()
        .max()
        .unwrap_or(0);
        let lane_count = (4 * rayon::current_num_threads()).clamp(1, 256);
        let lanes = (0..lane_count)
            .map(|_| Lane {
                row: vec![0.0; width],
                scratch: vec![Complex32::new(0.0, 0.0); scratch_len],
            })
            .collect();
        Ok(Fft2 {
            width,
            height,
            r2c,
            c2r,
            col_forward,
            col_inverse,
            row_forward,
            row_inverse,
            work: vec![Complex32::new(0.0, 0.0); height * (width / 2 + 1)],
            complex_work: Vec::new(),
            columns: Vec::new(),
            lanes,
        })
    }

    /// Width of the planned field.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height of the planned field.
    pub fn height(&self) -> usize {
        self.height
    }

    /// A zero spectrum of this plan's size (to pass to [`Fft2::forward`]).
    pub fn make_spectrum(&self) -> HalfSpectrum {
        HalfSpectrum::zeros(self.width, self.height)
    }

    /// Forward real transform of the row-major `input` (`width * height` values) into
    /// `output`. The input is not modified.
    pub fn forward(&mut self, input: &[f32], output: &mut HalfSpectrum) {
        let (w, h, nx) = (self.width, self.height, self.width / 2 + 1);
        assert_eq!(input.len(), w * h, "input size");
        assert_eq!((output.width, output.height), (w, h), "spectrum size");
        let rows_per = h.div_ceil(self.lanes.len());
        let r2c = &self.r2c;
        input
            .par_chunks(rows_per * w)
            .zip(self.work.par_chunks_mut(rows_per * nx))
            .zip(self.lanes.par_iter_mut())
            .for_each(|((inp, out), lane)| {
                for (row, out_row) in inp.chunks_exact(w).zip(out.chunks_exact_mut(nx)) {
                    lane.row.copy_from_slice(row);
                    r2c.process_with_scratch(&mut lane.row, out_row, &mut lane.scratch)
                        .expect("r2c lengths");
                }
            });
        transpose(&self.work, h, nx, &mut output.data);
        let cols_per = nx.div_ceil(self.lanes.len());
        let col = &self.col_forward;
        output
            .data
            .par_chunks_mut(cols_per * h)
            .zip(self.lanes.par_iter_mut())
            .for_each(|(block, lane)| {
                col.process_with_scratch(block, &mut lane.scratch[..col.get_inplace_scratch_len()])
            });
    }

    /// Inverse real transform of `spectrum` into the row-major `output`, normalized by
    /// `1 / (width * height)`. The spectrum is used as scratch: its contents are garbage
    /// afterwards. A non-Hermitian spectrum gives the inverse of its Hermitian part's
    /// columns `kx = 0` and Nyquist taken as real (the imaginary residue is dropped).
    pub fn inverse(&mut self, spectrum: &mut HalfSpectrum, output: &mut [f32]) {
        let (w, h, nx) = (self.width, self.height, self.width / 2 + 1);
        assert_eq!(output.len(), w * h, "output size");
        assert_eq!((spectrum.width, spectrum.height), (w, h), "spectrum size");
        let cols_per = nx.div_ceil(self.lanes.len());
        let col = &self.col_inverse;
        spectrum
            .data
            .par_chunks_mut(cols_per * h)
            .zip(self.lanes.par_iter_mut())
            .for_each(|(block, lane)| {
                col.process_with_scratch(block, &mut lane.scratch[..col.get_inplace_scratch_len()])
            });
        transpose(&spectrum.data, nx, h, &mut self.work);
        let rows_per = h.div_ceil(self.lanes.len());
        let scale = 1.0 / (w * h) as f32;
        let c2r = &self.c2r;
        let even = w % 2 == 0;
        self.work
            .par_chunks_mut(rows_per * nx)
            .zip(output.par_chunks_mut(rows_per * w))
            .zip(self.lanes.par_iter_mut())
            .for_each(|((inp, out), lane)| {
                for (row, out_row) in inp.chunks_exact_mut(nx).zip(out.chunks_exact_mut(w)) {
                    row[0].im = 0.0;
                    if even {
                        row[nx - 1].im = 0.0;
                    }
                    c2r.process_with_scratch(row, out_row, &mut lane.scratch)
                        .expect("c2r lengths");
                    out_row.iter_mut().for_each(|v| *v *= scale);
                }
            });
    }

    /// Filters a real field in one fused pass: `output = post(IFFT(spectral(FFT(pre(input)))))`.
    ///
    /// `pre(y, input_row, row)` fills `row` (the values transformed) from row `y` of the
    /// input inside the forward row pass, so e.g. squaring or applying a gain costs no extra
    /// sweep; only the half-spectrum columns `kx` in `active` are kept, the others are taken
    /// as zero (their column transforms and transposes are skipped: a low-pass at scale `L`
    /// needs a few percent of them); `spectral(kx, column)` sees each active half-spectrum
    /// column (`column[ky]` is bin `(kx, ky)`, unnormalized) between the forward and the
    /// inverse column transforms, while it is in cache, may modify it, and returns two sums
    /// that are added over all columns (diagnostics; use [`column_multiplicity`] to count
    /// energies); `post` maps each normalized output value. Returns those sums and the
    /// sum, sum of squares, minimum and maximum of the output.
    ///
    /// Equivalent to [`Fft2::forward`], a change of the spectrum, [`Fft2::inverse`], with two
    /// sweeps over the spectrum fewer and no spectrum buffer for the caller.
    pub fn filter_real_with<P, S, Q>(
        &mut self,
        input: &[f32],
        pre: P,
        active: Range<usize>,
        spectral: S,
        output: &mut [f32],
        post: Q,
    ) -> PassStats
    where
        P: Fn(usize, &[f32], &mut [f32]) + Sync,
        S: Fn(usize, &mut [Complex32]) -> [f64; 2] + Sync,
        Q: Fn(f32) -> f32 + Sync,
    {
        let (w, h, nx) = (self.width, self.height, self.width / 2 + 1);
        assert_eq!(input.len(), w * h, "input size");
        assert_eq!(output.len(), w * h, "output size");
        let lanes = self.lanes.len();
        let rows_per = h.div_ceil(lanes);
        let r2c = &self.r2c;
        input
            .par_chunks(rows_per * w)
            .zip(self.work.par_chunks_mut(rows_per * nx))
            .zip(self.lanes.par_iter_mut())
            .enumerate()
            .for_each(|(b, ((inp, out), lane))| {
                for (r, (row, out_row)) in inp
                    .chunks_exact(w)
                    .zip(out.chunks_exact_mut(nx))
                    .enumerate()
                {
                    pre(b * rows_per + r, row, &mut lane.row);
                    r2c.process_with_scratch(&mut lane.row, out_row, &mut lane.scratch)
                        .expect("r2c lengths");
                }
            });
        if self.columns.len() != nx * h {
            self.columns = vec![Complex32::new(0.0, 0.0); nx * h];
        }
        let active = active.start.min(nx)..active.end.min(nx);
        let count = active.len();
        let c0 = active.start;
        gather_columns(
            &self.work,
            h,
            nx,
            active.clone(),
            &mut self.columns[..count * h],
        );
        let cols_per = count.div_ceil(lanes).max(1);
        let (fwd, inv) = (&self.col_forward, &self.col_inverse);
        let spectral_sums = self.columns[..count * h]
            .par_chunks_mut(cols_per * h)
            .zip(self.lanes.par_iter_mut())
            .enumerate()
            .map(|(b, (block, lane))| {
                let mut acc = [0.0f64; 2];
                for (j, col) in block.chunks_exact_mut(h).enumerate() {
                    fwd.process_with_scratch(
                        col,
                        &mut lane.scratch[..fwd.get_inplace_scratch_len()],
                    );
                    let r = spectral(c0 + b * cols_per + j, col);
                    acc[0] += r[0];
                    acc[1] += r[1];
                    inv.process_with_scratch(
                        col,
                        &mut lane.scratch[..inv.get_inplace_scratch_len()],
                    );
                }
                acc
            })
            .reduce(|| [0.0; 2], |a, b| [a[0] + b[0], a[1] + b[1]]);
        scatter_columns(&self.columns[..count * h], h, nx, active, &mut self.work);
        let scale = 1.0 / (w * h) as f32;
        let c2r = &self.c2r;
        let even = w % 2 == 0;
        let mut stats = self
            .work
            .par_chunks_mut(rows_per * nx)
            .zip(output.par_chunks_mut(rows_per * w))
            .zip(self.lanes.par_iter_mut())
            .map(|((inp, out), lane)| {
                let mut st = PassStats::empty();
                for (row, out_row) in inp.chunks_exact_mut(nx).zip(out.chunks_exact_mut(w)) {
                    row[0].im = 0.0;
                    if even {
                        row[nx - 1].im = 0.0;
                    }
                    c2r.process_with_scratch(row, out_row, &mut lane.scratch)
                        .expect("c2r lengths");
                    row_stats(out_row, scale, &post, &mut st);
                }
                st
            })
            .reduce(PassStats::empty, PassStats::merge);
        stats.spectral = spectral_sums;
        stats
    }

    /// [`Fft2::filter_real_with`] with a mask: `post(IFFT(mask * FFT(pre(input))))`, the
    /// columns where the mask is zero skipped ([`SpectralMask::active_columns`]).
    pub fn filter_real(
        &mut self,
        input: &[f32],
        pre: impl Fn(f32) -> f32 + Sync,
        mask: &SpectralMask,
        output: &mut [f32],
        post: impl Fn(f32) -> f32 + Sync,
    ) -> PassStats {
        assert_eq!(
            (mask.width, mask.height),
            (self.width, self.height),
            "mask size"
        );
        let h = self.height;
        self.filter_real_with(
            input,
            |_, row, dst| dst.iter_mut().zip(row).for_each(|(d, &v)| *d = pre(v)),
            mask.active_columns(),
            |kx, col| {
                let m = &mask.data[kx * h..(kx + 1) * h];
                col.iter_mut().zip(m).for_each(|(c, &m)| *c *= m);
                [0.0; 2]
            },
            output,
            post,
        )
    }

    /// In-place full complex forward 2D transform of the row-major `data`
    /// (`width * height`), unnormalized.
    pub fn complex_forward(&mut self, data: &mut [Complex32]) {
        self.complex(data, false);
    }

    /// In-place full complex inverse 2D transform of the row-major `data`, normalized by
    /// `1 / (width * height)`.
    pub fn complex_inverse(&mut self, data: &mut [Complex32]) {
        self.complex(data, true);
        let scale = 1.0 / (self.width * self.height) as f32;
        data.par_chunks_mut(1 << 12)
            .for_each(|c| c.iter_mut().for_each(|v| *v *= scale));
    }

    fn complex(&mut self, data: &mut [Complex32], inverse: bool) {
        let (w, h) = (self.width, self.height);
        assert_eq!(data.len(), w * h, "complex data size");
        if self.complex_work.len() != w * h {
            self.complex_work = vec![Complex32::new(0.0, 0.0); w * h];
        }
        let (row, col) = if inverse {
            (&self.row_inverse, &self.col_inverse)
        } else {
            (&self.row_forward, &self.col_forward)
        };
        let rows_per = h.div_ceil(self.lanes.len());
        data.par_chunks_mut(rows_per * w)
            .zip(self.lanes.par_iter_mut())
            .for_each(|(block, lane)| {
                row.process_with_scratch(block, &mut lane.scratch[..row.get_inplace_scratch_len()])
            });
        transpose(data, h, w, &mut self.complex_work);
        let cols_per = w.div_ceil(self.lanes.len());
        self.complex_work
            .par_chunks_mut(cols_per * h)
            .zip(self.lanes.par_iter_mut())
            .for_each(|(block, lane)| {
                col.process_with_scratch(block, &mut lane.scratch[..col.get_inplace_scratch_len()])
            });
        transpose(&self.complex_work, w, h, data);
    }
}

/// Applies `post(v * scale)` to a row and adds its sum, sum of squares, min and max to
/// `st`, with 8 independent accumulators so the loop vectorizes.
#[inline]
fn row_stats(row: &mut [f32], scale: f32, post: &impl Fn(f32) -> f32, st: &mut PassStats) {
    const L: usize = 8;
    let (mut s1, mut s2) = ([0.0f32; L], [0.0f32; L]);
    let (mut lo, mut hi) = ([f32::INFINITY; L], [f32::NEG_INFINITY; L]);
    let mut chunks = row.chunks_exact_mut(L);
    for chunk in &mut chunks {
        for i in 0..L {
            let v = post(chunk[i] * scale);
            chunk[i] = v;
            s1[i] += v;
            s2[i] += v * v;
            lo[i] = lo[i].min(v);
            hi[i] = hi[i].max(v);
        }
    }
    for v in chunks.into_remainder() {
        *v = post(*v * scale);
        s1[0] += *v;
        s2[0] += *v * *v;
        lo[0] = lo[0].min(*v);
        hi[0] = hi[0].max(*v);
    }
    st.sum += s1.iter().map(|&v| v as f64).sum::<f64>();
    st.sum_sq += s2.iter().map(|&v| v as f64).sum::<f64>();
    st.min = lo.iter().copied().fold(st.min, f32::min);
    st.max = hi.iter().copied().fold(st.max, f32::max);
}

/// Cache-blocked parallel transpose: `src` is `rows x cols` row-major, `dst` becomes
/// `cols x rows` row-major.
pub fn transpose<T: Copy + Send + Sync>(src: &[T], rows: usize, cols: usize, dst: &mut [T]) {
    const B: usize = 32;
    assert_eq!(src.len(), rows * cols);
    assert_eq!(dst.len(), rows * cols);
    dst.par_chunks_mut(B * rows)
        .enumerate()
        .for_each(|(jb, block)| {
            let j0 = jb * B;
            let jn = block.len() / rows;
            for i0 in (0..rows).step_by(B) {
                for i in i0..(i0 + B).min(rows) {
                    let line = &src[i * cols + j0..i * cols + j0 + jn];
                    for (dj, &v) in line.iter().enumerate() {
                        block[dj * rows + i] = v;
                    }
                }
            }
        });
}

/// `columns[(kx - c0) * h + ky] = work[ky * nx + kx]` for `kx` in `range` (`work` is
/// `h x nx` row-major): the transpose of a band of columns, cache-blocked and parallel.
fn gather_columns<T: Copy + Send + Sync>(
    work: &[T],
    h: usize,
    nx: usize,
    range: Range<usize>,
    columns: &mut [T],
) {
    const B: usize = 32;
    let c0 = range.start;
    columns
        .par_chunks_mut(B * h)
        .enumerate()
        .for_each(|(jb, block)| {
            let j0 = c0 + jb * B;
            let jn = block.len() / h;
            for i0 in (0..h).step_by(B) {
                for i in i0..(i0 + B).min(h) {
                    let line = &work[i * nx + j0..i * nx + j0 + jn];
                    for (dj, &v) in line.iter().enumerate() {
                        block[dj * h + i] = v;
                    }
                }
            }
        });
}

/// The inverse of [`gather_columns`]: writes the band back into `work` and zeroes the
/// columns outside `range`.
fn scatter_columns<T: Copy + Send + Sync + Default>(
    columns: &[T],
    h: usize,
    nx: usize,
    range: Range<usize>,
    work: &mut [T],
) {
    const B: usize = 32;
    let (c0, c1) = (range.start, range.end);
    work.par_chunks_mut(B * nx)
        .enumerate()
        .for_each(|(ib, block)| {
            let i0 = ib * B;
            let rows = block.len() / nx;
            for r in 0..rows {
                block[r * nx..r * nx + c0].fill(T::default());
                block[r * nx + c1..(r + 1) * nx].fill(T::default());
            }
            for j0 in (c0..c1).step_by(B) {
                for j in j0..(j0 + B).min(c1) {
                    let col = &columns[(j - c0) * h + i0..(j - c0) * h + i0 + rows];
                    for (r, &v) in col.iter().enumerate() {
                        block[r * nx + j] = v;
                    }
                }
            }
        });
}

/// Direct O(N^2) 2D DFT in f64 of the row-major complex `input` (`width * height`), with
/// the same convention as [`Fft2`] (unnormalized forward, `1/N` inverse). For tests.
pub fn dft2_direct(
    input: &[Complex32],
    width: usize,
    height: usize,
    inverse: bool,
) -> Vec<Complex32> {
    assert_eq!(input.len(), width * height);
    let sign = if inverse { 1.0 } else { -1.0 };
    let scale = if inverse {
        1.0 / (width * height) as f64
    } else {
        1.0
    };
    (0..width * height)
        .into_par_iter()
        .map(|k| {
            let (kx, ky) = (k % width, k / width);
            let (mut re, mut im) = (0.0f64, 0.0f64);
            for y in 0..height {
                for x in 0..width {
                    let phase = sign
                        * TAU
                        * (((kx * x) % width) as f64 / width as f64
                            + ((ky * y) % height) as f64 / height as f64);
                    let v = input[y * width + x];
                    let (s, c) = phase.sin_cos();
                    re += v.re as f64 * c - v.im as f64 * s;
                    im += v.re as f64 * s + v.im as f64 * c;
                }
            }
            Complex32::new((re * scale) as f32, (im * scale) as f32)
        })
        .collect()
}
