//! The `fogcal report` command.

use crate::app::output::outln;
use std::path::PathBuf;
use std::process::ExitCode;

use crate::app::error::Error;
use crate::app::progress::Reporter;
use crate::plot::{self, Format};
use crate::report::{STEPS, build, to_html, to_markdown};
use crate::store::run_dir::RunDir;
use crate::store::tables::write_bytes_atomic;

/// Document format.
#[allow(missing_docs)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DocFormat {
    // No doc comments on the variants: clap would print them in `--help` (the meaning is in
    // `--format`'s help).
    Html,
    Markdown,
}

/// The arguments of `fogcal report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// The run's output folder.
    pub dir: PathBuf,
    /// Document format: one self-contained HTML file, or Markdown with the figure files beside it.
    #[arg(long, value_enum, default_value_t = DocFormat::Html)]
    pub format: DocFormat,
    /// Output file (default: RUN_DIR/report.html or RUN_DIR/report.md).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Image format of the figure files of a Markdown report.
    #[arg(long, value_enum, default_value_t = Format::Svg)]
    pub figure_format: Format,
    /// No progress on stderr.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs the command.
pub fn run(args: &ReportArgs) -> Result<ExitCode, Error> {
    let run_dir = RunDir::new(&args.dir);
    let out = args.out.clone().unwrap_or_else(|| match args.format {
        DocFormat::Html => run_dir.report_html(),
        DocFormat::Markdown => run_dir.report_markdown(),
    });
    let extra = u64::from(args.format == DocFormat::Markdown);
    let mut progress = Reporter::new(STEPS + 1 + extra, 0, args.quiet);
    let mut done = 0;
    let report = build(&args.dir, |_| {
        done += 1;
        progress.update(done, None);
    })?;
    let text = match args.format {
        DocFormat::Html => to_html(&report),
        DocFormat::Markdown => {
            // The figures beside the report.
            let folder = out
                .parent()
                .filter(|p| !p.as_os_str().is_empty())
                .map_or_else(|| PathBuf::from("."), PathBuf::from);
            let sets = plot::load_document_figures(&args.dir)?;
            plot::write_figures(&sets, &folder, args.figure_format, |_| {})?;
            done += 1;
            progress.update(done, None);
            to_markdown(&report, args.figure_format.extension())
        }
    };
    write_bytes_atomic(&out, text.as_bytes())?;
    progress.update(done + 1, None);
    progress.finish();
    outln!("{}", out.display())?;
    Ok(ExitCode::SUCCESS)
}
