//! Fuzzing of preset files (`app/src/cli/preset.rs`), as `tests/fuzz.rs` fuzzes the
//! library's inputs: each case mutates a preset of `tests/fuzz/corpus/preset/` (the shared
//! mutator, `tests/common/mutate.rs`) and reads it, through the option parsers of every
//! key (layers, maps, ranges, sizes, numbers), into the job it describes. It must be that
//! job or an error naming the preset: never a panic. The files a preset names resolve in
//! its folder, which holds a small PNG (`mine.png`) for the corpus to name.
//!
//! Cases: `GABORNORM_FUZZ_CASES` (default 200). A failing input is written to
//! `tests/fuzz/regressions/preset/`, whose files every run replays.

mod common;

use std::path::Path;

use common::mutate::{mutate, mutation};
use gabornorm::mesh::ExternalFiles;
use gabornorm_cli::cli::preset;
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence};

fn cases() -> u32 {
    std::env::var("GABORNORM_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200)
}

/// Reads `bytes` as the preset `dir/preset.json`; a preset that reads gives a job or an
/// error, and every error is one line naming the file.
fn check_preset(dir: &Path, bytes: &[u8]) {
    let path = dir.join("preset.json");
    std::fs::write(&path, bytes).unwrap();
    match preset::read(&path, ExternalFiles::default()) {
        Ok(look) => {
            let _ = look.job();
        }
        Err(e) => {
            let message = e.to_string();
            assert!(
                message.starts_with(&path.display().to_string()) && !message.contains('\n'),
                "{message}"
            );
        }
    }
}

fn checked(dir: &Path, bytes: &[u8]) {
    let outcome =
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check_preset(dir, bytes)));
    if outcome.is_err() {
        let folder = common::root().join("tests/fuzz/regressions/preset");
        std::fs::create_dir_all(&folder).unwrap();
        std::fs::write(folder.join("latest-failure.json"), bytes).unwrap();
        panic!("a mutated preset panicked; kept as latest-failure.json");
    }
}

#[test]
fn preset_files_never_panic() {
    let dir = common::scratch("fuzz-preset");
    image::GrayImage::from_fn(8, 8, |x, y| image::Luma([(x * 30 + y) as u8]))
        .save(dir.join("mine.png"))
        .unwrap();
    let regressions = common::root().join("tests/fuzz/regressions/preset");
    for entry in std::fs::read_dir(&regressions).into_iter().flatten() {
        checked(&dir, &std::fs::read(entry.unwrap().path()).unwrap());
    }
    let folder = common::root().join("tests/fuzz/corpus/preset");
    let mut seeds: Vec<Vec<u8>> = std::fs::read_dir(&folder)
        .unwrap()
        .map(|e| std::fs::read(e.unwrap().path()).unwrap())
        .collect();
    seeds.sort();
    for seed in &seeds {
        checked(&dir, seed);
    }
    let config = Config {
        cases: cases(),
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        ..Config::default()
    };
    proptest!(config, |(seed in 0..seeds.len(), mutations in proptest::collection::vec(mutation(), 1..8))| {
        checked(&dir, &mutate(seeds[seed].clone(), &mutations));
    });
    let _ = std::fs::remove_dir_all(&dir);
}
