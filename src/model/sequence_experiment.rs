//! One calibration experiment on a continuous table sequence (issue 17): systematic calibration
//! by a Kalman filter on the velocity errors ([`Method::Kalman`]), and the traditional method on
//! the dwell averages of the same record (a multi-position calibration), pass by pass with
//! feedback. The anchor is PSINS's `sysclbt` (Yan Gongmin) after the 19-position scheme of Xie Bo
//! (*Multiposition calibration method of laser gyro SINS*, 2011); the filter and the
//! zero-velocity update follow Groves, *Principles of GNSS, Inertial, and Multisensor Integrated
//! Navigation Systems* (2nd ed., 2013), ch. 14-16.
//!
//! # Conventions
//! Navigation axes north, up, east ([`crate::model::site`]); errors = computed - true; attitude
//! error `E = C_c C_t^T ~ I + [eps x]`; internal units (rad, rad/s, m/s, m/s^2, s). The sensor
//! errors are those of fogcal's truth: FULL matrices, output error `N_g omega + b_g` for the gyros
//! ([`crate::model::coefficients`]: scale factors on the diagonal, the six misalignments of
//! eq. (1) off it with its signs) and `N_a f + b_a` for the accelerometers
//! ([`crate::model::accelerometer`], same form). The table's orientation at the start is known
//! (reference alignment, as the paper assumes), so all 9 + 9 entries of `N_g` and `N_a` are
//! identifiable from a sequence that turns every axis against the Earth rate and gravity, like
//! the 19-position one: the filter estimates all of them and the tables compare them with the
//! truth directly. (PSINS's lower-triangular accelerometer matrix is the convention for an IMU
//! whose mounting on the table is unknown: three of the nine then go into the unknown attitude.)
//!
//! # The record
//! One continuous record per unit, regenerated from its keys in every pass (`sequence_experiment/record.rs`):
//! the gyro stream is the key of orientation number **0** (the static runs number theirs from 1)
//! and phase [`Phase::Autonomous`], the accelerometers' that of orientation 0 and
//! [`Phase::AccelerometerAutonomous`]; the other gyro noise processes draw from the key's
//! process streams. Per IMU step `k` over `[k dt, (k+1) dt]` the true mean rate and specific force are
//! the exact increments of [`TableMotion`] divided by `dt` (computed once per experiment, with
//! the mid-step attitude), the outputs add the truth's `N omega + b` at that rate and the noise.
//! The record covers `round(duration / dt)` steps: a sequence whose duration is not a whole
//! number of steps is cut (or held at its last orientation) to the nearest step.
//!
//! # The computer
//! The delta-form navigator ([`crate::model::navigator`]) integrates the attitude error from the
//! compensated outputs, `d^n = C_t(t_mid) ((I + N^)^-1 (omega_out - b^) - omega)` (and `d_a^n`
//! alike), from the true initial attitude, without yaw reset (the filter estimates the azimuth
//! error; `spec.yaw_reset` is not used). The navigator holds its vertical channel at zero, and
//! the horizontal velocity errors alone cannot see the accelerometer errors along the vertical,
//! so a free vertical velocity error is integrated alongside: `dV_up' = [E d_a^n + (E - I) f^n]_up`
//! (mean of `E` before and after the step, as the navigator does; height held known, no vertical
//! Coriolis term). Its linearisation is `dV_up' = d_a^n_up`.
//!
//! # The filter (`sequence_experiment/filter.rs`)
//! 30 states: `(dV_e, eps_n, dV_n, eps_e, eps_up, dV_up)`, then `b_g` (3), `N_g` (9,
//! row-major), `b_a` (3), `N_a` (9), the residual errors of the compensated outputs. The two
//! position errors of eq. (4) are left out (nothing measures them and no state depends on them).
//! The dynamics are [`crate::model::systematic`]'s `F(t)` in these coordinates. The filter runs
//! in the array square-root form of [`crate::model::kalman`].
//! * **Measurement**: every `filter.measurement_interval_s` (a whole number of IMU steps), the
//!   zero velocity: `z = (V_e, V_n, V_up)` of the computer, `H` selecting the three velocity
//!   states, `R = (1e-6 m/s)^2 I` (no true measurement noise: the table is still and has no lever
//!   arm; see [`FilterPriors::zupt_m_s`]).
//! * **Transition** over an interval `T`: `[[exp(A T), Gamma], [0, I]]`, `A` the constant nav
//!   block of eq. (4), `Gamma = int exp(A (T - s)) B(s) ds` from the moments of the sensor
//!   Jacobians accumulated at every IMU step (the table turns within an interval; the test
//!   `the_transition_follows_the_computer_over_an_interval_in_a_turn` measures the result).
//! * **Process noise**: the white gyro noise of std `sigma` per sample is an angle random walk of
//!   density `sigma sqrt(dt)` (with the axes' correlation), the accelerometer VRW a velocity
//!   random walk, both rotated to navigation axes with the attitude at the interval's middle and
//!   propagated to the interval's end through `exp(A (T - s))` from the midpoint of each IMU step
//!   (the record holds the noise constant over a step, so this sum is its exact covariance);
//!   bias instability and rate
//!   random walk become random walks of the gyro bias states (density `2 sigma^2 / tau` and
//!   `K^2`: an approximation, right for times << tau); quantization is not modelled.
//! * **Priors** ([`FilterPriors`], from the specification: `[kalman]` in the sweep file): not
//!   the truth's. By default attitude 1e-8 rad and velocity 1e-6 m/s (known), gyro bias
//!   1 deg/h, `N_g` entries 0.05, accelerometer bias 1 milli-g, `N_a` entries 1e-2: generous,
//!   for a sensor of unknown grade. A study of sensors of known grade sets them to that grade.
//! * **Feedback**: after every update the estimated attitude and velocity errors are fed back
//!   into the computer (closed loop, the nav states reset to zero); the sensor states are not
//!   (the compensation is fixed for a pass). At the end of the pass the residual sensor states
//!   are composed with the estimate in use, exactly: `N = N^ + (I + N^) N_r`,
//!   `b = b^ + (I + N^) b_r`, which is the next pass's estimate, as in PSINS's iterations.
//!   [`FilterEstimate::std`] maps the posterior covariance through the same composition and
//!   fogcal's definitions of the quantities (`D_xy = v_xy - v_yx` from both states).
//!
//! # Consistency of the filter's std
//! Measured over 200 seeds (`tests.rs`, a 111-s 19-position sequence at 10 Hz, navigation-grade
//! truth, ARW 0.002 deg/sqrt(h), VRW 0.01 m/s/sqrt(h), priors 1e-3 on every `N` entry): the
//! mean NEES of the 24 sensor coefficients is 23.3, inside the 99 % interval [22.8, 25.3] of
//! its chi-square; per quantity the mean `(error / std)^2` lies between 0.94 and 1.29, except
//! `v_yz` and `v_zy` of both triads (0.20). Those four share one direction: a common rotation of
//! both triads about body `x`, which is vertical at the start. It acts as a constant azimuth
//! error of the navigation frame (the sensed rate and force are both rotated), which gravity
//! cannot see and only the Earth rate reveals, weakly; its posterior is mostly the prior, and
//! since the truth is fixed rather than drawn from the prior, the filter's std there exceeds
//! the spread. With the default priors (50 times wider on `N`) the data alone must determine it
//! and the filter is overconfident: NEES 119 after one pass and 493 after two, `(error /
//! std)^2` about 8 (26) in those four and 1.0 to 4.6 elsewhere. The cause is not pinned down;
//! the feedback of a pass's estimate into the next (whose priors do not shrink) makes it worse.
//! Under a bias instability of 0.003 deg/h (`tau` 100 s, besides the white noise), which the
//! filter models only as a random walk of the bias states, the NEES is 23.3 as well: at that
//! level the white noise dominates the error.
//!
//! # The traditional method
//! Per dwell, the mean raw errors over the IMU steps inside it are compensated with the
//! traditional estimate in use and reduced by the known Earth rate (gravity) to the residual,
//! rebuilt into the total drift as the static chain does; the gyro solvers of
//! [`Solver::FROM_DRIFTS`] that the positions allow (least squares and vector: the closed form
//! needs the paper's 12 orientations) and the accelerometer calibration over the positions. The
//! vector estimate and the accelerometer estimate are fed back.

