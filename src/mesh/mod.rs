//! Triangle meshes: the in-memory representation, loaders (glTF 2.0, OBJ), smooth normals,
//! bounds, edge-length subdivision and the procedural models shipped in `meshes/`.
//!
//! Texture coordinates follow the OBJ / OpenGL convention: `u` to the right, `v` upwards,
//! `(0, 0)` at the bottom-left corner of the texture (as [`generate`] makes and writes them).
//! The glTF loader converts from glTF's top-left origin (`v ← 1 − v`).

pub mod generate;
#[cfg(feature = "loaders")]
mod gltf;
mod normals;
#[cfg(feature = "loaders")]
mod obj;
#[cfg(feature = "loaders")]
pub mod scene;
mod subdivide;
mod tangent_field;

use std::path::{Path, PathBuf};

use glam::{DVec3, Vec2, Vec3};

use crate::{Error, Result};

#[cfg(feature = "loaders")]
pub use self::gltf::{
    MAX_TRIANGLES, MAX_VERTICES, asset_folder, load_gltf, load_gltf_bytes, load_gltf_scene,
    load_gltf_scene_bytes, load_gltf_with,
};
pub use self::normals::{FALLBACK_NORMAL, face_normal, repair_normals, smooth_normals};
#[cfg(feature = "loaders")]
pub use self::obj::{load_obj, load_obj_bytes};
pub use self::subdivide::{MAX_SUBDIVIDED_TRIANGLES, SubdivisionReport, subdivision_limit};
pub use self::tangent_field::TangentField;

/// An indexed triangle mesh in world space (node transforms already applied).
///
/// `normals` always has one unit normal per position; `uvs`, when present, one per position.
/// Positions are relative to `origin` (world = `origin` + position): the loaders put the
/// origin at the bounding box's centre, computed in f64, so that a mesh far from the world
/// origin keeps its f32 precision.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Where position zero sits in the world.
    pub origin: DVec3,
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub uvs: Option<Vec<Vec2>>,
    pub triangles: Vec<[u32; 3]>,
    /// Further per-vertex attributes the file carried (glTF `COLOR_n`, `TEXCOORD_n` for
    /// n ≥ 1, application-specific `_NAME`), kept for export and authoring; subdivision
    /// interpolates them.
    pub attributes: Vec<VertexAttribute>,
    /// For each triangle, the source part it came from (an index into the loader's
    /// `SourceScene::parts`: one glTF primitive of one node instance); `None`: one part.
    /// Subdivision gives each child its parent's part.
    pub triangle_parts: Option<Vec<u32>>,
}

/// Most extra vertex attributes a mesh keeps ([`Mesh::attributes`]): what bounds a file
/// that declares many attributes over one large accessor.
pub const MAX_VERTEX_ATTRIBUTES: usize = 8;

/// The vertex attribute a bake writes the tangent field's direction to (the frame the
/// noise used, for a re-render and for other engines): a direction in the node's space, which
/// the glTF loader moves to world space like the normals rather than copying it as data.
pub const DIRECTION_ATTRIBUTE: &str = "_DIRECTION";
/// The vertex attributes a bake writes the rest of a look's per-vertex inputs to (the
/// exported shaders read them): the frequency field's scale, the vertex contrasts of layers
/// 1..3, the dominance map.
pub const FREQUENCY_SCALE_ATTRIBUTE: &str = "_FREQUENCY_SCALE";
/// See [`FREQUENCY_SCALE_ATTRIBUTE`].
pub const LAYER_CONTRAST_ATTRIBUTE: &str = "_LAYER_CONTRAST";
/// See [`FREQUENCY_SCALE_ATTRIBUTE`].
pub const DOMINANCE_ATTRIBUTE: &str = "_DOMINANCE";

/// A named per-vertex attribute of 1 to 4 float components.
#[derive(Clone, Debug, PartialEq)]
pub struct VertexAttribute {
    /// The glTF semantic (`COLOR_0`, `TEXCOORD_1`, `_CONTRAST`, ...).
    pub name: String,
    /// Components per vertex, 1 to 4.
    pub components: usize,
    /// `components` values per vertex, vertex after vertex.
    pub values: Vec<f32>,
}

impl VertexAttribute {
    /// The value of vertex `i`.
    pub fn get(&self, i: usize) -> &[f32] {
        &self.values[i * self.components..(i + 1) * self.components]
    }
}

