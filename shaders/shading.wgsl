// shading.wgsl: the fragment logic of the seed's Figure 4, the GPU port of src/shading.rs, of
// `SurfacePoint::with_projected_tangent`, `Lut::sample` (src/lut.rs) and the CPU renderer's
// shading normal and sRGB decoding. `gabornorm_unit_value` is what a fragment shader calls;
// the LUT texture and its sampler are passed in by the caller.
//
// Needs: noise.wgsl and bindings.wgsl (`gabornorm_unit_value` reads `gabor.tone`).

// Mirrors `gpu::GpuToneParams` (16 bytes).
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

// The unit-variance noise at surface point `p` with unit shading normal `n`, the tangent
// field's `direction` (projected onto the tangent plane here) and the interpolated vertex
// contrast `contrast`: n / max(C, minC sigma), or n / sigma for raw renders (`gabor.tone`).
fn gabornorm_unit_value(p: vec3<f32>, n: vec3<f32>, direction: vec3<f32>, contrast: f32) -> f32 {
    let t = projected_tangent(n, direction);
    let value = gabor_surface(p, n, t).x;
    let tone = gabor.tone;
    return normalize_value(value, contrast, tone.normalization == TONE_NORMALIZATION_VERTEX, tone.sigma, tone.min_contrast);
}
