//! `gabornorm render` and `gabornorm demo`: mesh renders through
//! [`gabornorm::pipeline`] and [`crate::backend::render_jobs`].

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::backend::{self, Backend};
use crate::demo;
use clap::{Args, ValueEnum};
use gabornorm::colour::{encode_srgb8, srgb_to_linear_vec3};
use gabornorm::contrast::{Estimator, Window};
use gabornorm::defaults;
use gabornorm::field::Field;
use gabornorm::image_io;
use gabornorm::lut::Lut;
use gabornorm::mesh::{ExternalFiles, LoadOptions, Mesh};
use gabornorm::noise::{ImpulseConfig, ImpulseCount, WeightDistribution};
use gabornorm::pipeline::{JobSettings, NoiseSettings, PreparedMesh, SpectrumChoice};
use gabornorm::render::{CameraSpec, Lighting, MaskedField, RenderSettings};
use gabornorm::shading::{Normalization, ToneParams, lut_coordinate};
use gabornorm::{Error, Result};
use glam::Vec3;
use log::info;

use super::{Bars, Size, ranges};

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum NormalizeArg {
    /// Raw noise (global sigma only).
    None,
    /// Per-vertex contrast, interpolated (the seed's Figure 4).
    Vertex,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EstimatorArg {
    /// Average 0.5 |n_c|^2 (quadrature envelope): few samples suffice.
    Envelope,
    /// Average n^2 (the paper's estimator).
    Squared,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum WindowArg {
    /// Samples on the surface, shared by all vertices.
    Surface,
    /// M samples per vertex in its tangent plane.
    Tangent,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CameraArg {
    /// Perspective orbit around the mesh (see --yaw, --pitch, --fov).
    Orbit,
    /// Orthographic view straight down -Y.
    Top,
}

/// What of the complex noise is shown.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum OutputArg {
    Value,
    Phase,
    Intensity,
}

/// The phase output's wave shape.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ProfileArg {
    Sine,
    Sawtooth,
    Square,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum WeightsArg {
    Bernoulli,
    Uniform,
}

/// Where a glTF file's external buffers may be read from.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum ExternalFilesArg {
    /// Regular files inside the mesh's (the preset's) folder: relative paths, no `..`, no
    /// links out.
    Inside,
    /// Any readable regular file (for assets you trust).
    Anywhere,
    /// None: only GLB binary chunks and data URIs.
    None,
}

/// Where images are rendered.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum BackendArg {
    /// A hardware GPU when one is usable, else the CPU (with a one-line warning).
    Auto,
    /// The GPU (any adapter, software included); an error when none is usable.
    Gpu,
    /// The CPU reference ray tracer.
    Cpu,
}

impl ExternalFilesArg {
    /// The policy this names (for a glTF file's URIs and a preset's files).
    pub fn policy(self) -> ExternalFiles {
        match self {
            ExternalFilesArg::Inside => ExternalFiles::InsideAssetFolder,
            ExternalFilesArg::Anywhere => ExternalFiles::Anywhere,
            ExternalFilesArg::None => ExternalFiles::Forbidden,
        }
    }

    /// The loader options that read external files as this says.
    pub fn load_options(self) -> LoadOptions {
        LoadOptions {
            external_files: self.policy(),
            ..LoadOptions::default()
        }
    }
}

impl BackendArg {
    pub fn backend(self) -> Backend {
        match self {
            BackendArg::Auto => Backend::Auto,
            BackendArg::Gpu => Backend::Gpu,
            BackendArg::Cpu => Backend::Cpu,
        }
    }
}

