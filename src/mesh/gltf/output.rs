//! The world-space mesh being built: each instance of a decoded mesh placed by its node
//! transform (positions in f64, normals, winding, tangent directions) and appended, the extra
//! attributes merged by name, and the whole finished into a [`Mesh`].

use std::path::Path;
use std::rc::Rc;

use glam::{DMat3, DMat4, DVec3, Vec2, Vec3};

use super::{Loader, MAX_TRIANGLES, MAX_VERTICES};
use crate::mesh::normals::{repair_normals, smooth_normals};
use crate::mesh::scene::SourcePart;
use crate::mesh::{DIRECTION_ATTRIBUTE, MAX_VERTEX_ATTRIBUTES, Mesh, VertexAttribute};
use crate::{Error, Result};

/// Most extra attribute values (all attributes, all vertices) a scene keeps: what bounds a
/// small file whose instanced meshes carry many attributes. Beyond it the loader drops the
/// extra attributes, with a warning.
const MAX_ATTRIBUTE_VALUES: usize = 256 << 20;

/// An extra attribute being merged over the primitives.
struct MergedAttribute {
    attribute: VertexAttribute,
    /// Whether every primitive so far had it with this many components (or, for a colour,
    /// lacked it: a missing `COLOR_n` is white).
    complete: bool,
}

impl MergedAttribute {
    /// What a primitive without the attribute contributes: white for a colour (the spec's
    /// default), else nothing meaningful (zeros, and the attribute is incomplete).
    fn pad(&mut self, vertices: usize) {
        let colour = self.attribute.name.starts_with("COLOR_");
        let fill = if colour { 1.0 } else { 0.0 };
        self.complete &= colour;
        let len = self.attribute.values.len() + vertices * self.attribute.components;
        self.attribute.values.resize(len, fill);
    }
}

/// The merged world-space mesh being built (positions in f64 until [`Output::finish`]
/// centres them).
#[derive(Default)]
pub(super) struct Output {
    positions: Vec<DVec3>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    triangles: Vec<[u32; 3]>,
    with_uvs: usize,
    without_uvs: usize,
    repaired_normals: usize,
    attributes: Vec<MergedAttribute>,
    /// Set once the extra attributes grew past [`MAX_ATTRIBUTE_VALUES`] and were dropped.
    attributes_dropped: bool,
    triangle_parts: Vec<u32>,
    pub(super) parts: Vec<SourcePart>,
}

impl Output {
    /// Appends the extra attributes of a primitive of `vertices` vertices (before its
    /// positions are appended), merging them by name with the earlier primitives'.
    fn merge_attributes(&mut self, given: &[VertexAttribute], vertices: usize, path: &Path) {
        if self.attributes_dropped {
            return;
        }
        let before = self.positions.len();
        for a in given {
            if self.attributes.iter().any(|m| m.attribute.name == a.name) {
                continue;
            }
            if self.attributes.len() == MAX_VERTEX_ATTRIBUTES {
                log::warn!(
                    "{}: more than {MAX_VERTEX_ATTRIBUTES} extra vertex attributes; {} not kept",
                    path.display(),
                    a.name
                );
                continue;
            }
            let mut merged = MergedAttribute {
                attribute: VertexAttribute {
                    name: a.name.clone(),
                    components: a.components,
                    values: Vec::new(),
                },
                complete: true,
            };
            if before > 0 {
                merged.pad(before);
            }
            self.attributes.push(merged);
        }
        for merged in &mut self.attributes {
            match given.iter().find(|a| a.name == merged.attribute.name) {
                Some(a) if a.components == merged.attribute.components => {
                    merged.attribute.values.extend_from_slice(&a.values);
                }
                Some(_) => {
                    merged.pad(vertices);
                    merged.complete = false;
                }
                None if vertices > 0 => merged.pad(vertices),
                None => {}
            }
        }
        let total: usize = self
            .attributes
            .iter()
            .map(|m| m.attribute.values.len())
            .sum();
        if total > MAX_ATTRIBUTE_VALUES {
            log::warn!(
                "{}: the extra vertex attributes exceed {MAX_ATTRIBUTE_VALUES} values over \
                 the scene's instances; none are kept",
                path.display()
            );
            self.attributes.clear();
            self.attributes_dropped = true;
        }
    }

    pub(super) fn finish(self, path: &Path) -> Result<Mesh> {
        if self.triangles.is_empty() {
            return Err(Error::mesh(
                path,
                "glTF scene has no triangle geometry (no mesh node with a triangle primitive)",
            ));
        }
        if self.repaired_normals > 0 {
            log::warn!(
                "{}: {} zero or invalid normals replaced by smooth normals",
                path.display(),
                self.repaired_normals
            );
        }
        let uvs = if self.without_uvs == 0 {
            Some(self.uvs)
        } else {
            if self.with_uvs > 0 {
                log::warn!(
                    "{}: {} primitive(s) have TEXCOORD_0 and {} do not; dropping all UVs",
                    path.display(),
                    self.with_uvs,
                    self.without_uvs
                );
            }
            None
        };
        let (origin, positions) = crate::mesh::centred(&self.positions);
        if let Some(p) = positions.iter().find(|p| !p.is_finite()) {
            return Err(Error::mesh(
                path,
                format!(
                    "the node transforms place a vertex at {p} from the scene's centre, \
                     outside the range of 32-bit floats"
                ),
            ));
        }
        let mut attributes = Vec::new();
        for merged in self.attributes {
            if merged.complete {
                attributes.push(merged.attribute);
            } else {
                log::warn!(
                    "{}: {} is missing from some primitives or differs in type; not kept",
                    path.display(),
                    merged.attribute.name
                );
            }
        }
        Ok(Mesh {
            origin,
            positions,
            normals: self.normals,
            uvs,
            triangles: self.triangles,
            attributes,
            triangle_parts: Some(self.triangle_parts),
        })
    }
}

