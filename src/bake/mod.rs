//! Baking: the normalized noise taken out of gabornorm as a glTF 2.0 binary another
//! renderer opens. The per-vertex contrast `C = sqrt(V)` travels as the custom vertex
//! attribute `_CONTRAST` (with the noise parameters in every mesh's `extras`, for a shader
//! that re-evaluates the noise), and the normalized noise through the LUT as the
//! baseColorTexture of the materials (or its LUT coordinate as 16-bit gray data, named
//! from the materials' `extras.gabornorm.noise_texture`), baked in the mesh's UV layout or
//! an automatic atlas ([`atlas`]) on the CPU ([`texture`]) or, for the texels inside triangles, on the GPU
//! ([`bake_with`], as the application's `backend::bake_job` does). A glTF input is written back with its
//! structure ([`document`]: nodes, one mesh per instance, materials, names, extras).
//! [`bake`] takes a [`PreparedMesh`] (subdivided, contrast computed) and returns the file's
//! bytes; [`read_baked`] reads the mesh, `_CONTRAST` and the texture back.

pub mod atlas;
pub mod document;
pub mod glb;
mod resources;
pub mod texture;

use std::path::Path;

use serde_json::{Value, json};

use crate::error::{Error, Result};
use crate::mesh::scene::SourceScene;
use crate::pipeline::{JobSettings, PreparedMesh};

/// Largest texture side a bake accepts.
pub const MAX_TEXTURE_SIDE: u32 = 8192;

/// What to bake besides the per-vertex contrast.
#[derive(Clone, Debug, Default)]
pub struct BakeSettings {
    /// Side of the baked texture in texels (`None`: no texture, the contrast attribute
    /// and the parameters only).
    pub texture: Option<u32>,
    /// The mesh's name in the file.
    pub name: String,
    /// When the texture's layout is generated.
    pub atlas: atlas::AtlasPolicy,
    /// What the texture holds.
    pub content: texture::TextureContent,
    /// Extra entries for the `gabornorm` object in the mesh's `extras` (e.g. the LUT's
    /// name, which a [`JobSettings`] does not keep).
    pub extras: serde_json::Map<String, Value>,
    /// The structure the mesh was loaded with ([`crate::mesh::load_gltf_scene`]): its node
    /// hierarchy, names, materials and extras are written back. `None`: one node.
    pub source: Option<std::sync::Arc<SourceScene>>,
}

/// A baked file and what went into it.
pub struct Baked {
    /// The GLB file.
    pub glb: Vec<u8>,
    /// The texture, when one was baked.
    pub texture: Option<texture::BakedTexture>,
    /// Its layout (the mesh's own UVs, or a generated atlas with duplicated seam vertices).
    pub layout: Option<atlas::Layout>,
    /// Seconds the atlas took (0 without one).
    pub atlas_seconds: f64,
}

/// The noise parameters a shader needs to re-evaluate the normalized noise on the baked
/// mesh, in the node's local coordinates (the POSITION attribute).
pub fn parameters(prepared: &PreparedMesh, job: &JobSettings) -> Value {
    let noise = &job.noise;
    let local_frequency = prepared.frequency as f64 * prepared.frame.scale;
    json!({
        "generator": concat!("gabornorm ", env!("CARGO_PKG_VERSION")),
        "space": "the noise is evaluated at x = (world - noise_centre) / noise_scale, where \
                  world = the node's world matrix * POSITION, and with the world normal; \
                  frequency is in these units, frequency_world in the file's",
        "noise_centre": prepared.frame.centre.to_array(),
        "noise_scale": prepared.frame.scale,
        "shading": "unit = noise(x, normal) / max(_CONTRAST, min_contrast * sigma), times \
                    _CONTRAST_MAP when the file has it; \
                    LUT coordinate = clamp(0.5 + target_contrast * unit, 0, 1)",
        "spectrum": format!("{:?}", noise.spectrum),
        "frequency": local_frequency,
        "frequency_world": prepared.frequency,
        "orientation_deg": noise.orientation_deg,
        "lobe_width": noise.relative_width,
        "impulses_per_kernel": noise.impulses.impulses_per_kernel,
        "impulse_count": format!("{:?}", noise.impulses.count),
        "weights": format!("{:?}", noise.impulses.weights),
        "seed": noise.impulses.seed,
        "sigma": prepared.shaded.sigma,
        "stationarity": prepared.contrast.stationarity,
        "stationarity_wavelengths": job.stationarity_wavelengths,
        "estimator": format!("{:?}", job.estimator),
        "window": format!("{:?}", job.window),
        "passes": job.iterations,
        "target_contrast": job.tone.target_contrast,
        "output": format!("{:?}", job.tone.output),
        "min_contrast": job.tone.min_contrast,
        "subdivided_triangles": prepared.added_triangles,
    })
}

