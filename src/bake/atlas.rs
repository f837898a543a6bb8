//! The UV layout a texture is baked into: the mesh's own texture coordinates when they are
//! a valid layout (inside `[0, 1]`, no two triangles on the same texels), otherwise an
//! automatic atlas from `uvunwrap` (pure Rust, in the spirit of xatlas: charts grown within a
//! normal cone, flattened by LSCM, split where they would flip, overlap or stretch, then
//! packed by shape with padding). `xatlas-rs` was the first choice; its prebuilt bindings
//! carry MSVC-mangled symbols and do not link on Linux, and its bindgen path needs
//! libclang, so the C++ library is out of reach here.

use glam::Vec2;

use crate::error::{Error, Result};
use crate::mesh::Mesh;

/// When to generate an atlas.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AtlasPolicy {
    /// Use the mesh's UVs when they are a valid layout, else generate one.
    #[default]
    Auto,
    /// Always generate one.
    Always,
    /// Never: a mesh without a valid layout is refused.
    Never,
}

/// Empty texels around each generated chart (charts are twice this apart, before the
/// gutters are filled).
pub const CHART_PADDING: u32 = 4;

/// A UV layout over a mesh: per vertex of the (possibly re-indexed) mesh, texture
/// coordinates in the crate's `v`-up convention.
pub struct Layout {
    /// Texture coordinates, one per layout vertex.
    pub uvs: Vec<Vec2>,
    /// The triangles (same order as the mesh's), indexing the layout vertices.
    pub triangles: Vec<[u32; 3]>,
    /// The mesh vertex each layout vertex copies (seam vertices are duplicated).
    pub xref: Vec<u32>,
    /// Whether the layout was generated (with its chart count).
    pub generated: Option<u32>,
}

impl Layout {
    /// The mesh's own UVs.
    fn own(mesh: &Mesh, uvs: &[Vec2]) -> Layout {
        Layout {
            uvs: uvs.to_vec(),
            triangles: mesh.triangles.clone(),
            xref: (0..mesh.positions.len() as u32).collect(),
            generated: None,
        }
    }
}

/// Side of the coverage raster [`is_valid_layout`] checks overlaps on.
const CHECK_SIDE: usize = 256;

/// Whether `uvs` are a layout a texture can be baked into: finite, inside `[0, 1]`, and no
/// texel centre of a 256^2 raster inside two triangles (beyond 0.5 % of the covered ones:
/// triangles that share an edge may both claim a texel centre on it).
pub fn is_valid_layout(mesh: &Mesh, uvs: &[Vec2]) -> bool {
    if uvs.len() != mesh.positions.len()
        || uvs
            .iter()
            .any(|uv| !uv.is_finite() || uv.min_element() < 0.0 || uv.max_element() > 1.0)
    {
        return false;
    }
    let n = CHECK_SIDE;
    let mut count = vec![0u8; n * n];
    let mut doubled = 0;
    for tri in &mesh.triangles {
        let [a, b, c] = tri.map(|i| uvs[i as usize] * n as f32);
        let d = (b - a).perp_dot(c - a);
        if d.abs() < 1e-12 {
            continue;
        }
        let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
        for y in (lo.y.floor().max(0.0) as usize)..(hi.y.ceil().min(n as f32) as usize) {
            for x in (lo.x.floor().max(0.0) as usize)..(hi.x.ceil().min(n as f32) as usize) {
                let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let w1 = (p - a).perp_dot(c - a) / d;
                let w2 = (b - a).perp_dot(p - a) / d;
                // Strictly inside, so that shared edges are not counted twice.
                if w1 > 1e-4 && w2 > 1e-4 && 1.0 - w1 - w2 > 1e-4 {
                    let k = &mut count[y * n + x];
                    *k = k.saturating_add(1);
                    if *k == 2 {
                        doubled += 1;
                        // More than the whole raster allows: no need to cover the rest
                        // (10^5 stacked copies of a [0, 1] square would take minutes).
                        if doubled * 200 > n * n {
                            return false;
                        }
                    }
                }
            }
        }
    }
    let covered = count.iter().filter(|&&k| k > 0).count();
    covered > 0 && doubled * 200 <= covered
}

/// The layout for a `side x side` texture of `mesh` under `policy`.
pub fn layout(mesh: &Mesh, side: u32, policy: AtlasPolicy) -> Result<Layout> {
    let own = mesh
        .uvs
        .as_deref()
        .filter(|uvs| policy != AtlasPolicy::Always && is_valid_layout(mesh, uvs));
    match (own, policy) {
        (Some(uvs), _) => Ok(Layout::own(mesh, uvs)),
        (None, AtlasPolicy::Never) => Err(Error::param(match mesh.uvs {
            Some(_) => {
                "its texture coordinates overlap or leave [0, 1], and the atlas is turned off"
            }
            None => "it has no texture coordinates, and the atlas is turned off",
        })),
        (None, _) => generate(mesh, side),
    }
}

