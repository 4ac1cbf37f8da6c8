//! `fogcal run`: a sweep from configuration to tables, with checkpoints ([`sweep`]), optionally
//! one shard of it ([`shard`]), restricted to some units ([`select`]); and what the command
//! prints and exits with.
//!
//! Exit status: 0 done; 1 some units failed (listed, with the command that reruns each);
//! 130 interrupted (Ctrl-C or SIGTERM: the checkpoints are kept, the message says how to
//! resume); 2 an error.

pub mod select;
pub mod shard;
pub mod sweep;
pub mod throughput;

use crate::app::output::{errln, out};
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use select::UnitSelector;
use shard::{ShardOutcome, ShardSpec, run_shard};
use sweep::{RunOptions, RunReport, run_sweep};

use crate::app::env;
use crate::app::error::Error;
use crate::app::invocation::Invocation;
use crate::config::{Config, DEFAULT_TOML};
use crate::model::lanes::Width;
use crate::model::names::counted;
use crate::report::text as summary;
use crate::store::checkpoint::Limits;
use crate::store::manifest::Manifest;
use crate::store::run_dir::RunDir;
use crate::store::shard::Shard;
use crate::store::shell;
use crate::store::tables;

// No `Default`: a derived one would not be clap's defaults (it gave `--max-minutes 0`); the
// defaults are those of `fogcal run` as parsed.
/// The arguments of `fogcal run`.
// The field docs are clap's --help text, where `<sweep name>` is plain text, not HTML.
#[allow(rustdoc::invalid_html_tags)]
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Sweep file (default: the embedded sweeps/default.toml).
    pub sweep: Option<PathBuf>,
    /// Output folder (default: results/<sweep name>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: 0 = all cores).
    #[arg(long, default_value_t = 0, allow_hyphen_values = true, value_parser = super::whole_number::<usize>)]
    pub threads: usize,
    /// Vector lanes of the simulation kernels, 2, 4, 8 or 16: orientation runs stepped together
    /// per task (default: the environment variable FOGCAL_LANES, else two registers of the CPU's
    /// widest: 16 with AVX-512F, 8 with AVX2, else 2). The tables are the same bits at every
    /// width.
    #[arg(long, value_parser = parse_lanes)]
    pub lanes: Option<Width>,
    /// Finish an interrupted run in the output folder.
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Overwrite an existing run in the output folder.
    #[arg(long)]
    pub force: bool,
    /// No progress and no summary on the terminal.
    #[arg(long)]
    pub quiet: bool,
    /// Refuse a sweep estimated to take longer than this many minutes, unless --yes.
    #[arg(long, default_value_t = 30.0)]
    pub max_minutes: f64,
    /// Run a sweep even when it is estimated to take longer than --max-minutes.
    #[arg(long)]
    pub yes: bool,
    /// Run only this unit, `sigma=<rad/s>,seed=<index>` or `point=<grid point>,seed=<index>`
    /// (repeatable), e.g. to rerun a failed one; the tables are written once every unit of the
    /// sweep has its checkpoint.
    #[arg(long, value_name = "sigma=S,seed=N")]
    pub only: Vec<UnitSelector>,
    /// Run only shard I of N of the sweep's units, into OUT/shards/I-of-N/ (`I/N`, I from 0 to
    /// N-1); `slurm`: I and N from the Slurm job array; `slurm/N`: I = SLURM_ARRAY_TASK_ID.
    /// Merge the shards with `fogcal merge OUT`.
    #[arg(long, value_name = "I/N|slurm|slurm/N")]
    pub shard: Option<ShardSpec>,
}

fn parse_lanes(s: &str) -> Result<Width, String> {
    s.trim()
        .parse::<usize>()
        .ok()
        .and_then(Width::from_lanes)
        .ok_or_else(|| format!("{s:?}: vector lanes are 2, 4, 8 or 16"))
}

/// The kernels' width: `--lanes`, else `FOGCAL_LANES`, else the CPU's widest.
fn lanes(flag: Option<Width>) -> Result<Width, Error> {
    if let Some(w) = flag {
        return Ok(w);
    }
    match env::var("FOGCAL_LANES") {
        Some(v) if !v.trim().is_empty() => parse_lanes(&v).map_err(|_| Error::Lanes { value: v }),
        _ => Ok(Width::detect()),
    }
}

/// When checkpoint batches are written: after [`crate::store::checkpoint::BATCH_AGE`], or at
/// `FOGCAL_CHECKPOINT_UNITS` units (default [`crate::store::checkpoint::BATCH_UNITS`]; 1 writes every unit
/// alone, as the tests of a kill at a given unit need).
fn checkpoint_limits() -> Result<Limits, Error> {
    let default = Limits::default();
    match env::var("FOGCAL_CHECKPOINT_UNITS") {
        Some(v) if !v.trim().is_empty() => match v.trim().parse::<usize>() {
            Ok(units) if units >= 1 => Ok(Limits { units, ..default }),
            _ => Err(Error::CheckpointUnits {
                value: v,
                default: default.units,
            }),
        },
        _ => Ok(default),
    }
}