/// A mesh's local frame: `world = centre + scale * local`. The pipeline moves every mesh
/// into it before any f32 work (centred on its bounding box, diagonal 1), so that a mesh,
/// a scaled copy and a moved copy give the same noise and the same image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalFrame {
    pub centre: DVec3,
    /// The bounding box's diagonal in world units.
    pub scale: f64,
}

impl LocalFrame {
    /// The frame of `mesh`'s bounding box (computed in f64, origin included), or `None`
    /// when the box is empty or not finite.
    pub fn of(mesh: &Mesh) -> Option<LocalFrame> {
        let (lo, hi) = bounds_f64(mesh.positions.iter().map(|p| p.as_dvec3()));
        let scale = (hi - lo).length();
        (scale.is_finite() && scale > 0.0).then(|| LocalFrame {
            centre: mesh.origin + 0.5 * (lo + hi),
            scale,
        })
    }

    /// Moves `mesh` into this frame: afterwards its positions are local coordinates and its
    /// origin is zero (normals and UVs are unchanged).
    pub fn apply(&self, mesh: &mut Mesh) {
        let shift = mesh.origin - self.centre;
        for p in &mut mesh.positions {
            *p = ((p.as_dvec3() + shift) / self.scale).as_vec3();
        }
        mesh.origin = DVec3::ZERO;
    }

    /// A local point in world coordinates.
    pub fn to_world(&self, local: Vec3) -> DVec3 {
        self.centre + self.scale * local.as_dvec3()
    }
}

/// The bounding box of `points` in f64 (`(inf, -inf)` when there are none).
fn bounds_f64(points: impl Iterator<Item = DVec3>) -> (DVec3, DVec3) {
    points.fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| {
        (lo.min(p), hi.max(p))
    })
}

/// Splits f64 world positions into an origin (the bounding box's centre) and f32 positions
/// relative to it: what the loaders store, so that far-off geometry keeps its precision.
#[cfg(feature = "loaders")]
fn centred(positions: &[DVec3]) -> (DVec3, Vec<Vec3>) {
    let (lo, hi) = bounds_f64(positions.iter().copied());
    let origin = if positions.is_empty() {
        DVec3::ZERO
    } else {
        0.5 * (lo + hi)
    };
    let relative = positions.iter().map(|&p| (p - origin).as_vec3()).collect();
    (origin, relative)
}

/// What caps a mesh file's size, in messages.
#[cfg(feature = "loaders")]
const FILE_LIMIT: &str = "the loader's file size limit (LoadOptions::max_file_bytes)";

/// How mesh files are read: what a service rendering uploaded files relies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoadOptions {
    /// Where a glTF file's external buffers may come from.
    pub external_files: ExternalFiles,
    /// The largest file read, mesh or external buffer, bytes (and the largest `byteLength`
    /// a glTF buffer may declare).
    pub max_file_bytes: u64,
}

impl Default for LoadOptions {
    /// External buffers inside the asset's folder; files of at most 1 GiB.
    fn default() -> Self {
        LoadOptions {
            external_files: ExternalFiles::default(),
            max_file_bytes: 1 << 30,
        }
    }
}

/// Where a glTF file's external buffers (`"uri": "file.bin"`) may be read from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ExternalFiles {
    /// Regular files inside the asset's folder or below it: relative URIs without `..`,
    /// resolved with symlinks followed and checked to stay inside (no absolute paths, no
    /// device or special files). The default.
    #[default]
    InsideAssetFolder,
    /// Any regular file the process can read, absolute paths and `..` included: for assets
    /// you trust.
    Anywhere,
    /// None: only the GLB binary chunk and data URIs.
    Forbidden,
}

/// Why [`ExternalFiles::resolve`] gives no file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Unresolved {
    /// The policy refuses it (forbidden, outside the folder, not a regular file).
    Refused(String),
    /// It is allowed but cannot be read (missing, unreadable).
    Unreadable(String),
}

impl std::fmt::Display for Unresolved {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Unresolved::Refused(why) | Unresolved::Unreadable(why) => f.write_str(why),
        }
    }
}

