//! The kernel sums over a batch: tangent-frame, planar (with its shared-frequency form),
//! world-frame and isotropic, plain or filtered by a footprint, each built for the CPU's
//! SIMD level and dispatched to it.

use glam::Vec3;

use super::batch::{BatchView, SharedFrequency};
use super::math::{Arithmetic, Fma, Portable, envelope, exp_neg, sincos_turns};
use super::{LANES, LN_20, Simd, simd};
use crate::spectrum::isotropic_rescale;

/// The pixel footprint as the filtered kernel sums see it: two vectors whose dot products
/// with an impulse's frequency (cycles per cell) give the exponent of its attenuation,
/// `exp(-((f.kx)^2 + (f.ky)^2))`. Tangent-frame sums use `(u, v)` components, world sums
/// `(x, y, z)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterAxes {
    pub kx: Vec3,
    pub ky: Vec3,
}

impl FilterAxes {
    /// No footprint: the unfiltered sums' axes.
    pub const NONE: FilterAxes = FilterAxes {
        kx: Vec3::ZERO,
        ky: Vec3::ZERO,
    };
}

/// The first `runs` runs of [`LANES`] entries of a padded field of the batch. Every field is
/// cut to the same count, so that indexing them by run needs no bounds check in the loop.
#[inline(always)]
fn runs(field: &[f32], runs: usize) -> &[[f32; LANES]] {
    &field.as_chunks::<LANES>().0[..runs]
}

/// A sum's per-lane accumulators, real and quadrature parts: the kernel loops fill them, and
/// [`Lanes::total`] (or the x86 levels' own reduction) adds them up.
#[derive(Clone, Copy)]
struct Lanes {
    re: [f32; LANES],
    im: [f32; LANES],
}

impl Lanes {
    const ZERO: Lanes = Lanes {
        re: [0.0; LANES],
        im: [0.0; LANES],
    };

    /// The totals `(re, im)`, each lane array's halves added pairwise (16 to 8, 4, 2, 1):
    /// the order of the x86 levels' vector reduction, so that every level sums alike.
    #[inline(always)]
    fn total(self) -> (f32, f32) {
        fn halves<const N: usize, const H: usize>(v: [f32; N]) -> [f32; H] {
            std::array::from_fn(|k| v[k] + v[k + H])
        }
        let sum = |lanes: [f32; LANES]| {
            let eight: [f32; 8] = halves(lanes);
            let four: [f32; 4] = halves(eight);
            let two: [f32; 2] = halves(four);
            two[0] + two[1]
        };
        (sum(self.re), sum(self.im))
    }
}

/// A kernel's gain at squared distance `s` (cell units): its weight `w` times the envelope
/// `exp(-LN_20 s)`, cut at `s < 1`. `FILTERED` convolves the kernel with the pixel footprint
/// (Lagae and Drettakis 2011, for an envelope wide against the footprint): its harmonic is
/// attenuated by the footprint's Fourier transform at its frequency, `exp(-(ax^2 + ay^2))`
/// with `(ax, ay)` the frequency's dot products with the [`FilterAxes`], folded into the
/// envelope's exponent (one `exp_neg` in place of the envelope's polynomial).
#[inline(always)]
fn kernel_gain<A: Arithmetic, const FILTERED: bool>(w: f32, s: f32, ax: f32, ay: f32) -> f32 {
    // The cut is a select, last: whatever the polynomial gives past `s = 1` (up to infinity
    // at a padding impulse, or NaN times its zero weight) is dropped, so `s` needs no clamp,
    // and a unit weight costs nothing (a masked move).
    let gain = match FILTERED {
        false => w * envelope::<A>(s),
        true => {
            let exponent = A::mul_add(ay, ay, A::mul_add(ax, ax, LN_20 * s));
            w * exp_neg::<A>(exponent)
        }
    };
    if s < 1.0 { gain } else { 0.0 }
}

