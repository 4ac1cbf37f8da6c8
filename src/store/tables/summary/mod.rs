//! The `summary` table: error statistics of the `estimates` table per (sigma, pass, method,
//! solver, quantity), over seeds.
//!
//! The statistics are fogcal's own ([`statistics`]: sorted values, compensated sums), from
//! rows: a run's as it writes its `estimates` ([`Summariser`], fed by
//! `crate::store::assemble`), a merge's or an `estimates` file's read back in slices of one row
//! group ([`write_summary`], [`summary_of_verified`]); both give the same bits for the same rows.
//! The rows are sorted by [`SUMMARY_KEY`] (method and solver by their spellings, quantities in
//! the model's order), with the quantity's `unit` column and the mean of the Kalman filter's
//! own std (`filter_std_mean`); any NaN or infinity is refused before writing; [`read_summary`]
//! reads the file back.

mod statistics;

pub(crate) use statistics::Summariser;
use statistics::{GroupKey, Observation};

use crate::config::AxisValue;
use std::cmp::Ordering;
use std::path::Path;

use polars::prelude::*;

use super::TableError;
use super::estimates::{FILTER_STD_COLUMN, SPEC as ESTIMATES_SPEC, UNIT_COLUMN};
use super::frame::{
    ColumnSpec, Columns, Kind, axis_columns, axis_names, checksum_columns, column_of, frame,
    guarded, open_footer, read_axes, read_footer, read_frame, validate_schema, verify_checksum,
    write_frame,
};
use super::merge::MERGED_ROW_GROUP_ROWS;
use super::named::by_spelling;
use crate::model::calibration::Solver;
use crate::model::coefficients::Quantity;
use crate::model::names::Named;
use crate::model::spec::Method;

/// One group of the `summary` table: statistics over seeds of the errors of one quantity.
///
/// Statistics of `rel_error` skip its nulls (truth 0); a statistic is `None` where it is
/// undefined (every value null; `std`/`sem` of fewer than two values), never NaN.
#[derive(Debug, Clone, PartialEq)]
pub struct SummaryRow {
    /// Index into the sweep's noise grid.
    pub sigma_index: u32,
    /// Per-sample gyro noise standard deviation, rad/s.
    pub sigma_rad_s: f64,
    /// The same noise as angle random walk, rad/sqrt(s).
    pub arw_rad_sqrt_s: f64,
    /// Feedback pass, 0 = first identification.
    pub pass: u32,
    /// Identification method.
    pub method: Method,
    /// Solver.
    pub solver: Solver,
    /// Estimated quantity.
    pub quantity: Quantity,
    /// True value of the quantity (the first of the group; it is the same for every seed).
    pub truth: f64,
    /// Number of non-null `rel_error` values in the group.
    pub n: u32,
    /// Number of rows (seeds) in the group.
    pub n_total: u32,
    /// Mean of `rel_error`.
    pub rel_error_mean: Option<f64>,
    /// Sample standard deviation (ddof = 1) of `rel_error`.
    pub rel_error_std: Option<f64>,
    /// Standard error of the mean, `rel_error_std / sqrt(n)`.
    pub rel_error_sem: Option<f64>,
    /// Root mean square, `sqrt(mean(rel_error^2))`.
    pub rel_error_rms: Option<f64>,
    /// Smallest `rel_error`.
    pub rel_error_min: Option<f64>,
    /// 5 % quantile (linear interpolation, numpy's default).
    pub rel_error_p05: Option<f64>,
    /// Median (the 50 % quantile).
    pub rel_error_median: Option<f64>,
    /// 95 % quantile (linear interpolation).
    pub rel_error_p95: Option<f64>,
    /// Largest `rel_error`.
    pub rel_error_max: Option<f64>,
    /// Mean of `abs_error` (unit of the quantity); this and the next ones as for `rel_error`,
    /// over `n_total` values.
    pub abs_error_mean: Option<f64>,
    /// Sample standard deviation (ddof = 1) of `abs_error`.
    pub abs_error_std: Option<f64>,
    /// Standard error of the mean of `abs_error`.
    pub abs_error_sem: Option<f64>,
    /// Root mean square of `abs_error`.
    pub abs_error_rms: Option<f64>,
    /// Smallest `abs_error`.
    pub abs_error_min: Option<f64>,
    /// 5 % quantile of `abs_error`.
    pub abs_error_p05: Option<f64>,
    /// Median of `abs_error`.
    pub abs_error_median: Option<f64>,
    /// 95 % quantile of `abs_error`.
    pub abs_error_p95: Option<f64>,
    /// Largest `abs_error`.
    pub abs_error_max: Option<f64>,
    /// Mean over the group's rows of the Kalman filter's own standard deviation of the estimate
    /// (`filter_std` of `estimates`, unit of the quantity): set beside `abs_error_std`, the Monte
    /// Carlo spread, it says whether the filter knows its error. `None` for every method but
    /// `kalman`, and for a summary written before this column.
    pub filter_std_mean: Option<f64>,
    /// The sweep axes beyond sigma of the group's grid point: `(axis_<name>, value)`.
    pub axes: Vec<(String, AxisValue)>,
}