/// Memory a bake's document takes per primitive written (its JSON values, the source
/// node's and the accessors'), measured: 7 KB per instance on a scene of 10^5 instances of
/// one quad, taken as 8.
const DOCUMENT_BYTES_PER_PRIMITIVE: u64 = 8 << 10;
/// The file's JSON per primitive (mesh, node, accessors), measured at 0.6 KB, taken as 1.
const FILE_BYTES_PER_PRIMITIVE: u64 = 1 << 10;

/// A bake's cost, estimated before any work ([`estimate`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BakeEstimate {
    /// Bytes the bake allocates beyond the prepared mesh.
    pub memory: u64,
    /// Bytes of the GLB file.
    pub file: u64,
}

/// What a bake of `prepared` will allocate beyond it, and the size of the file: its vertex
/// streams (held as views, then in the file), one document entry per primitive, and the
/// texture.
pub fn estimate(prepared: &PreparedMesh, settings: &BakeSettings) -> BakeEstimate {
    let mesh = &prepared.shaded.mesh;
    let primitives = settings.source.as_ref().map_or(1, |s| s.parts.len()) as u64;
    // POSITION, NORMAL, _CONTRAST, two texture coordinate sets, the source's attributes.
    let floats_per_vertex =
        3 + 3 + 1 + 4 + mesh.attributes.iter().map(|a| a.components).sum::<usize>() as u64;
    let streams =
        mesh.positions.len() as u64 * floats_per_vertex * 4 + mesh.triangles.len() as u64 * 12;
    let texture = settings
        .texture
        .map_or(0, |side| u64::from(side).pow(2) * 4);
    let file = streams + primitives * FILE_BYTES_PER_PRIMITIVE + texture;
    BakeEstimate {
        memory: 2 * file + primitives * DOCUMENT_BYTES_PER_PRIMITIVE,
        file,
    }
}

/// Shades the texel centres inside a layout's triangles in a texture of the given side
/// (`None` elsewhere), e.g. the GPU's texture-space rasterization
/// (`gpu::GpuRenderer::bake_texels`, through the application's `backend::bake_job`).
pub type TexelShader<'a> = &'a dyn Fn(&atlas::Layout, u32) -> Result<Vec<Option<[u8; 3]>>>;

/// Bakes `prepared` (its vertex contrast computed) with the look of `job`, every texel on
/// the CPU.
pub fn bake(prepared: &PreparedMesh, job: &JobSettings, settings: &BakeSettings) -> Result<Baked> {
    bake_with(prepared, job, settings, None)
}

