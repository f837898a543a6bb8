//! Helpers shared by the application's integration tests: the library tests' helpers
//! (`tests/common/`) and a runner of the `gabornorm` binary this package builds.

#![allow(dead_code)]

#[path = "../../../tests/common/mod.rs"]
mod shared;

pub use shared::*;

/// Runs the `gabornorm` binary with `args`; returns its exit status, stdout and stderr.
pub fn gabornorm<S: AsRef<std::ffi::OsStr>>(
    args: &[S],
) -> (std::process::ExitStatus, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gabornorm"))
        .args(args)
        .output()
        .expect("the gabornorm binary runs");
    (
        out.status,
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A GLB file of `json` (a glTF document whose `buffers[0]` is the binary chunk) and `bin`.
pub fn glb(json: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut text = serde_json::to_vec(json).unwrap();
    text.resize(text.len().next_multiple_of(4), b' ');
    let mut bin = bin.to_vec();
    bin.resize(bin.len().next_multiple_of(4), 0);
    let total = 12 + 8 + text.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// The JSON chunk of a GLB file.
pub fn glb_json(bytes: &[u8]) -> serde_json::Value {
    let length = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    serde_json::from_slice(&bytes[20..20 + length]).unwrap()
}

/// A unit quad (two triangles, with texture coordinates) as accessors 0 (POSITION), 1
/// (TEXCOORD_0) and 2 (indices) over the first 104 bytes of the returned binary chunk, and
/// the JSON of those accessors, their buffer views and one mesh using them, with `nodes`
/// node instances of it on a grid in the scene.
pub fn instanced_quads(nodes: usize) -> (serde_json::Value, Vec<u8>) {
    let mut bin = Vec::new();
    for v in [
        0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0,
    ] {
        bin.extend(v.to_le_bytes());
    }
    for v in [0.0f32, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0] {
        bin.extend(v.to_le_bytes());
    }
    for i in [0u32, 1, 2, 0, 2, 3] {
        bin.extend(i.to_le_bytes());
    }
    let side = (nodes as f64).sqrt().ceil() as usize;
    let json = serde_json::json!({
        "asset": { "version": "2.0", "copyright": "CC0, test data" },
        "scene": 0,
        "scenes": [{ "nodes": (0..nodes).collect::<Vec<_>>() }],
        "nodes": (0..nodes).map(|i| serde_json::json!({
            "mesh": 0,
            "translation": [(i % side) as f64 * 1.5, (i / side) as f64 * 1.5, 0.0],
        })).collect::<Vec<_>>(),
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0, "TEXCOORD_0": 1 }, "indices": 2 }] }],
        "buffers": [{ "byteLength": bin.len() }],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": 48 },
            { "buffer": 0, "byteOffset": 48, "byteLength": 32 },
            { "buffer": 0, "byteOffset": 80, "byteLength": 24 },
        ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
              "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0] },
            { "bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2" },
            { "bufferView": 2, "componentType": 5125, "count": 6, "type": "SCALAR" },
        ],
    });
    (json, bin)
}

/// A quad scene (`common::instanced_quads`) with one image (`bytes`, declared `mime`) read
/// by a texture through the material's base colour and emissive map; `edit` then changes the
/// JSON (e.g. a reference to what does not exist).
pub fn textured_quad(
    bytes: &[u8],
    mime: &str,
    edit: impl FnOnce(&mut serde_json::Value),
) -> Vec<u8> {
    let (mut json, mut bin) = instanced_quads(1);
    let offset = bin.len();
    bin.extend_from_slice(bytes);
    json["buffers"][0]["byteLength"] = bin.len().next_multiple_of(4).into();
    json["bufferViews"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({ "buffer": 0, "byteOffset": offset, "byteLength": bytes.len() }));
    json["images"] = serde_json::json!([{ "bufferView": 3, "mimeType": mime }]);
    json["textures"] = serde_json::json!([{ "source": 0 }]);
    json["materials"] = serde_json::json!([{
        "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 } },
        "emissiveTexture": { "index": 0 },
    }]);
    json["meshes"][0]["primitives"][0]["material"] = 0.into();
    edit(&mut json);
    glb(&json, &bin)
}
