//! What the per-vertex contrast costs as the tessellation grows: the demo boot
//! (`meshes/boot.obj`, 23 k vertices) subdivided to about 100 k and 1 M vertices, each
//! rendered at 256^2 on the CPU by the `gabornorm` binary (OBJ load, subdivision check,
//! surface window, contrast, render, PNG: what a user runs), timed, with its peak resident
//! memory (`VmHWM` of `/proc/PID/status`, read until the process exits); then the 1 M mesh
//! against the stationarity scale L, and the same scan as a GLB.
//!
//! Run: `cargo bench --bench tessellation`. `GABORNORM_BENCH_BASELINE=/path/to/gabornorm`
//! runs an other build of the binary on the same meshes in the same run (the README's
//! before/after). Wall-clock times on a shared machine: compare within one run.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use gabornorm::mesh::{Mesh, generate};
use glam::Vec3;

/// The boot subdivided until it has about `vertices` vertices (edges split at a length
/// found by bisection on the subdivision estimate), written once as OBJ.
fn subdivided_boot(dir: &Path, boot: &Mesh, vertices: usize) -> PathBuf {
    let path = dir.join(format!("boot_{}k.obj", vertices / 1000));
    if path.exists() {
        return path;
    }
    // Bisection on the subdivision's estimate (an upper bound), then corrected on the
    // measured count: the vertices grow as 1 / edge^2.
    let target_triangles = 2.0 * vertices as f64;
    let (mut lo, mut hi) = (1e-6f32, boot.max_edge_length());
    for _ in 0..40 {
        let mid = (lo * hi).sqrt();
        if boot.estimate_subdivided_triangles(mid) > target_triangles {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let mut edge = hi;
    let mut mesh = boot.clone();
    for _ in 0..4 {
        mesh = boot.clone();
        mesh.subdivide_to_max_edge(edge).unwrap();
        let ratio = mesh.positions.len() as f32 / vertices as f32;
        if (0.95..1.05).contains(&ratio) {
            break;
        }
        edge *= ratio.sqrt();
    }
    generate::write_obj(&mesh, &path).unwrap();
    eprintln!(
        "wrote {} ({} vertices, {} triangles)",
        path.display(),
        mesh.positions.len(),
        mesh.triangles.len()
    );
    path
}

/// The mesh at `obj` written once more as a GLB (positions, normals, UVs, indices: the same
/// scan in glTF's binary form), next to it.
fn glb_copy(obj: &Path) -> PathBuf {
    let path = obj.with_extension("glb");
    if path.exists() {
        return path;
    }
    let mesh = Mesh::load(obj).unwrap();
    let mut glb = gabornorm::bake::glb::GlbBuilder::default();
    let flat = |v: &[Vec3]| v.iter().flat_map(|p| p.to_array()).collect::<Vec<f32>>();
    let position = glb.floats(&flat(&mesh.positions), 3, true);
    let normal = glb.floats(&flat(&mesh.normals), 3, false);
    let mut attributes = serde_json::json!({ "POSITION": position, "NORMAL": normal });
    if let Some(uvs) = &mesh.uvs {
        // glTF's v runs down the image, the crate's up.
        let uvs: Vec<f32> = uvs.iter().flat_map(|t| [t.x, 1.0 - t.y]).collect();
        attributes["TEXCOORD_0"] = glb.floats(&uvs, 2, false).into();
    }
    let indices = glb.indices(&mesh.triangles);
    let document = serde_json::json!({
        "asset": { "version": "2.0" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0, "translation": mesh.origin.to_array() }],
        "meshes": [{ "primitives": [{ "attributes": attributes, "indices": indices }] }],
    });
    std::fs::write(&path, glb.finish(document).unwrap()).unwrap();
    eprintln!("wrote {}", path.display());
    path
}

struct Measured {
    seconds: f64,
    peak_mib: f64,
    ok: bool,
}

/// Runs `binary render MESH ...` and measures it.
fn measure(binary: &Path, mesh: &Path, stationarity: f32, out: &Path) -> Measured {
    let start = Instant::now();
    let mut child = Command::new(binary)
        .arg("render")
        .arg(mesh)
        .arg("-o")
        .arg(out)
        .args(["--size", "256", "--backend", "cpu", "-L"])
        .arg(stationarity.to_string())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("the binary runs");
    let status_file = format!("/proc/{}/status", child.id());
    let mut peak_kib = 0u64;
    let status = loop {
        if let Ok(text) = std::fs::read_to_string(&status_file)
            && let Some(line) = text.lines().find(|l| l.starts_with("VmHWM:"))
            && let Some(kib) = line.split_whitespace().nth(1).and_then(|v| v.parse().ok())
        {
            peak_kib = peak_kib.max(kib);
        }
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Measured {
        seconds: start.elapsed().as_secs_f64(),
        peak_mib: peak_kib as f64 / 1024.0,
        ok: status.success(),
    }
}

fn main() {
    // `cargo bench` passes `--bench`; a filter argument is not supported here.
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    let dir = root.join("target/bench-meshes");
    std::fs::create_dir_all(&dir).unwrap();
    let boot = Mesh::load(&root.join("meshes/boot.obj")).unwrap();
    let meshes = [
        ("23 k (boot.obj)", root.join("meshes/boot.obj")),
        ("100 k", subdivided_boot(&dir, &boot, 100_000)),
        ("1 M", subdivided_boot(&dir, &boot, 1_000_000)),
    ];
    let scan_glb = glb_copy(&meshes[2].1);
    let mut binaries = vec![("this build", PathBuf::from(env!("CARGO_BIN_EXE_gabornorm")))];
    if let Some(baseline) = std::env::var_os("GABORNORM_BENCH_BASELINE") {
        binaries.push(("baseline", PathBuf::from(baseline)));
    }
    let out = dir.join("render.png");
    let default_l = gabornorm::defaults::STATIONARITY_WAVELENGTHS;
    println!("binary      | mesh            | L (wavelengths) | time (s) | peak RSS (MiB)");
    let row = |who: &str, name: &str, l: f32, m: &Measured| {
        println!(
            "{who:<11} | {name:<15} | {l:>15} | {:>8.2} | {:>10.0}{}",
            m.seconds,
            m.peak_mib,
            if m.ok { "" } else { "  (failed)" }
        );
    };
    for (who, binary) in &binaries {
        for (name, mesh) in &meshes {
            row(
                who,
                name,
                default_l,
                &measure(binary, mesh, default_l, &out),
            );
        }
        let (name, mesh) = &meshes[2];
        for l in [1.0, 4.0, 8.0] {
            row(who, name, l, &measure(binary, mesh, l, &out));
        }
        let glb = measure(binary, &scan_glb, default_l, &out);
        row(who, "1 M (GLB)", default_l, &glb);
    }
    let _ = std::fs::remove_file(out);
}
