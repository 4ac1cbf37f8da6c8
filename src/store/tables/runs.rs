//! The `runs` table: one row per (sigma, seed, pass, orientation, method).

use crate::config::AxisValue;
use std::path::Path;

use polars::prelude::*;

use super::TableError;
use super::frame::{
    ColumnSpec, Columns, FloatColumns, Kind, axis_columns, column_of, frame, named_column,
    optional_float_column, read_axes, read_frame, stacked_frame, write_frame,
};
use super::merge::{MERGED_ROW_GROUP_ROWS, sink_frame};
use crate::model::spec::Method;

/// One identification of the gyro drift at one orientation.
///
/// Row of the `runs` table: one row per (sigma, seed, pass, orientation, method).
#[derive(Debug, Clone, PartialEq)]
pub struct RunRow {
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
    /// Orientation number, 1..=K.
    pub orientation: u32,
    /// Identification method (`"paper"` or `"traditional"` in the file).
    pub method: Method,
    /// Identified total gyro drift (the pass's compensation undone), north navigation axis, rad/s.
    pub drift_n_rad_s: f64,
    /// Identified total gyro drift (the pass's compensation undone), up navigation axis, rad/s.
    pub drift_up_rad_s: f64,
    /// Identified total gyro drift (the pass's compensation undone), east navigation axis, rad/s.
    pub drift_e_rad_s: f64,
    /// Scalar product S_d(k), dimensionless.
    pub s_d: f64,
    /// Polynomial-fit residual RMS of the east velocity error, m/s; null for `"traditional"`.
    pub fit_rms_dv_e_m_s: Option<f64>,
    /// Polynomial-fit residual RMS of the attitude error about north, rad; null for `"traditional"`.
    pub fit_rms_att_n_rad: Option<f64>,
    /// Polynomial-fit residual RMS of the north velocity error, m/s; null for `"traditional"`.
    pub fit_rms_dv_n_m_s: Option<f64>,
    /// Polynomial-fit residual RMS of the attitude error about east, rad; null for `"traditional"`.
    pub fit_rms_att_e_rad: Option<f64>,
    /// Polynomial-fit residual RMS of the north position error, m; null for `"traditional"`.
    pub fit_rms_dr_n_m: Option<f64>,
    /// Polynomial-fit residual RMS of the east position error, m; null for `"traditional"`.
    pub fit_rms_dr_e_m: Option<f64>,
    /// Polynomial-fit residual RMS of the azimuth error, rad (full model only); null for `"traditional"`.
    pub fit_rms_att_up_rad: Option<f64>,
    /// The sweep axes beyond sigma at this grid point: `(axis_<name>, value)`, one column each.
    pub axes: Vec<(String, AxisValue)>,
}

/// Key columns of the `runs` table (unique per row), the natural sort order of merged files.
pub const RUNS_KEY: &[&str] = &["sigma_index", "seed", "pass", "orientation", "method"];

const SPEC: &[ColumnSpec] = &[
    ("sigma_index", Kind::U32),
    ("sigma_rad_s", Kind::F64),
    ("arw_rad_sqrt_s", Kind::F64),
    ("seed", Kind::U32),
    ("pass", Kind::U32),
    ("orientation", Kind::U32),
    ("method", Kind::Str),
    ("drift_n_rad_s", Kind::F64),
    ("drift_up_rad_s", Kind::F64),
    ("drift_e_rad_s", Kind::F64),
    ("s_d", Kind::F64),
    ("fit_rms_dv_e_m_s", Kind::OptF64),
    ("fit_rms_att_n_rad", Kind::OptF64),
    ("fit_rms_dv_n_m_s", Kind::OptF64),
    ("fit_rms_att_e_rad", Kind::OptF64),
    ("fit_rms_dr_n_m", Kind::OptF64),
    ("fit_rms_dr_e_m", Kind::OptF64),
    ("fit_rms_att_up_rad", Kind::OptF64),
];

/// Writes `rows` to `path` (atomically, zstd Parquet). Errors if a float is NaN or infinite.
pub fn write_runs(path: &Path, rows: &[RunRow]) -> Result<(), TableError> {
    write_frame(path, &mut runs_frame(path, rows)?)
}

/// Writes the `runs` table `path` from `pieces` of rows (each unit's, in the table's order;
/// the first error among them is returned), through the streaming sink of the merged tables:
/// the bytes a merge of files of these rows writes, row groups of 65 536 rows.
pub fn write_runs_from(
    path: &Path,
    pieces: impl IntoIterator<Item = Result<Vec<RunRow>, TableError>>,
) -> Result<(), TableError> {
    let df = stacked_frame(path, pieces, MERGED_ROW_GROUP_ROWS, runs_frame)?;
    sink_frame(path, df)
}

/// The Float64 columns of `runs`, in the order of [`runs_frame`].
pub(crate) const RUNS_FLOATS: &FloatColumns<RunRow> = &[
    ("sigma_rad_s", |r| Some(r.sigma_rad_s)),
    ("arw_rad_sqrt_s", |r| Some(r.arw_rad_sqrt_s)),
    ("drift_n_rad_s", |r| Some(r.drift_n_rad_s)),
    ("drift_up_rad_s", |r| Some(r.drift_up_rad_s)),
    ("drift_e_rad_s", |r| Some(r.drift_e_rad_s)),
    ("s_d", |r| Some(r.s_d)),
    ("fit_rms_dv_e_m_s", |r| r.fit_rms_dv_e_m_s),
    ("fit_rms_att_n_rad", |r| r.fit_rms_att_n_rad),
    ("fit_rms_dv_n_m_s", |r| r.fit_rms_dv_n_m_s),
    ("fit_rms_att_e_rad", |r| r.fit_rms_att_e_rad),
    ("fit_rms_dr_n_m", |r| r.fit_rms_dr_n_m),
    ("fit_rms_dr_e_m", |r| r.fit_rms_dr_e_m),
    ("fit_rms_att_up_rad", |r| r.fit_rms_att_up_rad),
];