/// Options of `gabornorm render` shared by nothing else but kept apart for readability:
/// the noise, contrast and tone settings.
#[derive(Args, Debug, Clone, PartialEq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub struct NoiseArgs {
    /// Dominant frequency in cycles per world unit [default: 40 cycles across the bounding-box
    /// diagonal].
    #[arg(long, value_parser = ranges::positive, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frequency: Option<f32>,
    /// Orientation of the first lobe in the tangent frame, degrees.
    #[arg(long, default_value_t = 0.0, value_parser = ranges::finite, allow_negative_numbers = true)]
    pub orientation: f32,
    /// Lobe width (frequency standard deviation) relative to the frequency.
    #[arg(long, default_value_t = defaults::LOBE_WIDTH, value_parser = ranges::positive, allow_negative_numbers = true)]
    pub lobe_width: f32,
    /// Stationarity scale L (std of the Gaussian window), in wavelengths of the dominant
    /// frequency.
    #[arg(short = 'L', long = "stationarity", default_value_t = defaults::STATIONARITY_WAVELENGTHS, value_parser = ranges::positive, allow_negative_numbers = true)]
    pub stationarity: f32,
    /// Contrast estimator.
    #[arg(long, value_enum, default_value_t = EstimatorArg::Envelope)]
    pub estimator: EstimatorArg,
    /// Contrast window: samples on the surface shared by all vertices (one noise evaluation
    /// per sample), or M samples per vertex in its tangent plane (the paper's estimate).
    #[arg(long, value_enum, default_value_t = WindowArg::Surface)]
    pub window: WindowArg,
    /// Surface window: sample spacing, in units of L.
    #[arg(long, default_value_t = Window::DEFAULT_SPACING, value_parser = ranges::spacing, allow_negative_numbers = true)]
    pub window_spacing: f32,
    /// Tangent window: samples M per vertex.
    #[arg(long, default_value_t = defaults::TANGENT_SAMPLES, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub samples: u32,
    /// Contrast passes: 1 is the paper's real-time single pass; each further pass
    /// re-estimates the variance of the normalized noise (closer to stationary).
    #[arg(long, default_value_t = defaults::ITERATIONS, value_parser = clap::value_parser!(u32).range(1..=16))]
    pub iterations: u32,
    /// Expected impulses per kernel.
    #[arg(long, default_value_t = defaults::IMPULSES_PER_KERNEL, value_parser = ranges::impulses, allow_negative_numbers = true)]
    pub impulses: f32,
    /// Poisson impulse counts per cell (default: a fixed count per cell).
    #[arg(long)]
    pub poisson: bool,
    /// Impulse weight distribution.
    #[arg(long, value_enum, default_value_t = WeightsArg::Bernoulli)]
    pub weights: WeightsArg,
    /// Random seed.
    #[arg(long, default_value_t = defaults::SEED)]
    pub seed: u32,
    /// Output contrast: LUT coordinate = 0.5 + contrast x (unit-variance noise).
    #[arg(long = "contrast", default_value_t = defaults::TARGET_CONTRAST, value_parser = ranges::contrast, allow_negative_numbers = true)]
    #[serde(rename = "contrast")]
    pub target_contrast: f32,
    /// What of the complex noise is shown: the normalized value, the phase (constant
    /// contrast by construction) or the intensity (modulus over the local contrast).
    /// (`--output` names the output file.)
    #[arg(long, value_enum, default_value_t = OutputArg::Value)]
    pub noise_output: OutputArg,
    /// The phase output's profile.
    #[arg(long, value_enum, default_value_t = ProfileArg::Sine)]
    pub phase_profile: ProfileArg,
    /// Contrast floor as a fraction of the global sigma (the paper's minC).
    #[arg(long, default_value_t = defaults::MIN_CONTRAST, value_parser = ranges::unit, allow_negative_numbers = true)]
    pub min_contrast: f32,
    /// Tangent field: "uv" (mesh UVs when present, else x), or an axis x, y, z, or "X,Y,Z".
    #[arg(long, default_value = "uv")]
    pub tangent: String,
    /// Do not subdivide edges longer than L/2 (only warn).
    #[arg(long)]
    pub no_subdivide: bool,
    /// Contrast map (the seed's controlled variance), multiplying the normalized noise
    /// before the LUT: attribute:NAME (a vertex attribute: a scalar, or a colour's
    /// luminance, e.g. attribute:COLOR_0) or a grayscale image read through the mesh's UVs.
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contrast_map: Option<String>,
    /// Orientation field of tangent-frame spectra (the seed's Fig. 12 on a surface):
    /// attribute:NAME or a grayscale image, whose value v turns the tangent field by v x 180
    /// degrees, or direction:NAME, a 3-component attribute used as the direction itself.
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub orientation_map: Option<String>,
    /// Frequency field (the seed's Fig. 12 on a surface): attribute:NAME or a grayscale
    /// image whose value v in [0, 1] scales the spectrum's frequencies by LOW (HIGH/LOW)^v,
    /// the kernel envelope unchanged (see --frequency-range).
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frequency_map: Option<String>,
    /// The frequency scales LOW:HIGH where a frequency map is 0 and 1, each in [0.25, 4].
    #[arg(long, default_value = FREQUENCY_RANGE, value_parser = ranges::scale_range)]
    pub frequency_range: String,
    /// Layered noise (the seed's Fig. 17, 16b,c), each layer normalized separately with L in
    /// its own wavelengths: single; octaves:N[:LACUNARITY[:GAIN]] (fractal, lacunarity 2,
    /// gain 0.5 by default); lobes (one layer per lobe pair of a lobe spectrum); scales (the
    /// lobe pairs of each frequency together, e.g. hexa-multiscale). At most 4 layers.
    #[arg(long, default_value = "single", value_parser = ranges::layering)]
    pub layers: String,
    /// Which layer dominates where (Fig. 16b,c): attribute:NAME or a grayscale image, 0 the
    /// first layer only, 1 the others only.
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dominance_map: Option<String>,
}

