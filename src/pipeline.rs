//! End-to-end jobs: a mesh and noise settings in, rendered images out. The CLI, the demo and
//! the tests all go through here, so defaults live in one place.

use std::path::PathBuf;

use glam::Vec3;
use log::info;

use crate::contrast::{ContrastConfig, Estimator, Window};
use crate::defaults;
use crate::error::{Change, Error, Remedy, Result, Setting};
use crate::layers::NoiseLayer;
use crate::lut::Lut;
use crate::mesh::TangentField;
use crate::mesh::{LocalFrame, Mesh};
use crate::noise::{GaborNoise, ImpulseConfig};
use crate::progress::{NoProgress, Progress};
use crate::render::{Camera, CameraSpec, MaskedField, RenderSettings, Scene};
use crate::shading::{Normalization, ShadedMesh, ToneParams, lut_coordinate};
use crate::spectrum::{PsdImage, QuadriArrangement, Spectrum};

/// The spectra offered by name (the CLI's `--psd`), or a PSD image.
#[derive(Clone, Debug, PartialEq)]
pub enum SpectrumChoice {
    BiLobe,
    Ring,
    Quadri,
    QuadriAligned,
    Hexa,
    HexaMultiscale,
    /// 3D stripes along the orientation's direction in the XZ plane (no tangent field).
    Solid,
    /// A PSD image whose borders are at 2x the dominant frequency.
    Image(PathBuf),
}

impl SpectrumChoice {
    /// Names accepted by [`SpectrumChoice::parse`] besides an image path.
    pub const NAMES: &'static [&'static str] = &[
        "bilobe",
        "ring",
        "quadri",
        "quadri-aligned",
        "hexa",
        "hexa-multiscale",
        "solid",
    ];

    /// A spectrum name, or a path to an existing PSD image.
    pub fn parse(text: &str) -> Result<Self> {
        Ok(match text {
            "bilobe" => SpectrumChoice::BiLobe,
            "ring" | "blue" => SpectrumChoice::Ring,
            "quadri" => SpectrumChoice::Quadri,
            "quadri-aligned" => SpectrumChoice::QuadriAligned,
            "hexa" => SpectrumChoice::Hexa,
            "hexa-multiscale" => SpectrumChoice::HexaMultiscale,
            "solid" => SpectrumChoice::Solid,
            path if std::path::Path::new(path).is_file() => SpectrumChoice::Image(path.into()),
            path if let Some(kind) = crate::budget::not_regular(std::path::Path::new(path)) => {
                return Err(Error::param(format!(
                    "PSD image '{path}': not a regular file ({kind})"
                )));
            }
            other => {
                return Err(Error::param(format!(
                    "unknown spectrum '{other}': use one of {} or the path of a PSD image",
                    Self::NAMES.join(", ")
                )));
            }
        })
    }
}

/// Noise parameters in user terms.
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseSettings {
    pub spectrum: SpectrumChoice,
    /// Dominant frequency, cycles per world unit; `None`: [`defaults::CYCLES_ACROSS`] cycles
    /// across the mesh's bounding-box diagonal.
    pub frequency: Option<f32>,
    /// Orientation of the first lobe, degrees, in the tangent frame.
    pub orientation_deg: f32,
    /// Lobe width (frequency std) relative to the frequency.
    pub relative_width: f32,
    pub impulses: ImpulseConfig,
    /// Tangent field direction where the mesh has no UVs (or always, with `force_direction`).
    pub tangent_direction: Vec3,
    pub force_direction: bool,
}

impl Default for NoiseSettings {
    fn default() -> Self {
        NoiseSettings {
            spectrum: SpectrumChoice::BiLobe,
            frequency: None,
            orientation_deg: 0.0,
            relative_width: defaults::LOBE_WIDTH,
            impulses: ImpulseConfig::default(),
            tangent_direction: Vec3::X,
            force_direction: false,
        }
    }
}

