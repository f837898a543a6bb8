//! The image-space toolkit of the seed (Fig. 6-10, 14, 15): random-phase Fourier synthesis,
//! the spectrum of variance, FFT-based renormalization (simple and quality modes) and
//! lobe-selection filters, on images of any size.
//!
//! - [`spectra`]: half spectra, spectral masks and power spectra, with the conventions.
//! - [`fft`]: the planner-caching parallel 2D FFT (on [`crate::field::Field`]s).
//! - [`synth`]: random-phase synthesis from any [`crate::spectrum::Spectrum`].
//! - [`variance`]: spectrum of variance, stationarity low-pass, local variance and contrast,
//!   and where the variance lobes of a lobe spectrum lie.
//! - [`renorm`]: the renormalization loop of Fig. 10.
//! - [`lobes`]: filters selecting lobes of the variance spectrum (Fig. 14, 15).

pub mod fft;
pub mod lobes;
pub mod renorm;
pub mod spectra;
pub mod synth;
pub mod variance;

pub use fft::Fft2;
pub use lobes::{BumpWidth, LobeFilter, LobeSelection};
pub use renorm::{
    Footprint, IterationStats, RenormConfig, RenormFilter, RenormMode, Renormalized, Renormalizer,
    renormalize, renormalize_with_amplitude,
};
pub use spectra::{HalfSpectrum, Peak, PowerSpectrum, SpectralMask};
pub use synth::{amplitude, synthesize};
pub use variance::{
    VarianceLobe, VarianceLobeKind, contrast_field, local_variance, low_pass, variance_lobes,
    variance_spectrum,
};
