// texture.wgsl (host: gpu/render/texture.rs; CPU twin: bake/texture.rs): the stages of the
// bake's texture-space rasterization, appended to render.wgsl (its `Frame`, `VertexOut`, LUT
// bindings and `shade_point`'s helpers) by `gpu::shaders::texture_shader`.
//
// Texture-space rasterization for baking (`GpuRenderer::bake_texels`): the triangle drawn at its texture coordinates (the crate's v-up
// coordinates: NDC y = 2 v - 1 puts v = 1 on the image's top row), shaded at the surface
// point with the interpolated normal (no viewer to face), normalized by the interpolated
// vertex contrast, through the LUT; the sRGB colour is stored as it is (Rgba8Unorm), alpha
// 1 marks the texel covered.
struct BakeIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) direction: vec3<f32>,
    @location(3) contrast: f32,
    @location(4) uv: vec2<f32>,
    @location(5) contrast_map: f32,
    @location(6) frequency_scale: f32,
    @location(7) layer_contrast: vec3<f32>,
    @location(8) dominance: f32,
}

@vertex
fn vs_bake(v: BakeIn) -> VertexOut {
    var out: VertexOut;
    out.clip = vec4<f32>(2.0 * v.uv.x - 1.0, 2.0 * v.uv.y - 1.0, 0.5, 1.0);
    out.world = v.position;
    out.normal = v.normal;
    out.direction = v.direction;
    out.contrast = v.contrast;
    out.contrast_map = v.contrast_map;
    out.frequency_scale = v.frequency_scale;
    out.layer_contrast = v.layer_contrast;
    out.dominance = v.dominance;
    return out;
}

@fragment
fn fs_bake(in: VertexOut) -> @location(0) vec4<f32> {
    // Texture space: the derivatives are the texel's footprint on the surface.
    let dpx = dpdx(in.world);
    let dpy = dpdy(in.world);
    let geometric = normalize_or(cross(dpx, dpy), vec3<f32>(0.0, 1.0, 0.0));
    var n = normalize_or(in.normal, geometric);
    let m = in.contrast_map;
    var unit: f32;
    var blur = 0.0;
    if gabor_layers.count.x > 0u {
        let footprint = frame.forward.w;
        let layered = gabornorm_layered_unit_value(in.world, n, in.direction, in.frequency_scale, in.contrast, in.layer_contrast, in.dominance, dpx * footprint, dpy * footprint);
        unit = layered.x * m;
        blur = gabor.tone.target_contrast * m * sqrt(layered.y);
    } else if frame.forward.w > 0.0 {
        let filtered = gabornorm_filtered_unit_value(in.world, n, in.direction, in.frequency_scale, in.contrast, dpx, dpy);
        unit = filtered.x * m;
        blur = gabor.tone.target_contrast * m * sqrt(filtered.y);
    } else {
        unit = gabornorm_unit_value(in.world, n, in.direction, in.frequency_scale, in.contrast) * m;
    }
    let srgb = sample_lut_blurred(lut_texture, lut_sampler, lut_coordinate(unit, gabor.tone.target_contrast), blur);
    return vec4<f32>(srgb.xyz, 1.0);
}
