//! `gabornorm bake`: a mesh with its per-vertex contrast and the normalized noise baked into
//! a texture, as a glTF binary, through [`gabornorm::bake`].

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use gabornorm::bake::BakeSettings;
use gabornorm::bake::atlas::AtlasPolicy;
use gabornorm::bake::texture::TextureContent;
use gabornorm::mesh::Mesh;
use gabornorm::{Error, Result};

use super::Bars;
use super::render::LookArgs;

/// When `bake` generates a UV atlas.
#[derive(Clone, Copy, Debug, clap::ValueEnum, PartialEq, Eq)]
pub enum AtlasArg {
    Auto,
    Always,
    Never,
}

/// What a baked texture holds.
#[derive(Clone, Copy, Debug, clap::ValueEnum, PartialEq, Eq)]
pub enum ContentArg {
    Lut,
    Gray16,
}

/// Options of `gabornorm bake`.
#[derive(Args, Debug)]
pub struct BakeArgs {
    /// Mesh file (.obj, .gltf, .glb).
    pub mesh: PathBuf,
    /// Output glTF binary (.glb).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Bake the normalized noise through the LUT into an N x N texture in the mesh's UV
    /// layout (the materials' baseColorTexture; `--content gray16`: a data texture each
    /// material names in its `extras.gabornorm.noise_texture`).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=gabornorm::bake::MAX_TEXTURE_SIDE as i64))]
    pub texture: Option<u32>,
    /// The texture's layout: the mesh's UVs when they are a valid layout, else an automatic
    /// atlas (auto); always an atlas; or never (a mesh without a valid layout is refused).
    #[arg(long, value_enum, default_value_t = AtlasArg::Auto)]
    pub atlas: AtlasArg,
    /// What the texture holds: the normalized noise through the LUT (sRGB), or its LUT
    /// coordinate 0.5 + C n as 16-bit gray for your own ramp.
    #[arg(long, value_enum, default_value_t = ContentArg::Lut)]
    pub content: ContentArg,
    /// Where the texture is shaded: auto (a hardware GPU if present, else the CPU), gpu (any
    /// adapter: texture-space rasterization), cpu (the reference).
    #[arg(long, value_enum, default_value_t = super::render::BackendArg::Auto)]
    pub backend: super::render::BackendArg,
    /// Also export the look's shaders for another engine into OUT.shader/ beside the GLB
    /// (as `gabornorm shader` does; glsl-es for three.js).
    #[arg(long, value_enum)]
    pub shader: Option<super::shader::TargetArg>,
    /// Preset file (JSON, as the viewer saves it): its options apply first.
    #[arg(long)]
    pub preset: Option<PathBuf>,
    /// Where a glTF file's external buffers and images, and a preset's files, may be read
    /// from (a glTF file's folder, the preset's).
    #[arg(long, value_enum, default_value_t = super::render::ExternalFilesArg::Inside)]
    pub external_files: super::render::ExternalFilesArg,
    #[command(flatten)]
    pub look: LookArgs,
}

pub fn run(args: &BakeArgs) -> Result<()> {
    let output = &args.output;
    if !output
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"))
    {
        return Err(Error::param(format!(
            "{}: the output must be a .glb file",
            output.display()
        )));
    }
    // Before the work: the file can be written there.
    gabornorm::image_io::check_output_place(output)?;
    let job = args.look.job()?;
    crate::backend::select(args.backend.backend())?;
    let start = Instant::now();
    let (mesh, source) = Mesh::load_with_scene(&args.mesh, &args.external_files.load_options())?;
    let bars = Bars::new();
    let prepared = gabornorm::pipeline::prepare_with_progress(mesh, &job, &bars)
        .map_err(|e| e.in_file(&args.mesh))?;
    if prepared.added_triangles > 0 {
        crate::say!(
            "{}: subdivision added {} triangles (edges <= L/2); the baked mesh is the subdivided one",
            args.mesh.display(),
            prepared.added_triangles
        );
    }
    if let Some(source) = &source {
        crate::say!(
            "{}: writing back its {} nodes, {} primitives and {} materials",
            args.mesh.display(),
            source.nodes.len(),
            source.parts.len(),
            source.materials.len()
        );
    }
    let name = args
        .mesh
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "mesh".into());
    let mut extras = serde_json::Map::new();
    extras.insert("lut".into(), args.look.lut.clone().into());
    extras.insert("psd".into(), args.look.psd.clone().into());
    // The look as a preset: `render BAKED.glb --preset` of it gives the render again.
    let mut preset = super::preset::to_value(&args.look);
    // The tangent frame the noise used travels as _DIRECTION (the file's UVs may be a new
    // atlas): a render of the file with this preset reads the frame, not the UVs.
    if prepared.shaded.uses_tangent_field()
        && let serde_json::Value::Object(options) = &mut preset
    {
        options.insert(
            "orientation-map".into(),
            format!("direction:{}", gabornorm::mesh::DIRECTION_ATTRIBUTE).into(),
        );
    }
    extras.insert("preset".into(), preset);
    let baked = crate::backend::bake_job(
        &prepared,
        &job,
        &BakeSettings {
            texture: args.texture,
            name,
            content: match args.content {
                ContentArg::Lut => TextureContent::Lut,
                ContentArg::Gray16 => TextureContent::UnitGray16,
            },
            atlas: match args.atlas {
                AtlasArg::Auto => AtlasPolicy::Auto,
                AtlasArg::Always => AtlasPolicy::Always,
                AtlasArg::Never => AtlasPolicy::Never,
            },
            extras,
            source: source.map(std::sync::Arc::new),
        },
        args.backend.backend(),
    )
    .map_err(|e| e.in_file(&args.mesh))?;
    if let Some(charts) = baked.layout.as_ref().and_then(|l| l.generated) {
        crate::say!(
            "{}: automatic atlas, {charts} charts in {:.2} s",
            args.mesh.display(),
            baked.atlas_seconds
        );
    }
    if let Some(target) = args.shader {
        super::shader::write(
            &prepared,
            &job,
            super::shader::normalization(args.look.normalize),
            target.target(),
            &super::shader::folder_beside(output),
        )?;
    }
    gabornorm::image_io::write_atomically(output, &baked.glb)?;
    crate::say!(
        "wrote {} ({} vertices, {} triangles{}) in {:.1} s",
        output.display(),
        baked
            .layout
            .as_ref()
            .map_or(prepared.shaded.mesh.positions.len(), |l| l.uvs.len()),
        prepared.shaded.mesh.triangles.len(),
        match &baked.texture {
            Some(t) => format!(", {0}x{0} texture", t.size),
            None => String::new(),
        },
        start.elapsed().as_secs_f32()
    );
    Ok(())
}
