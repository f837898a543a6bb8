//! The per-vertex contrast of an OBJ (or glTF) mesh in one call, with statistics.
//!
//! ```sh
//! cargo run --release --example mesh_contrast [MESH]    # default: meshes/boot.obj
//! ```
//!
//! The noise and contrast settings are the defaults of `gabornorm render`
//! (`JobSettings::default()`: bi-lobe, 40 wavelengths across the mesh, `L` = 2 wavelengths,
//! the surface window); the mesh is subdivided to edges of at most `L / 2` first.

use std::error::Error;
use std::path::PathBuf;
use std::time::Instant;

use gabornorm::mesh::Mesh;
use gabornorm::pipeline::{JobSettings, configure};
use gabornorm::shading::vertex_contrast;

fn main() -> Result<(), Box<dyn Error>> {
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("meshes/boot.obj"));
    let mesh = Mesh::load(&path)?;
    println!(
        "{}: {} vertices, {} triangles",
        path.display(),
        mesh.positions.len(),
        mesh.triangles.len()
    );
    let job = JobSettings::default();
    let configured = configure(mesh, &job)?;
    let shaded = &configured.shaded;
    println!(
        "frequency {:.3} cycles/unit, L = {:.4} units, subdivided to {} vertices (+{} triangles)",
        configured.frequency,
        // The mesh is in its local frame (diagonal 1): L in world units.
        f64::from(configured.contrast.stationarity) * configured.frame.scale,
        shaded.mesh.positions.len(),
        configured.added_triangles
    );
    for iterations in [1, configured.contrast.iterations] {
        let config = gabornorm::contrast::ContrastConfig {
            iterations,
            ..configured.contrast
        };
        let start = Instant::now();
        let c = vertex_contrast(&shaded.mesh, &shaded.noise, &shaded.tangents, &config)?;
        let seconds = start.elapsed().as_secs_f64();
        // Relative to the analytic global standard deviation: 1 is the average contrast.
        let mut relative: Vec<f64> = c.iter().map(|&c| (c / shaded.sigma) as f64).collect();
        relative.sort_by(f64::total_cmp);
        let at = |q: f64| relative[((relative.len() - 1) as f64 * q).round() as usize];
        let mean = relative.iter().sum::<f64>() / relative.len() as f64;
        let std = (relative.iter().map(|v| (v - mean).powi(2)).sum::<f64>()
            / relative.len() as f64)
            .sqrt();
        println!(
            "{iterations} pass(es), {seconds:.2} s: C / sigma min {:.3}, 5 % {:.3}, median {:.3}, \
             95 % {:.3}, max {:.3}; CV {:.3}",
            at(0.0),
            at(0.05),
            at(0.5),
            at(0.95),
            at(1.0),
            std / mean
        );
    }
    Ok(())
}
