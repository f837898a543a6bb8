//! The work boot: its signed distance field (sole, welt, heel, leather upper and shaft, seams,
//! the lacing found on the leather, collar and tongue) and [`boot`], which polygonizes it.

use glam::{Vec2, Vec3};

use super::polygonize::{gradient, implicit_mesh, project};
use super::sdf::{ellipse, extrude, smax, smin, smoothstep, uneven_capsule};
use crate::mesh::Mesh;

/// Center of the boot's spherical uv mapping (on the shaft's axis).
pub(super) const BOOT_UV_CENTER: Vec3 = Vec3::new(-0.25, 0.3, 0.0);

/// A laced leather work boot about one unit long (toe towards +X, sole on the plane y = 0):
/// flat sole with a protruding welt, heel block, rounded toe box with a toe-cap seam, rising
/// instep with crossed laces and hooks over the tongue, heel-counter seam, and an ankle-high
/// shaft open at the top with a padded collar.
///
/// `resolution` is the number of grid cells along the boot's length (clamped to
/// [`MIN_RESOLUTION`]..=[`MAX_RESOLUTION`]); the triangle count grows with its square,
/// [`DEFAULT_BOOT_RESOLUTION`] gives about 46k triangles.
///
/// [`MIN_RESOLUTION`]: super::MIN_RESOLUTION
/// [`MAX_RESOLUTION`]: super::MAX_RESOLUTION
/// [`DEFAULT_BOOT_RESOLUTION`]: super::DEFAULT_BOOT_RESOLUTION
pub fn boot(resolution: u32) -> Mesh {
    let bmin = Vec3::new(-0.53, -0.01, -0.25);
    let bmax = Vec3::new(0.53, 0.78, 0.25);
    let model = Boot::new();
    implicit_mesh(&|p| model.sdf(p), bmin, bmax, resolution, BOOT_UV_CENTER)
}

/// Signed distance to the outline of the boot's upper seen from above (x along the length).
fn boot_footprint(x: f32, z: f32) -> f32 {
    let p = Vec2::new(x, z);
    let d = uneven_capsule(
        p,
        Vec2::new(-0.325, 0.0),
        Vec2::new(0.295, 0.012),
        0.14,
        0.178,
    );
    // A slight waist under the arch on the inner (+Z) side.
    let arch = Vec2::new(x + 0.06, z - 0.35).length() - 0.2;
    smax(d, -arch, 0.06)
}

/// Height of the upper's top line: the toe box rising along the instep to a smooth plateau
/// inside the shaft.
fn boot_top(x: f32) -> f32 {
    let t = (0.33 - x).max(0.0);
    smin(0.17 + 0.95 * t.powf(1.6), 0.46, 0.12)
}

/// The outer surface of the leather (upper and shaft, before seams, laces and the opening).
fn boot_leather(p: Vec3) -> f32 {
    let (x, y, z) = (p.x, p.y, p.z);
    let fp = boot_footprint(x, z);
    let yb = y - boot_bend(x);
    // Upper: the footprint extruded up to `boot_top`, top edges rounded by a large radius.
    let r = 0.085;
    let top = boot_top(x);
    let slope = (boot_top(x + 1e-3) - boot_top(x - 1e-3)) / 2e-3;
    let dy_top = (y - (top - r)) / (1.0 + slope * slope).sqrt();
    let w = Vec2::new(fp + r, dy_top);
    let upper = w.max_element().min(0.0) + w.max(Vec2::ZERO).length() - r;
    let upper = upper.max(0.03 - yb);
    // Shaft: an elliptic tube leaning slightly forward, rim rounded, its section morphing
    // into the back part of the footprint towards the heel.
    let q = boot_shaft_xz(p);
    let heel_part = smax(fp, q.x - 0.12, 0.1);
    let section = heel_part + (ellipse(q, BOOT_SHAFT) - heel_part) * smoothstep(0.15, 0.6, y);
    let shaft = extrude(section, y, 0.04, BOOT_RIM, 0.03);
    smin(upper, shaft, 0.12)
}

/// Rise of the bottom of the last from the ball of the foot (x > -0.02) to the heel.
fn boot_bend(x: f32) -> f32 {
    0.055 * smoothstep(-0.02, -0.2, x)
}

/// Semi-axes of the shaft's elliptic section, and the height of its rim.
const BOOT_SHAFT: Vec2 = Vec2::new(0.195, 0.152);
const BOOT_RIM: f32 = 0.7;
const BOOT_WALL: f32 = 0.034;

/// Horizontal position relative to the (forward-leaning) axis of the shaft.
fn boot_shaft_xz(p: Vec3) -> Vec2 {
    Vec2::new(p.x - (-0.255 + 0.06 * (p.y - 0.1)), p.z)
}

