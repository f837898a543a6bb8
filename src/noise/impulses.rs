//! The impulse process of a cell, from its hash alone (as the WGSL shaders reproduce it bit
//! for bit): how many impulses it holds, their weights, positions and frequencies.

use glam::{IVec3, Vec3};

use super::{GaborNoise, ImpulseCount, MAX_IMPULSES_PER_CELL, WeightDistribution};
use crate::hash::{cell_key, stream, unit_float};
use crate::spectrum::TABLE_BITS;

/// One generated impulse, as kept by an evaluator's cell cache.
#[derive(Clone, Copy, Debug)]
pub(super) struct CachedImpulse {
    pub(super) position: Vec3,
    pub(super) weight: f32,
    pub(super) frequency: Vec3,
}

impl GaborNoise {
    /// Generates the impulses of cell `cell` (positions in the cell's own unit cube,
    /// frequencies in cycles per cell) into `out`.
    pub(super) fn cell_impulses(&self, cell: IVec3, dims: usize, out: &mut Vec<CachedImpulse>) {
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

#[cfg(test)]
mod tests {
    use super::*;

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
