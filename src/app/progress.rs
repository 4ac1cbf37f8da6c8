//! Progress on stderr: an indicatif bar when stderr is a terminal, plain lines at most every few
//! seconds otherwise (CI logs), nothing with `--quiet`.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

/// Plain progress lines are printed at most this often.
pub const LINE_INTERVAL: Duration = Duration::from_secs(5);

/// Where progress goes.
pub enum Reporter {
    /// An indicatif bar (stderr is a terminal).
    Bar(ProgressBar),
    /// Plain lines, at most every [`LINE_INTERVAL`].
    Lines {
        /// Tasks in all.
        total: u64,
        /// When the work started.
        start: Instant,
        /// When the last line was printed.
        last: Instant,
    },
    /// Nothing (`--quiet`).
    Quiet,
}

impl Reporter {
    /// A reporter for `total` tasks, of which `already` are done (resumed).
    pub fn new(total: u64, already: u64, quiet: bool) -> Self {
        if quiet {
            return Self::Quiet;
        }
        if std::io::stderr().is_terminal() {
            let bar = ProgressBar::new(total);
            bar.set_style(
                ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} tasks  {per_sec}  ETA {eta}",
                )
                .expect("valid template"),
            );
            bar.set_position(already);
            Self::Bar(bar)
        } else {
            let now = Instant::now();
            Self::Lines {
                total,
                start: now,
                last: now,
            }
        }
    }

    /// Report `done` tasks of the total.
    pub fn update(&mut self, done: u64) {
        match self {
            Self::Bar(bar) => bar.set_position(done),
            Self::Lines { total, start, last } => {
                if last.elapsed() >= LINE_INTERVAL {
                    *last = Instant::now();
                    let t = start.elapsed().as_secs_f64();
                    eprintln!(
                        "fogcal: {done}/{total} tasks ({:.0} %), {t:.0} s",
                        100.0 * done as f64 / (*total).max(1) as f64
                    );
                }
            }
            Self::Quiet => {}
        }
    }

    /// Remove the bar.
    pub fn finish(&mut self) {
        if let Self::Bar(bar) = self {
            bar.finish_and_clear();
        }
    }

    /// Print a message without tearing the bar.
    pub fn message(&self, msg: &str) {
        match self {
            Self::Bar(bar) => bar.suspend(|| eprintln!("{msg}")),
            _ => eprintln!("{msg}"),
        }
    }
}
