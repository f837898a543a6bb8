//! Camera framing: an orbiting perspective camera or an orthographic top view, both fitted to
//! a bounding box, and the primary rays through continuous pixel coordinates.
//!
//! Pixel coordinates are continuous: `(0, 0)` is the top-left corner of the image, `x` grows to
//! the right and `y` grows downwards, so the centre of pixel `(i, j)` is `(i + 0.5, j + 0.5)`.

use glam::{Vec2, Vec3};

use crate::{Error, Result};

/// Extra room around the bounding sphere of an orbit view: the sphere's radius is enlarged by
/// this factor before the distance is chosen, so the silhouette never touches the border.
const ORBIT_MARGIN: f32 = 1.05;

/// Which view to frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CameraSpec {
    /// A perspective camera on a sphere around the centre of the bounding box, Y up, looking at
    /// the centre. `yaw_deg` turns it around the Y axis (0 looks from +Z towards -Z, 90 looks
    /// from +X towards -X); `pitch_deg` raises it above the XZ plane (90 looks straight down);
    /// `fov_deg` is the field of view along the image's *shorter* side. The distance is chosen so
    /// that the bounding sphere (radius enlarged by 5%) fits the field of view.
    Orbit {
        yaw_deg: f32,
        pitch_deg: f32,
        fov_deg: f32,
    },
    /// An orthographic camera looking straight down -Y, image right = +X, image down = +Z,
    /// framing the bounding box's XZ extent exactly (no margin) and centred in the image. The
    /// world size of one pixel is the same along both axes: see [`Camera::pixel_size_world`].
    Top,
}

impl Default for CameraSpec {
    fn default() -> Self {
        CameraSpec::Orbit {
            yaw_deg: crate::defaults::ORBIT_YAW_DEG,
            pitch_deg: crate::defaults::ORBIT_PITCH_DEG,
            fov_deg: crate::defaults::ORBIT_FOV_DEG,
        }
    }
}

