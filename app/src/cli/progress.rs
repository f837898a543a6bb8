//! The command line's [`Progress`]: one indicatif bar per stage on stderr (hidden when
//! stderr is not a terminal).

use std::sync::Mutex;

use gabornorm::progress::Progress;
use indicatif::{ProgressBar, ProgressStyle};

/// Draws each stage the library reports as a progress bar.
#[derive(Default)]
pub struct Bars {
    current: Mutex<Option<ProgressBar>>,
}

impl Bars {
    pub fn new() -> Bars {
        Bars::default()
    }

    fn with_bar(&self, f: impl FnOnce(&mut Option<ProgressBar>)) {
        f(&mut self.current.lock().unwrap_or_else(|e| e.into_inner()));
    }
}

impl Progress for Bars {
    fn begin(&self, stage: &str, total: u64) {
        let bar = ProgressBar::new(total);
        let template =
            format!("{stage:>12} [{{bar:40}}] {{pos}}/{{len}} ({{elapsed}}, eta {{eta}})");
        if let Ok(style) = ProgressStyle::with_template(&template) {
            bar.set_style(style.progress_chars("=> "));
        }
        self.with_bar(|current| {
            if let Some(previous) = current.replace(bar) {
                previous.finish_and_clear();
            }
        });
    }

    fn advance(&self, done: u64) {
        self.with_bar(|current| {
            if let Some(bar) = current {
                bar.inc(done);
            }
        });
    }

    fn end(&self) {
        self.with_bar(|current| {
            if let Some(bar) = current.take() {
                bar.finish_and_clear();
            }
        });
    }
}
