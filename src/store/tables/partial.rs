//! The rows of one finished unit, checked before they go into a checkpoint batch.
//!
//! Each unit's rows are checked finite as soon as the unit finishes ([`check_unit_rows`], on
//! the rows themselves: a polars frame per unit cost more than a short unit's simulation), so
//! that a unit with a NaN or an infinity fails alone instead of its batch. The batch file itself
//! is `crate::store::batch_file`; the final tables are built from it by
//! `crate::store::assemble`.

use std::path::Path;

use super::TableError;
use super::estimates::{ESTIMATES_FLOATS, EstimateRow};
use super::frame::check_rows_finite;
use super::runs::{RUNS_FLOATS, RunRow};

/// Checks that every float of a unit's `runs` and `estimates` rows is finite (or null where
/// allowed); `path`, the checkpoint they go into, is named in the error
/// ([`TableError::NonFinite`], its row counted within the unit).
pub fn check_unit_rows(
    path: &Path,
    runs: &[RunRow],
    estimates: &[EstimateRow],
) -> Result<(), TableError> {
    check_rows_finite(path, runs, RUNS_FLOATS, |r| &r.axes)?;
    check_rows_finite(path, estimates, ESTIMATES_FLOATS, |r| &r.axes)
}
