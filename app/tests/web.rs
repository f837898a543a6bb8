//! The normalized noise in a real browser: three.js (examples/web, npm packages pinned in its
//! package-lock.json) draws baked GLBs with their exported GLSL ES 3.00 stages in Debian's
//! Chromium, headless, WebGL2 on SwiftShader, driven by playwright-core (which downloads no
//! browser). The screenshots are compared with `gabornorm render` of the same mesh, look and
//! camera (the CPU reference, one sample a pixel) by FLIP over the mesh.
//!
//! The bound, [`WEB_FLIP_BOUND`], over the mesh's pixels: the GPU-vs-CPU renders agree to
//! FLIP 0.005 over the whole image (0.008 over the boot's pixels at 256^2), their noise to
//! 1e-5 a point. SwiftShader's f32 `exp`, `cos` and divisions are not the same functions as
//! lavapipe's or the CPU's, and the boot's leather LUT has a hard step that turns a 1e-4
//! change of the noise at its edge into a full colour jump: those isolated pixels (0.6 % of
//! the boot's) put its FLIP over the mesh at 0.0185 (hat 0.013, alien 0.018, lit, 256^2):
//! the bound is that times 1.6. A lost division by `_CONTRAST` must fail: raw vs normalized
//! (0.041-0.077 over these meshes, lit) must exceed the bound, and the browser's normalized
//! image must be at least 1.5x as far from the raw render as from the normalized one (2.0-4.3x
//! measured; the browser's raw image, a lost division, scores 0.23-0.48x).
//!
//! Needs node, npm (`npm ci` into examples/web on first use) and Chromium at
//! /usr/bin/chromium (or `CHROMIUM`); FAILS without them unless
//! `GABORNORM_SKIP_BROWSER_TESTS=1`, which skips loudly.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use gabornorm::diff::diff_files;

const SKIP_VAR: &str = "GABORNORM_SKIP_BROWSER_TESTS";
/// FLIP mean over the mesh's pixels, browser vs `gabornorm render` (see the module doc).
const WEB_FLIP_BOUND: f32 = 0.03;
const SIZE: &str = "256";

fn web_dir() -> PathBuf {
    common::root().join("examples/web")
}

/// `npm ci` of examples/web's lock file, once.
fn install_packages() {
    let dir = web_dir();
    if dir.join("node_modules/three").is_dir() && dir.join("node_modules/playwright-core").is_dir()
    {
        return;
    }
    let status = Command::new("npm")
        .args(["ci", "--ignore-scripts", "--no-audit", "--no-fund"])
        .current_dir(&dir)
        .status()
        .unwrap_or_else(|e| panic!("npm: {e} (install node and npm, or set {SKIP_VAR}=1)"));
    assert!(
        status.success(),
        "npm ci in {} failed (or set {SKIP_VAR}=1)",
        dir.display()
    );
}

fn chromium() -> String {
    let path = std::env::var("CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    assert!(
        Path::new(&path).is_file(),
        "{path} is missing: apt-get install chromium (or set CHROMIUM, or {SKIP_VAR}=1)"
    );
    path
}

fn run_ok(args: &[&str]) -> String {
    let (status, out, err) = common::gabornorm(args);
    assert!(status.success(), "gabornorm {args:?}: {err}");
    out
}

/// One mesh and look drawn in the browser, raw and normalized, against the CPU renders.
struct Case {
    name: &'static str,
    mesh: PathBuf,
    look: &'static [&'static str],
    /// FLIP over the mesh, browser vs render.
    bound: f32,
}

