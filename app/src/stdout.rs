//! The command's reports on standard output ([`say!`](crate::say)), written so that a
//! closed or full stdout never panics (`println!` does): when the reader of a pipe has left
//! (`gabornorm render ... | head -0`), the rest of the reports are dropped quietly, as `cat`
//! stops; any other failure (`> /dev/full`) is said once on stderr. Neither changes the
//! outcome: the files are written, atomically as always, and the exit code is the work's.
//! Control characters in the reports, the errors and the log lines are escaped
//! ([`escape_controls`]).

use std::io::{ErrorKind, Write};
use std::sync::atomic::{AtomicBool, Ordering};

/// `text` with its control characters escaped (`\u{1b}`, `\n`): messages quote names from
/// files (a preset's LUT, a glTF attribute), and an escape sequence in one must not reach
/// the terminal as is.
pub fn escape_controls(text: &str) -> String {
    text.chars()
        .map(|c| match c.is_control() {
            true => c.escape_debug().to_string(),
            false => c.to_string(),
        })
        .collect()
}

/// Set once stdout has failed: nothing more is written to it.
static CLOSED: AtomicBool = AtomicBool::new(false);

/// Writes one report line (what [`say!`](crate::say) expands to).
pub fn line(args: std::fmt::Arguments<'_>) {
    if CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let text = escape_controls(&args.to_string());
    let mut out = std::io::stdout().lock();
    let written = out
        .write_all(text.as_bytes())
        .and_then(|()| out.write_all(b"\n"))
        .and_then(|()| out.flush());
    if let Err(e) = written {
        CLOSED.store(true, Ordering::Relaxed);
        if e.kind() != ErrorKind::BrokenPipe {
            let _ = writeln!(
                std::io::stderr(),
                "gabornorm: cannot write to standard output: {e} (the reports are dropped)"
            );
        }
    }
}
