//! Colour look-up tables: 256-entry sRGB ramps mapping a noise value in [0, 1] to a colour.
//!
//! Entry `i` holds the colour at `t = i / 255`; [`Lut::sample`] interpolates linearly between
//! neighbouring entries (in sRGB), which is what a 256-texel texture with linear filtering,
//! clamp-to-edge addressing and coordinate `u = (t·255 + 0.5) / 256` gives on the GPU.

use std::path::Path;

use glam::Vec3;

use crate::{Error, Result};

/// Number of entries in a [`Lut`].
pub const LUT_SIZE: usize = 256;

/// A 256-entry colour ramp, sRGB-encoded values in [0, 1].
#[derive(Clone, Debug, PartialEq)]
pub struct Lut {
    entries: Vec<Vec3>,
}

/// The built-in tables, by name, in the order [`Lut::names`] lists them.
const NAMES: &[&str] = &["gray", "boot", "spots", "stripes", "hat", "heat"];

fn rgb(r: u8, g: u8, b: u8) -> Vec3 {
    Vec3::new(r as f32, g as f32, b as f32) / 255.0
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl Lut {
    /// Builds a table from a function of `t ∈ [0, 1]` returning sRGB in [0, 1] (clamped; NaN
    /// components become 0).
    pub fn from_fn(f: impl Fn(f32) -> Vec3) -> Lut {
        let entries = (0..LUT_SIZE)
            .map(|i| {
                let c = f(i as f32 / (LUT_SIZE - 1) as f32);
                Vec3::new(clamp01(c.x), clamp01(c.y), clamp01(c.z))
            })
            .collect();
        Lut { entries }
    }

    /// Builds a table from `(position, [r, g, b])` stops (positions in [0, 1], 8-bit sRGB),
    /// interpolating linearly in sRGB between consecutive stops and holding the end colours
    /// outside them. Stops are sorted by position first; two stops at the same position make a
    /// hard step. Errors on no stops or a non-finite position.
    pub fn from_stops(stops: &[(f32, [u8; 3])]) -> Result<Lut> {
        if stops.is_empty() {
            return Err(Error::param("a colour ramp needs at least one stop"));
        }
        if let Some((p, _)) = stops.iter().find(|(p, _)| !p.is_finite()) {
            return Err(Error::param(format!(
                "colour ramp stop at non-finite position {p}"
            )));
        }
        let mut stops: Vec<(f32, Vec3)> = stops
            .iter()
            .map(|&(p, [r, g, b])| (p, rgb(r, g, b)))
            .collect();
        stops.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(Lut::from_fn(|t| {
            let first = stops[0];
            let last = stops[stops.len() - 1];
            if t <= first.0 {
                return first.1;
            }
            if t >= last.0 {
                return last.1;
            }
            // The last stop at or before t, and the one after it.
            let k = stops.partition_point(|s| s.0 <= t);
            let (p0, c0) = stops[k - 1];
            let (p1, c1) = stops[k];
            if p1 <= p0 {
                return c1;
            }
            c0.lerp(c1, (t - p0) / (p1 - p0))
        }))
    }

    fn from_known_stops(stops: &[(f32, [u8; 3])]) -> Lut {
        // Built-in stops are never empty and always finite.
        Lut::from_stops(stops).unwrap_or_else(|_| Lut::gray())
    }

    /// Black to white, linear in the sRGB encoding (entry `i` is `i / 255`).
    pub fn gray() -> Lut {
        Lut::from_fn(Vec3::splat)
    }

    /// The leather ramp of Lagae's boot: dark brown up to a bright ochre at 0.34, a hard step
    /// down to a dark red-brown at 0.36, then a ramp up to a light orange tan.
    pub fn boot() -> Lut {
        Lut::from_known_stops(&[
            (0.00, [29, 29, 29]),
            (0.10, [68, 44, 28]),
            (0.20, [107, 58, 28]),
            (0.30, [146, 73, 28]),
            (0.34, [162, 78, 27]),
            (0.36, [92, 37, 28]),
            (0.40, [106, 44, 31]),
            (0.50, [135, 61, 35]),
            (0.60, [161, 77, 40]),
            (0.70, [186, 92, 45]),
            (0.80, [210, 106, 48]),
            (0.90, [232, 119, 52]),
            (1.00, [255, 133, 56]),
        ])
    }

    /// Threshold look for reaction-diffusion spots: a light cream background, dark brown spots
    /// where the value exceeds ~0.8 (smooth transition over 0.77..0.83).
    pub fn spots() -> Lut {
        let light = rgb(236, 222, 190);
        let dark = rgb(48, 32, 24);
        Lut::from_fn(|t| light.lerp(dark, smoothstep(0.77, 0.83, t)))
    }

    /// Threshold look for reaction-diffusion stripes: near-black below 0.5, off-white above,
    /// with a narrow smooth transition over 0.46..0.54.
    pub fn stripes() -> Lut {
        let dark = rgb(26, 22, 20);
        let light = rgb(238, 232, 218);
        Lut::from_fn(|t| dark.lerp(light, smoothstep(0.46, 0.54, t)))
    }

    /// A felt ramp for a fedora: dark charcoal-brown through a warm brown to tan.
    pub fn hat() -> Lut {
        Lut::from_known_stops(&[
            (0.00, [38, 33, 30]),
            (0.25, [66, 54, 45]),
            (0.50, [104, 83, 63]),
            (0.75, [150, 121, 89]),
            (1.00, [196, 164, 122]),
        ])
    }

    /// A perceptual ramp for contrast and variance fields: matplotlib's *inferno* (black,
    /// purple, red, orange, pale yellow), sampled at ten stops.
    pub fn heat() -> Lut {
        Lut::from_known_stops(&[
            (0.0, [0x00, 0x00, 0x04]),
            (1.0 / 9.0, [0x1b, 0x0c, 0x41]),
            (2.0 / 9.0, [0x4a, 0x0c, 0x6b]),
            (3.0 / 9.0, [0x78, 0x1c, 0x6d]),
            (4.0 / 9.0, [0xa5, 0x2c, 0x60]),
            (5.0 / 9.0, [0xcf, 0x44, 0x46]),
            (6.0 / 9.0, [0xed, 0x69, 0x25]),
            (7.0 / 9.0, [0xfb, 0x9b, 0x06]),
            (8.0 / 9.0, [0xf7, 0xd1, 0x3d]),
            (1.0, [0xfc, 0xff, 0xa4]),
        ])
    }

    /// Reads a horizontal colour strip from an image (any format the crate decodes): the middle
    /// row, resampled linearly across its width to 256 entries (a 256-pixel-wide strip is taken
    /// as is). Alpha is ignored.
    pub fn from_png(path: impl AsRef<Path>) -> Result<Lut> {
        let path = path.as_ref();
        Self::from_image(crate::image_io::read_image(path)?, path)
    }

    /// [`Lut::from_png`] of a decoded image (`path` names it in errors).
    pub fn from_image(image: image::DynamicImage, path: &Path) -> Result<Lut> {
        let img = image.into_rgb32f();
        let (w, h) = img.dimensions();
        if w == 0 || h == 0 {
            return Err(Error::image(path, "colour strip is empty"));
        }
        let y = h / 2;
        let px = |x: u32| -> Vec3 {
            let p = img.get_pixel(x, y).0;
            Vec3::new(p[0], p[1], p[2])
        };
        Ok(Lut::from_fn(|t| {
            let x = t * (w - 1) as f32;
            let x0 = (x.floor() as u32).min(w - 1);
            let x1 = (x0 + 1).min(w - 1);
            px(x0).lerp(px(x1), x - x0 as f32)
        }))
    }

    /// A built-in table by name (case-insensitive, see [`Lut::names`]), otherwise an image file
    /// read with [`Lut::from_png`].
    pub fn parse(name_or_path: &str) -> Result<Lut> {
        let key = name_or_path.trim().to_ascii_lowercase();
        match key.as_str() {
            "gray" | "grey" => return Ok(Lut::gray()),
            "boot" => return Ok(Lut::boot()),
            "spots" => return Ok(Lut::spots()),
            "stripes" => return Ok(Lut::stripes()),
            "hat" => return Ok(Lut::hat()),
            "heat" => return Ok(Lut::heat()),
            _ => {}
        }
        let path = Path::new(name_or_path);
        if let Some(kind) = crate::budget::not_regular(path) {
            Err(Error::param(format!(
                "colour LUT '{}': not a regular file ({kind})",
                path.display()
            )))
        } else if path.is_file() {
            Lut::from_png(path)
        } else {
            Err(Error::param(format!(
                "unknown colour LUT '{name_or_path}': not a built-in name ({}) and no such file",
                NAMES.join(", ")
            )))
        }
    }

    /// Names of the built-in tables.
    pub fn names() -> &'static [&'static str] {
        NAMES
    }

    /// The colour at `t` (clamped to [0, 1]; NaN gives the first entry), sRGB in [0, 1],
    /// interpolated linearly between the two nearest entries.
    pub fn sample(&self, t: f32) -> Vec3 {
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let x = t * (LUT_SIZE - 1) as f32;
        let i0 = (x.floor() as usize).min(LUT_SIZE - 1);
        let i1 = (i0 + 1).min(LUT_SIZE - 1);
        self.entries[i0].lerp(self.entries[i1], x - i0 as f32)
    }

    /// The 256 entries, sRGB in [0, 1].
    pub fn entries(&self) -> &[Vec3] {
        &self.entries
    }

    /// The 256 entries as 8-bit sRGB with opaque alpha (for a 256 × 1 RGBA8 texture).
    pub fn as_rgba8(&self) -> Vec<[u8; 4]> {
        self.entries
            .iter()
            .map(|c| [to_u8(c.x), to_u8(c.y), to_u8(c.z), 255])
            .collect()
    }
}

