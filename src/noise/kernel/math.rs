//! The kernel's arithmetic: the multiply-add and round of each CPU level ([`Arithmetic`]),
//! and the branch-free polynomials built on them (envelope, sine and cosine, `exp(-x)`).

/// The two operations whose best form depends on the CPU: `a * b + c`, and rounding to the
/// nearest integer. Rust never contracts `a * b + c` by itself, so the kernels name the form:
/// [`Fma`] for the AVX2 build (one fused, once-rounded instruction, which also halves the
/// polynomials' dependency chains; a hardware `vroundps`), [`Portable`] elsewhere (without FMA
/// hardware `f32::mul_add` is a libm call, far slower than a multiply and an add; rounding by
/// a magic-number add, which needs no SSE4.1). Both round ties to even, so they round alike.
pub trait Arithmetic {
    fn mul_add(a: f32, b: f32, c: f32) -> f32;
    /// `x` rounded to the nearest integer, ties to even, for `|x| < 2^22`.
    fn round(x: f32) -> f32;
}

/// Fma multiply-add and hardware rounding (in a function built with `fma` and SSE4.1).
pub struct Fma;

/// A multiply then an add, each rounded; rounding by adding and subtracting `1.5 * 2^23`.
pub struct Portable;

impl Arithmetic for Fma {
    #[inline(always)]
    fn mul_add(a: f32, b: f32, c: f32) -> f32 {
        a.mul_add(b, c)
    }

    #[inline(always)]
    fn round(x: f32) -> f32 {
        x.round_ties_even()
    }
}

impl Arithmetic for Portable {
    #[inline(always)]
    fn mul_add(a: f32, b: f32, c: f32) -> f32 {
        a * b + c
    }

    #[inline(always)]
    fn round(x: f32) -> f32 {
        const ROUND: f32 = 12_582_912.0; // 1.5 * 2^23: the sum has no fraction bits left
        (x + ROUND) - ROUND
    }
}

/// `c[0] + c[1] x + ... + c[7] x^7` by Estrin's scheme: pairs `c[2i] + c[2i+1] x`, then
/// pairs of those with `x^2`, then with `x^4`. Its dependency chain is three multiply-adds
/// long, not Horner's seven: the kernel loops are bound by that latency (their iterations'
/// chains fill the FP scheduler), not by the two extra multiplies. Shorter polynomials pass
/// zeros for their top coefficients (folded away: no term is added for them).
#[inline(always)]
fn polynomial<A: Arithmetic>(x: f32, c: [f32; 8]) -> f32 {
    let x2 = x * x;
    let pair = |i: usize| match c[i + 1] {
        0.0 => c[i],
        top => A::mul_add(top, x, c[i]),
    };
    let (p01, p23, p45, p67) = (pair(0), pair(2), pair(4), pair(6));
    let low = A::mul_add(p23, x2, p01);
    let high = match c[6..] {
        [0.0, 0.0] => p45,
        _ => A::mul_add(p67, x2, p45),
    };
    A::mul_add(high, x2 * x2, low)
}

/// `20^-s` for `s` in `[0, 1]` (the truncated kernel's envelope), degree-7 polynomial,
/// max error 1.7e-6.
#[inline(always)]
pub fn envelope<A: Arithmetic>(s: f32) -> f32 {
    const C: [f32; 8] = [
        0.999_998_7,
        -2.995_565_6,
        4.483_596_4,
        -4.450_729,
        3.230_487,
        -1.718_44,
        0.603_668,
        -0.103_017_055,
    ];
    polynomial::<A>(s, C)
}

