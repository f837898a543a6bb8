//! The image-space toolkit of the seed (Fig. 6-10, 14, 15): random-phase Fourier synthesis,
//! the spectrum of variance, FFT-based renormalization (simple and quality modes) and
//! lobe-selection filters, on images of any size.
//!
//! One path per item, from files by job:
//! - `spectra.rs`: half spectra, spectral masks and power spectra ([`HalfSpectrum`],
//!   [`SpectralMask`], [`PowerSpectrum`]), with the conventions.
//! - `fft.rs`: the planner-caching parallel 2D FFT ([`Fft2`], on [`crate::field::Field`]s).
//! - `synth.rs`: random-phase synthesis from any [`crate::spectrum::Spectrum`]
//!   ([`synthesize`]).
//! - `variance.rs`: spectrum of variance, stationarity low-pass, local variance and contrast,
//!   and where the variance lobes of a lobe spectrum lie ([`variance_spectrum`],
//!   [`contrast_field`], [`variance_lobes`]).
//! - `renorm.rs`: the renormalization loop of Fig. 10 ([`renormalize`], [`Renormalizer`]).
//! - `lobes.rs`: filters selecting lobes of the variance spectrum (Fig. 14, 15,
//!   [`LobeFilter`]).

mod fft;
mod lobes;
mod renorm;
mod spectra;
mod synth;
mod variance;
pub use fft::{Complex32, FOURIER_BYTES_PER_PIXEL, Fft2, PassStats, dft2_direct};
pub use lobes::{Bump, BumpWidth, LobeFilter, LobeSelection};
pub use renorm::{
    Footprint, IterationStats, RenormConfig, RenormFilter, RenormMode, Renormalized, Renormalizer,
    renormalize, renormalize_with_amplitude,
};
pub use spectra::{
    HalfSpectrum, Peak, PowerSpectrum, SpectralMask, bin_frequency, column_multiplicity,
};
pub use synth::{
    amplitude, phase, psd_function, synthesize, synthesize_reference, synthesize_with,
};
pub use variance::{
    VarianceLobe, VarianceLobeKind, contrast_field, filter, gaussian_filter, local_variance,
    low_pass, low_pass_value, low_pass_width, power_spectrum, squared_deviation, variance_lobes,
    variance_spectrum,
};
