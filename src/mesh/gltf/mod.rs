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

mod accessor;
mod buffers;
mod document;
mod nodes;
mod output;
mod primitive;
mod source;

use std::collections::HashMap;
use std::path::Path;
use std::rc::Rc;

use ::gltf::json::{self, Root, Value};

use self::document::{check_extensions, split_glb};
use self::output::Output;
use self::primitive::Primitive;
use super::scene::{SourceNode, SourceScene};
use super::{LoadOptions, Mesh};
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
}