use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};

use crate::model::accelerometer::{self, AccelerometerErrors, AccelerometerTruth};
use crate::model::alignment::Alignment;
use crate::model::calibration::{self, Estimate, Solver};
use crate::model::coefficients::{GyroErrors, Quantity};
use crate::model::experiment::{KahanSum3, RunError, UnitNoise};
use crate::model::navigator::{self, Compensation, NavParams, NavState};
use crate::model::site::UP;
use crate::model::spec::{ExperimentSpec, Method};
use crate::model::streams::{Phase, StreamKey};
use crate::model::table_sequence::TableMotion;
use crate::model::turntable::Orientation;

mod dwell;
mod filter;
mod record;
#[cfg(test)]
mod tests;

pub use crate::model::spec::FilterPriors;

/// The coefficient estimates the computer uses in a pass, one set per method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SequenceEstimates {
    /// The filter's gyro estimate.
    pub kalman: GyroErrors,
    /// The filter's accelerometer estimate.
    pub kalman_accelerometer: AccelerometerErrors,
    /// The traditional method's gyro estimate.
    pub traditional: GyroErrors,
    /// The traditional method's accelerometer estimate.
    pub traditional_accelerometer: AccelerometerErrors,
}

impl SequenceEstimates {
    /// Before the first pass: no compensation.
    pub fn initial() -> Self {
        Self {
            kalman: GyroErrors::zero(),
            kalman_accelerometer: AccelerometerErrors::zero(),
            traditional: GyroErrors::zero(),
            traditional_accelerometer: AccelerometerErrors::zero(),
        }
    }
}

