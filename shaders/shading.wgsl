// shading.wgsl: normalization, tone and colour look-up, the GPU port of src/shading.rs and
// of `Lut::sample` (src/lut.rs). Pure functions: the LUT texture and its sampler are passed
// in by the caller. No dependencies.

// Mirrors `gpu::ToneParams` (16 bytes).
struct ToneParams {
    // Analytic global standard deviation of the noise.
    sigma: f32,
    // Floor of the contrast as a fraction of sigma (the seed's minC).
    min_contrast: f32,
    // LUT coordinate per unit of standard deviation.
    target_contrast: f32,
    // 0: raw noise divided by sigma; 1: divided by the (interpolated) vertex contrast.
    normalization: u32,
}

const TONE_NORMALIZATION_NONE: u32 = 0u;
const TONE_NORMALIZATION_VERTEX: u32 = 1u;

// n / max(C, minC sigma) when `has_contrast`, else n / sigma: a unit-variance field.
fn normalize_value(value: f32, contrast: f32, has_contrast: bool, sigma: f32, min_contrast: f32) -> f32 {
    if has_contrast {
        return value / max(contrast, min_contrast * sigma);
    }
    return value / sigma;
}

// The LUT coordinate of a unit-variance value: 0.5 + target_contrast v, clamped to [0, 1].
fn lut_coordinate(unit_value: f32, target_contrast: f32) -> f32 {
    return clamp(0.5 + target_contrast * unit_value, 0.0, 1.0);
}

// The colour at LUT coordinate `t` from a 256 x 1 texture holding `Lut::as_rgba8()` in a
// non-sRGB format (Rgba8Unorm, so filtering interpolates the sRGB encoding as the CPU does)
// with a linear, clamp-to-edge sampler: texel centres at (t 255 + 0.5) / 256. Returns sRGB.
fn sample_lut(lut: texture_2d<f32>, lut_sampler: sampler, t: f32) -> vec3<f32> {
    let u = (clamp(t, 0.0, 1.0) * 255.0 + 0.5) / 256.0;
    return textureSampleLevel(lut, lut_sampler, vec2<f32>(u, 0.5), 0.0).rgb;
}
