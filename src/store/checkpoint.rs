//! Checkpoints: the rows of the finished units in `checkpoints/`, written in batches while the
//! sweep runs, so that an interrupted run resumes where it stopped.
//!
//! A batch is one file ([`RunDir::batch_file`], `b-NNNNNN.batch`, the format of
//! [`crate::store::batch_file`]), written atomically: its units are done when it exists. The
//! [`Checkpointer`] gathers the units as they finish (each unit's rows checked finite and
//! encoded at once, so that a unit with a NaN fails alone) and hands a batch to its writer
//! thread when it holds [`Limits::units`] units or its first unit finished [`Limits::age`] ago;
//! the simulation never waits for a write unless a whole batch is still queued (then the writer
//! is the bottleneck, and the bounded queue keeps the memory flat). A kill loses the units of the
//! open batch (those finished within the last second or so), the queued one and those in flight.
//! Within a batch the units are in plan order (grid point, seed), each unit's rows sorted by the
//! tables' keys ([`records::rows`]).
//!
//! On resume every checkpoint is read back ([`scan`]): a batch whose file does not read back
//! (truncated, overwritten, a hash or a record that does not match), or that holds a unit of no
//! planned unit or of another checkpoint, is removed and its units computed again. The
//! checkpoints of earlier versions of fogcal are read too, so that their runs resume: batches as
//! a Parquet pair (`b-NNNNNN.runs.parquet` and `.estimates.parquet`: one that lacks one of its two
//! files, or whose two files hold different units, is damaged) and, before the batches, one
//! pair per unit (`u-SSSS-EEEEEE`, read as a batch of one unit).

use std::collections::{BTreeMap, HashMap};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::config::Config;
use crate::model::chain::{Chain, UnitOutcome};
use crate::model::experiment::UnitNoise;
use crate::store::batch_file::{self, BatchFile, BatchFileError, UnitRecord};
use crate::store::error::StoreError;
use crate::store::manifest::FailedUnit;
use crate::store::records;
use crate::store::run_dir::{
    CheckpointFiles, CheckpointKind, CheckpointName, RunDir, checkpoint_file,
};
use crate::store::tables::{self, TableError};

/// The key that names a unit in messages, in `failed_units` and in `shard.json`, as `--only`
/// takes it: `sigma=S,seed=N`, or `point=I,seed=N` in a sweep with axes (where a sigma names
/// several grid points).
pub fn unit_key(cfg: &Config, u: &UnitNoise) -> String {
    if cfg.axes.is_empty() {
        format!("sigma={:e},seed={}", u.sigma_rad_s, u.seed)
    } else {
        format!("point={},seed={}", u.sigma_index, u.seed)
    }
}

impl FailedUnit {
    /// Unit `u` of `cfg`, failed with `error`.
    pub fn new(cfg: &Config, u: &UnitNoise, error: String) -> Self {
        Self {
            sigma_index: u.sigma_index,
            sigma_rad_s: u.sigma_rad_s,
            seed: u.seed,
            error,
            only: unit_key(cfg, u),
        }
    }

    /// Whether this is unit `u`.
    pub fn is(&self, u: &UnitNoise) -> bool {
        (self.sigma_index, self.seed) == (u.sigma_index, u.seed)
    }
}

/// A unit's place in the tables: (grid point, seed), the order of [`crate::engine::plan::units`].
type UnitId = (u32, u32);

fn id(u: &UnitNoise) -> UnitId {
    (u.sigma_index, u.seed)
}

/// A complete checkpoint: its files and its units, in plan order.
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
    /// Its name (a batch, or a unit's checkpoint of fogcal before the batches).
    pub name: CheckpointName,
    /// Its file or files.
    pub files: BatchFiles,
    /// Its units, in plan order (at least one).
    pub units: Vec<UnitNoise>,
}

/// Where a checkpoint's rows are.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BatchFiles {
    /// A batch file ([`crate::store::batch_file`]).
    Records(std::path::PathBuf),
    /// A Parquet pair, as fogcal wrote checkpoints before the batch files.
    Parquet(CheckpointFiles),
}

impl BatchFiles {
    /// Removes the files (a damaged checkpoint's).
    fn remove(&self) {
        match self {
            Self::Records(path) => {
                let _ = std::fs::remove_file(path);
            }
            Self::Parquet(files) => {
                let _ = std::fs::remove_file(&files.runs);
                let _ = std::fs::remove_file(&files.estimates);
            }
        }
    }
}

