//! Where a loaded mesh's triangles came from: the glTF node hierarchy, meshes and materials
//! of the file, kept so that an exporter (`bake`) can write the shaded mesh back with the
//! structure it came in. [`Mesh::triangle_parts`](super::Mesh::triangle_parts) indexes
//! [`SourceScene::parts`].

use glam::DMat4;
use serde_json::Value;

/// The structure of a loaded glTF scene ([`super::gltf::load_gltf_scene`]).
#[derive(Clone, Debug, Default)]
pub struct SourceScene {
    /// The nodes of the loaded scene, each visited once, parents before children.
    pub nodes: Vec<SourceNode>,
    /// Indices into `nodes` of the scene's roots.
    pub roots: Vec<usize>,
    /// One part per loaded primitive of each node instance, in load order.
    pub parts: Vec<SourcePart>,
    /// The file's meshes: name and extras, by file index.
    pub meshes: Vec<SourceMeshInfo>,
    /// The file's materials, textures and samplers as written (JSON), by file index.
    pub materials: Vec<Value>,
    pub textures: Vec<Value>,
    pub samplers: Vec<Value>,
    /// The file's images, their bytes read (so that they can be embedded), by file index.
    pub images: Vec<SourceImage>,
    /// The file's `extensionsUsed` and `extensionsRequired` that materials and textures
    /// may need (`KHR_materials_*`, `KHR_texture_*`, `EXT_texture_*`).
    pub material_extensions: Vec<String>,
    pub required_material_extensions: Vec<String>,
    /// The scene's name and extras, as written.
    pub name: Option<String>,
    pub extras: Option<Value>,
    /// The asset's `copyright` (its licence travels with the baked file).
    pub copyright: Option<String>,
}

/// A node of the loaded scene.
#[derive(Clone, Debug)]
pub struct SourceNode {
    /// The node's JSON as written, less what the exporter does not carry (mesh, skin,
    /// camera, morph weights, extensions and children, which `children` replaces).
    pub json: serde_json::Map<String, Value>,
    /// Indices into [`SourceScene::nodes`].
    pub children: Vec<usize>,
    /// The node's world transform (its ancestors' and its own, composed in f64).
    pub world: DMat4,
}

/// One loaded primitive of one node instance.
#[derive(Clone, Copy, Debug)]
pub struct SourcePart {
    /// The node it hangs from (`None`: a file without nodes, whose meshes load
    /// untransformed).
    pub node: Option<usize>,
    /// The file's mesh and primitive indices.
    pub mesh: usize,
    pub primitive: usize,
    /// The primitive's material (a file index).
    pub material: Option<usize>,
    /// The transform the loader applied to the primitive (the node's world transform, or
    /// the identity for a skinned mesh in its bind pose).
    pub placed: DMat4,
}

/// A mesh's name and extras.
#[derive(Clone, Debug, Default)]
pub struct SourceMeshInfo {
    pub name: Option<String>,
    pub extras: Option<Value>,
}

/// An image of the file.
#[derive(Clone, Debug)]
pub struct SourceImage {
    /// The image's JSON as written, less `uri` and `bufferView` (the bytes replace them).
    pub json: serde_json::Map<String, Value>,
    /// The encoded image (PNG, JPEG, ...); `None` when it could not be read (the loader
    /// warns), and the exporter writes a grey texel instead.
    pub bytes: Option<Vec<u8>>,
}
