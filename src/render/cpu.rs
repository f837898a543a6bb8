//! The CPU reference renderer: a scene (mesh + obvhs CWBVH), watertight ray casting, surface
//! hits with barycentric interpolation, and the RGB and scalar renderers built on them.
//!
//! Colour conventions: albedo closures return sRGB-encoded values in [0, 1]; shading and the
//! averaging of subpixel samples happen in linear light; the output is 8-bit sRGB.

use std::time::Duration;

use glam::{Vec2, Vec3, Vec3A};
use obvhs::{
    Boundable, BvhBuildParams,
    aabb::Aabb,
    cwbvh::{CwBvh, builder::build_cwbvh},
    ray::{Ray, RayHit},
    triangle::Triangle,
};
use rayon::prelude::*;

use super::camera::Camera;
use crate::field::Field;
use crate::mesh::{Mesh, renderable_bounds, renderable_triangle};
use crate::noise::Footprint;
use crate::progress::{NoProgress, Progress};
use crate::{Error, Result};

/// Largest image side [`RenderSettings::validate`] accepts.
pub const MAX_IMAGE_SIDE: u32 = 16384;
/// Above this many triangles the BVH is built with obvhs' fast preset instead of medium.
const FAST_BVH_TRIANGLES: usize = 500_000;
/// Memory of a render per pixel (the output, the linear images of a raw | normalized pair,
/// the GPU's targets and readback), for the budget check of [`RenderSettings::validate`].
pub const RENDER_BYTES_PER_PIXEL: u64 = 32;
/// Largest supersampling factor [`RenderSettings::validate`] accepts (16 × 16 samples/pixel).
pub const MAX_SUPERSAMPLING: u32 = 16;

// ---------------------------------------------------------------------------------------------
// sRGB transfer functions
// ---------------------------------------------------------------------------------------------

/// sRGB-encoded value in [0, 1] to linear light (IEC 61966-2-1). Inputs are clamped to [0, 1];
/// NaN gives 0.
pub fn srgb_to_linear(v: f32) -> f32 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear light in [0, 1] to the sRGB encoding (IEC 61966-2-1). Inputs are clamped to [0, 1];
/// NaN gives 0.
pub fn linear_to_srgb(v: f32) -> f32 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    if v <= 0.003_130_8 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// Component-wise [`srgb_to_linear`].
pub fn srgb_to_linear_vec3(c: Vec3) -> Vec3 {
    Vec3::new(
        srgb_to_linear(c.x),
        srgb_to_linear(c.y),
        srgb_to_linear(c.z),
    )
}

/// Component-wise [`linear_to_srgb`].
pub fn linear_to_srgb_vec3(c: Vec3) -> Vec3 {
    Vec3::new(
        linear_to_srgb(c.x),
        linear_to_srgb(c.y),
        linear_to_srgb(c.z),
    )
}

/// A [0, 1] value to 8 bits, rounding to nearest (clamped; NaN gives 0).
pub fn unorm_to_u8(v: f32) -> u8 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    (v * 255.0 + 0.5) as u8
}

/// Linear-light colour to 8-bit sRGB.
pub fn encode_srgb8(linear: Vec3) -> [u8; 3] {
    let s = linear_to_srgb_vec3(linear);
    [unorm_to_u8(s.x), unorm_to_u8(s.y), unorm_to_u8(s.z)]
}

// ---------------------------------------------------------------------------------------------
// Scene and ray casting
// ---------------------------------------------------------------------------------------------

/// A mesh prepared for ray casting: its triangles in BVH order and an obvhs CWBVH over them.
///
/// The scene copies what it needs from the mesh (positions per triangle, indices, normals), so
/// it does not borrow it. Triangles with an out-of-range vertex index, a non-finite vertex or
/// zero area are left out of the BVH (they can never be hit) and counted in
/// [`Scene::skipped_triangles`].
pub struct Scene {
    bvh: Option<CwBvh>,
    /// Triangles in BVH primitive order: `tris[i]` is primitive `i` of the BVH.
    tris: Vec<Triangle>,
    /// Mesh triangle index of each entry of `tris`.
    tri_ids: Vec<u32>,
    /// The mesh's index triples (all of them, indexed by mesh triangle index).
    indices: Vec<[u32; 3]>,
    /// Per-vertex unit normals, or empty when the mesh's normals do not match its positions.
    normals: Vec<Vec3>,
    bounds_min: Vec3,
    bounds_max: Vec3,
    skipped: usize,
}

impl std::fmt::Debug for Scene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scene")
            .field("triangles", &self.tris.len())
            .field("skipped", &self.skipped)
            .field("bounds_min", &self.bounds_min)
            .field("bounds_max", &self.bounds_max)
            .finish_non_exhaustive()
    }
}

/// A primitive box for the BVH builder.
struct PaddedBox(Aabb);

impl Boundable for PaddedBox {
    fn aabb(&self) -> Aabb {
        self.0
    }
}

