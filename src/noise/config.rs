//! The parameters of the impulse process, independent of the spectrum: impulses per kernel,
//! how a cell's count is drawn, the weight distribution and the seed.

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
            impulses_per_kernel: crate::defaults::IMPULSES_PER_KERNEL,
            count: ImpulseCount::Fixed,
            weights: WeightDistribution::Bernoulli,
            seed: crate::defaults::SEED,
        }
    }
}