/// What was wrong with a checkpoint found on resume.
#[derive(Debug, thiserror::Error)]
pub enum Damage {
    /// A Parquet file does not read back.
    #[error("{0}")]
    Unreadable(Box<TableError>),
    /// The batch file does not read back.
    #[error("{0}")]
    Corrupt(BatchFileError),
    /// One of the two files is missing (killed between the two writes, or removed).
    #[error("its {missing} file is missing")]
    HalfMissing {
        /// `runs` or `estimates`.
        missing: &'static str,
    },
    /// The files do not hold what a checkpoint of this run holds.
    #[error("{0}")]
    Inconsistent(String),
}

/// A checkpoint that did not read back: removed, its units to be recomputed.
#[derive(Debug)]
pub struct Discarded {
    /// Its name.
    pub name: CheckpointName,
    /// Its units that are recomputed (none of another checkpoint), as far as they could be read
    /// (none when neither file reads).
    pub units: Vec<UnitNoise>,
    /// Whether its units could be read (not when no file of it reads back, or when it holds
    /// another batch's units): if not, `units` is empty and its units are unknown.
    pub known: bool,
    /// What was wrong with it.
    pub reason: Damage,
}

/// The checkpoints found for the units of a run.
#[derive(Debug, Default)]
pub struct Scan {
    /// Units with a complete checkpoint, in the order given.
    pub done: Vec<UnitNoise>,
    /// Units without one (including those of the discarded), in the order given.
    pub pending: Vec<UnitNoise>,
    /// The complete checkpoints, which hold exactly the units `done`.
    pub batches: Vec<Batch>,
    /// Checkpoints that did not read back.
    pub discarded: Vec<Discarded>,
    /// The number of the next batch to write (above every batch found).
    pub next_batch: u32,
}

/// Looks for the checkpoints of `units` in `dir`, reading every one back; removes those that
/// do not read back (see the module's documentation).
pub fn scan(dir: &RunDir, units: &[UnitNoise]) -> Scan {
    let planned: HashMap<UnitId, UnitNoise> = units.iter().map(|u| (id(u), *u)).collect();
    // A batch file and a Parquet pair of the same name are two checkpoints (the second of a
    // unit is discarded below).
    let mut found: BTreeMap<(CheckpointName, bool), (bool, bool)> = BTreeMap::new();
    if let Ok(entries) = std::fs::read_dir(dir.checkpoints()) {
        for e in entries.filter_map(Result::ok) {
            if let Some((name, kind)) = checkpoint_file(&e.file_name().to_string_lossy()) {
                let parquet = kind != CheckpointKind::BatchFile;
                let halves = found.entry((name, parquet)).or_default();
                match kind {
                    CheckpointKind::BatchFile => {}
                    CheckpointKind::Runs => halves.0 = true,
                    CheckpointKind::Estimates => halves.1 = true,
                }
            }
        }
    }
    let mut scan = Scan {
        next_batch: found
            .keys()
            .filter_map(|(n, _)| match n {
                CheckpointName::Batch(i) => Some(i + 1),
                CheckpointName::Unit { .. } => None,
            })
            .max()
            .unwrap_or(0),
        ..Scan::default()
    };
    let mut claimed: HashMap<UnitId, CheckpointName> = HashMap::new();
    for ((name, parquet), halves) in found {
        let (files, read) = if parquet {
            let files = dir.checkpoint_files(name);
            let read = read_parquet_pair(name, &files, halves, &planned, &claimed);
            (BatchFiles::Parquet(files), read)
        } else {
            let CheckpointName::Batch(n) = name else {
                unreachable!("only batches have batch files")
            };
            let path = dir.batch_file(n);
            let read = read_batch_file(name, &path, &planned, &claimed);
            (BatchFiles::Records(path), read)
        };
        match read {
            Ok(units) => {
                claimed.extend(units.iter().map(|u| (id(u), name)));
                scan.batches.push(Batch { name, files, units });
            }
            Err((units, reason)) => {
                files.remove();
                scan.discarded.push(Discarded {
                    name,
                    known: !units.is_empty(),
                    units,
                    reason,
                });
            }
        }
    }
    // A discarded checkpoint's units that another one holds are not recomputed: not named.
    for d in &mut scan.discarded {
        d.units.retain(|u| !claimed.contains_key(&id(u)));
    }
    for u in units {
        if claimed.contains_key(&id(u)) {
            scan.done.push(*u);
        } else {
            scan.pending.push(*u);
        }
    }
    scan
}

