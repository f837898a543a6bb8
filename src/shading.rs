//! Noise on a mesh: the tangent field, per-vertex contrast and the per-pixel normalization
//! `n(x) / max(C(x), minC sigma)` followed by target contrast and LUT coordinate. This is the
//! fragment logic of the seed's Figure 4, shared by the CPU renderer and (mirrored in WGSL)
//! the GPU path (`shaders/shading.wgsl`).

use glam::Vec3;
use rayon::prelude::*;

use crate::contrast::surface::SurfaceWindow;
use crate::contrast::{ContrastConfig, Landing, SurfaceProjector, mesh_contrast};
use crate::error::Result;
use crate::layers::{MAX_LAYERS, NoiseLayer};
use crate::mesh::{Mesh, TangentField};
use crate::noise::{Evaluator, FilteredSample, GaborNoise, NoiseSample, SurfacePoint};
use crate::progress::Progress;
use crate::render::{Scene, SurfaceHit};

/// A layer's estimated vertex contrast and the surface window it was gathered over.
type LayerEstimate = (Vec<f32>, Option<SurfaceWindow>);

/// The layers' samples at one hit (`layer_samples`).
#[derive(Default)]
struct LayerSamples {
    units: [NoiseSample; MAX_LAYERS],
    kept: [f32; MAX_LAYERS],
    amplitudes: [f32; MAX_LAYERS],
    count: usize,
}

/// The field's direction at `vertex`, or interpolated at `hit` (not yet projected onto the
/// tangent plane).
fn field_direction(field: &TangentField, vertex: Option<usize>, hit: Option<&SurfaceHit>) -> Vec3 {
    match field {
        TangentField::Direction(d) => *d,
        TangentField::Vertex(tangents) => match (vertex, hit) {
            (Some(i), _) => tangents[i],
            (None, Some(hit)) => hit.interpolate_vec3(tangents),
            (None, None) => Vec3::X,
        },
    }
}

/// Whether and how the noise is divided by its local contrast.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Normalization {
    /// Raw noise, scaled by the analytic global standard deviation only.
    None,
    /// Divided by the contrast estimated at the vertices and interpolated (seed Fig. 4).
    #[default]
    Vertex,
}

/// What the complex noise `n_c = value + i quadrature` outputs, as a unit-variance value
/// (Blender's Gabor node has the same three: Value, Phase, Intensity).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum NoiseOutput {
    /// The real part, divided by the local contrast `C` (the paper's output).
    #[default]
    Value,
    /// A profile of the phase `phi = atan2(quadrature, value)` (phasor noise, Tricard et
    /// al. 2019), scaled to unit variance for a uniform phase. Its contrast is constant by
    /// construction, whatever the local variance: normalization does not change it.
    Phase(PhaseProfile),
    /// The modulus `|n_c|` divided by `C`, centred and scaled by the Rayleigh law's mean
    /// `sqrt(pi/2)` and std `sqrt(2 - pi/2)`: for Gaussian noise `|n_c| / C` is Rayleigh of
    /// scale 1, since the window's `V` is the local mean of `|n_c|^2 / 2`.
    Intensity,
}

/// The wave shape a phase output draws.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PhaseProfile {
    /// `sqrt(2) sin(phi)`.
    #[default]
    Sine,
    /// `sqrt(3) phi / pi`, a ramp from -sqrt(3) to sqrt(3) per period.
    Sawtooth,
    /// The sign of `sin(phi)`: +1 or -1.
    Square,
}

/// `sqrt(pi / 2)`: the mean of a Rayleigh variable of scale 1.
pub const RAYLEIGH_MEAN: f32 = 1.253_314_1;
/// `sqrt(2 - pi / 2)`: its standard deviation.
pub const RAYLEIGH_STD: f32 = 0.655_136_4;

/// How a normalized value becomes a LUT coordinate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToneParams {
    /// LUT coordinate per unit of (normalized) standard deviation: `t = 0.5 + c n / sigma`.
    pub target_contrast: f32,
    /// Floor of the contrast, as a fraction of the global sigma (the seed's `minC`).
    pub min_contrast: f32,
    /// What of the complex noise is shown.
    pub output: NoiseOutput,
}

impl ToneParams {
    /// Checks the ranges: target contrast in `[0, 10]`, contrast floor in `[0, 1]`.
    pub fn validate(&self) -> crate::Result<()> {
        if (0.0..=10.0).contains(&self.target_contrast) && (0.0..=1.0).contains(&self.min_contrast)
        {
            Ok(())
        } else {
            Err(crate::Error::param(
                "target contrast must be in [0, 10] and min contrast in [0, 1]",
            ))
        }
    }
}

