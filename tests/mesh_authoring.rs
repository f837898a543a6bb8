//! The paper's authoring on meshes (issue 12): a contrast map (controlled variance, seed
//! Fig. 4 middle and 16a) is followed on the boot, on the CPU and on the GPU alike.

mod common;

use common::{gpu, root};
use gabornorm::diff::diff_images;
use gabornorm::gpu::{GpuMode, GpuRenderer};
use gabornorm::maps::VertexMap;
use gabornorm::mesh::{Mesh, VertexAttribute};
use gabornorm::pipeline::{JobSettings, PreparedMesh, prepare};
use gabornorm::render::MaskedField;
use gabornorm::shading::Normalization;

/// The demo boot with `_MAP`: 0.2 at the toe, 1 at the top of the shaft, a smooth ramp
/// along the boot's longest axis (several stationarity scales long).
fn boot_with_map() -> Mesh {
    let mut mesh = Mesh::load(&root().join("meshes/boot.obj")).unwrap();
    let (lo, hi) = mesh.bounds();
    let extent = hi - lo;
    let axis = extent.max_position();
    let values = mesh
        .positions
        .iter()
        .map(|p| {
            let t = ((p[axis] - lo[axis]) / extent[axis]).clamp(0.0, 1.0);
            0.2 + 0.8 * t * t * (3.0 - 2.0 * t)
        })
        .collect();
    mesh.attributes.push(VertexAttribute {
        name: "_MAP".into(),
        components: 1,
        values,
    });
    mesh
}

fn job(side: u32) -> JobSettings {
    let mut job = gabornorm::presets::demo_scenes(side, 1).remove(0).job;
    job.contrast_map = Some(VertexMap::Attribute("_MAP".into()));
    job
}

/// Per tile of `tile` x `tile` pixels fully on the mesh: (std of `field`, mean of `map`).
fn tiles(field: &MaskedField, map: &MaskedField, tile: usize) -> Vec<(f64, f64)> {
    let (w, h) = (field.field.width, field.field.height);
    let mut out = Vec::new();
    for ty in (0..h - tile + 1).step_by(tile) {
        for tx in (0..w - tile + 1).step_by(tile) {
            let pixels: Vec<usize> = (ty..ty + tile)
                .flat_map(|y| (tx..tx + tile).map(move |x| y * w + x))
                .collect();
            if !pixels.iter().all(|&i| field.covered[i]) {
                continue;
            }
            let n = pixels.len() as f64;
            let mean = pixels
                .iter()
                .map(|&i| f64::from(field.field.data[i]))
                .sum::<f64>()
                / n;
            let var = pixels
                .iter()
                .map(|&i| (f64::from(field.field.data[i]) - mean).powi(2))
                .sum::<f64>()
                / n;
            let m = pixels
                .iter()
                .map(|&i| f64::from(map.field.data[i]))
                .sum::<f64>()
                / n;
            out.push((var.sqrt(), m));
        }
    }
    out
}

fn cv(values: &[f64]) -> f64 {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    var.sqrt() / mean
}

/// The map rendered as a field (the interpolated vertex values), same view.
fn map_field(prepared: &PreparedMesh, job: &JobSettings) -> MaskedField {
    let map = prepared.shaded.contrast_map.as_ref().unwrap();
    gabornorm::render::render_scalar_with(
        &prepared.scene,
        &prepared.camera(job),
        job.render.width,
        job.render.height,
        || (),
        |_, hit| hit.interpolate_scalar(map),
    )
}

