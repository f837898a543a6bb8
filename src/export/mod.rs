//! Shader export: gabornorm's normalized surface noise for other engines. For one look
//! ([`ExportLook`]: a [`PreparedMesh`] and its [`JobSettings`]), [`export`] writes a vertex
//! and a fragment stage (`shaders/export.wgsl` over the crate's own WGSL library, translated
//! by naga: [`translate`]) that evaluate the surface noise, divide by the interpolated
//! `_CONTRAST` of a baked file and apply the LUT, and the data they read: the noise bind
//! group's contents as raw little-endian files (or, for WebGL2, one data texture:
//! [`texture_bindings`]), the LUT as a PNG, and a JSON manifest of every uniform, binding,
//! attribute and file ([`manifest`]).
//!
//! ```text
//! let look = ExportLook::new(&prepared, &job, Normalization::Vertex)?;
//! let files = export::export(&look, ShaderTarget::GlslEs)?;   // names and bytes
//! export::write_files(Path::new("out/shader"), &files)?;        // all or nothing
//! ```

pub mod manifest;
mod targets;
pub mod texture_bindings;

use std::path::Path;

use glam::{DMat4, DVec3, Mat4, Vec4};

use crate::error::{Error, Result};
use crate::gpu::shaders;
use crate::gpu::{GpuToneParams, MaterialData};
use crate::lut::LUT_SIZE;
use crate::mesh;
use crate::pipeline::{JobSettings, PreparedMesh};
use crate::render::{Camera, Lighting};
use crate::shading::Normalization;
pub use targets::{
    FRAGMENT_ENTRY, GlslNames, ShaderTarget, StageFile, Translated, VERTEX_ENTRY, translate,
};

/// The composed WGSL of the export: the library, a bindings module at group 0 (the data
/// texture of `texture_bindings.wgsl` when `data_texture`, else the buffers of
/// `material.wgsl`) and `export.wgsl`.
pub fn export_source(data_texture: bool) -> String {
    let bindings = if data_texture {
        texture_bindings::module(0)
    } else {
        shaders::material_module(0)
    };
    shaders::noise_functions()
        + &bindings
        + &shaders::compose(&[(shaders::EXPORT.name, shaders::EXPORT.source)])
}

/// The vertex attributes of `export.wgsl`, by location: the glTF attribute a baked file
/// holds (bake writes the ones the look uses), its components and the constant a host binds
/// where the file has none.
pub const ATTRIBUTES: [(&str, u32, &[f32]); 8] = [
    ("POSITION", 3, &[0.0, 0.0, 0.0]),
    ("NORMAL", 3, &[0.0, 0.0, 1.0]),
    ("_CONTRAST", 1, &[0.0]),
    (mesh::DIRECTION_ATTRIBUTE, 3, &[1.0, 0.0, 0.0]),
    ("_CONTRAST_MAP", 1, &[1.0]),
    (mesh::FREQUENCY_SCALE_ATTRIBUTE, 1, &[1.0]),
    (mesh::LAYER_CONTRAST_ATTRIBUTE, 3, &[0.0, 0.0, 0.0]),
    (mesh::DOMINANCE_ATTRIBUTE, 1, &[-1.0]),
];

/// A camera in the baked file's world coordinates, for a host that wants the render's view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExportCamera {
    pub width: u32,
    pub height: u32,
    /// World to clip space with depth in [0, 1] (WebGPU, Vulkan, Direct3D, Metal).
    pub view_proj_zero_to_one: Mat4,
    /// World to clip space with depth in [-1, 1] (OpenGL, WebGL).
    pub view_proj_minus_one_to_one: Mat4,
    /// The eye (w 1) or, for an orthographic camera, w 0.
    pub eye: Vec4,
    /// The unit viewing direction.
    pub forward: Vec4,
}

