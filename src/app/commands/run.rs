//! `fogcal run`: a sweep from configuration to tables, with checkpoints.
//!
//! Output folder layout (default `results/<sweep name>/`):
//!
//! ```text
//! sweep.json                   the resolved configuration and its hash, written first
//! checkpoints/u-SSSS-EEEEEE.runs.parquet       one pair per finished (sigma, seed) unit
//! checkpoints/u-SSSS-EEEEEE.estimates.parquet  (SSSS = sigma index, EEEEEE = seed)
//! runs.parquet, estimates.parquet, summary.parquet, manifest.json   when the sweep is complete
//! shards/I-of-N/               `--shard I/N`: a run folder of one shard's units (crate::store::shard)
//! ```
//!
//! Every file is written to a temporary name and renamed, so a reader never sees half a file.
//! A unit counts as done when both of its checkpoint files exist; after a crash, a kill or
//! Ctrl-C, `--resume` validates the checkpoints (a file that does not read back is recomputed,
//! with a message) and runs only the missing units. The final tables are merged from the
//! checkpoints sorted by their keys, so they equal those of an uninterrupted run.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant, SystemTime};

use serde::Serialize;

use crate::app::memory::{MemoryLog, MemorySample};
use crate::app::progress::Reporter;
use crate::config::Config;
use crate::engine::scheduler::{self, Progress, SweepOptions, UnitResult, UnitStatus};
use crate::error::Error;
use crate::model::experiment::{Experiment, UnitNoise};
use crate::store::records;
use crate::store::tables;

/// How `fogcal run` was asked to behave.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub out: PathBuf,
    /// Worker threads, 0 = all cores.
    pub threads: usize,
    pub resume: bool,
    pub force: bool,
    pub quiet: bool,
    /// The command line that reproduces this run, for messages.
    pub command: String,
    /// A run estimated to take longer than this (minutes) needs `yes`.
    pub max_minutes: f64,
    /// Run even when the estimate exceeds `max_minutes`.
    pub yes: bool,
    /// Run only these units (sigma rad/s, seed); empty: all.
    pub only: Vec<UnitSelector>,
}

/// A unit named on the command line: `sigma=1e-7,seed=3` (the form failed units are reported in),
/// or `point=4,seed=3` by its grid point (`sigma_index`; the form of sweeps with axes, where a
/// sigma names several grid points).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitSelector {
    pub sigma_rad_s: Option<f64>,
    pub point: Option<u32>,
    pub seed: u32,
}

impl std::str::FromStr for UnitSelector {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let (mut sigma, mut point, mut seed) = (None, None, None);
        for part in text.split(',') {
            match part.trim().split_once('=') {
                Some(("sigma", v)) => {
                    sigma = Some(v.parse::<f64>().map_err(|e| format!("sigma {v:?}: {e}"))?)
                }
                Some(("point", v)) => {
                    point = Some(v.parse::<u32>().map_err(|e| format!("point {v:?}: {e}"))?)
                }
                Some(("seed", v)) => {
                    seed = Some(v.parse::<u32>().map_err(|e| format!("seed {v:?}: {e}"))?)
                }
                _ => {
                    return Err(format!(
                        "{part:?}: expected sigma=<rad/s>,seed=<index> or point=<grid point>,seed=<index>"
                    ));
                }
            }
        }
        match (sigma.is_some() || point.is_some(), seed) {
            (true, Some(seed)) => Ok(Self {
                sigma_rad_s: sigma,
                point,
                seed,
            }),
            _ => Err(format!(
                "{text:?}: give sigma=<rad/s> (or point=<grid point>) and seed=<index>"
            )),
        }
    }
}

impl UnitSelector {
    fn matches(&self, u: &UnitNoise) -> bool {
        self.seed == u.seed
            && self.point.is_none_or(|p| p == u.sigma_index)
            && self
                .sigma_rad_s
                .is_none_or(|s| (s - u.sigma_rad_s).abs() <= 1e-9 * u.sigma_rad_s.abs())
    }

    /// The selector of a unit, as printed for reruns: by sigma, or by grid point in a sweep with
    /// axes.
    pub fn key_of(cfg: &Config, u: &UnitNoise) -> String {
        if cfg.axes.is_empty() {
            format!("sigma={:e},seed={}", u.sigma_rad_s, u.seed)
        } else {
            format!("point={},seed={}", u.sigma_index, u.seed)
        }
    }

