//! Progress display for long runs: "point k of N" with elapsed time and ETA on a terminal
//! (stderr), nothing at all when stderr is a pipe or a file.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;

/// A counter over `len` items labelled `what` (e.g. "study point"); hidden off a terminal.
pub struct Counter {
    /// The indicatif bar (hidden when stderr is not a terminal).
    pub bar: ProgressBar,
}

impl Counter {
    /// A counter over `len` items labelled `what`.
    pub fn new(len: usize, what: &str) -> Counter {
        if !std::io::stderr().is_terminal() {
            return Counter {
                bar: ProgressBar::hidden(),
            };
        }
        let bar = ProgressBar::new(len as u64);
        if let Ok(style) = ProgressStyle::with_template(
            "{msg} {pos} of {len} [{elapsed_precise}, ETA {eta_precise}] {wide_bar}",
        ) {
            bar.set_style(style);
        }
        bar.set_message(what.to_string());
        bar.enable_steady_tick(std::time::Duration::from_millis(500));
        Counter { bar }
    }

    /// One item done (callable from any thread).
    pub fn inc(&self) {
        self.bar.inc(1);
    }
}

impl Drop for Counter {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}
