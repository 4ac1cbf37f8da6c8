//! Partial tables of several units in one pair of files: a checkpoint batch.
//!
//! Each unit's rows are checked finite as soon as the unit finishes ([`UnitPart::new`], on the
//! rows themselves: a polars frame per unit cost more than a short unit's simulation), so that
//! a unit with a NaN or an infinity fails alone instead of its batch; the part keeps the rows
//! (a few hundred bytes each: polars frames of a few rows cost far more), and [`write_parts`]
//! concatenates the parts in the order given and writes the `runs` file, then the `estimates`
//! file, each atomically (zstd Parquet with its content checksum, as every table).

use std::path::Path;

use super::TableError;
use super::estimates::{ESTIMATES_FLOATS, EstimateRow, estimates_frame};
use super::frame::{check_rows_finite, write_frame};
use super::runs::{RUNS_FLOATS, RunRow, runs_frame};

/// The rows of one unit in both tables, every float finite.
#[derive(Debug, Clone)]
pub struct UnitPart {
    runs: Vec<RunRow>,
    estimates: Vec<EstimateRow>,
}

impl UnitPart {
    /// The unit's `runs` and `estimates` rows, to be written into `runs_path` and
    /// `estimates_path` (named in errors). A NaN or an infinity is an error
    /// ([`TableError::NonFinite`], its row counted within the unit).
    pub fn new(
        runs_path: &Path,
        estimates_path: &Path,
        runs: Vec<RunRow>,
        estimates: Vec<EstimateRow>,
    ) -> Result<Self, TableError> {
        // The writer's own check, on the unit's rows alone (write_frame checks the batch again).
        check_rows_finite(runs_path, &runs, RUNS_FLOATS, |r| &r.axes)?;
        check_rows_finite(estimates_path, &estimates, ESTIMATES_FLOATS, |r| &r.axes)?;
        Ok(Self { runs, estimates })
    }
}

/// Writes `parts` (at least one), concatenated in the order given, to `runs_path` and then to
/// `estimates_path`: once the second file exists, both are complete.
pub fn write_parts(
    runs_path: &Path,
    estimates_path: &Path,
    parts: &[&UnitPart],
) -> Result<(), TableError> {
    if parts.is_empty() {
        return Err(TableError::NoInputs {
            output: runs_path.to_path_buf(),
        });
    }
    let runs: Vec<RunRow> = parts.iter().flat_map(|p| p.runs.iter().cloned()).collect();
    write_frame(runs_path, &mut runs_frame(runs_path, &runs)?)?;
    drop(runs);
    let estimates: Vec<EstimateRow> = parts
        .iter()
        .flat_map(|p| p.estimates.iter().cloned())
        .collect();
    write_frame(
        estimates_path,
        &mut estimates_frame(estimates_path, &estimates)?,
    )
}
