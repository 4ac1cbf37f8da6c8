//! The Monte Carlo sweep engine: the grid noise sigma x seeds (x orientations x passes) as
//! independent tasks on a rayon pool.
//!
//! A *unit* is one (sigma, seed) pair; its *tasks* are the orientation runs of each feedback pass,
//! as many orientations per task as the kernels have vector lanes ([`SweepOptions::lanes`],
//! [`Experiment::run_requests`]: stepped together for speed, with the same bits at every width
//! and whatever runs share a batch; the last task of a pass takes what is left; progress counts
//! orientation runs). Units of one grid point open in *groups* whose passes run in step, their
//! runs tiled into tasks together, so that lanes are not left idle: 12 orientations on 8 lanes
//! are a task of 8 and one of 4 for a unit alone, three tasks of 8 for two units; on 16 lanes
//! four units make three tasks of 16 (`units_per_group`). The scheduler spawns the tasks of a group's pass; the task that
//! finishes last reduces each unit's pass ([`Experiment::reduce`]) and spawns the next pass of
//! the group at once: there is no barrier between groups, so every core stays busy to the end.
//! At most [`SweepOptions::max_units_in_flight`] units are open at a time (bounded memory); a
//! finished unit goes to the caller through a channel, in completion order, and a finished group
//! admits the next ones. Results do not depend on the order or the grouping: each unit's numbers
//! are a pure function of its key.
//!
//! The channel is bounded (the caller chooses its capacity): when the caller stores results more
//! slowly than the pool makes them (`fogcal run` batches its checkpoints on a writer thread, so
//! only when that writer falls a whole batch behind), the pool waits instead of piling finished
//! units up in memory, where a kill would lose them.
//!
//! A run that fails fails its unit, not the sweep nor the other units of its task; a task that
//! panics is run again unit by unit, and the units that panic alone fail. Cancellation (Ctrl-C) stops the
//! admission of units and skips the remaining tasks; units cut short are not reported.
//!
//! This module knows threads but no files: the checkpoints and tables of finished units are the
//! store's ([`crate::store::checkpoint`]), driven by `crate::app::commands::run`.

use std::cell::RefCell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::SyncSender;
use std::sync::{Arc, Mutex};

use crate::model::chain::{Chain, UnitOutcome};
use crate::model::experiment::{
    Estimates, Experiment, OrientationOutcome, PassOutcome, RunError, RunRequest, Scratch,
    UnitNoise,
};
use crate::model::lanes::Width;
use crate::model::sequence_experiment::{SequenceEstimates, SequenceExperiment};

/// How a unit ended.
#[derive(Debug, Clone)]
pub enum UnitStatus {
    /// Every pass ran: their outcomes, in pass order.
    Done(UnitOutcome),
    /// A task or reduction failed or panicked: why.
    Failed(String),
}

/// A finished unit.
#[derive(Debug, Clone)]
pub struct UnitResult {
    /// The unit.
    pub noise: UnitNoise,
    /// How it ended.
    pub status: UnitStatus,
}

/// Scheduler settings.
#[derive(Debug, Clone, Copy)]
pub struct SweepOptions {
    /// Worker threads (0: all cores).
    pub threads: usize,
    /// Units open at once; 0 picks `4 * threads`.
    pub max_units_in_flight: usize,
    /// Vector lanes of the kernels: orientation runs per task.
    pub lanes: Width,
}

/// Counters the caller can watch while the sweep runs.
#[derive(Debug, Default)]
pub struct Progress {
    /// Orientation runs finished (including failed and skipped ones).
    pub tasks_done: AtomicU64,
    /// IMU steps simulated.
    pub steps: AtomicU64,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

struct UnitState {
    noise: UnitNoise,
    used: Mutex<Estimates>,
    slots: Mutex<Vec<Option<OrientationOutcome>>>,
    passes: Mutex<Vec<PassOutcome>>,
    failure: Mutex<Option<String>>,
}

impl UnitState {
    fn new(noise: UnitNoise, orientations: usize) -> Self {
        Self {
            noise,
            used: Mutex::new(Estimates::initial()),
            slots: Mutex::new(vec![None; orientations]),
            passes: Mutex::new(Vec::new()),
            failure: Mutex::new(None),
        }
    }