/// Per-ray constants of the watertight ray/triangle test (Woop, Benthin & Wald 2013).
#[derive(Clone, Copy, Debug)]
struct WatertightRay {
    origin: Vec3A,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

impl WatertightRay {
    fn new(origin: Vec3A, dir: Vec3A) -> Self {
        let a = dir.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        // Keep the winding of the projected triangle.
        if dir[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        WatertightRay {
            origin,
            kx,
            ky,
            kz,
            sx: dir[kx] / dir[kz],
            sy: dir[ky] / dir[kz],
            sz: 1.0 / dir[kz],
        }
    }

    /// `(t, [b0, b1, b2])` of the hit with `tri` for `t` in `(0, tmax)`, if any. The
    /// barycentric weights belong to `v0, v1, v2` and sum to 1.
    #[inline]
    fn intersect(&self, tri: &Triangle, tmax: f32) -> Option<(f32, [f32; 3])> {
        let a = tri.v0 - self.origin;
        let b = tri.v1 - self.origin;
        let c = tri.v2 - self.origin;
        let (kx, ky, kz) = (self.kx, self.ky, self.kz);
        let ax = a[kx] - self.sx * a[kz];
        let ay = a[ky] - self.sy * a[kz];
        let bx = b[kx] - self.sx * b[kz];
        let by = b[ky] - self.sy * b[kz];
        let cx = c[kx] - self.sx * c[kz];
        let cy = c[ky] - self.sy * c[kz];
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        if u == 0.0 || v == 0.0 || w == 0.0 {
            // Exactly on an edge in single precision: decide in double precision.
            let (ax, ay, bx, by, cx, cy) = (
                ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64,
            );
            u = (cx * by - cy * bx) as f32;
            v = (ax * cy - ay * cx) as f32;
            w = (bx * ay - by * ax) as f32;
        }
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let az = self.sz * a[kz];
        let bz = self.sz * b[kz];
        let cz = self.sz * c[kz];
        let inv_det = 1.0 / det;
        let t = (u * az + v * bz + w * cz) * inv_det;
        if t > 0.0 && t < tmax {
            Some((t, [u * inv_det, v * inv_det, w * inv_det]))
        } else {
            None
        }
    }
}

/// Where a ray met the surface, with everything shading needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceHit {
    /// Hit point in world space (barycentric interpolation of the triangle's corners).
    pub position: Vec3,
    /// Interpolated shading normal, unit, in the hemisphere of `geometric_normal` (so facing the
    /// viewer up to the usual smoothing at silhouettes). The geometric normal where the mesh
    /// normals cancel out.
    pub normal: Vec3,
    /// Unit normal of the triangle's plane, flipped so that `geometric_normal · view_dir ≥ 0`.
    pub geometric_normal: Vec3,
    /// Index of the hit triangle in `mesh.triangles`.
    pub triangle: u32,
    /// The hit triangle's vertex indices (`mesh.triangles[triangle]`).
    pub vertices: [u32; 3],
    /// Barycentric weights of `vertices[0..3]`; they sum to 1.
    pub barycentric: Vec3,
    /// Unit vector from the hit point towards the viewer (the reversed ray direction).
    pub view_dir: Vec3,
    /// Distance along the (unit) ray from its origin to the hit.
    pub distance: f32,
    /// The sample's footprint on the hit's plane (ray differentials towards the next sample
    /// along x and y), filled by the renderers; zero from [`Scene::trace`] alone.
    pub footprint: crate::noise::Footprint,
}

impl SurfaceHit {
    /// Barycentric interpolation of a per-vertex scalar attribute over the hit triangle.
    ///
    /// # Panics
    /// If `values` is shorter than the mesh's vertex count (a caller bug: per-vertex arrays are
    /// made with the mesh).
    pub fn interpolate_scalar(&self, values: &[f32]) -> f32 {
        let [i0, i1, i2] = self.vertices.map(|i| i as usize);
        let b = self.barycentric;
        b.x * values[i0] + b.y * values[i1] + b.z * values[i2]
    }

    /// Barycentric interpolation of a per-vertex vector attribute (tangents, colours...) over
    /// the hit triangle. Not renormalized.
    ///
    /// # Panics
    /// If `values` is shorter than the mesh's vertex count.
    pub fn interpolate_vec3(&self, values: &[Vec3]) -> Vec3 {
        let [i0, i1, i2] = self.vertices.map(|i| i as usize);
        let b = self.barycentric;
        b.x * values[i0] + b.y * values[i1] + b.z * values[i2]
    }

    /// Barycentric interpolation of a per-vertex 2-vector attribute (e.g. UVs).
    ///
    /// # Panics
    /// If `values` is shorter than the mesh's vertex count.
    pub fn interpolate_vec2(&self, values: &[Vec2]) -> Vec2 {
        let [i0, i1, i2] = self.vertices.map(|i| i as usize);
        let b = self.barycentric;
        b.x * values[i0] + b.y * values[i1] + b.z * values[i2]
    }
}

impl Scene {
    /// Builds the scene and its BVH from `mesh` (PLOC, obvhs' medium preset).
    pub fn new(mesh: &Mesh) -> Scene {
        let mut tris = Vec::with_capacity(mesh.triangles.len());
        let mut ids = Vec::with_capacity(mesh.triangles.len());
        let (bounds_min, bounds_max) = renderable_bounds(&mesh.positions, &mesh.triangles);
        for (i, &t) in mesh.triangles.iter().enumerate() {
            let Some([p0, p1, p2]) = renderable_triangle(&mesh.positions, t) else {
                continue;
            };
            tris.push(Triangle {
                v0: p0.into(),
                v1: p1.into(),
                v2: p2.into(),
            });
            ids.push(i as u32);
        }
        let skipped = mesh.triangles.len() - tris.len();
        if skipped > 0 {
            log::warn!("{skipped} degenerate or invalid triangles left out of the ray-casting BVH");
        }
        let (bvh, tris, tri_ids) = if tris.is_empty() {
            (None, Vec::new(), Vec::new())
        } else {
            // The BVH is built over triangle boxes padded by a small fraction of the scene size:
            // obvhs' ray/box slab test is not conservative, and a ray that hits a triangle
            // exactly on its box's boundary (an edge of an axis-aligned face, say) could
            // otherwise be culled with the box, leaving a crack.
            let extent = (bounds_max - bounds_min).max_element();
            let magnitude = bounds_min.abs().max(bounds_max.abs()).max_element();
            let pad = Vec3A::splat(1e-5 * (extent + magnitude).max(f32::MIN_POSITIVE));
            let boxes: Vec<PaddedBox> = tris
                .iter()
                .map(|t| {
                    let b = t.aabb();
                    PaddedBox(Aabb::new(b.min - pad, b.max + pad))
                })
                .collect();
            // Scan-sized meshes get the faster build: at the image sizes rendered offline the
            // build, not the traversal, dominates there.
            let params = if boxes.len() > FAST_BVH_TRIANGLES {
                BvhBuildParams::fast_build()
            } else {
                BvhBuildParams::medium_build()
            };
            let bvh = build_cwbvh(&boxes, params, &mut Duration::default());
            // Reorder the triangles into BVH primitive order for locality and a direct lookup.
            let ordered: Vec<Triangle> = bvh
                .primitive_indices
                .iter()
                .map(|&p| tris[p as usize])
                .collect();
            let ordered_ids: Vec<u32> = bvh
                .primitive_indices
                .iter()
                .map(|&p| ids[p as usize])
                .collect();
            (Some(bvh), ordered, ordered_ids)
        };
        let normals = if mesh.normals.len() == mesh.positions.len() {
            mesh.normals.clone()
        } else {
            if !mesh.normals.is_empty() {
                log::warn!(
                    "mesh has {} normals for {} positions: shading with geometric normals",
                    mesh.normals.len(),
                    mesh.positions.len()
                );
            }
            Vec::new()
        };
        Scene {
            bvh,
            tris,
            tri_ids,
            indices: mesh.triangles.clone(),
            normals,
            bounds_min,
            bounds_max,
            skipped,
        }
    }

    /// Bounding box `(min, max)` of the triangles in the scene; inverted (`min = +∞`,
    /// `max = -∞`) when there are none. [`Camera::frame`] accepts either.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (self.bounds_min, self.bounds_max)
    }

