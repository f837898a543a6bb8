//! Bake time of the demo boot (no UVs, so an automatic atlas is generated) at 1024^2 and
//! 4096^2 textures, the texture shaded on the CPU and on the GPU (texture-space
//! rasterization; the default adapter, lavapipe here), the atlas timed apart; the
//! per-vertex contrast (computed once, by `prepare`) is not included.
//!
//! Run: `cargo bench --bench bake`. Wall-clock times on a shared machine: compare within
//! one run.

use std::path::Path;
use std::time::Instant;

use gabornorm::bake::{BakeSettings, atlas};
use gabornorm::mesh::Mesh;
use gabornorm::pipeline::prepare;
use gabornorm_cli::backend::{Backend, bake_job};

fn main() {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    let job = gabornorm_cli::demo::demo_scenes(256, 1).remove(0).job;
    let start = Instant::now();
    let prepared = prepare(Mesh::load(&root.join("meshes/boot.obj")).unwrap(), &job).unwrap();
    println!(
        "boot: {} vertices, {} triangles, prepared (contrast included) in {:.2} s",
        prepared.shaded.mesh.positions.len(),
        prepared.shaded.mesh.triangles.len(),
        start.elapsed().as_secs_f64()
    );
    println!("| texture | shaded on | atlas (s) | texture + file (s) | total (s) | GLB size |");
    println!("|---|---|---|---|---|---|");
    for (side, backend) in [
        (1024u32, Backend::Cpu),
        (1024, Backend::Gpu),
        (4096, Backend::Cpu),
        (4096, Backend::Gpu),
    ] {
        let mut best = (f64::INFINITY, 0.0, 0);
        for _ in 0..3 {
            let start = Instant::now();
            let baked = bake_job(
                &prepared,
                &job,
                &BakeSettings {
                    texture: Some(side),
                    name: "boot".into(),
                    atlas: atlas::AtlasPolicy::Auto,
                    ..Default::default()
                },
                backend,
            )
            .unwrap();
            let total = start.elapsed().as_secs_f64();
            if total < best.0 {
                best = (total, baked.atlas_seconds, baked.glb.len());
            }
        }
        let (total, atlas, bytes) = best;
        println!(
            "| {side}^2 | {backend:?} | {atlas:.2} | {:.2} | {total:.2} | {:.1} MB |",
            total - atlas,
            bytes as f64 / 1e6
        );
    }
}
