//! A glTF 2.0 binary (GLB) writer for one baked mesh: one node (the mesh's local frame as
//! its translation and uniform scale, so that large coordinates keep their f32 precision),
//! one triangle primitive with POSITION, NORMAL, TEXCOORD_0 (when there is a layout) and the
//! application-specific `_CONTRAST` (the glTF rule: custom attribute names start with an
//! underscore), a PBR material whose baseColorTexture is the baked PNG (when there is one),
//! and the noise parameters in the mesh's `extras`.

use glam::{Vec2, Vec3};
use serde_json::{Value, json};

/// What a GLB holds.
pub struct GlbMesh<'a> {
    pub name: &'a str,
    pub positions: &'a [Vec3],
    pub normals: &'a [Vec3],
    /// Texture coordinates in the crate's `v`-up convention (written `v`-down).
    pub uvs: Option<&'a [Vec2]>,
    pub contrast: &'a [f32],
    pub triangles: &'a [[u32; 3]],
    /// Node translation and uniform scale (local to world).
    pub translation: [f64; 3],
    pub scale: f64,
    /// The baked texture, PNG-encoded.
    pub texture_png: Option<&'a [u8]>,
    pub extras: Value,
}

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;

/// The binary chunk being assembled, with its buffer views and accessors.
#[derive(Default)]
struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    /// Appends `bytes` as a buffer view (4-byte aligned), returning its index.
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut view = json!({
            "buffer": 0,
            "byteOffset": self.bin.len(),
            "byteLength": bytes.len(),
        });
        if let Some(target) = target {
            view["target"] = json!(target);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(view);
        self.views.len() - 1
    }

    /// A float attribute of `components` per vertex, with min/max when asked.
    fn floats(&mut self, data: &[f32], components: usize, bounds: bool) -> usize {
        let kind = match components {
            1 => "SCALAR",
            2 => "VEC2",
            3 => "VEC3",
            _ => "VEC4",
        };
        let view = self.view(bytemuck::cast_slice(data), Some(ARRAY_BUFFER));
        let mut accessor = json!({
            "bufferView": view,
            "componentType": FLOAT,
            "count": data.len() / components,
            "type": kind,
        });
        if bounds {
            let mut lo = vec![f32::INFINITY; components];
            let mut hi = vec![f32::NEG_INFINITY; components];
            for chunk in data.chunks_exact(components) {
                for (k, &v) in chunk.iter().enumerate() {
                    lo[k] = lo[k].min(v);
                    hi[k] = hi[k].max(v);
                }
            }
            accessor["min"] = json!(lo);
            accessor["max"] = json!(hi);
        }
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }
}

/// The GLB file of `mesh`.
pub fn encode(mesh: &GlbMesh<'_>) -> Vec<u8> {
    let mut b = Builder::default();
    let flat3 = |v: &[Vec3]| v.iter().flat_map(|p| p.to_array()).collect::<Vec<f32>>();
    let position = b.floats(&flat3(mesh.positions), 3, true);
    let normal = b.floats(&flat3(mesh.normals), 3, false);
    let contrast = b.floats(mesh.contrast, 1, false);
    let mut attributes = json!({
        "POSITION": position,
        "NORMAL": normal,
        "_CONTRAST": contrast,
    });
    if let Some(uvs) = mesh.uvs {
        // The crate's `v`-up coordinates in glTF's `v`-down convention.
        let flat: Vec<f32> = uvs.iter().flat_map(|p| [p.x, 1.0 - p.y]).collect();
        attributes["TEXCOORD_0"] = json!(b.floats(&flat, 2, false));
    }
    let indices: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
    let index_view = b.view(bytemuck::cast_slice(&indices), Some(ELEMENT_ARRAY_BUFFER));
    b.accessors.push(json!({
        "bufferView": index_view,
        "componentType": UNSIGNED_INT,
        "count": indices.len(),
        "type": "SCALAR",
    }));
    let index_accessor = b.accessors.len() - 1;

    let mut pbr = json!({ "metallicFactor": 0.0, "roughnessFactor": 1.0 });
    let mut document = json!({
        "asset": { "version": "2.0", "generator": concat!("gabornorm ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{
            "mesh": 0,
            "name": mesh.name,
            "translation": mesh.translation,
            "scale": [mesh.scale, mesh.scale, mesh.scale],
        }],
        "meshes": [{
            "name": mesh.name,
            "primitives": [{
                "attributes": attributes,
                "indices": index_accessor,
                "material": 0,
                "mode": 4,
            }],
            "extras": mesh.extras,
        }],
    });
    if let Some(png) = mesh.texture_png {
        let view = b.view(png, None);
        document["images"] = json!([{ "bufferView": view, "mimeType": "image/png" }]);
        // Linear filtering with mipmaps; clamped, since the layout lies inside [0, 1].
        document["samplers"] = json!([{
            "magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33071,
        }]);
        document["textures"] = json!([{ "source": 0, "sampler": 0 }]);
        pbr["baseColorTexture"] = json!({ "index": 0 });
    }
    document["materials"] = json!([{
        "name": "gabornorm noise",
        "pbrMetallicRoughness": pbr,
    }]);
    while !b.bin.len().is_multiple_of(4) {
        b.bin.push(0);
    }
    document["bufferViews"] = Value::Array(b.views);
    document["accessors"] = Value::Array(b.accessors);
    document["buffers"] = json!([{ "byteLength": b.bin.len() }]);

    let mut json_bytes = serde_json::to_vec(&document).unwrap_or_default();
    while !json_bytes.len().is_multiple_of(4) {
        json_bytes.push(b' ');
    }
    let total = 12 + 8 + json_bytes.len() + 8 + b.bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json_bytes);
    out.extend_from_slice(&(b.bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&b.bin);
    out
}
