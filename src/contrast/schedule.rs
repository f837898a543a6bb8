//! The schedule of the refinement passes: Chebyshev acceleration of the fixed point
//! `G_L * (e / C^2) = 1` that both windows iterate.
//!
//! In log contrast `c = ln C`, a plain pass is `c <- c + u` with `u = 0.5 ln G_L * (e / C^2)`;
//! near the fixed point `u = -G δ` for the error `δ`, so each pass multiplies a mode of the
//! window filter `G` (eigenvalue `λ` in `[0, 1]`) by `1 - λ`: the large-scale errors vanish
//! in a pass, those at the scale of `L` (small `λ`) take many. Chebyshev's semi-iterative
//! method (Saad, *Iterative Methods for Sparse Linear Systems*, Algorithm 12.1) takes the
//! step `d_k = momentum_k d_{k-1} + gain_k u_k` instead, which makes the error after `k`
//! passes the degree-`k` polynomial in `λ` that is smallest on `[LOWEST_MODE, 1]`. The
//! weights depend on the pass number alone, so every prefix of the schedule is the best
//! polynomial of its degree: `k` passes mean the same contrast whether they ran at once,
//! one per frame, on the CPU or on the GPU. After [`ACCELERATED_REFINEMENTS`] the passes
//! are plain again; a window narrower than [`MIN_ACCELERATED_WAVELENGTHS`], and the tangent
//! window, take plain passes throughout ([`accelerates`]).

/// The lower end of the eigenvalue interval the schedule is tuned for: after its 4
/// refinements (the default's 5 passes) the error of every mode in `[0.1, 1]` has shrunk at
/// least 7-fold, where plain passes need 16 to shrink the mode at 0.1 5-fold.
pub const LOWEST_MODE: f64 = 0.1;

/// Refinements on the Chebyshev schedule; later ones are plain passes. A longer schedule
/// keeps amplifying what the linear model does not describe: on Suzanne (thin ears, the
/// surface window partly covered) its CV rose from 0.021 after 5 passes to 0.058 after 16,
/// where plain passes after the first 4 keep it at 0.020-0.025.
pub const ACCELERATED_REFINEMENTS: u32 = 4;

/// The smallest window, in dominant wavelengths (`L f0`), whose passes take the Chebyshev
/// schedule. Below a wavelength the window resolves single spots of the noise, the contrast
/// follows them, and the linear model above no longer holds: on the hat's brim at `L` = 0.35
/// wavelengths (`app/tests/mesh_authoring.rs`) the spots' area CV rose from 0.374 (5 plain
/// passes) to 0.42 with the schedule, where it has to stay within 10 % of the image-space
/// quality mode's 0.356.
pub const MIN_ACCELERATED_WAVELENGTHS: f32 = 1.0;

/// Whether the passes of a window of standard deviation `stationarity` over noise of mean
/// frequency `frequency` take the Chebyshev schedule: the surface window
/// (`surface_window`) at least [`MIN_ACCELERATED_WAVELENGTHS`] wide. The tangent window's
/// passes stay plain: accelerated, its 5 passes went from 0.14x to 0.21x raw on a fine
/// hexa-lobe plane and from 0.20x to 0.39x on a coarse one (`tests/stationarity.rs`; they
/// gained only on a bi-lobe plane, 0.0303 to 0.0205 in `tests/convergence.rs`), and on
/// curved meshes, where its refinement drifts, they drifted faster.
pub fn accelerates(surface_window: bool, stationarity: f32, frequency: f32) -> bool {
    surface_window && stationarity * frequency >= MIN_ACCELERATED_WAVELENGTHS
}

/// How refinement pass `k` combines the previous step with the new estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassWeights {
    /// Weight of the previous pass's log step `d_{k-1}` (0 on the first refinement).
    pub momentum: f32,
    /// Weight of the new log update `u_k`.
    pub gain: f32,
}

impl PassWeights {
    /// A plain fixed-point pass.
    pub const PLAIN: PassWeights = PassWeights {
        momentum: 0.0,
        gain: 1.0,
    };

    /// The log step of this pass from the previous step and the update `u`.
    pub fn step(&self, previous: f32, update: f32) -> f32 {
        self.momentum * previous + self.gain * update
    }
}

/// The weights of refinement pass `k` (0: the first refinement, the second contrast pass)
/// of an `accelerated` window ([`accelerates`]); plain passes otherwise.
pub fn pass_weights(k: u32, accelerated: bool) -> PassWeights {
    if !accelerated || k >= ACCELERATED_REFINEMENTS {
        return PassWeights::PLAIN;
    }
    // Saad's Algorithm 12.1 on [LOWEST_MODE, 1]: centre theta, half-width delta.
    let centre = (1.0 + LOWEST_MODE) / 2.0;
    let half_width = (1.0 - LOWEST_MODE) / 2.0;
    let sigma = centre / half_width;
    if k == 0 {
        return PassWeights {
            momentum: 0.0,
            gain: (1.0 / centre) as f32,
        };
    }
    let (mut rho, mut momentum) = (1.0 / sigma, 0.0);
    for _ in 0..k {
        let next = 1.0 / (2.0 * sigma - rho);
        momentum = next * rho;
        rho = next;
    }
    PassWeights {
        momentum: momentum as f32,
        gain: (2.0 * rho / half_width) as f32,
    }
}

/// The log update `u = exponent ln(mean)` of a pass whose window mean of `e / C^2` is
/// `mean` (a mean of 0, no noise in the window, moves by the lowest representable ratio).
pub fn log_update(mean: f32, exponent: f32) -> f32 {
    exponent * mean.max(MIN_MEAN).ln()
}

/// The smallest window mean a pass takes the log of.
pub const MIN_MEAN: f32 = 1e-12;

#[cfg(test)]
mod tests {
    use super::*;

    /// The error polynomial `p_k(λ)` of the schedule, run on one mode.
    fn residual(passes: u32, lambda: f64) -> f64 {
        let (mut error, mut step) = (1.0f64, 0.0f64);
        for k in 0..passes {
            let w = pass_weights(k, true);
            step = f64::from(w.momentum) * step + f64::from(w.gain) * (-lambda * error);
            error += step;
        }
        error
    }

    #[test]
    fn the_default_passes_beat_sixteen_plain_ones_at_the_lowest_mode() {
        let refinements = crate::defaults::ITERATIONS - 1;
        assert_eq!(refinements, ACCELERATED_REFINEMENTS);
        let plain = (1.0 - LOWEST_MODE).powi(16);
        for i in 0..=90 {
            let lambda = LOWEST_MODE + (1.0 - LOWEST_MODE) * f64::from(i) / 90.0;
            let r = residual(refinements, lambda).abs();
            assert!(r < 0.15, "mode {lambda}: {r}");
        }
        assert!(residual(refinements, LOWEST_MODE).abs() < plain);
        // Below the interval the error falls monotonically from 1 at λ = 0: never amplified.
        for i in 0..10 {
            let r = residual(refinements, LOWEST_MODE * f64::from(i) / 10.0);
            assert!((0.0..=1.0).contains(&r), "{r}");
        }
        // Later passes are plain: they only contract.
        assert_eq!(
            pass_weights(ACCELERATED_REFINEMENTS, true),
            PassWeights::PLAIN
        );
        assert_eq!(pass_weights(0, false), PassWeights::PLAIN);
        assert!(accelerates(true, 0.2, 10.0));
        assert!(!accelerates(true, 0.035, 10.0) && !accelerates(false, 0.2, 10.0));
    }
}
