//! The export's shader languages: the composed WGSL of [`super::export_source`] parsed and
//! validated once by naga, then written by naga's backends (the compiler wgpu itself uses),
//! so every target is the crate's own WGSL translated, never a hand port.

use naga::back::{glsl, hlsl, msl, spv};
use naga::valid::{Capabilities, ModuleInfo, ValidationFlags, Validator};

use crate::error::{Error, Result};

/// A shading language the export writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShaderTarget {
    /// WGSL (WebGPU, wgpu, Bevy): the composed source itself.
    Wgsl,
    /// Desktop GLSL 4.30 core (OpenGL, Godot's GLSL): storage buffers.
    Glsl,
    /// GLSL ES 3.00 (WebGL2, three.js): the data texture instead of buffers.
    GlslEs,
    /// HLSL shader model 5.1 (Direct3D 12, Unity).
    Hlsl,
    /// Metal Shading Language 2.0.
    Msl,
    /// SPIR-V 1.0 (Vulkan), both entry points in one module.
    SpirV,
}

impl ShaderTarget {
    /// Every target, in the order the CLI lists them.
    pub const ALL: [ShaderTarget; 6] = [
        ShaderTarget::Wgsl,
        ShaderTarget::Glsl,
        ShaderTarget::GlslEs,
        ShaderTarget::Hlsl,
        ShaderTarget::Msl,
        ShaderTarget::SpirV,
    ];

    /// The target's name on the command line and in the manifest.
    pub fn name(self) -> &'static str {
        match self {
            ShaderTarget::Wgsl => "wgsl",
            ShaderTarget::Glsl => "glsl",
            ShaderTarget::GlslEs => "glsl-es",
            ShaderTarget::Hlsl => "hlsl",
            ShaderTarget::Msl => "msl",
            ShaderTarget::SpirV => "spirv",
        }
    }

    /// Whether the target reads the noise from the data texture (`texture_bindings.wgsl`)
    /// rather than from uniform and storage buffers (`material.wgsl`).
    pub fn uses_data_texture(self) -> bool {
        self == ShaderTarget::GlslEs
    }
}

/// The two stages' entry points in `export.wgsl`.
pub const VERTEX_ENTRY: &str = "gabornorm_vertex";
/// See [`VERTEX_ENTRY`].
pub const FRAGMENT_ENTRY: &str = "gabornorm_fragment";

/// One written shader file: its name's suffix (`.vert`, `.frag`, `.hlsl`...) and content.
#[derive(Clone, Debug, PartialEq)]
pub struct StageFile {
    /// What follows `gabornorm` in the file name, e.g. `.vert.glsl`.
    pub suffix: &'static str,
    pub content: Vec<u8>,
}

/// The names a GLSL host binds by: vertex inputs by location, uniform blocks, samplers.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GlslNames {
    /// `(location, GLSL name)` of the vertex stage's inputs.
    pub attributes: Vec<(u32, String)>,
    /// `(stage, block name)` of the uniform blocks, e.g. `("vertex", "ExportFrame_block_0Vertex")`.
    pub uniform_blocks: Vec<(&'static str, String)>,
    /// `(WGSL texture variable, GLSL sampler name)` of the fragment stage's textures.
    pub samplers: Vec<(String, String)>,
}

/// The translated shader: its files and, for GLSL, the names a host binds.
#[derive(Clone, Debug, PartialEq)]
pub struct Translated {
    pub files: Vec<StageFile>,
    pub glsl: Option<GlslNames>,
    /// `(member, byte offset, WGSL type)` of the `ExportFrame` uniform, from naga's layout.
    pub frame_layout: Vec<(String, u32, String)>,
}

/// Parses and validates `source` (the export's composed WGSL) and writes it for `target`.
/// `source` is the crate's own text, so a parse or validation error is a bug of the crate,
/// reported as [`Error::Gpu`] with naga's annotated message.
pub fn translate(source: &str, target: ShaderTarget) -> Result<Translated> {
    let module = naga::front::wgsl::parse_str(source)
        .map_err(|e| Error::Gpu(format!("export shader: {}", e.emit_to_string(source))))?;
    let info = Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&module)
        .map_err(|e| Error::Gpu(format!("export shader: {}", e.emit_to_string(source))))?;
    let frame_layout = struct_layout(&module, "ExportFrame");
    let failed = |what: &str, e: &dyn std::fmt::Display| {
        Error::Gpu(format!("export shader: naga's {what} backend: {e}"))
    };
    let files = match target {
        ShaderTarget::Wgsl => vec![StageFile {
            suffix: ".wgsl",
            content: source.as_bytes().to_vec(),
        }],
        ShaderTarget::Glsl | ShaderTarget::GlslEs => {
            let version = if target == ShaderTarget::Glsl {
                glsl::Version::Desktop(430)
            } else {
                glsl::Version::Embedded {
                    version: 300,
                    is_webgl: true,
                }
            };
            let mut names = GlslNames::default();
            let mut files = Vec::new();
            for (stage, entry, suffix) in [
                (naga::ShaderStage::Vertex, VERTEX_ENTRY, ".vert.glsl"),
                (naga::ShaderStage::Fragment, FRAGMENT_ENTRY, ".frag.glsl"),
            ] {
                let (text, reflection) = glsl_stage(&module, &info, version, stage, entry)
                    .map_err(|e| failed("GLSL", &e))?;
                collect_glsl_names(&module, &text, stage, &reflection, &mut names);
                files.push(StageFile {
                    suffix,
                    content: text.into_bytes(),
                });
            }
            return Ok(Translated {
                files,
                glsl: Some(names),
                frame_layout,
            });
        }
        ShaderTarget::Hlsl => {
            let options = hlsl::Options {
                shader_model: hlsl::ShaderModel::V5_1,
                ..Default::default()
            };
            let pipeline = hlsl::PipelineOptions::default();
            let mut text = String::new();
            hlsl::Writer::new(&mut text, &options, &pipeline)
                .write(&module, &info, None)
                .map_err(|e| failed("HLSL", &e))?;
            vec![StageFile {
                suffix: ".hlsl",
                content: text.into_bytes(),
            }]
        }
        ShaderTarget::Msl => {
            let options = msl::Options {
                lang_version: (2, 0),
                ..Default::default()
            };
            let (text, _) =
                msl::write_string(&module, &info, &options, &msl::PipelineOptions::default())
                    .map_err(|e| failed("MSL", &e))?;
            vec![StageFile {
                suffix: ".metal",
                content: text.into_bytes(),
            }]
        }
        ShaderTarget::SpirV => {
            let options = spv::Options {
                // The host's own clip space: no y flip.
                flags: spv::WriterFlags::empty(),
                ..Default::default()
            };
            let words =
                spv::write_vec(&module, &info, &options, None).map_err(|e| failed("SPIR-V", &e))?;
            vec![StageFile {
                suffix: ".spv",
                content: words.iter().flat_map(|w| w.to_le_bytes()).collect(),
            }]
        }
    };
    Ok(Translated {
        files,
        glsl: None,
        frame_layout,
    })
}

