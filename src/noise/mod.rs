//! Sparse-convolution Gabor noise (Lagae et al. 2009) with per-impulse frequencies drawn from
//! a sampling table (Galerne et al. 2012): 2D, solid 3D and surface noise, each returning the
//! real part and its quadrature (the same impulses with sin instead of cos) in one pass.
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

pub use kernel::LN_20;

use glam::{IVec3, Vec2, Vec3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::hash::{cell_key, stream, unit_float};
use crate::spectrum::{FrequencyFrame, SamplingTable, TABLE_BITS, TABLE_SIZE};
use kernel::{
    BatchView, FilterAxes, ImpulseBatch, sum_plane, sum_tangent, sum_tangent_filtered, sum_world,
    sum_world_filtered,
};

/// How many impulses a cell holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ImpulseCount {
    /// A Poisson number with the configured mean (the 2009 reference), drawn by Knuth's
    /// product method with products and comparisons only.
    Poisson,
    /// The mean rounded to an integer in every cell ("stratified Poisson"): no count loop,
    /// faster convergence; the density used by the analytic variance is the rounded one.
    #[default]
    Fixed,
}

/// The distribution of impulse weights.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum WeightDistribution {
    /// Uniform in `[-1, 1]` (`E[w^2] = 1/3`), as in Lagae et al. 2009.
    Uniform,
    /// `+-1` with equal probability (`E[w^2] = 1`): converges faster to a Gaussian field.
    #[default]
    Bernoulli,
}

/// Parameters of the impulse process, independent of the spectrum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpulseConfig {
    /// Expected number of impulses whose kernel covers a point (the 2009 paper's `N`).
    pub impulses_per_kernel: f32,
    pub count: ImpulseCount,
    pub weights: WeightDistribution,
    /// User seed: different seeds give unrelated noises.
    pub seed: u32,
}

impl Default for ImpulseConfig {
    fn default() -> Self {
        ImpulseConfig {
            impulses_per_kernel: crate::presets::IMPULSES_PER_KERNEL,
            count: ImpulseCount::Fixed,
            weights: WeightDistribution::Bernoulli,
            seed: crate::presets::SEED,
        }
    }
}

/// One evaluation: the noise `value` (real part) and its `quadrature` (imaginary part).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoiseSample {
    pub value: f32,
    pub quadrature: f32,
}

impl NoiseSample {
    /// `0.5 |n_c|^2`: the instantaneous energy, whose mean equals the variance of `value`.
    pub fn energy(&self) -> f32 {
        0.5 * (self.value * self.value + self.quadrature * self.quadrature)
    }
}

/// A shading point on a surface: position, unit normal and a unit tangent orthogonal to it
/// (the `u` axis of tangent-frame spectra; the bitangent is `normal x tangent`), and the
/// local frequency scale of a frequency field (1: the spectrum as given).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    pub position: Vec3,
    pub normal: Vec3,
    pub tangent: Vec3,
    /// Multiplies every harmonic frequency at this point, the kernel envelope unchanged (so
    /// the lobes move, their width stays: see [`crate::maps::FrequencyMap`]).
    pub frequency_scale: f32,
}

impl SurfacePoint {
    /// A surface point whose tangent is `direction` projected onto the tangent plane (the
    /// global-direction tangent field); falls back to another axis where they are parallel.
    pub fn with_projected_tangent(position: Vec3, normal: Vec3, direction: Vec3) -> Self {
        let normal = normal.normalize_or(Vec3::Y);
        let mut tangent = direction - normal * normal.dot(direction);
        if tangent.length_squared() < 1e-6 {
            let fallback = if normal.x.abs() < 0.9 {
                Vec3::X
            } else {
                Vec3::Z
            };
            tangent = fallback - normal * normal.dot(fallback);
        }
        SurfacePoint {
            position,
            normal,
            tangent: tangent.normalize(),
            frequency_scale: 1.0,
        }
    }

    /// The same point with frequency scale `scale`.
    pub fn with_frequency_scale(self, scale: f32) -> Self {
        SurfacePoint {
            frequency_scale: scale,
            ..self
        }
    }