impl Loader<'_> {
    /// Appends mesh `m` transformed by `world` (composed and applied in f64, so that
    /// extreme node scales fail as an out-of-range error instead of overflowing silently),
    /// as parts of node visit `node`.
    pub(super) fn add_instance(
        &mut self,
        m: usize,
        world: DMat4,
        node: Option<usize>,
    ) -> Result<()> {
        let prims = match self.decoded.get(&m) {
            Some(p) => Rc::clone(p),
            None => {
                let p = Rc::new(self.decode_mesh(m)?);
                self.decoded.insert(m, Rc::clone(&p));
                p
            }
        };
        let linear = DMat3::from_mat4(world);
        let det = linear.determinant();
        let flip = det < 0.0;
        // Cofactor matrix = det · M^-T: the inverse transpose up to scale, defined even when
        // M is singular. Its sign is fixed so that normals keep their side.
        let (a, b, c) = (linear.x_axis, linear.y_axis, linear.z_axis);
        let cofactor = DMat3::from_cols(b.cross(c), c.cross(a), a.cross(b));
        let normal_matrix = if flip { -cofactor } else { cofactor };

        for prim in prims.iter() {
            let out = &mut self.out;
            let base = out.positions.len();
            if base + prim.positions.len() > MAX_VERTICES
                || out.triangles.len() + prim.triangles.len() > MAX_TRIANGLES
            {
                return Err(Error::mesh(
                    self.path,
                    format!(
                        "scene expands to more than {MAX_VERTICES} vertices or \
                         {MAX_TRIANGLES} triangles"
                    ),
                ));
            }
            let world_positions: Vec<DVec3> = prim
                .positions
                .iter()
                .map(|&p| world.transform_point3(p.as_dvec3()))
                .collect();
            // Normals are derived from positions relative to this instance's centre, which
            // keeps their precision wherever the node places it.
            let (_, positions) = crate::mesh::centred(&world_positions);
            if let Some(p) = positions.iter().find(|p| !p.is_finite()) {
                return Err(Error::mesh(
                    self.path,
                    format!(
                        "the node transforms of mesh {m} place a vertex {p} from its centre, \
                         outside the range of 32-bit floats"
                    ),
                ));
            }
            let triangles: Vec<[u32; 3]> = prim
                .triangles
                .iter()
                .map(|&[i, j, k]| if flip { [i, k, j] } else { [i, j, k] })
                .collect();
            let normals = match &prim.normals {
                Some(ns) => {
                    // Normalized in f64: the cofactor of a large scale overflows f32.
                    let mut ns: Vec<Vec3> = ns
                        .iter()
                        .map(|&n| (normal_matrix * n.as_dvec3()).normalize_or_zero().as_vec3())
                        .collect();
                    out.repaired_normals += repair_normals(&mut ns, &positions, &triangles);
                    ns
                }
                None => smooth_normals(&positions, &triangles),
            };
            match &prim.uvs {
                Some(uvs) => {
                    out.with_uvs += 1;
                    out.uvs.extend_from_slice(uvs);
                }
                None => {
                    out.without_uvs += 1;
                    out.uvs.resize(base + positions.len(), Vec2::ZERO);
                }
            }
            let attributes = directions_to_world(&prim.attributes, linear);
            out.merge_attributes(&attributes, positions.len(), self.path);
            let part = out.parts.len() as u32;
            out.parts.push(SourcePart {
                node,
                mesh: m,
                primitive: prim.index,
                material: prim.material,
                placed: world,
            });
            out.triangle_parts
                .extend(std::iter::repeat_n(part, triangles.len()));
            let offset = base as u32;
            out.triangles
                .extend(triangles.iter().map(|t| t.map(|i| i + offset)));
            out.positions.extend(world_positions);
            out.normals.extend(normals);
        }
        Ok(())
    }
}

/// `attributes` with the tangent-field direction a bake writes (`_DIRECTION`, in the
/// node's space) moved to world space by the node's linear part `linear` and normalized, as
/// every other vector of the mesh is; the other attributes are data, copied as they are.
fn directions_to_world(attributes: &[VertexAttribute], linear: DMat3) -> Vec<VertexAttribute> {
    attributes
        .iter()
        .map(|a| {
            if a.name != DIRECTION_ATTRIBUTE || a.components != 3 {
                return a.clone();
            }
            let values = a
                .values
                .chunks_exact(3)
                .flat_map(|d| {
                    let d = DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64);
                    (linear * d).normalize_or_zero().as_vec3().to_array()
                })
                .collect();
            VertexAttribute {
                values,
                ..a.clone()
            }
        })
        .collect()
}
