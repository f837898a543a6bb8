// material.wgsl (host: gpu/material.rs): the noise material's bind group shared by every pipeline that evaluates the noise (the
// eval/contrast compute passes and the render pipelines), in buffers. `NOISE_GROUP` is
// replaced by the group index when the shader is composed (`gpu::shaders::library`).
// texture_bindings.wgsl provides the same names from one data texture (WebGL2).
//
// Needs: params.wgsl.

@group(NOISE_GROUP) @binding(0) var<uniform> gabor: GaborParams;
// The sampling table: TABLE_SIZE frequencies in cycles per cell (xyz), w unused.
@group(NOISE_GROUP) @binding(1) var<storage, read> noise_table: array<vec4<f32>>;
// The window pattern `contrast::window_pattern(gabor.contrast.samples)`, units of L.
@group(NOISE_GROUP) @binding(2) var<storage, read> window_pattern: array<vec2<f32>>;
// The layers beyond the first, their tables after the first's in `noise_table`.
@group(NOISE_GROUP) @binding(3) var<uniform> gabor_layers: LayerParams;

// Entry `index` of the sampling table (what noise.wgsl reads).
fn table_frequency(index: u32) -> vec3<f32> {
    return noise_table[index].xyz;
}

// Sample `k` of the window pattern (what contrast.wgsl reads).
fn window_offset(k: u32) -> vec2<f32> {
    return window_pattern[k];
}

// Nothing to load: the buffers are bound (texture_bindings.wgsl reads its data texture here).
fn load_noise_data() {}