    /// Number of triangles in the BVH.
    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// Number of mesh triangles left out (bad index, non-finite vertex, zero area).
    pub fn skipped_triangles(&self) -> usize {
        self.skipped
    }

    /// The closest hit along the ray `origin + t·dir`, `t > 0` (`dir` need not be unit; it is
    /// normalized, so [`SurfaceHit::distance`] is a distance). `None` on a miss or for a
    /// non-finite or zero ray.
    pub fn trace(&self, origin: Vec3, dir: Vec3) -> Option<SurfaceHit> {
        let bvh = self.bvh.as_ref()?;
        let dir = dir.normalize_or_zero();
        if dir == Vec3::ZERO || !origin.is_finite() {
            return None;
        }
        let o = Vec3A::from(origin);
        let d = Vec3A::from(dir);
        let wt = WatertightRay::new(o, d);
        let ray = Ray::new_inf(o, d);
        let mut hit = RayHit::none();
        let mut best_bary = [0.0f32; 3];
        let tris = &self.tris;
        let found = bvh.ray_traverse(ray, &mut hit, |r, id| {
            match wt.intersect(&tris[id], r.tmax) {
                Some((t, b)) => {
                    best_bary = b;
                    t
                }
                None => f32::INFINITY,
            }
        });
        if !found || hit.primitive_id as usize >= tris.len() {
            return None;
        }
        // The closure only returns a finite t below the current tmax, which is exactly when
        // `ray_traverse` accepts it, so `best_bary` belongs to the closest hit.
        Some(self.make_hit(hit.primitive_id as usize, hit.t, best_bary, dir))
    }

    fn make_hit(&self, prim: usize, t: f32, b: [f32; 3], dir: Vec3) -> SurfaceHit {
        let tri = &self.tris[prim];
        let triangle = self.tri_ids[prim];
        let vertices = self.indices[triangle as usize];
        let (p0, p1, p2) = (Vec3::from(tri.v0), Vec3::from(tri.v1), Vec3::from(tri.v2));
        let barycentric = Vec3::new(b[0], b[1], b[2]);
        let position = b[0] * p0 + b[1] * p1 + b[2] * p2;
        let view_dir = -dir;
        let mut ng = (p1 - p0).cross(p2 - p0).normalize_or_zero();
        if ng.dot(view_dir) < 0.0 {
            ng = -ng;
        }
        let mut n = if self.normals.is_empty() {
            Vec3::ZERO
        } else {
            let [i0, i1, i2] = vertices.map(|i| i as usize);
            (b[0] * self.normals[i0] + b[1] * self.normals[i1] + b[2] * self.normals[i2])
                .normalize_or_zero()
        };
        if n == Vec3::ZERO {
            n = ng;
        } else if n.dot(ng) < 0.0 {
            n = -n;
        }
        SurfaceHit {
            position,
            normal: n,
            geometric_normal: ng,
            triangle,
            vertices,
            barycentric,
            view_dir,
            distance: t,
            footprint: crate::noise::Footprint::default(),
        }
    }
}

/// The footprint of the sample at camera pixel coordinates `(px, py)` whose ray made `hit`:
/// the rays `step` pixels further along x and along y, met with the hit's plane. A ray
/// (nearly) parallel to the plane gives a footprint far larger than any kernel (the noise
/// filters to its mean there), never a non-finite one.
pub fn ray_footprint(camera: &Camera, px: f32, py: f32, step: Vec2, hit: &SurfaceHit) -> Footprint {
    let ng = hit.geometric_normal;
    let far = (1.0 + hit.distance) * 1e4;
    let offset = |qx: f32, qy: f32, fallback: Vec3| {
        let (o, d) = camera.ray(qx, qy);
        let denominator = d.dot(ng);
        let t = (hit.position - o).dot(ng) / denominator;
        let on_plane = o + d * t;
        let delta = on_plane - hit.position;
        if denominator.abs() > 1e-6 && t > 0.0 && delta.is_finite() && delta.length() < far {
            delta
        } else {
            fallback * far
        }
    };
    let (u, v) = ng.any_orthonormal_pair();
    Footprint {
        dx: offset(px + step.x, py, u),
        dy: offset(px, py + step.y, v),
    }
}

// ---------------------------------------------------------------------------------------------
// Rendering
// ---------------------------------------------------------------------------------------------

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
            width: crate::presets::IMAGE_SIDE,
            height: crate::presets::IMAGE_SIDE,
            supersampling: crate::presets::SUPERSAMPLING,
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

/// Scale from output pixel coordinates to the camera's pixel coordinates (the camera may have
/// been framed for another resolution; its framing is then stretched to the output size).
fn pixel_scale(camera: &Camera, width: u32, height: u32) -> (f32, f32) {
    (
        camera.width() as f32 / width.max(1) as f32,
        camera.height() as f32 / height.max(1) as f32,
    )
}

/// Renders an 8-bit sRGB image.
///
/// For each of the `N × N` subpixel samples of a pixel (sub-cell centres, `N =
/// settings.supersampling`, at least 1), the ray from `camera` is traced; on a hit, `albedo`
/// gives the sRGB albedo in [0, 1], which is linearized and lit with `settings.lighting`; on a
/// miss the background is the sample. Samples are averaged in linear light and encoded to
/// 8-bit sRGB. Rows are rendered in parallel (rayon).
///
/// The image is `settings.width × settings.height`; frame `camera` for the same size (otherwise
/// its framing is stretched). A zero width or height gives an empty image.
pub fn render_rgb<F: Fn(&SurfaceHit) -> Vec3 + Sync>(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    albedo: F,
) -> image::RgbImage {
    render_rgb_with(
        scene,
        camera,
        settings,
        &NoProgress,
        || (),
        |_, hit| albedo(hit),
    )
}

