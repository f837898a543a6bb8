//! WGSL sources and their composition.
//!
//! Each file of `shaders/` has one job and states what it needs; a shader is the plain
//! concatenation of the modules it uses (WGSL declarations may appear in any order, so only
//! duplicates matter). The substitutions are the group indices of the material bind group in
//! `bindings.wgsl` (the token `NOISE_GROUP`) and of the surface window in `window.wgsl`
//! (`WINDOW_GROUP`), so that a caller's pipeline can place them in any group, and the
//! varyings' interpolation in `render.wgsl` (`INTERPOLATION`).
//!
//! | module | provides | needs |
//! |---|---|---|
//! | `hash.wgsl` | `pcg`, `cell_key`, `stream`, `unit_float` | - |
//! | `noise.wgsl` | `NoiseParams`, `gabor_2d`, `gabor_solid`, `gabor_surface` | hash, bindings |
//! | `contrast.wgsl` | `ContrastParams`, `window_energy`, `windowed_variance`, `local_contrast` | noise, bindings |
//! | `shading.wgsl` | `ToneParams`, `gabornorm_unit_value`, `shade_fragment`, `lut_coordinate`, `sample_lut`, `lit_colour` | noise, bindings |
//! | `params.wgsl` | `GaborParams`, `LayerParams` | the three structs |
//! | `bindings.wgsl` | `gabor`, `gabor_layers`, `table_frequency`, `window_offset` in buffers | params |
//! | `texture_bindings.wgsl` | the same names from one data texture (`export`, WebGL2) | params |
//! | `window.wgsl` | `surface_window_sums`, `surface_window_mean` (the surface window's group) | bindings |
//! | `eval.wgsl` | compute entry points over point arrays (group 1) | library at group 0 |
//! | `surface.wgsl` | the surface window's passes (group 1) | library at 0, window at 2 |
//! | `tangent.wgsl` | the tangent window's passes (group 1) | library at 0 |
//! | `render.wgsl` | the offline renderer's vertex and fragment stages (group 1) | library at 0, window at 2 |
//! | `export.wgsl` | the stages `crate::export` writes for other engines (group 1) | functions, a bindings module at 0 |

/// `shaders/hash.wgsl`.
const HASH_WGSL: &str = include_str!("../../shaders/hash.wgsl");
/// `shaders/noise.wgsl`.
const NOISE_WGSL: &str = include_str!("../../shaders/noise.wgsl");
/// `shaders/contrast.wgsl`.
const CONTRAST_WGSL: &str = include_str!("../../shaders/contrast.wgsl");
/// `shaders/shading.wgsl`.
const SHADING_WGSL: &str = include_str!("../../shaders/shading.wgsl");
/// `shaders/params.wgsl`.
const PARAMS_WGSL: &str = include_str!("../../shaders/params.wgsl");
/// `shaders/bindings.wgsl` (with the `NOISE_GROUP` token).
const BINDINGS_WGSL: &str = include_str!("../../shaders/bindings.wgsl");
/// `shaders/window.wgsl` (with the `WINDOW_GROUP` token).
const WINDOW_WGSL: &str = include_str!("../../shaders/window.wgsl");
/// `shaders/eval.wgsl`.
const EVAL_WGSL: &str = include_str!("../../shaders/eval.wgsl");
/// `shaders/surface.wgsl`.
const SURFACE_WGSL: &str = include_str!("../../shaders/surface.wgsl");
/// `shaders/tangent.wgsl`.
const TANGENT_WGSL: &str = include_str!("../../shaders/tangent.wgsl");
/// `shaders/render.wgsl` (with the `INTERPOLATION` token).
const RENDER_WGSL: &str = include_str!("../../shaders/render.wgsl");
/// `shaders/texture.wgsl`.
const TEXTURE_WGSL: &str = include_str!("../../shaders/texture.wgsl");

/// Workgroup size of every compute entry point (`WORKGROUP_SIZE`, `SURFACE_WORKGROUP_SIZE`,
/// `REFINE_WORKGROUP_SIZE`; checked by reflection).
pub(crate) const WORKGROUP_SIZE: u32 = 64;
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

/// Everything a pipeline that evaluates or shades the noise includes: hash, noise, contrast,
/// shading and the material bind group at `group` (binding 0 the [`super::GpuParams`]
/// uniform, 1 the sampling table, 2 the window pattern). Append the pipeline's own code.
pub fn library(group: u32) -> String {
    noise_functions() + &bindings_module(group)
}

/// `bindings.wgsl` with the material bind group at `group`.
pub(crate) fn bindings_module(group: u32) -> String {
    compose(&[(
        "bindings.wgsl",
        &BINDINGS_WGSL.replace("NOISE_GROUP", &group.to_string()),
    )])
}

/// The library without a bindings module: hash, noise, contrast, shading and the parameter
/// structs. A bindings module (`bindings.wgsl`, or the export's `texture_bindings.wgsl`)
/// completes it with `gabor`, `gabor_layers`, `table_frequency` and `window_offset`.
pub(crate) fn noise_functions() -> String {
    compose(&[
        ("hash.wgsl", HASH_WGSL),
        ("noise.wgsl", NOISE_WGSL),
        ("contrast.wgsl", CONTRAST_WGSL),
        ("shading.wgsl", SHADING_WGSL),
        ("params.wgsl", PARAMS_WGSL),
    ])
}

