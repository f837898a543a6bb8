//! WGSL sources and their composition.
//!
//! Each file of `shaders/` has one job and states what it needs; a shader is the plain
//! concatenation of the modules it uses (WGSL declarations may appear in any order, so only
//! duplicates matter). The one substitution is the group index of the noise bind group in
//! `bindings.wgsl` (the token `NOISE_GROUP`), so that render pipelines can place it in any
//! group.
//!
//! | module | provides | needs |
//! |---|---|---|
//! | `hash.wgsl` | `pcg`, `cell_key`, `stream`, `unit_float` | - |
//! | `noise.wgsl` | `NoiseParams`, `gabor_2d`, `gabor_solid`, `gabor_surface` | hash, bindings |
//! | `contrast.wgsl` | `ContrastParams`, `windowed_variance`, `local_contrast` | noise, bindings |
//! | `shading.wgsl` | `ToneParams`, `normalize_value`, `lut_coordinate`, `sample_lut` | - |
//! | `bindings.wgsl` | `GaborParams`, `gabor`, `noise_table`, `window_pattern` | the three structs |
//! | `eval.wgsl` | compute entry points (group 1: points in, results out) | library at group 0 |

/// `shaders/hash.wgsl`.
pub const HASH_WGSL: &str = include_str!("../../shaders/hash.wgsl");
/// `shaders/noise.wgsl`.
pub const NOISE_WGSL: &str = include_str!("../../shaders/noise.wgsl");
/// `shaders/contrast.wgsl`.
pub const CONTRAST_WGSL: &str = include_str!("../../shaders/contrast.wgsl");
/// `shaders/shading.wgsl`.
pub const SHADING_WGSL: &str = include_str!("../../shaders/shading.wgsl");
/// `shaders/bindings.wgsl` (with the `NOISE_GROUP` token; see [`bindings`]).
pub const BINDINGS_WGSL: &str = include_str!("../../shaders/bindings.wgsl");
/// `shaders/eval.wgsl`.
pub const EVAL_WGSL: &str = include_str!("../../shaders/eval.wgsl");

/// Entry points of `eval.wgsl`.
pub const EVAL_2D_ENTRY: &str = "eval_2d_main";
pub const EVAL_SOLID_ENTRY: &str = "eval_solid_main";
pub const EVAL_SURFACE_ENTRY: &str = "eval_surface_main";
pub const VERTEX_CONTRAST_ENTRY: &str = "vertex_contrast_main";
/// `WORKGROUP_SIZE` of `eval.wgsl`.
pub const EVAL_WORKGROUP_SIZE: u32 = 64;

/// Concatenates named modules, each preceded by a `// ---- name ----` line (compile errors
/// then point at a recognizable place).
pub fn compose(modules: &[(&str, &str)]) -> String {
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

/// `bindings.wgsl` with the noise bind group at `group`: binding 0 the [`super::GpuParams`]
/// uniform, 1 the sampling table, 2 the window pattern.
pub fn bindings(group: u32) -> String {
    BINDINGS_WGSL.replace("NOISE_GROUP", &group.to_string())
}

/// Everything a pipeline that evaluates or shades the noise includes: hash, noise, contrast,
/// shading and the noise bind group at `group`. Append the pipeline's own entry points.
pub fn library(group: u32) -> String {
    let bindings = bindings(group);
    compose(&[
        ("hash.wgsl", HASH_WGSL),
        ("noise.wgsl", NOISE_WGSL),
        ("contrast.wgsl", CONTRAST_WGSL),
        ("shading.wgsl", SHADING_WGSL),
        ("bindings.wgsl", &bindings),
    ])
}

/// The compute shader of [`super::GpuNoise`]: the library at group 0 and `eval.wgsl`.
pub fn eval_shader() -> String {
    library(0) + &compose(&[("eval.wgsl", EVAL_WGSL)])
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::offset_of;
    use wgpu::naga;

    fn validate(source: &str) -> naga::Module {
        let module = naga::front::wgsl::parse_str(source)
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string(source)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(source)));
        module
    }

    /// Member offsets and size of the struct `name`.
    fn layout(module: &naga::Module, name: &str) -> (Vec<(String, u32)>, u32) {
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

    #[test]
    fn eval_shader_validates() {
        validate(&eval_shader());
    }

    #[test]
    fn library_validates_at_any_group_with_a_render_entry_point() {
        // What a render pipeline does: library at group 1, its own LUT bindings, a vertex
        // stage computing the contrast and a fragment stage shading.
        let source = library(1)
            + r#"
@group(0) @binding(0) var lut_texture: texture_2d<f32>;
@group(0) @binding(1) var lut_sampler: sampler;
struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) contrast: f32,
}
@vertex
fn vs(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>, @location(2) t: vec3<f32>) -> VertexOut {
    return VertexOut(vec4<f32>(p, 1.0), p, local_contrast(p, n, t));
}
@fragment
fn fs(v: VertexOut) -> @location(0) vec4<f32> {
    let n = gabor_surface(v.world, vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(1.0, 0.0, 0.0)).x;
    let tone = gabor.tone;
    let u = normalize_value(n, v.contrast, tone.normalization == TONE_NORMALIZATION_VERTEX, tone.sigma, tone.min_contrast);
    let c = sample_lut(lut_texture, lut_sampler, lut_coordinate(u, tone.target_contrast));
    return vec4<f32>(c, 1.0);
}
"#;
        validate(&source);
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
            "_pad0",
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
            ["sigma", "min_contrast", "target_contrast", "normalization"]
        );
        assert_eq!(
            members[3].1 as usize,
            offset_of!(GpuToneParams, normalization)
        );
    }
}
