//! The fedora: its signed distance field (pinched crown with a creased top, curled brim,
//! ribbon band and bow, hollow inside) and [`hat`], which polygonizes it.

use glam::{Vec2, Vec3};

use super::polygonize::implicit_mesh;
use super::sdf::{ellipse, ellipsoid, smax, smin, smoothstep};
use crate::mesh::Mesh;

/// Center of the hat's spherical uv mapping.
pub(super) const HAT_UV_CENTER: Vec3 = Vec3::new(0.0, 0.2, 0.0);

/// A fedora about one unit across (front towards +X, brim near y = 0): pinched crown with a
/// teardrop crease on top, a ribbon band with a bow proud of the crown's base, and a wide brim
/// curling up at the sides; the crown is hollow and open underneath.
///
/// `resolution` is the number of grid cells across the brim (clamped to
/// [`MIN_RESOLUTION`]..=[`MAX_RESOLUTION`]); the triangle count grows with its square,
/// [`DEFAULT_HAT_RESOLUTION`] gives about 46k triangles.
///
/// [`MIN_RESOLUTION`]: super::MIN_RESOLUTION
/// [`MAX_RESOLUTION`]: super::MAX_RESOLUTION
/// [`DEFAULT_HAT_RESOLUTION`]: super::DEFAULT_HAT_RESOLUTION
pub fn hat(resolution: u32) -> Mesh {
    let bmin = Vec3::new(-0.52, -0.06, -0.48);
    let bmax = Vec3::new(0.52, 0.38, 0.48);
    implicit_mesh(&hat_sdf, bmin, bmax, resolution, HAT_UV_CENTER)
}

const HAT_CROWN_HEIGHT: f32 = 0.35;
const HAT_WALL: f32 = 0.022;
const HAT_BRIM: f32 = 0.026;

/// Height of the crown's top (flat minus the teardrop crease running front to back).
fn hat_top(x: f32, z: f32) -> f32 {
    let u = (x / 0.26).clamp(-1.5, 1.5);
    let width = 0.045 + 0.05 * (0.5 - 0.5 * u.clamp(-1.0, 1.0));
    let depth = 0.085 * smoothstep(-1.05, -0.6, u);
    HAT_CROWN_HEIGHT - depth * (-(z / width) * (z / width)).exp()
}

/// Signed distance (approximate) to the crown's side wall, an oval column tapering upwards
/// with two pinches at the front.
fn hat_crown_side(p: Vec3) -> f32 {
    let t = (p.y / HAT_CROWN_HEIGHT).clamp(0.0, 1.0);
    let semi = Vec2::new(0.275 - 0.055 * t, 0.232 - 0.04 * t);
    let theta = p.z.atan2(p.x);
    let lift = smoothstep(0.08, 0.34, p.y);
    let mut pinch = 0.0;
    for side in [-1.0f32, 1.0] {
        let a = (theta - side * 0.75) / 0.38;
        pinch += 0.06 * (-a * a).exp() * lift;
    }
    ellipse(Vec2::new(p.x, p.z), semi) + pinch
}

fn hat_crown(p: Vec3) -> f32 {
    let e = 1e-3;
    let top = hat_top(p.x, p.z);
    let gx = (hat_top(p.x + e, p.z) - hat_top(p.x - e, p.z)) / (2.0 * e);
    let gz = (hat_top(p.x, p.z + e) - hat_top(p.x, p.z - e)) / (2.0 * e);
    let d_top = (p.y - top) / (1.0 + gx * gx + gz * gz).sqrt();
    smax(hat_crown_side(p), d_top, 0.1)
}

