//! Evaluation with caches: the per-thread scratch of [`GaborNoise::with_evaluator`], the
//! direct-mapped cache of generated cells, the neighbourhoods of 3^d cells with the culled
//! impulse lists of their sub-cells, and the [`Evaluator`] that sums a point's kernels.

use glam::{IVec3, Vec2, Vec3};

use super::impulses::CachedImpulse;
use super::kernel::{BatchView, ImpulseBatch, LANES, sum_plane, sum_tangent, sum_world};
use super::{GaborNoise, NoiseSample, SurfacePoint};
use crate::spectrum::FrequencyFrame;

impl GaborNoise {
    /// A reusable evaluator (holds scratch buffers and a cache of the last neighbourhood).
    pub fn evaluator(&self) -> Evaluator<'_> {
        Evaluator {
            noise: self,
            neighbourhoods: NeighbourhoodCache::new(),
            cells: CellCache::new(),
            last: None,
        }
    }

    /// Runs `f` with this thread's evaluator scratch (buffers and generated cells), kept
    /// between calls: single-point evaluation in raster order then costs what a batch
    /// costs. The cells are kept while the same noise (or a clone) is evaluated.
    pub fn with_evaluator<R>(&self, f: impl FnOnce(&mut Evaluator<'_>) -> R) -> R {
        thread_local! {
            static SCRATCH: std::cell::RefCell<Option<Scratch>> =
                const { std::cell::RefCell::new(None) };
        }
        // Nested use (an `f` that evaluates again) finds no scratch and starts its own.
        let scratch = SCRATCH.with(|s| s.borrow_mut().take());
        let mut evaluator = match scratch {
            Some(s) if s.noise_id == self.id => Evaluator {
                noise: self,
                neighbourhoods: s.neighbourhoods,
                cells: s.cells,
                last: None,
            },
            Some(mut s) => {
                s.cells.clear();
                s.neighbourhoods.clear();
                Evaluator {
                    noise: self,
                    neighbourhoods: s.neighbourhoods,
                    cells: s.cells,
                    last: None,
                }
            }
            None => self.evaluator(),
        };
        let value = f(&mut evaluator);
        let Evaluator {
            neighbourhoods,
            cells,
            ..
        } = evaluator;
        SCRATCH.with(|s| {
            *s.borrow_mut() = Some(Scratch {
                noise_id: self.id,
                neighbourhoods,
                cells,
            })
        });
        value
    }
}

/// An evaluator's buffers, kept per thread between single-point evaluations
/// ([`GaborNoise::with_evaluator`]).
struct Scratch {
    noise_id: u64,
    neighbourhoods: NeighbourhoodCache,
    cells: CellCache,
}

/// A direct-mapped cache of generated cells: neighbourhoods of nearby points share most of
/// their cells, so each cell is hashed once rather than once per neighbourhood.
struct CellCache {
    slots: Vec<Option<(IVec3, usize, Vec<CachedImpulse>)>>,
}

/// The slot hash of a cell for the direct-mapped caches (masked to a power of two there).
#[inline(always)]
fn slot_hash(cell: IVec3) -> usize {
    ((cell.x as u32).wrapping_mul(73_856_093)
        ^ (cell.y as u32).wrapping_mul(19_349_663)
        ^ (cell.z as u32).wrapping_mul(83_492_791)) as usize
}

/// Number of cache slots (a power of two; three rows of cells of a 2K-pixel render).
const CACHE_SLOTS: usize = 512;

impl CellCache {
    fn new() -> Self {
        CellCache {
            slots: vec![None; CACHE_SLOTS],
        }
    }

    /// Forgets every cell (they belong to another noise), keeping the allocations.
    fn clear(&mut self) {
        // An impossible key: the next lookup regenerates into the same vector.
        for (cell, dims, _) in self.slots.iter_mut().flatten() {
            *cell = IVec3::MIN;
            *dims = 0;
        }
    }

    /// The impulses of `cell`, generated on a miss.
    fn get(&mut self, noise: &GaborNoise, cell: IVec3, dims: usize) -> &[CachedImpulse] {
        let slot = &mut self.slots[slot_hash(cell) & (CACHE_SLOTS - 1)];
        let hit = matches!(slot, Some((c, d, _)) if *c == cell && *d == dims);
        if !hit {
            let mut impulses = slot.take().map(|(_, _, v)| v).unwrap_or_default();
            noise.cell_impulses(cell, dims, &mut impulses);
            *slot = Some((cell, dims, impulses));
        }
        match slot {
            Some((_, _, impulses)) => impulses,
            None => &[],
        }
    }
}

