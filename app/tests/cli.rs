//! The `gabornorm` binary, run as a user runs it: what each command writes, its exit status,
//! and one-line errors that leave no file behind.

mod common;

use std::path::Path;

use common::{gabornorm, scratch};
use image::{Rgb, RgbImage};

/// Runs `gabornorm ARGS` and asserts it succeeded.
fn ok(args: &[&str]) -> String {
    let (status, stdout, stderr) = gabornorm(args);
    assert!(status.success(), "{args:?} failed: {stderr}");
    stdout
}

/// Runs `gabornorm ARGS` and asserts it failed with exit status 1 and one error line on
/// stderr, `gabornorm: ...`, after any warnings (clap's own usage errors exit with 2 and a
/// multi-line message).
fn fails(args: &[&str]) -> String {
    let (status, _, stderr) = gabornorm(args);
    match status.code() {
        Some(1) => {
            let errors: Vec<&str> = stderr
                .lines()
                .filter(|l| l.starts_with("gabornorm: "))
                .collect();
            assert_eq!(errors.len(), 1, "{args:?}: not one error line: {stderr}");
            assert_eq!(stderr.lines().last(), Some(errors[0]), "{args:?}: {stderr}");
        }
        Some(2) => assert!(stderr.starts_with("error:"), "{args:?}: {stderr}"),
        other => panic!("{args:?}: exit status {other:?}: {stderr}"),
    }
    stderr
}

fn path(dir: &Path, name: &str) -> String {
    dir.join(name).to_string_lossy().into_owned()
}

fn path_str(dir: &Path, name: &str) -> &'static str {
    path(dir, name).leak()
}

#[test]
fn synth_and_spectrum_commands_write_what_they_promise() {
    let dir = scratch("cli-synth");
    let p = |name: &str| path(&dir, name);
    // Normalized ring with its contrast field, raw | normalized.
    let line = ok(&[
        "synth",
        "--psd",
        "ring",
        "--size",
        "128",
        "-L",
        "16",
        "--mode",
        "quality",
        "--iterations",
        "3",
        "--seed",
        "2",
        "-o",
        &p("ring.png"),
        "--contrast-out",
        &p("c.png"),
        "--compare",
        "--lut",
        "spots",
        "--inset",
        "--stats",
    ]);
    assert!(line.contains("contrast CV"), "{line}");
    let img = image::open(p("ring.png")).unwrap();
    assert_eq!((img.width(), img.height()), (256, 128));
    let c = image::open(p("c.png")).unwrap();
    assert_eq!((c.width(), c.height()), (256, 128));
    // 16-bit raw field.
    ok(&[
        "synth",
        "--psd",
        "bilobe",
        "--size",
        "96x64",
        "--mode",
        "raw",
        "--16bit",
        "-o",
        &p("raw16.png"),
    ]);
    let raw16 = image::open(p("raw16.png")).unwrap();
    assert_eq!(raw16.color(), image::ColorType::L16);
    assert_eq!((raw16.width(), raw16.height()), (96, 64));
    // Content constraint and contrast map from images.
    gabornorm::image_io::write_rgb8(
        p("drawing.png"),
        &RgbImage::from_fn(64, 64, |x, _| Rgb([if x > 32 { 255 } else { 0 }; 3])),
    )
    .unwrap();
    ok(&[
        "synth",
        "--size",
        "128",
        "-L",
        "16",
        "--input",
        &p("drawing.png"),
        "--weight",
        "0.4",
        "--contrast-map",
        &p("drawing.png"),
        "--footprint",
        "smooth",
        "-o",
        &p("content.png"),
    ]);
    // Lobe selection.
    ok(&[
        "synth",
        "--psd",
        "quadri",
        "--size",
        "128",
        "--select",
        "no-interference",
        "-o",
        &p("sel.png"),
    ]);
    ok(&[
        "spectrum",
        "--psd",
        "quadri",
        "--size",
        "128",
        "--select",
        "interference-only",
        "--window",
        "--plot-size",
        "96",
        "-o",
        &p("spec.png"),
    ]);
    let s = image::open(p("spec.png")).unwrap();
    assert_eq!((s.width(), s.height()), (96 * 2 + 4, 96));
    ok(&[
        "spectrum",
        "--input",
        &p("ring.png"),
        "--plot",
        "variance",
        "--mode",
        "simple",
        "-o",
        &p("in.png"),
    ]);
    // Bad arguments: one clear error each, nothing written.
    for bad in [
        vec!["--psd", "nope"],
        vec!["--psd", "solid"],
        vec!["--psd", "ring", "--select", "central", "--size", "64"],
        vec!["--frequency", "0.7"],
        vec!["-L", "0"],
        vec!["--weight", "2"],
        vec!["--mode", "quality", "--iterations", "0"],
        vec!["--lut", "no-such-lut"],
        vec!["--size", "0"],
        vec!["--input", &p("missing.png")],
    ] {
        let out = p("x.png");
        let args: Vec<&str> = ["synth"]
            .into_iter()
            .chain(bad.iter().copied())
            .chain(["-o", out.as_str()])
            .collect();
        println!("{bad:?}: {}", fails(&args).trim());
    }
    fails(&["synth", "-o", &p("x.jpg")]);
    assert!(!dir.join("x.png").exists() && !dir.join("x.jpg").exists());
    fails(&[
        "spectrum",
        "--input",
        &p("ring.png"),
        "--select",
        "central",
        "--psd",
        "ring",
        "-o",
        &p("y.png"),
    ]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A smooth colourful pattern with some edges.
fn pattern(w: u32, h: u32) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        let stripes = if (x / 8).is_multiple_of(2) { 200 } else { 40 };
        Rgb([(x * 255 / w) as u8, (y * 255 / h) as u8, stripes])
    })
}