/// Group keys of the `summary` table, which is sorted by them (in this order).
pub const SUMMARY_KEY: &[&str] = &[
    "sigma_index",
    "sigma_rad_s",
    "arw_rad_sqrt_s",
    "pass",
    "method",
    "solver",
    "quantity",
];

/// The summary column of the mean of the estimates' `filter_std` ([`SummaryRow::filter_std_mean`]).
const FILTER_STD_MEAN_COLUMN: &str = "filter_std_mean";

/// The summary columns of the error columns summarised (`rel_error`, `abs_error`):
/// `<column>_<statistic>`.
const STAT_COLUMNS: [[&str; 9]; 2] = [
    [
        "rel_error_mean",
        "rel_error_std",
        "rel_error_sem",
        "rel_error_rms",
        "rel_error_min",
        "rel_error_p05",
        "rel_error_median",
        "rel_error_p95",
        "rel_error_max",
    ],
    [
        "abs_error_mean",
        "abs_error_std",
        "abs_error_sem",
        "abs_error_rms",
        "abs_error_min",
        "abs_error_p05",
        "abs_error_median",
        "abs_error_p95",
        "abs_error_max",
    ],
];

/// The nine statistics of one error column, in the order of [`STAT_COLUMNS`].
type Stats = [Option<f64>; 9];

/// The group key, truth and counts of a summary row.
struct Head {
    sigma_index: u32,
    sigma_rad_s: f64,
    arw_rad_sqrt_s: f64,
    pass: u32,
    method: Method,
    solver: Solver,
    quantity: Quantity,
    truth: f64,
    n: u32,
    n_total: u32,
}

/// Reads the key, truth and count columns of a summary file's frame.
fn read_heads(c: &Columns<'_>) -> Result<Vec<Head>, TableError> {
    let sigma_index = c.u32("sigma_index")?;
    let sigma_rad_s = c.f64("sigma_rad_s")?;
    let arw_rad_sqrt_s = c.f64("arw_rad_sqrt_s")?;
    let pass = c.u32("pass")?;
    let method = c.named::<Method>("method")?;
    let solver = c.named::<Solver>("solver")?;
    let quantity = c.named::<Quantity>("quantity")?;
    let truth = c.f64("truth")?;
    let n = c.u32("n")?;
    let n_total = c.u32("n_total")?;
    Ok((0..c.df.height())
        .map(|i| Head {
            sigma_index: sigma_index[i],
            sigma_rad_s: sigma_rad_s[i],
            arw_rad_sqrt_s: arw_rad_sqrt_s[i],
            pass: pass[i],
            method: method[i],
            solver: solver[i],
            quantity: quantity[i],
            truth: truth[i],
            n: n[i],
            n_total: n_total[i],
        })
        .collect())
}