/// Sub-cells per axis of a centre cell (16 in 2D, 64 in 3D: one bit each of
/// [`Neighbourhood::culled`]). A sub-cell of side `s = 1/4` keeps the impulses of its box
/// grown by one radius: `s^2 + 4 s + pi` of the 9 cell areas in 2D (47 %, the kernel disc
/// alone being 35 %), `s^3 + 6 s^2 + 3 pi s + 4 pi / 3` of 27 in 3D (19 %). Finer sub-cells
/// cost more in culls than they save in kernels (8x8 in 2D measured 1.9x slower).
const SUBDIVISIONS: usize = 4;

/// Neighbourhoods kept by an evaluator (direct-mapped by centre cell): a raster row of cells
/// stays cached while the rows of points inside it are evaluated.
const NEIGHBOURHOOD_SLOTS: usize = 64;

/// The impulses of the 3^dims cells around `center` (relative to its origin), with the
/// culled lists of the sub-cells evaluated so far.
struct Neighbourhood {
    center: IVec3,
    dims: usize,
    candidates: ImpulseBatch,
    /// The culled lists of the sub-cells, one after the other (one allocation for all).
    lists: ImpulseBatch,
    /// Each sub-cell's range of `lists`, valid where `culled` has its bit.
    ranges: [(u32, u32); 64],
    culled: u64,
}

impl Neighbourhood {
    /// The range in `lists` of the sub-cell at `index` (`sub` its integer corner), culled on
    /// first use (always, even for a point alone: a value must not depend on what was
    /// evaluated before, and the lanes of a culled list sum in another order than the whole
    /// neighbourhood's): an impulse is kept when its squared distance to the sub-cell's box is
    /// below 1 (with a margin for rounding; the kernel's own `|d|^2 < 1` test stays exact).
    #[inline(always)]
    fn sub_range(&mut self, index: usize, sub: Vec3, kept: &mut Vec<u32>) -> (u32, u32) {
        if self.culled & (1u64 << index) == 0 {
            self.cull(index, sub, kept);
        }
        self.ranges[index]
    }

    /// Culls the candidates to the sub-cell at `index` (see [`Neighbourhood::sub_range`]); out
    /// of line, as it runs once a sub-cell.
    #[inline(never)]
    fn cull(&mut self, index: usize, sub: Vec3, kept: &mut Vec<u32>) {
        let step = 1.0 / SUBDIVISIONS as f32;
        let lo = sub * step;
        let hi = if self.dims == 3 {
            lo + Vec3::splat(step)
        } else {
            (lo.truncate() + glam::Vec2::splat(step)).extend(0.0)
        };
        let range = self
            .candidates
            .cull_append(lo, hi, 1.0 + 1e-4, kept, &mut self.lists);
        self.ranges[index] = (range.start as u32, range.end as u32);
        self.culled |= 1u64 << index;
    }

    /// Refills this slot with the impulses of the 3^dims cells around `center`, none culled
    /// yet. Out of line: it runs once a neighbourhood, and inlined it would bloat the
    /// per-point [`Evaluator::locate`].
    #[cold]
    #[inline(never)]
    fn gather(&mut self, noise: &GaborNoise, cells: &mut CellCache, center: IVec3, dims: usize) {
        self.center = center;
        self.dims = dims;
        self.culled = 0;
        self.candidates.clear();
        let z_range = if dims == 3 { -1..=1 } else { 0..=0 };
        for dz in z_range {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let offset = IVec3::new(dx, dy, dz);
                    let shift = offset.as_vec3();
                    let cell = cells.get(noise, center + offset, dims);
                    self.candidates.extend_shifted(
                        cell.iter().map(|i| (&i.position, &i.weight, &i.frequency)),
                        shift,
                    );
                }
            }
        }
        self.lists.clear();
        if dims == 2 {
            self.candidates.share_frequency();
            // A 2D raster culls every sub-cell, each keeping about half the candidates:
            // one allocation for all rather than a growth at each. (A surface crosses a
            // few of a 3D neighbourhood's 64: those lists grow as they are culled.)
            let sub_cells = SUBDIVISIONS * SUBDIVISIONS;
            let candidates = self.candidates.len();
            self.candidates
                .reserve_culled(&mut self.lists, sub_cells * (candidates / 2 + LANES));
        }
    }
}

