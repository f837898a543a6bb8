// shading.wgsl: the fragment logic of the seed's Figure 4, the GPU port of src/shading.rs, of
// `SurfacePoint::with_projected_tangent`, `Lut::sample` (src/lut.rs) and the CPU renderer's
// shading normal, lighting and sRGB coding. `shade_fragment` is what a mesh's fragment stage
// calls (render.wgsl, export.wgsl), `gabornorm_unit_value` a shader of the caller's own; the
// LUT texture and its sampler are passed in by the caller.
//
// Needs: noise.wgsl and a bindings module (material.wgsl or texture_bindings.wgsl: `gabor`,
// `gabor_layers`).

// Mirrors `gpu::GpuToneParams` (32 bytes).
struct ToneParams {
    // Analytic global standard deviation of the noise.
    sigma: f32,
    // Floor of the contrast as a fraction of sigma (the seed's minC).
    min_contrast: f32,
    // LUT coordinate per unit of standard deviation.
    target_contrast: f32,
    // 0: raw noise divided by sigma; 1: divided by the (interpolated) vertex contrast.
    normalization: u32,
    // What is shown: OUTPUT_* (`NoiseOutput::code`).
    output: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// TONE_NORMALIZATION_*, OUTPUT_* (the codes of `normalization` and `output`) and
// RAYLEIGH_MEAN, RAYLEIGH_STD (`shading::RAYLEIGH_MEAN`, `RAYLEIGH_STD`: the mean and std of
// a Rayleigh variable of scale 1) are generated from Rust (`gpu::codes::constants_module`).

// n / max(C, minC sigma) when `has_contrast`, else n / sigma: a unit-variance field.
fn normalize_value(value: f32, contrast: f32, has_contrast: bool, sigma: f32, min_contrast: f32) -> f32 {
    if has_contrast {
        return value / max(contrast, min_contrast * sigma);
    }
    return value / sigma;
}

// `shading::output_value`: the unit-variance output of the complex noise (value, quadrature)
// given the local contrast: the normalized value, a phase profile (sqrt 2 sin, sqrt 3 phi / pi,
// the sign of sin) or the intensity |n_c| / C centred and scaled by the Rayleigh law.
fn output_value(sample: vec2<f32>, contrast: f32, has_contrast: bool, sigma: f32, min_contrast: f32, output: u32) -> f32 {
    // atan2(0, 0) is undefined in WGSL; Rust's is 0.
    let phase = select(atan2(sample.y, sample.x), 0.0, sample.x == 0.0 && sample.y == 0.0);
    switch output {
        case OUTPUT_PHASE_SINE: {
            return sqrt(2.0) * sin(phase);
        }
        case OUTPUT_PHASE_SAWTOOTH: {
            // sqrt(3) phi / pi, with noise.wgsl's TAU.
            return 2.0 * sqrt(3.0) * phase / TAU;
        }
        case OUTPUT_PHASE_SQUARE: {
            return select(-1.0, 1.0, sin(phase) >= 0.0);
        }
        case OUTPUT_INTENSITY: {
            let modulus = sqrt(dot(sample, sample));
            return (normalize_value(modulus, contrast, has_contrast, sigma, min_contrast) - RAYLEIGH_MEAN) / RAYLEIGH_STD;
        }
        default: {
            return normalize_value(sample.x, contrast, has_contrast, sigma, min_contrast);
        }
    }
}

// `shading::filtered_output`: the output of a filtered sample (value, quadrature, variance
// kept), computed on the sample brought back to the unfiltered scale and scaled down again,
// so that the value is divided by the unfiltered contrast: (unit value, variance lost).
fn filtered_output(sample: vec3<f32>, contrast: f32, has_contrast: bool, sigma: f32, min_contrast: f32, output: u32) -> vec2<f32> {
    let kept = clamp(sample.z, 1e-6, 1.0);
    let root = sqrt(kept);
    let unit = output_value(sample.xy / root, contrast, has_contrast, sigma, min_contrast, output) * root;
    return vec2<f32>(unit, 1.0 - kept);
}

// The LUT coordinate of a unit-variance value: 0.5 + target_contrast v, clamped to [0, 1].
fn lut_coordinate(unit_value: f32, target_contrast: f32) -> f32 {
    return clamp(0.5 + target_contrast * unit_value, 0.0, 1.0);
}

// The colour at LUT coordinate `t` from a 256 x 1 texture holding `Lut::as_rgba8()` in a
// non-sRGB format (Rgba8Unorm, so filtering interpolates the sRGB encoding as the CPU does)
// with a linear, clamp-to-edge sampler: texel centres at (t 255 + 0.5) / 256. Returns sRGB.
// A `LutStack` texture (256 x rows) reads its row 0, the LUT itself.
fn sample_lut(lut: texture_2d<f32>, lut_sampler: sampler, t: f32) -> vec3<f32> {
    return sample_lut_blurred(lut, lut_sampler, t, 0.0);
}

// `LutStack::sample`: the colour at `t` of the LUT blurred by std `blur` (LUT coordinates),
// from a texture holding `LutStack::as_rgba8()`: rows spaced LUT_BLUR_MAX / (rows - 1) apart,
// interpolated. A 256 x 1 texture is a stack of one row (no blur).
fn sample_lut_blurred(lut: texture_2d<f32>, lut_sampler: sampler, t: f32, blur: f32) -> vec3<f32> {
    let rows = f32(textureDimensions(lut).y);
    let u = (clamp(t, 0.0, 1.0) * 255.0 + 0.5) / 256.0;
    let row = clamp(blur / LUT_BLUR_MAX, 0.0, 1.0) * (rows - 1.0);
    return textureSampleLevel(lut, lut_sampler, vec2<f32>(u, (row + 0.5) / rows), 0.0).rgb;
}

// LUT_BLUR_MAX: `lut::LUT_BLUR_MAX` (generated).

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

// The CPU's `linear_to_srgb` (IEC 61966-2-1), input clamped to [0, 1]: for targets that
// do not encode (a WebGL canvas).
fn linear_to_srgb(v: f32) -> f32 {
    let c = clamp(v, 0.0, 1.0);
    if c <= 0.0031308 {
        return c * 12.92;
    }
    return 1.055 * pow(c, 1.0 / 2.4) - 0.055;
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

// The unit-variance output at surface point `p` with unit shading normal `n`, the tangent
// field's `direction` (projected onto the tangent plane here), the frequency scale `scale`
// (1 without a frequency field) and the interpolated vertex contrast `contrast`: by default n / max(C, minC sigma), or n / sigma for raw renders; the
// phase or intensity when `gabor.tone.output` says so (`output_value`).
// The same, filtered by the footprint `dx`, `dy` (world offsets to the next sample along x
// and y: screen derivatives of the position, scaled to the sample): (unit value, variance
// lost), for `sample_lut_blurred` with blur `target_contrast sqrt(lost)`.
fn gabornorm_filtered_unit_value(p: vec3<f32>, n: vec3<f32>, direction: vec3<f32>, scale: f32, contrast: f32, dx: vec3<f32>, dy: vec3<f32>) -> vec2<f32> {
    let t = projected_tangent(n, direction);
    let sample = gabor_surface_filtered(p, n, t, scale, dx, dy);
    let tone = gabor.tone;
    return filtered_output(sample, contrast, tone.normalization == TONE_NORMALIZATION_VERTEX, tone.sigma, tone.min_contrast, tone.output);
}

// `ShadedMesh::layered_unit_value`: the layers' samples, each divided by its own contrast
// (`layer_contrast`: the vertex contrasts of layers 1..3; raw: by their sigmas), combined
// with their amplitudes (`dominance` < 0: no dominance map), then the output of that
// unit-variance sample; filtered by `dx`, `dy` (zero: unfiltered). (unit value, lost).
fn gabornorm_layered_unit_value(p: vec3<f32>, n: vec3<f32>, direction: vec3<f32>, scale: f32, contrast: f32, layer_contrast: vec3<f32>, dominance: f32, dx: vec3<f32>, dy: vec3<f32>) -> vec2<f32> {
    let t = projected_tangent(n, direction);
    let tone = gabor.tone;
    let vertex = tone.normalization == TONE_NORMALIZATION_VERTEX;
    let extra = min(gabor_layers.count.x, 3u);
    var sum = vec2<f32>(0.0);
    var energy = 0.0;
    var kept = 0.0;
    for (var k = 0u; k <= extra; k += 1u) {
        var params = gabor.noise;
        var sigma = tone.sigma;
        var c = contrast;
        var a = gabor_layers.weights.x;
        if k > 0u {
            params = gabor_layers.noise[k - 1u];
            sigma = gabor_layers.sigmas[k];
            c = layer_contrast[k - 1u];
            a = gabor_layers.weights[k];
        }
        if dominance >= 0.0 {
            let d = clamp(dominance, 0.0, 1.0);
            a *= select(d, 1.0 - d, k == 0u);
        }
        let s = gabor_surface_of(params, p, n, t, scale, dx, dy);
        let divisor = select(sigma, max(c, tone.min_contrast * sigma), vertex);
        sum += a * s.xy / divisor;
        energy += a * a;
        kept += a * a * s.z;
    }
    if energy <= 0.0 {
        return vec2<f32>(0.0, 0.0);
    }
    let norm = sqrt(energy);
    return filtered_output(vec3<f32>(sum / norm, kept / energy), 1.0, true, 1.0, 0.0, tone.output);
}

fn gabornorm_unit_value(p: vec3<f32>, n: vec3<f32>, direction: vec3<f32>, scale: f32, contrast: f32) -> f32 {
    let t = projected_tangent(n, direction);
    let sample = gabor_surface(p, n, t, scale);
    let tone = gabor.tone;
    return output_value(sample, contrast, tone.normalization == TONE_NORMALIZATION_VERTEX, tone.sigma, tone.min_contrast, tone.output);
}

// The attributes a mesh's fragment interpolates (the renderer's and the export's vertex
// outputs): world position, normal, tangent-field direction, vertex contrast (0 raw),
// contrast map, frequency scale, the other layers' contrasts and the dominance (< 0: none).
struct SurfaceFragment {
    world: vec3<f32>,
    normal: vec3<f32>,
    direction: vec3<f32>,
    contrast: f32,
    contrast_map: f32,
    frequency_scale: f32,
    layer_contrast: vec3<f32>,
    dominance: f32,
}

// The unit-variance noise value and shading normal at a fragment.
struct Shaded {
    unit_value: f32,
    normal: vec3<f32>,
    // The LUT blur the footprint filter asks for (0 unfiltered).
    blur: f32,
}

// A fragment shaded like the CPU's `SurfaceHit` (`ShadedMesh::unit_value`, filtered:
// `ShadedMesh::filtered_unit_value`): the triangle's plane from the screen derivatives `dpx`,
// `dpy` of the world position (taken in uniform control flow by the caller) facing `view`
// (towards the viewer), the shading normal in its hemisphere, the normalized noise times the
// contrast map; `footprint` > 0 filters by the derivatives scaled by it.
fn shade_fragment(in: SurfaceFragment, view: vec3<f32>, dpx: vec3<f32>, dpy: vec3<f32>, footprint: f32) -> Shaded {
    var ng = normalize_or(cross(dpx, dpy), normalize_or(view, vec3<f32>(0.0, 1.0, 0.0)));
    if dot(ng, view) < 0.0 {
        ng = -ng;
    }
    let n = shading_normal(in.normal, ng);
    let m = in.contrast_map;
    if gabor_layers.count.x > 0u {
        let layered = gabornorm_layered_unit_value(in.world, n, in.direction, in.frequency_scale, in.contrast, in.layer_contrast, in.dominance, dpx * footprint, dpy * footprint);
        return Shaded(layered.x * m, n, gabor.tone.target_contrast * m * sqrt(layered.y));
    }
    if footprint > 0.0 {
        let filtered = gabornorm_filtered_unit_value(in.world, n, in.direction, in.frequency_scale, in.contrast, dpx * footprint, dpy * footprint);
        return Shaded(filtered.x * m, n, gabor.tone.target_contrast * m * sqrt(filtered.y));
    }
    let unit = gabornorm_unit_value(in.world, n, in.direction, in.frequency_scale, in.contrast);
    return Shaded(unit * m, n, 0.0);
}

// `Lighting::shade`: the LUT's sRGB colour linearized and, when `lambert`, lit by the light
// `light` (xyz: unit direction towards it; w: the ambient fraction) on the normal `n`.
fn lit_colour(srgb: vec3<f32>, n: vec3<f32>, lambert: bool, light: vec4<f32>) -> vec3<f32> {
    var color = vec3<f32>(srgb_to_linear(srgb.x), srgb_to_linear(srgb.y), srgb_to_linear(srgb.z));
    if lambert {
        let ambient = light.w;
        color *= ambient + (1.0 - ambient) * max(dot(n, light.xyz), 0.0);
    }
    return color;
}
