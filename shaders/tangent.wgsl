// tangent.wgsl (host: gpu/contrast/tangent.rs; CPU twin: contrast/tangent.rs): the tangent
// window's passes, the single pass and the refinement passes of the cached per-vertex contrast, the GPU port of the
// loop in `contrast::vertex_contrast` (iterations > 1). One thread per vertex, 1D dispatch
// over the vertices `first .. first + count`.
//
// 1. `refine_energies_main`: the first pass, the single-pass contrast sqrt(mean) of the M
//    window energies (`window_energy`, the per-sample term of `windowed_variance`); with
//    `refine.store_energies` it also stores them for the passes below.
// 2. per further pass: `refine_max_main` (the largest contrast, for the floor 1e-3 max C)
//    then `refine_pass_main`: C(p) <- C(p) exp(d), d = momentum d_prev + gain u the log step
//    of the Chebyshev schedule (`contrast::schedule`) over u = 0.5 ln(mean_k e_k / C(q_k)^2),
//    C(q_k) the previous contrast interpolated at the surface point where window sample k
//    landed (computed on the CPU with `SurfaceProjector for Scene`), or C(p) where it did not
//    land; both floored.
//
// Needs: the whole library at group 0 (hash, noise, contrast, shading, bindings). Each entry
// point uses its own subset of group 1 (distinct binding numbers).

// `landing[6 s]` holds REFINE_NO_LANDING where window sample s did not land on the surface
// (`gpu::codes::NO_LANDING`); WORKGROUP_SIZE: `gpu::codes::WORKGROUP_SIZE`
// (both generated).

// Mirrors `gpu::contrast::tangent::RefineParams` (32 bytes).
struct RefineParams {
    first: u32,
    count: u32,
    // 1: the first pass stores the energies (refinement passes follow); 0: it does not.
    store_energies: u32,
    // This refinement pass's `contrast::schedule::PassWeights`.
    momentum: f32,
    gain: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(1) @binding(0) var<uniform> refine: RefineParams;
// Shading points, three vec4s per vertex: position, normal, tangent and frequency scale (as
// eval.wgsl).
@group(1) @binding(1) var<storage, read> refine_points: array<vec4<f32>>;
// M energies per vertex, written by the first pass when `store_energies` is 1.
@group(1) @binding(2) var<storage, read_write> refine_energies_out: array<f32>;
// The first pass's contrast.
@group(1) @binding(3) var<storage, read_write> refine_first_out: array<f32>;
// The current contrast (read by the max and refinement passes).
@group(1) @binding(4) var<storage, read> refine_current: array<f32>;
// The largest current contrast, as the bits of a non-negative f32 (cleared to 0 first).
@group(1) @binding(5) var<storage, read_write> refine_max_bits: atomic<u32>;
@group(1) @binding(6) var<storage, read> refine_energies: array<f32>;
// Six words per window sample: three vertex indices and three barycentric weights (f32 bits).
@group(1) @binding(7) var<storage, read> refine_landing: array<u32>;
@group(1) @binding(8) var<storage, read> refine_max_value: array<u32>;
@group(1) @binding(9) var<storage, read_write> refine_next: array<f32>;
// Per vertex: the log step of the previous refinement pass, replaced by this pass's.
@group(1) @binding(10) var<storage, read_write> refine_steps: array<f32>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn refine_energies_main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= refine.count {
        return;
    }
    let i = refine.first + id.x;
    let p = refine_points[3u * i].xyz;
    let n = refine_points[3u * i + 1u].xyz;
    let t = refine_points[3u * i + 2u].xyz;
    let scale = refine_points[3u * i + 2u].w;
    let c = gabor.contrast;
    var sum = 0.0;
    for (var k = 0u; k < c.samples; k += 1u) {
        let e = window_energy(p, n, t, scale, k, c.estimator, c.stationarity);
        if refine.store_energies != 0u {
            refine_energies_out[i * c.samples + k] = e;
        }
        sum += e;
    }
    refine_first_out[i] = sqrt(max(sum / f32(max(c.samples, 1u)), 0.0));
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn refine_max_main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= refine.count {
        return;
    }
    let c = refine_current[refine.first + id.x];
    // Non-negative floats order like their bits; NaN counts as 0 (f32::max ignores it).
    atomicMax(&refine_max_bits, bitcast<u32>(select(0.0, c, c >= 0.0)));
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn refine_pass_main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= refine.count {
        return;
    }
    let i = refine.first + id.x;
    let m = gabor.contrast.samples;
    let lowest = bitcast<f32>(refine_max_value[0]) * 1e-3;
    let own = max(refine_current[i], lowest);
    var ratio = 0.0;
    for (var k = 0u; k < m; k += 1u) {
        let s = i * m + k;
        let v0 = refine_landing[6u * s];
        var at = own;
        if v0 != REFINE_NO_LANDING {
            let v1 = refine_landing[6u * s + 1u];
            let v2 = refine_landing[6u * s + 2u];
            let b = vec3<f32>(
                bitcast<f32>(refine_landing[6u * s + 3u]),
                bitcast<f32>(refine_landing[6u * s + 4u]),
                bitcast<f32>(refine_landing[6u * s + 5u]),
            );
            at = b.x * refine_current[v0] + b.y * refine_current[v1] + b.z * refine_current[v2];
        }
        at = max(at, lowest);
        ratio += refine_energies[s] / (at * at);
    }
    let update = 0.5 * log(max(ratio / f32(m), REFINE_MIN_MEAN));
    // The uniform holds the accelerated weights; a narrow window takes plain passes.
    var weights = vec2<f32>(refine.momentum, refine.gain);
    if gabor.contrast.accelerated == 0u {
        weights = vec2<f32>(0.0, 1.0);
    }
    let step = weights.x * refine_steps[i] + weights.y * update;
    refine_steps[i] = step;
    refine_next[i] = own * exp(step);
}
