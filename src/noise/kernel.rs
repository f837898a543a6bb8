//! The Gabor kernel and its summation over a batch of impulses, written for SIMD.
//!
//! Impulses are kept in structure-of-arrays form, padded to a multiple of [`LANES`] with
//! zero-weight impulses, and summed with one accumulator per lane so that LLVM vectorizes the
//! loop. Coordinates are in *cell units* (the cell size is the kernel radius `r`), where the
//! Gaussian `exp(-pi a^2 |x|^2)` becomes `20^-|d|^2` and the 5 % truncation becomes
//! `|d|^2 < 1`. The transcendental functions are branch-free polynomials (accurate to about
//! 2e-6 absolute), far inside the tolerance the GPU comparison needs.

use std::ops::Range;

use glam::Vec3;

use crate::spectrum::isotropic_rescale;

/// Width of the SIMD batches (AVX2: 8 f32 lanes).
pub const LANES: usize = 8;

/// `-ln(0.05)`: in cell units the kernel envelope is `exp(-LN_20 |d|^2)`.
pub const LN_20: f32 = 2.995_732_3;

/// Impulses of a neighbourhood of cells, relative to the origin of its centre cell.
#[derive(Clone, Debug, Default)]
pub struct ImpulseBatch {
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    pub z: Vec<f32>,
    pub weight: Vec<f32>,
    /// Frequency in cycles per cell: tangent-frame `(u, v)` or world `(x, y, z)`.
    pub fu: Vec<f32>,
    pub fv: Vec<f32>,
    pub fw: Vec<f32>,
}

impl ImpulseBatch {
    /// Empties the batch, keeping its allocations.
    pub fn clear(&mut self) {
        for v in [
            &mut self.x,
            &mut self.y,
            &mut self.z,
            &mut self.weight,
            &mut self.fu,
            &mut self.fv,
            &mut self.fw,
        ] {
            v.clear();
        }
    }

    /// Number of impulses (padding included once [`ImpulseBatch::pad`] ran).
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Appends one impulse.
    #[inline(always)]
    pub fn push(&mut self, position: Vec3, weight: f32, frequency: Vec3) {
        self.x.push(position.x);
        self.y.push(position.y);
        self.z.push(position.z);
        self.weight.push(weight);
        self.fu.push(frequency.x);
        self.fv.push(frequency.y);
        self.fw.push(frequency.z);
    }

    /// Appends to `out` (whose length is a multiple of [`LANES`]) the impulses whose squared
    /// distance to the box `[lo, hi]` is below `reach2`, in order, padded, and returns their
    /// range. `kept` is scratch. A mask pass that vectorizes, then a branch-free compaction
    /// of the indices (each is written, the end advances over kept ones only) and one gather
    /// per field, so that culling costs little next to the kernel sums it saves.
    pub fn cull_append(
        &self,
        lo: Vec3,
        hi: Vec3,
        reach2: f32,
        kept: &mut Vec<u32>,
        out: &mut ImpulseBatch,
    ) -> Range<usize> {
        // max without NaN handling (positions are finite): one instruction per lane.
        #[inline(always)]
        fn gap(lo: f32, hi: f32, x: f32) -> f32 {
            let below = lo - x;
            let above = x - hi;
            let outside = if below > above { below } else { above };
            if outside > 0.0 { outside } else { 0.0 }
        }
        let n = self.len();
        // The mask pass, over whole arrays so that it vectorizes; its flags live in `kept`'s
        // tail so that one scratch serves both passes.
        kept.clear();
        kept.resize(2 * n + 1, 0);
        let (indices, inside) = kept.split_at_mut(n + 1);
        for (((flag, &x), &y), &z) in inside.iter_mut().zip(&self.x).zip(&self.y).zip(&self.z) {
            let (gx, gy, gz) = (gap(lo.x, hi.x, x), gap(lo.y, hi.y, y), gap(lo.z, hi.z, z));
            *flag = u32::from(gx * gx + gy * gy + gz * gz < reach2);
        }
        let mut end = 0;
        for (i, &flag) in inside.iter().enumerate() {
            indices[end] = i as u32;
            end += flag as usize;
        }
        let kept = &indices[..end];
        let start = out.len();
        let fields = [
            (&self.x, &mut out.x),
            (&self.y, &mut out.y),
            (&self.z, &mut out.z),
            (&self.weight, &mut out.weight),
            (&self.fu, &mut out.fu),
            (&self.fv, &mut out.fv),
            (&self.fw, &mut out.fw),
        ];
        for (src, dst) in fields {
            dst.extend(kept.iter().map(|&i| src[i as usize]));
        }
        out.pad();
        start..out.len()
    }

