//! The demo's two scenes (the boot and the hat of the seed's Fig. 4) that `gabornorm demo`,
//! the figures, the tests and the benchmarks share, and their meshes.

use std::path::Path;

use gabornorm::Result;
use gabornorm::lut::Lut;
use gabornorm::mesh::{Mesh, generate};
use gabornorm::pipeline::{JobSettings, SpectrumChoice};
use gabornorm::render::{CameraSpec, RenderSettings};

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
