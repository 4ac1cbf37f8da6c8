//! The `fogcal plot` command.

use crate::app::output::outln;
use std::path::PathBuf;
use std::process::ExitCode;

use crate::app::error::Error;
use crate::app::progress::Reporter;
use crate::plot::data::Selection;
use crate::plot::{Format, load_figures, write_figures};
use crate::store::run_dir::RunDir;

/// The arguments of `fogcal plot`.
#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// The run's output folder.
    pub dir: PathBuf,
    /// Folder of the figure files (default: RUN_DIR/figures).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Image format.
    #[arg(long, value_enum, default_value_t = Format::Svg)]
    pub format: Format,
    /// Feedback pass to draw, 0 = the first identification (default: the last).
    #[arg(long, allow_hyphen_values = true, value_parser = super::whole_number::<u32>)]
    pub pass: Option<u32>,
    /// Solver to draw (default: the run's configured solver; with --x, every solver).
    #[arg(long)]
    pub solver: Option<String>,
    /// Draw the errors against this sweep axis (a numeric `[[axis]]` name), one figure per quantity group and per combination of the other axes.
    #[arg(long, value_name = "AXIS")]
    pub x: Option<String>,
    /// No progress on stderr.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs the command.
pub fn run(args: &PlotArgs) -> Result<ExitCode, Error> {
    let sets = load_figures(
        &args.dir,
        &Selection {
            pass: args.pass,
            solver: args.solver.clone(),
            x: args.x.clone(),
        },
    )?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| RunDir::new(&args.dir).figures());
    let total: usize = sets
        .iter()
        .map(|s| crate::plot::draw::figures(s).len())
        .sum();
    let mut progress = Reporter::new(total as u64, 0, args.quiet);
    let mut done = 0;
    let written = write_figures(&sets, &out, args.format, |_| {
        done += 1;
        progress.update(done, None);
    })?;
    progress.finish();
    for p in &written {
        outln!("{}", p.display())?;
    }
    Ok(ExitCode::SUCCESS)
}
