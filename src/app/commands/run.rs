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

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use select::UnitSelector;
use shard::{ShardOutcome, ShardSpec, run_shard};
use sweep::{RunOptions, RunReport, run_sweep};

use crate::app::env;
use crate::app::error::Error;
use crate::config::{Config, DEFAULT_TOML};
use crate::model::lanes::Width;
use crate::report::text as summary;
use crate::store::run_dir::RunDir;
use crate::store::shard::Shard;
use crate::store::tables;

// No `Default`: a derived one would not be clap's defaults (it gave `--max-minutes 0`); the
// defaults are those of `fogcal run` as parsed.
/// The arguments of `fogcal run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Sweep file (default: the embedded sweeps/default.toml).
    pub sweep: Option<PathBuf>,
    /// Output folder (default: results/<sweep name>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Vector lanes of the simulation kernels, 2, 4 or 8: orientation runs stepped together per
    /// task (default: the environment variable FOGCAL_LANES, else the CPU's widest: 8 with
    /// AVX-512F, 4 with AVX2, else 2). The tables are the same bits at every width.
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
        .ok_or_else(|| format!("{s:?}: vector lanes are 2, 4 or 8"))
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

static CANCEL: AtomicBool = AtomicBool::new(false);

/// Runs the command.
pub fn run(args: RunArgs) -> Result<ExitCode, Error> {
    let cfg = Config::validate(super::load_raw(
        args.sweep.as_ref(),
        DEFAULT_TOML,
        "sweeps/default.toml (embedded)",
    )?)?;
    let shard = args.shard.map(|spec| spec.resolve(env::var)).transpose()?;
    let opts = options(&args, &cfg, shard, lanes(args.lanes)?);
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
                eprintln!(
                    "fogcal: shard {shard} of sweep {:?} is already complete in {}: skipped (--force recomputes it)",
                    cfg.name,
                    dir.display()
                );
                return Ok(ExitCode::SUCCESS);
            }
        },
    };
    conclude(&cfg, &opts, shard, &report)
}

/// The options of the run, and the command line that reproduces it (for messages).
fn options(args: &RunArgs, cfg: &Config, shard: Option<Shard>, lanes: Width) -> RunOptions {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&cfg.name));
    let sweep_arg = args
        .sweep
        .as_ref()
        .map_or(String::new(), |p| format!(" {}", p.display()));
    let shard_arg = shard.map_or(String::new(), |s| format!(" --shard {s}"));
    RunOptions {
        command: format!("fogcal run{sweep_arg}{shard_arg} --out {}", out.display()),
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
    }
}

/// Tells how the run ended and gives the exit status.
fn conclude(
    cfg: &Config,
    opts: &RunOptions,
    shard: Option<Shard>,
    report: &RunReport,
) -> Result<ExitCode, Error> {
    let command = &opts.command;
    if report.interrupted {
        eprintln!(
            "fogcal: interrupted; finished units are checkpointed in {}. Resume with:\n  {command} --resume",
            report.out.display()
        );
        return Ok(ExitCode::from(130));
    }
    if report.missing_units > 0 {
        eprintln!(
            "fogcal: the selected units are checkpointed in {}; {} units of the sweep have none yet, so no tables are written. Finish with:\n  {command} --resume",
            report.out.display(),
            report.missing_units
        );
        return Ok(exit_status(report));
    }
    if !opts.quiet {
        print_results(cfg, opts, shard, report)?;
    }
    if !report.failed_units.is_empty() {
        eprintln!(
            "fogcal: {} units failed (see manifest.json):",
            report.failed_units.len()
        );
        for f in &report.failed_units {
            eprintln!(
                "  {}: {}\n    rerun alone: {command} --resume --only {}",
                f.only, f.error, f.only
            );
        }
    }
    Ok(exit_status(report))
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
        print!("{text}");
    }
    if let Some(m) = &report.manifest {
        eprintln!(
            "fogcal: {} units, {:.3e} IMU steps in {:.1} s on {} threads; tables in {}",
            m.units_total,
            m.steps_simulated as f64,
            m.wall_time_s,
            m.threads,
            report.out.display()
        );
    }
    if let Some(s) = shard {
        eprintln!(
            "fogcal: shard {s} is complete; once all {} shards are, merge them with:\n  fogcal merge {}",
            s.count,
            opts.out.display()
        );
    }
    Ok(())
}