impl SummaryRow {
    /// [`Self::filter_std_mean`] in the unit of `rel_error_std` (over |truth|, as the relative
    /// error's std is the absolute one's over |truth|; a fraction, not percent) where `relative`,
    /// else in that of `abs_error_std`.
    pub fn filter_std_in(&self, relative: bool) -> Option<f64> {
        let f = self.filter_std_mean?;
        Some(if relative { f / self.truth.abs() } else { f })
    }

    /// The row of a group: its head, the statistics of `rel_error` (`r`) and `abs_error`
    /// (`a`), the mean filter std, its axis values.
    fn new(
        h: Head,
        (r, a): (Stats, Stats),
        filter_std_mean: Option<f64>,
        axes: Vec<(String, AxisValue)>,
    ) -> Self {
        Self {
            sigma_index: h.sigma_index,
            sigma_rad_s: h.sigma_rad_s,
            arw_rad_sqrt_s: h.arw_rad_sqrt_s,
            pass: h.pass,
            method: h.method,
            solver: h.solver,
            quantity: h.quantity,
            truth: h.truth,
            n: h.n,
            n_total: h.n_total,
            rel_error_mean: r[0],
            rel_error_std: r[1],
            rel_error_sem: r[2],
            rel_error_rms: r[3],
            rel_error_min: r[4],
            rel_error_p05: r[5],
            rel_error_median: r[6],
            rel_error_p95: r[7],
            rel_error_max: r[8],
            abs_error_mean: a[0],
            abs_error_std: a[1],
            abs_error_sem: a[2],
            abs_error_rms: a[3],
            abs_error_min: a[4],
            abs_error_p05: a[5],
            abs_error_median: a[6],
            abs_error_p95: a[7],
            abs_error_max: a[8],
            filter_std_mean,
            axes,
        }
    }

    fn stats(&self, column: usize) -> Stats {
        if column == 0 {
            [
                self.rel_error_mean,
                self.rel_error_std,
                self.rel_error_sem,
                self.rel_error_rms,
                self.rel_error_min,
                self.rel_error_p05,
                self.rel_error_median,
                self.rel_error_p95,
                self.rel_error_max,
            ]
        } else {
            [
                self.abs_error_mean,
                self.abs_error_std,
                self.abs_error_sem,
                self.abs_error_rms,
                self.abs_error_min,
                self.abs_error_p05,
                self.abs_error_median,
                self.abs_error_p95,
                self.abs_error_max,
            ]
        }
    }

    fn key_cmp(&self, o: &Self) -> Ordering {
        self.sigma_index
            .cmp(&o.sigma_index)
            .then(self.sigma_rad_s.total_cmp(&o.sigma_rad_s))
            .then(self.arw_rad_sqrt_s.total_cmp(&o.arw_rad_sqrt_s))
            .then(self.pass.cmp(&o.pass))
            .then_with(|| by_spelling(self.method, o.method))
            .then_with(|| by_spelling(self.solver, o.solver))
            .then(self.quantity.cmp(&o.quantity))
    }
}

fn spec() -> Vec<ColumnSpec> {
    let mut v: Vec<ColumnSpec> = vec![
        ("sigma_index", Kind::U32),
        ("sigma_rad_s", Kind::F64),
        ("arw_rad_sqrt_s", Kind::F64),
        ("pass", Kind::U32),
        ("method", Kind::Str),
        ("solver", Kind::Str),
        ("quantity", Kind::Str),
        ("truth", Kind::F64),
        ("n", Kind::U32),
        ("n_total", Kind::U32),
    ];
    for names in STAT_COLUMNS {
        v.extend(names.map(|name| (name, Kind::OptF64)));
    }
    v
}

/// Computes `summary.parquet` from an `estimates` file: groups by [`SUMMARY_KEY`], computes for
/// `rel_error` and `abs_error` mean, sample std (ddof 1), sem = std/sqrt(n), rms =
/// sqrt(mean(x^2)), min, p05, median, p95, max (quantiles with linear interpolation; fogcal's
/// own statistics, of the rows read in slices), and writes the rows sorted by the keys to
/// `output`, atomically.
///
/// Undefined statistics are null, never NaN; a NaN or infinity produced from the input (only
/// possible from a file not written by [`super::write_estimates`]) is an error.
///
/// The summary has the four prediction columns of issue 15 ([`super::PREDICTION_COLUMNS`]),
/// all null here; [`write_summary_with_predictions`] fills them.
pub fn write_summary(estimates: &Path, output: &Path) -> Result<(), TableError> {
    write_summary_with_predictions(estimates, output, &[])
}

