//! The glTF document of a baked mesh: the shaded triangles written back with the structure
//! they came in ([`SourceScene`]: one mesh per node instance, one primitive per source
//! primitive, positions and normals in the node's space under its original transform,
//! materials, textures, names and extras kept), the contrast as `_CONTRAST`, and the baked
//! texture as every material's baseColorTexture (the source's vertex colours, which a
//! viewer would multiply into it, renamed `_SOURCE_COLOR_n`) or, for 16-bit gray data,
//! named from the materials' `extras.gabornorm.noise_texture`. Without a source scene
//! (OBJ, generated meshes) there is one node whose translation and uniform scale are the
//! mesh's local frame, so that coordinates far from the origin keep their f32 precision.

use std::collections::BTreeSet;

use glam::{DMat3, DMat4, DVec3, Vec2, Vec3};
use serde_json::{Map, Value, json};

use super::atlas::Layout;
use super::glb::GlbBuilder;
use super::texture::TextureContent;
use crate::error::{Error, Result};
use crate::mesh::scene::SourceScene;
use crate::mesh::{DIRECTION_ATTRIBUTE, LocalFrame, Mesh};

/// What a baked GLB is made of.
pub struct BakedDocument<'a> {
    /// The shaded mesh, in the local frame `frame`.
    pub mesh: &'a Mesh,
    pub frame: LocalFrame,
    /// The per-vertex contrast of `mesh`.
    pub contrast: &'a [f32],
    /// The contrast map per vertex of `mesh`, when the look has one (written as
    /// `_CONTRAST_MAP`).
    pub contrast_map: Option<&'a [f32]>,
    /// The look's other per-vertex inputs of the exported shaders ([`crate::export`]):
    /// `(name, components, values per vertex of mesh)`, e.g. `_DIRECTION` (the tangent
    /// field's direction, in the local frame, moved into each node's space), `_FREQUENCY_SCALE`,
    /// `_LAYER_CONTRAST`, `_DOMINANCE`.
    pub look_attributes: &'a [(&'static str, usize, Vec<f32>)],
    /// The texture's layout over `mesh`, when a texture was baked.
    pub layout: Option<&'a Layout>,
    /// The baked texture, PNG-encoded.
    pub texture_png: Option<&'a [u8]>,
    /// What `texture_png` holds: LUT colours become the baseColorTexture of the materials
    /// the mesh uses (and the source's `COLOR_n`, which a viewer would multiply into it, are
    /// written as `_SOURCE_COLOR_n`); 16-bit gray data (not colour: glTF reads every
    /// baseColorTexture as sRGB) leaves the base colour as it was and is named from each
    /// such material's `extras.gabornorm.noise_texture`.
    pub texture_content: TextureContent,
    /// The `gabornorm` object of every mesh's `extras`.
    pub parameters: Value,
    /// The name of what has no name of its own (the node and mesh without a source scene).
    pub name: &'a str,
    /// Where `mesh` came from (its `triangle_parts` index `parts`).
    pub source: Option<&'a SourceScene>,
}

/// Where a part's primitive is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Home {
    /// Under the source node visit.
    Node(usize),
    /// Under a new root node in the local frame, one per source mesh (a file without
    /// nodes), or one for a mesh without a source.
    Free(usize),
}

/// A part's triangles and where they go.
struct PartOut {
    home: Home,
    /// The node's world transform (`None`: the local frame).
    world: Option<DMat4>,
    triangles: Vec<usize>,
}

/// The vertex streams of a baked mesh, indexed by layout vertex.
struct Streams<'a> {
    mesh: &'a Mesh,
    frame: LocalFrame,
    contrast: &'a [f32],
    contrast_map: Option<&'a [f32]>,
    look_attributes: &'a [(&'static str, usize, Vec<f32>)],
    layout: Option<&'a Layout>,
    triangles: &'a [[u32; 3]],
    /// The texture coordinate set the baked texture reads, when there is a texture.
    baked_set: Option<u32>,
    /// Whether TEXCOORD_0 holds the source's coordinates next to a generated atlas.
    source_uvs: bool,
    /// Whether the source's `COLOR_n` are written as `_SOURCE_COLOR_n` (the baked texture
    /// is the base colour, which a viewer would multiply by them).
    rename_colours: bool,
}