/// An automatic atlas for a `side x side` page.
pub fn generate(mesh: &Mesh, side: u32) -> Result<Layout> {
    if side <= 2 * CHART_PADDING + 8 {
        return Err(Error::param(format!(
            "a {side}x{side} texture is too small for an atlas (charts are {CHART_PADDING} texels apart)"
        )));
    }
    // Every unconnected piece is a chart of its own, and the smallest chart takes a texel
    // and its padding: refuse at once what cannot fit, rather than after the packing.
    let pieces = connected_pieces(mesh);
    let footprint = u64::from(2 * CHART_PADDING + 1).pow(2);
    if pieces as u64 * footprint > u64::from(side) * u64::from(side) {
        let needed = ((pieces as f64 * footprint as f64).sqrt().ceil() as u32).next_power_of_two();
        return Err(Error::param(format!(
            "the automatic atlas cannot fit {side}x{side}: the mesh has {pieces} unconnected \
             pieces, each a chart of at least {d}x{d} texels with its padding; use --texture \
             {needed} or more, or give the mesh texture coordinates that do not overlap",
            d = 2 * CHART_PADDING + 1,
        )));
    }
    let positions: Vec<[f32; 3]> = mesh.positions.iter().map(|p| p.to_array()).collect();
    let indices: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
    let input = uvunwrap::MeshInput::new(&positions, &indices);
    let options = uvunwrap::Options {
        density: uvunwrap::Density::Auto { page_size: side },
        padding: CHART_PADDING,
        ..Default::default()
    };
    let atlas = uvunwrap::generate(&[input], &options)
        .map_err(|e| Error::param(format!("the automatic atlas failed: {e}")))?;
    if atlas.page_count != 1 {
        return Err(Error::param(format!(
            "the automatic atlas needs {} pages of {side}x{side}: use a larger texture",
            atlas.page_count
        )));
    }
    let out = atlas
        .meshes
        .into_iter()
        .next()
        .ok_or_else(|| Error::param("the automatic atlas returned no mesh"))?;
    // Page coordinates (v down over `height` rows of a `width`-wide page) to the crate's
    // v-up coordinates of a square `side` texture whose top rows hold the page.
    let (sx, sy) = (
        atlas.width as f32 / side as f32,
        atlas.height as f32 / side as f32,
    );
    let uvs = out
        .vertices
        .iter()
        .map(|v| Vec2::new(v.uv[0] * sx, 1.0 - v.uv[1] * sy))
        .collect();
    let xref = out.vertices.iter().map(|v| v.xref).collect();
    let triangles = out
        .indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .collect::<Vec<_>>();
    if triangles.len() != mesh.triangles.len() {
        return Err(Error::param(
            "the automatic atlas changed the triangle count",
        ));
    }
    Ok(Layout {
        uvs,
        triangles,
        xref,
        generated: Some(atlas.chart_count),
    })
}

/// The number of pieces of `mesh` that share no vertex (each needs a chart of its own).
fn connected_pieces(mesh: &Mesh) -> usize {
    let mut parent: Vec<u32> = (0..mesh.positions.len() as u32).collect();
    fn root(parent: &mut [u32], mut v: u32) -> u32 {
        while parent[v as usize] != v {
            let up = parent[parent[v as usize] as usize];
            parent[v as usize] = up;
            v = up;
        }
        v
    }
    let mut used = vec![false; parent.len()];
    for triangle in &mesh.triangles {
        let [a, b, c] = triangle.map(|v| v.min((parent.len() as u32).saturating_sub(1)));
        for v in [a, b, c] {
            used[v as usize] = true;
        }
        let ra = root(&mut parent, a);
        for v in [b, c] {
            let rv = root(&mut parent, v);
            parent[rv as usize] = ra;
        }
    }
    (0..parent.len() as u32)
        .filter(|&v| used[v as usize] && root(&mut parent, v) == v)
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two quads that share no vertex are two pieces, and an atlas of more pieces than a
    /// texture holds charts is refused before the packing.
    #[test]
    fn unconnected_pieces_are_counted_and_too_many_refused() {
        let quad = |x: f32| [(x, 0.0), (x + 1.0, 0.0), (x + 1.0, 1.0), (x, 1.0)];
        let mut mesh = Mesh::default();
        for (k, x) in [0.0, 2.0].into_iter().enumerate() {
            mesh.positions
                .extend(quad(x).map(|(x, y)| glam::Vec3::new(x, y, 0.0)));
            let o = 4 * k as u32;
            mesh.triangles
                .extend([[o, o + 1, o + 2], [o, o + 2, o + 3]]);
        }
        assert_eq!(connected_pieces(&mesh), 2);
        let pieces = 500;
        let mut many = Mesh::default();
        for k in 0..pieces {
            many.positions
                .extend(quad(2.0 * k as f32).map(|(x, y)| glam::Vec3::new(x, y, 0.0)));
            let o = 4 * k as u32;
            many.triangles
                .extend([[o, o + 1, o + 2], [o, o + 2, o + 3]]);
        }
        many.normals = vec![glam::Vec3::Z; many.positions.len()];
        let error = generate(&many, 128)
            .err()
            .expect("500 charts do not fit 128^2")
            .to_string();
        assert!(
            error.contains("500 unconnected pieces") && error.contains("--texture 256"),
            "{error}"
        );
    }
}