    /// The bitangent `normal x tangent`.
    pub fn bitangent(&self) -> Vec3 {
        self.normal.cross(self.tangent)
    }
}

/// A shading sample's footprint on the surface: the world-space offsets to the points its
/// neighbouring samples see along the image's x and y (ray differentials on the CPU, screen
/// derivatives on the GPU). Filtered noise is convolved with the Gaussian of the footprint's
/// box (variance 1/12 along each offset), which attenuates a kernel of frequency `f` by
/// `exp(-(pi^2 / 6) ((f.dx)^2 + (f.dy)^2))` (Lagae and Drettakis 2011).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Footprint {
    pub dx: Vec3,
    pub dy: Vec3,
}

/// Filtered noise at a point: the sample and the share of the noise's variance the filter
/// keeps at its footprint (1 for a point footprint, towards 0 where it spans many periods).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FilteredSample {
    pub sample: NoiseSample,
    pub kept_variance: f32,
}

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

    /// The density actually used: the rounded count for fixed cells, else the mean.
    fn effective_mean(&self, dims: usize) -> f32 {
        match self.config.count {
            ImpulseCount::Fixed => self.fixed_count(dims) as f32,
            ImpulseCount::Poisson => self.mean(dims),
        }
    }

    fn mean_weight_squared(&self) -> f32 {
        match self.config.weights {
            WeightDistribution::Uniform => 1.0 / 3.0,
            WeightDistribution::Bernoulli => 1.0,
        }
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

    fn analytic_variance_2d(&self) -> f32 {
        let a = self.table.kernel_a() as f64;
        let lambda = self.effective_mean(2) as f64 / (self.radius as f64).powi(2);
        let m = self.table.mean_self_interference() as f64;
        let inside = 1.0 - 0.05f64 * 0.05;
        (lambda * self.mean_weight_squared() as f64 * (1.0 + m) / (4.0 * a * a) * inside) as f32
    }

    fn analytic_variance_3d(&self) -> f32 {
        let a = self.table.kernel_a() as f64;
        let lambda = self.effective_mean(3) as f64 / (self.radius as f64).powi(3);
        let m = self.table.mean_self_interference() as f64;
        // Squared envelope exp(-2 pi a^2 |x|^2): a Gaussian of per-axis variance
        // 1/(4 pi a^2); the ball |x| < r holds P(chi_3 < R) with R = sqrt(4 ln 20).
        let big_r = (4.0 * (kernel::LN_20 as f64)).sqrt();
        let inside = erf(big_r / 2f64.sqrt())
            - (2.0 / std::f64::consts::PI).sqrt() * big_r * (-big_r * big_r / 2.0).exp();
        let integral = 1.0 / (2.0 * 2f64.sqrt() * a.powi(3));
        (lambda * self.mean_weight_squared() as f64 * (1.0 + m) * 0.5 * integral * inside) as f32
    }

    /// A reusable evaluator (holds scratch buffers and a cache of the last neighbourhood).
    pub fn evaluator(&self) -> Evaluator<'_> {
        Evaluator {
            noise: self,
            neighbourhoods: NeighbourhoodCache::new(),
            cells: CellCache::new(),
        }
    }

    /// Runs `f` with this thread's evaluator scratch (buffers and generated cells), kept
    /// between calls: single-point evaluation in raster order then costs what a batch
    /// costs. The cells are kept while the same noise (or a clone) is evaluated.
    pub fn with_evaluator<R>(&self, f: impl FnOnce(&mut Evaluator<'_>) -> R) -> R {
        thread_local! {
            static SCRATCH: std::cell::RefCell<Option<Scratch>> =
                const { std::cell::RefCell::new(None) };
        }
        // Nested use (an `f` that evaluates again) finds no scratch and starts its own.
        let scratch = SCRATCH.with(|s| s.borrow_mut().take());
        let mut evaluator = match scratch {
            Some(s) if s.noise_id == self.id => Evaluator {
                noise: self,
                neighbourhoods: s.neighbourhoods,
                cells: s.cells,
            },
            Some(mut s) => {
                s.cells.clear();
                s.neighbourhoods.clear();
                Evaluator {
                    noise: self,
                    neighbourhoods: s.neighbourhoods,
                    cells: s.cells,
                }
            }
            None => self.evaluator(),
        };
        let value = f(&mut evaluator);
        let Evaluator {
            neighbourhoods,
            cells,
            ..
        } = evaluator;
        SCRATCH.with(|s| {
            *s.borrow_mut() = Some(Scratch {
                noise_id: self.id,
                neighbourhoods,
                cells,
            })
        });
        value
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

    /// Generates the impulses of cell `cell` (positions in the cell's own unit cube,
    /// frequencies in cycles per cell) into `out`.
    fn cell_impulses(&self, cell: IVec3, dims: usize, out: &mut Vec<CachedImpulse>) {
        out.clear();
        let key = cell_key(cell.x, cell.y, cell.z, self.config.seed);
        let frequencies = match dims {
            2 => &self.plane_frequencies,
            _ => &self.cell_frequencies,
        };
        let count = impulse_count(
            key,
            self.config.count,
            self.fixed_count(dims),
            self.poisson_threshold(dims),
        );
        for i in 0..count {
            let position = Vec3::new(
                unit_float(stream(key, 4 * i)),
                unit_float(stream(key, 4 * i + 1)),
                if dims == 3 {
                    unit_float(stream(key, 4 * i + 2))
                } else {
                    0.0
                },
            );
            let bits = stream(key, 4 * i + 3);
            out.push(CachedImpulse {
                position,
                weight: impulse_weight(bits, self.config.weights),
                frequency: frequencies[(bits >> (32 - TABLE_BITS)) as usize],
            });
        }
    }
}

/// An evaluator's buffers, kept per thread between single-point evaluations
/// ([`GaborNoise::with_evaluator`]).
struct Scratch {
    noise_id: u64,
    neighbourhoods: NeighbourhoodCache,
    cells: CellCache,
}

/// One generated impulse, as kept by an evaluator's cell cache.
#[derive(Clone, Copy, Debug)]
struct CachedImpulse {
    position: Vec3,
    weight: f32,
    frequency: Vec3,
}

/// A direct-mapped cache of generated cells: neighbourhoods of nearby points share most of
/// their cells, so each cell is hashed once rather than once per neighbourhood.
struct CellCache {
    slots: Vec<Option<(IVec3, usize, Vec<CachedImpulse>)>>,
}

/// The slot hash of a cell for the direct-mapped caches (masked to a power of two there).
#[inline(always)]
fn slot_hash(cell: IVec3) -> usize {
    ((cell.x as u32).wrapping_mul(73_856_093)
        ^ (cell.y as u32).wrapping_mul(19_349_663)
        ^ (cell.z as u32).wrapping_mul(83_492_791)) as usize
}

/// Number of cache slots (a power of two; three rows of cells of a 2K-pixel render).
const CACHE_SLOTS: usize = 512;

impl CellCache {
    fn new() -> Self {
        CellCache {
            slots: vec![None; CACHE_SLOTS],
        }
    }

    /// Forgets every cell (they belong to another noise), keeping the allocations.
    fn clear(&mut self) {
        // An impossible key: the next lookup regenerates into the same vector.
        for (cell, dims, _) in self.slots.iter_mut().flatten() {
            *cell = IVec3::MIN;
            *dims = 0;
        }
    }

    /// The impulses of `cell`, generated on a miss.
    fn get(&mut self, noise: &GaborNoise, cell: IVec3, dims: usize) -> &[CachedImpulse] {
        let slot = &mut self.slots[slot_hash(cell) & (CACHE_SLOTS - 1)];
        let hit = matches!(slot, Some((c, d, _)) if *c == cell && *d == dims);
        if !hit {
            let mut impulses = slot.take().map(|(_, _, v)| v).unwrap_or_default();
            noise.cell_impulses(cell, dims, &mut impulses);
            *slot = Some((cell, dims, impulses));
        }
        match slot {
            Some((_, _, impulses)) => impulses,
            None => &[],
        }
    }
}

/// The number of impulses of the cell with key `key`: fixed, or Poisson by Knuth's method
/// (multiply uniforms until the product falls to `threshold = exp(-mean)`), capped.
#[inline]
pub fn impulse_count(key: u32, count: ImpulseCount, fixed: u32, threshold: f32) -> u32 {
    match count {
        ImpulseCount::Fixed => fixed,
        ImpulseCount::Poisson => {
            // A second stream of the cell (high counter range) so the count and the impulse
            // numbers never share a draw.
            let mut product = unit_float(stream(key, 0x8000_0000));
            let mut k = 0;
            while product > threshold && k < MAX_IMPULSES_PER_CELL {
                k += 1;
                product *= unit_float(stream(key, 0x8000_0000 + k));
            }
            k
        }
    }
}

/// An impulse's weight from the low 20 bits of its last draw (the top bits pick the
/// frequency): uniform in `[-1, 1)` or a Bernoulli sign.
#[inline(always)]
pub fn impulse_weight(bits: u32, distribution: WeightDistribution) -> f32 {
    match distribution {
        WeightDistribution::Uniform => (bits & 0xF_FFFF) as f32 * (2.0 / 1_048_576.0) - 1.0,
        WeightDistribution::Bernoulli => {
            if bits & 1 == 0 {
                1.0
            } else {
                -1.0
            }
        }
    }
}

/// Sub-cells per axis of a centre cell (16 in 2D, 64 in 3D: one bit each of
/// [`Neighbourhood::culled`]). A sub-cell of side `s = 1/4` keeps the impulses of its box
/// grown by one radius: `s^2 + 4 s + pi` of the 9 cell areas in 2D (47 %, the kernel disc
/// alone being 35 %), `s^3 + 6 s^2 + 3 pi s + 4 pi / 3` of 27 in 3D (19 %). Finer sub-cells
/// cost more in culls than they save in kernels (8x8 in 2D measured 1.9x slower).
const SUBDIVISIONS: usize = 4;

/// Neighbourhoods kept by an evaluator (direct-mapped by centre cell): a raster row of cells
/// stays cached while the rows of points inside it are evaluated.
const NEIGHBOURHOOD_SLOTS: usize = 64;

/// The impulses of the 3^dims cells around `center` (relative to its origin), with the
/// culled lists of the sub-cells evaluated so far.
struct Neighbourhood {
    center: IVec3,
    dims: usize,
    candidates: ImpulseBatch,
    /// The culled lists of the sub-cells, one after the other (one allocation for all).
    lists: ImpulseBatch,
    /// Each sub-cell's range of `lists`, valid where `culled` has its bit.
    ranges: [(u32, u32); 64],
    culled: u64,
}

impl Neighbourhood {
    /// The batch of the sub-cell at `index` (`sub` its integer corner), culled on first use
    /// (always, even for a point alone: a value must not depend on what was evaluated before,
    /// and the lanes of a culled list sum in another order than the whole neighbourhood's):
    /// an impulse is kept when its squared distance to the sub-cell's box is below 1 (with a
    /// margin for rounding; the kernel's own `|d|^2 < 1` test stays exact).
    fn sub_batch(&mut self, index: usize, sub: Vec3, kept: &mut Vec<u32>) -> BatchView<'_> {
        let bit = 1u64 << index;
        if self.culled & bit == 0 {
            let step = 1.0 / SUBDIVISIONS as f32;
            let lo = sub * step;
            let hi = if self.dims == 3 {
                lo + Vec3::splat(step)
            } else {
                (lo.truncate() + glam::Vec2::splat(step)).extend(0.0)
            };
            let range = self
                .candidates
                .cull_append(lo, hi, 1.0 + 1e-4, kept, &mut self.lists);
            self.ranges[index] = (range.start as u32, range.end as u32);
            self.culled |= bit;
        }
        let (start, end) = self.ranges[index];
        self.lists.view(start as usize..end as usize)
    }
}