/// An evaluator's neighbourhoods, one slot each, refilled as points move on.
struct NeighbourhoodCache {
    /// Empty slots have `dims == 0`, which no lookup asks for.
    slots: Vec<Neighbourhood>,
    /// Scratch of [`ImpulseBatch::cull_append`], shared by the slots.
    kept: Vec<u32>,
}

impl NeighbourhoodCache {
    fn new() -> Self {
        NeighbourhoodCache {
            slots: (0..NEIGHBOURHOOD_SLOTS)
                .map(|_| Neighbourhood {
                    center: IVec3::ZERO,
                    dims: 0,
                    candidates: ImpulseBatch::default(),
                    lists: ImpulseBatch::default(),
                    ranges: [(0, 0); 64],
                    culled: 0,
                })
                .collect(),
            kept: Vec::new(),
        }
    }

    /// Forgets every neighbourhood (they belong to another noise), keeping the allocations.
    fn clear(&mut self) {
        for n in &mut self.slots {
            n.dims = 0;
        }
    }
}

/// Evaluates one noise at many points, reusing generated cells and culled neighbourhoods.
pub struct Evaluator<'a> {
    pub(super) noise: &'a GaborNoise,
    neighbourhoods: NeighbourhoodCache,
    cells: CellCache,
    last: Option<LastSubCell>,
}

/// The sub-cell the last point fell in, as [`Evaluator::locate`] found it: the next point of
/// a raster or a surface walk usually falls in it too, and then needs no lookup.
#[derive(Clone, Copy)]
struct LastSubCell {
    dims: usize,
    /// The cell's origin (cell units).
    cell: Vec3,
    /// The sub-cell's box relative to `cell`: `[lo, hi)` on each axis.
    lo: Vec3,
    hi: Vec3,
    /// Its neighbourhood's slot and its list's range there.
    slot: usize,
    range: (u32, u32),
}

