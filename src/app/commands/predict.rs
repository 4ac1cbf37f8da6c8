//! The `fogcal predict` command: the predicted spread of every estimate of a sweep and its
//! Cramér-Rao bound, without Monte Carlo ([`crate::analysis::predict`]), as text, JSON or
//! `DIR/predicted.parquet`.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use serde::Serialize;

use crate::analysis::predict;
use crate::config::{Config, PAPER_TOML, RawConfig};
use crate::error::Error;
use crate::store::tables::{self, PredictedRow};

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
}

/// One prediction in `--json` (the columns of `predicted.parquet`, the axes by name).
#[derive(Debug, Serialize)]
struct JsonRow<'a> {
    sigma_index: u32,
    sigma_rad_s: f64,
    arw_rad_sqrt_s: f64,
    pass: u32,
    method: &'a str,
    solver: &'a str,
    quantity: &'a str,
    truth: f64,
    abs_error_std_predicted: f64,
    rel_error_std_predicted: Option<f64>,
    abs_error_std_bound: Option<f64>,
    rel_error_std_bound: Option<f64>,
    axes: BTreeMap<&'a str, f64>,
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
        method: &r.method,
        solver: &r.solver,
        quantity: &r.quantity,
        truth: r.truth,
        abs_error_std_predicted: r.abs_error_std_predicted,
        rel_error_std_predicted: r.rel_error_std_predicted,
        abs_error_std_bound: r.abs_error_std_bound,
        rel_error_std_bound: r.rel_error_std_bound,
        axes: r.axes.iter().map(|(n, v)| (n.as_str(), *v)).collect(),
    }
}

/// Runs the command: exit 0, or an error (exit 2) for a bad configuration, a chain that cannot
/// be computed or an unwritable output folder.
pub fn run(args: &PredictArgs) -> Result<ExitCode, Error> {
    let raw = match &args.config {
        Some(p) => RawConfig::from_file(p)?,
        None => RawConfig::from_toml(PAPER_TOML, "sweeps/paper.toml (embedded)")?,
    };
    let cfg = Config::validate(raw)?;
    let start = Instant::now();
    let rows = predict::predict(&cfg).map_err(|e| Error::Other(format!("cannot predict: {e}")))?;
    let elapsed = start.elapsed().as_secs_f64();
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).map_err(|e| {
            Error::Other(format!("cannot create the output folder {}: {e}", dir.display()))
        })?;
        tables::write_predicted(&dir.join("predicted.parquet"), &rows)
            .map_err(|e| Error::Other(e.to_string()))?;
    }
    if args.json {
        let report = JsonReport {
            sweep: &cfg.name,
            grid_points: cfg.points.len(),
            rows: rows.iter().map(json_row).collect(),
        };
        println!(
            "{}",
            serde_json::to_string_pretty(&report).expect("report serialises")
        );
    } else {
        print!("{}", predict::to_text(&cfg, &rows));
    }
    eprintln!(
        "fogcal predict: sweep {:?}, {} grid points, {} predictions in {elapsed:.2} s",
        cfg.name,
        cfg.points.len(),
        rows.len()
    );
    Ok(ExitCode::SUCCESS)
}
