//! Mouse orbit, zoom and pan around the mesh. The view starts at the look's camera (yaw,
//! pitch, field of view), so that an untouched viewer frames the mesh exactly as `render`
//! does; zoom and pan are applied on top with [`Camera::zoomed_panned`]. The mouse's
//! drags ([`Input`]) turn and pan it, or move the split view's divider.

use gabornorm::render::{Camera, CameraSpec};
use glam::{Vec2, Vec3};
use winit::dpi::PhysicalPosition;
use winit::event::{ElementState, MouseButton, MouseScrollDelta};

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

/// Mouse drags.
#[derive(Clone, Copy, PartialEq)]
enum Drag {
    None,
    Orbit,
    Pan,
    Divider,
}

/// The mouse on the view: the camera it moves, where it is, what it drags.
pub(super) struct Input {
    pub(super) orbit: Orbit,
    cursor: Vec2,
    drag: Drag,
}

impl Input {
    pub(super) fn new(spec: CameraSpec) -> Input {
        Input {
            orbit: Orbit::new(spec),
            cursor: Vec2::ZERO,
            drag: Drag::None,
        }
    }

    /// A button pressed or released: starts or ends a drag (the left button near the
    /// divider of the split view at `split` of `width` drags the divider).
    pub(super) fn button(
        &mut self,
        state: ElementState,
        button: MouseButton,
        split: Option<f32>,
        width: u32,
    ) {
        self.drag = match (state, button) {
            (ElementState::Released, _) => Drag::None,
            (ElementState::Pressed, MouseButton::Left) if self.near_divider(split, width) => {
                Drag::Divider
            }
            (ElementState::Pressed, MouseButton::Left) => Drag::Orbit,
            (ElementState::Pressed, MouseButton::Right | MouseButton::Middle) => Drag::Pan,
            _ => self.drag,
        };
    }

    /// The cursor moved to `position`: the drag turns or pans the camera, or moves the
    /// divider (`split`), in a `width x height` view.
    pub(super) fn moved(
        &mut self,
        position: PhysicalPosition<f64>,
        split: &mut Option<f32>,
        width: u32,
        height: u32,
    ) {
        let now = Vec2::new(position.x as f32, position.y as f32);
        let delta = now - self.cursor;
        self.cursor = now;
        match self.drag {
            Drag::Orbit => self.orbit.rotate(delta),
            Drag::Pan => self.orbit.drag_pan(delta, height as f32),
            Drag::Divider => *split = Some((now.x / width.max(1) as f32).clamp(0.01, 0.99)),
            Drag::None => {}
        }
    }

    /// The wheel zooms.
    pub(super) fn wheel(&mut self, delta: MouseScrollDelta) {
        let lines = match delta {
            MouseScrollDelta::LineDelta(_, y) => y,
            MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
        };
        self.orbit.scroll(lines);
    }

    fn near_divider(&self, split: Option<f32>, width: u32) -> bool {
        split.is_some_and(|s| (self.cursor.x - s * width as f32).abs() < 6.0)
    }
}
