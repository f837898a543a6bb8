//! The WGSL files, their hosts and twins, and their composition.
//!
//! `SHADER_FILES` is the one table of the GPU stages: each file of `shaders/` with its
//! host (the Rust file of the same name that binds and dispatches it, or, for a library of
//! functions, the CPU module of the same name whose algorithm it implements) and its CPU
//! twin (the same functions in Rust, compared point by point by the tests), and what it
//! provides; a test checks the table against the folder and the names. A shader is the plain
//! concatenation of the modules it uses (WGSL declarations may appear in any order), after
//! the constants generated from Rust (`gpu/codes.rs`); the bind-group layouts are read back
//! from the composed source (`gpu/reflect.rs`). The substitutions
//! are the group indices of the material bind group in `material.wgsl` (the token
//! `NOISE_GROUP`) and of the surface window in `window.wgsl` (`WINDOW_GROUP`), so that a
//! caller's pipeline can place them in any group, and the varyings' interpolation in
//! `render.wgsl` (`INTERPOLATION`). The viewer's `overlay.wgsl` lives beside its host in
//! the application (`app/src/cli/view/`).

use std::sync::OnceLock;

use super::reflect::ShaderInterface;
use crate::error::{Error, Result};

/// One WGSL file of `shaders/`: its source, its host and CPU twin (paths from the
/// repository root) and what it provides.
pub(crate) struct ShaderFile {
    pub(crate) name: &'static str,
    pub(crate) source: &'static str,
    // Read by the table's test, which checks them against the tree.
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) host: &'static str,
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) twin: Option<&'static str>,
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) provides: &'static str,
}

macro_rules! shader_file {
    ($name:literal, host: $host:literal, twin: $twin:expr, provides: $provides:literal) => {
        ShaderFile {
            name: $name,
            source: include_str!(concat!("../../shaders/", $name)),
            host: $host,
            twin: $twin,
            provides: $provides,
        }
    };
}

pub(crate) const HASH: ShaderFile = shader_file!("hash.wgsl", host: "src/hash.rs", twin: Some("src/hash.rs"),
    provides: "`pcg`, `cell_key`, `stream`, `unit_float`");
pub(crate) const NOISE: ShaderFile = shader_file!("noise.wgsl", host: "src/noise/mod.rs", twin: Some("src/noise/mod.rs"),
    provides: "`NoiseParams`, `gabor_2d`, `gabor_solid`, `gabor_surface` (needs a bindings module)");
pub(crate) const CONTRAST: ShaderFile = shader_file!("contrast.wgsl", host: "src/contrast/mod.rs", twin: Some("src/contrast/mod.rs"),
    provides: "`ContrastParams`, `window_energy`, `windowed_variance`, `local_contrast`");
pub(crate) const SHADING: ShaderFile = shader_file!("shading.wgsl", host: "src/shading.rs", twin: Some("src/shading.rs"),
    provides: "`ToneParams`, `gabornorm_unit_value`, `shade_fragment`, `lut_coordinate`, `sample_lut`, `lit_colour`");
pub(crate) const PARAMS: ShaderFile = shader_file!("params.wgsl", host: "src/gpu/params.rs", twin: None,
    provides: "`GaborParams`, `LayerParams` (the uniforms' structs)");
pub(crate) const MATERIAL: ShaderFile = shader_file!("material.wgsl", host: "src/gpu/material.rs", twin: None,
    provides: "the material bind group: `gabor`, `gabor_layers`, `table_frequency`, `window_offset` in buffers");
#[cfg_attr(not(feature = "export"), allow(dead_code))]
pub(crate) const TEXTURE_BINDINGS: ShaderFile = shader_file!("texture_bindings.wgsl", host: "src/export/texture_bindings.rs", twin: None,
    provides: "the same names from one data texture (the export's WebGL2 variant)");
pub(crate) const WINDOW: ShaderFile = shader_file!("window.wgsl", host: "src/gpu/contrast/window.rs", twin: Some("src/contrast/window.rs"),
    provides: "`surface_window_sums`, `surface_window_mean` (the surface window's group)");
pub(crate) const EVAL: ShaderFile = shader_file!("eval.wgsl", host: "src/gpu/eval.rs", twin: None,
    provides: "compute entry points over point arrays (group 1)");
pub(crate) const SURFACE: ShaderFile = shader_file!("surface.wgsl", host: "src/gpu/contrast/surface.rs", twin: Some("src/contrast/surface.rs"),
    provides: "the surface window's passes (group 1; window at 2)");
