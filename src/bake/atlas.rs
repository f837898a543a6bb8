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
                }
            }
        }
    }
    let covered = count.iter().filter(|&&k| k > 0).count();
    let doubled = count.iter().filter(|&&k| k > 1).count();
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