/// The look of a render: spectrum, noise, contrast, tone, LUT, camera and image. What a
/// preset file holds ([`super::preset`]), shared by `render` and `view`.
#[derive(Args, Debug, Clone, PartialEq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub struct LookArgs {
    /// Spectrum: bilobe, ring, quadri, quadri-aligned, hexa, hexa-multiscale, solid, or a PSD
    /// image (grayscale, DC at the centre, borders at twice the frequency).
    #[arg(long, default_value = "bilobe")]
    pub psd: String,
    /// Normalization.
    #[arg(long, value_enum, default_value_t = NormalizeArg::Vertex)]
    pub normalize: NormalizeArg,
    /// Colour LUT: gray, boot, hat, spots, stripes, heat, or a PNG strip.
    #[arg(long, default_value = "gray")]
    pub lut: String,
    /// Image size, WIDTHxHEIGHT or one number for a square (`view`: the window's size).
    #[arg(long, default_value_t = Size::square(defaults::IMAGE_SIDE))]
    #[serde(serialize_with = "super::preset::as_text")]
    pub size: Size,
    /// Camera.
    #[arg(long, value_enum, default_value_t = CameraArg::Orbit)]
    pub camera: CameraArg,
    /// Orbit yaw, degrees.
    #[arg(long, default_value_t = defaults::ORBIT_YAW_DEG, value_parser = ranges::finite, allow_negative_numbers = true)]
    pub yaw: f32,
    /// Orbit pitch, degrees.
    #[arg(long, default_value_t = defaults::ORBIT_PITCH_DEG, value_parser = ranges::finite, allow_negative_numbers = true)]
    pub pitch: f32,
    /// Orbit field of view, degrees.
    #[arg(long, default_value_t = defaults::ORBIT_FOV_DEG, value_parser = ranges::fov, allow_negative_numbers = true)]
    pub fov: f32,
    /// Supersampling: N x N samples per pixel.
    #[arg(long, default_value_t = defaults::SUPERSAMPLING, value_parser = clap::value_parser!(u32).range(1..=16))]
    pub supersampling: u32,
    /// No lighting: the LUT colour as is.
    #[arg(long)]
    pub unlit: bool,
    /// Filter the noise by each sample's footprint (Lagae & Drettakis 2011): distant and
    /// grazing surfaces fade to the pattern's mean colour instead of aliasing, with the LUT
    /// blurred by the detail the filter removed. `bake`: the texel's footprint.
    #[arg(long)]
    pub filter: bool,
    #[command(flatten)]
    #[serde(flatten)]
    pub noise: NoiseArgs,
}

/// `--frequency-range`'s default.
const FREQUENCY_RANGE: &str = "0.5:2";

/// Options of `gabornorm render`.
#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Mesh file (.obj, .gltf, .glb).
    pub mesh: PathBuf,
    /// Output PNG.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Preset file (JSON, as the viewer saves it): its options apply first, the command
    /// line's after (they win).
    #[arg(long)]
    pub preset: Option<PathBuf>,
    /// Write raw and normalized side by side.
    #[arg(long)]
    pub compare: bool,
    /// Write the LUT coordinate as 16-bit gray (unlit, one sample per pixel) for measurements.
    #[arg(long = "16bit")]
    pub sixteen_bit: bool,
    /// Renderer: auto (a hardware GPU if present, else the CPU), gpu (any adapter, software
    /// included), cpu (the reference ray tracer).
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    pub backend: BackendArg,
    /// Where a glTF file's external buffers and images, and a preset's files, may be read
    /// from (a glTF file's folder, the preset's).
    #[arg(long, value_enum, default_value_t = ExternalFilesArg::Inside)]
    pub external_files: ExternalFilesArg,
    #[command(flatten)]
    pub look: LookArgs,
}

