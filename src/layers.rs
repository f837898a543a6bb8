//! Layered noise on meshes (seed Fig. 17, 16b,c): several spectra, each a noise of its own,
//! normalized separately with its own stationarity scale, and summed with weights. Each
//! layer's share of the energy is then the same everywhere: the layers' own contrast
//! oscillations no longer let one scale drown the other in places, which keeps the
//! hierarchy of the scales (Fig. 17 right). A dominance map moves the weights from the first
//! layer to the others across the surface (Fig. 16b,c: which lobe dominates where); since
//! every layer has unit variance, the renormalized mix does too, with exactly the map's
//! energy shares.
//!
//! The layers come from a [`Layering`]: fractal octaves of the spectrum, or its lobe pairs.

use crate::contrast::ContrastConfig;
use crate::contrast::surface::SurfaceWindow;
use crate::error::{Error, Result};
use crate::noise::{GaborNoise, NoiseSample};
use crate::spectrum::{Lobe, Spectrum};

/// A layer of a layered mesh beyond the first (which is the `ShadedMesh`'s own noise): its
/// noise, weight and contrast settings (its own stationarity scale), and its vertex
/// contrast once computed.
#[derive(Clone, Debug)]
pub struct NoiseLayer {
    pub noise: GaborNoise,
    /// Analytic global standard deviation of the layer's surface noise.
    pub sigma: f32,
    pub weight: f32,
    pub contrast: ContrastConfig,
    pub vertex_contrast: Option<Vec<f32>>,
    pub surface_window: Option<SurfaceWindow>,
}

/// The energy share (`weight^2` over the sum of all layers') below which a layer is not
/// normalized at its own window but at the finest window of the layers above the share.
/// A layer's own window shrinks with its frequency (`L / ratio`), and its cost grows with
/// the square of the ratio: the fourth octave of `octaves:4` would cost 64 times the first,
/// 78 % of the whole (42 s of 54 on an icosphere at 64^2), for 1.2 % of the energy. At a
/// coarser window its contrast oscillations stay in part, but weighed by its share: at most
/// `0.05 x 0.3` of the variance's CV for the 0.3 of raw noise, below the stationarity
/// floor of the layers that carry the energy. Measured on the plane (`octaves:4`, 512^2,
/// local-contrast CV over 40 px, seeds 1 and 2): 0.0467 and 0.0487 with the cap, 0.0463 and
/// 0.0483 with every layer at its own window (raw: 0.168 and 0.182), in 2.0 s instead of 24.
pub const OWN_WINDOW_SHARE: f32 = 0.05;

/// Most layers a noise may have (the GPU's fragment stage sums them in one pass).
pub const MAX_LAYERS: usize = 4;

/// How the noise of a mesh is layered.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Layering {
    /// One noise, the spectrum as given.
    #[default]
    Single,
    /// Fractal layering: layer `k` is the spectrum with its frequencies (and lobe widths)
    /// times `lacunarity^k`, weighted by `gain^k`.
    Octaves {
        count: u32,
        lacunarity: f32,
        gain: f32,
    },
    /// One layer per lobe pair of a lobe spectrum (bi-, quadri-, hexa-lobe), weighted by the
    /// square root of its share of the spectrum's energy (so that the sum has the spectrum's
    /// energy distribution), as the image-space `authoring::bilobe_layers`.
    Lobes,
    /// One layer per scale of a lobe spectrum: the lobe pairs of the same frequency together
    /// (hexa-multiscale: the three pairs at `f0`, the three at `2 f0`; seed Fig. 17), weighted
    /// as `Lobes`.
    Scales,
}

/// One layer before it is compiled: its spectrum, its weight in the sum, and the factor by
/// which its dominant frequency exceeds the base spectrum's (its stationarity scale, `L`
/// wavelengths, shrinks by that factor).
#[derive(Clone, Debug, PartialEq)]
pub struct LayerSpec {
    pub spectrum: Spectrum,
    pub weight: f32,
    pub frequency_ratio: f32,
}

