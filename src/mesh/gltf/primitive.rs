//! Primitives: each primitive of a mesh decoded in mesh space (its mode, POSITION, NORMAL,
//! TEXCOORD_0, indices, strips and fans made triangles, the extra attributes), and the
//! refusal of Draco-compressed ones.

use ::gltf::json;
use ::gltf::json::accessor::{ComponentType, Type};
use ::gltf::json::mesh::{Mode, Semantic};
use ::gltf::json::validation::Checked;
use glam::{Vec2, Vec3};

use super::Loader;
use super::accessor::multiplicity;
use crate::mesh::{MAX_VERTEX_ATTRIBUTES, VertexAttribute};
use crate::{Error, Result};

/// One primitive, decoded, in mesh space.
pub(super) struct Primitive {
    /// Its index in the file's mesh.
    pub(super) index: usize,
    pub(super) material: Option<usize>,
    pub(super) positions: Vec<Vec3>,
    pub(super) normals: Option<Vec<Vec3>>,
    pub(super) uvs: Option<Vec<Vec2>>,
    pub(super) attributes: Vec<VertexAttribute>,
    pub(super) triangles: Vec<[u32; 3]>,
}

impl Loader<'_> {
    pub(super) fn decode_mesh(&mut self, m: usize) -> Result<Vec<Primitive>> {
        let root = self.root;
        let mesh = root.meshes.get(m).ok_or_else(|| {
            self.err(format!(
                "a node refers to mesh {m}, which does not exist ({} meshes)",
                root.meshes.len()
            ))
        })?;
        let mut prims = Vec::with_capacity(mesh.primitives.len());
        for (p, prim) in mesh.primitives.iter().enumerate() {
            if let Some(decoded) = self.decode_primitive(m, p, prim)? {
                prims.push(decoded);
            }
        }
        Ok(prims)
    }

    fn is_draco(&self, m: usize, p: usize) -> bool {
        self.value
            .get("meshes")
            .and_then(|v| v.get(m))
            .and_then(|v| v.get("primitives"))
            .and_then(|v| v.get(p))
            .and_then(|v| v.get("extensions"))
            .and_then(|v| v.get("KHR_draco_mesh_compression"))
            .is_some()
    }

    fn decode_primitive(
        &mut self,
        m: usize,
        p: usize,
        prim: &json::mesh::Primitive,
    ) -> Result<Option<Primitive>> {
        let what = format!("mesh {m} primitive {p}");
        let mode = match prim.mode {
            Checked::Valid(mode) => mode,
            Checked::Invalid => {
                log::warn!(
                    "{}: {what} has an invalid mode; skipped",
                    self.path.display()
                );
                return Ok(None);
            }
        };
        if !matches!(
            mode,
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
        ) {
            log::warn!(
                "{}: {what} is made of {mode:?}, not triangles; skipped",
                self.path.display()
            );
            return Ok(None);
        }
        let attribute = |sem: Semantic| {
            prim.attributes
                .iter()
                .find(|(k, _)| **k == Checked::Valid(sem.clone()))
                .map(|(_, v)| v.value())
        };
        let draco = self.is_draco(m, p);
        let Some(pos_acc) = attribute(Semantic::Positions) else {
            if draco {
                return Err(self.draco_error(&what));
            }
            log::warn!("{}: {what} has no POSITION; skipped", self.path.display());
            return Ok(None);
        };
        let has_data = self
            .root
            .accessors
            .get(pos_acc)
            .is_some_and(|a| a.buffer_view.is_some() || a.sparse.is_some());
        let draco_used = self
            .root
            .extensions_used
            .iter()
            .any(|e| e == "KHR_draco_mesh_compression");
        if draco || (draco_used && !has_data) {
            if has_data {
                log::warn!(
                    "{}: {what} is Draco-compressed; using its uncompressed fallback data",
                    self.path.display()
                );
            } else {
                return Err(self.draco_error(&what));
            }
        }

        let positions = self.read_floats(pos_acc, &what, "POSITION", Type::Vec3, false)?;
        let positions = positions.vec3s();
        let nv = positions.len();
        if nv > u32::MAX as usize {
            return Err(self.err(format!("{what} has more than 2^32 − 1 vertices")));
        }

        let normals = match attribute(Semantic::Normals) {
            Some(a) => {
                let n = self
                    .read_floats(a, &what, "NORMAL", Type::Vec3, false)?
                    .vec3s();
                if n.len() == nv {
                    Some(n)
                } else {
                    log::warn!(
                        "{}: {what} has {} normals for {nv} vertices; computing smooth normals",
                        self.path.display(),
                        n.len()
                    );
                    None
                }
            }
            None => None,
        };
        let uvs = match attribute(Semantic::TexCoords(0)) {
            Some(a) => {
                let t = self
                    .read_floats(a, &what, "TEXCOORD_0", Type::Vec2, true)?
                    .vec2s();
                if t.len() == nv {
                    // glTF puts the UV origin at the top left; the crate uses bottom left.
                    Some(
                        t.into_iter()
                            .map(|uv| Vec2::new(uv.x, 1.0 - uv.y))
                            .collect(),
                    )
                } else {
                    log::warn!(
                        "{}: {what} has {} texture coordinates for {nv} vertices; ignoring them",
                        self.path.display(),
                        t.len()
                    );
                    None
                }
            }
            None => None,
        };

        let indices: Vec<u32> = match prim.indices {
            Some(acc) => {
                let packed = self.read_packed(acc.value(), &format!("{what} indices"))?;
                if packed.dims != Type::Scalar
                    || !matches!(
                        packed.component,
                        ComponentType::U8 | ComponentType::U16 | ComponentType::U32
                    )
                {
                    return Err(self.err(format!(
                        "{what}: indices must be unsigned integer scalars, not {:?} {:?}",
                        packed.dims, packed.component
                    )));
                }
                let idx = packed.indices();
                if let Some(&bad) = idx.iter().find(|&&i| i as usize >= nv) {
                    return Err(self.err(format!(
                        "{what}: index {bad} is out of range ({nv} vertices)"
                    )));
                }
                idx
            }
            None => (0..nv as u32).collect(),
        };

        let triangles: Vec<[u32; 3]> = match mode {
            Mode::TriangleStrip => (0..indices.len().saturating_sub(2))
                .map(|i| {
                    let (a, b, c) = (indices[i], indices[i + 1], indices[i + 2]);
                    if i % 2 == 0 { [a, b, c] } else { [b, a, c] }
                })
                .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
                .collect(),
            Mode::TriangleFan => (1..indices.len().saturating_sub(1))
                .map(|i| [indices[0], indices[i], indices[i + 1]])
                .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
                .collect(),
            _ => {
                if !indices.len().is_multiple_of(3) {
                    log::warn!(
                        "{}: {what} has {} indices, not a multiple of 3; ignoring the rest",
                        self.path.display(),
                        indices.len()
                    );
                }
                indices
                    .chunks_exact(3)
                    .map(|c| [c[0], c[1], c[2]])
                    .collect()
            }
        };
        if triangles.is_empty() {
            return Ok(None);
        }
        let attributes = self.read_extra_attributes(prim, &what, nv);
        Ok(Some(Primitive {
            index: p,
            material: prim.material.map(|m| m.value()),
            positions,
            normals,
            uvs,
            attributes,
            triangles,
        }))
    }

    /// The primitive's attributes other than POSITION, NORMAL, TANGENT, TEXCOORD_0,
    /// JOINTS_n and WEIGHTS_n, as stored (normalized integers converted as the spec says,
    /// texture coordinates left `v`-down): at most [`MAX_VERTEX_ATTRIBUTES`], of 1 to 4
    /// float or normalized components and one value per vertex. Others are skipped with a
    /// warning, as are unreadable ones: they are not needed to render the mesh.
    fn read_extra_attributes(
        &mut self,
        prim: &json::mesh::Primitive,
        what: &str,
        vertices: usize,
    ) -> Vec<VertexAttribute> {
        let mut out = Vec::new();
        for (semantic, accessor) in &prim.attributes {
            let name = match semantic {
                Checked::Valid(Semantic::Colors(n)) => format!("COLOR_{n}"),
                Checked::Valid(Semantic::TexCoords(n)) if *n > 0 => format!("TEXCOORD_{n}"),
                Checked::Valid(Semantic::Extras(name)) => format!("_{name}"),
                _ => continue,
            };
            let skip = |why: &str| {
                log::warn!("{}: {what} {name} {why}; not kept", self.path.display());
            };
            if out.len() == MAX_VERTEX_ATTRIBUTES {
                skip(&format!(
                    "is past the first {MAX_VERTEX_ATTRIBUTES} extra attributes"
                ));
                continue;
            }
            let packed = match self.read_packed(accessor.value(), &format!("{what} {name}")) {
                Ok(packed) => packed,
                Err(e) => {
                    skip(&format!("cannot be read ({e})"));
                    continue;
                }
            };
            let components = multiplicity(packed.dims);
            if components > 4 || !(packed.component == ComponentType::F32 || packed.normalized) {
                skip("is not 1 to 4 float or normalized components");
                continue;
            }
            if packed.count != vertices {
                skip(&format!(
                    "has {} values for {vertices} vertices",
                    packed.count
                ));
                continue;
            }
            let values = (0..vertices * components)
                .map(|k| packed.component_at(k))
                .collect();
            out.push(VertexAttribute {
                name,
                components,
                values,
            });
        }
        out
    }

    fn draco_error(&self, what: &str) -> Error {
        self.err(format!(
            "{what} is Draco-compressed (KHR_draco_mesh_compression), which gabornorm does \
             not support; re-export the file without Draco compression"
        ))
    }
}
