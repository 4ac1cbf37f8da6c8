//! `fogcal summary DIR`: a readable table of a finished run.

use crate::app::output::out;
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
    /// Only this method (paper, traditional, kalman).
    #[arg(long)]
    pub method: Option<String>,
    /// Only this solver (closed-form, least-squares, vector, filter).
    #[arg(long)]
    pub solver: Option<String>,
    /// This feedback pass, 0 = the first identification (default: the last).
    #[arg(long, allow_hyphen_values = true, value_parser = super::whole_number::<u32>)]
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
    out!("{text}")?;
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::calibration::Solver;
    use crate::model::names::Named;
    use crate::model::spec::Method;

    /// The help of `--method` and `--solver` lists what they accept (it once lacked `kalman`
    /// and `filter`, issue 17's).
    #[test]
    fn the_help_names_every_method_and_solver() {
        let cmd = <SummaryArgs as clap::Args>::augment_args(clap::Command::new("summary"));
        let help_of = |id: &str| {
            let arg = cmd.get_arguments().find(|a| a.get_id() == id).unwrap();
            arg.get_help().unwrap().to_string()
        };
        let (methods, solvers) = (help_of("method"), help_of("solver"));
        for m in Method::spellings() {
            assert!(methods.contains(m), "{m} not in {methods:?}");
        }
        for s in Solver::spellings() {
            assert!(solvers.contains(s), "{s} not in {solvers:?}");
        }
    }
}
