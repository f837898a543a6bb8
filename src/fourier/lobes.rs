//! Lobe selection in the spectrum of variance (seed Fig. 14, 15): frequency-domain filters
//! made of Gaussian bumps at the predicted variance lobes, usable as the renormalization
//! filter in place of the plain low-pass.
//!
//! The features a filter selects are the ones the renormalization *collects and divides
//! out* (the red circles of Fig. 14): selecting the central lobe flattens the slow contrast
//! oscillation (14b); also selecting the interference lobes flattens the beats between lobe
//! pairs, removing the interferences (14c); selecting the central and harmonic lobes but
//! not the interferences leaves, of the non-trivial structure, only the interferences
//! (14d).

use glam::Vec2;

use super::spectra::SpectralMask;
use super::variance::{VarianceLobe, VarianceLobeKind, low_pass_width, variance_lobes};
use crate::error::{Error, Result};
use crate::spectrum::{Lobe, Spectrum};

/// Which kinds of variance lobes a [`LobeFilter`] keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LobeSelection {
    /// The lobe at 0 (contrast oscillation).
    pub central: bool,
    /// The lobes at `±2 f_a`.
    pub harmonics: bool,
    /// The lobes at `±f_a ± f_b`, `a != b`.
    pub interferences: bool,
}

impl LobeSelection {
    /// Fig. 14b: simple filtering of the central lobe.
    pub const CENTRAL: LobeSelection = LobeSelection {
        central: true,
        harmonics: false,
        interferences: false,
    };
    /// Fig. 14c: collect the central and interference lobes, so the renormalization
    /// removes the interferences.
    pub const REMOVE_INTERFERENCES: LobeSelection = LobeSelection {
        central: true,
        harmonics: false,
        interferences: true,
    };
    /// Fig. 14d: collect everything but the interferences, so only they remain.
    pub const KEEP_ONLY_INTERFERENCES: LobeSelection = LobeSelection {
        central: true,
        harmonics: true,
        interferences: false,
    };
    /// Only the interference lobes (a selector for measurements, not a renormalization
    /// filter: without the central lobe the contrast estimate has no mean).
    pub const INTERFERENCES: LobeSelection = LobeSelection {
        central: false,
        harmonics: false,
        interferences: true,
    };

    /// Whether lobes of `kind` are selected.
    pub fn selects(&self, kind: VarianceLobeKind) -> bool {
        match kind {
            VarianceLobeKind::Central => self.central,
            VarianceLobeKind::Harmonic { .. } => self.harmonics,
            VarianceLobeKind::Interference { .. } => self.interferences,
        }
    }
}

/// How wide each bump of a [`LobeFilter`] is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BumpWidth {
    /// Every bump is the stationarity low-pass (std `1 / (2 pi L)`, `L` pixels) moved to the
    /// lobe: the slow envelope, at scale `L`, of each selected feature.
    Stationarity(f32),
    /// Each bump's std is this factor times the predicted width of its variance lobe.
    LobeScale(f32),
}

/// A Gaussian bump of a [`LobeFilter`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bump {
    /// Centre, cycles per pixel.
    pub center: Vec2,
    /// Standard deviation, cycles per pixel.
    pub width: f32,
}

/// A frequency-domain filter for the spectrum of variance: the soft union
/// `1 - prod (1 - g_i)` of Gaussian bumps `g_i` (peak 1) at the selected variance lobes.
#[derive(Clone, Debug, PartialEq)]
pub struct LobeFilter {
    pub bumps: Vec<Bump>,
}

impl LobeFilter {
    /// The filter of `selection` for a lobe spectrum (frequencies in cycles per pixel).
    pub fn new(spectrum: &Spectrum, selection: LobeSelection, width: BumpWidth) -> Result<Self> {
        let lobes = spectrum.lobes().ok_or_else(|| {
            Error::param("lobe selection needs a lobe spectrum (bi-, quadri-, hexa-lobe or lobes)")
        })?;
        spectrum.compile()?;
        Self::from_lobes(&lobes, selection, width)
    }

    /// The filter of `selection` for the lobe pairs `lobes`.
    pub fn from_lobes(lobes: &[Lobe], selection: LobeSelection, width: BumpWidth) -> Result<Self> {
        match width {
            BumpWidth::Stationarity(l) | BumpWidth::LobeScale(l) if !(l.is_finite() && l > 0.0) => {
                return Err(Error::param(format!(
                    "bump width parameter must be positive, got {l}"
                )));
            }
            _ => {}
        }
        let bumps: Vec<Bump> = variance_lobes(lobes)
            .into_iter()
            .filter(|v| selection.selects(v.kind))
            .map(|v: VarianceLobe| Bump {
                center: v.center,
                width: match width {
                    BumpWidth::Stationarity(l) => low_pass_width(l),
                    BumpWidth::LobeScale(s) => s * v.width,
                },
            })
            .collect();
        if bumps.is_empty() {
            return Err(Error::param(
                "the lobe selection selects no lobe of this spectrum",
            ));
        }
        Ok(LobeFilter { bumps })
    }

    /// The filter's value at frequency `f` (cycles per pixel, periodic with period 1), in
    /// `[0, 1]`.
    pub fn value(&self, f: Vec2) -> f32 {
        let pass: f32 = self
            .bumps
            .iter()
            .map(|b| {
                // Periodic distance: the DFT grid wraps at 1 cycle per pixel.
                let d = f - b.center;
                let d = d - d.round();
                1.0 - (-d.length_squared() / (2.0 * b.width * b.width)).exp()
            })
            .product();
        1.0 - pass
    }

    /// The filter sampled on the half-spectrum grid of a `width x height` field.
    pub fn mask(&self, width: usize, height: usize) -> SpectralMask {
        SpectralMask::from_fn(width, height, |f| self.value(f))
    }
}
