//! Primary visibility by binning: the closest hit of every camera sample of an image without
//! a BVH. Each triangle's projected box is binned into bands of rows; a band's samples run the
//! watertight ray/triangle test on the triangles binned there, the same test and arithmetic
//! as [`Scene::trace`], so a sample gets the same closest hit (up to which of two triangles
//! wins an exact tie on a shared edge). Where binning would test far more pairs than tracing
//! (a perspective camera inside a large mesh: triangles behind the eye cover every sample),
//! the samples are traced instead.

use std::ops::Range;

use glam::Vec2;
use rayon::prelude::*;

use super::scene::{Scene, SurfaceHit};
use super::watertight::WatertightRay;
use crate::render::camera::Camera;

/// Most samples whose hits are held at once by one band segment (about 0.9 MB of hits).
const SEGMENT_SAMPLES: u32 = 1 << 13;

/// Binning is given up for tracing above this many ray/triangle tests per sample (a BVH
/// traversal costs some tens of box and triangle tests).
const TESTS_PER_SAMPLE: u64 = 32;

/// The subpixel samples of an image: `n × n` per pixel at sub-cell centres, in the camera's
/// pixel coordinates (output pixels scaled by `scale`, for a camera framed at another size).
#[derive(Clone, Copy, Debug)]
pub(super) struct SampleGrid {
    pub width: u32,
    pub height: u32,
    pub n: u32,
    pub scale: Vec2,
}

impl SampleGrid {
    /// Camera pixel coordinates of subpixel sample `(i, j)` of pixel `(x, y)`.
    pub fn position(&self, x: u32, y: u32, i: u32, j: u32) -> Vec2 {
        let inv_n = 1.0 / self.n as f32;
        Vec2::new(
            (x as f32 + (i as f32 + 0.5) * inv_n) * self.scale.x,
            (y as f32 + (j as f32 + 0.5) * inv_n) * self.scale.y,
        )
    }

    /// Camera pixel coordinates of the sample in sample column `c`, row `r` (pixel `c / n`,
    /// subpixel `c % n`).
    fn sample_position(&self, c: u32, r: u32) -> Vec2 {
        self.position(c / self.n, r / self.n, c % self.n, r % self.n)
    }

    fn sample_columns(&self) -> u32 {
        self.width * self.n
    }

    fn sample_rows(&self) -> u32 {
        self.height * self.n
    }
}

/// The sample columns and rows (inclusive) whose centres a triangle's projection may cover.
#[derive(Clone, Copy, Debug)]
struct SampleBox {
    columns: [u32; 2],
    rows: [u32; 2],
}

impl SampleBox {
    fn tests(&self) -> u64 {
        (self.columns[1] - self.columns[0] + 1) as u64 * (self.rows[1] - self.rows[0] + 1) as u64
    }
}

/// Where a triangle's projection lies on the sample grid.
enum Cover {
    /// No sample centre: off screen, or between the samples.
    Nothing,
    Samples(SampleBox),
    /// A corner is not in front of a perspective camera, so the projection is unbounded.
    Everywhere,
}

enum Method {
    /// Each sample's ray through the scene's BVH.
    Traced,
    /// Band `b` tests the primitives `entries[offsets[b]..offsets[b + 1]]` (ascending), each
    /// over its box, then `everywhere` over every sample.
    Binned {
        boxes: Vec<SampleBox>,
        offsets: Vec<usize>,
        entries: Vec<u32>,
        everywhere: Vec<u32>,
    },
}

/// The closest hits of an image's samples through a camera, band of rows by band.
pub(super) struct PrimaryVisibility<'a> {
    scene: &'a Scene,
    camera: &'a Camera,
    grid: SampleGrid,
    rows_per_band: u32,
    columns_per_segment: u32,
    method: Method,
}

/// The closest hits of the samples of pixel rows `rows` × pixel columns `columns`.
pub(super) struct SegmentHits {
    rows: Range<u32>,
    columns: Range<u32>,
    n: u32,
    hits: Vec<Option<SurfaceHit>>,
}

impl SegmentHits {
    /// The hit of subpixel sample `(i, j)` of pixel `(x, y)` (inside the segment).
    pub fn get(&self, x: u32, y: u32, i: u32, j: u32) -> Option<&SurfaceHit> {
        let width = (self.columns.end - self.columns.start) * self.n;
        let c = (x - self.columns.start) * self.n + i;
        let r = (y - self.rows.start) * self.n + j;
        self.hits[(r * width + c) as usize].as_ref()
    }
}