fn boot_sole(p: Vec3) -> f32 {
    let (x, y, z) = (p.x, p.y, p.z);
    let fp = boot_footprint(x, z);
    // The outsole and the welt follow the bottom of the last; the heel block fills the gap
    // below its back part.
    let yb = y - boot_bend(x);
    let outsole = extrude(fp - 0.024, yb, 0.0, 0.048, 0.012);
    let welt = extrude(fp - 0.042, yb, 0.046, 0.072, 0.008);
    let heel = smax(extrude(fp - 0.02, y, 0.0, 0.065, 0.01), x + 0.19, 0.012);
    smin(smin(outsole, welt, 0.008), heel, 0.008)
}

fn capsule(p: Vec3, a: Vec3, b: Vec3, r: f32) -> f32 {
    let pa = p - a;
    let ba = b - a;
    let t = (pa.dot(ba) / ba.length_squared()).clamp(0.0, 1.0);
    (pa - ba * t).length() - r
}

/// The boot: the leather surface plus the lacing computed on it once.
struct Boot {
    /// Lace segments (capsules of radius `BOOT_LACE`).
    laces: Vec<(Vec3, Vec3)>,
    /// Lace hooks and eyelets.
    hooks: Vec<Vec3>,
    /// Bounding box of the lacing, for a cheap early-out.
    lo: Vec3,
    hi: Vec3,
}

const BOOT_LACE: f32 = 0.011;
const BOOT_HOOK: f32 = 0.014;
/// Depth of the tongue below the quarters.
const BOOT_RECESS: f32 = 0.008;
/// Centre of the fan of rays that finds the lacing line, and its angular range.
const BOOT_PIVOT: Vec2 = Vec2::new(-0.22, 0.2);
const BOOT_LACING: (f32, f32) = (0.16, 1.2);