impl ExternalFiles {
    /// The regular file `reference` names, resolved in `folder` (a glTF file's folder, a
    /// preset's) under this policy. Inside the folder: a relative path without `..`,
    /// resolved with symlinks followed and checked to stay inside.
    pub fn resolve(
        self,
        folder: &Path,
        reference: &Path,
    ) -> std::result::Result<PathBuf, Unresolved> {
        use std::path::Component;
        let refused = |why: &str| Err(Unresolved::Refused(why.to_string()));
        let file = match self {
            ExternalFiles::Forbidden => return refused("external files are not allowed"),
            ExternalFiles::Anywhere => folder.join(reference),
            ExternalFiles::InsideAssetFolder => {
                if reference
                    .components()
                    .any(|c| !matches!(c, Component::Normal(_) | Component::CurDir))
                {
                    return refused("only relative paths inside the folder are allowed");
                }
                let inside = folder.canonicalize().map_err(|e| {
                    Unresolved::Unreadable(format!("its folder {}: {e}", folder.display()))
                })?;
                let resolved = inside
                    .join(reference)
                    .canonicalize()
                    .map_err(|e| Unresolved::Unreadable(format!("cannot read it: {e}")))?;
                if !resolved.starts_with(&inside) {
                    return refused("it resolves outside the folder");
                }
                resolved
            }
        };
        match std::fs::metadata(&file) {
            Ok(m) if m.is_file() => Ok(file),
            Ok(_) => refused(&match crate::budget::not_regular(&file) {
                Some(kind) => format!("not a regular file ({kind})"),
                None => "not a regular file".into(),
            }),
            Err(e) => Err(Unresolved::Unreadable(format!(
                "cannot read {}: {e}",
                file.display()
            ))),
        }
    }
}

/// `path`'s bytes, a regular file of at most `max` bytes (`budget::read_bounded`), with
/// errors about the mesh.
#[cfg(feature = "loaders")]
pub(crate) fn read_bounded(path: &Path, max: u64, limit: &str) -> Result<Vec<u8>> {
    crate::budget::read_bounded(path, max, limit, Error::mesh)
}

/// The corners of triangle `t` when it can be rendered: indices in range, finite corners and
/// a non-zero, finite area. The CPU ray caster and the GPU path skip the others alike.
pub fn renderable_triangle(positions: &[Vec3], t: [u32; 3]) -> Option<[Vec3; 3]> {
    let corner = |i: u32| positions.get(i as usize).copied().filter(|p| p.is_finite());
    let corners = [corner(t[0])?, corner(t[1])?, corner(t[2])?];
    let cross = (corners[1] - corners[0]).cross(corners[2] - corners[0]);
    (cross.is_finite() && cross.length_squared() > 0.0).then_some(corners)
}

/// Bounding box `(min, max)` of the renderable triangles ([`renderable_triangle`]);
/// inverted (`min = +inf`, `max = -inf`) when there are none. Both renderers frame their
/// camera on it.
pub fn renderable_bounds(positions: &[Vec3], triangles: &[[u32; 3]]) -> (Vec3, Vec3) {
    renderable_triangles(positions, triangles).1
}

/// The indices of the renderable triangles ([`renderable_triangle`]) in `triangles`,
/// ascending, and their [`renderable_bounds`]. In parallel chunks: the same result whatever
/// the threads.
pub fn renderable_triangles(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
) -> (Vec<u32>, (Vec3, Vec3)) {
    use rayon::prelude::*;
    const CHUNK: usize = 1 << 16;
    let empty = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    let chunks: Vec<(Vec<u32>, (Vec3, Vec3))> = triangles
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(index, chunk)| {
            let (mut ids, (mut lo, mut hi)) = (Vec::with_capacity(chunk.len()), empty);
            for (k, &t) in chunk.iter().enumerate() {
                if let Some([a, b, c]) = renderable_triangle(positions, t) {
                    ids.push((index * CHUNK + k) as u32);
                    lo = lo.min(a.min(b).min(c));
                    hi = hi.max(a.max(b).max(c));
                }
            }
            (ids, (lo, hi))
        })
        .collect();
    let mut ids = Vec::with_capacity(chunks.iter().map(|(ids, _)| ids.len()).sum());
    let mut bounds = empty;
    for (chunk, (lo, hi)) in chunks {
        ids.extend(chunk);
        bounds = (bounds.0.min(lo), bounds.1.max(hi));
    }
    (ids, bounds)
}

/// How far a normal's length may be from 1 and still count as unit length.
const UNIT_TOLERANCE: f32 = 1e-3;

impl Mesh {
    /// Loads a mesh file, choosing the loader by extension (`.obj`, `.gltf`, `.glb`, any
    /// case), and [validates](Mesh::validate) the result, with the default [`LoadOptions`]
    /// (files of at most 1 GiB; a glTF's external buffers only from inside its folder).
    #[cfg(feature = "loaders")]
    pub fn load(path: &Path) -> Result<Mesh> {
        Self::load_with(path, &LoadOptions::default())
    }

