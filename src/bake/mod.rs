//! Baking: the normalized noise taken out of gabornorm as a glTF 2.0 binary another
//! renderer opens. The per-vertex contrast `C = sqrt(V)` travels as the custom vertex
//! attribute `_CONTRAST` (with the noise parameters in the mesh's `extras`, for a shader
//! that re-evaluates the noise), and the normalized noise through the LUT as the
//! baseColorTexture of a PBR material, baked in the mesh's UV layout or an automatic atlas
//! ([`atlas`]) on the CPU ([`texture`]) or, for the texels inside triangles, on the GPU
//! ([`bake_with`], as `gpu::backend::bake_job` does). [`bake`] takes a [`PreparedMesh`] (subdivided, contrast computed) and
//! returns the file's bytes; [`read_baked`] reads `_CONTRAST` and the texture back.

pub mod atlas;
pub mod glb;
pub mod texture;

use std::path::Path;

use serde_json::{Value, json};

use crate::error::{Error, Result};
use crate::pipeline::{JobSettings, PreparedMesh};

/// Largest texture side a bake accepts.
pub const MAX_TEXTURE_SIDE: u32 = 8192;

/// What to bake besides the per-vertex contrast.
#[derive(Clone, Debug, PartialEq)]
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
        "space": "POSITION is in the node's local frame (world = translation + scale * local); \
                  frequencies and lengths below are in local units unless named _world",
        "shading": "unit = noise(POSITION, NORMAL) / max(_CONTRAST, min_contrast * sigma); \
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
        "min_contrast": job.tone.min_contrast,
        "subdivided_triangles": prepared.added_triangles,
    })
}

/// Shades the texel centres inside a layout's triangles in a texture of the given side
/// (`None` elsewhere), e.g. the GPU's texture-space rasterization
/// (`gpu::GpuRenderer::bake_texels`, through `gpu::backend::bake_job`).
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
            let texture = texture::bake_over(
                shaded,
                &layout,
                side,
                &job.lut,
                &job.tone,
                settings.content,
                given.as_deref(),
            )?;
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
    let frame = prepared.frame;
    // The mesh as the layout indexes it (seam vertices of a generated atlas duplicated).
    let copy = |xref: &[u32]| {
        (
            xref.iter()
                .map(|&i| mesh.positions[i as usize])
                .collect::<Vec<_>>(),
            xref.iter()
                .map(|&i| mesh.normals[i as usize])
                .collect::<Vec<_>>(),
            xref.iter()
                .map(|&i| contrast[i as usize])
                .collect::<Vec<_>>(),
        )
    };
    let (positions, normals, contrast) = match &layout {
        Some(layout) if layout.generated.is_some() => copy(&layout.xref),
        _ => (
            mesh.positions.clone(),
            mesh.normals.clone(),
            contrast.to_vec(),
        ),
    };
    let glb = glb::encode(&glb::GlbMesh {
        name: &settings.name,
        positions: &positions,
        normals: &normals,
        uvs: layout.as_ref().map(|l| l.uvs.as_slice()),
        contrast: &contrast,
        triangles: layout.as_ref().map_or(&mesh.triangles, |l| &l.triangles),
        translation: frame.centre.to_array(),
        scale: frame.scale,
        texture_png: png.as_deref(),
        extras: json!({ "gabornorm": parameters }),
    });
    if glb.len() > u32::MAX as usize {
        return Err(Error::too_large(
            format!(
                "the baked file would take {} bytes, more than a GLB can hold (4 GiB)",
                glb.len()
            ),
            Vec::new(),
        ));
    }
    Ok(Baked {
        glb,
        texture,
        layout,
        atlas_seconds,
    })
}

/// What [`read_baked`] reads back from a baked GLB.
pub struct BakedFile {
    /// The `_CONTRAST` attribute of every primitive, in file order.
    pub contrast: Vec<f32>,
    /// The first image (the baked baseColorTexture), when there is one.
    pub texture: Option<texture::BakedTexture>,
}

/// Reads the `_CONTRAST` attribute and the baked texture of a GLB file (the mesh itself is
/// [`crate::mesh::Mesh::load`]'s).
pub fn read_baked(path: &Path) -> Result<BakedFile> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let gltf = gltf::Gltf::from_slice(&bytes).map_err(|e| Error::mesh(path, e.to_string()))?;
    let blob = gltf
        .blob
        .as_deref()
        .ok_or_else(|| Error::mesh(path, "no binary chunk"))?;
    let texture = match gltf.images().next().map(|i| i.source()) {
        Some(gltf::image::Source::View { view, .. }) => {
            let png = blob
                .get(view.offset()..view.offset() + view.length())
                .ok_or_else(|| Error::mesh(path, "the image runs past the buffer"))?;
            let decoded = crate::image_io::decode_image(png, path)?;
            let mut texture = texture::BakedTexture::from_image(&decoded.to_rgb8())
                .ok_or_else(|| Error::mesh(path, "the baked texture is not square"))?;
            if let image::DynamicImage::ImageLuma16(gray) = decoded {
                texture.gray16 = Some(gray.into_raw());
            }
            Some(texture)
        }
        _ => None,
    };
    let mut out = Vec::new();
    for mesh in gltf.meshes() {
        for primitive in mesh.primitives() {
            let accessor = primitive
                .get(&gltf::Semantic::Extras("CONTRAST".into()))
                .ok_or_else(|| Error::mesh(path, "a primitive has no _CONTRAST attribute"))?;
            let view = accessor
                .view()
                .ok_or_else(|| Error::mesh(path, "_CONTRAST has no buffer view"))?;
            let start = view.offset() + accessor.offset();
            let stride = view.stride().unwrap_or(4);
            for i in 0..accessor.count() {
                let at = start + i * stride;
                let value = blob
                    .get(at..at + 4)
                    .ok_or_else(|| Error::mesh(path, "_CONTRAST runs past the buffer"))?;
                out.push(f32::from_le_bytes([value[0], value[1], value[2], value[3]]));
            }
        }
    }
    Ok(BakedFile {
        contrast: out,
        texture,
    })
}

/// Renders `mesh` (a baked file read back, with its texture coordinates) on the CPU with
/// `texture` as its albedo, lit like [`PreparedMesh::render_rgb`]: what a glTF viewer shows
/// of the baked model, for comparison with the procedural render.
pub fn render_textured(
    mesh: &crate::mesh::Mesh,
    texture: &texture::BakedTexture,
    job: &JobSettings,
) -> Result<image::RgbImage> {
    let uvs = mesh
        .uvs
        .as_deref()
        .ok_or_else(|| Error::param("the mesh has no texture coordinates"))?;
    job.render.validate()?;
    let scene = crate::render::Scene::new(mesh);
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
