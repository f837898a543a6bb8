// surface.wgsl: the compute passes of the surface window (`contrast::surface`), one thread
// per sample or per vertex. The dispatch may be 2D (rows of `num_workgroups.x` groups) when
// there are more than 65535 groups.
//
// 1. `surface_energy_main` (every frame in real-time mode, once for the cached contrast):
//    the estimator's quantity (n^2 or 0.5 |n_c|^2) averaged over the 4-point stencil around
//    each sample's shading point.
// 2. `surface_gather_main`: C(v) = sqrt(max(G_L * values, 0)) on the first pass;
//    C(v) = max(C(v), floor) exp(d) on refinement passes, with the log step
//    d = momentum d_prev + gain u of the Chebyshev schedule (`contrast::schedule`), u =
//    e ln(G_L * values) and e = `surface_refinement_exponent` (a half where the samples
//    cover a full window).
// 3. `surface_interpolate_main`, when the window gathers at nodes (`surface::Nodes`) rather
//    than at every vertex: each vertex's contrast from its nodes' (fixed weights).
// 4. `surface_ratio_main` (refinement): e_k / max(C(s_k), floor)^2 per sample, C(s_k) the
//    vertex contrast interpolated at the sample.
//
// Needs: the whole library at group 0, window.wgsl (group 2). Group 1 is per entry point.

// SURFACE_STENCIL: `contrast::surface::STENCIL`, offsets in units of the sample spacing,
// tangent frame; WORKGROUP_SIZE: `gpu::codes::WORKGROUP_SIZE` (both generated).

struct SurfaceParams {
    // Number of samples (energy and ratio passes), gather points (gather pass) or vertices
    // (interpolation pass).
    count: u32,
    // 1 on the first gather pass (no previous contrast).
    first_pass: u32,
    // Contrast floor (`surface::FLOOR` x sigma).
    floor: f32,
    // The sample spacing h (the stencil's scale), world units.
    spacing: f32,
    // This refinement pass's `contrast::schedule::PassWeights`.
    momentum: f32,
    gain: f32,
    _pad0: u32,
    _pad1: u32,
}

@group(1) @binding(0) var<uniform> surface: SurfaceParams;
// Shading points of the samples, three vec4s each (position, normal, tangent; w of the
// tangent: the frequency scale).
@group(1) @binding(1) var<storage, read> surface_points: array<vec4<f32>>;
@group(1) @binding(2) var<storage, read_write> surface_energies_out: array<f32>;
@group(1) @binding(3) var<storage, read> surface_energies: array<f32>;
// The current per-vertex contrast.
@group(1) @binding(4) var<storage, read> surface_contrast: array<f32>;
// Per sample: its triangle's three vertices.
@group(1) @binding(5) var<storage, read> surface_sample_corners: array<u32>;
@group(1) @binding(6) var<storage, read_write> surface_ratios_out: array<f32>;
// Gather point positions (xyz, w unused): the vertices' or the nodes'.
@group(1) @binding(7) var<storage, read> surface_positions: array<vec4<f32>>;
@group(1) @binding(8) var<storage, read_write> surface_contrast_out: array<f32>;
// Per sample: its barycentric weights (xyz).
@group(1) @binding(9) var<storage, read> surface_sample_weights: array<vec4<f32>>;
// Vertex v interpolates nodes surface_interpolation_nodes[offsets[v] .. offsets[v + 1]]
// with the weights of the same entries.
@group(1) @binding(10) var<storage, read> surface_interpolation_offsets: array<u32>;
@group(1) @binding(11) var<storage, read> surface_interpolation_nodes: array<u32>;
@group(1) @binding(12) var<storage, read> surface_interpolation_weights: array<f32>;
// Per gather point: the log step of the previous refinement pass, replaced by this pass's.
@group(1) @binding(13) var<storage, read_write> surface_steps: array<f32>;

// `contrast::surface::refinement_exponent`: 0.5 min(1, weights / (2 pi L^2)).
fn surface_refinement_exponent(weights: f32) -> f32 {
    let l = gabor.contrast.stationarity;
    let full = 2.0 * 3.14159265 * l * l;
    return 0.5 * clamp(weights / full, 0.0, 1.0);
}

fn thread_index(id: vec3<u32>, groups: vec3<u32>) -> u32 {
    return id.x + id.y * groups.x * WORKGROUP_SIZE;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn surface_energy_main(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let k = thread_index(id, groups);
    if k >= surface.count {
        return;
    }
    let p = surface_points[3u * k].xyz;
    let n = surface_points[3u * k + 1u].xyz;
    let t = surface_points[3u * k + 2u].xyz;
    let scale = surface_points[3u * k + 2u].w;
    let b = cross(n, t);
    var sum = 0.0;
    for (var j = 0u; j < 4u; j += 1u) {
        let uv = SURFACE_STENCIL[j];
        let s = gabor_surface(p + (t * uv.x + b * uv.y) * surface.spacing, n, t, scale);
        if gabor.contrast.estimator == CONTRAST_SQUARED {
            sum += s.x * s.x;
        } else {
            sum += 0.5 * (s.x * s.x + s.y * s.y);
        }
    }
    surface_energies_out[k] = sum / 4.0;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn surface_gather_main(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let v = thread_index(id, groups);
    if v >= surface.count {
        return;
    }
    let sums = surface_window_sums(v, surface_positions[v].xyz);
    var mean = 0.0;
    if sums.y > 0.0 {
        mean = max(sums.x / sums.y, 0.0);
    }
    if surface.first_pass != 0u {
        surface_contrast_out[v] = sqrt(mean);
        return;
    }
    let update = surface_refinement_exponent(sums.y) * log(max(mean, REFINE_MIN_MEAN));
    // The uniform holds the accelerated weights; a narrow window takes plain passes.
    var weights = vec2<f32>(surface.momentum, surface.gain);
    if gabor.contrast.accelerated == 0u {
        weights = vec2<f32>(0.0, 1.0);
    }
    let step = weights.x * surface_steps[v] + weights.y * update;
    surface_steps[v] = step;
    surface_contrast_out[v] = max(surface_contrast[v], surface.floor) * exp(step);
}

// `contrast::surface::Nodes::interpolate`: node contrasts (binding 4) to vertex contrasts.
@compute @workgroup_size(WORKGROUP_SIZE)
fn surface_interpolate_main(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let v = thread_index(id, groups);
    if v >= surface.count {
        return;
    }
    var sum = 0.0;
    let end = surface_interpolation_offsets[v + 1u];
    for (var i = surface_interpolation_offsets[v]; i < end; i += 1u) {
        sum += surface_interpolation_weights[i] * surface_contrast[surface_interpolation_nodes[i]];
    }
    surface_contrast_out[v] = sum;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn surface_ratio_main(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let k = thread_index(id, groups);
    if k >= surface.count {
        return;
    }
    let w = surface_sample_weights[k].xyz;
    let c0 = surface_contrast[surface_sample_corners[3u * k]];
    let c1 = surface_contrast[surface_sample_corners[3u * k + 1u]];
    let c2 = surface_contrast[surface_sample_corners[3u * k + 2u]];
    let c = max(w.x * c0 + w.y * c1 + w.z * c2, surface.floor);
    surface_ratios_out[k] = surface_energies[k] / (c * c);
}
