//! A mesh prepared for rendering: its triangles, closest-hit ray casting under an obvhs BVH
//! built on first use, and the surface hits both return (shading normals, barycentric
//! interpolation).

use std::sync::OnceLock;
use std::time::Duration;

use glam::{Vec2, Vec3, Vec3A};
use obvhs::{
    Boundable, BvhBuildParams,
    aabb::Aabb,
    bvh2::{Bvh2, builder::build_bvh2},
    cwbvh::{CwBvh, builder::build_cwbvh},
    ray::{Ray, RayHit},
    triangle::Triangle,
};

use super::watertight::WatertightRay;
use crate::mesh::{Mesh, renderable_triangles};

/// Above this many triangles the BVH is a binary one, built with obvhs' fastest preset (no
/// reinsertion, one triangle a leaf), instead of a compressed wide one (medium preset).
/// Measured on the boot subdivided to 2.1 M triangles, one core: 0.6 s against 2.2 s for the
/// wide BVH's fast preset, most of that the conversion to the wide layout. A scan is
/// rendered offline at a few hundred thousand rays, where the build, not the traversal, is
/// what the user waits for.
const FAST_BVH_TRIANGLES: usize = 500_000;

/// The hierarchy over the triangles (both index primitives through `primitive_indices` and
/// traverse alike).
enum Hierarchy {
    /// obvhs' compressed wide BVH: the fastest traversal.
    Wide(CwBvh),
    /// obvhs' binary BVH: the fastest build.
    Binary(Bvh2),
}

impl Hierarchy {
    fn primitive_indices(&self) -> &[u32] {
        match self {
            Hierarchy::Wide(bvh) => &bvh.primitive_indices,
            Hierarchy::Binary(bvh) => &bvh.primitive_indices,
        }
    }

    /// The closest hit of `ray` (`intersect` gives a primitive's distance), as obvhs'
    /// `ray_traverse`.
    #[inline(always)]
    fn ray_traverse(
        &self,
        ray: Ray,
        hit: &mut RayHit,
        intersect: impl FnMut(&Ray, usize) -> f32,
    ) -> bool {
        match self {
            Hierarchy::Wide(bvh) => bvh.ray_traverse(ray, hit, intersect),
            Hierarchy::Binary(bvh) => bvh.ray_traverse(ray, hit, intersect),
        }
    }
}

/// A mesh prepared for rendering: its renderable triangles, for the renderers' primary
/// visibility (binned over the image, no hierarchy needed) and for ray casting under an
/// obvhs BVH that is built on the first [`Scene::trace`].
///
/// The scene copies what it needs from the mesh (positions, indices, normals), so it does
/// not borrow it. Triangles with an out-of-range vertex index, a non-finite vertex or
/// zero area are left out (they can never be hit) and counted in
/// [`Scene::skipped_triangles`].
pub struct Scene {
    /// The BVH over the primitives, built on first use: a render through a camera needs
    /// none, and on a scan it was the largest allocation and a second of the preparation.
    bvh: OnceLock<Option<Hierarchy>>,
    /// Whether the BVH is the binary one (else the wide one).
    binary: bool,
    /// The primitives: the mesh triangle index of each renderable triangle, ascending.
    primitives: Vec<u32>,
    /// The mesh's vertex positions.
    positions: Vec<Vec3>,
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
            .field("triangles", &self.primitives.len())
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
    /// Prepares `mesh` for rendering. The ray-casting BVH is built on the first
    /// [`Scene::trace`] (PLOC: obvhs' medium preset, a binary BVH with its fastest preset
    /// above 500 k triangles).
    pub fn new(mesh: &Mesh) -> Scene {
        Scene::with_hierarchy(mesh, mesh.triangles.len() > FAST_BVH_TRIANGLES)
    }

