// params.wgsl: the parameter structs every bindings module fills (`gpu::params`):
// material.wgsl binds them as uniforms, texture_bindings.wgsl reads them from a data texture.
//
// Needs: noise.wgsl, contrast.wgsl, shading.wgsl (for the three member structs).

// Mirrors `gpu::GpuParams` (96 bytes): one uniform for noise, contrast and tone.
struct GaborParams {
    noise: NoiseParams,
    contrast: ContrastParams,
    tone: ToneParams,
}

// Mirrors `gpu::GpuLayerParams` (192 bytes): the layers beyond the first
// (`ShadedMesh::layers`), their tables after the first's in the sampling table.
struct LayerParams {
    noise: array<NoiseParams, 3>,
    // x: the first layer's weight; y, z, w: the others'.
    weights: vec4<f32>,
    // y, z, w: the other layers' sigma (the first's is `gabor.tone.sigma`).
    sigmas: vec4<f32>,
    // x: how many layers beyond the first (0: one noise).
    count: vec4<u32>,
}
