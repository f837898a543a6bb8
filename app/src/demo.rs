//! The demo's two scenes (the boot and the hat of the seed's Fig. 4) that `gabornorm demo`,
//! the figures, the tests and the benchmarks share, and their meshes.

use std::path::Path;

use gabornorm::Result;
use gabornorm::analysis::masked_local_std;
use gabornorm::colour::unorm_to_u8;
use gabornorm::lut::Lut;
use gabornorm::mesh::{Mesh, generate};
use gabornorm::pipeline::{JobSettings, PreparedMesh, SpectrumChoice};
use gabornorm::render::{CameraSpec, RenderSettings};
use gabornorm::shading::Normalization;
use image::RgbImage;

/// One demo scene: the name of its mesh (`boot` or `hat`) and its settings.
#[derive(Clone, Debug)]
pub struct DemoScene {
    pub name: &'static str,
    pub job: JobSettings,
}

/// The demo's two scenes (the seed's Figure 4, middle and right) at `size`^2 with
/// `supersampling`: the boot (hexa-lobe spectrum, the leather LUT with its hard step) and
/// the hat (blue-noise ring, felt LUT). Narrow lobes (1/12.5 of the frequency) and
/// `L` = 1.5 wavelengths make the raw contrast oscillations plain to see.
pub fn demo_scenes(size: u32, supersampling: u32) -> Vec<DemoScene> {
    let scene = |name, spectrum, lut, yaw_deg, pitch_deg| {
        let mut job = JobSettings::default();
        job.noise.spectrum = spectrum;
        job.noise.frequency = Some(30.0);
        job.noise.relative_width = 0.08;
        job.stationarity_wavelengths = 1.5;
        job.lut = lut;
        job.camera = CameraSpec::Orbit {
            yaw_deg,
            pitch_deg,
            fov_deg: 27.0,
        };
        job.render = RenderSettings {
            width: size,
            height: size,
            supersampling,
            ..RenderSettings::default()
        };
        DemoScene { name, job }
    };
    vec![
        scene("boot", SpectrumChoice::Hexa, Lut::boot(), 120.0, 20.0),
        scene("hat", SpectrumChoice::Ring, Lut::hat(), 20.0, 30.0),
    ]
}

/// The demo mesh `name` (`boot` or `hat`): `dir/NAME.obj` when it exists, else the procedural model generated in memory.
pub fn demo_mesh(dir: &Path, name: &str) -> Result<Mesh> {
    let path = dir.join(format!("{name}.obj"));
    if path.is_file() {
        return Mesh::load(&path);
    }
    log::info!(
        "{} not loaded: generating the {name} in memory",
        path.display()
    );
    Ok(match name {
        "boot" => generate::boot(generate::DEFAULT_BOOT_RESOLUTION),
        _ => generate::hat(generate::DEFAULT_HAT_RESOLUTION),
    })
}

/// The local contrast of the demo's render of `prepared` with `normalization`: the local
/// standard deviation of the unit-variance noise (one ray per pixel, unlit) over a Gaussian
/// window of std `L` in pixels at the mesh's centre, through the heat LUT from 0.5 (bottom)
/// to 1.5 (top); the background is the render's. Where the raw noise washes out or
/// saturates it is blue or red; normalized, one colour.
pub fn local_contrast_image(
    prepared: &PreparedMesh,
    job: &JobSettings,
    normalization: Normalization,
) -> RgbImage {
    let field = prepared.render_unit_field(job, normalization);
    let contrast = masked_local_std(&field.field, &field.covered, stationarity_px(prepared, job));
    let heat = Lut::heat();
    // The LUT and the background are sRGB already.
    let srgb = |c: glam::Vec3| image::Rgb([c.x, c.y, c.z].map(unorm_to_u8));
    let background = srgb(job.render.background);
    RgbImage::from_fn(job.render.width, job.render.height, |x, y| {
        let i = (y * job.render.width + x) as usize;
        match field.covered[i] {
            true => srgb(heat.sample(contrast.data[i] - 0.5)),
            false => background,
        }
    })
}

/// The stationarity scale `L` in pixels at the point the camera looks at.
fn stationarity_px(prepared: &PreparedMesh, job: &JobSettings) -> f32 {
    let camera = prepared.camera(job);
    let towards = (-camera.position()).normalize_or(glam::Vec3::Z);
    let across = towards.cross(glam::Vec3::Y).normalize_or(glam::Vec3::X);
    let l = prepared.contrast.stationarity;
    match (camera.project(glam::Vec3::ZERO), camera.project(across * l)) {
        (Some(a), Some(b)) => a.distance(b).max(1.0),
        _ => 8.0,
    }
}