pub(crate) const TANGENT: ShaderFile = shader_file!("tangent.wgsl", host: "src/gpu/contrast/tangent.rs", twin: Some("src/contrast/tangent.rs"),
    provides: "the tangent window's passes (group 1)");
pub(crate) const RENDER: ShaderFile = shader_file!("render.wgsl", host: "src/gpu/render.rs", twin: Some("src/render/mod.rs"),
    provides: "the offline renderer's and the view's vertex and fragment stages (group 1; window at 2)");
pub(crate) const TEXTURE: ShaderFile = shader_file!("texture.wgsl", host: "src/gpu/render/texture.rs", twin: Some("src/bake/texture.rs"),
    provides: "the bake's texture-space stages (on top of render.wgsl)");
#[cfg_attr(not(feature = "export"), allow(dead_code))]
pub(crate) const EXPORT: ShaderFile = shader_file!("export.wgsl", host: "src/export/mod.rs", twin: None,
    provides: "the stages `export` writes for other engines (group 1)");

/// Every file of `shaders/`.
#[cfg(test)]
pub(crate) const SHADER_FILES: [&ShaderFile; 14] = [
    &HASH,
    &NOISE,
    &CONTRAST,
    &SHADING,
    &PARAMS,
    &MATERIAL,
    &TEXTURE_BINDINGS,
    &WINDOW,
    &EVAL,
    &SURFACE,
    &TANGENT,
    &RENDER,
    &TEXTURE,
    &EXPORT,
];

/// The group of the surface window in the contrast passes and the offline renderer.
pub const WINDOW_GROUP: u32 = 2;

/// Concatenates named modules, each preceded by a `// ---- name ----` line (compile errors
/// then point at a recognizable place).
pub(crate) fn compose(modules: &[(&str, &str)]) -> String {
    let mut out = String::new();
    for (name, source) in modules {
        out.push_str("// ---- ");
        out.push_str(name);
        out.push_str(" ----\n");
        out.push_str(source);
        if !source.ends_with('\n') {
            out.push('\n');
        }
    }
    out
}

/// Everything a pipeline that evaluates or shades the noise includes: the constants, hash,
/// noise, contrast, shading and the material bind group at `group` (the [`super::GpuParams`]
/// uniform, the sampling table, the window pattern, the layers). Append the pipeline's own
/// code.
pub fn library(group: u32) -> String {
    noise_functions() + &material_module(group)
}

/// `material.wgsl` with the material bind group at `group`.
pub(crate) fn material_module(group: u32) -> String {
    compose(&[(
        MATERIAL.name,
        &MATERIAL.source.replace("NOISE_GROUP", &group.to_string()),
    )])
}

/// The library without a bindings module: the generated constants, hash, noise, contrast,
/// shading and the parameter structs. A bindings module (`material.wgsl`, or the export's
/// `texture_bindings.wgsl`) completes it with `gabor`, `gabor_layers`, `table_frequency` and
/// `window_offset`.
pub(crate) fn noise_functions() -> String {
    compose(&[
        ("constants (gpu::codes)", &super::codes::constants_module()),
        (HASH.name, HASH.source),
        (NOISE.name, NOISE.source),
        (CONTRAST.name, CONTRAST.source),
        (SHADING.name, SHADING.source),
        (PARAMS.name, PARAMS.source),
    ])
}

/// `window.wgsl` with the surface window's bind group at `group`: what a vertex stage that
/// gathers the window (`surface_window_mean`) appends to the [`library`].
pub fn window_module(group: u32) -> String {
    compose(&[(
        WINDOW.name,
        &WINDOW.source.replace("WINDOW_GROUP", &group.to_string()),
    )])
}

/// The compute shader of [`super::GpuNoise`]: the library at group 0 and `eval.wgsl`.
pub(crate) fn eval_shader() -> String {
    library(0) + &compose(&[(EVAL.name, EVAL.source)])
}

/// The surface window's passes: the library at group 0, the window at [`WINDOW_GROUP`].
pub(crate) fn surface_shader() -> String {
    library(0)
        + &window_module(WINDOW_GROUP)
        + &compose(&[
            ("constants (gpu::codes)", &super::codes::surface_constants()),
            (SURFACE.name, SURFACE.source),
        ])
}

/// The tangent window's passes: the library at group 0 and `tangent.wgsl`.
pub(crate) fn tangent_shader() -> String {
    library(0) + &compose(&[(TANGENT.name, TANGENT.source)])
}

