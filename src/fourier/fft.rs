//! A planner-caching 2D FFT for any image size, [`Fft2`], on [`crate::field::Field`]s and the spectra of
//! [`super::spectra`] (whose module documentation states the conventions).
//!
//! The real transform runs realfft over the rows, a cache-blocked transpose, then rustfft
//! over the columns; rows and columns are split into blocks processed in parallel by rayon,
//! each block owning its scratch buffers, so no allocation happens after [`Fft2::new`]
//! (and, for the complex transforms and the fused filter pass, their first call).

use std::f64::consts::TAU;
use std::ops::Range;
use std::sync::{Arc, Mutex, OnceLock};

use rayon::prelude::*;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};

/// The complex sample type of the spectra (rustfft's `Complex<f32>`).
pub use rustfft::num_complex::Complex32;

use super::spectra::{HalfSpectrum, SpectralMask};
use crate::error::{Error, Result};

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

/// Memory of image-space work per pixel (fields, half spectra, FFT scratch and the
/// normalization's images; `synth` measured 42 bytes at 2048^2).
pub const FOURIER_BYTES_PER_PIXEL: u64 = 64;

impl Fft2 {
    /// Plans the transforms of a `width x height` field (any size; plans are cached
    /// process-wide, so a second plan of the same size is cheap).
    pub fn new(width: usize, height: usize) -> Result<Fft2> {
        if width == 0 || height == 0 {
            return Err(Error::param(format!(
                "FFT size must be positive, got {width}x{height}"
            )));
        }
        // Every image-space job (synthesis, normalization, spectra, figures) plans its FFTs
        // here first: the memory budget is checked before any of its images exists.
        crate::budget::check_image(
            "image-space work (FFT, synthesis, normalization)",
            width.min(u32::MAX as usize) as u32,
            height.min(u32::MAX as usize) as u32,
            FOURIER_BYTES_PER_PIXEL,
        )?;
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
    /// that are added over all columns (diagnostics; use [`super::spectra::column_multiplicity`] to count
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
/// `cols x rows` row-major (the band of every column).
fn transpose<T: Copy + Send + Sync>(src: &[T], rows: usize, cols: usize, dst: &mut [T]) {
    assert_eq!(src.len(), rows * cols);
    assert_eq!(dst.len(), rows * cols);
    gather_columns(src, rows, cols, 0..cols, dst);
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
