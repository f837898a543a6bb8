//! [`GpuMesh`]: a triangle mesh's vertex and index buffers in the layout the noise shaders
//! read (position, unit normal, tangent-field direction; [`GpuMesh::vertex_layout`]), made
//! from slices ([`MeshData`]) or a [`Mesh`], and the shading points the contrast passes
//! estimate at.

use glam::Vec3;
use wgpu::util::DeviceExt;

use super::context::{ErrorScopes, GpuContext};
use crate::error::{Error, Result};
use crate::layers::NoiseLayer;
use crate::mesh::TangentField;
use crate::mesh::{Mesh, renderable_bounds};
use crate::noise::SurfacePoint;
use crate::shading::ShadedMesh;

/// One vertex as the shaders read it (60 bytes): `@location(0)` position, `(1)` unit normal,
/// `(2)` the tangent field's direction, not yet projected onto the tangent plane, `(5)` the
/// contrast map's value (1 without a map), `(6)` the frequency scale (1 without a field),
/// `(7)` the vertex contrasts of layers 1..3 of a layered noise, `(8)` the dominance map
/// (-1 without one).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub direction: [f32; 3],
    pub contrast_map: f32,
    pub frequency_scale: f32,
    pub layer_contrast: [f32; 3],
    pub dominance: f32,
}

/// A mesh as slices: positions, unit normals (one per position), the tangent field, the
/// triangles, the contrast map and the frequency scales.
#[derive(Clone, Copy, Debug)]
pub struct MeshData<'a> {
    pub positions: &'a [Vec3],
    pub normals: &'a [Vec3],
    pub tangents: &'a TangentField,
    pub triangles: &'a [[u32; 3]],
    /// The contrast map per vertex ([`ShadedMesh::contrast_map`]); `None`: 1.
    pub contrast_map: Option<&'a [f32]>,
    /// The frequency scale per vertex ([`ShadedMesh::frequency_scale`]); `None`: 1.
    pub frequency_scale: Option<&'a [f32]>,
    /// The layers beyond the first ([`ShadedMesh::layers`], their vertex contrast
    /// computed) and the first's weight; empty: one noise.
    pub layers: &'a [NoiseLayer],
    pub weight: f32,
    /// The dominance map per vertex ([`ShadedMesh::dominance`]).
    pub dominance: Option<&'a [f32]>,
}

