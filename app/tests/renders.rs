//! End-to-end renders: the demo at small size, and the real-world boot and fedora of
//! tests/data/real with visible, normalized noise.

mod common;

use gabornorm::mesh::Mesh;
use gabornorm::pipeline::{JobSettings, SpectrumChoice, prepare};
use gabornorm::render::RenderSettings;
use gabornorm::shading::Normalization;
use image::RgbImage;

/// Pixels that differ from the background colour (the top-left corner).
fn foreground(img: &RgbImage) -> Vec<[f32; 3]> {
    let bg = *img.get_pixel(0, 0);
    img.pixels()
        .filter(|p| p.0.iter().zip(bg.0).any(|(a, b)| a.abs_diff(b) > 6))
        .map(|p| p.0.map(|c| c as f32 / 255.0))
        .collect()
}

/// Mean absolute difference between horizontally adjacent foreground pixels' luma: large
/// for a noise texture, small for smooth shading.
fn high_frequency(img: &RgbImage) -> f32 {
    let bg = *img.get_pixel(0, 0);
    let luma = |x, y| {
        let p: &image::Rgb<u8> = img.get_pixel(x, y);
        (p.0[0] as f32 * 0.2126 + p.0[1] as f32 * 0.7152 + p.0[2] as f32 * 0.0722) / 255.0
    };
    let (mut sum, mut n) = (0.0, 0);
    for y in 0..img.height() {
        for x in 0..img.width() - 1 {
            if *img.get_pixel(x, y) != bg && *img.get_pixel(x + 1, y) != bg {
                sum += (luma(x, y) - luma(x + 1, y)).abs();
                n += 1;
            }
        }
    }
    sum / n.max(1) as f32
}

/// Fraction of the foreground pixels of `a` whose colour differs from `b`'s by more than
/// 8/255 in some channel.
fn differing_fraction(a: &RgbImage, b: &RgbImage) -> f32 {
    let bg = *a.get_pixel(0, 0);
    let (mut differing, mut total) = (0, 0);
    for (p, q) in a.pixels().zip(b.pixels()) {
        if *p != bg {
            total += 1;
            if p.0.iter().zip(q.0).any(|(x, y)| x.abs_diff(y) > 8) {
                differing += 1;
            }
        }
    }
    differing as f32 / total.max(1) as f32
}

#[test]
fn demo_renders_boot_and_hat_with_noise() {
    let dir = common::scratch("demo");
    let (status, stdout, stderr) = common::gabornorm(&[
        "demo",
        dir.to_str().unwrap(),
        "--size",
        "160",
        "--supersampling",
        "1",
    ]);
    assert!(status.success(), "{stderr}");
    assert!(stdout.contains("boot_compare.png"), "{stdout}");
    for name in ["boot", "hat"] {
        let raw = image::open(dir.join(format!("{name}_raw.png")))
            .unwrap()
            .to_rgb8();
        let normalized = image::open(dir.join(format!("{name}_normalized.png")))
            .unwrap()
            .to_rgb8();
        let compare = image::open(dir.join(format!("{name}_compare.png")))
            .unwrap()
            .to_rgb8();
        assert_eq!(compare.width(), 2 * raw.width(), "{name}: side by side");
        let coverage = foreground(&normalized).len() as f32 / (160.0 * 160.0);
        let hf_raw = high_frequency(&raw);
        let hf_norm = high_frequency(&normalized);
        let diff = differing_fraction(&raw, &normalized);
        println!(
            "{name}: coverage {coverage:.2}, high-frequency raw {hf_raw:.3} normalized {hf_norm:.3}, pixels changed by normalization {diff:.3}"
        );
        assert!(
            coverage > 0.1,
            "{name}: the model covers only {coverage} of the image"
        );
        assert!(
            hf_norm > 0.02 && hf_raw > 0.02,
            "{name}: no noise texture visible"
        );
        // The hat's ring spectrum oscillates less than the boot's narrow hexa-lobe: the surface
        // window changes 3.8 % of its pixels by more than 8/255 (the boot 17 %). A lost
        // normalization changes none.
        let least = if name == "boot" { 0.1 } else { 0.02 };
        assert!(diff > least, "{name}: normalized is the same as raw");
    }
}

#[test]
fn real_boot_and_fedora_render_with_normalized_noise() {
    for (file, spectrum) in [
        ("real/boot.obj", SpectrumChoice::Hexa),
        ("real/fedora_hat.obj", SpectrumChoice::Ring),
    ] {
        let mesh = Mesh::load(&common::data(file)).unwrap();
        let job = JobSettings {
            noise: gabornorm::pipeline::NoiseSettings {
                spectrum,
                ..Default::default()
            },
            render: RenderSettings {
                width: 128,
                height: 128,
                supersampling: 1,
                ..RenderSettings::default()
            },
            ..JobSettings::default()
        };
        let prepared = prepare(mesh, &job).unwrap();
        let field = prepared.render_unit_field(&job, Normalization::Vertex);
        let values: Vec<f32> = field.covered_values().collect();
        let n = values.len() as f32;
        let mean = values.iter().sum::<f32>() / n;
        let std = (values.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / n).sqrt();
        let rgb = prepared.render_rgb(&job, Normalization::Vertex);
        let hf = high_frequency(&rgb);
        println!(
            "{file}: {} px covered, normalized noise mean {mean:.3} std {std:.3}, image high-frequency {hf:.3}",
            values.len()
        );
        assert!(
            values.len() > 128 * 128 / 10,
            "{file}: too few pixels covered"
        );
        // Normalized noise has unit variance, up to the window estimate and the LUT clamp.
        assert!((0.7..1.4).contains(&std), "{file}: normalized std {std}");
        assert!(mean.abs() < 0.3, "{file}: mean {mean}");
        assert!(hf > 0.02, "{file}: no visible noise");
    }
}
