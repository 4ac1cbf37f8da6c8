//! `fogcal compare BASELINE CANDIDATE`: has the accuracy of the method changed between two runs?
//!
//! Both runs are read from their `estimates.parquet` (one row per sigma, seed, pass, method,
//! solver, quantity) and `manifest.json`. A *cell* is one (noise level, extra sweep axes, pass,
//! method, solver, quantity): the noise level is matched by its index into the grid
//! (`sigma_index`), the extra axes by the values of every `axis_*` column (see
//! [`crate::store::tables::AXIS_PREFIX`]); methods, solvers and quantities are the model's
//! enums, read from the tables' spellings.
//!
//! Two modes:
//! - **exact**, when both manifests hold the same `config_hash` (the same resolved configuration,
//!   master seed included): fogcal is deterministic, so every estimate must agree, seed by seed,
//!   within `tolerance` (relative: `|c - b| <= tolerance * max(|b|, |c|)`, default 0 = bit
//!   equality). Each difference is reported, and any difference counts as a regression.
//! - **statistical** otherwise: per cell, the per-seed errors `abs_error` (estimate - truth) of
//!   both sides are compared by Welch's t-test (the mean error, i.e. bias) and by the F-test (the
//!   spread). All p-values of all compared cells form one family, corrected by
//!   Benjamini-Hochberg at false-discovery rate `fdr`. A cell with a rejected hypothesis has
//!   *regressed* when its rms error grew by at least `min_effect` (relative), *improved* when it
//!   fell by at least that much; smaller significant changes are counted but are not regressions.
//!   The rms error is that of `abs_error`; where the truths agree it changes by the same factor
//!   as the rms of the relative error.
//!
//! A cell is *not comparable* when it exists on one side only, when its truth differs between the
//! sides (the relative errors would refer to different things), or when a side has fewer than
//! two seeds. Where the noise value of a matched grid index differs, the cell is compared and the
//! report says so: a changed noise level is a change the nightly job must see.
//!
//! Every list of the report is in the tables' order (grid index, axes, pass, then method,
//! solver and quantity by their spellings). The pieces: `cells` groups a run's estimates,
//! `exact` and `statistical` compare them, [`stats`] holds the tests, `text` writes the
//! report's text and [`CompareError`] says why two runs could not be compared. This module reads the
//! runs' folders and returns the report; it prints nothing.

mod cells;
mod error;
mod exact;
mod statistical;
pub mod stats;
mod text;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::store::manifest::Manifest;
use crate::store::run_dir::RunDir;
use crate::store::tables;

pub use cells::CellKey;
pub use error::CompareError;

use cells::Side;

/// Default false-discovery rate of the statistical comparison.
pub const DEFAULT_FDR: f64 = 0.01;
/// Default practical tolerance: a relative change of the rms error below it is never a
/// regression.
pub const DEFAULT_MIN_EFFECT: f64 = 0.10;

/// Settings of a comparison.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct CompareOptions {
    /// Relative tolerance of the exact comparison (0 = bit equality).
    pub tolerance: f64,
    /// Benjamini-Hochberg false-discovery rate of the statistical comparison.
    pub fdr: f64,
    /// Smallest relative change of a cell's rms error that can be a regression or improvement.
    pub min_effect: f64,
}

impl Default for CompareOptions {
    fn default() -> Self {
        Self {
            tolerance: 0.0,
            fdr: DEFAULT_FDR,
            min_effect: DEFAULT_MIN_EFFECT,
        }
    }
}

impl CompareOptions {
    fn validate(&self) -> Result<(), CompareError> {
        let bad = |flag, value, want| Err(CompareError::OutOfRange { flag, value, want });
        if !(self.tolerance >= 0.0 && self.tolerance.is_finite()) {
            return bad("--tolerance", self.tolerance, "a number >= 0");
        }
        if !(self.fdr > 0.0 && self.fdr < 1.0) {
            return bad("--fdr", self.fdr, "a rate strictly between 0 and 1");
        }
        if !(self.min_effect >= 0.0 && self.min_effect.is_finite()) {
            return bad(
                "--min-effect",
                self.min_effect,
                "a fraction >= 0 (0.1 = 10 %)",
            );
        }
        Ok(())
    }
}