    /// [`Scene::new`] with the binary BVH (`binary`) or the wide one, whatever the size.
    fn with_hierarchy(mesh: &Mesh, binary: bool) -> Scene {
        let (primitives, (bounds_min, bounds_max)) =
            renderable_triangles(&mesh.positions, &mesh.triangles);
        let skipped = mesh.triangles.len() - primitives.len();
        if skipped > 0 {
            log::warn!("{skipped} degenerate or invalid triangles left out of the scene");
        }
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
            bvh: OnceLock::new(),
            binary,
            primitives,
            positions: mesh.positions.clone(),
            indices: mesh.triangles.clone(),
            normals,
            bounds_min,
            bounds_max,
            skipped,
        }
    }

    /// The BVH over the triangles, built on the first call (one thread: obvhs builds without
    /// rayon here, so a first call from inside a rayon job cannot deadlock on the cell).
    fn hierarchy(&self) -> Option<&Hierarchy> {
        self.bvh
            .get_or_init(|| {
                if self.primitives.is_empty() {
                    return None;
                }
                let start = std::time::Instant::now();
                // The BVH is built over triangle boxes padded by a small fraction of the scene
                // size: obvhs' ray/box slab test is not conservative, and a ray that hits a
                // triangle exactly on its box's boundary (an edge of an axis-aligned face,
                // say) could otherwise be culled with the box, leaving a crack.
                let (lo, hi) = (self.bounds_min, self.bounds_max);
                let extent = (hi - lo).max_element();
                let magnitude = lo.abs().max(hi.abs()).max_element();
                let pad = Vec3A::splat(1e-5 * (extent + magnitude).max(f32::MIN_POSITIVE));
                let boxes: Vec<PaddedBox> = (0..self.primitives.len())
                    .map(|p| {
                        let b = self.triangle(p).aabb();
                        PaddedBox(Aabb::new(b.min - pad, b.max + pad))
                    })
                    .collect();
                let bvh = if self.binary {
                    let params = BvhBuildParams::fastest_build();
                    Hierarchy::Binary(build_bvh2(&boxes, params, &mut Duration::default()))
                } else {
                    let params = BvhBuildParams::medium_build();
                    Hierarchy::Wide(build_cwbvh(&boxes, params, &mut Duration::default()))
                };
                log::debug!(
                    "ray-casting BVH over {} triangles in {:.2?}",
                    self.primitives.len(),
                    start.elapsed()
                );
                Some(bvh)
            })
            .as_ref()
    }

    /// Bounding box `(min, max)` of the triangles in the scene; inverted (`min = +∞`,
    /// `max = -∞`) when there are none. [`Camera::frame`] accepts either.
    ///
    /// [`Camera::frame`]: crate::render::Camera::frame
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (self.bounds_min, self.bounds_max)
    }

    /// Number of renderable triangles.
    pub fn triangle_count(&self) -> usize {
        self.primitives.len()
    }

    /// Number of mesh triangles left out (bad index, non-finite vertex, zero area).
    pub fn skipped_triangles(&self) -> usize {
        self.skipped
    }

    /// The closest hit along the ray `origin + t·dir`, `t > 0` (`dir` need not be unit; it is
    /// normalized, so [`SurfaceHit::distance`] is a distance). `None` on a miss or for a
    /// non-finite or zero ray. The first call builds the BVH.
    pub fn trace(&self, origin: Vec3, dir: Vec3) -> Option<SurfaceHit> {
        let bvh = self.hierarchy()?;
        let (ray, dir) = WatertightRay::normalized(origin, dir)?;
        let r = Ray::new_inf(origin.into(), dir.into());
        let mut hit = RayHit::none();
        let mut best_bary = [0.0f32; 3];
        let order = bvh.primitive_indices();
        let found = bvh.ray_traverse(r, &mut hit, |r, slot| {
            match ray.intersect(&self.triangle(order[slot] as usize), r.tmax) {
                Some((t, b)) => {
                    best_bary = b;
                    t
                }
                None => f32::INFINITY,
            }
        });
        let slot = hit.primitive_id as usize;
        if !found || slot >= order.len() {
            return None;
        }
        // The closure only returns a finite t below the current tmax, which is exactly when
        // `ray_traverse` accepts it, so `best_bary` belongs to the closest hit.
        Some(self.make_hit(order[slot] as usize, hit.t, best_bary, dir))
    }

    /// The number of primitives (the renderable triangles).
    pub(super) fn primitive_count(&self) -> usize {
        self.primitives.len()
    }

    /// Primitive `prim`'s corners.
    #[inline]
    pub(super) fn triangle(&self, prim: usize) -> Triangle {
        let [a, b, c] = self.indices[self.primitives[prim] as usize];
        let corner = |v: u32| self.positions[v as usize].into();
        Triangle {
            v0: corner(a),
            v1: corner(b),
            v2: corner(c),
        }
    }

    /// The hit of a ray of (unit) direction `dir` with primitive `prim`, at `t` with the
    /// barycentric weights `b` (from [`WatertightRay::intersect`]).
    pub(super) fn make_hit(&self, prim: usize, t: f32, b: [f32; 3], dir: Vec3) -> SurfaceHit {
        let tri = self.triangle(prim);
        let triangle = self.primitives[prim];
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::{encode_srgb8, srgb_to_linear_vec3};
    use crate::render::camera::{Camera, CameraSpec};
    use crate::render::{RenderSettings, render_rgb};
    use glam::DVec3;

    use super::super::test_meshes::{Rng, cuboid, grid, icosphere, merge, soup};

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

    /// Compares BVH hits with brute force for `count` random rays aimed at the mesh's box.
    /// Both hierarchies' closest hits against every triangle's.
    fn check_against_brute_force(mesh: &Mesh, rng: &mut Rng, count: usize) {
        for binary in [false, true] {
            check_hierarchy_against_brute_force(mesh, rng, count, binary);
        }
    }

    fn check_hierarchy_against_brute_force(mesh: &Mesh, rng: &mut Rng, count: usize, binary: bool) {
        let scene = Scene::with_hierarchy(mesh, binary);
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
}