    /// The impulses in `range` (which starts and ends on a multiple of [`LANES`]), as the sums
    /// read them.
    pub fn view(&self, range: Range<usize>) -> BatchView<'_> {
        BatchView {
            x: &self.x[range.clone()],
            y: &self.y[range.clone()],
            z: &self.z[range.clone()],
            weight: &self.weight[range.clone()],
            fu: &self.fu[range.clone()],
            fv: &self.fv[range.clone()],
            fw: &self.fw[range],
        }
    }

    /// Appends impulses from `(position, weight, frequency)` triples, each moved by `shift`
    /// (one reserve per field rather than a capacity check per impulse and field).
    pub fn extend_shifted<'a>(
        &mut self,
        impulses: impl ExactSizeIterator<Item = (&'a Vec3, &'a f32, &'a Vec3)> + Clone,
        shift: Vec3,
    ) {
        self.x
            .extend(impulses.clone().map(|(p, _, _)| shift.x + p.x));
        self.y
            .extend(impulses.clone().map(|(p, _, _)| shift.y + p.y));
        self.z
            .extend(impulses.clone().map(|(p, _, _)| shift.z + p.z));
        self.weight.extend(impulses.clone().map(|(_, w, _)| *w));
        self.fu.extend(impulses.clone().map(|(_, _, f)| f.x));
        self.fv.extend(impulses.clone().map(|(_, _, f)| f.y));
        self.fw.extend(impulses.map(|(_, _, f)| f.z));
    }

    /// Pads to a multiple of [`LANES`] with zero-weight impulses far outside any kernel.
    pub fn pad(&mut self) {
        while !self.len().is_multiple_of(LANES) {
            self.push(Vec3::splat(1.0e4), 0.0, Vec3::ZERO);
        }
    }
}

/// A run of a padded [`ImpulseBatch`]: what the kernel sums read.
#[derive(Clone, Copy, Debug)]
pub struct BatchView<'a> {
    x: &'a [f32],
    y: &'a [f32],
    z: &'a [f32],
    weight: &'a [f32],
    fu: &'a [f32],
    fv: &'a [f32],
    fw: &'a [f32],
}

impl BatchView<'_> {
    fn len(&self) -> usize {
        self.x.len()
    }
}

/// `20^-s` for `s` in `[0, 1]` (the truncated kernel's envelope), degree-7 polynomial,
/// max error 1.7e-6.
#[inline(always)]
pub fn envelope(s: f32) -> f32 {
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
    let mut acc = C[7];
    for &c in C[..7].iter().rev() {
        acc = acc * s + c;
    }
    acc
}

/// `(sin 2 pi t, cos 2 pi t)` for any `|t| < 2^22` turns: reduction to `[-1/2, 1/2]` by
/// round-to-nearest (a magic-number add, which vectorizes without SSE4.1) and two
/// polynomials in `t^2`, max error 1.2e-6.
#[inline(always)]
pub fn sincos_turns(t: f32) -> (f32, f32) {
    const ROUND: f32 = 12_582_912.0; // 1.5 * 2^23
    let r = t - ((t + ROUND) - ROUND);
    let r2 = r * r;
    const C: [f32; 7] = [
        0.999_999_99,
        -19.739_204,
        64.939_12,
        -85.450_14,
        60.167_62,
        -25.967_57,
        6.528_613_4,
    ];
    const S: [f32; 7] = [
        std::f32::consts::TAU, // the fitted leading coefficient is 2 pi to f32 precision
        -41.341_7,
        81.605_13,
        -76.703_02,
        42.025_924,
        -14.899_834,
        3.238_118_4,
    ];
    let mut c = C[6];
    let mut s = S[6];
    for k in (0..6).rev() {
        c = c * r2 + C[k];
        s = s * r2 + S[k];
    }
    (s * r, c)
}

