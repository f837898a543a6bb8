//! Signed distance building blocks shared by the boot and the hat: smooth minimum and
//! maximum, smoothstep, rounded extrusion, ellipse, ellipsoid and uneven capsule.

use glam::{Vec2, Vec3};

/// Polynomial smooth minimum with blending radius `k`.
pub(super) fn smin(a: f32, b: f32, k: f32) -> f32 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// Polynomial smooth maximum with blending radius `k`.
pub(super) fn smax(a: f32, b: f32, k: f32) -> f32 {
    -smin(-a, -b, k)
}

pub(super) fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Rounded extrusion of a 2D distance `d2` between heights `y0` and `y1`, edges rounded by `r`.
pub(super) fn extrude(d2: f32, y: f32, y0: f32, y1: f32, r: f32) -> f32 {
    let wx = d2 + r;
    let wy = (y - 0.5 * (y0 + y1)).abs() - (0.5 * (y1 - y0) - r);
    wx.max(wy).min(0.0) + Vec2::new(wx.max(0.0), wy.max(0.0)).length() - r
}

/// Approximate distance to an axis-aligned ellipse with semi-axes `r` (exact on the axes).
pub(super) fn ellipse(p: Vec2, r: Vec2) -> f32 {
    let k0 = (p / r).length();
    let k1 = (p / (r * r)).length();
    if k1 < 1e-12 {
        -r.min_element()
    } else {
        k0 * (k0 - 1.0) / k1
    }
}

/// Approximate distance to an axis-aligned ellipsoid with semi-axes `r`.
pub(super) fn ellipsoid(p: Vec3, r: Vec3) -> f32 {
    let k0 = (p / r).length();
    let k1 = (p / (r * r)).length();
    if k1 < 1e-12 {
        -r.min_element()
    } else {
        k0 * (k0 - 1.0) / k1
    }
}

/// Distance to the 2D hull of two discs (centers `a`, `b`, radii `ra`, `rb`).
pub(super) fn uneven_capsule(p: Vec2, a: Vec2, b: Vec2, ra: f32, rb: f32) -> f32 {
    let ab = b - a;
    let h = ab.length();
    let dir = ab / h;
    let d = p - a;
    let q = Vec2::new(d.perp_dot(dir).abs(), d.dot(dir));
    let bb = (ra - rb) / h;
    let aa = (1.0 - bb * bb).sqrt();
    let k = q.dot(Vec2::new(-bb, aa));
    if k < 0.0 {
        q.length() - ra
    } else if k > aa * h {
        (q - Vec2::new(0.0, h)).length() - rb
    } else {
        q.dot(Vec2::new(aa, bb)) - ra
    }
}
