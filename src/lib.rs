//! gabornorm: stationary procedural Gabor noise.
//!
//! Sparse-convolution Gabor noise (Lagae et al. 2009) with any power spectrum (Galerne et al.
//! 2012), made stationary by the Spectrum-of-Variance renormalization of Neyret & Heitz 2016:
//! the local variance of the noise is estimated over a window of the stationarity scale `L`
//! and the noise is divided by its square root.

pub mod analysis;
#[cfg(feature = "fourier")]
pub mod authoring;
pub mod contrast;
#[cfg(feature = "diff")]
pub mod diff;
pub mod error;
pub mod field;
#[cfg(feature = "fourier")]
pub mod figures;
#[cfg(feature = "fourier")]
pub mod fourier;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod hash;
pub mod image_io;
pub mod lut;
pub mod mesh;
pub mod noise;
pub mod pipeline;
#[cfg(feature = "fourier")]
pub mod plots;
pub mod presets;
pub mod progress;
pub mod render;
pub mod shading;
pub mod spectrum;

pub use error::{Error, Result};
