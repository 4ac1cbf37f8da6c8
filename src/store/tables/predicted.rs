//! The prediction of accuracy without Monte Carlo (issue 15) on disk: `predicted.parquet`
//! (`fogcal predict --out DIR`), and the same four columns in `summary.parquet`.
//!
//! # `predicted.parquet` ([`PredictedRow`]): one row per (grid point, pass, method, solver, quantity)
//!
//! | column | type | meaning |
//! |---|---|---|
//! | `sigma_index`, `sigma_rad_s`, `arw_rad_sqrt_s`, `pass`, `method`, `solver`, `quantity` | as in `summary` | keys; rows sorted by them |
//! | `truth` | Float64 | true value, unit of the quantity |
//! | `abs_error_std_predicted` | Float64 | predicted standard deviation of the estimate (= of its absolute error), unit of the quantity |
//! | `rel_error_std_predicted` | nullable Float64 | the same relative to `abs(truth)` (dimensionless); null where the truth is 0 |
//! | `abs_error_std_bound` | nullable Float64 | the Cramér-Rao bound on that standard deviation; null where the samples cannot identify the quantity |
//! | `rel_error_std_bound` | nullable Float64 | the same relative to `abs(truth)`; null where the truth is 0 |
//! | `axis_*` | Float64 | the sweep axes beyond sigma, as in `summary` |
//!
//! # In `summary.parquet`
//! [`insert_prediction_columns`] (called by [`super::write_summary_with_predictions`]) adds the four prediction columns (all nullable Float64) to a
//! written summary, after its statistics and before its `axis_*` columns, matched on
//! (`sigma_index`, `pass`, `method`, `solver`, `quantity`): null where the prediction could not
//! be computed (the noiseless chain of the grid point fails, or the summary was written without
//! predictions). [`read_prediction_columns`] reads
//! them back (and reads `predicted.parquet` too); [`read_summary_predictions`] reads them for the
//! figures and the report, which accept a summary written before issue 15 (without them).

use crate::config::AxisValue;
use std::collections::HashMap;
use std::path::Path;

use polars::prelude::*;

use super::frame::{
    AXIS_PREFIX, ColumnSpec, Columns, Kind, axis_columns, column_of, frame, read_axes, read_frame,
    write_frame,
};
use super::{SummaryRow, TableError};
use crate::model::calibration::Solver;
use crate::model::coefficients::Quantity;
use crate::model::names::Named;
use crate::model::spec::Method;

/// The predicted spread of one estimate and its bound (units of the quantity).
#[derive(Debug, Clone, PartialEq)]
pub struct PredictedRow {
    /// Index of the grid point.
    pub sigma_index: u32,
    /// Per-sample white gyro noise, rad/s.
    pub sigma_rad_s: f64,
    /// The same as angle random walk, rad/sqrt(s).
    pub arw_rad_sqrt_s: f64,
    /// Feedback pass, 0 = first identification.
    pub pass: u32,
    /// Identification method.
    pub method: Method,
    /// Solver.
    pub solver: Solver,
    /// Estimated quantity.
    pub quantity: Quantity,
    /// True value, unit of the quantity.
    pub truth: f64,
    /// Predicted standard deviation of the estimate (first order), unit of the quantity.
    pub abs_error_std_predicted: f64,
    /// `abs_error_std_predicted / abs(truth)`; `None` where the truth is 0.
    pub rel_error_std_predicted: Option<f64>,
    /// The Cramér-Rao bound on the standard deviation; `None` if the quantity is unidentifiable.
    pub abs_error_std_bound: Option<f64>,
    /// `abs_error_std_bound / abs(truth)`; `None` where the truth is 0.
    pub rel_error_std_bound: Option<f64>,
    /// The sweep axes beyond sigma: `(axis_<name>, value)`.
    pub axes: Vec<(String, AxisValue)>,
}

/// The four prediction columns of one row of `summary.parquet` (or `predicted.parquet`), with
/// the keys that match them to [`super::SummaryRow`]s.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictionColumns {
    /// Index of the grid point.
    pub sigma_index: u32,
    /// Feedback pass.
    pub pass: u32,
    /// Identification method.
    pub method: Method,
    /// Solver.
    pub solver: Solver,
    /// Estimated quantity.
    pub quantity: Quantity,
    /// Predicted std of the estimate, unit of the quantity.
    pub abs_error_std_predicted: Option<f64>,
    /// The same relative to `abs(truth)`.
    pub rel_error_std_predicted: Option<f64>,
    /// The Cramér-Rao bound on that std.
    pub abs_error_std_bound: Option<f64>,
    /// The same relative to `abs(truth)`.
    pub rel_error_std_bound: Option<f64>,
}