impl Boot {
    fn new() -> Self {
        let sdf = |p: Vec3| boot_leather(p);
        let e = 1e-3;
        let normal = |p: Vec3| gradient(&sdf, p, e).normalize_or(Vec3::X);
        let onto = |p: Vec3| project(&sdf, p, e, 0.05);
        // The lacing line: where rays from the pivot (in the plane z = 0) leave the leather.
        let surface_at = |a: f32| -> Vec3 {
            let dir = Vec2::from_angle(a);
            let mut t = 0.0;
            let at = |t: f32| {
                let q = BOOT_PIVOT + dir * t;
                Vec3::new(q.x, q.y, 0.0)
            };
            while sdf(at(t + 0.004)) < 0.0 && t < 1.0 {
                t += 0.004;
            }
            let (mut lo, mut hi) = (t, t + 0.004);
            for _ in 0..30 {
                let mid = 0.5 * (lo + hi);
                if sdf(at(mid)) < 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            at(0.5 * (lo + hi))
        };
        let samples = 256;
        let line: Vec<Vec3> = (0..=samples)
            .map(|i| {
                let s = i as f32 / samples as f32;
                surface_at(BOOT_LACING.0 + (BOOT_LACING.1 - BOOT_LACING.0) * s)
            })
            .collect();
        let mut arc = vec![0.0f32];
        for w in line.windows(2) {
            arc.push(arc.last().copied().unwrap_or(0.0) + (w[1] - w[0]).length());
        }
        let total = arc.last().copied().unwrap_or(1.0);
        let point_at = |s: f32| -> Vec3 {
            let target = s * total;
            let i = arc.partition_point(|&a| a < target).clamp(1, samples);
            let t = (target - arc[i - 1]) / (arc[i] - arc[i - 1]).max(1e-9);
            line[i - 1].lerp(line[i], t)
        };
        let pairs = 7;
        let mut rows: Vec<[Vec3; 2]> = Vec::new();
        for k in 0..pairs {
            let s = 0.06 + 0.86 * k as f32 / (pairs - 1) as f32;
            let c = point_at(s);
            // The eyelet rows spread slightly towards the top.
            let half = 0.042 + 0.012 * s;
            rows.push([-1.0f32, 1.0].map(|side| onto(c + Vec3::Z * side * half)));
        }
        let lift = |p: Vec3, amount: f32| p + normal(p) * amount;
        let mut laces = Vec::new();
        // A straight bar through the lowest pair, then crossings between consecutive pairs.
        let bar_mid = lift(
            onto(0.5 * (rows[0][0] + rows[0][1])),
            0.3 * BOOT_LACE - BOOT_RECESS,
        );
        let low = rows[0].map(|p| lift(p, 0.6 * BOOT_LACE));
        laces.push((low[0], bar_mid));
        laces.push((bar_mid, low[1]));
        for k in 0..pairs - 1 {
            for side in 0..2 {
                let a = lift(rows[k][side], 0.6 * BOOT_LACE);
                let b = lift(rows[k + 1][1 - side], 0.6 * BOOT_LACE);
                // The crossing rests on the recessed tongue (no thin gap below it).
                let m = lift(
                    onto(0.5 * (a + b)),
                    (0.3 + 0.7 * side as f32) * BOOT_LACE - BOOT_RECESS,
                );
                laces.push((a, m));
                laces.push((m, b));
            }
        }
        let hooks: Vec<Vec3> = rows
            .iter()
            .flatten()
            .map(|&p| lift(p, 0.45 * BOOT_HOOK))
            .collect();
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for &(a, b) in &laces {
            lo = lo.min(a).min(b);
            hi = hi.max(a).max(b);
        }
        for &p in &hooks {
            lo = lo.min(p);
            hi = hi.max(p);
        }
        let pad = Vec3::splat(0.04);
        Boot {
            laces,
            hooks,
            lo: lo - pad,
            hi: hi + pad,
        }
    }

    fn sdf(&self, p: Vec3) -> f32 {
        let (x, y) = (p.x, p.y);
        let mut d = boot_leather(p);

        // The tongue shows, recessed, between the edges of the quarters along the lacing.
        let rel = Vec2::new(x, y) - BOOT_PIVOT;
        let ang = rel.y.atan2(rel.x);
        let zone = (BOOT_LACING.0 + 0.02 - ang).max(ang - 1.4) * rel.length();
        let strip = (-d - BOOT_RECESS).max(p.z.abs() - 0.03).max(zone);
        d = smax(d, -strip, 0.02);

        // Seams: the toe cap, and the heel counter, grooves where a plane meets the leather.
        let cap_plane = Vec2::new(x - 0.2, y - 0.12).dot(Vec2::new(0.94, -0.34));
        let groove = Vec2::new(cap_plane, d).length() - 0.007;
        d = smax(d, -groove, 0.006);
        let counter_plane = Vec2::new(x + 0.14, y - 0.09).dot(Vec2::new(0.6, 0.8));
        let groove = Vec2::new(counter_plane, d).length() - 0.006;
        d = smax(d, -groove.max(x + 0.1), 0.006);

        // Laces and hooks.
        if p.cmpge(self.lo).all() && p.cmple(self.hi).all() {
            let mut lace = f32::INFINITY;
            for &(a, b) in &self.laces {
                lace = lace.min(capsule(p, a, b, BOOT_LACE));
            }
            for &c in &self.hooks {
                lace = lace.min((p - c).length() - BOOT_HOOK);
            }
            d = smin(d, lace, 0.012);
        }

        // Opening at the top, a padded collar around it, the top of the tongue inside it.
        let q = boot_shaft_xz(p);
        let cavity = extrude(ellipse(q, BOOT_SHAFT - BOOT_WALL), y, 0.44, 1.2, 0.06);
        d = smax(d, -cavity, 0.01);
        let ring = Vec2::new(
            ellipse(q, BOOT_SHAFT - 0.5 * BOOT_WALL),
            y - (BOOT_RIM - 0.005),
        )
        .length()
            - 0.025;
        d = smin(d, ring, 0.012);
        // The tongue: a curved tab just inside the front wall, rising above the collar.
        let shell = ellipse(q, BOOT_SHAFT - BOOT_WALL - 0.009).abs() - 0.011;
        let tab = Vec2::new(p.z.abs() - 0.062 + 0.03, (y - 0.66).abs() - 0.095 + 0.03);
        let tab = tab.max(Vec2::ZERO).length() + tab.max_element().min(0.0) - 0.03;
        let tongue = smax(smax(shell, tab, 0.01), -q.x, 0.01);
        d = smin(d, tongue, 0.01);

        smin(d, boot_sole(p), 0.01)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::test_support::{boot_mesh, bounds, check_closed, check_common};

    #[test]
    fn boot_is_a_closed_boot_sized_mesh() {
        let m = boot_mesh();
        assert!(
            m.triangles.len() >= 20_000,
            "{} triangles",
            m.triangles.len()
        );
        check_common("boot", m, BOOT_UV_CENTER);
        check_closed("boot", m);
        let (lo, hi) = bounds(m);
        let size = hi - lo;
        assert!((0.9..1.1).contains(&size.x), "boot length {}", size.x);
        assert!(
            size.x > size.y && size.x > 1.8 * size.z,
            "boot proportions {size}"
        );
        assert!(
            size.y > 0.5,
            "the shaft rises above the ankle: height {}",
            size.y
        );
        assert!(lo.y.abs() < 2e-3, "the sole stands on y = 0: {}", lo.y);
        // The toe (+X) is lower than the top of the shaft (back half).
        let top_front = m
            .positions
            .iter()
            .filter(|p| p.x > 0.3)
            .map(|p| p.y)
            .fold(0.0f32, f32::max);
        let top_back = m
            .positions
            .iter()
            .filter(|p| p.x < -0.1)
            .map(|p| p.y)
            .fold(0.0f32, f32::max);
        assert!(top_front < 0.3 && top_back > 0.65, "{top_front} {top_back}");
    }
}
