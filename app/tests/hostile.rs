//! The hostile-input table (issue 9): every row crafts a small input, runs the `gabornorm` binary as a
//! subprocess under a 2 GiB address-space limit (`ulimit -v`) and a 10 s wall-clock limit,
//! and asserts either a clean one-line error that says what is wrong (and names the option
//! to change where one would help) or a correct image, and that nothing is left behind in
//! the folder.
//!
//! The renders run on the CPU backend (the software Vulkan driver alone reserves much of a
//! 2 GiB address space); the scale-invariance rows are repeated on the GPU in
//! `tests/gpu_render.rs`.

mod common;

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use gabornorm::diff::diff_images;

/// Address-space limit of every run, KiB (2 GiB).
const MEMORY_LIMIT_KIB: u64 = 2 << 20;
/// Wall-clock limit of every run.
const TIME_LIMIT: Duration = Duration::from_secs(10);
/// FLIP mean allowed between a render of the unit icosphere and of a scaled or moved copy:
/// the GPU/CPU bound of tests/gpu_render.rs (the local frame makes them equal in practice).
const SAME_IMAGE_FLIP: f32 = 0.005;

struct Outcome {
    code: Option<i32>,
    stderr: String,
    /// The run's own time (not the wait for its turn).
    elapsed: Duration,
}

/// One run at a time: the time limit is for the run, not for the machine's other tests.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Runs the binary with `args` in `dir` under the limits (`memory_kib` of address space).
fn run_in(dir: &Path, args: &[&str], memory_kib: u64) -> Outcome {
    run_to(dir, args, memory_kib, Stdio::null(), TIME_LIMIT)
}