impl Default for ToneParams {
    fn default() -> Self {
        ToneParams {
            target_contrast: crate::defaults::TARGET_CONTRAST,
            min_contrast: crate::defaults::MIN_CONTRAST,
            output: NoiseOutput::Value,
        }
    }
}

/// `n / max(C, minC sigma)`: the noise value divided by its local contrast (or by the global
/// `sigma` when there is none), a field of unit variance.
pub fn normalize_value(value: f32, contrast: Option<f32>, sigma: f32, min_contrast: f32) -> f32 {
    match contrast {
        Some(c) => value / c.max(min_contrast * sigma),
        None => value / sigma,
    }
}

/// The unit-variance output of a noise sample (value and quadrature) given the local
/// contrast (as [`normalize_value`]): see [`NoiseOutput`].
pub fn output_value(
    sample: NoiseSample,
    contrast: Option<f32>,
    sigma: f32,
    min_contrast: f32,
    output: NoiseOutput,
) -> f32 {
    let phase = || sample.quadrature.atan2(sample.value);
    match output {
        NoiseOutput::Value => normalize_value(sample.value, contrast, sigma, min_contrast),
        NoiseOutput::Phase(PhaseProfile::Sine) => std::f32::consts::SQRT_2 * phase().sin(),
        NoiseOutput::Phase(PhaseProfile::Sawtooth) => {
            3f32.sqrt() * phase() * std::f32::consts::FRAC_1_PI
        }
        NoiseOutput::Phase(PhaseProfile::Square) => {
            if phase().sin() >= 0.0 {
                1.0
            } else {
                -1.0
            }
        }
        NoiseOutput::Intensity => {
            let modulus = sample.value.hypot(sample.quadrature);
            (normalize_value(modulus, contrast, sigma, min_contrast) - RAYLEIGH_MEAN) / RAYLEIGH_STD
        }
    }
}

/// The output of a footprint-filtered sample (see [`output_value`]) and the variance the
/// filter removed from it, `(unit, lost)`. The sample is first brought back to the unfiltered
/// noise's scale (divided by the square root of the variance it kept), its output computed,
/// and that output scaled down again: so the value output is the filtered value divided by
/// the *unfiltered* contrast `C`, and every output fades towards its mean as the footprint
/// grows, by the same law. Dividing by the filtered variance instead would restore full
/// contrast to noise the filter flattened, which is the aliasing the filter removes.
pub fn filtered_output(
    filtered: FilteredSample,
    contrast: Option<f32>,
    sigma: f32,
    min_contrast: f32,
    output: NoiseOutput,
) -> (f32, f32) {
    let kept = filtered.kept_variance.clamp(1e-6, 1.0);
    let root = kept.sqrt();
    let restored = NoiseSample {
        value: filtered.sample.value / root,
        quadrature: filtered.sample.quadrature / root,
    };
    let unit = output_value(restored, contrast, sigma, min_contrast, output) * root;
    (unit, 1.0 - kept)
}

/// The LUT coordinate of a unit-variance value: `0.5 + target_contrast * v`, clamped.
pub fn lut_coordinate(unit_value: f32, target_contrast: f32) -> f32 {
    (0.5 + target_contrast * unit_value).clamp(0.0, 1.0)
}

/// A mesh with surface noise: everything needed to shade a hit.
pub struct ShadedMesh {
    pub mesh: Mesh,
    pub noise: GaborNoise,
    pub tangents: TangentField,
    /// Analytic global standard deviation of the surface noise.
    pub sigma: f32,
    /// Per-vertex contrast `sqrt(V)`, when computed.
    pub vertex_contrast: Option<Vec<f32>>,
    /// The surface window the contrast was computed with, if any (the GPU path reuses it).
    pub surface_window: Option<SurfaceWindow>,
    /// The authored contrast per vertex (the seed's controlled variance,
    /// [`crate::maps::VertexMap`]): the normalized noise is multiplied by its interpolated
    /// value. `None`: 1 everywhere.
    pub contrast_map: Option<Vec<f32>>,
    /// The frequency scale per vertex ([`crate::maps::FrequencyMap`]), interpolated into
    /// every shading point, window samples included. `None`: 1 everywhere.
    pub frequency_scale: Option<Vec<f32>>,
    /// Further noises summed with this one, each normalized by its own contrast
    /// ([`crate::layers`]); empty: one noise.
    pub layers: Vec<NoiseLayer>,
    /// This noise's weight in the layered sum (1 without layers).
    pub weight: f32,
    /// The dominance map per vertex ([`crate::layers::amplitudes`]): 0 the first layer only,
    /// 1 the others only. `None`: the weights everywhere.
    pub dominance: Option<Vec<f32>>,
}