/// Everything one look exports: the noise bind group's data with the look's tone, the LUT
/// texture, the noise frame, the lighting and filter, which attributes the look reads.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportLook {
    pub data: MaterialData,
    /// The LUT texture, `LUT_SIZE x lut_rows` sRGB texels (a `LutStack` for filtered looks).
    pub lut_rgba8: Vec<[u8; 4]>,
    pub lut_rows: u32,
    /// The noise frame: the noise is evaluated at `(world - centre) / scale`.
    pub noise_centre: DVec3,
    pub noise_scale: f64,
    pub lighting: Lighting,
    /// The render's background, sRGB.
    pub background: glam::Vec3,
    /// The footprint filter (`ExportFrame.forward.w` 1: a pixel's footprint).
    pub filter: bool,
    /// Whether the look reads each of [`ATTRIBUTES`].
    pub attributes_used: [bool; 8],
    /// The render's camera for this mesh and job, in world coordinates.
    pub camera: ExportCamera,
}

impl ExportLook {
    /// The look of `job` on `prepared` (its contrast computed), raw or normalized. Every
    /// option of a look exports: maps and layers as vertex attributes, filtering, outputs.
    pub fn new(
        prepared: &PreparedMesh,
        job: &JobSettings,
        normalization: Normalization,
    ) -> Result<ExportLook> {
        job.tone.validate()?;
        let shaded = &prepared.shaded;
        if shaded.vertex_contrast.is_none() && normalization == Normalization::Vertex {
            return Err(Error::param(
                "the vertex contrast must be computed before a normalized look is exported",
            ));
        }
        let layers: Vec<_> = shaded.layers.iter().map(|l| (&l.noise, l.weight)).collect();
        let mut data = MaterialData::new(&shaded.noise, shaded.weight, &layers, &prepared.contrast);
        data.params.tone = GpuToneParams::new(data.params.tone.sigma, &job.tone, normalization);
        let (lut_rgba8, lut_rows) = if job.render.filter {
            let stack = job.lut.blur_stack();
            let texels = stack.as_rgba8();
            let rows = (texels.len() / LUT_SIZE) as u32;
            (texels, rows)
        } else {
            (job.lut.as_rgba8(), 1)
        };
        let attributes_used = [
            true,
            true,
            normalization == Normalization::Vertex,
            shaded.uses_tangent_field(),
            shaded.contrast_map.is_some(),
            shaded.frequency_scale.is_some(),
            !shaded.layers.is_empty(),
            shaded.dominance.is_some(),
        ];
        let camera = world_camera(prepared, &prepared.camera(job));
        Ok(ExportLook {
            data,
            lut_rgba8,
            lut_rows,
            noise_centre: prepared.frame.centre,
            noise_scale: prepared.frame.scale,
            lighting: job.render.lighting,
            background: job.render.background,
            filter: job.render.filter,
            attributes_used,
            camera,
        })
    }

    /// `ExportFrame.noise_frame`: the centre and the scale.
    pub fn noise_frame(&self) -> Vec4 {
        self.noise_centre.as_vec3().extend(self.noise_scale as f32)
    }

    /// `ExportFrame.light` and the Lambert flag.
    pub fn light(&self) -> (Vec4, bool) {
        match self.lighting {
            Lighting::Unlit => (Vec4::ZERO, false),
            Lighting::Lambert { direction, ambient } => {
                (direction.normalize_or_zero().extend(ambient), true)
            }
        }
    }
}

