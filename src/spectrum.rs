//! Power spectra and their sampling tables (non-parametric Gabor noise, Galerne et al. 2012).
//!
//! A [`Spectrum`] describes the power spectrum the noise should have. [`Spectrum::compile`]
//! turns it into a [`SamplingTable`]: the bandwidth of the Gabor kernel (the narrowest
//! feature of the spectrum) and a table of equally likely frequencies from which each impulse
//! draws its own. The noise's spectrum is the table's distribution blurred by the kernel's
//! Gaussian, so any spectrum, a PSD image included, works with one kernel.

use std::f32::consts::{PI, TAU};
use std::path::Path;

use glam::{Vec2, Vec3};

use crate::error::{Error, Result};
use crate::field::Field;

/// Number of entries of a sampling table (a power of two: the shaders index it with the top
/// bits of a hash).
pub const TABLE_SIZE: usize = 4096;
/// `log2(TABLE_SIZE)`.
pub const TABLE_BITS: u32 = 12;

/// One Gaussian lobe pair of a power spectrum, at `±center` (the noise is real, so its
/// spectrum is symmetric), with standard deviation `width` in each direction and a relative
/// energy `weight`. Frequencies are in cycles per unit of the space the noise lives in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lobe {
    pub center: Vec2,
    pub width: f32,
    pub weight: f32,
}

/// How the four lobes of a quadri-lobe spectrum are placed (seed Fig. 14 and 15).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum QuadriArrangement {
    /// Two lobe pairs at the same frequency, 90 degrees apart.
    Orthogonal,
    /// Two lobe pairs on the same axis, the second at `ratio` times the frequency.
    Aligned { ratio: f32 },
}

/// A power spectrum image: energy per frequency bin, DC at pixel `(width / 2, height / 2)`,
/// the image borders at `±max_frequency` cycles per unit; x to the right, y up.
#[derive(Clone, Debug, PartialEq)]
pub struct PsdImage {
    /// Energy per bin, row-major, `y` down (so frequencies `f.y` grow upwards).
    pub image: Field,
    pub max_frequency: f32,
}

impl PsdImage {
    /// Reads a grayscale PSD image (any format the `image` crate decodes; luma is energy).
    pub fn read(path: &Path, max_frequency: f32) -> Result<Self> {
        Self::from_gray(crate::image_io::read_gray(path)?, path, max_frequency)
    }

    /// A PSD image from luma values (`path` names it in errors): at least 4 x 4 pixels,
    /// not all black.
    pub fn from_gray(gray: Field, path: &Path, max_frequency: f32) -> Result<Self> {
        // Fewer pixels than this describe no frequency but DC and the borders.
        const MIN_SIDE: usize = 4;
        if gray.width < MIN_SIDE || gray.height < MIN_SIDE {
            return Err(Error::image(
                path,
                format!(
                    "a PSD image needs at least {MIN_SIDE} x {MIN_SIDE} pixels, this one has {} x {}",
                    gray.width, gray.height
                ),
            ));
        }
        if gray.data.iter().all(|&v| v <= 0.0) {
            return Err(Error::image(
                path,
                "the PSD image is black: it has no energy",
            ));
        }
        Ok(PsdImage {
            image: gray,
            max_frequency,
        })
    }

    /// The frequency at the centre of pixel `(x, y)`.
    fn frequency_of(&self, x: f32, y: f32) -> Vec2 {
        let half_w = self.image.width as f32 * 0.5;
        let half_h = self.image.height as f32 * 0.5;
        Vec2::new(
            (x - half_w) / half_w * self.max_frequency,
            (half_h - y) / half_h * self.max_frequency,
        )
    }
}