/// The sum over `batch` of `gain (cos, sin)(2 pi phase)` at `q` ([`kernel_gain`]), with
/// `d = q - x_i` and `phase = (d.t) fu + (d.b) fv`: tangent-frame frequencies (surface noise
/// uses the shading point's tangent frame). `PLANAR` is the 2D case (`z = 0`, `t = x`,
/// `b = y`, or world frequencies seen from `+z`), where the same sum drops its zero terms;
/// `FILTERED` reads `axes` in `(u, v)` components. Returns `(real, quadrature)`.
#[inline(always)]
fn sum_tangent_lanes<A: Arithmetic, const PLANAR: bool, const FILTERED: bool>(
    batch: BatchView<'_>,
    q: Vec3,
    t: Vec3,
    b: Vec3,
    axes: FilterAxes,
) -> Lanes {
    let Lanes { mut re, mut im } = Lanes::ZERO;
    let n = batch.len() / LANES;
    let (xs, ys, zs) = (runs(batch.x(), n), runs(batch.y(), n), runs(batch.z(), n));
    let (ws, fus, fvs) = (
        runs(batch.weight(), n),
        runs(batch.fu(), n),
        runs(batch.fv(), n),
    );
    let (kx, ky) = (axes.kx, axes.ky);
    let dot = |x: f32, y: f32, z: f32, v: Vec3| A::mul_add(x, v.x, A::mul_add(y, v.y, z * v.z));
    for run in 0..n {
        let (x, y, z, w, fu, fv) = (&xs[run], &ys[run], &zs[run], &ws[run], &fus[run], &fvs[run]);
        for k in 0..LANES {
            let (dx, dy) = (q.x - x[k], q.y - y[k]);
            let (s, du, dv) = if PLANAR {
                (A::mul_add(dx, dx, dy * dy), dx, dy)
            } else {
                let dz = q.z - z[k];
                (
                    A::mul_add(dx, dx, A::mul_add(dy, dy, dz * dz)),
                    dot(dx, dy, dz, t),
                    dot(dx, dy, dz, b),
                )
            };
            let (ax, ay) = match FILTERED {
                true => (
                    A::mul_add(fu[k], kx.x, fv[k] * kx.y),
                    A::mul_add(fu[k], ky.x, fv[k] * ky.y),
                ),
                false => (0.0, 0.0),
            };
            let gain = kernel_gain::<A, FILTERED>(w[k], s, ax, ay);
            let (sin, cos) = sincos_turns::<A>(A::mul_add(du, fu[k], dv * fv[k]));
            re[k] = A::mul_add(gain, cos, re[k]);
            im[k] = A::mul_add(gain, sin, im[k]);
        }
    }
    Lanes { re, im }
}

/// [`sum_tangent_lanes`] in the 2D case (`PLANAR`, unfiltered) for a batch whose impulses
/// share the frequency `f` (`shared`): `sum gain e^(2 pi i f.(q - x))` is
/// `e^(2 pi i f.q) sum gain_0 phasor`, with `gain_0` the gain of a unit weight (the weight is
/// in the phasor). One sine and cosine a point instead of one an impulse.
#[inline(always)]
fn sum_shared_frequency_lanes<A: Arithmetic>(
    batch: BatchView<'_>,
    shared: SharedFrequency<'_>,
    q: Vec3,
) -> Lanes {
    let Lanes { mut re, mut im } = Lanes::ZERO;
    let n = batch.len() / LANES;
    let (xs, ys) = (runs(batch.x(), n), runs(batch.y(), n));
    let (pr, pi) = (runs(shared.re, n), runs(shared.im, n));
    for run in 0..n {
        let (x, y, pr, pi) = (&xs[run], &ys[run], &pr[run], &pi[run]);
        for k in 0..LANES {
            let (dx, dy) = (q.x - x[k], q.y - y[k]);
            let gain = kernel_gain::<A, false>(1.0, A::mul_add(dx, dx, dy * dy), 0.0, 0.0);
            re[k] = A::mul_add(gain, pr[k], re[k]);
            im[k] = A::mul_add(gain, pi[k], im[k]);
        }
    }
    Lanes { re, im }
}