impl<'a> MeshData<'a> {
    /// The slices of `mesh` with the tangent field `tangents`, without a contrast map.
    pub fn of(mesh: &'a Mesh, tangents: &'a TangentField) -> MeshData<'a> {
        MeshData {
            positions: &mesh.positions,
            normals: &mesh.normals,
            tangents,
            triangles: &mesh.triangles,
            contrast_map: None,
            frequency_scale: None,
            layers: &[],
            weight: 1.0,
            dominance: None,
        }
    }

    /// The slices of a shaded mesh: its mesh, tangent field, contrast map and frequency
    /// scales.
    pub fn shaded(shaded: &'a ShadedMesh) -> MeshData<'a> {
        MeshData {
            contrast_map: shaded.contrast_map.as_deref(),
            frequency_scale: shaded.frequency_scale.as_deref(),
            layers: &shaded.layers,
            weight: shaded.weight,
            dominance: shaded.dominance.as_deref(),
            ..Self::of(&shaded.mesh, &shaded.tangents)
        }
    }

    /// The contrast map's value at vertex `i` (1 without a map).
    pub fn contrast_map_at(&self, i: usize) -> f32 {
        self.contrast_map.map_or(1.0, |m| m[i])
    }

    /// The frequency scale at vertex `i` (1 without a field).
    pub fn frequency_scale_at(&self, i: usize) -> f32 {
        self.frequency_scale.map_or(1.0, |s| s[i])
    }

    /// Vertex `i` as the shaders read it.
    pub fn gpu_vertex(&self, i: usize) -> GpuVertex {
        GpuVertex {
            position: self.positions[i].into(),
            normal: self.normals[i].into(),
            direction: self.direction(i).into(),
            contrast_map: self.contrast_map_at(i),
            frequency_scale: self.frequency_scale_at(i),
            layer_contrast: std::array::from_fn(|k| {
                self.layers
                    .get(k)
                    .and_then(|l| l.vertex_contrast.as_ref())
                    .map_or(0.0, |c| c[i])
            }),
            dominance: self.dominance.map_or(-1.0, |d| d[i]),
        }
    }

    /// Checks the lengths, the indices and the finiteness of every vertex.
    pub fn validate(&self) -> Result<()> {
        let n = self.positions.len();
        if n == 0 || self.triangles.is_empty() {
            return Err(Error::param("a GPU mesh needs vertices and triangles"));
        }
        if self.normals.len() != n {
            return Err(Error::param(format!(
                "{} normals for {n} vertices",
                self.normals.len()
            )));
        }
        if let TangentField::Vertex(t) = self.tangents
            && t.len() != n
        {
            return Err(Error::param(format!(
                "{} tangents for {n} vertices",
                t.len()
            )));
        }
        if let Some(map) = self.contrast_map
            && map.len() != n
        {
            return Err(Error::param(format!(
                "{} contrast map values for {n} vertices",
                map.len()
            )));
        }
        if let Some(scales) = self.frequency_scale
            && scales.len() != n
        {
            return Err(Error::param(format!(
                "{} frequency scales for {n} vertices",
                scales.len()
            )));
        }
        if self.layers.len() > crate::layers::MAX_LAYERS - 1 {
            return Err(Error::param(format!(
                "{} layers, more than the GPU's {}",
                self.layers.len() + 1,
                crate::layers::MAX_LAYERS
            )));
        }
        if let Some(k) = self
            .layers
            .iter()
            .position(|l| l.vertex_contrast.as_ref().is_none_or(|c| c.len() != n))
        {
            return Err(Error::param(format!(
                "layer {} has no vertex contrast for the {n} vertices (compute it first)",
                k + 1
            )));
        }
        if self.dominance.is_some_and(|d| d.len() != n) {
            return Err(Error::param(format!(
                "the dominance map does not have {n} values"
            )));
        }
        if let Some(i) = (0..n).find(|&i| {
            !(self.positions[i].is_finite()
                && self.normals[i].is_finite()
                && self.direction(i).is_finite()
                && self.frequency_scale_at(i).is_finite())
        }) {
            return Err(Error::param(format!("vertex {i} is not finite")));
        }
        if let Some(t) = self
            .triangles
            .iter()
            .find(|t| t.iter().any(|&v| v as usize >= n))
        {
            return Err(Error::param(format!(
                "triangle {t:?} indexes past the {n} vertices"
            )));
        }
        Ok(())
    }

    /// The tangent field's direction at vertex `i`.
    pub fn direction(&self, i: usize) -> Vec3 {
        match self.tangents {
            TangentField::Direction(d) => *d,
            TangentField::Vertex(t) => t[i],
        }
    }

    /// The shading point of every vertex, as [`crate::shading::ShadedMesh::vertex_point`]
    /// makes it (the direction projected onto the tangent plane).
    pub fn shading_points(&self) -> Vec<SurfacePoint> {
        (0..self.positions.len())
            .map(|i| {
                SurfacePoint::with_projected_tangent(
                    self.positions[i],
                    self.normals[i],
                    self.direction(i),
                )
                .with_frequency_scale(self.frequency_scale_at(i))
            })
            .collect()
    }
}

/// A mesh uploaded for drawing: vertex buffer ([`GpuVertex`], usage `VERTEX | STORAGE`),
/// `u32` index buffer and the bounds of its renderable triangles.
pub struct GpuMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    vertex_count: u32,
    index_count: u32,
    bounds: (Vec3, Vec3),
}

