//! Snapshot tests for renders (the convention of vello's tests): compare an image with a
//! committed reference within a FLIP [`Tolerance`], write the actual, reference and FLIP
//! heat-map images next to each other when they differ, and (re)write the reference when
//! [`ACCEPT_SNAPSHOTS_VAR`] is set.

use std::fs;
use std::path::{Path, PathBuf};

use image::RgbImage;

use gabornorm::diff::{DiffReport, Tolerance, diff_images};
use gabornorm::image_io;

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
            image_io::read_image(&reference_path)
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
