// hash.wgsl: the integer hashes of src/hash.rs, bit for bit.
//
// Every random decision of the noise (impulse count, position, weight, frequency index) comes
// from these functions. WGSL u32 arithmetic wraps modulo 2^32 exactly like Rust's
// `wrapping_*`, so the GPU and the CPU make identical decisions. Floats come from the top 24
// bits, which are exact in f32. No dependencies.

// The PCG hash of Jarzynski & Olano (2020): one LCG step and PCG's RXS-M-XS permutation.
fn pcg(value: u32) -> u32 {
    let state = value * 747796405u + 2891336453u;
    let word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

// Key of the integer cell (x, y, z) for a user seed (2D noise uses z = 0).
fn cell_key(x: i32, y: i32, z: i32, seed: u32) -> u32 {
    return pcg(bitcast<u32>(x) + pcg(bitcast<u32>(y) + pcg(bitcast<u32>(z) + pcg(seed))));
}

// The index-th 32-bit random number of the stream of the cell with key `key`.
fn stream(key: u32, index: u32) -> u32 {
    return pcg(key + index);
}

// A uniform float in [0, 1) from the top 24 bits of `bits` (exact in f32).
fn unit_float(bits: u32) -> f32 {
    return f32(bits >> 8u) * (1.0 / 16777216.0);
}
