//! Every default of gabornorm in one place, as constants (a leaf module: it imports
//! nothing): the noise, contrast, tone and view settings of a mesh render (what
//! `JobSettings::default` and the command line's defaults are) and the image-space defaults
//! of synthesis and spectra.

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
/// Orbit camera: yaw around the vertical axis, degrees.
pub const ORBIT_YAW_DEG: f32 = 30.0;
/// Orbit camera: pitch above the horizon, degrees.
pub const ORBIT_PITCH_DEG: f32 = 25.0;
/// Orbit camera: vertical field of view, degrees.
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
