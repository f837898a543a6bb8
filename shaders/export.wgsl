// export.wgsl: the stages `gabornorm shader` exports for other engines (the GPU side of
// src/export/mod.rs): a vertex stage that places a baked mesh (`bake`'s attributes) and
// hands its noise coordinates and per-vertex contrast to the rasterizer, and a fragment stage
// that shades it like the offline renderer (`render.wgsl`'s fs_rgb, the seed's Figure 4):
// surface noise at the interpolated point, divided by the interpolated `_CONTRAST`, times
// the contrast map, through the LUT, lit. All frame inputs are f32, so an engine's float-only
// uniform API can fill them.
//
// Needs: the library (hash, noise, contrast, shading, params) and a bindings module at
// group 0 (material.wgsl: buffers; texture_bindings.wgsl: one data texture).

struct ExportFrame {
    // The node's local to world matrix (POSITION is in the node's space).
    model: mat4x4<f32>,
    // The inverse transpose of `model` (for NORMAL).
    normal_matrix: mat4x4<f32>,
    // World to clip space, in the host API's own clip convention.
    view_proj: mat4x4<f32>,
    // The noise frame (`extras.gabornorm.noise_centre`, `noise_scale`): xyz the centre, w
    // the scale; the noise is evaluated at (world - centre) / scale.
    noise_frame: vec4<f32>,
    // xyz: the eye in world space; w: 1 for a perspective camera, 0 for an orthographic one.
    eye: vec4<f32>,
    // xyz: the unit viewing direction (orthographic rays); w: the footprint filter, 0 off,
    // else the shaded sample's footprint in units of the pixel derivatives (1 a pixel).
    forward: vec4<f32>,
    // xyz: unit direction towards the light; w: the ambient fraction.
    light: vec4<f32>,
    // x: 1 Lambert lighting, 0 unlit; y: 1 encode sRGB here (a target that does not, such
    // as a WebGL canvas), 0 the render target encodes (an sRGB format); zw unused.
    flags: vec4<f32>,
}

@group(1) @binding(0) var<uniform> export_frame: ExportFrame;
// 256 x 1 (or a LutStack, 256 x rows, for filtered looks), RGBA8 unorm holding the sRGB
// encoding (not decoded on sampling), linear filtering, clamped to the edges.
@group(1) @binding(1) var lut_texture: texture_2d<f32>;
@group(1) @binding(2) var lut_sampler: sampler;

// A baked vertex: POSITION, NORMAL, _CONTRAST, then what the look uses (an engine binds a
// constant where the file has no such attribute: the defaults in the export's JSON).
struct ExportVertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    // `_CONTRAST`: the vertex contrast C = sqrt(V) (0 for raw looks).
    @location(2) contrast: f32,
    // `_DIRECTION`: the tangent field's direction, in the node's space.
    @location(3) direction: vec3<f32>,
    // `_CONTRAST_MAP` (1 without a map).
    @location(4) contrast_map: f32,
    // `_FREQUENCY_SCALE` (1 without a frequency field).
    @location(5) frequency_scale: f32,
    // `_LAYER_CONTRAST`: the vertex contrasts of layers 1..3 (0 with one noise).
    @location(6) layer_contrast: vec3<f32>,
    // `_DOMINANCE` (-1 without a dominance map).
    @location(7) dominance: f32,
}

struct ExportVarying {
    @builtin(position) clip: vec4<f32>,
    // The noise coordinates (world - centre) / scale.
    @location(0) point: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) direction: vec3<f32>,
    @location(3) contrast: f32,
    @location(4) contrast_map: f32,
    @location(5) frequency_scale: f32,
    @location(6) layer_contrast: vec3<f32>,
    @location(7) dominance: f32,
}

@vertex
fn gabornorm_vertex(v: ExportVertex) -> ExportVarying {
    let world = export_frame.model * vec4<f32>(v.position, 1.0);
    let frame = export_frame.noise_frame;
    var out: ExportVarying;
    out.clip = export_frame.view_proj * world;
    out.point = (world.xyz - frame.xyz) / frame.w;
    out.normal = (export_frame.normal_matrix * vec4<f32>(v.normal, 0.0)).xyz;
    out.direction = (export_frame.model * vec4<f32>(v.direction, 0.0)).xyz;
    out.contrast = v.contrast;
    out.contrast_map = v.contrast_map;
    out.frequency_scale = v.frequency_scale;
    out.layer_contrast = v.layer_contrast;
    out.dominance = v.dominance;
    return out;
}

@fragment
fn gabornorm_fragment(in: ExportVarying) -> @location(0) vec4<f32> {
    load_noise_data();
    let dpx = dpdx(in.point);
    let dpy = dpdy(in.point);
    let frame = export_frame.noise_frame;
    let eye = (export_frame.eye.xyz - frame.xyz) / frame.w;
    let view = select(-export_frame.forward.xyz, eye - in.point, export_frame.eye.w > 0.5);
    let fragment = SurfaceFragment(in.point, in.normal, in.direction, in.contrast, in.contrast_map, in.frequency_scale, in.layer_contrast, in.dominance);
    let s = shade_fragment(fragment, view, dpx, dpy, export_frame.forward.w);
    let srgb = sample_lut_blurred(lut_texture, lut_sampler, lut_coordinate(s.unit_value, gabor.tone.target_contrast), s.blur);
    var colour = lit_colour(srgb, s.normal, export_frame.flags.x > 0.5, export_frame.light);
    if export_frame.flags.y > 0.5 {
        colour = vec3<f32>(linear_to_srgb(colour.x), linear_to_srgb(colour.y), linear_to_srgb(colour.z));
    }
    return vec4<f32>(colour, 1.0);
}
