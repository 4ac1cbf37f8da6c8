//! A run of a sweep's units into an output folder, with checkpoints: the orchestration of the
//! engine (the scheduler) and the store (lock, folder, checkpoints, tables, manifest), with
//! progress on the terminal.
//!
//! Every file is written to a temporary name and renamed, so a reader never sees half a file.
//! The finished units are checkpointed in batches by a writer thread of the store
//! ([`crate::store::checkpoint::Checkpointer`]): this thread only hands it the results, so the
//! simulation does not wait for the files. A unit counts as done when its batch's file exists;
//! after a crash, a kill or Ctrl-C, `--resume` validates the checkpoints (a batch that
//! does not read back is removed and its units recomputed, with a message) and runs only the
//! missing units. The final tables are written from the checkpoints in unit order, so they equal
//! those of an uninterrupted run. The folder's layout: [`crate::store::run_dir`].

use crate::app::output::errln;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant, SystemTime};

use crate::analysis::predict::summary_predictions_with;
use crate::app::commands::run::select::UnitSelector;
use crate::app::commands::run::throughput::{self, Measured};
use crate::app::error::Error;
use crate::app::memory::MemoryLog;
use crate::app::progress::Reporter;
use crate::config::Config;
use crate::engine::plan;
use crate::engine::scheduler::{self, Progress, SweepOptions, UnitResult, UnitStatus};
use crate::model::chain::Chain;
use crate::model::experiment::UnitNoise;
use crate::model::lanes::Width;
use crate::model::names::counted;
use crate::model::polyfit::Fits;
use crate::store::StoreError;
use crate::store::assemble::{SummaryStatistics, write_run_summary, write_unit_tables};
use crate::store::checkpoint::{self, Batch, Checkpointer, Limits, Scan};
use crate::store::grid::{GridListing, PointCost};
use crate::store::identity::ConfigIdentity;
use crate::store::lock::{LockOwner, RunLock};
use crate::store::manifest::{FailedUnit, Manifest, MemoryStage, Work, rfc3339};
use crate::store::prepare::{Existing, prepare};
use crate::store::run_dir::RunDir;
use crate::store::shard::Shard;
use crate::store::tables::PredictedRow;

/// How `fogcal run` was asked to behave.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The output folder.
    pub out: PathBuf,
    /// Worker threads, 0 = all cores.
    pub threads: usize,
    /// Vector lanes of the kernels (orientation runs per task); the results do not depend on it.
    pub lanes: Width,
    /// `--resume`.
    pub resume: bool,
    /// `--force`.
    pub force: bool,
    /// `--quiet`.
    pub quiet: bool,
    /// The command line that reproduces this run, for messages.
    pub command: String,
    /// A run estimated to take longer than this (minutes) needs `yes`.
    pub max_minutes: f64,
    /// Run even when the estimate exceeds `max_minutes`.
    pub yes: bool,
    /// Run only these units; empty: all.
    pub only: Vec<UnitSelector>,
    /// The name of this host, for the lock.
    pub host: String,
    /// When a checkpoint batch is written.
    pub checkpoints: Limits,
}

