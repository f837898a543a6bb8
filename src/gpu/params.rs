//! The uniform and storage data the shaders read, laid out exactly as WGSL declares them
//! (`shaders/noise.wgsl`, `contrast.wgsl`, `shading.wgsl`, `material.wgsl`): `#[repr(C)]`,
//! 4-byte fields only, explicit padding, sizes multiples of 16 so they nest in a uniform.
//! `shaders/params.wgsl` declares the structs that hold them.

use bytemuck::{Pod, Zeroable};
use glam::{Vec2, Vec3};

use super::codes;
use crate::contrast::schedule::accelerates;
use crate::contrast::{ContrastConfig, Window, window_pattern};
use crate::noise::{GaborNoise, MAX_IMPULSES_PER_CELL, SurfacePoint};
use crate::shading::{Normalization, ToneParams};
use crate::spectrum::TABLE_BITS;

/// WGSL `NoiseParams` (48 bytes): the impulse process of a [`GaborNoise`].
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuNoiseParams {
    /// `1 / radius`: world units to cell units.
    pub inv_radius: f32,
    pub seed: u32,
    /// [`crate::noise::ImpulseCount`] (`NOISE_COUNT_*`).
    pub count_mode: u32,
    /// [`crate::noise::WeightDistribution`] (`NOISE_WEIGHTS_*`).
    pub weight_mode: u32,
    pub fixed_count_2d: u32,
    pub fixed_count_3d: u32,
    /// `exp(-mean)`, computed on the CPU so both sides compare against the same float.
    pub poisson_threshold_2d: f32,
    pub poisson_threshold_3d: f32,
    /// The table's [`crate::spectrum::FrequencyFrame`] (`NOISE_FRAME_*`).
    pub frame: u32,
    pub max_impulses: u32,
    /// `log2` of the table size.
    pub table_bits: u32,
    /// Where the noise's table starts in the material's table (layers share it).
    pub table_offset: u32,
}

impl GpuNoiseParams {
    /// The parameters of `noise`, with the same derived numbers the CPU evaluator uses.
    pub fn new(noise: &GaborNoise) -> Self {
        let config = noise.config();
        GpuNoiseParams {
            inv_radius: noise.inv_radius(),
            seed: config.seed,
            count_mode: codes::impulse_count(config.count),
            weight_mode: codes::weight_distribution(config.weights),
            fixed_count_2d: noise.fixed_count(2),
            fixed_count_3d: noise.fixed_count(3),
            poisson_threshold_2d: noise.poisson_threshold(2),
            poisson_threshold_3d: noise.poisson_threshold(3),
            frame: codes::frequency_frame(noise.table().frame),
            max_impulses: MAX_IMPULSES_PER_CELL,
            table_bits: TABLE_BITS,
            table_offset: 0,
        }
    }
}

/// WGSL `LayerParams` (192 bytes, binding 3 of the noise bind group): the layers beyond the
/// first of a layered noise ([`crate::layers`]), their tables after the first's.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuLayerParams {
    pub noise: [GpuNoiseParams; 3],
    /// x: the first layer's weight; y, z, w: the others'.
    pub weights: [f32; 4],
    /// y, z, w: the other layers' analytic sigma.
    pub sigmas: [f32; 4],
    /// x: the number of layers beyond the first.
    pub count: [u32; 4],
}

impl GpuLayerParams {
    /// The layers of a noise whose first layer has `weight`: `layers` are (noise, weight)
    /// pairs, at most 3; the `k`-th table follows at `(k + 1) TABLE_SIZE`.
    pub fn new(weight: f32, layers: &[(&GaborNoise, f32)]) -> Self {
        let mut params = GpuLayerParams::zeroed();
        params.weights[0] = weight;
        params.count[0] = layers.len().min(3) as u32;
        for (k, (noise, w)) in layers.iter().take(3).enumerate() {
            params.noise[k] = GpuNoiseParams {
                table_offset: ((k + 1) * crate::spectrum::TABLE_SIZE) as u32,
                ..GpuNoiseParams::new(noise)
            };
            params.weights[k + 1] = *w;
            params.sigmas[k + 1] = noise.variance_3d().sqrt();
        }
        params
    }
}

/// WGSL `ContrastParams` (16 bytes): the windowed-variance estimator.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuContrastParams {
    /// 0: squared (`n^2`), 1: envelope (`0.5 |n_c|^2`).
    pub estimator: u32,
    /// Number of window samples `M` (the pattern buffer holds `window_pattern(M)`).
    pub samples: u32,
    /// Stationarity scale `L`, world units.
    pub stationarity: f32,
    /// 1 when the refinement passes take the Chebyshev schedule
    /// ([`crate::contrast::schedule::accelerates`] of `L` and the noise's mean frequency).
    pub accelerated: u32,
}

impl GpuContrastParams {
    /// The parameters of `config` for noise of mean frequency `frequency` (not validated
    /// here; see [`ContrastConfig::validate`]).
    pub fn new(config: &ContrastConfig, frequency: f32) -> Self {
        GpuContrastParams {
            estimator: codes::estimator(config.estimator),
            samples: config.samples,
            stationarity: config.stationarity,
            accelerated: accelerates(
                matches!(config.window, Window::Surface { .. }),
                config.stationarity,
                frequency,
            ) as u32,
        }
    }
}

