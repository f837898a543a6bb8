//! Every default of gabornorm in one place: the noise, contrast, tone and view settings of a
//! mesh render (what [`JobSettings::default`] and the command line's defaults are), the
//! image-space defaults of `synth` and `spectrum`, and the two demo scenes (the boot and
//! the hat of the seed's Fig. 4) that `gabornorm demo`, the figures, the tests and the
//! benchmarks share.
//!
//! [`JobSettings::default`]: crate::pipeline::JobSettings

use std::path::Path;

use crate::error::Result;
use crate::lut::Lut;
use crate::mesh::{Mesh, generate};
use crate::pipeline::{JobSettings, SpectrumChoice};
use crate::render::{CameraSpec, RenderSettings};

// ---- surface noise

/// User seed of the impulse process.
pub const SEED: u32 = 1;
/// Expected impulses under one kernel.
pub const IMPULSES_PER_KERNEL: f32 = 32.0;
/// Dominant frequency where none is given: this many wavelengths across the mesh's
/// bounding-box diagonal.
pub const CYCLES_ACROSS: f32 = 40.0;
/// Lobe width (frequency standard deviation) relative to the dominant frequency.
pub const LOBE_WIDTH: f32 = 0.125;

// ---- contrast

/// Stationarity scale `L` (the window's standard deviation) in wavelengths of the dominant
/// frequency.
pub const STATIONARITY_WAVELENGTHS: f32 = 2.0;
/// Contrast passes: 1 is the paper's real-time single pass, 5 the refined default.
pub const ITERATIONS: u32 = 5;
/// Window samples `M` per vertex of the tangent window.
pub const TANGENT_SAMPLES: u32 = 64;

// ---- tone

/// LUT coordinate per unit of standard deviation: `t = 0.5 + 0.2 n`.
pub const TARGET_CONTRAST: f32 = 0.2;
/// Contrast floor as a fraction of the global sigma (the seed's `minC`).
pub const MIN_CONTRAST: f32 = 0.1;

// ---- view

/// Image side of a mesh render, pixels.
pub const IMAGE_SIDE: u32 = 512;
/// Supersampling of a mesh render (`N x N` rays per pixel on the CPU, 4x MSAA on the GPU).
pub const SUPERSAMPLING: u32 = 2;
/// Orbit camera: yaw, pitch and vertical field of view, degrees.
pub const ORBIT_YAW_DEG: f32 = 30.0;
pub const ORBIT_PITCH_DEG: f32 = 25.0;
pub const ORBIT_FOV_DEG: f32 = 35.0;

// ---- image space (`synth`, `spectrum`; lengths in pixels)

/// Dominant frequency, cycles per pixel (a 16-pixel wavelength).
pub const IMAGE_FREQUENCY: f32 = 0.0625;
/// Stationarity scale `L`, pixels.
pub const IMAGE_STATIONARITY: f32 = 32.0;
/// Side of a `synth` image.
pub const SYNTH_SIDE: usize = 1024;
/// Side of the noise `spectrum` analyses.
pub const SPECTRUM_SIDE: usize = 512;
/// Quality-mode iterations of the renormalization loop (seed Fig. 10).
pub const RENORM_ITERATIONS: usize = 5;
/// The renormalization's `minC`, relative to the largest contrast.
pub const RENORM_MIN_CONTRAST: f32 = 1e-2;
/// Softness of the smooth reprofiling footprint.
pub const FOOTPRINT_SOFTNESS: f32 = 0.05;
/// Side of one panel of `gabornorm figures`.
pub const FIGURE_PANEL: usize = 256;

// ---- the demo

/// One demo scene: the name of its mesh (`boot` or `hat`) and its settings.
#[derive(Clone, Debug)]
pub struct DemoScene {
    pub name: &'static str,
    pub job: JobSettings,
}

/// The demo's two scenes (the seed's Figure 4, middle and right) at `size`^2 with
/// `supersampling`: the boot (hexa-lobe spectrum, the leather LUT with its hard step) and
/// the hat (blue-noise ring, felt LUT). Narrow lobes (1/12.5 of the frequency) and
/// `L` = 1.5 wavelengths make the raw contrast oscillations plain to see.
pub fn demo_scenes(size: u32, supersampling: u32) -> Vec<DemoScene> {
    let scene = |name, spectrum, lut, yaw_deg, pitch_deg| {
        let mut job = JobSettings::default();
        job.noise.spectrum = spectrum;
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
            ..RenderSettings::default()
        };
        DemoScene { name, job }
    };
    vec![
        scene("boot", SpectrumChoice::Hexa, Lut::boot(), 120.0, 20.0),
        scene("hat", SpectrumChoice::Ring, Lut::hat(), 20.0, 30.0),
    ]
}

/// The demo mesh `name` (`boot` or `hat`): `dir/NAME.obj` when it exists (and the OBJ loader
/// is built in), else the procedural model generated in memory.
pub fn demo_mesh(dir: &Path, name: &str) -> Result<Mesh> {
    let path = dir.join(format!("{name}.obj"));
    #[cfg(feature = "loaders")]
    if path.is_file() {
        return Mesh::load(&path);
    }
    log::info!(
        "{} not loaded: generating the {name} in memory",
        path.display()
    );
    Ok(match name {
        "boot" => generate::boot(generate::DEFAULT_BOOT_RESOLUTION),
        _ => generate::hat(generate::DEFAULT_HAT_RESOLUTION),
    })
}
