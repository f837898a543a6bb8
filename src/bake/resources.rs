//! The images, textures and samplers a baked file carries: the source's that are still
//! used, then the baked texture. Every image is embedded with the MIME type of what its
//! bytes are (a PNG or JPEG whose header reads, or a WebP/KTX2 an extension names); what
//! cannot be read becomes a grey texel. References to textures, images or samplers that do
//! not exist are dropped with a warning, and so is what no written material uses: a re-bake
//! replaces the previous baked texture and the base-colour image it took the place of,
//! instead of carrying them along unused.

use std::collections::BTreeSet;

use serde_json::{Map, Value, json};

use super::glb::GlbBuilder;
use crate::error::{Error, Result};
use crate::mesh::scene::SourceScene;

/// The extensions whose object in a texture names an image by `source` (an alternative to
/// the texture's own `source`).
const IMAGE_EXTENSIONS: [&str; 3] = ["KHR_texture_basisu", "EXT_texture_webp", "EXT_texture_avif"];

/// An image to embed: its JSON less `bufferView` and `uri`, and its bytes.
struct Image {
    json: Map<String, Value>,
    bytes: Vec<u8>,
}

/// The images, textures and samplers of the document being written.
pub(super) struct Resources {
    images: Vec<Image>,
    textures: Vec<Value>,
    samplers: Vec<Value>,
}

impl Resources {
    /// The source's images (checked: see [`embeddable`]), textures and samplers.
    pub(super) fn from_source(source: Option<&SourceScene>) -> Result<Resources> {
        let mut images = Vec::new();
        for (i, image) in source.map_or(&[][..], |s| &s.images).iter().enumerate() {
            let mut json = image.json.clone();
            let declared = json.get("mimeType").and_then(Value::as_str);
            let bytes = match image.bytes.as_deref().map(|b| (b, embeddable(b, declared))) {
                Some((bytes, Some(mime))) => {
                    if declared.is_some_and(|d| d != mime) {
                        log::warn!(
                            "image {i}: its bytes are {mime}, not the {:?} it declares; written as {mime}",
                            declared.unwrap_or_default()
                        );
                    }
                    json.insert("mimeType".into(), mime.into());
                    bytes.to_vec()
                }
                unreadable => {
                    // The loader warned about bytes it could not read; these it read but
                    // no viewer could decode.
                    if unreadable.is_some() {
                        log::warn!(
                            "image {i}: not a readable PNG or JPEG (nor a WebP or KTX2 that its \
                             mimeType names); a grey texel stands in"
                        );
                    }
                    json.insert("mimeType".into(), "image/png".into());
                    grey_png()?
                }
            };
            images.push(Image { json, bytes });
        }
        Ok(Resources {
            images,
            textures: source.map_or_else(Vec::new, |s| s.textures.clone()),
            samplers: source.map_or_else(Vec::new, |s| s.samplers.clone()),
        })
    }

    /// Adds the baked texture (a PNG; linear filtering with mipmaps, clamped since the
    /// layout lies inside `[0, 1]`) and returns its texture index.
    pub(super) fn add_baked(&mut self, png: &[u8]) -> usize {
        self.images.push(Image {
            json: Map::from_iter([
                ("mimeType".to_string(), json!("image/png")),
                ("name".to_string(), json!("gabornorm noise")),
            ]),
            bytes: png.to_vec(),
        });
        self.samplers.push(json!({
            "magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33071,
        }));
        self.textures.push(json!({
            "source": self.images.len() - 1,
            "sampler": self.samplers.len() - 1,
        }));
        self.textures.len() - 1
    }

