//! Frame time of the viewer loop (`gabornorm view` in its scripted mode, each frame waited
//! for on the GPU): the demo boot at 1024 x 1024, one sample per pixel, raw, real time
//! (one contrast pass every frame: compute passes over the window's nodes, and in the
//! vertex stage with every vertex gathering) and progressive (one refinement pass per frame:
//! while refining, and once converged), each with and without the UI. Prints the median frame time of each and the ratios the README
//! quotes (UI overhead, real time over raw).
//!
//! Run: `cargo bench --bench viewer` (needs `Xvfb`; `GABORNORM_BENCH_SIZE` and
//! `GABORNORM_BENCH_FRAMES` change the size and the frame count). On lavapipe the absolute
//! times say little: compare within one run.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

fn start_xvfb() -> String {
    let mut child = Command::new("timeout")
        .args([
            "3600",
            "Xvfb",
            "-displayfd",
            "1",
            "-screen",
            "0",
            "2048x2048x24",
        ])
        .args(["-nolisten", "tcp"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("Xvfb starts (apt-get install xvfb)");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    std::mem::forget(child);
    format!(":{}", line.trim())
}

/// The median frame time in ms of one scripted run.
fn median_ms(display: &str, size: u32, frames: u32, extra: &[&str]) -> f64 {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let out = Command::new(env!("CARGO_BIN_EXE_gabornorm"))
        .args(["view", &format!("{root}/meshes/boot.obj")])
        .args(["--psd", "hexa", "--lut", "boot", "--supersampling", "1"])
        .args(["--size", &size.to_string(), "--frames", &frames.to_string()])
        .args(extra)
        .env("DISPLAY", display)
        .output()
        .expect("the gabornorm binary runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = stdout
        .lines()
        .find(|l| l.starts_with("frames:"))
        .expect("a frames line");
    println!("    {}", line);
    line.split("median ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|ms| ms.parse().ok())
        .expect("a median")
}

fn main() {
    let env = |name: &str, default: u32| {
        std::env::var(name)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let size = env("GABORNORM_BENCH_SIZE", 1024);
    let frames = env("GABORNORM_BENCH_FRAMES", 8);
    let display = start_xvfb();
    // Refining: 16 passes, one per frame, so that every frame of the run takes a pass (the
    // first the energies and the first gather, the others a ratio and a gather).
    let modes: [(&str, &[&str]); 5] = [
        ("raw", &["--normalize", "none", "--iterations", "1"]),
        ("real time (compute)", &["--iterations", "1"]),
        (
            "real time (vertex stage)",
            &["--iterations", "1", "--vertex-stage"],
        ),
        ("progressive, refining (16 passes)", &["--iterations", "16"]),
        ("progressive, converged (3 passes)", &["--iterations", "3"]),
    ];
    let mut rows = Vec::new();
    for (name, args) in modes {
        let mut times = [0.0; 2];
        for (i, ui) in [false, true].into_iter().enumerate() {
            println!("{name}, UI {}:", if ui { "on" } else { "off" });
            let mut all: Vec<&str> = args.to_vec();
            if !ui {
                all.push("--no-ui");
            }
            times[i] = median_ms(&display, size, frames, &all);
        }
        rows.push((name, times));
    }
    let raw = rows[0].1[0];
    println!("\nboot at {size}x{size}, median of {frames} frames (ms):");
    println!("| mode | no UI | UI | UI overhead | / raw (no UI) |");
    println!("|---|---|---|---|---|");
    for (name, [bare, ui]) in &rows {
        println!(
            "| {name} | {bare:.1} | {ui:.1} | {:+.1} % | {:.2}x |",
            100.0 * (ui / bare - 1.0),
            bare / raw
        );
    }
}