/// The totals of [`sum_shared_frequency_lanes`] turned by the shared harmonic `e^(2 pi i f.q)`.
#[inline(always)]
fn turn_by_shared_frequency<A: Arithmetic>(
    (re, im): (f32, f32),
    shared: SharedFrequency<'_>,
    q: Vec3,
) -> (f32, f32) {
    let (sin, cos) = sincos_turns::<A>(A::mul_add(q.x, shared.fu, q.y * shared.fv));
    (cos * re - sin * im, A::mul_add(sin, re, cos * im))
}

/// As [`sum_tangent_lanes`] for world-space frequencies `f`, projected on the plane of unit
/// normal `n` and scaled by `scale`: `phase = scale (d.f - (d.n)(f.n))`. Solid noise passes
/// `n = 0` (no projection). `ISOTROPIC` rescales each projected frequency to its magnitude
/// ([`crate::spectrum::isotropic_rescale`]); `FILTERED` reads `axes` in world components, in the tangent
/// plane, scaled like the phase.
#[inline(always)]
fn sum_world_lanes<A: Arithmetic, const ISOTROPIC: bool, const FILTERED: bool>(
    batch: BatchView<'_>,
    q: Vec3,
    n: Vec3,
    scale: f32,
    axes: FilterAxes,
) -> Lanes {
    let Lanes { mut re, mut im } = Lanes::ZERO;
    let count = batch.len() / LANES;
    let (xs, ys, zs) = (
        runs(batch.x(), count),
        runs(batch.y(), count),
        runs(batch.z(), count),
    );
    let (ws, fxs, fys, fzs) = (
        runs(batch.weight(), count),
        runs(batch.fu(), count),
        runs(batch.fv(), count),
        runs(batch.fw(), count),
    );
    let (kx, ky) = (axes.kx, axes.ky);
    let dot = |x: f32, y: f32, z: f32, v: Vec3| A::mul_add(x, v.x, A::mul_add(y, v.y, z * v.z));
    for run in 0..count {
        let (x, y, z, w) = (&xs[run], &ys[run], &zs[run], &ws[run]);
        let (fx, fy, fz) = (&fxs[run], &fys[run], &fzs[run]);
        for k in 0..LANES {
            let (dx, dy, dz) = (q.x - x[k], q.y - y[k], q.z - z[k]);
            let s = A::mul_add(dx, dx, A::mul_add(dy, dy, dz * dz));
            let dn = dot(dx, dy, dz, n);
            let f_n = dot(fx[k], fy[k], fz[k], n);
            let phase = A::mul_add(-dn, f_n, dot(dx, dy, dz, Vec3::new(fx[k], fy[k], fz[k])));
            let rescale = match ISOTROPIC {
                true => isotropic_rescale(fx[k], fy[k], fz[k], f_n, n),
                false => 1.0,
            };
            let (ax, ay) = match FILTERED {
                true => (
                    dot(fx[k], fy[k], fz[k], kx) * rescale,
                    dot(fx[k], fy[k], fz[k], ky) * rescale,
                ),
                false => (0.0, 0.0),
            };
            let gain = kernel_gain::<A, FILTERED>(w[k], s, ax, ay);
            let (sin, cos) = sincos_turns::<A>(phase * rescale * scale);
            re[k] = A::mul_add(gain, cos, re[k]);
            im[k] = A::mul_add(gain, sin, im[k]);
        }
    }
    Lanes { re, im }
}