/// A power spectrum for Gabor noise.
#[derive(Clone, Debug, PartialEq)]
pub enum Spectrum {
    /// Stripes: one lobe pair at `frequency` in direction `orientation` (radians).
    BiLobe {
        frequency: f32,
        orientation: f32,
        width: f32,
    },
    /// Blue noise: an isotropic ring of radius `frequency` and radial std `width`.
    Ring { frequency: f32, width: f32 },
    /// Two lobe pairs (orthogonal or aligned), the first in direction `orientation`.
    QuadriLobe {
        frequency: f32,
        orientation: f32,
        width: f32,
        arrangement: QuadriArrangement,
    },
    /// Three lobe pairs 60 degrees apart (the boot of Lagae et al. 2009), repeated at each
    /// of `frequencies` (multiscale), energy equal per scale.
    HexaLobe {
        frequencies: Vec<f32>,
        orientation: f32,
        width: f32,
    },
    /// Any sum of Gaussian lobe pairs.
    Lobes(Vec<Lobe>),
    /// A PSD given as an image; `bandwidth` is the kernel's frequency std (default: one bin).
    Image {
        psd: PsdImage,
        bandwidth: Option<f32>,
    },
    /// Solid stripes: a lobe pair at the 3D frequency vector `frequency` (direction times
    /// cycles per unit), for solid noise and for surface noise without a tangent field.
    Solid { frequency: Vec3, width: f32 },
}

/// The factor `|f| / |P f|` that brings an isotropic table's lifted frequency `f`, projected
/// on the plane of unit normal `n` (`P f = f - (f.n) n`, with `f_n = f.n`), back to its
/// magnitude ([`FrequencyFrame::Isotropic`]). `P f` is formed, not
/// `|f|^2 - f_n^2`, which cancels where `f` nearly lies along `n`; the floor bounds the
/// factor where it lies exactly along it (the phase `d.P f` then vanishes with it), and
/// the padding's zero frequencies get 0, not NaN.
#[inline(always)]
pub fn isotropic_rescale(fx: f32, fy: f32, fz: f32, f_n: f32, n: Vec3) -> f32 {
    let (px, py, pz) = (fx - f_n * n.x, fy - f_n * n.y, fz - f_n * n.z);
    let f2 = fx * fx + fy * fy + fz * fz;
    let p2 = px * px + py * py + pz * pz;
    (f2 / p2.max(1e-8 * f2).max(f32::MIN_POSITIVE)).sqrt()
}

/// Which frame a table's frequencies are expressed in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrequencyFrame {
    /// 2D frequencies `(u, v, 0)` in a tangent frame (image axes for 2D noise; a tangent
    /// field on surfaces).
    Tangent,
    /// 3D frequencies in world space (solid noise; projected onto the tangent plane on
    /// surfaces).
    World,
    /// An isotropic 2D table (`u, v, 0`), whose orientation must not depend on a tangent
    /// field: on surfaces each entry is lifted to a 3D direction of the same magnitude
    /// ([`SamplingTable::surface_frequencies`]), projected onto the tangent plane and
    /// rescaled to its magnitude, so that the kernel keeps its direction wherever the normal
    /// does. A tangent field that turns (UV tangents around a hat's brim) would otherwise turn
    /// every kernel with it and widen the ring. 2D noise uses the table as it is.
    Isotropic,
}

/// A compiled spectrum: the kernel bandwidth and `TABLE_SIZE` equally likely frequencies,
/// all folded into one half-space (the real kernel is even in `f`; the quadrature estimator
/// needs it).
#[derive(Clone, Debug, PartialEq)]
pub struct SamplingTable {
    /// Standard deviation, in cycles per unit, of one kernel's power spectrum.
    pub kernel_width: f32,
    /// The frequencies, cycles per unit.
    pub frequencies: Vec<Vec3>,
    /// The frame the frequencies are expressed in.
    pub frame: FrequencyFrame,
}

impl SamplingTable {
    /// The Gabor kernel's Gaussian parameter `a` (kernel `exp(-pi a^2 |x|^2)`), whose power
    /// spectrum `exp(-2 pi |f|^2 / a^2)` has standard deviation `kernel_width`.
    pub fn kernel_a(&self) -> f32 {
        2.0 * PI.sqrt() * self.kernel_width
    }

