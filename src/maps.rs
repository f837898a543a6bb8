//! Authoring maps on meshes: a scalar per vertex from one of the mesh's vertex attributes
//! or from a grayscale texture read through its UVs. The contrast map (the seed's
//! controlled variance, Fig. 4 middle and 16a) multiplies the normalized noise before the
//! LUT: where the map is 0.5 the noise has half the contrast, everywhere alike, because the
//! noise it multiplies has unit variance everywhere.
//!
//! The orientation map (the seed's Fig. 12 on a surface) turns the tangent field that
//! orients tangent-frame spectra: by an angle from a scalar map, or to a direction from a
//! 3-component attribute. The contrast estimator sees the turned field (its samples
//! interpolate the same per-vertex tangents the renderer does), so normalization stays right
//! where the orientation varies.
//!
//! The frequency map scales the spectrum's frequencies per vertex (finer or coarser
//! stripes), between the two scales of its range. The kernels keep their envelope, so the
//! spectrum's lobes move while keeping their width: the contrast oscillations the window
//! averages away keep their scale (it is the lobes' width, not their position), and the
//! estimator's samples carry the same interpolated scale as the rendered noise.
//!
//! Maps are resolved per vertex, after subdivision (edges of at most `L / 2`), and
//! interpolated across triangles like the contrast: detail finer than the stationarity
//! scale is not kept, which is what a contrast map is for.

use std::path::Path;
use std::sync::Arc;

use glam::{Vec2, Vec3};

use crate::error::{Error, Result};
use crate::field::Field;
use crate::mesh::TangentField;
use crate::mesh::{Mesh, VertexAttribute};
use crate::noise::SurfacePoint;

/// Where a per-vertex map comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum VertexMap {
    /// A vertex attribute of the mesh (`COLOR_0`, `_MASK`, ...): a scalar's value, or a
    /// colour's luminance (Rec. 709 weights of its linear RGB, as glTF stores colours).
    Attribute(String),
    /// A grayscale image (its stored values in [0, 1], 8 or 16 bits), sampled bilinearly
    /// at the vertices' UVs with repeat wrapping (glTF's default sampler), `v` up.
    Texture {
        /// What names it in messages (its file).
        name: String,
        image: Arc<Field>,
    },
}

impl VertexMap {
    /// A map from its command-line form: `attribute:NAME` or an image file's path.
    pub fn parse(spec: &str) -> Result<VertexMap> {
        match named(spec, "attribute:", "COLOR_0")? {
            Some(name) => Ok(VertexMap::Attribute(name)),
            None => {
                let path = Path::new(spec);
                Ok(VertexMap::Texture {
                    name: spec.to_string(),
                    image: Arc::new(crate::image_io::read_gray(path)?),
                })
            }
        }
    }

    /// Whether `mesh` provides what the map reads (the attribute, scalar or colour, with
    /// finite values; or texture coordinates), without computing it: the early check before
    /// subdivision. Fails naming the map.
    pub fn check(&self, mesh: &Mesh) -> Result<()> {
        match self {
            VertexMap::Attribute(name) => {
                let attribute = find_attribute(mesh, "map", name)?;
                if !matches!(attribute.components, 1 | 3 | 4) {
                    return Err(Error::param(format!(
                        "the map attribute {name} has {} components: use a scalar or a colour",
                        attribute.components
                    )));
                }
                finite(attribute, "map")
            }
            VertexMap::Texture { name, .. } => match mesh.uvs {
                Some(_) => Ok(()),
                None => Err(Error::param(format!(
                    "the map {name} is a texture, but the mesh has no texture coordinates"
                ))),
            },
        }
    }

