//! The Gabor kernel and its summation over a batch of impulses, written for SIMD.
//!
//! Impulses are kept in structure-of-arrays form, padded to a multiple of [`LANES`] with
//! zero-weight impulses, and summed with one accumulator per lane so that LLVM vectorizes the
//! loop. Coordinates are in *cell units* (the cell size is the kernel radius `r`), where the
//! Gaussian `exp(-pi a^2 |x|^2)` becomes `20^-|d|^2` and the 5 % truncation becomes
//! `|d|^2 < 1`. The transcendental functions are branch-free polynomials (accurate to about
//! 2e-6 absolute), far inside the tolerance the GPU comparison needs.
//!
//! `batch` holds the impulses and culls them, `math` the arithmetic and its polynomials,
//! `sums` the kernel sums; each wider SIMD level is chosen once at run time ([`Simd`]).

mod batch;
mod math;
mod sums;

pub use batch::{BatchView, ImpulseBatch};
pub use math::{Portable, exp_neg};
pub use sums::{
    FilterAxes, sum_plane, sum_tangent, sum_tangent_filtered, sum_world, sum_world_filtered,
};

/// Width of the SIMD batches: two AVX2 registers of 8 f32 lanes, one AVX-512 register. Two
/// registers a run give the out-of-order core two independent dependency chains to overlap.
pub const LANES: usize = 16;

/// `-ln(0.05)`: in cell units the kernel envelope is `exp(-LN_20 |d|^2)`.
pub const LN_20: f32 = 2.995_732_3;

/// The widest SIMD the CPU offers the kernel sums and the cull, detected once.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))] // only x86-64 detects the wider ones
enum Simd {
    /// AVX-512F: a run of [`LANES`] in one register, 32 registers (no spills).
    Avx512,
    /// AVX2 and FMA: a run in two registers.
    Avx2,
    /// Whatever the target's baseline is ([`Portable`] arithmetic).
    Baseline,
}

#[inline]
fn simd() -> Simd {
    #[cfg(target_arch = "x86_64")]
    {
        static LEVEL: std::sync::OnceLock<Simd> = std::sync::OnceLock::new();
        *LEVEL.get_or_init(|| {
            if std::is_x86_feature_detected!("avx512f") {
                Simd::Avx512
            } else if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
            {
                Simd::Avx2
            } else {
                Simd::Baseline
            }
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        Simd::Baseline
    }
}
