// contrast.wgsl: the tangent window's windowed variance of surface noise, the GPU port of
// the first pass of `contrast::vertex_contrast` (DESIGN.md section 3). The vertex-stage
// estimate (`vs_realtime` in render.wgsl) calls `local_contrast`; the compute passes
// (tangent.wgsl) sum the same per-sample term `window_energy`.
//
// Needs: noise.wgsl, and from the bindings module (material.wgsl or texture_bindings.wgsl)
//   fn window_offset(k: u32) -> vec2<f32>   // sample k of contrast::window_pattern(M)
// The pattern depends on M, so the data must hold exactly `window_pattern(samples)`.

// Mirrors `gpu::GpuContrastParams` (16 bytes).
struct ContrastParams {
    // CONTRAST_SQUARED or CONTRAST_ENVELOPE.
    estimator: u32,
    // Number of window samples M (the length of window_pattern).
    samples: u32,
    // Stationarity scale L: the window's standard deviation, world units.
    stationarity: f32,
    // 1: the refinement passes take the Chebyshev schedule, 0: plain passes (a window under
    // `contrast::schedule::MIN_ACCELERATED_WAVELENGTHS`).
    accelerated: u32,
}

// `estimator`: CONTRAST_SQUARED, the mean of value^2 (the paper's estimator), or
// CONTRAST_ENVELOPE, the mean of 0.5 (value^2 + quadrature^2) (no 2 f0 ripple); the codes
// come from the Rust encoders (`gpu::codes::constants_module`).

// The estimator's quantity at window sample `k` of surface point `p` (unit normal `n`, unit
// tangent `t`, frequency scale `scale`): `n^2` or `0.5 |n_c|^2` of the noise at
// q_k = p + L (u_k t + v_k b), b = n x t, evaluated with the same normal, tangent and scale. The per-sample term of `windowed_variance`, also
// stored per sample by the refinement passes (tangent.wgsl).
fn window_energy(p: vec3<f32>, n: vec3<f32>, t: vec3<f32>, scale: f32, k: u32, estimator: u32, stationarity: f32) -> f32 {
    let b = cross(n, t);
    let uv = window_offset(k);
    let offset = (t * uv.x + b * uv.y) * stationarity;
    let s = gabor_surface(p + offset, n, t, scale);
    if estimator == CONTRAST_SQUARED {
        return s.x * s.x;
    }
    return 0.5 * (s.x * s.x + s.y * s.y);
}

// The windowed variance V at surface point `p` (unit normal `n`, unit tangent `t`): the mean
// of `window_energy` over the M window samples.
fn windowed_variance(p: vec3<f32>, n: vec3<f32>, t: vec3<f32>, scale: f32, estimator: u32, samples: u32, stationarity: f32) -> f32 {
    var sum = 0.0;
    for (var k = 0u; k < samples; k += 1u) {
        sum += window_energy(p, n, t, scale, k, estimator, stationarity);
    }
    return sum / f32(max(samples, 1u));
}

// The contrast C = sqrt(max(V, 0)) with the configured estimator, samples and scale.
fn local_contrast(p: vec3<f32>, n: vec3<f32>, t: vec3<f32>, scale: f32) -> f32 {
    let c = gabor.contrast;
    return sqrt(max(windowed_variance(p, n, t, scale, c.estimator, c.samples, c.stationarity), 0.0));
}