/// [`render_rgb`] with per-worker mutable state and progress: `init` makes a state (e.g. a
/// noise evaluator with its caches) for each rayon work item, and `albedo` gets it with each
/// hit. The state must not change the results (a cache), since how pixels are split among
/// states is unspecified. `progress` gets one stage, `rendering`, counted in rows.
pub fn render_rgb_with<S, I, F>(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    progress: &dyn Progress,
    init: I,
    albedo: F,
) -> image::RgbImage
where
    I: Fn() -> S + Sync,
    F: Fn(&mut S, &SurfaceHit) -> Vec3 + Sync,
{
    let (w, h) = (settings.width, settings.height);
    if w == 0 || h == 0 {
        return image::RgbImage::new(w, h);
    }
    let n = settings.supersampling.clamp(1, 64);
    let inv_n = 1.0 / n as f32;
    let inv_samples = 1.0 / (n * n) as f32;
    let (kx, ky) = pixel_scale(camera, w, h);
    // One sample's extent in camera pixels: the footprint's ray differentials.
    let step = Vec2::new(kx, ky) * inv_n;
    let background = srgb_to_linear_vec3(settings.background);
    let lighting = settings.lighting;
    progress.begin("rendering", h as u64);
    let row_len = w as usize * 3;
    let mut buf = vec![0u8; row_len * h as usize];
    buf.par_chunks_mut(row_len)
        .enumerate()
        .for_each_init(&init, |state, (y, row)| {
            for (x, px) in row.chunks_exact_mut(3).enumerate() {
                let mut sum = Vec3::ZERO;
                for j in 0..n {
                    let sy = y as f32 + (j as f32 + 0.5) * inv_n;
                    for i in 0..n {
                        let sx = x as f32 + (i as f32 + 0.5) * inv_n;
                        let (o, d) = camera.ray(sx * kx, sy * ky);
                        sum += match scene.trace(o, d) {
                            Some(mut hit) => {
                                hit.footprint = ray_footprint(camera, sx * kx, sy * ky, step, &hit);
                                let a = albedo(state, &hit);
                                lighting.shade(srgb_to_linear_vec3(a), hit.normal)
                            }
                            None => background,
                        };
                    }
                }
                px.copy_from_slice(&encode_srgb8(sum * inv_samples));
            }
            progress.advance(1);
        });
    progress.end();
    image::RgbImage::from_raw(w, h, buf).unwrap_or_else(|| image::RgbImage::new(w, h))
}

/// Per-pixel values of [`render_scalar`] and which pixels the surface covers.
#[derive(Clone, Debug, PartialEq)]
pub struct MaskedField {
    /// `f(hit)` where the pixel centre's ray hits the surface, 0 elsewhere.
    pub field: Field,
    /// Whether the pixel centre's ray hit the surface, row-major like `field`.
    pub covered: Vec<bool>,
}

impl MaskedField {
    /// The value at pixel `(x, y)`, `None` outside the image or where the surface is not hit.
    pub fn get(&self, x: usize, y: usize) -> Option<f32> {
        if x >= self.field.width || y >= self.field.height {
            return None;
        }
        let i = y * self.field.width + x;
        self.covered[i].then_some(self.field.data[i])
    }

    /// Number of covered pixels.
    pub fn covered_count(&self) -> usize {
        self.covered.iter().filter(|&&c| c).count()
    }

    /// The values of the covered pixels, in row-major order.
    pub fn covered_values(&self) -> impl Iterator<Item = f32> + '_ {
        self.field
            .data
            .iter()
            .zip(&self.covered)
            .filter(|(_, c)| **c)
            .map(|(v, _)| *v)
    }
}

/// Evaluates `f` at the surface point seen through each pixel centre (one ray per pixel, no
/// lighting, no antialiasing): the raw values for measurements. Rows run in parallel. Frame
/// `camera` for `width × height` (otherwise its framing is stretched).
pub fn render_scalar<F: Fn(&SurfaceHit) -> f32 + Sync>(
    scene: &Scene,
    camera: &Camera,
    width: u32,
    height: u32,
    f: F,
) -> MaskedField {
    render_scalar_with(scene, camera, width, height, || (), |_, hit| f(hit))
}