/// A finished run as `compare` needs it.
struct Run {
    dir: PathBuf,
    config_hash: String,
    units_failed: u64,
    cells: BTreeMap<CellKey, Side>,
    rows: usize,
}

/// Reads the run in `dir`: its manifest's configuration hash and failed units, and its
/// estimates grouped into cells.
fn load_run(dir: &Path) -> Result<Run, CompareError> {
    if !dir.is_dir() {
        return Err(CompareError::NoFolder {
            dir: dir.to_path_buf(),
        });
    }
    let run_dir = RunDir::new(dir);
    let manifest = Manifest::read(&run_dir)?;
    let config_hash = manifest.config_hash;
    let units_failed = manifest.units_failed as u64;
    let path = run_dir.estimates();
    let rows = tables::read_estimates(&path)?;
    let axes = tables::read_axis_columns(&path)?;
    if rows.is_empty() {
        return Err(CompareError::NoRows { path });
    }
    let cells = cells::group(&rows, &axes);
    Ok(Run {
        dir: dir.to_path_buf(),
        config_hash,
        units_failed,
        cells,
        rows: rows.len(),
    })
}

/// How the two runs were compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// The same configuration: every estimate must agree.
    Exact,
    /// Different configurations: per-cell tests of the errors.
    Statistical,
}

/// One estimate that differs in an exact comparison.
#[derive(Debug, Clone, Serialize)]
pub struct Difference {
    /// The cell of the estimate.
    #[serde(flatten)]
    pub cell: CellKey,
    /// Its seed.
    pub seed: u32,
    /// The baseline's estimate; `None`: the row is missing on that side.
    pub baseline: Option<f64>,
    /// The candidate's estimate; `None`: the row is missing on that side.
    pub candidate: Option<f64>,
}

/// The statistics of one compared cell.
///
/// The statistics are over the per-seed errors `abs_error`, in the quantity's unit.
#[derive(Debug, Clone, Serialize)]
pub struct CellResult {
    /// The cell.
    #[serde(flatten)]
    pub cell: CellKey,
    /// The baseline's noise level at the cell's grid index, rad/s.
    pub sigma_rad_s_baseline: f64,
    /// The candidate's noise level at the cell's grid index, rad/s.
    pub sigma_rad_s_candidate: f64,
    /// Unit of the errors (`""`, `deg/h`, `deg`); the truth, in it.
    pub unit: &'static str,
    /// The true value of the quantity (the same on both sides).
    pub truth: f64,
    /// Seeds of the baseline.
    pub n_baseline: usize,
    /// Seeds of the candidate.
    pub n_candidate: usize,
    /// Mean error of the baseline.
    pub mean_baseline: f64,
    /// Mean error of the candidate.
    pub mean_candidate: f64,
    /// Sample standard deviation (ddof 1) of the baseline's errors.
    pub std_baseline: f64,
    /// Sample standard deviation (ddof 1) of the candidate's errors.
    pub std_candidate: f64,
    /// Root mean square error of the baseline.
    pub rms_baseline: f64,
    /// Root mean square error of the candidate.
    pub rms_candidate: f64,
    /// rms_candidate / rms_baseline - 1; null (JSON) when the baseline's rms is 0.
    pub rms_change: f64,
    /// Two-sided p-value of Welch's t-test of equal mean errors.
    pub p_mean: f64,
    /// Two-sided p-value of the F-test of equal spreads.
    pub p_spread: f64,
    /// Benjamini-Hochberg adjusted p-value of the mean test.
    pub q_mean: f64,
    /// Benjamini-Hochberg adjusted p-value of the spread test.
    pub q_spread: f64,
}

impl CellResult {
    fn significant(&self, fdr: f64) -> bool {
        self.q_mean <= fdr || self.q_spread <= fdr
    }
}

/// A cell that could not be compared, and why.
#[derive(Debug, Clone, Serialize)]
pub struct NotComparable {
    /// The cell.
    #[serde(flatten)]
    pub cell: CellKey,
    /// Why it was not compared (`only in the baseline`, `different truth: ...`, ...).
    pub reason: String,
}

