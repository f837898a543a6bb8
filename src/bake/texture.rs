//! The noise baked into a texture in the mesh's UV layout, on the CPU: every texel centre
//! inside a triangle of the UV layout is a surface point, shaded by the CPU reference
//! ([`ShadedMesh::unit_value`], normalized by the interpolated vertex contrast, then the
//! LUT), the texels within a texel of a triangle take the noise extrapolated just past its
//! edge (so bilinear filtering across a seam reads the surface, not a guess), and the rest
//! of the image is filled with the nearest shaded texel, so no mip level ever averages in
//! a background colour.
//!
//! `shaders/texture.wgsl` (hosted by `gpu/render/texture.rs`) is the GPU twin.

use std::collections::VecDeque;

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use super::atlas::Layout;
use crate::error::{Error, Result};
use crate::lut::Lut;
use crate::noise::Footprint;
use crate::render::SurfaceHit;
use crate::shading::{Normalization, ShadedMesh, ToneParams, lut_coordinate};

/// How far outside a triangle (in texels) a texel still takes that triangle's extrapolated
/// noise.
const BORDER_TEXELS: f32 = 1.5;

/// Where each texel's value comes from.
#[derive(Clone, Copy)]
struct Texel {
    triangle: u32,
    barycentric: Vec3,
    /// 0 for a texel centre inside the triangle, else its distance outside, in texels.
    outside: f32,
}

/// What a baked texture holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TextureContent {
    /// The normalized noise through the LUT, sRGB (8-bit RGB PNG).
    #[default]
    Lut,
    /// The normalized noise's LUT coordinate `clamp(0.5 + target_contrast n, 0, 1)` as
    /// 16-bit gray, for an artist's own ramp.
    UnitGray16,
}

/// A baked texture: `size x size` sRGB texels, row 0 at the top of the image (the crate's
/// `v = 1`: its texture coordinates are `v`-up, glTF's are `v`-down with the same image),
/// and which of them lie inside the UV layout.
pub struct BakedTexture {
    pub size: u32,
    /// The colours (for [`TextureContent::UnitGray16`], its 16-bit values in 8 bits).
    pub rgb: Vec<[u8; 3]>,
    /// [`TextureContent::UnitGray16`]: the LUT coordinate `0.5 + C n` of the unit noise in
    /// 16 bits (what the file holds then).
    pub gray16: Option<Vec<u16>>,
    /// Texel centres inside a triangle (the rest are border or dilated gutter texels).
    pub inside: Vec<bool>,
}

impl BakedTexture {
    /// The colour at `uv` (the crate's `v`-up coordinates; sRGB in [0, 1]), bilinear
    /// between texel centres, clamped at the borders (the glTF sampler the baked file
    /// declares, without mipmaps).
    pub fn sample(&self, uv: Vec2) -> Vec3 {
        let n = self.size as usize;
        let p = texel_position(uv, self.size) - 0.5;
        let (x0, y0) = (p.x.floor(), p.y.floor());
        let (fx, fy) = (p.x - x0, p.y - y0);
        let at = |x: f32, y: f32| {
            let x = (x.max(0.0) as usize).min(n - 1);
            let y = (y.max(0.0) as usize).min(n - 1);
            Vec3::from_array(self.rgb[y * n + x].map(|c| c as f32 / 255.0))
        };
        let top = at(x0, y0).lerp(at(x0 + 1.0, y0), fx);
        let bottom = at(x0, y0 + 1.0).lerp(at(x0 + 1.0, y0 + 1.0), fx);
        top.lerp(bottom, fy)
    }

    /// The texture as an image.
    pub fn to_image(&self) -> image::RgbImage {
        let bytes: Vec<u8> = self.rgb.iter().flatten().copied().collect();
        image::RgbImage::from_raw(self.size, self.size, bytes).unwrap_or_default()
    }

    /// The image the file holds: 8-bit RGB, or 16-bit gray.
    pub fn to_file_image(&self) -> image::DynamicImage {
        match &self.gray16 {
            Some(gray) => image::ImageBuffer::<image::Luma<u16>, _>::from_raw(
                self.size,
                self.size,
                gray.clone(),
            )
            .map(image::DynamicImage::ImageLuma16)
            .unwrap_or_default(),
            None => image::DynamicImage::ImageRgb8(self.to_image()),
        }
    }