/// [`write_summary`], with the prediction columns taken from `predictions` (matched on grid
/// point, pass, method, solver and quantity; null for a row without one):
/// `predicted::insert_prediction_columns`.
pub fn write_summary_with_predictions(
    estimates: &Path,
    output: &Path,
    predictions: &[super::PredictedRow],
) -> Result<(), TableError> {
    summarise(estimates, output, predictions, Verify::Content)
}

/// The rows of the summary of an `estimates` file whose content checksum the caller has just
/// verified ([`super::merge_parquet`] verifies what it writes; its schema is checked, its rows
/// are not decoded a second time for the checksum), without their prediction columns: the
/// statistics, which [`write_summary_of_rows`] then writes with the predictions (so that they
/// can be computed before the predictions are ready).
pub fn summary_of_verified(estimates: &Path) -> Result<Vec<SummaryRow>, TableError> {
    compute_summary(estimates, Verify::SchemaOnly)
}

/// Writes the summary `rows` ([`summary_of_verified`]) to `output`, atomically, their
/// prediction columns taken from `predictions` as in [`write_summary_with_predictions`].
pub fn write_summary_of_rows(
    output: &Path,
    rows: &[SummaryRow],
    predictions: &[super::PredictedRow],
) -> Result<(), TableError> {
    let mut df = summary_frame(output, rows)?;
    super::predicted::insert_prediction_columns(output, &mut df, rows, predictions)?;
    super::merge::sink_frame(output, df)
}

/// How much of the `estimates` file [`summarise`] checks before it groups the rows.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Verify {
    /// Schema and content checksum.
    Content,
    /// Schema only (the content was verified by the caller).
    SchemaOnly,
}

fn summarise(
    estimates: &Path,
    output: &Path,
    predictions: &[super::PredictedRow],
    verify: Verify,
) -> Result<(), TableError> {
    let rows = compute_summary(estimates, verify)?;
    write_summary_of_rows(output, &rows, predictions)
}

fn compute_summary(estimates: &Path, verify: Verify) -> Result<Vec<SummaryRow>, TableError> {
    let columns = checked_columns(estimates, verify)?;
    finished(estimates, summarise_file(estimates, &columns)?)
}

/// The rows of `summariser` ([`Summariser::finish`]), refused if a statistic is not finite
/// (`estimates` names the table they come from).
pub(crate) fn finished(
    estimates: &Path,
    summariser: Summariser,
) -> Result<Vec<SummaryRow>, TableError> {
    let rows = summariser.finish();
    check_finite_statistics(estimates, &rows)?;
    Ok(rows)
}

/// The columns of an `estimates` file that the summary reads beyond those every such file has.
struct EstimatesColumns {
    /// Its rows (from its footer).
    rows: usize,
    /// Its sweep-axis columns.
    axes: Vec<String>,
    /// Whether it has `filter_std` (the tables written before issue 17 have not).
    filter_std: bool,
}

/// Checks the schema and (with [`Verify::Content`]) the content checksum of an `estimates` file
/// (the slices [`summarise_file`] decodes are checked for neither); its rows and the columns it
/// has beyond the spec's.
fn checked_columns(estimates: &Path, verify: Verify) -> Result<EstimatesColumns, TableError> {
    let footer = read_footer(estimates)?;
    validate_schema(estimates, "estimates", &footer.schema, ESTIMATES_SPEC)?;
    if verify == Verify::Content {
        let columns = checksum_columns(&footer.schema, ESTIMATES_SPEC);
        let columns: Vec<&str> = columns.iter().map(String::as_str).collect();
        verify_checksum(estimates, &columns)?;
    }
    Ok(EstimatesColumns {
        rows: footer.rows,
        axes: axis_names(&footer.schema),
        filter_std: footer.schema.get(FILTER_STD_COLUMN).is_some(),
    })
}