static CANCEL: AtomicBool = AtomicBool::new(false);

/// Runs the command; `given` is its command line as given, which the hints repeat.
pub fn run(args: RunArgs, given: &Invocation) -> Result<ExitCode, Error> {
    let cfg = Config::validate(super::load_raw(
        args.sweep.as_ref(),
        DEFAULT_TOML,
        "sweeps/default.toml (embedded)",
    )?)?;
    let shard = args.shard.map(|spec| spec.resolve(env::var)).transpose()?;
    let mut opts = options(&args, &cfg, given, shard, lanes(args.lanes)?);
    opts.checkpoints = checkpoint_limits()?;
    warn_oversubscription(args.threads);
    cap_pools(args.threads);
    let hints = Hints::new(given, &opts.out, shard);
    // First Ctrl-C (or SIGTERM): stop cleanly and keep the checkpoints; a second one: now.
    let _ = ctrlc::set_handler(|| {
        if CANCEL.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
    let report = match shard {
        None => run_sweep(&cfg, &opts, &CANCEL)?,
        Some(shard) => match run_shard(&cfg, &opts, shard, &CANCEL)? {
            ShardOutcome::Ran(report) => *report,
            ShardOutcome::Skipped { dir } => {
                errln!(
                    "fogcal: shard {shard} of sweep {:?} is already complete in {}: skipped (--force recomputes it)",
                    cfg.name,
                    dir.display()
                );
                return Ok(ExitCode::SUCCESS);
            }
        },
    };
    conclude(&cfg, &opts, &hints, shard, &report)
}

/// Warns when `--threads` exceeds the cores: the extra threads only take turns on them, which
/// is slower (their scheduling and caches), never faster; the run goes ahead.
fn warn_oversubscription(threads: usize) {
    let Ok(cores) = std::thread::available_parallelism() else {
        return;
    };
    if threads > cores.get() {
        errln!(
            "fogcal: warning: --threads {threads} is more than the {cores} cores this process may use: the extra threads only take turns on them and slow the run down; --threads {cores} (or 0, all cores) is faster"
        );
    }
}

/// `--threads N` (N > 0) caps every pool of the process at N threads, not only the sweep's:
/// rayon's global pool (the summary's statistics, the checksums of large tables, the
/// predictions computed after the units) and polars' (the tables; `POLARS_MAX_THREADS`, unless
/// the environment sets it already). A run asked for one thread then keeps one core busy, and a
/// job given N CPUs (Slurm's `--cpus-per-task`) never runs more than N threads at once.
///
/// Called before the process starts any thread (the Ctrl-C handler's is the first): polars
/// reads the variable when it first runs, and setting a variable is sound only while no other
/// thread may read the environment.
fn cap_pools(threads: usize) {
    if threads == 0 {
        return;
    }
    if env::var("POLARS_MAX_THREADS").is_none() {
        // SAFETY: the process has a single thread here (doc above), so no thread reads the
        // environment while it changes.
        unsafe { std::env::set_var("POLARS_MAX_THREADS", threads.to_string()) };
    }
    // Fails only if the global pool already exists, which nothing before this point builds.
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global();
}

/// The commands that the messages of a run print: the command line as given (every flag kept,
/// quoted for the shell), with the output folder made explicit and the shard resolved.
struct Hints {
    /// The run as given, without `--resume` and `--force`.
    base: Invocation,
}

impl Hints {
    fn new(given: &Invocation, out: &Path, shard: Option<Shard>) -> Self {
        let mut base = given
            .without(&["resume", "force"])
            .with("out", [OsStr::new("--out"), out.as_os_str()]);
        if let Some(s) = shard {
            // `--shard slurm` resolved, so that the command also works outside the job array.
            base = base.with("shard", ["--shard".to_string(), s.to_string()]);
        }
        Self { base }
    }

    /// The run, without `--resume` and `--force` (what a storage failure's message resumes).
    fn command(&self) -> String {
        self.base.to_shell()
    }

    /// Continues this run (its `--only` units included).
    fn resume(&self) -> String {
        self.base.with("resume", ["--resume"]).to_shell()
    }

    /// Finishes every unit of the sweep.
    fn finish(&self) -> String {
        self.base
            .without(&["only"])
            .with("resume", ["--resume"])
            .to_shell()
    }

    /// Reruns the unit `only` alone.
    fn rerun(&self, only: &str) -> String {
        self.base
            .without(&["only"])
            .with("resume", ["--resume"])
            .with("only", ["--only", only])
            .to_shell()
    }
}

/// The options of the run (`command`, for messages: [`Hints::command`]).
fn options(
    args: &RunArgs,
    cfg: &Config,
    given: &Invocation,
    shard: Option<Shard>,
    lanes: Width,
) -> RunOptions {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&cfg.name));
    RunOptions {
        command: Hints::new(given, &out, shard).command(),
        out,
        threads: args.threads,
        lanes,
        resume: args.resume,
        force: args.force,
        quiet: args.quiet,
        max_minutes: args.max_minutes,
        yes: args.yes,
        only: args.only.clone(),
        host: env::hostname(),
        checkpoints: Limits::default(),
    }
}