    /// A square RGB image as a texture (every texel counted as inside).
    pub fn from_image(image: &image::RgbImage) -> Option<BakedTexture> {
        (image.width() == image.height() && image.width() > 0).then(|| BakedTexture {
            size: image.width(),
            rgb: image.pixels().map(|p| p.0).collect(),
            gray16: None,
            inside: vec![true; image.len() / 3],
        })
    }
}

/// Where `uv` (the crate's `v`-up coordinates) falls in a `size x size` image, in texels
/// from its top-left corner.
pub fn texel_position(uv: Vec2, size: u32) -> Vec2 {
    Vec2::new(uv.x, 1.0 - uv.y) * size as f32
}

/// Barycentric coordinates of `p` in the triangle `a b c` (`None` when it is degenerate).
fn barycentric(p: Vec2, a: Vec2, b: Vec2, c: Vec2) -> Option<Vec3> {
    let (v0, v1, v2) = (b - a, c - a, p - a);
    let d = v0.perp_dot(v1);
    if d.abs() < 1e-12 {
        return None;
    }
    let y = v2.perp_dot(v1) / d;
    let z = v0.perp_dot(v2) / d;
    Some(Vec3::new(1.0 - y - z, y, z))
}

/// The point of the triangle nearest to `p` as barycentric coordinates, and the distance.
fn nearest_on_triangle(p: Vec2, corners: [Vec2; 3], inside: Vec3) -> (Vec3, f32) {
    if inside.min_element() >= 0.0 {
        return (inside, 0.0);
    }
    let mut best = (inside, f32::INFINITY);
    for i in 0..3 {
        let (a, b) = (corners[i], corners[(i + 1) % 3]);
        let ab = b - a;
        let t = ((p - a).dot(ab) / ab.length_squared().max(1e-20)).clamp(0.0, 1.0);
        let q = a + t * ab;
        let d = (p - q).length();
        if d < best.1 {
            let mut w = Vec3::ZERO;
            w[i] = 1.0 - t;
            w[(i + 1) % 3] = t;
            best = (w, d);
        }
    }
    best
}

/// Bakes the noise of `shaded` (normalized by its vertex contrast, which must be
/// computed) through `lut` with `tone` into a `size x size` texture of `layout` (whose
/// triangles are the mesh's, in the same order).
pub fn bake(
    shaded: &ShadedMesh,
    layout: &Layout,
    size: u32,
    lut: &Lut,
    tone: &ToneParams,
) -> Result<BakedTexture> {
    let look = TexelLook {
        lut,
        tone,
        content: TextureContent::Lut,
        filter: false,
    };
    bake_over(shaded, layout, size, &look, None)
}

/// How [`bake_over`] shades a texel.
#[derive(Clone, Copy, Debug)]
pub struct TexelLook<'a> {
    pub lut: &'a Lut,
    pub tone: &'a ToneParams,
    pub content: TextureContent,
    /// Filter the noise by the texel's footprint on the surface (the UV layout's Jacobian),
    /// the LUT blurred by what the filter removed (`RenderSettings::filter`).
    pub filter: bool,
}

/// The footprint of one texel of a `size`-texel texture on the triangle `positions` laid out
/// at texel positions `corners`: the world offsets of one texel along x and y (zero for a
/// degenerate layout: no filter there).
fn texel_footprint(positions: [Vec3; 3], corners: [Vec2; 3]) -> Footprint {
    let (t1, t2) = (corners[1] - corners[0], corners[2] - corners[0]);
    let det = t1.perp_dot(t2);
    if det.is_nan() || det.abs() <= 1e-12 {
        return Footprint::default();
    }
    let (e1, e2) = (positions[1] - positions[0], positions[2] - positions[0]);
    // d(position) = E T^-1 d(texel), T^-1 = [t2.y, -t2.x; -t1.y, t1.x] / det.
    let footprint = Footprint {
        dx: (e1 * t2.y - e2 * t1.y) / det,
        dy: (e2 * t1.x - e1 * t2.x) / det,
    };
    if footprint.dx.is_finite() && footprint.dy.is_finite() {
        footprint
    } else {
        Footprint::default()
    }
}

