//! The `gabornorm` command: see `gabornorm --help`. The process entry (signals, logging,
//! exit codes); the commands live in the package's library (`src/cli/`).

use gabornorm_cli::stdout::escape_controls;
use gabornorm_cli::{cli, temp_files};

/// Mesa's Vulkan and EGL drivers probe for a Wayland compositor when an adapter is
/// enumerated; without `XDG_RUNTIME_DIR` libwayland prints an `error:` line for each probe,
/// which on a headless machine is noise, not an error. Pointing it at the temporary folder
/// (where no compositor's socket is) keeps the probe and silences the line; a session with
/// Wayland has both variables set and is left alone.
fn quiet_headless_wayland() {
    let has = |name: &str| std::env::var_os(name).is_some_and(|v| !v.is_empty());
    if !has("XDG_RUNTIME_DIR") && !has("WAYLAND_DISPLAY") {
        // SAFETY: called first thing in `main`, before any other thread exists.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir()) };
    }
}

fn main() {
    quiet_headless_wayland();
    // SIGINT and SIGTERM: remove the temporary files of the writes in progress (their
    // outputs never appear half-written), then exit as an interrupted process does.
    let _ = ctrlc::set_handler(|| {
        temp_files::remove_all();
        std::process::exit(130);
    });
    let cli = match cli::parse() {
        Ok(cli) => cli,
        Err(error) => {
            eprintln!("gabornorm: {}", escape_controls(&error.to_string()));
            std::process::exit(1);
        }
    };
    let level = match cli.verbose {
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    // Log lines quote file contents too: escaped like the errors.
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(level))
        .format(|buf, record| {
            use std::io::Write;
            writeln!(
                buf,
                "[{:<5} {}] {}",
                record.level(),
                record.target(),
                escape_controls(&record.args().to_string())
            )
        })
        .init();
    // `diff` tells "differs" (1) from "cannot compare" (2); every other failure is 1.
    let cannot_compare = if matches!(cli.command, cli::Command::Diff(_)) {
        2
    } else {
        1
    };
    for output in cli.command.outputs() {
        temp_files::watch(&output);
    }
    match cli::run(cli) {
        Ok(true) => {}
        Ok(false) => std::process::exit(1),
        Err(error) => {
            eprintln!(
                "gabornorm: {}",
                escape_controls(&error.describe(cli::remedy))
            );
            std::process::exit(cannot_compare);
        }
    }
}