/// `rows` as the columns of a `runs` file (`path` names it in errors), not yet checked finite.
pub(crate) fn runs_frame(path: &Path, rows: &[RunRow]) -> Result<DataFrame, TableError> {
    let mut columns = vec![
        Column::new("sigma_index".into(), column_of(rows, |r| r.sigma_index)),
        Column::new("sigma_rad_s".into(), column_of(rows, |r| r.sigma_rad_s)),
        Column::new(
            "arw_rad_sqrt_s".into(),
            column_of(rows, |r| r.arw_rad_sqrt_s),
        ),
        Column::new("seed".into(), column_of(rows, |r| r.seed)),
        Column::new("pass".into(), column_of(rows, |r| r.pass)),
        Column::new("orientation".into(), column_of(rows, |r| r.orientation)),
        named_column(path, "method", rows, |r| r.method)?,
        Column::new("drift_n_rad_s".into(), column_of(rows, |r| r.drift_n_rad_s)),
        Column::new(
            "drift_up_rad_s".into(),
            column_of(rows, |r| r.drift_up_rad_s),
        ),
        Column::new("drift_e_rad_s".into(), column_of(rows, |r| r.drift_e_rad_s)),
        Column::new("s_d".into(), column_of(rows, |r| r.s_d)),
        optional_float_column("fit_rms_dv_e_m_s", rows, |r| r.fit_rms_dv_e_m_s),
        optional_float_column("fit_rms_att_n_rad", rows, |r| r.fit_rms_att_n_rad),
        optional_float_column("fit_rms_dv_n_m_s", rows, |r| r.fit_rms_dv_n_m_s),
        optional_float_column("fit_rms_att_e_rad", rows, |r| r.fit_rms_att_e_rad),
        optional_float_column("fit_rms_dr_n_m", rows, |r| r.fit_rms_dr_n_m),
        optional_float_column("fit_rms_dr_e_m", rows, |r| r.fit_rms_dr_e_m),
        optional_float_column("fit_rms_att_up_rad", rows, |r| r.fit_rms_att_up_rad),
    ];
    columns.extend(axis_columns(rows, |r| &r.axes));
    frame(path, rows.len(), columns)
}

/// Reads a `runs` file, checking its schema (missing column, wrong type, nulls, NaN = error).
pub fn read_runs(path: &Path) -> Result<Vec<RunRow>, TableError> {
    let df = read_frame(path, "runs", SPEC)?;
    let c = Columns { path, df: &df };
    let sigma_index = c.u32("sigma_index")?;
    let sigma_rad_s = c.f64("sigma_rad_s")?;
    let arw_rad_sqrt_s = c.f64("arw_rad_sqrt_s")?;
    let seed = c.u32("seed")?;
    let pass = c.u32("pass")?;
    let orientation = c.u32("orientation")?;
    let method = c.named::<Method>("method")?;
    let drift_n_rad_s = c.f64("drift_n_rad_s")?;
    let drift_up_rad_s = c.f64("drift_up_rad_s")?;
    let drift_e_rad_s = c.f64("drift_e_rad_s")?;
    let s_d = c.f64("s_d")?;
    let fit_rms_dv_e_m_s = c.opt_f64("fit_rms_dv_e_m_s")?;
    let fit_rms_att_n_rad = c.opt_f64("fit_rms_att_n_rad")?;
    let fit_rms_dv_n_m_s = c.opt_f64("fit_rms_dv_n_m_s")?;
    let fit_rms_att_e_rad = c.opt_f64("fit_rms_att_e_rad")?;
    let fit_rms_dr_n_m = c.opt_f64("fit_rms_dr_n_m")?;
    let fit_rms_dr_e_m = c.opt_f64("fit_rms_dr_e_m")?;
    let fit_rms_att_up_rad = c.opt_f64("fit_rms_att_up_rad")?;
    let mut axes = read_axes(&c)?.into_iter();
    Ok(method
        .into_iter()
        .enumerate()
        .map(|(i, method)| RunRow {
            sigma_index: sigma_index[i],
            sigma_rad_s: sigma_rad_s[i],
            arw_rad_sqrt_s: arw_rad_sqrt_s[i],
            seed: seed[i],
            pass: pass[i],
            orientation: orientation[i],
            method,
            drift_n_rad_s: drift_n_rad_s[i],
            drift_up_rad_s: drift_up_rad_s[i],
            drift_e_rad_s: drift_e_rad_s[i],
            s_d: s_d[i],
            fit_rms_dv_e_m_s: fit_rms_dv_e_m_s[i],
            fit_rms_att_n_rad: fit_rms_att_n_rad[i],
            fit_rms_dv_n_m_s: fit_rms_dv_n_m_s[i],
            fit_rms_att_e_rad: fit_rms_att_e_rad[i],
            fit_rms_dr_n_m: fit_rms_dr_n_m[i],
            fit_rms_dr_e_m: fit_rms_dr_e_m[i],
            fit_rms_att_up_rad: fit_rms_att_up_rad[i],
            axes: axes.next().unwrap_or_default(),
        })
        .collect())
}