impl NoiseSettings {
    /// The spectrum at dominant frequency `f0`.
    pub fn spectrum(&self, f0: f32) -> Result<Spectrum> {
        if !(self.relative_width.is_finite() && self.relative_width > 0.0) {
            return Err(Error::param(format!(
                "lobe width must be positive, got {}",
                self.relative_width
            )));
        }
        let width = self.relative_width * f0;
        let orientation = self.orientation_deg.to_radians();
        Ok(match &self.spectrum {
            SpectrumChoice::BiLobe => Spectrum::BiLobe {
                frequency: f0,
                orientation,
                width,
            },
            SpectrumChoice::Ring => Spectrum::Ring {
                frequency: f0,
                width,
            },
            SpectrumChoice::Quadri => Spectrum::QuadriLobe {
                frequency: f0,
                orientation,
                width,
                arrangement: QuadriArrangement::Orthogonal,
            },
            SpectrumChoice::QuadriAligned => Spectrum::QuadriLobe {
                frequency: f0,
                orientation,
                width,
                arrangement: QuadriArrangement::Aligned { ratio: 1.5 },
            },
            SpectrumChoice::Hexa => Spectrum::HexaLobe {
                frequencies: vec![f0],
                orientation,
                width,
            },
            SpectrumChoice::HexaMultiscale => Spectrum::HexaLobe {
                frequencies: vec![f0, 2.0 * f0],
                orientation,
                width,
            },
            SpectrumChoice::Solid => Spectrum::Solid {
                frequency: Vec3::new(orientation.cos(), 0.0, orientation.sin()) * f0,
                width,
            },
            SpectrumChoice::Image(path) => Spectrum::Image {
                psd: PsdImage::read(path, 2.0 * f0)?,
                bandwidth: Some(width),
            },
        })
    }
}

/// Everything a mesh render needs besides the mesh.
#[derive(Clone, Debug)]
pub struct JobSettings {
    pub noise: NoiseSettings,
    /// Stationarity scale `L` in wavelengths of the dominant frequency.
    pub stationarity_wavelengths: f32,
    pub estimator: Estimator,
    pub window: Window,
    /// Tangent window samples `M` per vertex.
    pub samples: u32,
    /// Contrast passes (1: the real-time single pass; more: refinement, see
    /// [`ContrastConfig::iterations`]).
    pub iterations: u32,
    pub tone: ToneParams,
    pub lut: Lut,
    pub camera: CameraSpec,
    pub render: RenderSettings,
    /// Subdivide edges longer than `L / 2` before estimating the contrast.
    pub subdivide: bool,
    /// The authored contrast the normalized noise is multiplied by (seed Fig. 4 middle,
    /// 16a), resolved at the vertices after subdivision.
    pub contrast_map: Option<crate::maps::VertexMap>,
    /// The orientation of tangent-frame spectra (seed Fig. 12 on a surface): the tangent
    /// field turned by a map's angle or replaced by a direction attribute, after subdivision.
    pub orientation_map: Option<crate::maps::OrientationMap>,
    /// The frequency field (Fig. 12's other half): a map scaling the spectrum's frequencies
    /// per vertex, resolved after subdivision.
    pub frequency_map: Option<crate::maps::FrequencyMap>,
    /// Layered noise (seed Fig. 17, 16b,c): octaves or lobe groups of the spectrum, each
    /// normalized with its own `L` (the job's, in the layer's own wavelengths).
    pub layering: crate::layers::Layering,
    /// Which layer dominates where: a map moving the weight from the first layer (0) to
    /// the others (1), resolved at the vertices after subdivision.
    pub dominance_map: Option<crate::maps::VertexMap>,
}

impl Default for JobSettings {
    fn default() -> Self {
        JobSettings {
            noise: NoiseSettings::default(),
            stationarity_wavelengths: defaults::STATIONARITY_WAVELENGTHS,
            estimator: Estimator::Envelope,
            window: Window::default(),
            samples: defaults::TANGENT_SAMPLES,
            iterations: defaults::ITERATIONS,
            tone: ToneParams::default(),
            lut: Lut::gray(),
            camera: CameraSpec::default(),
            render: RenderSettings::default(),
            subdivide: true,
            contrast_map: None,
            orientation_map: None,
            frequency_map: None,
            layering: crate::layers::Layering::Single,
            dominance_map: None,
        }
    }
}

/// A mesh configured for `settings`: subdivided, with its noise and tangent field, and the
/// contrast settings in world units; no contrast computed yet, no BVH. What a GPU
/// application needs before its own passes ([`configure`]).
pub struct ConfiguredMesh {
    /// The mesh in its local frame (centred, diagonal 1), noise and tangent field
    /// (`vertex_contrast` still `None`); the noise's frequencies and the contrast's `L` are
    /// in local units.
    pub shaded: ShadedMesh,
    pub contrast: ContrastConfig,
    /// Where the local frame sits in the world.
    pub frame: LocalFrame,
    /// Dominant frequency used, cycles per world unit.
    pub frequency: f32,
    /// Triangles added by subdivision.
    pub added_triangles: usize,
}

