//! The command's reports on standard output ([`say!`](crate::say)), written so that a
//! closed or full stdout never panics (`println!` does): when the reader of a pipe has left
//! (`gabornorm render ... | head -0`), the rest of the reports are dropped quietly, as `cat`
//! stops; any other failure (`> /dev/full`) is said once on stderr. Neither changes the
//! outcome: the files are written, atomically as always, and the exit code is the work's.

use std::io::{ErrorKind, Write};
use std::sync::atomic::{AtomicBool, Ordering};

/// Set once stdout has failed: nothing more is written to it.
static CLOSED: AtomicBool = AtomicBool::new(false);

/// Writes one report line (what [`say!`](crate::say) expands to).
pub fn line(args: std::fmt::Arguments<'_>) {
    if CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let mut out = std::io::stdout().lock();
    let written = out
        .write_fmt(args)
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