#[test]
fn three_js_draws_the_normalized_noise_like_the_renderer() {
    if common::skipped(SKIP_VAR, "the browser test") {
        return;
    }
    install_packages();
    let chromium = chromium();
    let dir = common::output_dir().join("web");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        Case {
            name: "boot",
            mesh: common::root().join("meshes/boot.obj"),
            look: &[
                "--psd", "hexa", "--lut", "boot", "--yaw", "120", "--pitch", "20",
            ],
            bound: WEB_FLIP_BOUND,
        },
        Case {
            name: "hat",
            mesh: common::root().join("meshes/hat.obj"),
            look: &[
                "--psd", "ring", "--lut", "hat", "--yaw", "20", "--pitch", "30",
            ],
            bound: WEB_FLIP_BOUND,
        },
        // A node hierarchy (8 nodes, translated and scaled parents), 18 primitives.
        Case {
            name: "alien",
            mesh: common::data("gltf/kenney_alien.glb"),
            look: &["--psd", "bilobe", "--lut", "boot"],
            bound: WEB_FLIP_BOUND,
        },
        // Three octaves, each normalized by its own `_LAYER_CONTRAST`, filtered by the
        // pixel footprint at a grazing angle: the filter reads the screen derivatives,
        // which WebGL computes per 2x2 quad and lavapipe's and the CPU's rays per pixel, so
        // the distant stripes differ more (0.0246 measured).
        Case {
            name: "plane_octaves_filtered",
            mesh: common::root().join("meshes/plane.obj"),
            look: &[
                "--psd",
                "bilobe",
                "--lut",
                "gray",
                "--layers",
                "octaves:3:2:0.5",
                "--filter",
                "--pitch",
                "12",
            ],
            bound: 0.04,
        },
    ];
    let mut report = Vec::new();
    for case in &cases {
        let mesh = case.mesh.to_str().unwrap();
        let mut flips = Vec::new();
        for normalize in ["vertex", "none"] {
            let stem = format!("{}_{normalize}", case.name);
            let glb = dir.join(format!("{stem}.glb"));
            let render = dir.join(format!("{stem}_render.png"));
            let common_args = [
                "--size",
                SIZE,
                "--supersampling",
                "1",
                "--normalize",
                normalize,
            ];
            let mut bake = vec![
                "bake",
                mesh,
                "-o",
                glb.to_str().unwrap(),
                "--shader",
                "glsl-es",
            ];
            bake.extend(case.look);
            bake.extend(common_args);
            run_ok(&bake);
            let mut args = vec!["render", mesh, "-o", render.to_str().unwrap()];
            args.extend(["--backend", "cpu"]);
            args.extend(case.look);
            args.extend(common_args);
            run_ok(&args);
            let web = dir.join(format!("{stem}_web.png"));
            let out = Command::new("node")
                .arg(web_dir().join("screenshot.mjs"))
                .args(["--files", dir.to_str().unwrap()])
                .args(["--glb", &format!("{stem}.glb")])
                .args(["--shader", &format!("{stem}.shader")])
                .args(["--out", web.to_str().unwrap()])
                .env("CHROMIUM", &chromium)
                .output()
                .unwrap_or_else(|e| panic!("node: {e} (or set {SKIP_VAR}=1)"));
            let stdout = String::from_utf8_lossy(&out.stdout);
            assert!(
                out.status.success(),
                "{stem}: screenshot.mjs failed:\n{stdout}\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
            println!("{stem}: {}", stdout.trim());
            let (diff, heat) = diff_files(&render, &web).unwrap();
            heat.save(dir.join(format!("{stem}_diff.png"))).unwrap();
            let over_mesh = diff
                .foreground
                .as_ref()
                .map_or(diff.flip_mean, |f| f.flip_mean);
            flips.push((over_mesh, diff.flip_mean, render, web));
        }
        let over_mesh = |a: &Path, b: &Path| {
            let (d, _) = diff_files(a, b).unwrap();
            d.foreground.map_or(d.flip_mean, |f| f.flip_mean)
        };
        let raw_vs_normalized = over_mesh(&flips[0].2, &flips[1].2);
        let web_vs_raw = over_mesh(&flips[1].2, &flips[0].3);
        report.push(format!(
            "{}: browser vs render FLIP over the mesh {:.4} normalized, {:.4} raw (whole image \
             {:.4}, {:.4}); raw vs normalized render {:.4}; normalized browser vs raw render {:.4}",
            case.name,
            flips[0].0,
            flips[1].0,
            flips[0].1,
            flips[1].1,
            raw_vs_normalized,
            web_vs_raw
        ));
        for (flip, _, _, web) in &flips {
            assert!(
                *flip <= case.bound,
                "{}: {} is FLIP {flip:.4} over the mesh from the render (bound {})",
                case.name,
                web.display(),
                case.bound
            );
        }
        assert!(
            web_vs_raw >= 1.5 * flips[0].0,
            "{}: the browser's normalized image is {web_vs_raw:.4} from the raw render and \
             {:.4} from the normalized one: is the division lost?",
            case.name,
            flips[0].0
        );
        assert!(
            raw_vs_normalized > case.bound,
            "{}: raw and normalized differ by only {raw_vs_normalized:.4}: a lost division \
             would pass",
            case.name
        );
    }
    for line in report {
        println!("{line}");
    }
}