/// `window.wgsl` with the surface window's bind group at `group`: what a vertex stage that
/// gathers the window (`surface_window_mean`) appends to the [`library`].
pub fn window_module(group: u32) -> String {
    compose(&[(
        "window.wgsl",
        &WINDOW_WGSL.replace("WINDOW_GROUP", &group.to_string()),
    )])
}

/// The compute shader of [`super::GpuNoise`]: the library at group 0 and `eval.wgsl`.
pub(crate) fn eval_shader() -> String {
    library(0) + &compose(&[("eval.wgsl", EVAL_WGSL)])
}

/// The surface window's passes: the library at group 0, the window at [`WINDOW_GROUP`].
pub(crate) fn surface_shader() -> String {
    library(0) + &window_module(WINDOW_GROUP) + &compose(&[("surface.wgsl", SURFACE_WGSL)])
}

/// The tangent window's passes: the library at group 0 and `tangent.wgsl`.
pub(crate) fn tangent_shader() -> String {
    library(0) + &compose(&[("tangent.wgsl", TANGENT_WGSL)])
}

/// The offline renderer's shader: the library at group 0, the window at [`WINDOW_GROUP`]
/// and `render.wgsl` with the varyings' `interpolation` attribute (`""`,
/// `"@interpolate(perspective, centroid)"` or `"@interpolate(perspective, sample)"`).
pub(crate) fn render_shader(interpolation: &str) -> String {
    library(0)
        + &window_module(WINDOW_GROUP)
        + &compose(&[(
            "render.wgsl",
            &RENDER_WGSL.replace("INTERPOLATION", interpolation),
        )])
}

/// The bake's texture-space stages: the offline renderer's shader (pixel centres) and
/// `texture.wgsl`.
pub(crate) fn texture_shader() -> String {
    render_shader("") + &compose(&[("texture.wgsl", TEXTURE_WGSL)])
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
    fn constants_shared_with_rust_agree() {
        use crate::contrast::surface::STENCIL;
        use crate::gpu::material::binding as material;
        use crate::noise::LN_20;
        let render = validate(&render_shader(""));
        assert_eq!(constant(&render, "LN_20"), [LN_20 as f64]);
        assert_eq!(
            constant(&render, "KEPT_SAMPLES"),
            [crate::noise::KEPT_SAMPLES as f64]
        );
        assert_eq!(
            constant(&render, "LUT_BLUR_MAX"),
            [crate::lut::LUT_BLUR_MAX as f64]
        );
        let surface = validate(&surface_shader());
        let stencil: Vec<f64> = STENCIL.iter().flatten().map(|&v| v as f64).collect();
        assert_eq!(constant(&surface, "SURFACE_STENCIL"), stencil);
        // The encodings of the uniforms' enums (`gpu::params`).
        for (name, value) in [
            ("NOISE_COUNT_FIXED", 0),
            ("NOISE_COUNT_POISSON", 1),
            ("NOISE_WEIGHTS_UNIFORM", 0),
            ("NOISE_WEIGHTS_BERNOULLI", 1),
            ("NOISE_FRAME_TANGENT", 0),
            ("NOISE_FRAME_WORLD", 1),
            ("NOISE_FRAME_ISOTROPIC", 2),
            ("CONTRAST_SQUARED", 0),
            ("CONTRAST_ENVELOPE", 1),
            ("TONE_NORMALIZATION_NONE", 0),
            ("TONE_NORMALIZATION_VERTEX", 1),
        ] {
            assert_eq!(constant(&render, name), [value as f64], "{name}");
        }
        let refine = validate(&tangent_shader());
        assert_eq!(
            constant(&refine, "REFINE_NO_LANDING"),
            [crate::gpu::contrast::tangent::NO_LANDING as f64]
        );
        // Workgroup sizes.
        for source in [eval_shader(), surface_shader(), tangent_shader()] {
            for (entry, size) in workgroup_sizes(&validate(&source)) {
                assert_eq!(size, [WORKGROUP_SIZE, 1, 1], "{entry}");
            }
        }
        // Group and binding indices.
        assert_eq!(binding(&render, "gabor"), (0, material::PARAMS));
        assert_eq!(binding(&render, "noise_table"), (0, material::TABLE));
        assert_eq!(binding(&render, "window_pattern"), (0, material::PATTERN));
        assert_eq!(binding(&surface, "window_samples"), (WINDOW_GROUP, 0));
        assert_eq!(binding(&render, "window_values"), (WINDOW_GROUP, 3));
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
        assert_eq!(names, ["estimator", "samples", "stationarity", "_pad0"]);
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
        // The passes' own uniforms.
        let (_, span) = layout(&validate(&surface_shader()), "SurfaceParams");
        assert_eq!(
            span as usize,
            crate::gpu::contrast::surface::SURFACE_PARAMS_SIZE
        );
        let (members, span) = layout(&validate(&tangent_shader()), "RefineParams");
        assert_eq!(
            span as usize,
            crate::gpu::contrast::tangent::REFINE_PARAMS_SIZE
        );
        let names: Vec<&str> = members.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["first", "count", "store_energies", "_pad0"]);
        let (_, span) = layout(&validate(&render_shader("")), "Frame");
        assert_eq!(
            span as usize,
            size_of::<crate::gpu::render::GpuFrameParams>()
        );
    }
}