/// Reads back the batch file `path` of checkpoint `name`, every record decoded: its units, or
/// what is known of them and what is wrong with it.
fn read_batch_file(
    name: CheckpointName,
    path: &std::path::Path,
    planned: &HashMap<UnitId, UnitNoise>,
    claimed: &HashMap<UnitId, CheckpointName>,
) -> Result<Vec<UnitNoise>, (Vec<UnitNoise>, Damage)> {
    let file = BatchFile::read(path).map_err(|e| (Vec::new(), Damage::Corrupt(e)))?;
    if CheckpointName::Batch(file.number()) != name {
        // Its own units are unknown: the file holds another batch's.
        return Err((
            Vec::new(),
            Damage::Inconsistent(format!(
                "it is the file of batch {}",
                CheckpointName::Batch(file.number()).stem()
            )),
        ));
    }
    let ids: Vec<UnitId> = file.units().collect();
    for i in 0..ids.len() {
        if let Err(e) = file.unit(i) {
            return Err((known(planned, &ids), Damage::Corrupt(e)));
        }
    }
    consistent(name, &ids, planned, claimed)?;
    Ok(known(planned, &ids))
}

/// The planned units among `ids`.
fn known(planned: &HashMap<UnitId, UnitNoise>, ids: &[UnitId]) -> Vec<UnitNoise> {
    ids.iter().filter_map(|i| planned.get(i).copied()).collect()
}

/// Whether the units `ids` of checkpoint `name` (read back, in plan order) can be a checkpoint
/// of this run: some, all planned, none in another checkpoint, a unit's checkpoint holding its
/// unit only.
fn consistent(
    name: CheckpointName,
    ids: &[UnitId],
    planned: &HashMap<UnitId, UnitNoise>,
    claimed: &HashMap<UnitId, CheckpointName>,
) -> Result<(), (Vec<UnitNoise>, Damage)> {
    let inconsistent = |what: String| Err((known(planned, ids), Damage::Inconsistent(what)));
    if ids.is_empty() {
        return inconsistent("it holds no rows".into());
    }
    if let CheckpointName::Unit { sigma_index, seed } = name
        && ids != [(sigma_index, seed)]
    {
        return inconsistent("it holds other units than the one it is named after".into());
    }
    if let Some(u) = ids.iter().find(|u| !planned.contains_key(u)) {
        return inconsistent(format!(
            "it holds unit (grid point {}, seed {}), which this run does not have",
            u.0, u.1
        ));
    }
    if let Some((u, other)) = ids
        .iter()
        .find_map(|u| claimed.get(u).map(|other| (u, other)))
    {
        return inconsistent(format!(
            "unit (grid point {}, seed {}) is already in checkpoint {}",
            u.0,
            u.1,
            other.stem()
        ));
    }
    Ok(())
}

/// The units of a `runs` or `estimates` file, in the order of its rows: each unit's rows must
/// be contiguous and the units in plan order (as the writer leaves them).
fn units_of(ids: impl Iterator<Item = UnitId>) -> Result<Vec<UnitId>, Damage> {
    let mut units: Vec<UnitId> = Vec::new();
    for u in ids {
        match units.last() {
            Some(last) if *last == u => {}
            Some(last) if *last > u => {
                return Err(Damage::Inconsistent(format!(
                    "unit (grid point {}, seed {}) after (grid point {}, seed {}): not in plan order",
                    u.0, u.1, last.0, last.1
                )));
            }
            _ => units.push(u),
        }
    }
    Ok(units)
}

