//! noise-rs sources: [`GaborNoise`] and [`StationaryNoise2d`] as `noise::NoiseFn`s, so they
//! compose with the noise-rs combinators (`Add`, `ScaleBias`, `Turbulence`, `Select`, ...).
//!
//! The values are unit variance: the raw noise divided by its analytic standard deviation
//! (about 99.7 % of the values in `[-3, 3]`; `ScaleBias` with scale 1/3 brings them near
//! noise-rs's usual `[-1, 1]`), the stationary noise divided by its local contrast.

use glam::{Vec2, Vec3};
use noise::NoiseFn;

use super::GaborNoise;
use crate::contrast::StationaryNoise2d;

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

/// The normalized 2D noise at `(x, y)`.
impl NoiseFn<f64, 2> for StationaryNoise2d {
    fn get(&self, [x, y]: [f64; 2]) -> f64 {
        self.eval(Vec2::new(x as f32, y as f32)) as f64
    }
}
