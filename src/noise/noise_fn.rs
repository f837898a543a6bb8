//! noise-rs sources: [`GaborNoise`] as a `noise::NoiseFn`, so it composes with the noise-rs
//! combinators (`Add`, `ScaleBias`, `Turbulence`, `Select`, ...); the stationary noise's
//! impl is beside it in `contrast`.
//!
//! The values are unit variance: the raw noise divided by its analytic standard deviation
//! (about 99.7 % of the values in `[-3, 3]`; `ScaleBias` with scale 1/3 brings them near
//! noise-rs's usual `[-1, 1]`).

use glam::{Vec2, Vec3};
use noise::NoiseFn;

use super::GaborNoise;

/// 2D noise at `(x, y)` (world units), unit variance.
impl NoiseFn<f64, 2> for GaborNoise {
    fn get(&self, [x, y]: [f64; 2]) -> f64 {
        let value = self.eval_2d(Vec2::new(x as f32, y as f32)).value;
        (value / self.variance_2d().sqrt()) as f64
    }
}

/// Solid noise at `(x, y, z)`, unit variance.
impl NoiseFn<f64, 3> for GaborNoise {
    fn get(&self, [x, y, z]: [f64; 3]) -> f64 {
        let value = self
            .eval_solid(Vec3::new(x as f32, y as f32, z as f32))
            .value;
        (value / self.variance_3d().sqrt()) as f64
    }
}
