//! The impulses of a neighbourhood in structure-of-arrays form ([`ImpulseBatch`]), their
//! culling to a sub-cell's box, and the padded runs the sums read ([`BatchView`]).

use std::ops::Range;

use glam::Vec3;

use super::math::{Portable, sincos_turns};
use super::{LANES, Simd, simd};

/// A field of a batch beside the same field of another, which a cull appends to.
type FieldPair<'a> = (&'a Vec<f32>, &'a mut Vec<f32>);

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

    /// The fields a cull copies, each beside the same field of `out`: the first `count` of
    /// the array. With a shared frequency these are the positions in the plane and the
    /// phasors, all that the shared sum reads, so a culled list of a shared batch holds
    /// nothing else; without one, the seven per-impulse fields.
    fn culled_fields<'a>(&'a self, out: &'a mut ImpulseBatch) -> ([FieldPair<'a>; 7], usize) {
        if self.shared_frequency.is_some() {
            let fields = [
                (&self.x, &mut out.x),
                (&self.y, &mut out.y),
                (&self.phasor_re, &mut out.phasor_re),
                (&self.phasor_im, &mut out.phasor_im),
                // Not copied: they only fill the array.
                (&self.z, &mut out.z),
                (&self.weight, &mut out.weight),
                (&self.fu, &mut out.fu),
            ];
            (fields, 4)
        } else {
            let fields = [
                (&self.x, &mut out.x),
                (&self.y, &mut out.y),
                (&self.z, &mut out.z),
                (&self.weight, &mut out.weight),
                (&self.fu, &mut out.fu),
                (&self.fv, &mut out.fv),
                (&self.fw, &mut out.fw),
            ];
            (fields, 7)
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
        let n = self.len();
        for phasor in [&mut self.phasor_re, &mut self.phasor_im] {
            phasor.reserve(n + LANES);
            phasor.resize(n, 0.0);
        }
        // Over slices, not pushes, so that the loop vectorizes.
        let phasors = self.phasor_re.iter_mut().zip(self.phasor_im.iter_mut());
        let impulses = self.x.iter().zip(&self.y).zip(&self.weight);
        for ((re, im), ((&x, &y), &w)) in phasors.zip(impulses) {
            let (sin, cos) = sincos_turns::<Portable>(x * fu + y * fv);
            (*re, *im) = (w * cos, -w * sin);
        }
        self.shared_frequency = Some((fu, fv));
    }

    /// Room in `out` for `additional` more impulses culled from this batch, in the fields a
    /// cull copies (an empty field that must grow is allocated afresh: a reallocation would
    /// copy its old capacity).
    pub fn reserve_culled(&self, out: &mut ImpulseBatch, additional: usize) {
        let (fields, count) = self.culled_fields(out);
        for (_, v) in fields.into_iter().take(count) {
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

    /// Appends one impulse (the tests' batches; the evaluator appends whole cells).
    #[cfg(test)]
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
        let (fields, count) = self.culled_fields(out);
        for (src, dst) in fields.into_iter().take(count) {
            dst.extend(kept.iter().map(|&i| src[i as usize]));
        }
        out.shared_frequency = self.shared_frequency;
        out.pad();
        start..out.len()
    }

    /// The impulses in `range` (which starts and ends on a multiple of [`LANES`]), as the sums
    /// read them.
    #[inline(always)]
    pub fn view(&self, range: Range<usize>) -> BatchView<'_> {
        debug_assert!(range.start.is_multiple_of(LANES) && range.end.is_multiple_of(LANES));
        BatchView {
            batch: self,
            start: range.start,
            end: range.end,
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

    /// Pads to a multiple of [`LANES`] with zero-weight impulses far outside any kernel: each
    /// field that holds the impulses (as long as `x`; a culled shared list holds only some).
    pub fn pad(&mut self) {
        let n = self.len();
        let padded = n.next_multiple_of(LANES);
        let far = 1.0e4;
        let fill = [far, far, far, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        for (field, value) in self.fields_mut().into_iter().zip(fill) {
            if field.len() == n {
                field.resize(padded, value);
            }
        }
    }
}

/// A run of a padded [`ImpulseBatch`]: what the kernel sums read. A reference and a range,
/// so that handing one from the evaluator to a sum copies three words, not a slice a field.
#[derive(Clone, Copy, Debug)]
pub struct BatchView<'a> {
    batch: &'a ImpulseBatch,
    start: usize,
    end: usize,
}

/// The frequency every impulse of a view has, and their phasors
/// ([`ImpulseBatch::share_frequency`]).
#[derive(Clone, Copy, Debug)]
pub(super) struct SharedFrequency<'a> {
    pub(super) fu: f32,
    pub(super) fv: f32,
    pub(super) re: &'a [f32],
    pub(super) im: &'a [f32],
}

/// One accessor a field: the view's run of that field of the batch.
macro_rules! field_accessors {
    ($($name:ident),*) => {
        $(
            pub(super) fn $name(&self) -> &'a [f32] {
                self.field(&self.batch.$name)
            }
        )*
    };
}

impl<'a> BatchView<'a> {
    pub(super) fn len(&self) -> usize {
        self.end - self.start
    }

    #[inline(always)]
    fn field(&self, field: &'a [f32]) -> &'a [f32] {
        &field[self.start..self.end]
    }

    field_accessors!(x, y, z, weight, fu, fv, fw);

    /// The shared frequency and the view's phasors, where the batch has one.
    #[inline(always)]
    pub(super) fn shared(&self) -> Option<SharedFrequency<'a>> {
        let (fu, fv) = self.batch.shared_frequency?;
        Some(SharedFrequency {
            fu,
            fv,
            re: self.field(&self.batch.phasor_re),
            im: self.field(&self.batch.phasor_im),
        })
    }
}

/// The x86-64 builds of the cull.
#[cfg(target_arch = "x86_64")]
mod x86 {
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
        let (mut all, count) = batch.culled_fields(out);
        let fields = &mut all[..count];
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