    /// [`Mesh::load`] with explicit [`LoadOptions`].
    #[cfg(feature = "loaders")]
    pub fn load_with(path: &Path, options: &LoadOptions) -> Result<Mesh> {
        // Before anything opens it: a FIFO would block the open.
        if let Some(kind) = crate::budget::not_regular(path) {
            return Err(Error::mesh(path, format!("not a regular file ({kind})")));
        }
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let mesh = match ext.as_deref() {
            Some("obj") => obj::load_obj_bytes(
                &read_bounded(path, options.max_file_bytes, FILE_LIMIT)?,
                path,
            )?,
            Some("gltf" | "glb") => gltf::load_gltf_with(path, options)?,
            Some(other) => {
                return Err(Error::mesh(
                    path,
                    format!("unsupported mesh format '.{other}' (expected .obj, .gltf or .glb)"),
                ));
            }
            None => {
                return Err(Error::mesh(
                    path,
                    "mesh file has no extension (expected .obj, .gltf or .glb)",
                ));
            }
        };
        // The loaders validate what they return.
        Ok(mesh)
    }

    /// [`Mesh::load_with`] and, for a glTF file, the structure it came from
    /// ([`scene::SourceScene`]: nodes, names, materials, images), which `bake` writes back.
    #[cfg(feature = "loaders")]
    pub fn load_with_scene(
        path: &Path,
        options: &LoadOptions,
    ) -> Result<(Mesh, Option<scene::SourceScene>)> {
        let is_gltf = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"));
        if is_gltf {
            let (mesh, scene) = gltf::load_gltf_scene(path, options)?;
            Ok((mesh, Some(scene)))
        } else {
            Ok((Self::load_with(path, options)?, None))
        }
    }

    /// Checks the invariants every consumer relies on: at least one triangle, finite
    /// positions, one unit normal per position, one finite UV per position when UVs are
    /// present, every index in range. `path` only names the mesh in the error.
    pub fn validate(&self, path: &Path) -> Result<()> {
        if self.positions.is_empty() {
            return Err(Error::mesh(path, "mesh has no vertices"));
        }
        if self.triangles.is_empty() {
            return Err(Error::mesh(path, "mesh has no triangles"));
        }
        if self.positions.len() > u32::MAX as usize {
            return Err(Error::mesh(
                path,
                format!(
                    "mesh has {} vertices, more than 2^32 − 1",
                    self.positions.len()
                ),
            ));
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(Error::mesh(
                path,
                format!(
                    "vertex {i} has a non-finite position {:?}",
                    self.positions[i]
                ),
            ));
        }
        if self.normals.len() != self.positions.len() {
            return Err(Error::mesh(
                path,
                format!(
                    "mesh has {} normals for {} vertices",
                    self.normals.len(),
                    self.positions.len()
                ),
            ));
        }
        if let Some(i) = self
            .normals
            .iter()
            .position(|n| !n.is_finite() || (n.length() - 1.0).abs() > UNIT_TOLERANCE)
        {
            return Err(Error::mesh(
                path,
                format!("normal {i} is not unit length: {:?}", self.normals[i]),
            ));
        }
        if let Some(uvs) = &self.uvs {
            if uvs.len() != self.positions.len() {
                return Err(Error::mesh(
                    path,
                    format!(
                        "mesh has {} texture coordinates for {} vertices",
                        uvs.len(),
                        self.positions.len()
                    ),
                ));
            }
            if let Some(i) = uvs.iter().position(|uv| !uv.is_finite()) {
                return Err(Error::mesh(
                    path,
                    format!(
                        "vertex {i} has a non-finite texture coordinate {:?}",
                        uvs[i]
                    ),
                ));
            }
        }
        for attribute in &self.attributes {
            if !(1..=4).contains(&attribute.components)
                || attribute.values.len() != attribute.components * self.positions.len()
            {
                return Err(Error::mesh(
                    path,
                    format!(
                        "attribute {} has {} values of {} components for {} vertices",
                        attribute.name,
                        attribute.values.len(),
                        attribute.components,
                        self.positions.len()
                    ),
                ));
            }
        }
        if let Some(parts) = &self.triangle_parts
            && parts.len() != self.triangles.len()
        {
            return Err(Error::mesh(
                path,
                format!(
                    "mesh has {} triangle parts for {} triangles",
                    parts.len(),
                    self.triangles.len()
                ),
            ));
        }
        let n = self.positions.len();
        if let Some((t, tri)) = self
            .triangles
            .iter()
            .enumerate()
            .find(|(_, tri)| tri.iter().any(|&i| i as usize >= n))
        {
            return Err(Error::mesh(
                path,
                format!("triangle {t} has vertex indices {tri:?}, but the mesh has {n} vertices"),
            ));
        }
        Ok(())
    }