impl Evaluator<'_> {
    /// The cell of `q` (cell units), `q` relative to that cell's origin, and the culled
    /// impulses of the sub-cell holding it.
    #[inline(always)]
    pub(super) fn locate(&mut self, q: Vec3, dims: usize) -> (Vec3, BatchView<'_>) {
        // Inside the last sub-cell, `q - cell` is in `[0, 1)`, so `cell` is `floor(q)` and
        // this `local` and sub-cell are the ones the full lookup finds, to the bit.
        if let Some(last) = self.last
            && last.dims == dims
        {
            let local = q - last.cell;
            if local.cmpge(last.lo).all() && local.cmplt(last.hi).all() {
                let (start, end) = last.range;
                let lists = &self.neighbourhoods.slots[last.slot].lists;
                return (local, lists.view(start as usize..end as usize));
            }
        }
        self.locate_anew(q, dims)
    }

    /// [`Evaluator::locate`] by the cell and its neighbourhood's slot, remembered for the next.
    #[inline(always)]
    fn locate_anew(&mut self, q: Vec3, dims: usize) -> (Vec3, BatchView<'_>) {
        let cell = Vec3::new(floor(q.x), floor(q.y), floor(q.z));
        let center = cell.as_ivec3();
        let local = q - cell;
        let slot_index = slot_hash(center) & (NEIGHBOURHOOD_SLOTS - 1);
        let neighbourhood = &mut self.neighbourhoods.slots[slot_index];
        if neighbourhood.center != center || neighbourhood.dims != dims {
            neighbourhood.gather(self.noise, &mut self.cells, center, dims);
        }
        let n = SUBDIVISIONS as u32;
        // `local` lies in [0, 1] (exactly 1.0 where it rounds up just below a cell edge, which
        // joins the last sub-cell), so truncation is the floor.
        let last = n - 1;
        let scaled = local * n as f32;
        let (sx, sy) = ((scaled.x as u32).min(last), (scaled.y as u32).min(last));
        let sz = if dims == 3 {
            (scaled.z as u32).min(last)
        } else {
            0
        };
        let index = (sx + n * (sy + n * sz)) as usize;
        let sub = Vec3::new(sx as f32, sy as f32, sz as f32);
        let range = neighbourhood.sub_range(index, sub, &mut self.neighbourhoods.kept);
        let step = 1.0 / SUBDIVISIONS as f32;
        // A 2D point has `local.z = 0`: its box spans `[0, 1)` in z.
        let extent = if dims == 3 {
            Vec3::splat(step)
        } else {
            Vec3::new(step, step, 1.0)
        };
        self.last = Some(LastSubCell {
            dims,
            cell,
            lo: sub * step,
            hi: sub * step + extent,
            slot: slot_index,
            range,
        });
        let (start, end) = range;
        (
            local,
            neighbourhood.lists.view(start as usize..end as usize),
        )
    }

    /// 2D noise at `p` (world units).
    pub fn eval_2d(&mut self, p: Vec2) -> NoiseSample {
        let q = (p * self.noise.inv_radius).extend(0.0);
        // Tangent (u, v) = (x, y), and world frequencies seen from +z: the same planar sum.
        let (local, batch) = self.locate(q, 2);
        let (value, quadrature) = sum_plane(batch, local);
        NoiseSample { value, quadrature }
    }

    /// Solid noise at `p`: harmonic `cos(2 pi f.d)` with 3D `f` (2D tables lie in `z = 0`).
    pub fn eval_solid(&mut self, p: Vec3) -> NoiseSample {
        let (local, batch) = self.locate(p * self.noise.inv_radius, 3);
        let (value, quadrature) = sum_world::<false>(batch, local, Vec3::ZERO, 1.0);
        NoiseSample { value, quadrature }
    }

    /// Surface noise: 3D impulses, 3D Gaussian envelope, harmonic evaluated in the tangent
    /// plane of `point` (tangent-frame tables use its tangent frame; world tables are
    /// projected onto the plane), its frequencies times the point's frequency scale.
    pub fn eval_surface(&mut self, point: &SurfacePoint) -> NoiseSample {
        let frame = self.noise.table.frame;
        let scale = point.frequency_scale;
        let (local, batch) = self.locate(point.position * self.noise.inv_radius, 3);
        let (value, quadrature) = match frame {
            // Scaling the frame scales the phase (d.t) f_u + (d.b) f_v, as the WGSL does.
            FrequencyFrame::Tangent => sum_tangent(
                batch,
                local,
                point.tangent * scale,
                point.bitangent() * scale,
            ),
            FrequencyFrame::World => sum_world::<false>(batch, local, point.normal, scale),
            FrequencyFrame::Isotropic => sum_world::<true>(batch, local, point.normal, scale),
        };
        NoiseSample { value, quadrature }
    }
}