/// The names of the prediction columns, in table order.
pub const PREDICTION_COLUMNS: [&str; 4] = [
    "abs_error_std_predicted",
    "rel_error_std_predicted",
    "abs_error_std_bound",
    "rel_error_std_bound",
];

const SPEC: &[ColumnSpec] = &[
    ("sigma_index", Kind::U32),
    ("sigma_rad_s", Kind::F64),
    ("arw_rad_sqrt_s", Kind::F64),
    ("pass", Kind::U32),
    ("method", Kind::Str),
    ("solver", Kind::Str),
    ("quantity", Kind::Str),
    ("truth", Kind::F64),
    ("abs_error_std_predicted", Kind::F64),
    ("rel_error_std_predicted", Kind::OptF64),
    ("abs_error_std_bound", Kind::OptF64),
    ("rel_error_std_bound", Kind::OptF64),
];

/// What a summary needs to match its rows: the keys and the prediction columns (nullable).
const SUMMARY_SPEC: &[ColumnSpec] = &[
    ("sigma_index", Kind::U32),
    ("pass", Kind::U32),
    ("method", Kind::Str),
    ("solver", Kind::Str),
    ("quantity", Kind::Str),
    ("abs_error_std_predicted", Kind::OptF64),
    ("rel_error_std_predicted", Kind::OptF64),
    ("abs_error_std_bound", Kind::OptF64),
    ("rel_error_std_bound", Kind::OptF64),
];

/// The keys that match a prediction to a summary row; rows sort by them as the summary's do
/// (method and solver by their spellings, quantities in the model's order).
type Key = (u32, u32, &'static str, &'static str, Quantity);

fn key(r: &PredictedRow) -> Key {
    (
        r.sigma_index,
        r.pass,
        r.method.spelling(),
        r.solver.spelling(),
        r.quantity,
    )
}

/// Writes `predicted.parquet` (atomically, zstd Parquet), rows sorted by the keys.
pub fn write_predicted(path: &Path, rows: &[PredictedRow]) -> Result<(), TableError> {
    let mut rows = rows.to_vec();
    rows.sort_by(|a, b| key(a).cmp(&key(b)));
    let mut columns = vec![
        Column::new("sigma_index".into(), column_of(&rows, |r| r.sigma_index)),
        Column::new("sigma_rad_s".into(), column_of(&rows, |r| r.sigma_rad_s)),
        Column::new(
            "arw_rad_sqrt_s".into(),
            column_of(&rows, |r| r.arw_rad_sqrt_s),
        ),
        Column::new("pass".into(), column_of(&rows, |r| r.pass)),
        Column::new("method".into(), column_of(&rows, |r| r.method.spelling())),
        Column::new("solver".into(), column_of(&rows, |r| r.solver.spelling())),
        Column::new(
            "quantity".into(),
            column_of(&rows, |r| r.quantity.spelling()),
        ),
        Column::new("truth".into(), column_of(&rows, |r| r.truth)),
        Column::new(
            "abs_error_std_predicted".into(),
            column_of(&rows, |r| r.abs_error_std_predicted),
        ),
        Column::new(
            "rel_error_std_predicted".into(),
            column_of(&rows, |r| r.rel_error_std_predicted),
        ),
        Column::new(
            "abs_error_std_bound".into(),
            column_of(&rows, |r| r.abs_error_std_bound),
        ),
        Column::new(
            "rel_error_std_bound".into(),
            column_of(&rows, |r| r.rel_error_std_bound),
        ),
    ];
    columns.extend(axis_columns(&rows, |r| &r.axes));
    let mut df = frame(path, rows.len(), columns)?;
    write_frame(path, &mut df)
}

/// Reads `predicted.parquet`, checking its schema.
pub fn read_predicted(path: &Path) -> Result<Vec<PredictedRow>, TableError> {
    let df = read_frame(path, "predicted", SPEC)?;
    let c = Columns { path, df: &df };
    let (sigma_index, sigma_rad_s, arw) = (
        c.u32("sigma_index")?,
        c.f64("sigma_rad_s")?,
        c.f64("arw_rad_sqrt_s")?,
    );
    let (pass, method, solver, quantity) = (
        c.u32("pass")?,
        c.named::<Method>("method")?,
        c.named::<Solver>("solver")?,
        c.named::<Quantity>("quantity")?,
    );
    let (truth, abs_pred) = (c.f64("truth")?, c.f64("abs_error_std_predicted")?);
    let rel_pred = c.opt_f64("rel_error_std_predicted")?;
    let abs_bound = c.opt_f64("abs_error_std_bound")?;
    let rel_bound = c.opt_f64("rel_error_std_bound")?;
    let mut axes = read_axes(&c)?.into_iter();
    Ok(method
        .into_iter()
        .zip(solver)
        .zip(quantity)
        .enumerate()
        .map(|(i, ((method, solver), quantity))| PredictedRow {
            sigma_index: sigma_index[i],
            sigma_rad_s: sigma_rad_s[i],
            arw_rad_sqrt_s: arw[i],
            pass: pass[i],
            method,
            solver,
            quantity,
            truth: truth[i],
            abs_error_std_predicted: abs_pred[i],
            rel_error_std_predicted: rel_pred[i],
            abs_error_std_bound: abs_bound[i],
            rel_error_std_bound: rel_bound[i],
            axes: axes.next().unwrap_or_default(),
        })
        .collect())
}

