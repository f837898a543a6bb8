//! Procedural models: the work boot and the fedora of the README (after Lagae et al. 2009,
//! "Procedural noise using sparse Gabor convolution", Fig. 7), a plane and a sphere.
//!
//! The boot and the hat are signed distance fields (rounded extrusions, ellipses, capsules,
//! smooth unions and differences) polygonized with Naive Surface Nets on a grid twice as fine
//! as the requested resolution: one vertex per sign-changing cell at the mean of its edge
//! crossings, one quad per sign-changing grid edge (split along its shorter diagonal), after
//! removing the ambiguous grid faces that would make edges non-manifold. The vertices are
//! relaxed towards their neighbours' centroid and projected back onto the zero set with Newton
//! steps; quadric-error edge collapses (Garland & Heckbert) then bring the triangle count down
//! by four, which keeps the fine grid's vertices on rims and seams; a last projection puts the
//! vertices back on the surface, and the normals are the normalized SDF gradients. The uvs are
//! equirectangular (longitude, latitude) around a center inside each model, like the sphere's,
//! with the vertices on the seam duplicated.
//! Everything is deterministic: the same parameters give the same file.
//!
//! All models have Y up and a size of about one unit; the boot's toe points to +X and the
//! hat's front is +X as well.

mod boot;
mod geometry;
mod hat;
mod obj_writer;
mod plane;
mod polygonize;
mod sdf;
mod simplify;
mod sphere;
#[cfg(test)]
mod test_support;

pub use self::boot::boot;
pub use self::hat::hat;
pub use self::obj_writer::{write_obj, write_obj_with_header};
pub use self::plane::plane;
pub use self::sphere::sphere;

/// Default grid resolution of [`boot`] (cells along the longest side of its bounding box).
pub const DEFAULT_BOOT_RESOLUTION: u32 = 100;
/// Default grid resolution of [`hat`] (cells along the longest side of its bounding box).
pub const DEFAULT_HAT_RESOLUTION: u32 = 92;
/// Default side length of [`plane`].
pub const DEFAULT_PLANE_SIZE: f32 = 1.0;
/// Default number of segments per side of [`plane`].
pub const DEFAULT_PLANE_SEGMENTS: u32 = 128;
/// Default radius of [`sphere`].
pub const DEFAULT_SPHERE_RADIUS: f32 = 0.5;
/// Default number of icosahedron subdivisions of [`sphere`].
pub const DEFAULT_SPHERE_SUBDIVISIONS: u32 = 4;

/// Smallest grid resolution [`boot`] and [`hat`] accept; lower values are raised to it so that
/// the thinnest walls stay several cells thick and the meshes stay watertight.
pub const MIN_RESOLUTION: u32 = 64;
/// Largest grid resolution [`boot`] and [`hat`] accept; higher values are lowered to it (the
/// field is sampled on a grid twice as fine, so this already means ~50M samples and ~1M
/// triangles).
pub const MAX_RESOLUTION: u32 = 256;

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use crate::mesh::Mesh;

    use super::boot::BOOT_UV_CENTER;
    use super::hat::HAT_UV_CENTER;
    use super::test_support::{boot_mesh, check_closed, hat_mesh, sphere_mesh};
    use super::*;

    /// Share of the triangles facing away from the mapping's center whose uv triangle winds
    /// counter-clockwise like the triangle itself (an unmirrored, OpenGL-convention mapping).
    fn uv_winding_agreement(mesh: &Mesh, center: Vec3) -> f64 {
        let uvs = mesh.uvs.as_ref().unwrap();
        let (mut good, mut total) = (0usize, 0usize);
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|v| mesh.positions[v as usize]);
            let outward = ((a + b + c) / 3.0 - center).normalize();
            if (b - a).cross(c - a).normalize().dot(outward) < 0.5 {
                continue;
            }
            let [ta, tb, tc] = t.map(|v| uvs[v as usize]);
            total += 1;
            if (tb - ta).perp_dot(tc - ta) > 0.0 {
                good += 1;
            }
        }
        good as f64 / total.max(1) as f64
    }

    #[test]
    fn uvs_are_not_mirrored() {
        for (name, m, c) in [
            ("boot", boot_mesh(), BOOT_UV_CENTER),
            ("hat", hat_mesh(), HAT_UV_CENTER),
        ] {
            let share = uv_winding_agreement(m, c);
            assert!(share > 0.99, "{name}: {share}");
        }
        assert_eq!(uv_winding_agreement(&sphere_mesh(), Vec3::ZERO), 1.0);
        let p = plane(1.0, 4);
        let uvs = p.uvs.as_ref().unwrap();
        for t in &p.triangles {
            let [ta, tb, tc] = t.map(|v| uvs[v as usize]);
            assert!((tb - ta).perp_dot(tc - ta) > 0.0);
        }
    }

    #[test]
    fn low_resolutions_stay_watertight() {
        for m in [boot(0), hat(MIN_RESOLUTION)] {
            check_closed("low-resolution model", &m);
        }
    }
}
