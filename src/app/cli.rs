//! The command line: argument parsing and the commands' plumbing (files, exit codes). The
//! numerical work lives in the library modules.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Parser, Subcommand};

use crate::analysis::verify::{self, PAPER_TOLERANCE_PCT};
use crate::app::commands::run::{RunOptions, run_sweep};
use crate::config::{Config, DEFAULT_TOML, PAPER_TOML, RawConfig};
use crate::error::Error;
use crate::model::calibration::Solver;
use crate::report::text as summary;
use crate::store::tables;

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
    /// Run a Monte Carlo noise sweep into Parquet tables (the default command, on the embedded
    /// sweeps/default.toml).
    Run(RunArgs),
    /// Simulate the configured gyro noise and write its Allan deviation (allan.parquet) and a
    /// log-log figure (allan.svg), with the theory of each noise model.
    Allan {
        /// Sweep/configuration file.
        config: PathBuf,
        /// Output folder (default: results/<sweep name>-allan/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Length of the simulated record, s.
        #[arg(long, default_value_t = 3600.0)]
        duration_s: f64,
        /// Index of the noise-grid point whose white noise is used.
        #[arg(long, default_value_t = 0)]
        point: usize,
    },
    /// Print a readable table of a finished run.
    Summary {
        /// The run's output folder.
        dir: PathBuf,
        /// Only this method (paper, traditional).
        #[arg(long)]
        method: Option<String>,
        /// Only this solver (closed-form, least-squares, vector).
        #[arg(long)]
        solver: Option<String>,
        /// This feedback pass (default: the last).
        #[arg(long)]
        pass: Option<u32>,
    },
    /// Merge the shards of DIR/shards/ (runs of `fogcal run --shard`) into the tables of one run
    /// in DIR; refuses, writing nothing, when a shard is missing, incomplete, duplicated, foreign
    /// or corrupt.
    Merge {
        /// The output folder the shards ran into (`--out` of `fogcal run --shard`).
        dir: PathBuf,
    },
    /// Write sbatch scripts that run a sweep as a Slurm job array and merge it; --submit submits
    /// them.
    Slurm(crate::app::slurm::SlurmArgs),
    /// Compare two finished runs (the nightly regression): exactly when their configurations
    /// are the same, statistically otherwise. Exit status 0 no regression, 1 regression, 2
    /// unusable input.
    Compare(crate::app::commands::compare::CompareArgs),
    /// Draw the paper's figures 2-4 (relative errors against sigma) and a method comparison
    /// from a finished run.
    Plot(crate::app::commands::plot::PlotArgs),
    /// Write a self-contained report (HTML, or Markdown with figure files) of a finished run.
    Report(crate::app::commands::report::ReportArgs),
    /// Predict the spread of every estimate and its Cramer-Rao bound from the noise model,
    /// without Monte Carlo (to first order in the noise).
    Predict(crate::app::commands::predict::PredictArgs),
}