    fn failed(&self) -> bool {
        self.failure.lock().expect("lock").is_some()
    }
}

/// Units of one grid point whose passes run in step, their orientation runs tiled into tasks
/// together: with 12 orientations and 8 lanes, two units fill three tasks of 8 where each alone
/// would leave a task of 4 (a 4-lane batch costs about three quarters of an 8-lane one); at 16
/// lanes four units fill three tasks of 16.
struct Group {
    units: Vec<UnitState>,
    /// The units still running (not failed, passes left), by index in `units`.
    live: Mutex<Vec<usize>>,
    /// Tasks of the current pass not yet finished.
    remaining: AtomicUsize,
}

/// The most units a group holds.
const MAX_GROUP: usize = 4;

/// The fewest units (at most [`MAX_GROUP`] and `in_flight`) whose orientation runs fill whole
/// tasks of `lanes`.
fn units_per_group(orientations: usize, lanes: usize, in_flight: usize) -> usize {
    fn gcd(a: usize, b: usize) -> usize {
        if b == 0 { a } else { gcd(b, a % b) }
    }
    (lanes / gcd(orientations, lanes))
        .min(MAX_GROUP)
        .min(in_flight)
        .max(1)
}

struct Shared<'a> {
    /// One per grid point, indexed by [`UnitNoise::sigma_index`].
    experiments: &'a [Chain],
    queue: Mutex<Queue>,
    /// Units open at once, at most.
    in_flight: usize,
    cancel: &'a AtomicBool,
    progress: &'a Progress,
    sink: Mutex<SyncSender<UnitResult>>,
    /// Orientation runs per task.
    lanes: Width,
}

impl Shared<'_> {
    /// The static experiment of a unit's grid point (the units this is asked of are static).
    fn exp(&self, unit: &UnitNoise) -> &Experiment {
        self.experiments[unit.sigma_index as usize]
            .as_static()
            .expect("a static unit")
    }

    /// A finished unit goes to the caller. A closed receiver means the caller stopped
    /// listening; nothing to do then.
    fn send(&self, noise: UnitNoise, status: UnitStatus) {
        let _ = self
            .sink
            .lock()
            .expect("lock")
            .send(UnitResult { noise, status });
    }
}

/// Run `units`, each on the experiment of its grid point (`experiments[sigma_index]`), sending
/// each finished unit to `sink`. Returns when every admitted unit is finished or cancelled.
pub fn run(
    experiments: &[Chain],
    units: Vec<UnitNoise>,
    options: SweepOptions,
    cancel: &AtomicBool,
    progress: &Progress,
    sink: SyncSender<UnitResult>,
) -> Result<(), rayon::ThreadPoolBuildError> {
    run_beside(experiments, units, options, cancel, progress, sink, || ())
}

/// [`run`], with `beside` as one more task of the same pool: work that the units do not wait
/// for (`fogcal run`'s predicted spreads) overlaps them when the pool has more than one thread
/// (another thread steals it at once; on one thread it runs when nothing else is queued), and
/// stays within `options.threads` threads (a `rayon` parallel iterator inside it runs on this
/// pool too). Returns what `beside` returned, also when the sweep is cancelled.
pub fn run_beside<T: Send>(
    experiments: &[Chain],
    units: Vec<UnitNoise>,
    options: SweepOptions,
    cancel: &AtomicBool,
    progress: &Progress,
    sink: SyncSender<UnitResult>,
    beside: impl FnOnce() -> T + Send,
) -> Result<T, rayon::ThreadPoolBuildError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads)
        .build()?;
    let threads = pool.current_num_threads();
    let in_flight = if options.max_units_in_flight == 0 {
        4 * threads
    } else {
        options.max_units_in_flight
    };
    let shared = Shared {
        experiments,
        queue: Mutex::new(Queue {
            units,
            next: 0,
            open: 0,
        }),
        in_flight,
        cancel,
        progress,
        sink: Mutex::new(sink),
        lanes: options.lanes,
    };
    let mut beside_out = None;
    pool.scope(|s| {
        let out = &mut beside_out;
        s.spawn(move |_| *out = Some(beside()));
        admit(s, &shared, 0);
    });
    Ok(beside_out.expect("the scope ran every task"))
}