/// The offline renderer's shader: the library at group 0, the window at [`WINDOW_GROUP`]
/// and `render.wgsl` with the varyings' `interpolation` attribute (`""`,
/// `"@interpolate(perspective, centroid)"` or `"@interpolate(perspective, sample)"`).
pub(crate) fn render_shader(interpolation: &str) -> String {
    library(0)
        + &window_module(WINDOW_GROUP)
        + &compose(&[(
            RENDER.name,
            &RENDER.source.replace("INTERPOLATION", interpolation),
        )])
}

/// The bake's texture-space stages: the offline renderer's shader (pixel centres) and
/// `texture.wgsl`.
pub(crate) fn texture_shader() -> String {
    render_shader("") + &compose(&[(TEXTURE.name, TEXTURE.source)])
}

/// The interface of a composed shader, parsed and validated once per process.
fn interface(
    cell: &'static OnceLock<std::result::Result<ShaderInterface, String>>,
    label: &str,
    source: fn() -> String,
) -> Result<&'static ShaderInterface> {
    cell.get_or_init(|| ShaderInterface::new(label, &source()).map_err(|e| e.to_string()))
        .as_ref()
        .map_err(|e| Error::Gpu(e.clone()))
}

/// The library's interface: the material group (group 0) with no entry point.
pub(crate) fn material_interface() -> Result<&'static ShaderInterface> {
    static CELL: OnceLock<std::result::Result<ShaderInterface, String>> = OnceLock::new();
    interface(&CELL, MATERIAL.name, || library(0))
}

/// [`eval_shader`]'s interface.
pub(crate) fn eval_interface() -> Result<&'static ShaderInterface> {
    static CELL: OnceLock<std::result::Result<ShaderInterface, String>> = OnceLock::new();
    interface(&CELL, EVAL.name, eval_shader)
}

/// [`surface_shader`]'s interface (also the window group's and the material's).
pub(crate) fn surface_interface() -> Result<&'static ShaderInterface> {
    static CELL: OnceLock<std::result::Result<ShaderInterface, String>> = OnceLock::new();
    interface(&CELL, SURFACE.name, surface_shader)
}

/// [`tangent_shader`]'s interface.
pub(crate) fn tangent_interface() -> Result<&'static ShaderInterface> {
    static CELL: OnceLock<std::result::Result<ShaderInterface, String>> = OnceLock::new();
    interface(&CELL, TANGENT.name, tangent_shader)
}

/// [`render_shader`]'s interface (its bindings do not depend on the interpolation).
pub(crate) fn render_interface() -> Result<&'static ShaderInterface> {
    static CELL: OnceLock<std::result::Result<ShaderInterface, String>> = OnceLock::new();
    interface(&CELL, RENDER.name, || render_shader(""))
}

/// Test helpers: naga validation and reflection of the composed shaders (the one copy the
/// GPU modules' tests use).
#[cfg(test)]
pub(crate) mod reflect {
    use wgpu::naga;

