//! The numbers the Rust side and the WGSL share, written once: the code of every enum the
//! uniforms carry (the encoders below, which `gpu::params` and the frame uniforms call) and
//! the numeric constants of the CPU reference. [`constants_module`] generates the WGSL
//! constants from them, and every composed shader starts with it, so no shader declares a
//! code or a constant of its own.

use std::fmt::Write as _;

use crate::contrast::Estimator;
use crate::noise::{ImpulseCount, WeightDistribution};
use crate::render::Lighting;
use crate::shading::{NoiseOutput, Normalization, PhaseProfile};
use crate::spectrum::FrequencyFrame;

/// Workgroup size of every compute entry point (`WORKGROUP_SIZE` in the WGSL).
pub(crate) const WORKGROUP_SIZE: u32 = 64;

/// `REFINE_NO_LANDING` of `tangent.wgsl`: the first word of a tangent-window sample that did
/// not land on the surface.
pub(crate) const NO_LANDING: u32 = u32::MAX;

/// `NoiseParams::count_mode`.
pub(crate) fn impulse_count(count: ImpulseCount) -> u32 {
    match count {
        ImpulseCount::Fixed => 0,
        ImpulseCount::Poisson => 1,
    }
}

/// `NoiseParams::weight_mode`.
pub(crate) fn weight_distribution(weights: WeightDistribution) -> u32 {
    match weights {
        WeightDistribution::Uniform => 0,
        WeightDistribution::Bernoulli => 1,
    }
}

/// `NoiseParams::frame`.
pub(crate) fn frequency_frame(frame: FrequencyFrame) -> u32 {
    match frame {
        FrequencyFrame::Tangent => 0,
        FrequencyFrame::World => 1,
        FrequencyFrame::Isotropic => 2,
    }
}

/// `ContrastParams::estimator`.
pub(crate) fn estimator(estimator: Estimator) -> u32 {
    match estimator {
        Estimator::Squared => 0,
        Estimator::Envelope => 1,
    }
}

/// `ToneParams::normalization`.
pub(crate) fn normalization(normalization: Normalization) -> u32 {
    match normalization {
        Normalization::None => 0,
        Normalization::Vertex => 1,
    }
}

/// `ToneParams::output`.
pub(crate) fn noise_output(output: NoiseOutput) -> u32 {
    match output {
        NoiseOutput::Value => 0,
        NoiseOutput::Phase(PhaseProfile::Sine) => 1,
        NoiseOutput::Phase(PhaseProfile::Sawtooth) => 2,
        NoiseOutput::Phase(PhaseProfile::Square) => 3,
        NoiseOutput::Intensity => 4,
    }
}

/// The frame uniforms' lighting mode.
pub(crate) fn lighting(lighting: &Lighting) -> u32 {
    match lighting {
        Lighting::Unlit => 0,
        Lighting::Lambert { .. } => 1,
    }
}

/// The WGSL module of the shared codes and constants, each generated from its Rust
/// definition (floats printed in their shortest form that reads back to the same `f32`).
pub(crate) fn constants_module() -> String {
    use crate::shading::{RAYLEIGH_MEAN, RAYLEIGH_STD};
    let codes = [
        ("NOISE_COUNT_FIXED", impulse_count(ImpulseCount::Fixed)),
        ("NOISE_COUNT_POISSON", impulse_count(ImpulseCount::Poisson)),
        (
            "NOISE_WEIGHTS_UNIFORM",
            weight_distribution(WeightDistribution::Uniform),
        ),
        (
            "NOISE_WEIGHTS_BERNOULLI",
            weight_distribution(WeightDistribution::Bernoulli),
        ),
        (
            "NOISE_FRAME_TANGENT",
            frequency_frame(FrequencyFrame::Tangent),
        ),
        ("NOISE_FRAME_WORLD", frequency_frame(FrequencyFrame::World)),
        (
            "NOISE_FRAME_ISOTROPIC",
            frequency_frame(FrequencyFrame::Isotropic),
        ),
        ("CONTRAST_SQUARED", estimator(Estimator::Squared)),
        ("CONTRAST_ENVELOPE", estimator(Estimator::Envelope)),
        (
            "TONE_NORMALIZATION_NONE",
            normalization(Normalization::None),
        ),
        (
            "TONE_NORMALIZATION_VERTEX",
            normalization(Normalization::Vertex),
        ),
        ("OUTPUT_VALUE", noise_output(NoiseOutput::Value)),
        (
            "OUTPUT_PHASE_SINE",
            noise_output(NoiseOutput::Phase(PhaseProfile::Sine)),
        ),
        (
            "OUTPUT_PHASE_SAWTOOTH",
            noise_output(NoiseOutput::Phase(PhaseProfile::Sawtooth)),
        ),
        (
            "OUTPUT_PHASE_SQUARE",
            noise_output(NoiseOutput::Phase(PhaseProfile::Square)),
        ),
        ("OUTPUT_INTENSITY", noise_output(NoiseOutput::Intensity)),
        ("LIGHTING_UNLIT", lighting(&Lighting::Unlit)),
        (
            "LIGHTING_LAMBERT",
            lighting(&Lighting::Lambert {
                direction: glam::Vec3::Y,
                ambient: 0.0,
            }),
        ),
        ("KEPT_SAMPLES", crate::noise::KEPT_SAMPLES as u32),
        ("WORKGROUP_SIZE", WORKGROUP_SIZE),
        ("REFINE_NO_LANDING", NO_LANDING),
    ];
    let floats = [
        ("LN_20", crate::noise::LN_20),
        ("REFINE_MIN_MEAN", crate::contrast::schedule::MIN_MEAN),
        ("RAYLEIGH_MEAN", RAYLEIGH_MEAN),
        ("RAYLEIGH_STD", RAYLEIGH_STD),
        ("LUT_BLUR_MAX", crate::lut::LUT_BLUR_MAX),
    ];
    let mut out = String::from(
        "// Generated by gpu::codes::constants_module from the Rust encoders and constants.\n",
    );
    for (name, value) in codes {
        let _ = writeln!(out, "const {name}: u32 = {value}u;");
    }
    for (name, value) in floats {
        let _ = writeln!(out, "const {name}: f32 = {value:?};");
    }
    out
}

/// The constant only the surface window's passes use, generated like
/// [`constants_module`]'s and composed into `surface_shader` alone (an array constant in
/// every shader would reach the export's targets, where some compilers trip on it).
pub(crate) fn surface_constants() -> String {
    let stencil: Vec<String> = crate::contrast::surface::STENCIL
        .iter()
        .map(|[x, y]| format!("vec2<f32>({x:?}, {y:?})"))
        .collect();
    format!(
        "const SURFACE_STENCIL = array<vec2<f32>, {}>({});\n",
        stencil.len(),
        stencil.join(", ")
    )
}
