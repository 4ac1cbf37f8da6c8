//! The `estimates` table: one row per (sigma, seed, pass, method, solver, quantity).

use crate::config::AxisValue;
use std::path::Path;

use polars::prelude::*;

use super::TableError;
use super::frame::{
    ColumnSpec, Columns, FloatColumns, Kind, axis_columns, column_of, frame, named_column,
    optional_float_column, read_axes, read_frame, stacked_frame, write_frame,
};
use super::merge::{MERGED_ROW_GROUP_ROWS, sink_frame};
use crate::model::calibration::Solver;
use crate::model::coefficients::Quantity;
use crate::model::spec::Method;

/// One estimated calibration quantity compared with its truth.
///
/// Row of the `estimates` table: one row per (sigma, seed, pass, method, solver, quantity).
#[derive(Debug, Clone, PartialEq)]
pub struct EstimateRow {
    /// Index into the sweep's noise grid.
    pub sigma_index: u32,
    /// Per-sample gyro noise standard deviation, rad/s.
    pub sigma_rad_s: f64,
    /// The same noise as angle random walk, rad/sqrt(s).
    pub arw_rad_sqrt_s: f64,
    /// Monte Carlo seed.
    pub seed: u32,
    /// Feedback pass, 0 = first identification.
    pub pass: u32,
    /// Identification method (`"paper"` or `"traditional"` in the file).
    pub method: Method,
    /// Solver that turned the identified drifts into calibration parameters.
    pub solver: Solver,
    /// The estimated quantity (its name in the file; its unit is the quantity's own).
    pub quantity: Quantity,
    /// True value of the quantity, in the quantity's unit.
    pub truth: f64,
    /// Estimated value, in the quantity's unit.
    pub estimate: f64,
    /// estimate - truth (signed), in the quantity's unit.
    pub abs_error: f64,
    /// (estimate - truth) / truth (signed fraction, not %); `None` where truth == 0.
    pub rel_error: Option<f64>,
    /// The Kalman filter's own posterior standard deviation of the estimate, in the quantity's
    /// unit (method `kalman` only; `None` for the others).
    pub filter_std: Option<f64>,
    /// The sweep axes beyond sigma at this grid point: `(axis_<name>, value)`, one column each.
    pub axes: Vec<(String, AxisValue)>,
}

/// Key columns of the `estimates` table (unique per row), the natural sort order of merged
/// files.
pub const ESTIMATES_KEY: &[&str] = &[
    "sigma_index",
    "seed",
    "pass",
    "method",
    "solver",
    "quantity",
];

/// The column of the filter's own std ([`EstimateRow::filter_std`]), after `rel_error`; tables
/// written before it existed (issue 17) read as without it.
pub const FILTER_STD_COLUMN: &str = "filter_std";

/// The column of the unit of `truth`, `estimate` and `abs_error` (the
/// [`Named`](crate::model::names::Named) spelling of the quantity's
/// [`DisplayUnit`](crate::model::coefficients::DisplayUnit): `1`, `deg/h`, `deg`), after
/// `quantity`. It follows from the quantity, so the readers do not need it: tables written
/// before it existed (issue 13) still read.
pub const UNIT_COLUMN: &str = "unit";

pub(crate) const SPEC: &[ColumnSpec] = &[
    ("sigma_index", Kind::U32),
    ("sigma_rad_s", Kind::F64),
    ("arw_rad_sqrt_s", Kind::F64),
    ("seed", Kind::U32),
    ("pass", Kind::U32),
    ("method", Kind::Str),
    ("solver", Kind::Str),
    ("quantity", Kind::Str),
    ("truth", Kind::F64),
    ("estimate", Kind::F64),
    ("abs_error", Kind::F64),
    ("rel_error", Kind::OptF64),
];

/// Writes `rows` to `path` (atomically, zstd Parquet). Errors if a float is NaN or infinite
/// (`rel_error` may be `None`, stored as null).
pub fn write_estimates(path: &Path, rows: &[EstimateRow]) -> Result<(), TableError> {
    write_frame(path, &mut estimates_frame(path, rows)?)
}

