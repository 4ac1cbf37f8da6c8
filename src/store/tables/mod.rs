//! Parquet tables of a sweep: `runs`, `estimates`, `summary`, and their checkpoint files.
//!
//! This module owns the on-disk format: the Parquet schema of each table (column names, types,
//! units), atomic writing (a reader never sees a half-written file), reading back with schema
//! validation, the merge of partial files into one table, and the summary
//! statistics over seeds. It knows nothing of the numerics, threads or progress bars: callers
//! hand it rows and paths.
//!
//! Column names are the field names of the row structs. Types: `u32` = UInt32, `f64` = Float64,
//! `String` = String (UTF-8), `Option<f64>` = nullable Float64; the model's enums `Method`,
//! `Solver` and `Quantity` are String columns of their spellings (an unknown spelling is an
//! error when read, naming the file, the column and the value). Files are zstd-compressed.
//! Floats are always finite: writers reject NaN and infinities, readers reject them too.
//! Readers ignore extra columns, except the sweep-axis columns `axis_<name>` (Float64, issue 7):
//! a sweep with axes beyond sigma adds one to `runs`, `estimates` and `summary` (after the
//! documented columns), and the row structs carry them in `axes`. `sigma_index` is the index of
//! the whole grid point (sigma and axis values); the summary groups by it.
//!
//! # `runs` ([`RunRow`]): one row per (sigma, seed, pass, orientation, method)
//!
//! | column | type | unit |
//! |---|---|---|
//! | `sigma_index` | UInt32 | index into the sweep's noise grid |
//! | `sigma_rad_s` | Float64 | rad/s (per-sample gyro noise std) |
//! | `arw_rad_sqrt_s` | Float64 | rad/sqrt(s) (the same noise as angle random walk) |
//! | `seed` | UInt32 | |
//! | `pass` | UInt32 | feedback pass, 0 = first identification |
//! | `orientation` | UInt32 | 1..=K |
//! | `method` | String | `"paper"` or `"traditional"` |
//! | `drift_n_rad_s`, `drift_up_rad_s`, `drift_e_rad_s` | Float64 | rad/s, navigation axes |
//! | `s_d` | Float64 | dimensionless, scalar product S_d(k) |
//! | `fit_rms_dv_e_m_s`, `fit_rms_att_n_rad`, `fit_rms_dv_n_m_s`, `fit_rms_att_e_rad`, `fit_rms_dr_n_m`, `fit_rms_dr_e_m`, `fit_rms_att_up_rad` | nullable Float64 | polynomial-fit residual RMS of each state of X (m/s, rad, m); null for `"traditional"`, and `att_up` null under yaw reset |
//!
//! Keys: [`RUNS_KEY`].
//!
//! # `estimates` ([`EstimateRow`]): one row per (sigma, seed, pass, method, solver, quantity)
//!
//! | column | type | unit |
//! |---|---|---|
//! | `sigma_index`, `sigma_rad_s`, `arw_rad_sqrt_s`, `seed`, `pass`, `method` | as in `runs` | |
//! | `solver`, `quantity` | String | |
//! | `unit` ([`UNIT_COLUMN`]) | String | the unit of `truth`, `estimate`, `abs_error`: `1` (dimensionless), `deg/h`, `deg` |
//! | `truth`, `estimate`, `abs_error` | Float64 | unit of the quantity |
//! | `rel_error` | nullable Float64 | a fraction (not %); null where `truth` == 0 |
//!
//! Keys: [`ESTIMATES_KEY`].
//!
//! # `summary` ([`SummaryRow`]): one row per (sigma, pass, method, solver, quantity)
//!
//! | column | type | meaning |
//! |---|---|---|
//! | [`SUMMARY_KEY`] columns | as in `estimates` | group keys; rows sorted by them (quantities in the model's order) |
//! | `unit` | String | as in `estimates` |
//! | `truth` | Float64 | first truth of the group |
//! | `n` | UInt32 | non-null `rel_error` values |
//! | `n_total` | UInt32 | rows (seeds) in the group |
//! | `<c>_mean`, `<c>_std`, `<c>_sem`, `<c>_rms`, `<c>_min`, `<c>_p05`, `<c>_median`, `<c>_p95`, `<c>_max` for `c` in `rel_error`, `abs_error` | nullable Float64 | sample std (ddof 1); sem = std/sqrt(count); rms = sqrt(mean(x²)); quantiles by linear interpolation (numpy's default) |
//!
//! Nulls of `rel_error` are skipped; a statistic that is undefined (no values; std and sem of a
//! single value) is null, never NaN.
//!
//! # Checkpoints
//!
//! A sweep checkpoints the rows of its finished units in batch files of its own format
//! (`crate::store::batch_file`), each unit's rows checked finite as it finishes
//! ([`check_unit_rows`]). At the end the run's `runs` and `estimates` are written from those
//! rows in plan order ([`write_runs_from`], [`write_estimates_from`]), and [`write_summary`]
//! computes the summary from the written estimates. The partial tables of shards are Parquet
//! files of these tables, which [`merge_parquet`] concatenates; the Parquet checkpoints of
//! earlier versions of fogcal are read with [`read_runs`] and [`read_estimates`].

mod allan;
mod atomic;
mod axes;
mod error;
mod estimates;
mod frame;
mod merge;
mod named;
mod partial;
mod predicted;
mod runs;
mod summary;

pub use allan::{ALLAN_FIT_TERMS, ALLAN_MODELS, AllanRow, read_allan, write_allan};
pub use atomic::{write_atomic, write_bytes_atomic};
pub use axes::{AXIS_PREFIX, AxisColumn, read_axis_columns};
pub use error::TableError;
pub use estimates::{
    ESTIMATES_KEY, EstimateRow, UNIT_COLUMN, read_estimates, write_estimates, write_estimates_from,
};
pub use frame::parquet_rows;
pub use merge::merge_parquet;
pub use named::by_spelling;
pub use partial::check_unit_rows;
pub use predicted::{
    PREDICTION_COLUMNS, PredictedRow, PredictionColumns, read_predicted, read_prediction_columns,
    read_summary_predictions, write_predicted,
};
pub use runs::{RUNS_KEY, RunRow, read_runs, write_runs, write_runs_from};
pub use summary::{
    SUMMARY_KEY, SummaryRow, read_summary, summary_of_verified, write_summary,
    write_summary_of_rows, write_summary_rows, write_summary_with_predictions,
};
pub(crate) use summary::{Summariser, finished as finished_summary};

#[cfg(test)]
mod tests;
