//! The file as a whole: the GLB container split into its JSON and BIN chunks, and the check
//! that refuses files requiring extensions gabornorm cannot honour.

use std::path::Path;

use ::gltf::json::Root;

use crate::{Error, Result};

/// Extensions that change how geometry is stored or instanced: gabornorm cannot load them.
const GEOMETRY_EXTENSIONS: &[(&str, &str)] = &[
    ("KHR_draco_mesh_compression", "Draco-compressed geometry"),
    (
        "EXT_meshopt_compression",
        "meshoptimizer-compressed buffers",
    ),
    (
        "KHR_meshopt_compression",
        "meshoptimizer-compressed buffers",
    ),
    ("KHR_mesh_quantization", "quantized vertex attributes"),
    ("EXT_mesh_gpu_instancing", "GPU instancing"),
];

/// Extensions (or prefixes of them) that only affect appearance: safe to ignore even when
/// required, since only geometry is loaded.
const IGNORABLE_EXTENSIONS: &[&str] = &[
    "KHR_materials_",
    "KHR_texture_",
    "EXT_texture_",
    "MSFT_texture_dds",
    "KHR_lights_punctual",
    "EXT_lights_image_based",
    "KHR_xmp_json_ld",
    "KHR_animation_pointer",
];

/// Splits a GLB container into its JSON chunk and optional BIN chunk.
pub(super) fn split_glb(bytes: &[u8]) -> std::result::Result<(&[u8], Option<&[u8]>), String> {
    let u32_at = |o: usize| -> Option<u32> {
        let b = bytes.get(o..o.checked_add(4)?)?;
        Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let (Some(version), Some(length)) = (u32_at(4), u32_at(8)) else {
        return Err(format!("truncated header ({} bytes)", bytes.len()));
    };
    if version != 2 {
        return Err(format!("unsupported GLB version {version} (expected 2)"));
    }
    let length = length as usize;
    if length > bytes.len() {
        return Err(format!(
            "truncated: the header declares {length} bytes, the file has {}",
            bytes.len()
        ));
    }
    let data = &bytes[..length];
    let mut offset = 12usize;
    let mut json = None;
    let mut bin = None;
    let mut first = true;
    while offset < data.len() {
        let (Some(chunk_len), Some(kind)) = (u32_at(offset), u32_at(offset + 4)) else {
            return Err(format!("truncated chunk header at byte {offset}"));
        };
        let start = offset + 8;
        let end = start
            .checked_add(chunk_len as usize)
            .filter(|&e| e <= data.len())
            .ok_or_else(|| {
                format!("truncated: a chunk at byte {offset} declares {chunk_len} bytes")
            })?;
        let chunk = &data[start..end];
        match &kind.to_le_bytes() {
            b"JSON" if first => json = Some(chunk),
            b"BIN\0" if !first && bin.is_none() => bin = Some(chunk),
            _ if first => return Err("the first chunk is not JSON".into()),
            _ => {} // unknown chunks must be ignored
        }
        first = false;
        // Chunks are 4-byte aligned; tolerate writers that did not pad the last one.
        offset = end.saturating_add(3) & !3;
    }
    let json = json.ok_or("no JSON chunk")?;
    Ok((json, bin))
}

/// Rejects files that need an extension gabornorm cannot honour.
pub(super) fn check_extensions(root: &Root, path: &Path) -> Result<()> {
    let mut unsupported = Vec::new();
    for ext in &root.extensions_required {
        if let Some((_, what)) = GEOMETRY_EXTENSIONS.iter().find(|(name, _)| name == ext) {
            unsupported.push(format!("{ext} ({what})"));
        } else if !IGNORABLE_EXTENSIONS.iter().any(|p| ext.starts_with(p)) {
            unsupported.push(format!("{ext} (unknown extension)"));
        }
    }
    if !unsupported.is_empty() {
        let s = if unsupported.len() > 1 { "s" } else { "" };
        return Err(Error::mesh(
            path,
            format!(
                "requires glTF extension{s} that gabornorm does not support: {}",
                unsupported.join(", ")
            ),
        ));
    }
    if root
        .extensions_used
        .iter()
        .any(|e| e == "EXT_mesh_gpu_instancing")
    {
        log::warn!(
            "{}: EXT_mesh_gpu_instancing is not supported; instanced copies are not loaded",
            path.display()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glb_container_errors() {
        assert!(split_glb(b"glTF").is_err());
        assert!(split_glb(b"glTF\x02\0\0\0\xff\0\0\0").is_err());
        assert!(split_glb(b"glTF\x01\0\0\0\x0c\0\0\0").is_err());
        // Header only, no chunk.
        assert!(split_glb(b"glTF\x02\0\0\0\x0c\0\0\0").is_err());
        // JSON chunk that claims more bytes than exist.
        assert!(split_glb(b"glTF\x02\0\0\0\x18\0\0\0\x40\0\0\0JSON{}  ").is_err());
        let ok = split_glb(b"glTF\x02\0\0\0\x18\0\0\0\x04\0\0\0JSON{}  ").unwrap();
        assert_eq!(ok, (&b"{}  "[..], None));
    }
}
