//! Helpers shared by the application's integration tests: the library tests' helpers
//! (`tests/common/`) and a runner of the `gabornorm` binary this package builds.

#![allow(dead_code)]

#[path = "../../../tests/common/mod.rs"]
mod shared;

pub use shared::*;

/// Runs the `gabornorm` binary with `args`; returns its exit status, stdout and stderr.
pub fn gabornorm<S: AsRef<std::ffi::OsStr>>(
    args: &[S],
) -> (std::process::ExitStatus, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gabornorm"))
        .args(args)
        .output()
        .expect("the gabornorm binary runs");
    (
        out.status,
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
