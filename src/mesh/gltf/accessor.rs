//! Accessors and buffer views: an accessor's elements copied out of its buffer view into
//! tightly packed bytes (stride, sparse substitution, bounds checks on every offset) and
//! decoded as floats or indices.

use ::gltf::json::accessor::{ComponentType, Type};
use ::gltf::json::validation::Checked;
use glam::{Vec2, Vec3};

use super::{Loader, MAX_VIEWLESS_ELEMENTS};
use crate::{Error, Result};

/// An accessor's elements, tightly packed, with sparse substitution applied.
pub(super) struct Packed {
    pub(super) component: ComponentType,
    pub(super) dims: Type,
    pub(super) normalized: bool,
    pub(super) count: usize,
    pub(super) bytes: Vec<u8>,
}

fn component_size(c: ComponentType) -> usize {
    match c {
        ComponentType::I8 | ComponentType::U8 => 1,
        ComponentType::I16 | ComponentType::U16 => 2,
        ComponentType::U32 | ComponentType::F32 => 4,
    }
}

pub(super) fn multiplicity(t: Type) -> usize {
    match t {
        Type::Scalar => 1,
        Type::Vec2 => 2,
        Type::Vec3 => 3,
        Type::Vec4 | Type::Mat2 => 4,
        Type::Mat3 => 9,
        Type::Mat4 => 16,
    }
}

impl Packed {
    pub(super) fn component_at(&self, k: usize) -> f32 {
        let size = component_size(self.component);
        let Some(b) = self.bytes.get(k * size..k * size + size) else {
            return 0.0;
        };
        let n = self.normalized;
        match self.component {
            ComponentType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            ComponentType::U8 if n => f32::from(b[0]) / 255.0,
            ComponentType::U8 => f32::from(b[0]),
            ComponentType::I8 if n => (f32::from(b[0] as i8) / 127.0).max(-1.0),
            ComponentType::I8 => f32::from(b[0] as i8),
            ComponentType::U16 if n => f32::from(u16::from_le_bytes([b[0], b[1]])) / 65535.0,
            ComponentType::U16 => f32::from(u16::from_le_bytes([b[0], b[1]])),
            ComponentType::I16 if n => {
                (f32::from(i16::from_le_bytes([b[0], b[1]])) / 32767.0).max(-1.0)
            }
            ComponentType::I16 => f32::from(i16::from_le_bytes([b[0], b[1]])),
            ComponentType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
        }
    }

    pub(super) fn vec3s(&self) -> Vec<Vec3> {
        (0..self.count)
            .map(|i| {
                Vec3::new(
                    self.component_at(3 * i),
                    self.component_at(3 * i + 1),
                    self.component_at(3 * i + 2),
                )
            })
            .collect()
    }

    pub(super) fn vec2s(&self) -> Vec<Vec2> {
        (0..self.count)
            .map(|i| Vec2::new(self.component_at(2 * i), self.component_at(2 * i + 1)))
            .collect()
    }

    pub(super) fn indices(&self) -> Vec<u32> {
        let b = &self.bytes;
        match self.component {
            ComponentType::U8 => b.iter().map(|&x| u32::from(x)).collect(),
            ComponentType::U16 => b
                .chunks_exact(2)
                .map(|c| u32::from(u16::from_le_bytes([c[0], c[1]])))
                .collect(),
            _ => b
                .chunks_exact(4)
                .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect(),
        }
    }
}