/// An evaluator's neighbourhoods, allocated on first use and reused.
struct NeighbourhoodCache {
    slots: Vec<Option<Neighbourhood>>,
    /// Scratch of [`ImpulseBatch::cull_append`], shared by the slots.
    kept: Vec<u32>,
}

impl NeighbourhoodCache {
    fn new() -> Self {
        NeighbourhoodCache {
            slots: (0..NEIGHBOURHOOD_SLOTS).map(|_| None).collect(),
            kept: Vec::new(),
        }
    }

    /// Forgets every neighbourhood (they belong to another noise), keeping the allocations.
    fn clear(&mut self) {
        for n in self.slots.iter_mut().flatten() {
            n.dims = 0;
        }
    }
}

/// Evaluates one noise at many points, reusing generated cells and culled neighbourhoods.
pub struct Evaluator<'a> {
    noise: &'a GaborNoise,
    neighbourhoods: NeighbourhoodCache,
    cells: CellCache,
}

impl Evaluator<'_> {
    /// The cell of `q` (cell units), `q` relative to that cell's origin, and the culled
    /// impulses of the sub-cell holding it.
    fn locate(&mut self, q: Vec3, dims: usize) -> (Vec3, BatchView<'_>) {
        let cell = Vec3::new(floor(q.x), floor(q.y), floor(q.z));
        let center = cell.as_ivec3();
        let local = q - cell;
        let slot = &mut self.neighbourhoods.slots[slot_hash(center) & (NEIGHBOURHOOD_SLOTS - 1)];
        let neighbourhood = slot.get_or_insert_with(|| Neighbourhood {
            center,
            dims: 0,
            candidates: ImpulseBatch::default(),
            lists: ImpulseBatch::default(),
            ranges: [(0, 0); 64],
            culled: 0,
        });
        if neighbourhood.center != center || neighbourhood.dims != dims {
            neighbourhood.center = center;
            neighbourhood.dims = dims;
            neighbourhood.culled = 0;
            neighbourhood.candidates.clear();
            let z_range = if dims == 3 { -1..=1 } else { 0..=0 };
            for dz in z_range {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let offset = IVec3::new(dx, dy, dz);
                        let shift = offset.as_vec3();
                        let cell = self.cells.get(self.noise, center + offset, dims);
                        neighbourhood.candidates.extend_shifted(
                            cell.iter().map(|i| (&i.position, &i.weight, &i.frequency)),
                            shift,
                        );
                    }
                }
            }
            neighbourhood.lists.clear();
        }
        let n = SUBDIVISIONS as u32;
        // `local` lies in [0, 1] (exactly 1.0 where it rounds up just below a cell edge, which
        // joins the last sub-cell), so truncation is the floor.
        let last = n - 1;
        let scaled = local * n as f32;
        let (sx, sy) = ((scaled.x as u32).min(last), (scaled.y as u32).min(last));
        let sz = if dims == 3 {
            (scaled.z as u32).min(last)
        } else {
            0
        };
        let index = (sx + n * (sy + n * sz)) as usize;
        let sub = Vec3::new(sx as f32, sy as f32, sz as f32);
        (
            local,
            neighbourhood.sub_batch(index, sub, &mut self.neighbourhoods.kept),
        )
    }

    /// 2D noise at `p` (world units).
    pub fn eval_2d(&mut self, p: Vec2) -> NoiseSample {
        let q = (p * self.noise.inv_radius).extend(0.0);
        // Tangent (u, v) = (x, y), and world frequencies seen from +z: the same planar sum.
        let (local, batch) = self.locate(q, 2);
        let (value, quadrature) = sum_plane(batch, local);
        NoiseSample { value, quadrature }
    }

    /// Solid noise at `p`: harmonic `cos(2 pi f.d)` with 3D `f` (2D tables lie in `z = 0`).
    pub fn eval_solid(&mut self, p: Vec3) -> NoiseSample {
        let (local, batch) = self.locate(p * self.noise.inv_radius, 3);
        let (value, quadrature) = sum_world::<false>(batch, local, Vec3::ZERO, 1.0);
        NoiseSample { value, quadrature }
    }

    /// Surface noise: 3D impulses, 3D Gaussian envelope, harmonic evaluated in the tangent
    /// plane of `point` (tangent-frame tables use its tangent frame; world tables are
    /// projected onto the plane), its frequencies times the point's frequency scale.
    pub fn eval_surface(&mut self, point: &SurfacePoint) -> NoiseSample {
        let frame = self.noise.table.frame;
        let scale = point.frequency_scale;
        let (local, batch) = self.locate(point.position * self.noise.inv_radius, 3);
        let (value, quadrature) = match frame {
            // Scaling the frame scales the phase (d.t) f_u + (d.b) f_v, as the WGSL does.
            FrequencyFrame::Tangent => sum_tangent(
                batch,
                local,
                point.tangent * scale,
                point.bitangent() * scale,
            ),
            FrequencyFrame::World => sum_world::<false>(batch, local, point.normal, scale),
            FrequencyFrame::Isotropic => sum_world::<true>(batch, local, point.normal, scale),
        };
        NoiseSample { value, quadrature }
    }
}

