// noise.wgsl: sparse-convolution Gabor noise, the GPU port of src/noise/mod.rs and
// src/noise/kernel.rs. 2D, solid and surface noise, each returning vec2(value, quadrature).
//
// Needs: hash.wgsl, and from the including shader's bindings module (material.wgsl for
// buffers, texture_bindings.wgsl for a data texture):
//   gabor: GaborParams                     // gabor.noise: NoiseParams (params.wgsl)
//   fn table_frequency(index: u32) -> vec3<f32>   // entry `index` of the sampling table,
//                                                 // cycles per cell
//
// Coordinates are in cell units (cell size = kernel radius): the Gaussian envelope is
// exp(-LN_20 s) with s = |d|^2, truncated to s < 1. The operation order of every quantity
// that feeds a decision (cell, impulse offset, s) follows the CPU reference.

// Mirrors `gpu::GpuNoiseParams` (48 bytes, no implicit padding).
struct NoiseParams {
    // 1 / kernel radius: world units to cell units.
    inv_radius: f32,
    // User seed.
    seed: u32,
    // 0: fixed count per cell, 1: Poisson (Knuth's product method).
    count_mode: u32,
    // 0: uniform weights in [-1, 1), 1: Bernoulli +-1.
    weight_mode: u32,
    // Fixed counts for 2D and 3D cells (`GaborNoise::fixed_count`).
    fixed_count_2d: u32,
    fixed_count_3d: u32,
    // exp(-mean) for 2D and 3D cells (`GaborNoise::poisson_threshold`), computed on the CPU.
    poisson_threshold_2d: f32,
    poisson_threshold_3d: f32,
    // 0: tangent-frame table (u, v, 0), 1: world-space table (x, y, z), 2: an isotropic
    // table's lifted directions (`FrequencyFrame::Isotropic`).
    frame: u32,
    // MAX_IMPULSES_PER_CELL (caps the Poisson loop).
    max_impulses: u32,
    // log2 of the table size (the frequency index is the top `table_bits` bits).
    table_bits: u32,
    // Where this noise's table starts in `noise_table` (layers share the buffer).
    table_offset: u32,
}

// The codes of `count_mode`, `weight_mode` and `frame` (NOISE_COUNT_*, NOISE_WEIGHTS_*,
// NOISE_FRAME_*) come from the Rust encoders (`gpu::codes::constants_module`).