    /// Drops the references of `materials` to textures that do not exist (or whose image
    /// does not), then the textures, images and samplers nothing refers to, renumbering the
    /// references that remain.
    pub(super) fn prune(&mut self, materials: &mut [Value]) {
        // Textures: a missing sampler is dropped (the default applies), a missing image
        // makes the texture unusable.
        let image_count = self.images.len();
        let sampler_count = self.samplers.len();
        let usable: Vec<bool> = self
            .textures
            .iter_mut()
            .enumerate()
            .map(|(t, texture)| {
                let Some(map) = texture.as_object_mut() else {
                    return false;
                };
                if map
                    .get("sampler")
                    .is_some_and(|s| !index_below(s, sampler_count))
                {
                    log::warn!("texture {t}: its sampler does not exist; dropped");
                    map.remove("sampler");
                }
                let mut has_source = false;
                if let Some(source) = map.get("source") {
                    has_source = index_below(source, image_count);
                    if !has_source {
                        map.remove("source");
                    }
                }
                for (_, ext) in image_extensions_mut(map) {
                    has_source |= ext
                        .get("source")
                        .is_some_and(|s| index_below(s, image_count));
                }
                if !has_source {
                    log::warn!("texture {t}: it names no image that exists");
                }
                has_source
            })
            .collect();
        let mut used_textures = BTreeSet::new();
        for (m, material) in materials.iter_mut().enumerate() {
            let dropped = retain_texture_refs(material, &mut |info| {
                let keep = info
                    .get("index")
                    .and_then(Value::as_u64)
                    .and_then(|i| usable.get(i as usize).copied())
                    .unwrap_or(false);
                if keep {
                    used_textures.insert(info["index"].as_u64().unwrap_or(0) as usize);
                }
                keep
            });
            if dropped > 0 {
                log::warn!("material {m}: {dropped} reference(s) to a missing texture dropped");
            }
            if let Some(index) = noise_texture_index(material) {
                used_textures.insert(index);
            }
        }
        let texture_map = renumbering(self.textures.len(), &used_textures);
        for material in materials.iter_mut() {
            retain_texture_refs(material, &mut |info| {
                renumber(info, "index", &texture_map);
                true
            });
            if let Some(note) = noise_texture_note(material) {
                renumber(note, "index", &texture_map);
            }
        }
        self.textures = keep(std::mem::take(&mut self.textures), &used_textures);

        let (mut used_images, mut used_samplers) = (BTreeSet::new(), BTreeSet::new());
        for texture in self.textures.iter_mut().filter_map(Value::as_object_mut) {
            let mut sources = Vec::new();
            sources.extend(texture.get("source").and_then(Value::as_u64));
            for (_, ext) in image_extensions_mut(texture) {
                sources.extend(ext.get("source").and_then(Value::as_u64));
            }
            used_images.extend(sources.into_iter().map(|i| i as usize));
            used_samplers.extend(
                texture
                    .get("sampler")
                    .and_then(Value::as_u64)
                    .map(|s| s as usize),
            );
        }
        let image_map = renumbering(self.images.len(), &used_images);
        let sampler_map = renumbering(self.samplers.len(), &used_samplers);
        for texture in self.textures.iter_mut().filter_map(Value::as_object_mut) {
            renumber(texture, "source", &image_map);
            renumber(texture, "sampler", &sampler_map);
            for (_, ext) in image_extensions_mut(texture) {
                renumber(ext, "source", &image_map);
            }
        }
        self.images = keep(std::mem::take(&mut self.images), &used_images);
        self.samplers = keep(std::mem::take(&mut self.samplers), &used_samplers);
    }

    /// Embeds the images in the binary chunk and sets the document's `images`, `samplers`
    /// and `textures` (left out when empty).
    pub(super) fn write(self, b: &mut GlbBuilder, document: &mut Value) {
        let images: Vec<Value> = self
            .images
            .into_iter()
            .map(|image| {
                let mut json = image.json;
                json.insert("bufferView".into(), b.image(&image.bytes).into());
                Value::Object(json)
            })
            .collect();
        for (key, list) in [
            ("images", images),
            ("samplers", self.samplers),
            ("textures", self.textures),
        ] {
            if !list.is_empty() {
                document[key] = Value::Array(list);
            }
        }
    }
}

/// The MIME type `bytes` are embedded under, `None` when no viewer could read them: a PNG
/// or JPEG whose header decodes (whatever `declared` says), or a WebP or KTX2 image that
/// `declared` names (read through an extension; its header is not checked here).
fn embeddable(bytes: &[u8], declared: Option<&str>) -> Option<&'static str> {
    let mime = sniff_mime(bytes)?;
    let format = match mime {
        "image/png" => image::ImageFormat::Png,
        "image/jpeg" => image::ImageFormat::Jpeg,
        other => return (declared == Some(other)).then_some(other),
    };
    let reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
    reader.into_dimensions().ok().map(|_| mime)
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

/// Keeps the texture-info objects (a key ending in `Texture` whose value has an `index`)
/// anywhere in `value` for which `keep` holds, returning how many it removed.
pub(super) fn retain_texture_refs(
    value: &mut Value,
    keep: &mut dyn FnMut(&mut Map<String, Value>) -> bool,
) -> usize {
    let Value::Object(map) = value else {
        return 0;
    };
    let mut removed = 0;
    let keys: Vec<String> = map.keys().cloned().collect();
    for key in keys {
        let info = map
            .get_mut(&key)
            .and_then(Value::as_object_mut)
            .filter(|info| key.ends_with("Texture") && info.contains_key("index"));
        match info.map(&mut *keep) {
            Some(false) => {
                map.remove(&key);
                removed += 1;
            }
            Some(true) => {}
            None => {
                if let Some(inner) = map.get_mut(&key) {
                    removed += retain_texture_refs(inner, keep);
                }
            }
        }
    }
    removed
}

/// The `extras.gabornorm.noise_texture` note of a material (the baked gray16 texture).
fn noise_texture_note(material: &mut Value) -> Option<&mut Map<String, Value>> {
    material
        .get_mut("extras")?
        .get_mut("gabornorm")?
        .get_mut("noise_texture")?
        .as_object_mut()
}

fn noise_texture_index(material: &mut Value) -> Option<usize> {
    let index = noise_texture_note(material)?.get("index")?.as_u64()?;
    usize::try_from(index).ok()
}

