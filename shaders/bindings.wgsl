// bindings.wgsl: the noise bind group shared by every pipeline that evaluates the noise (the
// eval/contrast compute passes and the render pipelines). `NOISE_GROUP` is replaced by the
// group index when the shader is composed (`gpu::shaders::library`).
//
// Needs: noise.wgsl, contrast.wgsl, shading.wgsl (for the three parameter structs).

// Mirrors `gpu::GpuParams` (96 bytes): one uniform for noise, contrast and tone.
struct GaborParams {
    noise: NoiseParams,
    contrast: ContrastParams,
    tone: ToneParams,
}

@group(NOISE_GROUP) @binding(0) var<uniform> gabor: GaborParams;
// The sampling table: TABLE_SIZE frequencies in cycles per cell (xyz), w unused.
@group(NOISE_GROUP) @binding(1) var<storage, read> noise_table: array<vec4<f32>>;
// The window pattern `contrast::window_pattern(gabor.contrast.samples)`, units of L.
@group(NOISE_GROUP) @binding(2) var<storage, read> window_pattern: array<vec2<f32>>;
