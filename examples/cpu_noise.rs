//! Gabor noise on the CPU as a noise-rs source: evaluate points one by one, normalize the
//! contrast (`StationaryNoise2d`), compose with noise-rs combinators, write a PNG.
//!
//! ```sh
//! cargo run --release --example cpu_noise [SIDE]
//! ```
//!
//! Writes `out/examples/cpu_noise.png`: raw stripes | stationary stripes | the stationary
//! stripes warped by noise-rs's `Turbulence` over `Perlin`, each through the boot's leather
//! LUT, whose hard step turns contrast oscillations into blotches.

use std::error::Error;

use gabornorm::analysis::contrast_cv;
use gabornorm::contrast::{Estimator, StationaryNoise2d};
use gabornorm::field::Field;
use gabornorm::lut::Lut;
use gabornorm::noise::{GaborNoise, ImpulseConfig};
use gabornorm::shading::lut_coordinate;
use gabornorm::spectrum::Spectrum;
use image::RgbImage;
use noise::{NoiseFn, Perlin, Turbulence};

fn main() -> Result<(), Box<dyn Error>> {
    let side: usize = match std::env::args().nth(1) {
        Some(s) => s.parse()?,
        None => 384,
    };
    // Stripes: a 16-pixel wavelength, a narrow lobe (slow, strong contrast oscillations).
    let frequency = 1.0 / 16.0;
    let spectrum = Spectrum::BiLobe {
        frequency,
        orientation: 0.6,
        width: frequency / 12.0,
    };
    let gabor = GaborNoise::new(spectrum.compile()?, ImpulseConfig::default())?;
    // The seed's real-time estimate at every point: 32 window samples at L = 2 wavelengths.
    let stationarity = 2.0 / frequency;
    let stationary =
        StationaryNoise2d::new(gabor.clone(), stationarity, 32, Estimator::Envelope, 0.1)?;
    // noise-rs composition: domain warping by Perlin turbulence, on the stationary source.
    let warped = Turbulence::<_, Perlin>::new(&stationary)
        .set_frequency(1.0 / 96.0)
        .set_power(12.0)
        .set_roughness(2);

    let field = |source: &dyn NoiseFn<f64, 2>| {
        Field::from_fn(side, side, |x, y| source.get([x as f64, y as f64]) as f32)
    };
    let lut = Lut::boot();
    let colour = |f: &Field| {
        RgbImage::from_fn(side as u32, side as u32, |x, y| {
            let c = lut.sample(lut_coordinate(f.get(x as usize, y as usize), 0.2));
            image::Rgb(c.to_array().map(|v| (v * 255.0).round() as u8))
        })
    };
    let (raw, normalized, composed) = (field(&gabor), field(&stationary), field(&warped));
    println!(
        "contrast CV at L = {stationarity} px: raw {:.3}, stationary {:.3}",
        contrast_cv(&raw, stationarity),
        contrast_cv(&normalized, stationarity)
    );
    let sheet = gabornorm::image_io::side_by_side(
        &gabornorm::image_io::side_by_side(
            &colour(&raw),
            &colour(&normalized),
            4,
            image::Rgb([255; 3]),
        ),
        &colour(&composed),
        4,
        image::Rgb([255; 3]),
    );
    std::fs::create_dir_all("out/examples")?;
    let path = std::path::Path::new("out/examples/cpu_noise.png");
    gabornorm::image_io::write_rgb8(path, &sheet)?;
    println!(
        "wrote {} (raw | stationary | stationary + turbulence)",
        path.display()
    );
    Ok(())
}
