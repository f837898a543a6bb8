//! The tangent frame's direction on a mesh: what orients tangent-frame spectra on the
//! surface (a global direction projected on each tangent plane, or per-vertex tangents).

use glam::Vec3;

use super::Mesh;

/// How tangent-frame spectra are oriented on a surface.
#[derive(Clone, Debug, PartialEq)]
pub enum TangentField {
    /// A global direction projected onto each tangent plane.
    Direction(Vec3),
    /// Per-vertex tangents from the mesh's UVs (`Mesh::uv_tangents`), interpolated.
    Vertex(Vec<Vec3>),
}

impl TangentField {
    /// UV tangents when the mesh has UVs, else the global direction `fallback`.
    pub fn for_mesh(mesh: &Mesh, fallback: Vec3) -> TangentField {
        mesh.uv_tangents()
            .map(TangentField::Vertex)
            .unwrap_or(TangentField::Direction(fallback))
    }

    /// The field's direction at vertex `i` (not yet projected onto the tangent plane).
    pub fn at_vertex(&self, i: usize) -> Vec3 {
        match self {
            TangentField::Direction(d) => *d,
            TangentField::Vertex(tangents) => tangents[i],
        }
    }
}