    /// Parses and validates `source` (all capabilities, as wgpu validates), panicking with
    /// naga's annotated message.
    pub fn validate(source: &str) -> naga::Module {
        let module = naga::front::wgsl::parse_str(source)
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string(source)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::all(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(source)));
        module
    }

    /// Member names and offsets, and the size, of the struct `name`.
    pub fn layout(module: &naga::Module, name: &str) -> (Vec<(String, u32)>, u32) {
        for (_, ty) in module.types.iter() {
            if ty.name.as_deref() == Some(name)
                && let naga::TypeInner::Struct { members, span } = &ty.inner
            {
                let members = members
                    .iter()
                    .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                    .collect();
                return (members, *span);
            }
        }
        panic!("no struct {name}");
    }

    /// The scalar literals of the constant `name` (one for a scalar, every leaf for an
    /// array or vector), as f64.
    pub fn constant(module: &naga::Module, name: &str) -> Vec<f64> {
        let (_, c) = module
            .constants
            .iter()
            .find(|(_, c)| c.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("no constant {name}"));
        let mut out = Vec::new();
        leaves(module, c.init, &mut out);
        out
    }

    fn leaves(module: &naga::Module, e: naga::Handle<naga::Expression>, out: &mut Vec<f64>) {
        match &module.global_expressions[e] {
            naga::Expression::Literal(l) => out.push(match *l {
                naga::Literal::F32(v) => v as f64,
                naga::Literal::U32(v) => v as f64,
                naga::Literal::I32(v) => v as f64,
                naga::Literal::AbstractFloat(v) => v,
                naga::Literal::AbstractInt(v) => v as f64,
                ref other => panic!("unexpected literal {other:?}"),
            }),
            naga::Expression::Compose { components, .. } => {
                for c in components {
                    leaves(module, *c, out);
                }
            }
            naga::Expression::Constant(c) => leaves(module, module.constants[*c].init, out),
            other => panic!("unexpected constant expression {other:?}"),
        }
    }

    /// `(group, binding)` of the global variable `name`.
    pub fn binding(module: &naga::Module, name: &str) -> (u32, u32) {
        let (_, var) = module
            .global_variables
            .iter()
            .find(|(_, v)| v.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("no global {name}"));
        let b = var
            .binding
            .as_ref()
            .unwrap_or_else(|| panic!("{name} is not bound"));
        (b.group, b.binding)
    }

    /// The workgroup size of every compute entry point.
    pub fn workgroup_sizes(module: &naga::Module) -> Vec<(String, [u32; 3])> {
        module
            .entry_points
            .iter()
            .filter(|e| e.stage == naga::ShaderStage::Compute)
            .map(|e| (e.name.clone(), e.workgroup_size))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::reflect::{binding, constant, layout, validate, workgroup_sizes};
    use super::*;
    use std::mem::offset_of;

    #[test]
    fn every_composed_shader_validates() {
        for source in [
            eval_shader(),
            surface_shader(),
            tangent_shader(),
            render_shader(""),
            render_shader("@interpolate(perspective, centroid)"),
            render_shader("@interpolate(perspective, sample)"),
            texture_shader(),
        ] {
            validate(&source);
        }
    }

    #[test]
    fn the_library_binds_at_any_group_with_a_caller_entry_point() {
        // What an embedding application does: the library at group 1, its own LUT and a
        // contrast attribute, the fragment logic from `gabornorm_unit_value`.
        let source = library(1)
            + &window_module(3)
            + r#"
@group(0) @binding(0) var lut_texture: texture_2d<f32>;
@group(0) @binding(1) var lut_sampler: sampler;
struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) contrast: f32,
}
@vertex
fn vs(@location(0) p: vec3<f32>, @builtin(vertex_index) i: u32) -> VertexOut {
    return VertexOut(vec4<f32>(p, 1.0), p, sqrt(surface_window_mean(i, p)));
}
@fragment
fn fs(v: VertexOut) -> @location(0) vec4<f32> {
    let u = gabornorm_unit_value(v.world, vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(1.0, 0.0, 0.0), 1.0, v.contrast);
    return vec4<f32>(sample_lut(lut_texture, lut_sampler, lut_coordinate(u, gabor.tone.target_contrast)), 1.0);
}
"#;
        let module = validate(&source);
        assert_eq!(binding(&module, "gabor"), (1, 0));
        assert_eq!(binding(&module, "window_values"), (3, 3));
    }

    #[test]
    fn the_table_lists_every_shader_file_with_hosts_and_twins_of_its_name() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut on_disk: Vec<String> = std::fs::read_dir(root.join("shaders"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        on_disk.sort();
        let mut listed: Vec<String> = SHADER_FILES.iter().map(|f| f.name.to_string()).collect();
        listed.sort();
        assert_eq!(listed, on_disk, "SHADER_FILES against shaders/");
        // `src/a/b.rs` and `src/a/b/mod.rs` are both named `b`.
        let stem = |path: &str| {
            let path = std::path::Path::new(path);
            let file = path.file_stem().unwrap().to_string_lossy().into_owned();
            if file == "mod" {
                let parent = path.parent().unwrap().file_name().unwrap();
                parent.to_string_lossy().into_owned()
            } else {
                file
            }
        };
        for file in SHADER_FILES {
            let name = file.name.strip_suffix(".wgsl").unwrap();
            for path in std::iter::once(file.host).chain(file.twin) {
                assert_eq!(stem(path), name, "{}: {path}", file.name);
                let text = std::fs::read_to_string(root.join(path))
                    .unwrap_or_else(|e| panic!("{}: {path}: {e}", file.name));
                assert!(
                    text.contains(file.name),
                    "{path} hosts or twins {} but does not name it",
                    file.name
                );
            }
            let source = std::fs::read_to_string(root.join("shaders").join(file.name)).unwrap();
            assert_eq!(source, file.source, "{} is stale", file.name);
            assert!(!file.provides.is_empty());
        }
    }

    #[test]
    fn the_shared_constants_are_declared_by_rust_alone() {
        // The shaders declare no constant the generated module holds, and each of its
        // constants is one a shader uses.
        let generated =
            crate::gpu::codes::constants_module() + &crate::gpu::codes::surface_constants();
        let names: Vec<&str> = generated
            .lines()
            .filter_map(|l| l.strip_prefix("const "))
            .map(|l| l.split([':', ' ']).next().unwrap())
            .collect();
        assert!(names.len() > 20, "{names:?}");
        let all: String = SHADER_FILES.iter().map(|f| f.source).collect();
        for name in &names {
            assert!(
                !all.contains(&format!("const {name}")),
                "{name} declared in a shader"
            );
            // Used, or a sibling code of one that is (`NOISE_COUNT_POISSON` is the `else`).
            let family = &name[..=name.rfind('_').unwrap_or(0)];
            assert!(
                all.contains(name) || all.contains(family),
                "{name} is not used by any shader"
            );
        }
        // Workgroup sizes, read back by reflection.
        for source in [eval_shader(), surface_shader(), tangent_shader()] {
            for (entry, size) in workgroup_sizes(&validate(&source)) {
                assert_eq!(size, [crate::gpu::codes::WORKGROUP_SIZE, 1, 1], "{entry}");
            }
        }
        let render = validate(&render_shader(""));
        assert_eq!(binding(&render, "window_values").0, WINDOW_GROUP);
        assert_eq!(constant(&render, "LN_20"), [crate::noise::LN_20 as f64]);
    }

    #[test]
    fn wgsl_struct_layouts_match_rust() {
        use super::super::params::*;
        let module = validate(&eval_shader());
        let (members, span) = layout(&module, "GaborParams");
        assert_eq!(span as usize, size_of::<GpuParams>());
        assert_eq!(
            members,
            vec![
                ("noise".to_string(), offset_of!(GpuParams, noise) as u32),
                (
                    "contrast".to_string(),
                    offset_of!(GpuParams, contrast) as u32
                ),
                ("tone".to_string(), offset_of!(GpuParams, tone) as u32),
            ]
        );
        let (layer_members, layer_span) = layout(&module, "LayerParams");
        assert_eq!(
            layer_span as usize,
            size_of::<super::super::params::GpuLayerParams>()
        );
        let names: Vec<&str> = layer_members.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["noise", "weights", "sigmas", "count"]);
        let offsets: Vec<u32> = layer_members.iter().map(|(_, o)| *o).collect();
        assert_eq!(offsets, [0, 144, 160, 176]);
        let (members, span) = layout(&module, "NoiseParams");
        assert_eq!(span as usize, size_of::<GpuNoiseParams>());
        // Every field is 4 bytes: member k sits at 4 k, in the Rust declaration order.
        let rust = [
            "inv_radius",
            "seed",
            "count_mode",
            "weight_mode",
            "fixed_count_2d",
            "fixed_count_3d",
            "poisson_threshold_2d",
            "poisson_threshold_3d",
            "frame",
            "max_impulses",
            "table_bits",
            "table_offset",
        ];
        let expected: Vec<(String, u32)> = rust
            .iter()
            .enumerate()
            .map(|(k, n)| (n.to_string(), 4 * k as u32))
            .collect();
        assert_eq!(members, expected);
        assert_eq!(offset_of!(GpuNoiseParams, table_bits), 40);
        let (members, span) = layout(&module, "ContrastParams");
        assert_eq!(span as usize, size_of::<GpuContrastParams>());
        let names: Vec<&str> = members.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            ["estimator", "samples", "stationarity", "accelerated"]
        );
        assert_eq!(
            members[2].1 as usize,
            offset_of!(GpuContrastParams, stationarity)
        );
        let (members, span) = layout(&module, "ToneParams");
        assert_eq!(span as usize, size_of::<GpuToneParams>());
        let names: Vec<&str> = members.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "sigma",
                "min_contrast",
                "target_contrast",
                "normalization",
                "output",
                "_pad0",
                "_pad1",
                "_pad2"
            ]
        );
        assert_eq!(members[4].1 as usize, offset_of!(GpuToneParams, output));
        assert_eq!(
            members[3].1 as usize,
            offset_of!(GpuToneParams, normalization)
        );
    }
}