impl<'a> PrimaryVisibility<'a> {
    /// Bins `scene`'s triangles over `grid` as seen through `camera` (or settles on tracing).
    pub fn new(scene: &'a Scene, camera: &'a Camera, grid: SampleGrid) -> Self {
        let per_row = (grid.width * grid.n * grid.n).max(1);
        let bands = 8 * rayon::current_num_threads() as u32;
        let rows_per_band = grid
            .height
            .div_ceil(bands)
            .clamp(1, (SEGMENT_SAMPLES / per_row).max(1));
        let columns_per_segment =
            (SEGMENT_SAMPLES / (rows_per_band * grid.n * grid.n)).clamp(1, grid.width.max(1));
        let mut visibility = PrimaryVisibility {
            scene,
            camera,
            grid,
            rows_per_band,
            columns_per_segment,
            method: Method::Traced,
        };
        visibility.method = visibility.bin();
        visibility
    }

    /// Pixel rows per band: band `b` is rows `b · rows_per_band ..` (the last one shorter).
    pub fn rows_per_band(&self) -> u32 {
        self.rows_per_band
    }

    fn bin(&self) -> Method {
        let grid = self.grid;
        let samples = grid.sample_columns() as u64 * grid.sample_rows() as u64;
        if samples == 0 {
            return Method::Traced;
        }
        let covers: Vec<Cover> = (0..self.scene.primitive_count())
            .into_par_iter()
            .map(|p| {
                let t = self.scene.triangle(p);
                self.cover([t.v0.into(), t.v1.into(), t.v2.into()])
            })
            .collect();
        let band_samples = self.rows_per_band * grid.n;
        let bands = grid.sample_rows().div_ceil(band_samples) as usize;
        let (mut tests, mut everywhere) = (0u64, Vec::new());
        let mut counts = vec![0usize; bands + 1];
        for (prim, cover) in covers.iter().enumerate() {
            match cover {
                Cover::Nothing => {}
                Cover::Samples(b) => {
                    tests += b.tests();
                    for band in b.rows[0] / band_samples..=b.rows[1] / band_samples {
                        counts[band as usize + 1] += 1;
                    }
                }
                Cover::Everywhere => {
                    tests += samples;
                    everywhere.push(prim as u32);
                }
            }
            if tests > TESTS_PER_SAMPLE * samples {
                log::debug!("primary visibility traced: binning would test too many triangles");
                return Method::Traced;
            }
        }
        for band in 0..bands {
            counts[band + 1] += counts[band];
        }
        let offsets = counts;
        let mut fill = offsets.clone();
        let mut entries = vec![0u32; offsets[bands]];
        let mut boxes = Vec::with_capacity(covers.len());
        for (prim, cover) in covers.iter().enumerate() {
            let b = match cover {
                Cover::Samples(b) => {
                    for band in b.rows[0] / band_samples..=b.rows[1] / band_samples {
                        entries[fill[band as usize]] = prim as u32;
                        fill[band as usize] += 1;
                    }
                    *b
                }
                _ => SampleBox {
                    columns: [0, grid.sample_columns() - 1],
                    rows: [0, grid.sample_rows() - 1],
                },
            };
            boxes.push(b);
        }
        Method::Binned {
            boxes,
            offsets,
            entries,
            everywhere,
        }
    }

    /// The samples the projection of the triangle `corners` may cover: its box in camera
    /// pixels, grown by a margin well above the rounding of the projection against the ray
    /// test's, taken to the sample centres inside.
    fn cover(&self, corners: [glam::Vec3; 3]) -> Cover {
        let mut lo = Vec2::INFINITY;
        let mut hi = Vec2::NEG_INFINITY;
        for p in corners {
            match self.camera.project(p) {
                Some(q) if q.is_finite() => {
                    lo = lo.min(q);
                    hi = hi.max(q);
                }
                _ => return Cover::Everywhere,
            }
        }
        let margin = Vec2::splat(1e-2) + 1e-5 * lo.abs().max(hi.abs());
        let (lo, hi) = (lo - margin, hi + margin);
        let grid = self.grid;
        // Sample column c is centred at (c + 0.5) / n camera pixels (times the scale).
        let first = |v: f32, scale: f32| (v / scale * grid.n as f32 - 0.5).ceil();
        let last = |v: f32, scale: f32| (v / scale * grid.n as f32 - 0.5).floor();
        let span = |lo: f32, hi: f32, scale: f32, count: u32| {
            let a = first(lo, scale).max(0.0);
            let b = last(hi, scale).min(count as f32 - 1.0);
            (a <= b).then_some([a as u32, b as u32])
        };
        let columns = span(lo.x, hi.x, grid.scale.x, grid.sample_columns());
        let rows = span(lo.y, hi.y, grid.scale.y, grid.sample_rows());
        match (columns, rows) {
            (Some(columns), Some(rows)) => Cover::Samples(SampleBox { columns, rows }),
            _ => Cover::Nothing,
        }
    }