    /// The frequencies surface and solid noise draw from (cycles per unit): the table itself,
    /// except for [`FrequencyFrame::Isotropic`], whose `k`-th entry `|f| (cos a, sin a)` is
    /// lifted to `|f| (sin t cos a, sin t sin a, cos t)` with `cos t` on the golden-ratio
    /// sequence over `[-1, 1]` (the stratified angles and heights then cover the half-sphere
    /// `x >= 0` evenly, and any tangent plane sees uniform directions). The `x >= 0` fold
    /// is kept, so projected quadratures stay one-sided except where the normal is `+-x`.
    pub fn surface_frequencies(&self) -> Vec<Vec3> {
        match self.frame {
            FrequencyFrame::Isotropic => self
                .frequencies
                .iter()
                .enumerate()
                .map(|(k, f)| {
                    let golden = 0.618_034f64;
                    let cos_t = (1.0 - 2.0 * ((k as f64 + 0.5) * golden).fract()) as f32;
                    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
                    Vec3::new(f.x * sin_t, f.y * sin_t, f.length() * cos_t)
                })
                .collect(),
            FrequencyFrame::Tangent | FrequencyFrame::World => self.frequencies.clone(),
        }
    }

    /// Mean magnitude of the table's frequencies: the spectrum's dominant frequency.
    pub fn mean_frequency(&self) -> f32 {
        self.frequencies.iter().map(|f| f.length()).sum::<f32>() / self.frequencies.len() as f32
    }

    /// Largest magnitude in the table plus three kernel widths: the spectrum's support.
    pub fn max_frequency(&self) -> f32 {
        self.frequencies
            .iter()
            .map(|f| f.length())
            .fold(0.0, f32::max)
            + 3.0 * self.kernel_width
    }

    /// Mean over the table of `exp(-2 pi |f|^2 / a^2)`: the correlation between the cos^2
    /// terms of opposite lobes, needed by the analytic variance.
    pub fn mean_self_interference(&self) -> f32 {
        let a2 = self.kernel_a().powi(2);
        self.frequencies
            .iter()
            .map(|f| (-TAU * f.length_squared() / a2).exp())
            .sum::<f32>()
            / self.frequencies.len() as f32
    }
}

impl Spectrum {
    /// Returns the same spectrum with every frequency and width multiplied by `factor`
    /// (e.g. to go from cycles per pixel to cycles per world unit).
    pub fn scaled(&self, factor: f32) -> Spectrum {
        match self.clone() {
            Spectrum::BiLobe {
                frequency,
                orientation,
                width,
            } => Spectrum::BiLobe {
                frequency: frequency * factor,
                orientation,
                width: width * factor,
            },
            Spectrum::Ring { frequency, width } => Spectrum::Ring {
                frequency: frequency * factor,
                width: width * factor,
            },
            Spectrum::QuadriLobe {
                frequency,
                orientation,
                width,
                arrangement,
            } => Spectrum::QuadriLobe {
                frequency: frequency * factor,
                orientation,
                width: width * factor,
                arrangement,
            },
            Spectrum::HexaLobe {
                frequencies,
                orientation,
                width,
            } => Spectrum::HexaLobe {
                frequencies: frequencies.iter().map(|f| f * factor).collect(),
                orientation,
                width: width * factor,
            },
            Spectrum::Lobes(lobes) => Spectrum::Lobes(
                lobes
                    .into_iter()
                    .map(|l| Lobe {
                        center: l.center * factor,
                        width: l.width * factor,
                        weight: l.weight,
                    })
                    .collect(),
            ),
            Spectrum::Image { mut psd, bandwidth } => {
                psd.max_frequency *= factor;
                Spectrum::Image {
                    psd,
                    bandwidth: bandwidth.map(|b| b * factor),
                }
            }
            Spectrum::Solid { frequency, width } => Spectrum::Solid {
                frequency: frequency * factor,
                width: width * factor,
            },
        }
    }

