//! What a render is asked for: image size, supersampling, background and lighting, with the
//! limits [`RenderSettings::validate`] checks them against.

use glam::Vec3;

use crate::{Error, Result};

/// Largest image side [`RenderSettings::validate`] accepts.
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// Memory of a render per pixel (the output, the linear images of a raw | normalized pair,
/// the GPU's targets and readback), for the budget check of [`RenderSettings::validate`].
pub const RENDER_BYTES_PER_PIXEL: u64 = 32;
/// Largest supersampling factor [`RenderSettings::validate`] accepts (16 × 16 samples/pixel).
pub const MAX_SUPERSAMPLING: u32 = 16;

/// How hits are lit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Lighting {
    /// The albedo as is.
    Unlit,
    /// One directional light plus ambient: `albedo · (ambient + (1 - ambient)·max(n·l, 0))` in
    /// linear light, `n` the shading normal.
    Lambert {
        /// Towards the light, world space (normalized when used).
        direction: Vec3,
        /// Fraction of the albedo seen in full shadow, in [0, 1].
        ambient: f32,
    },
}

impl Default for Lighting {
    /// Lambert lit from the upper left front (-X, +Y, +Z), ambient 0.25.
    fn default() -> Self {
        Lighting::Lambert {
            direction: Vec3::new(-0.5, 1.0, 0.7).normalize(),
            ambient: 0.25,
        }
    }
}

impl Lighting {
    /// Shades a linear-light albedo at a point with unit normal `n`.
    pub fn shade(&self, albedo_linear: Vec3, n: Vec3) -> Vec3 {
        match *self {
            Lighting::Unlit => albedo_linear,
            Lighting::Lambert { direction, ambient } => {
                let l = direction.normalize_or_zero();
                albedo_linear * (ambient + (1.0 - ambient) * n.dot(l).max(0.0))
            }
        }
    }
}

/// Image size, antialiasing, background and lighting of [`render_rgb`].
///
/// [`render_rgb`]: crate::render::render_rgb
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    /// `N` → `N × N` stratified subpixel samples (sub-cell centres); 0 is treated as 1.
    pub supersampling: u32,
    /// Background colour, sRGB in [0, 1]; counts as the sample where a ray misses.
    pub background: Vec3,
    pub lighting: Lighting,
    /// Filter the noise by each sample's footprint (Lagae and Drettakis 2011), so that
    /// distant and grazing surfaces fade to the pattern's mean colour instead of aliasing;
    /// see [`crate::shading::ShadedMesh::filtered_unit_value`].
    pub filter: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: crate::defaults::IMAGE_SIDE,
            height: crate::defaults::IMAGE_SIDE,
            supersampling: crate::defaults::SUPERSAMPLING,
            background: Vec3::splat(0.8),
            lighting: Lighting::default(),
            filter: false,
        }
    }
}

impl RenderSettings {
    /// Checks sizes (1..=[`MAX_IMAGE_SIDE`]), supersampling (1..=[`MAX_SUPERSAMPLING`]),
    /// background (finite, in [0, 1]) and lighting (finite non-zero direction, ambient in
    /// [0, 1]). The renderers do not call it; call it where the values come from a user.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [("width", self.width), ("height", self.height)] {
            if v == 0 || v > MAX_IMAGE_SIDE {
                return Err(Error::param(format!(
                    "image {name} must be in 1..={MAX_IMAGE_SIDE} (got {v})"
                )));
            }
        }
        if self.supersampling == 0 || self.supersampling > MAX_SUPERSAMPLING {
            return Err(Error::param(format!(
                "supersampling must be in 1..={MAX_SUPERSAMPLING} (got {})",
                self.supersampling
            )));
        }
        crate::budget::check_image(
            "the render",
            self.width,
            self.height,
            RENDER_BYTES_PER_PIXEL,
        )?;
        let bg = self.background;
        if !(bg.is_finite() && bg.min_element() >= 0.0 && bg.max_element() <= 1.0) {
            return Err(Error::param(format!(
                "background colour must be in [0, 1] (got {bg})"
            )));
        }
        if let Lighting::Lambert { direction, ambient } = self.lighting {
            if !direction.is_finite() || direction.length_squared() == 0.0 {
                return Err(Error::param(format!(
                    "light direction must be finite and non-zero (got {direction})"
                )));
            }
            if !(0.0..=1.0).contains(&ambient) {
                return Err(Error::param(format!(
                    "ambient must be in [0, 1] (got {ambient})"
                )));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::camera::{Camera, CameraSpec};
    use crate::render::{Scene, render_rgb, render_scalar};

    use super::super::test_meshes::icosphere;

    #[test]
    fn settings_validation() {
        assert!(RenderSettings::default().validate().is_ok());
        let bad = [
            RenderSettings {
                width: 0,
                ..Default::default()
            },
            RenderSettings {
                height: MAX_IMAGE_SIDE + 1,
                ..Default::default()
            },
            RenderSettings {
                supersampling: 0,
                ..Default::default()
            },
            RenderSettings {
                background: Vec3::new(0.0, 2.0, 0.0),
                ..Default::default()
            },
            RenderSettings {
                lighting: Lighting::Lambert {
                    direction: Vec3::ZERO,
                    ambient: 0.2,
                },
                ..Default::default()
            },
            RenderSettings {
                lighting: Lighting::Lambert {
                    direction: Vec3::Y,
                    ambient: f32::NAN,
                },
                ..Default::default()
            },
        ];
        for s in bad {
            assert!(s.validate().is_err(), "{s:?}");
        }
        // Zero-size renders give empty images instead of panicking.
        let scene = Scene::new(&icosphere(0));
        let (min, max) = scene.bounds();
        let cam = Camera::frame(CameraSpec::Top, min, max, 4, 4);
        let img = render_rgb(
            &scene,
            &cam,
            &RenderSettings {
                width: 0,
                supersampling: 0,
                ..Default::default()
            },
            |_| Vec3::ONE,
        );
        assert_eq!(img.width(), 0);
        let s = render_scalar(&scene, &cam, 0, 5, |_| 1.0);
        assert!(s.field.data.is_empty());
    }
}