// No `Default`: a derived one would not be clap's defaults (it gave `--max-minutes 0`); the
// defaults are those of `fogcal run` as parsed.
#[derive(Debug, clap::Args)]
struct RunArgs {
    /// Sweep file (default: the embedded sweeps/default.toml).
    sweep: Option<PathBuf>,
    /// Output folder (default: results/<sweep name>/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Finish an interrupted run in the output folder.
    #[arg(long, conflicts_with = "force")]
    resume: bool,
    /// Overwrite an existing run in the output folder.
    #[arg(long)]
    force: bool,
    /// No progress and no summary on the terminal.
    #[arg(long)]
    quiet: bool,
    /// Refuse a sweep estimated to take longer than this many minutes, unless --yes.
    #[arg(long, default_value_t = 30.0)]
    max_minutes: f64,
    /// Run a sweep even when it is estimated to take longer than --max-minutes.
    #[arg(long)]
    yes: bool,
    /// Run only this unit, `sigma=<rad/s>,seed=<index>` or `point=<grid point>,seed=<index>`
    /// (repeatable), e.g. to rerun a failed one; the tables are written once every unit of the
    /// sweep has its checkpoint.
    #[arg(long, value_name = "sigma=S,seed=N")]
    only: Vec<crate::app::commands::run::UnitSelector>,
    /// Run only shard I of N of the sweep's units, into OUT/shards/I-of-N/ (`I/N`, I from 0 to
    /// N-1); `slurm`: I and N from the Slurm job array; `slurm/N`: I = SLURM_ARRAY_TASK_ID.
    /// Merge the shards with `fogcal merge OUT`.
    #[arg(long, value_name = "I/N|slurm|slurm/N")]
    shard: Option<crate::store::shard::ShardSpec>,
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
        Some(Command::Run(args)) => run_command(args),
        Some(Command::Compare(args)) => crate::app::commands::compare::run(&args),
        Some(Command::Plot(args)) => crate::app::commands::plot::run(&args),
        Some(Command::Report(args)) => crate::app::commands::report::run(&args),
        Some(Command::Predict(args)) => crate::app::commands::predict::run(&args),
        Some(Command::Allan {
            config,
            out,
            duration_s,
            point,
        }) => {
            let cfg = Config::from_file(&config)?;
            let out =
                out.unwrap_or_else(|| PathBuf::from("results").join(format!("{}-allan", cfg.name)));
            print!(
                "{}",
                crate::analysis::allan_study::write(&cfg, &out, point, duration_s)?
            );
            Ok(ExitCode::SUCCESS)
        }
        // `fogcal` alone (what `cargo run --release` runs): the embedded default sweep; run again,
        // it finishes or reuses its own earlier run in results/default/ (same configuration hash)
        // instead of refusing the folder.
        None => {
            let Some(Command::Run(mut args)) = Cli::parse_from(["fogcal", "run"]).command else {
                unreachable!("`fogcal run` parses as the run command")
            };
            args.resume = PathBuf::from("results/default/sweep.json").exists();
            run_command(args)
        }
        Some(Command::Summary {
            dir,
            method,
            solver,
            pass,
        }) => {
            let path = dir.join("summary.parquet");
            let rows = tables::read_summary(&path).map_err(|e| Error::Other(e.to_string()))?;
            let text = summary::render(
                &rows,
                &summary::Filter {
                    method,
                    solver,
                    pass,
                },
            )
            .map_err(|e| Error::Other(format!("{}: {e}", path.display())))?;
            print!("{text}");
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::Merge { dir }) => crate::store::merge::command(&dir),
        Some(Command::Slurm(args)) => crate::app::slurm::command(args),
    }
}

static CANCEL: AtomicBool = AtomicBool::new(false);

fn run_command(args: RunArgs) -> Result<ExitCode, Error> {
    let raw = load_raw(
        args.sweep.as_ref(),
        DEFAULT_TOML,
        "sweeps/default.toml (embedded)",
    )?;
    let cfg = Config::validate(raw)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&cfg.name));
    let sweep_arg = args
        .sweep
        .as_ref()
        .map_or(String::new(), |p| format!(" {}", p.display()));
    let shard = args
        .shard
        .map(|spec| spec.resolve(|k| std::env::var(k).ok()))
        .transpose()
        .map_err(Error::Other)?;
    let shard_arg = shard.map_or(String::new(), |s| format!(" --shard {s}"));
    let command = format!("fogcal run{sweep_arg}{shard_arg} --out {}", out.display());
    let opts = RunOptions {
        out,
        threads: args.threads,
        resume: args.resume,
        force: args.force,
        quiet: args.quiet,
        command: command.clone(),
        max_minutes: args.max_minutes,
        yes: args.yes,
        only: args.only.clone(),
    };
    // First Ctrl-C (or SIGTERM): stop cleanly and keep the checkpoints; a second one: now.
    let _ = ctrlc::set_handler(|| {
        if CANCEL.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
    let report = match shard {
        None => run_sweep(&cfg, &opts, &CANCEL)?,
        Some(shard) => match crate::store::shard::run_shard(&cfg, &opts, shard, &CANCEL)? {
            crate::store::shard::ShardOutcome::Ran(report) => *report,
            crate::store::shard::ShardOutcome::Skipped { dir } => {
                eprintln!(
                    "fogcal: shard {shard} of sweep {:?} is already complete in {}: skipped (--force recomputes it)",
                    cfg.name,
                    dir.display()
                );
                return Ok(ExitCode::SUCCESS);
            }
        },
    };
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
        return Ok(if report.failed_units.is_empty() {
            ExitCode::SUCCESS
        } else {
            ExitCode::from(1)
        });
    }
    if !args.quiet {
        let rows = tables::read_summary(&report.out.join("summary.parquet"))
            .map_err(|e| Error::Other(e.to_string()))?;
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
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
