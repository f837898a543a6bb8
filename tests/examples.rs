//! The embedding example (`examples/embed_wgpu.rs`, compiled into this test as a module)
//! against the offline renderers: an application that owns its device, pipeline and render
//! pass and uses gabornorm's material and contrast pass draws the same boot as
//! `gabornorm render` does.
//!
//! Tolerances: the application's shader calls the same WGSL functions as the offline GPU
//! renderer (`gabornorm_unit_value`, `sample_lut`, `shading_normal`) with the same camera,
//! and its every-frame contrast pass runs the same passes as the offline cached one, so the
//! two images should be identical up to rasterization order (FLIP mean <= 1e-3, the bound
//! of the real-time-vs-cached test). Against the CPU ray tracer (the contrast computed on the
//! CPU, one ray per pixel centre) the bound is the GPU-vs-CPU render test's, FLIP mean <=
//! 0.005 (measured 0.002 there and here): WGSL's cos/sin are accurate to 2^-11 and
//! lavapipe's coverage of silhouette pixels differs from the ray caster's; the raw render is
//! 0.0097 away, so a lost normalization fails both.

mod common;

#[path = "../examples/embed_wgpu.rs"]
#[allow(dead_code)]
mod embed_wgpu;

use gabornorm::diff::{Tolerance, diff_images};
use gabornorm::gpu::{GpuMode, GpuRenderer};
use gabornorm::pipeline::prepare;
use gabornorm::shading::Normalization;

#[test]
fn the_embedding_example_draws_what_the_offline_renderers_draw() {
    let Some(context) = common::gpu() else { return };
    let side = 192;
    let embedded = embed_wgpu::render_boot(side).unwrap();
    let job = embed_wgpu::scene(side);
    let mesh = gabornorm::mesh::Mesh::load(&common::root().join("meshes/boot.obj")).unwrap();
    let prepared = prepare(mesh, &job).unwrap();
    let offline = GpuRenderer::new(context, &prepared)
        .unwrap()
        .render(&job, GpuMode::Cached)
        .unwrap();
    let cpu = prepared.render_rgb(&job, Normalization::Vertex);
    let raw = prepared.render_rgb(&job, Normalization::None);
    for (name, reference, bound) in [("offline GPU", &offline, 1e-3), ("CPU", &cpu, 0.005)] {
        let (report, _) = diff_images(reference, &embedded).unwrap();
        println!("embed_wgpu vs {name} renderer: {report}");
        report.check(&Tolerance::flip_mean(bound)).unwrap();
    }
    // The comparisons can fail: the raw render (normalization lost) is ten times outside
    // the GPU bound and outside the CPU one (measured 0.0097 at one sample per pixel).
    let (report, _) = diff_images(&raw, &embedded).unwrap();
    println!("embed_wgpu vs the raw render: {report}");
    assert!(report.flip_mean > 1.5 * 0.005, "{report}");
    let _ = gabornorm::image_io::write_rgb8(common::output_dir().join("embed_wgpu.png"), &embedded);
}