impl CameraSpec {
    /// Checks the parameters: angles finite and the field of view in (0, 180) degrees.
    /// [`Camera::frame`] never fails (it clamps), so call this where the values come from a user.
    pub fn validate(&self) -> Result<()> {
        if let CameraSpec::Orbit {
            yaw_deg,
            pitch_deg,
            fov_deg,
        } = *self
        {
            if !yaw_deg.is_finite() || !pitch_deg.is_finite() {
                return Err(Error::param(format!(
                    "camera yaw and pitch must be finite (got yaw {yaw_deg}, pitch {pitch_deg})"
                )));
            }
            if !(fov_deg > 0.0 && fov_deg < 180.0) {
                return Err(Error::param(format!(
                    "camera field of view must be in (0, 180) degrees (got {fov_deg})"
                )));
            }
        }
        Ok(())
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Projection {
    /// `tan(fov_y / 2)`: half the image height at unit distance.
    Perspective { tan_half_fov_y: f32 },
    /// World size of one pixel.
    Orthographic { pixel_size: f32 },
}

/// A framed camera: position, orthonormal basis and projection for an image of fixed size.
///
/// The basis is right-handed: `right × up = -forward`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position (perspective) or the centre of the image plane (orthographic).
    position: Vec3,
    right: Vec3,
    up: Vec3,
    forward: Vec3,
    width: u32,
    height: u32,
    projection: Projection,
}

/// A bounding box made safe to frame: finite, non-inverted and with a non-zero extent.
fn sanitize_bounds(min: Vec3, max: Vec3) -> (Vec3, Vec3) {
    if !(min.is_finite() && max.is_finite()) || min.cmpgt(max).any() {
        // Empty or broken bounds (e.g. an empty mesh): frame the unit cube around the origin.
        return (Vec3::splat(-0.5), Vec3::splat(0.5));
    }
    (min, max)
}

impl Camera {
    /// Frames `spec` around the box `[bounds_min, bounds_max]` for a `width × height` image.
    ///
    /// Never panics: broken bounds (non-finite or inverted, as for an empty mesh) frame the unit
    /// cube, a zero extent is widened to a small one, a zero image size is treated as 1 pixel,
    /// and an out-of-range field of view is clamped to [0.1, 179] degrees (see
    /// [`CameraSpec::validate`] to reject it instead).
    pub fn frame(
        spec: CameraSpec,
        bounds_min: Vec3,
        bounds_max: Vec3,
        width: u32,
        height: u32,
    ) -> Camera {
        let (min, max) = sanitize_bounds(bounds_min, bounds_max);
        let w = width.max(1) as f32;
        let h = height.max(1) as f32;
        let centre = 0.5 * (min + max);
        let scale_floor = 1e-6 * (1.0 + centre.abs().max_element());
        match spec {
            CameraSpec::Orbit {
                yaw_deg,
                pitch_deg,
                fov_deg,
            } => {
                let yaw = if yaw_deg.is_finite() {
                    yaw_deg.to_radians()
                } else {
                    0.0
                };
                let pitch = if pitch_deg.is_finite() {
                    pitch_deg.clamp(-90.0, 90.0).to_radians()
                } else {
                    0.0
                };
                let fov = if fov_deg.is_nan() {
                    35.0
                } else {
                    fov_deg.clamp(0.1, 179.0)
                };
                let tan_half_short = (0.5 * fov.to_radians()).tan();
                let tan_half_fov_y = if w >= h {
                    tan_half_short
                } else {
                    tan_half_short * h / w
                };
                let tan_half_fov_x = tan_half_fov_y * w / h;
                // The narrower half-angle decides the distance.
                let half_angle = tan_half_fov_x.min(tan_half_fov_y).atan();
                let radius = (0.5 * (max - min).length()).max(scale_floor);
                let distance = radius * ORBIT_MARGIN / half_angle.sin();

                let to_eye = Vec3::new(
                    pitch.cos() * yaw.sin(),
                    pitch.sin(),
                    pitch.cos() * yaw.cos(),
                );
                let forward = -to_eye;
                // Looking (almost) straight up or down: Y cannot be the up hint, use the
                // horizontal direction the yaw points to instead.
                let up_hint = if forward.y.abs() > 0.999 {
                    Vec3::new(-yaw.sin(), 0.0, -yaw.cos()) * forward.y.signum() * -1.0
                } else {
                    Vec3::Y
                };
                let right = forward.cross(up_hint).normalize();
                let up = right.cross(forward);
                Camera {
                    position: centre + to_eye * distance,
                    right,
                    up,
                    forward,
                    width: width.max(1),
                    height: height.max(1),
                    projection: Projection::Perspective { tan_half_fov_y },
                }
            }
            CameraSpec::Top => {
                let ex = (max.x - min.x).max(scale_floor);
                let ez = (max.z - min.z).max(scale_floor);
                let pixel_size = (ex / w).max(ez / h);
                // Start the rays well above the top of the box.
                let above = (max - min).max_element().max(scale_floor);
                Camera {
                    position: Vec3::new(centre.x, max.y + above, centre.z),
                    right: Vec3::X,
                    up: Vec3::NEG_Z,
                    forward: Vec3::NEG_Y,
                    width: width.max(1),
                    height: height.max(1),
                    projection: Projection::Orthographic { pixel_size },
                }
            }
        }
    }

    /// This camera moved by a viewer's controls: `zoom` times closer to `pivot` along the
    /// line from it to the eye (orthographic: an image `zoom` times larger), then shifted by
    /// `pan` in units of the framed view (`(1, 0)` moves the view right by half the distance
    /// to the pivot). `zoom = 1` and `pan = 0` give the camera back unchanged.
    pub fn zoomed_panned(&self, pivot: Vec3, zoom: f32, pan: Vec2) -> Camera {
        let zoom = if zoom.is_finite() && zoom > 0.0 {
            zoom
        } else {
            1.0
        };
        let mut camera = *self;
        let offset = self.position - pivot;
        let reach = offset.length().max(f32::MIN_POSITIVE);
        match &mut camera.projection {
            Projection::Perspective { .. } => camera.position = pivot + offset / zoom,
            Projection::Orthographic { pixel_size } => *pixel_size /= zoom,
        }
        let scale = 0.5 * reach / zoom;
        camera.position += (pan.x * self.right + pan.y * self.up) * scale;
        camera
    }

    /// The ray through continuous pixel coordinates `(px, py)`: `(origin, unit direction)`.
    ///
    /// Perspective: the origin is the eye. Orthographic: the origin lies on the image plane above
    /// the bounding box and the direction is `forward` (-Y for [`CameraSpec::Top`]).
    pub fn ray(&self, px: f32, py: f32) -> (Vec3, Vec3) {
        let w = self.width as f32;
        let h = self.height as f32;
        match self.projection {
            Projection::Perspective { tan_half_fov_y } => {
                let sx = (2.0 * px / w - 1.0) * tan_half_fov_y * (w / h);
                let sy = (1.0 - 2.0 * py / h) * tan_half_fov_y;
                let dir = (self.forward + sx * self.right + sy * self.up).normalize();
                (self.position, dir)
            }
            Projection::Orthographic { pixel_size } => {
                let ox = (px - 0.5 * w) * pixel_size;
                let oy = (0.5 * h - py) * pixel_size;
                (self.position + ox * self.right + oy * self.up, self.forward)
            }
        }
    }