impl Evaluator<'_> {
    /// Surface noise filtered by the footprint (see [`Footprint`]): the same kernels with
    /// their harmonics attenuated, and the share of the variance kept. A zero footprint gives
    /// [`Evaluator::eval_surface`]'s value.
    pub fn eval_surface_filtered(
        &mut self,
        point: &SurfacePoint,
        footprint: &Footprint,
    ) -> FilteredSample {
        let frame = self.noise.table.frame;
        let scale = point.frequency_scale;
        // The footprint in cell units, in the tangent plane, with the filter's constant
        // pi / sqrt(6) and the frequency scale folded in.
        let factor = std::f32::consts::PI / 6f32.sqrt() * scale * self.noise.inv_radius;
        let n = point.normal;
        let planar = |d: Vec3| (d - n * n.dot(d)) * factor;
        let (dx, dy) = (planar(footprint.dx), planar(footprint.dy));
        let (local, batch) = self.locate(point.position * self.noise.inv_radius, 3);
        let (t, b) = (point.tangent, point.bitangent());
        let axes = match frame {
            // (u, v) components, as the table's.
            FrequencyFrame::Tangent => FilterAxes {
                kx: Vec3::new(t.dot(dx), b.dot(dx), 0.0),
                ky: Vec3::new(t.dot(dy), b.dot(dy), 0.0),
            },
            FrequencyFrame::World | FrequencyFrame::Isotropic => FilterAxes { kx: dx, ky: dy },
        };
        let (value, quadrature) = match frame {
            FrequencyFrame::Tangent => {
                sum_tangent_filtered(batch, local, t * scale, b * scale, axes)
            }
            FrequencyFrame::World => sum_world_filtered::<false>(batch, local, n, scale, axes),
            FrequencyFrame::Isotropic => sum_world_filtered::<true>(batch, local, n, scale, axes),
        };
        FilteredSample {
            sample: NoiseSample { value, quadrature },
            kept_variance: self.noise.kept_variance(axes, n),
        }
    }
}

