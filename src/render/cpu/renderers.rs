//! The renderers: each subpixel sample's closest hit through the camera (binned primary
//! visibility), its footprint for noise filtering, lighting, and the images they fill (8-bit
//! sRGB, or masked scalar fields for measurements). Bands of rows run in parallel.

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use super::scene::{Scene, SurfaceHit};
use super::settings::RenderSettings;
use super::visibility::{PrimaryVisibility, SampleGrid};
use crate::colour::{encode_srgb8, srgb_to_linear_vec3};
use crate::field::Field;
use crate::noise::Footprint;
use crate::progress::{NoProgress, Progress};
use crate::render::camera::Camera;

/// The footprint of the sample at camera pixel coordinates `(px, py)` whose ray made `hit`:
/// the rays `step` pixels further along x and along y, met with the hit's plane. A ray
/// (nearly) parallel to the plane gives a footprint far larger than any kernel (the noise
/// filters to its mean there), never a non-finite one.
pub fn ray_footprint(camera: &Camera, px: f32, py: f32, step: Vec2, hit: &SurfaceHit) -> Footprint {
    let ng = hit.geometric_normal;
    let far = (1.0 + hit.distance) * 1e4;
    let offset = |qx: f32, qy: f32, fallback: Vec3| {
        let (o, d) = camera.ray(qx, qy);
        let denominator = d.dot(ng);
        let t = (hit.position - o).dot(ng) / denominator;
        let on_plane = o + d * t;
        let delta = on_plane - hit.position;
        if denominator.abs() > 1e-6 && t > 0.0 && delta.is_finite() && delta.length() < far {
            delta
        } else {
            fallback * far
        }
    };
    let (u, v) = ng.any_orthonormal_pair();
    Footprint {
        dx: offset(px + step.x, py, u),
        dy: offset(px, py + step.y, v),
    }
}

/// Scale from output pixel coordinates to the camera's pixel coordinates (the camera may have
/// been framed for another resolution; its framing is then stretched to the output size).
fn pixel_scale(camera: &Camera, width: u32, height: u32) -> (f32, f32) {
    (
        camera.width() as f32 / width.max(1) as f32,
        camera.height() as f32 / height.max(1) as f32,
    )
}

/// Renders an 8-bit sRGB image.
///
/// For each of the `N × N` subpixel samples of a pixel (sub-cell centres, `N =
/// settings.supersampling`, at least 1), the ray from `camera` is traced; on a hit, `albedo`
/// gives the sRGB albedo in [0, 1], which is linearized and lit with `settings.lighting`; on a
/// miss the background is the sample. Samples are averaged in linear light and encoded to
/// 8-bit sRGB. Bands of rows are rendered in parallel (rayon).
///
/// The image is `settings.width × settings.height`; frame `camera` for the same size (otherwise
/// its framing is stretched). A zero width or height gives an empty image.
pub fn render_rgb<F: Fn(&SurfaceHit) -> Vec3 + Sync>(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    albedo: F,
) -> image::RgbImage {
    render_rgb_with(
        scene,
        camera,
        settings,
        &NoProgress,
        || (),
        |_, hit| albedo(hit),
    )
}