    /// The spectrum as a list of lobe pairs, for the lobe-based variants.
    pub fn lobes(&self) -> Option<Vec<Lobe>> {
        let pair = |frequency: f32, angle: f32, width: f32, weight: f32| Lobe {
            center: Vec2::from_angle(angle) * frequency,
            width,
            weight,
        };
        match self {
            Spectrum::BiLobe {
                frequency,
                orientation,
                width,
            } => Some(vec![pair(*frequency, *orientation, *width, 1.0)]),
            Spectrum::QuadriLobe {
                frequency,
                orientation,
                width,
                arrangement,
            } => Some(match arrangement {
                QuadriArrangement::Orthogonal => vec![
                    pair(*frequency, *orientation, *width, 1.0),
                    pair(*frequency, orientation + PI / 2.0, *width, 1.0),
                ],
                QuadriArrangement::Aligned { ratio } => vec![
                    pair(*frequency, *orientation, *width, 1.0),
                    pair(frequency * ratio, *orientation, *width, 1.0),
                ],
            }),
            Spectrum::HexaLobe {
                frequencies,
                orientation,
                width,
            } => Some(
                frequencies
                    .iter()
                    .flat_map(|&f| {
                        (0..3).map(move |k| pair(f, orientation + k as f32 * PI / 3.0, *width, 1.0))
                    })
                    .collect(),
            ),
            Spectrum::Lobes(lobes) => Some(lobes.clone()),
            _ => None,
        }
    }

    /// Compiles the spectrum into a sampling table. Deterministic: the table does not depend
    /// on the noise seed, only on the spectrum.
    pub fn compile(&self) -> Result<SamplingTable> {
        let check_positive = |name: &str, value: f32| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(Error::param(format!(
                    "{name} must be positive and finite, got {value}"
                )))
            }
        };
        match self {
            Spectrum::Ring { frequency, width } => {
                check_positive("ring frequency", *frequency)?;
                check_positive("ring width", *width)?;
                // Angles stratified over the half-circle; the kernel gives the radial width.
                let frequencies = (0..TABLE_SIZE)
                    .map(|k| {
                        let angle = (k as f32 + 0.5) / TABLE_SIZE as f32 * PI - PI / 2.0;
                        fold(Vec2::from_angle(angle).extend(0.0) * *frequency)
                    })
                    .collect();
                Ok(SamplingTable {
                    kernel_width: *width,
                    frequencies,
                    frame: FrequencyFrame::Isotropic,
                })
            }
            Spectrum::Image { psd, bandwidth } => compile_image(psd, *bandwidth),
            Spectrum::Solid { frequency, width } => {
                check_positive("solid frequency", frequency.length())?;
                check_positive("lobe width", *width)?;
                Ok(SamplingTable {
                    kernel_width: *width,
                    frequencies: vec![fold(*frequency); TABLE_SIZE],
                    frame: FrequencyFrame::World,
                })
            }
            _ => {
                let lobes = self.lobes().unwrap_or_default();
                if lobes.is_empty() {
                    return Err(Error::param("a lobe spectrum needs at least one lobe"));
                }
                for lobe in &lobes {
                    check_positive("lobe width", lobe.width)?;
                    check_positive("lobe weight", lobe.weight)?;
                    if !lobe.center.is_finite() {
                        return Err(Error::param("lobe centre must be finite"));
                    }
                }
                compile_lobes(&lobes)
            }
        }
    }
}

/// Folds a frequency into the half-space used by all tables (first non-zero of x, y, z > 0).
fn fold(f: Vec3) -> Vec3 {
    let negative = if f.x != 0.0 {
        f.x < 0.0
    } else if f.y != 0.0 {
        f.y < 0.0
    } else {
        f.z < 0.0
    };
    if negative { -f } else { f }
}

/// The `k`-th point of the R2 low-discrepancy sequence (Roberts 2018) in `[0, 1)^2`.
fn r2(k: usize) -> Vec2 {
    const G: f64 = 1.324_717_957_244_746;
    let x = (0.5 + k as f64 / G).fract();
    let y = (0.5 + k as f64 / (G * G)).fract();
    Vec2::new(x as f32, y as f32)
}

/// A standard normal 2D sample from a point of the unit square (Box-Muller).
fn gaussian_2d(u: Vec2) -> Vec2 {
    let radius = (-2.0 * (1.0 - u.x).max(1e-7).ln()).sqrt();
    Vec2::from_angle(TAU * u.y) * radius
}

