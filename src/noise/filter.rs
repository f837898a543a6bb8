//! Footprint filtering (Lagae and Drettakis 2011): surface noise with its harmonics attenuated
//! by a sample's footprint, and the share of the variance the filter keeps.

use glam::Vec3;

use super::kernel::{self, FilterAxes, sum_tangent_filtered, sum_world_filtered};
use super::{Evaluator, FilteredSample, Footprint, GaborNoise, NoiseSample, SurfacePoint};
use crate::spectrum::FrequencyFrame;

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
            sum[j] = kernel::exp_neg::<kernel::Portable>(2.0 * (ax * ax + ay * ay));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise::ImpulseConfig;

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
}
