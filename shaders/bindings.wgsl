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

// Mirrors `gpu::GpuLayerParams` (192 bytes): the layers beyond the first
// (`ShadedMesh::layers`), their tables after the first's in `noise_table`.
struct LayerParams {
    noise: array<NoiseParams, 3>,
    // x: the first layer's weight; y, z, w: the others'.
    weights: vec4<f32>,
    // y, z, w: the other layers' sigma (the first's is `gabor.tone.sigma`).
    sigmas: vec4<f32>,
    // x: how many layers beyond the first (0: one noise).
    count: vec4<u32>,
}
@group(NOISE_GROUP) @binding(3) var<uniform> gabor_layers: LayerParams;
