//! The error types of the figures: [`PlotError`] for `fogcal plot` as a whole, and the errors of
//! its steps ([`FigureDataError`]: the tables cannot give the figures asked for; [`DrawError`]:
//! plotters failed; [`RenderError`]: a figure could not be encoded).

use std::path::PathBuf;

use crate::store::run_state::file_advice;
use crate::store::tables::TableError;

/// What to do about a missing table: the command that rebuilds it.
fn missing_table_advice(path: &std::path::Path) -> String {
    file_advice(path)
        .unwrap_or_else(|| "give the output folder of a finished `fogcal run`".to_string())
}

/// Why the figures of a run could not be made. Every variant names the file involved, and its
/// message says what to do about it.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A table of the run folder is missing.
    #[error("{}: no such file; {}", path.display(), missing_table_advice(path))]
    MissingTable {
        /// The missing table.
        path: PathBuf,
    },

    /// A table cannot be read, or a figure file cannot be written.
    #[error(transparent)]
    Table(#[from] TableError),

    /// The tables do not hold what the figures need (the pass or solver asked for, any row).
    #[error("{}: {source}", path.display())]
    Data {
        /// The summary table.
        path: PathBuf,
        /// What it lacks.
        #[source]
        source: FigureDataError,
    },

    /// The folder of the figures cannot be created.
    #[error("cannot create the figure folder {}: {source}", dir.display())]
    CreateFolder {
        /// The folder.
        dir: PathBuf,
        /// What the file system said.
        #[source]
        source: std::io::Error,
    },

    /// A figure cannot be drawn or encoded.
    #[error("{}: {source}", path.display())]
    Render {
        /// The figure's file.
        path: PathBuf,
        /// What failed.
        #[source]
        source: RenderError,
    },
}

/// What the tables lack for the figures asked for.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FigureDataError {
    /// The summary table has no rows.
    #[error("the summary table is empty (did every unit of the run fail? see its manifest.json)")]
    EmptySummary,

    /// The pass asked for is not in the summary table.
    #[error("no pass {pass} in the summary table (passes 0..={last}); give --pass 0 to {last}")]
    NoPass {
        /// The pass asked for.
        pass: u32,
        /// The last pass of the table.
        last: u32,
    },

    /// The solver asked for is not in the summary table.
    #[error(
        "no solver {solver:?} in the summary table (it has {available}); give --solver one of these"
    )]
    NoSolver {
        /// The solver asked for, as given.
        solver: String,
        /// The solvers of the table, comma-separated.
        available: String,
    },

    /// `--x` names no axis of the run.
    #[error("--x {axis}: the run has no axis `{axis}` ({available})")]
    UnknownAxis {
        /// The axis asked for, as given.
        axis: String,
        /// The run's axes, or that it has none.
        available: String,
    },

    /// `--x` names an axis whose values are not numbers.
    #[error(
        "--x {axis}: the values of axis `{axis}` are not numbers ({values}); --x draws lines against a numeric axis: the figures across the grid (`fogcal plot` without --x) show every value of it"
    )]
    NotNumericAxis {
        /// The axis.
        axis: String,
        /// Its values, comma-separated.
        values: String,
    },
}

/// plotters failed to draw a figure (its backend's message).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("drawing failed: {0}")]
pub struct DrawError(pub String);

impl DrawError {
    /// From any plotters error (their types are generic over the backend: the message is kept).
    pub fn from_plotters<E: std::fmt::Debug>(e: E) -> Self {
        Self(format!("{e:?}"))
    }
}

/// A figure could not be turned into the bytes of its file.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// Drawing failed.
    #[error(transparent)]
    Draw(#[from] DrawError),
    /// The PNG encoder failed.
    #[error("cannot encode the figure as PNG: {0}")]
    Png(#[from] png::EncodingError),
}