impl Layering {
    /// A layering from its command-line form: `single`, `lobes`, `scales`, or
    /// `octaves:N[:LACUNARITY[:GAIN]]` (lacunarity 2 and gain 0.5 by default).
    pub fn parse(spec: &str) -> Result<Layering> {
        let bad = |why: &str| {
            Error::param(format!(
                "layers '{spec}': {why} (single, lobes, scales, or octaves:N[:LACUNARITY[:GAIN]])"
            ))
        };
        let mut parts = spec.split(':');
        let layering = match parts.next().unwrap_or_default() {
            "single" => Layering::Single,
            "lobes" => Layering::Lobes,
            "scales" => Layering::Scales,
            "octaves" => {
                let mut number = |default: Option<f32>| -> Result<f32> {
                    match (parts.next(), default) {
                        (Some(text), _) => text
                            .trim()
                            .parse::<f32>()
                            .map_err(|_| bad(&format!("'{text}' is not a number"))),
                        (None, Some(d)) => Ok(d),
                        (None, None) => Err(bad("give the number of octaves")),
                    }
                };
                let count = number(None)?;
                let lacunarity = number(Some(2.0))?;
                let gain = number(Some(0.5))?;
                if count.fract() != 0.0 {
                    return Err(bad("the number of octaves is a whole number"));
                }
                // Said as typed: clamped into a u32 first, -1 read "got 0" and 2^64 + 1
                // "got 4294967295".
                if !(1.0..=MAX_LAYERS as f32).contains(&count) {
                    let typed = spec.split(':').nth(1).unwrap_or_default().trim();
                    return Err(bad(&format!("{typed} octaves: give 1 to {MAX_LAYERS}")));
                }
                Layering::Octaves {
                    count: count.clamp(0.0, u32::MAX as f32) as u32,
                    lacunarity,
                    gain,
                }
            }
            _ => return Err(bad("unknown layering")),
        };
        if parts.next().is_some() {
            return Err(bad("too many fields"));
        }
        layering.validate()?;
        Ok(layering)
    }

    /// Checks the ranges: 1 to [`MAX_LAYERS`] octaves, lacunarity in `[1.25, 8]`, gain in
    /// `(0, 4]`.
    pub fn validate(&self) -> Result<()> {
        if let Layering::Octaves {
            count,
            lacunarity,
            gain,
        } = *self
            && !((1..=MAX_LAYERS as u32).contains(&count)
                && (1.25..=8.0).contains(&lacunarity)
                && gain > 0.0
                && gain <= 4.0)
        {
            return Err(Error::param(format!(
                "octaves: 1 to {MAX_LAYERS} layers, lacunarity in [1.25, 8], gain in (0, 4] (got \
                 {count}, {lacunarity}, {gain})"
            )));
        }
        Ok(())
    }

    /// The layers of `spectrum` (its dominant frequency `frequency`), the first being the
    /// base. Fails for `Lobes` on a spectrum without lobes or with more than [`MAX_LAYERS`]
    /// lobe pairs.
    pub fn layers(&self, spectrum: &Spectrum, frequency: f32) -> Result<Vec<LayerSpec>> {
        self.validate()?;
        match *self {
            Layering::Single => Ok(vec![LayerSpec {
                spectrum: spectrum.clone(),
                weight: 1.0,
                frequency_ratio: 1.0,
            }]),
            Layering::Octaves {
                count,
                lacunarity,
                gain,
            } => Ok((0..count)
                .map(|k| {
                    let ratio = lacunarity.powi(k as i32);
                    LayerSpec {
                        spectrum: spectrum.scaled(ratio),
                        weight: gain.powi(k as i32),
                        frequency_ratio: ratio,
                    }
                })
                .collect()),
            Layering::Lobes | Layering::Scales => {
                let lobes = spectrum.lobes().ok_or_else(|| {
                    Error::param(format!(
                        "{self} layers need a lobe spectrum (bilobe, quadri, hexa, ...)"
                    ))
                })?;
                // Groups of lobe pairs: one each, or those of one frequency together.
                let mut groups: Vec<Vec<Lobe>> = Vec::new();
                for lobe in lobes {
                    let f = lobe.center.length();
                    let same_scale = |g: &Vec<Lobe>| {
                        (g[0].center.length() - f).abs() <= 1e-3 * f.max(g[0].center.length())
                    };
                    match groups
                        .iter_mut()
                        .find(|g| *self == Layering::Scales && same_scale(g))
                    {
                        Some(group) => group.push(lobe),
                        None => groups.push(vec![lobe]),
                    }
                }
                if groups.len() > MAX_LAYERS {
                    return Err(Error::param(format!(
                        "{self} layers: the spectrum has {} of them, more than the {MAX_LAYERS} \
                         layers a noise may have",
                        groups.len()
                    )));
                }
                let total: f32 = groups.iter().flatten().map(|l| l.weight).sum();
                Ok(groups
                    .into_iter()
                    .map(|group| {
                        let weight: f32 = group.iter().map(|l| l.weight).sum();
                        LayerSpec {
                            frequency_ratio: group[0].center.length() / frequency,
                            spectrum: Spectrum::Lobes(group),
                            weight: (weight / total).sqrt(),
                        }
                    })
                    .collect())
            }
        }
    }
}