/// Rows of a [`LutStack`]: blur widths from 0 to [`LUT_BLUR_MAX`] in equal steps.
pub const LUT_BLUR_ROWS: usize = 64;
/// The widest blur of a [`LutStack`]: a Gaussian of std 1 in LUT coordinates (the whole
/// table averaged, ends weighted by the clamp).
pub const LUT_BLUR_MAX: f32 = 1.0;

/// A LUT blurred by Gaussians of growing width, for filtered noise: where the pixel filter
/// removed variance `lost` from a unit value `u`, the pixel's expected colour is the LUT
/// averaged over the missing detail, `E[LUT(0.5 + c (u + sqrt(lost) z))]` with `z` standard
/// normal, i.e. the LUT blurred by a Gaussian of std `c sqrt(lost)` read at `0.5 + c u`.
/// Row `k` is the LUT convolved in linear light, ends held (as the coordinate clamps), with a
/// Gaussian of std `k / (rows - 1) * LUT_BLUR_MAX`; row 0 is the LUT itself. In the distance
/// a filtered render so tends to the pattern's mean colour, not to the LUT's middle entry.
#[derive(Clone, Debug, PartialEq)]
pub struct LutStack {
    /// `LUT_BLUR_ROWS` rows of `LUT_SIZE` sRGB entries.
    rows: Vec<Vec<Vec3>>,
}

