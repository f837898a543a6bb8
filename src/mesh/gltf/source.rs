//! The [`SourceScene`] an exporter writes the mesh back with: the visited node hierarchy, the
//! meshes' names and extras, the materials, textures, samplers and images (their bytes read
//! under the loader's limits), and the material extensions in use.

use ::gltf::json::Value;

use super::Loader;
use crate::mesh::scene::{SourceImage, SourceMeshInfo, SourceScene};

impl Loader<'_> {
    /// The loaded scene's structure ([`SourceScene`]), once [`Self::load_scene`] ran.
    /// Images that cannot be read are left out with a warning; so is the hierarchy of a
    /// file that reaches a node twice (its parts then stand alone).
    pub(super) fn source_scene(&mut self) -> SourceScene {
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
            copyright: self
                .value
                .get("asset")
                .and_then(|a| a.get("copyright"))
                .and_then(Value::as_str)
                .map(str::to_owned),
        }
    }
}