/// The factor by which each layer's stationarity window is smaller than the base's: its
/// frequency ratio, capped, for layers of less than [`OWN_WINDOW_SHARE`] of the energy, at
/// the finest ratio among the layers above that share.
pub fn window_ratios(layers: &[LayerSpec]) -> Vec<f32> {
    let total: f32 = layers.iter().map(|l| l.weight * l.weight).sum();
    let significant = |l: &LayerSpec| l.weight * l.weight >= OWN_WINDOW_SHARE * total;
    let cap = layers
        .iter()
        .filter(|l| significant(l))
        .map(|l| l.frequency_ratio)
        .fold(1.0f32, f32::max);
    layers
        .iter()
        .map(|l| {
            if significant(l) {
                l.frequency_ratio
            } else {
                l.frequency_ratio.min(cap)
            }
        })
        .collect()
}

impl std::fmt::Display for Layering {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Layering::Single => f.write_str("single"),
            Layering::Lobes => f.write_str("lobes"),
            Layering::Scales => f.write_str("scales"),
            Layering::Octaves {
                count,
                lacunarity,
                gain,
            } => write!(f, "octaves:{count}:{lacunarity}:{gain}"),
        }
    }
}

/// The layers' amplitudes at a point: their weights, the first moved to the others by the
/// dominance `d` in `[0, 1]` (0: the first layer only, 1: the others only).
pub fn amplitudes(weights: &[f32], dominance: Option<f32>) -> [f32; MAX_LAYERS] {
    let mut out = [0.0; MAX_LAYERS];
    for (k, (o, &w)) in out.iter_mut().zip(weights).enumerate() {
        *o = match dominance {
            None => w,
            Some(d) if k == 0 => w * (1.0 - d.clamp(0.0, 1.0)),
            Some(d) => w * d.clamp(0.0, 1.0),
        };
    }
    out
}