/// The units not yet started, and how many are open.
struct Queue {
    units: Vec<UnitNoise>,
    next: usize,
    open: usize,
}

/// `closed` units are over; open the next groups of the queue while fewer than
/// [`SweepOptions::max_units_in_flight`] units are open. A group is consecutive units of one
/// grid point, as many as [`units_per_group`] allows; it waits for room for all of them while
/// other units are open (so that groups stay whole); a sequence unit goes alone, on a task of
/// its own.
fn admit<'s>(s: &rayon::Scope<'s>, shared: &'s Shared<'s>, closed: usize) {
    let mut queue = shared.queue.lock().expect("queue lock");
    queue.open -= closed;
    while !shared.cancel.load(Ordering::Relaxed) && queue.next < queue.units.len() {
        let noise = queue.units[queue.next];
        let size = match &shared.experiments[noise.sigma_index as usize] {
            Chain::Static(e) => {
                let wanted = units_per_group(
                    e.orientation_count(),
                    shared.lanes.lanes(),
                    shared.in_flight,
                );
                queue.units[queue.next..]
                    .iter()
                    .take(wanted)
                    .take_while(|u| u.sigma_index == noise.sigma_index)
                    .count()
            }
            Chain::Sequence(_) => 1,
        };
        if queue.open + size > shared.in_flight && queue.open > 0 {
            return;
        }
        let units = queue.units[queue.next..queue.next + size].to_vec();
        queue.next += size;
        queue.open += size;
        match &shared.experiments[noise.sigma_index as usize] {
            Chain::Static(exp) => {
                let k = exp.orientation_count();
                let group = Arc::new(Group {
                    live: Mutex::new((0..size).collect()),
                    units: units.into_iter().map(|u| UnitState::new(u, k)).collect(),
                    remaining: AtomicUsize::new(0),
                });
                spawn_pass(s, shared, group, 0);
            }
            Chain::Sequence(seq) => s.spawn(move |s| {
                run_sequence_unit(shared, seq, noise);
                admit(s, shared, 1);
            }),
        }
    }
}

/// The orientation runs of a pass of every live unit of the group, unit after unit, tiled into
/// tasks of as many runs as lanes (the last task takes what is left).
fn spawn_pass<'s>(s: &rayon::Scope<'s>, shared: &'s Shared<'s>, group: Arc<Group>, pass: u32) {
    let k = shared.exp(&group.units[0].noise).orientation_count();
    let live = group.live.lock().expect("lock").clone();
    let runs = live.len() * k;
    let lanes = shared.lanes.lanes();
    let tasks: Vec<usize> = (0..runs).step_by(lanes).collect();
    group.remaining.store(tasks.len(), Ordering::SeqCst);
    let live = Arc::new(live);
    for first in tasks {
        let (group, live) = (Arc::clone(&group), Arc::clone(&live));
        s.spawn(move |s| {
            let end = (first + lanes).min(runs);
            let runs = (first..end).map(|r| (live[r / k], r % k));
            run_task(shared, &group, runs.collect(), pass);
            if group.remaining.fetch_sub(1, Ordering::AcqRel) == 1 {
                finish_pass(s, shared, group, pass);
            }
        });
    }
}

