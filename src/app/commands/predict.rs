//! `fogcal predict`: the predicted spread of every estimate of a sweep and its Cramér-Rao bound,
//! without Monte Carlo ([`crate::analysis::predict`]), as text, JSON or `DIR/predicted.parquet`.
//!
//! The output folder follows the rules of the other commands: it may be missing or empty; one
//! that holds an earlier `predicted.parquet` only is overwritten with `--force`; anything else is
//! refused. The table is written atomically.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use serde::Serialize;

use crate::analysis::predict::{self, PointError};
use crate::app::output::{StdoutError, errln, out, outln};
use crate::config::{Config, ConfigError, PAPER_TOML};
use crate::model::names::Named;
use crate::store::tables::{self, PredictedRow, TableError};

/// The file `fogcal predict --out DIR` writes.
pub const PREDICTED_FILE: &str = "predicted.parquet";

/// The arguments of `fogcal predict`.
#[derive(Debug, clap::Args)]
pub struct PredictArgs {
    /// Sweep/configuration file (default: the embedded sweeps/paper.toml).
    pub config: Option<PathBuf>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write DIR/predicted.parquet (every pass).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Overwrite an earlier predicted.parquet in --out.
    #[arg(long, requires = "out")]
    pub force: bool,
}

/// Why `fogcal predict` stops (exit status 2).
#[derive(Debug, thiserror::Error)]
pub enum PredictCommandError {
    /// The output folder cannot be used.
    #[error(transparent)]
    Folder(#[from] crate::store::command_folder::FolderRefusal),
    /// The results cannot be written to stdout.
    #[error(transparent)]
    Stdout(#[from] StdoutError),
    /// The sweep file is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The noiseless chain of a grid point cannot be linearised.
    #[error("cannot predict: {0}")]
    Predict(#[from] PointError),
    /// The table cannot be written.
    #[error(transparent)]
    Table(#[from] TableError),
    /// The output folder is not ours to write.
    #[error("{0}")]
    Refused(String),
    /// The output folder cannot be read or created.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        /// What was tried.
        action: &'static str,
        /// The folder.
        path: PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
}

/// One prediction in `--json` (the columns of `predicted.parquet`, the axes by name).
#[derive(Debug, Serialize)]
struct JsonRow<'a> {
    sigma_index: u32,
    sigma_rad_s: f64,
    arw_rad_sqrt_s: f64,
    pass: u32,
    method: &'static str,
    solver: &'static str,
    quantity: &'static str,
    truth: f64,
    abs_error_std_predicted: f64,
    rel_error_std_predicted: Option<f64>,
    abs_error_std_bound: Option<f64>,
    rel_error_std_bound: Option<f64>,
    axes: BTreeMap<&'a str, &'a crate::config::AxisValue>,
}

#[derive(Debug, Serialize)]
struct JsonReport<'a> {
    sweep: &'a str,
    grid_points: usize,
    rows: Vec<JsonRow<'a>>,
}

fn json_row(r: &PredictedRow) -> JsonRow<'_> {
    JsonRow {
        sigma_index: r.sigma_index,
        sigma_rad_s: r.sigma_rad_s,
        arw_rad_sqrt_s: r.arw_rad_sqrt_s,
        pass: r.pass,
        method: r.method.spelling(),
        solver: r.solver.spelling(),
        quantity: r.quantity.spelling(),
        truth: r.truth,
        abs_error_std_predicted: r.abs_error_std_predicted,
        rel_error_std_predicted: r.rel_error_std_predicted,
        abs_error_std_bound: r.abs_error_std_bound,
        rel_error_std_bound: r.rel_error_std_bound,
        axes: r.axes.iter().map(|(n, v)| (n.as_str(), v)).collect(),
    }
}

/// Runs the command: exit 0, or an error (exit 2) for a bad configuration, a chain that cannot
/// be linearised or an output folder that is not ours.
pub fn run(args: &PredictArgs) -> Result<ExitCode, PredictCommandError> {
    let raw = super::load_raw(
        args.config.as_ref(),
        PAPER_TOML,
        "sweeps/paper.toml (embedded)",
    )?;
    let cfg = Config::validate(raw)?;
    if let Some(dir) = &args.out {
        check_folder(dir, args.force)?;
    }
    let start = Instant::now();
    let rows = predict::predict(&cfg)?;
    let elapsed = start.elapsed().as_secs_f64();
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).map_err(|source| PredictCommandError::Io {
            action: "create",
            path: dir.clone(),
            source,
        })?;
        tables::write_predicted(&dir.join(PREDICTED_FILE), &rows)?;
    }
    if args.json {
        let report = JsonReport {
            sweep: &cfg.name,
            grid_points: cfg.points.len(),
            rows: rows.iter().map(json_row).collect(),
        };
        outln!(
            "{}",
            serde_json::to_string_pretty(&report).expect("report serialises")
        )?;
    } else {
        out!("{}", predict::to_text(&cfg, &rows))?;
    }
    errln!(
        "fogcal predict: sweep {:?}, {} grid points, {} predictions in {elapsed:.2} s",
        cfg.name,
        cfg.points.len(),
        rows.len()
    );
    let sequences = cfg
        .points
        .iter()
        .filter(|p| p.spec.sequence.is_some())
        .count();
    if sequences > 0 {
        errln!(
            "fogcal predict: {sequences} grid points run a table sequence: the prediction covers the static scheme; the Kalman filter reports its own std per estimate (estimates.parquet, column filter_std)"
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The folder rules: missing or empty, or (with `--force`) holding only an earlier
/// `predicted.parquet` (and the temporary file of an interrupted write).
fn check_folder(out: &Path, force: bool) -> Result<(), PredictCommandError> {
    Ok(crate::store::command_folder::check(
        out,
        "predict",
        &[PREDICTED_FILE],
        force,
    )?)
}
