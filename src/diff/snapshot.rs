//! Snapshot tests for renders (the convention of vello's tests): compare an image with a
//! committed reference within a FLIP [`Tolerance`], write the actual, reference and FLIP
//! heat-map images next to each other when they differ, and (re)write the reference when
//! [`ACCEPT_SNAPSHOTS_VAR`] is set.

use std::fs;
use std::path::{Path, PathBuf};

use image::RgbImage;

use super::{DiffReport, Tolerance, diff_images};
use crate::image_io;

/// Environment variable that turns [`check_snapshot`] into accept mode: set it to `1` to
/// (re)write the reference images from the actual ones.
pub const ACCEPT_SNAPSHOTS_VAR: &str = "GABORNORM_ACCEPT_SNAPSHOTS";

/// Whether the value of [`ACCEPT_SNAPSHOTS_VAR`] asks for accept mode: `1`, `true` or `yes`
/// (any case, surrounding spaces ignored).
pub fn accept_flag(value: Option<&str>) -> bool {
    value.is_some_and(|v| {
        let v = v.trim();
        v == "1" || v.eq_ignore_ascii_case("true") || v.eq_ignore_ascii_case("yes")
    })
}

/// Snapshot test: compares `actual` against `reference_dir/NAME.png` within `tolerance`.
///
/// With `GABORNORM_ACCEPT_SNAPSHOTS=1` in the environment the reference is (re)written from
/// `actual` and the check passes (see [`check_snapshot_with_accept`] for the details and for
/// a variant that does not read the environment).
pub fn check_snapshot(
    name: &str,
    actual: &RgbImage,
    reference_dir: &Path,
    output_dir: &Path,
    tolerance: &Tolerance,
) -> Result<DiffReport, String> {
    let accept = accept_flag(std::env::var(ACCEPT_SNAPSHOTS_VAR).ok().as_deref());
    check_snapshot_with_accept(name, actual, reference_dir, output_dir, tolerance, accept)
}

fn snapshot_paths(name: &str, output_dir: &Path) -> [PathBuf; 3] {
    [
        output_dir.join(format!("{name}.actual.png")),
        output_dir.join(format!("{name}.reference.png")),
        output_dir.join(format!("{name}.diff.png")),
    ]
}

fn write_all(files: &[(&Path, &RgbImage)]) -> Result<(), String> {
    for (path, img) in files {
        image_io::write_rgb8(path, img)
            .map_err(|e| format!("cannot write snapshot output: {e}"))?;
    }
    Ok(())
}