/// Run the orientation runs `runs` (unit index in the group, orientation) of a pass, stepped
/// together ([`Experiment::run_requests`]): the same bits as one orientation per task. A run's
/// error fails its unit; a panic fails the units whose runs panic on their own (the batch is
/// run again unit by unit to find them).
fn run_task(shared: &Shared<'_>, group: &Group, runs: Vec<(usize, usize)>, pass: u32) {
    let exp = shared.exp(&group.units[0].noise);
    let count = runs.len();
    if !shared.cancel.load(Ordering::Relaxed) {
        let runs: Vec<(usize, usize)> = runs
            .into_iter()
            .filter(|&(u, _)| !group.units[u].failed())
            .collect();
        let used: Vec<Estimates> = group
            .units
            .iter()
            .map(|u| *u.used.lock().expect("lock"))
            .collect();
        let attempt = |runs: &[(usize, usize)]| {
            catch_unwind(AssertUnwindSafe(|| {
                #[cfg(test)]
                for &(u, _) in runs {
                    tests::injected_panic(&group.units[u].noise, pass);
                }
                let requests: Vec<RunRequest> = runs
                    .iter()
                    .map(|&(u, k)| RunRequest {
                        k,
                        pass,
                        noise: &group.units[u].noise,
                        used: &used[u],
                    })
                    .collect();
                SCRATCH.with(|scratch| {
                    exp.run_requests(&requests, shared.lanes, &mut scratch.borrow_mut())
                })
            }))
        };
        match attempt(&runs) {
            Ok(outcomes) => store(group, &runs, outcomes),
            Err(panic) if runs.iter().all(|&(u, _)| u == runs[0].0) => {
                fail_panicked(&group.units[runs[0].0], &runs, pass, &panic);
            }
            Err(_) => {
                for unit in runs.chunk_by(|a, b| a.0 == b.0) {
                    match attempt(unit) {
                        Ok(outcomes) => store(group, unit, outcomes),
                        Err(panic) => fail_panicked(&group.units[unit[0].0], unit, pass, &panic),
                    }
                }
            }
        }
        shared
            .progress
            .steps
            .fetch_add((runs.len() * exp.steps_per_run()) as u64, Ordering::Relaxed);
    }
    shared
        .progress
        .tasks_done
        .fetch_add(count as u64, Ordering::Relaxed);
}

/// The outcomes of `runs` into their units' slots; an error fails its unit.
fn store(
    group: &Group,
    runs: &[(usize, usize)],
    outcomes: Vec<Result<OrientationOutcome, RunError>>,
) {
    for (&(u, k), outcome) in runs.iter().zip(outcomes) {
        let unit = &group.units[u];
        match outcome {
            Ok(o) => unit.slots.lock().expect("lock")[k] = Some(o),
            Err(e) => fail(unit, e.to_string()),
        }
    }
}

/// `unit` failed because its orientation runs `runs` panicked.
fn fail_panicked(
    unit: &UnitState,
    runs: &[(usize, usize)],
    pass: u32,
    panic: &Box<dyn std::any::Any + Send>,
) {
    let (first, last) = (runs[0].1, runs[runs.len() - 1].1);
    fail(
        unit,
        format!(
            "orientations {}..={}, pass {pass}: panicked: {}",
            first + 1,
            last + 1,
            panic_message(panic)
        ),
    );
}

fn fail(state: &UnitState, message: String) {
    let mut f = state.failure.lock().expect("lock");
    if f.is_none() {
        *f = Some(message);
    }
}

fn panic_message(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_string())
}