    /// Projects a world point to continuous pixel coordinates (the inverse of [`Camera::ray`]).
    /// `None` for a perspective camera when the point is not in front of the eye.
    pub fn project(&self, p: Vec3) -> Option<Vec2> {
        let w = self.width as f32;
        let h = self.height as f32;
        let d = p - self.position;
        let (sx, sy) = match self.projection {
            Projection::Perspective { tan_half_fov_y } => {
                let z = d.dot(self.forward);
                if z <= 0.0 {
                    return None;
                }
                let nx = d.dot(self.right) / (z * tan_half_fov_y * (w / h));
                let ny = d.dot(self.up) / (z * tan_half_fov_y);
                (nx, ny)
            }
            Projection::Orthographic { pixel_size } => {
                let nx = d.dot(self.right) / (0.5 * w * pixel_size);
                let ny = d.dot(self.up) / (0.5 * h * pixel_size);
                (nx, ny)
            }
        };
        Some(Vec2::new(0.5 * (sx + 1.0) * w, 0.5 * (1.0 - sy) * h))
    }

    /// World units per pixel (along both image axes) for an orthographic camera such as
    /// [`CameraSpec::Top`]; `None` for a perspective camera.
    pub fn pixel_size_world(&self) -> Option<f32> {
        match self.projection {
            Projection::Orthographic { pixel_size } => Some(pixel_size),
            Projection::Perspective { .. } => None,
        }
    }

    /// Vertical field of view in degrees for a perspective camera; `None` for orthographic.
    pub fn fov_y_deg(&self) -> Option<f32> {
        match self.projection {
            Projection::Perspective { tan_half_fov_y } => {
                Some(2.0 * tan_half_fov_y.atan().to_degrees())
            }
            Projection::Orthographic { .. } => None,
        }
    }

    /// Eye position (perspective) or the centre of the image plane (orthographic).
    pub fn position(&self) -> Vec3 {
        self.position
    }

    /// Unit vector along the image's +x axis, in world space.
    pub fn right(&self) -> Vec3 {
        self.right
    }

    /// Unit vector towards the top of the image, in world space.
    pub fn up(&self) -> Vec3 {
        self.up
    }

    /// Unit viewing direction, in world space.
    pub fn forward(&self) -> Vec3 {
        self.forward
    }