/// [`bake`] with the texels inside the triangles shaded by `inside` (the CPU shades the
/// border texels and fills the gutters).
pub fn bake_with(
    prepared: &PreparedMesh,
    job: &JobSettings,
    settings: &BakeSettings,
    inside: Option<TexelShader<'_>>,
) -> Result<Baked> {
    let shaded = &prepared.shaded;
    let mesh = &shaded.mesh;
    let contrast = shaded
        .vertex_contrast
        .as_deref()
        .ok_or_else(|| Error::param("the vertex contrast must be computed before baking"))?;
    let BakeEstimate { memory, file } = estimate(prepared, settings);
    if file > u64::from(u32::MAX) {
        return Err(Error::too_large(
            format!(
                "the baked file would take about {:.1} GiB, more than a GLB can hold (4 GiB)",
                file as f64 / (1u64 << 30) as f64
            ),
            Vec::new(),
        ));
    }
    crate::budget::check("the baked file", memory, Vec::new)?;
    let mut atlas_seconds = 0.0;
    let (texture, layout) = match settings.texture {
        None => (None, None),
        Some(side) => {
            if !(1..=MAX_TEXTURE_SIDE).contains(&side) {
                return Err(Error::param(format!(
                    "the texture side must be in 1..={MAX_TEXTURE_SIDE}, got {side}"
                )));
            }
            let start = std::time::Instant::now();
            let layout = atlas::layout(mesh, side, settings.atlas)?;
            if layout.generated.is_some() {
                atlas_seconds = start.elapsed().as_secs_f64();
            }
            // The GPU shades LUT colours; 16-bit values come from the CPU.
            let given = inside
                .filter(|_| settings.content == texture::TextureContent::Lut)
                .map(|shade| shade(&layout, side))
                .transpose()?;
            let look = texture::TexelLook {
                lut: &job.lut,
                tone: &job.tone,
                content: settings.content,
                filter: job.render.filter,
            };
            let texture = texture::bake_over(shaded, &layout, side, &look, given.as_deref())?;
            (Some(texture), Some(layout))
        }
    };
    let png = match &texture {
        Some(t) => {
            let mut png = Vec::new();
            t.to_file_image()
                .write_with_encoder(image::codecs::png::PngEncoder::new(&mut png))
                .map_err(|e| Error::param(format!("cannot encode the texture: {e}")))?;
            Some(png)
        }
        None => None,
    };
    let mut parameters = parameters(prepared, job);
    if let Value::Object(map) = &mut parameters {
        map.extend(settings.extras.clone());
    }
    let glb = document::encode(&document::BakedDocument {
        mesh,
        frame: prepared.frame,
        contrast,
        contrast_map: shaded.contrast_map.as_deref(),
        look_attributes: &look_attributes(shaded),
        layout: layout.as_ref(),
        texture_png: png.as_deref(),
        texture_content: settings.content,
        parameters,
        name: &settings.name,
        source: settings.source.as_deref(),
    })?;
    Ok(Baked {
        glb,
        texture,
        layout,
        atlas_seconds,
    })
}

/// The per-vertex inputs of the exported shaders ([`crate::export::ATTRIBUTES`]) beyond
/// `_CONTRAST` and `_CONTRAST_MAP` that the look of `shaded` uses: the tangent field's
/// direction for tangent-frame spectra (so that a re-render or another engine sees the frame
/// the noise used), the frequency scale, the other layers' contrasts and the dominance.
fn look_attributes(shaded: &crate::shading::ShadedMesh) -> Vec<(&'static str, usize, Vec<f32>)> {
    let mesh = &shaded.mesh;
    let count = mesh.positions.len();
    let mut out = Vec::new();
    if shaded.uses_tangent_field() {
        let directions = (0..count)
            .flat_map(|i| shaded.tangents.at_vertex(i).to_array())
            .collect();
        out.push((crate::mesh::DIRECTION_ATTRIBUTE, 3, directions));
    }
    if let Some(scale) = &shaded.frequency_scale {
        out.push((crate::mesh::FREQUENCY_SCALE_ATTRIBUTE, 1, scale.clone()));
    }
    if !shaded.layers.is_empty() {
        let contrast = (0..count)
            .flat_map(|i| {
                std::array::from_fn::<f32, 3, _>(|k| {
                    shaded
                        .layers
                        .get(k)
                        .and_then(|l| l.vertex_contrast.as_ref())
                        .map_or(0.0, |c| c[i])
                })
            })
            .collect();
        out.push((crate::mesh::LAYER_CONTRAST_ATTRIBUTE, 3, contrast));
    }
    if let Some(dominance) = &shaded.dominance {
        out.push((crate::mesh::DOMINANCE_ATTRIBUTE, 1, dominance.clone()));
    }
    out
}

/// What [`read_baked`] reads back from a baked GLB.
pub struct BakedFile {
    /// The mesh, as [`crate::mesh::Mesh::load`] reads it.
    pub mesh: crate::mesh::Mesh,
    /// The `_CONTRAST` attribute, one value per vertex of `mesh`.
    pub contrast: Vec<f32>,
    /// The texture coordinates the baked texture is read with (the set its material's
    /// baseColorTexture or `extras.gabornorm.noise_texture` names), in the crate's `v`-up
    /// convention.
    pub uvs: Option<Vec<glam::Vec2>>,
    /// The baked texture, when there is one: the baseColorTexture of a material the mesh
    /// uses, or the 16-bit gray one its `extras.gabornorm.noise_texture` names.
    pub texture: Option<texture::BakedTexture>,
}