    fn describe(&self) -> String {
        let mut parts = Vec::new();
        if let Some(s) = self.sigma_rad_s {
            parts.push(format!("sigma={s:e}"));
        }
        if let Some(p) = self.point {
            parts.push(format!("point={p}"));
        }
        parts.push(format!("seed={}", self.seed));
        parts.join(",")
    }
}

/// The throughput the time estimate assumes, IMU steps per second per thread: measured 26.7 M in
/// release on the project's machine (README, Performance), rounded down; debug builds are slower.
const STEPS_PER_SECOND_PER_THREAD: f64 = if cfg!(debug_assertions) { 5e6 } else { 2e7 };

/// The estimated wall time of `steps` IMU steps on `threads` threads, s.
pub fn estimated_seconds(steps: f64, threads: usize) -> f64 {
    steps / (STEPS_PER_SECOND_PER_THREAD * threads.max(1) as f64)
}

/// What a finished (or interrupted) run did.
#[derive(Debug, Clone)]
pub struct RunReport {
    pub out: PathBuf,
    pub interrupted: bool,
    /// Units of the sweep still without checkpoints after an `--only` run (no tables then).
    pub missing_units: usize,
    pub failed_units: Vec<FailedUnit>,
    pub manifest: Option<Manifest>,
}

#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct FailedUnit {
    pub sigma_index: u32,
    pub sigma_rad_s: f64,
    pub seed: u32,
    pub error: String,
    /// The `--only` key that reruns this unit alone.
    pub only: String,
}

/// `manifest.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Manifest {
    pub fogcal_version: &'static str,
    pub git_commit: &'static str,
    pub sweep: String,
    pub config_hash: String,
    pub config: serde_json::Value,
    pub config_toml: String,
    pub master_seed: u64,
    pub threads: usize,
    pub units_total: usize,
    pub units_resumed: usize,
    pub units_run: usize,
    pub units_failed: usize,
    pub failed_units: Vec<FailedUnit>,
    pub tasks_total: u64,
    pub tasks_run: u64,
    pub orientations: usize,
    pub passes: u32,
    pub steps_per_orientation_run: usize,
    pub steps_simulated: u64,
    pub start_time: String,
    pub end_time: String,
    pub wall_time_s: f64,
    pub tables: Vec<String>,
    /// Resident memory at every 10 % of the tasks and after the tables (Linux; else empty).
    pub memory: Vec<MemorySample>,
}

/// The hash and canonical text of a resolved configuration.
pub fn config_identity(cfg: &Config) -> (String, String) {
    let text = toml::to_string(&cfg.raw).expect("configuration serialises");
    (blake3::hash(text.as_bytes()).to_hex().to_string(), text)
}

#[derive(Debug, Serialize, serde::Deserialize)]
struct SweepStamp {
    config_hash: String,
    config_toml: String,
}

fn checkpoint_paths(dir: &Path, u: &UnitNoise) -> (PathBuf, PathBuf) {
    let stem = format!("u-{:04}-{:06}", u.sigma_index, u.seed);
    (
        dir.join(format!("{stem}.runs.parquet")),
        dir.join(format!("{stem}.estimates.parquet")),
    )
}

/// Files a run writes into its folder; `--force` removes exactly these.
const OUTPUTS: [&str; 6] = [
    "sweep.json",
    "runs.parquet",
    "estimates.parquet",
    "summary.parquet",
    "manifest.json",
    "checkpoints",
];

fn io_err(what: &str, path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Other(format!("{what} {}: {e}", path.display()))
}

