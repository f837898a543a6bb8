// render.wgsl: the render pipelines of `gpu::render` (DESIGN.md section 3, the seed's
// Figure 4): a vertex stage that delivers the per-vertex contrast C = sqrt(V) to the
// rasterizer (raw: none; vertex-stage real-time: estimated here every frame, with the same
// `window_energy` / `surface_window_mean` as the compute passes; otherwise read from the
// vertex buffer a compute pass wrote, every frame or cached), and a fragment stage that evaluates the surface noise at the interpolated point,
// divides by max(C, minC sigma), applies the target contrast and the LUT, and lights the
// result exactly like the CPU renderer (src/render/cpu.rs, src/shading.rs).
//
// Needs: the whole library at group 0 (hash, noise, contrast, shading, bindings) and
// window.wgsl at group 2 (used by `vs_realtime_surface` only).
// The token INTERPOLATION is replaced by the interpolation attribute of the varyings when the
// shader is composed (`gpu::shaders::render_shader`): `@interpolate(perspective, sample)` for
// per-sample shading (MSAA samples shaded like the CPU's subpixel rays), `@interpolate(perspective,
// centroid)` for per-pixel MSAA, nothing (pixel centres) without MSAA.

// Mirrors `gpu::render::GpuFrameParams` (128 bytes).
struct Frame {
    // World to clip space (wgpu conventions: y up, depth in [0, 1]), adjusted to the tile.
    view_proj: mat4x4<f32>,
    // xyz: eye position; w: 1 for a perspective camera, 0 for an orthographic one.
    eye: vec4<f32>,
    // xyz: unit viewing direction (the orthographic rays' direction); w: the footprint filter,
    // 0 off, else the sample's footprint in units of the pixel derivatives.
    forward: vec4<f32>,
    // xyz: unit direction towards the light; w: ambient fraction.
    light: vec4<f32>,
    // x: LIGHTING_UNLIT or LIGHTING_LAMBERT; yzw unused.
    mode: vec4<u32>,
}

// `mode.x`: LIGHTING_UNLIT or LIGHTING_LAMBERT (`gpu::codes::lighting`).

@group(1) @binding(0) var<uniform> frame: Frame;
// 256 x 1, Rgba8Unorm, `Lut::as_rgba8()`, or 256 x rows, `LutStack::as_rgba8()` for filtered
// renders (see shading.wgsl's `sample_lut_blurred`).
@group(1) @binding(1) var lut_texture: texture_2d<f32>;
@group(1) @binding(2) var lut_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    // The mesh's unit normal.
    @location(1) normal: vec3<f32>,
    // The tangent field's direction at the vertex (UV tangent or the global direction), not
    // yet projected onto the tangent plane.
    @location(2) direction: vec3<f32>,
    // The contrast map's value (1 without a map).
    @location(5) contrast_map: f32,
    // The frequency scale (1 without a frequency field).
    @location(6) frequency_scale: f32,
    // Layered noise: the vertex contrasts of layers 1..3, and the dominance map (< 0: none).
    @location(7) layer_contrast: vec3<f32>,
    @location(8) dominance: f32,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) INTERPOLATION world: vec3<f32>,
    @location(1) INTERPOLATION normal: vec3<f32>,
    @location(2) INTERPOLATION direction: vec3<f32>,
    // The vertex contrast C = sqrt(V) (0 for raw renders).
    @location(3) INTERPOLATION contrast: f32,
    // The contrast map, interpolated like the contrast.
    @location(4) INTERPOLATION contrast_map: f32,
    @location(5) INTERPOLATION frequency_scale: f32,
    @location(6) INTERPOLATION layer_contrast: vec3<f32>,
    @location(7) INTERPOLATION dominance: f32,
}

fn vertex_out(v: VertexIn, contrast: f32) -> VertexOut {
    var out: VertexOut;
    out.clip = frame.view_proj * vec4<f32>(v.position, 1.0);
    out.world = v.position;
    out.normal = v.normal;
    out.direction = v.direction;
    out.contrast = contrast;
    out.contrast_map = v.contrast_map;
    out.frequency_scale = v.frequency_scale;
    out.layer_contrast = v.layer_contrast;
    out.dominance = v.dominance;
    return out;
}