    /// Image width in pixels (at least 1).
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height in pixels (at least 1).
    pub fn height(&self) -> u32 {
        self.height
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn box_corners(min: Vec3, max: Vec3) -> Vec<Vec3> {
        (0..8)
            .map(|i| {
                Vec3::new(
                    if i & 1 == 0 { min.x } else { max.x },
                    if i & 2 == 0 { min.y } else { max.y },
                    if i & 4 == 0 { min.z } else { max.z },
                )
            })
            .collect()
    }

    #[test]
    fn top_maps_xz_to_pixels_with_reported_scale() {
        let min = Vec3::new(-2.0, -0.1, 1.0);
        let max = Vec3::new(6.0, 0.3, 5.0);
        let (w, h) = (400, 300);
        let cam = Camera::frame(CameraSpec::Top, min, max, w, h);
        let s = cam.pixel_size_world().expect("top camera is orthographic");
        // X extent 8 over 400 px = 0.02; Z extent 4 over 300 px = 0.0133: X decides.
        assert!((s - 0.02).abs() < 1e-7, "pixel size {s}");
        // Moving one pixel right moves +X by s, one pixel down moves +Z by s.
        let (o0, d0) = cam.ray(100.5, 50.5);
        let (o1, _) = cam.ray(101.5, 50.5);
        let (o2, _) = cam.ray(100.5, 51.5);
        assert_eq!(d0, Vec3::NEG_Y);
        assert!(((o1 - o0) - Vec3::new(s, 0.0, 0.0)).length() < 1e-5);
        assert!(((o2 - o0) - Vec3::new(0.0, 0.0, s)).length() < 1e-5);
        // Centred: the image centre sees the box centre; the X extent fills the width exactly.
        let (oc, _) = cam.ray(200.0, 150.0);
        assert!((oc.x - 2.0).abs() < 1e-5 && (oc.z - 3.0).abs() < 1e-5);
        let (ol, _) = cam.ray(0.0, 150.0);
        let (or, _) = cam.ray(400.0, 150.0);
        assert!((ol.x - min.x).abs() < 1e-5 && (or.x - max.x).abs() < 1e-5);
        // Ray origins are above the box.
        assert!(oc.y > max.y);
        // project() inverts ray().
        let p = cam.project(Vec3::new(3.3, 0.0, 2.2)).unwrap();
        let (op, _) = cam.ray(p.x, p.y);
        assert!((op.x - 3.3).abs() < 1e-4 && (op.z - 2.2).abs() < 1e-4);
    }

    #[test]
    fn orbit_keeps_bounding_box_inside_image() {
        let boxes = [
            (Vec3::new(-1.0, -1.0, -1.0), Vec3::new(1.0, 1.0, 1.0)),
            (Vec3::new(10.0, -3.0, 2.0), Vec3::new(14.0, 0.5, 2.2)),
            (Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.0, 5.0, 0.0)), // degenerate in X and Z
        ];
        let sizes = [(256, 256), (640, 360), (300, 800)];
        for (min, max) in boxes {
            for (w, h) in sizes {
                for yaw in [0.0f32, 37.0, 90.0, 200.0, -45.0] {
                    for pitch in [-89.0f32, -30.0, 0.0, 25.0, 60.0, 90.0] {
                        for fov in [10.0f32, 35.0, 90.0] {
                            let spec = CameraSpec::Orbit {
                                yaw_deg: yaw,
                                pitch_deg: pitch,
                                fov_deg: fov,
                            };
                            let cam = Camera::frame(spec, min, max, w, h);
                            let f = cam.forward();
                            assert!((f.length() - 1.0).abs() < 1e-5);
                            assert!(cam.right().dot(f).abs() < 1e-5);
                            assert!(cam.up().dot(f).abs() < 1e-5);
                            for c in box_corners(min, max) {
                                let p = cam.project(c).expect("corner behind the camera");
                                assert!(
                                    p.x >= 0.0 && p.x <= w as f32 && p.y >= 0.0 && p.y <= h as f32,
                                    "corner {c} -> {p} outside {w}x{h} for {spec:?}"
                                );
                                // The ray through the projected point passes through the corner.
                                let (o, d) = cam.ray(p.x, p.y);
                                let t = (c - o).dot(d);
                                assert!((o + t * d - c).length() < 1e-3 * (1.0 + c.length()));
                            }
                            // The centre of the image looks at the centre of the box.
                            let (o, d) = cam.ray(w as f32 / 2.0, h as f32 / 2.0);
                            let centre = 0.5 * (min + max);
                            let t = (centre - o).dot(d);
                            assert!((o + t * d - centre).length() < 1e-3 * (1.0 + centre.length()));
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn orbit_yaw_zero_looks_down_minus_z_and_is_upright() {
        let cam = Camera::frame(
            CameraSpec::Orbit {
                yaw_deg: 0.0,
                pitch_deg: 0.0,
                fov_deg: 40.0,
            },
            Vec3::splat(-1.0),
            Vec3::splat(1.0),
            100,
            100,
        );
        assert!((cam.forward() - Vec3::NEG_Z).length() < 1e-6);
        assert!((cam.up() - Vec3::Y).length() < 1e-6);
        assert!((cam.right() - Vec3::X).length() < 1e-6);
        // Top of the image looks higher than the bottom.
        assert!(cam.ray(50.0, 0.0).1.y > cam.ray(50.0, 100.0).1.y);
        assert!((cam.fov_y_deg().unwrap() - 40.0).abs() < 1e-3);
        assert!(cam.pixel_size_world().is_none());
    }

    #[test]
    fn frame_never_panics_on_broken_input() {
        let nan = Vec3::splat(f32::NAN);
        let spec = CameraSpec::Orbit {
            yaw_deg: f32::NAN,
            pitch_deg: f32::INFINITY,
            fov_deg: -3.0,
        };
        assert!(spec.validate().is_err());
        assert!(CameraSpec::default().validate().is_ok());
        for s in [spec, CameraSpec::Top] {
            let cam = Camera::frame(s, nan, nan, 0, 0);
            let (o, d) = cam.ray(0.5, 0.5);
            assert!(o.is_finite() && d.is_finite());
            let cam = Camera::frame(
                s,
                Vec3::splat(f32::INFINITY),
                Vec3::splat(f32::NEG_INFINITY),
                10,
                10,
            );
            let (o, d) = cam.ray(0.5, 0.5);
            assert!(o.is_finite() && d.is_finite());
            let cam = Camera::frame(s, Vec3::ONE, Vec3::ONE, 10, 10);
            let (o, d) = cam.ray(0.5, 0.5);
            assert!(o.is_finite() && d.is_finite());
        }
    }
}