impl Lut {
    /// This table blurred at every width of a [`LutStack`].
    pub fn blur_stack(&self) -> LutStack {
        use crate::colour::{linear_to_srgb_vec3, srgb_to_linear_vec3};
        let linear: Vec<Vec3> = self
            .entries
            .iter()
            .map(|&c| srgb_to_linear_vec3(c))
            .collect();
        let last = LUT_SIZE as i64 - 1;
        let rows = (0..LUT_BLUR_ROWS)
            .map(|k| {
                let sigma = LUT_BLUR_MAX * k as f32 / (LUT_BLUR_ROWS - 1) as f32 * last as f32;
                if sigma < 0.25 {
                    return self.entries.clone();
                }
                let reach = (4.0 * sigma).ceil() as i64;
                let weights: Vec<f32> = (-reach..=reach)
                    .map(|m| (-(m * m) as f32 / (2.0 * sigma * sigma)).exp())
                    .collect();
                let total: f32 = weights.iter().sum();
                (0..=last)
                    .map(|i| {
                        let sum: Vec3 = (-reach..=reach)
                            .zip(&weights)
                            .map(|(m, &w)| linear[(i + m).clamp(0, last) as usize] * w)
                            .sum();
                        linear_to_srgb_vec3(sum / total)
                    })
                    .collect()
            })
            .collect();
        LutStack { rows }
    }
}

