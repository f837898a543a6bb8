//! The GLB container: a binary chunk assembled view by view ([`GlbBuilder`]: vertex
//! attributes, indices, images) and the glTF JSON that indexes it, written as one glTF 2.0
//! binary. What the document holds is [`super::document`]'s.

use serde_json::{Value, json};

use crate::error::{Error, Result};

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;

/// The binary chunk being assembled: its buffer views (one per image, one shared by the
/// vertex attributes of each size and one by the indices, so that a scene of 10^5 small
/// instances does not write 10^6 views) and the accessors into them.
#[derive(Default)]
pub struct GlbBuilder {
    views: Vec<View>,
    /// The shared views by `(target, byteStride)`.
    shared: std::collections::BTreeMap<(u32, u32), usize>,
    accessors: Vec<Accessor>,
}

struct View {
    bytes: Vec<u8>,
    target: Option<u32>,
    /// Set for vertex attributes, which glTF requires when accessors share a view.
    stride: Option<u32>,
}

/// An accessor, kept typed until the JSON is written (a `serde_json::Value` per accessor
/// would take ten times the memory).
struct Accessor {
    view: usize,
    byte_offset: usize,
    component_type: u32,
    count: usize,
    components: usize,
    /// Per-component minimum and maximum (POSITION needs them).
    bounds: Option<([f32; 4], [f32; 4])>,
}

impl Accessor {
    fn json(&self) -> Value {
        let kind = ["SCALAR", "VEC2", "VEC3", "VEC4"][self.components.clamp(1, 4) - 1];
        let mut json = json!({
            "bufferView": self.view,
            "componentType": self.component_type,
            "count": self.count,
            "type": kind,
        });
        if self.byte_offset > 0 {
            json["byteOffset"] = self.byte_offset.into();
        }
        if let Some((lo, hi)) = self.bounds {
            json["min"] = json!(lo[..self.components]);
            json["max"] = json!(hi[..self.components]);
        }
        json
    }
}

impl GlbBuilder {
    /// Appends `bytes` to the shared view of `target` and `stride`, returning the view and
    /// the offset in it.
    fn append(&mut self, bytes: &[u8], target: u32, stride: Option<u32>) -> (usize, usize) {
        let key = (target, stride.unwrap_or(0));
        let views = &mut self.views;
        let view = *self.shared.entry(key).or_insert_with(|| {
            views.push(View {
                bytes: Vec::new(),
                target: Some(target),
                stride,
            });
            views.len() - 1
        });
        let offset = self.views[view].bytes.len();
        self.views[view].bytes.extend_from_slice(bytes);
        (view, offset)
    }

    /// A float vertex attribute of `components` (1 to 4) per vertex, with its min/max when
    /// `bounds` (POSITION needs them), returning the accessor's index.
    pub fn floats(&mut self, data: &[f32], components: usize, bounds: bool) -> usize {
        let components = components.clamp(1, 4);
        let stride = 4 * components as u32;
        let (view, byte_offset) =
            self.append(bytemuck::cast_slice(data), ARRAY_BUFFER, Some(stride));
        let bounds = bounds.then(|| {
            let mut lo = [f32::INFINITY; 4];
            let mut hi = [f32::NEG_INFINITY; 4];
            for chunk in data.chunks_exact(components) {
                for (k, &v) in chunk.iter().enumerate() {
                    lo[k] = lo[k].min(v);
                    hi[k] = hi[k].max(v);
                }
            }
            (lo, hi)
        });
        self.accessors.push(Accessor {
            view,
            byte_offset,
            component_type: FLOAT,
            count: data.len() / components,
            components,
            bounds,
        });
        self.accessors.len() - 1
    }

    /// The triangles' indices as an unsigned-int accessor, returning its index.
    pub fn indices(&mut self, triangles: &[[u32; 3]]) -> usize {
        let (view, byte_offset) =
            self.append(bytemuck::cast_slice(triangles), ELEMENT_ARRAY_BUFFER, None);
        self.accessors.push(Accessor {
            view,
            byte_offset,
            component_type: UNSIGNED_INT,
            count: triangles.len() * 3,
            components: 1,
            bounds: None,
        });
        self.accessors.len() - 1
    }

    /// An encoded image as a buffer view of its own, returning the view's index.
    pub fn image(&mut self, bytes: &[u8]) -> usize {
        self.views.push(View {
            bytes: bytes.to_vec(),
            target: None,
            stride: None,
        });
        self.views.len() - 1
    }

    /// The GLB file of `document` (an object) with this binary chunk (its `bufferViews`,
    /// `accessors` and `buffers` filled in). Fails when the file would not fit a GLB's
    /// 32-bit lengths.
    pub fn finish(self, mut document: Value) -> Result<Vec<u8>> {
        let mut bin_length = 0usize;
        let mut views = Vec::with_capacity(self.views.len());
        for view in &self.views {
            bin_length = bin_length.next_multiple_of(4);
            let mut json = json!({
                "buffer": 0,
                "byteOffset": bin_length,
                "byteLength": view.bytes.len(),
            });
            if let Some(target) = view.target {
                json["target"] = target.into();
            }
            if let Some(stride) = view.stride {
                json["byteStride"] = stride.into();
            }
            views.push(json);
            bin_length += view.bytes.len();
        }
        let bin_length = bin_length.next_multiple_of(4);
        document["bufferViews"] = Value::Array(views);
        document["buffers"] = json!([{ "byteLength": bin_length }]);
        let json_error =
            |e: serde_json::Error| Error::param(format!("cannot write the glTF JSON: {e}"));
        // The document, then the accessors one at a time.
        let mut json_bytes = serde_json::to_vec(&document).map_err(json_error)?;
        if json_bytes.pop() != Some(b'}') {
            return Err(Error::param("the glTF document is not a JSON object"));
        }
        json_bytes.extend_from_slice(b",\"accessors\":[");
        for (i, accessor) in self.accessors.iter().enumerate() {
            if i > 0 {
                json_bytes.push(b',');
            }
            serde_json::to_writer(&mut json_bytes, &accessor.json()).map_err(json_error)?;
        }
        json_bytes.extend_from_slice(b"]}");
        while !json_bytes.len().is_multiple_of(4) {
            json_bytes.push(b' ');
        }
        let total = 12 + 8 + json_bytes.len() + 8 + bin_length;
        if total > u32::MAX as usize {
            return Err(Error::too_large(
                format!(
                    "the baked file would take {total} bytes, more than a GLB can hold (4 GiB)"
                ),
                Vec::new(),
            ));
        }
        let mut out = Vec::new();
        out.try_reserve_exact(total).map_err(|_| {
            Error::too_large(
                format!("the baked file: the allocation of {total} bytes failed"),
                Vec::new(),
            )
        })?;
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json_bytes);
        drop(json_bytes);
        out.extend_from_slice(&(bin_length as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        for view in self.views {
            out.resize(out.len().next_multiple_of(4), 0);
            out.extend_from_slice(&view.bytes);
        }
        out.resize(total, 0);
        Ok(out)
    }
}
