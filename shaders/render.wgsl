// render.wgsl: the render pipelines of `gpu::render` (DESIGN.md section 3, the seed's
// Figure 4): a vertex stage that delivers the per-vertex contrast C = sqrt(V) to the
// rasterizer (raw: none; real-time: estimated here, every frame, with the same
// `local_contrast` as the compute pass; cached: read from a vertex buffer written by a compute
// pass), and a fragment stage that evaluates the surface noise at the interpolated point,
// divides by max(C, minC sigma), applies the target contrast and the LUT, and lights the
// result exactly like the CPU renderer (src/render/cpu.rs, src/shading.rs).
//
// Needs: the whole library at group 0 (hash, noise, contrast, shading, bindings) and
// window.wgsl (group 2, used by `vs_realtime_surface` only).
// The token INTERPOLATION is replaced by the interpolation attribute of the varyings when the
// shader is composed (`gpu::shaders::render_shader`): `@interpolate(perspective, sample)` for
// per-sample shading (MSAA samples shaded like the CPU's subpixel rays), `@interpolate(perspective,
// centroid)` for per-pixel MSAA, nothing (pixel centres) without MSAA.

// Mirrors `gpu::render::GpuFrame` (128 bytes).
struct Frame {
    // World to clip space (wgpu conventions: y up, depth in [0, 1]), adjusted to the tile.
    view_proj: mat4x4<f32>,
    // xyz: eye position; w: 1 for a perspective camera, 0 for an orthographic one.
    eye: vec4<f32>,
    // xyz: unit viewing direction (the orthographic rays' direction).
    forward: vec4<f32>,
    // xyz: unit direction towards the light; w: ambient fraction.
    light: vec4<f32>,
    // x: LIGHTING_UNLIT or LIGHTING_LAMBERT; yzw unused.
    mode: vec4<u32>,
}

const LIGHTING_UNLIT: u32 = 0u;
const LIGHTING_LAMBERT: u32 = 1u;

@group(1) @binding(0) var<uniform> frame: Frame;
// 256 x 1, Rgba8Unorm, `Lut::as_rgba8()` (see shading.wgsl's `sample_lut`).
@group(1) @binding(1) var lut_texture: texture_2d<f32>;
@group(1) @binding(2) var lut_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    // The mesh's unit normal.
    @location(1) normal: vec3<f32>,
    // The tangent field's direction at the vertex (UV tangent or the global direction), not
    // yet projected onto the tangent plane.
    @location(2) direction: vec3<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) INTERPOLATION world: vec3<f32>,
    @location(1) INTERPOLATION normal: vec3<f32>,
    @location(2) INTERPOLATION direction: vec3<f32>,
    // The vertex contrast C = sqrt(V) (0 for raw renders).
    @location(3) INTERPOLATION contrast: f32,
}

// glam's `normalize_or`: v / |v|, or `fallback` when |v| is zero or not finite.
fn normalize_or(v: vec3<f32>, fallback: vec3<f32>) -> vec3<f32> {
    let rcp = 1.0 / sqrt(dot(v, v));
    // rcp is +inf for v = 0; NaN fails both comparisons.
    if rcp > 0.0 && rcp <= 3.4028235e38 {
        return v * rcp;
    }
    return fallback;
}

// `SurfacePoint::with_projected_tangent`: the unit tangent, `direction` projected onto the
// plane of the unit normal `n` (a fixed axis projected where it is almost parallel to n).
fn projected_tangent(n: vec3<f32>, direction: vec3<f32>) -> vec3<f32> {
    var t = direction - n * dot(n, direction);
    if dot(t, t) < 1e-6 {
        let fallback = select(vec3<f32>(0.0, 0.0, 1.0), vec3<f32>(1.0, 0.0, 0.0), abs(n.x) < 0.9);
        t = fallback - n * dot(n, fallback);
    }
    return t * (1.0 / sqrt(dot(t, t)));
}

fn vertex_out(v: VertexIn, contrast: f32) -> VertexOut {
    var out: VertexOut;
    out.clip = frame.view_proj * vec4<f32>(v.position, 1.0);
    out.world = v.position;
    out.normal = v.normal;
    out.direction = v.direction;
    out.contrast = contrast;
    return out;
}