/// Reads a baked GLB back: the mesh and its `_CONTRAST` through the glTF loader, and the
/// baked texture with the coordinate set it is read with.
pub fn read_baked(path: &Path) -> Result<BakedFile> {
    let options = crate::mesh::LoadOptions::default();
    let bytes = crate::budget::read_bounded(
        path,
        options.max_file_bytes,
        "the loader's file size limit",
        Error::mesh,
    )?;
    let mesh =
        crate::mesh::load_gltf_bytes(&bytes, crate::mesh::asset_folder(path), path, &options)?;
    let attribute = |name: &str| mesh.attributes.iter().find(|a| a.name == name);
    let contrast = attribute("_CONTRAST")
        .filter(|a| a.components == 1)
        .ok_or_else(|| Error::mesh(path, "no _CONTRAST attribute on every primitive"))?
        .values
        .clone();
    let gltf = gltf::Gltf::from_slice(&bytes).map_err(|e| Error::mesh(path, e.to_string()))?;
    let (texture, uvs) = match baked_texture(&gltf) {
        None => (None, None),
        Some((baked, tex_coord)) => {
            let blob = gltf
                .blob
                .as_deref()
                .ok_or_else(|| Error::mesh(path, "no binary chunk"))?;
            let gltf::image::Source::View { view, .. } = baked.source().source() else {
                return Err(Error::mesh(path, "the baked texture is not embedded"));
            };
            let png = blob
                .get(view.offset()..view.offset() + view.length())
                .ok_or_else(|| Error::mesh(path, "the image runs past the buffer"))?;
            let decoded = crate::image_io::decode_image(png, path)?;
            let mut texture = texture::BakedTexture::from_image(&decoded.to_rgb8())
                .ok_or_else(|| Error::mesh(path, "the baked texture is not square"))?;
            if let image::DynamicImage::ImageLuma16(gray) = decoded {
                texture.gray16 = Some(gray.into_raw());
            }
            let uvs = match tex_coord {
                0 => mesh.uvs.clone(),
                set => attribute(&format!("TEXCOORD_{set}"))
                    .filter(|a| a.components == 2)
                    .map(|a| {
                        a.values
                            .chunks_exact(2)
                            .map(|uv| glam::Vec2::new(uv[0], 1.0 - uv[1]))
                            .collect()
                    }),
            };
            (Some(texture), uvs)
        }
    };
    Ok(BakedFile {
        mesh,
        contrast,
        uvs,
        texture,
    })
}

/// The baked texture of a file and the coordinate set it reads: the one the first material a
/// primitive uses names in `extras.gabornorm.noise_texture` (16-bit gray data), else the
/// first such material's baseColorTexture.
fn baked_texture(gltf: &gltf::Gltf) -> Option<(gltf::Texture<'_>, u32)> {
    let used = || {
        gltf.meshes()
            .flat_map(|m| m.primitives())
            .map(|p| p.material())
    };
    let noted = used().find_map(|m| {
        let extras: Value = serde_json::from_str(m.extras().as_deref()?.get()).ok()?;
        let note = extras.get("gabornorm")?.get("noise_texture")?;
        let index = usize::try_from(note.get("index")?.as_u64()?).ok()?;
        let set = note.get("texCoord").map_or(Some(0), Value::as_u64)?;
        Some((gltf.textures().nth(index)?, u32::try_from(set).ok()?))
    });
    noted.or_else(|| {
        used().find_map(|m| {
            let info = m.pbr_metallic_roughness().base_color_texture()?;
            Some((info.texture(), info.tex_coord()))
        })
    })
}

/// Renders a baked file on the CPU with its texture as the albedo, lit like
/// [`PreparedMesh::render_rgb`]: what a glTF viewer shows of the baked model, for
/// comparison with the procedural render.
pub fn render_textured(file: &BakedFile, job: &JobSettings) -> Result<image::RgbImage> {
    let (Some(uvs), Some(texture)) = (file.uvs.as_deref(), file.texture.as_ref()) else {
        return Err(Error::param(
            "the baked file has no texture or no texture coordinates",
        ));
    };
    job.render.validate()?;
    let scene = crate::render::Scene::new(&file.mesh);
    let (lo, hi) = scene.bounds();
    let camera =
        crate::render::Camera::frame(job.camera, lo, hi, job.render.width, job.render.height);
    Ok(crate::render::render_rgb_with(
        &scene,
        &camera,
        &job.render,
        &crate::progress::NoProgress,
        || (),
        |_, hit| {
            let [a, b, c] = hit.vertices.map(|i| uvs[i as usize]);
            let w = hit.barycentric;
            texture.sample(w.x * a + w.y * b + w.z * c)
        },
    ))
}
