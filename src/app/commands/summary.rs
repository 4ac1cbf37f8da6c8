//! `fogcal summary DIR`: a readable table of a finished run.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::app::error::Error;
use crate::report::text as summary;
use crate::store::run_dir::RunDir;
use crate::store::tables;

/// The arguments of `fogcal summary`.
#[derive(Debug, clap::Args)]
pub struct SummaryArgs {
    /// The run's output folder.
    pub dir: PathBuf,
    /// Only this method (paper, traditional).
    #[arg(long)]
    pub method: Option<String>,
    /// Only this solver (closed-form, least-squares, vector).
    #[arg(long)]
    pub solver: Option<String>,
    /// This feedback pass (default: the last).
    #[arg(long)]
    pub pass: Option<u32>,
}

/// Runs the command.
pub fn run(args: SummaryArgs) -> Result<ExitCode, Error> {
    let path = RunDir::new(&args.dir).summary();
    let rows = tables::read_summary(&path)?;
    let filter = summary::Filter {
        method: args.method,
        solver: args.solver,
        pass: args.pass,
    };
    let text = summary::render(&rows, &filter).map_err(|source| Error::Summary { path, source })?;
    print!("{text}");
    Ok(ExitCode::SUCCESS)
}
