//! The command-line interface: argument parsing and the `render`, `demo`, `diff`, `synth`,
//! `spectrum`, `figures` and `generate-meshes` commands. Every failure becomes one line on stderr and a non-zero exit.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, Parser, Subcommand, ValueEnum};
use glam::Vec3;
use log::info;

use crate::contrast::{Estimator, Window};
use crate::error::{Error, Result};
use crate::gpu::{Backend, render_jobs, render_unit_field_job};
use crate::image_io;
use crate::lut::Lut;
use crate::mesh::{Mesh, generate};
use crate::noise::{ImpulseConfig, ImpulseCount, WeightDistribution};
use crate::pipeline::{JobSettings, NoiseSettings, PreparedMesh, SpectrumChoice, prepare};
use crate::render::{CameraSpec, Lighting, RenderSettings, ScalarImage};
use crate::shading::{Normalization, ToneParams, lut_coordinate};

/// Stationary procedural Gabor noise on meshes (Neyret & Heitz 2016).
#[derive(Parser, Debug)]
#[command(name = "gabornorm", version, about, long_about = None)]
pub struct Cli {
    /// Log more (-v: info, -vv: debug).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a mesh (OBJ, glTF, GLB) with surface Gabor noise.
    Render(RenderArgs),
    /// Render the boot and the hat, raw vs normalized, into a folder.
    Demo(DemoArgs),
    /// Compare two images (FLIP and per-pixel statistics); exits non-zero above the
    /// threshold.
    Diff(crate::imgdiff::DiffArgs),
    /// Synthesize an image-space noise (random-phase Fourier), raw or renormalized.
    Synth(crate::figures::SynthArgs),
    /// Plot the power spectrum and the spectrum of variance of a noise or an image.
    Spectrum(crate::figures::SpectrumArgs),
    /// Regenerate every figure of the seed (PNG + index.md/index.html).
    Figures(crate::figures::FiguresArgs),
    /// Regenerate the procedural meshes (boot, hat, plane, sphere) as OBJ files.
    GenerateMeshes {
        /// Output folder.
        #[arg(default_value = "meshes")]
        dir: PathBuf,
    },
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum NormalizeArg {
    /// Raw noise (global sigma only).
    None,
    /// Per-vertex contrast, interpolated (the seed's Figure 4).
    Vertex,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum EstimatorArg {
    /// Average 0.5 |n_c|^2 (quadrature envelope): few samples suffice.
    Envelope,
    /// Average n^2 (the paper's estimator).
    Squared,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum WindowArg {
    /// Samples on the surface, shared by all vertices.
    Surface,
    /// M samples per vertex in its tangent plane.
    Tangent,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum CameraArg {
    /// Perspective orbit around the mesh (see --yaw, --pitch, --fov).
    Orbit,
    /// Orthographic view straight down -Y.
    Top,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum WeightsArg {
    Bernoulli,
    Uniform,
}

/// Options shared by `render` and `demo`.
#[derive(Args, Debug, Clone)]
pub struct NoiseArgs {
    /// Dominant frequency in cycles per world unit [default: 40 cycles across the bounding-box
    /// diagonal].
    #[arg(long)]
    pub frequency: Option<f32>,
    /// Orientation of the first lobe in the tangent frame, degrees.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub orientation: f32,
    /// Lobe width (frequency standard deviation) relative to the frequency.
    #[arg(long, default_value_t = 0.125)]
    pub lobe_width: f32,
    /// Stationarity scale L (std of the Gaussian window), in wavelengths of the dominant
    /// frequency.
    #[arg(short = 'L', long = "stationarity", default_value_t = 2.0)]
    pub stationarity: f32,
    /// Contrast estimator.
    #[arg(long, value_enum, default_value_t = EstimatorArg::Envelope)]
    pub estimator: EstimatorArg,
    /// Contrast window: samples on the surface shared by all vertices (one noise evaluation
    /// per sample), or M samples per vertex in its tangent plane (the paper's estimate).
    #[arg(long, value_enum, default_value_t = WindowArg::Surface)]
    pub window: WindowArg,
    /// Surface window: sample spacing, in units of L.
    #[arg(long, default_value_t = Window::DEFAULT_SPACING)]
    pub window_spacing: f32,
    /// Tangent window: samples M per vertex.
    #[arg(long, default_value_t = 64)]
    pub samples: u32,
    /// Contrast passes: 1 is the paper's real-time single pass; each further pass
    /// re-estimates the variance of the normalized noise (closer to stationary).
    #[arg(long, default_value_t = 5)]
    pub iterations: u32,
    /// Expected impulses per kernel.
    #[arg(long, default_value_t = 32.0)]
    pub impulses: f32,
    /// Poisson impulse counts per cell (default: a fixed count per cell).
    #[arg(long)]
    pub poisson: bool,
    /// Impulse weight distribution.
    #[arg(long, value_enum, default_value_t = WeightsArg::Bernoulli)]
    pub weights: WeightsArg,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u32,
    /// Output contrast: LUT coordinate = 0.5 + contrast x (unit-variance noise).
    #[arg(long = "contrast", default_value_t = 0.2)]
    pub target_contrast: f32,
    /// Contrast floor as a fraction of the global sigma (the paper's minC).
    #[arg(long, default_value_t = 0.1)]
    pub min_contrast: f32,
    /// Tangent field: "uv" (mesh UVs when present, else x), or an axis x, y, z, or "X,Y,Z".
    #[arg(long, default_value = "uv")]
    pub tangent: String,
    /// Do not subdivide edges longer than L/2 (only warn).
    #[arg(long)]
    pub no_subdivide: bool,
}

/// Options of `gabornorm render`.
#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Mesh file (.obj, .gltf, .glb).
    pub mesh: PathBuf,
    /// Output PNG.
    #[arg(short, long)]
    pub output: PathBuf,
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
    /// Image size, WIDTHxHEIGHT or one number for a square.
    #[arg(long, default_value = "512x512", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Camera.
    #[arg(long, value_enum, default_value_t = CameraArg::Orbit)]
    pub camera: CameraArg,
    /// Orbit yaw, degrees.
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    pub yaw: f32,
    /// Orbit pitch, degrees.
    #[arg(long, default_value_t = 25.0, allow_negative_numbers = true)]
    pub pitch: f32,
    /// Orbit field of view, degrees.
    #[arg(long, default_value_t = 35.0)]
    pub fov: f32,
    /// Supersampling: N x N samples per pixel.
    #[arg(long, default_value_t = 2)]
    pub supersampling: u32,
    /// No lighting: the LUT colour as is.
    #[arg(long)]
    pub unlit: bool,
    /// Write raw and normalized side by side.
    #[arg(long)]
    pub compare: bool,
    /// Write the LUT coordinate as 16-bit gray (unlit, one sample per pixel) for measurements.
    #[arg(long = "16bit")]
    pub sixteen_bit: bool,
    /// Renderer: auto (a hardware GPU if present, else the CPU), gpu (any adapter, software
    /// included), cpu (the reference ray tracer).
    #[arg(long, value_enum, default_value_t = Backend::Auto)]
    pub backend: Backend,
    #[command(flatten)]
    pub noise: NoiseArgs,
}

/// Options of `gabornorm demo`.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(default_value = "out/demo")]
    pub dir: PathBuf,
    /// Image side (each half of the side-by-side images).
    #[arg(long, default_value_t = 512)]
    pub size: u32,
    /// Folder with boot.obj and hat.obj (generated in memory where missing).
    #[arg(long, default_value = "meshes")]
    pub meshes: PathBuf,
    /// Supersampling: N x N samples per pixel.
    #[arg(long, default_value_t = 2)]
    pub supersampling: u32,
    /// Renderer (see `render --help`).
    #[arg(long, value_enum, default_value_t = Backend::Auto)]
    pub backend: Backend,
}

fn parse_size(text: &str) -> std::result::Result<(u32, u32), String> {
    let parse = |s: &str| {
        s.trim()
            .parse::<u32>()
            .map_err(|_| format!("'{text}' is not a size like 512x512"))
    };
    match text.split_once(['x', 'X']) {
        Some((w, h)) => Ok((parse(w)?, parse(h)?)),
        None => {
            let side = parse(text)?;
            Ok((side, side))
        }
    }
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
    fn job(&self, spectrum: SpectrumChoice) -> Result<JobSettings> {
        let (tangent_direction, force_direction) = parse_tangent(&self.tangent)?;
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
            tone: ToneParams {
                target_contrast: self.target_contrast,
                min_contrast: self.min_contrast,
            },
            subdivide: !self.no_subdivide,
            ..JobSettings::default()
        })
    }
}

/// Runs a parsed command line. `Ok(false)` means the command ran but its check failed
/// (`diff` above the tolerance, already reported): exit non-zero without another message.
pub fn run(cli: Cli) -> Result<bool> {
    match cli.command {
        Command::Render(args) => render(&args).map(|()| true),
        Command::Demo(args) => demo(&args).map(|()| true),
        Command::Diff(args) => crate::imgdiff::run_diff(&args),
        Command::Synth(args) => crate::figures::run_synth(&args).map(|()| true),
        Command::Spectrum(args) => crate::figures::run_spectrum(&args).map(|()| true),
        Command::Figures(args) => crate::figures::run_figures(&args).map(|()| true),
        Command::GenerateMeshes { dir } => {
            std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
            for path in generate::write_all(&dir)? {
                println!("wrote {}", path.display());
            }
            Ok(true)
        }
    }
}

fn check_png_output(path: &Path) -> Result<()> {
    let is_png = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if !is_png {
        return Err(Error::image(path, "the output must be a .png file"));
    }
    // Fail before any work when the output folder does not exist.
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(dir) = parent.filter(|dir| !dir.is_dir()) {
        return Err(Error::image(
            path,
            format!("the output folder {} does not exist", dir.display()),
        ));
    }
    Ok(())
}

fn render(args: &RenderArgs) -> Result<()> {
    // Everything that can be checked cheaply is checked before loading or computing.
    check_png_output(&args.output)?;
    let spectrum = SpectrumChoice::parse(&args.psd)?;
    let mut job = args.noise.job(spectrum)?;
    job.lut = Lut::parse(&args.lut)?;
    job.camera = match args.camera {
        CameraArg::Orbit => CameraSpec::Orbit {
            yaw_deg: args.yaw,
            pitch_deg: args.pitch,
            fov_deg: args.fov,
        },
        CameraArg::Top => CameraSpec::Top,
    };
    job.render = RenderSettings {
        width: args.size.0,
        height: args.size.1,
        supersampling: args.supersampling,
        lighting: if args.unlit {
            Lighting::Unlit
        } else {
            Lighting::default()
        },
        progress: true,
        ..RenderSettings::default()
    };
    job.render.validate()?;

    // Fail fast on `--backend gpu` without an adapter, before the heavy preparation.
    crate::gpu::backend::select(args.backend)?;
    let start = Instant::now();
    let mesh = Mesh::load(&args.mesh)?;
    info!(
        "{}: {} vertices, {} triangles",
        args.mesh.display(),
        mesh.positions.len(),
        mesh.triangles.len()
    );
    let prepared = prepare(mesh, &job, true)?;
    report_prepared(&args.mesh, &prepared);
    let normalization = match args.normalize {
        NormalizeArg::None => Normalization::None,
        NormalizeArg::Vertex => Normalization::Vertex,
    };
    if args.sixteen_bit {
        let to_u16 = |field: ScalarImage| -> Vec<u16> {
            field
                .values
                .iter()
                .zip(&field.covered)
                .map(|(&v, &covered)| {
                    if covered {
                        (lut_coordinate(v, job.tone.target_contrast) * 65535.0).round() as u16
                    } else {
                        0
                    }
                })
                .collect()
        };
        let field = |n| render_unit_field_job(&prepared, &job, n, args.backend).map(to_u16);
        let (w, h) = (job.render.width, job.render.height);
        let (width, values) = if args.compare {
            let raw = field(Normalization::None)?;
            let normalized = field(Normalization::Vertex)?;
            (2 * w, side_by_side_gray(&raw, &normalized, w, h))
        } else {
            (w, field(normalization)?)
        };
        image_io::write_gray16(&args.output, width, h, &values)?;
    } else {
        let image = if args.compare {
            let images = render_jobs(
                &prepared,
                &job,
                &[Normalization::None, Normalization::Vertex],
                args.backend,
            )?;
            image_io::side_by_side(&images[0], &images[1], 0, image::Rgb([0, 0, 0]))
        } else {
            render_jobs(&prepared, &job, &[normalization], args.backend)?.remove(0)
        };
        image_io::write_rgb8(&args.output, &image)?;
    }
    println!(
        "wrote {} in {:.1} s",
        args.output.display(),
        start.elapsed().as_secs_f32()
    );
    Ok(())
}

fn side_by_side_gray(left: &[u16], right: &[u16], w: u32, h: u32) -> Vec<u16> {
    let w = w as usize;
    let mut out = Vec::with_capacity(2 * w * h as usize);
    for y in 0..h as usize {
        out.extend_from_slice(&left[y * w..(y + 1) * w]);
        out.extend_from_slice(&right[y * w..(y + 1) * w]);
    }
    out
}

fn report_prepared(path: &Path, prepared: &PreparedMesh) {
    let c = prepared.shaded.vertex_contrast.as_deref().unwrap_or(&[]);
    let mean = c.iter().sum::<f32>() / c.len().max(1) as f32;
    let cv = (c.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / c.len().max(1) as f32).sqrt()
        / mean.max(f32::MIN_POSITIVE);
    if prepared.added_triangles > 0 {
        println!(
            "{}: subdivision added {} triangles (edges <= L/2)",
            path.display(),
            prepared.added_triangles
        );
    }
    info!(
        "frequency {:.3} cycles/unit, L = {:.4} units, kernel radius {:.4}; vertex contrast CV {:.3}",
        prepared.frequency,
        prepared.contrast.stationarity,
        prepared.shaded.noise.radius(),
        cv
    );
}

/// The demo's two scenes (the seed's Figure 4, middle and right): mesh name and job.
/// Narrow lobes (1/12.5 of the frequency) make the raw contrast oscillations plain to see.
pub fn demo_scenes(size: u32, supersampling: u32) -> Result<Vec<(&'static str, JobSettings)>> {
    let scene = |spectrum, lut, yaw_deg, pitch_deg| -> Result<JobSettings> {
        let mut job = NoiseArgs::defaults().job(spectrum)?;
        job.noise.frequency = Some(30.0);
        job.noise.relative_width = 0.08;
        job.stationarity_wavelengths = 1.5;
        job.lut = lut;
        job.camera = CameraSpec::Orbit {
            yaw_deg,
            pitch_deg,
            fov_deg: 27.0,
        };
        job.render = RenderSettings {
            width: size,
            height: size,
            supersampling,
            progress: true,
            ..RenderSettings::default()
        };
        Ok(job)
    };
    Ok(vec![
        (
            "boot",
            scene(SpectrumChoice::Hexa, Lut::boot(), 120.0, 20.0)?,
        ),
        ("hat", scene(SpectrumChoice::Ring, Lut::hat(), 20.0, 30.0)?),
    ])
}

/// Loads `dir/NAME.obj`, or generates the procedural model in memory when it is missing.
pub fn demo_mesh(dir: &Path, name: &str) -> Result<Mesh> {
    let path = dir.join(format!("{name}.obj"));
    if path.is_file() {
        return Mesh::load(&path);
    }
    info!(
        "{} not found: generating the {name} in memory",
        path.display()
    );
    Ok(match name {
        "boot" => generate::boot(generate::DEFAULT_BOOT_RESOLUTION),
        _ => generate::hat(generate::DEFAULT_HAT_RESOLUTION),
    })
}

fn demo(args: &DemoArgs) -> Result<()> {
    std::fs::create_dir_all(&args.dir).map_err(|e| Error::io(&args.dir, e))?;
    crate::gpu::backend::select(args.backend)?;
    for (name, job) in demo_scenes(args.size, args.supersampling)? {
        let start = Instant::now();
        let mesh = demo_mesh(&args.meshes, name)?;
        let prepared = prepare(mesh, &job, true)?;
        let mut images = render_jobs(
            &prepared,
            &job,
            &[Normalization::None, Normalization::Vertex],
            args.backend,
        )?;
        let normalized = images.pop().unwrap_or_default();
        let raw = images.pop().unwrap_or_default();
        for (suffix, image) in [("raw", &raw), ("normalized", &normalized)] {
            image_io::write_rgb8(args.dir.join(format!("{name}_{suffix}.png")), image)?;
        }
        let compare = image_io::side_by_side(&raw, &normalized, 0, image::Rgb([0, 0, 0]));
        let path = args.dir.join(format!("{name}_compare.png"));
        image_io::write_rgb8(&path, &compare)?;
        println!(
            "wrote {} (raw | normalized) in {:.1} s",
            path.display(),
            start.elapsed().as_secs_f32()
        );
    }
    Ok(())
}

impl NoiseArgs {
    /// The defaults of every noise option (what `demo` uses).
    pub fn defaults() -> NoiseArgs {
        #[derive(Parser)]
        struct Wrapper {
            #[command(flatten)]
            noise: NoiseArgs,
        }
        Wrapper::parse_from(["gabornorm"]).noise
    }
}