/// A noise evaluator for each layer of a [`ShadedMesh`] (the per-worker state of its
/// renders).
pub struct MeshEvaluators<'a> {
    base: Evaluator<'a>,
    layers: Vec<Evaluator<'a>>,
}

impl ShadedMesh {
    /// Whether the noise depends on the tangent field: a layer's table in the tangent frame
    /// (world and isotropic tables ignore it).
    pub fn uses_tangent_field(&self) -> bool {
        std::iter::once(&self.noise)
            .chain(self.layers.iter().map(|l| &l.noise))
            .any(|n| n.table().frame == crate::spectrum::FrequencyFrame::Tangent)
    }

    /// Wraps a mesh and a noise; no contrast yet.
    pub fn new(mesh: Mesh, noise: GaborNoise, tangents: TangentField) -> Self {
        ShadedMesh {
            sigma: noise.variance_3d().sqrt(),
            mesh,
            noise,
            tangents,
            vertex_contrast: None,
            surface_window: None,
            contrast_map: None,
            frequency_scale: None,
            layers: Vec::new(),
            weight: 1.0,
            dominance: None,
        }
    }

    /// Evaluators for every layer's noise.
    pub fn evaluators(&self) -> MeshEvaluators<'_> {
        MeshEvaluators {
            base: self.noise.evaluator(),
            layers: self.layers.iter().map(|l| l.noise.evaluator()).collect(),
        }
    }

    /// The shading point at vertex `i`.
    pub fn vertex_point(&self, i: usize) -> SurfacePoint {
        SurfacePoint::with_projected_tangent(
            self.mesh.positions[i],
            self.mesh.normals[i],
            field_direction(&self.tangents, Some(i), None),
        )
        .with_frequency_scale(self.frequency_scale.as_ref().map_or(1.0, |s| s[i]))
    }

    /// The shading point at a hit (interpolated normal, tangent and frequency scale).
    fn hit_point(&self, hit: &SurfaceHit) -> SurfacePoint {
        SurfacePoint::with_projected_tangent(
            hit.position,
            hit.normal,
            field_direction(&self.tangents, None, Some(hit)),
        )
        .with_frequency_scale(
            self.frequency_scale
                .as_ref()
                .map_or(1.0, |s| hit.interpolate_scalar(s)),
        )
    }

    /// Estimates the contrast at every vertex (in parallel, reporting to `progress`); with
    /// the tangent window, refinement passes project window samples onto the surface
    /// through `scene`.
    pub fn compute_vertex_contrast(
        &mut self,
        config: &ContrastConfig,
        scene: Option<&Scene>,
        progress: &dyn Progress,
    ) -> Result<()> {
        let points = self.vertex_points();
        let first = self.estimate_contrast(&points, &self.noise, config, scene, progress)?;
        let layers = self.estimate_layer_contrast(&points, scene, progress)?;
        self.store_contrast(Some(first), layers);
        Ok(())
    }

    /// The vertex contrast of the layers beyond the first only (each with its own
    /// settings), on the CPU: what the GPU path reads as vertex attributes, the first
    /// layer's contrast being the GPU passes' own.
    pub fn compute_layer_contrast(
        &mut self,
        scene: Option<&Scene>,
        progress: &dyn Progress,
    ) -> Result<()> {
        if self.layers.is_empty() {
            return Ok(());
        }
        let points = self.vertex_points();
        let layers = self.estimate_layer_contrast(&points, scene, progress)?;
        self.store_contrast(None, layers);
        Ok(())
    }

    /// Every vertex's shading point (what each layer's contrast is estimated at).
    fn vertex_points(&self) -> Vec<SurfacePoint> {
        (0..self.mesh.positions.len())
            .into_par_iter()
            .map(|i| self.vertex_point(i))
            .collect()
    }

    /// The contrast of `noise` at the vertices' `points`, with its surface window.
    fn estimate_contrast(
        &self,
        points: &[SurfacePoint],
        noise: &GaborNoise,
        config: &ContrastConfig,
        scene: Option<&Scene>,
        progress: &dyn Progress,
    ) -> Result<LayerEstimate> {
        let projector = scene.map(|s| s as &dyn SurfaceProjector);
        let (result, window) = mesh_contrast(
            noise,
            points,
            &self.mesh.triangles,
            config,
            projector,
            progress,
        )?;
        Ok((result.contrast, window))
    }

    fn estimate_layer_contrast(
        &self,
        points: &[SurfacePoint],
        scene: Option<&Scene>,
        progress: &dyn Progress,
    ) -> Result<Vec<LayerEstimate>> {
        self.layers
            .iter()
            .map(|layer| {
                self.estimate_contrast(points, &layer.noise, &layer.contrast, scene, progress)
            })
            .collect()
    }

    fn store_contrast(&mut self, first: Option<LayerEstimate>, layers: Vec<LayerEstimate>) {
        if let Some((contrast, window)) = first {
            self.vertex_contrast = Some(contrast);
            self.surface_window = window;
        }
        for (layer, (contrast, window)) in self.layers.iter_mut().zip(layers) {
            layer.vertex_contrast = Some(contrast);
            layer.surface_window = window;
        }
    }

    /// The layers' unit-variance complex samples at a hit (each divided by its interpolated
    /// contrast, floored, or by its sigma raw) and their amplitudes there; with `filter`,
    /// filtered by the hit's footprint, with the variance each kept.
    fn layer_samples(
        &self,
        evaluators: &mut MeshEvaluators<'_>,
        hit: &SurfaceHit,
        normalization: Normalization,
        tone: &ToneParams,
        filter: bool,
    ) -> LayerSamples {
        let point = self.hit_point(hit);
        let mut out = LayerSamples::default();
        let weights: Vec<f32> = std::iter::once(self.weight)
            .chain(self.layers.iter().map(|l| l.weight))
            .collect();
        let dominance = self.dominance.as_ref().map(|d| hit.interpolate_scalar(d));
        out.amplitudes = crate::layers::amplitudes(&weights, dominance);
        let layers = std::iter::once((&self.vertex_contrast, self.sigma, &mut evaluators.base))
            .chain(
                self.layers
                    .iter()
                    .zip(&mut evaluators.layers)
                    .map(|(l, e)| (&l.vertex_contrast, l.sigma, e)),
            );
        for (k, (contrast, sigma, evaluator)) in layers.enumerate() {
            let filtered = if filter {
                evaluator.eval_surface_filtered(&point, &hit.footprint)
            } else {
                FilteredSample {
                    sample: evaluator.eval_surface(&point),
                    kept_variance: 1.0,
                }
            };
            let divisor = match (normalization, contrast) {
                (Normalization::Vertex, Some(c)) => {
                    hit.interpolate_scalar(c).max(tone.min_contrast * sigma)
                }
                _ => sigma,
            };
            out.units[k] = NoiseSample {
                value: filtered.sample.value / divisor,
                quadrature: filtered.sample.quadrature / divisor,
            };
            out.kept[k] = filtered.kept_variance;
        }
        out.count = 1 + self.layers.len();
        out
    }

    /// The layered output at a hit: the layers' unit samples combined with their amplitudes
    /// ([`crate::layers::combine`]), then the output of that unit-variance sample; `(unit,
    /// lost)` as [`ShadedMesh::filtered_unit_value`] (the lost variance the amplitude-weighted
    /// mean of the layers').
    fn layered_unit_value(
        &self,
        evaluators: &mut MeshEvaluators<'_>,
        hit: &SurfaceHit,
        normalization: Normalization,
        tone: &ToneParams,
        filter: bool,
    ) -> (f32, f32) {
        let s = self.layer_samples(evaluators, hit, normalization, tone, filter);
        let a = &s.amplitudes[..s.count];
        let sample = crate::layers::combine(&s.units[..s.count], a);
        let energy: f32 = a.iter().map(|a| a * a).sum();
        let kept = if energy > 0.0 {
            a.iter().zip(&s.kept).map(|(a, k)| a * a * k).sum::<f32>() / energy
        } else {
            1.0
        };
        let (unit, lost) = filtered_output(
            FilteredSample {
                sample,
                kept_variance: kept,
            },
            Some(1.0),
            1.0,
            0.0,
            tone.output,
        );
        self.with_contrast_map(hit, unit, lost)
    }

    /// The unit-variance output at a hit (`tone.output`, see [`output_value`]): raw
    /// (divided by sigma) or normalized by the interpolated vertex contrast, times the
    /// interpolated contrast map when there is one (then its variance is the map's square).
    pub fn unit_value(
        &self,
        evaluators: &mut MeshEvaluators<'_>,
        hit: &SurfaceHit,
        normalization: Normalization,
        tone: &ToneParams,
    ) -> f32 {
        if !self.layers.is_empty() {
            return self
                .layered_unit_value(evaluators, hit, normalization, tone, false)
                .0;
        }
        let sample = evaluators.base.eval_surface(&self.hit_point(hit));
        let contrast = match (normalization, &self.vertex_contrast) {
            (Normalization::Vertex, Some(c)) => Some(hit.interpolate_scalar(c)),
            _ => None,
        };
        let unit = output_value(sample, contrast, self.sigma, tone.min_contrast, tone.output);
        match &self.contrast_map {
            Some(map) => unit * hit.interpolate_scalar(map),
            None => unit,
        }
    }

    /// [`ShadedMesh::unit_value`] with the noise filtered by the hit's footprint
    /// ([`filtered_output`]): `(unit, lost)`, the variance `lost` (in squared output units,
    /// the contrast map's square included) what the LUT must be blurred by
    /// ([`crate::lut::LutStack`], std `target_contrast sqrt(lost)`).
    pub fn filtered_unit_value(
        &self,
        evaluators: &mut MeshEvaluators<'_>,
        hit: &SurfaceHit,
        normalization: Normalization,
        tone: &ToneParams,
    ) -> (f32, f32) {
        if !self.layers.is_empty() {
            return self.layered_unit_value(evaluators, hit, normalization, tone, true);
        }
        let filtered = evaluators
            .base
            .eval_surface_filtered(&self.hit_point(hit), &hit.footprint);
        let contrast = match (normalization, &self.vertex_contrast) {
            (Normalization::Vertex, Some(c)) => Some(hit.interpolate_scalar(c)),
            _ => None,
        };
        let (unit, lost) = filtered_output(
            filtered,
            contrast,
            self.sigma,
            tone.min_contrast,
            tone.output,
        );
        self.with_contrast_map(hit, unit, lost)
    }

    /// A filtered `(unit, lost)` times the interpolated contrast map (the lost variance by
    /// its square); unchanged without a map.
    fn with_contrast_map(&self, hit: &SurfaceHit, unit: f32, lost: f32) -> (f32, f32) {
        match &self.contrast_map {
            Some(map) => {
                let m = hit.interpolate_scalar(map);
                (unit * m, lost * m * m)
            }
            None => (unit, lost),
        }
    }
}

