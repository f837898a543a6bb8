//! glTF 2.0 loading: `.gltf` (external or base64 data-URI buffers) and `.glb`.
//!
//! Only geometry is read: images and materials are never loaded, so missing textures do not
//! matter. The JSON is parsed with `gltf-json`, but the GLB container, the buffers and the
//! accessors are read here with bounds checks on every offset, so that no malformed file can
//! make the loader panic.
//!
//! What is loaded:
//! * the default scene (`scene`), else the first scene, else every root node; a file with
//!   meshes but no nodes loads each mesh once, untransformed;
//! * every node of it with a mesh, with the node transforms (matrix or TRS) composed down the
//!   hierarchy; a mesh used by several nodes appears once per node;
//! * skinned meshes in their bind pose (the node transform is ignored, as the spec says);
//! * every primitive in `TRIANGLES`, `TRIANGLE_STRIP` or `TRIANGLE_FAN` mode (strips and fans
//!   are converted to triangles); points and lines are skipped with a warning;
//! * `POSITION`, `NORMAL` (transformed by the inverse transpose and renormalized) and
//!   `TEXCOORD_0` (flipped to the crate's `v`-up convention: `v ← 1 − v`); u8/u16/u32 indices or none; sparse accessors. Winding is flipped under
//!   mirroring transforms (negative determinant) so that it stays counter-clockwise.
//!
//! Primitives without normals get smooth normals ([`super::smooth_normals`]), computed in
//! world space. UV policy: the mesh has UVs only if every loaded primitive has `TEXCOORD_0`;
//! otherwise all UVs are dropped (with a warning) rather than padding with zeros, which
//! would silently give a constant texture over part of the surface.
//!
//! Not supported, with an error naming the extension: Draco (`KHR_draco_mesh_compression`,
//! also when only listed in `extensionsUsed`, as such primitives have no plain vertex data),
//! `EXT_meshopt_compression`, `KHR_mesh_quantization`, `EXT_mesh_gpu_instancing` when
//! required, and any unknown extension in `extensionsRequired`. Extensions that only touch
//! materials, textures or lights are ignored.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use ::gltf::json::accessor::{ComponentType, Type};
use ::gltf::json::mesh::{Mode, Semantic};
use ::gltf::json::validation::Checked;
use ::gltf::json::{self, Root, Value};
use glam::{DMat3, DMat4, DQuat, DVec3, Vec2, Vec3};

use super::normals::{repair_normals, smooth_normals};
use super::scene::{SourceImage, SourceMeshInfo, SourceNode, SourcePart, SourceScene};
use super::{
    DIRECTION_ATTRIBUTE, ExternalFiles, LoadOptions, MAX_VERTEX_ATTRIBUTES, Mesh, VertexAttribute,
};
use crate::{Error, Result};

/// Most triangles a glTF file may expand to (instancing included).
pub const MAX_TRIANGLES: usize = 50_000_000;
/// Most vertices a glTF file may expand to (instancing included).
pub const MAX_VERTICES: usize = 100_000_000;
/// Deepest node hierarchy accepted (deeper ones are almost surely cyclic).
const MAX_DEPTH: usize = 1024;
/// Most node visits (guards against exponential DAG expansion).
const MAX_NODE_VISITS: usize = 10_000_000;
/// Most elements of an accessor that has no buffer view (all zeros plus sparse values).
const MAX_VIEWLESS_ELEMENTS: usize = 16 << 20;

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

/// Loads a `.gltf` or `.glb` file with the default [`LoadOptions`] (external buffers only
/// from inside its folder). The result is not [validated](Mesh::validate) yet:
/// [`Mesh::load`] does.
pub fn load_gltf(path: &Path) -> Result<Mesh> {
    load_gltf_with(path, &LoadOptions::default())
}

/// The folder a glTF file's external resources resolve in: its parent (a bare file name's
/// parent is the empty path, the current folder).
pub fn asset_folder(path: &Path) -> Option<&Path> {
    path.parent().map(|p| {
        if p.as_os_str().is_empty() {
            Path::new(".")
        } else {
            p
        }
    })
}

