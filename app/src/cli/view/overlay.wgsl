// overlay.wgsl: the viewer's overlays (src/cli/view/overlay.rs), drawn after the mesh in the
// same pass: the wireframe (the mesh's unique edges as a line list) and the surface
// window's samples (instanced screen-space squares). Both are pulled slightly towards the
// eye in clip space so that they win the depth test against the surface they lie on.

struct Overlay {
    // World (the renderer's local frame) to clip space, as the mesh's frame.
    view_proj: mat4x4<f32>,
    // xy: viewport size in pixels; z: a sample's half side in pixels.
    viewport: vec4<f32>,
    colour: vec4<f32>,
}

@group(0) @binding(0) var<uniform> overlay: Overlay;

// Depth pulled towards the eye, as a fraction of w.
const DEPTH_PULL: f32 = 3e-4;

fn pulled(clip: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(clip.xy, max(clip.z - DEPTH_PULL * clip.w, 0.0), clip.w);
}

@vertex
fn vs_wire(@location(0) position: vec3<f32>) -> @builtin(position) vec4<f32> {
    return pulled(overlay.view_proj * vec4<f32>(position, 1.0));
}

@vertex
fn vs_sample(@builtin(vertex_index) corner: u32, @location(0) sample: vec4<f32>) -> @builtin(position) vec4<f32> {
    var offsets = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(-1.0, 1.0),
        vec2<f32>(-1.0, 1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
    );
    var clip = pulled(overlay.view_proj * vec4<f32>(sample.xyz, 1.0));
    let ndc_per_pixel = 2.0 / max(overlay.viewport.xy, vec2<f32>(1.0));
    clip = vec4<f32>(clip.xy + offsets[corner] * overlay.viewport.z * ndc_per_pixel * clip.w, clip.zw);
    return clip;
}

@fragment
fn fs_colour() -> @location(0) vec4<f32> {
    return overlay.colour;
}
