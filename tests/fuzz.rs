//! Fuzzing of the file inputs: OBJ, glTF/GLB and PNG (PSD images, LUT strips), and of the
//! option texts (layers, maps, spectra, LUTs; presets are fuzzed in `app/tests/fuzz.rs`), with
//! proptest (stable Rust; cargo-fuzz needs a nightly compiler CI does not have). Each case
//! takes a seed file of the corpus (`tests/fuzz/corpus/` and the small files of
//! `tests/data/`), applies up to eight mutations (bit flips, bytes set or inserted, ranges
//! deleted or duplicated, truncation, a number token replaced by an extreme value, a 32-bit
//! field overwritten) and feeds it to the library's loader, which must return a mesh that
//! validates, or an error: never panic.
//!
//! Cases per target: `GABORNORM_FUZZ_CASES` (default 200; `.ci/run` runs more, bounded in
//! time). A failing case is saved by proptest in `tests/fuzz.proptest-regressions` (its seed,
//! replayed first on every run: commit it) and the input it made is written to
//! `tests/fuzz/regressions/<target>/`, whose files every run loads too (inputs that once
//! crashed, kept as test cases).

mod common;

use std::path::{Path, PathBuf};

use common::mutate::{Mutation, mutate, mutation};
use gabornorm::bake::document::BakedDocument;
use gabornorm::image_io::{decode_image, gray_field};
use gabornorm::lut::Lut;
use gabornorm::mesh::load_obj_bytes;
use gabornorm::mesh::{LoadOptions, LocalFrame};
use gabornorm::mesh::{load_gltf_bytes, load_gltf_scene_bytes};
use gabornorm::spectrum::PsdImage;
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence};

fn cases() -> u32 {
    std::env::var("GABORNORM_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200)
}

fn config() -> Config {
    Config {
        cases: cases(),
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        ..Config::default()
    }
}

/// The seed files of `target` (sorted): its corpus folder and the named test data files.
fn seeds(target: &str, data: &[&str]) -> Vec<(PathBuf, Vec<u8>)> {
    let folder = common::root().join("tests/fuzz/corpus").join(target);
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&folder)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e != "bin"))
        .collect();
    paths.extend(data.iter().map(|d| common::data(d)));
    paths.sort();
    paths
        .into_iter()
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect()
}

/// Runs `check` on every kept regression input of `target`.
fn replay_regressions(target: &str, check: impl Fn(&[u8], &Path)) {
    let folder = common::root().join("tests/fuzz/regressions").join(target);
    if let Ok(entries) = std::fs::read_dir(&folder) {
        for entry in entries {
            let path = entry.unwrap().path();
            check(&std::fs::read(&path).unwrap(), &path);
        }
    }
}

/// Runs `check` on a mutated input; if it panics, writes the input to the target's
/// regressions folder first (so that it becomes a test case) and fails.
fn fuzz_case(target: &str, seed: &Path, bytes: &[u8], check: impl Fn(&[u8], &Path)) {
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check(bytes, seed)));
    if outcome.is_err() {
        // Overwritten by each failing case: once proptest has shrunk the input, the file
        // holds the smallest (rename it to keep it).
        let folder = common::root().join("tests/fuzz/regressions").join(target);
        std::fs::create_dir_all(&folder).unwrap();
        let extension = seed.extension().and_then(|e| e.to_str()).unwrap_or("bin");
        let name = format!("latest-failure.{extension}");
        std::fs::write(folder.join(&name), bytes).unwrap();
        panic!(
            "{target}: a mutation of {} panicked; kept as {name}",
            seed.display()
        );
    }
}

fn check_obj(bytes: &[u8], path: &Path) {
    if let Ok(mesh) = load_obj_bytes(bytes, path) {
        mesh.validate(path).expect("a loaded OBJ validates");
        let _ = LocalFrame::of(&mesh);
    }
}

/// Loads the mesh and its source scene, and writes them back as `bake` does (with a unit
/// contrast and no texture: the document, not the noise, is what a mutated file reaches).
fn check_gltf(bytes: &[u8], path: &Path) {
    // External buffers resolve in the corpus folder, under the default (confined) policy.
    let folder = common::root().join("tests/fuzz/corpus/gltf");
    if let Ok((mesh, scene)) =
        load_gltf_scene_bytes(bytes, Some(&folder), path, &LoadOptions::default())
    {
        mesh.validate(path).expect("a loaded glTF validates");
        if let Some(frame) = LocalFrame::of(&mesh) {
            let mut local = mesh.clone();
            frame.apply(&mut local);
            let contrast = vec![1.0; local.positions.len()];
            let written = gabornorm::bake::document::encode(&BakedDocument {
                mesh: &local,
                frame,
                contrast: &contrast,
                contrast_map: None,
                look_attributes: &[],
                layout: None,
                texture_png: None,
                texture_content: Default::default(),
                parameters: serde_json::json!({}),
                name: "fuzz",
                source: Some(&scene),
            })
            .expect("a loaded scene writes back");
            let again = load_gltf_bytes(
                &written,
                None,
                Path::new("again.glb"),
                &LoadOptions::default(),
            )
            .expect("the written file loads");
            assert_eq!(
                again.triangles.len(),
                mesh.triangles.len(),
                "the same triangles"
            );
        }
    }
}