/// The per-vertex contrast `C = sqrt(V)` of `mesh` in one call: the shading points from the
/// mesh's normals and the tangent field `tangents`, the window and passes of `config` (the
/// tangent window's refinement passes project their samples through a BVH built here).
pub fn vertex_contrast(
    mesh: &Mesh,
    noise: &GaborNoise,
    tangents: &TangentField,
    config: &ContrastConfig,
) -> Result<Vec<f32>> {
    let mut shaded = ShadedMesh::new(mesh.clone(), noise.clone(), tangents.clone());
    let scene = (config.window == crate::contrast::Window::Tangent && config.iterations > 1)
        .then(|| Scene::new(mesh));
    shaded.compute_vertex_contrast(config, scene.as_ref(), &crate::progress::NoProgress)?;
    Ok(shaded.vertex_contrast.unwrap_or_default())
}

/// Window samples land on the surface by casting rays along the normal, from
/// `max_distance` above and below the sample towards it and beyond, keeping the hit
/// nearest to the sample (starting off the surface avoids grazing self-hits).
impl SurfaceProjector for Scene {
    fn project(&self, sample: Vec3, normal: Vec3, max_distance: f32) -> Landing {
        [normal, -normal]
            .into_iter()
            .filter_map(|dir| {
                let hit = self.trace(sample - dir * max_distance, dir)?;
                let offset = (hit.distance - max_distance).abs();
                (offset <= max_distance).then_some((offset, hit))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, hit)| (hit.vertices, hit.barycentric))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalization_floors_the_contrast() {
        assert_eq!(normalize_value(1.0, Some(0.0), 2.0, 0.1), 5.0);
        assert_eq!(normalize_value(1.0, Some(4.0), 2.0, 0.1), 0.25);
        assert_eq!(normalize_value(1.0, None, 2.0, 0.1), 0.5);
    }

    #[test]
    fn lut_coordinate_is_centred_and_clamped() {
        assert_eq!(lut_coordinate(0.0, 0.2), 0.5);
        assert_eq!(lut_coordinate(100.0, 0.2), 1.0);
        assert_eq!(lut_coordinate(-100.0, 0.2), 0.0);
    }
}