/// The filter's estimate at the end of a pass: the total coefficients (the estimate in use plus
/// the filter's residual states) and the filter's own standard deviations.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterEstimate {
    /// The gyro coefficients.
    pub gyro: GyroErrors,
    /// The accelerometer coefficients.
    pub accelerometer: AccelerometerErrors,
    /// The filter's posterior standard deviation of every quantity of [`Quantity::GYRO`] and
    /// [`Quantity::ACCELEROMETER`] (internal units), in that order.
    pub std: Vec<(Quantity, f64)>,
    /// The posterior covariance of the 24 total sensor coefficients in state order: gyro bias
    /// (rad/s), `N_g` row-major, accelerometer bias (m/s^2), `N_a` row-major (for consistency
    /// checks; [`Self::std`] is its image on the tables' quantities).
    pub covariance: nalgebra::DMatrix<f64>,
}

impl FilterEstimate {
    /// The filter's standard deviation of `q` (internal units), if it estimates it.
    pub fn std_of(&self, q: Quantity) -> Option<f64> {
        self.std.iter().find(|(x, _)| *x == q).map(|(_, s)| *s)
    }
}

/// The traditional method on the dwell averages of one pass.
#[derive(Debug, Clone, PartialEq)]
pub struct DwellCalibration {
    /// The total gyro drift of each dwell position (the compensation undone), body axes, rad/s.
    pub drifts_body: Vec<Vector3<f64>>,
    /// `S_d(k)`, eq. (9), per position.
    pub s_d: Vec<f64>,
    /// One estimate per applicable solver over the positions (least squares, vector).
    pub estimates: Vec<Estimate>,
    /// The accelerometer coefficients from the averaged accelerometer outputs.
    pub accelerometer: AccelerometerErrors,
}

/// One pass of a unit on a sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct SequencePass {
    /// The pass, from 0.
    pub pass: u32,
    /// The estimates the computer used in this pass.
    pub used: SequenceEstimates,
    /// The Kalman filter's estimate.
    pub kalman: FilterEstimate,
    /// The traditional method on the dwell averages.
    pub traditional: DwellCalibration,
    /// The estimates for the next pass.
    pub next: SequenceEstimates,
}

/// The true motion of one IMU step: mean rate and specific force (body axes) over the step, and
/// the attitude at its middle.
#[derive(Debug, Clone, Copy, PartialEq)]
struct StepMotion {
    c_mid: Matrix3<f64>,
    omega: Vector3<f64>,
    force: Vector3<f64>,
}