/// The sum of unit-variance complex samples with amplitudes `a`, divided by `sqrt(sum a^2)`:
/// a unit-variance sample whose layer `k` holds the share `a_k^2 / sum a^2` of its energy
/// (the layers are independent noises). Zero amplitudes everywhere give a zero sample.
pub fn combine(units: &[NoiseSample], a: &[f32]) -> NoiseSample {
    let norm = a.iter().map(|a| a * a).sum::<f32>().sqrt();
    if norm <= 0.0 {
        return NoiseSample::default();
    }
    let (value, quadrature) = units.iter().zip(a).fold((0.0, 0.0), |(v, q), (s, &a)| {
        (v + a * s.value, q + a * s.quadrature)
    });
    NoiseSample {
        value: value / norm,
        quadrature: quadrature / norm,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layerings_parse_and_split_spectra() {
        assert_eq!(Layering::parse("single").unwrap(), Layering::Single);
        assert_eq!(
            Layering::parse("octaves:3").unwrap(),
            Layering::Octaves {
                count: 3,
                lacunarity: 2.0,
                gain: 0.5
            }
        );
        let parsed = Layering::parse("octaves:2:3:0.7").unwrap();
        assert_eq!(Layering::parse(&parsed.to_string()).unwrap(), parsed);
        for bad in [
            "octaves",
            "octaves:9",
            "octaves:2.5",
            "octaves:2:1",
            "octaves:-1",
            "octaves:18446744073709551617",
            "rings",
            "lobes:2",
        ] {
            assert!(Layering::parse(bad).is_err(), "{bad}");
        }
        // The count is said as typed, not as clamped.
        let negative = Layering::parse("octaves:-1").unwrap_err().to_string();
        assert!(negative.contains("-1 octaves"), "{negative}");
        let huge = Layering::parse("octaves:18446744073709551617")
            .unwrap_err()
            .to_string();
        assert!(!huge.contains("4294967295"), "{huge}");
        assert!(
            huge.contains("'octaves:18446744073709551617': 18446744073709551617 octaves"),
            "{huge}"
        );
        let hexa = Spectrum::HexaLobe {
            frequencies: vec![0.1],
            orientation: 0.0,
            width: 0.01,
        };
        let lobes = Layering::Lobes.layers(&hexa, 0.1).unwrap();
        assert_eq!(lobes.len(), 3);
        let energy: f32 = lobes.iter().map(|l| l.weight * l.weight).sum();
        assert!((energy - 1.0).abs() < 1e-6);
        assert!(lobes.iter().all(|l| (l.frequency_ratio - 1.0).abs() < 1e-5));
        let multiscale = Spectrum::HexaLobe {
            frequencies: vec![0.1, 0.2],
            orientation: 0.0,
            width: 0.01,
        };
        assert!(
            Layering::Lobes.layers(&multiscale, 0.1).is_err(),
            "6 lobe pairs"
        );
        let scales = Layering::Scales.layers(&multiscale, 0.1).unwrap();
        assert_eq!(scales.len(), 2);
        assert!((scales[1].frequency_ratio - 2.0).abs() < 1e-5);
        assert!((scales[0].weight - 0.5f32.sqrt()).abs() < 1e-6);
        let ring = Spectrum::Ring {
            frequency: 0.1,
            width: 0.01,
        };
        assert!(Layering::Lobes.layers(&ring, 0.1).is_err());
        let bilobe = Spectrum::BiLobe {
            frequency: 10.0,
            orientation: 0.0,
            width: 1.0,
        };
        let four = Layering::parse("octaves:4")
            .unwrap()
            .layers(&bilobe, 10.0)
            .unwrap();
        // Energy shares 75, 19, 4.7 and 1.2 %: the last two take the second's window.
        assert_eq!(window_ratios(&four), vec![1.0, 2.0, 2.0, 2.0]);
        let two = Layering::parse("octaves:2:3:0.5")
            .unwrap()
            .layers(&bilobe, 10.0)
            .unwrap();
        assert_eq!(window_ratios(&two), vec![1.0, 3.0]);
        let octaves = Layering::parse("octaves:3")
            .unwrap()
            .layers(&ring, 0.1)
            .unwrap();
        assert_eq!(octaves[2].frequency_ratio, 4.0);
        assert_eq!(octaves[2].weight, 0.25);
    }

    #[test]
    fn combining_keeps_unit_variance_and_the_shares() {
        let a = amplitudes(&[1.0, 0.5], Some(0.25));
        assert_eq!(&a[..2], &[0.75, 0.125]);
        let s = combine(
            &[
                NoiseSample {
                    value: 1.0,
                    quadrature: 0.0,
                },
                NoiseSample {
                    value: 0.0,
                    quadrature: 1.0,
                },
            ],
            &[3.0, 4.0],
        );
        assert_eq!((s.value, s.quadrature), (0.6, 0.8));
        assert_eq!(
            combine(&[NoiseSample::default()], &[0.0]),
            NoiseSample::default()
        );
    }
}