/// Rows of an `estimates` file read at a time by [`summarise_file`]: one row group of the
/// tables fogcal writes, so that the memory is bounded whatever the size of the file.
const SLICE_ROWS: usize = MERGED_ROW_GROUP_ROWS;

/// The summary of the `estimates` file (its schema checked: `found`), read in slices of
/// [`SLICE_ROWS`] rows, values as stored (NaN included, for the finiteness check to name; a
/// null truth of a foreign file becomes NaN, a null `abs_error` is skipped like a null
/// `rel_error`).
fn summarise_file(estimates: &Path, found: &EstimatesColumns) -> Result<Summariser, TableError> {
    let rows = found.rows;
    let columns: Vec<String> = SUMMARY_KEY
        .iter()
        .chain(&["truth", "abs_error", "rel_error"])
        .map(|c| c.to_string())
        .chain(found.filter_std.then(|| FILTER_STD_COLUMN.to_string()))
        .chain(found.axes.iter().cloned())
        .collect();
    let mut summariser = Summariser::default();
    for offset in (0..rows).step_by(SLICE_ROWS) {
        let (_, reader) = open_footer(estimates)?;
        let slice = (offset, SLICE_ROWS.min(rows - offset));
        let df = guarded(estimates, || {
            reader
                .with_columns(Some(columns.clone()))
                .with_slice(Some(slice))
                .finish()
        })?;
        add_frame(
            &mut summariser,
            &Columns {
                path: estimates,
                df: &df,
            },
            found,
        )?;
    }
    Ok(summariser)
}

/// Adds the rows of the frame `c` of estimates columns to `summariser`.
fn add_frame(
    summariser: &mut Summariser,
    c: &Columns<'_>,
    found: &EstimatesColumns,
) -> Result<(), TableError> {
    let sigma_index = c.u32("sigma_index")?;
    let sigma_rad_s = c.raw_f64("sigma_rad_s")?;
    let arw_rad_sqrt_s = c.raw_f64("arw_rad_sqrt_s")?;
    let pass = c.u32("pass")?;
    let method = c.named::<Method>("method")?;
    let solver = c.named::<Solver>("solver")?;
    let quantity = c.named::<Quantity>("quantity")?;
    let truth = c.raw_f64("truth")?;
    let abs_error = c.raw_f64("abs_error")?;
    let rel_error = c.raw_f64("rel_error")?;
    let filter_std = match found.filter_std {
        true => c.raw_f64(FILTER_STD_COLUMN)?,
        false => vec![None; c.df.height()],
    };
    let axes = found
        .axes
        .iter()
        .map(|name| Ok((name, c.axis_values(name)?)))
        .collect::<Result<Vec<_>, TableError>>()?;
    let bits = |x: Option<f64>| x.unwrap_or(f64::NAN).to_bits();
    for i in 0..c.df.height() {
        let key = GroupKey {
            sigma_index: sigma_index[i],
            sigma_rad_s: bits(sigma_rad_s[i]),
            arw_rad_sqrt_s: bits(arw_rad_sqrt_s[i]),
            pass: pass[i],
            method: method[i],
            solver: solver[i],
            quantity: quantity[i],
        };
        let o = Observation {
            truth: truth[i].unwrap_or(f64::NAN),
            rel_error: rel_error[i],
            abs_error: abs_error[i],
            filter_std: filter_std[i],
        };
        let axes_of_row = || {
            axes.iter()
                .map(|(name, values)| ((*name).clone(), values[i].clone()))
                .collect()
        };
        summariser.add(key, o, axes_of_row);
    }
    Ok(())
}