fn compile_lobes(lobes: &[Lobe]) -> Result<SamplingTable> {
    let kernel_width = lobes.iter().map(|l| l.width).fold(f32::INFINITY, f32::min);
    let total: f32 = lobes.iter().map(|l| l.weight).sum();
    // Entries per lobe proportional to its weight (largest remainder, so they sum exactly).
    let exact: Vec<f32> = lobes
        .iter()
        .map(|l| l.weight / total * TABLE_SIZE as f32)
        .collect();
    let mut counts: Vec<usize> = exact.iter().map(|e| e.floor() as usize).collect();
    let mut order: Vec<usize> = (0..lobes.len()).collect();
    order.sort_by(|&a, &b| (exact[b] - exact[b].floor()).total_cmp(&(exact[a] - exact[a].floor())));
    let missing = TABLE_SIZE - counts.iter().sum::<usize>();
    for &i in order.iter().cycle().take(missing) {
        counts[i] += 1;
    }
    let mut frequencies = Vec::with_capacity(TABLE_SIZE);
    for (lobe, &count) in lobes.iter().zip(&counts) {
        // The kernel already blurs by kernel_width; the table adds the remaining variance.
        let extra = (lobe.width * lobe.width - kernel_width * kernel_width)
            .max(0.0)
            .sqrt();
        for k in 0..count {
            let jitter = if extra > 0.0 {
                gaussian_2d(r2(k)) * extra
            } else {
                Vec2::ZERO
            };
            frequencies.push(fold((lobe.center + jitter).extend(0.0)));
        }
    }
    Ok(SamplingTable {
        kernel_width,
        frequencies,
        frame: FrequencyFrame::Tangent,
    })
}