/// Inserts the four prediction columns into the summary frame `df` of `rows` (in its order),
/// after the statistics and before the `axis_*` columns, from `predictions` matched on
/// (`sigma_index`, `pass`, `method`, `solver`, `quantity`); a row without a prediction gets
/// nulls. `path` names the file in errors.
pub(crate) fn insert_prediction_columns(
    path: &Path,
    df: &mut DataFrame,
    rows: &[SummaryRow],
    predictions: &[PredictedRow],
) -> Result<(), TableError> {
    let by_key: HashMap<Key, &PredictedRow> = predictions.iter().map(|r| (key(r), r)).collect();
    let found: Vec<Option<&PredictedRow>> = rows
        .iter()
        .map(|r| {
            let k = (
                r.sigma_index,
                r.pass,
                r.method.spelling(),
                r.solver.spelling(),
                r.quantity,
            );
            by_key.get(&k).copied()
        })
        .collect();
    let values: [Vec<Option<f64>>; 4] = [
        found
            .iter()
            .map(|r| r.map(|r| r.abs_error_std_predicted))
            .collect(),
        found
            .iter()
            .map(|r| r.and_then(|r| r.rel_error_std_predicted))
            .collect(),
        found
            .iter()
            .map(|r| r.and_then(|r| r.abs_error_std_bound))
            .collect(),
        found
            .iter()
            .map(|r| r.and_then(|r| r.rel_error_std_bound))
            .collect(),
    ];
    let first_axis = df
        .get_column_names()
        .iter()
        .position(|n| n.starts_with(AXIS_PREFIX))
        .unwrap_or(df.width());
    for (offset, (name, v)) in PREDICTION_COLUMNS.iter().zip(values).enumerate() {
        df.insert_column(first_axis + offset, Column::new((*name).into(), v))
            .map_err(|source| TableError::ParquetWrite {
                path: path.to_path_buf(),
                source,
            })?;
    }
    Ok(())
}

/// Reads the prediction columns of a `summary.parquet` (null where there is no prediction) or
/// of a `predicted.parquet`; a summary written before issue 15 has none of them, which is an
/// error naming the missing column.
pub fn read_prediction_columns(path: &Path) -> Result<Vec<PredictionColumns>, TableError> {
    let df = read_frame(path, "summary", SUMMARY_SPEC)?;
    let c = Columns { path, df: &df };
    let (sigma_index, pass) = (c.u32("sigma_index")?, c.u32("pass")?);
    let (method, solver, quantity) = (
        c.named::<Method>("method")?,
        c.named::<Solver>("solver")?,
        c.named::<Quantity>("quantity")?,
    );
    let [a, b, d, e] = PREDICTION_COLUMNS.map(|n| c.opt_f64(n));
    let (a, b, d, e) = (a?, b?, d?, e?);
    Ok(method
        .into_iter()
        .zip(solver)
        .zip(quantity)
        .enumerate()
        .map(|(i, ((method, solver), quantity))| PredictionColumns {
            sigma_index: sigma_index[i],
            pass: pass[i],
            method,
            solver,
            quantity,
            abs_error_std_predicted: a[i],
            rel_error_std_predicted: b[i],
            abs_error_std_bound: d[i],
            rel_error_std_bound: e[i],
        })
        .collect())
}

/// The prediction columns of a `summary.parquet` for the figures and the report: `None` for a
/// summary written before issue 15 (it has none of the four columns, which is no error: the
/// figures and the report then leave the prediction out), any other problem an error.
pub fn read_summary_predictions(path: &Path) -> Result<Option<Vec<PredictionColumns>>, TableError> {
    match read_prediction_columns(path) {
        Ok(columns) => Ok(Some(columns)),
        Err(TableError::MissingColumn { column, .. })
            if PREDICTION_COLUMNS.contains(&column.as_str()) =>
        {
            Ok(None)
        }
        Err(e) => Err(e),
    }
}
