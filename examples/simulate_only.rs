//! The simulation of a sweep alone: its units on the scheduler, as `fogcal run` runs them, with
//! every result thrown away (no checkpoints, no tables). Its wall time is the "simulation time"
//! that issue 18's target compares `fogcal run`'s wall time with (a sweep of short units must not
//! be dominated by writing).
//! Usage: `simulate_only SWEEP [THREADS] [LANES]` (THREADS 0 = all cores, the default; LANES
//! default: the CPU's widest).
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;

use fogcal::config::Config;
use fogcal::engine::plan;
use fogcal::engine::scheduler::{self, Progress, SweepOptions, UnitStatus};
use fogcal::model::lanes::Width;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .expect("usage: simulate_only SWEEP [THREADS] [LANES]");
    let threads: usize = args.get(2).map_or(0, |s| s.parse().expect("THREADS"));
    let lanes = args.get(3).map_or_else(Width::detect, |s| {
        Width::from_lanes(s.parse().expect("LANES")).expect("LANES: 2, 4, 8 or 16")
    });
    let cfg = Config::from_file(std::path::Path::new(path)).expect("sweep file");
    let exps = plan::experiments(&cfg).expect("experiments");
    let units = plan::longest_first(&cfg, plan::units(&cfg));
    let n_units = units.len();
    let threads = if threads == 0 {
        rayon::current_num_threads()
    } else {
        threads
    };
    let options = SweepOptions {
        threads,
        max_units_in_flight: 0,
        lanes,
    };
    let (cancel, progress) = (AtomicBool::new(false), Progress::default());
    // The same bounded channel as `fogcal run`; the receiver only counts.
    let (tx, rx) = mpsc::sync_channel(2 * threads);
    let start = std::time::Instant::now();
    let failed = std::thread::scope(|s| {
        let pool = s.spawn(|| scheduler::run(&exps, units, options, &cancel, &progress, tx));
        let failed = rx
            .iter()
            .filter(|r| matches!(r.status, UnitStatus::Failed(_)))
            .count();
        pool.join().expect("scheduler").expect("thread pool");
        failed
    });
    let seconds = start.elapsed().as_secs_f64();
    let steps = progress.steps.load(Ordering::Relaxed);
    println!(
        "{}: {n_units} units ({failed} failed), {steps:.3e} IMU steps on {threads} threads, {} lanes: {seconds:.2} s, {:.1} ns per IMU step",
        cfg.name,
        lanes.lanes(),
        seconds * 1e9 / steps as f64
    );
}