/// How many table frequencies estimate the variance the footprint filter keeps.
pub const KEPT_SAMPLES: usize = 16;

impl GaborNoise {
    /// The share of the variance the footprint filter with `axes` keeps: the mean over the
    /// spectrum of the squared attenuation, `E_f[exp(-2 ((f.kx)^2 + (f.ky)^2))]`, from every
    /// `TABLE_SIZE / KEPT_SAMPLES`-th table frequency (the table samples the spectrum, in no
    /// particular order). The same everywhere for the same footprint, so the LUT blur it sets
    /// is smooth across pixels. An isotropic table's planar frequencies are read in the
    /// basis [`normal_basis`] of the plane of unit normal `n` (the ring looks the same in
    /// any basis; this one does not depend on the tangent field). The others ignore `n`.
    fn kept_variance(&self, axes: FilterAxes, n: Vec3) -> f32 {
        let [x, y, z] = &self.kept_frequencies;
        let (kx, ky) = match self.table.frame {
            FrequencyFrame::Isotropic => {
                let (u, v) = normal_basis(n);
                (
                    Vec3::new(u.dot(axes.kx), v.dot(axes.kx), 0.0),
                    Vec3::new(u.dot(axes.ky), v.dot(axes.ky), 0.0),
                )
            }
            FrequencyFrame::Tangent | FrequencyFrame::World => (axes.kx, axes.ky),
        };
        let mut sum = [0.0f32; KEPT_SAMPLES];
        for j in 0..KEPT_SAMPLES {
            let ax = x[j] * kx.x + y[j] * kx.y + z[j] * kx.z;
            let ay = x[j] * ky.x + y[j] * ky.y + z[j] * ky.z;
            sum[j] = kernel::exp_neg(2.0 * (ax * ax + ay * ay));
        }
        sum.iter().sum::<f32>() / KEPT_SAMPLES as f32
    }
}