impl LutStack {
    /// The colour at LUT coordinate `t` blurred by std `blur` (both clamped to their ranges),
    /// sRGB: bilinear between entries and rows, as a `256 x rows` texture with linear filtering
    /// samples it at `((t 255 + 0.5) / 256, (blur / max (rows - 1) + 0.5) / rows)`.
    pub fn sample(&self, t: f32, blur: f32) -> Vec3 {
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let r = if blur.is_nan() {
            0.0
        } else {
            (blur / LUT_BLUR_MAX).clamp(0.0, 1.0) * (LUT_BLUR_ROWS - 1) as f32
        };
        let x = t * (LUT_SIZE - 1) as f32;
        let i0 = (x.floor() as usize).min(LUT_SIZE - 1);
        let i1 = (i0 + 1).min(LUT_SIZE - 1);
        let r0 = (r.floor() as usize).min(LUT_BLUR_ROWS - 1);
        let r1 = (r0 + 1).min(LUT_BLUR_ROWS - 1);
        let row = |k: usize| self.rows[k][i0].lerp(self.rows[k][i1], x - i0 as f32);
        row(r0).lerp(row(r1), r - r0 as f32)
    }

    /// The rows as 8-bit sRGB with opaque alpha, row after row (a `256 x LUT_BLUR_ROWS`
    /// RGBA8 texture).
    pub fn as_rgba8(&self) -> Vec<[u8; 4]> {
        self.rows
            .iter()
            .flatten()
            .map(|c| [to_u8(c.x), to_u8(c.y), to_u8(c.z), 255])
            .collect()
    }
}

fn clamp01(v: f32) -> f32 {
    if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) }
}

