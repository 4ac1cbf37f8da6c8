//! The Monte Carlo sweep engine: the grid noise sigma x seeds (x orientations x passes) as
//! independent tasks on a rayon pool.
//!
//! A *unit* is one (sigma, seed) pair; its *tasks* are the orientation runs of each feedback pass,
//! as many orientations per task as the kernels have vector lanes ([`SweepOptions::lanes`],
//! [`Experiment::run_orientations`]: stepped together for speed, with the same bits at every
//! width; the last task of a pass takes what is left; progress counts orientation runs). The scheduler spawns the tasks of a unit's pass; the task
//! that finishes last reduces them ([`Experiment::reduce`]) and spawns the next pass of that unit
//! at once: there is no barrier between passes, so every core stays busy to the end. At most
//! [`SweepOptions::max_units_in_flight`] units are open at a time (bounded memory); a finished unit
//! admits the next one and goes to the caller through a channel, in completion order. Results do
//! not depend on the order: each unit's numbers are a pure function of its key.
//!
//! The channel is bounded (the caller chooses its capacity): when the caller stores results more
//! slowly than the pool makes them (`fogcal run` batches its checkpoints on a writer thread, so
//! only when that writer falls a whole batch behind), the pool waits instead of piling finished
//! units up in memory, where a kill would lose them.
//!
//! A task that panics or fails fails its unit, not the sweep. Cancellation (Ctrl-C) stops the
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
    Estimates, Experiment, OrientationOutcome, PassOutcome, Scratch, UnitNoise,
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
    remaining: AtomicUsize,
    passes: Mutex<Vec<PassOutcome>>,
    failure: Mutex<Option<String>>,
}

struct Shared<'a> {
    /// One per grid point, indexed by [`UnitNoise::sigma_index`].
    experiments: &'a [Chain],
    queue: Mutex<std::vec::IntoIter<UnitNoise>>,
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
        queue: Mutex::new(units.into_iter()),
        cancel,
        progress,
        sink: Mutex::new(sink),
        lanes: options.lanes,
    };
    let mut beside_out = None;
    pool.scope(|s| {
        let out = &mut beside_out;
        s.spawn(move |_| *out = Some(beside()));
        for _ in 0..in_flight {
            admit(s, &shared);
        }
    });
    Ok(beside_out.expect("the scope ran every task"))
}

fn admit<'s>(s: &rayon::Scope<'s>, shared: &'s Shared<'s>) {
    if shared.cancel.load(Ordering::Relaxed) {
        return;
    }
    let Some(noise) = shared.queue.lock().expect("queue lock").next() else {
        return;
    };
    let exp = match &shared.experiments[noise.sigma_index as usize] {
        Chain::Static(e) => e,
        Chain::Sequence(seq) => {
            s.spawn(move |s| {
                run_sequence_unit(shared, seq, noise);
                admit(s, shared);
            });
            return;
        }
    };
    let k = exp.orientation_count();
    let state = Arc::new(UnitState {
        noise,
        used: Mutex::new(Estimates::initial()),
        slots: Mutex::new(vec![None; k]),
        remaining: AtomicUsize::new(k),
        passes: Mutex::new(Vec::new()),
        failure: Mutex::new(None),
    });
    spawn_pass(s, shared, state, 0);
}

fn spawn_pass<'s>(s: &rayon::Scope<'s>, shared: &'s Shared<'s>, state: Arc<UnitState>, pass: u32) {
    let k = shared.exp(&state.noise).orientation_count();
    let tasks: Vec<usize> = (0..k).step_by(shared.lanes.lanes()).collect();
    state.remaining.store(tasks.len(), Ordering::SeqCst);
    for first in tasks {
        let state = Arc::clone(&state);
        s.spawn(move |s| {
            run_task(shared, &state, first, pass);
            if state.remaining.fetch_sub(1, Ordering::AcqRel) == 1 {
                finish_pass(s, shared, state, pass);
            }
        });
    }
}

/// Run the orientations `first..first + lanes` (fewer at the end) of a pass, stepped together
/// ([`Experiment::run_orientations`]); the results are the same bits as one orientation per task.
fn run_task(shared: &Shared<'_>, state: &UnitState, first: usize, pass: u32) {
    let exp = shared.exp(&state.noise);
    let count = shared.lanes.lanes().min(exp.orientation_count() - first);
    let skip =
        shared.cancel.load(Ordering::Relaxed) || state.failure.lock().expect("lock").is_some();
    if !skip {
        let used = *state.used.lock().expect("lock");
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            #[cfg(test)]
            tests::injected_panic(&state.noise, pass);
            SCRATCH.with(|scratch| {
                let scratch = &mut scratch.borrow_mut();
                exp.run_orientations(
                    first,
                    count,
                    shared.lanes,
                    pass,
                    &state.noise,
                    &used,
                    scratch,
                )
            })
        }));
        match outcome {
            Ok(Ok(outcomes)) => {
                let mut slots = state.slots.lock().expect("lock");
                for (i, o) in outcomes.into_iter().enumerate() {
                    slots[first + i] = Some(o);
                }
            }
            Ok(Err(e)) => fail(state, e.to_string()),
            Err(panic) => fail(
                state,
                format!(
                    "orientations {}..={}, pass {pass}: panicked: {}",
                    first + 1,
                    first + count,
                    panic_message(&panic)
                ),
            ),
        }
        shared
            .progress
            .steps
            .fetch_add((count * exp.steps_per_run()) as u64, Ordering::Relaxed);
    }
    shared
        .progress
        .tasks_done
        .fetch_add(count as u64, Ordering::Relaxed);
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

fn finish_pass<'s>(s: &rayon::Scope<'s>, shared: &'s Shared<'s>, state: Arc<UnitState>, pass: u32) {
    let exp = shared.exp(&state.noise);
    if shared.cancel.load(Ordering::Relaxed) {
        return; // cut short: not reported, recomputed on resume
    }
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
                    spawn_pass(s, shared, state, pass + 1);
                    return;
                }
            }
            Ok(Err(e)) => fail(&state, e.to_string()),
            Err(p) => fail(
                &state,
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
    admit(s, shared);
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
        // Eight lanes: one task of 8 orientations and one of the 4 left per pass.
        assert_eq!(parallel, collect(&cfg, 2, 0, Width::Eight));
    }

    #[test]
    fn issue_6_a_panicking_task_fails_its_unit_and_the_others_finish() {
        let mut cfg = small();
        cfg.seeds = 8;
        let exps = experiments(&cfg).unwrap();
        *PANIC_AT.lock().unwrap() = Some((1, 7, 1));
        let (tx, rx) = std::sync::mpsc::sync_channel(1024);
        let options = SweepOptions {
            threads: 2,
            max_units_in_flight: 0,
            lanes: Width::detect(),
        };
        let cancel = AtomicBool::new(false);
        run(
            &exps,
            plan(&cfg),
            options,
            &cancel,
            &Progress::default(),
            tx,
        )
        .unwrap();
        let results: Vec<UnitResult> = rx.iter().collect();
        *PANIC_AT.lock().unwrap() = None;
        assert_eq!(results.len(), 16, "every unit reports");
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
                (s, seed, UnitStatus::Failed(m)) => panic!("unit ({s}, {seed}) failed: {m}"),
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
