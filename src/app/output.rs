//! Everything fogcal prints goes through here: the results on stdout (`outln!`, `out!`),
//! the messages on stderr (`errln!`).
//!
//! A closed stdout (`fogcal compare A B | head -1`) is the reader saying it has read enough, not
//! an error: the first write that meets `BrokenPipe` marks stdout closed, and every later write
//! to it is skipped. The command still finishes and exits with its own status (0, or 1 for a
//! regression or a verification that misses its tolerance), which is what scripts test with
//! `set -o pipefail`; Unix tools that die of SIGPIPE give 141 instead, which would hide that
//! verdict (ripgrep makes the same choice). Any other write error of stdout (a full disk under
//! `> file`) is an error, exit 2. A message that cannot be written to stderr is dropped: there
//! is nowhere left to report it.

use std::fmt;
use std::io::{self, Write};
use std::sync::atomic::{AtomicBool, Ordering};

/// Set once a write to stdout met `BrokenPipe`.
static STDOUT_CLOSED: AtomicBool = AtomicBool::new(false);

/// Why a result could not be printed.
#[derive(Debug, thiserror::Error)]
#[error("cannot write to stdout: {0}; check where the output is redirected (is the disk full?)")]
pub struct StdoutError(#[source] io::Error);

/// Writes `args` to stdout (a closed stdout ends the output quietly, see the module).
pub fn stdout(args: fmt::Arguments<'_>) -> Result<(), StdoutError> {
    if STDOUT_CLOSED.load(Ordering::Relaxed) {
        return Ok(());
    }
    let mut lock = io::stdout().lock();
    match lock.write_fmt(args).and_then(|()| lock.flush()) {
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => {
            STDOUT_CLOSED.store(true, Ordering::Relaxed);
            Ok(())
        }
        other => other.map_err(StdoutError),
    }
}

/// Writes `args` to stderr, dropping it when stderr is closed.
pub fn stderr(args: fmt::Arguments<'_>) {
    let _ = io::stderr().lock().write_fmt(args);
}

/// `outln!("...", ...)`: a line of results on stdout; evaluates to `Result<(), StdoutError>`.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::app::output::stdout(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// `out!("...", ...)`: results on stdout, no newline added; `Result<(), StdoutError>`.
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::app::output::stdout(format_args!($($arg)*))
    };
}

/// `errln!("...", ...)`: a line on stderr.
macro_rules! errln {
    ($($arg:tt)*) => {
        $crate::app::output::stderr(format_args!("{}\n", format_args!($($arg)*)))
    };
}

pub(crate) use {errln, out, outln};
