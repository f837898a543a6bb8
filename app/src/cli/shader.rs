//! `gabornorm shader`: one look's normalized noise as shaders for another engine, with its
//! data and manifest, through [`gabornorm::export`]. `bake --shader` writes the same files
//! next to its GLB.

use std::path::{Path, PathBuf};

use clap::Args;
use gabornorm::export::{self, ExportLook, ShaderTarget};
use gabornorm::mesh::Mesh;
use gabornorm::pipeline::{JobSettings, PreparedMesh};
use gabornorm::shading::Normalization;
use gabornorm::{Error, Result};

use super::Bars;
use super::render::{LookArgs, NormalizeArg};

/// A shading language of the export.
#[derive(Clone, Copy, Debug, clap::ValueEnum, PartialEq, Eq)]
pub enum TargetArg {
    /// WGSL (WebGPU, wgpu, Bevy).
    Wgsl,
    /// GLSL 4.30 core (OpenGL).
    Glsl,
    /// GLSL ES 3.00 (WebGL2, three.js): the noise in a data texture.
    GlslEs,
    /// HLSL shader model 5.1 (Direct3D, Unity).
    Hlsl,
    /// Metal Shading Language 2.0.
    Msl,
    /// SPIR-V (Vulkan).
    Spirv,
}

impl TargetArg {
    pub fn target(self) -> ShaderTarget {
        match self {
            TargetArg::Wgsl => ShaderTarget::Wgsl,
            TargetArg::Glsl => ShaderTarget::Glsl,
            TargetArg::GlslEs => ShaderTarget::GlslEs,
            TargetArg::Hlsl => ShaderTarget::Hlsl,
            TargetArg::Msl => ShaderTarget::Msl,
            TargetArg::Spirv => ShaderTarget::SpirV,
        }
    }
}

/// Options of `gabornorm shader`.
#[derive(Args, Debug)]
pub struct ShaderArgs {
    /// The mesh the look is for (.obj, .gltf, .glb; the one you bake, or the baked file):
    /// its bounding box sets the noise frame, the default frequency and the camera.
    pub mesh: PathBuf,
    /// Shading language.
    #[arg(long, value_enum)]
    pub target: TargetArg,
    /// Output folder (created if missing): gabornorm.* stages, data, LUT and gabornorm.json.
    #[arg(short, long)]
    pub output: PathBuf,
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

pub fn run(args: &ShaderArgs) -> Result<()> {
    let job = args.look.job()?;
    let mesh = Mesh::load_with(&args.mesh, &args.external_files.load_options())?;
    let prepared = gabornorm::pipeline::prepare_with_progress(mesh, &job, &Bars::new())
        .map_err(|e| e.in_file(&args.mesh))?;
    write(
        &prepared,
        &job,
        normalization(args.look.normalize),
        args.target.target(),
        &args.output,
    )
}

/// The normalization a look's `--normalize` asks for.
pub fn normalization(arg: NormalizeArg) -> Normalization {
    match arg {
        NormalizeArg::None => Normalization::None,
        NormalizeArg::Vertex => Normalization::Vertex,
    }
}

/// Exports the look of `job` on `prepared` for `target` into `dir`, and says what it wrote.
pub fn write(
    prepared: &PreparedMesh,
    job: &JobSettings,
    normalization: Normalization,
    target: ShaderTarget,
    dir: &Path,
) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::io(
            dir,
            std::io::Error::new(std::io::ErrorKind::AlreadyExists, "not a folder"),
        ));
    }
    let look = ExportLook::new(prepared, job, normalization)?;
    let files = export::export(&look, target)?;
    export::write_files(dir, &files)?;
    let names: Vec<&str> = files.iter().map(|f| f.name.as_str()).collect();
    crate::say!(
        "wrote {} for {}: {}",
        dir.display(),
        target.name(),
        names.join(", ")
    );
    Ok(())
}

/// `bake --shader`'s folder: `OUT.glb` gives `OUT.shader/` beside it.
pub fn folder_beside(glb: &Path) -> PathBuf {
    glb.with_extension("shader")
}
