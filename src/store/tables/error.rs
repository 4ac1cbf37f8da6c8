//! The error type of the table layer.

use std::path::{Path, PathBuf};

use polars::prelude::PolarsError;

use crate::store::run_state::file_advice;

fn io_advice(path: &Path, action: &str) -> String {
    if action != "open" {
        return "check that the directory exists, is writable and the disk is not full".into();
    }
    file_advice(path).unwrap_or_else(|| {
        "check that the file exists and is readable (is this the folder of a finished fogcal run?)"
            .into()
    })
}

/// What to do about a damaged file: the command that rebuilds it.
fn rebuild(path: &Path) -> String {
    file_advice(path).unwrap_or_else(|| "rerun the fogcal command that wrote it".into())
}

/// Everything that can go wrong while writing, reading, merging or summarising a table.
///
/// Every variant names the file involved, and its message says what to do about it.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// A file-system operation failed (create, write, fsync, rename, open, ...).
    #[error("cannot {action} `{}`: {source}; {}", path.display(), io_advice(path, action))]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done.
        action: &'static str,
        /// The cause.
        #[source]
        source: std::io::Error,
    },

    /// polars could not write a Parquet file.
    #[error("cannot write Parquet file `{}`: {source}", path.display())]
    ParquetWrite {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: PolarsError,
    },

    /// polars could not read a Parquet file: it is truncated, corrupt or not Parquet at all.
    #[error("cannot read Parquet file `{}`: {source}; the file is truncated, corrupt or not a Parquet file: delete it; {}", path.display(), rebuild(path))]
    ParquetRead {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: PolarsError,
    },

    /// polars panicked while reading a file (a corrupt file it did not check for).
    #[error("polars failed on `{}` ({message}); the file is probably corrupt: delete it; {}", path.display(), rebuild(path))]
    ReaderPanic {
        /// The file.
        path: PathBuf,
        /// polars' panic message.
        message: String,
    },

    /// A query over Parquet files (merge, summary) failed.
    #[error("{what} into `{}` failed: {source}", output.display())]
    Query {
        /// The query.
        what: &'static str,
        /// The file being written.
        output: PathBuf,
        /// The cause.
        #[source]
        source: PolarsError,
    },

    /// A column the table requires is not in the file.
    #[error("`{}` has no column `{column}` (expected {expected}); it was not written by this version of fogcal's `{table}` writer: regenerate it", path.display())]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The table's name.
        table: &'static str,
        /// The column.
        column: String,
        /// What the schema requires.
        expected: String,
    },

    /// A column has another type than the table's schema says.
    #[error("column `{column}` of `{}` has type {found}, expected {expected}; the file was not written by this version of fogcal's `{table}` writer: regenerate it", path.display())]
    WrongType {
        /// The file.
        path: PathBuf,
        /// The table's name.
        table: &'static str,
        /// The column.
        column: String,
        /// What the schema requires.
        expected: String,
        /// The type in the file.
        found: String,
    },

    /// The decoded content of a file does not match the checksum its writer stored.
    #[error("`{}` is corrupt: {detail}; delete it; {}", path.display(), rebuild(path))]
    ChecksumMismatch {
        /// The file.
        path: PathBuf,
        /// What differs.
        detail: String,
    },

    /// A checkpoint batch that read back when the run started no longer does.
    #[error(
        "{detail}; run the same command with --resume: the damaged checkpoint is removed and its units are computed again"
    )]
    Checkpoint {
        /// The checkpoint.
        path: PathBuf,
        /// What is wrong with it, naming it.
        detail: String,
    },

    /// A non-nullable column holds a null.
    #[error("column `{column}` of `{}` has a null at row {row} but may not hold nulls; the file is damaged or foreign: regenerate it", path.display())]
    UnexpectedNull {
        /// The file.
        path: PathBuf,
        /// The column.
        column: String,
        /// The row (0-based).
        row: usize,
    },

    /// A method, solver or quantity column holds a spelling this version of fogcal does not know.
    #[error("column `{column}` of `{}` holds `{value}` at row {row}, which is no {column} of this version of fogcal (it knows {expected}); the file comes from another version or another program: regenerate it with this one", path.display())]
    UnknownName {
        /// The file.
        path: PathBuf,
        /// The column (`method`, `solver` or `quantity`), which names what it holds.
        column: &'static str,
        /// The row, from 0.
        row: usize,
        /// The spelling found.
        value: String,
        /// The spellings this version knows, quoted and comma-separated.
        expected: String,
    },

    /// A float column holds NaN or an infinity (tables only hold finite numbers or nulls).
    #[error("column `{column}` of `{}` is {value} at row {row}; tables hold only finite numbers (or null where allowed): fix the computation that produced it", path.display())]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// The column.
        column: String,
        /// The row (0-based).
        row: usize,
        /// The value.
        value: f64,
    },

    /// A summary statistic came out NaN or infinite (from NaN or infinite inputs).
    #[error("summary of `{}`: {statistic} is {value} for group {group}; the estimates hold NaN, infinite or null-truth values: regenerate them with fogcal's writer, which rejects those", path.display())]
    NonFiniteStatistic {
        /// The file.
        path: PathBuf,
        /// The statistic.
        statistic: &'static str,
        /// The group's keys.
        group: String,
        /// The value.
        value: f64,
    },

    /// Two Parquet files given to the same merge have different schemas.
    #[error("cannot merge `{}` with `{}`: {detail}; partial files of one table must share the schema: delete stale partial files and rerun their units", path.display(), first.display())]
    SchemaMismatch {
        /// The file.
        path: PathBuf,
        /// The first input.
        first: PathBuf,
        /// What differs.
        detail: String,
    },

    /// A merge was asked for with an empty list of inputs.
    #[error("no input files to merge into `{}`; run the sweep first (or check the checkpoint directory)", output.display())]
    NoInputs {
        /// The file being written.
        output: PathBuf,
    },

    /// A merge sort key is not a column of the inputs.
    #[error("cannot sort `{}` by `{column}`: no such column in `{}`; pass key columns of the table being merged", output.display(), input.display())]
    UnknownSortKey {
        /// The file being written.
        output: PathBuf,
        /// The input whose schema was used.
        input: PathBuf,
        /// The column.
        column: String,
    },
}

impl TableError {
    pub(crate) fn io(path: &Path, action: &'static str) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.to_path_buf();
        move |source| TableError::Io {
            path,
            action,
            source,
        }
    }
}