/// [`load_gltf`] with explicit [`LoadOptions`].
pub fn load_gltf_with(path: &Path, options: &LoadOptions) -> Result<Mesh> {
    let bytes = super::read_bounded(path, options.max_file_bytes, super::FILE_LIMIT)?;
    load_gltf_bytes(&bytes, asset_folder(path), path, options)
}

/// Loads glTF JSON or GLB bytes into a mesh that passes [`Mesh::validate`]. External
/// buffers are resolved relative to `base_dir` under `options.external_files` (no folder:
/// external buffers are an error); `path` names the file in errors.
pub fn load_gltf_bytes(
    bytes: &[u8],
    base_dir: Option<&Path>,
    path: &Path,
    options: &LoadOptions,
) -> Result<Mesh> {
    load(bytes, base_dir, path, options, false).map(|(mesh, _)| mesh)
}

/// [`load_gltf_with`] and the structure the mesh came from: the scene's node hierarchy,
/// the meshes' names and extras, the materials, textures, samplers and images (their bytes
/// read under the same options), for an exporter that writes the mesh back as it came in.
/// [`Mesh::triangle_parts`] indexes [`SourceScene::parts`].
pub fn load_gltf_scene(path: &Path, options: &LoadOptions) -> Result<(Mesh, SourceScene)> {
    let bytes = super::read_bounded(path, options.max_file_bytes, super::FILE_LIMIT)?;
    load_gltf_scene_bytes(&bytes, asset_folder(path), path, options)
}

/// [`load_gltf_bytes`] and the [`SourceScene`] the mesh came from ([`load_gltf_scene`]).
pub fn load_gltf_scene_bytes(
    bytes: &[u8],
    base_dir: Option<&Path>,
    path: &Path,
    options: &LoadOptions,
) -> Result<(Mesh, SourceScene)> {
    let (mesh, scene) = load(bytes, base_dir, path, options, true)?;
    Ok((mesh, scene.unwrap_or_default()))
}

/// Loads a mesh, and its [`SourceScene`] when `with_scene`.
fn load(
    bytes: &[u8],
    base_dir: Option<&Path>,
    path: &Path,
    options: &LoadOptions,
    with_scene: bool,
) -> Result<(Mesh, Option<SourceScene>)> {
    let err = |reason: String| Error::mesh(path, reason);
    if bytes.is_empty() {
        return Err(err("file is empty".into()));
    }
    let (json_bytes, bin) = if bytes.starts_with(b"glTF") {
        let (j, b) = split_glb(bytes).map_err(|r| err(format!("invalid GLB: {r}")))?;
        (j, b)
    } else {
        let is_glb = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
        if is_glb {
            return Err(err(
                "not a binary glTF file: it does not start with the 'glTF' magic".into(),
            ));
        }
        (bytes, None)
    };
    let json_bytes = json_bytes
        .strip_prefix(b"\xEF\xBB\xBF")
        .unwrap_or(json_bytes);
    let value: Value = json::deserialize::from_slice(json_bytes)
        .map_err(|e| err(format!("invalid glTF JSON: {e}")))?;
    let root: Root = json::deserialize::from_slice(json_bytes)
        .map_err(|e| err(format!("invalid glTF document: {e}")))?;
    let version = root.asset.version.trim();
    if !(version == "2" || version.starts_with("2.")) {
        return Err(err(format!(
            "unsupported glTF version '{version}' (only glTF 2.x is supported)"
        )));
    }
    check_extensions(&root, path)?;

    let mut loader = Loader {
        root: &root,
        value: &value,
        path,
        base_dir,
        options,
        bin,
        buffers: vec![None; root.buffers.len()],
        decoded: HashMap::new(),
        out: Output::default(),
        nodes: Vec::new(),
        roots: Vec::new(),
        node_revisited: false,
        scene_index: None,
    };
    loader.load_scene()?;
    let scene = with_scene.then(|| loader.source_scene());
    let mesh = std::mem::take(&mut loader.out).finish(path)?;
    mesh.validate(path)?;
    Ok((mesh, scene))
}

