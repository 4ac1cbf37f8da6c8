//! How long a sweep takes: the throughput assumed before anything is measured, the throughput
//! measured on the sweep's first tasks (a short calibration before the `--max-minutes` guard
//! decides, and the run's own progress afterwards), and the estimates made from them.
//!
//! Pure arithmetic on timings the caller measured (`sweep.rs` holds the clocks), so that the
//! logic is tested with injected timings. Throughputs are IMU steps per second of the whole
//! pool (all threads together), as measured; the assumed one is per thread.

/// The throughput assumed before any measurement, IMU steps per second per thread: measured
/// 26.7 M in release on the project's AMD machine unloaded with two lanes, rounded down; the
/// kernels now do 6e7 (short units) to 8e7 (long ones) per thread at 16 lanes on the Intel Xeon
/// (docs/performance.md), but an estimate that guards `--max-minutes` must not come out short,
/// and a loaded or AVX2-only machine is several times slower: hence the measurements, which
/// correct it. Debug builds are slower.
pub const ASSUMED_STEPS_PER_SECOND_PER_THREAD: f64 = if cfg!(debug_assertions) { 5e6 } else { 2e7 };

/// The guard calibrates when the assumed estimate is above the limit divided by this: a run
/// can only exceed the limit when the machine is this many times slower than assumed (13 times
/// was seen on a loaded 2-core machine).
pub const CALIBRATION_MARGIN: f64 = 30.0;

/// Wall time of the calibration that precedes the guard's decision, s.
pub const CALIBRATION_S: f64 = 2.0;

/// A measurement shorter than this is not used to correct the estimate, s (the first tasks
/// include the start of the pool and are the least representative).
pub const MIN_MEASURED_S: f64 = 3.0;

/// The run's own throughput corrects the start line's estimate (in a message) when the two
/// estimates differ by more than this factor.
pub const CORRECTION_FACTOR: f64 = 1.5;

/// IMU steps simulated in a measured wall time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// IMU steps finished.
    pub steps: u64,
    /// Wall time they took, s.
    pub seconds: f64,
}

impl Measured {
    /// IMU steps per second of the pool; `None` before a step has finished.
    pub fn steps_per_second(self) -> Option<f64> {
        (self.steps > 0 && self.seconds > 0.0).then(|| self.steps as f64 / self.seconds)
    }

    /// The wall time of `steps` IMU steps at this throughput, s.
    pub fn seconds_for(self, steps: f64) -> Option<f64> {
        self.steps_per_second().map(|rate| steps / rate)
    }
}

/// The wall time of `steps` IMU steps on `threads` threads at the assumed throughput, s.
pub fn assumed_seconds(steps: f64, threads: usize) -> f64 {
    steps / (ASSUMED_STEPS_PER_SECOND_PER_THREAD * threads.max(1) as f64)
}

/// Whether the `--max-minutes` guard must measure before it decides: the assumed estimate is
/// close enough to the limit (within [`CALIBRATION_MARGIN`]) that a slow machine may cross it.
pub fn needs_calibration(assumed_s: f64, limit_s: f64) -> bool {
    assumed_s * CALIBRATION_MARGIN > limit_s
}

/// The guard's estimate of the wall time of `steps` IMU steps: from the calibration when it
/// measured something, else the assumed one.
pub fn guard_seconds(steps: f64, threads: usize, calibration: Option<Measured>) -> f64 {
    calibration
        .and_then(|m| m.seconds_for(steps))
        .unwrap_or_else(|| assumed_seconds(steps, threads))
}

/// The time left of a run that has done `done_steps` of `total_steps` IMU steps in
/// `measured.seconds`, at its own throughput; `None` before [`MIN_MEASURED_S`].
pub fn remaining_seconds(total_steps: f64, measured: Measured) -> Option<f64> {
    if measured.seconds < MIN_MEASURED_S {
        return None;
    }
    measured.seconds_for((total_steps - measured.steps as f64).max(0.0))
}

