//! The data texture of `shaders/texture_bindings.wgsl`: a noise bind group's contents
//! ([`MaterialData`]) packed into one RGBA32UI texture, for targets that cannot read storage
//! buffers (GLSL ES 3.00, WebGL2). Floats are stored as their bits, so the shader reads back
//! exactly the values the buffers hold.
//!
//! Layout, [`DATA_WIDTH`] texels a row, row-major: texels 0-5 the `GaborParams` words, 6-17
//! the `LayerParams` words, 18 `(pattern row, table row, 0, 0)`; from row 1 the window
//! pattern (two `vec2` a texel); from the table row the sampling tables (one `vec4` a texel).

use crate::gpu::MaterialData;
use crate::gpu::shaders::{TEXTURE_BINDINGS, compose};

/// `texture_bindings.wgsl` with the data texture at `group`: the bindings module of the
/// export's WebGL2 variant.
pub fn module(group: u32) -> String {
    let source = format!(
        "const DATA_WIDTH: u32 = {DATA_WIDTH}u;\n{}",
        TEXTURE_BINDINGS.source
    );
    compose(&[(
        TEXTURE_BINDINGS.name,
        &source.replace("NOISE_GROUP", &group.to_string()),
    )])
}

/// Texels a row (`DATA_WIDTH` in the WGSL, generated from this).
pub const DATA_WIDTH: u32 = 64;
/// The row the window pattern starts at.
const PATTERN_ROW: u32 = 1;
/// The texel holding the pattern and table rows.
const ROWS_TEXEL: usize = 18;

/// An RGBA32UI texture, row-major, `width x height` texels of four u32.
#[derive(Clone, Debug, PartialEq)]
pub struct DataTexture {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[u32; 4]>,
}

impl DataTexture {
    /// The texels as little-endian bytes (what a host uploads as `Uint32Array`).
    pub fn to_le_bytes(&self) -> Vec<u8> {
        self.texels
            .iter()
            .flatten()
            .flat_map(|w| w.to_le_bytes())
            .collect()
    }
}

/// Packs `data` into the texture `texture_bindings.wgsl` reads.
pub fn pack(data: &MaterialData) -> DataTexture {
    let width = DATA_WIDTH as usize;
    let rows_for = |texels: usize| texels.div_ceil(width) as u32;
    let pattern_texels = data.pattern.len().div_ceil(2);
    let table_row = PATTERN_ROW + rows_for(pattern_texels);
    let height = table_row + rows_for(data.tables.len());
    let mut texels = vec![[0u32; 4]; width * height as usize];

    let words: Vec<u32> = bytemuck::bytes_of(&data.params)
        .chunks_exact(4)
        .chain(bytemuck::bytes_of(&data.layers).chunks_exact(4))
        .map(|b| u32::from_ne_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    for (texel, chunk) in texels.iter_mut().zip(words.chunks(4)) {
        texel[..chunk.len()].copy_from_slice(chunk);
    }
    debug_assert_eq!(words.len(), 4 * ROWS_TEXEL);
    texels[ROWS_TEXEL] = [PATTERN_ROW, table_row, 0, 0];

    let pattern_start = PATTERN_ROW as usize * width;
    for (k, pair) in data.pattern.chunks(2).enumerate() {
        let texel = &mut texels[pattern_start + k];
        for (j, p) in pair.iter().enumerate() {
            texel[2 * j] = p[0].to_bits();
            texel[2 * j + 1] = p[1].to_bits();
        }
    }
    let table_start = table_row as usize * width;
    for (texel, f) in texels[table_start..].iter_mut().zip(&data.tables) {
        *texel = f.map(f32::to_bits);
    }
    DataTexture {
        width: DATA_WIDTH,
        height,
        texels,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contrast::{ContrastConfig, Window};
    use crate::noise::{GaborNoise, ImpulseConfig};
    use crate::spectrum::Spectrum;

    #[test]
    fn the_parameters_pattern_and_table_land_where_the_shader_reads_them() {
        let table = Spectrum::BiLobe {
            frequency: 1.0 / 16.0,
            orientation: 0.3,
            width: 1.0 / 128.0,
        }
        .compile()
        .unwrap();
        let noise = GaborNoise::new(table, ImpulseConfig::default()).unwrap();
        let contrast = ContrastConfig {
            estimator: Default::default(),
            window: Window::Tangent,
            samples: 5,
            stationarity: 1.0,
            iterations: 1,
        };
        let data = MaterialData::new(&noise, 1.0, &[], &contrast);
        let texture = pack(&data);
        assert_eq!(
            texture.texels.len(),
            (texture.width * texture.height) as usize
        );
        // The seed is the second word of NoiseParams.
        assert_eq!(texture.texels[0][1], data.params.noise.seed);
        let [pattern_row, table_row, ..] = texture.texels[ROWS_TEXEL];
        assert_eq!(pattern_row, PATTERN_ROW);
        // Pattern sample 3 is the second half of texel 1 of the pattern rows.
        let texel = texture.texels[(pattern_row * DATA_WIDTH + 1) as usize];
        assert_eq!([texel[2], texel[3]], data.pattern[3].map(f32::to_bits));
        // Table entry 100.
        let texel = texture.texels[(table_row * DATA_WIDTH + 100) as usize];
        assert_eq!(texel, data.tables[100].map(f32::to_bits));
    }
}