/// The outcome of `compare`.
#[derive(Debug, Clone, Serialize)]
pub struct CompareReport {
    /// The baseline's folder, as given.
    pub baseline: String,
    /// The candidate's folder, as given.
    pub candidate: String,
    /// How the runs were compared.
    pub mode: Mode,
    /// The configuration hash of the baseline's manifest.
    pub baseline_config_hash: String,
    /// The configuration hash of the candidate's manifest.
    pub candidate_config_hash: String,
    /// The settings of the comparison.
    pub options: CompareOptions,
    /// Cells compared (exact mode: cells present on both sides).
    pub cells_compared: usize,
    /// Estimates compared row by row (exact mode).
    pub rows_compared: usize,
    /// Exact mode: every estimate that differs or is missing on one side.
    pub differences: Vec<Difference>,
    /// Statistical mode: significant, and the rms error grew by at least `min_effect`.
    pub regressed: Vec<CellResult>,
    /// Statistical mode: significant, and the rms error fell by at least `min_effect`.
    pub improved: Vec<CellResult>,
    /// Statistical mode: every compared cell (JSON only).
    pub cells: Vec<CellResult>,
    /// Significant, but the rms error changed by less than `min_effect`.
    pub changed_below_min_effect: usize,
    /// Cells that could not be compared, and why.
    pub not_comparable: Vec<NotComparable>,
    /// What else the reader must know (failed units, changed noise levels, row counts).
    pub notes: Vec<String>,
}

impl CompareReport {
    /// Did the candidate regress (exit status 1)?
    pub fn has_regression(&self) -> bool {
        !self.regressed.is_empty() || !self.differences.is_empty()
    }
}

/// Compare the runs in `baseline` and `candidate`. Errors (unusable input: missing or foreign
/// files, nothing in common) name the file and the problem.
pub fn compare(
    baseline: &Path,
    candidate: &Path,
    opts: &CompareOptions,
) -> Result<CompareReport, CompareError> {
    opts.validate()?;
    let b = load_run(baseline)?;
    let c = load_run(candidate)?;
    let notes = failed_units_notes(&[&b, &c]);
    let mode = if b.config_hash == c.config_hash {
        Mode::Exact
    } else {
        Mode::Statistical
    };
    let mut report = CompareReport {
        baseline: baseline.display().to_string(),
        candidate: candidate.display().to_string(),
        mode,
        baseline_config_hash: b.config_hash.clone(),
        candidate_config_hash: c.config_hash.clone(),
        options: *opts,
        cells_compared: 0,
        rows_compared: 0,
        differences: Vec::new(),
        regressed: Vec::new(),
        improved: Vec::new(),
        cells: Vec::new(),
        changed_below_min_effect: 0,
        not_comparable: Vec::new(),
        notes,
    };
    match mode {
        Mode::Exact => exact::compare(&b, &c, opts, &mut report),
        Mode::Statistical => statistical(&b, &c, opts, &mut report)?,
    }
    Ok(report)
}

/// A note for each run with failed units.
fn failed_units_notes(runs: &[&Run]) -> Vec<String> {
    runs.iter()
        .filter(|run| run.units_failed > 0)
        .map(|run| {
            format!(
                "{}: {} units failed in this run (see its manifest.json); their cells have fewer seeds",
                run.dir.display(),
                run.units_failed
            )
        })
        .collect()
}

/// The statistical comparison; an error when no cell at all can be compared.
fn statistical(
    b: &Run,
    c: &Run,
    opts: &CompareOptions,
    report: &mut CompareReport,
) -> Result<(), CompareError> {
    let results = statistical::test_cells(b, c, report);
    if results.is_empty() {
        let first = report.not_comparable.first();
        return Err(CompareError::NothingInCommon {
            candidate: RunDir::new(&c.dir).estimates(),
            baseline: RunDir::new(&b.dir).estimates(),
            not_comparable: report.not_comparable.len(),
            example: first.map_or(String::new(), |n| n.cell.label()),
            reason: first.map_or(String::new(), |n| n.reason.clone()),
        });
    }
    statistical::classify(results, opts, report);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn out_of_range_options_are_refused() {
        for o in [
            CompareOptions {
                fdr: 0.0,
                ..Default::default()
            },
            CompareOptions {
                fdr: 1.5,
                ..Default::default()
            },
            CompareOptions {
                min_effect: -0.1,
                ..Default::default()
            },
            CompareOptions {
                tolerance: f64::NAN,
                ..Default::default()
            },
        ] {
            assert!(o.validate().is_err(), "{o:?}");
        }
        assert!(CompareOptions::default().validate().is_ok());
    }
}
