//! Mouse orbit, zoom and pan around the mesh. The view starts at the look's camera (yaw,
//! pitch, field of view), so that an untouched viewer frames the mesh exactly as `render`
//! does; zoom and pan are applied on top with [`Camera::zoomed_panned`].

use gabornorm::render::{Camera, CameraSpec};
use glam::{Vec2, Vec3};

/// Degrees of yaw or pitch per pixel of mouse drag.
const DEGREES_PER_PIXEL: f32 = 0.4;
/// Zoom factor per scroll line.
const ZOOM_PER_LINE: f32 = 1.1;

/// The viewer's camera state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    pub spec: CameraSpec,
    pub zoom: f32,
    pub pan: Vec2,
}

impl Orbit {
    pub fn new(spec: CameraSpec) -> Orbit {
        Orbit {
            spec,
            zoom: 1.0,
            pan: Vec2::ZERO,
        }
    }

    /// Turns the orbit by a drag of `delta` pixels (right: around +Y; down: lower).
    pub fn rotate(&mut self, delta: Vec2) {
        if let CameraSpec::Orbit {
            yaw_deg, pitch_deg, ..
        } = &mut self.spec
        {
            *yaw_deg = (*yaw_deg - delta.x * DEGREES_PER_PIXEL).rem_euclid(360.0);
            *pitch_deg = (*pitch_deg + delta.y * DEGREES_PER_PIXEL).clamp(-89.0, 89.0);
        }
    }

    /// Zooms by `lines` scroll lines (positive: closer).
    pub fn scroll(&mut self, lines: f32) {
        self.zoom = (self.zoom * ZOOM_PER_LINE.powf(lines)).clamp(0.05, 200.0);
    }

    /// Pans by a drag of `delta` pixels in a viewport `height` pixels high.
    pub fn drag_pan(&mut self, delta: Vec2, height: f32) {
        let per_pixel = 2.0 / height.max(1.0);
        self.pan += Vec2::new(-delta.x, delta.y) * per_pixel;
    }

    /// Back to the framed view (zoom 1, no pan), keeping the direction.
    pub fn frame(&mut self) {
        self.zoom = 1.0;
        self.pan = Vec2::ZERO;
    }

    /// The camera for a `width x height` viewport on a mesh with bounds `(lo, hi)`.
    pub fn camera(&self, bounds: (Vec3, Vec3), width: u32, height: u32) -> Camera {
        let framed = Camera::frame(self.spec, bounds.0, bounds.1, width, height);
        framed.zoomed_panned(0.5 * (bounds.0 + bounds.1), self.zoom, self.pan)
    }
}