/// Everything fixed across the units of a sweep on a table sequence.
#[derive(Debug, Clone)]
pub struct SequenceExperiment {
    spec: ExperimentSpec,
    positions: Vec<Orientation>,
    /// The IMU steps of each dwell: those wholly inside it.
    dwell_steps: Vec<std::ops::Range<usize>>,
    steps: usize,
    /// IMU steps per measurement interval.
    interval_steps: usize,
    /// Per IMU step, shared by the clones (the same in every pass and unit: 120 bytes a step,
    /// 6.7 MB for the 19-position sequence at 100 Hz).
    motion: Arc<[StepMotion]>,
    solvers: Vec<Solver>,
    nav: NavParams,
    priors: FilterPriors,
}

/// Relative tolerance for "a whole number of IMU steps".
const WHOLE_STEPS: f64 = 1e-9;

impl SequenceExperiment {
    /// The chain of one experiment on the sequence of `spec` (`spec.sequence` must be set).
    pub fn new(spec: &ExperimentSpec) -> Result<Self, RunError> {
        let Some(seq) = &spec.sequence else {
            return Err(RunError::Scheme(
                "the static scheme runs in model::experiment, not on a table sequence",
            ));
        };
        if spec.methods.iter().any(|m| !Method::SEQUENCE.contains(m)) {
            return Err(RunError::Scheme(
                "a table sequence runs the Kalman filter and the traditional method only",
            ));
        }
        if spec.alignment != Alignment::Reference {
            return Err(RunError::Scheme(
                "a table sequence starts from the table's known orientation: the alignment must be \"reference\"",
            ));
        }
        let refuse = |m: String| Err(RunError::SequenceSpec(m));
        let dt = spec.dt();
        if !(spec.rate_hz.is_finite() && spec.rate_hz > 0.0) {
            return refuse(format!("the sample rate {} Hz must be > 0", spec.rate_hz));
        }
        let t_m = seq.filter.measurement_interval_s;
        let per_interval = t_m * spec.rate_hz;
        if !(per_interval.is_finite()
            && per_interval.round() >= 1.0
            && (per_interval - per_interval.round()).abs() <= WHOLE_STEPS * per_interval)
        {
            return refuse(format!(
                "the filter's measurement interval {t_m} s is {per_interval} IMU steps at {} Hz: it must be a whole number of steps > 0",
                spec.rate_hz
            ));
        }
        let table = TableMotion::new(&seq.sequence)?;
        let steps = (table.duration_s() * spec.rate_hz).round() as usize;
        if steps == 0 {
            return refuse(format!(
                "the sequence lasts {} s, less than one IMU step",
                table.duration_s()
            ));
        }
        let mut dwell_steps = Vec::with_capacity(table.positions().len());
        for (k, p) in table.positions().iter().enumerate() {
            let first = (p.t0 * spec.rate_hz - WHOLE_STEPS).ceil().max(0.0) as usize;
            let end = ((p.t1 * spec.rate_hz + WHOLE_STEPS).floor() as usize).min(steps);
            if end <= first {
                return refuse(format!(
                    "dwell {} ({} s to {} s) holds no whole IMU step: the traditional method averages every dwell",
                    k + 1,
                    p.t0,
                    p.t1
                ));
            }
            dwell_steps.push(first..end);
        }
        let positions: Vec<Orientation> = table.positions().iter().map(|p| p.orientation).collect();
        if spec.accelerometer.is_some() {
            accelerometer::check_identifiable(&positions).map_err(|source| {
                RunError::AccelerometerCalibration {
                    pass: 0,
                    method: Method::Traditional.name(),
                    source,
                }
            })?;
        }
        let solvers: Vec<Solver> = Solver::FROM_DRIFTS
            .into_iter()
            .filter(|&s| calibration::check_solver(s, &spec.site, &positions).is_ok())
            .collect();
        if let Err(source) = calibration::check_solver(Solver::Vector, &spec.site, &positions) {
            return Err(RunError::Calibration {
                pass: 0,
                method: Method::Traditional.name(),
                source,
            });
        }
        let site = spec.site;
        let motion = (0..steps)
            .map(|k| {
                let (t0, t1) = (k as f64 * dt, (k + 1) as f64 * dt);
                StepMotion {
                    c_mid: table.attitude(0.5 * (t0 + t1)),
                    omega: table.angle_increment(t0, t1, &site) / dt,
                    force: table.velocity_increment(t0, t1, &site) / dt,
                }
            })
            .collect();
        Ok(Self {
            spec: spec.clone(),
            positions,
            dwell_steps,
            steps,
            interval_steps: per_interval.round() as usize,
            motion,
            solvers,
            nav: NavParams::new(&site, dt, false),
            priors: seq.filter.priors,
        })
    }