/// A mesh prepared for rendering: subdivided, with its noise, per-vertex contrast and BVH.
pub struct PreparedMesh {
    /// The mesh in its local frame (see [`ConfiguredMesh`]).
    pub shaded: ShadedMesh,
    pub scene: Scene,
    pub contrast: ContrastConfig,
    /// Where the local frame sits in the world.
    pub frame: LocalFrame,
    /// Dominant frequency used, cycles per world unit.
    pub frequency: f32,
    /// Triangles added by subdivision.
    pub added_triangles: usize,
}

/// Validates `settings` against `mesh`, subdivides, builds the noise and computes the
/// per-vertex contrast. All checks happen before any heavy work.
pub fn prepare(mesh: Mesh, settings: &JobSettings) -> Result<PreparedMesh> {
    prepare_with_progress(mesh, settings, &NoProgress)
}

/// [`prepare`], reporting the contrast stages to `progress`.
pub fn prepare_with_progress(
    mesh: Mesh,
    settings: &JobSettings,
    progress: &dyn Progress,
) -> Result<PreparedMesh> {
    let ConfiguredMesh {
        mut shaded,
        contrast,
        frame,
        frequency,
        added_triangles,
    } = configure(mesh, settings)?;
    let start = std::time::Instant::now();
    let scene = Scene::new(&shaded.mesh);
    shaded.compute_vertex_contrast(&contrast, Some(&scene), progress)?;
    log::debug!("vertex contrast in {:.2?}", start.elapsed());
    Ok(PreparedMesh {
        shaded,
        scene,
        contrast,
        frame,
        frequency,
        added_triangles,
    })
}

