//! `gabornorm.json`, the export's manifest: what a host needs to bind the exported stages
//! without reading them: the files, the resources by group and binding (with their GLSL
//! names), the vertex attributes by location (glTF and three.js names, defaults), the
//! `ExportFrame` uniform's layout and the look's values for it, the render's camera, and
//! every noise uniform by name.

use serde_json::{Value, json};

use super::targets::{FRAGMENT_ENTRY, ShaderTarget, Translated, VERTEX_ENTRY};
use super::texture_bindings::DataTexture;
use super::{ATTRIBUTES, ExportFile, ExportLook};
use crate::gpu::{GpuLayerParams, GpuNoiseParams, GpuParams};

/// The manifest's file name.
pub const MANIFEST_FILE: &str = "gabornorm.json";
/// The `gabor` uniform (`GpuParams`, 96 bytes).
pub const PARAMS_FILE: &str = "gabornorm_params.bin";
/// The `gabor_layers` uniform (`GpuLayerParams`, 192 bytes).
pub const LAYERS_FILE: &str = "gabornorm_layers.bin";
/// The sampling tables, vec4 of f32 (cycles per noise cell, w 0), the layers one after another.
pub const TABLE_FILE: &str = "gabornorm_table.bin";
/// The tangent window's pattern, vec2 of f32.
pub const PATTERN_FILE: &str = "gabornorm_pattern.bin";
/// The data texture of the WebGL2 target.
pub const DATA_FILE: &str = "gabornorm_data.bin";
/// The LUT texture.
pub const LUT_FILE: &str = "gabornorm_lut.png";

/// The manifest of `look` exported for `target` as `files`.
pub fn manifest(
    look: &ExportLook,
    target: ShaderTarget,
    translated: &Translated,
    texture: Option<&DataTexture>,
    files: &[ExportFile],
) -> Value {
    let glsl = translated.glsl.as_ref();
    let glsl_sampler = |variable: &str| {
        glsl.and_then(|g| g.samplers.iter().find(|(v, _)| v == variable))
            .map(|(_, name)| name.clone())
    };
    let stages: Vec<Value> = translated
        .files
        .iter()
        .map(|f| {
            let stage = if f.suffix.starts_with(".vert") {
                "vertex"
            } else if f.suffix.starts_with(".frag") {
                "fragment"
            } else {
                "both"
            };
            json!({
                "file": format!("gabornorm{}", f.suffix),
                "stage": stage,
                "entry_points": match (target, stage) {
                    (ShaderTarget::Glsl | ShaderTarget::GlslEs, _) => json!("main"),
                    _ => json!({"vertex": VERTEX_ENTRY, "fragment": FRAGMENT_ENTRY}),
                },
            })
        })
        .collect();

    let mut resources = Vec::new();
    match texture {
        Some(texture) => resources.push(json!({
            "group": 0, "binding": 0, "wgsl": "gabor_data", "glsl": glsl_sampler("gabor_data"),
            "kind": "texture", "file": super::manifest::DATA_FILE,
            "format": "RGBA32UI (four little-endian u32 a texel, row-major); three.js: \
                       RGBAIntegerFormat, UnsignedIntType, internalFormat 'RGBA32UI'",
            "width": texture.width, "height": texture.height, "filter": "nearest (texelFetch)",
            "layout": "texels 0-5 the gabor uniform's words, 6-17 gabor_layers', 18 (pattern \
                       row, table row); the window pattern from its row (two vec2 a texel), the \
                       sampling tables from theirs (one vec4 a texel); floats as their bits",
        })),
        None => {
            resources.push(json!({
                "group": 0, "binding": 0, "wgsl": "gabor", "kind": "uniform buffer",
                "file": PARAMS_FILE, "bytes": size_of::<GpuParams>(),
            }));
            resources.push(json!({
                "group": 0, "binding": 1, "wgsl": "noise_table", "kind": "read-only storage buffer",
                "file": TABLE_FILE, "bytes": 16 * look.data.tables.len(),
            }));
            resources.push(json!({
                "group": 0, "binding": 2, "wgsl": "window_pattern", "kind": "read-only storage buffer",
                "file": PATTERN_FILE, "bytes": 8 * look.data.pattern.len().max(1),
            }));
            resources.push(json!({
                "group": 0, "binding": 3, "wgsl": "gabor_layers", "kind": "uniform buffer",
                "file": LAYERS_FILE, "bytes": size_of::<GpuLayerParams>(),
            }));
        }
    }
    let blocks: Vec<Value> = glsl
        .map(|g| {
            g.uniform_blocks
                .iter()
                .map(|(stage, name)| json!({"stage": stage, "block": name}))
                .collect()
        })
        .unwrap_or_default();
    resources.push(json!({
        "group": 1, "binding": 0, "wgsl": "export_frame", "kind": "uniform buffer",
        "glsl_blocks": blocks,
        "members": translated.frame_layout.iter()
            .map(|(name, offset, ty)| json!({"name": name, "offset": offset, "type": ty}))
            .collect::<Vec<_>>(),
        "note": "every member is a mat4x4<f32> or vec4<f32> (std140 and WGSL layouts agree)",
    }));
    resources.push(json!({
        "group": 1, "binding": 1, "wgsl": "lut_texture", "glsl": glsl_sampler("lut_texture"),
        "kind": "texture", "file": LUT_FILE, "width": crate::lut::LUT_SIZE, "height": look.lut_rows,
        "colour_space": "the texels are sRGB-encoded colours; sample them WITHOUT sRGB decoding \
                         (an RGBA8 unorm texture; three.js: colorSpace NoColorSpace, flipY false), \
                         the shader decodes after filtering, as gabornorm's renderers do",
        "filter": "linear, no mipmaps", "wrap": "clamp to edge",
    }));
    resources.push(json!({
        "group": 1, "binding": 2, "wgsl": "lut_sampler", "kind": "sampler",
        "note": "linear, clamp to edge (GLSL: combined with lut_texture)",
    }));

    let attributes: Vec<Value> = ATTRIBUTES
        .iter()
        .enumerate()
        .map(|(location, (gltf, components, default))| {
            let glsl_name = glsl.and_then(|g| {
                g.attributes
                    .iter()
                    .find(|(l, _)| *l == location as u32)
                    .map(|(_, n)| n.clone())
            });
            let three = match *gltf {
                "POSITION" => "position".to_string(),
                "NORMAL" => "normal".to_string(),
                other => other.to_lowercase(),
            };
            json!({
                "location": location, "gltf": gltf, "three": three, "glsl": glsl_name,
                "components": components, "used": look.attributes_used[location],
                "default": default,
            })
        })
        .collect();

    let (light, lambert) = look.light();
    let camera = &look.camera;
    let listed: Vec<&str> = files.iter().map(|f| f.name.as_str()).collect();
    json!({
        "format": "gabornorm shader export 1",
        "generator": concat!("gabornorm ", env!("CARGO_PKG_VERSION")),
        "target": target.name(),
        "bindings": if texture.is_some() { "data texture" } else { "buffers" },
        "clip_space": "view_proj is the host's own: the stages apply it and adjust nothing",
        "files": listed,
        "stages": stages,
        "resources": resources,
        "attributes": attributes,
        "frame": {
            "noise_frame": look.noise_frame().to_array(),
            "light": light.to_array(),
            "flags": [lambert as u32 as f32, 0.0, 0.0, 0.0],
            "forward_w": if look.filter { 1.0 } else { 0.0 },
            "about": "model: the node's world matrix; normal_matrix: its inverse transpose; \
                      view_proj: world to clip; noise_frame: xyz centre, w scale (the noise is \
                      evaluated at (world - centre) / scale); eye: xyz world, w 1 perspective / \
                      0 orthographic; forward: xyz viewing direction, w the footprint filter (1 \
                      a pixel, 0 off); light: xyz towards the light, w ambient; flags: x 1 \
                      Lambert / 0 unlit, y 1 to encode sRGB in the shader (a WebGL canvas) / 0 \
                      when the target is an sRGB format",
        },
        "camera": {
            "width": camera.width, "height": camera.height,
            "view_proj_minus_one_to_one": camera.view_proj_minus_one_to_one.to_cols_array(),
            "view_proj_zero_to_one": camera.view_proj_zero_to_one.to_cols_array(),
            "eye": camera.eye.to_array(), "forward": camera.forward.to_array(),
            "about": "the camera `gabornorm render` uses for this mesh and look, in the file's \
                      world coordinates; matrices column-major",
        },
        "background": look.background.to_array(),
        "uniforms": uniforms(look),
    })
}