/// [`run_in`] with the child's standard output `stdout`.
fn run_to(dir: &Path, args: &[&str], memory_kib: u64, stdout: Stdio, limit: Duration) -> Outcome {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let start = Instant::now();
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {memory_kib} && exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_gabornorm"))
        .args(args)
        .current_dir(dir)
        .stdout(stdout)
        .stderr(Stdio::piped())
        .spawn()
        .expect("sh runs");
    loop {
        if child.try_wait().expect("wait").is_some() {
            break;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("gabornorm {args:?} ran past {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().expect("output");
    Outcome {
        code: out.status.code(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        elapsed: start.elapsed(),
    }
}

fn run(dir: &Path, args: &[&str]) -> Outcome {
    run_in(dir, args, MEMORY_LIMIT_KIB)
}

fn files(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

/// Asserts a clean failure: exit status 1, exactly one `gabornorm:` line on stderr (log
/// warnings may precede it), no panic, containing every one of `needles`, and no file added
/// to `dir`. Returns the error line.
fn assert_error(dir: &Path, args: &[&str], needles: &[&str]) -> String {
    let before = files(dir);
    let out = run(dir, args);
    let errors: Vec<&str> = out
        .stderr
        .lines()
        .filter(|l| l.starts_with("gabornorm:"))
        .collect();
    assert!(
        out.code == Some(1) && errors.len() == 1 && !out.stderr.contains("panicked"),
        "{args:?}: exit {:?}, stderr:\n{}",
        out.code,
        out.stderr
    );
    let line = errors[0].to_string();
    for needle in needles {
        assert!(line.contains(needle), "{args:?}: '{needle}' not in: {line}");
    }
    assert_eq!(files(dir), before, "{args:?} left files behind");
    line
}

/// Asserts a successful render of `output` and returns its image.
fn assert_image(dir: &Path, args: &[&str], output: &str) -> image::RgbImage {
    let out = run(dir, args);
    assert!(
        out.code == Some(0),
        "{args:?}: exit {:?}, stderr:\n{}",
        out.code,
        out.stderr
    );
    assert!(
        !out.stderr.contains("XDG_RUNTIME_DIR"),
        "headless probing noise on stderr:\n{}",
        out.stderr
    );
    image::open(dir.join(output)).unwrap().to_rgb8()
}

fn write(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// A simple random generator for the crafted meshes (xorshift; deterministic).
struct Rng(u64);

impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// OBJ text of `vertices` (full f64 precision) and 1-based `faces`.
fn obj(vertices: &[[f64; 3]], faces: &[[usize; 3]]) -> String {
    let mut s = String::new();
    for v in vertices {
        writeln!(s, "v {:e} {:e} {:e}", v[0], v[1], v[2]).unwrap();
    }
    for f in faces {
        writeln!(s, "f {} {} {}", f[0], f[1], f[2]).unwrap();
    }
    s
}

/// A glTF with one external buffer `uri` of `byte_length` bytes holding a triangle's three
/// positions (36 bytes), and an optional node matrix.
fn gltf(uri: &str, byte_length: usize, matrix: Option<f64>) -> String {
    let node = match matrix {
        Some(s) => format!(r#"{{"mesh":0,"matrix":[{s},0,0,0,0,{s},0,0,0,0,{s},0,0,0,0,1]}}"#),
        None => r#"{"mesh":0}"#.to_string(),
    };
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{node}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
"buffers":[{{"uri":"{uri}","byteLength":{byte_length}}}],
"bufferViews":[{{"buffer":0,"byteLength":36}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}}]}}"#
    )
}

/// The triangle of [`gltf`], tilted so that the default orbit camera sees its face.
fn triangle_bytes() -> Vec<u8> {
    [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.3], [0.0, 1.0, 0.6]]
        .iter()
        .flatten()
        .flat_map(|x| x.to_le_bytes())
        .collect()
}

fn flip(a: &image::RgbImage, b: &image::RgbImage) -> f32 {
    diff_images(a, b).unwrap().0.flip_mean
}

const SMALL: [&str; 4] = ["--size", "96", "--backend", "cpu"];

fn render_args<'a>(mesh: &'a str, output: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["render", mesh, "-o", output];
    args.extend_from_slice(&SMALL);
    args.extend_from_slice(extra);
    args
}

#[test]
fn meshes_that_would_explode_are_refused_quickly_with_a_value_that_fits() {
    let dir = common::scratch("hostile-size");
    // 10,000 random slivers (0.5 x 1e-4) in a unit cube.
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    for t in 0..10_000 {
        let p = [rng.unit(), rng.unit(), rng.unit()];
        let d = [rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5];
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-9);
        let q = [0, 1, 2].map(|k| p[k] + 0.5 * d[k] / n);
        let r = [p[0] + 1e-4, p[1], p[2]];
        vertices.extend([p, q, r]);
        faces.push([3 * t + 1, 3 * t + 2, 3 * t + 3]);
    }
    write(&dir, "slivers.obj", obj(&vertices, &faces));
    // Subdivided to 270 k triangles, whose contrast gathers at nodes: a render (1.7 s and
    // 106 MB at 256^2 here; it was 61 s and an abort at 6.2 GB).
    let image = assert_image(&dir, &render_args("slivers.obj", "s.png", &[]), "s.png");
    assert_eq!(image.width(), 96);
    std::fs::remove_file(dir.join("s.png")).unwrap();

    // One 20,000-gon disc (a fan): subdivided to 1.6 M triangles whose contrast gathers at
    // nodes, a render (6 s and 560 MB here; it was 50 s and 6.3 GB, then an error).
    let n = 20_000;
    let mut vertices = vec![[0.0, 0.0, 0.0]];
    vertices.extend((0..n).map(|k| {
        let a = std::f64::consts::TAU * k as f64 / n as f64;
        [a.cos(), 0.3 * a.sin(), a.sin()]
    }));
    let faces: Vec<[usize; 3]> = (0..n).map(|k| [1, 2 + k, 2 + (k + 1) % n]).collect();
    write(&dir, "disc.obj", obj(&vertices, &faces));
    assert_image(&dir, &render_args("disc.obj", "disc.png", &[]), "disc.png");
    std::fs::remove_file(dir.join("disc.png")).unwrap();

    // A small L without subdivision: the surface window's samples are what grows.
    write(&dir, "ico.obj", common::icosphere_obj(1.0, 0.0));
    let args = render_args("ico.obj", "l.png", &["-L", "0.01", "--no-subdivide"]);
    let line = assert_error(&dir, &args, &["ico.obj", "--window-spacing", "tangent"]);
    println!("-L 0.01 --no-subdivide: {line}");
    let args = render_args("ico.obj", "l.png", &["-L", "0.01"]);
    assert_error(&dir, &args, &["-L", "--no-subdivide"]);
    let args = render_args("ico.obj", "f.png", &["--frequency", "1e4"]);
    let line = assert_error(&dir, &args, &["-L", "--frequency"]);
    println!("--frequency 1e4: {line}");
    // Each of these failed within the limits, well before the wall-clock limit.
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn file_references_stay_inside_the_asset_folder_and_lengths_must_match() {
    let dir = common::scratch("hostile-files");
    let assets = dir.join("assets");
    std::fs::create_dir(&assets).unwrap();
    write(&assets, "tri.bin", triangle_bytes());
    write(&dir, "outside.bin", triangle_bytes());
    write(&assets, "ok.gltf", gltf("tri.bin", 36, None));
    let image = assert_image(&assets, &render_args("ok.gltf", "ok.png", &[]), "ok.png");
    assert!(image.width() == 96);
    std::fs::remove_file(assets.join("ok.png")).unwrap();
    for (name, uri, length, needle) in [
        ("zero.gltf", "/dev/zero", 36, "/dev/zero"),
        ("passwd.gltf", "/etc/passwd", 36, "/etc/passwd"),
        ("escape.gltf", "../outside.bin", 36, "outside.bin"),
        ("short.gltf", "tri.bin", 24, "byteLength"),
        ("long.gltf", "tri.bin", 48, "byteLength"),
    ] {
        write(&assets, name, gltf(uri, length, None));
        let line = assert_error(&assets, &render_args(name, "x.png", &[]), &[name, needle]);
        println!("{name}: {line}");
    }
    // OBJ references to missing texture coordinates and normals, a 1x1 PSD image.
    write(
        &dir,
        "vt.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/2 3/1\n",
    );
    assert_error(
        &dir,
        &render_args("vt.obj", "x.png", &[]),
        &["vt.obj", "line 5"],
    );
    write(
        &dir,
        "vn.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//7\n",
    );
    assert_error(
        &dir,
        &render_args("vn.obj", "x.png", &[]),
        &["vn.obj", "line 5"],
    );
    write(&dir, "ico.obj", common::icosphere_obj(1.0, 0.0));
    image::GrayImage::from_pixel(1, 1, image::Luma([255]))
        .save(dir.join("psd.png"))
        .unwrap();
    assert_error(
        &dir,
        &render_args("ico.obj", "x.png", &["--psd", "psd.png"]),
        &["psd.png"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn any_scale_and_position_renders_the_same_image() {
    let dir = common::scratch("hostile-scale");
    write(&dir, "unit.obj", common::icosphere_obj(1.0, 0.0));
    let unit = assert_image(&dir, &render_args("unit.obj", "unit.png", &[]), "unit.png");
    for (name, scale, offset) in [
        ("s1e-5.obj", 1e-5, 0.0),
        ("s1e6.obj", 1e6, 0.0),
        ("s1e30.obj", 1e30, 0.0),
        ("s1e-30.obj", 1e-30, 0.0),
        ("o1e6.obj", 1.0, 1e6),
        ("o1e7.obj", 1.0, 1e7),
    ] {
        write(&dir, name, common::icosphere_obj(scale, offset));
        let out = format!("{name}.png");
        let image = assert_image(&dir, &render_args(name, &out, &[]), &out);
        let d = flip(&unit, &image);
        println!("{name}: FLIP {d:.4} against the unit icosphere");
        assert!(
            d <= SAME_IMAGE_FLIP,
            "{name}: FLIP {d} against the unit mesh"
        );
    }
    // A glTF whose node matrix scales a triangle by 1e38 (just inside f32's range).
    write(&dir, "tri.bin", triangle_bytes());
    write(&dir, "tri.gltf", gltf("tri.bin", 36, None));
    write(&dir, "huge.gltf", gltf("tri.bin", 36, Some(1e38)));
    let tri = assert_image(&dir, &render_args("tri.gltf", "tri.png", &[]), "tri.png");
    let huge = assert_image(&dir, &render_args("huge.gltf", "huge.png", &[]), "huge.png");
    let d = flip(&tri, &huge);
    assert!(d <= SAME_IMAGE_FLIP, "1e38 node matrix: FLIP {d}");
    // A byte order mark before the OBJ text.
    let mut bom = b"\xEF\xBB\xBF".to_vec();
    bom.extend(common::icosphere_obj(1.0, 0.0).into_bytes());
    write(&dir, "bom.obj", bom);
    let image = assert_image(&dir, &render_args("bom.obj", "bom.png", &[]), "bom.png");
    assert!(flip(&unit, &image) <= SAME_IMAGE_FLIP);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn renders_that_cover_no_pixel_are_errors() {
    let dir = common::scratch("hostile-blank");
    write(
        &dir,
        "degenerate.obj",
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 1 4\n",
    );
    assert_error(
        &dir,
        &render_args("degenerate.obj", "d.png", &[]),
        &["degenerate.obj", "degenerate"],
    );
    // One triangle in the plane the top camera looks along.
    write(&dir, "edgeon.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    assert_error(
        &dir,
        &render_args("edgeon.obj", "e.png", &["--camera", "top"]),
        &["edgeon.obj", "no pixel"],
    );
    assert_error(
        &dir,
        &render_args("edgeon.obj", "e.png", &["--camera", "top", "--16bit"]),
        &["edgeon.obj", "no pixel"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn options_are_checked_as_typed_and_outputs_before_any_work() {
    let dir = common::scratch("hostile-options");
    write(&dir, "ico.obj", common::icosphere_obj(1.0, 0.0));
    let out = run(&dir, &render_args("ico.obj", "x.png", &["-L=-1"]));
    assert!(
        out.code == Some(2) && out.stderr.contains("'-1'"),
        "{}",
        out.stderr
    );
    let out = run(&dir, &["synth", "-o", "a.png", "--iterations", "1000000"]);
    assert!(
        out.code == Some(2) && out.stderr.contains("1000000"),
        "{}",
        out.stderr
    );
    // The second output's folder does not exist: nothing is written, not even the first.
    assert_error(
        &dir,
        &[
            "synth",
            "-o",
            "a.png",
            "--size",
            "64",
            "--contrast-out",
            "/nonexistent/c.png",
        ],
        &["/nonexistent"],
    );
    // An image the memory budget cannot hold, under a 4 GiB limit.
    let out = run_in(
        &dir,
        &["synth", "-o", "big.png", "--size", "16384"],
        4 << 20,
    );
    assert!(
        out.code == Some(1)
            && out.stderr.contains("--size")
            && !out.stderr.contains("memory allocation"),
        "{}",
        out.stderr
    );
    assert!(files(&dir).len() == 1, "{:?}", files(&dir));
    // Unwritable outputs fail at once, before a render that would take long.
    write(&dir, "file", "not a folder");
    for output in ["/proc/x.png", "file/x.png"] {
        let args = [
            "render",
            "ico.obj",
            "-o",
            output,
            "--size",
            "4096",
            "--backend",
            "cpu",
        ];
        assert_error(&dir, &args, &[output]);
        let out = run(&dir, &args);
        assert!(
            out.elapsed < Duration::from_secs(3),
            "{output}: checked late ({:?})",
            out.elapsed
        );
    }
    // The same for bake (its output was checked after the work: 6 s and 823 MB at
    // --texture 4096), and an existing folder named like an output is refused too.
    std::fs::create_dir(dir.join("folder.png")).unwrap();
    std::fs::create_dir(dir.join("folder.glb")).unwrap();
    let bake = |output| ["bake", "ico.obj", "-o", output, "--texture", "4096"];
    for (args, needle) in [
        (bake("/proc/x.glb"), "does not take new files"),
        (bake("file/x.glb"), "file/x.glb"),
        (bake("folder.glb"), "an existing folder"),
    ] {
        let out = run(&dir, &args);
        assert!(
            out.code == Some(1)
                && out.stderr.contains(needle)
                && out.elapsed < Duration::from_secs(3),
            "{args:?}: exit {:?} after {:?}: {}",
            out.code,
            out.elapsed,
            out.stderr
        );
    }
    assert_error(
        &dir,
        &render_args("ico.obj", "folder.png", &[]),
        &["an existing folder"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every file the tool reads is checked before it is opened: a FIFO (which blocks the open
/// until something writes to it) or a device, in any role, is refused at once, naming what
/// it is, within the time limit of the table.
#[cfg(unix)]
#[test]
fn fifos_and_devices_are_refused_before_they_block() {
    let dir = common::scratch("hostile-fifo");
    write(&dir, "ico.obj", common::icosphere_obj(1.0, 0.0));
    let fifo = |name: &str| {
        let path = dir.join(name);
        let status = Command::new("mkfifo").arg(&path).status().unwrap();
        assert!(status.success(), "mkfifo {name}");
    };
    for name in [
        "mesh.obj",
        "scene.glb",
        "noext",
        "look.json",
        "map.png",
        "strip.png",
    ] {
        fifo(name);
    }
    image::RgbImage::new(8, 8)
        .save(dir.join("image.png"))
        .unwrap();
    let fifo_cases: [&[&str]; 9] = [
        &["render", "mesh.obj", "-o", "o.png"],
        &["render", "noext", "-o", "o.png"],
        &["bake", "scene.glb", "-o", "o.glb"],
        &["render", "ico.obj", "--preset", "look.json", "-o", "o.png"],
        &["render", "ico.obj", "--lut", "strip.png", "-o", "o.png"],
        &["render", "ico.obj", "--psd", "map.png", "-o", "o.png"],
        &[
            "render",
            "ico.obj",
            "--contrast-map",
            "map.png",
            "-o",
            "o.png",
        ],
        &[
            "render",
            "ico.obj",
            "--orientation-map",
            "map.png",
            "-o",
            "o.png",
        ],
        &[
            "render",
            "ico.obj",
            "--layers",
            "octaves:2",
            "--dominance-map",
            "map.png",
            "-o",
            "o.png",
        ],
    ];
    for args in fifo_cases {
        let mut args = args.to_vec();
        if args[0] == "render" {
            args.extend(SMALL);
        }
        let started = Instant::now();
        assert_error(&dir, &args, &["not a regular file (a FIFO)"]);
        println!(
            "{args:?}: refused in {:.2} s",
            started.elapsed().as_secs_f32()
        );
    }
    // diff's contract: 2, cannot compare.
    for args in [
        ["diff", "map.png", "strip.png"],
        ["diff", "image.png", "map.png"],
    ] {
        let out = run(&dir, &args);
        assert!(
            out.code == Some(2) && out.stderr.contains("not a regular file (a FIFO)"),
            "{args:?}: exit {:?}, {}",
            out.code,
            out.stderr
        );
    }
    // A FIFO named by a preset: refused as such, where the preset's files resolve.
    write(&dir, "by_preset.json", r#"{"frequency-map": "map.png"}"#);
    assert_error(
        &dir,
        &render_args("ico.obj", "o.png", &["--preset", "by_preset.json"]),
        &["'frequency-map'", "not a regular file (a FIFO)"],
    );
    let lut_device = render_args("ico.obj", "o.png", &["--lut", "/dev/zero"]);
    assert_error(
        &dir,
        &lut_device,
        &["not a regular file (a character device)"],
    );
}

/// A closed stdout (the reader of the pipe left) or a full one (`/dev/full`) never panics:
/// the files are written, the exit code is the work's (diff's 0 and 1 included), a closed
/// pipe ends quietly and a full device is one line on stderr.
#[cfg(unix)]
#[test]
fn a_closed_or_full_stdout_changes_nothing_but_the_reports() {
    let dir = common::scratch("hostile-stdout");
    write(&dir, "ico.obj", common::icosphere_obj(1.0, 0.0));
    let closed = || {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        Stdio::from(writer)
    };
    let full = || Stdio::from(std::fs::File::create("/dev/full").unwrap());
    let render = render_args("ico.obj", "a.png", &[]);
    let bake = ["bake", "ico.obj", "-o", "a.glb"];
    for (what, quiet) in [("closed", true), ("full", false)] {
        for f in ["a.png", "a.glb"] {
            let _ = std::fs::remove_file(dir.join(f));
        }
        for (args, output) in [(&render[..], "a.png"), (&bake[..], "a.glb")] {
            let stdout = match what {
                "closed" => closed(),
                _ => full(),
            };
            let out = run_to(&dir, args, MEMORY_LIMIT_KIB, stdout, TIME_LIMIT);
            assert!(
                out.code == Some(0) && !out.stderr.contains("panicked"),
                "{what} stdout, {args:?}: exit {:?}, {}",
                out.code,
                out.stderr
            );
            assert!(dir.join(output).is_file(), "{what}: {output} not written");
            let said = out.stderr.contains("cannot write to standard output");
            assert_eq!(said, !quiet, "{what} stdout, {args:?}: {}", out.stderr);
        }
        std::fs::copy(dir.join("a.png"), dir.join("b.png")).unwrap();
        let same = run_to(
            &dir,
            &["diff", "a.png", "b.png"],
            MEMORY_LIMIT_KIB,
            closed(),
            TIME_LIMIT,
        );
        assert_eq!(same.code, Some(0), "{what}: {}", same.stderr);
        image::RgbImage::new(96, 96)
            .save(dir.join("c.png"))
            .unwrap();
        let differs = run_to(
            &dir,
            &["diff", "a.png", "c.png"],
            MEMORY_LIMIT_KIB,
            full(),
            TIME_LIMIT,
        );
        assert_eq!(differs.code, Some(1), "{what}: {}", differs.stderr);
    }
}

/// Names quoted from files reach the terminal escaped: a preset's LUT name carrying a title
/// sequence and a screen clear comes back as `\u{1b}...`, never as raw escapes.
#[test]
fn terminal_escapes_from_files_are_escaped() {
    let dir = common::scratch("hostile-escapes");
    write(&dir, "ico.obj", common::icosphere_obj(1.0, 0.0));
    write(
        &dir,
        "evil.json",
        r#"{"lut": "\u001b]0;PWNED\u0007\u001b[2J"}"#,
    );
    let line = assert_error(
        &dir,
        &render_args("ico.obj", "o.png", &["--preset", "evil.json"]),
        &["\\u{1b}]0;PWNED\\u{7}"],
    );
    assert!(
        !line.contains('\u{1b}') && !line.contains('\u{7}'),
        "{line:?}"
    );
}

/// `diff` is under the memory budget like every other command: two 8000^2 images (5.5 GB
/// to compare, a SIGSEGV under a 4 GB limit before) are refused from their headers, at once,
/// with diff's "cannot compare" status.
#[test]
fn diff_of_images_past_the_budget_is_refused_from_their_headers() {
    let dir = common::scratch("hostile-diff-memory");
    for name in ["a.png", "b.png"] {
        image::GrayImage::new(8000, 8000)
            .save(dir.join(name))
            .unwrap();
    }
    let out = run_in(&dir, &["diff", "a.png", "b.png"], 4 << 20);
    assert!(
        out.code == Some(2)
            && out.stderr.contains("8000x8000")
            && out.stderr.contains("memory")
            && out.elapsed < Duration::from_secs(3),
        "exit {:?} after {:?}: {}",
        out.code,
        out.elapsed,
        out.stderr
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A replaced output keeps the replaced file's mode (a private 0600 render stays private),
/// and `diff --heatmap` refuses to write over one of the images it compares.
#[cfg(unix)]
#[test]
fn outputs_keep_their_mode_and_never_replace_an_input() {
    use std::os::unix::fs::PermissionsExt;
    let dir = common::scratch("hostile-modes");
    write(&dir, "ico.obj", common::icosphere_obj(1.0, 0.0));
    let render = render_args("ico.obj", "a.png", &[]);
    assert_image(&dir, &render, "a.png");
    let private = std::fs::Permissions::from_mode(0o600);
    std::fs::set_permissions(dir.join("a.png"), private).unwrap();
    assert_image(&dir, &render, "a.png");
    let mode = std::fs::metadata(dir.join("a.png"))
        .unwrap()
        .permissions()
        .mode();
    assert_eq!(
        mode & 0o777,
        0o600,
        "the render's mode became {:o}",
        mode & 0o777
    );
    let before = std::fs::read(dir.join("a.png")).unwrap();
    let out = run(&dir, &["diff", "a.png", "a.png", "--heatmap", "./a.png"]);
    assert!(
        out.code == Some(2) && out.stderr.contains("one of the compared images"),
        "exit {:?}: {}",
        out.code,
        out.stderr
    );
    assert_eq!(
        std::fs::read(dir.join("a.png")).unwrap(),
        before,
        "the reference changed"
    );
}

#[test]
fn diff_tells_differs_from_cannot_compare_and_seeds_apart() {
    let dir = common::scratch("hostile-diff");
    write(&dir, "ico.obj", common::icosphere_obj(1.0, 0.0));
    for (seed, name) in [("1", "a.png"), ("2", "b.png")] {
        assert_image(&dir, &render_args("ico.obj", name, &["--seed", seed]), name);
    }
    image::RgbImage::from_pixel(32, 32, image::Rgb([0; 3]))
        .save(dir.join("black.png"))
        .unwrap();
    image::RgbImage::from_pixel(32, 32, image::Rgb([255; 3]))
        .save(dir.join("white.png"))
        .unwrap();
    assert_eq!(run(&dir, &["diff", "a.png", "a.png"]).code, Some(0));
    assert_eq!(
        run(&dir, &["diff", "a.png", "b.png"]).code,
        Some(1),
        "two seeds pass"
    );
    assert_eq!(run(&dir, &["diff", "black.png", "white.png"]).code, Some(1));
    assert_eq!(run(&dir, &["diff", "a.png", "missing.png"]).code, Some(2));
    assert_eq!(
        run(&dir, &["diff", "a.png", "black.png"]).code,
        Some(2),
        "sizes differ"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_interrupted_render_leaves_nothing_behind() {
    let dir = common::scratch("hostile-interrupt");
    write(&dir, "ico.obj", common::icosphere_obj(1.0, 0.0));
    // Interrupted at different moments of a render and its PNG write (SIGINT and SIGTERM).
    for (k, signal) in [(0u64, "INT"), (1, "TERM"), (2, "INT"), (3, "TERM")] {
        let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
        let before = files(&dir);
        let mut child = Command::new(env!("CARGO_BIN_EXE_gabornorm"))
            // 3x3 samples a pixel: several seconds, so that every signal lands mid-render or
            // mid-write.
            .args(["render", "ico.obj", "-o", "big.png", "--size", "1500"])
            .args(["--supersampling", "3"])
            .args(["--backend", "cpu"])
            .current_dir(&dir)
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(300 + 400 * k));
        let pid = child.id().to_string();
        Command::new("kill")
            .args([&format!("-{signal}"), &pid])
            .status()
            .unwrap();
        let status = child.wait().unwrap();
        let after = files(&dir);
        let added: Vec<_> = after.difference(&before).collect();
        // A signal after the rename that publishes the PNG may still end the process with
        // 130/143; what must never be left is a partial file (or a temporary one).
        let complete = || {
            image::open(dir.join("big.png")).is_ok_and(|i| i.width() == 1500 && i.height() == 1500)
        };
        assert!(
            added.is_empty() || (added == ["big.png"] && complete()),
            "SIGINT after {k}: exit {status}, left {added:?}"
        );
        let _ = std::fs::remove_file(dir.join("big.png"));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The default backend on a headless machine (no `XDG_RUNTIME_DIR`, no Wayland): the run
/// decides from the adapter's description, renders, and prints no Wayland probing lines.
#[test]
fn the_default_backend_is_quiet_on_a_headless_machine() {
    let dir = common::scratch("hostile-headless");
    write(&dir, "ico.obj", common::icosphere_obj(1.0, 0.0));
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v {MEMORY_LIMIT_KIB} && exec \"$0\" \"$@\""
        ))
        .arg(env!("CARGO_BIN_EXE_gabornorm"))
        .args(["render", "ico.obj", "-o", "auto.png", "--size", "96"])
        .current_dir(&dir)
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("XDG_RUNTIME_DIR"), "{stderr}");
    assert!(dir.join("auto.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 24, group 4: a 5 MB GLB of 10^5 nodes sharing one quad bakes under the 2 GiB limit
/// in seconds (89 s, 2.96 GB and 275 MB before: one pass over the parts was quadratic, and
/// the parameters were repeated per mesh); an atlas of 256^2 for its 10^5 pieces is refused
/// at once with the side that fits; and past the memory budget (set low) the bake is
/// refused on its estimate, before any work, with nothing written.
#[test]
fn a_bake_of_many_instances_is_estimated_first_and_writes_the_look_once() {
    let dir = common::scratch("hostile-instances");
    let (json, bin) = common::instanced_quads(100_000);
    write(&dir, "many.glb", common::glb(&json, &bin));
    let out = run(&dir, &["bake", "many.glb", "-o", "many_baked.glb"]);
    let size = std::fs::metadata(dir.join("many_baked.glb")).map_or(0, |m| m.len());
    println!(
        "10^5 instances: exit {:?} in {:?}, {size} bytes",
        out.code, out.elapsed
    );
    assert!(out.code == Some(0), "exit {:?}: {}", out.code, out.stderr);
    assert!(size < 130 << 20, "{size} bytes");
    std::fs::remove_file(dir.join("many_baked.glb")).unwrap();
    let atlas = assert_error(
        &dir,
        &["bake", "many.glb", "-o", "x.glb", "--texture", "256"],
        &["100000 unconnected pieces", "--texture 4096"],
    );
    println!("{atlas}");
    let before = files(&dir);
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let start = Instant::now();
    let refused = Command::new(env!("CARGO_BIN_EXE_gabornorm"))
        .args(["bake", "many.glb", "-o", "x.glb"])
        .env(gabornorm::budget::BUDGET_VAR, "300M")
        .current_dir(&dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&refused.stderr);
    println!("{stderr}");
    assert!(
        refused.status.code() == Some(1)
            && stderr.contains("the baked file")
            && stderr.contains(gabornorm::budget::BUDGET_VAR)
            && start.elapsed() < Duration::from_secs(5),
        "exit {:?} after {:?}: {stderr}",
        refused.status.code(),
        start.elapsed()
    );
    assert_eq!(files(&dir), before, "nothing written");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 24, group 12: a preset is a shared file, so the files it names resolve in its own
/// folder under the `--external-files` policy, as a glTF file's URIs do. By default: a
/// relative path inside the preset's folder works from any current folder; `..`, an
/// absolute path and a link out of the folder are refused in one line naming the key, for
/// each key that takes a file (PSD image, LUT strip, the four maps), before any work;
/// `--external-files anywhere` reads them, and `none` refuses even the ones inside.
#[cfg(unix)]
#[test]
fn a_presets_files_stay_inside_its_folder() {
    let dir = common::scratch("hostile-preset-paths");
    let presets = dir.join("presets");
    std::fs::create_dir_all(&presets).unwrap();
    write(&dir, "ico.obj", common::icosphere_obj(1.0, 0.0));
    let secret = image::GrayImage::from_fn(16, 16, |x, y| image::Luma([((x * y) % 256) as u8]));
    secret.save(dir.join("secret.png")).unwrap();
    secret.save(presets.join("mine.png")).unwrap();
    std::os::unix::fs::symlink(dir.join("secret.png"), presets.join("link.png")).unwrap();
    let absolute = dir.join("secret.png").display().to_string();
    let work = dir.join("elsewhere");
    std::fs::create_dir_all(&work).unwrap();
    let mesh = dir.join("ico.obj").display().to_string();
    for key in [
        "psd",
        "lut",
        "contrast-map",
        "orientation-map",
        "frequency-map",
        "dominance-map",
    ] {
        for (value, why) in [
            ("../secret.png", "only relative paths inside the folder"),
            (absolute.as_str(), "only relative paths inside the folder"),
            ("link.png", "resolves outside the folder"),
        ] {
            let preset = presets.join(format!("{key}.json"));
            std::fs::write(&preset, serde_json::json!({ key: value }).to_string()).unwrap();
            let preset = preset.display().to_string();
            let line = assert_error(
                &work,
                &[
                    "render", &mesh, "-o", "x.png", "--preset", &preset, "--size", "32",
                ],
                &[&format!("'{key}'"), why, "--external-files"],
            );
            if key == "psd" && value == "link.png" {
                println!("{line}");
            }
        }
    }
    // Inside the folder: read from another current folder.
    std::fs::write(
        presets.join("inside.json"),
        r#"{"psd": "mine.png", "lut": "mine.png"}"#,
    )
    .unwrap();
    let inside = presets.join("inside.json").display().to_string();
    let args = [
        "render",
        &mesh,
        "-o",
        "in.png",
        "--preset",
        &inside,
        "--size",
        "32",
        "--backend",
        "cpu",
    ];
    assert_image(&work, &args, "in.png");
    let mut refused = args.to_vec();
    refused.extend(["--external-files", "none"]);
    assert_error(&work, &refused, &["is refused", "not allowed"]);
    std::fs::write(
        presets.join("outside.json"),
        serde_json::json!({ "psd": "../secret.png" }).to_string(),
    )
    .unwrap();
    let outside = presets.join("outside.json").display().to_string();
    assert_image(
        &work,
        &[
            "render",
            &mesh,
            "-o",
            "out.png",
            "--preset",
            &outside,
            "--size",
            "32",
            "--backend",
            "cpu",
            "--external-files",
            "anywhere",
        ],
        "out.png",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 24, group 11: four octaves on an icosphere at 64^2 took 68 s and 1.0 GB: the
/// fourth octave's own window (`L / 8`) needs 64 times the first's samples, for 1.2 % of
/// the energy. Layers below 5 % of the energy now take the finest window of those above
/// (`layers::window_ratios`): the work is 1 + 4 + 4 + 4 first-layer windows (the second
/// octave's `L / 2` needs 4 times the samples), 15 times one layer measured: about 5 s
/// here, so this row has three times the table's time limit (a loaded CI machine ran it past
/// 10 s), still well under what the unbounded windows took.
#[test]
fn four_octaves_are_bounded_by_their_energy_shares() {
    let dir = common::scratch("hostile-octaves");
    write(&dir, "ico.obj", common::icosphere_obj(1.0, 0.0));
    let one = run(&dir, &render_args("ico.obj", "one.png", &["--size", "64"]));
    let four = run_to(
        &dir,
        &render_args(
            "ico.obj",
            "four.png",
            &["--size", "64", "--layers", "octaves:4"],
        ),
        MEMORY_LIMIT_KIB,
        Stdio::null(),
        3 * TIME_LIMIT,
    );
    println!(
        "one layer {:?}, four octaves {:?}",
        one.elapsed, four.elapsed
    );
    assert!(
        one.code == Some(0) && four.code == Some(0),
        "{}{}",
        one.stderr,
        four.stderr
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A quad (`common::instanced_quads(1)`) with a float vertex attribute `_X` of `components`
/// per vertex, every component `value` at even vertices and `-value` at odd ones.
fn quad_with_attribute(value: f32, components: usize) -> Vec<u8> {
    let (mut json, mut bin) = common::instanced_quads(1);
    let offset = bin.len();
    for v in 0..4 {
        for _ in 0..components {
            bin.extend((if v % 2 == 0 { value } else { -value }).to_le_bytes());
        }
    }
    json["buffers"][0]["byteLength"] = bin.len().into();
    json["bufferViews"].as_array_mut().unwrap().push(
        serde_json::json!({ "buffer": 0, "byteOffset": offset, "byteLength": bin.len() - offset }),
    );
    let kind = ["SCALAR", "VEC2", "VEC3"][components - 1];
    json["accessors"].as_array_mut().unwrap().push(
        serde_json::json!({ "bufferView": 3, "componentType": 5126, "count": 4, "type": kind }),
    );
    json["meshes"][0]["primitives"][0]["attributes"]["_X"] = 3.into();
    common::glb(&json, &bin)
}

/// Issue 24, group 10: what was misleading or silent. Attribute values of ±3e38 are finite
/// and render (they were called "non-finite": subdivision's midpoints overflowed); a
/// direction attribute that is zero everywhere is refused, saying it gives no direction;
/// `--frequency-range` without a frequency map warns; a preset that gives a key twice is
/// refused naming it; and `diff` of an opaque image against the same colours fully
/// transparent reports that they differ (exit 1), naming alpha.
#[test]
fn what_was_misleading_or_silent_says_so() {
    let dir = common::scratch("hostile-messages");
    write(&dir, "huge.glb", quad_with_attribute(3e38, 1));
    write(&dir, "huge3.glb", quad_with_attribute(3e38, 3));
    write(&dir, "zero.glb", quad_with_attribute(0.0, 3));
    for (mesh, map) in [
        ("huge.glb", "--contrast-map=attribute:_X"),
        ("huge3.glb", "--contrast-map=attribute:_X"),
        ("huge.glb", "--frequency-map=attribute:_X"),
        ("huge3.glb", "--orientation-map=direction:_X"),
    ] {
        assert_image(
            &dir,
            &render_args(mesh, "huge.png", &[map, "--psd", "hexa"]),
            "huge.png",
        );
    }
    assert_error(
        &dir,
        &render_args(
            "zero.glb",
            "x.png",
            &["--psd", "hexa", "--orientation-map", "direction:_X"],
        ),
        &["_X", "gives no direction"],
    );
    write(&dir, "ico.obj", common::icosphere_obj(1.0, 0.0));
    let out = run(
        &dir,
        &render_args("ico.obj", "r.png", &["--frequency-range", "1:3"]),
    );
    assert!(
        out.code == Some(0) && out.stderr.contains("has no effect without --frequency-map"),
        "exit {:?}: {}",
        out.code,
        out.stderr
    );
    write(
        &dir,
        "twice.json",
        r#"{"seed": 1, "psd": "hexa", "seed": 2}"#,
    );
    assert_error(
        &dir,
        &render_args("ico.obj", "x.png", &["--preset", "twice.json"]),
        &["twice.json", "'seed' is given twice"],
    );
    let opaque = image::RgbaImage::from_pixel(8, 8, image::Rgba([10, 20, 30, 255]));
    let clear = image::RgbaImage::from_pixel(8, 8, image::Rgba([10, 20, 30, 0]));
    opaque.save(dir.join("opaque.png")).unwrap();
    clear.save(dir.join("clear.png")).unwrap();
    let out = run(&dir, &["diff", "opaque.png", "clear.png"]);
    assert!(
        out.code == Some(1) && out.stderr.contains("alpha differs"),
        "exit {:?}: {}",
        out.code,
        out.stderr
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 24, groups 5 and 6, under the limits (`app/tests/bake.rs` runs the Khronos
/// validator on the same kinds of input): an image that is an HTML page, a texture naming a
/// missing image and a zero quaternion bake with a warning each, exit 0, and the file holds
/// no image of the HTML bytes (the emissive map reads a grey texel instead); re-baking a
/// baked file three times keeps its size and its two images (that texel and the baked
/// texture).
#[test]
fn invalid_parts_are_repaired_and_rebakes_replace() {
    let dir = common::scratch("hostile-bake-parts");
    let input = common::textured_quad(b"<html>not an image</html>", "text/html", |j| {
        j["textures"] = serde_json::json!([{ "source": 0 }, { "source": 3 }]);
        j["materials"][0]["occlusionTexture"] = serde_json::json!({ "index": 1 });
        j["nodes"][0]["rotation"] = serde_json::json!([0.0, 0.0, 0.0, 0.0]);
    });
    write(&dir, "bad.glb", input);
    let out = run(
        &dir,
        &["bake", "bad.glb", "-o", "baked0.glb", "--texture", "64"],
    );
    assert!(out.code == Some(0), "exit {:?}: {}", out.code, out.stderr);
    for warning in [
        "grey texel",
        "names no image that exists",
        "has no direction",
    ] {
        assert!(
            out.stderr.contains(warning),
            "no '{warning}' in {}",
            out.stderr
        );
    }
    let mut sizes = Vec::new();
    for k in 0..4 {
        let (input, output) = (format!("baked{k}.glb"), format!("baked{}.glb", k + 1));
        let out = run(&dir, &["bake", &input, "-o", &output, "--texture", "64"]);
        assert!(out.code == Some(0), "exit {:?}: {}", out.code, out.stderr);
        let bytes = std::fs::read(dir.join(&output)).unwrap();
        assert!(
            !String::from_utf8_lossy(&bytes).contains("<html>"),
            "{output}"
        );
        let json = common::glb_json(&bytes);
        assert_eq!(json["images"].as_array().map(Vec::len), Some(2), "{output}");
        assert!(json["nodes"][0].get("rotation").is_none(), "{output}");
        sizes.push(bytes.len());
    }
    println!("re-baked sizes: {sizes:?}");
    assert!(sizes.windows(2).all(|w| w[0] == w[1]), "{sizes:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