/// The x86-64 builds of the sums: the same code, compiled for each wider
/// [`Simd`] level, one module per level, with the lanes added up by vector instructions.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::Lanes;
    use std::arch::x86_64::*;

    /// [`Lanes::total`] in AVX: the same pairwise order, one vector add a step (LLVM turns
    /// the portable form into a chain of scalar extractions here, as long as the loop).
    #[inline]
    #[target_feature(enable = "avx")]
    pub(super) fn total(lanes: Lanes) -> (f32, f32) {
        let sum = |v: &[f32; 16]| {
            let [lo, hi] = v.as_chunks::<8>().0 else {
                unreachable!("16 lanes are two halves")
            };
            // SAFETY: each load reads 8 f32 of an array of 8.
            let (lo, hi) = unsafe { (_mm256_loadu_ps(lo.as_ptr()), _mm256_loadu_ps(hi.as_ptr())) };
            let eight = _mm256_add_ps(lo, hi);
            let four = _mm_add_ps(
                _mm256_castps256_ps128(eight),
                _mm256_extractf128_ps::<1>(eight),
            );
            let two = _mm_add_ps(four, _mm_movehl_ps(four, four));
            _mm_cvtss_f32(_mm_add_ss(two, _mm_movehdup_ps(two)))
        };
        (sum(&lanes.re), sum(&lanes.im))
    }

    macro_rules! level {
        ($name:ident, $features:literal) => {
            pub mod $name {
                use super::super::*;
                use super::total;

                #[target_feature(enable = $features)]
                pub fn tangent<const PLANAR: bool, const FILTERED: bool>(
                    batch: BatchView<'_>,
                    q: Vec3,
                    t: Vec3,
                    b: Vec3,
                    axes: FilterAxes,
                ) -> (f32, f32) {
                    total(sum_tangent_lanes::<Fma, PLANAR, FILTERED>(
                        batch, q, t, b, axes,
                    ))
                }

                #[target_feature(enable = $features)]
                pub fn shared(
                    batch: BatchView<'_>,
                    shared: SharedFrequency<'_>,
                    q: Vec3,
                ) -> (f32, f32) {
                    let lanes = sum_shared_frequency_lanes::<Fma>(batch, shared, q);
                    turn_by_shared_frequency::<Fma>(total(lanes), shared, q)
                }

                #[target_feature(enable = $features)]
                pub fn world<const ISOTROPIC: bool, const FILTERED: bool>(
                    batch: BatchView<'_>,
                    q: Vec3,
                    n: Vec3,
                    scale: f32,
                    axes: FilterAxes,
                ) -> (f32, f32) {
                    total(sum_world_lanes::<Fma, ISOTROPIC, FILTERED>(
                        batch, q, n, scale, axes,
                    ))
                }
            }
        };
    }

    level!(avx512, "avx512f,avx2,fma");
    level!(avx2, "avx2,fma");
}