    /// The pixel-column segments a band is rendered in (each of at most about 8 k samples,
    /// unless one pixel column of a band has more).
    pub fn segments(&self) -> impl Iterator<Item = Range<u32>> + use<> {
        let (width, step) = (self.grid.width, self.columns_per_segment);
        (0..width.div_ceil(step)).map(move |s| s * step..((s + 1) * step).min(width))
    }

    /// The closest hits of the samples of band `band`, pixel columns `columns`.
    pub fn hits(&self, band: u32, columns: Range<u32>) -> SegmentHits {
        let grid = self.grid;
        let n = grid.n;
        let rows = band * self.rows_per_band..((band + 1) * self.rows_per_band).min(grid.height);
        let sample_cols = columns.start * n..columns.end * n;
        let sample_rows = rows.start * n..rows.end * n;
        let width = sample_cols.len();
        let samples = sample_rows
            .clone()
            .flat_map(|r| sample_cols.clone().map(move |c| grid.sample_position(c, r)));
        let camera = self.camera;
        let hits = match &self.method {
            Method::Traced => samples
                .map(|p| {
                    let (o, d) = camera.ray(p.x, p.y);
                    self.scene.trace(o, d)
                })
                .collect(),
            Method::Binned {
                boxes,
                offsets,
                entries,
                everywhere,
            } => {
                let rays: Vec<_> = samples
                    .map(|p| {
                        let (o, d) = camera.ray(p.x, p.y);
                        WatertightRay::normalized(o, d)
                    })
                    .collect();
                let mut best = vec![(f32::INFINITY, u32::MAX, [0.0f32; 3]); rays.len()];
                let band = band as usize;
                for &prim in entries[offsets[band]..offsets[band + 1]]
                    .iter()
                    .chain(everywhere)
                {
                    let b = &boxes[prim as usize];
                    let c0 = b.columns[0].max(sample_cols.start);
                    let c1 = b.columns[1].min(sample_cols.end - 1);
                    let r0 = b.rows[0].max(sample_rows.start);
                    let r1 = b.rows[1].min(sample_rows.end - 1);
                    if c0 > c1 || r0 > r1 {
                        continue;
                    }
                    let tri = self.scene.triangle(prim as usize);
                    for r in r0..=r1 {
                        let row = (r - sample_rows.start) as usize * width;
                        for c in c0..=c1 {
                            let k = row + (c - sample_cols.start) as usize;
                            if let Some((ray, _)) = &rays[k]
                                && let Some((t, bary)) = ray.intersect(&tri, best[k].0)
                            {
                                best[k] = (t, prim, bary);
                            }
                        }
                    }
                }
                best.iter()
                    .zip(&rays)
                    .map(|(&(t, prim, bary), ray)| match ray {
                        Some((_, dir)) if prim != u32::MAX => {
                            Some(self.scene.make_hit(prim as usize, t, bary, *dir))
                        }
                        _ => None,
                    })
                    .collect()
            }
        };
        SegmentHits {
            rows,
            columns,
            n,
            hits,
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::super::test_meshes::{Rng, cuboid, grid, icosphere, merge, soup};
    use super::*;
    use crate::render::camera::CameraSpec;

    /// Every sample's binned hit against its ray traced through the BVH: the same coverage,
    /// and the same triangle or (an exact tie on a shared edge) the same distance.
    fn check_against_tracing(scene: &Scene, camera: &Camera, grid: SampleGrid) -> usize {
        let visibility = PrimaryVisibility::new(scene, camera, grid);
        let mut hits = 0;
        for band in 0..grid.height.div_ceil(visibility.rows_per_band()) {
            let rows = band * visibility.rows_per_band()
                ..((band + 1) * visibility.rows_per_band()).min(grid.height);
            for columns in visibility.segments() {
                let got = visibility.hits(band, columns.clone());
                for (y, x) in rows
                    .clone()
                    .flat_map(|y| columns.clone().map(move |x| (y, x)))
                {
                    for (i, j) in (0..grid.n).flat_map(|j| (0..grid.n).map(move |i| (i, j))) {
                        let p = grid.position(x, y, i, j);
                        let (o, d) = camera.ray(p.x, p.y);
                        let want = scene.trace(o, d);
                        match (got.get(x, y, i, j), want) {
                            (None, None) => {}
                            (Some(g), Some(w)) => {
                                hits += 1;
                                assert!(
                                    g.triangle == w.triangle
                                        || (g.distance - w.distance).abs()
                                            <= 1e-5 * (1.0 + w.distance),
                                    "sample ({x}, {y}, {i}, {j}): triangle {} at {} binned, \
                                     {} at {} traced",
                                    g.triangle,
                                    g.distance,
                                    w.triangle,
                                    w.distance
                                );
                                assert!((g.position - w.position).length() < 1e-4);
                                if g.triangle == w.triangle {
                                    assert_eq!(*g, w);
                                }
                            }
                            (g, w) => panic!("sample ({x}, {y}, {i}, {j}): {g:?} vs {w:?}"),
                        }
                    }
                }
            }
        }
        hits
    }

    fn is_binned(scene: &Scene, camera: &Camera, grid: SampleGrid) -> (bool, usize) {
        match PrimaryVisibility::new(scene, camera, grid).method {
            Method::Binned { everywhere, .. } => (true, everywhere.len()),
            Method::Traced => (false, 0),
        }
    }

    fn grid_for(camera: &Camera, width: u32, height: u32, n: u32) -> SampleGrid {
        SampleGrid {
            width,
            height,
            n,
            scale: Vec2::new(
                camera.width() as f32 / width as f32,
                camera.height() as f32 / height as f32,
            ),
        }
    }

    #[test]
    fn binned_hits_are_the_traced_ones() {
        let mut rng = Rng(0x715);
        let meshes = [
            icosphere(3),
            merge(&[
                icosphere(2),
                cuboid(Vec3::new(0.5, -2.0, -0.5), Vec3::new(3.0, -1.5, 0.5)),
                grid(8, -4.0, 4.0, -4.0, 4.0, -2.5),
            ]),
            soup(&mut rng, 400),
        ];
        for mesh in &meshes {
            let scene = Scene::new(mesh);
            let (lo, hi) = scene.bounds();
            let specs = [
                CameraSpec::default(),
                CameraSpec::Top,
                CameraSpec::Orbit {
                    yaw_deg: 200.0,
                    pitch_deg: -40.0,
                    fov_deg: 70.0,
                },
            ];
            for spec in specs {
                // Framed for the image, and framed at another size (stretched), with and
                // without supersampling.
                for (framed, width, height, n) in [
                    ((48, 36), 48, 36, 1),
                    ((40, 40), 53, 29, 3),
                    ((64, 48), 64, 48, 2),
                ] {
                    let camera = Camera::frame(spec, lo, hi, framed.0, framed.1);
                    let grid = grid_for(&camera, width, height, n);
                    assert_eq!(is_binned(&scene, &camera, grid), (true, 0));
                    let hits = check_against_tracing(&scene, &camera, grid);
                    assert!(hits > 100, "{spec:?}: only {hits} hits");
                }
            }
        }
    }

    #[test]
    fn triangles_behind_the_eye_are_tested_everywhere_or_traced() {
        // Inside a coarse floor, looking along it: the triangles under and behind the eye
        // have a corner behind it, so their projection is unbounded.
        let floor = grid(4, -2.0, 2.0, -2.0, 2.0, 0.0);
        let scene = Scene::new(&floor);
        let spec = CameraSpec::Orbit {
            yaw_deg: 30.0,
            pitch_deg: 25.0,
            fov_deg: 60.0,
        };
        let (lo, hi) = scene.bounds();
        let framed = Camera::frame(spec, lo, hi, 40, 30);
        let inside = framed.zoomed_panned(0.5 * (lo + hi), 4.0, Vec2::ZERO);
        let grid = grid_for(&inside, 40, 30, 2);
        let (binned, everywhere) = is_binned(&scene, &inside, grid);
        assert!(binned && everywhere > 0, "{binned} {everywhere}");
        assert!(check_against_tracing(&scene, &inside, grid) > 1000);
        // Inside a finer sphere, every triangle behind the eye would be tested at every
        // sample: the samples are traced instead.
        let sphere = Scene::new(&icosphere(3));
        let (lo, hi) = sphere.bounds();
        let framed = Camera::frame(CameraSpec::default(), lo, hi, 32, 24);
        let inside = framed.zoomed_panned(Vec3::ZERO, 50.0, Vec2::ZERO);
        let grid = grid_for(&inside, 32, 24, 1);
        assert_eq!(is_binned(&sphere, &inside, grid), (false, 0));
        assert_eq!(check_against_tracing(&sphere, &inside, grid), 32 * 24);
    }

    #[test]
    fn empty_scenes_and_images_have_no_hits() {
        let empty = Scene::new(&crate::mesh::Mesh::default());
        let camera = Camera::frame(CameraSpec::default(), Vec3::ZERO, Vec3::ONE, 8, 8);
        let grid = grid_for(&camera, 8, 8, 2);
        assert_eq!(check_against_tracing(&empty, &camera, grid), 0);
        let sphere = Scene::new(&icosphere(1));
        let zero = SampleGrid {
            width: 0,
            height: 0,
            n: 1,
            scale: Vec2::ONE,
        };
        assert_eq!(is_binned(&sphere, &camera, zero), (false, 0));
    }
}