/// Why `fogcal run` refused or stopped.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The estimate exceeds `--max-minutes`.
    #[error(
        "sweep {sweep:?} holds {steps:.3e} IMU steps, an estimated {minutes:.1} min on {} ({basis}), more than --max-minutes {max_minutes}: check the sweep file, then pass --yes to run it", counted(*threads as u64, "thread")
    )]
    TooLong {
        /// The sweep's name.
        sweep: String,
        /// Its IMU steps.
        steps: f64,
        /// The estimated time, min.
        minutes: f64,
        /// The threads.
        threads: usize,
        /// What the estimate rests on: the calibration's throughput, or the assumed one.
        basis: String,
        /// `--max-minutes`.
        max_minutes: f64,
    },
    /// A `--only` unit the sweep (or shard) does not have.
    #[error("--only {selector}: the sweep has no such unit (noise levels {levels:?} rad/s, grid points 0 to {}, seeds 0 to {}){}", points.saturating_sub(1), seeds.saturating_sub(1), if *in_shard { " in this shard" } else { "" })]
    NoSuchUnit {
        /// The selector as given.
        selector: String,
        /// The sweep's noise levels, rad/s.
        levels: Vec<f64>,
        /// Its grid points.
        points: usize,
        /// Its seeds.
        seeds: u32,
        /// The run is a shard's.
        in_shard: bool,
    },
    /// More shards than units.
    #[error("--shard {shard}: sweep {sweep:?} has {units} units, fewer than {} shards: use at most {units} shards", shard.count)]
    TooManyShards {
        /// The shard.
        shard: Shard,
        /// The sweep's name.
        sweep: String,
        /// Its units.
        units: usize,
    },
    /// The thread pool did not start.
    #[error("cannot start the thread pool: {0}")]
    ThreadPool(#[from] rayon::ThreadPoolBuildError),
    /// A checkpoint or table could not be written: the checkpoints on disk are complete files
    /// (atomic writes), so the message counts them and says how to finish.
    #[error("{source}\nfogcal: the checkpoints of {kept} finished units are intact in {}. Free disk space (or make the folder writable), then finish with:\n  {command} --resume", checkpoints.display())]
    Storage {
        /// What failed.
        source: Box<StoreError>,
        /// Units with a checkpoint.
        kept: usize,
        /// The checkpoint folder.
        checkpoints: PathBuf,
        /// The command that reproduces the run.
        command: String,
    },
}

/// What a finished (or interrupted) run did.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// The output folder.
    pub out: PathBuf,
    /// Stopped by Ctrl-C: no tables.
    pub interrupted: bool,
    /// Units of the sweep still without checkpoints after an `--only` run (no tables then).
    pub missing_units: usize,
    /// The units that failed.
    pub failed_units: Vec<FailedUnit>,
    /// The manifest written, when the tables were.
    pub manifest: Option<Manifest>,
}

/// Run (or resume) a sweep into `opts.out`. `cancel` is set by the Ctrl-C handler.
pub fn run_sweep(cfg: &Config, opts: &RunOptions, cancel: &AtomicBool) -> Result<RunReport, Error> {
    run_units(cfg, opts, plan::units(cfg), cancel)
}

/// The size of a run: its units' IMU steps and tasks.
struct Size<'a> {
    cfg: &'a Config,
    threads: usize,
}

impl Size<'_> {
    fn steps(&self, units: &[UnitNoise]) -> f64 {
        let steps: u64 = units
            .iter()
            .map(|u| self.cfg.spec(u.sigma_index as usize).steps_per_unit())
            .sum();
        steps as f64
    }

    fn tasks(&self, units: &[UnitNoise]) -> u64 {
        units
            .iter()
            .map(|u| self.cfg.spec(u.sigma_index as usize).tasks_per_unit())
            .sum()
    }
}

/// A run in progress: what it runs, where, and what was there before it.
struct Run<'a> {
    cfg: &'a Config,
    opts: &'a RunOptions,
    dir: RunDir,
    exps: Vec<Chain>,
    /// The experiments' polynomial fits, shared with the prediction plan.
    fits: Fits,
    units: Vec<UnitNoise>,
    size: Size<'a>,
    start_time: SystemTime,
    start: Instant,
    /// Units (and their tasks) resumed from checkpoints.
    resumed: (usize, u64),
    /// The complete checkpoints found at the start.
    batches: Vec<Batch>,
    /// The `--max-minutes` guard's calibration, if it ran one.
    calibration: Option<Measured>,
}

/// What the simulation of the pending units gave.
struct Simulated {
    failed: Vec<FailedUnit>,
    /// The checkpoint batches written.
    batches: Vec<Batch>,
    /// The summary's predicted spreads, if computed beside the units.
    predictions: Option<Vec<PredictedRow>>,
    /// The summary's statistics, if `runs` and `estimates` are written already (while the
    /// predictions may still have been computed).
    statistics: Option<SummaryStatistics>,
    units_run: usize,
    tasks_run: u64,
    steps: u64,
    memory: MemoryLog,
}