/// [`bake`] around texels shaded elsewhere: where `given` (row-major, `size^2`) holds a
/// colour, it is kept (the GPU's texture-space rasterization shades the texel centres
/// inside triangles); the border texels it leaves are shaded here, then the gutters are
/// filled.
pub fn bake_over(
    shaded: &ShadedMesh,
    layout: &Layout,
    size: u32,
    look: &TexelLook<'_>,
    given: Option<&[Option<[u8; 3]>]>,
) -> Result<BakedTexture> {
    let TexelLook {
        lut,
        tone,
        content,
        filter,
    } = *look;
    let mesh = &shaded.mesh;
    if layout.triangles.len() != mesh.triangles.len()
        || layout
            .triangles
            .iter()
            .flatten()
            .any(|&i| i as usize >= layout.uvs.len())
    {
        return Err(Error::param(format!(
            "a layout of {} triangles over {} texture coordinates for a mesh of {} triangles",
            layout.triangles.len(),
            layout.uvs.len(),
            mesh.triangles.len()
        )));
    }
    if shaded.vertex_contrast.is_none() {
        return Err(Error::param(
            "the vertex contrast must be computed before baking",
        ));
    }
    let n = size as usize;
    let texels = n * n;
    crate::budget::check("the baked texture", texels as u64 * 40, Vec::new)?;
    if given.is_some_and(|g| g.len() != texels) {
        return Err(Error::param(
            "the given texels do not match the texture size",
        ));
    }
    let mut map: Vec<Option<Texel>> = vec![None; texels];
    let scale = size as f32;
    for (t, tri) in layout.triangles.iter().enumerate() {
        let corners = tri.map(|i| texel_position(layout.uvs[i as usize], size));
        let (lo, hi) = (
            corners[0].min(corners[1]).min(corners[2]) - BORDER_TEXELS,
            corners[0].max(corners[1]).max(corners[2]) + BORDER_TEXELS,
        );
        if !(lo.is_finite() && hi.is_finite()) {
            continue;
        }
        let x0 = (lo.x.floor().max(0.0)) as usize;
        let y0 = (lo.y.floor().max(0.0)) as usize;
        let x1 = (hi.x.ceil().min(scale)) as usize;
        let y1 = (hi.y.ceil().min(scale)) as usize;
        for y in y0..y1 {
            for x in x0..x1 {
                let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let Some(w) = barycentric(p, corners[0], corners[1], corners[2]) else {
                    continue;
                };
                let (w, outside) = nearest_on_triangle(p, corners, w);
                if outside > BORDER_TEXELS {
                    continue;
                }
                let slot = &mut map[y * n + x];
                // Inside beats border; nearer border beats farther.
                if slot.is_none_or(|s| outside < s.outside) {
                    *slot = Some(Texel {
                        triangle: t as u32,
                        barycentric: w,
                        outside,
                    });
                }
            }
        }
    }
    let normals = &mesh.normals;
    let footprints: Vec<Footprint> = layout
        .triangles
        .iter()
        .zip(&mesh.triangles)
        .map(|(tri, corners)| {
            let texels = tri.map(|i| texel_position(layout.uvs[i as usize], size));
            texel_footprint(corners.map(|v| mesh.positions[v as usize]), texels)
        })
        .collect();
    let stack = filter.then(|| lut.blur_stack());
    // Per texel: the LUT coordinate (16 bits) or the colour.
    let values: Vec<Option<([u8; 3], u16)>> = map
        .par_chunks(n)
        .enumerate()
        .flat_map_iter(|(y, row)| {
            let mut evaluator = shaded.evaluators();
            row.iter()
                .enumerate()
                .map(move |(x, texel)| (y * n + x, texel))
                .map(|(i, texel)| {
                    if let Some(colour) = given.and_then(|g| g[i]) {
                        return Some((colour, 0));
                    }
                    let texel = texel.as_ref()?;
                    let vertices = mesh.triangles[texel.triangle as usize];
                    let [a, b, c] = vertices.map(|i| i as usize);
                    let w = texel.barycentric;
                    let position =
                        w.x * mesh.positions[a] + w.y * mesh.positions[b] + w.z * mesh.positions[c];
                    let geometric = (mesh.positions[b] - mesh.positions[a])
                        .cross(mesh.positions[c] - mesh.positions[a])
                        .normalize_or(Vec3::Y);
                    let normal = (w.x * normals[a] + w.y * normals[b] + w.z * normals[c])
                        .normalize_or(geometric);
                    let hit = SurfaceHit {
                        position,
                        normal,
                        geometric_normal: if geometric.dot(normal) < 0.0 {
                            -geometric
                        } else {
                            geometric
                        },
                        triangle: texel.triangle,
                        vertices,
                        barycentric: w,
                        view_dir: normal,
                        distance: 0.0,
                        footprint: footprints[texel.triangle as usize],
                    };
                    let (unit, lost) = match filter {
                        true => shaded.filtered_unit_value(
                            &mut evaluator,
                            &hit,
                            Normalization::Vertex,
                            tone,
                        ),
                        false => (
                            shaded.unit_value(&mut evaluator, &hit, Normalization::Vertex, tone),
                            0.0,
                        ),
                    };
                    let coordinate = lut_coordinate(unit, tone.target_contrast);
                    let colour = match (content, &stack) {
                        (TextureContent::Lut, Some(stack)) => {
                            stack.sample(coordinate, tone.target_contrast * lost.sqrt())
                        }
                        (TextureContent::Lut, None) => lut.sample(coordinate),
                        (TextureContent::UnitGray16, _) => Vec3::splat(coordinate),
                    };
                    Some((
                        colour
                            .to_array()
                            .map(|c| (c * 255.0).round().clamp(0.0, 255.0) as u8),
                        (coordinate * 65535.0).round() as u16,
                    ))
                })
                .collect::<Vec<_>>()
        })
        .collect();
    let inside = map
        .iter()
        .map(|t| t.is_some_and(|t| t.outside == 0.0))
        .collect();
    let filled = dilate(values, n);
    Ok(BakedTexture {
        size,
        rgb: filled.iter().map(|v| v.0).collect(),
        gray16: (content == TextureContent::UnitGray16)
            .then(|| filled.iter().map(|v| v.1).collect()),
        inside,
    })
}