impl Streams<'_> {
    fn mesh_vertex(&self, v: u32) -> usize {
        self.layout
            .map_or(v as usize, |l| l.xref[v as usize] as usize)
    }

    /// The name a source attribute is written under (`None`: not written). A file baked
    /// before carries its own contrast, which this bake's replaces; with the colours
    /// renamed, a source `_SOURCE_COLOR_n` gives way to the renamed `COLOR_n`.
    fn written_name(&self, name: &str) -> Option<String> {
        if name == "_CONTRAST"
            || name == "_CONTRAST_MAP"
            || self.look_attributes.iter().any(|(n, ..)| *n == name)
        {
            return None;
        }
        if !self.rename_colours {
            return Some(name.to_string());
        }
        if name.starts_with("COLOR_") {
            return Some(format!("_SOURCE_{name}"));
        }
        let shadowed = name
            .strip_prefix("_SOURCE_")
            .is_some_and(|colour| colour.starts_with("COLOR_") && self.has_attribute(colour));
        (!shadowed).then(|| name.to_string())
    }

    fn has_attribute(&self, name: &str) -> bool {
        self.mesh.attributes.iter().any(|a| a.name == name)
    }

    /// The texture coordinate sets of the source kept in the file.
    fn source_sets(&self) -> BTreeSet<u32> {
        let mut sets: BTreeSet<u32> = self
            .mesh
            .attributes
            .iter()
            .filter_map(|a| a.name.strip_prefix("TEXCOORD_")?.parse().ok())
            .collect();
        // TEXCOORD_0 is the source's: next to an atlas, without a texture, or as the layout.
        if self.mesh.uvs.is_some() {
            sets.insert(0);
        }
        sets
    }

    /// One primitive's attributes and indices for `triangles` written in the space of
    /// `world` (or the local frame).
    fn primitive(
        &self,
        b: &mut GlbBuilder,
        triangles: &[usize],
        world: Option<DMat4>,
    ) -> (Map<String, Value>, usize) {
        // A primitive of every triangle keeps the vertex order; a part takes its vertices
        // in the order its triangles first use them.
        let whole = triangles.len() == self.triangles.len();
        let count = self
            .layout
            .map_or(self.mesh.positions.len(), |l| l.uvs.len());
        let mut vertices: Vec<u32> = if whole {
            (0..count as u32).collect()
        } else {
            Vec::new()
        };
        let mut remap: std::collections::HashMap<u32, u32> = std::collections::HashMap::new();
        let flip = world.is_some_and(|w| DMat3::from_mat4(w).determinant() < 0.0);
        let local: Vec<[u32; 3]> = triangles
            .iter()
            .map(|&t| {
                let corners = self.triangles[t].map(|v| {
                    if whole {
                        return v;
                    }
                    *remap.entry(v).or_insert_with(|| {
                        vertices.push(v);
                        vertices.len() as u32 - 1
                    })
                });
                if flip {
                    [corners[0], corners[2], corners[1]]
                } else {
                    corners
                }
            })
            .collect();
        let inverse = world.map(|w| w.inverse());
        let linear_t = world.map(|w| DMat3::from_mat4(w).transpose());
        let mut positions = Vec::with_capacity(vertices.len() * 3);
        let mut normals = Vec::with_capacity(vertices.len() * 3);
        for &v in &vertices {
            let m = self.mesh_vertex(v);
            let (p, n) = (self.mesh.positions[m], self.mesh.normals[m]);
            let (p, n) = match (inverse, linear_t) {
                (Some(inverse), Some(linear_t)) => (
                    inverse.transform_point3(self.frame.to_world(p)).as_vec3(),
                    (linear_t * n.as_dvec3()).normalize_or(DVec3::Z).as_vec3(),
                ),
                _ => (p, n),
            };
            positions.extend(p.to_array());
            normals.extend(n.to_array());
        }
        let mut attributes = Map::new();
        attributes.insert("POSITION".into(), b.floats(&positions, 3, true).into());
        attributes.insert("NORMAL".into(), b.floats(&normals, 3, false).into());
        let flipped = |uv: Vec2| [uv.x, 1.0 - uv.y];
        if let Some(uvs) = &self.mesh.uvs
            && (self.source_uvs || self.layout.is_none())
        {
            let data: Vec<f32> = vertices
                .iter()
                .flat_map(|&v| flipped(uvs[self.mesh_vertex(v)]))
                .collect();
            attributes.insert("TEXCOORD_0".into(), b.floats(&data, 2, false).into());
        }
        if let (Some(set), Some(layout)) = (self.baked_set, self.layout) {
            // The crate's `v`-up coordinates in glTF's `v`-down convention.
            let data: Vec<f32> = vertices
                .iter()
                .flat_map(|&v| flipped(layout.uvs[v as usize]))
                .collect();
            attributes.insert(format!("TEXCOORD_{set}"), b.floats(&data, 2, false).into());
        }
        for attribute in &self.mesh.attributes {
            let Some(name) = self.written_name(&attribute.name) else {
                continue;
            };
            let data: Vec<f32> = vertices
                .iter()
                .flat_map(|&v| attribute.get(self.mesh_vertex(v)).iter().copied())
                .collect();
            attributes.insert(name, b.floats(&data, attribute.components, false).into());
        }
        let contrast: Vec<f32> = vertices
            .iter()
            .map(|&v| self.contrast[self.mesh_vertex(v)])
            .collect();
        attributes.insert("_CONTRAST".into(), b.floats(&contrast, 1, false).into());
        if let Some(map) = self.contrast_map {
            let values: Vec<f32> = vertices.iter().map(|&v| map[self.mesh_vertex(v)]).collect();
            attributes.insert("_CONTRAST_MAP".into(), b.floats(&values, 1, false).into());
        }
        // Directions in the local frame are world directions (the frame only moves and
        // scales uniformly): into the node's space by the inverse of its linear part.
        let to_node = world.map(|w| DMat3::from_mat4(w).inverse());
        for (name, components, values) in self.look_attributes {
            let mut data: Vec<f32> = Vec::with_capacity(vertices.len() * components);
            for &v in &vertices {
                let m = self.mesh_vertex(v) * components;
                let value = &values[m..m + components];
                match (to_node, *name == DIRECTION_ATTRIBUTE) {
                    (Some(to_node), true) => {
                        let d = Vec3::from_slice(value).as_dvec3();
                        data.extend((to_node * d).normalize_or(DVec3::X).as_vec3().to_array());
                    }
                    _ => data.extend_from_slice(value),
                }
            }
            attributes.insert((*name).into(), b.floats(&data, *components, false).into());
        }
        (attributes, b.indices(&local))
    }
}