/// `exp(-x)` for `x >= 0` (larger arguments than the envelope's: the footprint filter's
/// attenuation), by `2^-y = 2^-i e^(-f ln 2)` with `i` the nearest integer to `y = x log2 e`
/// and a degree-5 Taylor polynomial for `|f ln 2| <= 0.35`; relative error below
/// `4e-6 + 7e-8 x` (the polynomial, then the rounding of `x log2 e`), and `2^-126` (not 0)
/// from `x = 87.3` on. `i` is read from the bits of the rounding sum itself (no float-to-int
/// conversion, which is slow in SIMD).
#[inline(always)]
pub fn exp_neg(x: f32) -> f32 {
    const ROUND: f32 = 12_582_912.0; // 1.5 * 2^23: i sits in the low mantissa bits
    let y = (x * std::f32::consts::LOG2_E).clamp(0.0, 126.0);
    let rounded = y + ROUND;
    let i = rounded.to_bits().wrapping_sub(ROUND.to_bits());
    let f = (y - (rounded - ROUND)) * std::f32::consts::LN_2;
    const C: [f32; 6] = [1.0, -1.0, 0.5, -1.0 / 6.0, 1.0 / 24.0, -1.0 / 120.0];
    let mut p = C[5];
    for &c in C[..5].iter().rev() {
        p = p * f + c;
    }
    p * f32::from_bits((127 - i) << 23)
}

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

/// `LANES` consecutive entries of a padded field of the batch.
#[inline(always)]
fn lanes(field: &[f32], base: usize) -> &[f32; LANES] {
    field[base..base + LANES].try_into().unwrap()
}

/// A kernel's gain at squared distance `s` (cell units): its weight `w` times the envelope
/// `exp(-LN_20 s)`, cut at `s < 1`. `FILTERED` convolves the kernel with the pixel footprint
/// (Lagae and Drettakis 2011, for an envelope wide against the footprint): its harmonic is
/// attenuated by the footprint's Fourier transform at its frequency, `exp(-(ax^2 + ay^2))`
/// with `(ax, ay)` the frequency's dot products with the [`FilterAxes`], folded into the
/// envelope's exponent (one `exp_neg` in place of the envelope's polynomial).
#[inline(always)]
fn kernel_gain<const FILTERED: bool>(w: f32, s: f32, ax: f32, ay: f32) -> f32 {
    let weight = if s < 1.0 { w } else { 0.0 };
    match FILTERED {
        false => weight * envelope(s.min(1.0)),
        true => weight * exp_neg(LN_20 * s.min(1.0) + ax * ax + ay * ay),
    }
}

/// The sum over `batch` of `gain (cos, sin)(2 pi phase)` at `q` ([`kernel_gain`]), with
/// `d = q - x_i` and `phase = (d.t) fu + (d.b) fv`: tangent-frame frequencies (surface noise
/// uses the shading point's tangent frame). `PLANAR` is the 2D case (`z = 0`, `t = x`,
/// `b = y`, or world frequencies seen from `+z`), where the same sum drops its zero terms;
/// `FILTERED` reads `axes` in `(u, v)` components. Returns `(real, quadrature)`.
#[inline(always)]
fn sum_tangent_lanes<const PLANAR: bool, const FILTERED: bool>(
    batch: BatchView<'_>,
    q: Vec3,
    t: Vec3,
    b: Vec3,
    axes: FilterAxes,
) -> (f32, f32) {
    let mut re = [0.0f32; LANES];
    let mut im = [0.0f32; LANES];
    let n = batch.len() / LANES * LANES;
    let (kx, ky) = (axes.kx, axes.ky);
    for base in (0..n).step_by(LANES) {
        let (x, y, z) = (
            lanes(batch.x, base),
            lanes(batch.y, base),
            lanes(batch.z, base),
        );
        let (w, fu, fv) = (
            lanes(batch.weight, base),
            lanes(batch.fu, base),
            lanes(batch.fv, base),
        );
        for k in 0..LANES {
            let (dx, dy) = (q.x - x[k], q.y - y[k]);
            let (s, du, dv) = if PLANAR {
                (dx * dx + dy * dy, dx, dy)
            } else {
                let dz = q.z - z[k];
                (
                    dx * dx + dy * dy + dz * dz,
                    dx * t.x + dy * t.y + dz * t.z,
                    dx * b.x + dy * b.y + dz * b.z,
                )
            };
            let (ax, ay) = match FILTERED {
                true => (fu[k] * kx.x + fv[k] * kx.y, fu[k] * ky.x + fv[k] * ky.y),
                false => (0.0, 0.0),
            };
            let gain = kernel_gain::<FILTERED>(w[k], s, ax, ay);
            let (sin, cos) = sincos_turns(du * fu[k] + dv * fv[k]);
            re[k] += gain * cos;
            im[k] += gain * sin;
        }
    }
    (re.iter().sum(), im.iter().sum())
}