// Raw noise: no contrast.
@vertex
fn vs_raw(v: VertexIn) -> VertexOut {
    return vertex_out(v, 0.0);
}

// Real-time: the windowed variance at the vertex, estimated every frame (single pass), at the
// vertex's shading point (`ShadedMesh::vertex_point`).
@vertex
fn vs_realtime(v: VertexIn) -> VertexOut {
    let n = normalize_or(v.normal, vec3<f32>(0.0, 1.0, 0.0));
    let t = projected_tangent(n, v.direction);
    return vertex_out(v, local_contrast(v.position, n, t));
}

// Real-time with the surface window: the Gaussian-weighted mean of the sample energies a
// compute pass evaluated before this frame (window.wgsl), gathered at the vertex.
@vertex
fn vs_realtime_surface(v: VertexIn, @builtin(vertex_index) index: u32) -> VertexOut {
    return vertex_out(v, sqrt(max(surface_window_mean(index, v.position), 0.0)));
}

// Cached: the contrast written once per vertex by a compute pass, as a vertex attribute.
@vertex
fn vs_cached(v: VertexIn, @location(3) contrast: f32) -> VertexOut {
    return vertex_out(v, contrast);
}

// The CPU's `srgb_to_linear` (IEC 61966-2-1), input clamped to [0, 1].
fn srgb_to_linear(v: f32) -> f32 {
    let c = clamp(v, 0.0, 1.0);
    if c <= 0.04045 {
        return c / 12.92;
    }
    return pow((c + 0.055) / 1.055, 2.4);
}

// The shading normal of a `SurfaceHit`: the interpolated normal, unit, turned into the
// hemisphere of the geometric normal `ng` that faces the viewer (`ng` itself where the
// interpolated normals cancel out).
fn shading_normal(interpolated: vec3<f32>, ng: vec3<f32>) -> vec3<f32> {
    var n = normalize_or(interpolated, ng);
    if dot(n, ng) < 0.0 {
        n = -n;
    }
    return n;
}

// The unit-variance noise value and shading normal at a fragment. `dpx`, `dpy`: the screen
// derivatives of the world position (taken in uniform control flow by the caller).
struct Shaded {
    unit_value: f32,
    normal: vec3<f32>,
}

fn shade_point(in: VertexOut, dpx: vec3<f32>, dpy: vec3<f32>) -> Shaded {
    // The triangle's plane from the derivatives, facing the viewer like the CPU's hit.
    let view = select(-frame.forward.xyz, frame.eye.xyz - in.world, frame.eye.w > 0.5);
    var ng = normalize_or(cross(dpx, dpy), normalize_or(view, vec3<f32>(0.0, 1.0, 0.0)));
    if dot(ng, view) < 0.0 {
        ng = -ng;
    }
    let n = shading_normal(in.normal, ng);
    let t = projected_tangent(n, in.direction);
    let value = gabor_surface(in.world, n, t).x;
    let tone = gabor.tone;
    let unit_value = normalize_value(value, in.contrast, tone.normalization == TONE_NORMALIZATION_VERTEX, tone.sigma, tone.min_contrast);
    return Shaded(unit_value, n);
}

// The LUT colour, linearized and lit (`Lighting::shade`); the Rgba8UnormSrgb target encodes
// it and MSAA resolves average in linear light, as the CPU averages its subpixel samples.
@fragment
fn fs_rgb(in: VertexOut) -> @location(0) vec4<f32> {
    let dpx = dpdx(in.world);
    let dpy = dpdy(in.world);
    let s = shade_point(in, dpx, dpy);
    let srgb = sample_lut(lut_texture, lut_sampler, lut_coordinate(s.unit_value, gabor.tone.target_contrast));
    var color = vec3<f32>(srgb_to_linear(srgb.x), srgb_to_linear(srgb.y), srgb_to_linear(srgb.z));
    if frame.mode.x == LIGHTING_LAMBERT {
        let ambient = frame.light.w;
        color *= ambient + (1.0 - ambient) * max(dot(s.normal, frame.light.xyz), 0.0);
    }
    return vec4<f32>(color, 1.0);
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