    /// The map's value at every vertex of `mesh`: finite, not negative (negative values
    /// clamp to 0). Fails, naming the map, when the mesh lacks the attribute or the UVs.
    pub fn resolve(&self, mesh: &Mesh) -> Result<Vec<f32>> {
        self.check(mesh)?;
        let values: Vec<f32> = match self {
            VertexMap::Attribute(name) => {
                let attribute = find_attribute(mesh, "map", name)?;
                if attribute.components == 1 {
                    attribute.values.clone()
                } else {
                    // In f64: the luminance of colours near f32::MAX is finite there.
                    let luminance = |c: &[f32]| {
                        0.2126 * f64::from(c[0])
                            + 0.7152 * f64::from(c[1])
                            + 0.0722 * f64::from(c[2])
                    };
                    (0..mesh.positions.len())
                        .map(|i| luminance(attribute.get(i)) as f32)
                        .collect()
                }
            }
            VertexMap::Texture { image, .. } => {
                let uvs = mesh.uvs.as_deref().unwrap_or_default();
                uvs.iter().map(|&uv| sample_repeat(image, uv)).collect()
            }
        };
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            let why = match v.is_nan() {
                true => "non-finite values (NaN)",
                // Finite in the file, but a colour's luminance is past f32's range.
                false => "values too large (a luminance past f32's 3.4e38)",
            };
            return Err(Error::param(format!("the map {self} has {why}")));
        }
        Ok(values.into_iter().map(|v| v.max(0.0)).collect())
    }
}

/// Where the orientation of tangent-frame spectra comes from, per vertex.
#[derive(Clone, Debug, PartialEq)]
pub enum OrientationMap {
    /// A scalar map whose value `v` turns the tangent field by `v` half turns (180 degrees)
    /// about the normal: a Gabor noise's spectrum is point-symmetric, so its orientations
    /// repeat every half turn and `[0, 1]` covers them all.
    Angle(VertexMap),
    /// A 3-component vertex attribute read as a direction in the mesh's frame, projected
    /// onto each tangent plane (a painted or computed direction field).
    Direction(String),
}

impl OrientationMap {
    /// A map from its command-line form: `direction:NAME`, or a scalar map as
    /// [`VertexMap::parse`] reads it (`attribute:NAME` or an image file).
    pub fn parse(spec: &str) -> Result<OrientationMap> {
        match named(spec, "direction:", "_FLOW")? {
            Some(name) => Ok(OrientationMap::Direction(name)),
            None => VertexMap::parse(spec).map(OrientationMap::Angle),
        }
    }

    /// Whether `mesh` provides what the map reads, without computing it (see
    /// [`VertexMap::check`]).
    pub fn check(&self, mesh: &Mesh) -> Result<()> {
        match self {
            OrientationMap::Angle(map) => map.check(mesh),
            OrientationMap::Direction(name) => direction_attribute(mesh, name).map(|_| ()),
        }
    }

    /// The tangent direction at every vertex of `mesh`: `base` turned by the map's angle, or
    /// the map's direction. Fails, naming the map, when the mesh lacks what it reads; a
    /// direction that vanishes or lies along the normal falls back to `base` there.
    pub fn resolve(&self, mesh: &Mesh, base: &TangentField) -> Result<Vec<Vec3>> {
        let point = |i: usize, direction: Vec3| {
            SurfacePoint::with_projected_tangent(mesh.positions[i], mesh.normals[i], direction)
        };
        match self {
            OrientationMap::Angle(map) => {
                let turns = map.resolve(mesh)?;
                Ok(turns
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| {
                        let p = point(i, base.at_vertex(i));
                        let (sin, cos) = (std::f32::consts::PI * v).sin_cos();
                        p.tangent * cos + p.bitangent() * sin
                    })
                    .collect())
            }
            OrientationMap::Direction(name) => {
                let attribute = direction_attribute(mesh, name)?;
                let mut vanishing = 0;
                let directions: Vec<Vec3> = (0..mesh.positions.len())
                    .map(|i| {
                        // In f64: components near f32::MAX are a direction too.
                        let d = Vec3::from_slice(&attribute.get(i)[..3]).as_dvec3();
                        let n = mesh.normals[i].as_dvec3();
                        let along = d - n * n.dot(d);
                        if along.length_squared() > 1e-12 * d.length_squared().max(1e-30) {
                            along.normalize().as_vec3()
                        } else {
                            vanishing += 1;
                            point(i, base.at_vertex(i)).tangent
                        }
                    })
                    .collect();
                let count = directions.len();
                if vanishing == count {
                    return Err(Error::param(format!(
                        "the direction attribute {name} is zero or along the normal at every \
                         vertex: it gives no direction"
                    )));
                }
                if vanishing > 0 {
                    log::warn!(
                        "the direction attribute {name} is zero or along the normal at \
                         {vanishing} of {count} vertices; the tangent field stands in there"
                    );
                }
                Ok(directions)
            }
        }
    }
}

