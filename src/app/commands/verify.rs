//! `fogcal verify`: the chain without noise, every quantity's error pass by pass (the paper's
//! section 3). Exit status 1 when the last pass misses the tolerance.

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
    /// Largest accepted relative error of the last pass, %.
    #[arg(long, default_value_t = PAPER_TOLERANCE_PCT)]
    pub tolerance_pct: f64,
}

/// `--solver` names no solver.
#[derive(Debug, thiserror::Error)]
#[error("unknown solver {0:?}: use closed-form, least-squares or vector")]
pub struct UnknownSolver(String);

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
    let report = verify::verify(&cfg)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).expect("report serialises")
        );
    } else {
        print!("{}", report.to_text());
    }
    let failures = report.failures(args.tolerance_pct);
    if failures.is_empty() {
        return Ok(ExitCode::SUCCESS);
    }
    eprintln!(
        "fogcal verify: {} quantities exceed {:e} % in the last pass:",
        failures.len(),
        args.tolerance_pct
    );
    for f in failures {
        eprintln!("  {f}");
    }
    Ok(ExitCode::from(1))
}