/// No NaN or infinity may reach the file: an error names the group and the statistic.
fn check_finite_statistics(estimates: &Path, rows: &[SummaryRow]) -> Result<(), TableError> {
    for row in rows {
        let truth = [("truth", Some(row.truth))];
        let stats = STAT_COLUMNS
            .iter()
            .enumerate()
            .flat_map(|(ci, names)| names.iter().copied().zip(row.stats(ci)));
        let filter_std = [(FILTER_STD_MEAN_COLUMN, row.filter_std_mean)];
        for (name, v) in truth.into_iter().chain(stats).chain(filter_std) {
            if let Some(v) = v.filter(|v| !v.is_finite()) {
                return Err(TableError::NonFiniteStatistic {
                    path: estimates.to_path_buf(),
                    statistic: name,
                    group: format!(
                        "sigma_index={} pass={} method={} solver={} quantity={}",
                        row.sigma_index, row.pass, row.method, row.solver, row.quantity
                    ),
                    value: v,
                });
            }
        }
    }
    Ok(())
}

/// Writes summary rows to `path` (atomically, zstd Parquet) in the given order.
/// (Without the prediction columns: a table of [`SummaryRow`]s only.)
pub fn write_summary_rows(path: &Path, rows: &[SummaryRow]) -> Result<(), TableError> {
    let mut df = summary_frame(path, rows)?;
    write_frame(path, &mut df)
}

/// The columns of the summary rows, in table order (`axis_*` last).
fn summary_frame(path: &Path, rows: &[SummaryRow]) -> Result<DataFrame, TableError> {
    let h = rows.len();
    let mut columns = vec![
        Column::new("sigma_index".into(), column_of(rows, |r| r.sigma_index)),
        Column::new("sigma_rad_s".into(), column_of(rows, |r| r.sigma_rad_s)),
        Column::new(
            "arw_rad_sqrt_s".into(),
            column_of(rows, |r| r.arw_rad_sqrt_s),
        ),
        Column::new("pass".into(), column_of(rows, |r| r.pass)),
        Column::new("method".into(), column_of(rows, |r| r.method.spelling())),
        Column::new("solver".into(), column_of(rows, |r| r.solver.spelling())),
        Column::new(
            "quantity".into(),
            column_of(rows, |r| r.quantity.spelling()),
        ),
        Column::new(
            UNIT_COLUMN.into(),
            column_of(rows, |r| r.quantity.unit().spelling()),
        ),
        Column::new("truth".into(), column_of(rows, |r| r.truth)),
        Column::new("n".into(), column_of(rows, |r| r.n)),
        Column::new("n_total".into(), column_of(rows, |r| r.n_total)),
    ];
    for (ci, names) in STAT_COLUMNS.iter().enumerate() {
        for (si, name) in names.iter().enumerate() {
            let values: Vec<Option<f64>> = rows.iter().map(|r| r.stats(ci)[si]).collect();
            columns.push(Column::new((*name).into(), values));
        }
    }
    columns.push(Column::new(
        FILTER_STD_MEAN_COLUMN.into(),
        column_of(rows, |r| r.filter_std_mean),
    ));
    columns.extend(axis_columns(rows, |r| &r.axes));
    frame(path, h, columns)
}

/// Reads a `summary` file, checking its schema.
pub fn read_summary(path: &Path) -> Result<Vec<SummaryRow>, TableError> {
    let spec = spec();
    let df = read_frame(path, "summary", &spec)?;
    let c = Columns { path, df: &df };
    let heads = read_heads(&c)?;
    let mut axes = read_axes(&c)?.into_iter();
    // [error column][statistic][row]
    let mut stats: Vec<Vec<Vec<Option<f64>>>> = Vec::new();
    for names in STAT_COLUMNS {
        let mut per_stat = Vec::new();
        for name in names {
            per_stat.push(c.opt_f64(name)?);
        }
        stats.push(per_stat);
    }
    let of = |ci: usize, i: usize| -> Stats { std::array::from_fn(|si| stats[ci][si][i]) };
    // A summary written before the column reads as null, as for every method but `kalman`.
    let filter_std = c.opt_f64_or_null(FILTER_STD_MEAN_COLUMN)?;
    Ok(heads
        .into_iter()
        .zip(filter_std)
        .enumerate()
        .map(|(i, (h, f))| {
            let stats = (of(0, i), of(1, i));
            SummaryRow::new(h, stats, f, axes.next().unwrap_or_default())
        })
        .collect())
}