/// `(sin 2 pi t, cos 2 pi t)` for any `|t| < 2^22` turns: reduction to `[-1/2, 1/2]` by
/// round-to-nearest ([`Arithmetic::round`]) and two polynomials in `t^2`, max error 1.2e-6.
#[inline(always)]
pub fn sincos_turns<A: Arithmetic>(t: f32) -> (f32, f32) {
    let r = t - A::round(t);
    let r2 = r * r;
    const C: [f32; 8] = [
        0.999_999_99,
        -19.739_204,
        64.939_12,
        -85.450_14,
        60.167_62,
        -25.967_57,
        6.528_613_4,
        0.0,
    ];
    const S: [f32; 8] = [
        std::f32::consts::TAU, // the fitted leading coefficient is 2 pi to f32 precision
        -41.341_7,
        81.605_13,
        -76.703_02,
        42.025_924,
        -14.899_834,
        3.238_118_4,
        0.0,
    ];
    (polynomial::<A>(r2, S) * r, polynomial::<A>(r2, C))
}

/// `exp(-x)` for `x >= 0` (larger arguments than the envelope's: the footprint filter's
/// attenuation), by `2^-y = 2^-i e^(-f ln 2)` with `i` the nearest integer to `y = x log2 e`
/// and a degree-5 Taylor polynomial for `|f ln 2| <= 0.35`; relative error below
/// `4e-6 + 7e-8 x` (the polynomial, then the rounding of `x log2 e`), and `2^-126` (not 0)
/// from `x = 87.3` on. `i` is read from the bits of the rounding sum itself (no float-to-int
/// conversion, which is slow in SIMD).
#[inline(always)]
pub fn exp_neg<A: Arithmetic>(x: f32) -> f32 {
    const ROUND: f32 = 12_582_912.0; // 1.5 * 2^23: i sits in the low mantissa bits
    let y = (x * std::f32::consts::LOG2_E).clamp(0.0, 126.0);
    let rounded = y + ROUND;
    let i = rounded.to_bits().wrapping_sub(ROUND.to_bits());
    let f = (y - (rounded - ROUND)) * std::f32::consts::LN_2;
    const C: [f32; 8] = [
        1.0,
        -1.0,
        0.5,
        -1.0 / 6.0,
        1.0 / 24.0,
        -1.0 / 120.0,
        0.0,
        0.0,
    ];
    polynomial::<A>(f, C) * f32::from_bits((127 - i) << 23)
}

#[cfg(test)]
mod tests {
    use super::super::LN_20;
    use super::*;

    #[test]
    fn envelope_matches_exp() {
        for i in 0..=1000 {
            let s = i as f32 / 1000.0;
            let exact = (-LN_20 as f64 * s as f64).exp();
            for (name, value) in [
                ("portable", envelope::<Portable>(s)),
                ("fma", envelope::<Fma>(s)),
            ] {
                assert!((value as f64 - exact).abs() < 2e-6, "{name}, s = {s}");
            }
        }
    }

    #[test]
    fn exp_neg_matches_exp() {
        for i in 0..=20_000 {
            let x = i as f32 * 0.004_37;
            let exact = (-(x as f64)).exp();
            for (name, value) in [
                ("portable", exp_neg::<Portable>(x)),
                ("fma", exp_neg::<Fma>(x)),
            ] {
                let relative = (value as f64 - exact).abs() / exact;
                assert!(
                    relative < 4e-6 + 7e-8 * x as f64 || x > 87.0,
                    "{name}, x = {x}: {relative}"
                );
            }
        }
        for value in [exp_neg::<Portable>(1e9), exp_neg::<Fma>(1e9)] {
            assert!(value > 0.0 && value < 1e-37);
        }
        assert_eq!(exp_neg::<Portable>(0.0), 1.0);
        assert_eq!(exp_neg::<Fma>(0.0), 1.0);
    }

    #[test]
    fn sincos_matches_libm_over_many_turns() {
        for i in -20_000..=20_000 {
            let t = i as f32 * 0.001_37;
            let angle = std::f64::consts::TAU * t as f64;
            for (name, (s, c)) in [
                ("portable", sincos_turns::<Portable>(t)),
                ("fma", sincos_turns::<Fma>(t)),
            ] {
                assert!((s as f64 - angle.sin()).abs() < 3e-6, "{name}: sin at {t}");
                assert!((c as f64 - angle.cos()).abs() < 3e-6, "{name}: cos at {t}");
            }
        }
    }
}