/// `x.floor()`, exactly, without the libm call that x86-64 needs before SSE4.1: below 2^23
/// the truncation is corrected by one where it rounded up; above, every f32 is an integer
/// (and NaN passes through).
#[inline(always)]
fn floor(x: f32) -> f32 {
    if x.abs() < 8_388_608.0 {
        let t = x as i32 as f32;
        if t > x { t - 1.0 } else { t }
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise::ImpulseConfig;

    /// The sum over all 3^dims cells at `q` (cell units), no culling: what the evaluator's
    /// culled sub-cells must reproduce.
    fn uncull_sum(noise: &GaborNoise, q: Vec3, dims: usize, t: Vec3, b: Vec3) -> (f32, f32) {
        let cell = q.floor();
        let mut batch = ImpulseBatch::default();
        let mut impulses = Vec::new();
        let z_range = if dims == 3 { -1..=1 } else { 0..=0 };
        for dz in z_range {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let offset = IVec3::new(dx, dy, dz);
                    noise.cell_impulses(cell.as_ivec3() + offset, dims, &mut impulses);
                    for i in &impulses {
                        batch.push(offset.as_vec3() + i.position, i.weight, i.frequency);
                    }
                }
            }
        }
        batch.pad();
        sum_tangent(batch.view(0..batch.len()), q - cell, t, b)
    }

    #[test]
    fn culled_sub_cells_sum_what_the_whole_neighbourhood_sums() {
        let table = crate::spectrum::Spectrum::BiLobe {
            frequency: 0.0625,
            orientation: 0.5,
            width: 0.014,
        }
        .compile()
        .unwrap();
        let noise = GaborNoise::new(table, ImpulseConfig::default()).unwrap();
        let mut evaluator = noise.evaluator();
        let mut worst = 0.0f32;
        // Raster rows (sub-cells culled after their first point) then a scattered pass over
        // the same cells, with points on cell and sub-cell edges included.
        let raster = (0..4000).map(|i| Vec2::new((i % 80) as f32 * 0.8, (i / 80) as f32 * 0.8));
        let edges = (0..400).map(|i| Vec2::splat(noise.radius() * (i as f32 * 0.25 - 50.0)));
        let scattered = (0..2000u32).map(|i| {
            let h = crate::hash::cell_key(i as i32, 1, 2, 3);
            Vec2::new((h & 0xFFFF) as f32 * 0.001, (h >> 16) as f32 * 0.001)
        });
        for p in raster.chain(edges).chain(scattered) {
            let got = evaluator.eval_2d(p);
            let q = (p * noise.inv_radius()).extend(0.0);
            let (value, quadrature) = uncull_sum(&noise, q, 2, Vec3::X, Vec3::Y);
            worst = worst.max(
                (got.value - value)
                    .abs()
                    .max((got.quadrature - quadrature).abs()),
            );
        }
        for i in 0..6000 {
            let p = Vec3::new(
                (i % 40) as f32,
                (i / 40 % 30) as f32 * 1.3,
                (i / 1200) as f32 * 2.1,
            );
            let point = SurfacePoint::with_projected_tangent(p, Vec3::new(0.3, 1.0, 0.2), Vec3::X);
            let got = evaluator.eval_surface(&point);
            let q = p * noise.inv_radius();
            let (value, quadrature) = uncull_sum(&noise, q, 3, point.tangent, point.bitangent());
            worst = worst.max(
                (got.value - value)
                    .abs()
                    .max((got.quadrature - quadrature).abs()),
            );
        }
        // Only the order of the f32 sums differs (values are O(10)).
        assert!(worst < 2e-5, "largest difference {worst}");
    }

    #[test]
    fn a_value_is_the_same_after_any_other_point() {
        // Rows that cross sub-cell and cell edges (a quarter radius is a sub-cell's side),
        // evaluated in order by one evaluator (mostly through the last sub-cell) and each by
        // a fresh one: equal to the bit, in 2D and on a surface.
        // One frequency (the shared-frequency lists) and a ring (the full lists).
        let bilobe = crate::spectrum::Spectrum::BiLobe {
            frequency: 0.0625,
            orientation: 0.5,
            width: 0.014,
        };
        let ring = crate::spectrum::Spectrum::Ring {
            frequency: 0.05,
            width: 0.01,
        };
        for spectrum in [bilobe, ring] {
            let table = spectrum.compile().unwrap();
            let noise = GaborNoise::new(table, ImpulseConfig::default()).unwrap();
            walk_alone_and_together(&noise);
        }
    }

    fn walk_alone_and_together(noise: &GaborNoise) {
        // Along each row, a point just before and one just after each sub-cell edge (the
        // side is a quarter radius), then one in the middle: the second must not be taken
        // for a point of the first's sub-cell.
        let r = noise.radius();
        let points = (0..9).flat_map(|row| {
            (-4..8).flat_map(move |edge| {
                [-1e-3, 1e-3, 0.125].map(|offset| {
                    Vec2::new(
                        r * (edge as f32 * 0.25 + offset),
                        r * (row as f32 * 0.25 + 0.1),
                    )
                })
            })
        });
        let mut walker = noise.evaluator();
        for p in points.clone() {
            let walked = walker.eval_2d(p);
            let alone = noise.evaluator().eval_2d(p);
            assert_eq!(walked.value.to_bits(), alone.value.to_bits(), "{p}");
        }
        for p in points {
            let point = SurfacePoint::with_projected_tangent(
                Vec3::new(p.x, p.y, 0.3 * r),
                Vec3::new(0.2, 1.0, -0.4),
                Vec3::X,
            );
            let walked = walker.eval_surface(&point);
            let alone = noise.evaluator().eval_surface(&point);
            assert_eq!(walked.value.to_bits(), alone.value.to_bits(), "{point:?}");
        }
    }

    #[test]
    fn fast_floor_is_floor() {
        for x in [
            0.0f32,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            -1e-9,
            2.999_999_8,
            -8_388_607.5,
            8_388_608.0,
            -8_388_609.0,
            3e9,
            -3e9,
            1e38,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ] {
            // Equal as numbers: -0.0 floors to +0.0 here, the same cell.
            assert_eq!(floor(x), x.floor(), "{x}");
        }
        assert!(floor(f32::NAN).is_nan());
    }
}
