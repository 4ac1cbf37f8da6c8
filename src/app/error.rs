//! The error of the binary: anything that stops a command, printed as `fogcal: error: ...` with
//! exit status 2. Each message says what is wrong, where, and what to do. Only `app/` uses it;
//! the layers below return their own errors, which convert into it.

use std::path::PathBuf;

use crate::analysis::compare::CompareError;
use crate::app::commands::allan::AllanCommandError;
use crate::app::commands::predict::PredictCommandError;
use crate::app::commands::run::shard::ShardSpecError;
use crate::app::commands::run::sweep::SweepError;
use crate::app::output::StdoutError;
use crate::app::slurm::SlurmError;
use crate::config::ConfigError;
use crate::model::experiment::RunError;
use crate::plot::PlotError;
use crate::report::{ReportError, SummaryError};
use crate::store::StoreError;
use crate::store::merge::MergeError;
use crate::store::tables::TableError;

/// Anything that stops a command.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The sweep file (or a recorded configuration) is not valid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// An experiment cannot be built or run.
    #[error(transparent)]
    Run(#[from] RunError),
    /// A file of an output folder.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// A table.
    #[error(transparent)]
    Table(#[from] TableError),
    /// `fogcal merge` refused or failed.
    #[error(transparent)]
    Merge(#[from] MergeError),
    /// `fogcal run` refused or failed.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// `--shard` cannot be resolved.
    #[error(transparent)]
    ShardSpec(#[from] ShardSpecError),
    /// `fogcal slurm`.
    #[error(transparent)]
    Slurm(#[from] SlurmError),
    /// `FOGCAL_LANES` is not a width of the kernels.
    #[error(
        "FOGCAL_LANES={value:?}: vector lanes are 2, 4, 8 or 16 (unset it for the CPU's widest)"
    )]
    Lanes {
        /// The variable's value.
        value: String,
    },
    /// `FOGCAL_CHECKPOINT_UNITS` is not a positive whole number.
    #[error(
        "FOGCAL_CHECKPOINT_UNITS={value:?}: the units per checkpoint batch must be a whole number of at least 1 (unset it for the default, {default})"
    )]
    CheckpointUnits {
        /// The variable's value.
        value: String,
        /// The default.
        default: usize,
    },
    /// `fogcal verify --point K`: no such grid point.
    #[error("--point {point}: the sweep {name:?} has {points} grid points, 0 to {last}", last = points - 1)]
    NoSuchPoint {
        /// The point asked for.
        point: usize,
        /// The sweep's name.
        name: String,
        /// Its number of grid points.
        points: usize,
    },
    /// `fogcal summary`: the selection does not match the table.
    #[error("{}: {source}", path.display())]
    Summary {
        /// The summary table.
        path: PathBuf,
        /// What does not match.
        source: SummaryError,
    },
    /// `fogcal compare`: unusable input.
    #[error(transparent)]
    Compare(Box<CompareError>),
    /// `fogcal plot`.
    #[error(transparent)]
    Plot(Box<PlotError>),
    /// `fogcal report`.
    #[error(transparent)]
    Report(Box<ReportError>),
    /// `fogcal allan`.
    #[error(transparent)]
    Allan(Box<AllanCommandError>),
    /// The results could not be written to stdout (not a closed pipe: that ends quietly).
    #[error(transparent)]
    Stdout(#[from] StdoutError),
    /// `fogcal predict`.
    #[error(transparent)]
    Predict(Box<PredictCommandError>),
}

impl From<PredictCommandError> for Error {
    fn from(e: PredictCommandError) -> Self {
        Self::Predict(Box::new(e))
    }
}

impl From<AllanCommandError> for Error {
    fn from(e: AllanCommandError) -> Self {
        Self::Allan(Box::new(e))
    }
}

impl From<CompareError> for Error {
    fn from(e: CompareError) -> Self {
        Self::Compare(Box::new(e))
    }
}

impl From<PlotError> for Error {
    fn from(e: PlotError) -> Self {
        Self::Plot(Box::new(e))
    }
}

impl From<ReportError> for Error {
    fn from(e: ReportError) -> Self {
        Self::Report(Box::new(e))
    }
}