/// After the last task of a pass: reduce each live unit's pass; the units with passes left go
/// on to the next pass together, the others (done or failed) go to the caller. A group with no
/// unit left admits the next group.
fn finish_pass<'s>(s: &rayon::Scope<'s>, shared: &'s Shared<'s>, group: Arc<Group>, pass: u32) {
    if shared.cancel.load(Ordering::Relaxed) {
        return; // cut short: not reported, recomputed on resume
    }
    let live = group.live.lock().expect("lock").clone();
    let mut next = Vec::with_capacity(live.len());
    for u in live {
        if finish_unit_pass(shared, &group.units[u], pass) {
            next.push(u);
        }
    }
    if next.is_empty() {
        admit(s, shared, group.units.len());
    } else {
        *group.live.lock().expect("lock") = next;
        spawn_pass(s, shared, group, pass + 1);
    }
}

/// Reduce `state`'s pass; `true` when the unit goes on to another pass, else it is over (done
/// or failed) and sent to the caller.
fn finish_unit_pass(shared: &Shared<'_>, state: &UnitState, pass: u32) -> bool {
    let exp = shared.exp(&state.noise);
    let failure = state.failure.lock().expect("lock").clone();
    if failure.is_none() {
        let outcomes: Vec<OrientationOutcome> = state
            .slots
            .lock()
            .expect("lock")
            .iter_mut()
            .map(|o| o.take().expect("every task stored"))
            .collect();
        let used = *state.used.lock().expect("lock");
        match catch_unwind(AssertUnwindSafe(|| exp.reduce(pass, used, outcomes))) {
            Ok(Ok(outcome)) => {
                *state.used.lock().expect("lock") = outcome.next;
                state.passes.lock().expect("lock").push(outcome);
                if pass + 1 < exp.passes() {
                    return true;
                }
            }
            Ok(Err(e)) => fail(state, e.to_string()),
            Err(p) => fail(
                state,
                format!("pass {pass}: reduction panicked: {}", panic_message(&p)),
            ),
        }
    }
    // The unit is over (done or failed): account for the tasks of the passes it will not run.
    let skipped = u64::from(exp.passes() - pass - 1) * exp.orientation_count() as u64;
    shared
        .progress
        .tasks_done
        .fetch_add(skipped, Ordering::Relaxed);
    let status = match state.failure.lock().expect("lock").clone() {
        Some(msg) => UnitStatus::Failed(msg),
        None => UnitStatus::Done(UnitOutcome::Static(std::mem::take(
            &mut *state.passes.lock().expect("lock"),
        ))),
    };
    shared.send(state.noise, status);
    false
}

