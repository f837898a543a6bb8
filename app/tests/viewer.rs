//! `gabornorm view` for real: the binary in a window of a private X server (Xvfb), Mesa's
//! lavapipe presenting through Vulkan, in its scripted mode (`--frames N --screenshot`).
//!
//! The tests FAIL when `Xvfb` cannot be started, unless `GABORNORM_SKIP_VIEWER_TESTS=1`
//! (or the GPU tests' `GABORNORM_SKIP_GPU_TESTS=1`), which skips them with a loud line on
//! stderr. `.ci/run` installs the Debian package `xvfb`.
//!
//! Tolerance: the viewer and `render --backend gpu` run the same WGSL (`render.wgsl`) on
//! the same device; they differ only in where the vertex contrast comes from (the viewer's
//! GPU passes, every frame or cached, against the CPU reference the offline render
//! uploads; equal to about 1e-6 relative, `tests/gpu_noise.rs`) and in the target (the
//! window's BGRA surface against an RGBA texture). FLIP mean 0.005 over the mesh's pixels
//! is the bound the GPU renders are held to against the CPU (`tests/gpu_render.rs`);
//! measured here: 0.0000.

mod common;

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Mutex, OnceLock};

use common::{data, root, scratch};

const SKIP_VAR: &str = "GABORNORM_SKIP_VIEWER_TESTS";
/// FLIP mean between a viewer screenshot and the offline GPU render of the same preset.
const SAME_IMAGE: f32 = 0.005;

/// The display of a private Xvfb started once for this test binary (ended by `timeout`
/// after 20 minutes at the latest, so that no server outlives the run), or `None` when
/// the viewer tests are skipped.
fn display() -> Option<&'static str> {
    static DISPLAY: OnceLock<Option<String>> = OnceLock::new();
    DISPLAY
        .get_or_init(|| {
            let skip = |var: &str| std::env::var(var).is_ok_and(|v| !v.is_empty() && v != "0");
            if skip(SKIP_VAR) || skip(common::SKIP_VAR) {
                let _ = writeln!(std::io::stderr(), "SKIPPED: the viewer tests ({SKIP_VAR})");
                return None;
            }
            let mut child = Command::new("timeout")
                .args([
                    "1200",
                    "Xvfb",
                    "-displayfd",
                    "1",
                    "-screen",
                    "0",
                    "1280x1024x24",
                ])
                .args(["-nolisten", "tcp"])
                .stdout(Stdio::piped())
                .stderr(Stdio::null())
                .spawn()
                .unwrap_or_else(|e| {
                    panic!("cannot start Xvfb ({e}): install xvfb or set {SKIP_VAR}=1")
                });
            let mut line = String::new();
            BufReader::new(child.stdout.take().unwrap())
                .read_line(&mut line)
                .unwrap();
            let number = line.trim();
            assert!(
                !number.is_empty(),
                "Xvfb did not start: install xvfb or set {SKIP_VAR}=1"
            );
            // The server lives until the test process ends (or `timeout` ends it).
            std::mem::forget(child);
            Some(format!(":{number}"))
        })
        .as_deref()
}

/// One viewer at a time: each takes both cores of lavapipe.
static SERIAL: Mutex<()> = Mutex::new(());