/// Reads back the Parquet pair `files` of checkpoint `name` (`halves`: which of its files
/// exist): its units, or what is known of them and what is wrong with it.
fn read_parquet_pair(
    name: CheckpointName,
    files: &CheckpointFiles,
    halves: (bool, bool),
    planned: &HashMap<UnitId, UnitNoise>,
    claimed: &HashMap<UnitId, CheckpointName>,
) -> Result<Vec<UnitNoise>, (Vec<UnitNoise>, Damage)> {
    let known = |ids: &[UnitId]| known(planned, ids);
    let runs = halves.0.then(|| {
        tables::read_runs(&files.runs)
            .map_err(|e| Damage::Unreadable(Box::new(e)))
            .and_then(|rows| units_of(rows.iter().map(|r| (r.sigma_index, r.seed))))
    });
    let estimates = halves.1.then(|| {
        tables::read_estimates(&files.estimates)
            .map_err(|e| Damage::Unreadable(Box::new(e)))
            .and_then(|rows| units_of(rows.iter().map(|r| (r.sigma_index, r.seed))))
    });
    let (runs, estimates) = match (runs, estimates) {
        (Some(Ok(r)), Some(Ok(e))) => (r, e),
        (Some(Err(d)), Some(e)) => return Err((known(&e.unwrap_or_default()), d)),
        (Some(r), Some(Err(d))) => return Err((known(&r.unwrap_or_default()), d)),
        (Some(r), None) => {
            let missing = Damage::HalfMissing {
                missing: "estimates",
            };
            return Err((known(&r.unwrap_or_default()), missing));
        }
        (None, Some(e)) => {
            let missing = Damage::HalfMissing { missing: "runs" };
            return Err((known(&e.unwrap_or_default()), missing));
        }
        (None, None) => unreachable!("a checkpoint is found by one of its files"),
    };
    if runs != estimates {
        let mut both = runs.clone();
        both.extend(estimates.iter().filter(|u| !runs.contains(u)));
        return Err((
            known(&both),
            Damage::Inconsistent(format!(
                "its runs file holds {} units, its estimates file {}, not the same",
                runs.len(),
                estimates.len()
            )),
        ));
    }
    consistent(name, &runs, planned, claimed)?;
    Ok(known(&runs))
}

/// When the [`Checkpointer`] writes a batch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// A batch is written once it holds this many units (at least 1).
    pub units: usize,
    /// ... or once its first unit finished this long ago.
    pub age: Duration,
}

/// The units of a batch by default: a bound on the memory of a batch and on the work a kill
/// can lose, far above what short units reach in [`BATCH_AGE`] on a few cores.
pub const BATCH_UNITS: usize = 1000;

/// The age at which a batch is written: at most about this much finished work is lost in a
/// kill, and a sweep writes about one batch pair per this interval.
pub const BATCH_AGE: Duration = Duration::from_secs(1);

impl Default for Limits {
    fn default() -> Self {
        Self {
            units: BATCH_UNITS,
            age: BATCH_AGE,
        }
    }
}

/// The batch being filled.
struct Open {
    number: u32,
    path: std::path::PathBuf,
    /// The units' records, in plan order.
    records: BTreeMap<UnitId, (UnitNoise, UnitRecord)>,
    since: Instant,
}

/// A batch handed to the writer thread.
struct Job {
    batch: Batch,
    records: Vec<UnitRecord>,
}

/// Writes the finished units into checkpoint batches, on a thread of its own (see the module's
/// documentation). Drive it with [`add`](Self::add) for every finished unit and
/// [`tick`](Self::tick) regularly; [`finish`](Self::finish) writes what is left.
pub struct Checkpointer {
    dir: RunDir,
    limits: Limits,
    next: u32,
    open: Option<Open>,
    jobs: Option<SyncSender<Job>>,
    results: Receiver<Result<Batch, StoreError>>,
    writer: Option<JoinHandle<()>>,
    written: Vec<Batch>,
}

impl Checkpointer {
    /// Starts the writer thread; the first batch gets number `first` (a [`Scan::next_batch`]).
    pub fn start(dir: &RunDir, first: u32, limits: Limits) -> Result<Self, StoreError> {
        // One batch queued while one is written: the simulation goes on meanwhile, and waits
        // only when the writer falls a whole batch behind.
        let (jobs, queue) = mpsc::sync_channel::<Job>(1);
        let (done, results) = mpsc::channel();
        let writer = std::thread::Builder::new()
            .name("fogcal-checkpoints".into())
            .spawn(move || write_jobs(&queue, &done))
            .map_err(|source| StoreError::Io {
                action: "start the checkpoint writer for",
                path: dir.checkpoints(),
                source,
            })?;
        Ok(Self {
            dir: dir.clone(),
            limits: Limits {
                units: limits.units.max(1),
                ..limits
            },
            next: first,
            open: None,
            jobs: Some(jobs),
            results,
            writer: Some(writer),
            written: Vec::new(),
        })
    }

