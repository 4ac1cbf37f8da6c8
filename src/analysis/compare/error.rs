//! The error type of `fogcal compare`: unusable input, never a regression (that is a result).

use std::path::PathBuf;

use crate::store::error::StoreError;
use crate::store::tables::TableError;

/// Why two runs could not be compared. Every variant names the file or the flag involved, and
/// its message says what to do about it.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// An option is outside its range.
    #[error("compare: {flag} {value} is out of range: give {want}")]
    OutOfRange {
        /// The command-line flag, e.g. `--fdr`.
        flag: &'static str,
        /// The value given.
        value: f64,
        /// What the flag accepts.
        want: &'static str,
    },

    /// A run folder does not exist.
    #[error("{}: no such folder; give the output folder of a finished `fogcal run`", dir.display())]
    NoFolder {
        /// The folder given.
        dir: PathBuf,
    },

    /// `manifest.json` is missing or not a fogcal manifest.
    #[error(transparent)]
    Manifest(Box<StoreError>),

    /// A table does not read back.
    #[error(transparent)]
    Table(#[from] TableError),

    /// A run's estimates table has no rows.
    #[error("{} has no rows: nothing to compare (did every unit of the run fail? see its manifest.json)", path.display())]
    NoRows {
        /// The estimates table.
        path: PathBuf,
    },

    /// Statistical mode: no cell exists on both sides with a common truth and enough seeds.
    #[error("no cell of {} can be compared with {} ({not_comparable} cells not comparable, e.g. {example}: {reason}); these runs have nothing in common", candidate.display(), baseline.display())]
    NothingInCommon {
        /// The candidate's estimates table.
        candidate: PathBuf,
        /// The baseline's estimates table.
        baseline: PathBuf,
        /// How many cells could not be compared.
        not_comparable: usize,
        /// The first of them.
        example: String,
        /// Why it could not be compared.
        reason: String,
    },
}

impl From<StoreError> for CompareError {
    fn from(e: StoreError) -> Self {
        Self::Manifest(Box::new(e))
    }
}
