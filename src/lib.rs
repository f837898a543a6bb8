//! gabornorm: stationary procedural Gabor noise.
//!
//! Sparse-convolution Gabor noise (Lagae et al. 2009) with any power spectrum (Galerne et al.
//! 2012), made stationary by the Spectrum-of-Variance renormalization of Neyret & Heitz 2016:
//! the local variance of the noise is estimated over a window of the stationarity scale `L`
//! and the noise is divided by its square root. On a mesh the estimate is made per vertex and
//! interpolated (the seed's Fig. 4), on the CPU or in wgpu passes an application records
//! into its own frames; in image space the whole renormalization loop runs on FFTs.
//!
//! # The CPU API
//!
//! A noise evaluates points one at a time (noise-rs style; with the `noise` feature it is a
//! `noise::NoiseFn`), and [`contrast::StationaryNoise2d`] divides it by its local contrast:
//!
//! ```
//! use gabornorm::contrast::{Estimator, StationaryNoise2d};
//! use gabornorm::noise::{GaborNoise, ImpulseConfig};
//! use gabornorm::spectrum::Spectrum;
//! use glam::Vec2;
//!
//! // Stripes of wavelength 16 (world units), a narrow lobe: strong contrast oscillations.
//! let spectrum = Spectrum::BiLobe { frequency: 1.0 / 16.0, orientation: 0.5, width: 1.0 / 192.0 };
//! let noise = GaborNoise::new(spectrum.compile()?, ImpulseConfig::default())?;
//! let raw = noise.eval_2d(Vec2::new(10.0, 20.0)).value / noise.variance_2d().sqrt();
//!
//! // Normalized at L = 2 wavelengths with 32 window samples: unit variance everywhere.
//! let stationary = StationaryNoise2d::new(noise.clone(), 32.0, 32, Estimator::Envelope, 0.1)?;
//! let value = stationary.eval(Vec2::new(10.0, 20.0));
//! let contrast = stationary.contrast(Vec2::new(10.0, 20.0)) / noise.variance_2d().sqrt();
//! assert!(raw.is_finite() && value.is_finite() && contrast > 0.0);
//!
//! // On a mesh: the per-vertex contrast in one call.
//! let sphere = gabornorm::mesh::generate::sphere(64.0, 3);
//! let tangents = gabornorm::mesh::TangentField::Direction(glam::Vec3::X);
//! let config = gabornorm::contrast::ContrastConfig {
//!     estimator: Estimator::Envelope,
//!     window: gabornorm::contrast::Window::default(),
//!     samples: 64,
//!     stationarity: 32.0,
//!     iterations: 1,
//! };
//! let c = gabornorm::shading::vertex_contrast(&sphere, &noise, &tangents, &config)?;
//! assert_eq!(c.len(), sphere.positions.len());
//! # Ok::<(), gabornorm::Error>(())
//! ```
//!
//! # The GPU API
//!
//! [`gpu`] (feature `gpu`): a [`gpu::NoiseMaterial`] (WGSL library, bind group), a
//! [`gpu::GpuMesh`] and a [`gpu::ContrastPass`] on the caller's own device
//! ([`gpu::GpuContext::from_device`]); `examples/embed_wgpu.rs` draws a mesh with them.
//!
//! # The crate
//!
//! Modules in layers, each using only those below it (`tests/layering.rs` checks it):
//!
//! - leaves: [`Error`] and [`Result`], [`progress`] (the callback long work reports to),
//!   [`hash`] (integer hashes, bit for bit in WGSL), [`defaults`] (every default, as
//!   constants), [`colour`] (sRGB), then [`budget`] (the memory budget every growing stage
//!   checks), [`field`] (the scalar-image type), [`image_io`] and [`analysis`]
//!   (stationarity measures), [`lut`] (colour maps);
//! - the noise: [`spectrum`] (spectra and sampling tables), [`noise`] (the
//!   sparse-convolution noise);
//! - surfaces: [`mesh`] (meshes, the glTF and OBJ loaders with `loaders`, subdivision, the
//!   procedural models, the tangent field), [`maps`] (attribute and texture maps),
//!   [`contrast`] (windows, estimators, per-vertex passes), [`layers`];
//! - images: [`render`] (camera and the CPU reference ray tracer), [`shading`] (the fragment
//!   logic: normalization and LUT coordinate), [`pipeline`] (a mesh and settings in, images
//!   out);
//! - clients of the pipeline: [`gpu`] (the same on wgpu), [`bake`] (glTF export),
//!   [`fourier`] (the image-space toolkit: FFT synthesis, spectrum of variance, the Fig. 10
//!   loop), [`diff`] (FLIP), then [`export`] (shaders for other engines), [`authoring`] and
//!   [`plots`].
//!
//! Features describe the library only (the `gabornorm` command is the package in `app/`):
//! `default-features = false` leaves the CPU noise, contrast, meshes and CPU renderer, with
//! no FLIP or FFT crates; add `gpu`, `loaders`, `bake`, `export`, `fourier`, `diff`, `noise`
//! as needed.

pub mod analysis;
#[cfg(feature = "fourier")]
pub mod authoring;
#[cfg(feature = "bake")]
pub mod bake;
pub mod budget;
pub mod colour;
pub mod contrast;
pub mod defaults;
#[cfg(feature = "diff")]
pub mod diff;
mod error;
#[cfg(feature = "export")]
pub mod export;
pub mod field;
#[cfg(feature = "fourier")]
pub mod fourier;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod hash;
pub mod image_io;
pub mod layers;
pub mod lut;
pub mod maps;
pub mod mesh;
pub mod noise;
pub mod pipeline;
#[cfg(feature = "fourier")]
pub mod plots;
pub mod progress;
pub mod render;
pub mod shading;
pub mod spectrum;

pub use error::{Change, Error, Remedy, Result, Setting};
