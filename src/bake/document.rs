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
use super::resources::{Resources, retain_texture_refs};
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
    /// The look's parameters, written at [`PARAMETERS_POINTER`].
    pub parameters: Value,
    /// The name of what has no name of its own (the node and mesh without a source scene).
    pub name: &'a str,
    /// Where `mesh` came from (its `triangle_parts` index `parts`).
    pub source: Option<&'a SourceScene>,
}

/// Where a baked file keeps the look's parameters (a JSON pointer, RFC 6901, into the glTF
/// JSON): once for the file, however many meshes it has; each mesh's `extras.gabornorm` is
/// `{"parameters": PARAMETERS_POINTER}`.
pub const PARAMETERS_POINTER: &str = "/asset/extras/gabornorm";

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

    // The look's parameters are written once; every mesh points to them.
    let parameters_pointer = json!({ "parameters": PARAMETERS_POINTER });
    let mut b = GlbBuilder::default();
    let mut document = json!({
        "asset": {
            "version": "2.0",
            "generator": concat!("gabornorm ", env!("CARGO_PKG_VERSION")),
            "extras": { "gabornorm": doc.parameters },
        },
        "scene": 0,
    });

    // Images, samplers and textures: the source's, then the baked one.
    let mut resources = Resources::from_source(source)?;
    let baked_texture = doc.texture_png.map(|png| resources.add_baked(png));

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
        let removed = retain_texture_refs(&mut materials[m], &mut |info| {
            let set = info.get("texCoord").and_then(Value::as_u64).unwrap_or(0);
            u32::try_from(set).is_ok_and(|s| sets.contains(&s))
        });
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

    // Meshes (one per home, in the order of their first part; primitives in part order)
    // and nodes. Grouped once: a scene of 10^5 instances has as many homes as parts.
    let mut homes: Vec<(Home, Vec<usize>)> = Vec::new();
    let mut home_index: std::collections::BTreeMap<Home, usize> = Default::default();
    for (p, part) in parts.iter().enumerate() {
        if part.triangles.is_empty() {
            continue;
        }
        let h = *home_index.entry(part.home).or_insert_with(|| {
            homes.push((part.home, Vec::new()));
            homes.len() - 1
        });
        homes[h].1.push(p);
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
    for (home, members) in homes {
        let mut primitives = Vec::new();
        let first_mesh = source.map(|s| s.parts[members[0]].mesh);
        for p in members {
            let part = &mut parts[p];
            let (attributes, indices) = streams.primitive(&mut b, &part.triangles, part.world);
            let mut primitive = json!({ "attributes": attributes, "indices": indices, "mode": 4 });
            if let Some(m) = part_material[p] {
                primitive["material"] = m.into();
            }
            primitives.push(primitive);
            part.triangles = Vec::new();
        }
        let info = first_mesh.and_then(|m| source.and_then(|s| s.meshes.get(m)));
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
            "extras": with_parameters(info.and_then(|i| i.extras.as_ref()), &parameters_pointer),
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
    if let Some(copyright) = source.and_then(|s| s.copyright.as_ref()) {
        document["asset"]["copyright"] = copyright.clone().into();
    }
    document["nodes"] = Value::Array(nodes);
    document["meshes"] = Value::Array(meshes);
    resources.prune(&mut materials);
    document["materials"] = Value::Array(materials);
    resources.write(&mut b, &mut document);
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