// `noise::normal_basis`: an orthonormal basis of the plane of unit normal `n` from `n` alone
// (Duff et al. 2017).
fn normal_basis(n: vec3<f32>) -> mat2x3<f32> {
    let sign = select(-1.0, 1.0, n.z >= 0.0);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    return mat2x3<f32>(
        vec3<f32>(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        vec3<f32>(b, sign + n.y * n.y * a, -n.y),
    );
}

// `spectrum::isotropic_rescale`: |f| / |P f| for the lifted frequency `f` on the plane
// of unit normal `n` (`f_n = f.n`), floored where `f` lies along `n`.
fn isotropic_rescale(f: vec3<f32>, f_n: f32, n: vec3<f32>) -> f32 {
    let pf = f - f_n * n;
    let f2 = f.x * f.x + f.y * f.y + f.z * f.z;
    let p2 = pf.x * pf.x + pf.y * pf.y + pf.z * pf.z;
    return sqrt(f2 / max(max(p2, 1e-8 * f2), 1.17549435e-38));
}

// The envelope in cell units is exp(-LN_20 |d|^2), LN_20 = -ln(0.05) (`noise::LN_20`,
// generated).
const TAU: f32 = 6.2831855;

// Number of impulses of the cell with key `key`, 2D (dims = 2) or 3D cells.
fn impulse_count(p: NoiseParams, key: u32, dims: u32) -> u32 {
    if p.count_mode == NOISE_COUNT_FIXED {
        return select(p.fixed_count_2d, p.fixed_count_3d, dims == 3u);
    }
    let threshold = select(p.poisson_threshold_2d, p.poisson_threshold_3d, dims == 3u);
    // A second stream of the cell (high counter range), as on the CPU.
    var product = unit_float(stream(key, 0x80000000u));
    var k = 0u;
    loop {
        if !(product > threshold && k < p.max_impulses) {
            break;
        }
        k += 1u;
        product *= unit_float(stream(key, 0x80000000u + k));
    }
    return k;
}

// An impulse's weight from the low 20 bits of its last draw.
fn impulse_weight(p: NoiseParams, bits: u32) -> f32 {
    if p.weight_mode == NOISE_WEIGHTS_UNIFORM {
        return f32(bits & 0xFFFFFu) * (2.0 / 1048576.0) - 1.0;
    }
    return select(1.0, -1.0, (bits & 1u) == 1u);
}

// (cos, sin)(2 pi phase): the phase is first reduced to [-0.5, 0.5] turns, because WGSL's
// cos and sin are only accurate (2^-11 absolute) on [-pi, pi]. `round` rounds half to even,
// like the CPU's magic-number reduction.
fn harmonic(phase: f32) -> vec2<f32> {
    let angle = TAU * (phase - round(phase));
    return vec2<f32>(cos(angle), sin(angle));
}

// The kernel sum at `q` (cell units) over the 3^dims cells around floor(q).
// frame NOISE_FRAME_TANGENT: phase = (d.a) f.x + (d.b) f.y (a, b: the tangent frame, scaled
//                            by the frequency scale).
// frame NOISE_FRAME_WORLD:   phase = scale (d.f - (d.a)(f.a)) (a: unit normal, or 0 for solid).
// frame NOISE_FRAME_ISOTROPIC: the world phase times isotropic_rescale (a: unit normal).
// Each kernel is attenuated by the footprint filter exp(-((f.kx)^2 + (f.ky)^2)) folded into
// its envelope (`FilterAxes` of src/noise/kernel.rs; zero axes: no filter).
fn gabor_cells(p: NoiseParams, q: vec3<f32>, dims: u32, frame: u32, a: vec3<f32>, b: vec3<f32>, scale: f32, kx: vec3<f32>, ky: vec3<f32>) -> vec2<f32> {
    let cell = floor(q);
    let center = vec3<i32>(cell);
    let local = q - cell;
    let seed = p.seed;
    let shift_bits = 32u - p.table_bits;
    let zr = select(0, 1, dims == 3u);
    var acc = vec2<f32>(0.0);
    for (var dz = -zr; dz <= zr; dz += 1) {
        for (var dy = -1; dy <= 1; dy += 1) {
            for (var dx = -1; dx <= 1; dx += 1) {
                let shift = vec3<f32>(f32(dx), f32(dy), f32(dz));
                // Skip cells whose box is farther than the kernel radius: every impulse in
                // them has s >= 1 (the margin covers rounding), so the sum is unchanged.
                let gap = max(vec3<f32>(0.0), max(shift - local, local - (shift + 1.0)));
                if gap.x * gap.x + gap.y * gap.y + gap.z * gap.z > 1.0001 {
                    continue;
                }
                let key = cell_key(center.x + dx, center.y + dy, center.z + dz, seed);
                let count = impulse_count(p, key, dims);
                for (var i = 0u; i < count; i += 1u) {
                    var position = vec3<f32>(
                        unit_float(stream(key, 4u * i)),
                        unit_float(stream(key, 4u * i + 1u)),
                        0.0,
                    );
                    if dims == 3u {
                        position.z = unit_float(stream(key, 4u * i + 2u));
                    }
                    // Same rounding as the CPU: the impulse relative to the centre cell first.
                    let d = local - (shift + position);
                    let s = d.x * d.x + d.y * d.y + d.z * d.z;
                    if s < 1.0 {
                        let bits = stream(key, 4u * i + 3u);
                        let w = impulse_weight(p, bits);
                        let f = table_frequency(p.table_offset + (bits >> shift_bits));
                        var phase: f32;
                        var rescale = 1.0;
                        if frame == NOISE_FRAME_TANGENT {
                            let du = d.x * a.x + d.y * a.y + d.z * a.z;
                            let dv = d.x * b.x + d.y * b.y + d.z * b.z;
                            phase = du * f.x + dv * f.y;
                        } else {
                            let dn = d.x * a.x + d.y * a.y + d.z * a.z;
                            let f_n = f.x * a.x + f.y * a.y + f.z * a.z;
                            if frame == NOISE_FRAME_ISOTROPIC {
                                rescale = isotropic_rescale(f, f_n, a);
                            }
                            phase = (d.x * f.x + d.y * f.y + d.z * f.z - dn * f_n) * rescale * scale;
                        }
                        let fx = dot(f, kx) * rescale;
                        let fy = dot(f, ky) * rescale;
                        acc += (w * exp(-(LN_20 * s + fx * fx + fy * fy))) * harmonic(phase);
                    }
                }
            }
        }
    }
    return acc;
}

// 2D noise at `p` (world units): vec2(value, quadrature).
fn gabor_2d(p: vec2<f32>) -> vec2<f32> {
    let q = vec3<f32>(p * gabor.noise.inv_radius, 0.0);
    if gabor.noise.frame == NOISE_FRAME_TANGENT {
        return gabor_cells(gabor.noise, q, 2u, NOISE_FRAME_TANGENT, vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), 1.0, vec3<f32>(0.0), vec3<f32>(0.0));
    }
    // World tables seen from +z; isotropic ones rescaled on that plane, which gives the 2D
    // table back (the CPU's `plane_frequencies`).
    return gabor_cells(gabor.noise, q, 2u, gabor.noise.frame, vec3<f32>(0.0, 0.0, 1.0), vec3<f32>(0.0), 1.0, vec3<f32>(0.0), vec3<f32>(0.0));
}