fn compile_image(psd: &PsdImage, bandwidth: Option<f32>) -> Result<SamplingTable> {
    let image = &psd.image;
    let pixels = image.width * image.height;
    if pixels == 0 || image.data.len() != pixels {
        return Err(Error::param(
            "PSD image is empty or its size does not match its data",
        ));
    }
    if !(psd.max_frequency.is_finite() && psd.max_frequency > 0.0) {
        return Err(Error::param("PSD max frequency must be positive"));
    }
    let mut cdf = Vec::with_capacity(pixels);
    let mut running = 0.0f64;
    for &v in &image.data {
        running += v.max(0.0) as f64;
        cdf.push(running);
    }
    if running <= 0.0 {
        return Err(Error::param("PSD image has no energy"));
    }
    let bin = 2.0 * psd.max_frequency / image.width.max(image.height) as f32;
    let kernel_width = bandwidth.unwrap_or(bin);
    if !(kernel_width.is_finite() && kernel_width > 0.0) {
        return Err(Error::param("PSD bandwidth must be positive"));
    }
    // Stratified inverse-CDF sampling, jittered inside each bin by the R2 sequence.
    let frequencies = (0..TABLE_SIZE)
        .map(|k| {
            let target = (k as f64 + 0.5) / TABLE_SIZE as f64 * running;
            let index = cdf.partition_point(|&c| c < target).min(pixels - 1);
            let x = (index % image.width) as f32;
            let y = (index / image.width) as f32;
            let jitter = r2(k);
            fold(psd.frequency_of(x + jitter.x, y + jitter.y).extend(0.0))
        })
        .collect();
    Ok(SamplingTable {
        kernel_width,
        frequencies,
        frame: FrequencyFrame::Tangent,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lifted ring, projected on any plane and rescaled, is the ring again: every
    /// magnitude kept, directions uniform (mod pi: kernels are even) in that plane, and on
    /// `z = 0` exactly the planar table.
    #[test]
    fn a_lifted_ring_is_a_ring_on_every_plane() {
        let table = Spectrum::Ring {
            frequency: 0.1,
            width: 0.0125,
        }
        .compile()
        .unwrap();
        assert_eq!(table.frame, FrequencyFrame::Isotropic);
        let lifted = table.surface_frequencies();
        let normals = [
            Vec3::Z,
            Vec3::X,
            Vec3::new(0.3, -0.8, 0.52).normalize(),
            Vec3::new(-0.9, 0.1, 0.42).normalize(),
        ];
        for n in normals {
            let u = n.any_orthonormal_vector();
            let v = n.cross(u);
            let mut bins = [0usize; 8];
            for (f, planar) in lifted.iter().zip(&table.frequencies) {
                let f_n = f.dot(n);
                let r = isotropic_rescale(f.x, f.y, f.z, f_n, n);
                let g = (*f - n * f_n) * r;
                assert!((g.length() - 0.1).abs() < 1e-5, "{n}: {g}");
                if n == Vec3::Z {
                    assert!((g - *planar).length() < 1e-6, "{g} vs {planar}");
                }
                let angle = g.dot(v).atan2(g.dot(u)).rem_euclid(PI);
                bins[((angle / PI * 8.0) as usize).min(7)] += 1;
            }
            let expected = TABLE_SIZE / 8;
            assert!(
                bins.iter().all(|&b| b.abs_diff(expected) < expected / 6),
                "{n}: {bins:?}"
            );
        }
    }

    #[test]
    fn bilobe_table_is_its_centre() {
        let table = Spectrum::BiLobe {
            frequency: 0.1,
            orientation: 0.3,
            width: 0.01,
        }
        .compile()
        .unwrap();
        assert_eq!(table.frequencies.len(), TABLE_SIZE);
        let c = Vec2::from_angle(0.3) * 0.1;
        assert!(
            table
                .frequencies
                .iter()
                .all(|f| (f.truncate() - c).length() < 1e-6)
        );
        assert!((table.kernel_width - 0.01).abs() < 1e-9);
    }

    #[test]
    fn lobes_of_different_widths_add_the_missing_spread() {
        let table = Spectrum::Lobes(vec![
            Lobe {
                center: Vec2::new(0.1, 0.0),
                width: 0.01,
                weight: 1.0,
            },
            Lobe {
                center: Vec2::new(0.15, 0.2),
                width: 0.03,
                weight: 3.0,
            },
        ])
        .compile()
        .unwrap();
        let second: Vec<Vec3> = table
            .frequencies
            .iter()
            .copied()
            .filter(|f| f.y > 0.1)
            .collect();
        assert_eq!(second.len(), 3 * TABLE_SIZE / 4);
        let mean_x = second.iter().map(|f| f.x).sum::<f32>() / second.len() as f32;
        let var_x =
            second.iter().map(|f| (f.x - mean_x).powi(2)).sum::<f32>() / second.len() as f32;
        // Total lobe variance = kernel^2 + table^2 = 0.03^2.
        let expected = 0.03f32 * 0.03 - 0.01 * 0.01;
        assert!(
            (var_x - expected).abs() < 0.05 * expected,
            "{var_x} vs {expected}"
        );
    }

    #[test]
    fn tables_lie_in_one_half_plane() {
        for spectrum in [
            Spectrum::Ring {
                frequency: 0.1,
                width: 0.01,
            },
            Spectrum::HexaLobe {
                frequencies: vec![0.1, 0.2],
                orientation: 0.0,
                width: 0.01,
            },
        ] {
            let table = spectrum.compile().unwrap();
            assert!(
                table
                    .frequencies
                    .iter()
                    .all(|f| f.x > 0.0 || (f.x == 0.0 && f.y >= 0.0))
            );
        }
    }

    #[test]
    fn psd_image_draws_where_the_energy_is() {
        // One bright pixel (48, 32): frequency (+0.5 max, 0).
        let image = Field::from_fn(64, 64, |x, y| (x == 48 && y == 32) as u8 as f32);
        let table = Spectrum::Image {
            psd: PsdImage {
                image,
                max_frequency: 0.2,
            },
            bandwidth: None,
        }
        .compile()
        .unwrap();
        for f in &table.frequencies {
            assert!(
                (f.x - 0.1).abs() <= 0.2 / 32.0 + 1e-6 && f.y.abs() <= 0.2 / 32.0 + 1e-6,
                "{f}"
            );
        }
    }

    #[test]
    fn invalid_spectra_are_errors() {
        assert!(
            Spectrum::BiLobe {
                frequency: 0.1,
                orientation: 0.0,
                width: 0.0
            }
            .compile()
            .is_err()
        );
        assert!(
            Spectrum::Ring {
                frequency: f32::NAN,
                width: 0.1
            }
            .compile()
            .is_err()
        );
        assert!(Spectrum::Lobes(vec![]).compile().is_err());
    }
}
