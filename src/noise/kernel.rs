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

/// Width of the SIMD batches: two AVX2 registers of 8 f32 lanes, one AVX-512 register. Two
/// registers a run give the out-of-order core two independent dependency chains to overlap.
pub const LANES: usize = 16;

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
    /// The planar frequency `(fu, fv)` every impulse has, where [`ImpulseBatch::share_frequency`]
    /// found one (a 2D batch of a one-frequency table, the 2009 reference's setting).
    pub shared_frequency: Option<(f32, f32)>,
    /// With `shared_frequency` `f`, each impulse's phasor `w e^(-2 pi i f.x)` (real and
    /// imaginary parts): the harmonic of the 2D sum then factors out of it.
    pub phasor_re: Vec<f32>,
    pub phasor_im: Vec<f32>,
}

impl ImpulseBatch {
    /// Every field, the phasors last.
    fn fields_mut(&mut self) -> [&mut Vec<f32>; 9] {
        [
            &mut self.x,
            &mut self.y,
            &mut self.z,
            &mut self.weight,
            &mut self.fu,
            &mut self.fv,
            &mut self.fw,
            &mut self.phasor_re,
            &mut self.phasor_im,
        ]
    }

    /// Each field beside the same field of `out`, the phasors last; the first
    /// [`ImpulseBatch::used_fields`] are those that hold data.
    fn paired_fields<'a>(
        &'a self,
        out: &'a mut ImpulseBatch,
    ) -> [(&'a Vec<f32>, &'a mut Vec<f32>); 9] {
        [
            (&self.x, &mut out.x),
            (&self.y, &mut out.y),
            (&self.z, &mut out.z),
            (&self.weight, &mut out.weight),
            (&self.fu, &mut out.fu),
            (&self.fv, &mut out.fv),
            (&self.fw, &mut out.fw),
            (&self.phasor_re, &mut out.phasor_re),
            (&self.phasor_im, &mut out.phasor_im),
        ]
    }

    /// How many of the fields hold data: all 9 with phasors, 7 without.
    fn used_fields(&self) -> usize {
        if self.shared_frequency.is_some() {
            9
        } else {
            7
        }
    }

    /// Empties the batch, keeping its allocations.
    pub fn clear(&mut self) {
        for v in self.fields_mut() {
            v.clear();
        }
        self.shared_frequency = None;
    }

    /// Finds whether every impulse of this 2D batch (`z = 0`, frequencies `(fu, fv)`) has the
    /// same frequency `f`, and if so fills each impulse's phasor: `sum_plane` then sums
    /// `gain * phasor` and turns the total by `e^(2 pi i f.q)` once, instead of a sine and
    /// cosine per impulse. Call it on the whole, unpadded batch.
    pub fn share_frequency(&mut self) {
        self.phasor_re.clear();
        self.phasor_im.clear();
        self.shared_frequency = None;
        let (Some(&fu), Some(&fv)) = (self.fu.first(), self.fv.first()) else {
            return;
        };
        let same = self
            .fu
            .iter()
            .zip(&self.fv)
            .all(|(&u, &v)| u == fu && v == fv);
        if !same || self.z.iter().any(|&z| z != 0.0) || self.fw.iter().any(|&w| w != 0.0) {
            return;
        }
        self.phasor_re.reserve(self.x.len() + LANES);
        self.phasor_im.reserve(self.x.len() + LANES);
        for ((&x, &y), &w) in self.x.iter().zip(&self.y).zip(&self.weight) {
            let (sin, cos) = sincos_turns::<Portable>(x * fu + y * fv);
            self.phasor_re.push(w * cos);
            self.phasor_im.push(-w * sin);
        }
        self.shared_frequency = Some((fu, fv));
    }

    /// Room for `additional` more impulses in every field, phasors included (an empty field
    /// that must grow is allocated afresh: a reallocation would copy its old capacity).
    pub fn reserve(&mut self, additional: usize) {
        for v in self.fields_mut() {
            if v.is_empty() && v.capacity() < additional {
                *v = Vec::with_capacity(additional);
            } else {
                v.reserve(additional);
            }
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
    /// range; a shared frequency and its phasors are kept with them. `kept` is scratch. A
    /// mask pass that vectorizes, then a branch-free compaction of the indices (each is
    /// written, the end advances over kept ones only) and one gather per field, so that
    /// culling costs little next to the kernel sums it saves; on AVX-512, a compress of each
    /// field 16 impulses at a time.
    pub fn cull_append(
        &self,
        lo: Vec3,
        hi: Vec3,
        reach2: f32,
        kept: &mut Vec<u32>,
        out: &mut ImpulseBatch,
    ) -> Range<usize> {
        match simd() {
            // SAFETY: the CPU supports the build's features (`simd` checked them).
            #[cfg(target_arch = "x86_64")]
            Simd::Avx512 => unsafe { x86::cull_avx512(self, lo, hi, reach2, out) },
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            Simd::Avx2 => unsafe { x86::cull_avx2(self, lo, hi, reach2, kept, out) },
            _ => self.cull_append_lanes(lo, hi, reach2, kept, out),
        }
    }

    /// [`ImpulseBatch::cull_append`] for any target (the mask pass vectorizes as wide as the
    /// caller's build allows).
    #[inline(always)]
    fn cull_append_lanes(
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
        let used = self.used_fields();
        for (src, dst) in self.paired_fields(out).into_iter().take(used) {
            dst.extend(kept.iter().map(|&i| src[i as usize]));
        }
        out.shared_frequency = self.shared_frequency;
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
            fw: &self.fw[range.clone()],
            shared: self.shared_frequency.map(|(fu, fv)| SharedFrequency {
                fu,
                fv,
                re: &self.phasor_re[range.clone()],
                im: &self.phasor_im[range],
            }),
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
            if self.shared_frequency.is_some() {
                self.phasor_re.push(0.0);
                self.phasor_im.push(0.0);
            }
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
    shared: Option<SharedFrequency<'a>>,
}

/// The frequency every impulse of a view has, and their phasors
/// ([`ImpulseBatch::share_frequency`]).
#[derive(Clone, Copy, Debug)]
struct SharedFrequency<'a> {
    fu: f32,
    fv: f32,
    re: &'a [f32],
    im: &'a [f32],
}

impl BatchView<'_> {
    fn len(&self) -> usize {
        self.x.len()
    }
}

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