/// Options of `gabornorm demo`.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(default_value = "out/demo")]
    pub dir: PathBuf,
    /// Image side (each half of the side-by-side images).
    #[arg(long, default_value_t = defaults::IMAGE_SIDE, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub size: u32,
    /// Folder with boot.obj and hat.obj (generated in memory where missing).
    #[arg(long, default_value = "meshes")]
    pub meshes: PathBuf,
    /// Supersampling: N x N samples per pixel.
    #[arg(long, default_value_t = defaults::SUPERSAMPLING, value_parser = clap::value_parser!(u32).range(1..=16))]
    pub supersampling: u32,
    /// Renderer (see `render --help`).
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    pub backend: BackendArg,
}

fn parse_tangent(text: &str) -> Result<(Vec3, bool)> {
    let axis = |v: Vec3| Ok((v, true));
    match text {
        "uv" => Ok((Vec3::X, false)),
        "x" => axis(Vec3::X),
        "y" => axis(Vec3::Y),
        "z" => axis(Vec3::Z),
        other => {
            let parts: Vec<f32> = other
                .split(',')
                .map(|p| p.trim().parse::<f32>())
                .collect::<std::result::Result<_, _>>()
                .map_err(|_| {
                    Error::param(format!("tangent '{other}' is not uv, x, y, z or X,Y,Z"))
                })?;
            match parts[..] {
                [x, y, z] if Vec3::new(x, y, z).length() > 0.0 => axis(Vec3::new(x, y, z)),
                _ => Err(Error::param(format!(
                    "tangent '{other}' must be three numbers, not all zero"
                ))),
            }
        }
    }
}

impl NoiseArgs {
    /// The tone: target contrast, contrast floor and output.
    pub fn tone(&self) -> ToneParams {
        use gabornorm::shading::{NoiseOutput, PhaseProfile};
        ToneParams {
            target_contrast: self.target_contrast,
            min_contrast: self.min_contrast,
            output: match (self.noise_output, self.phase_profile) {
                (OutputArg::Value, _) => NoiseOutput::Value,
                (OutputArg::Intensity, _) => NoiseOutput::Intensity,
                (OutputArg::Phase, ProfileArg::Sine) => NoiseOutput::Phase(PhaseProfile::Sine),
                (OutputArg::Phase, ProfileArg::Sawtooth) => {
                    NoiseOutput::Phase(PhaseProfile::Sawtooth)
                }
                (OutputArg::Phase, ProfileArg::Square) => NoiseOutput::Phase(PhaseProfile::Square),
            },
        }
    }