/// `(member, offset, type)` of the struct `name` (empty if the module has none).
fn struct_layout(module: &naga::Module, name: &str) -> Vec<(String, u32, String)> {
    let type_name = |ty: naga::Handle<naga::Type>| match module.types[ty].inner {
        naga::TypeInner::Matrix { columns, rows, .. } => {
            format!("mat{}x{}<f32>", columns as u8, rows as u8)
        }
        naga::TypeInner::Vector { size, .. } => format!("vec{}<f32>", size as u8),
        _ => "other".to_string(),
    };
    module
        .types
        .iter()
        .find_map(|(_, ty)| match &ty.inner {
            naga::TypeInner::Struct { members, .. } if ty.name.as_deref() == Some(name) => Some(
                members
                    .iter()
                    .map(|m| {
                        (
                            m.name.clone().unwrap_or_default(),
                            m.offset,
                            type_name(m.ty),
                        )
                    })
                    .collect(),
            ),
            _ => None,
        })
        .unwrap_or_default()
}

/// The GLSL of one entry point, in the host's clip space (no coordinate adjustment).
fn glsl_stage(
    module: &naga::Module,
    info: &ModuleInfo,
    version: glsl::Version,
    stage: naga::ShaderStage,
    entry: &str,
) -> std::result::Result<(String, glsl::ReflectionInfo), glsl::Error> {
    let options = glsl::Options {
        version,
        writer_flags: glsl::WriterFlags::empty(),
        ..Default::default()
    };
    let pipeline = glsl::PipelineOptions {
        shader_stage: stage,
        entry_point: entry.to_string(),
        multiview: None,
    };
    let mut text = String::new();
    let reflection = glsl::Writer::new(
        &mut text,
        module,
        info,
        &options,
        &pipeline,
        naga::proc::BoundsCheckPolicies::default(),
    )?
    .write()?;
    Ok((text, reflection))
}

/// The binding names of one GLSL stage: samplers from naga's reflection, uniform blocks and
/// vertex inputs from the text naga wrote (its naming scheme is not part of the reflection).
fn collect_glsl_names(
    module: &naga::Module,
    text: &str,
    stage: naga::ShaderStage,
    reflection: &glsl::ReflectionInfo,
    names: &mut GlslNames,
) {
    let stage_name = match stage {
        naga::ShaderStage::Vertex => "vertex",
        _ => "fragment",
    };
    for line in text.lines() {
        let line = line.trim();
        // `layout(std140) uniform NAME { TYPE member; };` (one line).
        if let Some(rest) = line.split("uniform ").nth(1)
            && let Some((block, _)) = rest.split_once(" {")
            && !block.contains(' ')
        {
            names.uniform_blocks.push((stage_name, block.to_string()));
        }
        // `layout(location = N) in TYPE NAME;` in the vertex stage.
        if stage == naga::ShaderStage::Vertex
            && let Some(rest) = line.strip_prefix("layout(location = ")
            && let Some((location, decl)) = rest.split_once(") in ")
            && let (Ok(location), Some(name)) = (
                location.parse::<u32>(),
                decl.trim_end_matches(';').split_whitespace().last(),
            )
        {
            names.attributes.push((location, name.to_string()));
        }
    }
    let mut samplers: Vec<(String, String)> = reflection
        .texture_mapping
        .iter()
        .map(|(glsl_name, mapping)| {
            let variable = module.global_variables[mapping.texture]
                .name
                .clone()
                .unwrap_or_default();
            (variable, glsl_name.clone())
        })
        .collect();
    samplers.sort();
    for s in samplers {
        if !names.samplers.contains(&s) {
            names.samplers.push(s);
        }
    }
}