/// The MIME type of an encoded image, from its first bytes.
fn sniff_mime(bytes: &[u8]) -> Option<&'static str> {
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        Some("image/png")
    } else if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        Some("image/jpeg")
    } else if bytes.len() >= 12 && &bytes[0..4] == b"RIFF" && &bytes[8..12] == b"WEBP" {
        Some("image/webp")
    } else if bytes.starts_with(b"\xABKTX 20\xBB") {
        Some("image/ktx2")
    } else {
        None
    }
}

/// Removes the texture references of `material` that read a texture coordinate set not in
/// `sets` (the loader keeps TEXCOORD_0 only when every primitive has it, and at most eight
/// extra attributes), returning how many it removed.
fn drop_unreadable_textures(value: &mut Value, sets: &BTreeSet<u32>) -> usize {
    let Value::Object(map) = value else {
        return 0;
    };
    let mut removed = 0;
    let keys: Vec<String> = map.keys().cloned().collect();
    for key in keys {
        let is_texture_info =
            key.ends_with("Texture") && map.get(&key).is_some_and(|v| v.get("index").is_some());
        if is_texture_info {
            let set = map[&key]
                .get("texCoord")
                .and_then(Value::as_u64)
                .unwrap_or(0);
            if !u32::try_from(set).is_ok_and(|s| sets.contains(&s)) {
                map.remove(&key);
                removed += 1;
                continue;
            }
        }
        if let Some(inner) = map.get_mut(&key) {
            removed += drop_unreadable_textures(inner, sets);
        }
    }
    removed
}

/// `extras` with the `gabornorm` parameters added (an object stays one; anything else is
/// kept under `source`).
fn with_parameters(extras: Option<&Value>, parameters: &Value) -> Value {
    let mut map = match extras {
        Some(Value::Object(map)) => map.clone(),
        Some(other) => Map::from_iter([("source".to_string(), other.clone())]),
        None => Map::new(),
    };
    map.insert("gabornorm".into(), parameters.clone());
    Value::Object(map)
}

/// Names the baked gray16 texture in `material`'s `extras.gabornorm.noise_texture`
/// (`note: None`: removes a stale one, from a file baked before).
fn set_noise_texture(material: &mut Value, note: Option<Value>) {
    let Some(map) = material.as_object_mut() else {
        return;
    };
    match note {
        Some(note) => {
            let extras = with_parameters(map.get("extras"), &json!({ "noise_texture": note }));
            map.insert("extras".into(), extras);
        }
        None => {
            let Some(extras) = map.get_mut("extras").and_then(Value::as_object_mut) else {
                return;
            };
            if let Some(ours) = extras.get_mut("gabornorm").and_then(Value::as_object_mut) {
                ours.remove("noise_texture");
                if ours.is_empty() {
                    extras.remove("gabornorm");
                }
            }
            if extras.is_empty() {
                map.remove("extras");
            }
        }
    }
}

