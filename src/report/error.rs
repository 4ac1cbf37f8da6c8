//! The error types of the documents: [`ReportError`] for `fogcal report`, [`SummaryError`] for
//! the text of `fogcal summary`.

use crate::config::ConfigError;
use crate::model::experiment::RunError;
use crate::plot::{DrawError, PlotError};
use crate::store::error::StoreError;
use crate::store::tables::TableError;

/// Why the report of a run could not be made. Every variant names the file or the part
/// involved, and its message says what to do about it.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// `manifest.json` is missing or not a fogcal manifest.
    #[error(transparent)]
    Manifest(Box<StoreError>),

    /// The configuration recorded in the manifest is not valid (it names the key).
    #[error(transparent)]
    Config(#[from] ConfigError),

    /// A table cannot be read (boxed, as the next one: they are large, the others small).
    #[error(transparent)]
    Table(Box<TableError>),

    /// The figures cannot be made.
    #[error(transparent)]
    Plot(Box<PlotError>),

    /// A figure cannot be drawn.
    #[error("figure {stem}: {source}")]
    Figure {
        /// The figure's file stem.
        stem: String,
        /// What failed.
        #[source]
        source: DrawError,
    },

    /// The noiseless run of the configuration failed.
    #[error("the noiseless verification of the run's configuration failed: {0}")]
    Verification(#[from] RunError),
}

impl From<TableError> for ReportError {
    fn from(e: TableError) -> Self {
        Self::Table(Box::new(e))
    }
}

impl From<PlotError> for ReportError {
    fn from(e: PlotError) -> Self {
        Self::Plot(Box::new(e))
    }
}

/// Why `fogcal summary` has nothing to show: the filter names what the run does not have.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SummaryError {
    /// The summary table has no rows.
    #[error("the summary table is empty (did every unit of the run fail? see its manifest.json)")]
    Empty,

    /// The method asked for is not in the run.
    #[error("unknown method {given:?}: this run has methods {available}")]
    UnknownMethod {
        /// The method asked for, as given.
        given: String,
        /// The run's methods, comma-separated.
        available: String,
    },

    /// The solver asked for is not in the run.
    #[error("unknown solver {given:?}: this run has solvers {available}")]
    UnknownSolver {
        /// The solver asked for, as given.
        given: String,
        /// The run's solvers, comma-separated.
        available: String,
    },

    /// The pass asked for is not in the run.
    #[error("no pass {pass}: this run has passes 0..={last}")]
    NoPass {
        /// The pass asked for.
        pass: u32,
        /// The run's last pass.
        last: u32,
    },

    /// The method and solver asked for exist, but not together in the pass.
    #[error("nothing matches: passes 0..={last}, methods {methods}, solvers {solvers}")]
    NothingMatches {
        /// The run's last pass.
        last: u32,
        /// The run's methods, comma-separated.
        methods: String,
        /// The run's solvers, comma-separated.
        solvers: String,
    },
}

impl From<StoreError> for ReportError {
    fn from(e: StoreError) -> Self {
        Self::Manifest(Box::new(e))
    }
}
