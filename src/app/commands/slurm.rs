//! `fogcal slurm SWEEP --array N`: writes the sbatch scripts that run a sweep as a Slurm job
//! array and merge it ([`crate::app::slurm`]); `--submit` submits them and prints the job ids.

use crate::app::output::{errln, outln};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::app::error::Error;
use crate::app::slurm::{Scripts, SlurmError, SlurmJob, submit};
use crate::config::{Config, RawConfig};
use crate::engine::plan;
use crate::store::shell::quote_os;

/// The arguments of `fogcal slurm`.
// The field docs are clap's --help text, where `<sweep name>` is plain text, not HTML.
#[allow(rustdoc::invalid_html_tags)]
#[derive(Debug, clap::Args)]
pub struct SlurmArgs {
    /// Sweep file (TOML).
    pub sweep: PathBuf,
    /// Number of array tasks, one shard each (at most the sweep's number of units).
    #[arg(long)]
    pub array: usize,
    /// Slurm partition (#SBATCH --partition).
    #[arg(long)]
    pub partition: Option<String>,
    /// Time limit of each task and of the merge job (#SBATCH --time), e.g. 01:00:00.
    #[arg(long)]
    pub time: Option<String>,
    /// CPUs per array task (#SBATCH --cpus-per-task); each task runs that many threads.
    #[arg(long)]
    pub cpus_per_task: Option<u32>,
    /// Output folder (default: results/<sweep name>/), on a file system the nodes share.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Submit both scripts with sbatch and print the job ids.
    #[arg(long)]
    pub submit: bool,
}

/// Runs the command.
pub fn run(args: SlurmArgs) -> Result<ExitCode, Error> {
    let cfg = Config::validate(RawConfig::from_file(&args.sweep)?)?;
    let units = plan::units(&cfg).len();
    if args.array == 0 || args.array > units {
        return Err(SlurmError::Array {
            array: args.array,
            sweep: cfg.name.clone(),
            units,
        }
        .into());
    }
    let job = job(&cfg, &args)?;
    let scripts = job.write()?;
    errln!(
        "fogcal slurm: sweep {:?}, {units} units in {} shards; scripts:\n  {}\n  {}",
        cfg.name,
        job.array,
        scripts.array.display(),
        scripts.merge.display()
    );
    if !args.submit {
        errln!(
            "submit them with:\n  jid=$(sbatch --parsable {}) && sbatch --dependency=afterok:$jid --kill-on-invalid-dep=yes {}",
            quote_os(scripts.array.as_os_str()),
            quote_os(scripts.merge.as_os_str())
        );
        return Ok(ExitCode::SUCCESS);
    }
    submitted(&job, &scripts)
}

/// The job, with the absolute paths of this binary, the sweep file and the output folder.
fn job(cfg: &Config, args: &SlurmArgs) -> Result<SlurmJob, SlurmError> {
    let path_error = |what, path: &Path| {
        let path = path.to_path_buf();
        move |source| SlurmError::Path { what, path, source }
    };
    let sweep =
        std::fs::canonicalize(&args.sweep).map_err(path_error("sweep file", &args.sweep))?;
    let exe = std::env::current_exe()
        .and_then(std::fs::canonicalize)
        .map_err(SlurmError::Exe)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&cfg.name));
    let out = std::path::absolute(&out).map_err(path_error("--out", &out))?;
    Ok(SlurmJob {
        name: cfg.name.clone(),
        exe,
        sweep,
        out,
        array: args.array,
        partition: args.partition.clone(),
        time: args.time.clone(),
        cpus_per_task: args.cpus_per_task,
    })
}

/// Submits the scripts and prints the job ids.
fn submitted(job: &SlurmJob, scripts: &Scripts) -> Result<ExitCode, Error> {
    let ids = submit(scripts)?;
    errln!(
        "fogcal slurm: submitted job array {} ({} tasks) and merge job {} (runs when every task succeeded); rerun failed tasks with `sbatch --array=K {}`, then `sbatch {}`",
        ids.array_job,
        job.array,
        ids.merge_job,
        quote_os(scripts.array.as_os_str()),
        quote_os(scripts.merge.as_os_str())
    );
    outln!("array_job_id={}", ids.array_job)?;
    outln!("merge_job_id={}", ids.merge_job)?;
    Ok(ExitCode::SUCCESS)
}