impl std::fmt::Display for OrientationMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OrientationMap::Angle(map) => map.fmt(f),
            OrientationMap::Direction(name) => write!(f, "direction:{name}"),
        }
    }
}

/// A frequency field: a scalar map whose value `v` in `[0, 1]` (clamped) sets the frequency
/// scale `low (high / low)^v` at each vertex, geometric so that equal steps of `v` are equal
/// ratios of wavelength.
#[derive(Clone, Debug, PartialEq)]
pub struct FrequencyMap {
    pub map: VertexMap,
    /// The scale where the map is 0.
    pub low: f32,
    /// The scale where the map is 1.
    pub high: f32,
}

impl FrequencyMap {
    /// The scales a frequency map may span, `[1/4, 4]`. Below, a kernel holds less than a
    /// period and its real part gains a mean the quadrature lacks (the envelope estimator
    /// then misjudges it); above, the stripes alias long before the renderer can filter
    /// them.
    pub const SCALE_RANGE: (f32, f32) = (0.25, 4.0);
    /// The default range: an octave either side of the spectrum as given.
    pub const DEFAULT_RANGE: (f32, f32) = (0.5, 2.0);

    /// A map with the scales `range` (low, high), checked against [`Self::SCALE_RANGE`].
    pub fn new(map: VertexMap, range: (f32, f32)) -> Result<FrequencyMap> {
        let (low, high) = range;
        let (min, max) = Self::SCALE_RANGE;
        if !(low.is_finite() && high.is_finite() && min <= low.min(high) && low.max(high) <= max) {
            return Err(Error::param(format!(
                "frequency scales {low} and {high} must lie in [{min}, {max}]"
            )));
        }
        Ok(FrequencyMap { map, low, high })
    }

    /// The frequency scale of map value `v`.
    pub fn scale(&self, v: f32) -> f32 {
        self.low * (self.high / self.low).powf(v.clamp(0.0, 1.0))
    }

    /// The frequency scale at every vertex of `mesh` (see [`VertexMap::resolve`]).
    pub fn resolve(&self, mesh: &Mesh) -> Result<Vec<f32>> {
        Ok(self
            .map
            .resolve(mesh)?
            .into_iter()
            .map(|v| self.scale(v))
            .collect())
    }
}

/// The attribute name after `prefix` in `spec` (`None` without the prefix); an error when
/// the name is empty, with `example` as a hint.
fn named(spec: &str, prefix: &str, example: &str) -> Result<Option<String>> {
    match spec.strip_prefix(prefix) {
        Some("") => Err(Error::param(format!(
            "a map '{prefix}' needs an attribute name, e.g. {prefix}{example}"
        ))),
        name => Ok(name.map(str::to_string)),
    }
}

/// The attribute `name` of `mesh`, or an error naming it (`what`: "map", "direction") and
/// listing those the mesh has.
fn find_attribute<'m>(mesh: &'m Mesh, what: &str, name: &str) -> Result<&'m VertexAttribute> {
    mesh.attributes
        .iter()
        .find(|a| a.name == name)
        .ok_or_else(|| {
            Error::param(format!(
                "the {what} attribute {name} is not on the mesh (it has: {})",
                attribute_names(mesh)
            ))
        })
}

/// An error unless every value of `attribute` is finite.
fn finite(attribute: &VertexAttribute, what: &str) -> Result<()> {
    match attribute.values.iter().all(|v| v.is_finite()) {
        true => Ok(()),
        false => Err(Error::param(format!(
            "the {what} attribute {} has non-finite values",
            attribute.name
        ))),
    }
}