    /// The noise, contrast and tone of a job (the rest at its defaults).
    fn job(&self, spectrum: SpectrumChoice) -> Result<JobSettings> {
        let (tangent_direction, force_direction) = parse_tangent(&self.tangent)?;
        // Not an error: a preset holds every option, the default range included.
        if self.frequency_map.is_none() && self.frequency_range != FREQUENCY_RANGE {
            log::warn!(
                "--frequency-range {} has no effect without --frequency-map",
                self.frequency_range
            );
        }
        Ok(JobSettings {
            noise: NoiseSettings {
                spectrum,
                frequency: self.frequency,
                orientation_deg: self.orientation,
                relative_width: self.lobe_width,
                impulses: ImpulseConfig {
                    impulses_per_kernel: self.impulses,
                    count: if self.poisson {
                        ImpulseCount::Poisson
                    } else {
                        ImpulseCount::Fixed
                    },
                    weights: match self.weights {
                        WeightsArg::Bernoulli => WeightDistribution::Bernoulli,
                        WeightsArg::Uniform => WeightDistribution::Uniform,
                    },
                    seed: self.seed,
                },
                tangent_direction,
                force_direction,
            },
            stationarity_wavelengths: self.stationarity,
            estimator: match self.estimator {
                EstimatorArg::Envelope => Estimator::Envelope,
                EstimatorArg::Squared => Estimator::Squared,
            },
            window: match self.window {
                WindowArg::Surface => Window::Surface {
                    spacing: self.window_spacing,
                },
                WindowArg::Tangent => Window::Tangent,
            },
            samples: self.samples,
            iterations: self.iterations,
            tone: self.tone(),
            subdivide: !self.no_subdivide,
            contrast_map: self
                .contrast_map
                .as_deref()
                .map(gabornorm::maps::VertexMap::parse)
                .transpose()?,
            orientation_map: self
                .orientation_map
                .as_deref()
                .map(gabornorm::maps::OrientationMap::parse)
                .transpose()?,
            frequency_map: self
                .frequency_map
                .as_deref()
                .map(|spec| {
                    let map = gabornorm::maps::VertexMap::parse(spec)?;
                    let range =
                        ranges::parse_scale_range(&self.frequency_range).map_err(Error::param)?;
                    gabornorm::maps::FrequencyMap::new(map, range)
                })
                .transpose()?,
            layering: gabornorm::layers::Layering::parse(&self.layers)?,
            dominance_map: self
                .dominance_map
                .as_deref()
                .map(gabornorm::maps::VertexMap::parse)
                .transpose()?,
            ..JobSettings::default()
        })
    }
}

impl RenderArgs {
    /// The job these arguments describe (validated where cheap).
    pub fn job(&self) -> Result<JobSettings> {
        self.look.job()
    }
}

impl LookArgs {
    /// The job these options describe (validated where cheap).
    pub fn job(&self) -> Result<JobSettings> {
        let mut job = self.noise.job(SpectrumChoice::parse(&self.psd)?)?;
        job.lut = Lut::parse(&self.lut)?;
        job.camera = match self.camera {
            CameraArg::Orbit => CameraSpec::Orbit {
                yaw_deg: self.yaw,
                pitch_deg: self.pitch,
                fov_deg: self.fov,
            },
            CameraArg::Top => CameraSpec::Top,
        };
        job.render = RenderSettings {
            width: self.size.width,
            height: self.size.height,
            supersampling: self.supersampling,
            lighting: if self.unlit {
                Lighting::Unlit
            } else {
                Lighting::default()
            },
            filter: self.filter,
            ..RenderSettings::default()
        };
        job.render.validate()?;
        Ok(job)
    }
}

/// The LUT coordinate of a unit-variance field, 0 where the surface is not seen.
fn lut_coordinates(unit: &MaskedField, target_contrast: f32) -> Field {
    Field {
        data: unit
            .field
            .data
            .iter()
            .zip(&unit.covered)
            .map(|(&v, &covered)| {
                if covered {
                    lut_coordinate(v, target_contrast)
                } else {
                    0.0
                }
            })
            .collect(),
        ..unit.field.clone()
    }
}

pub fn render(args: &RenderArgs) -> Result<()> {
    // Everything that can be checked cheaply is checked before loading or computing.
    image_io::check_png_output(&args.output)?;
    let job = args.job()?;
    let backend = args.backend.backend();
    // Fail fast on `--backend gpu` without an adapter, before the heavy preparation.
    crate::backend::select(backend)?;
    let start = Instant::now();
    let mesh = Mesh::load_with(&args.mesh, &args.external_files.load_options())?;
    info!(
        "{}: {} vertices, {} triangles",
        args.mesh.display(),
        mesh.positions.len(),
        mesh.triangles.len()
    );
    let bars = Bars::new();
    let prepared = gabornorm::pipeline::prepare_with_progress(mesh, &job, &bars)
        .map_err(|e| e.in_file(&args.mesh))?;
    report_prepared(&args.mesh, &prepared);
    let normalization = match args.look.normalize {
        NormalizeArg::None => Normalization::None,
        NormalizeArg::Vertex => Normalization::Vertex,
    };
    let normalizations = if args.compare {
        vec![Normalization::None, Normalization::Vertex]
    } else {
        vec![normalization]
    };
    if args.sixteen_bit {
        let fields = normalizations
            .iter()
            .map(|&n| {
                let unit = backend::render_unit_field_job(&prepared, &job, n, backend)?;
                if unit.covered_count() == 0 {
                    return Err(covers_no_pixel(&args.mesh));
                }
                Ok(lut_coordinates(&unit, job.tone.target_contrast))
            })
            .collect::<Result<Vec<_>>>()?;
        let field = match &fields[..] {
            [raw, normalized] => Field::side_by_side(raw, normalized),
            [one] => one.clone(),
            _ => unreachable!("one or two normalizations"),
        };
        image_io::write_gray16(&args.output, &field, 0.0, 1.0)?;
    } else {
        let images = backend::render_jobs(&prepared, &job, &normalizations, backend, &bars)?;
        // What a pixel where every ray misses holds (the renderers encode like this).
        let background = encode_srgb8(srgb_to_linear_vec3(job.render.background));
        if images
            .iter()
            .all(|image| image.pixels().all(|p| p.0 == background))
        {
            return Err(covers_no_pixel(&args.mesh));
        }
        let image = match &images[..] {
            [raw, normalized] => image_io::side_by_side(raw, normalized, 0, ::image::Rgb([0; 3])),
            [one] => one.clone(),
            _ => unreachable!("one or two normalizations"),
        };
        image_io::write_rgb8(&args.output, &image)?;
    }
    crate::say!(
        "wrote {} in {:.1} s",
        args.output.display(),
        start.elapsed().as_secs_f32()
    );
    Ok(())
}