fn to_u8(v: f32) -> u8 {
    (clamp01(v) * 255.0 + 0.5) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_blurred_lut_averages_in_linear_light() {
        let stack = Lut::boot().blur_stack();
        // Row 0 is the table; a zero blur reads it.
        for i in 0..=20 {
            let t = i as f32 / 20.0;
            assert!((stack.sample(t, 0.0) - Lut::boot().sample(t)).length() < 1e-6);
        }
        // A hard black/white step blurred by std 0.1 at its edge: half black, half white in
        // linear light, so sRGB 0.735, not 0.5.
        let step = Lut::from_stops(&[(0.5, [0, 0, 0]), (0.5, [255, 255, 255])]).unwrap();
        let edge = step.blur_stack().sample(0.5, 0.1).x;
        assert!((edge - 0.735).abs() < 0.01, "{edge}");
        // At the widest blur the middle reads nearly the table's mean over the clamped
        // Gaussian: for the step, symmetric about 0.5, again half and half.
        let wide = step.blur_stack().sample(0.5, LUT_BLUR_MAX).x;
        assert!((wide - 0.735).abs() < 0.01, "{wide}");
        assert_eq!(stack.as_rgba8().len(), LUT_SIZE * LUT_BLUR_ROWS);
    }

    fn luminance(c: Vec3) -> f32 {
        c.dot(Vec3::new(0.2126, 0.7152, 0.0722))
    }

    fn temp_dir(tag: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("gabornorm-lut-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn boot_step_is_between_034_and_036() {
        let lut = Lut::boot();
        let bright = lut.sample(0.34);
        let dark = lut.sample(0.36);
        assert!(
            luminance(bright) > luminance(dark) + 0.1,
            "{bright} vs {dark}"
        );
        // Close to the stop colours (within the 1/255 entry spacing).
        assert!(
            (bright - rgb(162, 78, 27)).abs().max_element() < 0.02,
            "{bright}"
        );
        assert!(
            (dark - rgb(92, 37, 28)).abs().max_element() < 0.02,
            "{dark}"
        );
        // Monotonically brighter on each side of the step.
        for k in 0..33 {
            let (a, b) = (k as f32 / 100.0, (k + 1) as f32 / 100.0);
            assert!(luminance(lut.sample(b)) >= luminance(lut.sample(a)));
        }
        for k in 36..100 {
            let (a, b) = (k as f32 / 100.0, (k + 1) as f32 / 100.0);
            assert!(luminance(lut.sample(b)) >= luminance(lut.sample(a)));
        }
        assert_eq!(lut.as_rgba8()[0], [29, 29, 29, 255]);
        assert_eq!(lut.as_rgba8()[255], [255, 133, 56, 255]);
    }

    #[test]
    fn sample_clamps_and_interpolates() {
        let g = Lut::gray();
        assert_eq!(g.sample(-3.0), Vec3::ZERO);
        assert_eq!(g.sample(f32::NAN), Vec3::ZERO);
        assert_eq!(g.sample(7.0), Vec3::ONE);
        for t in [0.0, 0.1, 0.333, 0.5, 0.77, 1.0] {
            assert!((g.sample(t) - Vec3::splat(t)).abs().max_element() < 1e-6);
        }
        let rgba = g.as_rgba8();
        assert_eq!(rgba.len(), 256);
        assert!(
            rgba.iter()
                .enumerate()
                .all(|(i, c)| *c == [i as u8, i as u8, i as u8, 255])
        );
    }

    #[test]
    fn threshold_looks() {
        let s = Lut::stripes();
        assert!(luminance(s.sample(0.4)) < 0.15 && luminance(s.sample(0.6)) > 0.85);
        assert!(luminance(s.sample(0.0)) == luminance(s.sample(0.45)));
        let sp = Lut::spots();
        assert!(luminance(sp.sample(0.5)) > 0.8 && luminance(sp.sample(0.9)) < 0.2);
        assert!(luminance(sp.sample(0.75)) == luminance(sp.sample(0.0)));
        let h = Lut::heat();
        for k in 0..255 {
            assert!(luminance(h.entries()[k + 1]) >= luminance(h.entries()[k]) - 1e-3);
        }
        let hat = Lut::hat();
        assert!(luminance(hat.sample(1.0)) > luminance(hat.sample(0.0)));
    }

    #[test]
    fn parse_names_and_errors() {
        for name in Lut::names() {
            assert!(Lut::parse(name).is_ok(), "{name}");
            assert!(Lut::parse(&name.to_uppercase()).is_ok(), "{name}");
        }
        assert_eq!(Lut::parse("boot").unwrap(), Lut::boot());
        let err = Lut::parse("no-such-lut").unwrap_err().to_string();
        for name in Lut::names() {
            assert!(err.contains(name), "{err}");
        }
        assert!(err.contains("no-such-lut"));
        // A file that is not an image: a decoding error naming the file.
        let dir = temp_dir("parse");
        let bogus = dir.join("bogus.png");
        std::fs::write(&bogus, b"not a png").unwrap();
        let err = Lut::parse(bogus.to_str().unwrap()).unwrap_err().to_string();
        assert!(err.contains("bogus.png"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
        assert!(Lut::from_stops(&[]).is_err());
        assert!(Lut::from_stops(&[(f32::NAN, [0, 0, 0])]).is_err());
    }

    #[test]
    fn png_strip_round_trips() {
        let dir = temp_dir("strip");
        let lut = Lut::heat();
        // 256 × 5 strip; rows other than the middle one are junk that must be ignored.
        let mut img = image::RgbImage::new(256, 5);
        for (x, y, p) in img.enumerate_pixels_mut() {
            let c = lut.as_rgba8()[x as usize];
            *p = if y == 2 {
                image::Rgb([c[0], c[1], c[2]])
            } else {
                image::Rgb([255, 0, 255])
            };
        }
        let path = dir.join("strip.png");
        crate::image_io::write_rgb8(&path, &img).unwrap();
        let back = Lut::parse(path.to_str().unwrap()).unwrap();
        assert_eq!(back.as_rgba8(), lut.as_rgba8());

        // A narrow strip is resampled linearly: 2 pixels black → white give the gray ramp.
        let mut img = image::RgbImage::new(2, 1);
        img.put_pixel(1, 0, image::Rgb([255, 255, 255]));
        let path = dir.join("two.png");
        crate::image_io::write_rgb8(&path, &img).unwrap();
        assert_eq!(
            Lut::from_png(&path).unwrap().as_rgba8(),
            Lut::gray().as_rgba8()
        );

        // A 1-pixel strip is a constant table.
        let img = image::RgbImage::from_pixel(1, 1, image::Rgb([10, 20, 30]));
        let path = dir.join("one.png");
        crate::image_io::write_rgb8(&path, &img).unwrap();
        assert!(
            Lut::from_png(&path)
                .unwrap()
                .as_rgba8()
                .iter()
                .all(|c| *c == [10, 20, 30, 255])
        );
        std::fs::remove_dir_all(&dir).ok();

        assert!(Lut::from_png(dir.join("missing.png")).is_err());
    }
}