/// [`sum_tangent_lanes`], built for the CPU's [`Simd`] level (checked at run time).
fn sum_tangent_dispatch<const PLANAR: bool, const FILTERED: bool>(
    batch: BatchView<'_>,
    q: Vec3,
    t: Vec3,
    b: Vec3,
    axes: FilterAxes,
) -> (f32, f32) {
    match simd() {
        // SAFETY: the CPU supports the build's features (`simd` checked them).
        #[cfg(target_arch = "x86_64")]
        Simd::Avx512 => unsafe { x86::avx512::tangent::<PLANAR, FILTERED>(batch, q, t, b, axes) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Simd::Avx2 => unsafe { x86::avx2::tangent::<PLANAR, FILTERED>(batch, q, t, b, axes) },
        _ => sum_tangent_lanes::<Portable, PLANAR, FILTERED>(batch, q, t, b, axes).total(),
    }
}

/// [`sum_world_lanes`], built for the CPU's [`Simd`] level (checked at run time).
fn sum_world_dispatch<const ISOTROPIC: bool, const FILTERED: bool>(
    batch: BatchView<'_>,
    q: Vec3,
    n: Vec3,
    scale: f32,
    axes: FilterAxes,
) -> (f32, f32) {
    match simd() {
        // SAFETY: the CPU supports the build's features (`simd` checked them).
        #[cfg(target_arch = "x86_64")]
        Simd::Avx512 => unsafe {
            x86::avx512::world::<ISOTROPIC, FILTERED>(batch, q, n, scale, axes)
        },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Simd::Avx2 => unsafe { x86::avx2::world::<ISOTROPIC, FILTERED>(batch, q, n, scale, axes) },
        _ => sum_world_lanes::<Portable, ISOTROPIC, FILTERED>(batch, q, n, scale, axes).total(),
    }
}

/// Kernel sum for tangent-frame frequencies (see `sum_tangent_lanes`).
pub fn sum_tangent(batch: BatchView<'_>, q: Vec3, t: Vec3, b: Vec3) -> (f32, f32) {
    sum_tangent_dispatch::<false, false>(batch, q, t, b, FilterAxes::NONE)
}

/// Kernel sum of 2D noise (a batch in `z = 0`, frequencies `(fu, fv)` along `x` and `y`):
/// equal, term for term, to `sum_tangent(batch, q, X, Y)` and to `sum_world::<false>(batch,
/// q, Z, 1)`; up to rounding where the batch shares one frequency
/// ([`ImpulseBatch::share_frequency`]: the harmonic factored out of the sum).
#[inline]
pub fn sum_plane(batch: BatchView<'_>, q: Vec3) -> (f32, f32) {
    let Some(shared) = batch.shared() else {
        return sum_tangent_dispatch::<true, false>(batch, q, Vec3::X, Vec3::Y, FilterAxes::NONE);
    };
    match simd() {
        // SAFETY: the CPU supports the build's features (`simd` checked them).
        #[cfg(target_arch = "x86_64")]
        Simd::Avx512 => unsafe { x86::avx512::shared(batch, shared, q) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Simd::Avx2 => unsafe { x86::avx2::shared(batch, shared, q) },
        _ => {
            let lanes = sum_shared_frequency_lanes::<Portable>(batch, shared, q);
            turn_by_shared_frequency::<Portable>(lanes.total(), shared, q)
        }
    }
}

/// Kernel sum for world-space frequencies (see `sum_world_lanes`); `ISOTROPIC`: an
/// isotropic table's lifted frequencies, each rescaled to its magnitude on the plane.
pub fn sum_world<const ISOTROPIC: bool>(
    batch: BatchView<'_>,
    q: Vec3,
    n: Vec3,
    scale: f32,
) -> (f32, f32) {
    sum_world_dispatch::<ISOTROPIC, false>(batch, q, n, scale, FilterAxes::NONE)
}

/// Filtered kernel sum for tangent-frame frequencies (see `sum_tangent_lanes`).
pub fn sum_tangent_filtered(
    batch: BatchView<'_>,
    q: Vec3,
    t: Vec3,
    b: Vec3,
    axes: FilterAxes,
) -> (f32, f32) {
    sum_tangent_dispatch::<false, true>(batch, q, t, b, axes)
}

/// Filtered kernel sum for world-space frequencies (see `sum_world_lanes`); `ISOTROPIC` as
/// in [`sum_world`].
pub fn sum_world_filtered<const ISOTROPIC: bool>(
    batch: BatchView<'_>,
    q: Vec3,
    n: Vec3,
    scale: f32,
    axes: FilterAxes,
) -> (f32, f32) {
    sum_world_dispatch::<ISOTROPIC, true>(batch, q, n, scale, axes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise::kernel::ImpulseBatch;

    #[test]
    fn simd_and_portable_sums_agree() {
        let mut batch = ImpulseBatch::default();
        for i in 0..37 {
            let f = i as f32;
            batch.push(
                Vec3::new(
                    (f * 0.37).fract() * 3.0 - 1.0,
                    (f * 0.61).fract() * 3.0 - 1.0,
                    0.0,
                ),
                (f * 0.13).fract() * 2.0 - 1.0,
                Vec3::new(2.0 + f * 0.1, -1.0, 0.0),
            );
        }
        batch.pad();
        let view = batch.view(0..batch.len());
        let q = Vec3::new(0.3, 0.7, 0.0);
        let (x, y, none) = (Vec3::X, Vec3::Y, FilterAxes::NONE);
        // The dispatched sum (fused on AVX2) against the portable one: rounding apart.
        let (a, b) = sum_tangent(view, q, x, y);
        let (c, d) = sum_tangent_lanes::<Portable, false, false>(view, q, x, y, none).total();
        assert!((a - c).abs() < 1e-5 && (b - d).abs() < 1e-5);
        // The 2D specialisation drops only zero terms: equal to the last bit, in either
        // arithmetic.
        assert_eq!(
            sum_tangent_lanes::<Portable, true, false>(view, q, x, y, none).total(),
            sum_tangent_lanes::<Portable, false, false>(view, q, x, y, none).total()
        );
        assert_eq!(
            sum_tangent_lanes::<Fma, true, false>(view, q, x, y, none).total(),
            sum_tangent_lanes::<Fma, false, false>(view, q, x, y, none).total()
        );
        let (e, f) = sum_plane(view, q);
        assert!((a - e).abs() < 1e-5 && (b - f).abs() < 1e-5);
    }

    #[test]
    fn every_level_adds_the_lanes_in_the_same_order() {
        // Lanes of mixed signs and magnitudes, where another order rounds differently.
        let mut lanes = Lanes::ZERO;
        for k in 0..LANES {
            lanes.re[k] = (k as f32 * 0.77).sin() * 10f32.powi(k as i32 % 5 - 2);
            lanes.im[k] = (k as f32 * 1.3).cos() * 10f32.powi(2 - k as i32 % 5);
        }
        let portable = lanes.total();
        let sequential: (f32, f32) = (lanes.re.iter().sum(), lanes.im.iter().sum());
        assert!((portable.0 - sequential.0).abs() < 1e-4 * sequential.0.abs().max(1.0));
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU has AVX.
            let vector = unsafe { x86::total(lanes) };
            assert_eq!(vector.0.to_bits(), portable.0.to_bits());
            assert_eq!(vector.1.to_bits(), portable.1.to_bits());
        }
    }

    #[test]
    fn one_shared_frequency_factors_out_of_the_plane_sum() {
        // A 2D neighbourhood of one frequency: the factored sum against the direct one, at
        // points all over the centre cell; a second frequency anywhere turns it off.
        let mut batch = ImpulseBatch::default();
        let (fu, fv) = (0.85, -0.9);
        let mut rng = 0x2009u32;
        let mut next = || {
            rng = rng.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
            (rng >> 8) as f32 / (1u32 << 24) as f32
        };
        for _ in 0..180 {
            let position = Vec3::new(3.0 * next() - 1.0, 3.0 * next() - 1.0, 0.0);
            batch.push(position, 2.0 * next() - 1.0, Vec3::new(fu, fv, 0.0));
        }
        batch.share_frequency();
        assert_eq!(batch.shared_frequency, Some((fu, fv)));
        batch.pad();
        let view = batch.view(0..batch.len());
        let mut worst = 0.0f32;
        for i in 0..400 {
            let q = Vec3::new((i % 20) as f32 / 19.0, (i / 20) as f32 / 19.0, 0.0);
            let direct = sum_tangent_lanes::<Portable, true, false>(
                view,
                q,
                Vec3::X,
                Vec3::Y,
                FilterAxes::NONE,
            )
            .total();
            let shared = view.shared().unwrap();
            let lanes = sum_shared_frequency_lanes::<Portable>(view, shared, q);
            for factored in [
                sum_plane(view, q),
                turn_by_shared_frequency::<Portable>(lanes.total(), shared, q),
            ] {
                worst = worst
                    .max((factored.0 - direct.0).abs())
                    .max((factored.1 - direct.1).abs());
            }
        }
        // The sums are O(1) to O(10); the polynomials are good to 2e-6 a term.
        assert!(worst < 2e-5, "largest difference {worst}");
        let mut mixed = batch.clone();
        mixed.fu[7] = 0.5;
        mixed.share_frequency();
        assert_eq!(mixed.shared_frequency, None);
        assert!(mixed.phasor_re.is_empty());
    }
}