/// Prepare the output folder: refuse an existing run unless resuming or forced.
fn prepare(
    out: &Path,
    cfg: &Config,
    opts: &RunOptions,
    hash: &str,
    text: &str,
) -> Result<(), Error> {
    let stamp_path = out.join("sweep.json");
    let exists = out.exists()
        && std::fs::read_dir(out)
            .map_err(|e| io_err("cannot read", out, e))?
            .flatten()
            .any(|e| e.file_name() != LOCK);
    if exists {
        if opts.resume {
            let stamp: SweepStamp = std::fs::read(&stamp_path)
                .ok()
                .and_then(|b| serde_json::from_slice(&b).ok())
                .ok_or_else(|| {
                    Error::Other(format!(
                        "{} holds no sweep.json of a fogcal run: cannot resume there",
                        out.display()
                    ))
                })?;
            if stamp.config_hash != hash {
                return Err(Error::Other(format!(
                    "{} holds a run of another configuration (hash {} vs {hash} for sweep {:?}): resume it with its own sweep file, or use --force to overwrite",
                    out.display(),
                    stamp.config_hash,
                    cfg.name
                )));
            }
        } else if opts.force {
            for name in OUTPUTS {
                let p = out.join(name);
                if p.is_dir() {
                    std::fs::remove_dir_all(&p).map_err(|e| io_err("cannot remove", &p, e))?;
                } else if p.exists() {
                    std::fs::remove_file(&p).map_err(|e| io_err("cannot remove", &p, e))?;
                }
            }
        } else {
            return Err(Error::Other(format!(
                "output folder {} already exists: use --resume to finish that run, --force to overwrite it, or --out to choose another folder",
                out.display()
            )));
        }
    }
    let ckpt = out.join("checkpoints");
    std::fs::create_dir_all(&ckpt).map_err(|e| io_err("cannot create", &ckpt, e))?;
    remove_stale_temporaries(out);
    remove_stale_temporaries(&ckpt);
    if !stamp_path.exists() {
        let stamp = SweepStamp {
            config_hash: hash.to_string(),
            config_toml: text.to_string(),
        };
        tables::write_bytes_atomic(
            &stamp_path,
            &serde_json::to_vec_pretty(&stamp).expect("serialises"),
        )
        .map_err(|e| Error::Other(e.to_string()))?;
    }
    Ok(())
}

/// The lock file of an output folder: it holds the pid of the run writing there.
const LOCK: &str = "fogcal.lock";

/// Exclusive use of an output folder for the lifetime of a run; released on drop. A lock whose
/// process no longer runs (a killed run) is stale and taken over, with a message.
pub(crate) struct RunLock {
    path: PathBuf,
}