/// The 3-component, finite attribute `name` of `mesh`: a direction field.
fn direction_attribute<'m>(mesh: &'m Mesh, name: &str) -> Result<&'m VertexAttribute> {
    let attribute = find_attribute(mesh, "direction", name)?;
    if attribute.components != 3 {
        return Err(Error::param(format!(
            "the direction attribute {name} has {} components, not 3",
            attribute.components
        )));
    }
    finite(attribute, "direction")?;
    Ok(attribute)
}

/// The names of `mesh`'s attributes, for messages.
fn attribute_names(mesh: &Mesh) -> String {
    if mesh.attributes.is_empty() {
        "none".to_string()
    } else {
        let names: Vec<&str> = mesh.attributes.iter().map(|a| a.name.as_str()).collect();
        names.join(", ")
    }
}

impl std::fmt::Display for VertexMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            VertexMap::Attribute(name) => write!(f, "attribute:{name}"),
            VertexMap::Texture { name, .. } => f.write_str(name),
        }
    }
}

/// `image` at texture coordinates `uv` (`v` up, texel centres at half-integers), bilinear
/// with repeat wrapping.
pub fn sample_repeat(image: &Field, uv: Vec2) -> f32 {
    let (w, h) = (image.width as f32, image.height as f32);
    let x = uv.x.rem_euclid(1.0) * w - 0.5;
    let y = (1.0 - uv.y).rem_euclid(1.0) * h - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let at = |x: f32, y: f32| {
        let xi = (x as i64).rem_euclid(image.width as i64) as usize;
        let yi = (y as i64).rem_euclid(image.height as i64) as usize;
        image.get(xi, yi)
    };
    let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1.0, y0) * fx;
    let bottom = at(x0, y0 + 1.0) * (1.0 - fx) + at(x0 + 1.0, y0 + 1.0) * fx;
    top * (1.0 - fy) + bottom * fy
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::VertexAttribute;

    #[test]
    fn bilinear_sampling_wraps_and_puts_v_up() {
        // Two rows: top 0, bottom 1.
        let image = Field::from_vec(2, 2, vec![0.0, 0.0, 1.0, 1.0]).unwrap();
        assert_eq!(sample_repeat(&image, Vec2::new(0.25, 0.75)), 0.0);
        assert_eq!(sample_repeat(&image, Vec2::new(0.25, 0.25)), 1.0);
        assert_eq!(sample_repeat(&image, Vec2::new(1.25, -0.75)), 1.0);
        assert!((sample_repeat(&image, Vec2::new(0.5, 0.5)) - 0.5).abs() < 1e-6);
    }

    #[test]
    fn attributes_resolve_to_scalars_or_luminance() {
        let mut mesh = crate::mesh::generate::plane(1.0, 1);
        let n = mesh.positions.len();
        mesh.attributes.push(VertexAttribute {
            name: "COLOR_0".into(),
            components: 4,
            values: [1.0, 1.0, 1.0, 1.0].repeat(n),
        });
        mesh.attributes.push(VertexAttribute {
            name: "_MASK".into(),
            components: 1,
            values: vec![-2.0; n],
        });
        let white = VertexMap::parse("attribute:COLOR_0")
            .unwrap()
            .resolve(&mesh)
            .unwrap();
        assert!(white.iter().all(|v| (v - 1.0).abs() < 1e-6));
        let mask = VertexMap::parse("attribute:_MASK")
            .unwrap()
            .resolve(&mesh)
            .unwrap();
        assert!(mask.iter().all(|&v| v == 0.0), "negative values clamp to 0");
        let missing = VertexMap::parse("attribute:_NOPE").unwrap().resolve(&mesh);
        let message = missing.unwrap_err().to_string();
        assert!(
            message.contains("_NOPE") && message.contains("COLOR_0"),
            "{message}"
        );
        assert!(VertexMap::parse("attribute:").is_err());
    }
}