/// Runs `gabornorm ARGS` on the private display; returns status, stdout, stderr.
fn run(display: &str, args: &[&str]) -> (std::process::ExitStatus, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_gabornorm"))
        .args(args)
        .env("DISPLAY", display)
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("the gabornorm binary runs");
    (
        out.status,
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn preset(dir: &Path, name: &str, json: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, json).unwrap();
    path
}

/// Scripted frames of [`screenshot`]: more than the passes of any preset here, so that the
/// progressive contrast has converged.
const CONVERGED_FRAMES: u32 = 8;

/// `view MESH --preset P --no-ui --frames 8 --screenshot OUT` (plus `extra`).
fn screenshot(display: &str, mesh: &Path, preset: &Path, out: &Path, extra: &[&str]) -> String {
    screenshot_after(display, mesh, preset, out, CONVERGED_FRAMES, extra)
}

/// `view MESH --preset P --no-ui --frames FRAMES --screenshot OUT` (plus `extra`).
fn screenshot_after(
    display: &str,
    mesh: &Path,
    preset: &Path,
    out: &Path,
    frames: u32,
    extra: &[&str],
) -> String {
    let frames = frames.to_string();
    let mut args = vec![
        "view",
        mesh.to_str().unwrap(),
        "--preset",
        preset.to_str().unwrap(),
        "--no-ui",
        "--frames",
        &frames,
        "--screenshot",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let (status, stdout, stderr) = run(display, &args);
    assert!(status.success(), "view {args:?}: {stdout}{stderr}");
    assert!(out.is_file(), "no screenshot: {stdout}{stderr}");
    stdout
}

/// `render MESH --preset P --backend gpu -o OUT` (plus `extra`).
fn offline(display: &str, mesh: &Path, preset: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec![
        "render",
        mesh.to_str().unwrap(),
        "--preset",
        preset.to_str().unwrap(),
        "--backend",
        "gpu",
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let (status, stdout, stderr) = run(display, &args);
    assert!(status.success(), "render {args:?}: {stdout}{stderr}");
}

/// FLIP mean over the foreground (the mesh covers a fifth of these small images: over the
/// whole image a difference would be diluted five times).
fn flip(a: &Path, b: &Path) -> f32 {
    let report = gabornorm::diff::diff_files(a, b).unwrap().0;
    report.foreground.map_or(report.flip_mean, |f| f.flip_mean)
}

/// The demo's boot and hat in the viewer equal their offline GPU renders, in the
/// real-time mode (one pass, estimated every frame) and the progressive one (three passes,
/// one per frame, converged), with and without MSAA.
#[test]
fn viewer_screenshots_equal_the_offline_gpu_renders() {
    let Some(display) = display() else { return };
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = scratch("viewer-equal");
    let boot = root().join("meshes/boot.obj");
    let hat = root().join("meshes/hat.obj");
    for (name, mesh, json) in [
        (
            "boot-realtime",
            &boot,
            r#"{"psd": "hexa", "lut": "boot", "size": "192", "supersampling": 1, "iterations": 1}"#,
        ),
        (
            "boot-cached",
            &boot,
            r#"{"psd": "hexa", "lut": "boot", "size": "192", "supersampling": 1, "iterations": 3}"#,
        ),
        (
            "hat-realtime-msaa",
            &hat,
            r#"{"psd": "bilobe", "lut": "hat", "size": "160x192", "supersampling": 2, "iterations": 1, "yaw": 60}"#,
        ),
    ] {
        let preset = preset(&dir, &format!("{name}.json"), json);
        let (view, render) = (
            dir.join(format!("{name}_view.png")),
            dir.join(format!("{name}_render.png")),
        );
        let stdout = screenshot(display, mesh, &preset, &view, &[]);
        offline(display, mesh, &preset, &render, &[]);
        let d = flip(&view, &render);
        println!("{name}: FLIP mean {d:.4} ({})", stdout.trim());
        assert!(
            d < SAME_IMAGE,
            "{name}: FLIP mean {d} against the offline render"
        );
        let image = image::open(&view).unwrap().to_rgb8();
        let background = image.get_pixel(0, 0);
        let covered = image.pixels().filter(|p| *p != background).count();
        assert!(
            covered > image.len() / 3 / 20,
            "{name}: the mesh covers {covered} pixels"
        );
    }
}

/// The progressive contrast: after `k` frames the viewer shows the `k`-pass contrast (the
/// offline render with `k` passes) and says "refining k/5", after 5 it has converged to the
/// 5-pass render and stops.
#[test]
fn progressive_refinement_shows_k_passes_after_k_frames() {
    let Some(display) = display() else { return };
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = scratch("viewer-progressive");
    let boot = root().join("meshes/boot.obj");
    let look = |passes: u32| {
        format!(
            r#"{{"psd": "hexa", "lut": "boot", "size": "192", "supersampling": 1, "iterations": {passes}}}"#
        )
    };
    let viewed = preset(&dir, "five.json", &look(5));
    for (frames, expect) in [(2, "refining 2/5"), (5, "refined (5 passes)")] {
        let view = dir.join(format!("after_{frames}.png"));
        let stdout = screenshot_after(display, &boot, &viewed, &view, frames, &[]);
        assert!(stdout.contains(expect), "after {frames} frames: {stdout}");
        let offline_look = preset(&dir, &format!("passes_{frames}.json"), &look(frames));
        let render = dir.join(format!("render_{frames}.png"));
        offline(display, &boot, &offline_look, &render, &[]);
        let d = flip(&view, &render);
        println!("after {frames} frames: FLIP mean {d:.4} against {frames} passes offline");
        assert!(d < SAME_IMAGE, "after {frames} frames: FLIP {d}");
    }
    // Two frames are not five passes.
    let early = flip(&dir.join("after_2.png"), &dir.join("render_5.png"));
    println!("after 2 frames against 5 passes: FLIP mean {early:.4}");
    assert!(early > 0.0, "two frames already show the 5-pass contrast");
}

/// A parameter of the preset changes the image where it should: normalization off gives
/// the raw render, which is not the normalized one; a preset loaded into the running
/// viewer gives that preset's render; the split view is raw on the left and normalized on
/// the right.
#[test]
fn preset_parameters_change_the_view() {
    let Some(display) = display() else { return };
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = scratch("viewer-params");
    let boot = root().join("meshes/boot.obj");
    let normalized = preset(
        &dir,
        "normalized.json",
        r#"{"psd": "hexa", "lut": "boot", "size": "192", "supersampling": 1, "iterations": 1}"#,
    );
    let raw = preset(
        &dir,
        "raw.json",
        r#"{"psd": "hexa", "lut": "boot", "size": "192", "supersampling": 1, "iterations": 1, "normalize": "none"}"#,
    );
    let (raw_view, raw_render, normalized_view) = (
        dir.join("raw_view.png"),
        dir.join("raw_render.png"),
        dir.join("normalized_view.png"),
    );
    screenshot(display, &boot, &raw, &raw_view, &[]);
    offline(display, &boot, &raw, &raw_render, &[]);
    screenshot(display, &boot, &normalized, &normalized_view, &[]);
    let same = flip(&raw_view, &raw_render);
    let apart = flip(&raw_view, &normalized_view);
    println!("raw view vs raw render {same:.4}; raw vs normalized {apart:.4}");
    assert!(same < SAME_IMAGE, "raw view vs raw render: {same}");
    assert!(
        apart > 0.02,
        "raw and normalized views barely differ: {apart}"
    );

    // The live path: a running viewer on another look loads this preset (as its "load
    // preset" control does: spectrum, LUT, passes, seed, contrast and camera all change)
    // and shows what `render` makes of it.
    let other = preset(
        &dir,
        "other.json",
        r#"{"psd": "ring", "lut": "gray", "size": "192", "supersampling": 1, "iterations": 1}"#,
    );
    let changed = preset(
        &dir,
        "changed.json",
        r#"{"psd": "hexa", "lut": "boot", "size": "192", "supersampling": 1, "iterations": 3, "seed": 4, "contrast": 0.3, "yaw": 70}"#,
    );
    let (switched, changed_render) = (dir.join("switched.png"), dir.join("changed_render.png"));
    screenshot(
        display,
        &boot,
        &other,
        &switched,
        &["--then-load-preset", changed.to_str().unwrap()],
    );
    offline(display, &boot, &changed, &changed_render, &[]);
    let live = flip(&switched, &changed_render);
    println!("preset loaded live vs its offline render {live:.4}");
    assert!(live < SAME_IMAGE, "preset loaded live: FLIP {live}");

    // Split at the middle: each half is the matching full view's half (4 px on each side
    // of the divider's line left out).
    let split = dir.join("split_view.png");
    screenshot(display, &boot, &normalized, &split, &["--split", "0.5"]);
    let read = |p: &Path| image::open(p).unwrap().to_rgb8();
    let (split, raw, normalized) = (read(&split), read(&raw_view), read(&normalized_view));
    let half = |img: &image::RgbImage, left: bool| {
        let x0 = if left { 0 } else { 100 };
        image::imageops::crop_imm(img, x0, 0, 92, 192).to_image()
    };
    for (left, full) in [(true, &raw), (false, &normalized)] {
        let d = gabornorm::diff::diff_images(&half(full, left), &half(&split, left))
            .unwrap()
            .0
            .flip_mean;
        assert!(d < SAME_IMAGE, "split half (left: {left}): FLIP {d}");
    }
}

/// A mesh that fails to load in a running viewer is reported (one line, naming the file)
/// and the viewer keeps showing the mesh it had; a preset that fails is one line and exit
/// 1; without a display, one line and exit 1.
#[test]
fn failures_leave_the_viewer_running_or_say_why_in_one_line() {
    let Some(display) = display() else { return };
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = scratch("viewer-failures");
    let boot = root().join("meshes/boot.obj");
    let look = preset(
        &dir,
        "look.json",
        r#"{"psd": "ring", "size": "128", "supersampling": 1, "iterations": 1}"#,
    );
    let broken = dir.join("broken.obj");
    std::fs::write(&broken, "v 0 0 0\nv 1 0 0\nf 1 2 7\n").unwrap();
    let (before, after) = (dir.join("before.png"), dir.join("after.png"));
    screenshot(display, &boot, &look, &before, &[]);
    let mut args = vec![
        "view",
        boot.to_str().unwrap(),
        "--preset",
        look.to_str().unwrap(),
        "--no-ui",
        "--frames",
        "2",
        "--screenshot",
        after.to_str().unwrap(),
        "--then-open",
        broken.to_str().unwrap(),
    ];
    let (status, stdout, stderr) = run(display, &args);
    assert!(status.success(), "the viewer stopped: {stdout}{stderr}");
    let reported: Vec<&str> = stderr
        .lines()
        .filter(|l| l.contains("broken.obj"))
        .collect();
    assert_eq!(reported.len(), 1, "{stderr}");
    assert!(
        flip(&before, &after) < SAME_IMAGE,
        "the mesh on screen changed"
    );

    // A fuzzed input of the loaders' corpus, given the same way.
    let fuzzed = data("../fuzz/regressions/obj/nonfinite_vt.obj");
    args[10] = fuzzed.to_str().unwrap();
    let (status, stdout, stderr) = run(display, &args);
    assert!(status.success(), "the viewer stopped: {stdout}{stderr}");
    assert!(stderr.contains("nonfinite_vt.obj"), "{stderr}");

    // A FIFO, which would block the reader, is refused as such (issue 24), in every role.
    let fifo = dir.join("fifo.json");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success(), "mkfifo");
    args[10] = fifo.to_str().unwrap();
    let (status, stdout, stderr) = run(display, &args);
    assert!(status.success(), "the viewer stopped: {stdout}{stderr}");
    assert!(
        stderr.contains("not a regular file (a FIFO)"),
        "--then-open FIFO: {stderr}"
    );

    // A bad or unreadable `--preset` stops the viewer before it opens, in one line.
    let bad = preset(&dir, "bad.json", r#"{"psd": "hexa", "wavelength": 3}"#);
    for (refused, needles) in [
        (&bad, &["bad.json", "'wavelength'"][..]),
        (&fifo, &["fifo.json", "not a regular file (a FIFO)"][..]),
    ] {
        let (status, _, stderr) = run(
            display,
            &[
                "view",
                boot.to_str().unwrap(),
                "--preset",
                refused.to_str().unwrap(),
            ],
        );
        assert_eq!(status.code(), Some(1), "{stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
        assert!(needles.iter().all(|n| stderr.contains(n)), "{stderr}");
    }

    // A preset loaded into the running viewer that fails is said on stderr (the viewer
    // keeps the look it has), missing, bad or a FIFO alike.
    for (then, needle) in [
        (dir.join("missing.json"), "missing.json"),
        (bad.clone(), "'wavelength'"),
        (fifo.clone(), "not a regular file (a FIFO)"),
    ] {
        let (status, stdout, stderr) = run(
            display,
            &[
                "view",
                boot.to_str().unwrap(),
                "--preset",
                look.to_str().unwrap(),
                "--no-ui",
                "--frames",
                "2",
                "--then-load-preset",
                then.to_str().unwrap(),
            ],
        );
        assert!(status.success(), "the viewer stopped: {stdout}{stderr}");
        assert!(stderr.contains(needle), "{needle} not reported: {stderr}");
    }

    let out = Command::new(env!("CARGO_BIN_EXE_gabornorm"))
        .args(["view", boot.to_str().unwrap()])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        stderr.trim(),
        "gabornorm: no display: set DISPLAY or use `gabornorm render`"
    );
}