    /// The positions in world coordinates (`origin` added, rounded to f32).
    pub fn world_positions(&self) -> Vec<Vec3> {
        self.positions
            .iter()
            .map(|p| (self.origin + p.as_dvec3()).as_vec3())
            .collect()
    }

    /// Axis-aligned bounds `(min, max)` of the positions (relative to `origin`); `(0, 0)`
    /// for an empty mesh.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        if self.positions.is_empty() {
            return (Vec3::ZERO, Vec3::ZERO);
        }
        self.positions
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
                (lo.min(p), hi.max(p))
            })
    }

    /// Sum of the triangle areas.
    pub fn surface_area(&self) -> f64 {
        self.sum_over_triangles(|[a, b, c]| f64::from((b - a).cross(c - a).length()) * 0.5)
    }

    /// The sum of `f` over the corners of the triangles whose indices are in range: in
    /// parallel chunks, added in order, so the same value whatever the threads.
    pub(crate) fn sum_over_triangles(&self, f: impl Fn([Vec3; 3]) -> f64 + Sync) -> f64 {
        use rayon::prelude::*;
        let corners = |t: &[u32; 3]| -> Option<[Vec3; 3]> {
            Some([
                *self.positions.get(t[0] as usize)?,
                *self.positions.get(t[1] as usize)?,
                *self.positions.get(t[2] as usize)?,
            ])
        };
        let partial: Vec<f64> = self
            .triangles
            .par_chunks(1 << 14)
            .map(|chunk| chunk.iter().filter_map(corners).map(&f).sum::<f64>())
            .collect();
        partial.iter().sum()
    }

    /// Mean length of the triangle edges (each triangle's three edges, so an edge shared by
    /// two triangles counts twice); 0 for a mesh without triangles.
    pub fn mean_edge_length(&self) -> f32 {
        let (sum, count) = self
            .triangle_corners()
            .fold((0.0f64, 0usize), |(s, n), [a, b, c]| {
                let l = a.distance(b) + b.distance(c) + c.distance(a);
                (s + f64::from(l), n + 3)
            });
        if count == 0 {
            0.0
        } else {
            (sum / count as f64) as f32
        }
    }

    /// Length of the longest triangle edge; 0 for a mesh without triangles.
    pub fn max_edge_length(&self) -> f32 {
        self.triangle_corners()
            .map(|[a, b, c]| a.distance(b).max(b.distance(c)).max(c.distance(a)))
            .fold(0.0, f32::max)
    }

    /// Per-vertex unit tangents along increasing `u` (∂P/∂u), from the UV derivatives of the
    /// incident triangles (each weighted by its area), made orthogonal to the vertex normal.
    ///
    /// `None` when the mesh has no UVs. Where the UVs are degenerate (zero UV area, no
    /// incident triangle) the tangent is an arbitrary unit vector orthogonal to the normal,
    /// so every tangent is unit length and orthogonal to its normal.
    pub fn uv_tangents(&self) -> Option<Vec<Vec3>> {
        let uvs = self.uvs.as_ref()?;
        let n = self.positions.len();
        let mut accum = vec![Vec3::ZERO; n];
        for tri in &self.triangles {
            let idx = tri.map(|i| i as usize);
            if idx.iter().any(|&i| i >= n || i >= uvs.len()) {
                continue;
            }
            let [i0, i1, i2] = idx;
            let (p0, p1, p2) = (self.positions[i0], self.positions[i1], self.positions[i2]);
            let (t0, t1, t2) = (uvs[i0], uvs[i1], uvs[i2]);
            let (e1, e2) = (p1 - p0, p2 - p0);
            let (d1, d2) = (t1 - t0, t2 - t0);
            let det = d1.x * d2.y - d2.x * d1.y;
            if det == 0.0 || !det.is_finite() {
                continue;
            }
            let Some(dir) = ((e1 * d2.y - e2 * d1.y) / det).try_normalize() else {
                continue;
            };
            let area = 0.5 * e1.cross(e2).length();
            for &i in &idx {
                accum[i] += dir * area;
            }
        }
        let tangents = accum
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                let nrm = self
                    .normals
                    .get(i)
                    .and_then(|v| v.try_normalize())
                    .unwrap_or(FALLBACK_NORMAL);
                (t - nrm * nrm.dot(t))
                    .try_normalize()
                    .unwrap_or_else(|| nrm.any_orthonormal_vector())
            })
            .collect();
        Some(tangents)
    }

    /// The corner positions of every triangle whose indices are in range.
    fn triangle_corners(&self) -> impl Iterator<Item = [Vec3; 3]> + '_ {
        self.triangles.iter().filter_map(|t| {
            Some([
                *self.positions.get(t[0] as usize)?,
                *self.positions.get(t[1] as usize)?,
                *self.positions.get(t[2] as usize)?,
            ])
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> Mesh {
        let positions = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        Mesh {
            origin: glam::DVec3::ZERO,
            normals: vec![Vec3::Z; 4],
            uvs: Some(vec![
                Vec2::new(0.0, 1.0),
                Vec2::new(1.0, 1.0),
                Vec2::new(1.0, 0.0),
                Vec2::new(0.0, 0.0),
            ]),
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            positions,
            ..Mesh::default()
        }
    }

    #[test]
    fn the_local_frame_centres_and_scales_and_maps_back() {
        let mut far = quad();
        far.origin = DVec3::new(1e7, -3.0, 0.5);
        for p in &mut far.positions {
            *p *= 1e6;
        }
        let world: Vec<DVec3> = far
            .positions
            .iter()
            .map(|p| far.origin + p.as_dvec3())
            .collect();
        let frame = LocalFrame::of(&far).unwrap();
        frame.apply(&mut far);
        assert_eq!(far.origin, DVec3::ZERO);
        let (lo, hi) = far.bounds();
        assert!(((hi - lo).length() - 1.0).abs() < 1e-6, "diagonal 1");
        assert!((lo + hi).length() < 1e-6, "centred");
        for (local, world) in far.positions.iter().zip(&world) {
            assert!((frame.to_world(*local) - *world).length() < 1e-6 * frame.scale);
        }
        assert!(LocalFrame::of(&Mesh::default()).is_none());
    }

    #[test]
    fn bounds_edges_area() {
        let m = quad();
        assert_eq!(m.bounds(), (Vec3::ZERO, Vec3::new(2.0, 1.0, 0.0)));
        assert!((m.max_edge_length() - 5f32.sqrt()).abs() < 1e-6);
        assert!((m.surface_area() - 2.0).abs() < 1e-9);
        let mean = (2.0 + 1.0 + 5f32.sqrt()) * 2.0 / 6.0;
        assert!((m.mean_edge_length() - mean).abs() < 1e-6);
        assert!(m.validate(Path::new("quad")).is_ok());
        assert_eq!(Mesh::default().bounds(), (Vec3::ZERO, Vec3::ZERO));
        assert_eq!(Mesh::default().max_edge_length(), 0.0);
        assert_eq!(Mesh::default().mean_edge_length(), 0.0);
    }

    #[test]
    fn tangents_follow_u() {
        let m = quad();
        let t = m.uv_tangents().unwrap();
        for v in t {
            assert!((v - Vec3::X).length() < 1e-5, "{v:?}");
        }
        let mut flat = quad();
        flat.uvs = Some(vec![Vec2::ZERO; 4]);
        for (v, n) in flat.uv_tangents().unwrap().iter().zip(&flat.normals) {
            assert!((v.length() - 1.0).abs() < 1e-5 && v.dot(*n).abs() < 1e-5);
        }
        flat.uvs = None;
        assert!(flat.uv_tangents().is_none());
    }

    #[test]
    fn validate_catches_errors() {
        let p = Path::new("bad.obj");
        let mut m = quad();
        m.triangles.push([0, 1, 4]);
        assert!(m.validate(p).unwrap_err().to_string().contains("bad.obj"));
        let mut m = quad();
        m.positions[1].x = f32::NAN;
        assert!(m.validate(p).is_err());
        let mut m = quad();
        m.normals[0] = Vec3::ZERO;
        assert!(m.validate(p).is_err());
        let mut m = quad();
        m.uvs.as_mut().unwrap().pop();
        assert!(m.validate(p).is_err());
        let mut m = quad();
        m.attributes.push(VertexAttribute {
            name: "_X".into(),
            components: 2,
            values: vec![0.0; 7],
        });
        assert!(m.validate(p).unwrap_err().to_string().contains("_X"));
        let mut m = quad();
        m.triangle_parts = Some(vec![0]);
        assert!(m.validate(p).is_err());
        assert!(Mesh::default().validate(p).is_err());
    }
}
