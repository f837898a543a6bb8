//! What the noise is evaluated at and what it returns: shading points on surfaces, sample
//! footprints, and the samples (value and quadrature, filtered or not).

use glam::Vec3;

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
