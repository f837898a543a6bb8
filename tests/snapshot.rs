//! The snapshot harness of the render tests (`common/snapshot.rs`): accept mode, mismatch
//! outputs, missing references and bad names.

mod common;

use std::fs;
use std::path::PathBuf;

use common::snapshot::{ACCEPT_SNAPSHOTS_VAR, accept_flag, check_snapshot_with_accept};
use gabornorm::diff::Tolerance;
use image::{Rgb, RgbImage};

fn temp_dir(tag: &str) -> PathBuf {
    let dir = common::scratch(&format!("snapshot-{tag}"));
    fs::create_dir_all(&dir).unwrap();
    dir
}

/// A smooth colourful pattern with stripes, shifted by `shift` pixels.
fn pattern(w: u32, h: u32, shift: u32) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        let xs = x + shift;
        let stripes = if (xs / 8).is_multiple_of(2) { 200 } else { 40 };
        Rgb([(xs * 255 / (w + shift)) as u8, (y * 255 / h) as u8, stripes])
    })
}

/// Every sample moved by a deterministic offset in [-amp, amp].
fn perturb(img: &RgbImage, amp: i32) -> RgbImage {
    let mut out = img.clone();
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    for v in out.iter_mut() {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let off = (state % (2 * amp as u64 + 1)) as i32 - amp;
        *v = (*v as i32 + off).clamp(0, 255) as u8;
    }
    out
}

#[test]
fn snapshot_accept_then_match() {
    let dir = temp_dir("snap-accept");
    let (refs, out) = (dir.join("refs"), dir.join("out"));
    let img = pattern(32, 24, 0);
    let tol = Tolerance::default();
    // Accept mode creates the reference directory and the file.
    let r = check_snapshot_with_accept("tile", &img, &refs, &out, &tol, true).unwrap();
    assert_eq!(r.flip_mean, 0.0);
    let written = image::open(refs.join("tile.png")).unwrap().into_rgb8();
    assert_eq!(written, img);
    // Without accept it now matches, also with a small perturbation.
    check_snapshot_with_accept("tile", &img, &refs, &out, &tol, false).unwrap();
    let r =
        check_snapshot_with_accept("tile", &perturb(&img, 3), &refs, &out, &tol, false).unwrap();
    assert!(r.flip_mean > 0.0);
    assert!(!out.exists(), "a pass writes nothing");
    // Accept mode overwrites an existing reference.
    let other = pattern(32, 24, 8);
    let r = check_snapshot_with_accept("tile", &other, &refs, &out, &tol, true).unwrap();
    assert!(r.flip_mean > 0.0, "report against the previous reference");
    assert_eq!(
        image::open(refs.join("tile.png")).unwrap().into_rgb8(),
        other
    );
    // Accept with a new size works too.
    check_snapshot_with_accept("tile", &pattern(8, 8, 0), &refs, &out, &tol, true).unwrap();
    let names: Vec<_> = fs::read_dir(&refs)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["tile.png"], "no temporaries left");
    fs::remove_dir_all(&dir).ok();
}

#[test]
fn snapshot_mismatch_writes_outputs() {
    let dir = temp_dir("snap-mismatch");
    let (refs, out) = (dir.join("refs"), dir.join("out"));
    let img = pattern(32, 24, 0);
    let tol = Tolerance::default();
    check_snapshot_with_accept("s", &img, &refs, &out, &tol, true).unwrap();
    let shifted = pattern(32, 24, 8);
    let err = check_snapshot_with_accept("s", &shifted, &refs, &out, &tol, false).unwrap_err();
    for f in ["s.actual.png", "s.reference.png", "s.diff.png"] {
        assert!(out.join(f).exists(), "{f} missing");
        assert!(err.contains(f), "{err}");
    }
    assert!(
        err.contains("FLIP mean") && err.contains(ACCEPT_SNAPSHOTS_VAR),
        "{err}"
    );
    assert_eq!(
        image::open(out.join("s.actual.png")).unwrap().into_rgb8(),
        shifted
    );
    assert_eq!(
        image::open(out.join("s.reference.png"))
            .unwrap()
            .into_rgb8(),
        img
    );
    assert_eq!(
        image::open(out.join("s.diff.png"))
            .unwrap()
            .into_rgb8()
            .dimensions(),
        (32, 24)
    );
    // The reference is untouched.
    assert_eq!(image::open(refs.join("s.png")).unwrap().into_rgb8(), img);

    // Size mismatch: fails, writes actual and reference.
    let err =
        check_snapshot_with_accept("s", &pattern(16, 16, 0), &refs, &out, &tol, false).unwrap_err();
    assert!(
        err.contains("size mismatch") && err.contains("16x16"),
        "{err}"
    );
    assert!(!out.join("s.diff.png").exists());
    assert_eq!(
        image::open(out.join("s.actual.png"))
            .unwrap()
            .into_rgb8()
            .dimensions(),
        (16, 16)
    );

    // A later pass removes the stale outputs.
    check_snapshot_with_accept("s", &img, &refs, &out, &tol, false).unwrap();
    assert_eq!(fs::read_dir(&out).unwrap().count(), 0);
    fs::remove_dir_all(&dir).ok();
}

#[test]
fn snapshot_missing_reference_and_bad_names() {
    let dir = temp_dir("snap-missing");
    let (refs, out) = (dir.join("refs"), dir.join("out"));
    let img = pattern(8, 8, 0);
    let tol = Tolerance::default();
    let err = check_snapshot_with_accept("new", &img, &refs, &out, &tol, false).unwrap_err();
    assert!(
        err.contains(ACCEPT_SNAPSHOTS_VAR) && err.contains("new.png"),
        "{err}"
    );
    assert!(!refs.exists() && !out.exists(), "nothing written");
    for bad in ["", "a/b", "..", "a\\b"] {
        assert!(check_snapshot_with_accept(bad, &img, &refs, &out, &tol, true).is_err());
    }
    assert!(!refs.exists());
    // A corrupt reference fails, and accept mode replaces it.
    fs::create_dir_all(&refs).unwrap();
    fs::write(refs.join("junk.png"), b"not a png").unwrap();
    let err = check_snapshot_with_accept("junk", &img, &refs, &out, &tol, false).unwrap_err();
    assert!(err.contains("cannot read reference"), "{err}");
    check_snapshot_with_accept("junk", &img, &refs, &out, &tol, true).unwrap();
    check_snapshot_with_accept("junk", &img, &refs, &out, &tol, false).unwrap();
    let bad_tol = Tolerance::flip_mean(f32::NAN);
    assert!(check_snapshot_with_accept("x", &img, &refs, &out, &bad_tol, true).is_err());
    fs::remove_dir_all(&dir).ok();
}

#[test]
fn accept_flag_values() {
    assert!(accept_flag(Some("1")));
    assert!(accept_flag(Some(" TRUE ")));
    assert!(accept_flag(Some("yes")));
    assert!(!accept_flag(None));
    assert!(!accept_flag(Some("")));
    assert!(!accept_flag(Some("0")));
    assert!(!accept_flag(Some("false")));
}
