//! The analytic variance of 2D and of solid/surface noise (Lagae et al. 2009, generalized to a
//! PSD), from the impulse density and weights, with the error function its truncation needs.

use super::{GaborNoise, ImpulseCount, WeightDistribution, kernel};

impl GaborNoise {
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

    pub(super) fn analytic_variance_2d(&self) -> f32 {
        let a = self.table.kernel_a() as f64;
        let lambda = self.effective_mean(2) as f64 / (self.radius as f64).powi(2);
        let m = self.table.mean_self_interference() as f64;
        let inside = 1.0 - 0.05f64 * 0.05;
        (lambda * self.mean_weight_squared() as f64 * (1.0 + m) / (4.0 * a * a) * inside) as f32
    }

    pub(super) fn analytic_variance_3d(&self) -> f32 {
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

    #[test]
    fn erf_known_values() {
        assert!((erf(0.5) - 0.520_499_877_813_046_5).abs() < 1e-12);
        assert!((erf(2.447_7) - 0.999_462_966_6).abs() < 1e-9);
        assert!((erf(3.5) - 0.999_999_256_901_628).abs() < 1e-12);
    }
}