#[test]
fn diff_exit_status_says_whether_the_images_agree() {
    let dir = scratch("cli-diff");
    let (a, b, heat) = (
        path(&dir, "a.png"),
        path(&dir, "b.png"),
        path(&dir, "h.png"),
    );
    let img = pattern(40, 30);
    gabornorm::image_io::write_rgb8(&a, &img).unwrap();
    // Every channel one step off: far under the default FLIP threshold.
    let nudged = RgbImage::from_fn(40, 30, |x, y| {
        Rgb(img.get_pixel(x, y).0.map(|c| c.saturating_add(1)))
    });
    gabornorm::image_io::write_rgb8(&b, &nudged).unwrap();
    let report = ok(&["diff", &a, &b]);
    assert!(report.contains("FLIP mean"), "{report}");
    // Threshold 0 fails a perturbed image: exit 1, the failed bound on stderr, heat-map
    // written anyway.
    let (status, _, stderr) = gabornorm(&[
        "diff",
        &a,
        &b,
        "--heatmap",
        &heat,
        "--threshold",
        "0",
        "--max-differing",
        "0.5",
        "--max-flip",
        "0.9",
    ]);
    assert_eq!(status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("differs"), "{stderr}");
    let heatmap = image::open(&heat).unwrap();
    assert_eq!((heatmap.width(), heatmap.height()), (40, 30));
    // Impossible comparisons exit with 2, apart from "differs" (1).
    for args in [
        vec!["diff", &a, &b, "--threshold", "-1"],
        vec!["diff", &a, path_str(&dir, "missing.png")],
        vec!["diff", &a, &b, "--heatmap", "/no/such/folder/h.png"],
        vec!["diff", "only-one.png"],
    ] {
        let (status, _, stderr) = gabornorm(&args);
        assert_eq!(status.code(), Some(2), "{args:?}: {stderr}");
    }
    let small = path(&dir, "small.png");
    gabornorm::image_io::write_rgb8(&small, &pattern(20, 30)).unwrap();
    let (status, _, stderr) = gabornorm(&["diff", &a, &small]);
    assert_eq!(status.code(), Some(2), "different sizes: {stderr}");
    // Two renders of different content on the same large background: the foreground mean
    // tells them apart, the all-pixel mean (diluted by the background) does not.
    let grey = Rgb([204; 3]);
    let object = |shift: u32| {
        let mut img = RgbImage::from_pixel(200, 200, grey);
        for y in 90..110 {
            for x in 90..110 {
                let v = if ((x + shift) / 3 + y / 3).is_multiple_of(2) {
                    30
                } else {
                    230
                };
                img.put_pixel(x, y, Rgb([v, v / 2, 255 - v]));
            }
        }
        img
    };
    let (one, two) = (path(&dir, "one.png"), path(&dir, "two.png"));
    gabornorm::image_io::write_rgb8(&one, &object(0)).unwrap();
    gabornorm::image_io::write_rgb8(&two, &object(3)).unwrap();
    let (status, stdout, _) = gabornorm(&["diff", &one, &two]);
    assert!(stdout.contains("foreground 1.0%"), "{stdout}");
    assert_eq!(status.code(), Some(1), "the objects differ: {stdout}");
    let (status, stdout, _) = gabornorm(&["diff", &one, &two, "--all-pixels"]);
    assert_eq!(
        status.code(),
        Some(0),
        "diluted by the background: {stdout}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn render_refuses_bad_outputs_and_meshes_before_any_work() {
    let dir = scratch("cli-render");
    let mesh = common::data("real/icosphere.obj");
    let mesh = mesh.to_str().unwrap();
    for output in [path(&dir, "no/such/folder/x.png"), path(&dir, "x.jpg")] {
        fails(&["render", mesh, "-o", &output, "--backend", "cpu"]);
        assert!(!Path::new(&output).exists());
    }
    let draco = common::data("gltf/unsupported/box_draco/BoxDraco.gltf");
    let e = fails(&[
        "render",
        draco.to_str().unwrap(),
        "-o",
        &path(&dir, "d.png"),
    ]);
    assert!(e.contains("BoxDraco.gltf") && e.contains("Draco"), "{e}");
    fails(&["render", mesh, "-o", &path(&dir, "s.png"), "--size", "0"]);
    fails(&["render", mesh, "-o", &path(&dir, "s.png"), "-L", "-1"]);
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "nothing written"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `bake` refuses what it cannot write or bake in one line, before any work, and leaves no
/// file: a wrong extension, a missing folder, a texture on a mesh without a layout with the
/// atlas turned off, a bad preset, a malformed mesh.
#[test]
fn bake_failures_are_one_line_and_write_nothing() {
    let dir = scratch("cli-bake");
    let boot = common::root().join("meshes/boot.obj");
    let boot = boot.to_str().unwrap();
    let broken = path(&dir, "broken.obj");
    std::fs::write(&broken, "v 0 0 0\nv 1 0 0\nf 1 2 9\n").unwrap();
    let bad_preset = path(&dir, "bad.json");
    std::fs::write(&bad_preset, "{\"colour\": 1}").unwrap();
    let out = path(&dir, "out.glb");
    for (args, expected) in [
        (vec!["bake", boot, "-o", &path(&dir, "out.png")], ".glb"),
        (
            vec!["bake", boot, "-o", &path(&dir, "missing/out.glb")],
            "folder",
        ),
        (
            vec![
                "bake",
                boot,
                "-o",
                &out,
                "--texture",
                "64",
                "--atlas",
                "never",
            ],
            "atlas is turned off",
        ),
        (
            vec!["bake", boot, "-o", &out, "--preset", &bad_preset],
            "unknown option 'colour'",
        ),
        (vec!["bake", &broken, "-o", &out], "broken.obj"),
    ] {
        let stderr = fails(&args);
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != "broken.obj" && n != "bad.json")
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
    let stdout = ok(&["bake", boot, "-o", &out, "--texture", "256"]);
    assert!(
        stdout.contains("automatic atlas") && stdout.contains("wrote"),
        "{stdout}"
    );
}

/// `gabornorm shader`: one line and nothing written on a bad mesh, preset or output; a good
/// run writes the stages, the data and the manifest, and `bake --shader` writes the same
/// folder beside the GLB.
#[test]
fn shader_failures_are_one_line_and_write_nothing() {
    let dir = scratch("cli-shader");
    let sphere = common::root().join("meshes/sphere.obj");
    let sphere = sphere.to_str().unwrap();
    let broken = path(&dir, "broken.obj");
    std::fs::write(&broken, "v 0 0 0\nv 1 0 0\nf 1 2 9\n").unwrap();
    let bad_preset = path(&dir, "bad.json");
    std::fs::write(&bad_preset, "{\"colour\": 1}").unwrap();
    let file = path(&dir, "a_file");
    std::fs::write(&file, "not a folder").unwrap();
    let out = path(&dir, "out");
    for (args, expected) in [
        (
            vec!["shader", &broken, "--target", "glsl-es", "-o", &out],
            "broken.obj",
        ),
        (
            vec![
                "shader",
                sphere,
                "--target",
                "wgsl",
                "-o",
                &out,
                "--preset",
                &bad_preset,
            ],
            "unknown option 'colour'",
        ),
        (
            vec!["shader", sphere, "--target", "hlsl", "-o", &file],
            "not a folder",
        ),
    ] {
        let stderr = fails(&args);
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
    assert!(!Path::new(&out).exists(), "nothing is written on failure");
    // clap refuses an unknown target with its usage error.
    fails(&["shader", sphere, "--target", "cg", "-o", &out]);

    ok(&["shader", sphere, "--target", "msl", "-o", &out]);
    for name in [
        "gabornorm.metal",
        "gabornorm.json",
        "gabornorm_table.bin",
        "gabornorm_lut.png",
    ] {
        assert!(Path::new(&out).join(name).is_file(), "{name}");
    }
    let glb = path(&dir, "sphere.glb");
    ok(&["bake", sphere, "-o", &glb, "--shader", "glsl-es"]);
    for name in [
        "gabornorm.vert.glsl",
        "gabornorm.frag.glsl",
        "gabornorm_data.bin",
    ] {
        assert!(dir.join("sphere.shader").join(name).is_file(), "{name}");
    }
}