/// The GLB file of `doc`.
pub fn encode(doc: &BakedDocument<'_>) -> Result<Vec<u8>> {
    let mesh = doc.mesh;
    let triangles = doc.layout.map_or(&mesh.triangles, |l| &l.triangles);
    let generated = doc.layout.is_some_and(|l| l.generated.is_some());
    let source_uvs = generated && mesh.uvs.is_some();
    let baked_set = doc.layout.map(|_| {
        if source_uvs {
            (1..)
                .find(|n| {
                    !mesh
                        .attributes
                        .iter()
                        .any(|a| a.name == format!("TEXCOORD_{n}"))
                })
                .unwrap_or(1)
        } else {
            0
        }
    });
    let base_colour = doc.texture_png.is_some() && doc.texture_content == TextureContent::Lut;
    let streams = Streams {
        mesh,
        frame: doc.frame,
        contrast: doc.contrast,
        contrast_map: doc.contrast_map,
        look_attributes: doc.look_attributes,
        layout: doc.layout,
        triangles,
        baked_set,
        source_uvs,
        rename_colours: base_colour,
    };
    let colours: Vec<&str> = mesh
        .attributes
        .iter()
        .map(|a| a.name.as_str())
        .filter(|name| base_colour && name.starts_with("COLOR_"))
        .collect();
    if !colours.is_empty() {
        log::warn!(
            "vertex colours {} written as _SOURCE_{}: the baked texture is the base colour, \
             which a glTF viewer would multiply by COLOR_n",
            colours.join(", "),
            colours.join(", _SOURCE_")
        );
    }

    // Each part's triangles and home.
    let source = doc.source.filter(|_| {
        mesh.triangle_parts
            .as_ref()
            .is_some_and(|p| p.len() == triangles.len())
    });
    let part_count = source.map_or(1, |s| s.parts.len());
    let mut parts: Vec<PartOut> = (0..part_count)
        .map(|p| {
            let node = source.and_then(|s| s.parts[p].node);
            let world = source
                .zip(node)
                .map(|(s, n)| s.nodes[n].world)
                .filter(|w| w.is_finite() && DMat3::from_mat4(*w).determinant().abs() > 0.0);
            let home = match (node, world) {
                (Some(n), Some(_)) => Home::Node(n),
                _ => Home::Free(source.map_or(0, |s| s.parts[p].mesh)),
            };
            PartOut {
                home,
                world: world.filter(|_| matches!(home, Home::Node(_))),
                triangles: Vec::new(),
            }
        })
        .collect();
    for t in 0..triangles.len() {
        let p = mesh
            .triangle_parts
            .as_ref()
            .filter(|_| source.is_some())
            .map_or(0, |parts| parts[t] as usize);
        parts
            .get_mut(p)
            .ok_or_else(|| Error::param("the source scene does not match the mesh's parts"))?
            .triangles
            .push(t);
    }

    let mut b = GlbBuilder::default();
    let mut document = json!({
        "asset": { "version": "2.0", "generator": concat!("gabornorm ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
    });

    // Images, samplers and textures: the source's, then the baked one.
    let mut images: Vec<Value> = Vec::new();
    let mut samplers: Vec<Value> = source.map_or_else(Vec::new, |s| s.samplers.clone());
    let mut textures: Vec<Value> = source.map_or_else(Vec::new, |s| s.textures.clone());
    for image in source.map_or(&[][..], |s| &s.images) {
        let mut json = image.json.clone();
        match image.bytes.as_deref() {
            Some(bytes) if sniff_mime(bytes).is_some() || json.contains_key("mimeType") => {
                if !json.contains_key("mimeType") {
                    json.insert("mimeType".into(), sniff_mime(bytes).into());
                }
                json.insert("bufferView".into(), b.image(bytes).into());
            }
            unreadable => {
                // The loader warned about bytes it could not read; these it read but
                // cannot name the type of, which a GLB's embedded image must have.
                if unreadable.is_some() {
                    log::warn!(
                        "image {}: unknown image format and no mimeType; a grey texel stands in",
                        images.len()
                    );
                }
                json.insert("mimeType".into(), "image/png".into());
                json.insert("bufferView".into(), b.image(&grey_png()?).into());
            }
        }
        images.push(Value::Object(json));
    }
    let baked_texture = match doc.texture_png {
        Some(png) => {
            images.push(json!({
                "bufferView": b.image(png),
                "mimeType": "image/png",
                "name": "gabornorm noise",
            }));
            // Linear filtering with mipmaps; clamped, since the layout lies inside [0, 1].
            samplers.push(json!({
                "magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33071,
            }));
            textures.push(json!({ "source": images.len() - 1, "sampler": samplers.len() - 1 }));
            Some(textures.len() - 1)
        }
        None => None,
    };

    // Materials: the source's, the ones the parts use given the baked texture; a default one
    // for parts without.
    let mut materials: Vec<Value> = source.map_or_else(Vec::new, |s| s.materials.clone());
    let sets = streams.source_sets();
    let bake_into = |material: &mut Value| {
        if let (Some(texture), Some(set)) = (baked_texture, baked_set) {
            if !material.is_object() {
                *material = json!({});
            }
            if !base_colour {
                // 16-bit gray data: glTF reads a baseColorTexture as sRGB colour, and has no
                // other slot for data, so the material names it in its extras.
                let note = json!({
                    "index": texture,
                    "texCoord": set,
                    "content": "gray16",
                    "colour_space": "linear data: the LUT coordinate \
                                     clamp(0.5 + target_contrast n, 0, 1), not sRGB colour",
                });
                set_noise_texture(material, Some(note));
                return;
            }
            set_noise_texture(material, None);
            let pbr = &mut material["pbrMetallicRoughness"];
            if !pbr.is_object() {
                *pbr = json!({});
            }
            pbr["baseColorTexture"] = json!({ "index": texture, "texCoord": set });
            if let Some(map) = pbr.as_object_mut() {
                map.remove("baseColorFactor");
            }
            // A viewer with the legacy specular-glossiness extension would show its diffuse
            // colour instead.
            if let Some(ext) = material
                .get_mut("extensions")
                .and_then(Value::as_object_mut)
            {
                ext.remove("KHR_materials_pbrSpecularGlossiness");
            }
        }
    };
    let mut default_material = None;
    let mut part_material: Vec<Option<usize>> = Vec::with_capacity(parts.len());
    let used: BTreeSet<usize> = (0..parts.len())
        .filter(|&p| !parts[p].triangles.is_empty())
        .filter_map(|p| source.and_then(|s| s.parts[p].material))
        .filter(|&m| m < materials.len())
        .collect();
    for &m in &used {
        let removed = drop_unreadable_textures(&mut materials[m], &sets);
        if removed > 0 {
            log::warn!(
                "material {m}: {removed} texture(s) read texture coordinates that are not kept; \
                 dropped"
            );
        }
        bake_into(&mut materials[m]);
    }
    for p in 0..parts.len() {
        let material = source
            .and_then(|s| s.parts[p].material)
            .filter(|m| used.contains(m));
        part_material.push(material.or_else(|| {
            Some(*default_material.get_or_insert_with(|| {
                let mut material = json!({
                    "name": "gabornorm noise",
                    "pbrMetallicRoughness": { "metallicFactor": 0.0, "roughnessFactor": 1.0 },
                });
                bake_into(&mut material);
                materials.push(material);
                materials.len() - 1
            }))
        }));
    }

    // Meshes (one per home, primitives in part order) and nodes.
    let mut homes: Vec<Home> = Vec::new();
    for part in &parts {
        if !part.triangles.is_empty() && !homes.contains(&part.home) {
            homes.push(part.home);
        }
    }
    let mut meshes = Vec::new();
    let mut nodes: Vec<Value> = source.map_or_else(Vec::new, |s| {
        s.nodes
            .iter()
            .map(|n| {
                let mut json = n.json.clone();
                if !n.children.is_empty() {
                    json.insert("children".into(), json!(n.children));
                }
                Value::Object(json)
            })
            .collect()
    });
    let mut roots: Vec<usize> = source.map_or_else(Vec::new, |s| s.roots.clone());
    for home in homes {
        let mut primitives = Vec::new();
        let mut first_mesh = None;
        for (p, part) in parts.iter_mut().enumerate().filter(|(_, x)| x.home == home) {
            if part.triangles.is_empty() {
                continue;
            }
            first_mesh.get_or_insert(source.map(|s| s.parts[p].mesh));
            let (attributes, indices) = streams.primitive(&mut b, &part.triangles, part.world);
            let mut primitive = json!({ "attributes": attributes, "indices": indices, "mode": 4 });
            if let Some(m) = part_material[p] {
                primitive["material"] = m.into();
            }
            primitives.push(primitive);
            part.triangles = Vec::new();
        }
        let info = first_mesh
            .flatten()
            .and_then(|m| source.and_then(|s| s.meshes.get(m)));
        let node_name = match home {
            Home::Node(n) => source
                .and_then(|s| s.nodes[n].json.get("name"))
                .and_then(Value::as_str),
            Home::Free(_) => None,
        };
        // The source mesh's name, else its node's; a mesh without a source is `doc.name`.
        let name = info
            .and_then(|i| i.name.as_deref())
            .or(node_name)
            .or(source.is_none().then_some(doc.name));
        let mut mesh_json = json!({
            "primitives": primitives,
            "extras": with_parameters(info.and_then(|i| i.extras.as_ref()), &doc.parameters),
        });
        if let Some(name) = name {
            mesh_json["name"] = name.into();
        }
        meshes.push(mesh_json);
        let mesh_index = meshes.len() - 1;
        match home {
            Home::Node(n) => nodes[n]["mesh"] = mesh_index.into(),
            Home::Free(_) => {
                let mut node = json!({
                    "mesh": mesh_index,
                    "translation": doc.frame.centre.to_array(),
                    "scale": vec![doc.frame.scale; 3],
                });
                if let Some(name) = name {
                    node["name"] = name.into();
                }
                nodes.push(node);
                roots.push(nodes.len() - 1);
            }
        }
    }

    let mut scene = json!({ "nodes": roots });
    if let Some(name) = source.and_then(|s| s.name.as_ref()) {
        scene["name"] = name.clone().into();
    }
    if let Some(extras) = source.and_then(|s| s.extras.as_ref()) {
        scene["extras"] = extras.clone();
    }
    document["scenes"] = json!([scene]);
    document["nodes"] = Value::Array(nodes);
    document["meshes"] = Value::Array(meshes);
    document["materials"] = Value::Array(materials);
    if !images.is_empty() {
        document["images"] = Value::Array(images);
        document["samplers"] = Value::Array(samplers);
        document["textures"] = Value::Array(textures);
    } else if !textures.is_empty() {
        document["textures"] = Value::Array(textures);
        document["samplers"] = Value::Array(samplers);
    }
    if let Some(source) = source {
        // The material extensions the written materials and textures still name.
        let written = format!("{}{}", document["materials"], document["textures"]);
        let named = |e: &&String| written.contains(&format!("\"{e}\""));
        let used: Vec<&String> = source.material_extensions.iter().filter(named).collect();
        let required: Vec<&String> = source
            .required_material_extensions
            .iter()
            .filter(named)
            .collect();
        if !used.is_empty() {
            document["extensionsUsed"] = json!(used);
        }
        if !required.is_empty() {
            document["extensionsRequired"] = json!(required);
        }
    }
    b.finish(document)
}

/// A 1 x 1 mid-grey PNG, for a source image that could not be read.
fn grey_png() -> Result<Vec<u8>> {
    let mut png = Vec::new();
    image::RgbImage::from_pixel(1, 1, image::Rgb([128, 128, 128]))
        .write_with_encoder(image::codecs::png::PngEncoder::new(&mut png))
        .map_err(|e| Error::param(format!("cannot encode a placeholder image: {e}")))?;
    Ok(png)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texture_references_to_missing_sets_are_dropped() {
        let mut material = json!({
            "normalTexture": { "index": 0, "texCoord": 1 },
            "occlusionTexture": { "index": 1 },
            "extensions": { "KHR_materials_clearcoat": { "clearcoatTexture": { "index": 2, "texCoord": 3 } } },
        });
        let sets = BTreeSet::from([0]);
        assert_eq!(drop_unreadable_textures(&mut material, &sets), 2);
        assert!(material.get("normalTexture").is_none());
        assert!(material.get("occlusionTexture").is_some());
        assert!(
            material["extensions"]["KHR_materials_clearcoat"]
                .get("clearcoatTexture")
                .is_none()
        );
    }

    #[test]
    fn image_types_are_recognised() {
        assert_eq!(sniff_mime(&grey_png().unwrap()), Some("image/png"));
        assert_eq!(sniff_mime(&[0xFF, 0xD8, 0xFF, 0xE0]), Some("image/jpeg"));
        assert_eq!(sniff_mime(b"GIF89a"), None);
    }
}