/// [`render_rgb`] with per-worker mutable state and progress: `init` makes a state (e.g. a
/// noise evaluator with its caches) for each rayon work item, and `albedo` gets it with each
/// hit. The state must not change the results (a cache), since how pixels are split among
/// states is unspecified. `progress` gets one stage, `rendering`, counted in rows.
pub fn render_rgb_with<S, I, F>(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    progress: &dyn Progress,
    init: I,
    albedo: F,
) -> image::RgbImage
where
    I: Fn() -> S + Sync,
    F: Fn(&mut S, &SurfaceHit) -> Vec3 + Sync,
{
    let (w, h) = (settings.width, settings.height);
    if w == 0 || h == 0 {
        return image::RgbImage::new(w, h);
    }
    let n = settings.supersampling.clamp(1, 64);
    let inv_samples = 1.0 / (n * n) as f32;
    let (kx, ky) = pixel_scale(camera, w, h);
    let grid = SampleGrid {
        width: w,
        height: h,
        n,
        scale: Vec2::new(kx, ky),
    };
    // One sample's extent in camera pixels: the footprint's ray differentials.
    let step = grid.scale * (1.0 / n as f32);
    let background = srgb_to_linear_vec3(settings.background);
    let lighting = settings.lighting;
    let visibility = PrimaryVisibility::new(scene, camera, grid);
    let rows = visibility.rows_per_band();
    progress.begin("rendering", h as u64);
    let row_len = w as usize * 3;
    let mut buf = vec![0u8; row_len * h as usize];
    buf.par_chunks_mut(row_len * rows as usize)
        .enumerate()
        .for_each_init(&init, |state, (band, pixels)| {
            let y0 = band as u32 * rows;
            for columns in visibility.segments() {
                let hits = visibility.hits(band as u32, columns.clone());
                for (dy, row) in pixels.chunks_exact_mut(row_len).enumerate() {
                    let y = y0 + dy as u32;
                    for x in columns.clone() {
                        let mut sum = Vec3::ZERO;
                        for j in 0..n {
                            for i in 0..n {
                                sum += match hits.get(x, y, i, j) {
                                    Some(&hit) => {
                                        let p = grid.position(x, y, i, j);
                                        let hit = with_footprint(camera, p, step, hit);
                                        let a = albedo(state, &hit);
                                        lighting.shade(srgb_to_linear_vec3(a), hit.normal)
                                    }
                                    None => background,
                                };
                            }
                        }
                        let px = x as usize * 3;
                        row[px..px + 3].copy_from_slice(&encode_srgb8(sum * inv_samples));
                    }
                }
            }
            progress.advance((pixels.len() / row_len) as u64);
        });
    progress.end();
    image::RgbImage::from_raw(w, h, buf).unwrap_or_else(|| image::RgbImage::new(w, h))
}

/// `hit`, seen through camera pixel coordinates `p`, with the footprint of a sample `step`
/// camera pixels wide.
fn with_footprint(camera: &Camera, p: Vec2, step: Vec2, mut hit: SurfaceHit) -> SurfaceHit {
    hit.footprint = ray_footprint(camera, p.x, p.y, step, &hit);
    hit
}

/// Per-pixel values of [`render_scalar`] and which pixels the surface covers.
#[derive(Clone, Debug, PartialEq)]
pub struct MaskedField {
    /// `f(hit)` where the pixel centre's ray hits the surface, 0 elsewhere.
    pub field: Field,
    /// Whether the pixel centre's ray hit the surface, row-major like `field`.
    pub covered: Vec<bool>,
}

impl MaskedField {
    /// The value at pixel `(x, y)`, `None` outside the image or where the surface is not hit.
    pub fn get(&self, x: usize, y: usize) -> Option<f32> {
        if x >= self.field.width || y >= self.field.height {
            return None;
        }
        let i = y * self.field.width + x;
        self.covered[i].then_some(self.field.data[i])
    }

    /// Number of covered pixels.
    pub fn covered_count(&self) -> usize {
        self.covered.iter().filter(|&&c| c).count()
    }

    /// The values of the covered pixels, in row-major order.
    pub fn covered_values(&self) -> impl Iterator<Item = f32> + '_ {
        self.field
            .data
            .iter()
            .zip(&self.covered)
            .filter(|(_, c)| **c)
            .map(|(v, _)| *v)
    }
}

/// Evaluates `f` at the surface point seen through each pixel centre (one ray per pixel, no
/// lighting, no antialiasing): the raw values for measurements. Rows run in parallel. Frame
/// `camera` for `width × height` (otherwise its framing is stretched).
pub fn render_scalar<F: Fn(&SurfaceHit) -> f32 + Sync>(
    scene: &Scene,
    camera: &Camera,
    width: u32,
    height: u32,
    f: F,
) -> MaskedField {
    render_scalar_with(scene, camera, width, height, || (), |_, hit| f(hit))
}