/// Tells how the run ended and gives the exit status.
fn conclude(
    cfg: &Config,
    opts: &RunOptions,
    hints: &Hints,
    shard: Option<Shard>,
    report: &RunReport,
) -> Result<ExitCode, Error> {
    if report.interrupted {
        errln!(
            "fogcal: interrupted; finished units are checkpointed in {}. Resume with:\n  {}",
            report.out.display(),
            hints.resume()
        );
        return Ok(ExitCode::from(130));
    }
    if report.missing_units > 0 {
        // An `--only` run: its failures first (a rerun unit may fail again), then the rest.
        report_failures(report, hints);
        errln!(
            "fogcal: the units that ran are in {}; {} units of the sweep have no checkpoint yet, so no tables are written. Finish with:\n  {}",
            report.out.display(),
            report.missing_units,
            hints.finish()
        );
        return Ok(exit_status(report));
    }
    if !opts.quiet {
        print_results(cfg, opts, shard, report)?;
    }
    report_failures(report, hints);
    Ok(exit_status(report))
}

/// The failed units, each with the command that reruns it alone.
fn report_failures(report: &RunReport, hints: &Hints) {
    if report.failed_units.is_empty() {
        return;
    }
    errln!(
        "fogcal: {} units failed{}:",
        report.failed_units.len(),
        if report.manifest.is_some() {
            " (see manifest.json)"
        } else {
            ""
        }
    );
    for f in &report.failed_units {
        errln!(
            "  {}: {}\n    rerun alone: {}",
            f.only,
            f.error,
            hints.rerun(&f.only)
        );
    }
}

/// The last line of a run that wrote its tables: what it simulated, and where the tables are;
/// a rerun of a finished folder says that it only rewrote the tables.
fn closing_line(m: &Manifest, out: &Path) -> String {
    let units = counted(m.units_total as u64, "unit");
    let out = out.display();
    if m.units_total > 0 && m.units_resumed == m.units_total {
        return format!(
            "fogcal: {units}, all resumed from checkpoints: tables rewritten in {:.1} s in {out}",
            m.wall_time_s
        );
    }
    let resumed = match m.units_resumed {
        0 => String::new(),
        n => format!(" ({n} resumed from checkpoints)"),
    };
    format!(
        "fogcal: {units}{resumed}, {:.3e} IMU steps in {:.1} s on {}; tables in {out}",
        m.steps_simulated as f64,
        m.wall_time_s,
        counted(m.threads as u64, "thread"),
    )
}

/// 0, or 1 when units failed.
fn exit_status(report: &RunReport) -> ExitCode {
    if report.failed_units.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// The summary of the configured solver, and where the tables are.
fn print_results(
    cfg: &Config,
    opts: &RunOptions,
    shard: Option<Shard>,
    report: &RunReport,
) -> Result<(), Error> {
    let rows = tables::read_summary(&RunDir::new(&report.out).summary())?;
    let filter = summary::Filter {
        solver: Some(cfg.spec(0).solver.name().to_string()),
        ..Default::default()
    };
    if let Ok(text) = summary::render(&rows, &filter) {
        out!("{text}")?;
    }
    if let Some(m) = &report.manifest {
        errln!("{}", closing_line(m, &report.out));
    }
    if let Some(s) = shard {
        errln!(
            "fogcal: shard {s} is complete; once all {} shards are, merge them with:\n  fogcal merge {}",
            s.count,
            shell::quote_os(opts.out.as_os_str())
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `--threads N` caps rayon's global pool and polars' at N. Checked in a process of its
    /// own (this test binary run again on this test alone): the pools are the process's, made
    /// once, and the variable may only change while no other thread runs.
    #[test]
    fn threads_cap_every_pool_of_the_process() {
        const CHILD: &str = "FOGCAL_TEST_CAP_POOLS";
        if std::env::var_os(CHILD).is_some() {
            cap_pools(1);
            assert_eq!(rayon::current_num_threads(), 1, "rayon's global pool");
            assert_eq!(
                polars_core::runtime::THREAD_POOL.current_num_threads(),
                1,
                "polars' pool"
            );
            return;
        }
        let name = "app::commands::run::tests::threads_cap_every_pool_of_the_process";
        let status = std::process::Command::new(std::env::current_exe().unwrap())
            .args([name, "--exact", "--nocapture", "--test-threads", "1"])
            .env(CHILD, "1")
            .env_remove("POLARS_MAX_THREADS")
            .env_remove("RAYON_NUM_THREADS")
            .status()
            .unwrap();
        assert!(
            status.success(),
            "the pools of a process capped at one thread"
        );
    }
}
