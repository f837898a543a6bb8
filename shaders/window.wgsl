// window.wgsl: the surface window (`contrast::surface::SurfaceWindow`): window samples on the
// mesh shared by all vertices, and each vertex's neighbour list (built on the CPU, static for
// a mesh and L). `surface_window_mean` is the GPU twin of `SurfaceWindow::mean`: the same
// neighbours in the same order, the same weights a_k exp(-|p - s_k|^2 / (2 L^2)).
//
// Needs: material.wgsl (for `gabor.contrast.stationarity`). The token WINDOW_GROUP is
// replaced by the window's group index when the shader is composed
// (`gpu::shaders::window_module`); the per-sample values it averages (energies, or energies
// / C^2 in refinement passes) are binding 3, written by a compute pass before (surface.wgsl).

// Per sample: position (xyz) and the surface area it stands for (w).
@group(WINDOW_GROUP) @binding(0) var<storage, read> window_samples: array<vec4<f32>>;
// Vertex v's neighbours are window_neighbours[window_offsets[v] .. window_offsets[v + 1]].
@group(WINDOW_GROUP) @binding(1) var<storage, read> window_offsets: array<u32>;
// Sample indices.
@group(WINDOW_GROUP) @binding(2) var<storage, read> window_neighbours: array<u32>;
// One value per sample.
@group(WINDOW_GROUP) @binding(3) var<storage, read> window_values: array<f32>;

// The weighted sum of `window_values` over vertex `vertex`'s window (`p`: the vertex's
// position) and the sum of the weights a_k exp(-|p - s_k|^2 / (2 L^2)).
fn surface_window_sums(vertex: u32, p: vec3<f32>) -> vec2<f32> {
    let l = gabor.contrast.stationarity;
    let inv_two_l2 = 1.0 / (2.0 * l * l);
    var sum = 0.0;
    var weights = 0.0;
    let end = window_offsets[vertex + 1u];
    for (var i = window_offsets[vertex]; i < end; i += 1u) {
        let s = window_neighbours[i];
        let sample = window_samples[s];
        let d = sample.xyz - p;
        let w = sample.w * exp(-dot(d, d) * inv_two_l2);
        sum += w * window_values[s];
        weights += w;
    }
    return vec2<f32>(sum, weights);
}

// The Gaussian-weighted mean of `window_values` over vertex `vertex`'s window; 0 for an
// empty window.
fn surface_window_mean(vertex: u32, p: vec3<f32>) -> f32 {
    let sums = surface_window_sums(vertex, p);
    if sums.y > 0.0 {
        return sums.x / sums.y;
    }
    return 0.0;
}