fn check_png(bytes: &[u8], path: &Path) {
    if let Ok(image) = decode_image(bytes, path) {
        if let Ok(gray) = gray_field(&image, path)
            && let Ok(psd) = PsdImage::from_gray(gray, path, 0.5)
        {
            let spectrum = gabornorm::spectrum::Spectrum::Image {
                psd,
                bandwidth: None,
            };
            let _ = spectrum.compile();
        }
        let _ = Lut::from_image(image, path);
    }
}

/// Each line through the layer, map, spectrum and LUT option parsers; a layering that
/// parses gives its layers (and their windows) for a lobe spectrum and a multiscale one.
fn check_options(bytes: &[u8], _: &Path) {
    use gabornorm::layers::{Layering, window_ratios};
    use gabornorm::maps::{OrientationMap, VertexMap};
    use gabornorm::spectrum::Spectrum;
    let spectra = [
        Spectrum::BiLobe {
            frequency: 0.1,
            orientation: 0.3,
            width: 0.01,
        },
        Spectrum::HexaLobe {
            frequencies: vec![0.1, 0.2],
            orientation: 0.0,
            width: 0.01,
        },
    ];
    for line in String::from_utf8_lossy(bytes).lines() {
        if let Ok(layering) = Layering::parse(line) {
            for spectrum in &spectra {
                if let Ok(layers) = layering.layers(spectrum, 0.1) {
                    let ratios = window_ratios(&layers);
                    assert!(ratios.iter().all(|r| r.is_finite() && *r > 0.0), "{line}");
                }
            }
        }
        let _ = VertexMap::parse(line);
        let _ = OrientationMap::parse(line);
        let _ = gabornorm::pipeline::SpectrumChoice::parse(line);
        let _ = Lut::parse(line);
    }
}

const OBJ_DATA: [&str; 1] = ["real/icosphere.obj"];
const GLTF_DATA: [&str; 8] = [
    "gltf/barycentric_embedded.gltf",
    "gltf/box.glb",
    "gltf/box_vertex_colors.glb",
    "gltf/box_embedded.gltf",
    "gltf/sparse_accessor_embedded.gltf",
    "gltf/simple_meshes_embedded.gltf",
    "gltf/triangle_without_indices_embedded.gltf",
    "gltf/two_cubes.glb",
];

/// Fuzzes `check` on `target`: its kept regressions first, then mutated seeds (the target's
/// corpus folder and the test data files `data`).
fn fuzz_target(target: &str, data: &[&str], check: fn(&[u8], &Path)) {
    replay_regressions(target, check);
    let seeds = seeds(target, data);
    proptest!(config(), |(seed in 0..seeds.len(), mutations in proptest::collection::vec(mutation(), 1..8))| {
        let (path, bytes) = &seeds[seed];
        fuzz_case(target, path, &mutate(bytes.clone(), &mutations), check);
    });
}

#[test]
fn obj_inputs_never_panic() {
    fuzz_target("obj", &OBJ_DATA, check_obj);
}

#[test]
fn gltf_inputs_never_panic() {
    fuzz_target("gltf", &GLTF_DATA, check_gltf);
}

#[test]
fn png_inputs_never_panic() {
    fuzz_target("png", &[], check_png);
}

#[test]
fn option_texts_never_panic() {
    fuzz_target("options", &[], check_options);
}

/// The mutator does what the fuzz targets rely on.
#[test]
fn mutations_change_inputs_as_described() {
    let text = b"v 1.5 2 3\n".to_vec();
    assert_eq!(
        mutate(text.clone(), &[Mutation::Number { at: 2, value: 3 }]),
        b"v 1e38 2 3\n"
    );
    assert_eq!(
        mutate(text.clone(), &[Mutation::Truncate { at: 3 }]),
        b"v 1"
    );
    assert_eq!(
        mutate(text.clone(), &[Mutation::Word { at: 0, value: 0 }]),
        b"\0\0\0\x005 2 3\n"
    );
    assert_eq!(
        mutate(Vec::new(), &[Mutation::Delete { at: 5, len: 3 }]),
        b""
    );
}