// Solid noise at `p`: 3D harmonic cos(2 pi f.d) (tangent tables lie in z = 0).
fn gabor_solid(p: vec3<f32>) -> vec2<f32> {
    return gabor_cells(gabor.noise, p * gabor.noise.inv_radius, 3u, NOISE_FRAME_WORLD, vec3<f32>(0.0), vec3<f32>(0.0), 1.0, vec3<f32>(0.0), vec3<f32>(0.0));
}

// Surface noise at `p` with unit normal `n` and unit tangent `t` (orthogonal to n): 3D
// impulses and envelope, harmonic in the tangent plane (tangent tables use the frame
// (t, n x t); world tables are projected onto the plane, isotropic ones projected and
// rescaled), its frequencies times `scale` (a
// frequency field's value; 1: the spectrum as given).
fn gabor_surface(p: vec3<f32>, n: vec3<f32>, t: vec3<f32>, scale: f32) -> vec2<f32> {
    return gabor_surface_filtered(p, n, t, scale, vec3<f32>(0.0), vec3<f32>(0.0)).xy;
}

// `Evaluator::eval_surface_filtered`: surface noise filtered by the footprint `dx`, `dy`
// (world units; the Gaussian of its box, variance 1/12 along each): (value, quadrature, share
// of the variance kept, `GaborNoise::kept_variance`).
fn gabor_surface_filtered(p: vec3<f32>, n: vec3<f32>, t: vec3<f32>, scale: f32, dx: vec3<f32>, dy: vec3<f32>) -> vec3<f32> {
    return gabor_surface_of(gabor.noise, p, n, t, scale, dx, dy);
}

// `gabor_surface_filtered` of the noise `params` (a layer's, `gabor_layers`).
fn gabor_surface_of(params: NoiseParams, p: vec3<f32>, n: vec3<f32>, t: vec3<f32>, scale: f32, dx: vec3<f32>, dy: vec3<f32>) -> vec3<f32> {
    let q = p * params.inv_radius;
    // pi / sqrt(6), the frequency scale and the cell units folded in; in the tangent plane.
    let factor = 1.2825498 * scale * params.inv_radius;
    let fx = (dx - n * dot(n, dx)) * factor;
    let fy = (dy - n * dot(n, dy)) * factor;
    var sum: vec2<f32>;
    var kx = fx;
    var ky = fy;
    if params.frame == NOISE_FRAME_TANGENT {
        let b = cross(n, t);
        kx = vec3<f32>(dot(t, fx), dot(b, fx), 0.0);
        ky = vec3<f32>(dot(t, fy), dot(b, fy), 0.0);
        sum = gabor_cells(params, q, 3u, NOISE_FRAME_TANGENT, t * scale, b * scale, 1.0, kx, ky);
    } else {
        sum = gabor_cells(params, q, 3u, params.frame, n, vec3<f32>(0.0), scale, kx, ky);
    }
    return vec3<f32>(sum, kept_variance(params, kx, ky, n));
}

// KEPT_SAMPLES: `noise::KEPT_SAMPLES` (generated).

// `GaborNoise::kept_variance`: the mean squared attenuation over every
// (TABLE_SIZE / KEPT_SAMPLES)-th table frequency. An isotropic table's planar entries (its
// lifted ones rescaled on z = 0) are read in `normal_basis(n)`.
fn kept_variance(p: NoiseParams, kx_in: vec3<f32>, ky_in: vec3<f32>, n: vec3<f32>) -> f32 {
    let step = (1u << p.table_bits) / KEPT_SAMPLES;
    let isotropic = p.frame == NOISE_FRAME_ISOTROPIC;
    var kx = kx_in;
    var ky = ky_in;
    if isotropic {
        let basis = normal_basis(n);
        kx = vec3<f32>(dot(basis[0], kx_in), dot(basis[1], kx_in), 0.0);
        ky = vec3<f32>(dot(basis[0], ky_in), dot(basis[1], ky_in), 0.0);
    }
    var sum = 0.0;
    for (var j = 0u; j < KEPT_SAMPLES; j += 1u) {
        var f = table_frequency(p.table_offset + j * step);
        if isotropic {
            let z = vec3<f32>(0.0, 0.0, 1.0);
            f = vec3<f32>(f.xy, 0.0) * isotropic_rescale(f, f.z, z);
        }
        let ax = dot(f, kx);
        let ay = dot(f, ky);
        sum += exp(-2.0 * (ax * ax + ay * ay));
    }
    return sum / f32(KEPT_SAMPLES);
}