/// [`render_scalar`] with per-worker mutable state made by `init` (see [`render_rgb_with`]).
pub fn render_scalar_with<S, I, F>(
    scene: &Scene,
    camera: &Camera,
    width: u32,
    height: u32,
    init: I,
    f: F,
) -> MaskedField
where
    I: Fn() -> S + Sync,
    F: Fn(&mut S, &SurfaceHit) -> f32 + Sync,
{
    let n = width as usize * height as usize;
    let mut values = vec![0.0f32; n];
    let mut covered = vec![false; n];
    if n > 0 {
        let (kx, ky) = pixel_scale(camera, width, height);
        let grid = SampleGrid {
            width,
            height,
            n: 1,
            scale: Vec2::new(kx, ky),
        };
        let visibility = PrimaryVisibility::new(scene, camera, grid);
        let band_len = width as usize * visibility.rows_per_band() as usize;
        values
            .par_chunks_mut(band_len)
            .zip(covered.par_chunks_mut(band_len))
            .enumerate()
            .for_each_init(&init, |state, (band, (vrows, crows))| {
                let y0 = band as u32 * visibility.rows_per_band();
                for columns in visibility.segments() {
                    let hits = visibility.hits(band as u32, columns.clone());
                    let rows = vrows.chunks_exact_mut(width as usize);
                    for (dy, (vrow, crow)) in
                        rows.zip(crows.chunks_exact_mut(width as usize)).enumerate()
                    {
                        let y = y0 + dy as u32;
                        for x in columns.clone() {
                            if let Some(&hit) = hits.get(x, y, 0, 0) {
                                let p = grid.position(x, y, 0, 0);
                                let hit = with_footprint(camera, p, grid.scale, hit);
                                vrow[x as usize] = f(state, &hit);
                                crow[x as usize] = true;
                            }
                        }
                    }
                }
            });
    }
    MaskedField {
        field: Field {
            width: width as usize,
            height: height as usize,
            data: values,
        },
        covered,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::camera::CameraSpec;
    use crate::render::{Lighting, RenderSettings};

    use super::super::test_meshes::{grid, icosphere};

    #[test]
    fn top_view_scalar_render_sees_world_coordinates() {
        // A plane filling [-2, 2] × [-1, 1]: the Top view at 80 × 40 has 0.05 world units/pixel.
        let mesh = grid(4, -2.0, 2.0, -1.0, 1.0, 0.0);
        let scene = Scene::new(&mesh);
        let (min, max) = scene.bounds();
        let cam = Camera::frame(CameraSpec::Top, min, max, 80, 40);
        let s = cam.pixel_size_world().unwrap();
        assert!((s - 0.05).abs() < 1e-7);
        let img = render_scalar(&scene, &cam, 80, 40, |h| h.position.x + 10.0 * h.position.z);
        assert_eq!(img.covered_count(), 80 * 40);
        for y in 0..40 {
            for x in 0..80 {
                let want = (min.x + (x as f32 + 0.5) * s) + 10.0 * (min.z + (y as f32 + 0.5) * s);
                let got = img.get(x, y).unwrap();
                assert!((got - want).abs() < 1e-4, "({x}, {y}): {got} vs {want}");
            }
        }
        assert_eq!(img.get(80, 0), None);
        // A larger frame: only the plane's footprint is covered.
        let cam = Camera::frame(
            CameraSpec::Top,
            Vec3::new(-4.0, 0.0, -2.0),
            Vec3::new(4.0, 0.0, 2.0),
            80,
            40,
        );
        let img = render_scalar(&scene, &cam, 80, 40, |_| 1.0);
        assert_eq!(img.covered_count(), 40 * 20);
        assert!(img.get(0, 0).is_none() && img.get(40, 20) == Some(1.0));
        assert_eq!(img.covered_values().count(), 800);
    }

    /// 8-bit colours equal up to one level (summation order differs from the expectation).
    fn assert_close(got: [u8; 3], want: [u8; 3]) {
        let ok = got.iter().zip(&want).all(|(a, b)| a.abs_diff(*b) <= 1);
        assert!(ok, "{got:?} vs {want:?}");
    }

    #[test]
    fn rgb_render_lighting_and_antialiased_silhouette() {
        // Plane x ∈ [0, 1.125], z ∈ [0, 1], framed as x ∈ [0, 2] over 8 px: pixel 4 is half
        // covered, pixels 0..4 fully covered, 5..8 background.
        let mesh = grid(1, 0.0, 1.125, 0.0, 2.0, 0.0);
        let scene = Scene::new(&mesh);
        let cam = Camera::frame(CameraSpec::Top, Vec3::ZERO, Vec3::new(2.0, 0.0, 2.0), 8, 8);
        let albedo = Vec3::new(0.91, 0.42, 0.13);
        let bg = Vec3::new(0.2, 0.6, 1.0);
        let settings = RenderSettings {
            width: 8,
            height: 8,
            supersampling: 4,
            background: bg,
            lighting: Lighting::Unlit,
            filter: false,
        };
        assert!(settings.validate().is_ok());
        let img = render_rgb(&scene, &cam, &settings, |_| albedo);
        let a8 = encode_srgb8(srgb_to_linear_vec3(albedo));
        let b8 = encode_srgb8(srgb_to_linear_vec3(bg));
        let half = encode_srgb8(0.5 * (srgb_to_linear_vec3(albedo) + srgb_to_linear_vec3(bg)));
        for y in 0..8 {
            for x in 0..4 {
                assert_close(img.get_pixel(x, y).0, a8);
            }
            assert_close(img.get_pixel(4, y).0, half);
            for x in 5..8 {
                assert_close(img.get_pixel(x, y).0, b8);
            }
        }
        // Lambert: light 60° off the normal gives ambient + (1 - ambient)/2.
        let ambient = 0.2;
        let lit = RenderSettings {
            lighting: Lighting::Lambert {
                direction: Vec3::new(3f32.sqrt(), 1.0, 0.0) * 5.0,
                ambient,
            },
            ..settings
        };
        let img = render_rgb(&scene, &cam, &lit, |_| albedo);
        let want = encode_srgb8(srgb_to_linear_vec3(albedo) * (ambient + (1.0 - ambient) * 0.5));
        assert_close(img.get_pixel(1, 1).0, want);
        // Light from below: ambient only.
        let below = RenderSettings {
            lighting: Lighting::Lambert {
                direction: Vec3::NEG_Y,
                ambient,
            },
            ..settings
        };
        let img = render_rgb(&scene, &cam, &below, |_| albedo);
        assert_eq!(
            img.get_pixel(1, 1).0,
            encode_srgb8(srgb_to_linear_vec3(albedo) * ambient)
        );
        // A camera framed at another resolution is stretched to the image.
        let img = render_rgb(
            &scene,
            &Camera::frame(
                CameraSpec::Top,
                Vec3::ZERO,
                Vec3::new(2.0, 0.0, 2.0),
                16,
                16,
            ),
            &settings,
            |_| albedo,
        );
        assert_close(img.get_pixel(4, 4).0, half);
    }

    #[test]
    fn orbit_render_of_sphere_is_centred_and_antialiased() {
        let mesh = icosphere(3);
        let scene = Scene::new(&mesh);
        let (min, max) = scene.bounds();
        let spec = CameraSpec::Orbit {
            yaw_deg: 20.0,
            pitch_deg: 30.0,
            fov_deg: 30.0,
        };
        let cam = Camera::frame(spec, min, max, 64, 48);
        let img = render_scalar(&scene, &cam, 64, 48, |h| h.normal.dot(h.view_dir));
        // Whole sphere inside the image: the border is uncovered, the centre covered and the
        // shading normal faces the viewer there.
        for x in 0..64 {
            assert!(img.get(x, 0).is_none() && img.get(x, 47).is_none());
        }
        for y in 0..48 {
            assert!(img.get(0, y).is_none() && img.get(63, y).is_none());
        }
        assert!(img.get(32, 24).unwrap() > 0.99);
        assert!(img.covered_values().all(|v| v > -0.05));
        let settings = RenderSettings {
            width: 64,
            height: 48,
            supersampling: 3,
            ..Default::default()
        };
        let rgb = render_rgb(&scene, &cam, &settings, |_| Vec3::splat(0.5));
        assert_eq!(rgb.dimensions(), (64, 48));
        let bg = encode_srgb8(srgb_to_linear_vec3(settings.background));
        assert_eq!(rgb.get_pixel(0, 0).0, bg);
        assert_ne!(rgb.get_pixel(32, 24).0, bg);
    }

    #[test]
    fn stateful_renderers_match_stateless_ones() {
        let mesh = icosphere(2);
        let scene = Scene::new(&mesh);
        let (min, max) = scene.bounds();
        let cam = Camera::frame(CameraSpec::default(), min, max, 40, 30);
        let settings = RenderSettings {
            width: 40,
            height: 30,
            supersampling: 2,
            ..Default::default()
        };
        let colour = |h: &SurfaceHit| 0.5 * (h.normal + Vec3::ONE);
        let plain = render_rgb(&scene, &cam, &settings, colour);
        let calls = std::sync::atomic::AtomicUsize::new(0);
        let with = render_rgb_with(
            &scene,
            &cam,
            &settings,
            &NoProgress,
            || 0u64,
            |count, h| {
                *count += 1;
                calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                colour(h)
            },
        );
        assert_eq!(plain, with);
        assert!(calls.into_inner() > 0);
        let a = render_scalar(&scene, &cam, 40, 30, |h| h.position.y);
        let b = render_scalar_with(&scene, &cam, 40, 30, Vec::<f32>::new, |v, h| {
            v.push(h.position.y);
            h.position.y
        });
        assert_eq!(a, b);
    }
}
