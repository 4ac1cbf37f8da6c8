//! The `fogcal compare` command: arguments, output, exit status.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::analysis::compare::{CompareOptions, DEFAULT_FDR, DEFAULT_MIN_EFFECT, compare};
use crate::app::error::Error;

/// The arguments of `fogcal compare`.
#[derive(Debug, clap::Args)]
pub struct CompareArgs {
    /// Output folder of the reference run.
    pub baseline: PathBuf,
    /// Output folder of the run to check.
    pub candidate: PathBuf,
    /// Relative tolerance of the exact comparison (same configuration), 0 = bit equality.
    #[arg(long, default_value_t = 0.0)]
    pub tolerance: f64,
    /// False-discovery rate (Benjamini-Hochberg) of the statistical comparison.
    #[arg(long, alias = "alpha", default_value_t = DEFAULT_FDR)]
    pub fdr: f64,
    /// Relative change of a cell's rms error below which it is never a regression (0.1 = 10 %).
    #[arg(long, default_value_t = DEFAULT_MIN_EFFECT)]
    pub min_effect: f64,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command: 0 no regression, 1 regression; errors (exit 2) name the file.
pub fn run(args: &CompareArgs) -> Result<ExitCode, Error> {
    let opts = CompareOptions {
        tolerance: args.tolerance,
        fdr: args.fdr,
        min_effect: args.min_effect,
    };
    let report = compare(&args.baseline, &args.candidate, &opts)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).expect("report serialises")
        );
    } else {
        print!("{}", report.to_text());
    }
    Ok(if report.has_regression() {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