/// Validates `settings` against `mesh`, moves the mesh into its local frame (centred on its
/// bounding box, diagonal 1: whatever its scale and position, the same noise and image),
/// subdivides edges longer than `L / 2` (or warns), builds the noise and the tangent field:
/// everything [`prepare`] does before computing the contrast. All checks happen before any
/// heavy work.
pub fn configure(mut mesh: Mesh, settings: &JobSettings) -> Result<ConfiguredMesh> {
    settings.render.validate()?;
    settings.camera.validate()?;
    let frame = LocalFrame::of(&mesh).ok_or_else(|| {
        Error::param("the mesh's bounding box is empty (all its vertices coincide)")
    })?;
    frame.apply(&mut mesh);
    // Checked in the local frame, where areas neither underflow nor overflow.
    if !mesh
        .triangles
        .iter()
        .any(|&t| crate::mesh::renderable_triangle(&mesh.positions, t).is_some())
    {
        return Err(Error::param(format!(
            "none of its {} triangles can be rendered (all are degenerate)",
            mesh.triangles.len()
        )));
    }
    // Cycles per world unit (what the user gives), then per local unit.
    let frequency = match settings.noise.frequency {
        Some(f) => f,
        None => (f64::from(defaults::CYCLES_ACROSS) / frame.scale) as f32,
    };
    let local_frequency = (f64::from(frequency) * frame.scale) as f32;
    if !(frequency.is_finite() && frequency > 0.0 && local_frequency.is_finite()) {
        return Err(Error::param(format!(
            "frequency must be positive and finite, got {frequency}"
        )));
    }
    let spectrum = settings.noise.spectrum(local_frequency)?;
    let layer_specs = settings.layering.layers(&spectrum, local_frequency)?;
    if settings.dominance_map.is_some() && layer_specs.len() < 2 {
        return Err(Error::param(
            "a dominance map needs layers (`JobSettings::layering`: lobes, scales or octaves)",
        ));
    }
    // Each layer its own noise: its spectrum, and a seed of its own.
    let noises = layer_specs
        .iter()
        .enumerate()
        .map(|(k, spec)| {
            let base = settings.noise.impulses;
            let seed = match k {
                0 => base.seed,
                k => crate::hash::cell_key(k as i32, 0, 0, base.seed),
            };
            GaborNoise::new(spec.spectrum.compile()?, ImpulseConfig { seed, ..base })
        })
        .collect::<Result<Vec<_>>>()?;
    let noise = noises[0].clone();
    let wavelength = 1.0 / noise.table().mean_frequency();
    let contrast = ContrastConfig {
        estimator: settings.estimator,
        window: settings.window,
        samples: settings.samples,
        stationarity: settings.stationarity_wavelengths * wavelength,
        iterations: settings.iterations,
    };
    contrast.validate()?;
    if contrast.window == Window::Tangent && contrast.iterations > 1 {
        // Measured on the demo boot: the largest vertex contrast grows 2.0 -> 3.1 -> 5.2 ->
        // 17.5 over passes 1, 2, 3, 5 (the tangent-plane energies and the surface contrasts
        // they are divided by drift apart where the surface curves); flat meshes converge.
        log::warn!(
            "refinement passes with the tangent window are only stable on flat meshes; the \
             surface window (the default) refines any mesh"
        );
    }
    settings.tone.validate()?;

    let before = mesh.triangles.len();
    if let Some(map) = &settings.contrast_map {
        // Checked on the mesh as loaded (cheap), so that a missing attribute fails first.
        map.check(&mesh)?;
    }
    if let Some(map) = &settings.orientation_map {
        map.check(&mesh)?;
    }
    if let Some(field) = &settings.frequency_map {
        field.map.check(&mesh)?;
    }
    if let Some(map) = &settings.dominance_map {
        map.check(&mesh)?;
    }
    // The finest layer's window decides the subdivision.
    let window_ratios = crate::layers::window_ratios(&layer_specs);
    let finest = window_ratios.iter().copied().fold(1.0f32, f32::max);
    if settings.subdivide {
        let max_edge = contrast.stationarity / finest / 2.0;
        let estimate = mesh.estimate_subdivided_triangles(max_edge);
        let limit = crate::mesh::subdivision_limit() as f64;
        let raise_l = |factor: f64| {
            let from = f64::from(settings.stationarity_wavelengths);
            vec![
                Remedy::new(
                    Setting::Stationarity,
                    Change::Raise {
                        from,
                        to: from * factor,
                        unit: " wavelengths",
                    },
                ),
                Remedy::new(Setting::Frequency, Change::Reduce),
                Remedy::new(Setting::Subdivision, Change::Set("off")),
            ]
        };
        if estimate > limit {
            // The count grows as 1 / L^2: the scale that fits, with a margin.
            return Err(Error::too_large(
                format!(
                    "subdividing to edges of L/2 would make about {estimate:.0} triangles, more \
                     than the {limit:.0} the memory budget allows"
                ),
                raise_l((estimate / limit).sqrt() * 1.2),
            ));
        }
        // The surface window's neighbour lists grow with the gather points (about 480
        // entries each at the default spacing, as 1 / spacing^2): the vertices, or nodes
        // L/3 apart (a maximal Poisson-disk set of spacing r holds about 0.7 / r^2 per unit
        // area) on a mesh finer than that. Refuse before subdividing into a mesh whose
        // lists could not be built.
        if let Window::Surface { spacing } = contrast.window {
            let node_spacing =
                f64::from(crate::contrast::surface::NODE_SPACING * contrast.stationarity);
            let nodes = 0.7 * mesh.surface_area() / (node_spacing * node_spacing);
            let vertices = (estimate / 2.0).max(mesh.positions.len() as f64);
            let vertices = if nodes <= crate::contrast::surface::MAX_NODE_SHARE * vertices {
                nodes
            } else {
                vertices
            };
            let per_vertex = 480.0 * f64::from(Window::DEFAULT_SPACING / spacing).powi(2);
            let entries = vertices * per_vertex;
            let limit = crate::contrast::surface::MAX_NEIGHBOURS as f64;
            if entries > 1.5 * limit {
                let mut remedies = raise_l((entries / limit).sqrt());
                remedies.push(Remedy::new(Setting::Window, Change::Set("tangent")));
                return Err(Error::too_large(
                    format!(
                        "the surface window would gather at about {vertices:.0} points, whose \
                         neighbour lists (about {entries:.0} entries) exceed the limit of \
                         {limit:.0}"
                    ),
                    remedies,
                ));
            }
        }
        let report = mesh.subdivide_to_max_edge(max_edge)?;
        let added = report.triangles_after - report.triangles_before;
        if added > 0 {
            info!(
                "subdivided edges longer than L/2 = {max_edge:.4}: {} -> {} triangles (+{added})",
                report.triangles_before, report.triangles_after
            );
        }
    } else if mesh.max_edge_length() > contrast.stationarity / finest / 2.0 {
        log::warn!(
            "edges up to {:.4} exceed L/2 = {:.4} (of the finest layer): the contrast field is \
             under-resolved",
            mesh.max_edge_length(),
            contrast.stationarity / finest / 2.0
        );
    }
    let added_triangles = mesh.triangles.len() - before;
    let mut tangents = if settings.noise.force_direction {
        TangentField::Direction(settings.noise.tangent_direction)
    } else {
        TangentField::for_mesh(&mesh, settings.noise.tangent_direction)
    };
    if let Some(map) = &settings.orientation_map {
        tangents = TangentField::Vertex(map.resolve(&mesh, &tangents)?);
    }
    let contrast_map = settings
        .contrast_map
        .as_ref()
        .map(|map| map.resolve(&mesh))
        .transpose()?;
    let frequency_scale = settings
        .frequency_map
        .as_ref()
        .map(|field| field.resolve(&mesh))
        .transpose()?;
    let dominance = settings
        .dominance_map
        .as_ref()
        .map(|map| map.resolve(&mesh))
        .transpose()?;
    let mut shaded = ShadedMesh::new(mesh, noise, tangents);
    shaded.contrast_map = contrast_map;
    shaded.frequency_scale = frequency_scale;
    shaded.dominance = dominance;
    shaded.weight = layer_specs[0].weight;
    shaded.layers = layer_specs
        .iter()
        .zip(noises)
        .zip(window_ratios)
        .skip(1)
        .map(|((spec, noise), window_ratio)| {
            let layer_contrast = ContrastConfig {
                stationarity: contrast.stationarity / window_ratio,
                ..contrast
            };
            NoiseLayer {
                sigma: noise.variance_3d().sqrt(),
                noise,
                weight: spec.weight,
                contrast: layer_contrast,
                vertex_contrast: None,
                surface_window: None,
            }
        })
        .collect();
    Ok(ConfiguredMesh {
        shaded,
        contrast,
        frame,
        frequency,
        added_triangles,
    })
}