/// Fills every empty texel with the value of the nearest filled one (4-neighbour
/// breadth-first search from all filled texels at once): gutters across every seam, and no
/// background anywhere for any mip level to average in. An image with nothing filled stays
/// black.
fn dilate<T: Copy + Default>(values: Vec<Option<T>>, n: usize) -> Vec<T> {
    let mut out: Vec<T> = values.iter().map(|v| v.unwrap_or_default()).collect();
    let mut filled: Vec<bool> = values.iter().map(Option::is_some).collect();
    let mut queue: VecDeque<usize> = (0..values.len()).filter(|&i| filled[i]).collect();
    while let Some(i) = queue.pop_front() {
        let (x, y) = (i % n, i / n);
        let mut visit = |j: usize| {
            if !filled[j] {
                filled[j] = true;
                out[j] = out[i];
                queue.push_back(j);
            }
        };
        if x > 0 {
            visit(i - 1);
        }
        if x + 1 < n {
            visit(i + 1);
        }
        if y > 0 {
            visit(i - n);
        }
        if y + 1 < n {
            visit(i + n);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dilation_fills_everything_from_the_nearest_texel() {
        let n = 8;
        let mut values = vec![None; n * n];
        values[0] = Some([10, 0, 0]);
        values[n * n - 1] = Some([0, 0, 200]);
        let out = dilate(values, n);
        assert_eq!(out[1], [10, 0, 0]);
        assert_eq!(out[n * n - 2], [0, 0, 200]);
        assert!(out.iter().all(|p| *p == [10, 0, 0] || *p == [0, 0, 200]));
    }

    #[test]
    fn nearest_points_on_a_triangle() {
        let corners = [Vec2::ZERO, Vec2::new(4.0, 0.0), Vec2::new(0.0, 4.0)];
        let p = Vec2::new(2.0, -1.0);
        let w = barycentric(p, corners[0], corners[1], corners[2]).unwrap();
        let (q, d) = nearest_on_triangle(p, corners, w);
        assert!((d - 1.0).abs() < 1e-6);
        assert!((q - Vec3::new(0.5, 0.5, 0.0)).length() < 1e-6);
    }
}