/// [`run_sweep`] restricted to `units`, a sub-list of `plan::units(cfg)` in its order (a shard):
/// the tables and the manifest of `opts.out` then hold these units only.
pub fn run_units(
    cfg: &Config,
    opts: &RunOptions,
    units: Vec<UnitNoise>,
    cancel: &AtomicBool,
) -> Result<RunReport, Error> {
    let (start_time, start) = (SystemTime::now(), Instant::now());
    let threads = match opts.threads {
        0 => rayon::current_num_threads(),
        n => n,
    };
    let mut fits = Fits::default();
    let mut run = Run {
        cfg,
        opts,
        dir: RunDir::new(&opts.out),
        exps: plan::experiments_with_fits(cfg, &mut fits)?,
        fits,
        units,
        size: Size { cfg, threads },
        start_time,
        start,
        resumed: (0, 0),
        batches: Vec::new(),
        calibration: None,
    };
    run.calibration = refuse_long_runs(&run, cancel)?;
    let lock = open_folder(&run)?;
    let scan = checkpoint::scan(&run.dir, &run.units);
    report_discarded(cfg, &scan);
    run.resumed = (scan.done.len(), run.size.tasks(&scan.done));
    let first_batch = scan.next_batch;
    run.batches = scan.batches;
    let pending = select(&run, scan.pending)?;
    let announced_s = if opts.quiet {
        None
    } else {
        Some(announce(&run, &pending))
    };
    // The predicted spreads of the summary, beside the units, when this run can write the
    // tables (every unit not yet done is pending; `--only` may leave some for later).
    let predict = run.resumed.0 + pending.len() == run.units.len();
    let sim = simulate(&run, pending, announced_s, first_batch, predict, cancel)?;
    let interrupted = cancel.load(Ordering::SeqCst);
    let missing_units = if interrupted {
        0
    } else {
        missing(&run, &sim.batches, sim.failed.len())
    };
    let failed_units = sim.failed.clone();
    let manifest = if interrupted || missing_units > 0 {
        None
    } else {
        Some(write_outputs(&run, sim)?)
    };
    drop(lock);
    Ok(RunReport {
        out: opts.out.clone(),
        interrupted,
        missing_units,
        failed_units,
        manifest,
    })
}

/// The units in `found` and `written` checkpoints.
fn checkpointed(found: &[Batch], written: &[Batch]) -> usize {
    found.iter().chain(written).map(|b| b.units.len()).sum()
}

/// The units of the run with neither a checkpoint (found at the start or `written` since) nor a
/// failure (`failed` of them): with `--only`, the tables wait until there are none.
fn missing(run: &Run<'_>, written: &[Batch], failed: usize) -> usize {
    run.units
        .len()
        .saturating_sub(checkpointed(&run.batches, written) + failed)
}

/// The checkpoint batches of the run: those found at the start, then those `written` since.
fn all_batches(run: &Run<'_>, written: &[Batch]) -> Vec<Batch> {
    run.batches.iter().chain(written).cloned().collect()
}

/// Says that the tables are being written: writing them can take as long as a short sweep's
/// simulation, so the user learns what happens after the last progress line.
fn announce_tables(run: &Run<'_>) {
    if !run.opts.quiet {
        errln!("fogcal: writing the tables");
    }
}

/// Writes the tables from the checkpoints (every unit that did not fail), then the manifest.
fn write_outputs(run: &Run<'_>, sim: Simulated) -> Result<Manifest, Error> {
    let batches = all_batches(run, &sim.batches);
    let kept = checkpointed(&batches, &[]);
    let mut memory = sim.memory;
    let statistics = match sim.statistics {
        Some(statistics) => statistics,
        None => {
            announce_tables(run);
            write_unit_tables(&run.dir, &batches)
                .map_err(|e| storage_failure(e.into(), run, kept))?
        }
    };
    // Computed beside the units, unless this run was not expected to write the tables (or they
    // panicked there).
    let predictions = sim.predictions.unwrap_or_else(|| {
        summary_predictions_with(run.cfg, &mut run.fits.clone(), run.opts.lanes)
    });
    write_run_summary(&run.dir, &statistics, &predictions)
        .map_err(|e| storage_failure(e.into(), run, kept))?;
    memory.record(100, MemoryStage::TablesWritten);
    let exp = &run.exps[0];
    let work = Work {
        threads: run.size.threads,
        simd_lanes: run.opts.lanes.lanes(),
        units_total: run.units.len(),
        units_resumed: run.resumed.0,
        units_run: sim.units_run,
        failed_units: sim.failed,
        tasks_total: run.size.tasks(&run.units),
        tasks_run: sim.tasks_run,
        orientations: exp.runs_per_pass(),
        passes: exp.passes(),
        steps_per_orientation_run: exp.steps_per_run(),
        steps_simulated: sim.steps,
        start_time: rfc3339(run.start_time),
        end_time: rfc3339(SystemTime::now()),
        wall_time_s: run.start.elapsed().as_secs_f64(),
        memory: memory.into_samples(),
    };
    let manifest = Manifest::new(run.cfg, work);
    manifest
        .write(&run.dir)
        .map_err(|e| storage_failure(e, run, kept))?;
    Ok(manifest)
}