    /// The same experiment with the filter's priors and measurement noise `priors` instead of
    /// the specification's.
    pub fn with_priors(mut self, priors: FilterPriors) -> Self {
        self.priors = priors;
        self
    }

    /// The filter's priors and measurement noise.
    pub fn priors(&self) -> &FilterPriors {
        &self.priors
    }

    /// The dwell positions of the sequence, in order (the traditional method's orientations).
    pub fn positions(&self) -> &[Orientation] {
        &self.positions
    }

    /// The solvers of the traditional method on the dwells: those of [`Solver::FROM_DRIFTS`]
    /// that the positions allow (least squares and vector on the 19 positions).
    pub fn solvers(&self) -> &[Solver] {
        &self.solvers
    }

    /// Feedback passes.
    pub fn passes(&self) -> u32 {
        self.spec.passes()
    }

    /// IMU steps of one pass (the whole sequence).
    pub fn steps_per_run(&self) -> usize {
        self.steps
    }

    /// IMU steps per measurement interval of the filter.
    pub fn steps_per_measurement(&self) -> usize {
        self.interval_steps
    }

    /// The true gyro coefficients.
    pub fn truth(&self) -> &GyroErrors {
        &self.spec.truth
    }

    /// The accelerometer truth, if the specification has one (else ideal accelerometers).
    pub fn accelerometer_truth(&self) -> Option<&AccelerometerTruth> {
        self.spec.accelerometer.as_ref()
    }

    /// The key of the unit's stream of `phase` (the sequence is one record: orientation 0).
    fn key(&self, noise: &UnitNoise, phase: Phase) -> StreamKey {
        StreamKey {
            master_seed: self.spec.master_seed,
            seed: noise.seed,
            orientation: 0,
            phase,
            sigma_index: if self.spec.common_random_numbers {
                None
            } else {
                Some(noise.sigma_index)
            },
        }
    }

    /// One pass of unit `noise` with the estimates `used` fed back into the computer.
    pub fn run_pass(
        &self,
        pass: u32,
        noise: &UnitNoise,
        used: &SequenceEstimates,
    ) -> Result<SequencePass, RunError> {
        self.run_pass_observed(pass, noise, used, |_, _| {})
    }

