//! Progress reporting for long work (per-vertex contrast, CPU renders, the figures): the
//! library calls a [`Progress`] it is given and draws nothing itself. The command line
//! passes one that draws indicatif bars; [`NoProgress`] ignores everything.

/// Receives the progress of long-running library calls. Called from worker threads, so it
/// must be `Sync`; every method has a no-op default.
pub trait Progress: Sync {
    /// A stage named `stage` begins, with `total` units of work.
    fn begin(&self, stage: &str, total: u64) {
        let _ = (stage, total);
    }
    /// `done` more units of the current stage are finished.
    fn advance(&self, done: u64) {
        let _ = done;
    }
    /// The current stage is finished.
    fn end(&self) {}
}

/// Ignores all progress.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoProgress;

impl Progress for NoProgress {}