/// A kernel's gain at squared distance `s` (cell units): its weight `w` times the envelope
/// `exp(-LN_20 s)`, cut at `s < 1`. `FILTERED` convolves the kernel with the pixel footprint
/// (Lagae and Drettakis 2011, for an envelope wide against the footprint): its harmonic is
/// attenuated by the footprint's Fourier transform at its frequency, `exp(-(ax^2 + ay^2))`
/// with `(ax, ay)` the frequency's dot products with the [`FilterAxes`], folded into the
/// envelope's exponent (one `exp_neg` in place of the envelope's polynomial).
#[inline(always)]
fn kernel_gain<A: Arithmetic, const FILTERED: bool>(w: f32, s: f32, ax: f32, ay: f32) -> f32 {
    let weight = if s < 1.0 { w } else { 0.0 };
    match FILTERED {
        false => weight * envelope::<A>(s.min(1.0)),
        true => {
            let exponent = A::mul_add(ay, ay, A::mul_add(ax, ax, LN_20 * s.min(1.0)));
            weight * exp_neg::<A>(exponent)
        }
    }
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
) -> (f32, f32) {
    let mut re = [0.0f32; LANES];
    let mut im = [0.0f32; LANES];
    let n = batch.len() / LANES;
    let (xs, ys, zs) = (runs(batch.x, n), runs(batch.y, n), runs(batch.z, n));
    let (ws, fus, fvs) = (runs(batch.weight, n), runs(batch.fu, n), runs(batch.fv, n));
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
    (re.iter().sum(), im.iter().sum())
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
) -> (f32, f32) {
    let mut re = [0.0f32; LANES];
    let mut im = [0.0f32; LANES];
    let n = batch.len() / LANES;
    let (xs, ys) = (runs(batch.x, n), runs(batch.y, n));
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
    let (re, im): (f32, f32) = (re.iter().sum(), im.iter().sum());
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
) -> (f32, f32) {
    let mut re = [0.0f32; LANES];
    let mut im = [0.0f32; LANES];
    let count = batch.len() / LANES;
    let (xs, ys, zs) = (
        runs(batch.x, count),
        runs(batch.y, count),
        runs(batch.z, count),
    );
    let (ws, fxs, fys, fzs) = (
        runs(batch.weight, count),
        runs(batch.fu, count),
        runs(batch.fv, count),
        runs(batch.fw, count),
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
    (re.iter().sum(), im.iter().sum())
}

/// The widest SIMD the CPU offers the kernel sums, detected once.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))] // only x86-64 detects the wider ones
enum Simd {
    /// AVX-512F: a run of [`LANES`] in one register, 32 registers (no spills).
    Avx512,
    /// AVX2 and FMA: a run in two registers.
    Avx2,
    /// Whatever the target's baseline is ([`Portable`] arithmetic).
    Baseline,
}

#[inline]
fn simd() -> Simd {
    #[cfg(target_arch = "x86_64")]
    {
        static LEVEL: std::sync::OnceLock<Simd> = std::sync::OnceLock::new();
        *LEVEL.get_or_init(|| {
            if std::is_x86_feature_detected!("avx512f") {
                Simd::Avx512
            } else if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
            {
                Simd::Avx2
            } else {
                Simd::Baseline
            }
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        Simd::Baseline
    }
}

/// The x86-64 builds of the sums and the cull: the same code, compiled for each wider
/// [`Simd`] level, one module per level.
#[cfg(target_arch = "x86_64")]
mod x86 {
    macro_rules! level {
        ($name:ident, $features:literal) => {
            pub mod $name {
                use super::super::*;

                #[target_feature(enable = $features)]
                pub fn tangent<const PLANAR: bool, const FILTERED: bool>(
                    batch: BatchView<'_>,
                    q: Vec3,
                    t: Vec3,
                    b: Vec3,
                    axes: FilterAxes,
                ) -> (f32, f32) {
                    sum_tangent_lanes::<Fma, PLANAR, FILTERED>(batch, q, t, b, axes)
                }

                #[target_feature(enable = $features)]
                pub fn shared(
                    batch: BatchView<'_>,
                    shared: SharedFrequency<'_>,
                    q: Vec3,
                ) -> (f32, f32) {
                    sum_shared_frequency_lanes::<Fma>(batch, shared, q)
                }

                #[target_feature(enable = $features)]
                pub fn world<const ISOTROPIC: bool, const FILTERED: bool>(
                    batch: BatchView<'_>,
                    q: Vec3,
                    n: Vec3,
                    scale: f32,
                    axes: FilterAxes,
                ) -> (f32, f32) {
                    sum_world_lanes::<Fma, ISOTROPIC, FILTERED>(batch, q, n, scale, axes)
                }
            }
        };
    }

    level!(avx512, "avx512f,avx2,fma");
    level!(avx2, "avx2,fma");

    use super::{ImpulseBatch, LANES, Range, Vec3};

    /// [`ImpulseBatch::cull_append`] on AVX2: the portable passes, built for it.
    #[target_feature(enable = "avx2,fma")]
    pub fn cull_avx2(
        batch: &ImpulseBatch,
        lo: Vec3,
        hi: Vec3,
        reach2: f32,
        kept: &mut Vec<u32>,
        out: &mut ImpulseBatch,
    ) -> Range<usize> {
        batch.cull_append_lanes(lo, hi, reach2, kept, out)
    }

    /// [`ImpulseBatch::cull_append`] on AVX-512: 16 impulses at a time, their mask computed
    /// as the portable pass computes it (the same products and sums, no fused ones), and each
    /// field's kept lanes compressed into a register and stored whole at the output's end,
    /// which then advances by the count kept. (Compressing straight to memory is far slower
    /// on some cores, Zen 4 among them.)
    #[target_feature(enable = "avx512f,avx2,fma")]
    pub fn cull_avx512(
        batch: &ImpulseBatch,
        lo: Vec3,
        hi: Vec3,
        reach2: f32,
        out: &mut ImpulseBatch,
    ) -> Range<usize> {
        use std::arch::x86_64::*;
        let n = batch.len();
        let start = out.len();
        let used = batch.used_fields();
        let mut all = batch.paired_fields(out);
        let fields = &mut all[..used];
        for (src, dst) in fields.iter_mut() {
            debug_assert!(src.len() == n && dst.len() == start);
            // A whole register is stored at the end each time: room for one past the last.
            dst.reserve(n + LANES);
        }
        let splat = _mm512_set1_ps;
        let (lx, ly, lz) = (splat(lo.x), splat(lo.y), splat(lo.z));
        let (hx, hy, hz) = (splat(hi.x), splat(hi.y), splat(hi.z));
        let (zero, reach) = (_mm512_setzero_ps(), splat(reach2));
        let mut end = start;
        for i in (0..n).step_by(LANES) {
            let lanes: __mmask16 = if n - i >= LANES {
                u16::MAX
            } else {
                (1u16 << (n - i)) - 1
            };
            // SAFETY (every pointer below): lanes past `n` are masked off the loads, and the
            // stores write 16 lanes from `end <= start + i`, inside the capacity reserved.
            let load =
                |field: &[f32]| unsafe { _mm512_maskz_loadu_ps(lanes, field.as_ptr().add(i)) };
            let gap = |lo: __m512, hi: __m512, v: __m512| {
                let outside = _mm512_max_ps(_mm512_sub_ps(lo, v), _mm512_sub_ps(v, hi));
                _mm512_max_ps(outside, zero)
            };
            let gx = gap(lx, hx, load(&batch.x));
            let gy = gap(ly, hy, load(&batch.y));
            let gz = gap(lz, hz, load(&batch.z));
            let d2 = _mm512_add_ps(
                _mm512_add_ps(_mm512_mul_ps(gx, gx), _mm512_mul_ps(gy, gy)),
                _mm512_mul_ps(gz, gz),
            );
            let keep = _mm512_mask_cmp_ps_mask::<_CMP_LT_OQ>(lanes, d2, reach);
            for (src, dst) in fields.iter_mut() {
                let packed = _mm512_maskz_compress_ps(keep, load(src));
                unsafe { _mm512_storeu_ps(dst.as_mut_ptr().add(end), packed) };
            }
            end += keep.count_ones() as usize;
        }
        for (_, dst) in fields.iter_mut() {
            // SAFETY: `start..end` was written above, within the capacity.
            unsafe { dst.set_len(end) };
        }
        out.shared_frequency = batch.shared_frequency;
        out.pad();
        start..out.len()
    }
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
        _ => sum_tangent_lanes::<Portable, PLANAR, FILTERED>(batch, q, t, b, axes),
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
        _ => sum_world_lanes::<Portable, ISOTROPIC, FILTERED>(batch, q, n, scale, axes),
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
    let Some(shared) = batch.shared else {
        return sum_tangent_dispatch::<true, false>(batch, q, Vec3::X, Vec3::Y, FilterAxes::NONE);
    };
    match simd() {
        // SAFETY: the CPU supports the build's features (`simd` checked them).
        #[cfg(target_arch = "x86_64")]
        Simd::Avx512 => unsafe { x86::avx512::shared(batch, shared, q) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Simd::Avx2 => unsafe { x86::avx2::shared(batch, shared, q) },
        _ => sum_shared_frequency_lanes::<Portable>(batch, shared, q),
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
        let (c, d) = sum_tangent_lanes::<Portable, false, false>(view, q, x, y, none);
        assert!((a - c).abs() < 1e-5 && (b - d).abs() < 1e-5);
        // The 2D specialisation drops only zero terms: equal to the last bit, in either
        // arithmetic.
        assert_eq!(
            sum_tangent_lanes::<Portable, true, false>(view, q, x, y, none),
            sum_tangent_lanes::<Portable, false, false>(view, q, x, y, none)
        );
        assert_eq!(
            sum_tangent_lanes::<Fma, true, false>(view, q, x, y, none),
            sum_tangent_lanes::<Fma, false, false>(view, q, x, y, none)
        );
        let (e, f) = sum_plane(view, q);
        assert!((a - e).abs() < 1e-5 && (b - f).abs() < 1e-5);
    }

    #[test]
    fn the_dispatched_cull_keeps_what_the_portable_one_keeps() {
        // Random neighbourhoods (with and without a shared frequency, lengths that do and do
        // not fill the last run) culled to random boxes, appended after earlier lists.
        let mut rng = 0x5eedu32;
        let mut next = || {
            rng = rng.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
            (rng >> 8) as f32 / (1u32 << 24) as f32
        };
        for (count, planar) in [
            (183, true),
            (181, true),
            (7, false),
            (0, false),
            (500, false),
        ] {
            let mut batch = ImpulseBatch::default();
            for _ in 0..count {
                let z = if planar { 0.0 } else { 3.0 * next() - 1.0 };
                let position = Vec3::new(3.0 * next() - 1.0, 3.0 * next() - 1.0, z);
                batch.push(position, next(), Vec3::new(0.4, 0.7, 0.0));
            }
            batch.share_frequency();
            assert_eq!(batch.shared_frequency.is_some(), planar && count > 0);
            let (mut dispatched, mut portable) = (ImpulseBatch::default(), ImpulseBatch::default());
            let mut kept = Vec::new();
            for _ in 0..12 {
                let lo = Vec3::new(next(), next(), if planar { 0.0 } else { next() });
                let hi = lo + Vec3::splat(0.25);
                let a = batch.cull_append(lo, hi, 1.0 + 1e-4, &mut kept, &mut dispatched);
                let b = batch.cull_append_lanes(lo, hi, 1.0 + 1e-4, &mut kept, &mut portable);
                assert_eq!(a, b);
            }
            assert!(dispatched.len() > 0 || count == 0);
            let fields = |b: &ImpulseBatch| {
                [
                    &b.x,
                    &b.y,
                    &b.z,
                    &b.weight,
                    &b.fu,
                    &b.fv,
                    &b.fw,
                    &b.phasor_re,
                    &b.phasor_im,
                ]
                .map(|v| v.clone())
            };
            assert_eq!(fields(&dispatched), fields(&portable));
            assert_eq!(dispatched.shared_frequency, portable.shared_frequency);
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
            );
            for factored in [
                sum_plane(view, q),
                sum_shared_frequency_lanes::<Portable>(view, view.shared.unwrap(), q),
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