/// A unit on a table sequence: its passes one after the other in one task (a pass is one
/// continuous run, and each pass needs the previous one's estimates), the units in parallel.
fn run_sequence_unit(shared: &Shared<'_>, seq: &SequenceExperiment, noise: UnitNoise) {
    let mut used = SequenceEstimates::initial();
    let mut passes = Vec::with_capacity(seq.passes() as usize);
    let mut failure = None;
    for pass in 0..seq.passes() {
        if shared.cancel.load(Ordering::Relaxed) {
            return; // cut short: not reported, recomputed on resume
        }
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            #[cfg(test)]
            tests::injected_panic(&noise, pass);
            seq.run_pass(pass, &noise, &used)
        }));
        shared
            .progress
            .steps
            .fetch_add(seq.steps_per_run() as u64, Ordering::Relaxed);
        shared.progress.tasks_done.fetch_add(1, Ordering::Relaxed);
        match outcome {
            Ok(Ok(p)) => {
                used = p.next;
                passes.push(p);
            }
            Ok(Err(e)) => failure = Some(e.to_string()),
            Err(panic) => {
                failure = Some(format!(
                    "sequence, pass {pass}: panicked: {}",
                    panic_message(&panic)
                ));
            }
        }
        if failure.is_some() {
            let skipped = u64::from(seq.passes() - pass - 1);
            shared
                .progress
                .tasks_done
                .fetch_add(skipped, Ordering::Relaxed);
            break;
        }
    }
    let status = match failure {
        Some(msg) => UnitStatus::Failed(msg),
        None => UnitStatus::Done(UnitOutcome::Sequence(passes)),
    };
    shared.send(noise, status);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Config, PAPER_TOML, RawConfig, RawGrid};
    use crate::engine::plan::{experiments, units as plan};
    use rayon::prelude::*;

    /// The (sigma index, seed, pass) whose tasks panic, for the fault test; no other test's
    /// sweep has that many seeds.
    static PANIC_AT: std::sync::Mutex<Option<(u32, u32, u32)>> = std::sync::Mutex::new(None);

    pub(super) fn injected_panic(noise: &UnitNoise, pass: u32) {
        if *PANIC_AT.lock().unwrap() == Some((noise.sigma_index, noise.seed, pass)) {
            panic!("injected fault");
        }
    }

    fn small() -> Config {
        let mut raw: RawConfig = toml::from_str(PAPER_TOML).unwrap();
        raw.run.autonomous_s = 60.0;
        raw.imu.rate_hz = 20.0;
        raw.identification.iterations = 2;
        raw.noise.sigma_rad_s = Some(RawGrid::List(vec![1e-8, 1e-7]));
        raw.noise.seeds = 3;
        Config::validate(raw).unwrap()
    }

    fn collect(
        cfg: &Config,
        threads: usize,
        in_flight: usize,
        lanes: Width,
    ) -> Vec<(u32, u32, UnitOutcome)> {
        let exps = experiments(cfg).unwrap();
        let (tx, rx) = std::sync::mpsc::sync_channel(1024);
        let cancel = AtomicBool::new(false);
        let progress = Progress::default();
        run(
            &exps,
            plan(cfg),
            SweepOptions {
                threads,
                max_units_in_flight: in_flight,
                lanes,
            },
            &cancel,
            &progress,
            tx,
        )
        .unwrap();
        let mut out: Vec<_> = rx
            .iter()
            .map(|r| match r.status {
                UnitStatus::Done(p) => (r.noise.sigma_index, r.noise.seed, p),
                UnitStatus::Failed(m) => panic!("{m}"),
            })
            .collect();
        out.sort_by_key(|(s, seed, _)| (*s, *seed));
        let per_unit = u64::from(exps[0].passes()) * exps[0].runs_per_pass() as u64;
        assert_eq!(
            progress.tasks_done.load(Ordering::Relaxed),
            per_unit * out.len() as u64
        );
        out
    }

    #[test]
    fn parallel_schedule_equals_sequential_units_bit_for_bit() {
        let cfg = small();
        let exps = experiments(&cfg).unwrap();
        let parallel = collect(&cfg, 2, 3, Width::Four);
        assert_eq!(parallel.len(), 6);
        for (sigma_index, seed, passes) in &parallel {
            let noise = plan(&cfg)
                .into_iter()
                .find(|u| u.sigma_index == *sigma_index && u.seed == *seed)
                .unwrap();
            assert_eq!(
                passes,
                &exps[noise.sigma_index as usize].run_unit(&noise).unwrap()
            );
        }
        assert_eq!(parallel, collect(&cfg, 1, 1, Width::Two));
        // Eight lanes: two units (of three seeds per grid point, so also a unit alone) in
        // three tasks of 8 orientations per pass; with one unit in flight, a unit alone in a
        // task of 8 and one of 4.
        assert_eq!(parallel, collect(&cfg, 2, 0, Width::Eight));
        assert_eq!(parallel, collect(&cfg, 2, 1, Width::Eight));
        assert_eq!(parallel, collect(&cfg, 1, 3, Width::Eight));
    }

    #[test]
    fn groups_are_the_fewest_units_that_fill_whole_tasks() {
        // (orientations, lanes, units in flight) -> units per group
        for (case, expected) in [
            ((12, 8, 8), 2),
            ((12, 4, 8), 1),
            ((12, 2, 8), 1),
            ((12, 8, 1), 1),
            ((6, 8, 8), 4),
            ((6, 8, 3), 3),
            ((4, 8, 8), 2),
            ((5, 8, 8), MAX_GROUP),
            ((16, 8, 8), 1),
        ] {
            let (k, lanes, in_flight) = case;
            assert_eq!(units_per_group(k, lanes, in_flight), expected, "{case:?}");
        }
    }

    #[test]
    fn issue_6_a_panicking_task_fails_its_unit_and_the_others_finish() {
        let mut cfg = small();
        cfg.seeds = 8;
        let exps = experiments(&cfg).unwrap();
        // At 8 lanes the panicking unit shares a task with the unit of seed 6 (a group of two):
        // that task is run again unit by unit, and only seed 7 fails.
        for lanes in [Width::Two, Width::Eight] {
            *PANIC_AT.lock().unwrap() = Some((1, 7, 1));
            let (tx, rx) = std::sync::mpsc::sync_channel(1024);
            let options = SweepOptions {
                threads: 2,
                max_units_in_flight: 0,
                lanes,
            };
            let cancel = AtomicBool::new(false);
            let progress = Progress::default();
            run(&exps, plan(&cfg), options, &cancel, &progress, tx).unwrap();
            let results: Vec<UnitResult> = rx.iter().collect();
            *PANIC_AT.lock().unwrap() = None;
            assert_eq!(results.len(), 16, "every unit reports");
            assert_eq!(
                progress.tasks_done.load(Ordering::Relaxed),
                16 * u64::from(exps[0].passes()) * exps[0].runs_per_pass() as u64,
                "every run is counted, those of the passes a failed unit skips too"
            );
            for r in results {
                match (r.noise.sigma_index, r.noise.seed, r.status) {
                    (1, 7, UnitStatus::Failed(m)) => {
                        assert!(m.contains("pass 1") && m.contains("injected fault"), "{m}");
                    }
                    (_, _, UnitStatus::Done(passes)) => {
                        assert_eq!(
                            passes,
                            exps[r.noise.sigma_index as usize]
                                .run_unit(&r.noise)
                                .unwrap()
                        );
                    }
                    (s, seed, UnitStatus::Failed(m)) => {
                        panic!("{lanes:?}: unit ({s}, {seed}) failed: {m}")
                    }
                }
            }
        }
    }

    #[test]
    fn cancellation_reports_no_partial_unit() {
        let cfg = small();
        let exps = experiments(&cfg).unwrap();
        let (tx, rx) = std::sync::mpsc::sync_channel(1024);
        let cancel = AtomicBool::new(true);
        run(
            &exps,
            plan(&cfg),
            SweepOptions {
                threads: 2,
                max_units_in_flight: 0,
                lanes: Width::Two,
            },
            &cancel,
            &Progress::default(),
            tx,
        )
        .unwrap();
        assert_eq!(rx.iter().count(), 0);
    }

    #[test]
    fn the_job_beside_the_units_runs_on_their_pool_and_its_result_comes_back() {
        let cfg = small();
        let exps = experiments(&cfg).unwrap();
        for (threads, cancelled) in [(1, false), (3, false), (2, true)] {
            let (tx, rx) = std::sync::mpsc::sync_channel(1024);
            let cancel = AtomicBool::new(cancelled);
            let options = SweepOptions {
                threads,
                max_units_in_flight: 0,
                lanes: Width::Two,
            };
            let pool_seen = run_beside(
                &exps,
                plan(&cfg),
                options,
                &cancel,
                &Progress::default(),
                tx,
                || {
                    // A parallel iterator inside runs on the sweep's pool, not the global one.
                    let inner: Vec<usize> = (0..8)
                        .into_par_iter()
                        .map(|_| rayon::current_num_threads())
                        .collect();
                    (rayon::current_thread_index().is_some(), inner)
                },
            )
            .unwrap();
            assert_eq!(pool_seen, (true, vec![threads; 8]), "{threads} threads");
            let expected = if cancelled { 0 } else { plan(&cfg).len() };
            assert_eq!(rx.iter().count(), expected);
        }
    }
}