/// As [`sum_tangent_lanes`] for world-space frequencies `f`, projected on the plane of unit
/// normal `n` and scaled by `scale`: `phase = scale (d.f - (d.n)(f.n))`. Solid noise passes
/// `n = 0` (no projection). `ISOTROPIC` rescales each projected frequency to its magnitude
/// ([`crate::spectrum::isotropic_rescale`]); `FILTERED` reads `axes` in world components, in the tangent
/// plane, scaled like the phase.
#[inline(always)]
fn sum_world_lanes<const ISOTROPIC: bool, const FILTERED: bool>(
    batch: BatchView<'_>,
    q: Vec3,
    n: Vec3,
    scale: f32,
    axes: FilterAxes,
) -> (f32, f32) {
    let mut re = [0.0f32; LANES];
    let mut im = [0.0f32; LANES];
    let len = batch.len() / LANES * LANES;
    let (kx, ky) = (axes.kx, axes.ky);
    for base in (0..len).step_by(LANES) {
        let (x, y, z) = (
            lanes(batch.x, base),
            lanes(batch.y, base),
            lanes(batch.z, base),
        );
        let w = lanes(batch.weight, base);
        let (fx, fy, fz) = (
            lanes(batch.fu, base),
            lanes(batch.fv, base),
            lanes(batch.fw, base),
        );
        for k in 0..LANES {
            let (dx, dy, dz) = (q.x - x[k], q.y - y[k], q.z - z[k]);
            let s = dx * dx + dy * dy + dz * dz;
            let dn = dx * n.x + dy * n.y + dz * n.z;
            let f_n = fx[k] * n.x + fy[k] * n.y + fz[k] * n.z;
            let phase = dx * fx[k] + dy * fy[k] + dz * fz[k] - dn * f_n;
            let rescale = match ISOTROPIC {
                true => isotropic_rescale(fx[k], fy[k], fz[k], f_n, n),
                false => 1.0,
            };
            let (ax, ay) = match FILTERED {
                true => (
                    (fx[k] * kx.x + fy[k] * kx.y + fz[k] * kx.z) * rescale,
                    (fx[k] * ky.x + fy[k] * ky.y + fz[k] * ky.z) * rescale,
                ),
                false => (0.0, 0.0),
            };
            let gain = kernel_gain::<FILTERED>(w[k], s, ax, ay);
            let (sin, cos) = sincos_turns(phase * rescale * scale);
            re[k] += gain * cos;
            im[k] += gain * sin;
        }
    }
    (re.iter().sum(), im.iter().sum())
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn sum_tangent_avx2<const PLANAR: bool, const FILTERED: bool>(
    batch: BatchView<'_>,
    q: Vec3,
    t: Vec3,
    b: Vec3,
    axes: FilterAxes,
) -> (f32, f32) {
    sum_tangent_lanes::<PLANAR, FILTERED>(batch, q, t, b, axes)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn sum_world_avx2<const ISOTROPIC: bool, const FILTERED: bool>(
    batch: BatchView<'_>,
    q: Vec3,
    n: Vec3,
    scale: f32,
    axes: FilterAxes,
) -> (f32, f32) {
    sum_world_lanes::<ISOTROPIC, FILTERED>(batch, q, n, scale, axes)
}

fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`sum_tangent_lanes`], the AVX2 build where the CPU has it (checked at run time).
fn sum_tangent_dispatch<const PLANAR: bool, const FILTERED: bool>(
    batch: BatchView<'_>,
    q: Vec3,
    t: Vec3,
    b: Vec3,
    axes: FilterAxes,
) -> (f32, f32) {
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: the CPU supports avx2 and fma (checked above).
        return unsafe { sum_tangent_avx2::<PLANAR, FILTERED>(batch, q, t, b, axes) };
    }
    sum_tangent_lanes::<PLANAR, FILTERED>(batch, q, t, b, axes)
}