/// An orthonormal basis `(u, v)` of the plane of unit normal `n` that depends on `n` alone
/// (Duff et al. 2017, "Building an orthonormal basis, revisited"), shared with the WGSL
/// `normal_basis`.
pub fn normal_basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = if n.z >= 0.0 { 1.0 } else { -1.0 };
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// `x.floor()`, exactly, without the libm call that x86-64 needs before SSE4.1: below 2^23
/// the truncation is corrected by one where it rounded up; above, every f32 is an integer
/// (and NaN passes through).
#[inline(always)]
fn floor(x: f32) -> f32 {
    if x.abs() < 8_388_608.0 {
        let t = x as i32 as f32;
        if t > x { t - 1.0 } else { t }
    } else {
        x
    }
}

/// The error function (Abramowitz & Stegun 7.1.26 is too coarse here; this is the series
/// for small x and the continued fraction's complement for large x, both to ~1e-12).
fn erf(x: f64) -> f64 {
    if x < 3.0 {
        // Maclaurin series: erf x = 2/sqrt(pi) sum (-1)^n x^(2n+1) / (n! (2n+1)).
        let mut term = x;
        let mut sum = x;
        for n in 1..200 {
            term *= -x * x / n as f64;
            let add = term / (2 * n + 1) as f64;
            sum += add;
            if add.abs() < 1e-17 {
                break;
            }
        }
        sum * 2.0 / std::f64::consts::PI.sqrt()
    } else {
        // Continued fraction for erfc (Lentz), converges fast for x >= 3.
        let mut f = 0.0;
        for k in (1..60).rev() {
            f = (k as f64 / 2.0) / (x + f);
        }
        1.0 - (-x * x).exp() / std::f64::consts::PI.sqrt() / (x + f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sum over all 3^dims cells at `q` (cell units), no culling: what the evaluator's
    /// culled sub-cells must reproduce.
    fn uncull_sum(noise: &GaborNoise, q: Vec3, dims: usize, t: Vec3, b: Vec3) -> (f32, f32) {
        let cell = q.floor();
        let mut batch = ImpulseBatch::default();
        let mut impulses = Vec::new();
        let z_range = if dims == 3 { -1..=1 } else { 0..=0 };
        for dz in z_range {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let offset = IVec3::new(dx, dy, dz);
                    noise.cell_impulses(cell.as_ivec3() + offset, dims, &mut impulses);
                    for i in &impulses {
                        batch.push(offset.as_vec3() + i.position, i.weight, i.frequency);
                    }
                }
            }
        }
        batch.pad();
        sum_tangent(batch.view(0..batch.len()), q - cell, t, b)
    }

    #[test]
    fn culled_sub_cells_sum_what_the_whole_neighbourhood_sums() {
        let table = crate::spectrum::Spectrum::BiLobe {
            frequency: 0.0625,
            orientation: 0.5,
            width: 0.014,
        }
        .compile()
        .unwrap();
        let noise = GaborNoise::new(table, ImpulseConfig::default()).unwrap();
        let mut evaluator = noise.evaluator();
        let mut worst = 0.0f32;
        // Raster rows (sub-cells culled after their first point) then a scattered pass over
        // the same cells, with points on cell and sub-cell edges included.
        let raster = (0..4000).map(|i| Vec2::new((i % 80) as f32 * 0.8, (i / 80) as f32 * 0.8));
        let edges = (0..400).map(|i| Vec2::splat(noise.radius() * (i as f32 * 0.25 - 50.0)));
        let scattered = (0..2000u32).map(|i| {
            let h = crate::hash::cell_key(i as i32, 1, 2, 3);
            Vec2::new((h & 0xFFFF) as f32 * 0.001, (h >> 16) as f32 * 0.001)
        });
        for p in raster.chain(edges).chain(scattered) {
            let got = evaluator.eval_2d(p);
            let q = (p * noise.inv_radius()).extend(0.0);
            let (value, quadrature) = uncull_sum(&noise, q, 2, Vec3::X, Vec3::Y);
            worst = worst.max(
                (got.value - value)
                    .abs()
                    .max((got.quadrature - quadrature).abs()),
            );
        }
        for i in 0..6000 {
            let p = Vec3::new(
                (i % 40) as f32,
                (i / 40 % 30) as f32 * 1.3,
                (i / 1200) as f32 * 2.1,
            );
            let point = SurfacePoint::with_projected_tangent(p, Vec3::new(0.3, 1.0, 0.2), Vec3::X);
            let got = evaluator.eval_surface(&point);
            let q = p * noise.inv_radius();
            let (value, quadrature) = uncull_sum(&noise, q, 3, point.tangent, point.bitangent());
            worst = worst.max(
                (got.value - value)
                    .abs()
                    .max((got.quadrature - quadrature).abs()),
            );
        }
        // Only the order of the f32 sums differs (values are O(10)).
        assert!(worst < 2e-5, "largest difference {worst}");
    }

    /// An isotropic table's surface noise does not see the tangent field: the same point
    /// and normal with any tangent gives the same sample, bit for bit, filtered or not.
    #[test]
    fn isotropic_surface_noise_ignores_the_tangent() {
        let table = crate::spectrum::Spectrum::Ring {
            frequency: 0.0625,
            width: 0.0078,
        }
        .compile()
        .unwrap();
        let noise = GaborNoise::new(table, ImpulseConfig::default()).unwrap();
        let mut evaluator = noise.evaluator();
        let footprint = Footprint {
            dx: Vec3::new(4.0, 0.0, 1.0),
            dy: Vec3::new(0.0, 3.0, -2.0),
        };
        for i in 0..500 {
            let p = Vec3::new(
                (i % 23) as f32 * 1.7,
                (i / 23) as f32 * 2.3,
                i as f32 * 0.11,
            );
            let n = Vec3::new((i as f32 * 0.7).sin(), 1.0, (i as f32 * 0.3).cos());
            let a = SurfacePoint::with_projected_tangent(p, n, Vec3::X);
            let b = SurfacePoint::with_projected_tangent(p, n, Vec3::new(0.2, -0.5, 1.0));
            assert_eq!(evaluator.eval_surface(&a), evaluator.eval_surface(&b));
            let (fa, fb) = (
                evaluator.eval_surface_filtered(&a, &footprint),
                evaluator.eval_surface_filtered(&b, &footprint),
            );
            assert_eq!(fa.sample, fb.sample);
            assert_eq!(fa.kept_variance, fb.kept_variance);
        }
    }

    #[test]
    fn fast_floor_is_floor() {
        for x in [
            0.0f32,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            -1e-9,
            2.999_999_8,
            -8_388_607.5,
            8_388_608.0,
            -8_388_609.0,
            3e9,
            -3e9,
            1e38,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ] {
            // Equal as numbers: -0.0 floors to +0.0 here, the same cell.
            assert_eq!(floor(x), x.floor(), "{x}");
        }
        assert!(floor(f32::NAN).is_nan());
    }

    #[test]
    fn erf_known_values() {
        assert!((erf(0.5) - 0.520_499_877_813_046_5).abs() < 1e-12);
        assert!((erf(2.447_7) - 0.999_462_966_6).abs() < 1e-9);
        assert!((erf(3.5) - 0.999_999_256_901_628).abs() < 1e-12);
    }

    #[test]
    fn poisson_counts_have_the_right_mean_and_variance() {
        let threshold = (-7.5f32).exp();
        let n = 20_000;
        let counts: Vec<f64> = (0..n)
            .map(|i| {
                impulse_count(cell_key(i, 3, 0, 9), ImpulseCount::Poisson, 0, threshold) as f64
            })
            .collect();
        let mean = counts.iter().sum::<f64>() / n as f64;
        let var = counts.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / n as f64;
        assert!((mean - 7.5).abs() < 0.08, "mean {mean}");
        assert!((var - 7.5).abs() < 0.4, "variance {var}");
    }
}
