//! The command line: argument parsing and the commands' plumbing (files, exit codes). The
//! numerical work lives in the library modules.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::calibration::Solver;
use crate::config::{Config, PAPER_TOML, RawConfig};
use crate::error::Error;
use crate::verify::{self, PAPER_TOLERANCE_PCT};

#[derive(Debug, Parser)]
#[command(
    name = "fogcal",
    version,
    about = "Calibration of SINS fiber-optic gyros from navigation errors, and Monte Carlo noise sweeps"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the chain without noise and report every quantity's error pass by pass (the paper's
    /// section 3). Exit status 1 when the last pass misses the tolerance.
    Verify {
        /// Sweep/configuration file (default: the embedded sweeps/paper.toml).
        config: Option<PathBuf>,
        /// Override identification.solver.
        #[arg(long, value_parser = parse_solver)]
        solver: Option<Solver>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Largest accepted relative error of the last pass, %.
        #[arg(long, default_value_t = PAPER_TOLERANCE_PCT)]
        tolerance_pct: f64,
    },
}

fn parse_solver(s: &str) -> Result<Solver, String> {
    Solver::ALL
        .into_iter()
        .find(|x| x.name() == s)
        .ok_or_else(|| format!("unknown solver {s:?}: use closed-form, least-squares or vector"))
}

fn load_raw(
    path: Option<&PathBuf>,
    embedded: &str,
    embedded_name: &str,
) -> Result<RawConfig, Error> {
    Ok(match path {
        Some(p) => RawConfig::from_file(p)?,
        None => RawConfig::from_toml(embedded, embedded_name)?,
    })
}

/// Entry point of the binary.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("fogcal: error: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode, Error> {
    match cli.command {
        Some(Command::Verify {
            config,
            solver,
            json,
            tolerance_pct,
        }) => {
            let mut raw = load_raw(config.as_ref(), PAPER_TOML, "sweeps/paper.toml (embedded)")?;
            if let Some(s) = solver {
                raw.identification.solver = s;
            }
            let cfg = Config::validate(raw)?;
            let report = verify::verify(&cfg)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&report).expect("report serialises")
                );
            } else {
                print!("{}", report.to_text());
            }
            let failures = report.failures(tolerance_pct);
            if failures.is_empty() {
                Ok(ExitCode::SUCCESS)
            } else {
                eprintln!(
                    "fogcal verify: {} quantities exceed {tolerance_pct:e} % in the last pass:",
                    failures.len()
                );
                for f in failures {
                    eprintln!("  {f}");
                }
                Ok(ExitCode::from(1))
            }
        }
        None => Err(Error::Other("fogcal run is not built yet".into())),
    }
}
