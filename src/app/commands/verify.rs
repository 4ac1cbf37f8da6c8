//! `fogcal verify`: the chain without noise, every quantity's error pass by pass (the paper's
//! section 3). Exit status 1 when the last pass misses the tolerance.

use crate::app::output::{errln, out, outln};
use std::path::PathBuf;
use std::process::ExitCode;

use crate::analysis::verify::{self, PAPER_TOLERANCE_PCT};
use crate::app::error::Error;
use crate::config::{Config, PAPER_TOML};
use crate::model::calibration::Solver;

/// The arguments of `fogcal verify`.
#[derive(Debug, clap::Args)]
pub struct VerifyArgs {
    /// Sweep/configuration file (default: the embedded sweeps/paper.toml).
    pub config: Option<PathBuf>,
    /// Override identification.solver.
    #[arg(long, value_parser = parse_solver)]
    pub solver: Option<Solver>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// The grid point to verify, its `sigma_index` in the tables (a sweep with axes has several:
    /// `fogcal run` prints the grid; noise levels do not matter here, other axes do).
    #[arg(long, default_value_t = 0)]
    pub point: usize,
    /// Largest accepted relative error of the last pass, % (a number > 0).
    #[arg(long, default_value_t = PAPER_TOLERANCE_PCT, value_parser = parse_tolerance_pct)]
    pub tolerance_pct: f64,
}

/// `--solver` names no solver.
#[derive(Debug, thiserror::Error)]
#[error("unknown solver {0:?}: use closed-form, least-squares or vector")]
pub struct UnknownSolver(String);

/// `--tolerance-pct` is not a positive number.
#[derive(Debug, thiserror::Error)]
#[error(
    "{0:?} is not a tolerance: give a percentage > 0, e.g. 1e-4 (a tolerance of 0 or less fails every quantity)"
)]
pub struct BadTolerance(String);

/// A tolerance in percent: finite and > 0 (clap's value parser: its error is clap's, exit 2).
fn parse_tolerance_pct(s: &str) -> Result<f64, BadTolerance> {
    match s.parse::<f64>() {
        Ok(x) if x > 0.0 && x.is_finite() => Ok(x),
        _ => Err(BadTolerance(s.to_string())),
    }
}

/// A solver by its name (clap's value parser: its error goes into clap's message).
fn parse_solver(s: &str) -> Result<Solver, UnknownSolver> {
    Solver::ALL
        .into_iter()
        .find(|x| x.name() == s)
        .ok_or_else(|| UnknownSolver(s.to_string()))
}

/// Runs the command.
pub fn run(args: VerifyArgs) -> Result<ExitCode, Error> {
    let mut raw = super::load_raw(
        args.config.as_ref(),
        PAPER_TOML,
        "sweeps/paper.toml (embedded)",
    )?;
    if let Some(s) = args.solver {
        raw.identification.solver = s;
    }
    let cfg = Config::validate(raw)?;
    if args.point >= cfg.points.len() {
        return Err(Error::NoSuchPoint {
            point: args.point,
            name: cfg.name.clone(),
            points: cfg.points.len(),
        });
    }
    let report = verify::verify(&cfg, args.point)?;
    if args.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&report).expect("report serialises")
        )?;
    } else {
        out!("{}", report.to_text())?;
    }
    let failures = report.failures(args.tolerance_pct);
    if failures.is_empty() {
        return Ok(ExitCode::SUCCESS);
    }
    errln!(
        "fogcal verify: {} quantities exceed {:e} % in the last pass:",
        failures.len(),
        args.tolerance_pct
    );
    for f in failures {
        errln!("  {f}");
    }
    Ok(ExitCode::from(1))
}