/// Refuses a run far longer than meant (a typo like `seeds = 100000`) before touching anything.
/// Near the limit the assumed throughput is not trusted: a short calibration (the sweep's first
/// tasks, thrown away) measures this machine as loaded now; returns it, if it ran.
fn refuse_long_runs(run: &Run<'_>, cancel: &AtomicBool) -> Result<Option<Measured>, SweepError> {
    let (steps, threads) = (run.size.steps(&run.units), run.size.threads);
    let limit_s = 60.0 * run.opts.max_minutes;
    let assumed = throughput::assumed_seconds(steps, threads);
    if run.opts.yes || !throughput::needs_calibration(assumed, limit_s) {
        return Ok(None);
    }
    let calibration = calibrate(run, cancel)?;
    let estimate = throughput::guard_seconds(steps, threads, Some(calibration));
    if estimate > limit_s {
        return Err(SweepError::TooLong {
            sweep: run.cfg.name.clone(),
            steps,
            minutes: estimate / 60.0,
            threads,
            basis: basis(Some(calibration), threads),
            max_minutes: run.opts.max_minutes,
        });
    }
    Ok(Some(calibration))
}

/// Runs the first units of the sweep for [`throughput::CALIBRATION_S`] (at least until a task
/// finishes) on the run's threads, writing nothing, and measures the IMU steps they did.
fn calibrate(run: &Run<'_>, cancel: &AtomicBool) -> Result<Measured, SweepError> {
    let stop = AtomicBool::new(false);
    let progress = Progress::default();
    let (tx, rx) = mpsc::sync_channel::<UnitResult>(2 * run.size.threads.max(1));
    let options = SweepOptions {
        threads: run.size.threads,
        max_units_in_flight: 0,
        lanes: run.opts.lanes,
    };
    let start = Instant::now();
    let pool = std::thread::scope(|s| {
        let units = run.units.clone();
        let worker = s.spawn(|| scheduler::run(&run.exps, units, options, &stop, &progress, tx));
        // Results are thrown away; the loop ends when the scheduler has stopped.
        while let Ok(_) | Err(mpsc::RecvTimeoutError::Timeout) =
            rx.recv_timeout(Duration::from_millis(50))
        {
            let measured = progress.steps.load(Ordering::Relaxed) > 0
                && start.elapsed().as_secs_f64() >= throughput::CALIBRATION_S;
            if measured || cancel.load(Ordering::SeqCst) {
                stop.store(true, Ordering::SeqCst);
            }
        }
        worker.join().expect("calibration thread")
    });
    pool?;
    Ok(Measured {
        steps: progress.steps.load(Ordering::Relaxed),
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// What an estimate rests on, for messages.
fn basis(calibration: Option<Measured>, threads: usize) -> String {
    match calibration.and_then(|m| m.steps_per_second().map(|rate| (m, rate))) {
        Some((m, rate)) => format!(
            "measured {rate:.2e} IMU steps/s in a {:.1} s calibration",
            m.seconds
        ),
        None => format!(
            "assumed {:.0e} IMU steps/s per thread x {}, to be corrected once the first tasks are timed",
            throughput::ASSUMED_STEPS_PER_SECOND_PER_THREAD,
            counted(threads as u64, "thread")
        ),
    }
}

/// Takes the folder's lock (telling when a stale one is taken over) and prepares the folder.
fn open_folder(run: &Run<'_>) -> Result<RunLock, Error> {
    let lock = RunLock::acquire(&run.dir, &LockOwner::this_process(&run.opts.host))?;
    if let Some(stale) = lock.taken_over() {
        errln!("fogcal: {stale}");
    }
    let existing = if run.opts.resume {
        Existing::Resume
    } else if run.opts.force {
        Existing::Overwrite
    } else {
        Existing::Refuse
    };
    let identity = ConfigIdentity::of(run.cfg);
    let grid = GridListing::of(run.cfg);
    prepare(&lock, &run.dir, &identity, &grid, &run.cfg.name, existing)?;
    Ok(lock)
}

/// One line per checkpoint that did not read back: which, why, and the units recomputed.
fn report_discarded(cfg: &Config, scan: &Scan) {
    for d in &scan.discarded {
        let units = if !d.known {
            "its units (unknown: no file of it reads back)".to_string()
        } else if d.units.is_empty() {
            "none of its units (other checkpoints hold them)".to_string()
        } else {
            let keys: Vec<String> = d
                .units
                .iter()
                .map(|u| checkpoint::unit_key(cfg, u))
                .collect();
            format!("{}: {}", counted(keys.len() as u64, "unit"), keys.join(" "))
        };
        errln!(
            "fogcal: checkpoint {} is damaged ({}); removed, recomputing {units}",
            d.name.stem(),
            d.reason
        );
    }
}

/// The pending units `--only` selects (all without it); a selector of no unit is an error.
fn select(run: &Run<'_>, mut pending: Vec<UnitNoise>) -> Result<Vec<UnitNoise>, SweepError> {
    let (cfg, only) = (run.cfg, &run.opts.only);
    if only.is_empty() {
        return Ok(pending);
    }
    if let Some(sel) = only
        .iter()
        .find(|sel| !run.units.iter().any(|u| sel.matches(u)))
    {
        return Err(SweepError::NoSuchUnit {
            selector: sel.describe(),
            levels: cfg.levels().map(|n| n.sigma_rad_s).collect(),
            points: cfg.points.len(),
            seeds: cfg.seeds,
            in_shard: run.units.len() < plan::units(cfg).len(),
        });
    }
    pending.retain(|u| only.iter().any(|sel| sel.matches(u)));
    Ok(pending)
}

/// The start line: what will run, and a first estimate of how long it should take (from the
/// calibration if the guard ran one, else the assumed throughput).
fn announce(run: &Run<'_>, pending: &[UnitNoise]) -> f64 {
    let (cfg, size) = (run.cfg, &run.size);
    let resumed = run.resumed.0;
    let steps = size.steps(pending);
    let estimate = throughput::guard_seconds(steps, size.threads, run.calibration);
    let points = if cfg.axes.is_empty() {
        "noise level"
    } else {
        "grid point"
    };
    errln!(
        "fogcal: sweep {:?}: {} ({} x {}), {} tasks, {:.3e} IMU steps, {}, {} vector lanes ({}), first estimate {:.1} s ({}){}",
        cfg.name,
        counted(run.units.len() as u64, "unit"),
        counted(cfg.points.len() as u64, points),
        counted(u64::from(cfg.seeds), "seed"),
        size.tasks(&run.units),
        size.steps(&run.units),
        counted(size.threads as u64, "thread"),
        run.opts.lanes.lanes(),
        run.opts.lanes.implementation(),
        estimate,
        basis(run.calibration, size.threads),
        if resumed > 0 {
            format!(
                "; {} resumed from checkpoints",
                counted(resumed as u64, "unit")
            )
        } else {
            String::new()
        }
    );
    announce_grid(cfg, &run.dir);
    estimate
}

/// With axes, the grid lines of the start line: the experiment of each axis combination and
/// its cost (a point's cost does not depend on its noise level), or for more than
/// [`GRID_LINES`] combinations the cheapest and the dearest and the total; every point is in
/// `sweep.json`.
fn announce_grid(cfg: &Config, dir: &RunDir) {
    for line in grid_lines(
        &GridListing::of(cfg),
        &dir.sweep_stamp().display().to_string(),
    ) {
        errln!("fogcal:   {line}");
    }
}

/// Axis combinations listed one per line on the start line; beyond, a summary.
const GRID_LINES: usize = 8;

/// The lines of [`announce_grid`] (without the `fogcal:` prefix); `stamp` names `sweep.json`.
fn grid_lines(grid: &GridListing, stamp: &str) -> Vec<String> {
    if grid.axes.is_empty() {
        return Vec::new();
    }
    let combos = grid.combinations();
    let line = |p: &PointCost| {
        format!(
            "point {}: {}: {:.3e} IMU steps per unit",
            p.point,
            grid.describe(p),
            p.imu_steps_per_unit as f64
        )
    };
    let levels = if grid.noise_levels > 1 {
        format!(", at each of {} noise levels", grid.noise_levels)
    } else {
        String::new()
    };
    if combos.len() <= GRID_LINES {
        let mut lines: Vec<String> = combos.iter().map(line).collect();
        if grid.noise_levels > 1 {
            lines.push(format!(
                "(the same {} at each of {} noise levels; every point in {stamp})",
                counted(combos.len() as u64, "axis combination"),
                grid.noise_levels
            ));
        }
        return lines;
    }
    // The first of the cheapest and of the dearest, in grid order.
    let cheapest = combos.iter().min_by_key(|p| p.imu_steps_per_unit);
    let dearest = combos.iter().rev().max_by_key(|p| p.imu_steps_per_unit);
    let (Some(cheapest), Some(dearest)) = (cheapest, dearest) else {
        return Vec::new();
    };
    vec![
        format!(
            "{}{levels}; IMU steps per unit from {:.3e} to {:.3e} ({:.3e} in all); every point and its cost in {stamp}",
            counted(combos.len() as u64, "axis combination"),
            cheapest.imu_steps_per_unit as f64,
            dearest.imu_steps_per_unit as f64,
            grid.imu_steps as f64
        ),
        format!("cheapest {}", line(cheapest)),
        format!("dearest {}", line(dearest)),
    ]
}

/// Runs the `pending` units on the scheduler, checkpointing them in batches (the first numbered
/// `first_batch`) as they finish, with progress; with `predict`, the summary's predicted spreads
/// (issue 15) as one more task of the pool. A checkpoint that cannot be written stops the sweep.
///
/// Once every unit is in, what of the tables needs no predictions (`runs`, `estimates`, the
/// summary's statistics) is written if the tables are due, while the pool may still be
/// computing the predictions: on one thread they run after the units, and the merges then
/// overlap them instead of waiting for them. (A Ctrl-C during the predictions then leaves those
/// two tables without a summary or a manifest, as one during the summary would: the manifest,
/// written last, marks a finished run.)
fn simulate(
    run: &Run<'_>,
    pending: Vec<UnitNoise>,
    announced_s: Option<f64>,
    first_batch: u32,
    predict: bool,
    cancel: &AtomicBool,
) -> Result<Simulated, Error> {
    let (resumed_tasks, tasks_total) = (run.resumed.1, run.size.tasks(&run.units));
    let progress = Progress::default();
    let mut reporter = Reporter::new(tasks_total, resumed_tasks, run.opts.quiet);
    let mut eta = Eta {
        announced_s,
        steps: run.size.steps(&pending),
        start: Instant::now(),
    };
    let mut memory = MemoryLog::new(10);
    let units_run = pending.len();
    // The longest units first, so that the last to finish are short ones.
    let pending = plan::longest_first(run.cfg, pending);
    // Bounded: finished units wait in the pool, not in memory, when checkpoints lag behind.
    let (tx, rx) = mpsc::sync_channel::<UnitResult>(2 * run.size.threads.max(1));
    let mut checkpoints = Checkpointer::start(&run.dir, first_batch, run.opts.checkpoints)
        .map_err(|e| storage_failure(e, run, checkpointed(&run.batches, &[])))?;
    let mut failed = Vec::new();
    let mut write_error = None;
    let options = SweepOptions {
        threads: run.size.threads,
        max_units_in_flight: 0,
        lanes: run.opts.lanes,
    };
    let (pool, batches, last_write, statistics) = std::thread::scope(|s| {
        let exps = &run.exps;
        let (cfg, counters) = (run.cfg, &progress);
        let mut fits = run.fits.clone();
        // A panic here must not take the units' checkpoints with it: caught, the predictions
        // are then computed again after the checkpoints are written, as before they ran beside.
        let predictions = move || {
            predict
                .then(|| {
                    let width = options.lanes;
                    catch_unwind(AssertUnwindSafe(|| {
                        summary_predictions_with(cfg, &mut fits, width)
                    }))
                    .ok()
                })
                .flatten()
        };
        let worker = s.spawn(move || {
            scheduler::run_beside(exps, pending, options, cancel, counters, tx, predictions)
        });
        // Until every unit is in (or, after Ctrl-C, the pool stops sending).
        let mut received = 0;
        while received < units_run {
            match rx.recv_timeout(Duration::from_millis(200)) {
                Ok(result) => {
                    received += 1;
                    failed.extend(store_unit(run, &mut checkpoints, &result));
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
            if let Err(e) = checkpoints.tick() {
                // Stop the sweep: nothing more can be saved.
                cancel.store(true, Ordering::SeqCst);
                write_error.get_or_insert(e);
            }
            let done = resumed_tasks + progress.tasks_done.load(Ordering::Relaxed);
            let measured = eta.measured(&progress);
            if let Some(message) = eta.correction(measured, run.size.threads) {
                reporter.message(&message);
            }
            reporter.update(done, throughput::remaining_seconds(eta.steps, measured));
            memory.progress(done, tasks_total);
        }
        // The units finished last (all of them after Ctrl-C) are written before anything else.
        let (batches, last_write) = checkpoints.finish();
        let due = write_error.is_none()
            && last_write.is_ok()
            && !cancel.load(Ordering::SeqCst)
            && missing(run, &batches, failed.len()) == 0;
        let statistics = due.then(|| {
            announce_tables(run);
            write_unit_tables(&run.dir, &all_batches(run, &batches))
        });
        let pool = worker.join().expect("scheduler thread");
        (pool, batches, last_write, statistics)
    });
    let predictions = pool.map_err(SweepError::from)?;
    reporter.finish();
    let tasks_run = progress.tasks_done.load(Ordering::Relaxed);
    memory.progress(resumed_tasks + tasks_run, tasks_total);
    let kept = checkpointed(&run.batches, &batches);
    if let Some(e) = write_error.or(last_write.err()) {
        return Err(storage_failure(e, run, kept).into());
    }
    let statistics = statistics
        .transpose()
        .map_err(|e| storage_failure(e.into(), run, kept))?;
    Ok(Simulated {
        failed,
        batches,
        predictions,
        statistics,
        units_run,
        tasks_run,
        steps: progress.steps.load(Ordering::Relaxed),
        memory,
    })
}

/// The estimate of the start line, corrected once from the run's own throughput.
struct Eta {
    /// The start line's estimate, s (`None` with `--quiet`, or once corrected).
    announced_s: Option<f64>,
    /// IMU steps of the pending units.
    steps: f64,
    /// When the simulation started.
    start: Instant,
}

impl Eta {
    /// The steps done so far and the time they took.
    fn measured(&self, progress: &Progress) -> Measured {
        Measured {
            steps: progress.steps.load(Ordering::Relaxed),
            seconds: self.start.elapsed().as_secs_f64(),
        }
    }

    /// A message, once, when the measured throughput puts the whole run far from the start
    /// line's estimate.
    fn correction(&mut self, measured: Measured, threads: usize) -> Option<String> {
        let announced = self.announced_s?;
        let total = throughput::corrected_total_seconds(announced, self.steps, measured)?;
        self.announced_s = None;
        Some(format!(
            "fogcal: measured {:.2e} IMU steps/s on {}: the run should take about {total:.0} s in all, not the {announced:.1} s first estimated",
            measured.steps_per_second()?,
            counted(threads as u64, "thread")
        ))
    }
}

/// Hands a finished unit to the checkpoints; a failed one (or one with non-finite results) is
/// returned.
fn store_unit(
    run: &Run<'_>,
    checkpoints: &mut Checkpointer,
    result: &UnitResult,
) -> Option<FailedUnit> {
    let u = &result.noise;
    match &result.status {
        UnitStatus::Done(passes) => {
            let exp = &run.exps[u.sigma_index as usize];
            checkpoints.add(exp, run.cfg, u, passes)
        }
        UnitStatus::Failed(msg) => Some(FailedUnit::new(run.cfg, u, msg.clone())),
    }
}

/// A checkpoint or a table that could not be written (a full disk, a file-size limit, a folder
/// that became unwritable); `kept` units have their checkpoint.
fn storage_failure(source: StoreError, run: &Run<'_>, kept: usize) -> SweepError {
    SweepError::Storage {
        source: Box::new(source),
        kept,
        checkpoints: run.dir.checkpoints(),
        command: run.opts.command.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The smoke sweep at one noise level with an axis of `durations` (s).
    fn grid(durations: &[u32], levels: &str) -> GridListing {
        let values: Vec<String> = durations.iter().map(|d| d.to_string()).collect();
        let text = include_str!("../../../../sweeps/smoke.toml").replace(
            "sigma_rad_s = { from = 1e-8, to = 1e-6, points = 3 }",
            &format!("sigma_rad_s = {levels}"),
        ) + &format!(
            "[[axis]]\nname = \"t_s\"\nkeys = [\"run.autonomous_s\"]\nvalues = [{}]\n",
            values.join(", ")
        );
        GridListing::of(&Config::from_toml(&text, "t").unwrap())
    }

    #[test]
    fn a_small_grid_lists_every_combination_and_its_cost() {
        let g = grid(&[120, 60], "[1e-7]");
        let lines = grid_lines(&g, "out/sweep.json");
        // smoke: 50 Hz, 12 orientations, 3 passes.
        assert_eq!(
            lines,
            [
                format!(
                    "point 0: t_s = 120: {:.3e} IMU steps per unit",
                    36.0 * 6000.0
                ),
                format!(
                    "point 1: t_s = 60: {:.3e} IMU steps per unit",
                    36.0 * 3000.0
                ),
            ]
        );
        let g = grid(&[120, 60], "[1e-8, 1e-7]");
        let lines = grid_lines(&g, "out/sweep.json");
        assert_eq!(lines.len(), 3);
        assert!(lines[2].contains("at each of 2 noise levels"), "{lines:?}");
    }

    #[test]
    fn a_big_grid_is_summarised_by_its_cheapest_and_dearest_point() {
        // 30 distinct durations, 30 + 10 ((7k + 3) mod 30) s: the shortest (30 s) at k = 21,
        // the longest (320 s) at k = 8.
        let durations: Vec<u32> = (0..30).map(|k| 30 + 10 * ((7 * k + 3) % 30)).collect();
        let g = grid(&durations, "[1e-8, 1e-7]");
        let lines = grid_lines(&g, "out/sweep.json");
        assert_eq!(lines.len(), 3, "{lines:#?}");
        assert!(lines[0].starts_with("30 axis combinations, at each of 2 noise levels"));
        let (lo, hi) = (36.0 * 50.0 * 30.0, 36.0 * 50.0 * 320.0);
        // 2 noise levels x 4 seeds of every duration.
        let total: f64 = 8.0 * 36.0 * 50.0 * (30..=320).step_by(10).sum::<u32>() as f64;
        assert!(
            lines[0].contains(&format!("from {lo:.3e} to {hi:.3e} ({total:.3e} in all)")),
            "{}",
            lines[0]
        );
        assert!(lines[0].ends_with("in out/sweep.json"));
        assert_eq!(
            lines[1],
            format!("cheapest point 21: t_s = 30: {lo:.3e} IMU steps per unit")
        );
        assert_eq!(
            lines[2],
            format!("dearest point 8: t_s = 320: {hi:.3e} IMU steps per unit")
        );
        // No axes, no grid lines.
        let plain = GridListing::of(&Config::paper());
        assert!(grid_lines(&plain, "x").is_empty());
    }
}