/// Every noise uniform by name, decoded from the bytes the files hold.
fn uniforms(look: &ExportLook) -> Value {
    let p = &look.data.params;
    let l = &look.data.layers;
    let extra = l.count[0].min(3) as usize;
    json!({
        "noise": noise_uniforms(&p.noise),
        "contrast": {
            "estimator": p.contrast.estimator, "samples": p.contrast.samples,
            "stationarity": p.contrast.stationarity,
        },
        "tone": {
            "sigma": p.tone.sigma, "min_contrast": p.tone.min_contrast,
            "target_contrast": p.tone.target_contrast, "normalization": p.tone.normalization,
            "output": p.tone.output,
        },
        "layers": {
            "count": l.count[0], "weights": l.weights, "sigmas": l.sigmas,
            "noise": l.noise[..extra].iter().map(noise_uniforms).collect::<Vec<_>>(),
        },
        "table_entries": look.data.tables.len(),
        "filter": look.filter,
        "codes": "count_mode 0 fixed / 1 Poisson; weight_mode 0 uniform / 1 Bernoulli; frame 0 \
                  tangent / 1 world / 2 isotropic; estimator 0 squared / 1 envelope; \
                  normalization 0 raw (divide by sigma) / 1 by the vertex contrast; output 0 \
                  value / 1 phase sine / 2 sawtooth / 3 square / 4 intensity",
    })
}

fn noise_uniforms(n: &GpuNoiseParams) -> Value {
    json!({
        "inv_radius": n.inv_radius, "seed": n.seed, "count_mode": n.count_mode,
        "weight_mode": n.weight_mode, "fixed_count_2d": n.fixed_count_2d,
        "fixed_count_3d": n.fixed_count_3d, "poisson_threshold_2d": n.poisson_threshold_2d,
        "poisson_threshold_3d": n.poisson_threshold_3d, "frame": n.frame,
        "max_impulses": n.max_impulses, "table_bits": n.table_bits, "table_offset": n.table_offset,
    })
}
