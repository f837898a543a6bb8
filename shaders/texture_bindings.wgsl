// texture_bindings.wgsl: the names material.wgsl provides (`gabor`, `gabor_layers`,
// `table_frequency`, `window_offset`), read from one RGBA32UI data texture instead of
// uniform and storage buffers, for targets without storage buffers (GLSL ES 3.00, WebGL2).
// The GPU twin of `export::texture_bindings` (src/export/texture_bindings.rs), which packs
// the texture: DATA_WIDTH texels a row; row 0 holds the parameters (texels 0-5 the
// GaborParams words, 6-17 the LayerParams words, 18 the rows of the pattern and the table),
// then the window pattern (two vec2 a texel), then the sampling tables (one vec4 a texel).
// Floats travel as their bits (bitcast), so the values are exactly the buffers'.
// `NOISE_GROUP` is replaced by the group index when the shader is composed.
//
// Needs: params.wgsl. A stage calls `load_noise_data()` before any noise function.

@group(NOISE_GROUP) @binding(0) var gabor_data: texture_2d<u32>;

var<private> gabor: GaborParams;
var<private> gabor_layers: LayerParams;
// x: the first row of the window pattern, y: the first row of the sampling tables.
var<private> gabor_data_rows: vec2<u32>;

// DATA_WIDTH: `export::texture_bindings::DATA_WIDTH` (prepended by its host).

// The texel at `index` in row-major order.
fn data_texel(index: u32) -> vec4<u32> {
    return textureLoad(gabor_data, vec2<i32>(i32(index % DATA_WIDTH), i32(index / DATA_WIDTH)), 0);
}

// The NoiseParams in the three texels from `first`.
fn noise_params_at(first: u32) -> NoiseParams {
    let a = data_texel(first);
    let b = data_texel(first + 1u);
    let c = data_texel(first + 2u);
    return NoiseParams(bitcast<f32>(a.x), a.y, a.z, a.w, b.x, b.y, bitcast<f32>(b.z), bitcast<f32>(b.w), c.x, c.y, c.z, c.w);
}

// Reads the parameters of row 0 into `gabor`, `gabor_layers` and `gabor_data_rows`.
fn load_noise_data() {
    let contrast = data_texel(3u);
    let tone = data_texel(4u);
    let tone_rest = data_texel(5u);
    gabor = GaborParams(
        noise_params_at(0u),
        ContrastParams(contrast.x, contrast.y, bitcast<f32>(contrast.z), contrast.w),
        ToneParams(bitcast<f32>(tone.x), bitcast<f32>(tone.y), bitcast<f32>(tone.z), tone.w, tone_rest.x, tone_rest.y, tone_rest.z, tone_rest.w),
    );
    gabor_layers = LayerParams(
        array<NoiseParams, 3>(noise_params_at(6u), noise_params_at(9u), noise_params_at(12u)),
        bitcast<vec4<f32>>(data_texel(15u)),
        bitcast<vec4<f32>>(data_texel(16u)),
        data_texel(17u),
    );
    gabor_data_rows = data_texel(18u).xy;
}

// Entry `index` of the sampling tables (what noise.wgsl reads).
fn table_frequency(index: u32) -> vec3<f32> {
    return bitcast<vec3<f32>>(data_texel(gabor_data_rows.y * DATA_WIDTH + index).xyz);
}

// Sample `k` of the window pattern (what contrast.wgsl reads).
fn window_offset(k: u32) -> vec2<f32> {
    let texel = data_texel(gabor_data_rows.x * DATA_WIDTH + k / 2u);
    return bitcast<vec2<f32>>(select(texel.xy, texel.zw, (k & 1u) == 1u));
}
