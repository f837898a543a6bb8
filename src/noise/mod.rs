//! Sparse-convolution Gabor noise (Lagae et al. 2009) with per-impulse frequencies drawn from
//! a sampling table (Galerne et al. 2012): 2D, solid 3D and surface noise, each returning the
//! real part and its quadrature (the same impulses with sin instead of cos) in one pass.
//! `shaders/noise.wgsl` is the GPU twin, bit for bit in its integer decisions.
//!
//! Impulses live on a grid of cells whose size is the kernel radius `r`, so a point sees the
//! 3x3 (2D) or 3x3x3 (3D) cells around its own. Every random decision comes from
//! [`crate::hash`], which the WGSL shaders reproduce bit for bit.
//!
//! Most of those candidates lie out of reach (the disc is 35 % of the 3x3 square, the ball
//! 15 % of the 3x3x3 cube), so the CPU evaluator culls them once per *sub-cell*: the centre
//! cell is split into 4x4 (2D) or 4x4x4 (3D) sub-cells and each sub-cell keeps only the impulses
//! within one radius of its box. The sum is the same (the culled kernels were exactly zero);
//! the GPU keeps the plain 3^d loop, where divergent lists would cost more than they save.

pub(crate) mod kernel;
#[cfg(feature = "noise")]
mod noise_fn;

mod config;
mod evaluator;
mod filter;
mod impulses;
mod sample;
mod variance;

pub use config::{ImpulseConfig, ImpulseCount, WeightDistribution};
pub use evaluator::Evaluator;
pub use filter::{KEPT_SAMPLES, normal_basis};
pub use impulses::{impulse_count, impulse_weight};
pub use kernel::LN_20;
pub use sample::{FilteredSample, Footprint, NoiseSample, SurfacePoint};

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::spectrum::{SamplingTable, TABLE_SIZE};

/// Gabor noise ready to evaluate: the spectrum's table in cell units and the impulse
/// process. Plain data, cheap to clone; the GPU path uploads the same numbers.
///
/// Points are evaluated one at a time like a noise-rs source ([`GaborNoise::eval_2d`],
/// `eval_solid`, `eval_surface`; with the `noise` feature it is a `noise::NoiseFn`), in
/// parallel batches (`eval_2d_batch`, ...), or through an [`Evaluator`] that keeps the
/// generated cells between calls.
///
/// ```
/// use gabornorm::noise::{GaborNoise, ImpulseConfig};
/// use gabornorm::spectrum::Spectrum;
///
/// // Stripes with a 16-unit wavelength, at 30 degrees.
/// let spectrum = Spectrum::BiLobe { frequency: 1.0 / 16.0, orientation: 0.5, width: 1.0 / 128.0 };
/// let noise = GaborNoise::new(spectrum.compile()?, ImpulseConfig::default())?;
/// let v = noise.eval_2d(glam::Vec2::new(3.0, 4.0)).value / noise.variance_2d().sqrt();
/// assert!(v.is_finite() && v.abs() < 10.0);
/// # Ok::<(), gabornorm::Error>(())
/// ```
#[derive(Clone, Debug)]
pub struct GaborNoise {
    /// Identifies this noise's cells in the thread-local evaluator scratch (clones share
    /// it: they make the same cells).
    id: u64,
    table: SamplingTable,
    config: ImpulseConfig,
    /// Kernel radius = cell size, world units.
    radius: f32,
    /// `1 / radius`, computed once so every evaluator rounds the same way.
    inv_radius: f32,
    /// Surface and solid noise's table frequencies in cycles per cell
    /// ([`SamplingTable::surface_frequencies`]).
    cell_frequencies: Vec<Vec3>,
    /// The table's own frequencies in cycles per cell, for 2D noise: `cell_frequencies`
    /// again except for an isotropic table, whose planar entries these are.
    plane_frequencies: Vec<Vec3>,
    /// The table frequencies [`GaborNoise::kept_variance`] averages over (cells units),
    /// by component, for the vectorized sum.
    kept_frequencies: [[f32; KEPT_SAMPLES]; 3],
    /// Mean impulses per cell in 2D and in 3D.
    mean_per_cell: [f32; 2],
    /// The analytic variances of 2D and of solid/surface noise.
    variance: [f32; 2],
}

/// Largest number of impulses a cell may hold (bounds the Poisson loop and memory).
pub const MAX_IMPULSES_PER_CELL: u32 = 256;

