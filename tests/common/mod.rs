//! Helpers shared by the integration tests (each test binary includes this module).
//!
//! GPU tests FAIL when no adapter is usable, unless `GABORNORM_SKIP_GPU_TESTS=1`, which skips
//! them with a loud `SKIPPED` line on stderr (the convention of `tests/gpu_noise.rs`).

#![allow(dead_code)]

pub mod mutate;
pub mod snapshot;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use gabornorm::gpu::{GpuContext, GpuOptions};

pub const SKIP_VAR: &str = "GABORNORM_SKIP_GPU_TESTS";

/// The test binary's one GPU context (the default adapter: `WGPU_BACKEND` and
/// `WGPU_ADAPTER_NAME` are honoured), or `None` (with a loud line on stderr) when GPU tests
/// are skipped. Panics, failing the test, when no adapter is usable.
pub fn gpu() -> Option<&'static GpuContext> {
    static CONTEXT: OnceLock<Result<GpuContext, String>> = OnceLock::new();
    if skipped(SKIP_VAR, "the GPU tests") {
        return None;
    }
    match CONTEXT.get_or_init(|| GpuContext::new(GpuOptions::default()).map_err(|e| e.to_string()))
    {
        Ok(context) => {
            println!("adapter: {}", context.describe());
            Some(context)
        }
        Err(e) => panic!("{e} (set {SKIP_VAR}=1 to skip the GPU tests)"),
    }
}

/// Whether the skip variable `var` is set (non-empty, not `0`); if so, says that `what` is
/// skipped on stderr. Straight to the stderr handle: the test harness captures `eprintln!`,
/// and a skipped test must be visible.
pub fn skipped(var: &str, what: &str) -> bool {
    let skip = std::env::var(var).is_ok_and(|v| !v.is_empty() && v != "0");
    if skip {
        let _ = writeln!(std::io::stderr(), "SKIPPED: {what} ({var} is set)");
    }
    skip
}

/// The workspace's root folder (the library's package, where `meshes/` and `tests/` are),
/// also from the tests of the application package in `app/`.
pub fn root() -> &'static Path {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    match manifest.file_name() {
        Some(name) if name == "app" => manifest.parent().expect("app/ has a parent"),
        _ => manifest,
    }
}

/// The application package's folder (`app/`).
pub fn app_root() -> PathBuf {
    root().join("app")
}

/// A file of `tests/data/` (the real-world meshes, see tests/data/README.md), checked to exist.
pub fn data(rel: &str) -> PathBuf {
    let path = root().join("tests/data").join(rel);
    assert!(path.exists(), "test data {} is missing", path.display());
    path
}

/// A fresh, empty scratch folder for one test (under the system's temp folder).
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gabornorm-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `tests/reference/`: the committed reference images.
pub fn reference_dir() -> PathBuf {
    root().join("tests/reference")
}

/// `tests/output/` (git-ignored): actual, reference and diff images of failed comparisons.
pub fn output_dir() -> PathBuf {
    root().join("tests/output")
}

/// The stationarity plane shared by tests/stationarity.rs and tests/gpu_render.rs: the plane
/// mesh seen from the top at 256 px per unit, bi-lobe at a 10 px wavelength, L = 2
/// wavelengths, `iterations` contrast passes.
pub fn plane_job(seed: u32, iterations: u32) -> gabornorm::pipeline::JobSettings {
    use gabornorm::pipeline::{JobSettings, NoiseSettings, SpectrumChoice};
    use gabornorm::render::{CameraSpec, RenderSettings};
    let side = PLANE_SIDE;
    JobSettings {
        noise: NoiseSettings {
            spectrum: SpectrumChoice::BiLobe,
            frequency: Some(side as f32 / 10.0),
            orientation_deg: 30.0,
            force_direction: true,
            impulses: gabornorm::noise::ImpulseConfig {
                seed,
                ..Default::default()
            },
            ..NoiseSettings::default()
        },
        stationarity_wavelengths: 2.0,
        iterations,
        camera: CameraSpec::Top,
        render: RenderSettings {
            width: side,
            height: side,
            ..RenderSettings::default()
        },
        ..JobSettings::default()
    }
}

/// Image side of [`plane_job`].
pub const PLANE_SIDE: u32 = 256;

/// The test plane (`generate::plane(1.0, 64)`) with a scalar vertex attribute `name` that
/// ramps linearly from 0 on its left edge (least `x`) to `top` on its right.
pub fn plane_with_ramp(name: &str, top: f32) -> gabornorm::mesh::Mesh {
    let mut mesh = gabornorm::mesh::generate::plane(1.0, 64);
    let (lo, hi) = mesh.bounds();
    let values = mesh
        .positions
        .iter()
        .map(|p| top * ((p.x - lo.x) / (hi.x - lo.x)).clamp(0.0, 1.0))
        .collect();
    mesh.attributes.push(gabornorm::mesh::VertexAttribute {
        name: name.into(),
        components: 1,
        values,
    });
    mesh
}

/// The OBJ text of the test data's 642-vertex icosphere (radius 1) scaled by `scale` and
/// moved by `offset` along x, coordinates at full f64 precision (the scale-invariance tests).
pub fn icosphere_obj(scale: f64, offset: f64) -> String {
    let text = std::fs::read_to_string(data("real/icosphere.obj")).unwrap();
    let mut out = String::with_capacity(text.len() * 2);
    for line in text.lines() {
        match line.strip_prefix("v ") {
            Some(rest) => {
                let v: Vec<f64> = rest
                    .split_whitespace()
                    .map(|w| w.parse().unwrap())
                    .collect();
                out += &format!(
                    "v {:e} {:e} {:e}\n",
                    scale * v[0] + offset,
                    scale * v[1],
                    scale * v[2]
                );
            }
            None => {
                out += line;
                out.push('\n');
            }
        }
    }
    out
}

/// The vertices of `mesh` as surface points, the tangent frame projected from `+x`.
pub fn surface_points(mesh: &gabornorm::mesh::Mesh) -> Vec<gabornorm::noise::SurfacePoint> {
    mesh.positions
        .iter()
        .zip(&mesh.normals)
        .map(|(&p, &n)| gabornorm::noise::SurfacePoint::with_projected_tangent(p, n, glam::Vec3::X))
        .collect()
}