/// Splits a GLB container into its JSON chunk and optional BIN chunk.
fn split_glb(bytes: &[u8]) -> std::result::Result<(&[u8], Option<&[u8]>), String> {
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
fn check_extensions(root: &Root, path: &Path) -> Result<()> {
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

/// One primitive, decoded, in mesh space.
struct Primitive {
    /// Its index in the file's mesh.
    index: usize,
    material: Option<usize>,
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    uvs: Option<Vec<Vec2>>,
    attributes: Vec<VertexAttribute>,
    triangles: Vec<[u32; 3]>,
}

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
struct Output {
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
    parts: Vec<SourcePart>,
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

    fn finish(self, path: &Path) -> Result<Mesh> {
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
        let (origin, positions) = super::centred(&self.positions);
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

/// An accessor's elements, tightly packed, with sparse substitution applied.
struct Packed {
    component: ComponentType,
    dims: Type,
    normalized: bool,
    count: usize,
    bytes: Vec<u8>,
}

fn component_size(c: ComponentType) -> usize {
    match c {
        ComponentType::I8 | ComponentType::U8 => 1,
        ComponentType::I16 | ComponentType::U16 => 2,
        ComponentType::U32 | ComponentType::F32 => 4,
    }
}

fn multiplicity(t: Type) -> usize {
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
    fn component_at(&self, k: usize) -> f32 {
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

    fn vec3s(&self) -> Vec<Vec3> {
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

    fn vec2s(&self) -> Vec<Vec2> {
        (0..self.count)
            .map(|i| Vec2::new(self.component_at(2 * i), self.component_at(2 * i + 1)))
            .collect()
    }

    fn indices(&self) -> Vec<u32> {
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

fn uri_scheme(uri: &str) -> Option<&str> {
    let colon = uri.find(':')?;
    let scheme = &uri[..colon];
    // A one-letter "scheme" is a Windows drive letter.
    (scheme.len() > 1
        && scheme
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c)))
    .then_some(scheme)
}

fn percent_decode(s: &str) -> Vec<u8> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    out
}

/// Decodes standard or URL-safe base64, ignoring whitespace; padding is optional.
fn base64_decode(s: &str) -> std::result::Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(s.len() / 4 * 3 + 3);
    let mut acc = 0u32;
    let mut bits = 0u32;
    let mut padding = false;
    for (pos, c) in s.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => {
                padding = true;
                continue;
            }
            b' ' | b'\t' | b'\r' | b'\n' => continue,
            _ => return Err(format!("invalid base64 character at position {pos}")),
        };
        if padding {
            return Err(format!("base64 data continues after '=' at position {pos}"));
        }
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    if bits >= 6 {
        return Err("truncated base64 data".into());
    }
    Ok(out)
}

struct Loader<'a> {
    root: &'a Root,
    value: &'a Value,
    path: &'a Path,
    base_dir: Option<&'a Path>,
    options: &'a LoadOptions,
    bin: Option<&'a [u8]>,
    buffers: Vec<Option<Vec<u8>>>,
    decoded: HashMap<usize, Rc<Vec<Primitive>>>,
    out: Output,
    /// The scene's nodes as visited, and whether a node was reached twice (a file whose
    /// "tree" shares nodes, which no exporter can write back as a hierarchy).
    nodes: Vec<SourceNode>,
    roots: Vec<usize>,
    node_revisited: bool,
    /// The scene loaded, when the file has scenes.
    scene_index: Option<usize>,
}

impl Loader<'_> {
    fn err(&self, reason: impl Into<String>) -> Error {
        Error::mesh(self.path, reason)
    }

    fn load_scene(&mut self) -> Result<()> {
        let root = self.root;
        if root.nodes.is_empty() {
            for m in 0..root.meshes.len() {
                self.add_instance(m, DMat4::IDENTITY, None)?;
            }
            return Ok(());
        }
        self.scene_index = match (root.scene, root.scenes.is_empty()) {
            (Some(s), _) => Some(s.value()),
            (None, false) => Some(0),
            (None, true) => None,
        };
        let roots: Vec<usize> = match (root.scene, root.scenes.first()) {
            (Some(s), _) => {
                let scene = root.scenes.get(s.value()).ok_or_else(|| {
                    self.err(format!(
                        "default scene {} does not exist ({} scenes)",
                        s.value(),
                        root.scenes.len()
                    ))
                })?;
                scene.nodes.iter().map(|n| n.value()).collect()
            }
            (None, Some(scene)) => scene.nodes.iter().map(|n| n.value()).collect(),
            (None, None) => {
                let mut is_child = vec![false; root.nodes.len()];
                for node in &root.nodes {
                    for c in node.children.iter().flatten() {
                        if let Some(flag) = is_child.get_mut(c.value()) {
                            *flag = true;
                        }
                    }
                }
                (0..root.nodes.len()).filter(|&i| !is_child[i]).collect()
            }
        };

        let mut stack: Vec<(usize, DMat4, usize, Option<usize>)> = roots
            .iter()
            .rev()
            .map(|&n| (n, DMat4::IDENTITY, 0, None))
            .collect();
        let mut visits = 0usize;
        let mut visited = vec![false; root.nodes.len()];
        while let Some((n, parent, depth, parent_visit)) = stack.pop() {
            visits += 1;
            if visits > MAX_NODE_VISITS {
                return Err(self.err(format!(
                    "node hierarchy expands to more than {MAX_NODE_VISITS} nodes"
                )));
            }
            if depth > MAX_DEPTH {
                return Err(self.err(format!(
                    "node hierarchy is deeper than {MAX_DEPTH} levels (is it cyclic?)"
                )));
            }
            let node = root.nodes.get(n).ok_or_else(|| {
                self.err(format!(
                    "node {n} does not exist ({} nodes)",
                    root.nodes.len()
                ))
            })?;
            if let Some(m) = node.matrix
                && [m[3], m[7], m[11], m[15]] != [0.0, 0.0, 0.0, 1.0]
            {
                // The spec's matrices decompose into translation, rotation and scale; a
                // projective row would be read one way here and another by a writer.
                return Err(self.err(format!(
                    "node {n}: its matrix is not affine (the last row must be 0, 0, 0, 1, \
                     got {}, {}, {}, {})",
                    m[3], m[7], m[11], m[15]
                )));
            }
            let world = parent * local_transform(node);
            let visit = self.nodes.len();
            self.node_revisited |= std::mem::replace(&mut visited[n], true);
            self.nodes.push(SourceNode {
                json: self.node_json(n),
                children: Vec::new(),
                world,
            });
            match parent_visit {
                Some(p) => self.nodes[p].children.push(visit),
                None => self.roots.push(visit),
            }
            if let Some(m) = node.mesh {
                // Skinned meshes are placed by their joints; in the bind pose that is the
                // identity, and the spec says to ignore the node's own transform.
                let t = if node.skin.is_some() {
                    DMat4::IDENTITY
                } else {
                    world
                };
                self.add_instance(m.value(), t, Some(visit))?;
            }
            for c in node.children.iter().flatten().rev() {
                stack.push((c.value(), world, depth + 1, Some(visit)));
            }
        }
        Ok(())
    }

    /// The loaded scene's structure ([`SourceScene`]), once [`Self::load_scene`] ran.
    /// Images that cannot be read are left out with a warning; so is the hierarchy of a
    /// file that reaches a node twice (its parts then stand alone).
    fn source_scene(&mut self) -> SourceScene {
        let array = |key: &str| -> Vec<Value> {
            self.value
                .get(key)
                .and_then(Value::as_array)
                .cloned()
                .unwrap_or_default()
        };
        let object = |v: &Value| v.as_object().cloned().unwrap_or_default();
        let mut parts = self.out.parts.clone();
        let (mut nodes, mut roots) = (
            std::mem::take(&mut self.nodes),
            std::mem::take(&mut self.roots),
        );
        if self.node_revisited {
            log::warn!(
                "{}: a node is reached twice in the scene; the hierarchy is not kept",
                self.path.display()
            );
            nodes.clear();
            roots.clear();
            for part in &mut parts {
                part.node = None;
            }
        }
        let meshes = array("meshes")
            .iter()
            .map(|m| SourceMeshInfo {
                name: m.get("name").and_then(Value::as_str).map(str::to_owned),
                extras: m.get("extras").cloned(),
            })
            .collect();
        let mut budget = self.options.max_file_bytes;
        let mut images = Vec::new();
        for (i, image) in array("images").iter().enumerate() {
            let mut json = object(image);
            let view = json.remove("bufferView").and_then(|v| v.as_u64());
            let uri = json.remove("uri");
            let bytes = match (view, uri.as_ref().and_then(Value::as_str)) {
                (Some(v), _) => {
                    let v = usize::try_from(v).unwrap_or(usize::MAX);
                    self.ensure_view(v, &format!("image {i}"))
                        .map(|()| self.view_bytes(v).0.to_vec())
                }
                (None, Some(uri)) => self.read_uri(&format!("image {i}"), uri, budget, None),
                (None, None) => {
                    Err(self.err(format!("image {i} has neither a uri nor a bufferView")))
                }
            };
            let bytes = match bytes {
                Ok(b) if b.len() as u64 <= budget => {
                    budget -= b.len() as u64;
                    Some(b)
                }
                Ok(_) => {
                    log::warn!(
                        "{}: the images exceed the file size limit together; image {i} is \
                         not kept",
                        self.path.display()
                    );
                    None
                }
                Err(e) => {
                    log::warn!("{e}; a grey texel stands in for the image");
                    None
                }
            };
            images.push(SourceImage { json, bytes });
        }
        let for_materials = |names: &[String]| -> Vec<String> {
            names
                .iter()
                .filter(|e| {
                    ["KHR_materials_", "KHR_texture_", "EXT_texture_"]
                        .iter()
                        .any(|prefix| e.starts_with(prefix))
                        && e.as_str() != "KHR_materials_variants"
                })
                .cloned()
                .collect()
        };
        let material_extensions = for_materials(&self.root.extensions_used);
        let required_material_extensions = for_materials(&self.root.extensions_required);
        let scene = self
            .scene_index
            .and_then(|s| self.value.get("scenes").and_then(|v| v.get(s)));
        SourceScene {
            nodes,
            roots,
            parts,
            meshes,
            materials: array("materials"),
            textures: array("textures"),
            samplers: array("samplers"),
            images,
            material_extensions,
            required_material_extensions,
            name: scene
                .and_then(|s| s.get("name"))
                .and_then(Value::as_str)
                .map(str::to_owned),
            extras: scene.and_then(|s| s.get("extras")).cloned(),
        }
    }

    /// Node `n`'s JSON less what an exporter does not carry over (see [`SourceNode::json`]).
    fn node_json(&self, n: usize) -> serde_json::Map<String, Value> {
        let mut json = self
            .value
            .get("nodes")
            .and_then(|nodes| nodes.get(n))
            .and_then(Value::as_object)
            .cloned()
            .unwrap_or_default();
        for key in [
            "mesh",
            "skin",
            "camera",
            "weights",
            "extensions",
            "children",
        ] {
            json.remove(key);
        }
        json
    }

    /// Appends mesh `m` transformed by `world` (composed and applied in f64, so that
    /// extreme node scales fail as an out-of-range error instead of overflowing silently),
    /// as parts of node visit `node`.
    fn add_instance(&mut self, m: usize, world: DMat4, node: Option<usize>) -> Result<()> {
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
            let (_, positions) = super::centred(&world_positions);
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

    fn decode_mesh(&mut self, m: usize) -> Result<Vec<Primitive>> {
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

    /// Reads a float attribute of the given type: `FLOAT`, or for `allow_normalized`
    /// normalized unsigned bytes/shorts as the spec allows for texture coordinates.
    fn read_floats(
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
    fn ensure_view(&mut self, v: usize, what: &str) -> Result<()> {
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
    fn view_bytes(&self, v: usize) -> (&[u8], Option<usize>) {
        self.view_range(v).unwrap_or((&[], None))
    }

    /// Reads accessor `a` into tightly packed elements, applying sparse substitution.
    fn read_packed(&mut self, a: usize, what: &str) -> Result<Packed> {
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

    /// Loads buffer `b` (GLB chunk, data URI or external file) unless already loaded.
    fn ensure_buffer(&mut self, b: usize) -> Result<()> {
        if self.buffers.get(b).is_some_and(Option::is_some) {
            return Ok(());
        }
        let root = self.root;
        let buffer = root.buffers.get(b).ok_or_else(|| {
            self.err(format!(
                "buffer {b} does not exist ({} buffers)",
                root.buffers.len()
            ))
        })?;
        let declared = buffer.byte_length.0;
        if declared > self.options.max_file_bytes {
            return Err(self.err(format!(
                "buffer {b} declares {declared} bytes, over the limit of {} (LoadOptions::max_file_bytes)",
                self.options.max_file_bytes
            )));
        }
        let data = match buffer.uri.as_deref() {
            None => match (b, self.bin) {
                // The BIN chunk is padded to 4 bytes.
                (0, Some(bin)) if (bin.len() as u64) < declared.saturating_add(4) => bin.to_vec(),
                (0, Some(bin)) => {
                    return Err(self.err(format!(
                        "buffer 0 declares {declared} bytes, but the GLB binary chunk holds {}",
                        bin.len()
                    )));
                }
                _ => {
                    let meshopt = self
                        .value
                        .get("buffers")
                        .and_then(|v| v.get(b))
                        .and_then(|v| v.get("extensions"))
                        .and_then(|v| v.get("EXT_meshopt_compression"))
                        .is_some();
                    return Err(self.err(if meshopt {
                        format!(
                            "buffer {b} is a placeholder for EXT_meshopt_compression data, \
                             which gabornorm does not support"
                        )
                    } else {
                        format!("buffer {b} has no uri and there is no GLB binary chunk")
                    }));
                }
            },
            Some(uri) => self.read_uri(
                &format!("buffer {b}"),
                uri,
                self.options.max_file_bytes,
                Some(declared),
            )?,
        };
        if (data.len() as u64) < declared {
            return Err(self.err(format!(
                "buffer {b} has {} bytes, but the file declares {declared}",
                data.len()
            )));
        }
        if let Some(slot) = self.buffers.get_mut(b) {
            *slot = Some(data);
        }
        Ok(())
    }

    /// The bytes at `uri` of the object `item` names ("buffer 3"): a data URI, or a file the
    /// loader options allow, read up to `limit` bytes. With `exact`, any other length is an
    /// error (a buffer's `byteLength`).
    fn read_uri(&self, item: &str, uri: &str, limit: u64, exact: Option<u64>) -> Result<Vec<u8>> {
        let b = item;
        let cap = exact.unwrap_or(limit);
        let checked = |data: Vec<u8>, what: &str| match exact {
            Some(declared) if data.len() as u64 != declared => Err(self.err(format!(
                "{b}: {what} holds {} bytes, but byteLength declares {declared}",
                data.len()
            ))),
            _ if data.len() as u64 > limit => Err(self.err(format!(
                "{b}: {what} holds {} bytes, over the limit of {limit} \
                 (LoadOptions::max_file_bytes)",
                data.len()
            ))),
            _ => Ok(data),
        };
        if let Some(rest) = uri.strip_prefix("data:") {
            let Some((header, payload)) = rest.split_once(',') else {
                return Err(self.err(format!("{b}: malformed data URI (no ',')")));
            };
            let data = if header.ends_with(";base64") {
                base64_decode(payload)
                    .map_err(|e| self.err(format!("{b}: bad base64 data URI: {e}")))?
            } else {
                percent_decode(payload)
            };
            return checked(data, "the data URI");
        }
        let relative = match uri_scheme(uri) {
            Some("file") => uri
                .strip_prefix("file://")
                .or_else(|| uri.strip_prefix("file:"))
                .unwrap_or(uri),
            Some(scheme) => {
                return Err(self.err(format!(
                    "{b}: unsupported URI scheme '{scheme}:' in '{uri}'"
                )));
            }
            None => uri,
        };
        let decoded = String::from_utf8(percent_decode(relative))
            .map_err(|_| self.err(format!("{b}: URI '{uri}' is not valid UTF-8")))?;
        let file = self.external_file(b, uri, Path::new(&decoded))?;
        let data = super::read_bounded(&file, cap, "the byteLength or the file size limit")
            .map_err(|e| self.err(format!("cannot read {b} '{uri}': {e}")))?;
        checked(data, &format!("'{uri}'"))
    }

    /// The file an external buffer's URI names, if the loader options allow it: with
    /// [`ExternalFiles::InsideAssetFolder`], a relative path without `..` that resolves
    /// (symlinks followed) to a regular file inside the asset's folder.
    fn external_file(&self, b: &str, uri: &str, path: &Path) -> Result<PathBuf> {
        let refuse = |why: &str| {
            Err(self.err(format!(
                "{b}: external file '{uri}' refused: {why} (the loader's external-file \
                 policy: LoadOptions::external_files, --external-files)"
            )))
        };
        let file = match (self.options.external_files, self.base_dir) {
            (ExternalFiles::Forbidden, _) => return refuse("external files are not allowed"),
            (ExternalFiles::Anywhere, Some(dir)) => dir.join(path),
            (ExternalFiles::Anywhere, None) if path.is_absolute() => path.to_path_buf(),
            (_, None) => {
                return Err(self.err(format!(
                    "{b}: external file '{uri}' but no folder to resolve it in"
                )));
            }
            (ExternalFiles::InsideAssetFolder, Some(dir)) => {
                use std::path::Component;
                if path
                    .components()
                    .any(|c| !matches!(c, Component::Normal(_) | Component::CurDir))
                {
                    return refuse("only relative paths inside the asset's folder are allowed");
                }
                let folder = dir
                    .canonicalize()
                    .map_err(|e| self.err(format!("{b}: the asset's folder: {e}")))?;
                let resolved = folder
                    .join(path)
                    .canonicalize()
                    .map_err(|e| self.err(format!("cannot read {b} '{uri}': {e}")))?;
                if !resolved.starts_with(&folder) {
                    return refuse("it resolves outside the asset's folder");
                }
                resolved
            }
        };
        match std::fs::metadata(&file) {
            Ok(m) if m.is_file() => Ok(file),
            Ok(_) => refuse("not a regular file"),
            Err(e) => Err(self.err(format!("cannot read {b} '{uri}' ({}): {e}", file.display()))),
        }
    }
}

fn local_transform(node: &json::Node) -> DMat4 {
    if let Some(m) = node.matrix {
        return DMat4::from_cols_array(&m.map(f64::from));
    }
    let t = DVec3::from_array(node.translation.unwrap_or([0.0; 3]).map(f64::from));
    let s = DVec3::from_array(node.scale.unwrap_or([1.0; 3]).map(f64::from));
    let r = node
        .rotation
        .map(|q| DQuat::from_array(q.0.map(f64::from)))
        .filter(|q| q.is_finite() && q.length_squared() > 0.0)
        .map_or(DQuat::IDENTITY, DQuat::normalize);
    DMat4::from_scale_rotation_translation(s, r, t)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips() {
        assert_eq!(base64_decode("aGVsbG8=").unwrap(), b"hello");
        assert_eq!(base64_decode("aGVsbG8").unwrap(), b"hello");
        assert_eq!(base64_decode("aGVs\nbG8h").unwrap(), b"hello!");
        assert_eq!(base64_decode("").unwrap(), b"");
        assert!(base64_decode("aGV*").is_err());
        assert!(base64_decode("a").is_err());
        assert!(base64_decode("aG=Vs").is_err());
    }

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("a%20b.bin"), b"a b.bin");
        assert_eq!(percent_decode("100%"), b"100%");
        assert_eq!(percent_decode("%4"), b"%4");
        assert_eq!(percent_decode("%zz"), b"%zz");
    }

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
