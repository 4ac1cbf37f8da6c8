//! The command line: parses the arguments and dispatches to the command's file under
//! [`crate::app::commands`]; an error is printed as `fogcal: error: ...` with exit status 2.

use crate::app::output::errln;
use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

use crate::app::commands::{
    allan, compare, merge, plot, predict, report, run, slurm, summary, verify,
};
use crate::app::error::Error;
use crate::app::invocation::Invocation;
use crate::store::run_dir::RunDir;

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
    Verify(verify::VerifyArgs),
    /// Run a Monte Carlo noise sweep into Parquet tables (the default command, on the embedded
    /// sweeps/default.toml).
    Run(run::RunArgs),
    /// The Allan deviation of a gyro record with confidence intervals, and its noise fitted as a
    /// sweep's [noise] block: the simulated record of a sweep (CONFIG) or a recorded one
    /// (--input FILE); writes allan.parquet, allan.svg/png and noise.toml.
    Allan(allan::AllanArgs),
    /// Print a readable table of a finished run.
    Summary(summary::SummaryArgs),
    /// Merge the shards of DIR/shards/ (runs of `fogcal run --shard`) into the tables of one run
    /// in DIR; refuses, writing nothing, when a shard is missing, incomplete, duplicated, foreign
    /// or corrupt.
    Merge(merge::MergeArgs),
    /// Write sbatch scripts that run a sweep as a Slurm job array and merge it; --submit submits
    /// them.
    Slurm(slurm::SlurmArgs),
    /// Compare two finished runs (the nightly regression): exactly when their configurations
    /// are the same, statistically otherwise. Exit status 0 no regression, 1 regression, 2
    /// unusable input.
    Compare(compare::CompareArgs),
    /// Draw the paper's figures 2-4 (relative errors against sigma) and a method comparison
    /// from a finished run.
    Plot(plot::PlotArgs),
    /// Write a self-contained report (HTML, or Markdown with figure files) of a finished run.
    Report(report::ReportArgs),
    /// Predict the spread of every estimate and its Cramér-Rao bound from the noise model,
    /// without Monte Carlo (first order in the noise): a table, --json, or
    /// --out DIR/predicted.parquet.
    Predict(predict::PredictArgs),
}

/// Entry point of the binary.
pub fn main() -> ExitCode {
    let matches = Cli::command().get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    match dispatch(cli.command, invocation(&matches)) {
        Ok(code) => code,
        Err(e) => {
            errln!("fogcal: error: {e}");
            ExitCode::from(2)
        }
    }
}

/// The subcommand's arguments as given, for the hints that repeat them (`fogcal` alone:
/// `fogcal run`).
fn invocation(matches: &clap::ArgMatches) -> Invocation {
    let cli = Cli::command();
    matches
        .subcommand()
        .and_then(|(name, sub)| {
            let cmd = cli.find_subcommand(name)?;
            Some(Invocation::from_matches(name, cmd, sub))
        })
        .unwrap_or_else(|| Invocation::bare("run"))
}

fn dispatch(command: Option<Command>, invocation: Invocation) -> Result<ExitCode, Error> {
    match command {
        Some(Command::Verify(args)) => verify::run(args),
        Some(Command::Run(args)) => run::run(args, &invocation),
        Some(Command::Allan(args)) => Ok(allan::run(&args)?),
        Some(Command::Summary(args)) => summary::run(args),
        Some(Command::Merge(args)) => merge::run(args),
        Some(Command::Slurm(args)) => slurm::run(args),
        Some(Command::Compare(args)) => compare::run(&args),
        Some(Command::Plot(args)) => plot::run(&args),
        Some(Command::Report(args)) => report::run(&args),
        Some(Command::Predict(args)) => Ok(predict::run(&args)?),
        None => run::run(default_run(), &invocation),
    }
}

/// `fogcal` alone (what `cargo run --release` runs): `fogcal run` on the embedded default sweep,
/// with its parsed defaults; run again, it finishes or reuses its own earlier run in
/// results/default/ (same configuration hash) instead of refusing the folder.
fn default_run() -> run::RunArgs {
    let Some(Command::Run(mut args)) = Cli::parse_from(["fogcal", "run"]).command else {
        unreachable!("`fogcal run` parses as the run command")
    };
    args.resume = RunDir::new("results/default").sweep_stamp().exists();
    args
}