impl GpuMesh {
    /// Uploads `data` (validated first; sizes checked against the device's limits).
    pub fn new(context: &GpuContext, data: MeshData<'_>) -> Result<GpuMesh> {
        data.validate()?;
        let limits = context.device().limits();
        let vertex_bytes = (data.positions.len() * size_of::<GpuVertex>()) as u64;
        let index_bytes = (data.triangles.len() * 12) as u64;
        for (what, bytes) in [("vertex", vertex_bytes), ("index", index_bytes)] {
            if bytes > limits.max_buffer_size {
                return Err(Error::Gpu(format!(
                    "the mesh needs a {bytes}-byte {what} buffer, over the device's {}-byte limit",
                    limits.max_buffer_size
                )));
            }
        }
        let index_count = u32::try_from(data.triangles.len() * 3)
            .map_err(|_| Error::param("too many triangles for one draw"))?;
        let vertices: Vec<GpuVertex> = (0..data.positions.len())
            .map(|i| data.gpu_vertex(i))
            .collect();
        let device = context.device();
        let (vertices_buffer, indices) =
            ErrorScopes::new(device).run("uploading the mesh", || {
                (
                    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("gabornorm vertices"),
                        contents: bytemuck::cast_slice(&vertices),
                        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::STORAGE,
                    }),
                    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("gabornorm indices"),
                        contents: bytemuck::cast_slice(data.triangles),
                        usage: wgpu::BufferUsages::INDEX | wgpu::BufferUsages::STORAGE,
                    }),
                )
            })?;
        Ok(GpuMesh {
            vertices: vertices_buffer,
            indices,
            vertex_count: vertices.len() as u32,
            index_count,
            bounds: renderable_bounds(data.positions, data.triangles),
        })
    }

    /// Uploads `mesh` with the tangent field `tangents`.
    pub fn from_mesh(context: &GpuContext, mesh: &Mesh, tangents: &TangentField) -> Result<Self> {
        Self::new(context, MeshData::of(mesh, tangents))
    }

    /// The layout of [`GpuMesh::vertex_buffer`]: locations 0, 1, 2 (position, normal,
    /// direction), `Float32x3` each, 5 and 6 (the contrast map, the frequency scale),
    /// `Float32`, 7 (the other layers' contrast), `Float32x3`, 8 (dominance), `Float32`.
    pub fn vertex_layout() -> wgpu::VertexBufferLayout<'static> {
        const ATTRIBUTES: [wgpu::VertexAttribute; 7] = wgpu::vertex_attr_array![
            0 => Float32x3, 1 => Float32x3, 2 => Float32x3, 5 => Float32, 6 => Float32,
            7 => Float32x3, 8 => Float32
        ];
        wgpu::VertexBufferLayout {
            array_stride: size_of::<GpuVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &ATTRIBUTES,
        }
    }

    pub fn vertex_buffer(&self) -> &wgpu::Buffer {
        &self.vertices
    }

    /// `u32` indices, three per triangle.
    pub fn index_buffer(&self) -> &wgpu::Buffer {
        &self.indices
    }

    pub fn vertex_count(&self) -> u32 {
        self.vertex_count
    }

    pub fn index_count(&self) -> u32 {
        self.index_count
    }

    /// Bounding box of the renderable triangles (what the cameras frame).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.bounds
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertex_is_60_bytes_like_its_layout() {
        assert_eq!(size_of::<GpuVertex>(), 60);
        let layout = GpuMesh::vertex_layout();
        assert_eq!(layout.array_stride, 60);
        let offsets: Vec<u64> = layout.attributes.iter().map(|a| a.offset).collect();
        assert_eq!(offsets, [0, 12, 24, 36, 40, 44, 56]);
        let locations: Vec<u32> = layout
            .attributes
            .iter()
            .map(|a| a.shader_location)
            .collect();
        assert_eq!(locations, [0, 1, 2, 5, 6, 7, 8]);
    }

    #[test]
    fn mesh_data_is_validated() {
        let positions = [Vec3::ZERO, Vec3::X, Vec3::Z];
        let normals = [Vec3::Y; 3];
        let direction = TangentField::Direction(Vec3::X);
        let good = MeshData {
            positions: &positions,
            normals: &normals,
            tangents: &direction,
            triangles: &[[0, 1, 2]],
            contrast_map: None,
            frequency_scale: None,
            layers: &[],
            weight: 1.0,
            dominance: None,
        };
        assert!(good.validate().is_ok());
        assert!(
            MeshData {
                contrast_map: Some(&[1.0, 0.5]),
                ..good
            }
            .validate()
            .is_err()
        );
        assert!(
            MeshData {
                frequency_scale: Some(&[1.0, f32::NAN, 1.0]),
                ..good
            }
            .validate()
            .is_err()
        );
        assert!(
            MeshData {
                triangles: &[[0, 1, 3]],
                ..good
            }
            .validate()
            .is_err()
        );
        assert!(
            MeshData {
                normals: &normals[..2],
                ..good
            }
            .validate()
            .is_err()
        );
        let short = TangentField::Vertex(vec![Vec3::X]);
        assert!(
            MeshData {
                tangents: &short,
                ..good
            }
            .validate()
            .is_err()
        );
        let nan = [Vec3::ZERO, Vec3::NAN, Vec3::Z];
        assert!(
            MeshData {
                positions: &nan,
                ..good
            }
            .validate()
            .is_err()
        );
        let points = good.shading_points();
        assert_eq!(points.len(), 3);
        assert!((points[0].tangent - Vec3::X).length() < 1e-6);
    }
}