    /// Adds unit `u`, finished with `passes` on experiment `exp`, to the open batch (writing
    /// the batch if it is full). A unit whose results are not finite fails instead, without a
    /// checkpoint: it is returned as failed.
    pub fn add(
        &mut self,
        exp: &Chain,
        cfg: &Config,
        u: &UnitNoise,
        passes: &UnitOutcome,
    ) -> Option<FailedUnit> {
        let open = self.open.get_or_insert_with(|| {
            let number = self.next;
            self.next += 1;
            Open {
                number,
                path: self.dir.batch_file(number),
                records: BTreeMap::new(),
                since: Instant::now(),
            }
        });
        let (run_rows, est_rows) = records::rows(exp, cfg, u, passes);
        let failed = match tables::check_unit_rows(&open.path, &run_rows, &est_rows) {
            // A non-finite result fails its unit, never the batch.
            Err(e) => Some(FailedUnit::new(cfg, u, format!("non-finite result: {e}"))),
            Ok(()) => match UnitRecord::new(u, &run_rows, &est_rows) {
                Ok(record) => {
                    open.records.insert(id(u), (*u, record));
                    None
                }
                Err(e) => Some(FailedUnit::new(
                    cfg,
                    u,
                    format!("cannot checkpoint it: {e}"),
                )),
            },
        };
        if open.records.len() >= self.limits.units {
            self.submit();
        }
        failed
    }

    /// Writes the open batch if it is old enough; returns the first write error since the last
    /// call, if any (the batches written before it stay valid).
    pub fn tick(&mut self) -> Result<(), StoreError> {
        if self
            .open
            .as_ref()
            .is_some_and(|o| o.since.elapsed() >= self.limits.age)
        {
            self.submit();
        }
        let mut first_error = None;
        while let Ok(result) = self.results.try_recv() {
            self.collect(result, &mut first_error);
        }
        first_error.map_or(Ok(()), Err)
    }

    /// The units in the batches written so far.
    pub fn units_written(&self) -> usize {
        self.written.iter().map(|b| b.units.len()).sum()
    }

    /// Writes the open batch, waits for the writer, and returns every batch written (in the
    /// order written) and the first write error not yet returned by [`tick`](Self::tick).
    pub fn finish(mut self) -> (Vec<Batch>, Result<(), StoreError>) {
        self.submit();
        drop(self.jobs.take());
        if let Some(writer) = self.writer.take() {
            let _ = writer.join();
        }
        let mut first_error = None;
        while let Ok(result) = self.results.try_recv() {
            self.collect(result, &mut first_error);
        }
        (
            std::mem::take(&mut self.written),
            first_error.map_or(Ok(()), Err),
        )
    }

    fn collect(&mut self, result: Result<Batch, StoreError>, first: &mut Option<StoreError>) {
        match result {
            Ok(batch) => self.written.push(batch),
            Err(e) => {
                first.get_or_insert(e);
            }
        }
    }

    /// Hands the open batch (if it has units) to the writer; waits while one is queued.
    fn submit(&mut self) {
        let Some(open) = self.open.take() else {
            return;
        };
        if open.records.is_empty() {
            // Only failed units: the number is reused by the next batch.
            self.next = open.number;
            return;
        }
        let (units, records): (Vec<UnitNoise>, Vec<UnitRecord>) =
            open.records.into_values().unzip();
        let job = Job {
            batch: Batch {
                name: CheckpointName::Batch(open.number),
                files: BatchFiles::Records(open.path),
                units,
            },
            records,
        };
        if let Some(jobs) = &self.jobs {
            // The writer ends only when `jobs` is dropped, so the send fails only if it panicked.
            let _ = jobs.send(job);
        }
    }
}

/// The writer thread: writes each batch it is handed, and reports it or the error. After an
/// error it writes nothing more (the run is stopping; the batches written stay valid).
fn write_jobs(queue: &Receiver<Job>, done: &mpsc::Sender<Result<Batch, StoreError>>) {
    let mut failed = false;
    for job in queue {
        if failed {
            continue;
        }
        let BatchFiles::Records(path) = &job.batch.files else {
            unreachable!("the checkpointer writes batch files")
        };
        let CheckpointName::Batch(number) = job.batch.name else {
            unreachable!("the checkpointer writes batches")
        };
        let bytes = batch_file::encode(number, &job.records);
        let result = match tables::write_bytes_atomic(path, &bytes) {
            Ok(()) => Ok(job.batch),
            Err(e) => {
                failed = true;
                Err(StoreError::Checkpoint(e))
            }
        };
        if done.send(result).is_err() {
            return;
        }
    }
}
