//! Integer hashing shared bit for bit by the CPU reference and the WGSL shaders.
//!
//! Every random decision of the noise (impulse count, position, weight, frequency index) is
//! drawn from these functions, which use only 32-bit wrapping integer arithmetic, so the GPU
//! and the CPU make identical decisions. Floats come from the top 24 bits, which are exact in
//! `f32`. `shaders/hash.wgsl` is the GPU twin, line for line.

/// The PCG hash of Jarzynski & Olano (2020), "Hash Functions for GPU Rendering": one LCG step
/// followed by PCG's RXS-M-XS output permutation. Good avalanche at a handful of operations.
#[inline(always)]
pub fn pcg(value: u32) -> u32 {
    let state = value.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
    let word = ((state >> ((state >> 28) + 4)) ^ state).wrapping_mul(277_803_737);
    (word >> 22) ^ word
}

/// Key of a 3D integer cell for a user seed: nested PCG hashes of the coordinates (2D noise
/// uses `z = 0`). Distinct seeds give unrelated impulse sets.
#[inline(always)]
pub fn cell_key(x: i32, y: i32, z: i32, seed: u32) -> u32 {
    pcg((x as u32).wrapping_add(pcg(
        (y as u32).wrapping_add(pcg((z as u32).wrapping_add(pcg(seed))))
    )))
}

/// The `index`-th 32-bit random number of the stream of the cell with key `key`.
///
/// The stream is counter based (one hash of key plus counter) rather than sequential, so the
/// numbers of different impulses are independent and can be generated in parallel lanes.
/// Keys are themselves hashes, so two cells' counter ranges overlap with negligible
/// probability.
#[inline(always)]
pub fn stream(key: u32, index: u32) -> u32 {
    pcg(key.wrapping_add(index))
}

/// A uniform float in `[0, 1)` from the top 24 bits of `bits` (exact in `f32`).
#[inline(always)]
pub fn unit_float(bits: u32) -> f32 {
    (bits >> 8) as f32 * (1.0 / 16_777_216.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pcg_matches_published_reference_values() {
        // Values computed independently (Python, explicit mod 2^32 arithmetic).
        assert_eq!(pcg(0), 129_708_002);
        assert_eq!(pcg(1), 2_831_084_092);
        assert_eq!(pcg(2), 2_055_130_248);
    }

    #[test]
    fn stream_bits_are_balanced() {
        // Each of the 32 output bits is set about half the time over a cell's stream.
        let n = 1 << 16;
        let mut counts = [0u32; 32];
        for i in 0..n {
            let v = stream(cell_key(3, -7, 11, 42), i);
            for (b, c) in counts.iter_mut().enumerate() {
                *c += (v >> b) & 1;
            }
        }
        for (b, &c) in counts.iter().enumerate() {
            let frac = c as f64 / n as f64;
            assert!(
                (frac - 0.5).abs() < 0.01,
                "bit {b} set with frequency {frac}"
            );
        }
    }

    #[test]
    fn unit_float_covers_the_unit_interval() {
        assert_eq!(unit_float(0), 0.0);
        assert!(unit_float(u32::MAX) < 1.0);
        assert!(unit_float(u32::MAX) > 0.999_999);
    }
}