impl Loader<'_> {
    /// Reads a float attribute of the given type: `FLOAT`, or for `allow_normalized`
    /// normalized unsigned bytes/shorts as the spec allows for texture coordinates.
    pub(super) fn read_floats(
        &mut self,
        acc: usize,
        what: &str,
        semantic: &str,
        dims: Type,
        allow_normalized: bool,
    ) -> Result<Packed> {
        let packed = self.read_packed(acc, &format!("{what} {semantic}"))?;
        if packed.dims != dims {
            return Err(self.err(format!(
                "{what}: {semantic} must be {dims:?}, not {:?}",
                packed.dims
            )));
        }
        let ok = packed.component == ComponentType::F32
            || (allow_normalized
                && packed.normalized
                && matches!(packed.component, ComponentType::U8 | ComponentType::U16));
        if !ok {
            return Err(self.err(format!(
                "{what}: {semantic} has component type {:?}{}; quantized attributes \
                 (KHR_mesh_quantization) are not supported",
                packed.component,
                if packed.normalized {
                    " (normalized)"
                } else {
                    ""
                }
            )));
        }
        Ok(packed)
    }

    /// Loads the buffer of view `v` and checks that the view lies inside it.
    pub(super) fn ensure_view(&mut self, v: usize, what: &str) -> Result<()> {
        let root = self.root;
        let view = root.buffer_views.get(v).ok_or_else(|| {
            self.err(format!(
                "{what}: buffer view {v} does not exist ({} views)",
                root.buffer_views.len()
            ))
        })?;
        let b = view.buffer.value();
        self.ensure_buffer(b)?;
        if self.view_range(v).is_none() {
            let start = view.byte_offset.map_or(0, |o| o.0);
            let len = view.byte_length.0;
            let have = self
                .buffers
                .get(b)
                .and_then(|d| d.as_ref())
                .map_or(0, Vec::len);
            return Err(self.err(format!(
                "{what}: buffer view {v} (bytes {start}..{}) lies outside buffer {b} \
                 ({have} bytes)",
                start.saturating_add(len),
            )));
        }
        Ok(())
    }

    /// The bytes of buffer view `v` and its stride, if [`Self::ensure_view`] succeeded.
    fn view_range(&self, v: usize) -> Option<(&[u8], Option<usize>)> {
        let view = self.root.buffer_views.get(v)?;
        let data = self.buffers.get(view.buffer.value())?.as_deref()?;
        let start = usize::try_from(view.byte_offset.map_or(0, |o| o.0)).ok()?;
        let len = usize::try_from(view.byte_length.0).ok()?;
        let slice = data.get(start..start.checked_add(len)?)?;
        Some((slice, view.byte_stride.map(|s| s.0)))
    }

    /// [`Self::view_range`], or an empty view when it was not loaded (never happens after a
    /// successful [`Self::ensure_view`]).
    pub(super) fn view_bytes(&self, v: usize) -> (&[u8], Option<usize>) {
        self.view_range(v).unwrap_or((&[], None))
    }

    /// Reads accessor `a` into tightly packed elements, applying sparse substitution.
    pub(super) fn read_packed(&mut self, a: usize, what: &str) -> Result<Packed> {
        let root = self.root;
        let acc = root.accessors.get(a).ok_or_else(|| {
            self.err(format!(
                "{what}: accessor {a} does not exist ({} accessors)",
                root.accessors.len()
            ))
        })?;
        let (Checked::Valid(ct), Checked::Valid(dims)) = (&acc.component_type, &acc.type_) else {
            return Err(self.err(format!(
                "{what}: accessor {a} has an invalid component type or type"
            )));
        };
        let (component, dims) = (ct.0, *dims);
        if matches!(dims, Type::Mat2 | Type::Mat3 | Type::Mat4) {
            return Err(self.err(format!("{what}: accessor {a} is a matrix")));
        }
        let elem = component_size(component) * multiplicity(dims);
        let count = usize::try_from(acc.count.0).unwrap_or(usize::MAX);
        let path = self.path;
        let too_big = || {
            Error::mesh(
                path,
                format!("{what}: accessor {a} declares an absurd count {count}"),
            )
        };
        let total = count.checked_mul(elem).ok_or_else(too_big)?;

        let mut bytes = match acc.buffer_view {
            Some(v) => {
                self.ensure_view(v.value(), what)?;
                let (data, stride) = self.view_bytes(v.value());
                let stride = stride.unwrap_or(elem);
                if stride < elem {
                    return Err(self.err(format!(
                        "{what}: accessor {a} has byte stride {stride}, smaller than its \
                         {elem}-byte elements"
                    )));
                }
                let offset = acc.byte_offset.map_or(0, |o| o.0);
                let offset = usize::try_from(offset).unwrap_or(usize::MAX);
                let needed = match count {
                    0 => Some(0),
                    _ => (count - 1)
                        .checked_mul(stride)
                        .and_then(|x| x.checked_add(elem))
                        .and_then(|x| x.checked_add(offset)),
                };
                if needed.is_none_or(|n| n > data.len()) {
                    return Err(Error::mesh(
                        self.path,
                        format!(
                            "{what}: accessor {a} ({count} elements of {elem} bytes, stride \
                             {stride}, offset {offset}) does not fit in its {}-byte buffer view",
                            data.len()
                        ),
                    ));
                }
                let mut bytes = Vec::with_capacity(total);
                if count == 0 {
                    // Nothing to copy (and the offset may point anywhere).
                } else if stride == elem {
                    bytes.extend_from_slice(&data[offset..offset + total]);
                } else {
                    for i in 0..count {
                        let s = offset + i * stride;
                        bytes.extend_from_slice(&data[s..s + elem]);
                    }
                }
                bytes
            }
            None => {
                if count > MAX_VIEWLESS_ELEMENTS {
                    return Err(too_big());
                }
                vec![0u8; total]
            }
        };

        if let Some(sparse) = &acc.sparse {
            let n = usize::try_from(sparse.count.0).unwrap_or(usize::MAX);
            if n > count {
                return Err(self.err(format!(
                    "{what}: accessor {a} has {n} sparse values for {count} elements"
                )));
            }
            let Checked::Valid(ict) = &sparse.indices.component_type else {
                return Err(self.err(format!(
                    "{what}: accessor {a} has an invalid sparse index type"
                )));
            };
            let isize_ = component_size(ict.0);
            if !matches!(
                ict.0,
                ComponentType::U8 | ComponentType::U16 | ComponentType::U32
            ) {
                return Err(self.err(format!(
                    "{what}: accessor {a} sparse indices must be unsigned integers"
                )));
            }
            let read_range = |data: &[u8], off: u64, len: usize| -> Option<Vec<u8>> {
                let off = usize::try_from(off).ok()?;
                data.get(off..off.checked_add(len)?).map(<[u8]>::to_vec)
            };
            self.ensure_view(sparse.indices.buffer_view.value(), what)?;
            self.ensure_view(sparse.values.buffer_view.value(), what)?;
            let (idata, _) = self.view_bytes(sparse.indices.buffer_view.value());
            let idx_bytes = read_range(idata, sparse.indices.byte_offset.0, n * isize_);
            let (vdata, _) = self.view_bytes(sparse.values.buffer_view.value());
            let val_bytes = read_range(vdata, sparse.values.byte_offset.0, n * elem);
            let (Some(idx_bytes), Some(val_bytes)) = (idx_bytes, val_bytes) else {
                return Err(self.err(format!(
                    "{what}: accessor {a} sparse indices or values do not fit in their \
                     buffer views"
                )));
            };
            let indices = Packed {
                component: ict.0,
                dims: Type::Scalar,
                normalized: false,
                count: n,
                bytes: idx_bytes,
            }
            .indices();
            for (k, &i) in indices.iter().enumerate() {
                let i = i as usize;
                if i >= count {
                    return Err(self.err(format!(
                        "{what}: accessor {a} sparse index {i} is out of range ({count} \
                         elements)"
                    )));
                }
                bytes[i * elem..(i + 1) * elem]
                    .copy_from_slice(&val_bytes[k * elem..(k + 1) * elem]);
            }
        }

        Ok(Packed {
            component,
            dims,
            normalized: acc.normalized,
            count,
            bytes,
        })
    }
}