/// The local standard deviation of the normalized noise follows the map: over the 20 x 20
/// pixel tiles of a 320^2 render that lie on the boot (33, the map 0.39 to 1 over them),
/// std / map has a CV of 0.050 (limit 0.1), where the std alone varies with the map (CV
/// 0.31, required above 0.25) and the raw noise times the map follows it less than half as
/// well (CV 0.14: the boot's contrast oscillations remain).
#[test]
fn a_contrast_map_is_followed_on_the_boot() {
    let job = job(320);
    let prepared = prepare(boot_with_map(), &job).unwrap();
    let map = map_field(&prepared, &job);
    let normalized = prepared.render_unit_field(&job, Normalization::Vertex);
    let raw = prepared.render_unit_field(&job, Normalization::None);
    let stats = |field: &MaskedField| {
        let tiles = tiles(field, &map, 20);
        let ratio: Vec<f64> = tiles.iter().map(|(s, m)| s / m).collect();
        let std: Vec<f64> = tiles.iter().map(|(s, _)| *s).collect();
        (tiles.len(), cv(&ratio), cv(&std))
    };
    let (count, normalized_ratio, normalized_std) = stats(&normalized);
    let (_, raw_ratio, _) = stats(&raw);
    let maps: Vec<f64> = tiles(&normalized, &map, 20).iter().map(|t| t.1).collect();
    println!(
        "{count} tiles, map {:.2}..{:.2}: CV of std/map {normalized_ratio:.3} normalized, \
         {raw_ratio:.3} raw; CV of std alone {normalized_std:.3}",
        maps.iter().copied().fold(f64::INFINITY, f64::min),
        maps.iter().copied().fold(0.0, f64::max),
    );
    assert!(count >= 25, "{count} tiles");
    assert!(normalized_ratio < 0.1, "std / map CV {normalized_ratio}");
    assert!(
        normalized_std > 0.25,
        "the map changes the std: {normalized_std}"
    );
    assert!(raw_ratio > 2.0 * normalized_ratio, "raw {raw_ratio}");
}

/// A missing map attribute or a texture map on a mesh without UVs is one error naming it,
/// before any work.
#[test]
fn a_map_the_mesh_cannot_provide_is_an_error() {
    let mut job = job(64);
    job.contrast_map = Some(VertexMap::Attribute("_ABSENT".into()));
    let Err(e) = prepare(boot_with_map(), &job) else {
        panic!("a missing attribute prepared")
    };
    assert!(
        e.to_string().contains("_ABSENT") && e.to_string().contains("_MAP"),
        "{e}"
    );
    let mut bare = gabornorm::mesh::generate::sphere(1.0, 2);
    bare.uvs = None;
    job.contrast_map = Some(VertexMap::Texture {
        name: "map.png".into(),
        image: std::sync::Arc::new(gabornorm::field::Field::zeros(2, 2)),
    });
    let Err(e) = prepare(bare, &job) else {
        panic!("a texture map without UVs prepared")
    };
    assert!(e.to_string().contains("map.png"), "{e}");
}

/// The GPU applies the map as the CPU does (the same interpolated factor on the same
/// normalized value): the one-sample GPU-vs-CPU bound of `tests/gpu_render.rs`, FLIP mean
/// 0.005; without the map on the GPU the difference is well beyond it.
#[test]
fn the_gpu_applies_the_contrast_map_as_the_cpu() {
    let Some(context) = gpu() else { return };
    let mut job = job(192);
    job.render.supersampling = 1;
    let mut prepared = prepare(boot_with_map(), &job).unwrap();
    let cpu = prepared.render_rgb(&job, Normalization::Vertex);
    let renderer = GpuRenderer::new(context, &prepared).unwrap();
    let gpu_image = renderer.render(&job, GpuMode::Cached).unwrap();
    let (report, _) = diff_images(&cpu, &gpu_image).unwrap();
    prepared.shaded.contrast_map = None;
    let unmapped = GpuRenderer::new(context, &prepared).unwrap();
    let without = unmapped.render(&job, GpuMode::Cached).unwrap();
    let (apart, _) = diff_images(&cpu, &without).unwrap();
    println!(
        "GPU vs CPU with the map: {report}; GPU without the map: FLIP {:.4}",
        apart.flip_mean
    );
    assert!(report.flip_mean <= 0.005, "{report}");
    assert!(
        apart.flip_mean > 2.0 * report.flip_mean.max(0.005),
        "{apart}"
    );
}