/// The objects of a texture's extensions that name an image by `source`.
fn image_extensions_mut(
    texture: &mut Map<String, Value>,
) -> impl Iterator<Item = (&String, &mut Map<String, Value>)> {
    texture
        .get_mut("extensions")
        .and_then(Value::as_object_mut)
        .into_iter()
        .flat_map(|exts| exts.iter_mut())
        .filter(|(name, _)| IMAGE_EXTENSIONS.contains(&name.as_str()))
        .filter_map(|(name, ext)| Some((name, ext.as_object_mut()?)))
}

fn index_below(value: &Value, count: usize) -> bool {
    value.as_u64().is_some_and(|i| (i as usize) < count)
}

/// New indices of the kept items (`None`: dropped), for items `0..count`.
fn renumbering(count: usize, kept: &BTreeSet<usize>) -> Vec<Option<usize>> {
    let mut next = 0;
    (0..count)
        .map(|i| {
            kept.contains(&i).then(|| {
                next += 1;
                next - 1
            })
        })
        .collect()
}

/// Renumbers `map[key]` by `map` of new indices (a dropped or invalid one is removed).
fn renumber(map: &mut Map<String, Value>, key: &str, new: &[Option<usize>]) {
    let Some(old) = map.get(key).and_then(Value::as_u64) else {
        return;
    };
    match new.get(old as usize).copied().flatten() {
        Some(index) => {
            map.insert(key.into(), index.into());
        }
        None => {
            map.remove(key);
        }
    }
}

fn keep<T>(items: Vec<T>, kept: &BTreeSet<usize>) -> Vec<T> {
    items
        .into_iter()
        .enumerate()
        .filter(|(i, _)| kept.contains(i))
        .map(|(_, item)| item)
        .collect()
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
    fn image_types_are_recognised_and_checked() {
        let png = grey_png().unwrap();
        assert_eq!(sniff_mime(&png), Some("image/png"));
        assert_eq!(embeddable(&png, Some("image/gif")), Some("image/png"));
        assert_eq!(sniff_mime(&[0xFF, 0xD8, 0xFF, 0xE0]), Some("image/jpeg"));
        // A JPEG signature followed by garbage does not decode.
        assert_eq!(
            embeddable(&[0xFF, 0xD8, 0xFF, 0xE0, 1, 2, 3, 4], None),
            None
        );
        assert_eq!(sniff_mime(b"GIF89a"), None);
        let webp = b"RIFF\0\0\0\0WEBPVP8 ";
        assert_eq!(embeddable(webp, Some("image/webp")), Some("image/webp"));
        assert_eq!(embeddable(webp, None), None);
    }

    /// A material naming a texture that does not exist loses the reference; a texture
    /// naming a missing image is unusable; unused textures, images and samplers go, and
    /// the rest are renumbered.
    #[test]
    fn dangling_and_unused_resources_are_dropped_and_renumbered() {
        let png = grey_png().unwrap();
        let image = |name: &str| Image {
            json: Map::from_iter([("name".to_string(), json!(name))]),
            bytes: png.clone(),
        };
        let mut resources = Resources {
            images: vec![image("unused"), image("kept")],
            textures: vec![
                json!({ "source": 0 }),
                json!({ "source": 1, "sampler": 1 }),
                json!({ "source": 7 }),
            ],
            samplers: vec![json!({ "wrapS": 10497 }), json!({ "wrapS": 33071 })],
        };
        let mut materials = vec![json!({
            "pbrMetallicRoughness": { "baseColorTexture": { "index": 1 } },
            "normalTexture": { "index": 9 },
            "occlusionTexture": { "index": 2 },
        })];
        resources.prune(&mut materials);
        assert_eq!(
            materials[0],
            json!({ "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 } } })
        );
        assert_eq!(
            resources.textures,
            vec![json!({ "source": 0, "sampler": 0 })]
        );
        assert_eq!(resources.images.len(), 1);
        assert_eq!(resources.images[0].json["name"], "kept");
        assert_eq!(resources.samplers, vec![json!({ "wrapS": 33071 })]);
    }

    #[test]
    fn texture_references_to_missing_sets_are_dropped() {
        let mut material = json!({
            "normalTexture": { "index": 0, "texCoord": 1 },
            "occlusionTexture": { "index": 1 },
            "extensions": { "KHR_materials_clearcoat": { "clearcoatTexture": { "index": 2, "texCoord": 3 } } },
        });
        let sets = BTreeSet::from([0u64]);
        let removed = retain_texture_refs(&mut material, &mut |info| {
            sets.contains(&info.get("texCoord").and_then(Value::as_u64).unwrap_or(0))
        });
        assert_eq!(removed, 2);
        assert!(material.get("normalTexture").is_none());
        assert!(material.get("occlusionTexture").is_some());
        assert!(
            material["extensions"]["KHR_materials_clearcoat"]
                .get("clearcoatTexture")
                .is_none()
        );
    }
}