/// The run's estimate of its whole wall time from its first measurement, when it differs from
/// the `announced_s` of the start line by more than [`CORRECTION_FACTOR`]; `None` otherwise
/// (or before [`MIN_MEASURED_S`]).
pub fn corrected_total_seconds(
    announced_s: f64,
    total_steps: f64,
    measured: Measured,
) -> Option<f64> {
    if measured.seconds < MIN_MEASURED_S {
        return None;
    }
    let total = measured.seconds_for(total_steps)?;
    let ratio = total / announced_s.max(f64::MIN_POSITIVE);
    (!(1.0 / CORRECTION_FACTOR..=CORRECTION_FACTOR).contains(&ratio)).then_some(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_assumed_estimate_scales_with_steps_and_threads() {
        let rate = ASSUMED_STEPS_PER_SECOND_PER_THREAD;
        assert_eq!(assumed_seconds(4.0 * rate, 2), 2.0);
        assert_eq!(assumed_seconds(rate, 0), 1.0, "0 threads counts as one");
    }

    #[test]
    fn the_guard_trusts_a_calibration_over_the_assumption() {
        let steps = 1e9;
        // The case of the issue: 2.5 to 13 times slower than assumed on a loaded machine.
        let slow = Measured {
            steps: 2_000_000,
            seconds: 2.0,
        };
        assert_eq!(guard_seconds(steps, 2, Some(slow)), 1000.0);
        assert_eq!(guard_seconds(steps, 2, None), assumed_seconds(steps, 2));
        // A calibration in which no task finished measured nothing.
        let nothing = Measured {
            steps: 0,
            seconds: 2.0,
        };
        assert_eq!(
            guard_seconds(steps, 2, Some(nothing)),
            assumed_seconds(steps, 2)
        );
    }

    #[test]
    fn only_runs_near_the_limit_are_calibrated() {
        let limit_s = 30.0 * 60.0;
        assert!(needs_calibration(limit_s, limit_s));
        assert!(needs_calibration(
            limit_s / CALIBRATION_MARGIN * 1.01,
            limit_s
        ));
        assert!(!needs_calibration(
            limit_s / CALIBRATION_MARGIN * 0.99,
            limit_s
        ));
        // The default sweep on 2 threads in release: no calibration.
        assert!(!needs_calibration(assumed_seconds(5.8e7, 2), limit_s));
    }

    #[test]
    fn the_time_left_comes_from_the_runs_own_throughput() {
        let early = Measured {
            steps: 100,
            seconds: MIN_MEASURED_S / 2.0,
        };
        assert_eq!(remaining_seconds(1000.0, early), None);
        let m = Measured {
            steps: 250,
            seconds: 5.0,
        };
        assert_eq!(remaining_seconds(1000.0, m), Some(15.0));
        let done = Measured {
            steps: 1000,
            seconds: 20.0,
        };
        assert_eq!(remaining_seconds(1000.0, done), Some(0.0));
    }

    #[test]
    fn a_start_estimate_far_off_is_corrected_once_measured() {
        // The default sweep of the issue: 1.4 s announced, 9.9 s taken.
        let m = Measured {
            steps: 2_000_000,
            seconds: 3.5,
        };
        let total_steps = 5.8e6;
        let total = corrected_total_seconds(1.4, total_steps, m).unwrap();
        assert!((total - 10.15).abs() < 1e-9, "{total}");
        // Within the factor: no correction; before the first measurement: none either.
        assert_eq!(corrected_total_seconds(9.0, total_steps, m), None);
        assert_eq!(corrected_total_seconds(15.0, total_steps, m), None);
        assert!(
            corrected_total_seconds(100.0, total_steps, m).is_some(),
            "too high"
        );
        let early = Measured {
            steps: 2_000_000,
            seconds: 1.0,
        };
        assert_eq!(corrected_total_seconds(1.4, total_steps, early), None);
    }
}
