// eval.wgsl: compute entry points that evaluate the noise over arrays of points
// (`gpu::GpuNoise`: the GPU-vs-CPU tests, tools). One thread per point, WORKGROUP_SIZE
// threads a group, 1D dispatch; the point count is the length of the output array.
//
// Needs: the whole library (hash, noise, contrast, shading, bindings at group 0).

// WORKGROUP_SIZE: `gpu::codes::WORKGROUP_SIZE` (generated).

// Input points, vec4 each (w unused): 2D points use xy, solid points xyz; surface points are
// three vec4s, position, normal, tangent (w: the frequency scale).
@group(1) @binding(0) var<storage, read> eval_input: array<vec4<f32>>;
// Output: (value, quadrature) pairs; filtered surface points write two, (value, quadrature)
// and (variance kept, 0).
// Filtered surface points take five vec4s: the surface point's three, the footprint's dx, dy.
@group(1) @binding(1) var<storage, read_write> eval_output: array<f32>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_2d_main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&eval_output) / 2u {
        return;
    }
    let r = gabor_2d(eval_input[i].xy);
    eval_output[2u * i] = r.x;
    eval_output[2u * i + 1u] = r.y;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_solid_main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&eval_output) / 2u {
        return;
    }
    let r = gabor_solid(eval_input[i].xyz);
    eval_output[2u * i] = r.x;
    eval_output[2u * i + 1u] = r.y;
}

// `output_value` of (value, quadrature, contrast, has_contrast) under `gabor.tone`: (output, 0).
@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_output_main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&eval_output) / 2u {
        return;
    }
    let p = eval_input[i];
    let tone = gabor.tone;
    eval_output[2u * i] = output_value(p.xy, p.z, p.w > 0.5, tone.sigma, tone.min_contrast, tone.output);
    eval_output[2u * i + 1u] = 0.0;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_surface_filtered_main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&eval_output) / 4u {
        return;
    }
    let tangent = eval_input[5u * i + 2u];
    let r = gabor_surface_filtered(eval_input[5u * i].xyz, eval_input[5u * i + 1u].xyz, tangent.xyz, tangent.w, eval_input[5u * i + 3u].xyz, eval_input[5u * i + 4u].xyz);
    eval_output[4u * i] = r.x;
    eval_output[4u * i + 1u] = r.y;
    eval_output[4u * i + 2u] = r.z;
    eval_output[4u * i + 3u] = 0.0;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_surface_main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&eval_output) / 2u {
        return;
    }
    let tangent = eval_input[3u * i + 2u];
    let r = gabor_surface(eval_input[3u * i].xyz, eval_input[3u * i + 1u].xyz, tangent.xyz, tangent.w);
    eval_output[2u * i] = r.x;
    eval_output[2u * i + 1u] = r.y;
}
