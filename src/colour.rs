//! Colour in one place: the sRGB transfer functions (IEC 61966-2-1) and the 8-bit encoding of
//! linear-light colours, which the LUTs, the CPU renderer and the GPU's uniforms share.

use glam::Vec3;

/// sRGB-encoded value in [0, 1] to linear light (IEC 61966-2-1). Inputs are clamped to [0, 1];
/// NaN gives 0.
pub fn srgb_to_linear(v: f32) -> f32 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear light in [0, 1] to the sRGB encoding (IEC 61966-2-1). Inputs are clamped to [0, 1];
/// NaN gives 0.
pub fn linear_to_srgb(v: f32) -> f32 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    if v <= 0.003_130_8 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// Component-wise [`srgb_to_linear`].
pub fn srgb_to_linear_vec3(c: Vec3) -> Vec3 {
    Vec3::new(
        srgb_to_linear(c.x),
        srgb_to_linear(c.y),
        srgb_to_linear(c.z),
    )
}

/// Component-wise [`linear_to_srgb`].
pub fn linear_to_srgb_vec3(c: Vec3) -> Vec3 {
    Vec3::new(
        linear_to_srgb(c.x),
        linear_to_srgb(c.y),
        linear_to_srgb(c.z),
    )
}

/// A [0, 1] value to 8 bits, rounding to nearest (clamped; NaN gives 0).
pub fn unorm_to_u8(v: f32) -> u8 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    (v * 255.0 + 0.5) as u8
}

/// Linear-light colour to 8-bit sRGB.
pub fn encode_srgb8(linear: Vec3) -> [u8; 3] {
    let s = linear_to_srgb_vec3(linear);
    [unorm_to_u8(s.x), unorm_to_u8(s.y), unorm_to_u8(s.z)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trip() {
        for v in 0..=255u8 {
            let s = v as f32 / 255.0;
            let lin = srgb_to_linear(s);
            assert_eq!(unorm_to_u8(linear_to_srgb(lin)), v);
            assert!((linear_to_srgb(lin) - s).abs() < 1e-5);
        }
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
        assert!((srgb_to_linear(0.5) - 0.214_041).abs() < 1e-5);
        assert_eq!(encode_srgb8(Vec3::new(-1.0, f32::NAN, 2.0)), [0, 0, 255]);
    }
}