/// The render's camera (in the mesh's local frame) moved to the file's world coordinates.
fn world_camera(prepared: &PreparedMesh, camera: &Camera) -> ExportCamera {
    let local = crate::gpu::view_projection(camera, prepared.scene.bounds()).as_dmat4();
    let (centre, scale) = (prepared.frame.centre, prepared.frame.scale);
    // local = (world - centre) / scale.
    let world_to_local =
        DMat4::from_scale(DVec3::splat(1.0 / scale)) * DMat4::from_translation(-centre);
    let zero_to_one = local * world_to_local;
    // z' = 2 z - w maps depth [0, 1] to [-1, 1].
    let depth = DMat4::from_cols_array(&[
        1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, -1.0, 1.0,
    ]);
    let perspective = camera.pixel_size_world().is_none();
    let eye = camera.position().as_dvec3() * scale + centre;
    ExportCamera {
        width: camera.width(),
        height: camera.height(),
        view_proj_zero_to_one: zero_to_one.as_mat4(),
        view_proj_minus_one_to_one: (depth * zero_to_one).as_mat4(),
        eye: eye.as_vec3().extend(perspective as u32 as f32),
        forward: camera.forward().extend(0.0),
    }
}

/// One file of an export: its name in the output folder and its bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportFile {
    pub name: String,
    pub bytes: Vec<u8>,
}

/// The files of `look` for `target`: the shader stages, the data, the LUT and
/// `gabornorm.json`.
pub fn export(look: &ExportLook, target: ShaderTarget) -> Result<Vec<ExportFile>> {
    let source = export_source(target.uses_data_texture());
    let translated = targets::translate(&source, target)?;
    let mut files: Vec<ExportFile> = translated
        .files
        .iter()
        .map(|f| ExportFile {
            name: format!("gabornorm{}", f.suffix),
            bytes: f.content.clone(),
        })
        .collect();
    // The noise bind group's contents, binding by binding (every word a u32 or f32).
    let data = &look.data;
    for (name, words) in [
        (manifest::PARAMS_FILE, bytemuck::bytes_of(&data.params)),
        (manifest::LAYERS_FILE, bytemuck::bytes_of(&data.layers)),
        (manifest::TABLE_FILE, bytemuck::cast_slice(&data.tables)),
        (manifest::PATTERN_FILE, bytemuck::cast_slice(&data.pattern)),
    ] {
        files.push(ExportFile {
            name: name.into(),
            bytes: little_endian(words),
        });
    }
    let texture = target
        .uses_data_texture()
        .then(|| texture_bindings::pack(&look.data));
    if let Some(texture) = &texture {
        files.push(ExportFile {
            name: manifest::DATA_FILE.into(),
            bytes: texture.to_le_bytes(),
        });
    }
    let mut png = Vec::new();
    image::RgbaImage::from_raw(
        LUT_SIZE as u32,
        look.lut_rows,
        look.lut_rgba8.iter().flatten().copied().collect(),
    )
    .ok_or_else(|| Error::param("the LUT texture's size does not match its rows"))?
    .write_with_encoder(image::codecs::png::PngEncoder::new(&mut png))
    .map_err(|e| Error::param(format!("cannot encode the LUT: {e}")))?;
    files.push(ExportFile {
        name: manifest::LUT_FILE.into(),
        bytes: png,
    });
    let json = manifest::manifest(look, target, &translated, texture.as_ref(), &files);
    files.push(ExportFile {
        name: manifest::MANIFEST_FILE.into(),
        bytes: serde_json::to_vec_pretty(&json)
            .map_err(|e| Error::param(format!("cannot write the manifest: {e}")))?,
    });
    Ok(files)
}

/// 4-byte words in memory order (u32 and f32 data) as little-endian bytes.
pub(crate) fn little_endian(words: &[u8]) -> Vec<u8> {
    words
        .chunks_exact(4)
        .flat_map(|c| u32::from_ne_bytes([c[0], c[1], c[2], c[3]]).to_le_bytes())
        .collect()
}

/// Writes `files` into `dir` (created if missing): every file is staged first, so an error
/// leaves none of them.
pub fn write_files(dir: &Path, files: &[ExportFile]) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let staged = files
        .iter()
        .map(|f| crate::image_io::stage_bytes(&dir.join(&f.name), &f.bytes))
        .collect::<Result<Vec<_>>>()?;
    for s in staged {
        s.commit()?;
    }
    Ok(())
}