impl RunLock {
    pub(crate) fn acquire(out: &Path) -> Result<Self, Error> {
        std::fs::create_dir_all(out).map_err(|e| io_err("cannot create", out, e))?;
        let path = out.join(LOCK);
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    use std::io::Write;
                    writeln!(f, "{}", std::process::id())
                        .map_err(|e| io_err("cannot write", &path, e))?;
                    return Ok(Self { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let owner = std::fs::read_to_string(&path)
                        .ok()
                        .and_then(|t| t.trim().parse::<u32>().ok());
                    match owner {
                        Some(pid) if Path::new(&format!("/proc/{pid}")).exists() => {
                            return Err(Error::Other(format!(
                                "another fogcal run (pid {pid}) is writing to {}: wait for it to finish, or use another --out folder",
                                out.display()
                            )));
                        }
                        _ => {
                            eprintln!(
                                "fogcal: removing the stale lock {} of a run that no longer exists",
                                path.display()
                            );
                            let _ = std::fs::remove_file(&path);
                        }
                    }
                }
                Err(e) => return Err(io_err("cannot create", &path, e)),
            }
        }
        Err(Error::Other(format!(
            "cannot take the lock {}: it keeps reappearing",
            path.display()
        )))
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Remove the temporary files (`.<name>.tmp-<pid>-<n>`, see [`tables::write_atomic`]) that a
/// killed run left in `dir`: those whose writing process no longer exists.
fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some((_, tail)) = name.strip_prefix('.').and_then(|n| n.rsplit_once(".tmp-")) else {
            continue;
        };
        let Some(pid) = tail.split('-').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        if !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Run (or resume) a sweep into `opts.out`. `cancel` is set by the Ctrl-C handler.
pub fn run_sweep(cfg: &Config, opts: &RunOptions, cancel: &AtomicBool) -> Result<RunReport, Error> {
    run_units(cfg, opts, crate::engine::plan::units(cfg), cancel)
}

/// [`run_sweep`] restricted to `units`, a sub-list of `crate::engine::plan::units(cfg)` in its order (a shard,
/// see [`crate::store::shard`]): the tables and the manifest of `opts.out` then hold these units only.
pub fn run_units(
    cfg: &Config,
    opts: &RunOptions,
    units: Vec<UnitNoise>,
    cancel: &AtomicBool,
) -> Result<RunReport, Error> {
    let start_time = SystemTime::now();
    let start = Instant::now();
    let (hash, text) = config_identity(cfg);
    let out = opts.out.clone();
    let exps = crate::engine::plan::experiments(cfg)?;
    let threads = if opts.threads == 0 {
        rayon::current_num_threads()
    } else {
        opts.threads
    };
    // Refuse a run far longer than meant (a typo like `seeds = 100000`) before touching anything.
    let unit_steps = |u: &UnitNoise| cfg.spec(u.sigma_index as usize).steps_per_unit();
    let unit_tasks = |u: &UnitNoise| cfg.spec(u.sigma_index as usize).tasks_per_unit();
    let all_steps = units.iter().map(unit_steps).sum::<u64>() as f64;
    let estimate = estimated_seconds(all_steps, threads);
    if estimate > 60.0 * opts.max_minutes && !opts.yes {
        return Err(Error::Other(format!(
            "sweep {:?} holds {all_steps:.3e} IMU steps, an estimated {:.1} min on {threads} threads, more than --max-minutes {}: check the sweep file, then pass --yes to run it",
            cfg.name,
            estimate / 60.0,
            opts.max_minutes
        )));
    }
    let _lock = RunLock::acquire(&out)?;
    prepare(&out, cfg, opts, &hash, &text)?;
    let ckpt = out.join("checkpoints");

    let mut pending = Vec::new();
    let mut resumed = 0;
    let mut resumed_tasks = 0;
    for u in &units {
        let (runs, est) = checkpoint_paths(&ckpt, u);
        if runs.exists() && est.exists() {
            match (tables::read_runs(&runs), tables::read_estimates(&est)) {
                (Ok(_), Ok(_)) => {
                    resumed += 1;
                    resumed_tasks += unit_tasks(u);
                    continue;
                }
                (r, e) => {
                    let why = r
                        .err()
                        .map(|e| e.to_string())
                        .or(e.err().map(|e| e.to_string()))
                        .unwrap_or_default();
                    eprintln!(
                        "fogcal: checkpoint of unit sigma={:e},seed={} is unreadable ({why}); recomputing it",
                        u.sigma_rad_s, u.seed
                    );
                    let _ = std::fs::remove_file(&runs);
                    let _ = std::fs::remove_file(&est);
                }
            }
        }
        pending.push(*u);
    }
    if !opts.only.is_empty() {
        for sel in &opts.only {
            if !units.iter().any(|u| sel.matches(u)) {
                return Err(Error::Other(format!(
                    "--only {}: the sweep has no such unit (noise levels {:?} rad/s, grid points 0..{}, seeds 0..{}){}",
                    sel.describe(),
                    cfg.levels().map(|n| n.sigma_rad_s).collect::<Vec<_>>(),
                    cfg.points.len(),
                    cfg.seeds,
                    if units.len() < crate::engine::plan::units(cfg).len() {
                        " in this shard"
                    } else {
                        ""
                    }
                )));
            }
        }
        pending.retain(|u| opts.only.iter().any(|sel| sel.matches(u)));
    }

    let tasks_total: u64 = units.iter().map(unit_tasks).sum();

    if !opts.quiet {
        eprintln!(
            "fogcal: sweep {:?}: {} units ({} {} x {} seeds), {} tasks, {:.3e} IMU steps, {} threads, estimated {:.1} s{}",
            cfg.name,
            units.len(),
            cfg.points.len(),
            if cfg.axes.is_empty() {
                "noise levels"
            } else {
                "grid points"
            },
            cfg.seeds,
            tasks_total,
            all_steps,
            threads,
            estimated_seconds(pending.iter().map(unit_steps).sum::<u64>() as f64, threads),
            if resumed > 0 {
                format!("; {resumed} units resumed from checkpoints")
            } else {
                String::new()
            }
        );
    }

    let progress = Progress::default();
    let mut reporter = Reporter::new(tasks_total, resumed_tasks, opts.quiet);
    let mut memory = MemoryLog::new(10);
    // Bounded: finished units wait in the pool, not in memory, when checkpoints lag behind.
    let (tx, rx) = mpsc::sync_channel::<UnitResult>(2 * threads.max(1));
    let mut failed = Vec::new();
    let mut write_error: Option<Error> = None;
    let run_units = pending.len();
    std::thread::scope(|s| -> Result<(), Error> {
        let worker = s.spawn(|| {
            scheduler::run(
                &exps,
                pending,
                SweepOptions {
                    threads,
                    max_units_in_flight: 0,
                },
                cancel,
                &progress,
                tx,
            )
        });
        loop {
            match rx.recv_timeout(Duration::from_millis(200)) {
                Ok(result) => {
                    if let Err(e) = checkpoint(&exps, cfg, &ckpt, &result, &mut failed) {
                        // Stop the sweep: nothing more can be saved.
                        cancel.store(true, Ordering::SeqCst);
                        write_error.get_or_insert(e);
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
            let done = resumed_tasks + progress.tasks_done.load(Ordering::Relaxed);
            reporter.update(done);
            memory.progress(done, tasks_total);
        }
        worker
            .join()
            .expect("scheduler thread")
            .map_err(|e| Error::Other(format!("cannot start the thread pool: {e}")))
    })?;
    reporter.finish();
    memory.progress(
        resumed_tasks + progress.tasks_done.load(Ordering::Relaxed),
        tasks_total,
    );
    if let Some(e) = write_error {
        return Err(storage_failure(e, &ckpt, &opts.command));
    }
    if cancel.load(Ordering::SeqCst) {
        return Ok(RunReport {
            out,
            interrupted: true,
            missing_units: 0,
            failed_units: failed,
            manifest: None,
        });
    }

    // With --only, the tables wait until every unit has its checkpoint.
    let missing = units
        .iter()
        .filter(|u| {
            let (r, e) = checkpoint_paths(&ckpt, u);
            let checkpointed = r.exists() && e.exists();
            let failed_now = failed
                .iter()
                .any(|f| f.sigma_index == u.sigma_index && f.seed == u.seed);
            !checkpointed && !failed_now
        })
        .count();
    if missing > 0 {
        return Ok(RunReport {
            out,
            interrupted: false,
            missing_units: missing,
            failed_units: failed,
            manifest: None,
        });
    }

    // Merge the checkpoints of the units that succeeded into the final tables.
    let done: Vec<&UnitNoise> = units
        .iter()
        .filter(|u| {
            !failed
                .iter()
                .any(|f: &FailedUnit| f.sigma_index == u.sigma_index && f.seed == u.seed)
        })
        .collect();
    let (mut runs_in, mut est_in): (Vec<PathBuf>, Vec<PathBuf>) =
        done.iter().map(|u| checkpoint_paths(&ckpt, u)).unzip();
    let tables_err =
        |e: tables::TableError| storage_failure(Error::Other(e.to_string()), &ckpt, &opts.command);
    if done.is_empty() {
        // Every unit failed: tables without rows (a shard's, for one, still merges with the others).
        let (runs, est) = (
            ckpt.join("empty.runs.parquet"),
            ckpt.join("empty.estimates.parquet"),
        );
        tables::write_runs(&runs, &[]).map_err(tables_err)?;
        tables::write_estimates(&est, &[]).map_err(tables_err)?;
        runs_in.push(runs);
        est_in.push(est);
    }
    write_tables(&runs_in, &est_in, &out, &ckpt, cfg).map_err(tables_err)?;
    if done.is_empty() {
        for p in runs_in.iter().chain(&est_in) {
            let _ = std::fs::remove_file(p);
        }
    }
    memory.record(100, "tables written");

    let end_time = SystemTime::now();
    let manifest = Manifest {
        fogcal_version: env!("CARGO_PKG_VERSION"),
        git_commit: env!("FOGCAL_GIT_COMMIT"),
        sweep: cfg.name.clone(),
        config_hash: hash,
        config: serde_json::to_value(&cfg.raw).expect("serialises"),
        config_toml: text,
        master_seed: cfg.master_seed,
        threads,
        units_total: units.len(),
        units_resumed: resumed,
        units_run: run_units,
        units_failed: failed.len(),
        failed_units: failed.clone(),
        tasks_total,
        tasks_run: progress.tasks_done.load(Ordering::Relaxed),
        orientations: exps[0].orientation_count(),
        passes: exps[0].passes(),
        steps_per_orientation_run: exps[0].steps_per_run(),
        steps_simulated: progress.steps.load(Ordering::Relaxed),
        start_time: humantime::format_rfc3339_millis(start_time).to_string(),
        end_time: humantime::format_rfc3339_millis(end_time).to_string(),
        wall_time_s: start.elapsed().as_secs_f64(),
        tables: vec![
            "runs.parquet".into(),
            "estimates.parquet".into(),
            "summary.parquet".into(),
        ],
        memory: memory.samples().to_vec(),
    };
    tables::write_bytes_atomic(
        &out.join("manifest.json"),
        &serde_json::to_vec_pretty(&manifest).expect("serialises"),
    )
    .map_err(tables_err)?;
    Ok(RunReport {
        out,
        interrupted: false,
        missing_units: 0,
        failed_units: failed,
        manifest: Some(manifest),
    })
}

/// Writes `runs.parquet`, `estimates.parquet` and `summary.parquet` into `out` from the partial
/// files `runs_in` / `est_in` (checkpoints, or the tables of shards), concatenated in the order
/// given; `scratch` holds the intermediate files. The summary gets the prediction columns of
/// `cfg` ([`crate::analysis::predict::summary_predictions`]).
pub(crate) fn write_tables(
    runs_in: &[PathBuf],
    est_in: &[PathBuf],
    out: &Path,
    scratch: &Path,
    cfg: &Config,
) -> Result<(), tables::TableError> {
    // Units are in key order (`engine::plan::units`) and each checkpoint is sorted within its unit
    // (`records::rows`), so concatenation in this order is the sorted table: no sort keys, which
    // keeps polars' merge streaming and the memory flat in the size of the sweep.
    merge_in_stages(runs_in, &out.join("runs.parquet"), scratch, "runs")?;
    merge_in_stages(est_in, &out.join("estimates.parquet"), scratch, "estimates")?;
    // write_summary goes through polars' in-memory ParquetWriter, which stores the string columns
    // as Utf8View (pyarrow's `string_view`, which pyarrow cannot compare or filter: `filters=`
    // on `method` fails); the streaming sink of merge_parquet stores LargeUtf8, as for runs and
    // estimates. So the summary is written next to the checkpoints and copied through it.
    let summary_tmp = scratch.join("summary.parquet");
    tables::write_summary(&out.join("estimates.parquet"), &summary_tmp)?;
    tables::add_prediction_columns(&summary_tmp, &crate::analysis::predict::summary_predictions(cfg))?;
    let copied = tables::merge_parquet(
        std::slice::from_ref(&summary_tmp),
        &out.join("summary.parquet"),
        &[],
    );
    let _ = std::fs::remove_file(&summary_tmp);
    copied
}

/// polars' scan holds buffers for every input at once, so its memory grows with the number of
/// files; merging at most this many at a time keeps the peak flat in the size of the sweep.
const MERGE_FAN_IN: usize = 16;

/// Concatenate `inputs` (in order) into `output`, through intermediate files in `scratch` when
/// there are more than [`MERGE_FAN_IN`] of them.
fn merge_in_stages(
    inputs: &[PathBuf],
    output: &Path,
    scratch: &Path,
    stem: &str,
) -> Result<(), tables::TableError> {
    if inputs.len() <= MERGE_FAN_IN {
        return tables::merge_parquet(inputs, output, &[]);
    }
    let mut stage = Vec::new();
    for (i, chunk) in inputs.chunks(MERGE_FAN_IN).enumerate() {
        let path = scratch.join(format!("merge-{stem}-{}-{i:05}.parquet", inputs.len()));
        tables::merge_parquet(chunk, &path, &[])?;
        stage.push(path);
    }
    let result = merge_in_stages(&stage, output, scratch, stem);
    for p in &stage {
        let _ = std::fs::remove_file(p);
    }
    result
}

/// A checkpoint or a table that could not be written (a full disk, a file-size limit, a folder
/// that became unwritable): the checkpoints already on disk are complete files (atomic writes), so
/// the message counts them and says how to finish once the cause is removed.
fn storage_failure(error: Error, ckpt: &Path, command: &str) -> Error {
    let kept = std::fs::read_dir(ckpt).map_or(0, |entries| {
        entries
            .filter_map(Result::ok)
            .filter(|e| {
                let name = e.file_name();
                let name = name.to_string_lossy();
                name.starts_with("u-") && name.ends_with(".estimates.parquet")
            })
            .count()
    });
    Error::Other(format!(
        "{error}\nfogcal: the checkpoints of {kept} finished units are intact in {}. Free disk space (or make the folder writable), then finish with:\n  {command} --resume",
        ckpt.display()
    ))
}

fn checkpoint(
    exps: &[Experiment],
    cfg: &Config,
    dir: &Path,
    result: &UnitResult,
    failed: &mut Vec<FailedUnit>,
) -> Result<(), Error> {
    match &result.status {
        UnitStatus::Done(passes) => {
            let (runs, est) = checkpoint_paths(dir, &result.noise);
            let exp = &exps[result.noise.sigma_index as usize];
            let (run_rows, est_rows) = records::rows(exp, cfg, &result.noise, passes);
            let err =
                |e: tables::TableError| Error::Other(format!("cannot write a checkpoint: {e}"));
            // Estimates last: a unit is done only when both files exist.
            let written = tables::write_runs(&runs, &run_rows)
                .and_then(|()| tables::write_estimates(&est, &est_rows));
            match written {
                Ok(()) => {}
                // A non-finite result fails its unit, never the table.
                Err(e @ tables::TableError::NonFinite { .. }) => {
                    let _ = std::fs::remove_file(&runs);
                    failed.push(FailedUnit {
                        sigma_index: result.noise.sigma_index,
                        sigma_rad_s: result.noise.sigma_rad_s,
                        seed: result.noise.seed,
                        error: format!("non-finite result: {e}"),
                        only: UnitSelector::key_of(cfg, &result.noise),
                    });
                }
                Err(e) => return Err(err(e)),
            }
        }
        UnitStatus::Failed(msg) => failed.push(FailedUnit {
            sigma_index: result.noise.sigma_index,
            sigma_rad_s: result.noise.sigma_rad_s,
            seed: result.noise.seed,
            error: msg.clone(),
            only: UnitSelector::key_of(cfg, &result.noise),
        }),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::tables::RunRow;

    fn row(seed: u32, orientation: u32) -> RunRow {
        RunRow {
            sigma_index: 0,
            sigma_rad_s: 1e-7,
            arw_rad_sqrt_s: 1e-8,
            seed,
            pass: 0,
            orientation,
            method: "paper".into(),
            drift_n_rad_s: f64::from(seed) * 1e-9,
            drift_up_rad_s: 0.0,
            drift_e_rad_s: -f64::from(orientation),
            s_d: 0.5,
            fit_rms_dv_e_m_s: Some(1e-6),
            fit_rms_att_n_rad: None,
            fit_rms_dv_n_m_s: Some(2e-6),
            fit_rms_att_e_rad: None,
            fit_rms_dr_n_m: None,
            fit_rms_dr_e_m: None,
            fit_rms_att_up_rad: None,
            axes: Vec::new(),
        }
    }

    #[test]
    fn staged_merge_is_the_concatenation_in_input_order() {
        let dir = tempfile::tempdir().unwrap();
        let n = 3 * MERGE_FAN_IN + 5; // two stages
        let mut inputs = Vec::new();
        let mut expected = Vec::new();
        for seed in 0..n as u32 {
            let rows = vec![row(seed, 1), row(seed, 2)];
            let path = dir.path().join(format!("u-{seed:06}.runs.parquet"));
            tables::write_runs(&path, &rows).unwrap();
            inputs.push(path);
            expected.extend(rows);
        }
        let out = dir.path().join("runs.parquet");
        merge_in_stages(&inputs, &out, dir.path(), "runs").unwrap();
        assert_eq!(tables::read_runs(&out).unwrap(), expected);
        // The intermediate files are gone.
        let left: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with("merge-"))
            .collect();
        assert!(left.is_empty());
    }
}