    /// [`Self::run_pass`], calling `observe(k, nav)` with the computer's state after every IMU
    /// step `k` (before the filter's feedback at the end of an interval).
    fn run_pass_observed(
        &self,
        pass: u32,
        noise: &UnitNoise,
        used: &SequenceEstimates,
        mut observe: impl FnMut(usize, &NavState),
    ) -> Result<SequencePass, RunError> {
        let spec = &self.spec;
        let (site, dt) = (&spec.site, spec.dt());
        let singular = |method: Method| {
            move |source| RunError::Compensation {
                orientation: 0,
                pass,
                method: method.name(),
                source,
            }
        };
        // The filter's compensation: (I + N^)^-1 (d - b^ - N^ omega) with the rate of each step,
        // so the constant part is taken with a zero signal and N^ omega subtracted per step.
        let (n_g, n_a) = (used.kalman.n_matrix(), used.kalman_accelerometer.n_matrix());
        let zero = Vector3::zeros();
        let gyro_comp = Compensation::from_parts(&n_g, &used.kalman.bias(), &zero)
            .map_err(singular(Method::Kalman))?;
        let acc_comp = Compensation::from_parts(&n_a, &used.kalman_accelerometer.bias(), &zero)
            .map_err(singular(Method::Kalman))?;
        let vrw = spec.accelerometer.map_or([0.0; 3], |a| a.vrw_m_s_sqrt_s);
        let densities = filter::NoiseDensities::new(noise.sigma_rad_s, dt, &spec.noise_model, vrw);
        let mut kf = filter::SensorFilter::new(site, densities, &self.priors, dt);
        let mut rec = record::SequenceRecord::new(
            &spec.truth,
            spec.accelerometer.as_ref(),
            &spec
                .sequence
                .as_ref()
                .expect("checked in new")
                .sequence
                .start,
            site,
            noise.sigma_rad_s,
            &spec.noise_model,
            dt,
            record::RecordKeys {
                gyro: self.key(noise, Phase::Autonomous),
                accelerometer: self.key(noise, Phase::AccelerometerAutonomous),
            },
        );
        let f_n = site.specific_force_nav();
        let mut nav = NavState::at_rest(zero);
        let mut v_up = 0.0;
        let mut interval = filter::Interval::default();
        let mut interval_start = 0;
        let mut sums = vec![(KahanSum3::default(), KahanSum3::default()); self.dwell_steps.len()];
        let mut dwell = 0;
        let filter_err = |source| RunError::Filter { pass, source };
        for (k, m) in self.motion.iter().enumerate() {
            let (d_g, d_a) = rec.next(&m.omega, &m.force);
            let dn = m.c_mid * gyro_comp.residual(&(d_g - n_g * m.omega));
            let dan = m.c_mid * acc_comp.residual(&(d_a - n_a * m.force));
            let up_before = filter::up_row_minus_identity(&nav.attitude);
            // The sensor errors enter the computer's error rotation and velocity as E d^n and
            // E d_a^n: the Jacobian with the computer's own attitude E C_t, as a real filter
            // would form it, keeps a large azimuth error of the first pass (2.3 % scale factors
            // on a vertical turn leave 0.04 rad) out of the linearisation error.
            let c_computed = m.c_mid + nav.attitude.matrix_minus_identity() * m.c_mid;
            navigator::step_with_force(&self.nav, &mut nav, &dn, &dan);
            let up = 0.5 * (up_before + filter::up_row_minus_identity(&nav.attitude));
            v_up += dt * (dan[UP] + up.dot(&(f_n + dan)));
            observe(k, &nav);
            interval.add(&c_computed, &m.omega, &m.force, dt);
            while dwell < self.dwell_steps.len() && self.dwell_steps[dwell].end <= k {
                dwell += 1;
            }
            if dwell < self.dwell_steps.len() && self.dwell_steps[dwell].contains(&k) {
                sums[dwell].0.add(&d_g);
                sums[dwell].1.add(&d_a);
            }
            if interval.steps == self.interval_steps || k + 1 == self.steps {
                let c_mid = self.motion[interval_start + interval.steps / 2].c_mid;
                kf.interval(&interval, &c_mid, &mut nav, &mut v_up)
                    .map_err(filter_err)?;
                interval = filter::Interval::default();
                interval_start = k + 1;
            }
        }
        let (x, p) = kf.sensors();
        if !x.iter().all(|v| v.is_finite()) {
            return Err(RunError::NonFinite {
                orientation: 0,
                pass,
            });
        }
        let (gyro, accelerometer, covariance) =
            filter::totals(&x, &p, &used.kalman, &used.kalman_accelerometer);
        let means: Vec<_> = sums
            .iter()
            .zip(&self.dwell_steps)
            .map(|((g, a), r)| dwell::DwellMeans {
                gyro: g.value() / r.len() as f64,
                accelerometer: a.value() / r.len() as f64,
            })
            .collect();
        let traditional = dwell::calibrate(
            site,
            &self.positions,
            &self.solvers,
            spec.accelerometer.is_some(),
            pass,
            used,
            &means,
        )?;
        let vector = traditional
            .estimates
            .iter()
            .find(|e| e.solver == Solver::Vector)
            .expect("the vector solver applies (checked in new)")
            .feedback();
        let next = SequenceEstimates {
            kalman: gyro,
            kalman_accelerometer: accelerometer,
            traditional: vector,
            traditional_accelerometer: traditional.accelerometer,
        };
        Ok(SequencePass {
            pass,
            used: *used,
            kalman: FilterEstimate {
                gyro,
                accelerometer,
                std: filter::quantity_std(&covariance),
                covariance,
            },
            traditional,
            next,
        })
    }

    /// Every pass of one unit, in order.
    pub fn run_unit(&self, noise: &UnitNoise) -> Result<Vec<SequencePass>, RunError> {
        let mut used = SequenceEstimates::initial();
        let mut passes = Vec::with_capacity(self.passes() as usize);
        for pass in 0..self.passes() {
            let p = self.run_pass(pass, noise, &used)?;
            used = p.next;
            passes.push(p);
        }
        Ok(passes)
    }
}