// Raw noise: no contrast.
@vertex
fn vs_raw(v: VertexIn) -> VertexOut {
    return vertex_out(v, 0.0);
}

// Real-time in the vertex stage, tangent window: the windowed variance at the vertex's
// shading point (`ShadedMesh::vertex_point`), estimated every frame (single pass).
@vertex
fn vs_realtime(v: VertexIn) -> VertexOut {
    let n = normalize_or(v.normal, vec3<f32>(0.0, 1.0, 0.0));
    let t = projected_tangent(n, v.direction);
    return vertex_out(v, local_contrast(v.position, n, t, v.frequency_scale));
}

// Real-time in the vertex stage, surface window: the Gaussian-weighted mean of the sample
// energies a compute pass evaluated before this frame (window.wgsl), gathered at the vertex.
@vertex
fn vs_realtime_surface(v: VertexIn, @builtin(vertex_index) index: u32) -> VertexOut {
    return vertex_out(v, sqrt(max(surface_window_mean(index, v.position), 0.0)));
}

// Contrast from a buffer a compute pass wrote (cached, or every frame), as a vertex
// attribute.
@vertex
fn vs_cached(v: VertexIn, @location(3) contrast: f32) -> VertexOut {
    return vertex_out(v, contrast);
}

// The fragment shaded by `shade_fragment` (shading.wgsl): its interpolated attributes and
// the direction towards the viewer.
fn shade_point(in: VertexOut, dpx: vec3<f32>, dpy: vec3<f32>) -> Shaded {
    let view = select(-frame.forward.xyz, frame.eye.xyz - in.world, frame.eye.w > 0.5);
    let fragment = SurfaceFragment(in.world, in.normal, in.direction, in.contrast, in.contrast_map, in.frequency_scale, in.layer_contrast, in.dominance);
    return shade_fragment(fragment, view, dpx, dpy, frame.forward.w);
}

// The LUT colour, linearized and lit (`Lighting::shade`); the Rgba8UnormSrgb target encodes
// it and MSAA resolves average in linear light, as the CPU averages its subpixel samples.
@fragment
fn fs_rgb(in: VertexOut) -> @location(0) vec4<f32> {
    let dpx = dpdx(in.world);
    let dpy = dpdy(in.world);
    let s = shade_point(in, dpx, dpy);
    let srgb = sample_lut_blurred(lut_texture, lut_sampler, lut_coordinate(s.unit_value, gabor.tone.target_contrast), s.blur);
    return vec4<f32>(lit_colour(srgb, s.normal, frame.mode.x == LIGHTING_LAMBERT, frame.light), 1.0);
}

// The interpolated vertex contrast as a heat map (`ViewShading::ContrastHeat`): C / sigma
// at LUT coordinate C / sigma - 0.5, so the global sigma sits in the middle of the heat LUT
// bound at group 1 and 0.5 to 1.5 sigma (about the 1st-99th percentiles on the demo boot)
// span it; lit like `fs_rgb`.
@fragment
fn fs_heat(in: VertexOut) -> @location(0) vec4<f32> {
    let dpx = dpdx(in.world);
    let dpy = dpdy(in.world);
    let s = shade_point(in, dpx, dpy);
    let srgb = sample_lut(lut_texture, lut_sampler, clamp(in.contrast / gabor.tone.sigma - 0.5, 0.0, 1.0));
    return vec4<f32>(lit_colour(srgb, s.normal, frame.mode.x == LIGHTING_LAMBERT, frame.light), 1.0);
}

// The unit-variance field for measurements (`PreparedMesh::render_unit_field`): (value,
// covered = 1) into an Rg32Float target cleared to (0, 0), one sample per pixel.
@fragment
fn fs_unit(in: VertexOut) -> @location(0) vec4<f32> {
    let dpx = dpdx(in.world);
    let dpy = dpdy(in.world);
    let s = shade_point(in, dpx, dpy);
    return vec4<f32>(s.unit_value, 1.0, 0.0, 0.0);
}
