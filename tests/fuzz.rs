//! Fuzzing of the file inputs: OBJ, glTF/GLB and PNG (PSD images, LUT strips), with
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

/// Values a number token is replaced by: limits of f32, u32, i32, f64 and their neighbours.
const EXTREMES: [&str; 16] = [
    "0",
    "-0",
    "-1",
    "1e38",
    "-3.5e38",
    "1e-45",
    "nan",
    "inf",
    "4294967295",
    "4294967296",
    "-2147483649",
    "18446744073709551616",
    "1e308",
    "2147483647",
    "65535",
    "0.5",
];

#[derive(Clone, Debug)]
enum Mutation {
    Flip { at: usize, bit: u8 },
    Set { at: usize, byte: u8 },
    Insert { at: usize, bytes: Vec<u8> },
    Delete { at: usize, len: usize },
    Duplicate { at: usize, len: usize, to: usize },
    Truncate { at: usize },
    Number { at: usize, value: usize },
    Word { at: usize, value: u32 },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let at = any::<usize>();
    prop_oneof![
        (at, 0u8..8).prop_map(|(at, bit)| Mutation::Flip { at, bit }),
        (at, any::<u8>()).prop_map(|(at, byte)| Mutation::Set { at, byte }),
        (at, proptest::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(at, bytes)| Mutation::Insert { at, bytes }),
        (at, 1usize..64).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (at, 1usize..256, any::<usize>()).prop_map(|(at, len, to)| Mutation::Duplicate {
            at,
            len,
            to
        }),
        at.prop_map(|at| Mutation::Truncate { at }),
        (at, 0..EXTREMES.len()).prop_map(|(at, value)| Mutation::Number { at, value }),
        (
            at,
            prop_oneof![
                Just(0u32),
                Just(1),
                Just(u32::MAX),
                Just(0x7fff_ffff),
                Just(0x8000_0000),
                any::<u32>()
            ]
        )
            .prop_map(|(at, value)| Mutation::Word { at, value }),
    ]
}

/// `bytes` with `mutations` applied in order (positions taken modulo the current length).
fn mutate(mut bytes: Vec<u8>, mutations: &[Mutation]) -> Vec<u8> {
    for m in mutations {
        let len = bytes.len();
        let pos = |at: usize| if len == 0 { 0 } else { at % len };
        match m {
            Mutation::Flip { at, bit } if len > 0 => bytes[pos(*at)] ^= 1 << bit,
            Mutation::Set { at, byte } if len > 0 => bytes[pos(*at)] = *byte,
            Mutation::Insert { at, bytes: new } => {
                let p = pos(*at);
                bytes.splice(p..p, new.iter().copied());
            }
            Mutation::Delete { at, len: n } if len > 0 => {
                let p = pos(*at);
                bytes.drain(p..(p + n).min(len));
            }
            Mutation::Duplicate { at, len: n, to } if len > 0 => {
                let p = pos(*at);
                let chunk: Vec<u8> = bytes[p..(p + n).min(len)].to_vec();
                let q = pos(*to);
                bytes.splice(q..q, chunk);
            }
            Mutation::Truncate { at } => bytes.truncate(pos(*at)),
            Mutation::Number { at, value } => {
                // The first number token at or after `at` (wrapping around).
                let is_number = |b: u8| b.is_ascii_digit() || b == b'.' || b == b'-' || b == b'e';
                let start = (0..len)
                    .map(|k| (pos(*at) + k) % len)
                    .find(|&k| bytes[k].is_ascii_digit() && (k == 0 || !is_number(bytes[k - 1])));
                if let Some(start) = start {
                    let end = (start..len).find(|&k| !is_number(bytes[k])).unwrap_or(len);
                    bytes.splice(start..end, EXTREMES[*value].bytes());
                }
            }
            Mutation::Word { at, value } if len >= 4 => {
                let p = pos(*at).min(len - 4);
                bytes[p..p + 4].copy_from_slice(&value.to_le_bytes());
            }
            _ => {}
        }
    }
    bytes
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