/// [`render_scalar`] with per-worker mutable state made by `init` (see [`render_rgb_with`]).
pub fn render_scalar_with<S, I, F>(
    scene: &Scene,
    camera: &Camera,
    width: u32,
    height: u32,
    init: I,
    f: F,
) -> MaskedField
where
    I: Fn() -> S + Sync,
    F: Fn(&mut S, &SurfaceHit) -> f32 + Sync,
{
    let n = width as usize * height as usize;
    let mut values = vec![0.0f32; n];
    let mut covered = vec![false; n];
    if n > 0 {
        let (kx, ky) = pixel_scale(camera, width, height);
        values
            .par_chunks_mut(width as usize)
            .zip(covered.par_chunks_mut(width as usize))
            .enumerate()
            .for_each_init(&init, |state, (y, (vrow, crow))| {
                for x in 0..width as usize {
                    let (px, py) = ((x as f32 + 0.5) * kx, (y as f32 + 0.5) * ky);
                    let (o, d) = camera.ray(px, py);
                    if let Some(mut hit) = scene.trace(o, d) {
                        hit.footprint = ray_footprint(camera, px, py, Vec2::new(kx, ky), &hit);
                        vrow[x] = f(state, &hit);
                        crow[x] = true;
                    }
                }
            });
    }
    MaskedField {
        field: Field {
            width: width as usize,
            height: height as usize,
            data: values,
        },
        covered,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::camera::CameraSpec;
    use glam::DVec3;

    /// Brute-force closest hit over every mesh triangle with double-precision Möller–Trumbore:
    /// `(mesh triangle index, t)`. Independent of the BVH path; for tests.
    fn brute_force_hit(mesh: &Mesh, origin: Vec3, dir: Vec3) -> Option<(u32, f64)> {
        let o = origin.as_dvec3();
        let d = dir.normalize().as_dvec3();
        let mut best: Option<(u32, f64)> = None;
        for (i, t) in mesh.triangles.iter().enumerate() {
            let p = |k: usize| -> DVec3 { mesh.positions[t[k] as usize].as_dvec3() };
            let (v0, v1, v2) = (p(0), p(1), p(2));
            let e1 = v1 - v0;
            let e2 = v2 - v0;
            let pv = d.cross(e2);
            let det = e1.dot(pv);
            if det.abs() < 1e-14 {
                continue;
            }
            let inv = 1.0 / det;
            let tv = o - v0;
            let u = tv.dot(pv) * inv;
            if !(0.0..=1.0).contains(&u) {
                continue;
            }
            let qv = tv.cross(e1);
            let v = d.dot(qv) * inv;
            if v < 0.0 || u + v > 1.0 {
                continue;
            }
            let tt = e2.dot(qv) * inv;
            if tt > 0.0 && best.is_none_or(|(_, bt)| tt < bt) {
                best = Some((i as u32, tt));
            }
        }
        best
    }

    /// A small deterministic PCG-ish generator (no rand dependency).
    struct Rng(u64);
    impl Rng {
        fn next_u32(&mut self) -> u32 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let x = self.0;
            (((x >> 18) ^ x) >> 27) as u32 ^ (x >> 59) as u32
        }
        fn uniform(&mut self) -> f32 {
            (self.next_u32() >> 8) as f32 / (1u32 << 24) as f32
        }
        fn range(&mut self, lo: f32, hi: f32) -> f32 {
            lo + (hi - lo) * self.uniform()
        }
        fn unit_vector(&mut self) -> Vec3 {
            loop {
                let v = Vec3::new(
                    self.range(-1.0, 1.0),
                    self.range(-1.0, 1.0),
                    self.range(-1.0, 1.0),
                );
                let l = v.length_squared();
                if l > 1e-4 && l <= 1.0 {
                    return v / l.sqrt();
                }
            }
        }
    }

    fn with_smooth_normals(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Mesh {
        let mut normals = vec![Vec3::ZERO; positions.len()];
        for t in &triangles {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            let n = (b - a).cross(c - a);
            for &i in t {
                normals[i as usize] += n;
            }
        }
        let normals = normals.into_iter().map(|n| n.normalize_or_zero()).collect();
        Mesh {
            origin: glam::DVec3::ZERO,
            positions,
            normals,
            uvs: None,
            triangles,
            ..Mesh::default()
        }
    }

    /// Icosahedron subdivided `levels` times, projected onto the unit sphere.
    fn icosphere(levels: u32) -> Mesh {
        let p = (1.0 + 5f32.sqrt()) / 2.0;
        let mut pos: Vec<Vec3> = [
            (-1.0, p, 0.0),
            (1.0, p, 0.0),
            (-1.0, -p, 0.0),
            (1.0, -p, 0.0),
            (0.0, -1.0, p),
            (0.0, 1.0, p),
            (0.0, -1.0, -p),
            (0.0, 1.0, -p),
            (p, 0.0, -1.0),
            (p, 0.0, 1.0),
            (-p, 0.0, -1.0),
            (-p, 0.0, 1.0),
        ]
        .iter()
        .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
        .collect();
        let mut tris: Vec<[u32; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for _ in 0..levels {
            let mut mid = std::collections::HashMap::new();
            let mut midpoint = |a: u32, b: u32, pos: &mut Vec<Vec3>| -> u32 {
                *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    pos.push((0.5 * (pos[a as usize] + pos[b as usize])).normalize());
                    pos.len() as u32 - 1
                })
            };
            let mut next = Vec::with_capacity(tris.len() * 4);
            for [a, b, c] in tris {
                let ab = midpoint(a, b, &mut pos);
                let bc = midpoint(b, c, &mut pos);
                let ca = midpoint(c, a, &mut pos);
                next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
            }
            tris = next;
        }
        with_smooth_normals(pos, tris)
    }

    /// Axis-aligned box `[min, max]`, 12 triangles, outward winding.
    fn cuboid(min: Vec3, max: Vec3) -> Mesh {
        let c = |i: u32| {
            Vec3::new(
                if i & 1 == 0 { min.x } else { max.x },
                if i & 2 == 0 { min.y } else { max.y },
                if i & 4 == 0 { min.z } else { max.z },
            )
        };
        let positions = (0..8).map(c).collect();
        let quads = [
            [0, 2, 3, 1], // -z
            [4, 5, 7, 6], // +z
            [0, 1, 5, 4], // -y
            [2, 6, 7, 3], // +y
            [0, 4, 6, 2], // -x
            [1, 3, 7, 5], // +x
        ];
        let mut triangles = Vec::new();
        for [a, b, c, d] in quads {
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
        with_smooth_normals(positions, triangles)
    }

    /// A flat `n × n` grid in the XZ plane at height `y`, covering `[x0, x1] × [z0, z1]`.
    fn grid(n: u32, x0: f32, x1: f32, z0: f32, z1: f32, y: f32) -> Mesh {
        let mut positions = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let u = i as f32 / n as f32;
                let v = j as f32 / n as f32;
                positions.push(Vec3::new(x0 + (x1 - x0) * u, y, z0 + (z1 - z0) * v));
            }
        }
        let mut triangles = Vec::new();
        let idx = |i: u32, j: u32| j * (n + 1) + i;
        for j in 0..n {
            for i in 0..n {
                triangles.push([idx(i, j), idx(i, j + 1), idx(i + 1, j)]);
                triangles.push([idx(i + 1, j), idx(i, j + 1), idx(i + 1, j + 1)]);
            }
        }
        let normals = vec![Vec3::Y; positions.len()];
        Mesh {
            origin: glam::DVec3::ZERO,
            positions,
            normals,
            uvs: None,
            triangles,
            ..Mesh::default()
        }
    }

    /// Random overlapping triangles (a non-manifold soup: many near-coincident candidates).
    fn soup(rng: &mut Rng, count: usize) -> Mesh {
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        for k in 0..count {
            let c = Vec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            );
            let s = rng.range(0.05, 0.5);
            for _ in 0..3 {
                positions.push(c + s * rng.unit_vector());
            }
            let b = 3 * k as u32;
            triangles.push([b, b + 1, b + 2]);
        }
        with_smooth_normals(positions, triangles)
    }

    fn merge(meshes: &[Mesh]) -> Mesh {
        let mut out = Mesh::default();
        for m in meshes {
            let base = out.positions.len() as u32;
            out.positions.extend(&m.positions);
            out.normals.extend(&m.normals);
            out.triangles
                .extend(m.triangles.iter().map(|t| t.map(|i| i + base)));
        }
        out
    }

    /// Compares BVH hits with brute force for `count` random rays aimed at the mesh's box.
    fn check_against_brute_force(mesh: &Mesh, rng: &mut Rng, count: usize) {
        let scene = Scene::new(mesh);
        let (min, max) = scene.bounds();
        let centre = 0.5 * (min + max);
        let radius = 0.5 * (max - min).length();
        let (mut hits, mut same_triangle) = (0, 0);
        for k in 0..count {
            let origin = if k % 4 == 3 {
                // Some rays start inside the box (grown a little, so that the origin of a ray
                // is never exactly on a flat mesh's plane).
                let (lo, hi) = (min - 0.05 * radius, max + 0.05 * radius);
                lo + (hi - lo) * Vec3::new(rng.uniform(), rng.uniform(), rng.uniform())
            } else {
                centre + rng.unit_vector() * radius * rng.range(1.2, 3.0)
            };
            let target = min + (max - min) * Vec3::new(rng.uniform(), rng.uniform(), rng.uniform());
            let dir = if k % 5 == 4 {
                rng.unit_vector()
            } else {
                (target - origin).normalize()
            };
            let got = scene.trace(origin, dir);
            let want = brute_force_hit(mesh, origin, dir);
            match (got, want) {
                (None, None) => {}
                (Some(h), Some((tri, t))) => {
                    hits += 1;
                    let dt = (h.distance as f64 - t).abs();
                    if h.triangle == tri {
                        same_triangle += 1;
                    }
                    assert!(
                        h.triangle == tri || dt < 1e-4,
                        "ray {k}: BVH hit triangle {} at t={}, brute force {tri} at t={t}",
                        h.triangle,
                        h.distance
                    );
                    assert!(dt < 1e-3 * (1.0 + t), "ray {k}: t {} vs {t}", h.distance);
                    // The hit is on the ray and on the triangle.
                    let on_ray = origin + dir * h.distance;
                    assert!((on_ray - h.position).length() < 1e-3 * (1.0 + t as f32));
                    assert!((h.barycentric.element_sum() - 1.0).abs() < 1e-4);
                    assert!(h.barycentric.min_element() >= -1e-5);
                    assert!((h.normal.length() - 1.0).abs() < 1e-4);
                    assert!(h.geometric_normal.dot(h.view_dir) >= 0.0);
                    assert!(h.normal.dot(h.geometric_normal) >= 0.0);
                    assert!((h.view_dir + dir).length() < 1e-5);
                }
                (got, want) => {
                    // A grazing ray exactly along an edge may legitimately be decided either
                    // way; accept it only when the brute-force hit is on a triangle's edge.
                    let edge_case = match (got, want) {
                        (None, Some((tri, _))) => {
                            let t =
                                mesh.triangles[tri as usize].map(|i| mesh.positions[i as usize]);
                            let d = brute_force_edge_distance(t, origin, dir);
                            d < 1e-5
                        }
                        (Some(h), None) => h.barycentric.min_element() < 1e-5,
                        _ => false,
                    };
                    assert!(
                        edge_case,
                        "ray {k} from {origin} dir {dir}: BVH {got:?} vs brute force {want:?}"
                    );
                }
            }
        }
        assert!(
            hits > count / 10,
            "too few hits ({hits}) to be a meaningful test"
        );
        assert!(
            same_triangle * 10 >= hits * 9,
            "{same_triangle} of {hits} on the same triangle"
        );
    }

    /// Smallest barycentric coordinate of the ray's crossing of the triangle's plane (how far
    /// inside the closest edge, relative).
    fn brute_force_edge_distance(t: [Vec3; 3], origin: Vec3, dir: Vec3) -> f32 {
        let (v0, v1, v2) = (t[0].as_dvec3(), t[1].as_dvec3(), t[2].as_dvec3());
        let (o, d) = (origin.as_dvec3(), dir.as_dvec3());
        let e1 = v1 - v0;
        let e2 = v2 - v0;
        let pv = d.cross(e2);
        let inv = 1.0 / e1.dot(pv);
        let tv = o - v0;
        let u = tv.dot(pv) * inv;
        let v = d.dot(tv.cross(e1)) * inv;
        u.min(v).min(1.0 - u - v).abs() as f32
    }

    #[test]
    fn bvh_matches_brute_force_on_hand_built_meshes() {
        let mut rng = Rng(0x5eed);
        check_against_brute_force(&icosphere(3), &mut rng, 4000);
        check_against_brute_force(
            &cuboid(Vec3::new(-1.0, -0.5, -2.0), Vec3::new(2.0, 0.5, 1.0)),
            &mut rng,
            4000,
        );
        check_against_brute_force(&grid(16, -1.0, 1.0, -1.0, 1.0, 0.25), &mut rng, 4000);
        let s = soup(&mut rng, 600);
        check_against_brute_force(&s, &mut rng, 4000);
        let scene = merge(&[
            icosphere(2),
            cuboid(Vec3::new(0.5, -2.0, -0.5), Vec3::new(3.0, -1.5, 0.5)),
            grid(8, -4.0, 4.0, -4.0, 4.0, -2.5),
        ]);
        check_against_brute_force(&scene, &mut rng, 4000);
    }

    #[test]
    fn closed_mesh_is_watertight_at_edges_and_vertices() {
        // Rays aimed exactly at the vertices and edge midpoints of closed convex meshes, from
        // outside and towards the inside (so a ray that passes a hair beside the target still
        // enters the solid), must all hit: no cracks between triangles sharing an edge.
        let mut rng = Rng(7);
        for mesh in [
            icosphere(3),
            cuboid(Vec3::splat(2.0), Vec3::new(3.0, 2.5, 4.0)),
        ] {
            let scene = Scene::new(&mesh);
            let (min, max) = scene.bounds();
            let centre = 0.5 * (min + max);
            let mut targets: Vec<Vec3> = mesh.positions.clone();
            for t in &mesh.triangles {
                for k in 0..3 {
                    let a = mesh.positions[t[k] as usize];
                    let b = mesh.positions[t[(k + 1) % 3] as usize];
                    targets.push(0.5 * (a + b));
                    targets.push(a.lerp(b, 0.3));
                }
            }
            for (k, &target) in targets.iter().enumerate() {
                let inward = (centre - target).normalize();
                let dir = (inward + 0.3 * rng.unit_vector()).normalize();
                let origin = target - dir * rng.range(0.5, 5.0);
                let want = (target - origin).length();
                let hit = scene
                    .trace(origin, dir)
                    .unwrap_or_else(|| panic!("target {k} {target}: crack, the ray missed"));
                assert!(
                    (hit.distance - want).abs() < 1e-4 * (1.0 + want),
                    "target {k}: hit at {} instead of {want}",
                    hit.distance
                );
            }
        }
    }

    #[test]
    fn flat_grid_is_watertight_at_interior_edges_and_vertices() {
        // Axis-aligned grid: every triangle box is flat and its edges lie on box boundaries.
        let mesh = grid(16, -1.0, 1.0, -1.0, 1.0, 0.5);
        let scene = Scene::new(&mesh);
        let mut rng = Rng(11);
        let mut n = 0;
        for j in 1..32 {
            for i in 1..32 {
                // Vertices (both even), edge midpoints and cell centres, strictly inside.
                let target = Vec3::new(-1.0 + i as f32 / 16.0, 0.5, -1.0 + j as f32 / 16.0);
                for dir in [
                    Vec3::NEG_Y,
                    (Vec3::NEG_Y + 0.5 * rng.unit_vector()).normalize(),
                ] {
                    let dir = if dir.y >= -0.1 { Vec3::NEG_Y } else { dir };
                    let origin = target - dir * 2.0;
                    let hit = scene
                        .trace(origin, dir)
                        .unwrap_or_else(|| panic!("crack at {target} for {dir}"));
                    assert!((hit.distance - 2.0).abs() < 1e-5);
                    n += 1;
                }
            }
        }
        assert_eq!(n, 2 * 31 * 31);
    }

    #[test]
    fn bvh_matches_brute_force_on_real_meshes() {
        let mut rng = Rng(0xb0b);
        for file in ["icosphere.obj", "bunny_small.obj", "suzanne.obj"] {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("tests/data/real")
                .join(file);
            let mesh = Mesh::load(&path).unwrap_or_else(|e| panic!("{e}"));
            check_against_brute_force(&mesh, &mut rng, 2000);
        }
    }

    #[test]
    fn tiny_and_broken_meshes_do_not_panic() {
        let empty = Scene::new(&Mesh::default());
        assert!(empty.trace(Vec3::ZERO, Vec3::X).is_none());
        let (min, max) = empty.bounds();
        let cam = Camera::frame(CameraSpec::default(), min, max, 8, 8);
        let img = render_rgb(
            &empty,
            &cam,
            &RenderSettings {
                width: 8,
                height: 8,
                ..Default::default()
            },
            |_| Vec3::ONE,
        );
        assert_eq!(
            img.get_pixel(3, 3).0,
            encode_srgb8(srgb_to_linear_vec3(Vec3::splat(0.8)))
        );

        let one = Mesh {
            origin: glam::DVec3::ZERO,
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Z],
            normals: vec![],
            uvs: None,
            triangles: vec![[0, 2, 1]],
            ..Mesh::default()
        };
        let scene = Scene::new(&one);
        let hit = scene
            .trace(Vec3::new(0.2, 1.0, 0.2), Vec3::NEG_Y)
            .expect("hits the triangle");
        assert!((hit.distance - 1.0).abs() < 1e-6);
        assert_eq!(hit.normal, Vec3::Y);
        // From below: normals flip to face the viewer.
        let hit = scene.trace(Vec3::new(0.2, -1.0, 0.2), Vec3::Y).unwrap();
        assert_eq!(hit.normal, Vec3::NEG_Y);
        assert_eq!(hit.geometric_normal, Vec3::NEG_Y);
        assert!(scene.trace(Vec3::new(0.2, 1.0, 0.2), Vec3::Y).is_none());
        assert!(scene.trace(Vec3::new(0.2, 1.0, 0.2), Vec3::ZERO).is_none());
        assert!(scene.trace(Vec3::splat(f32::NAN), Vec3::NEG_Y).is_none());

        let broken = Mesh {
            origin: glam::DVec3::ZERO,
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Z, Vec3::splat(f32::NAN)],
            normals: vec![Vec3::Y; 2],
            uvs: None,
            triangles: vec![[0, 1, 9], [0, 1, 3], [0, 0, 1], [1, 0, 2]],
            ..Mesh::default()
        };
        let scene = Scene::new(&broken);
        assert_eq!(scene.triangle_count(), 1);
        assert_eq!(scene.skipped_triangles(), 3);
        let hit = scene.trace(Vec3::new(0.2, 1.0, 0.2), Vec3::NEG_Y).unwrap();
        assert_eq!(hit.triangle, 3);
        assert_eq!(hit.vertices, [1, 0, 2]);
    }

    #[test]
    fn barycentric_interpolation_reproduces_linear_functions() {
        let mut rng = Rng(42);
        let mesh = merge(&[icosphere(2), soup(&mut rng, 50)]);
        let scene = Scene::new(&mesh);
        let a = Vec3::new(0.3, -1.7, 2.1);
        let f = |p: Vec3| a.dot(p) + 0.5;
        let g = |p: Vec3| Vec3::new(2.0 * p.x - p.z, p.y + 3.0, -p.x + 0.25 * p.z);
        let h2 = |p: Vec3| Vec2::new(p.x + p.y, 2.0 * p.z);
        let scalars: Vec<f32> = mesh.positions.iter().map(|&p| f(p)).collect();
        let vectors: Vec<Vec3> = mesh.positions.iter().map(|&p| g(p)).collect();
        let uvs: Vec<Vec2> = mesh.positions.iter().map(|&p| h2(p)).collect();
        let mut n = 0;
        for _ in 0..2000 {
            let origin = rng.unit_vector() * 4.0;
            let dir = (rng.unit_vector() * 0.5 - origin).normalize();
            if let Some(hit) = scene.trace(origin, dir) {
                n += 1;
                let p = hit.interpolate_vec3(&mesh.positions);
                assert!((p - hit.position).length() < 1e-5);
                assert!((hit.interpolate_scalar(&scalars) - f(hit.position)).abs() < 1e-5);
                assert!((hit.interpolate_vec3(&vectors) - g(hit.position)).length() < 1e-5);
                assert!((hit.interpolate_vec2(&uvs) - h2(hit.position)).length() < 1e-5);
            }
        }
        assert!(n > 500);
    }

    #[test]
    fn srgb_round_trip() {
        for v in 0..=255u8 {
            let s = v as f32 / 255.0;
            let lin = srgb_to_linear(s);
            assert_eq!(unorm_to_u8(linear_to_srgb(lin)), v);
            assert!((linear_to_srgb(lin) - s).abs() < 1e-5);
        }
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
        assert!((srgb_to_linear(0.5) - 0.214_041).abs() < 1e-5);
        assert_eq!(encode_srgb8(Vec3::new(-1.0, f32::NAN, 2.0)), [0, 0, 255]);
    }

    #[test]
    fn top_view_scalar_render_sees_world_coordinates() {
        // A plane filling [-2, 2] × [-1, 1]: the Top view at 80 × 40 has 0.05 world units/pixel.
        let mesh = grid(4, -2.0, 2.0, -1.0, 1.0, 0.0);
        let scene = Scene::new(&mesh);
        let (min, max) = scene.bounds();
        let cam = Camera::frame(CameraSpec::Top, min, max, 80, 40);
        let s = cam.pixel_size_world().unwrap();
        assert!((s - 0.05).abs() < 1e-7);
        let img = render_scalar(&scene, &cam, 80, 40, |h| h.position.x + 10.0 * h.position.z);
        assert_eq!(img.covered_count(), 80 * 40);
        for y in 0..40 {
            for x in 0..80 {
                let want = (min.x + (x as f32 + 0.5) * s) + 10.0 * (min.z + (y as f32 + 0.5) * s);
                let got = img.get(x, y).unwrap();
                assert!((got - want).abs() < 1e-4, "({x}, {y}): {got} vs {want}");
            }
        }
        assert_eq!(img.get(80, 0), None);
        // A larger frame: only the plane's footprint is covered.
        let cam = Camera::frame(
            CameraSpec::Top,
            Vec3::new(-4.0, 0.0, -2.0),
            Vec3::new(4.0, 0.0, 2.0),
            80,
            40,
        );
        let img = render_scalar(&scene, &cam, 80, 40, |_| 1.0);
        assert_eq!(img.covered_count(), 40 * 20);
        assert!(img.get(0, 0).is_none() && img.get(40, 20) == Some(1.0));
        assert_eq!(img.covered_values().count(), 800);
    }

    /// 8-bit colours equal up to one level (summation order differs from the expectation).
    fn assert_close(got: [u8; 3], want: [u8; 3]) {
        let ok = got.iter().zip(&want).all(|(a, b)| a.abs_diff(*b) <= 1);
        assert!(ok, "{got:?} vs {want:?}");
    }

    #[test]
    fn rgb_render_lighting_and_antialiased_silhouette() {
        // Plane x ∈ [0, 1.125], z ∈ [0, 1], framed as x ∈ [0, 2] over 8 px: pixel 4 is half
        // covered, pixels 0..4 fully covered, 5..8 background.
        let mesh = grid(1, 0.0, 1.125, 0.0, 2.0, 0.0);
        let scene = Scene::new(&mesh);
        let cam = Camera::frame(CameraSpec::Top, Vec3::ZERO, Vec3::new(2.0, 0.0, 2.0), 8, 8);
        let albedo = Vec3::new(0.91, 0.42, 0.13);
        let bg = Vec3::new(0.2, 0.6, 1.0);
        let settings = RenderSettings {
            width: 8,
            height: 8,
            supersampling: 4,
            background: bg,
            lighting: Lighting::Unlit,
            filter: false,
        };
        assert!(settings.validate().is_ok());
        let img = render_rgb(&scene, &cam, &settings, |_| albedo);
        let a8 = encode_srgb8(srgb_to_linear_vec3(albedo));
        let b8 = encode_srgb8(srgb_to_linear_vec3(bg));
        let half = encode_srgb8(0.5 * (srgb_to_linear_vec3(albedo) + srgb_to_linear_vec3(bg)));
        for y in 0..8 {
            for x in 0..4 {
                assert_close(img.get_pixel(x, y).0, a8);
            }
            assert_close(img.get_pixel(4, y).0, half);
            for x in 5..8 {
                assert_close(img.get_pixel(x, y).0, b8);
            }
        }
        // Lambert: light 60° off the normal gives ambient + (1 - ambient)/2.
        let ambient = 0.2;
        let lit = RenderSettings {
            lighting: Lighting::Lambert {
                direction: Vec3::new(3f32.sqrt(), 1.0, 0.0) * 5.0,
                ambient,
            },
            ..settings
        };
        let img = render_rgb(&scene, &cam, &lit, |_| albedo);
        let want = encode_srgb8(srgb_to_linear_vec3(albedo) * (ambient + (1.0 - ambient) * 0.5));
        assert_close(img.get_pixel(1, 1).0, want);
        // Light from below: ambient only.
        let below = RenderSettings {
            lighting: Lighting::Lambert {
                direction: Vec3::NEG_Y,
                ambient,
            },
            ..settings
        };
        let img = render_rgb(&scene, &cam, &below, |_| albedo);
        assert_eq!(
            img.get_pixel(1, 1).0,
            encode_srgb8(srgb_to_linear_vec3(albedo) * ambient)
        );
        // A camera framed at another resolution is stretched to the image.
        let img = render_rgb(
            &scene,
            &Camera::frame(
                CameraSpec::Top,
                Vec3::ZERO,
                Vec3::new(2.0, 0.0, 2.0),
                16,
                16,
            ),
            &settings,
            |_| albedo,
        );
        assert_close(img.get_pixel(4, 4).0, half);
    }

    #[test]
    fn orbit_render_of_sphere_is_centred_and_antialiased() {
        let mesh = icosphere(3);
        let scene = Scene::new(&mesh);
        let (min, max) = scene.bounds();
        let spec = CameraSpec::Orbit {
            yaw_deg: 20.0,
            pitch_deg: 30.0,
            fov_deg: 30.0,
        };
        let cam = Camera::frame(spec, min, max, 64, 48);
        let img = render_scalar(&scene, &cam, 64, 48, |h| h.normal.dot(h.view_dir));
        // Whole sphere inside the image: the border is uncovered, the centre covered and the
        // shading normal faces the viewer there.
        for x in 0..64 {
            assert!(img.get(x, 0).is_none() && img.get(x, 47).is_none());
        }
        for y in 0..48 {
            assert!(img.get(0, y).is_none() && img.get(63, y).is_none());
        }
        assert!(img.get(32, 24).unwrap() > 0.99);
        assert!(img.covered_values().all(|v| v > -0.05));
        let settings = RenderSettings {
            width: 64,
            height: 48,
            supersampling: 3,
            ..Default::default()
        };
        let rgb = render_rgb(&scene, &cam, &settings, |_| Vec3::splat(0.5));
        assert_eq!(rgb.dimensions(), (64, 48));
        let bg = encode_srgb8(srgb_to_linear_vec3(settings.background));
        assert_eq!(rgb.get_pixel(0, 0).0, bg);
        assert_ne!(rgb.get_pixel(32, 24).0, bg);
    }

    #[test]
    fn stateful_renderers_match_stateless_ones() {
        let mesh = icosphere(2);
        let scene = Scene::new(&mesh);
        let (min, max) = scene.bounds();
        let cam = Camera::frame(CameraSpec::default(), min, max, 40, 30);
        let settings = RenderSettings {
            width: 40,
            height: 30,
            supersampling: 2,
            ..Default::default()
        };
        let colour = |h: &SurfaceHit| 0.5 * (h.normal + Vec3::ONE);
        let plain = render_rgb(&scene, &cam, &settings, colour);
        let calls = std::sync::atomic::AtomicUsize::new(0);
        let with = render_rgb_with(
            &scene,
            &cam,
            &settings,
            &NoProgress,
            || 0u64,
            |count, h| {
                *count += 1;
                calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                colour(h)
            },
        );
        assert_eq!(plain, with);
        assert!(calls.into_inner() > 0);
        let a = render_scalar(&scene, &cam, 40, 30, |h| h.position.y);
        let b = render_scalar_with(&scene, &cam, 40, 30, Vec::<f32>::new, |v, h| {
            v.push(h.position.y);
            h.position.y
        });
        assert_eq!(a, b);
    }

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