/// [`check_snapshot`] with accept mode given explicitly instead of read from the environment.
///
/// * `accept`: writes `reference_dir/NAME.png` from `actual` (creating `reference_dir`),
///   logs what it did (a warning) and passes. The report compares `actual` against the previous
///   reference when there was one of the same size, and against itself otherwise.
/// * Otherwise a missing reference fails with a hint to set `GABORNORM_ACCEPT_SNAPSHOTS=1`.
///   A mismatch (a bound of `tolerance` fails, or the sizes differ) writes
///   `output_dir/NAME.actual.png`, `NAME.reference.png` and `NAME.diff.png` (FLIP heat-map;
///   not written when the sizes differ), creating `output_dir`, and fails with a message
///   naming the files and the report. A pass removes those files left by an earlier failure.
///
/// All writes are atomic. `name` must be a plain file stem (no path separators).
pub fn check_snapshot_with_accept(
    name: &str,
    actual: &RgbImage,
    reference_dir: &Path,
    output_dir: &Path,
    tolerance: &Tolerance,
    accept: bool,
) -> Result<DiffReport, String> {
    if name.is_empty()
        || name.contains(['/', '\\'])
        || name == "."
        || name == ".."
        || Path::new(name).is_absolute()
    {
        return Err(format!(
            "snapshot name {name:?} must be a plain file stem (no path separators)"
        ));
    }
    tolerance
        .validate()
        .map_err(|e| format!("snapshot {name}: {e}"))?;
    let reference_path = reference_dir.join(format!("{name}.png"));
    let previous = if reference_path.exists() {
        Some(
            crate::image_io::read_image(&reference_path)
                .map(|i| i.into_rgb8())
                .map_err(|e| format!("snapshot {name}: cannot read reference: {e}")),
        )
    } else {
        None
    };

    if accept {
        let report = match &previous {
            Some(Ok(old)) if old.dimensions() == actual.dimensions() => diff_images(old, actual),
            _ => diff_images(actual, actual),
        }
        .map_err(|e| format!("snapshot {name}: {e}"))?
        .0;
        fs::create_dir_all(reference_dir).map_err(|e| {
            format!(
                "snapshot {name}: cannot create {}: {e}",
                reference_dir.display()
            )
        })?;
        image_io::write_rgb8(&reference_path, actual)
            .map_err(|e| format!("snapshot {name}: cannot write reference: {e}"))?;
        let what = match &previous {
            None => "created".to_string(),
            Some(Ok(old)) if old.dimensions() == actual.dimensions() => {
                format!("updated (vs previous: {report})")
            }
            Some(Ok(old)) => format!(
                "updated (size {}x{} -> {}x{})",
                old.width(),
                old.height(),
                actual.width(),
                actual.height()
            ),
            Some(Err(_)) => "replaced (previous one was unreadable)".to_string(),
        };
        log::warn!(
            "snapshot {name}: {ACCEPT_SNAPSHOTS_VAR} is set, reference {} {what}",
            reference_path.display()
        );
        return Ok(report);
    }

    let reference = match previous {
        None => {
            return Err(format!(
                "snapshot {name}: reference {} is missing; run with {ACCEPT_SNAPSHOTS_VAR}=1 \
                 to create it from the actual image",
                reference_path.display()
            ));
        }
        Some(r) => r?,
    };
    let [actual_out, reference_out, diff_out] = snapshot_paths(name, output_dir);
    let create_output = || {
        fs::create_dir_all(output_dir).map_err(|e| {
            format!(
                "snapshot {name}: cannot create {}: {e}",
                output_dir.display()
            )
        })
    };

    if reference.dimensions() != actual.dimensions() {
        create_output()?;
        let _ = fs::remove_file(&diff_out);
        write_all(&[(&actual_out, actual), (&reference_out, &reference)])?;
        return Err(format!(
            "snapshot {name}: size mismatch: reference {} is {}x{}, actual is {}x{}; wrote {} \
             and {}; if the change is intended, rerun with {ACCEPT_SNAPSHOTS_VAR}=1",
            reference_path.display(),
            reference.width(),
            reference.height(),
            actual.width(),
            actual.height(),
            actual_out.display(),
            reference_out.display(),
        ));
    }

    let (report, heatmap) =
        diff_images(&reference, actual).map_err(|e| format!("snapshot {name}: {e}"))?;
    match report.check(tolerance) {
        Ok(()) => {
            for stale in [&actual_out, &reference_out, &diff_out] {
                let _ = fs::remove_file(stale);
            }
            Ok(report)
        }
        Err(why) => {
            create_output()?;
            write_all(&[
                (&actual_out, actual),
                (&reference_out, &reference),
                (&diff_out, &heatmap),
            ])?;
            Err(format!(
                "snapshot {name}: differs from {} ({why})\n  {report}\n  wrote {}, {} and {} \
                 (FLIP heat-map); if the change is intended, rerun with {ACCEPT_SNAPSHOTS_VAR}=1",
                reference_path.display(),
                actual_out.display(),
                reference_out.display(),
                diff_out.display(),
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diff::tests::{pattern, perturb, temp_dir};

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
        let r = check_snapshot_with_accept("tile", &perturb(&img, 3), &refs, &out, &tol, false)
            .unwrap();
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
        let err = check_snapshot_with_accept("s", &pattern(16, 16, 0), &refs, &out, &tol, false)
            .unwrap_err();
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
}
