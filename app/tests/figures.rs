//! The seed's figure set (`gabornorm figures`): every figure of the index written at a tiny
//! size, and the full set on request.
//!
//! Run: `cargo test --release -p gabornorm-cli --test figures -- --nocapture`.

use gabornorm::progress::NoProgress;
use gabornorm_cli::figures::{FigureOptions, write_figures};

// ---------------------------------------------------------------- figures

#[test]
fn figures_write_every_file_of_the_index() {
    let dir = std::env::temp_dir().join(format!("gabornorm-figures-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let start = std::time::Instant::now();
    let options = |size| FigureOptions {
        size,
        ..FigureOptions::default()
    };
    let entries = write_figures(&dir, &options(64), &NoProgress).unwrap();
    println!("figures at 64 px in {:.1} s", start.elapsed().as_secs_f32());
    let numbers: Vec<u32> = entries.iter().map(|e| e.number).collect();
    assert_eq!(numbers, (1..=17).collect::<Vec<_>>());
    let index = std::fs::read_to_string(dir.join("index.md")).unwrap();
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    // Every image the index links exists and decodes; every entry's file is linked.
    let mut linked = 0;
    for part in index.split("](").skip(1) {
        let name = &part[..part.find(')').unwrap()];
        let path = dir.join(name);
        assert!(path.is_file(), "{name} listed in index.md is missing");
        if name.ends_with(".png") {
            let img = image::open(&path).unwrap();
            assert!(img.width() >= 64 && img.height() >= 64, "{name}");
        }
        linked += 1;
    }
    for e in &entries {
        assert!(!e.files.is_empty(), "figure {} wrote nothing", e.number);
        assert!(!e.caption.is_empty());
        for f in &e.files {
            assert!(index.contains(&format!("({f})")), "{f} not in index.md");
            assert!(html.contains(f.as_str()), "{f} not in index.html");
        }
        assert!(index.contains(&format!("## Figure {}:", e.number)));
    }
    assert_eq!(linked, entries.iter().map(|e| e.files.len()).sum::<usize>());
    assert!(
        index.contains("imEf .*= LF_filter"),
        "Fig. 10's pseudo-code"
    );
    let _ = std::fs::remove_dir_all(&dir);
    // Bad size.
    assert!(write_figures(&dir, &options(8), &NoProgress).is_err());
}

/// The full figure set at the default size into `$GABORNORM_FIGURES_DIR` (default
/// `out/figures`): `cargo test --release -p gabornorm-cli --test figures -- --ignored --nocapture`.
#[test]
#[ignore]
fn figures_full_size() {
    let dir = std::env::var("GABORNORM_FIGURES_DIR").unwrap_or_else(|_| "out/figures".into());
    let start = std::time::Instant::now();
    let entries = write_figures(
        std::path::Path::new(&dir),
        &FigureOptions::default(),
        &NoProgress,
    )
    .unwrap();
    for e in &entries {
        println!("Fig. {:2}: {:6.2} s {:?}", e.number, e.seconds, e.files);
    }
    println!(
        "{} figures in {:.1} s",
        entries.len(),
        start.elapsed().as_secs_f32()
    );
}
