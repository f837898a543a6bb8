//! The GLB container: a binary chunk assembled view by view ([`GlbBuilder`]: vertex
//! attributes, indices, images) and the glTF JSON that indexes it, written as one glTF 2.0
//! binary. What the document holds is [`super::document`]'s.

use serde_json::{Value, json};

use crate::error::{Error, Result};

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;

/// The binary chunk being assembled, with its buffer views and accessors.
#[derive(Default)]
pub struct GlbBuilder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl GlbBuilder {
    /// Appends `bytes` as a buffer view (4-byte aligned), returning its index.
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        self.pad();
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

    fn pad(&mut self) {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
    }

    /// A float vertex attribute of `components` (1 to 4) per vertex, with its min/max when
    /// `bounds` (POSITION needs them), returning the accessor's index.
    pub fn floats(&mut self, data: &[f32], components: usize, bounds: bool) -> usize {
        let kind = ["SCALAR", "VEC2", "VEC3", "VEC4"][components.clamp(1, 4) - 1];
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

    /// The triangles' indices as an unsigned-int accessor, returning its index.
    pub fn indices(&mut self, triangles: &[[u32; 3]]) -> usize {
        let view = self.view(bytemuck::cast_slice(triangles), Some(ELEMENT_ARRAY_BUFFER));
        self.accessors.push(json!({
            "bufferView": view,
            "componentType": UNSIGNED_INT,
            "count": triangles.len() * 3,
            "type": "SCALAR",
        }));
        self.accessors.len() - 1
    }

    /// An encoded image as a buffer view, returning the view's index.
    pub fn image(&mut self, bytes: &[u8]) -> usize {
        self.view(bytes, None)
    }

    /// The GLB file of `document` with this binary chunk (its `bufferViews`, `accessors`
    /// and `buffers` filled in). Fails when the file would not fit a GLB's 32-bit lengths.
    pub fn finish(mut self, mut document: Value) -> Result<Vec<u8>> {
        self.pad();
        document["bufferViews"] = Value::Array(self.views);
        document["accessors"] = Value::Array(self.accessors);
        document["buffers"] = json!([{ "byteLength": self.bin.len() }]);
        let mut json_bytes = serde_json::to_vec(&document)
            .map_err(|e| Error::param(format!("cannot write the glTF JSON: {e}")))?;
        while !json_bytes.len().is_multiple_of(4) {
            json_bytes.push(b' ');
        }
        let total = 12 + 8 + json_bytes.len() + 8 + self.bin.len();
        if total > u32::MAX as usize {
            return Err(Error::too_large(
                format!(
                    "the baked file would take {total} bytes, more than a GLB can hold (4 GiB)"
                ),
                Vec::new(),
            ));
        }
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json_bytes);
        out.extend_from_slice(&(self.bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&self.bin);
        Ok(out)
    }
}