impl GaborNoise {
    /// Prepares the noise for `table` and `config`; errors on out-of-range parameters.
    pub fn new(table: SamplingTable, config: ImpulseConfig) -> Result<Self> {
        let n = config.impulses_per_kernel;
        if !(n.is_finite() && (1.0..=1024.0).contains(&n)) {
            return Err(Error::param(format!(
                "impulses per kernel must be in [1, 1024], got {n}"
            )));
        }
        if table.frequencies.len() != TABLE_SIZE {
            return Err(Error::param("sampling table has the wrong size"));
        }
        let a = table.kernel_a();
        if !(a.is_finite() && a > 0.0) {
            return Err(Error::param("kernel bandwidth must be positive"));
        }
        // Truncate where the Gaussian falls to 5 %: exp(-pi a^2 r^2) = 0.05.
        let radius = (kernel::LN_20 / std::f32::consts::PI).sqrt() / a;
        let in_cells = |frequencies: &[Vec3]| frequencies.iter().map(|f| *f * radius).collect();
        let cell_frequencies: Vec<Vec3> = in_cells(&table.surface_frequencies());
        let plane_frequencies: Vec<Vec3> = in_cells(&table.frequencies);
        // The planar entries: an isotropic table's share is estimated in the tangent plane
        // from them (evenly spread angles, which no projection bunches together).
        let mut kept_frequencies = [[0.0; KEPT_SAMPLES]; 3];
        for j in 0..KEPT_SAMPLES {
            let f = plane_frequencies[j * (TABLE_SIZE / KEPT_SAMPLES)];
            for (axis, component) in kept_frequencies.iter_mut().zip(f.to_array()) {
                axis[j] = component;
            }
        }
        let mean_2d = n / std::f32::consts::PI;
        let mean_3d = n / (4.0 / 3.0 * std::f32::consts::PI);
        let mean_per_cell = [mean_2d, mean_3d];
        if mean_2d > MAX_IMPULSES_PER_CELL as f32 / 2.0 {
            return Err(Error::param("too many impulses per kernel"));
        }
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let mut noise = GaborNoise {
            id: NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            table,
            config,
            radius,
            inv_radius: 1.0 / radius,
            cell_frequencies,
            plane_frequencies,
            kept_frequencies,
            mean_per_cell,
            variance: [0.0; 2],
        };
        noise.variance = [noise.analytic_variance_2d(), noise.analytic_variance_3d()];
        Ok(noise)
    }

    /// The spectrum's sampling table (world units).
    pub fn table(&self) -> &SamplingTable {
        &self.table
    }

    /// The impulse process parameters.
    pub fn config(&self) -> &ImpulseConfig {
        &self.config
    }

    /// Kernel radius (and cell size) in world units.
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// `1 / radius` as used by every evaluator.
    pub fn inv_radius(&self) -> f32 {
        self.inv_radius
    }

    /// Table frequencies in cycles per cell (what the shaders read).
    pub fn cell_frequencies(&self) -> &[Vec3] {
        &self.cell_frequencies
    }

    /// The integer impulse count of a fixed-count cell, 2D (`dims = 2`) or 3D.
    pub fn fixed_count(&self, dims: usize) -> u32 {
        (self.mean(dims).round() as u32).clamp(1, MAX_IMPULSES_PER_CELL)
    }

    /// `exp(-mean)`: the Poisson loop's threshold, 2D or 3D.
    pub fn poisson_threshold(&self, dims: usize) -> f32 {
        (-self.mean(dims)).exp()
    }

    fn mean(&self, dims: usize) -> f32 {
        self.mean_per_cell[usize::from(dims == 3)]
    }

    /// Analytic variance of 2D noise: `lambda E[w^2] (1 + m) / (4 a^2)`, times the share of
    /// the squared kernel inside the truncation disc (`1 - 0.05^2`); `m` is the table's mean
    /// `exp(-2 pi |f|^2 / a^2)` (Lagae et al. 2009, generalized to a PSD).
    pub fn variance_2d(&self) -> f32 {
        self.variance[0]
    }

    /// Analytic variance of solid and surface noise (the 3D Gaussian envelope, harmonic in
    /// the tangent plane for surfaces): `lambda E[w^2] (1 + m) / (4 sqrt(2) a^3)` times the
    /// share of the squared kernel inside the truncation ball.
    pub fn variance_3d(&self) -> f32 {
        self.variance[1]
    }

    /// 2D noise at `p` (world units).
    pub fn eval_2d(&self, p: Vec2) -> NoiseSample {
        self.with_evaluator(|e| e.eval_2d(p))
    }

    /// Solid 3D noise at `p`.
    pub fn eval_solid(&self, p: Vec3) -> NoiseSample {
        self.with_evaluator(|e| e.eval_solid(p))
    }

    /// Surface noise at a shading point.
    pub fn eval_surface(&self, point: &SurfacePoint) -> NoiseSample {
        self.with_evaluator(|e| e.eval_surface(point))
    }

    /// Filtered surface noise at a shading point (see [`Evaluator::eval_surface_filtered`]).
    pub fn eval_surface_filtered(
        &self,
        point: &SurfacePoint,
        footprint: &Footprint,
    ) -> FilteredSample {
        self.with_evaluator(|e| e.eval_surface_filtered(point, footprint))
    }

    /// 2D noise at many points, in parallel (nearby consecutive points share impulses).
    pub fn eval_2d_batch(&self, points: &[Vec2]) -> Vec<NoiseSample> {
        self.batch(points, |e, p| e.eval_2d(*p))
    }

    /// Solid noise at many points, in parallel.
    pub fn eval_solid_batch(&self, points: &[Vec3]) -> Vec<NoiseSample> {
        self.batch(points, |e, p| e.eval_solid(*p))
    }

    /// Surface noise at many shading points, in parallel.
    pub fn eval_surface_batch(&self, points: &[SurfacePoint]) -> Vec<NoiseSample> {
        self.batch(points, |e, p| e.eval_surface(p))
    }

    fn batch<T: Sync>(
        &self,
        points: &[T],
        eval: impl Fn(&mut Evaluator<'_>, &T) -> NoiseSample + Sync,
    ) -> Vec<NoiseSample> {
        let mut out = vec![NoiseSample::default(); points.len()];
        // Each worker's own scratch, kept across chunks (and calls): its culled neighbourhoods
        // serve the next chunk, which lies next to the last in raster order.
        out.par_chunks_mut(1024)
            .zip(points.par_chunks(1024))
            .for_each(|(out, points)| {
                self.with_evaluator(|evaluator| {
                    for (o, p) in out.iter_mut().zip(points) {
                        *o = eval(evaluator, p);
                    }
                })
            });
        out
    }
}