/// WGSL `ToneParams` (32 bytes): normalization, output and LUT coordinate (`shading.rs`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuToneParams {
    /// Analytic global standard deviation of the noise.
    pub sigma: f32,
    /// Contrast floor as a fraction of `sigma`.
    pub min_contrast: f32,
    /// LUT coordinate per unit of standard deviation.
    pub target_contrast: f32,
    /// [`Normalization`] (`TONE_NORMALIZATION_*`).
    pub normalization: u32,
    /// [`crate::shading::NoiseOutput`] (`OUTPUT_*`).
    pub output: u32,
    pub _pad: [u32; 3],
}

impl GpuToneParams {
    /// Tone parameters for a noise of global std `sigma`.
    pub fn new(sigma: f32, tone: &ToneParams, normalization: Normalization) -> Self {
        GpuToneParams {
            sigma,
            min_contrast: tone.min_contrast,
            target_contrast: tone.target_contrast,
            normalization: codes::normalization(normalization),
            output: codes::noise_output(tone.output),
            _pad: [0; 3],
        }
    }
}

/// WGSL `GaborParams` (96 bytes): the one uniform of the noise bind group (binding 0).
/// Offsets: `noise` 0, `contrast` 48, `tone` 64.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuParams {
    pub noise: GpuNoiseParams,
    pub contrast: GpuContrastParams,
    pub tone: GpuToneParams,
}

impl GpuParams {
    /// Parameters of `noise` with no contrast estimator configured (0 samples) and a tone
    /// that divides by the analytic surface sigma.
    pub fn new(noise: &GaborNoise) -> Self {
        GpuParams {
            noise: GpuNoiseParams::new(noise),
            contrast: GpuContrastParams::default(),
            tone: GpuToneParams::new(
                noise.variance_3d().sqrt(),
                &ToneParams::default(),
                Normalization::None,
            ),
        }
    }
}

/// Everything a noise bind group holds, as plain data: what [`super::NoiseMaterial`]
/// uploads and what [`crate::export`] writes to files for other engines.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialData {
    /// The `gabor` uniform (binding 0).
    pub params: GpuParams,
    /// The `gabor_layers` uniform (binding 3).
    pub layers: GpuLayerParams,
    /// The sampling tables, the first layer's then the others' (binding 1).
    pub tables: Vec<[f32; 4]>,
    /// The tangent window's pattern (binding 2).
    pub pattern: Vec<[f32; 2]>,
}

impl MaterialData {
    /// The data of the first layer `noise` with `weight` and up to 3 more (noise, weight),
    /// with the estimator of `contrast` and the default tone (vertex normalization).
    pub fn new(
        noise: &GaborNoise,
        weight: f32,
        layers: &[(&GaborNoise, f32)],
        contrast: &ContrastConfig,
    ) -> Self {
        let params = GpuParams {
            contrast: GpuContrastParams::new(contrast, noise.table().mean_frequency()),
            tone: GpuToneParams::new(
                noise.variance_3d().sqrt(),
                &ToneParams::default(),
                Normalization::Vertex,
            ),
            ..GpuParams::new(noise)
        };
        let mut tables = table_data(noise);
        for (layer, _) in layers {
            tables.extend(table_data(layer));
        }
        MaterialData {
            params,
            layers: GpuLayerParams::new(weight, layers),
            tables,
            pattern: pattern_data(contrast.samples),
        }
    }
}

/// The sampling table as the shader reads it: cycles per cell in xyz, w = 0.
pub(crate) fn table_data(noise: &GaborNoise) -> Vec<[f32; 4]> {
    noise
        .cell_frequencies()
        .iter()
        .map(|f| [f.x, f.y, f.z, 0.0])
        .collect()
}

/// The window pattern of `samples` points (`contrast::window_pattern`), as vec2s.
pub(crate) fn pattern_data(samples: u32) -> Vec<[f32; 2]> {
    window_pattern(samples)
        .into_iter()
        .map(|p: Vec2| [p.x, p.y])
        .collect()
}

/// A 2D point as the `eval_input` vec4 (xy).
pub(crate) fn pack_2d(p: Vec2) -> [f32; 4] {
    [p.x, p.y, 0.0, 0.0]
}

/// A 3D point as the `eval_input` vec4 (xyz).
pub(crate) fn pack_3d(p: Vec3) -> [f32; 4] {
    [p.x, p.y, p.z, 0.0]
}

/// A surface point as three `eval_input` vec4s: position, normal, tangent (w: the frequency
/// scale).
pub(crate) fn pack_surface(p: &SurfacePoint) -> [[f32; 4]; 3] {
    [
        pack_3d(p.position),
        pack_3d(p.normal),
        p.tangent.extend(p.frequency_scale).to_array(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};

    #[test]
    fn sizes_and_offsets_match_the_wgsl_layout() {
        assert_eq!(size_of::<GpuNoiseParams>(), 48);
        assert_eq!(size_of::<GpuContrastParams>(), 16);
        assert_eq!(size_of::<GpuToneParams>(), 32);
        assert_eq!(size_of::<GpuParams>(), 96);
        assert_eq!(size_of::<GpuLayerParams>(), 192);
        assert_eq!(offset_of!(GpuParams, contrast), 48);
        assert_eq!(offset_of!(GpuParams, tone), 64);
    }
}