/// Writes the `estimates` table `path` from `pieces` of rows (each unit's, in the table's
/// order; the first error among them is returned), as [`super::write_runs_from`] does.
pub fn write_estimates_from(
    path: &Path,
    pieces: impl IntoIterator<Item = Result<Vec<EstimateRow>, TableError>>,
) -> Result<(), TableError> {
    let df = stacked_frame(path, pieces, MERGED_ROW_GROUP_ROWS, estimates_frame)?;
    sink_frame(path, df)
}

/// The Float64 columns of `estimates`, in the order of [`estimates_frame`].
pub(crate) const ESTIMATES_FLOATS: &FloatColumns<EstimateRow> = &[
    ("sigma_rad_s", |r| Some(r.sigma_rad_s)),
    ("arw_rad_sqrt_s", |r| Some(r.arw_rad_sqrt_s)),
    ("truth", |r| Some(r.truth)),
    ("estimate", |r| Some(r.estimate)),
    ("abs_error", |r| Some(r.abs_error)),
    ("rel_error", |r| r.rel_error),
    (FILTER_STD_COLUMN, |r| r.filter_std),
];

/// `rows` as the columns of an `estimates` file (`path` names it in errors), not yet checked
/// finite.
pub(crate) fn estimates_frame(path: &Path, rows: &[EstimateRow]) -> Result<DataFrame, TableError> {
    let mut columns = vec![
        Column::new("sigma_index".into(), column_of(rows, |r| r.sigma_index)),
        Column::new("sigma_rad_s".into(), column_of(rows, |r| r.sigma_rad_s)),
        Column::new(
            "arw_rad_sqrt_s".into(),
            column_of(rows, |r| r.arw_rad_sqrt_s),
        ),
        Column::new("seed".into(), column_of(rows, |r| r.seed)),
        Column::new("pass".into(), column_of(rows, |r| r.pass)),
        named_column(path, "method", rows, |r| r.method)?,
        named_column(path, "solver", rows, |r| r.solver)?,
        named_column(path, "quantity", rows, |r| r.quantity)?,
        named_column(path, UNIT_COLUMN, rows, |r| r.quantity.unit())?,
        Column::new("truth".into(), column_of(rows, |r| r.truth)),
        Column::new("estimate".into(), column_of(rows, |r| r.estimate)),
        Column::new("abs_error".into(), column_of(rows, |r| r.abs_error)),
        optional_float_column("rel_error", rows, |r| r.rel_error),
        optional_float_column(FILTER_STD_COLUMN, rows, |r| r.filter_std),
    ];
    columns.extend(axis_columns(rows, |r| &r.axes));
    frame(path, rows.len(), columns)
}

/// Reads an `estimates` file, checking its schema (missing column, wrong type, nulls outside
/// `rel_error`, NaN = error).
pub fn read_estimates(path: &Path) -> Result<Vec<EstimateRow>, TableError> {
    let df = read_frame(path, "estimates", SPEC)?;
    let c = Columns { path, df: &df };
    let sigma_index = c.u32("sigma_index")?;
    let sigma_rad_s = c.f64("sigma_rad_s")?;
    let arw_rad_sqrt_s = c.f64("arw_rad_sqrt_s")?;
    let seed = c.u32("seed")?;
    let pass = c.u32("pass")?;
    let method = c.named::<Method>("method")?;
    let solver = c.named::<Solver>("solver")?;
    let quantity = c.named::<Quantity>("quantity")?;
    let truth = c.f64("truth")?;
    let estimate = c.f64("estimate")?;
    let abs_error = c.f64("abs_error")?;
    let rel_error = c.opt_f64("rel_error")?;
    let filter_std = c.opt_f64_or_null(FILTER_STD_COLUMN)?;
    let mut axes = read_axes(&c)?.into_iter();
    Ok(method
        .into_iter()
        .zip(solver)
        .zip(quantity)
        .enumerate()
        .map(|(i, ((method, solver), quantity))| EstimateRow {
            sigma_index: sigma_index[i],
            sigma_rad_s: sigma_rad_s[i],
            arw_rad_sqrt_s: arw_rad_sqrt_s[i],
            seed: seed[i],
            pass: pass[i],
            method,
            solver,
            quantity,
            truth: truth[i],
            estimate: estimate[i],
            abs_error: abs_error[i],
            rel_error: rel_error[i],
            filter_std: filter_std[i],
            axes: axes.next().unwrap_or_default(),
        })
        .collect())
}