/// [`sum_world_lanes`], the AVX2 build where the CPU has it (checked at run time).
fn sum_world_dispatch<const ISOTROPIC: bool, const FILTERED: bool>(
    batch: BatchView<'_>,
    q: Vec3,
    n: Vec3,
    scale: f32,
    axes: FilterAxes,
) -> (f32, f32) {
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: the CPU supports avx2 and fma (checked above).
        return unsafe { sum_world_avx2::<ISOTROPIC, FILTERED>(batch, q, n, scale, axes) };
    }
    sum_world_lanes::<ISOTROPIC, FILTERED>(batch, q, n, scale, axes)
}

/// Kernel sum for tangent-frame frequencies (see `sum_tangent_lanes`).
pub fn sum_tangent(batch: BatchView<'_>, q: Vec3, t: Vec3, b: Vec3) -> (f32, f32) {
    sum_tangent_dispatch::<false, false>(batch, q, t, b, FilterAxes::NONE)
}

/// Kernel sum of 2D noise (a batch in `z = 0`, frequencies `(fu, fv)` along `x` and `y`):
/// equal, term for term, to `sum_tangent(batch, q, X, Y)` and to `sum_world::<false>(batch,
/// q, Z, 1)`.
pub fn sum_plane(batch: BatchView<'_>, q: Vec3) -> (f32, f32) {
    sum_tangent_dispatch::<true, false>(batch, q, Vec3::X, Vec3::Y, FilterAxes::NONE)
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

    #[test]
    fn envelope_matches_exp() {
        for i in 0..=1000 {
            let s = i as f32 / 1000.0;
            let exact = (-LN_20 as f64 * s as f64).exp();
            assert!((envelope(s) as f64 - exact).abs() < 2e-6, "s = {s}");
        }
    }

    #[test]
    fn exp_neg_matches_exp() {
        for i in 0..=20_000 {
            let x = i as f32 * 0.004_37;
            let exact = (-(x as f64)).exp();
            let relative = (exp_neg(x) as f64 - exact).abs() / exact;
            assert!(
                relative < 4e-6 + 7e-8 * x as f64 || x > 87.0,
                "x = {x}: {relative}"
            );
        }
        assert!(exp_neg(1e9) > 0.0 && exp_neg(1e9) < 1e-37);
        assert_eq!(exp_neg(0.0), 1.0);
    }

    #[test]
    fn sincos_matches_libm_over_many_turns() {
        for i in -20_000..=20_000 {
            let t = i as f32 * 0.001_37;
            let (s, c) = sincos_turns(t);
            let angle = std::f64::consts::TAU * t as f64;
            assert!((s as f64 - angle.sin()).abs() < 3e-6, "sin at {t}");
            assert!((c as f64 - angle.cos()).abs() < 3e-6, "cos at {t}");
        }
    }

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
        let (a, b) = sum_tangent(view, q, Vec3::X, Vec3::Y);
        let (c, d) = sum_tangent_lanes::<false, false>(view, q, Vec3::X, Vec3::Y, FilterAxes::NONE);
        assert!((a - c).abs() < 1e-5 && (b - d).abs() < 1e-5);
        // The 2D specialisation drops only zero terms: equal to the last bit.
        assert_eq!(
            sum_plane(view, q),
            sum_tangent_lanes::<true, false>(view, q, Vec3::X, Vec3::Y, FilterAxes::NONE)
        );
        let (e, f) = sum_plane(view, q);
        assert!((a - e).abs() < 1e-5 && (b - f).abs() < 1e-5);
    }
}