/// A render that would write a blank file is refused.
fn covers_no_pixel(mesh: &Path) -> Error {
    Error::mesh(
        mesh,
        "the render covers no pixel (the mesh is seen edge-on or is degenerate); nothing written",
    )
}

fn report_prepared(path: &Path, prepared: &PreparedMesh) {
    let c = prepared.shaded.vertex_contrast.as_deref().unwrap_or(&[]);
    let mean = c.iter().sum::<f32>() / c.len().max(1) as f32;
    let cv = (c.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / c.len().max(1) as f32).sqrt()
        / mean.max(f32::MIN_POSITIVE);
    if prepared.added_triangles > 0 {
        crate::say!(
            "{}: subdivision added {} triangles (edges <= L/2)",
            path.display(),
            prepared.added_triangles
        );
    }
    let scale = prepared.frame.scale as f32;
    info!(
        "frequency {:.3} cycles/unit, L = {:.4} units, kernel radius {:.4}; vertex contrast CV {:.3}",
        prepared.frequency,
        prepared.contrast.stationarity * scale,
        prepared.shaded.noise.radius() * scale,
        cv
    );
}

pub fn demo(args: &DemoArgs) -> Result<()> {
    std::fs::create_dir_all(&args.dir).map_err(|e| Error::io(&args.dir, e))?;
    let backend = args.backend.backend();
    crate::backend::select(backend)?;
    let bars = Bars::new();
    for demo::DemoScene { name, job } in demo::demo_scenes(args.size, args.supersampling) {
        let start = Instant::now();
        let mesh = demo::demo_mesh(&args.meshes, name)?;
        let prepared = gabornorm::pipeline::prepare_with_progress(mesh, &job, &bars)?;
        let images = backend::render_jobs(
            &prepared,
            &job,
            &[Normalization::None, Normalization::Vertex],
            backend,
            &bars,
        )?;
        let [raw, normalized] = &images[..] else {
            unreachable!("two normalizations, two images")
        };
        for (suffix, image) in [("raw", raw), ("normalized", normalized)] {
            image_io::write_rgb8(args.dir.join(format!("{name}_{suffix}.png")), image)?;
        }
        // Below the two renders, their local contrast: what the eye judges at a glance.
        let [raw_contrast, normalized_contrast] = [Normalization::None, Normalization::Vertex]
            .map(|n| demo::local_contrast_image(&prepared, &job, n));
        let compare = gabornorm::plots::grid(
            &[
                raw.clone(),
                normalized.clone(),
                gabornorm::plots::labelled(raw_contrast, "local contrast, raw"),
                gabornorm::plots::labelled(normalized_contrast, "local contrast, normalized"),
            ],
            2,
            0,
            ::image::Rgb([0; 3]),
        );
        let path = args.dir.join(format!("{name}_compare.png"));
        image_io::write_rgb8(&path, &compare)?;
        crate::say!(
            "wrote {} (raw | normalized, their local contrast below) in {:.1} s",
            path.display(),
            start.elapsed().as_secs_f32()
        );
    }
    Ok(())
}