fn hat_brim(p: Vec3) -> f32 {
    let semi = Vec2::new(0.5, 0.46);
    let q = Vec2::new(p.x, p.z) / semi;
    let rho = q.length();
    let rho0 = 0.56;
    let t = ((rho - rho0) / (1.0 - rho0)).clamp(0.0, 1.0);
    let c2 = if rho > 1e-6 { (q.x / rho).powi(2) } else { 1.0 };
    let s2 = 1.0 - c2;
    // Curl: up at the sides, a little down at the front, a little up at the back.
    let amp = 0.05 * s2 + c2 * if p.x > 0.0 { -0.04 } else { 0.045 };
    let yc = amp * t * t;
    let slope = 2.0 * amp * t / ((1.0 - rho0) * 0.48);
    let dy = (p.y - yc).abs() / (1.0 + slope * slope).sqrt() - 0.5 * HAT_BRIM;
    let dr = ellipse(Vec2::new(p.x, p.z), semi);
    let rr = 0.5 * HAT_BRIM - 1e-3;
    let w = Vec2::new(dr + rr, dy + rr);
    w.max_element().min(0.0) + w.max(Vec2::ZERO).length() - rr
}

fn hat_sdf(p: Vec3) -> f32 {
    let crown = hat_crown(p);
    let brim_bottom = -0.5 * HAT_BRIM;
    let outer = smin(crown.max(brim_bottom - p.y), hat_brim(p), 0.02);

    // Ribbon band around the base of the crown, and a bow on the wearer's left (-Z).
    let side = hat_crown_side(p);
    let band_y = 0.5 * HAT_BRIM + 0.032;
    let band = smax(side - 0.013, (p.y - band_y).abs() - 0.036, 0.016);
    // The bow lives in coordinates that follow the band: arc length, height, and distance
    // out of the band's surface.
    let bow_angle = -1.86f32;
    let b = Vec3::new(
        (p.z.atan2(p.x) - bow_angle) * 0.24,
        p.y - band_y,
        side - 0.013 + 0.004,
    );
    let knot = ellipsoid(b, Vec3::new(0.014, 0.021, 0.024));
    // Two loops, narrow at the knot and widening outwards like a bow tie.
    let flare = 0.018 + 0.22 * b.x.abs().min(0.065);
    let wings = ellipsoid(
        Vec3::new(b.x.abs() - 0.032, b.y, b.z),
        Vec3::new(0.034, flare, 0.016),
    );
    let bow = smin(knot, wings, 0.01);
    let trim = smin(band, bow, 0.008);
    let d = smin(outer, trim, 0.012);

    // Hollow: the crown shrunk by the wall thickness, open downwards through the brim.
    smax(d, -(crown + HAT_WALL), 0.01)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::test_support::{bounds, check_closed, check_common, hat_mesh};

    #[test]
    fn hat_is_a_closed_hat_sized_mesh() {
        let m = hat_mesh();
        assert!(
            m.triangles.len() >= 20_000,
            "{} triangles",
            m.triangles.len()
        );
        check_common("hat", m, HAT_UV_CENTER);
        check_closed("hat", m);
        let (lo, hi) = bounds(m);
        let size = hi - lo;
        assert!((0.9..1.1).contains(&size.x), "hat diameter {}", size.x);
        assert!(
            size.x > 2.0 * size.y && size.z > 2.0 * size.y,
            "hat proportions {size}"
        );
        // The crown is hollow: straight above the center, there are both an outer and an inner
        // top (a vertical ray from below crosses the surface at least twice above the brim).
        let crossings = m
            .triangles
            .iter()
            .filter(|t| {
                let [a, b, c] = t.map(|v| m.positions[v as usize]);
                let p = Vec2::new(0.1, 0.0);
                let e = |u: Vec3, w: Vec3| (w.x - u.x) * (p.y - u.z) - (w.z - u.z) * (p.x - u.x);
                let (s0, s1, s2) = (e(a, b), e(b, c), e(c, a));
                (s0 > 0.0 && s1 > 0.0 && s2 > 0.0) || (s0 < 0.0 && s1 < 0.0 && s2 < 0.0)
            })
            .count();
        assert_eq!(crossings, 2, "outer and inner crown top above (0.1, 0)");
    }
}