impl PreparedMesh {
    /// The camera for this mesh and the job's view.
    pub fn camera(&self, settings: &JobSettings) -> Camera {
        let (lo, hi) = self.scene.bounds();
        Camera::frame(
            settings.camera,
            lo,
            hi,
            settings.render.width,
            settings.render.height,
        )
    }

    /// Renders the LUT-coloured, lit image, raw or normalized.
    pub fn render_rgb(
        &self,
        settings: &JobSettings,
        normalization: Normalization,
    ) -> image::RgbImage {
        self.render_rgb_with_progress(settings, normalization, &NoProgress)
    }

    /// [`PreparedMesh::render_rgb`], reporting the rows to `progress`.
    pub fn render_rgb_with_progress(
        &self,
        settings: &JobSettings,
        normalization: Normalization,
        progress: &dyn Progress,
    ) -> image::RgbImage {
        self.render_rgb_through(&self.camera(settings), settings, normalization, progress)
    }

    /// [`PreparedMesh::render_rgb_with_progress`] through another camera than the job's
    /// (a viewer's, a close-up, a view towards the horizon).
    pub fn render_rgb_through(
        &self,
        camera: &Camera,
        settings: &JobSettings,
        normalization: Normalization,
        progress: &dyn Progress,
    ) -> image::RgbImage {
        let shaded = &self.shaded;
        let tone = settings.tone;
        let stack = settings.render.filter.then(|| settings.lut.blur_stack());
        crate::render::render_rgb_with(
            &self.scene,
            camera,
            &settings.render,
            progress,
            || shaded.evaluators(),
            |evaluator, hit| match &stack {
                Some(stack) => {
                    let (v, lost) =
                        shaded.filtered_unit_value(evaluator, hit, normalization, &tone);
                    let c = tone.target_contrast;
                    stack.sample(lut_coordinate(v, c), c * lost.sqrt())
                }
                None => {
                    let v = shaded.unit_value(evaluator, hit, normalization, &tone);
                    settings.lut.sample(lut_coordinate(v, tone.target_contrast))
                }
            },
        )
    }

    /// The unit-variance noise field, one ray per pixel, unlit (for measurements; filtered by
    /// the pixel footprint with `settings.render.filter`).
    pub fn render_unit_field(
        &self,
        settings: &JobSettings,
        normalization: Normalization,
    ) -> MaskedField {
        let camera = self.camera(settings);
        let shaded = &self.shaded;
        let tone = settings.tone;
        crate::render::render_scalar_with(
            &self.scene,
            &camera,
            settings.render.width,
            settings.render.height,
            || shaded.evaluators(),
            |evaluator, hit| match settings.render.filter {
                true => {
                    shaded
                        .filtered_unit_value(evaluator, hit, normalization, &tone)
                        .0
                }
                false => shaded.unit_value(evaluator, hit, normalization, &tone),
            },
        )
    }
}
